"""The basic motion strategy of [M11] §IV as a scripted team policy.

Each robot owns one isoprobability curve (allocated in proportion to the curves' distances
from the LKP, `wisar_env.deployment.allocate_robots`, the same allocation the env deploys
with; a team smaller than the number of curves searches fewer curves, so that every curve it
searches has a robot); one extra robot stays inside the innermost curve searched. Per
decision interval (the heading period, 30 s in [M11]) a robot

1. after every change of the curves (a propagation or a clue relocation) returns to its curve
   by the shortest path (nearest point of the curve);
2. once there, moves along the curve's clockwise tangent for one heading period;
3. from then on moves, each period, along the clockwise tangent of the circle about the current
   LKP through its position (Fig. 8);

with detours layered on top:

* an obstacle on the course (known a priori, or met and thereby made known) is rounded on the
  shorter side from where the course enters it to where the extended course emerges, the whole
  arc planned before moving (`baselines.detours`);
* robots on the two curves nearest a shelter, within ``shelter_radius_m`` of it, go and
  inspect it (the nearest such robot of each curve), then return to their curves (§IV-E).
  A trip once started is finished even if the curves change meanwhile, unless the shelter
  is no longer inside the new 100 % curve (v0.1 recalled every robot at each change while
  the shelter stayed marked inspected, aborting half of the trips).

The policy reads only :class:`~baselines.common.TeamView` (no true target, no undiscovered
obstacles) and emits continuous actions (velocity as a fraction of the maximum speed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.common import TeamView, velocity_towards
from baselines.detours import arc_waypoints
from wisar_env.contours import Curves, contour_polylines, points_in_contours
from wisar_env.deployment import allocate_robots
from wisar_env.geometry import circle_entry

__all__ = ["BasicMotionPolicy", "nearest_on_polyline", "shelter_inspectors"]

RETURN, TANGENT, CIRCLE, SHELTER, INNER = range(5)


def nearest_on_polyline(
    points_m: NDArray[np.float64], polyline_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Nearest point of a closed polyline to each point.

    Args:
        points_m: (n, 2) query points.
        polyline_m: (M, 2) closed polyline (last point joins the first).

    Returns:
        ``(nearest (n, 2), segment index (n,))``.
    """
    a = polyline_m
    e = np.roll(polyline_m, -1, axis=0) - a  # (M, 2)
    rel = points_m[:, None, :] - a[None]  # (n, M, 2)
    t = np.clip((rel * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-12), 0.0, 1.0)
    proj = a[None] + t[..., None] * e[None]
    d2 = ((points_m[:, None, :] - proj) ** 2).sum(-1)
    idx = np.argmin(d2, axis=1)
    return proj[np.arange(points_m.shape[0]), idx], idx


def clockwise_tangent(
    polyline_m: NDArray[np.float64], seg: NDArray[np.int64]
) -> NDArray[np.float64]:
    """(n, 2) unit tangent pointing clockwise at segments ``seg`` of a counter-clockwise polyline.

    Contour polylines run with increasing ray angle, i.e. counter-clockwise about the origin;
    the clockwise direction is against the vertex order.
    """
    e = polyline_m[seg] - polyline_m[(seg + 1) % polyline_m.shape[0]]
    return e / np.maximum(np.linalg.norm(e, axis=-1, keepdims=True), 1e-12)


