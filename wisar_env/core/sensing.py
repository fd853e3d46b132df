"""Robot motion and exact swept detection for a batch of searches (the batched core).

:func:`move_robots` is the robots' obstacle slide (the scalar
:class:`~wisar_env.reference_world.ReferenceWorld` calls it too) over any number of robots
with their own time windows. :func:`detect` is its swept detection for ``B`` searches at
once: a broad phase of bounding circles gives the (search, robot, item) pairs that may
touch, and one vectorised closed form (:func:`pair_contact_times`, the arithmetic of
:func:`~wisar_env.geometry.first_contact_times` per pair) times them exactly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from wisar_env.geometry import NEVER, circle_entry, clamp_to_extent

__all__ = ["detect", "move_robots", "pair_contact_times"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
Pieces = tuple[F64, F64, F64, F64]
_EPS_M = 1e-6  # stand-off from an obstacle boundary after a contact, m


def _dist(points_m: F64, refs_m: F64) -> F64:
    """(n, S) distances between points and references (C-contiguous (., 2) float64)."""
    zp = np.ascontiguousarray(points_m).view(np.complex128)  # (n, 1)
    zr = np.ascontiguousarray(refs_m).view(np.complex128).ravel()  # (S,)
    return np.abs(zp - zr)


def move_robots(
    p0: F64, vel: F64, t0: F64, h: F64, centers: F64, radii: F64,
    extent: tuple[float, float, float, float],
) -> tuple[Pieces, F64, F64]:  # fmt: skip
    """Robot motion over ``[t0, t0 + h]`` per robot.

    Robots move straight at their velocities, clamped to the map; a robot whose path would
    enter an obstacle stops on its boundary and slides along the tangent for the rest of the
    step (the inward velocity component removed).

    Args:
        p0, vel: (n, 2) start positions, m, and velocities, m/s.
        t0, h: (n,) window start and length, s.
        centers, radii: (m, 2), (m,) obstacles.
        extent: ``(xmin, xmax, ymin, ymax)``.

    Returns:
        ``(pieces, centre, radius)``: pieces = times (n, 2) and positions (n, 2, 2) of the
        start / end of two straight pieces (the second is empty without a slide); every
        robot's path lies within ``radius`` (n,) of ``centre`` (n, 2) (the broad phases).
    """
    lo = np.array([extent[0], extent[2]])
    hi = np.array([extent[1], extent[3]])
    end = np.clip(p0 + vel * h[:, None], lo, hi)
    centre = 0.5 * (p0 + end)
    chord = np.hypot(end[:, 0] - p0[:, 0], end[:, 1] - p0[:, 1])
    radius = 0.5 * chord
    t1 = t0 + h
    mid, last, tmid = end, end, t1
    if radii.shape[0]:
        dist = _dist(centre, centers)  # (n, m)
        near = dist <= radius[:, None] + radii
        rows = np.nonzero(near.any(axis=1))[0]
        if rows.size:
            cols = np.nonzero(near[rows].any(axis=0))[0]
            d = end[rows] - p0[rows]
            tau, j = circle_entry(p0[rows], d, centers[cols], radii[cols])
            hit = tau <= 1.0
            if hit.any():
                rows, tau, j, d = rows[hit], tau[hit], cols[j[hit]], d[hit]
                tc = np.maximum(tau - _EPS_M / np.hypot(d[:, 0], d[:, 1]), 0.0)
                q = p0[rows] + tc[:, None] * d
                nrm = q - centers[j]
                nrm /= np.hypot(nrm[:, 0], nrm[:, 1])[:, None]
                rem = (1.0 - tc)[:, None] * d
                slide = rem - np.sum(rem * nrm, axis=1)[:, None] * nrm  # inward part removed
                d2 = clamp_to_extent(q + slide, extent) - q
                radius[rows] = 1.5 * chord[rows]  # the slide stays within 1.5 chords
                cols = np.nonzero((dist[rows] <= radius[rows, None] + radii).any(axis=0))[0]
                tau2, _ = circle_entry(q, d2, centers[cols], radii[cols])
                l2 = np.hypot(d2[:, 0], d2[:, 1])
                t2 = np.where(
                    tau2 <= 1.0, np.maximum(tau2 - _EPS_M / np.maximum(l2, 1e-300), 0.0), 1.0
                )
                mid, last = end.copy(), end.copy()
                mid[rows] = q
                last[rows] = q + t2[:, None] * d2
                tmid = t1.copy()
                tmid[rows] = t0[rows] + tc * h[rows]
    pieces = (
        np.column_stack([t0, tmid]),
        np.column_stack([tmid, t1]),
        np.stack([p0, mid], axis=1),
        np.stack([mid, last], axis=1),
    )
    return pieces, centre, radius


def pair_contact_times(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, b_t0: F64, b_t1: F64, b_p0: F64, b_p1: F64,
    radius_m: F64,
) -> F64:  # fmt: skip
    """Earliest contact of each pair: A pieces (E, P) against one B piece (E,) each.

    The closed form of :func:`~wisar_env.geometry.first_contact_times`, element by element.

    Returns:
        (E,) earliest time within ``radius_m`` (E,), s, or ``inf``.
    """
    lo = np.maximum(a_t0, b_t0[:, None])  # (E, P)
    hi = np.minimum(a_t1, b_t1[:, None])
    dur_a = a_t1 - a_t0
    inv_a = np.divide(1.0, dur_a, out=np.zeros_like(dur_a), where=dur_a > 0.0)
    dur_b = b_t1 - b_t0
    inv_b = np.divide(1.0, dur_b, out=np.zeros_like(dur_b), where=(dur_b > 0.0) & (dur_b < NEVER))
    va = (a_p1 - a_p0) * inv_a[..., None]  # (E, P, 2)
    vb = (b_p1 - b_p0) * inv_b[:, None]  # (E, 2)
    sa = lo - a_t0
    sb = lo - b_t0[:, None]
    dpx = a_p0[..., 0] + va[..., 0] * sa - b_p0[:, None, 0] - vb[:, None, 0] * sb
    dpy = a_p0[..., 1] + va[..., 1] * sa - b_p0[:, None, 1] - vb[:, None, 1] * sb
    dvx = va[..., 0] - vb[:, None, 0]
    dvy = va[..., 1] - vb[:, None, 1]
    a = dvx * dvx + dvy * dvy
    b = dpx * dvx + dpy * dvy
    c = dpx * dpx + dpy * dpy - np.square(radius_m)[:, None]
    safe_a = np.where(a > 0.0, a, 1.0)
    span = hi - lo
    tau_min = np.clip(-b / safe_a, 0.0, np.maximum(span, 0.0))
    hit = (span >= 0.0) & (c + tau_min * (2.0 * b + a * tau_min) <= 0.0)
    disc = np.maximum(b * b - a * c, 0.0)
    tau = np.where(c <= 0.0, 0.0, np.minimum((-b - np.sqrt(disc)) / safe_a, tau_min))
    return np.asarray(np.where(hit, lo + tau, np.inf).min(axis=1))


def detect(
    pieces: Pieces, centre: F64, radius: F64, items: Pieces, item_ref: F64, item_within: F64,
    item_radius: F64, live: B8,
) -> F64:  # fmt: skip
    """First contact of every (search, item) over all its robots.

    Args:
        pieces: Robot pieces with leading axes (B, n): times (B, n, P), positions
            (B, n, P, 2).
        centre, radius: (B, n, 2), (B, n) bounding circles of the robot paths.
        items: Item pieces ``(t0, t1, p0, p1)``: (B, S), (B, S), (B, S, 2), (B, S, 2).
        item_ref, item_within: (B, S, 2), (B, S) bounding circles of the item paths, the
            contact radius included.
        item_radius: (B, S) contact radius, m.
        live: (B, S) items to test.

    Returns:
        (B, S) earliest contact time, s, ``inf`` where none.
    """
    nb, s = live.shape
    out = np.full((nb, s), np.inf)
    dx = centre[:, :, None, 0] - item_ref[:, None, :, 0]
    dy = centre[:, :, None, 1] - item_ref[:, None, :, 1]
    reach = radius[:, :, None] + item_within[:, None, :]
    near = (dx * dx + dy * dy <= reach * reach) & live[:, None, :]  # (B, n, S)
    bi, ri, si = np.nonzero(near)
    if bi.size == 0:
        return out
    t0, t1, p0, p1 = items
    first = pair_contact_times(
        pieces[0][bi, ri], pieces[1][bi, ri], pieces[2][bi, ri], pieces[3][bi, ri],
        t0[bi, si], t1[bi, si], p0[bi, si], p1[bi, si], item_radius[bi, si],
    )  # fmt: skip
    np.minimum.at(out, (bi, si), first)
    return out
