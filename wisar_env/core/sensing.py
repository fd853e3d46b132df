"""Robot motion and exact swept detection for a batch of searches: compiled kernels.

:func:`move_robots` is the robots' obstacle slide (the tests' oracle has its own,
``tests.oracle.motion.move_robots``, compared with it) over any number of robots
with their own time windows. :func:`sense` is its swept detection for ``B`` searches at
once: for every (search, robot, item) a broad phase of bounding circles, then, for the pairs
that may touch, the closed form of :func:`~wisar_env.geometry.first_contact_times` per pair of
straight pieces (:func:`first_contact`), which times them exactly. Each is one kernel call
(:mod:`wisar_env._jit`): a loop over robots or searches with the scalar arithmetic of
the first version, operation for operation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg, batched, kernel, prange
from wisar_env.geometry import NEVER, segment_circle_entry

__all__ = ["TeamMove", "first_contact", "move_robots", "sense"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
Pieces = tuple[F64, F64, F64, F64]
_EPS_M = 1e-6  # stand-off from an obstacle boundary after a contact, m


@dataclass(frozen=True, slots=True, eq=False)
class TeamMove:
    """The robots' motion over one step of ``B`` searches (:func:`move_robots`): what a
    detector reads (:mod:`wisar_env.models`).

    Attributes:
        pieces: The straight pieces of each robot's path: start / end times (B, n, P) each,
            start / end positions (B, n, P, 2) each.
        centre_m, radius_m: (B, n, 2), (B, n) a circle holding each robot's path.
        robots_m, vel_mps: (B, n, 2) the positions at the end and the mean velocities.
    """

    pieces: Pieces
    centre_m: F64
    radius_m: F64
    robots_m: F64
    vel_mps: F64


@batched
def _move(
    p0: F64, vel: F64, t0: F64, h: F64, centers: F64, radii: F64, xmin: float, xmax: float,
    ymin: float, ymax: float, times: F64, pos: F64, centre: F64, radius: F64,
) -> None:  # fmt: skip
    """Fill the pieces' ``times`` (n, 3) (start, slide start, end), ``pos`` (n, 3, 2) and the
    bounding circles ``centre`` (n, 2), ``radius`` (n,) of every robot's path."""
    for r in prange(p0.shape[0]):
        x0, y0 = p0[r, 0], p0[r, 1]
        ex = min(max(x0 + vel[r, 0] * h[r], xmin), xmax)
        ey = min(max(y0 + vel[r, 1] * h[r], ymin), ymax)
        cx, cy = 0.5 * (x0 + ex), 0.5 * (y0 + ey)
        chord = math.hypot(ex - x0, ey - y0)
        t1 = t0[r] + h[r]
        times[r, 0], times[r, 1], times[r, 2] = t0[r], t1, t1
        pos[r, 0, 0], pos[r, 0, 1] = x0, y0
        pos[r, 1, 0], pos[r, 1, 1] = ex, ey
        pos[r, 2, 0], pos[r, 2, 1] = ex, ey
        centre[r, 0], centre[r, 1] = cx, cy
        radius[r] = 0.5 * chord
        dx, dy = ex - x0, ey - y0
        tau, j = segment_circle_entry(x0, y0, dx, dy, centers, radii, cx, cy, 0.5 * chord)
        if not tau <= 1.0:
            continue
        # stop _EPS_M before the boundary, then slide along the tangent (inward part removed)
        tc = max(tau - _EPS_M / math.hypot(dx, dy), 0.0)
        qx, qy = x0 + tc * dx, y0 + tc * dy
        nx, ny = qx - centers[j, 0], qy - centers[j, 1]
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        remx, remy = (1.0 - tc) * dx, (1.0 - tc) * dy
        inward = remx * nx + remy * ny
        sx, sy = remx - inward * nx, remy - inward * ny
        d2x = min(max(qx + sx, xmin), xmax) - qx
        d2y = min(max(qy + sy, ymin), ymax) - qy
        radius[r] = 1.5 * chord  # the slide stays within 1.5 chords of the centre
        tau2, _ = segment_circle_entry(qx, qy, d2x, d2y, centers, radii, cx, cy, 1.5 * chord)
        t2 = 1.0
        if tau2 <= 1.0:
            t2 = max(tau2 - _EPS_M / max(math.hypot(d2x, d2y), 1e-300), 0.0)
        times[r, 1] = t0[r] + tc * h[r]
        pos[r, 1, 0], pos[r, 1, 1] = qx, qy
        pos[r, 2, 0], pos[r, 2, 1] = qx + t2 * d2x, qy + t2 * d2y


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
    n = p0.shape[0]
    times, pos = np.empty((n, 3)), np.empty((n, 3, 2))
    centre, radius = np.empty((n, 2)), np.empty(n)
    xmin, xmax, ymin, ymax = map(float, extent)
    _move(arg(p0), arg(vel), arg(t0), arg(h), arg(centers), arg(radii), xmin, xmax, ymin,
          ymax, times, pos, centre, radius)  # fmt: skip
    pieces = (times[:, :2], times[:, 1:], pos[:, :2], pos[:, 1:])
    return pieces, centre, radius


