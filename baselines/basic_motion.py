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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.common import OneSearch, TeamView
from wisar_env.contours import Curves, points_in_contours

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


def _search0(name: str, doc: str) -> Any:
    """A read-only view of the team's array ``name`` for its one search."""
    return property(lambda self: getattr(self._team, name)[0], doc=doc)


@dataclass
class BasicMotionPolicy(OneSearch):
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

    # -- hooks -------------------------------------------------------------------------------
    def curves_for(self, view: TeamView) -> Curves:
        """The curves the team searches along (the prediction; overridden by §V-B's baseline)."""
        return view.curves

    # -- policy interface -------------------------------------------------------------------
    def deployment(self, config: Any, seed: int) -> NDArray[np.float64] | None:
        """None: start where the env deploys, spread over the curves (§IV-A)."""
        return None

    def batched(self, policies: Sequence[BasicMotionPolicy]) -> Any:
        """The strategy for one search per policy in ``policies`` (this one first), its
        memory in arrays: the only implementation, which ``reset`` / ``act``
        (:class:`~baselines.common.OneSearch`) run for the env's one search."""
        from baselines.basic_motion_batch import BatchBasicMotion

        return BatchBasicMotion(policies)

    def _prepare(self, view: TeamView, seed: int) -> None:
        """Per-episode set-up for subclasses (e.g. drawing random circles)."""

    # -- the team's memory (search 0 of the batch; read-only) --------------------------------
    _assign = _search0("_assign", "(n,) each robot's curve (-1: the inner robot).")
    _mode = _search0("_mode", "(n,) each robot's mode (RETURN, TANGENT, CIRCLE, SHELTER, INNER).")
    _goal = _search0("_goal", "(n, 2) each robot's goal (in RETURN and SHELTER modes).")
    _poly = _search0("_poly", "(K, M, 2) the searched curves as polylines.")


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
