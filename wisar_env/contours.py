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

from wisar_env._jit import arg, kernel, prange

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
F64 = NDArray[np.float64]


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


def _grid_fill(
    polylines: NDArray[np.float64], shape: tuple[int, int], cell_size_m: float,
    origin_m: ArrayLike, window: tuple[int, int, int, int] | None = None,
) -> NDArray[np.bool_]:  # fmt: skip
    """(K, rows, cols) even-odd fill of each polyline at cell centres (scanline).

    ``window = (r0, r1, c0, c1)`` fills only those rows and columns of the grid ((K, r1 - r0,
    c1 - c0), the same values as that part of the whole fill).
    """
    rows, cols = shape
    r0, r1, c0, c1 = (0, rows, 0, cols) if window is None else window
    ox, oy = np.asarray(origin_m, dtype=np.float64)
    ys = oy + cell_size_m * np.arange(r0, r1)
    k, nr, nc = polylines.shape[0], r1 - r0, c1 - c0
    a = polylines
    b = np.roll(polylines, -1, axis=1)
    ay, by, ax, bx = a[..., 1], b[..., 1], a[..., 0], b[..., 0]
    y = ys[None, :, None]  # (1, R, 1)
    straddle = (ay[:, None, :] > y) != (by[:, None, :] > y)  # (K, R, M)
    dy = np.where(by == ay, 1.0, by - ay)[:, None, :]
    xc = ax[:, None, :] + (y - ay[:, None, :]) * (bx - ax)[:, None, :] / dy
    col = np.clip(np.ceil((xc - ox) / cell_size_m), 0, cols).astype(np.int64)
    col = np.clip(col, c0, c1) - c0  # a crossing left of the window toggles its first cell
    kk, rr, mm = np.nonzero(straddle)
    # crossings per (contour, row, column) as parities (bincount: the same counts as an
    # unbuffered add), then the even-odd rule as a running parity along each row
    flat = (kk * nr + rr) * (nc + 1) + col[kk, rr, mm]
    odd = (np.bincount(flat, minlength=k * nr * (nc + 1)) & 1).astype(bool)
    return np.logical_xor.accumulate(odd.reshape(k, nr, nc + 1)[..., :nc], axis=2)


def _cover(
    polylines: NDArray[np.float64], shape: tuple[int, int], cell_size_m: float,
    origin_m: ArrayLike,
) -> tuple[int, int, int, int]:  # fmt: skip
    """``(r0, r1, c0, c1)``: the grid rows and columns whose cell centres may lie inside a
    polyline (its bounding box, one cell of margin; empty when it misses the grid)."""
    rows, cols = shape
    o = np.asarray(origin_m, dtype=np.float64)
    pts = polylines.reshape(-1, 2)
    lo = np.floor((pts.min(axis=0) - o) / cell_size_m) - 1.0
    hi = np.ceil((pts.max(axis=0) - o) / cell_size_m) + 2.0
    c0, r0 = (int(v) for v in np.clip(lo, 0, (cols, rows)))
    c1, r1 = (int(v) for v in np.clip(hi, 0, (cols, rows)))
    return r0, max(r0, r1), c0, max(c0, c1)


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
    are computed (the others hold no mass); the values are those of the whole-grid sums.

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
    r0, r1, c0, c1 = _cover(poly, shape, cell_size_m, origin_m)
    if r0 == r1 or c0 == c1:
        return out
    inside = _grid_fill(poly, shape, cell_size_m, origin_m, (r0, r1, c0, c1))
    k = curves.n_contours
    win = (r1 - r0, c1 - c0)
    band = np.full(win, k, dtype=np.int64)  # first containing contour (k: none)
    for j in range(k - 1, -1, -1):
        band[inside[j]] = j
    ox, oy = np.asarray(origin_m, dtype=np.float64)
    xs = ox + cell_size_m * np.arange(c0, c1) - curves.origin_m[0]
    ys = oy + cell_size_m * np.arange(r0, r1) - curves.origin_m[1]
    phi = np.arctan2(ys[:, None], xs[None, :])
    n = curves.n_rays
    sector = (
        np.floor(((phi - curves.ray_angles_rad[0]) % TWO_PI) / (TWO_PI / n)).astype(np.int64) % n
    )
    mass_band = np.diff(np.concatenate([[0.0], curves.levels]))
    ids = sector * (k + 1) + band
    counts = np.bincount(ids.ravel(), minlength=n * (k + 1)).reshape(n, k + 1)[:, :k]
    mass = np.where(counts > 0, mass_band[None, :] / n, 0.0)
    total = mass.sum()
    if total == 0.0:
        return out
    per_cell = np.zeros((n, k + 1))
    per_cell[:, :k] = np.where(counts > 0, mass / np.maximum(counts, 1), 0.0) / total
    out[r0:r1, c0:c1] = per_cell.ravel()[ids]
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