@kernel
def _contact(
    a_t0: float, a_t1: float, a_x0: float, a_y0: float, a_x1: float, a_y1: float,
    b_t0: float, b_t1: float, b_x0: float, b_y0: float, b_x1: float, b_y1: float,
    radius_m: float,
) -> float:  # fmt: skip
    """Earliest time two straight pieces come within ``radius_m``, ``inf`` if never: the
    closed form of :func:`~wisar_env.geometry.first_contact_times` for one pair (a B piece
    lasting ``NEVER`` or longer stands still)."""
    lo, hi = max(a_t0, b_t0), min(a_t1, b_t1)
    dur_a, dur_b = a_t1 - a_t0, b_t1 - b_t0
    inv_a = 1.0 / dur_a if dur_a > 0.0 else 0.0
    inv_b = 1.0 / dur_b if dur_b > 0.0 and dur_b < NEVER else 0.0
    vax, vay = (a_x1 - a_x0) * inv_a, (a_y1 - a_y0) * inv_a
    vbx, vby = (b_x1 - b_x0) * inv_b, (b_y1 - b_y0) * inv_b
    sa, sb = lo - a_t0, lo - b_t0
    dpx = a_x0 + vax * sa - b_x0 - vbx * sb
    dpy = a_y0 + vay * sa - b_y0 - vby * sb
    dvx, dvy = vax - vbx, vay - vby
    a = dvx * dvx + dvy * dvy
    b = dpx * dvx + dpy * dvy
    c = dpx * dpx + dpy * dpy - radius_m * radius_m
    safe_a = a if a > 0.0 else 1.0
    span = hi - lo
    tau_min = min(max(-b / safe_a, 0.0), max(span, 0.0))
    if not (span >= 0.0 and c + tau_min * (2.0 * b + a * tau_min) <= 0.0):
        return math.inf
    if c <= 0.0:
        return lo
    disc = max(b * b - a * c, 0.0)
    return lo + min((-b - math.sqrt(disc)) / safe_a, tau_min)


@kernel
def first_contact(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, b_t0: float, b_t1: float, b_x0: float,
    b_y0: float, b_x1: float, b_y1: float, radius_m: float,
) -> float:  # fmt: skip
    """Earliest time a robot's straight pieces (times (P,), positions (P, 2)) come within
    ``radius_m`` of one item piece, ``inf`` if never (:func:`_contact` per piece): the closed
    form of :func:`~wisar_env.geometry.first_contact_times` for one pair of movers."""
    first = math.inf
    for p in range(a_t0.shape[0]):
        first = min(first, _contact(a_t0[p], a_t1[p], a_p0[p, 0], a_p0[p, 1], a_p1[p, 0],
                                    a_p1[p, 1], b_t0, b_t1, b_x0, b_y0, b_x1, b_y1,
                                    radius_m))  # fmt: skip
    return first


@kernel
def _search_contacts(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, centre: F64, radius: F64, b_t0: F64,
    b_t1: F64, b_p0: F64, b_p1: F64, ref: F64, within: F64, item_radius: F64, live: B8,
    out: F64,
) -> None:  # fmt: skip
    """One search's first contacts: robot pieces (n, P), bounding circles (n, 2), (n,);
    items (S,), (S, 2); ``out`` (S,)."""
    for s in range(live.shape[0]):
        first = math.inf
        if live[s]:
            for i in range(a_t0.shape[0]):
                dx = centre[i, 0] - ref[s, 0]
                dy = centre[i, 1] - ref[s, 1]
                reach = radius[i] + within[s]
                if not dx * dx + dy * dy <= reach * reach:
                    continue  # the broad phase: the bounding circles do not meet
                first = min(first, first_contact(
                    a_t0[i], a_t1[i], a_p0[i], a_p1[i], b_t0[s], b_t1[s], b_p0[s, 0],
                    b_p0[s, 1], b_p1[s, 0], b_p1[s, 1], item_radius[s],
                ))  # fmt: skip
        out[s] = first