def circle_tangent_cw(
    points_m: NDArray[np.float64], center_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(n, 2) unit clockwise tangent of the circle about ``center`` through each point."""
    r = points_m - center_m
    t = np.stack([r[:, 1], -r[:, 0]], axis=-1)
    return t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-12)


@dataclass
class BasicMotionPolicy:
    """[M11] §IV's basic motion strategy with obstacle and shelter detours.

    Attributes:
        shelter_radius_m: robots farther than this from a shelter are not sent to it.
        shelter_revisit_s: a shelter is inspected again after this long.
        inner_fraction: the inner robot sweeps out to this fraction of the innermost curve's
            mean radius.
        clearance_m: distance kept from obstacle boundaries on a detour.
        n_polyline: samples per contour polyline used for the geometry.
        follow_curve: keep following the curve's clockwise tangent instead of switching to
            circles about the LKP after one heading period (a variant, not [M11]'s Fig. 8:
            it makes the search depend on the curves' shape, see the Table II study).
    """

    shelter_radius_m: float = 500.0
    shelter_revisit_s: float = 1800.0
    inner_fraction: float = 0.9
    clearance_m: float = 2.0
    n_polyline: int = 128
    follow_curve: bool = False
    name: str = "basic_motion"
    _assign: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False
    )
    _mode: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False
    )
    _goal: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    _route: list[list[NDArray[np.float64]]] = field(default_factory=list, repr=False)
    _version: int = -1
    _poly: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0, 2)), repr=False)
    _inspected: dict[int, float] = field(default_factory=dict, repr=False)
    _shelter_of: NDArray[np.int64] = field(
        default_factory=lambda: np.zeros(0, dtype=np.int64), repr=False
    )
    _n_known: int = 0
    _inner_r: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0), repr=False)

    # -- hooks -------------------------------------------------------------------------------
    def curves_for(self, view: TeamView) -> Curves:
        """The curves the team searches along (the prediction; overridden by §V-B's baseline)."""
        return view.curves

    # -- policy interface -------------------------------------------------------------------
    def deployment(self, config: Any, seed: int) -> NDArray[np.float64] | None:
        """None: start where the env deploys, spread over the curves (§IV-A)."""
        return None

    def reset(self, env: Any, seed: int) -> None:
        self.start(TeamView.from_env(env), env.unwrapped.config, seed)

    def start(self, view: TeamView, config: Any, seed: int) -> None:
        """Prepare for a new episode from the team's first view (no env needed)."""
        if config.robots.action_type != "continuous":
            raise ValueError("BasicMotionPolicy needs action_type='continuous'")
        self._prepare(view, seed)
        curves = self.curves_for(view)
        distances = curves.arc_m.mean(axis=0)
        n = view.robots_m.shape[0]
        self._assign = np.asarray(allocate_robots(n, distances), dtype=np.int64)
        self._mode = np.where(self._assign >= 0, RETURN, INNER).astype(np.int64)
        self._goal = view.robots_m.copy()
        self._route = [[] for _ in range(n)]
        self._version = -1
        self._inspected = {}
        self._shelter_of = np.full(n, -1, dtype=np.int64)
        self._n_known = view.known_radii_m.shape[0]
        self._inner_r = np.full(int((self._assign < 0).sum()), view.target_radius_m)

    def batched(self, policies: Sequence[BasicMotionPolicy]) -> Any:
        """The batched version over ``policies`` (one per search, this one first)."""
        from baselines.basic_motion_batch import BatchBasicMotion

        return BatchBasicMotion(policies)

    def _prepare(self, view: TeamView, seed: int) -> None:
        """Per-episode set-up for subclasses (e.g. drawing random circles)."""

    def act(self, observations: dict[str, Any], env: Any) -> dict[str, NDArray[np.float32]]:
        view = TeamView.from_env(env)
        vel = self.velocities(view)
        agents = list(env.unwrapped.possible_agents)
        live = set(observations)
        return {a: vel[i].astype(np.float32) for i, a in enumerate(agents) if a in live}

    # -- the strategy ------------------------------------------------------------------------
    def velocities(self, view: TeamView) -> NDArray[np.float64]:
        """(n, 2) actions for all robots at this decision time."""
        curves = self.curves_for(view)
        pos = view.robots_m
        step = view.speed_mps * view.dt_s
        if view.prediction_version != self._version:
            self._on_new_curves(view, curves)
        if view.known_radii_m.shape[0] != self._n_known:  # an obstacle was discovered
            self._n_known = view.known_radii_m.shape[0]
            for route in self._route:
                route.clear()
        vel = np.zeros_like(pos)
        origin = curves.origin_m
        on_curve = self._assign >= 0
        # Positions on each robot's own curve.
        near = pos.copy()
        seg = np.zeros(pos.shape[0], dtype=np.int64)
        tangent = np.zeros_like(pos)
        for k in np.unique(self._assign[on_curve]):
            idx = np.flatnonzero(self._assign == k)
            near[idx], seg[idx] = nearest_on_polyline(pos[idx], self._poly[k])
            tangent[idx] = clockwise_tangent(self._poly[k], seg[idx])
        circle = circle_tangent_cw(pos, origin)

        m = self._mode
        vel[m == CIRCLE] = circle[m == CIRCLE]
        vel[m == TANGENT] = tangent[m == TANGENT]
        goto = (m == RETURN) | (m == SHELTER)
        vel[goto] = velocity_towards(pos[goto], self._goal[goto], view.speed_mps, view.dt_s)
        inner = m == INNER
        if inner.any():
            vel[inner] = self._inner_velocity(pos[inner], origin, view)

        # Mode transitions that take effect from the next decision on.
        arrived = np.linalg.norm(self._goal - pos, axis=-1) <= step
        self._mode = np.where((m == RETURN) & arrived, TANGENT, self._mode)
        if not self.follow_curve:
            self._mode = np.where(m == TANGENT, CIRCLE, self._mode)
        back = (m == SHELTER) & arrived
        if back.any():
            self._mode[back] = RETURN
            self._goal[back] = near[back]
            self._shelter_of[back] = -1
        return self._detour(view, pos, vel)

    def _on_new_curves(self, view: TeamView, curves: Curves) -> None:
        self._version = view.prediction_version
        self._poly = contour_polylines(curves, self.n_polyline)
        pos = view.robots_m
        # Robots on a shelter trip keep going while the shelter is inside the new 100 % curve;
        # everyone else returns to their curve (§IV-D).
        trip = self._shelter_of >= 0
        for r in np.flatnonzero(trip):
            s_idx = int(self._shelter_of[r])
            if not _inside(self._poly[-1], view.shelters_m[s_idx]):
                trip[r] = False
                self._shelter_of[r] = -1
                self._inspected.pop(s_idx, None)  # not inspected after all
        for k in np.unique(self._assign[self._assign >= 0]):
            idx = np.flatnonzero((self._assign == k) & ~trip)
            self._goal[idx] = nearest_on_polyline(pos[idx], self._poly[k])[0]
        self._mode = np.where(trip, SHELTER, np.where(self._assign >= 0, RETURN, INNER)).astype(
            np.int64
        )
        self._send_to_shelters(view)

    def _send_to_shelters(self, view: TeamView) -> None:
        if view.shelters_m.shape[0] == 0:
            return
        pos = view.robots_m
        outer = self._poly[-1]
        for s_idx, shelter in enumerate(view.shelters_m):
            if view.t_s - self._inspected.get(s_idx, -math.inf) < self.shelter_revisit_s:
                continue
            if not _inside(outer, shelter):
                continue
            sent = False
            for r in shelter_inspectors(
                shelter, self._poly, self._assign, self._mode != SHELTER, pos,
                self.shelter_radius_m,
            ):  # fmt: skip
                self._mode[r] = SHELTER
                self._goal[r] = shelter
                self._shelter_of[r] = s_idx
                sent = True
            if sent:
                self._inspected[s_idx] = view.t_s

    def _inner_velocity(
        self,
        pos: NDArray[np.float64],
        origin: NDArray[np.float64],
        view: TeamView,
    ) -> NDArray[np.float64]:
        """Sweep the inside of the innermost curve in a clockwise spiral about the LKP.

        The spiral's radius grows by two detection radii per lap, from one detection radius up
        to ``inner_fraction`` of the innermost curve's mean radius, then starts again. Each
        step aims at the next spiral point at most 60 deg further round, so the chords stay
        close to the spiral even on small circles.
        """
        step = view.speed_mps * view.dt_s
        innermost = self._poly[int(self._assign[self._assign >= 0].min())]
        r_max = self.inner_fraction * float(np.linalg.norm(innermost - origin, axis=-1).mean())
        r_min = view.target_radius_m
        rel = pos - origin
        phi = np.arctan2(rel[:, 1], rel[:, 0])
        dphi = np.minimum(np.pi / 3.0, step / np.maximum(self._inner_r, r_min))
        nxt = self._inner_r + 2.0 * r_min * dphi / (2.0 * np.pi)
        nxt = np.where(nxt > max(r_max, r_min), r_min, nxt)
        goal = origin + nxt[:, None] * np.stack([np.cos(phi - dphi), np.sin(phi - dphi)], axis=-1)
        self._inner_r = nxt
        return velocity_towards(pos, goal, view.speed_mps, view.dt_s)

    def _detour(
        self, view: TeamView, pos: NDArray[np.float64], vel: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """Replace courses that would enter a known obstacle by a planned boundary route."""
        if view.known_radii_m.shape[0] == 0:
            return vel
        step = view.speed_mps * view.dt_s
        centers, radii = view.known_centers_m, view.known_radii_m
        tau, hit = circle_entry(pos, vel * step, centers, radii)
        for i in range(pos.shape[0]):
            route = self._route[i]
            while route and np.linalg.norm(route[0] - pos[i]) < 0.5:
                route.pop(0)
            if not route:
                if not np.isfinite(tau[i]):
                    continue
                c, r = centers[hit[i]], radii[hit[i]]
                entry = pos[i] + tau[i] * step * vel[i]
                out = entry - c
                start = c + out * (r + self.clearance_m) / max(float(np.linalg.norm(out)), 1e-9)
                route.append(start)
                route.extend(arc_waypoints(c, r, start, vel[i], clearance_m=self.clearance_m))
            vel[i] = velocity_towards(pos[i][None], route[0][None], view.speed_mps, view.dt_s)[0]
        return vel


def shelter_inspectors(
    shelter_m: NDArray[np.float64],
    polylines_m: NDArray[np.float64],
    assign: NDArray[np.int64],
    free: NDArray[np.bool_],
    robots_m: NDArray[np.float64],
    radius_m: float,
) -> list[int]:
    """Robots sent to inspect a shelter (§IV-E of [M11]): on each of the two curves nearest
    to it, the nearest free robot of that curve, if it is within ``radius_m``.

    Args:
        shelter_m: (2,) the shelter.
        polylines_m: (K, M, 2) the curves as closed polylines.
        assign: (n,) each robot's curve (-1: the inner robot).
        free: (n,) robots that may be sent (not already on a shelter trip).
        robots_m: (n, 2) robot positions.
        radius_m: robots farther than this are not sent.
    """
    gaps = [float(np.linalg.norm(nearest_on_polyline(shelter_m[None], p)[0] - shelter_m))
            for p in polylines_m]  # fmt: skip
    sent = []
    for k in np.argsort(np.array(gaps))[:2]:
        cand = np.flatnonzero((assign == k) & free)
        if cand.size == 0:
            continue
        dist = np.linalg.norm(robots_m[cand] - shelter_m, axis=-1)
        if dist.min() <= radius_m:
            sent.append(int(cand[np.argmin(dist)]))
    return sent


def _inside(polyline: NDArray[np.float64], point: NDArray[np.float64]) -> bool:
    return bool(points_in_contours(polyline[None], point[None])[0, 0])
