"""The lost person's motion over a batch of searches (the batched core), as kernels.

The rules are those of :mod:`wisar_env.target` (perturbations, shelter seeking, slope ahead
over ``slope_length_m``, obstacle slide, edge reflection, clue drops; see its docstring),
written once as scalar code in the kernel :func:`move_people`, a loop over the ``B``
searches, whose pieces are kernels too (:mod:`wisar_env.core._jit`): :func:`slope_speed`
(over :func:`wisar_env.rays.height_at` and :func:`~wisar_env.rays.slope_factor`, the
prediction's own), :func:`passable_heading`, :func:`nearest_shelter`,
:func:`edge_exit`, :func:`walk` and :func:`~wisar_env.geometry.segment_circle_entry`.
:func:`advance_person` around them allocates the outputs and calls :func:`move_people` once.
The randomness is drawn at reset (:func:`draw_person`): the nominal speed and heading and a
table of standard normals, one pair per perturbation of the episode, in the order the scalar
code draws them from the target stream, so a step needs no generator.

Shapes: ``B`` searches, ``S`` sub-intervals of a phase, ``Q`` knots. Units m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wisar_env.core._jit import arg, kernel, prange
from wisar_env.core.params import CoreParams
from wisar_env.geometry import segment_circle_entry
from wisar_env.rays import height_at, slope_factor

__all__ = ["Person", "PersonMove", "advance_person", "draw_person"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
_EPS_M = 1e-6  # stand-off from a circle boundary after a contact, m (as target.py)
_MAX_CONTACTS = 8  # contacts handled per sub-interval (as target.py)
_TURN_STEP_RAD = math.radians(15.0)
_N_TURNS = 12  # turns tried each way, up to 180 deg


@dataclass(frozen=True, slots=True, eq=False)
class Person:
    """The person in every search, (B,) arrays.

    Attributes:
        x_m, y_m, heading_rad, nominal_mps, speed_mps: As :class:`wisar_env.target.TargetState`.
        sheltered, blocked: Flags, as there.
        normals: (B, 2 * n_perturb) standard normals drawn at reset (speed, heading) pairs.
    """

    x_m: F64
    y_m: F64
    heading_rad: F64
    nominal_mps: F64
    speed_mps: F64
    sheltered: B8
    blocked: B8
    normals: F64

    def take(self, idx: NDArray[np.intp]) -> Person:
        """The searches ``idx`` only."""
        return Person(*(getattr(self, f)[idx] for f in _FIELDS))

    def put(self, idx: NDArray[np.intp], other: Person) -> Person:
        """A copy with the searches ``idx`` replaced by ``other``."""
        out = []
        for f in _FIELDS:
            arr = getattr(self, f).copy()
            arr[idx] = getattr(other, f)
            out.append(arr)
        return Person(*out)


_FIELDS = ("x_m", "y_m", "heading_rad", "nominal_mps", "speed_mps", "sheltered", "blocked",
           "normals")  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class PersonMove:
    """The path over one phase.

    Attributes:
        knot_t: (B, Q) knot times (padding repeats the last knot), s.
        knot_m: (B, Q, 2) positions at the knots; straight lines in between, m.
        n_knots: (B,) knots used.
        drop: (B, S) a clue was dropped at ``drop_t`` (B, S), at ``drop_m`` (B, S, 2).
    """

    knot_t: F64
    knot_m: F64
    n_knots: NDArray[np.intp]
    drop: B8
    drop_t: F64
    drop_m: F64


def draw_person(
    params: CoreParams,
    rngs: list[np.random.Generator],
    speed_mps: F64 | None = None,
    heading_rad: F64 | None = None,
) -> Person:
    """The person at the LKP at t = 0 in each search ([M11] §VI-A), with its draws.

    Args:
        params: The scenario.
        rngs: One target stream per search; each draws, in this order, the speed uniform,
            the heading and the perturbation normals (the order of :mod:`wisar_env.target`).
        speed_mps, heading_rad: Optional (B,) overrides (NaN: the config's or drawn).

    Returns:
        The initial person of every search.
    """
    tg = params.config.target
    b = len(rngs)
    drawn = np.empty((b, 2))
    normals = np.empty((b, 2 * params.n_perturb))
    for i, rng in enumerate(rngs):
        drawn[i, 0] = float(np.interp(rng.random(), params.speed_u, params.speed_v))
        drawn[i, 1] = float(rng.uniform(-math.pi, math.pi))
        normals[i] = rng.standard_normal(2 * params.n_perturb)
    v = drawn[:, 0] if tg.target_speed_mps is None else np.full(b, tg.target_speed_mps)
    h = drawn[:, 1] if tg.target_heading_rad is None else np.full(b, tg.target_heading_rad)
    if speed_mps is not None:
        v = np.where(np.isnan(speed_mps), v, speed_mps)
    if heading_rad is not None:
        h = np.where(np.isnan(heading_rad), h, heading_rad)
    prior = tg.profile.direction
    if prior is not None:  # Eq. (8), as init_target
        v = v * np.array([float(prior.relative(float(x))) for x in h])
    lkp = params.lkp_m
    no = np.zeros(b, dtype=bool)
    return Person(np.full(b, lkp[0]), np.full(b, lkp[1]), h.astype(np.float64),
                  v.astype(np.float64), v.astype(np.float64), no, no.copy(), normals)  # fmt: skip


# ----------------------------------------------------------------------------- kernels
@kernel
def slope_speed(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    x: float, y: float, heading: float,
) -> float:  # fmt: skip
    """Eq. (6) of [M11]: the speed factor of the slope ahead of ``(x, y)`` along ``heading``,
    the least-squares slope (Eq. (5)) of the heights at ``ahead_r`` (L,) m ahead, weighted by
    ``ahead_w`` (L,) 1/m; 0 where impassable.

    Args:
        law: (4,) ``max_incline_rad, max_decline_rad, q_max_incline, q_max_decline``.
    """
    ux, uy = math.cos(heading), math.sin(heading)
    tan_gamma = 0.0
    for k in range(ahead_r.shape[0]):
        r = ahead_r[k]
        h = height_at(heights, ox, oy, 1.0 / cell_m, x + r * ux, y + r * uy)
        tan_gamma += h * ahead_w[k]
    return slope_factor(math.atan(tan_gamma), law[0], law[1], law[2], law[3])


@kernel
def passable_heading(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    x: float, y: float, heading: float,
) -> float:  # fmt: skip
    """The passable heading nearest to ``heading``: itself, then 15 deg steps alternately
    left and right up to 180 deg; ``heading`` itself when none is passable."""
    if slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading) > 0.0:
        return heading
    for k in range(1, _N_TURNS + 1):
        turn = k * _TURN_STEP_RAD
        for cand in (heading + turn, heading + -turn):
            if slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, cand) > 0.0:
                return cand
    return heading


@kernel
def edge_exit(
    x: float, y: float, dx: float, dy: float, xmin: float, xmax: float, ymin: float,
    ymax: float,
) -> tuple[float, bool]:  # fmt: skip
    """Fraction of ``(dx, dy)`` after which ``(x, y)`` leaves the map (``inf`` if never), and
    whether it leaves across a y bound (else an x bound)."""
    tx = ((xmax if dx > 0.0 else xmin) - x) / dx if dx != 0.0 else math.inf
    ty = ((ymax if dy > 0.0 else ymin) - y) / dy if dy != 0.0 else math.inf
    if ty < tx:
        return max(ty, 0.0), True
    return max(tx, 0.0), False


@kernel
def walk(
    x: float, y: float, heading: float, length: float, centers: F64, radii: F64,
    extent: F64, a: float, h: float, record: bool, knot_t: F64, knot_m: F64, count: int,
) -> tuple[float, float, float, int]:  # fmt: skip
    """Walk ``length`` m from ``(x, y)`` along ``heading`` (:mod:`wisar_env.target`): a move
    that would enter an obstacle stops ``_EPS_M`` short of its boundary and goes on along the
    tangent on the heading's side; the heading component that would leave the map is
    reflected. At most ``_MAX_CONTACTS`` contacts; the rest of the move after them is lost.

    Args:
        extent: (4,) ``xmin, xmax, ymin, ymax``, m.
        a, h: Start and length of the sub-interval, s: a contact at path fraction ``f`` is
            the knot ``(a + f h, position)``.
        record: Append the contacts before the end to ``knot_t`` (Q,), ``knot_m`` (Q, 2)
            from index ``count``.

    Returns:
        ``(x, y, heading, count)`` at the end.
    """
    xmin, xmax, ymin, ymax = extent[0], extent[1], extent[2], extent[3]
    ux, uy = math.cos(heading), math.sin(heading)
    mx, my = ux, uy  # the move's direction (along a boundary while sliding)
    left = length
    for _ in range(_MAX_CONTACTS):
        dx, dy = mx * left, my * left
        tau_o, j = segment_circle_entry(x, y, dx, dy, centers, radii, x, y, math.inf)
        tau_e, on_y = edge_exit(x, y, dx, dy, xmin, xmax, ymin, ymax)
        if min(tau_o, tau_e) >= 1.0:  # the rest of the move is free
            x, y = x + dx, y + dy
            break
        if tau_o <= tau_e:  # an obstacle: stop short, then slide along its tangent
            tau = max(tau_o - _EPS_M / left, 0.0)
            x, y = x + tau * dx, y + tau * dy
            nx, ny = x - centers[j, 0], y - centers[j, 1]
            norm = math.hypot(nx, ny)
            tx, ty = -ny / norm, nx / norm
            if tx * ux + ty * uy < 0.0:
                tx, ty = -tx, -ty
            mx, my = tx, ty
        else:  # the map edge: reflect the component across it
            tau = tau_e
            x = min(max(x + tau * dx, xmin), xmax)
            y = min(max(y + tau * dy, ymin), ymax)
            if on_y:
                uy, my = -uy, -my
            else:
                ux, mx = -ux, -mx
        left = left - tau * left
        frac = 1.0 - left / length
        if record and frac < 1.0:
            knot_t[count] = a + frac * h
            knot_m[count, 0], knot_m[count, 1] = x, y
            count += 1
    return x, y, math.atan2(uy, ux), count


@kernel
def nearest_shelter(shelters: F64, x: float, y: float) -> tuple[float, float, float]:
    """``(distance, sx, sy)`` of the shelter nearest to ``(x, y)`` (``inf`` if none)."""
    best, sx, sy = math.inf, x, y
    for k in range(shelters.shape[0]):
        d = math.hypot(shelters[k, 0] - x, shelters[k, 1] - y)
        if d < best:
            best, sx, sy = d, shelters[k, 0], shelters[k, 1]
    return best, sx, sy


@kernel
def move_people(
    rows: NDArray[np.intp], width: int, t0_s: F64, a_s: F64, b_s: F64, valid: B8,
    perturb: NDArray[np.intp], drop_at: B8, seek_at: B8,
    stack: F64, terrain: NDArray[np.int64], ox: float, oy: float, cell_m: float, ahead_r: F64,
    ahead_w: F64, law: F64,
    centers: F64, radii: F64, extent: F64, shelters: F64, jitter: F64,
    nominal: F64, normals: F64, x_m: F64, y_m: F64, heading_rad: F64, speed_mps: F64,
    sheltered: B8, blocked: B8,
    record: bool, knot_t: F64, knot_m: F64, n_knots: NDArray[np.intp], drop: B8, drop_m: F64,
) -> None:  # fmt: skip
    """Move each search's person through the sub-intervals of its phase ``rows[b]``, in place
    ([M11] §VI-A/B; the rules of :mod:`wisar_env.target`, in its order).

    Args:
        rows: (B,) timeline row of each search; ``width``: sub-intervals to visit (S).
        t0_s, a_s, b_s, valid, perturb, drop_at, seek_at: The :class:`Timeline`'s arrays.
        stack, terrain: (T, rows, cols) heights of the terrains and (B,) each search's;
            ``ox, oy, cell_m`` their grid (:func:`~wisar_env.rays.height_at`); ``ahead_r``,
            ``ahead_w``, ``law``: the slope ahead (:func:`slope_speed`).
        centers, radii: (m, 2), (m,) obstacles; ``extent`` (4,) the map; ``shelters`` (s, 2).
        jitter: (3,) speed jitter (3 sigma, fraction of the nominal speed), heading jitter
            (1 sigma, rad), shelter perception range (m).
        nominal, normals: (B,), (B, 2 P) the person's draws (:class:`Person`).
        x_m, y_m, heading_rad, speed_mps, sheltered, blocked: (B,) the person, updated.
        record: Record the path: ``knot_t`` (B, Q), ``knot_m`` (B, Q, 2) (padded with the
            last knot), ``n_knots`` (B,).
        drop, drop_m: (B, S), (B, S, 2) clues dropped at the sub-interval ends (zeroed).
    """
    speed_3sd, heading_sd, perception = jitter[0], jitter[1], jitter[2]
    for b in prange(rows.shape[0]):
        r = rows[b]
        heights = stack[terrain[b]]
        x, y, heading, speed = x_m[b], y_m[b], heading_rad[b], speed_mps[b]
        safe, stuck = sheltered[b], blocked[b]
        kt, km = knot_t[b], knot_m[b]
        kt[0], km[0, 0], km[0, 1] = t0_s[r], x, y
        count = 1
        for j in range(width):
            if not valid[r, j]:
                continue
            a, e = a_s[r, j], b_s[r, j]
            h = e - a
            if not safe:
                k = perturb[r, j]
                if k >= 0:  # a perturbation ([M11] §VI-B), then a turn if stuck
                    v = nominal[b]
                    speed = max(v + (speed_3sd * v / 3.0) * normals[b, 2 * k], 0.0)
                    heading = heading + heading_sd * normals[b, 2 * k + 1]
                    if stuck:
                        heading = passable_heading(heights, ox, oy, cell_m, ahead_r, ahead_w,
                                                   law, x, y, heading)  # fmt: skip
                seek_d, sx, sy = math.inf, x, y
                if seek_at[r, j] and shelters.shape[0] > 0:  # head for a shelter in sight
                    d, px, py = nearest_shelter(shelters, x, y)
                    if d <= perception:
                        seek_d, sx, sy = d, px, py
                        if d > 0.0:
                            heading = math.atan2(sy - y, sx - x)
                q = slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
                if q == 0.0 and seek_d < math.inf:  # on the way to a shelter: detour now
                    heading = passable_heading(heights, ox, oy, cell_m, ahead_r, ahead_w, law,
                                               x, y, heading)  # fmt: skip
                    q = slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y,
                                    heading)  # fmt: skip
                stuck = q == 0.0
                reach = speed * q * h
                if not stuck and reach > 0.0:
                    arrive = seek_d <= reach + 1e-9
                    if arrive:  # only by an unobstructed straight final approach
                        tau, _ = segment_circle_entry(
                            x, y, sx - x, sy - y, centers, radii, x, y, math.inf
                        )
                        arrive = tau == math.inf
                    if arrive:
                        t_arr = min(a + h * seek_d / reach, e)
                        x, y, safe = sx, sy, True
                        if record and t_arr < e:
                            kt[count], km[count, 0], km[count, 1] = t_arr, x, y
                            count += 1
                    else:
                        x, y, heading, count = walk(
                            x, y, heading, reach, centers, radii, extent, a, h, record, kt,
                            km, count,
                        )  # fmt: skip
            if record:
                kt[count], km[count, 0], km[count, 1] = e, x, y
                count += 1
            if drop_at[r, j] and not safe:
                drop[b, j] = True
                drop_m[b, j, 0], drop_m[b, j, 1] = x, y
        for i in range(count, kt.shape[0]):  # pad with the last knot
            kt[i], km[i, 0], km[i, 1] = kt[count - 1], km[count - 1, 0], km[count - 1, 1]
        x_m[b], y_m[b], heading_rad[b], speed_mps[b] = x, y, heading, speed
        sheltered[b], blocked[b] = safe, stuck
        n_knots[b] = count


# ----------------------------------------------------------------------------- motion
def advance_person(
    params: CoreParams,
    person: Person,
    rows: NDArray[np.intp],
    terrain: NDArray[np.int64],
    *,
    knots: bool = True,
) -> tuple[Person, PersonMove]:
    """Move every search's person through its phase ``rows`` (B,) of the timeline
    (:func:`move_people`).

    Args:
        params: The scenario.
        person: The people at the phase starts.
        rows: (B,) timeline row per search (0: the head start, k: decision step k).
        terrain: (B,) each search's terrain in ``params.heights``.
        knots: Record the path (off for the head start, which needs only the clues).

    Returns:
        The people at the phase ends and their paths.
    """
    tl, tg, hm = params.timeline, params.config.target, params.heightmap
    nb = rows.shape[0]
    width = int(tl.n_cuts[rows].max())  # sub-intervals are packed first
    q_max = 1 + width * (_MAX_CONTACTS + 2) if knots else 1
    x, y = person.x_m.copy(), person.y_m.copy()
    heading, speed = person.heading_rad.copy(), person.speed_mps.copy()
    sheltered, blocked = person.sheltered.copy(), person.blocked.copy()
    knot_t = np.empty((nb, q_max))
    knot_m = np.empty((nb, q_max, 2))
    count = np.empty(nb, dtype=np.intp)
    drop = np.zeros((nb, width), dtype=bool)
    drop_m = np.zeros((nb, width, 2))
    law = params.slope_law
    move_people(
        np.ascontiguousarray(rows, dtype=np.intp), width, tl.t0_s, tl.a_s, tl.b_s, tl.valid,
        tl.perturb, tl.drop, tl.seek, params.heights, arg(terrain, np.int64),
        float(hm.origin_m[0]),
        float(hm.origin_m[1]), float(hm.cell_size_m), params.ahead_r, params.ahead_w,
        np.array([law.max_incline_rad, law.max_decline_rad, law.q_max_incline,
                  law.q_max_decline]),
        params.centers_m, params.radii_m, np.array(params.extent_m, dtype=np.float64),
        params.shelters_m,
        np.array([tg.speed_jitter_3sigma, tg.heading_jitter_3sigma_rad / 3.0,
                  tg.shelter_perception_m]),
        person.nominal_mps, person.normals, x, y, heading, speed, sheltered, blocked,
        knots, knot_t, knot_m, count, drop, drop_m,
    )  # fmt: skip
    new = Person(x, y, heading, person.nominal_mps, speed, sheltered, blocked, person.normals)
    return new, PersonMove(knot_t, knot_m, count, drop, tl.b_s[rows], drop_m)
