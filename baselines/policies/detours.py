"""Obstacle detours of the basic motion strategy ([M11] §IV-C), as pure geometry.

A robot whose straight course meets a circular obstacle goes round its boundary from where the
course enters the circle to where the extended course emerges on the far side, then carries
on. For an obstacle known a priori the side is the shorter one and the whole detour is planned
before the robot reaches the obstacle; for an obstacle discovered on contact the emergence
point is found by extrapolating the course through the circle, and the boundary is traced from
the contact point to it.

The route is returned as waypoints on a circle slightly larger than the obstacle, spaced so
that the straight chords between consecutive waypoints never cut into the obstacle. Where a
course first enters a circle is :func:`wisar_env.geometry.circle_entry`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.policies.motion_kernels import arc_route, arc_route_capacity

__all__ = ["arc_waypoints"]


_SIDES = {"shorter": 0, "cw": -1, "ccw": 1}


def arc_waypoints(
    center_m: ArrayLike,
    radius_m: float,
    start_m: ArrayLike,
    heading: ArrayLike,
    *,
    clearance_m: float = 2.0,
    side: str = "shorter",
) -> NDArray[np.float64]:
    """Waypoints round a circle from near ``start`` to where the course emerges.

    The course is the line through ``start`` along ``heading``; its far intersection with the
    circle is the emergence point (where the line misses the circle, the point of the line
    nearest the centre). Waypoints lie on the circle grown by ``clearance_m``, from
    the angle of ``start`` to the angle of the emergence point, on the shorter side
    (``side="shorter"``) or the clockwise / counter-clockwise one (``"cw"`` / ``"ccw"``). The
    angular step keeps every chord outside the obstacle itself. The last waypoint is the
    emergence point pushed out to the grown circle. The compiled
    :func:`baselines.policies.motion_kernels.arc_route` computes them (the strategy's detours too).

    Args:
        center_m: (2,) obstacle centre.
        radius_m: obstacle radius (> 0).
        start_m: (2,) current position (near or on the boundary).
        heading: (2,) course direction (need not be unit).
        clearance_m: distance kept from the boundary (> 0).
        side: "shorter", "cw" or "ccw".

    Returns:
        (w, 2) waypoints, w >= 1.
    """
    c = np.asarray(center_m, dtype=np.float64)
    p = np.asarray(start_m, dtype=np.float64)
    h = np.asarray(heading, dtype=np.float64)
    if clearance_m <= 0 or radius_m <= 0:
        raise ValueError("radius_m and clearance_m must be > 0")
    if side not in _SIDES:
        raise ValueError(f"side must be 'shorter', 'cw' or 'ccw', got {side!r}")
    out = np.empty((arc_route_capacity(np.array([radius_m]), clearance_m, 2.0 * math.pi), 2))
    n = arc_route(
        float(c[0]), float(c[1]), float(radius_m), float(p[0]), float(p[1]), float(h[0]),
        float(h[1]), float(clearance_m), _SIDES[side], out,
    )  # fmt: skip
    return out[:n].copy()
