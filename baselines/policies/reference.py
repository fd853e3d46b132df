"""Reference policies that use no prediction: uniform random motion and a parallel-track sweep.

* :class:`RandomPolicy` - each robot draws a uniformly random velocity in the unit disk every
  decision interval (a floor any search strategy should clear).
* :class:`ParallelSweepPolicy` - the classic SAR parallel-track ("lawnmower") pattern over the
  square centred on the LKP that the person could have reached by the end of the search at
  ``V_max``; the square is cut into one vertical strip per robot and each robot sweeps its strip
  in east-west tracks spaced two detection radii apart, starting from the track nearest the LKP.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.contract import Batchable, OneSearch
from baselines.policies.team import velocity_towards
from wisar_env.config import EnvConfig
from wisar_env.core.view import TeamViewBatch

__all__ = [
    "BatchRandomPolicy",
    "BatchSweepPolicy",
    "ParallelSweepPolicy",
    "RandomPolicy",
    "sweep_waypoints",
]


@dataclass
class RandomPolicy(OneSearch):
    """Uniform random velocities in the unit disk, seeded per episode (``reset`` / ``act`` run
    :class:`BatchRandomPolicy` for the env's one search)."""

    name: str = "random"

    def deployment(self, config: Any, seed: int) -> NDArray[np.float64]:
        """All robots start at the LKP (no prediction to deploy on)."""
        return np.repeat(np.asarray(config.lkp, dtype=np.float64)[None], config.robots.n_robots, 0)

    def batched(self, policies: Sequence[Batchable] = ()) -> BatchRandomPolicy:
        """The policy for B searches (``act(view, live) -> (B, n, 2)``)."""
        return BatchRandomPolicy(name=self.name)


@dataclass
class BatchRandomPolicy:
    """:class:`RandomPolicy` for B searches: one generator per search, seeded
    ``[seed, 0xA11]``; each live step draws ``2 n`` uniforms (radius, angle per robot)."""

    name: str = "random"
    observe = False
    _rngs: list[np.random.Generator] = field(default_factory=list, repr=False)

    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        self._rngs = [np.random.default_rng([s, 0xA11]) for s in seeds]

    def act(
        self, view: TeamViewBatch, live: NDArray[np.bool_], obs: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """(B, n, 2) float32 actions (zeros for ended searches, which draw nothing)."""
        b, n = view.robots_m.shape[:2]
        out = np.zeros((b, n, 2), dtype=np.float32)
        for i in np.flatnonzero(live):
            u = self._rngs[i].random(2 * n)
            r = np.sqrt(u[0::2])
            a = 0.0 + (2.0 * np.pi - 0.0) * u[1::2]
            out[i, :, 0] = r * np.cos(a)
            out[i, :, 1] = r * np.sin(a)
        return out


def sweep_waypoints(
    center_m: NDArray[np.float64], half_width_m: float, n_strips: int, spacing_m: float, strip: int
) -> NDArray[np.float64]:
    """(w, 2) boustrophedon waypoints covering vertical strip ``strip`` of the square.

    The square is ``center +- half_width``; strips are equal and numbered west to east; tracks
    run east-west, ``spacing_m`` apart, ordered outward from the centre's latitude.
    """
    x0 = center_m[0] - half_width_m + 2.0 * half_width_m * strip / n_strips
    x1 = x0 + 2.0 * half_width_m / n_strips
    n_tracks = max(1, int(np.ceil(2.0 * half_width_m / spacing_m)))
    ys = center_m[1] - half_width_m + spacing_m * (np.arange(n_tracks) + 0.5)
    ys = ys[np.argsort(np.abs(ys - center_m[1]), kind="stable")]
    pts = []
    for i, y in enumerate(ys):
        a, b = (x0, x1) if i % 2 == 0 else (x1, x0)
        pts += [(a, y), (b, y)]
    return np.asarray(pts, dtype=np.float64)


@dataclass
class ParallelSweepPolicy(OneSearch):
    """Parallel-track sweep of the reachable square, one strip per robot (``reset`` / ``act``
    run :class:`BatchSweepPolicy` for the env's one search)."""

    name: str = "sweep"

    @staticmethod
    def routes(config: Any) -> list[NDArray[np.float64]]:
        """Each robot's boustrophedon route over its strip of the reachable square."""
        v_max = config.target.profile.speed_pdf.max_speed_mps
        half = v_max * config.search_end_s
        n = config.robots.n_robots
        spacing = 2.0 * config.robots.target_detection_radius_m
        lkp = np.asarray(config.lkp, dtype=np.float64)
        return [sweep_waypoints(lkp, half, n, spacing, i) for i in range(n)]

    def deployment(self, config: Any, seed: int) -> NDArray[np.float64]:
        """Each robot starts at the first waypoint of its strip (teams dropped at sectors)."""
        return np.array([r[0] for r in self.routes(config)])

    def batched(self, policies: Sequence[Batchable] = ()) -> BatchSweepPolicy:
        """The policy for B searches (``act(view, live) -> (B, n, 2)``, memory in arrays)."""
        return BatchSweepPolicy(name=self.name)


@dataclass
class BatchSweepPolicy:
    """:class:`ParallelSweepPolicy` for B searches: routes (n, W, 2) shared, the next waypoint
    of every robot of every search in one (B, n) array (a robot moves on past every waypoint
    within 0.5 m)."""

    name: str = "sweep"
    observe = False
    _routes: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 2)), repr=False)
    _next: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros((0, 0), dtype=np.int64), repr=False
    )

    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        self._routes = np.stack(ParallelSweepPolicy.routes(config))
        self._next = np.zeros(view.robots_m.shape[:2], dtype=np.int64)

    def act(
        self, view: TeamViewBatch, live: NDArray[np.bool_], obs: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """(B, n, 2) float32 actions (zeros for ended searches)."""
        pos = view.robots_m
        n, w = self._routes.shape[:2]
        robot = np.arange(n)
        nxt = self._next
        for _ in range(w):  # skip the waypoints reached
            goal = self._routes[robot, nxt]
            d = goal - pos
            close = np.sqrt(d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1]) < 0.5
            step = (nxt < w - 1) & close & live[:, None]
            if not step.any():
                break
            nxt = nxt + step
        self._next = nxt
        goals = self._routes[robot, nxt]
        vel = velocity_towards(pos, goals, view.speed_mps, view.dt_s)
        return np.where(live[:, None, None], vel, 0.0).astype(np.float32)
