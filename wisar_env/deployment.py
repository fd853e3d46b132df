"""Initial robot deployment on the isoprobability curves ([M11] §IV-A, §VI-A).

The team is spread over the curves in proportion to the curves' distances from the LKP, so
that the density of curves (not a bias towards any one of them) sets the search effort; every
curve gets at least one robot, and one robot stays inside the innermost curve.

Allocation rule (:func:`allocate_robots`), for ``n`` robots and ``K`` curves. [M11] §IV-A
sets the number of curves from the team size so that every curve searched has a robot:

1. If ``n - 1 >= K``, the last robot is the *inner* robot (index ``-1``) and ``n - 1`` robots
   go on all ``K`` curves, apportioned by largest remainder (Hamilton's method) to quotas
   ``(n - 1) d_k / sum(d)``; ties go to the inner curve; all-zero distances share equally.
   Every empty curve then takes one robot from the curve with the largest surplus
   ``count - quota`` (among curves with two or more).
2. Otherwise the team searches ``n_c = max(n - 1, 1)`` of the curves (:func:`search_curves`):
   evenly spaced in probability and ending at the outermost, e.g. 20-40-60-80-100 % for six
   robots; one robot each, plus the inner robot when ``n >= 2``. (v0.1 put all ``n`` robots
   on the outer curves and kept no inner robot, so small teams never searched near the LKP.)

With 19 robots and the Table III speeds this gives ``1-1-1-2-2-2-2-2-2-3`` plus the inner
robot. The paper prints ``1-1-1-2-2-2-2-2-3`` (nine numbers summing to 16), a typo.

Robots are ordered by curve (innermost first) and the inner robot is last.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._jit import arg, kernel
from wisar_env.contours import Curves

__all__ = ["INNER", "allocate_robots", "deployment_positions", "search_curves"]

#: Allocation index of the robot kept inside the innermost curve.
INNER = -1

F64 = NDArray[np.float64]


def _largest_remainder(total: int, weights: NDArray[np.float64]) -> NDArray[np.int64]:
    """Hamilton apportionment of ``total`` seats to ``weights`` (ties: lower index)."""
    w = weights if weights.sum() > 0.0 else np.ones_like(weights)
    quota = total * w / w.sum()
    counts = np.floor(quota).astype(np.int64)
    short = total - int(counts.sum())
    order = np.argsort(-(quota - counts), kind="stable")
    counts[order[:short]] += 1
    return counts


def search_curves(n_robots: int, n_curves: int) -> NDArray[np.int64]:
    """Indices of the curves a team of ``n_robots`` searches among ``n_curves`` ([M11] §IV-A).

    All of them when ``n_robots - 1 >= n_curves``; otherwise ``n_c = max(n_robots - 1, 1)``
    curves at cumulative levels ``j / n_c`` (``j = 1 .. n_c``) of the ``n_curves`` levels,
    i.e. indices ``ceil(j n_curves / n_c) - 1``: evenly spaced, the outermost always included.

    Returns:
        (n_c,) strictly increasing int64 indices in ``[0, n_curves)``.
    """
    n_c = n_curves if n_robots - 1 >= n_curves else max(n_robots - 1, 1)
    j = np.arange(1, n_c + 1)
    return (-(-(j * n_curves) // n_c) - 1).astype(np.int64)


def allocate_robots(n_robots: int, contour_distances_m: ArrayLike) -> NDArray[np.int64]:
    """Assign each robot a curve index (``-1`` = kept inside the innermost searched curve).

    Args:
        n_robots: Team size, >= 1.
        contour_distances_m: (K,) distances of the curves from the LKP, m, finite, >= 0
            (e.g. the contour speeds of Table III times the elapsed time).

    Returns:
        (n_robots,) int64 curve indices in ``[0, K)`` sorted ascending, then ``-1`` for the
        inner robot when ``n_robots >= 2``. Every curve of :func:`search_curves` holds at
        least one robot.

    Raises:
        ValueError: If ``n_robots < 1`` or the distances are not a finite, >= 0 1-D array.
    """
    if isinstance(n_robots, bool) or not isinstance(n_robots, int | np.integer) or n_robots < 1:
        raise ValueError(f"n_robots={n_robots!r} is invalid: must be an integer >= 1")
    d = np.asarray(contour_distances_m, dtype=np.float64)
    if d.ndim != 1 or d.size == 0 or not np.isfinite(d).all() or (d < 0.0).any():
        raise ValueError(
            f"contour_distances_m must be a non-empty 1-D array of finite values >= 0, got {d}"
        )
    k = d.size
    inner = n_robots >= 2
    if n_robots - 1 < k:
        alloc = search_curves(n_robots, k)
        return np.append(alloc, INNER) if inner else alloc
    n_curve = n_robots - 1
    counts = _largest_remainder(n_curve, d)
    w = d if d.sum() > 0.0 else np.ones_like(d)
    quota = n_curve * w / w.sum()
    while (counts == 0).any():
        surplus = np.where(counts >= 2, counts - quota, -np.inf)
        counts[int(np.argmax(surplus))] -= 1
        counts[int(np.flatnonzero(counts == 0)[0])] += 1
    return np.append(np.repeat(np.arange(k, dtype=np.int64), counts), INNER)


def deployment_positions(
    curves: Curves, allocation: ArrayLike, polylines: ArrayLike
) -> NDArray[np.float64]:
    """Start positions: robots on a curve spread evenly by arc length along it.

    The ``m`` robots of curve ``k`` sit at arc-length fractions ``(j + k / K) / m``,
    ``j = 0 .. m-1``, of the closed polyline measured from its first point (the spline at the
    angle of ray 0); the phase ``k / K`` staggers single robots of successive curves around
    the LKP. The inner robot (``-1``) starts at the curves' origin.

    Args:
        curves: Current curves (for the origin).
        allocation: (n,) curve indices from :func:`allocate_robots`.
        polylines: (K, M, 2) closed polylines of the curves (``contour_polylines``), m.

    Returns:
        (n, 2) positions, m.

    Raises:
        ValueError: If an index is outside ``[-1, K)`` or the polylines are malformed.
    """
    alloc = np.asarray(allocation, dtype=np.int64)
    poly = np.asarray(polylines, dtype=np.float64)
    if poly.ndim != 3 or poly.shape[2] != 2 or poly.shape[1] < 2:
        raise ValueError(f"polylines must have shape (K, M >= 2, 2), got {poly.shape}")
    k = poly.shape[0]
    if alloc.ndim != 1 or (alloc < INNER).any() or (alloc >= k).any():
        raise ValueError(f"allocation must be 1-D with indices in [-1, {k}), got {alloc}")
    out = np.empty((alloc.size, 2))
    _spread(arg(poly), arg(alloc, np.int64), float(curves.origin_m[0]),
            float(curves.origin_m[1]), out)  # fmt: skip
    return out


@kernel
def _spread(poly: F64, alloc: NDArray[np.int64], ox: float, oy: float, out: F64) -> None:
    """:func:`deployment_positions` into ``out`` (n, 2): the inner robot at ``(ox, oy)``;
    curve ``c``'s ``m`` robots, in index order, at arc lengths ``(j + c / K) / m`` of its
    closed polyline ``poly[c]``, measured by cumulative segment lengths and interpolated
    linearly (``np.interp``)."""
    k, n_pts = poly.shape[0], poly.shape[1]
    cum, px, py = np.empty(n_pts + 1), np.empty(n_pts + 1), np.empty(n_pts + 1)
    for r in range(alloc.shape[0]):
        if alloc[r] == INNER:
            out[r, 0], out[r, 1] = ox, oy
    for c in range(k):
        m = 0
        for r in range(alloc.shape[0]):
            m += alloc[r] == c
        if m == 0:
            continue
        for q in range(n_pts + 1):  # closed: the first point again at the end
            px[q], py[q] = poly[c, q % n_pts, 0], poly[c, q % n_pts, 1]
        cum[0] = 0.0
        for q in range(n_pts):
            dx, dy = px[q + 1] - px[q], py[q + 1] - py[q]
            cum[q + 1] = cum[q] + math.sqrt(dx * dx + dy * dy)
        at = np.empty(m)
        for j in range(m):
            at[j] = (j + c / k) / m * cum[n_pts]
        xs, ys = np.interp(at, cum, px), np.interp(at, cum, py)
        j = 0
        for r in range(alloc.shape[0]):
            if alloc[r] == c:
                out[r, 0], out[r, 1] = xs[j], ys[j]
                j += 1
