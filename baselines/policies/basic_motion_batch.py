"""The basic motion strategy (and its non-probabilistic variant) for ``B`` searches at once.

:class:`BatchBasicMotion` is the strategy of :mod:`baselines.policies.basic_motion` (see its module
docstring for the rules, detours and shelter trips), its only implementation:
:class:`~baselines.policies.basic_motion.BasicMotionPolicy` holds the settings and the hooks
(``curves_for`` / ``_prepare``: the non-probabilistic variant's random circles) and runs this
class for its one search. The memory is in arrays: curve assignments, modes, goals,
inner-spiral radii, shelter trips and inspection times are (B, n) / (B, s) arrays, detour
routes a (B, n, R, 2) waypoint buffer (R: the longest route round the scenario's largest
obstacle) with a head pointer. A decision is one compiled kernel call
(:func:`baselines.policies.motion_kernels.act_step`: every robot's velocity, mode change and
detour), after one (:func:`~baselines.policies.motion_kernels.new_curves`) for the searches
whose curves changed
(recalls, the way back to the curves, shelter dispatch), whose new polylines come from the
policy's ``curves_for`` hook in Python. A search's actions do not depend on the other
searches of its batch (tested through :func:`baselines.evaluation.batch.run_batch` against one env
per episode), and the 500-episode grids came out as the first version's scalar code gave them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from baselines.policies.motion_kernels import (
    INNER,
    RETURN,
    act_step,
    arc_route_capacity,
    new_curves,
)
from baselines.policies.team import TeamView
from wisar_env._jit import arg
from wisar_env.config import EnvConfig
from wisar_env.contours import Curves, contour_polylines
from wisar_env.core.view import TeamViewBatch
from wisar_env.deployment import allocate_robots

__all__ = ["BatchBasicMotion", "MotionSettings"]


class MotionSettings(Protocol):
    """What :class:`BatchBasicMotion` reads of one search's scalar policy: the settings and the
    two hooks of :class:`~baselines.policies.basic_motion.BasicMotionPolicy` (see its
    attributes)."""

    name: str
    shelter_radius_m: float
    shelter_revisit_s: float
    inner_fraction: float
    clearance_m: float
    n_polyline: int
    follow_curve: bool

    def curves_for(self, view: TeamView) -> Curves:
        """The curves the search goes along."""
        ...

    def _prepare(self, view: TeamView, seed: int) -> None:
        """Per-episode set-up (e.g. the non-probabilistic variant's random circles)."""
        ...


class BatchBasicMotion:
    """Basic motion for B searches (``start`` / ``act``; see the module docstring).

    Args:
        scalar: One scalar policy per search (its settings, and its ``curves_for`` /
            ``_prepare`` hooks: the non-probabilistic variant's random circles).
    """

    observe = False

    def __init__(self, scalar: Sequence[MotionSettings]) -> None:
        self.scalar = list(scalar)
        self.settings = self.scalar[0]  # the strategy's settings (the same for every search)
        self.name = self.settings.name

    # ------------------------------------------------------------------ set-up
    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        """Prepare every search's episode: the curve allocation, modes and memories."""
        if config.robots.action_type != "continuous":
            raise ValueError("BasicMotionPolicy needs action_type='continuous'")
        b, n = view.robots_m.shape[:2]
        k = view.arc_m.shape[2]
        self._centers = arg(np.asarray(view.centers_m, dtype=np.float64).reshape(-1, 2))
        self._radii = arg(np.asarray(view.radii_m, dtype=np.float64).reshape(-1))
        self._shelters = arg(np.asarray(view.shelters_m, dtype=np.float64).reshape(-1, 2))
        if not self.settings.clearance_m > 0.0:
            raise ValueError(f"clearance_m={self.settings.clearance_m!r} must be > 0")
        width = 1 + arc_route_capacity(self._radii, self.settings.clearance_m)
        self._assign = np.zeros((b, n), dtype=np.int64)
        self._mode = np.zeros((b, n), dtype=np.int64)
        self._goal = np.zeros((b, n, 2))
        self._route = np.zeros((b, n, width, 2))
        self._route_len = np.zeros((b, n), dtype=np.int64)
        self._route_at = np.zeros((b, n), dtype=np.int64)
        self._version = np.full(b, -1, dtype=np.int64)
        self._poly = np.zeros((b, k, self.settings.n_polyline, 2))
        self._origin = np.zeros((b, 2))
        self._inspected = np.full((b, self._shelters.shape[0]), -np.inf)
        self._shelter_of = np.full((b, n), -1, dtype=np.int64)
        self._n_known = np.zeros(b, dtype=np.int64)
        self._inner_r = np.zeros((b, n))
        self.restart(view, seeds, np.arange(b))

    def restart(self, view: Any, seeds: Sequence[int], rows: NDArray[np.integer[Any]]) -> None:
        """Start new episodes in the searches ``rows`` (after :meth:`start`; a training env's
        auto-reset), one seed each, leaving the other searches' memories as they are."""
        for i, seed in zip(map(int, rows), seeds, strict=True):
            tv = TeamView.from_batch(view, i)
            pol = self.scalar[i]
            pol._prepare(tv, seed)
            curves = pol.curves_for(tv)
            self._assign[i] = allocate_robots(self._assign.shape[1], curves.arc_m.mean(axis=0))
        self._mode[rows] = np.where(self._assign[rows] >= 0, RETURN, INNER)
        self._goal[rows] = view.robots_m[rows]
        self._route_len[rows] = 0
        self._route_at[rows] = 0
        self._version[rows] = -1
        self._inspected[rows] = -np.inf
        self._shelter_of[rows] = -1
        self._n_known[rows] = np.asarray(view.known, dtype=bool)[rows].sum(axis=1)
        self._inner_r[rows] = view.target_radius_m

    # ------------------------------------------------------------------ acting
    def act(
        self, view: TeamViewBatch, live: NDArray[np.bool_], obs: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """(B, n, 2) float32 actions (zeros for the searches that have ended)."""
        st = self.settings
        live = arg(live, np.bool_)
        robots = arg(view.robots_m)
        rows = np.flatnonzero(live)
        changed = rows[view.prediction_version[rows] != self._version[rows]]
        if changed.size:
            for b in changed:
                self._new_polylines(view, int(b))
            new_curves(
                arg(changed, np.int64), robots, arg(view.t_s), self._poly, self._assign,
                self._mode, self._goal, self._shelter_of, self._inspected, self._shelters,
                float(st.shelter_radius_m), float(st.shelter_revisit_s),
            )  # fmt: skip
        out = np.zeros(robots.shape, dtype=np.float32)
        act_step(
            live, robots, self._mode, self._goal, self._assign, self._poly, self._origin,
            self._inner_r, self._shelter_of, arg(view.known, np.bool_), self._n_known,
            self._centers, self._radii, self._route, self._route_len, self._route_at,
            float(view.speed_mps * view.dt_s), float(view.target_radius_m),
            float(st.inner_fraction), float(st.clearance_m), bool(st.follow_curve), out,
        )  # fmt: skip
        return out

    def _new_polylines(self, view: Any, b: int) -> None:
        """Search ``b``'s curves changed: its polylines and origin from the policy's
        ``curves_for`` hook (the non-probabilistic variant's circles)."""
        tv = TeamView.from_batch(view, b)
        curves = self.scalar[b].curves_for(tv)
        self._version[b] = tv.prediction_version
        self._poly[b] = contour_polylines(curves, self.settings.n_polyline)
        self._origin[b] = curves.origin_m
