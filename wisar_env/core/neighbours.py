"""The k nearest of a search's robots, in time linear in the robots: compiled kernels.

:func:`bucket` sorts the points into a square grid over their bounding box (about two points
a cell, a counting sort); :func:`nearest` then visits the cells around a point ring by ring
and stops once no unvisited cell can hold a point nearer than the k-th found, so a robot's
cost does not grow with the team. The answer is exactly the brute force's: the k smallest
distances, computed with the same arithmetic (``sqrt(dx^2 + dy^2)`` of the coordinate
differences), nearest first and ties in index order. The stopping bound keeps a relative
margin of 1e-9 against rounding, so it can only visit more cells, never miss a point.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import kernel, stage

__all__ = ["bucket", "nearest"]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@kernel
def bucket(xs: F64, ys: F64, order: I64, start: I64, cell: I64) -> tuple[float, float, float, int]:
    """Sort the ``n = len(xs)`` points into a ``g x g`` grid, ``g = floor(sqrt(n / 2))`` (at
    least 1), of square cells over their bounding box.

    Args:
        xs, ys: (n,) the points.
        order: (n,) written: the points cell by cell, each cell's in index order.
        start: (n + 2,) written: ``start[c]`` the first of cell ``c`` in ``order`` (row-major
            cells, ``c = row * g + column``), ``start[g * g]`` = n.
        cell: (n,) written: each point's cell.

    Returns:
        ``(x0, y0, h, g)``: the grid's lower corner, its cell side and its cells per side.
    """
    n = xs.shape[0]
    x0, x1, y0, y1 = xs[0], xs[0], ys[0], ys[0]
    for j in range(1, n):
        x0, x1 = min(x0, xs[j]), max(x1, xs[j])
        y0, y1 = min(y0, ys[j]), max(y1, ys[j])
    g = max(1, int(math.sqrt(n / 2.0)))
    span = max(x1 - x0, y1 - y0)
    h = span / g if span > 0.0 else 1.0
    start[: g * g + 1] = 0
    for j in range(n):
        c = min(int((ys[j] - y0) / h), g - 1) * g + min(int((xs[j] - x0) / h), g - 1)
        cell[j] = c
        start[c + 1] += 1
    for c in range(g * g):
        start[c + 1] += start[c]
    fill = start[: g * g].copy()
    for j in range(n):
        order[fill[cell[j]]] = j
        fill[cell[j]] += 1
    return x0, y0, h, g


@stage
def _keep(d: float, j: int, found: int, best_d: F64, best_j: I64) -> int:
    """Insert ``(d, j)`` into the sorted ``best_*`` of ``found`` entries (at most their
    length); returns the new count."""
    k = best_d.shape[0]
    if found == k and not (d < best_d[k - 1] or (d == best_d[k - 1] and j < best_j[k - 1])):
        return found
    pos = found if found < k else k - 1
    while pos > 0 and (d < best_d[pos - 1] or (d == best_d[pos - 1] and j < best_j[pos - 1])):
        best_d[pos], best_j[pos] = best_d[pos - 1], best_j[pos - 1]
        pos -= 1
    best_d[pos], best_j[pos] = d, j
    return found + 1 if found < k else found


@stage
def _outside(x: float, y: float, cx: int, cy: int, r: int, x0: float, y0: float, h: float,
             g: int) -> float:  # fmt: skip
    """A lower bound on the distance from ``(x, y)`` to any cell outside the block of rings
    ``0..r`` around cell ``(cx, cy)`` (``inf``: the block covers the grid)."""
    bound = math.inf
    if cx - r > 0:
        bound = min(bound, x - (x0 + (cx - r) * h))
    if cx + r < g - 1:
        bound = min(bound, x0 + (cx + r + 1) * h - x)
    if cy - r > 0:
        bound = min(bound, y - (y0 + (cy - r) * h))
    if cy + r < g - 1:
        bound = min(bound, y0 + (cy + r + 1) * h - y)
    return bound


@kernel
def nearest(
    xs: F64, ys: F64, i: int, order: I64, start: I64, x0: float, y0: float, h: float, g: int,
    best_d: F64, best_j: I64,
) -> int:  # fmt: skip
    """The ``k = len(best_d)`` points nearest to point ``i`` (itself excluded) in the grid
    of :func:`bucket`: ``best_d``, ``best_j`` (k,) written, nearest first, ties in index
    order; returns how many (fewer than k when there are not as many other points)."""
    if best_d.shape[0] == 0:
        return 0
    x, y = xs[i], ys[i]
    cx, cy = min(int((x - x0) / h), g - 1), min(int((y - y0) / h), g - 1)
    margin = 1e-9 * (h * g + abs(x0) + abs(y0) + abs(x) + abs(y))
    k, found, r = best_d.shape[0], 0, 0
    while True:
        for qy in range(max(cy - r, 0), min(cy + r, g - 1) + 1):
            edge = qy == cy - r or qy == cy + r  # a full row of the ring, else its two ends
            for qx in range(cx - r, cx + r + 1, 1 if edge else max(2 * r, 1)):
                if 0 <= qx < g:
                    c = qy * g + qx
                    for p in range(start[c], start[c + 1]):
                        j = order[p]
                        if j != i:
                            dx, dy = xs[j] - x, ys[j] - y
                            found = _keep(math.sqrt(dx * dx + dy * dy), j, found, best_d,
                                          best_j)  # fmt: skip
        bound = _outside(x, y, cx, cy, r, x0, y0, h, g)
        if bound == math.inf or (found == k and best_d[k - 1] < bound - margin):
            return found
        r += 1
