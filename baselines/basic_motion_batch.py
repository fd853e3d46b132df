"""The basic motion strategy (and its non-probabilistic variant) for ``B`` searches at once.

:class:`BatchBasicMotion` is the strategy of :mod:`baselines.basic_motion` (see its module
docstring for the rules, detours and shelter trips), its only implementation:
:class:`~baselines.basic_motion.BasicMotionPolicy` holds the settings and the hooks
(``curves_for`` / ``_prepare``: the non-probabilistic variant's random circles) and runs this
class for its one search. The memory is in arrays: curve assignments, modes, goals,
inner-spiral radii, shelter trips and inspection times are (B, n) / (B, s) arrays, detour
routes a (B, n, R, 2) waypoint buffer with a head pointer. The per-step work (nearest points
on the robots' curves, tangents, modes, the inner spiral) is one array computation for all
searches; the work done at a change of the curves (new polylines, recalls, shelter dispatch)
and the planning of a detour are per search, as they are rare. A search's actions do not
depend on the other searches of its batch (tested through :func:`baselines.batch.run_batch`
against one env per episode), and the 500-episode grids came out as the first version's
scalar code gave them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.basic_motion import (
    CIRCLE,
    INNER,
    RETURN,
    SHELTER,
    TANGENT,
    BasicMotionPolicy,
    _inside,
    nearest_on_polyline,
    shelter_inspectors,
)
from baselines.common import TeamView, velocity_towards
from baselines.detours import arc_waypoints
from wisar_env.contours import contour_polylines
from wisar_env.deployment import allocate_robots
from wisar_env.geometry import circle_entry

__all__ = ["BatchBasicMotion"]

F64 = NDArray[np.float64]


def _nearest_batched(points: F64, polylines: F64) -> tuple[F64, NDArray[np.int64]]:
    """:func:`~baselines.basic_motion.nearest_on_polyline` for E points, each on its own
    polyline (E, M, 2); element by element the same arithmetic."""
    a = polylines
    e = np.roll(polylines, -1, axis=1) - a
    rel = points[:, None, :] - a
    t = np.clip((rel * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-12), 0.0, 1.0)
    proj = a + t[..., None] * e
    d2 = ((points[:, None, :] - proj) ** 2).sum(-1)
    idx = np.argmin(d2, axis=1)
    return proj[np.arange(points.shape[0]), idx], idx


class BatchBasicMotion:
    """Basic motion for B searches (``start`` / ``act``; see the module docstring).

    Args:
        scalar: One scalar policy per search (its settings, and its ``curves_for`` /
            ``_prepare`` hooks: the non-probabilistic variant's random circles).
    """

    def __init__(self, scalar: Sequence[BasicMotionPolicy]) -> None:
        self.scalar = list(scalar)
        self.settings = self.scalar[0]  # the strategy's settings (the same for every search)
        self.name = self.settings.name

    # ------------------------------------------------------------------ set-up
    def start(self, view: Any, config: Any, seeds: Sequence[int]) -> None:
        """Prepare every search's episode: the curve allocation, modes and memories."""
        if config.robots.action_type != "continuous":
            raise ValueError("BasicMotionPolicy needs action_type='continuous'")
        b, n = view.robots_m.shape[:2]
        k = view.arc_m.shape[2]
        self._assign = np.zeros((b, n), dtype=np.int64)
        for i, (pol, seed) in enumerate(zip(self.scalar, seeds, strict=True)):
            tv = TeamView.from_batch(view, i)
            pol._prepare(tv, seed)
            curves = pol.curves_for(tv)
            self._assign[i] = allocate_robots(n, curves.arc_m.mean(axis=0))
        self._mode = np.where(self._assign >= 0, RETURN, INNER).astype(np.int64)
        self._goal = np.array(view.robots_m, dtype=np.float64)
        self._route = np.zeros((b, n, 4, 2))
        self._route_len = np.zeros((b, n), dtype=np.int64)
        self._route_at = np.zeros((b, n), dtype=np.int64)
        self._version = np.full(b, -1, dtype=np.int64)
        self._poly = np.zeros((b, k, self.settings.n_polyline, 2))
        self._origin = np.zeros((b, 2))
        self._inspected = np.full((b, view.shelters_m.shape[0]), -math.inf)
        self._shelter_of = np.full((b, n), -1, dtype=np.int64)
        self._n_known = view.known.sum(axis=1)
        self._inner_r = np.full((b, n), view.target_radius_m)

    # ------------------------------------------------------------------ acting
    def act(self, view: Any, live: NDArray[np.bool_]) -> NDArray[np.float32]:
        """(B, n, 2) float32 actions (zeros for the searches that have ended)."""
        pos = view.robots_m
        step = view.speed_mps * view.dt_s
        rows = np.flatnonzero(live)
        for b in rows[view.prediction_version[rows] != self._version[rows]]:
            self._on_new_curves(view, int(b))
        n_known = view.known.sum(axis=1)
        cleared = live & (n_known != self._n_known)
        self._n_known = np.where(live, n_known, self._n_known)
        self._route_len[cleared] = 0
        self._route_at[cleared] = 0
        vel = np.zeros_like(pos)
        on_curve = self._assign >= 0
        # nearest points of each robot's own curve, and their clockwise tangents
        bi, ri = np.nonzero(on_curve & live[:, None])
        near = pos.copy()
        tangent = np.zeros_like(pos)
        if bi.size:
            poly = self._poly[bi, self._assign[bi, ri]]  # (E, M, 2)
            near[bi, ri], seg = _nearest_batched(pos[bi, ri], poly)
            m = poly.shape[1]
            e = poly[np.arange(bi.size), seg] - poly[np.arange(bi.size), (seg + 1) % m]
            tangent[bi, ri] = e / np.maximum(np.linalg.norm(e, axis=-1, keepdims=True), 1e-12)
        r = pos - self._origin[:, None, :]
        t = np.stack([r[..., 1], -r[..., 0]], axis=-1)
        circle = t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)
        mode = self._mode
        sel = live[:, None]
        vel = np.where(((mode == CIRCLE) & sel)[..., None], circle, vel)
        vel = np.where(((mode == TANGENT) & sel)[..., None], tangent, vel)
        goto = ((mode == RETURN) | (mode == SHELTER)) & sel
        if goto.any():
            vel[goto] = velocity_towards(pos[goto], self._goal[goto], view.speed_mps, view.dt_s)
        inner = (mode == INNER) & sel
        if inner.any():
            self._inner_velocity(view, inner, vel)
        # mode transitions that take effect from the next decision on
        arrived = np.linalg.norm(self._goal - pos, axis=-1) <= step
        new_mode = np.where((mode == RETURN) & arrived & sel, TANGENT, mode)
        if not self.settings.follow_curve:
            new_mode = np.where((mode == TANGENT) & sel, CIRCLE, new_mode)
        back = (mode == SHELTER) & arrived & sel
        new_mode[back] = RETURN
        self._goal[back] = near[back]
        self._shelter_of[back] = -1
        self._mode = new_mode
        self._detour(view, rows, vel)
        return np.where(sel[..., None], vel, 0.0).astype(np.float32)

    def _inner_velocity(self, view: Any, inner: NDArray[np.bool_], vel: F64) -> None:
        """The inner robots' clockwise spiral about the curves' origin: the radius grows by
        two detection radii per lap, from one detection radius up to ``inner_fraction`` of the
        innermost curve's mean radius, then starts again; each step aims at the next spiral
        point at most 60 deg further round."""
        step = view.speed_mps * view.dt_s
        r_min = view.target_radius_m
        rows = np.flatnonzero(inner.any(axis=1))
        assign = np.where(self._assign >= 0, self._assign, np.iinfo(np.int64).max)
        first = assign[rows].min(axis=1)
        innermost = self._poly[rows, first]  # (G, M, 2)
        origin = self._origin[rows]
        radius = np.linalg.norm(innermost - origin[:, None], axis=-1).mean(axis=-1)
        r_max = self.settings.inner_fraction * radius
        lim = np.maximum(r_max, r_min)
        bi, ri = np.nonzero(inner)
        g_of = np.searchsorted(rows, bi)
        pos = view.robots_m[bi, ri]
        rel = pos - origin[g_of]
        phi = np.arctan2(rel[:, 1], rel[:, 0])
        cur = self._inner_r[bi, ri]
        dphi = np.minimum(np.pi / 3.0, step / np.maximum(cur, r_min))
        nxt = cur + 2.0 * r_min * dphi / (2.0 * np.pi)
        nxt = np.where(nxt > lim[g_of], r_min, nxt)
        goal = origin[g_of] + nxt[:, None] * np.stack(
            [np.cos(phi - dphi), np.sin(phi - dphi)], axis=-1
        )
        self._inner_r[bi, ri] = nxt
        vel[bi, ri] = velocity_towards(pos, goal, view.speed_mps, view.dt_s)

    # ------------------------------------------------------------------ per search
    def _on_new_curves(self, view: Any, b: int) -> None:
        tv = TeamView.from_batch(view, b)
        curves = self.scalar[b].curves_for(tv)
        self._version[b] = tv.prediction_version
        poly = contour_polylines(curves, self.settings.n_polyline)
        self._poly[b] = poly
        self._origin[b] = curves.origin_m
        pos = tv.robots_m
        assign = self._assign[b]
        trip = self._shelter_of[b] >= 0
        for r in np.flatnonzero(trip):
            s_idx = int(self._shelter_of[b, r])
            if not _inside(poly[-1], tv.shelters_m[s_idx]):
                trip[r] = False
                self._shelter_of[b, r] = -1
                self._inspected[b, s_idx] = -math.inf  # not inspected after all
        for k in np.unique(assign[assign >= 0]):
            idx = np.flatnonzero((assign == k) & ~trip)
            self._goal[b, idx] = nearest_on_polyline(pos[idx], poly[k])[0]
        self._mode[b] = np.where(trip, SHELTER, np.where(assign >= 0, RETURN, INNER))
        self._send_to_shelters(tv, b)

    def _send_to_shelters(self, tv: TeamView, b: int) -> None:
        if tv.shelters_m.shape[0] == 0:
            return
        pos = tv.robots_m
        poly = self._poly[b]
        for s_idx, shelter in enumerate(tv.shelters_m):
            if tv.t_s - self._inspected[b, s_idx] < self.settings.shelter_revisit_s:
                continue
            if not _inside(poly[-1], shelter):
                continue
            sent = False
            for r in shelter_inspectors(
                shelter, poly, self._assign[b], self._mode[b] != SHELTER, pos,
                self.settings.shelter_radius_m,
            ):  # fmt: skip
                self._mode[b, r] = SHELTER
                self._goal[b, r] = shelter
                self._shelter_of[b, r] = s_idx
                sent = True
            if sent:
                self._inspected[b, s_idx] = tv.t_s

    def _detour(self, view: Any, rows: NDArray[np.intp], vel: F64) -> None:
        """Courses into a known obstacle follow a planned boundary route (per search)."""
        step = view.speed_mps * view.dt_s
        for b in rows:
            known = view.known[b]
            if not known.any():
                continue
            centers, radii = view.centers_m[known], view.radii_m[known]
            pos = view.robots_m[b]
            tau, hit = circle_entry(pos, vel[b] * step, centers, radii)
            busy = self._route_at[b] < self._route_len[b]
            for i in np.flatnonzero(busy | np.isfinite(tau)):
                at, length = int(self._route_at[b, i]), int(self._route_len[b, i])
                route = self._route[b, i]
                while at < length and np.linalg.norm(route[at] - pos[i]) < 0.5:
                    at += 1
                if at >= length:
                    at = length = 0
                    if not np.isfinite(tau[i]):
                        self._route_at[b, i] = self._route_len[b, i] = 0
                        continue
                    c, r = centers[hit[i]], radii[hit[i]]
                    entry = pos[i] + tau[i] * step * vel[b, i]
                    out = entry - c
                    gap = self.settings.clearance_m
                    start = c + out * (r + gap) / max(float(np.linalg.norm(out)), 1e-9)
                    way = arc_waypoints(c, r, start, vel[b, i], clearance_m=gap)
                    pts = np.concatenate([start[None], way])
                    self._ensure(pts.shape[0])
                    route = self._route[b, i]
                    route[: pts.shape[0]] = pts
                    length = pts.shape[0]
                self._route_at[b, i], self._route_len[b, i] = at, length
                vel[b, i] = velocity_towards(
                    pos[i][None], route[at][None], view.speed_mps, view.dt_s
                )[0]

    def _ensure(self, size: int) -> None:
        """Grow the route buffer to hold ``size`` waypoints."""
        if size > self._route.shape[2]:
            grown = np.zeros((*self._route.shape[:2], size, 2))
            grown[:, :, : self._route.shape[2]] = self._route
            self._route = grown
