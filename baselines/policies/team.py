"""What a scripted search team may know, and the policy interface the evaluator drives.

Scripted policies never see the lost person's true state or the obstacles nobody has met yet.
:class:`TeamView` is one search's :func:`wisar_env.core.view.team_view` (the team's knowledge:
time, robot poses, the current prediction, the LKP, known obstacles, shelters and the clues
found).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from baselines.policies.motion_kernels import towards_all
from wisar_env._jit import arg
from wisar_env._moved import moved_names
from wisar_env.contours import Curves, contour_polylines
from wisar_env.core.view import TeamViewBatch, team_view

__all__ = ["Policy", "TeamView", "one_search_view", "velocity_towards"]


@dataclass(frozen=True, slots=True, eq=False)
class TeamView:
    """The search team's knowledge at one decision time.

    Attributes:
        t_s: simulation time (0 at the LKP), s.
        head_start_s: time the search started, s.
        dt_s: decision interval, s.
        speed_mps: robots' maximum speed, m/s.
        target_radius_m: target detection radius, m.
        max_speed_mps: ``V_max`` of the lost-person profile's speed PDF, m/s.
        robots_m: (n, 2) robot positions.
        lkp_m: (2,) original LKP.
        curves: current prediction (its origin is the latest clue, or the LKP).
        prediction_version: increments whenever the curves change.
        known_centers_m: (m, 2) centres of obstacles known to the team.
        known_radii_m: (m,) their radii.
        shelters_m: (s, 2) shelters.
        clues_found_m: (c, 2) clues found so far.
    """

    t_s: float
    head_start_s: float
    dt_s: float
    speed_mps: float
    target_radius_m: float
    max_speed_mps: float
    robots_m: NDArray[np.float64]
    lkp_m: NDArray[np.float64]
    curves: Curves
    prediction_version: int
    known_centers_m: NDArray[np.float64]
    known_radii_m: NDArray[np.float64]
    shelters_m: NDArray[np.float64]
    clues_found_m: NDArray[np.float64]

    @classmethod
    def from_env(cls, env: Any) -> TeamView:
        """Read the team's knowledge from a ``wisar_env`` env (parallel or AEC, any wrapper):
        its search's :func:`~wisar_env.core.view.team_view` (never the person's state)."""
        world = env.unwrapped.world
        return cls.from_batch(team_view(world.params, world.sim), 0)

    @classmethod
    def from_batch(cls, view: Any, b: int) -> TeamView:
        """Search ``b`` of a batched :class:`~wisar_env.core.view.TeamViewBatch`."""
        known = view.known[b]
        return cls(
            t_s=float(view.t_s[b]),
            head_start_s=view.head_start_s,
            dt_s=view.dt_s,
            speed_mps=view.speed_mps,
            target_radius_m=view.target_radius_m,
            max_speed_mps=view.max_speed_mps,
            robots_m=np.array(view.robots_m[b], dtype=np.float64),
            lkp_m=np.array(view.lkp_m, dtype=np.float64),
            curves=view.curves(b),
            prediction_version=int(view.prediction_version[b]),
            known_centers_m=np.array(view.centers_m[known], dtype=np.float64).reshape(-1, 2),
            known_radii_m=np.array(view.radii_m[known], dtype=np.float64),
            shelters_m=np.array(view.shelters_m, dtype=np.float64).reshape(-1, 2),
            clues_found_m=np.array(view.clue_m[b][view.clue_found[b]], dtype=np.float64).reshape(
                -1, 2
            ),
        )

    def polylines(self, n_samples: int = 128) -> NDArray[np.float64]:
        """(K, M, 2) the current contours as closed polylines."""
        return contour_polylines(self.curves, n_samples)


def velocity_towards(
    positions_m: NDArray[np.float64], goals_m: NDArray[np.float64], speed_mps: float, dt_s: float
) -> NDArray[np.float64]:
    """(..., 2) actions (fractions of max speed) reaching each goal in one step if possible
    (the policies' kernel :func:`~baselines.policies.motion_kernels.towards`, row by row)."""
    pos, goals = np.broadcast_arrays(positions_m, goals_m)
    out = np.empty(pos.shape)
    towards_all(arg(pos.reshape(-1, 2)), arg(goals.reshape(-1, 2)), speed_mps * dt_s,
                out.reshape(-1, 2))  # fmt: skip
    return out


class Policy(Protocol):
    """What the evaluator drives: reset once per episode, then act once per env step."""

    name: str

    def deployment(self, config: Any, seed: int) -> NDArray[np.float64] | None:
        """(n, 2) start positions for the episode, or None for the env's own deployment on
        the isoprobability curves. Called before ``env.reset`` (passed as ``robots_m``)."""

    def reset(self, env: Any, seed: int) -> None:
        """Prepare for a new episode of ``env`` (already reset)."""

    def act(
        self, observations: dict[str, NDArray[np.float32]], env: Any
    ) -> dict[str, NDArray[np.float32]]:
        """Actions for every live agent."""


def one_search_view(env: Any) -> TeamViewBatch:
    """The env's search as a one-search :class:`~wisar_env.core.view.TeamViewBatch`."""
    world = env.unwrapped.world
    return team_view(world.params, world.sim)


#: ``baselines.common.OneSearch`` (0.1) is :class:`baselines.contract.OneSearch`.
if not TYPE_CHECKING:  # mypy keeps checking every other name of the module
    __getattr__ = moved_names("baselines.common", {"OneSearch": "baselines.contract"})
