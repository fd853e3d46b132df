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
  arc planned before moving (`baselines.policies.detours`);
* robots on the two curves nearest a shelter, within ``shelter_radius_m`` of it, go and
  inspect it (the nearest such robot of each curve), then return to their curves (§IV-E).
  A trip once started is finished even if the curves change meanwhile, unless the shelter
  is no longer inside the new 100 % curve (v0.1 recalled every robot at each change while
  the shelter stayed marked inspected, aborting half of the trips).

The policy reads only :class:`~baselines.policies.team.TeamView` (no true target, no undiscovered
obstacles) and emits continuous actions (velocity as a fraction of the maximum speed).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.contract import Batchable, OneSearch
from baselines.policies.basic_motion_batch import BatchBasicMotion
from baselines.policies.motion_kernels import (
    CIRCLE,
    INNER,
    RETURN,
    SHELTER,
    TANGENT,
    circle_tangent_at,
    clockwise_tangent_at,
    inside_polygon,
    nearest_points,
    shelter_pick,
)
from baselines.policies.team import TeamView
from wisar_env._jit import arg
from wisar_env.contours import Curves

__all__ = [
    "CIRCLE",
    "INNER",
    "RETURN",
    "SHELTER",
    "TANGENT",
    "BasicMotionPolicy",
    "nearest_on_polyline",
    "shelter_inspectors",
]


def nearest_on_polyline(
    points_m: NDArray[np.float64], polyline_m: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Nearest point of a closed polyline to each point (:func:`~baselines.policies.motion_kernels.
    nearest_on`).

    Args:
        points_m: (n, 2) query points.
        polyline_m: (M, 2) closed polyline (last point joins the first).

    Returns:
        ``(nearest (n, 2), segment index (n,))``.
    """
    points = arg(np.asarray(points_m, dtype=np.float64).reshape(-1, 2))
    near = np.empty_like(points)
    seg = np.empty(points.shape[0], dtype=np.int64)
    nearest_points(points, arg(polyline_m), near, seg)
    return near, seg


def clockwise_tangent(
    polyline_m: NDArray[np.float64], seg: NDArray[np.int64]
) -> NDArray[np.float64]:
    """(n, 2) unit tangent pointing clockwise at segments ``seg`` of a counter-clockwise polyline.

    Contour polylines run with increasing ray angle, i.e. counter-clockwise about the origin;
    the clockwise direction is against the vertex order.
    """
    poly = arg(polyline_m)
    return np.array([clockwise_tangent_at(poly, int(j)) for j in seg]).reshape(-1, 2)


def circle_tangent_cw(
    points_m: NDArray[np.float64], center_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(n, 2) unit clockwise tangent of the circle about ``center`` through each point."""
    cx, cy = (float(v) for v in center_m)
    out = np.empty((len(points_m), 2))
    for i, (x, y) in enumerate(points_m):
        out[i] = circle_tangent_at(float(x), float(y), cx, cy)
    return out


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

    def batched(self, policies: Sequence[Batchable]) -> BatchBasicMotion:
        """The strategy for one search per policy in ``policies`` (this one first), its
        memory in arrays: the only implementation, which ``reset`` / ``act``
        (:class:`~baselines.contract.OneSearch`) run for the env's one search.

        Raises:
            TypeError: If a policy is not a basic-motion one (their settings drive it).
        """
        mine = [p for p in policies if isinstance(p, BasicMotionPolicy)]
        if len(mine) != len(policies):
            raise TypeError("basic motion batches basic-motion policies only")
        return BatchBasicMotion(mine)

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
    to it, the nearest free robot of that curve, if it is within ``radius_m``
    (:func:`~baselines.policies.motion_kernels.shelter_pick`).

    Args:
        shelter_m: (2,) the shelter.
        polylines_m: (K, M, 2) the curves as closed polylines.
        assign: (n,) each robot's curve (-1: the inner robot).
        free: (n,) robots that may be sent (not already on a shelter trip).
        robots_m: (n, 2) robot positions.
        radius_m: robots farther than this are not sent.
    """
    sent = np.zeros(2, dtype=np.int64)
    count = shelter_pick(
        float(shelter_m[0]), float(shelter_m[1]), arg(polylines_m), arg(assign, np.int64),
        arg(free, np.bool_), arg(robots_m), float(radius_m), sent,
    )  # fmt: skip
    return [int(r) for r in sent[:count]]


def _inside(polyline: NDArray[np.float64], point: NDArray[np.float64]) -> bool:
    """Whether ``point`` (2,) lies inside the closed ``polyline`` (M, 2) (even-odd)."""
    return bool(inside_polygon(arg(polyline), float(point[0]), float(point[1])))
