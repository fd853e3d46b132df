"""Geometry of isoprobability contours: splines, containment, density, fit error ([M11] §V-A).

Given a :class:`Curves` snapshot (control points on ``N`` rays x ``K``
levels), each level's contour is the periodic cubic spline through its control points,
parametrised by ray angle. Because the rays are uniformly spaced, the spline is a fixed linear
operator on the control points: sampling it is one cached matrix product (the observation
samples: the kernel :func:`spline_samples`).

Shapes: ``N`` rays, ``K`` contours, ``M`` polyline samples per contour, ``P`` query points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._jit import arg, kernel, prange, stage
from wisar_env.pairwise import pairwise_sum

__all__ = [
    "Curves",
    "contour_polylines",
    "curve_fit_error",
    "density_grid",
    "points_in_contours",
    "points_in_union",
    "resample_curves",
    "spline_samples",
]

TWO_PI = 2.0 * math.pi
#: A cell whose direction from the rays' origin is this far (rad) inside a ray sector is in
#: it whatever the rounding of its angle (atan2, the offset, the modulo: ~1e-15 rad).
_CLEAR = 1e-9
F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]


@dataclass(frozen=True, slots=True, eq=False)
class Curves:
    """One snapshot of the isoprobability curves.

    Attributes:
        origin_m: (2,) ray origin (LKP or clue), m.
        origin_time_s: time the person was (or is estimated to have been) at the origin, s.
        time_s: time of the snapshot, s.
        ray_angles_rad: (N,) ray directions.
        levels: (K,) cumulative levels.
        arc_m: (N, K) arc length of each control point along its ray, m.
        stopped: (N, K) control points held by an impassable slope in the last update; the
            hold ends with that update (Step 4 of [M11] stops one iteration, not the point).
        iterations: (N, K) Steps 2-6 iterations used by the last update.
        points_m: (N, K, 2) control-point positions after wrapping around known obstacles, m.
    """

    origin_m: NDArray[np.float64]
    origin_time_s: float
    time_s: float
    ray_angles_rad: NDArray[np.float64]
    levels: NDArray[np.float64]
    arc_m: NDArray[np.float64]
    stopped: NDArray[np.bool_]
    iterations: NDArray[np.int64]
    points_m: NDArray[np.float64]

    @property
    def n_rays(self) -> int:
        return int(self.ray_angles_rad.shape[0])

    @property
    def n_contours(self) -> int:
        return int(self.levels.shape[0])

    @property
    def elapsed_s(self) -> float:
        """Time since the person was at the origin, s."""
        return self.time_s - self.origin_time_s


@lru_cache(maxsize=64)
def _second_derivative_operator(n: int) -> NDArray[np.float64]:
    """(N, N) matrix C with ``M = C y``: second derivatives of the periodic cubic spline
    through ``y`` at N uniform knots of unit spacing (``M[i-1] + 4 M[i] + M[i+1] = 6 D2 y``)."""
    eye = np.eye(n)
    a = 4.0 * eye + np.roll(eye, 1, axis=1) + np.roll(eye, -1, axis=1)
    d2 = np.roll(eye, 1, axis=1) - 2.0 * eye + np.roll(eye, -1, axis=1)
    c = np.asarray(np.linalg.solve(a, 6.0 * d2), dtype=np.float64)
    c.setflags(write=False)
    return c


def _spline_weights(n: int, u: NDArray[np.float64]) -> NDArray[np.float64]:
    """(S, N) weights evaluating the periodic cubic spline through N uniform knots.

    The spline is linear in the knot values, so samples = W @ y. ``u`` holds the sample
    parameters in knot units (knot i at u = i), any real values (taken modulo N).
    """
    u = np.mod(u, n)
    i = np.minimum(np.floor(u).astype(np.int64), n - 1)
    t = (u - i)[:, None]
    i1 = (i + 1) % n
    c = _second_derivative_operator(n)
    w = ((1.0 - t) ** 3 - (1.0 - t)) / 6.0 * c[i] + (t**3 - t) / 6.0 * c[i1]
    rows = np.arange(u.shape[0])
    w[rows, i] += 1.0 - t[:, 0]
    w[rows, i1] += t[:, 0]
    return w


@lru_cache(maxsize=64)
def _polyline_weights(n: int, m: int) -> NDArray[np.float64]:
    w = _spline_weights(n, np.arange(m, dtype=np.float64) * (n / m))
    w.setflags(write=False)
    return w


def _evaluate(curves: Curves, weights: NDArray[np.float64]) -> NDArray[np.float64]:
    """(S, K, 2) spline samples for weights (S, N)."""
    n, k, _ = curves.points_m.shape
    return (weights @ curves.points_m.reshape(n, 2 * k)).reshape(-1, k, 2)


def contour_polylines(curves: Curves, n_samples: int = 64) -> NDArray[np.float64]:
    """(K, M, 2) closed polylines (last point not repeated) sampling each contour, m.

    Each contour is the periodic cubic spline through its control points, parametrised by
    ray angle (uniform knots), sampled at M equal parameter steps starting at ray 0.
    """
    return np.ascontiguousarray(
        _evaluate(curves, _polyline_weights(curves.n_rays, n_samples)).transpose(1, 0, 2)
    )


def resample_curves(curves: Curves, n_rays: int) -> NDArray[np.float64]:
    """(n_rays, K, 2) contour points at absolute angles ``2 pi i / n_rays`` of the spline.

    Gives a fixed-size view of the curves whatever the model's ray count (observations); the
    kernel :func:`spline_samples` for one search (the batched core's too).
    """
    n, k, _ = curves.points_m.shape
    out = np.empty((1, n_rays, k, 2))
    spline_samples(arg(curves.points_m)[None], arg(curves.ray_angles_rad[:1]),
                   _second_derivative_operator(n), n_rays, out)  # fmt: skip
    return out[0]


@kernel
def spline_samples(points: F64, angle0: F64, c: F64, n_obs: int, out: F64) -> None:
    """The periodic cubic splines through the control points ``points`` (G, N, K, 2) of
    ``G`` searches, sampled at the absolute angles ``2 pi i / n_obs`` into ``out``
    (G, n_obs, K, 2).

    Search ``g``'s ray ``j`` points at ``angle0[g] + 2 pi j / N`` (knot ``j``); ``c`` (N, N)
    is :func:`_second_derivative_operator`. A sample between knots ``i`` and ``i + 1`` at
    fraction ``t`` weighs knot ``j`` by ``(1 - t) [j = i] + t [j = i + 1]
    + ((1 - t)^3 - (1 - t)) / 6 C[i, j] + (t^3 - t) / 6 C[i + 1, j]``.
    """
    g_n, n, k_n, _ = points.shape
    for g in prange(g_n):
        for r in range(n_obs):
            u = (TWO_PI * r / n_obs - angle0[g]) * (n / TWO_PI) % n  # knot units
            i = min(math.floor(u), n - 1)
            t = u - i
            i1 = (i + 1) % n
            a = ((1.0 - t) ** 3.0 - (1.0 - t)) / 6.0
            b = (t**3.0 - t) / 6.0
            for j in range(n):
                w = a * c[i, j] + b * c[i1, j]
                if j == i:
                    w += 1.0 - t
                if j == i1:
                    w += t
                for k in range(k_n):
                    for d in range(2):
                        if j == 0:
                            out[g, r, k, d] = w * points[g, j, k, d]
                        else:
                            out[g, r, k, d] += w * points[g, j, k, d]


def points_in_contours(
    polylines: ArrayLike, points_m: ArrayLike, chunk: int = 4096
) -> NDArray[np.bool_]:
    """Even-odd point-in-polygon test of many points against each contour.

    Args:
        polylines: (K, M, 2) closed polylines.
        points_m: (..., 2) query points.

    Returns:
        (..., K) True where the point lies inside contour k.
    """
    poly = np.asarray(polylines, dtype=np.float64)
    pts = np.asarray(points_m, dtype=np.float64)
    flat = pts.reshape(-1, 2)
    a = poly  # (K, M, 2) edge starts
    b = np.roll(poly, -1, axis=1)  # edge ends
    ay, by = a[..., 1][None], b[..., 1][None]
    ax, bx = a[..., 0][None], b[..., 0][None]
    dy = np.where(by == ay, 1.0, by - ay)
    out = np.empty((flat.shape[0], poly.shape[0]), dtype=bool)
    for lo in range(0, flat.shape[0], chunk):
        x = flat[lo : lo + chunk, 0][:, None, None]
        y = flat[lo : lo + chunk, 1][:, None, None]
        straddle = (ay > y) != (by > y)
        x_cross = ax + (y - ay) * (bx - ax) / dy
        out[lo : lo + chunk] = (straddle & (x < x_cross)).sum(axis=2) % 2 == 1
    return out.reshape(*pts.shape[:-1], poly.shape[0])


def points_in_union(
    curve_sets: Sequence[Curves], points_m: ArrayLike, n_samples: int = 64
) -> NDArray[np.bool_]:
    """(..., K) inside contour k of any of the hypotheses (a clue of uncertain relevance)."""
    return np.logical_or.reduce(
        [points_in_contours(contour_polylines(c, n_samples), points_m) for c in curve_sets]
    )


@kernel
def _row_crossings(
    poly: F64, k: int, y: float, cell: float, ox: float, c0: int, c1: int, odd: B8
) -> tuple[int, int]:
    """The crossings of polyline ``k`` of ``poly`` (K, M, 2) with the scanline ``y``, as
    parities ``odd`` (c1 - c0 + 1,) of the columns ``c0:c1 + 1`` they toggle the even-odd fill
    from (a grid spacing ``cell``, cell [0, 0] centred at ``x = ox``).

    An edge that straddles ``y`` crosses it at ``x_c`` and toggles the cells from column
    ``ceil((x_c - ox) / cell)`` on, clipped to the window: a crossing left of it toggles its
    first cell, one right of it none (the slot ``c1``), so a window holds the same values as
    that part of the whole fill.

    Returns:
        ``(lo, hi)``: the first and last slots toggled (``lo > hi``: none), so a fill need
        not run over the columns before or after them.
    """
    m_n = poly.shape[1]
    odd[:] = False
    lo, hi = c1 - c0 + 1, -1
    for m in range(m_n):
        m1 = (m + 1) % m_n
        ax, ay = poly[k, m, 0], poly[k, m, 1]
        bx, by = poly[k, m1, 0], poly[k, m1, 1]
        if (ay > y) != (by > y):
            xc = ax + (y - ay) * (bx - ax) / (by - ay)
            v = np.ceil((xc - ox) / cell)  # a float: no overflow far off the grid
            col = c1 if v > c1 else (int(v) if v >= c0 else c0)  # NaN: c0
            odd[col - c0] = not odd[col - c0]
            lo, hi = min(lo, col - c0), max(hi, col - c0)
    return lo, hi


@stage
def _window(poly: F64, cell: float, ox: float, oy: float, rows: int,
            cols: int) -> tuple[int, int, int, int]:  # fmt: skip
    """``(r0, r1, c0, c1)``: the cells of the polylines' bounding box, one cell of margin,
    clipped to the grid."""
    k_n, m_n, _ = poly.shape
    x_lo, y_lo, x_hi, y_hi = np.inf, np.inf, -np.inf, -np.inf
    for k in range(k_n):
        for m in range(m_n):
            x_lo = min(x_lo, poly[k, m, 0])
            x_hi = max(x_hi, poly[k, m, 0])
            y_lo = min(y_lo, poly[k, m, 1])
            y_hi = max(y_hi, poly[k, m, 1])
    c0 = int(min(max(np.floor((x_lo - ox) / cell) - 1.0, 0.0), cols))
    r0 = int(min(max(np.floor((y_lo - oy) / cell) - 1.0, 0.0), rows))
    c1 = max(c0, int(min(max(np.ceil((x_hi - ox) / cell) + 2.0, 0.0), cols)))
    r1 = max(r0, int(min(max(np.ceil((y_hi - oy) / cell) + 2.0, 0.0), rows)))
    return r0, r1, c0, c1


@stage
def _y_ranges(poly: F64) -> tuple[F64, F64]:
    """(K,), (K,): each polyline's lowest and highest ``y`` (a row outside them has no
    straddling edge); a polyline holding a NaN gets the whole line."""
    k_n, m_n, _ = poly.shape
    y_lo = np.full(k_n, np.inf)
    y_hi = np.full(k_n, -np.inf)
    for k in range(k_n):
        for m in range(m_n):
            y = poly[k, m, 1]
            if y != y:
                y_lo[k], y_hi[k] = -np.inf, np.inf
                break
            y_lo[k] = min(y_lo[k], y)
            y_hi[k] = max(y_hi[k], y)
    return y_lo, y_hi


@stage
def _label_cells(
    poly: F64, n: int, angle0: float, cx: float, cy: float, cell: float, ox: float, oy: float,
    r0: int, c0: int, c1: int, ids: NDArray[np.int64], counts: NDArray[np.int64],
) -> None:  # fmt: skip
    """Each window cell's sector-band into ``ids`` (sector K + band; -1: outside every
    contour) and the cells of each (sector, band) into ``counts`` (n, K)."""
    k_n = poly.shape[0]
    nr, nc = ids.shape
    band = np.empty(nc, dtype=np.int64)
    odd = np.empty(nc + 1, dtype=np.bool_)
    width = TWO_PI / n
    # the sector boundaries' directions: a cell clearly between two (by _CLEAR rad) is in
    # that sector without its atan2 (n >= 3: sectors narrower than pi)
    bx = np.empty(n + 1)
    by = np.empty(n + 1)
    for j in range(n + 1):
        bx[j] = math.cos(angle0 + j * width)
        by[j] = math.sin(angle0 + j * width)
    clear2 = _CLEAR * _CLEAR if n >= 3 else np.inf
    y_lo, y_hi = _y_ranges(poly)
    for r in range(nr):
        y_row = oy + cell * (r0 + r)
        band[:] = k_n  # the first contour holding the centre (K: none)
        for k in range(k_n - 1, -1, -1):
            if y_row < y_lo[k] or y_row >= y_hi[k]:
                continue  # no edge of contour k straddles the row
            lo, hi = _row_crossings(poly, k, y_row, cell, ox, c0, c1, odd)
            run = False
            for c in range(lo, nc):  # the columns before lo are outside, as those after hi
                run = run != odd[c]  # once the run is off
                if run:
                    band[c] = k
                elif c >= hi:
                    break
        y = y_row - cy
        s = 0  # the last cell's sector
        for c in range(nc):
            if band[c] == k_n:
                ids[r, c] = -1  # outside: no mass, whatever its sector
                continue
            x = ox + cell * (c0 + c) - cx
            lo = bx[s] * y - by[s] * x  # |p| sin(angle from boundary s)
            hi = x * by[s + 1] - y * bx[s + 1]  # |p| sin(angle to boundary s + 1)
            near = clear2 * (x * x + y * y)
            if not (lo > 0.0 and hi > 0.0 and lo * lo > near and hi * hi > near):
                s = math.floor(((math.atan2(y, x) - angle0) % TWO_PI) / width) % n
            ids[r, c] = s * k_n + band[c]
            counts[s, band[c]] += 1


@stage
def _spread_mass(levels: F64, ids: NDArray[np.int64], counts: NDArray[np.int64], r0: int,
                 c0: int, out: F64) -> None:  # fmt: skip
    """``(p_k - p_{k-1}) / N`` per non-empty sector-band, renormalised over those, shared
    evenly by its cells, into ``out``."""
    n, k_n = counts.shape
    mass = np.zeros(n * k_n)
    for s in range(n):
        for k in range(k_n):
            if counts[s, k] > 0:
                mass[s * k_n + k] = (levels[k] - (levels[k - 1] if k > 0 else 0.0)) / n
    total = pairwise_sum(mass, 0, n * k_n)
    if total == 0.0:
        return
    per_cell = np.empty(n * k_n)
    for s in range(n):
        for k in range(k_n):
            held = mass[s * k_n + k] / counts[s, k] if counts[s, k] > 0 else 0.0
            per_cell[s * k_n + k] = held / total
    for r in range(ids.shape[0]):
        for c in range(ids.shape[1]):
            if ids[r, c] >= 0:
                out[r0 + r, c0 + c] = per_cell[ids[r, c]]


@kernel
def _density(
    poly: F64, levels: F64, n: int, angle0: float, cx: float, cy: float,
    cell: float, ox: float, oy: float, out: F64,
) -> None:  # fmt: skip
    """The density of :func:`density_grid` into ``out`` (rows, cols), zero on entry.

    ``poly`` (K, M, 2) are the contours' polylines, ``levels`` (K,) their cumulative levels,
    ``n`` the ray count, ``angle0`` ray 0's angle and ``(cx, cy)`` the rays' origin. Only the
    window of the polylines' bounding box (one cell of margin) is filled; each cell takes
    the band of the first contour holding its centre and the ray sector of its angle.
    """
    r0, r1, c0, c1 = _window(poly, cell, ox, oy, out.shape[0], out.shape[1])
    if r0 == r1 or c0 == c1:
        return
    ids = np.empty((r1 - r0, c1 - c0), dtype=np.int64)
    counts = np.zeros((n, poly.shape[0]), dtype=np.int64)
    _label_cells(poly, n, angle0, cx, cy, cell, ox, oy, r0, c0, c1, ids, counts)
    _spread_mass(levels, ids, counts, r0, c0, out)


def density_grid(
    curves: Curves,
    shape: tuple[int, int],
    cell_size_m: float,
    origin_m: ArrayLike,
    n_samples: int = 64,
) -> NDArray[np.float64]:
    """Probability per grid cell derived from the curves.

    The mass between contours ``k-1`` and ``k`` (``p_k - p_{k-1}``; the innermost contour
    holds ``p_1``) is split equally over the ``N`` ray sectors and spread uniformly over the
    cells of each sector-band. Sector-bands too thin to hold a cell centre give their mass to
    the rest (renormalised), so the grid sums to 1 over the cells inside the outermost contour
    (or is all zero if none lies inside). Only the cells within the contours' bounding box
    are computed (the others hold no mass); the values are those of the whole-grid sums. The
    kernel :func:`_density` over the contours' polylines.

    Args:
        curves: snapshot.
        shape: (rows, cols) of the grid (``[row, col] = [y, x]``).
        cell_size_m: grid spacing, m.
        origin_m: (x, y) of the centre of cell [0, 0], m.

    Returns:
        (rows, cols) probabilities.
    """
    poly = contour_polylines(curves, n_samples)
    out = np.zeros(shape)
    ox, oy = np.asarray(origin_m, dtype=np.float64)
    _density(arg(poly), arg(curves.levels), curves.n_rays, float(curves.ray_angles_rad[0]),
             float(curves.origin_m[0]), float(curves.origin_m[1]), float(cell_size_m),
             float(ox), float(oy), out)  # fmt: skip
    return out


def _ray_hits(
    polylines: NDArray[np.float64], origin: NDArray[np.float64], angles: NDArray[np.float64]
) -> NDArray[np.float64]:
    """(R, K) distance to the farthest crossing of each ray with each closed polyline."""
    a = polylines - origin  # (K, M, 2)
    e = np.roll(a, -1, axis=1) - a
    u = np.stack([np.cos(angles), np.sin(angles)], axis=-1)[:, None, None, :]  # (R, 1, 1, 2)
    # Solve t u = a + s e  ->  cross products.
    den = e[None, ..., 0] * u[..., 1] - e[None, ..., 1] * u[..., 0]
    den = np.where(np.abs(den) < 1e-15, np.nan, den)
    s = (a[None, ..., 1] * u[..., 0] - a[None, ..., 0] * u[..., 1]) / den
    t = (a[None, ..., 1] * e[None, ..., 0] - a[None, ..., 0] * e[None, ..., 1]) / den
    ok = (s >= -1e-9) & (s <= 1.0 + 1e-9) & (t > 0.0)  # vertices count on both edges
    return np.where(ok, t, 0.0).max(axis=2)


def curve_fit_error(approx: Curves, reference: Curves, n_samples: int = 720) -> NDArray[np.float64]:
    """Curve-fit error of §V-A of [M11]: per contour, the sum over the reference rays of the
    distance between the approximated and the reference curve where each reference ray meets
    them.

    Args:
        approx: curves built with few rays.
        reference: curves built with many (360 in the paper) rays from the same origin; its
            control points are where its own rays meet the true curves.
        n_samples: polyline resolution of the approximated spline.

    Returns:
        (K,) error per contour, m.
    """
    poly = contour_polylines(approx, n_samples)
    r_approx = _ray_hits(poly, reference.origin_m, reference.ray_angles_rad)  # (R, K)
    r_true = np.linalg.norm(reference.points_m - reference.origin_m, axis=-1)
    return np.abs(r_approx - r_true).sum(axis=0)