@batched
def _sense(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, centre: F64, radius: F64, knot_t: F64,
    knot_m: F64, clue_m: F64, clue_t: F64, n_clues: NDArray[np.int64], clue_found: B8,
    centers: F64, obstacle_r: F64, known: B8, r_target: float, r_clue: float, out: F64,
) -> None:  # fmt: skip
    """Fill ``out`` (B, S) with the first contact of every item of every search: the person's
    pieces between its knots (B, Q) (Q - 1 of them), the clue slots (B, C) (dropped and not
    found yet) and the obstacles (m) (not known yet), in that order."""
    nb, q = knot_t.shape[0], knot_t.shape[1] - 1
    cap, m = clue_t.shape[1], centers.shape[0]
    size = q + cap + m
    for b in prange(nb):
        it0, it1 = np.empty(size), np.empty(size)
        ip0, ip1, ref = np.empty((size, 2)), np.empty((size, 2)), np.empty((size, 2))
        within, irad = np.empty(size), np.empty(size)
        live = np.empty(size, dtype=np.bool_)
        for j in range(q):  # the person moves straight between knots
            it0[j], it1[j] = knot_t[b, j], knot_t[b, j + 1]
            x0, y0 = knot_m[b, j, 0], knot_m[b, j, 1]
            x1, y1 = knot_m[b, j + 1, 0], knot_m[b, j + 1, 1]
            ip0[j, 0], ip0[j, 1], ip1[j, 0], ip1[j, 1] = x0, y0, x1, y1
            ref[j, 0], ref[j, 1] = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            irad[j] = r_target
            within[j] = r_target + 0.5 * math.hypot(x1 - x0, y1 - y0)
            live[j] = True
        for c in range(cap):  # a clue lies still from its drop on
            k = q + c
            it0[k], it1[k] = clue_t[b, c], NEVER
            for d in range(2):
                ip0[k, d] = ip1[k, d] = ref[k, d] = clue_m[b, c, d]
            irad[k] = within[k] = r_clue
            live[k] = c < n_clues[b] and not clue_found[b, c]
        for j in range(m):  # an obstacle is met on touching its grown circle
            k = q + cap + j
            it0[k], it1[k] = -NEVER, NEVER
            for d in range(2):
                ip0[k, d] = ip1[k, d] = ref[k, d] = centers[j, d]
            irad[k] = within[k] = obstacle_r[j]
            live[k] = not known[b, j]
        _search_contacts(a_t0[b], a_t1[b], a_p0[b], a_p1[b], centre[b], radius[b], it0, it1,
                         ip0, ip1, ref, within, irad, live, out[b])  # fmt: skip


def sense(
    pieces: Pieces, centre: F64, radius: F64, knot_t: F64, knot_m: F64, clue_m: F64,
    clue_t: F64, n_clues: NDArray[np.int64], clue_found: B8, centers: F64, obstacle_r: F64,
    known: B8, r_target: float, r_clue: float,
) -> tuple[F64, F64, F64]:  # fmt: skip
    """A step's detections, the first contact of every item of every search with any of its
    robots (:func:`first_contact` after a broad phase): the person's path
    (knots ``knot_t`` (B, Q), ``knot_m`` (B, Q, 2), within ``r_target``), the dropped clues
    not found yet (``clue_m`` (B, C, 2) dropped at ``clue_t`` (B, C), the first ``n_clues``
    (B,), within ``r_clue``) and the obstacles not known yet (``centers`` (m, 2), touched
    within ``obstacle_r`` (m,)).

    Returns:
        ``(t_target, clue_first, obstacle_first)``: (B,), (B, C), (B, m) first contact
        times, s, ``inf`` where none.
    """
    nb, q = knot_t.shape[0], knot_t.shape[1] - 1
    cap = clue_t.shape[1]
    out = np.empty((nb, q + cap + centers.shape[0]))
    (a_t0, a_t1, a_p0, a_p1) = pieces
    _sense(arg(a_t0), arg(a_t1), arg(a_p0), arg(a_p1), arg(centre), arg(radius), arg(knot_t),
           arg(knot_m), arg(clue_m), arg(clue_t), arg(n_clues, np.int64),
           arg(clue_found, np.bool_), arg(centers), arg(obstacle_r), arg(known, np.bool_),
           float(r_target), float(r_clue), out)  # fmt: skip
    t_target = out[:, :q].min(axis=1) if q else np.full(nb, np.inf)
    return t_target, out[:, q : q + cap], out[:, q + cap :]
