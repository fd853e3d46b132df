"""Exact geometry of piecewise-linear motion: swept detection and circle contact.

Within one env step every mover (robot, target) moves along straight pieces at constant
velocity, so the closest approach of two movers over a common time window has a closed form
(minimise ``|dp + tau dv|`` over ``tau``) and no step size can skip a detection
([M11] §VI-B detection radii). Static things (clues, obstacle centres) are movers with zero
velocity.

A *piece* is ``(t_start, t_end, p_start, p_end)``; an empty time window is written
``t_start = NEVER, t_end = -NEVER`` (finite, so no inf - inf arithmetic). All lengths are m,
times s, arrays float64.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg, kernel, stage

__all__ = [
    "NEVER",
    "circle_entry",
    "clamp_to_extent",
    "first_contact_times",
    "push_out_of_circles",
    "segment_circle_entry",
]

#: Sentinel time for "never" (finite so that products stay finite).
NEVER = 1e18

F64 = NDArray[np.float64]


def first_contact_times(
    a_t0: F64,
    a_t1: F64,
    a_p0: F64,
    a_p1: F64,
    b_t0: F64,
    b_t1: F64,
    b_p0: F64,
    b_p1: F64,
    radius_m: F64 | float,
) -> F64:
    """Earliest time each A mover comes within ``radius_m`` of each B mover.

    Both move linearly on each of their pieces; the pair is tested on every overlap of an A
    piece with a B piece, exactly (closed-form closest approach, then the first root of
    ``|dp + tau dv| = R``).

    Args:
        a_t0, a_t1: (n, P) start / end times of the A pieces, s.
        a_p0, a_p1: (n, P, 2) start / end positions of the A pieces, m.
        b_t0, b_t1: (S,) start / end times of the B pieces (``NEVER, -NEVER``: absent), s.
        b_p0, b_p1: (S, 2) start / end positions of the B pieces, m.
        radius_m: Scalar or (S,) contact radius per B piece, m.

    Returns:
        (n, S) earliest contact time, s, or ``inf`` where there is none.
    """
    lo = np.maximum(a_t0[:, :, None], b_t0)  # (n, P, S)
    hi = np.minimum(a_t1[:, :, None], b_t1)
    dur_a = a_t1 - a_t0
    inv_a = np.divide(1.0, dur_a, out=np.zeros_like(dur_a), where=dur_a > 0.0)
    dur_b = b_t1 - b_t0
    inv_b = np.divide(1.0, dur_b, out=np.zeros_like(dur_b), where=(dur_b > 0.0) & (dur_b < NEVER))
    va = (a_p1 - a_p0) * inv_a[..., None]  # (n, P, 2)
    vb = (b_p1 - b_p0) * inv_b[:, None]  # (S, 2)
    sa = lo - a_t0[:, :, None]
    sb = lo - b_t0
    dpx = a_p0[:, :, None, 0] + va[:, :, None, 0] * sa - b_p0[:, 0] - vb[:, 0] * sb
    dpy = a_p0[:, :, None, 1] + va[:, :, None, 1] * sa - b_p0[:, 1] - vb[:, 1] * sb
    dvx = va[:, :, None, 0] - vb[:, 0]
    dvy = va[:, :, None, 1] - vb[:, 1]
    a = dvx * dvx + dvy * dvy
    b = dpx * dvx + dpy * dvy
    c = dpx * dpx + dpy * dpy - np.square(radius_m)
    safe_a = np.where(a > 0.0, a, 1.0)
    span = hi - lo
    tau_min = np.clip(-b / safe_a, 0.0, np.maximum(span, 0.0))
    hit = (span >= 0.0) & (c + tau_min * (2.0 * b + a * tau_min) <= 0.0)  # closest approach
    if not hit.any():
        return np.full((a.shape[0], a.shape[2]), np.inf)
    disc = np.maximum(b * b - a * c, 0.0)
    tau = np.where(c <= 0.0, 0.0, np.minimum((-b - np.sqrt(disc)) / safe_a, tau_min))
    return np.where(hit, lo + tau, np.inf).min(axis=1)


def circle_entry(
    p0: F64, d: F64, centers_m: F64, radii_m: F64, tol_m: float = 1e-7
) -> tuple[F64, NDArray[np.intp]]:
    """First circle each segment ``p0 + tau d``, ``tau in [0, 1]``, enters.

    A segment enters a circle when it gets closer than ``radius - tol_m`` to its centre while
    moving inwards; one that starts on a boundary and moves along or away does not.

    Args:
        p0: (n, 2) segment starts, m (outside every circle).
        d: (n, 2) segment displacements, m.
        centers_m: (m, 2) circle centres, m.
        radii_m: (m,) radii, m.
        tol_m: Penetration tolerated before a contact counts, m.

    Returns:
        ``(tau, index)``: (n,) entry fraction in ``[0, 1]`` (``inf`` if none) and (n,) index
        of the circle entered (0 where none).
    """
    if centers_m.shape[0] == 0:
        return np.full(p0.shape[0], np.inf), np.zeros(p0.shape[0], dtype=np.intp)
    wx = p0[:, None, 0] - centers_m[:, 0]  # (n, m)
    wy = p0[:, None, 1] - centers_m[:, 1]
    dx, dy = d[:, None, 0], d[:, None, 1]
    a = dx * dx + dy * dy
    b = wx * dx + wy * dy
    c = wx * wx + wy * wy - radii_m * radii_m
    safe_a = np.where(a > 0.0, a, 1.0)
    tau_min = np.clip(-b / safe_a, 0.0, 1.0)
    mx, my = wx + tau_min * dx, wy + tau_min * dy
    deep = mx * mx + my * my < (radii_m - tol_m) ** 2
    enters = deep & (b < 0.0)
    if not enters.any():
        return np.full(p0.shape[0], np.inf), np.zeros(p0.shape[0], dtype=np.intp)
    root = (-b - np.sqrt(np.maximum(b * b - a * c, 0.0))) / safe_a
    tau = np.where(enters, np.maximum(root, 0.0), np.inf)
    idx = np.argmin(tau, axis=1)
    return tau[np.arange(p0.shape[0]), idx], idx


@kernel
def segment_circle_entry(
    px: float, py: float, dx: float, dy: float, centers: F64, radii: F64, cx: float,
    cy: float, reach: float, known: NDArray[np.bool_] | None = None, tol_m: float = 1e-7,
) -> tuple[float, int]:  # fmt: skip
    """:func:`circle_entry` for one segment ``p + tau d``, ``tau in [0, 1]``, as a kernel:
    ``(tau, index)`` of the first circle it enters, ``(inf, -1)`` if none, among the circles
    within ``reach + radius`` of ``(cx, cy)`` (a broad phase; ``reach = inf`` tries them
    all) and, with ``known`` (m,), among those it marks only. The same arithmetic as
    :func:`circle_entry`, so the same result bit for bit."""
    best, first = math.inf, -1
    a = dx * dx + dy * dy
    safe_a = a if a > 0.0 else 1.0
    for j in range(radii.shape[0]):
        if known is not None and not known[j]:
            continue
        if reach < math.inf and math.hypot(cx - centers[j, 0], cy - centers[j, 1]) > (
            reach + radii[j]
        ):
            continue
        wx, wy, r = px - centers[j, 0], py - centers[j, 1], radii[j]
        b = wx * dx + wy * dy
        if b >= 0.0:  # moving along or away
            continue
        tau_min = min(max(-b / safe_a, 0.0), 1.0)
        mx, my = wx + tau_min * dx, wy + tau_min * dy
        if not mx * mx + my * my < (r - tol_m) * (r - tol_m):  # passes outside
            continue
        c = wx * wx + wy * wy - r * r
        tau = max((-b - math.sqrt(max(b * b - a * c, 0.0))) / safe_a, 0.0)
        if tau < best:
            best, first = tau, j
    return best, first


def clamp_to_extent(points_m: F64, extent_m: tuple[float, float, float, float]) -> F64:
    """(..., 2) points clamped into the rectangle ``(xmin, xmax, ymin, ymax)``."""
    xmin, xmax, ymin, ymax = extent_m
    out = np.empty_like(points_m)
    np.clip(points_m[..., 0], xmin, xmax, out=out[..., 0])
    np.clip(points_m[..., 1], ymin, ymax, out=out[..., 1])
    return out


def push_out_of_circles(
    points_m: F64, centers_m: F64, radii_m: F64, margin_m: float = 0.0, passes: int = 4
) -> F64:
    """(n, 2) points moved radially out of any circle grown by ``margin_m`` (deployment).

    Each pass moves every point inside a circle to the first such circle's grown boundary; a
    few passes settle points between overlapping circles.
    """
    p = np.array(points_m, dtype=np.float64, copy=True)
    if centers_m.shape[0] == 0:
        return p
    _push_all(p, arg(centers_m), arg(radii_m), float(margin_m), int(passes))
    return p


@stage
def _push_point(p: F64, i: int, centers: F64, radii: F64, margin: float, passes: int) -> None:
    """Point ``i`` of ``p`` out of the circles grown by ``margin``, in place (``passes``
    times at most: to the first circle holding it, along the ray from its centre)."""
    for _ in range(passes):
        hit, wx, wy, d = -1, 0.0, 0.0, 0.0
        for j in range(centers.shape[0]):
            wx, wy = p[i, 0] - centers[j, 0], p[i, 1] - centers[j, 1]
            d = math.sqrt(wx * wx + wy * wy)
            if d < radii[j] + margin:
                hit = j
                break
        if hit < 0:
            return
        s = max(d, 1e-12)
        ux, uy = (1.0, 0.0) if d < 1e-12 else (wx / s, wy / s)
        grown = (radii[hit] + margin) * (1.0 + 1e-9) + 1e-6
        p[i, 0] = centers[hit, 0] + ux * grown
        p[i, 1] = centers[hit, 1] + uy * grown


@kernel
def _push_all(p: F64, centers: F64, radii: F64, margin: float, passes: int) -> None:
    """:func:`push_out_of_circles` in place."""
    for i in range(p.shape[0]):
        _push_point(p, i, centers, radii, margin, passes)


@kernel
def _settle(p: F64, centers: F64, radii: F64, extent: F64, margin: float) -> bool:
    """Up to three rounds of :func:`push_out_of_circles` then the clamp to ``extent``
    (xmin, xmax, ymin, ymax) on every point of ``p``, in place, until none lies strictly
    inside a circle; returns whether that was reached."""
    for _ in range(3):
        for i in range(p.shape[0]):
            _push_point(p, i, centers, radii, margin, 4)
            p[i, 0] = min(max(p[i, 0], extent[0]), extent[1])
            p[i, 1] = min(max(p[i, 1], extent[2]), extent[3])
        inside = False
        for i in range(p.shape[0]):
            for j in range(centers.shape[0]):
                if math.hypot(p[i, 0] - centers[j, 0], p[i, 1] - centers[j, 1]) < radii[j]:
                    inside = True
        if not inside:
            return True
    return False


def place_outside(
    points_m: F64,
    centers_m: F64,
    radii_m: F64,
    extent_m: tuple[float, float, float, float],
    margin_m: float,
    fallback_m: F64,
) -> F64:
    """(n, 2) start positions inside the map and outside every circle.

    Clamp to the map first, then push out radially and clamp again: an obstacle that crosses
    the map edge could otherwise push a point off the map and the clamp put it back inside.
    A point still inside a circle after that moves to the nearest free point among 64 on each
    grown circle that lies on the map; if there is none it takes ``fallback_m`` (the LKP, which
    the layout check keeps outside every obstacle).

    Args:
        points_m: (n, 2) wanted positions, m.
        centers_m, radii_m: (m, 2) and (m,) circles.
        extent_m: ``(xmin, xmax, ymin, ymax)`` of the map.
        margin_m: Clearance from a circle's boundary, m.
        fallback_m: (2,) a free position on the map.

    Returns:
        (n, 2) positions with ``|p - c_j| >= r_j`` for every circle and inside ``extent_m``.
    """
    p = np.ascontiguousarray(clamp_to_extent(np.asarray(points_m, dtype=np.float64), extent_m))
    if centers_m.shape[0] == 0 or p.shape[0] == 0:
        return p
    if _settle(p, arg(centers_m), arg(radii_m), np.asarray(extent_m, dtype=np.float64),
               float(margin_m)):  # fmt: skip
        return p
    inside = _inside_any(p, centers_m, radii_m)
    ang = np.arange(64) * (2.0 * np.pi / 64)
    ring = np.column_stack([np.cos(ang), np.sin(ang)])  # (64, 2)
    grown = radii_m * (1.0 + 1e-9) + margin_m + 1e-6
    cand = (centers_m[:, None, :] + grown[:, None, None] * ring[None]).reshape(-1, 2)
    xmin, xmax, ymin, ymax = extent_m
    on_map = (
        (cand[:, 0] >= xmin) & (cand[:, 0] <= xmax) & (cand[:, 1] >= ymin) & (cand[:, 1] <= ymax)
    )
    cand = cand[on_map]
    cand = cand[~_inside_any(cand, centers_m, radii_m)] if cand.shape[0] else cand
    for i in np.flatnonzero(inside):
        if cand.shape[0] == 0:
            p[i] = fallback_m
            continue
        k = int(np.argmin(np.hypot(cand[:, 0] - p[i, 0], cand[:, 1] - p[i, 1])))
        p[i] = cand[k]
    return p


def _inside_any(points_m: F64, centers_m: F64, radii_m: F64) -> NDArray[np.bool_]:
    """(n,) whether each point lies strictly inside any circle."""
    w = points_m[:, None, :] - centers_m[None]
    return np.asarray((np.hypot(w[..., 0], w[..., 1]) < radii_m).any(axis=1), dtype=bool)
