"""The lost person's motion, vectorised over a batch of searches (the batched core).

The rules are those of :mod:`wisar_env.target` (perturbations, shelter seeking, slope ahead
over ``slope_length_m``, obstacle slide, edge reflection, clue drops; see its docstring),
applied to ``B`` searches at once: every branch of the scalar code is a mask here. The
randomness is drawn at reset (:func:`draw_person`): the nominal speed and heading and a table
of standard normals, one pair per perturbation of the episode, in the order the scalar code
draws them from the target stream, so a step needs no generator.

Shapes: ``B`` searches, ``S`` sub-intervals of a phase, ``Q`` knots. Units m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from wisar_env.core.params import CoreParams
from wisar_env.geometry import circle_entry
from wisar_env.lost_person import slope_speed_factor

__all__ = ["Person", "PersonMove", "advance_person", "draw_person"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
_EPS_M = 1e-6  # stand-off from a circle boundary after a contact, m (as target.py)
_MAX_CONTACTS = 8  # contacts handled per sub-interval (as target.py)
_TURN_STEP_RAD = math.radians(15.0)
_k = np.arange(1, 13)
_TURNS = np.concatenate([[0.0], np.ravel(np.column_stack([_k, -_k])) * _TURN_STEP_RAD])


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


# ----------------------------------------------------------------------------- pieces
def _slope_factor(params: CoreParams, x: F64, y: F64, heading: F64) -> F64:
    """(W, H) Eq. (6) factors of the slope ahead along (W, H) headings from (W,) points."""
    ux, uy = np.cos(heading), np.sin(heading)
    r = params.ahead_r
    px = x[:, None, None] + r * ux[..., None]
    py = y[:, None, None] + r * uy[..., None]
    hts = params.heightmap.sample_xy(px, py)  # (W, H, L)
    gamma = np.arctan((hts * params.ahead_w).sum(axis=-1))
    return slope_speed_factor(gamma, params.slope_law)


def _passable(params: CoreParams, x: F64, y: F64, heading: F64) -> F64:
    """(W,) the passable heading nearest to each heading (15 deg steps, left first)."""
    cand = heading[:, None] + _TURNS
    ok = _slope_factor(params, x, y, cand) > 0.0
    first = ok.argmax(axis=1)
    pick = cand[np.arange(x.shape[0]), first]
    return np.where(ok.any(axis=1), pick, heading)


def _edge_fraction(params: CoreParams, x: F64, y: F64, dx: F64, dy: F64) -> tuple[F64, B8]:
    """(W,) fraction after which each move leaves the map, and whether across y (else x)."""
    xmin, xmax, ymin, ymax = params.extent_m
    with np.errstate(divide="ignore", invalid="ignore"):
        bx = (np.where(dx > 0.0, xmax, xmin) - x) / dx
        by = (np.where(dy > 0.0, ymax, ymin) - y) / dy
    bx[dx == 0.0] = np.inf
    by[dy == 0.0] = np.inf
    on_y = by < bx
    return np.maximum(np.where(on_y, by, bx), 0.0), on_y


def _walk(
    params: CoreParams, x: F64, y: F64, heading: F64, length: F64
) -> tuple[F64, F64, F64, F64, F64, F64, B8]:
    """Walk (W,) lengths: slide along obstacles, reflect at the map edge (target._walk).

    Returns:
        ``(x, y, heading, frac, kx, ky, kvalid)``: end points and headings (W,), and the
        (W, C) contact knots (path fraction, position) with the mask of those recorded.
    """
    w = x.shape[0]
    x, y = x.copy(), y.copy()
    ux, uy = np.cos(heading), np.sin(heading)
    mx, my = ux.copy(), uy.copy()
    left = length.copy()
    frac = np.zeros((w, _MAX_CONTACTS))
    kx = np.zeros((w, _MAX_CONTACTS))
    ky = np.zeros((w, _MAX_CONTACTS))
    kvalid = np.zeros((w, _MAX_CONTACTS), dtype=bool)
    live = np.ones(w, dtype=bool)
    centers, radii = params.centers_m, params.radii_m
    xmin, xmax, ymin, ymax = params.extent_m
    for it in range(_MAX_CONTACTS):
        i = np.flatnonzero(live)
        if i.size == 0:
            break
        li = left[i]
        dx, dy = mx[i] * li, my[i] * li
        xi, yi = x[i], y[i]
        tau_o, j = circle_entry(np.column_stack([xi, yi]), np.column_stack([dx, dy]),
                                centers, radii)  # fmt: skip
        tau_e, on_y = _edge_fraction(params, xi, yi, dx, dy)
        done = np.minimum(tau_o, tau_e) >= 1.0
        if it == 0 and done.all():  # the common case: no contact at all
            return (xi + dx, yi + dy, np.arctan2(uy, ux), frac, kx, ky, kvalid)
        obst = ~done & (tau_o <= tau_e)
        edge = ~done & ~obst
        # finished: the whole remaining move
        nx_, ny_ = xi + dx, yi + dy
        tau = np.where(obst, np.maximum(tau_o - _EPS_M / li, 0.0), tau_e)
        cx_ = np.where(obst | edge, xi + tau * dx, nx_)
        cy_ = np.where(obst | edge, yi + tau * dy, ny_)
        cx_ = np.where(edge, np.minimum(np.maximum(cx_, xmin), xmax), cx_)
        cy_ = np.where(edge, np.minimum(np.maximum(cy_, ymin), ymax), cy_)
        # obstacle: move along the boundary tangent on the side of the heading
        if obst.any():
            o = np.flatnonzero(obst)
            jo = j[o]
            nx = cx_[o] - centers[jo, 0]
            ny = cy_[o] - centers[jo, 1]
            norm = np.hypot(nx, ny)
            tx, ty = -ny / norm, nx / norm
            gi = i[o]
            flip = tx * ux[gi] + ty * uy[gi] < 0.0
            mx[gi] = np.where(flip, -tx, tx)
            my[gi] = np.where(flip, -ty, ty)
        if edge.any():
            e = i[edge]
            ey = on_y[edge]
            ux[e] = np.where(ey, ux[e], -ux[e])
            mx[e] = np.where(ey, mx[e], -mx[e])
            uy[e] = np.where(ey, -uy[e], uy[e])
            my[e] = np.where(ey, -my[e], my[e])
        x[i], y[i] = cx_, cy_
        hit = obst | edge
        new_left = np.where(hit, li - tau * li, 0.0)
        left[i] = new_left
        h_i = i[hit]
        frac[h_i, it] = 1.0 - new_left[hit] / length[h_i]
        kx[h_i, it], ky[h_i, it] = cx_[hit], cy_[hit]
        kvalid[h_i, it] = True
        live[i[done]] = False
    return x, y, np.arctan2(uy, ux), frac, kx, ky, kvalid


def _nearest_shelter(params: CoreParams, x: F64, y: F64) -> tuple[F64, F64, F64]:
    """(W,) distance and (x, y) of the nearest shelter."""
    s = params.shelters_m
    d = np.hypot(s[:, 0] - x[:, None], s[:, 1] - y[:, None])  # (W, s)
    k = d.argmin(axis=1)
    return d[np.arange(x.shape[0]), k], s[k, 0], s[k, 1]


# ----------------------------------------------------------------------------- motion
def advance_person(
    params: CoreParams, person: Person, rows: NDArray[np.intp], *, knots: bool = True
) -> tuple[Person, PersonMove]:
    """Move every search's person through its phase ``rows`` (B,) of the timeline.

    Args:
        params: The scenario.
        person: The people at the phase starts.
        rows: (B,) timeline row per search (0: the head start, k: decision step k).
        knots: Record the path (off for the head start, which needs only the clues).

    Returns:
        The people at the phase ends and their paths.
    """
    tl, tg = params.timeline, params.config.target
    nb = rows.shape[0]
    width = int(tl.n_cuts[rows].max())  # sub-intervals are packed first
    x, y = person.x_m.copy(), person.y_m.copy()
    heading, speed = person.heading_rad.copy(), person.speed_mps.copy()
    sheltered, blocked = person.sheltered.copy(), person.blocked.copy()
    nominal, normals = person.nominal_mps, person.normals
    q_max = 1 + width * (_MAX_CONTACTS + 2) if knots else 1
    knot_t = np.empty((nb, q_max))
    knot_m = np.empty((nb, q_max, 2))
    knot_t[:, 0] = tl.t0_s[rows]
    knot_m[:, 0, 0], knot_m[:, 0, 1] = x, y
    count = np.ones(nb, dtype=np.intp)
    drop = np.zeros((nb, width), dtype=bool)
    drop_m = np.zeros((nb, width, 2))
    drop_t = tl.b_s[rows]
    has_shelters = params.shelters_m.shape[0] > 0
    sj, hj = tg.speed_jitter_3sigma, tg.heading_jitter_3sigma_rad / 3.0

    def add_knots(idx: NDArray[np.intp], t: F64, px: F64, py: F64) -> None:
        c = count[idx]
        knot_t[idx, c], knot_m[idx, c, 0], knot_m[idx, c, 1] = t, px, py
        count[idx] = c + 1

    for j in range(width):
        a, b = tl.a_s[rows, j], tl.b_s[rows, j]
        valid = tl.valid[rows, j]
        act = np.flatnonzero(valid & ~sheltered)
        full = act.size == nb  # every person moves: work on the arrays themselves
        if full:
            h, pk = b - a, tl.perturb[rows, j]
            xa, ya, ha, sa = x, y, heading, speed
        elif act.size:
            h, pk = (b - a)[act], tl.perturb[rows[act], j]
            xa, ya, ha, sa = x[act], y[act], heading[act], speed[act]
        if act.size:
            pm = pk >= 0
            if pm.any():
                v = nominal[act][pm]
                ip = act[pm]
                sa[pm] = np.maximum(v + (sj * v / 3.0) * normals[ip, 2 * pk[pm]], 0.0)
                ha[pm] = ha[pm] + hj * normals[ip, 2 * pk[pm] + 1]
                turn = pm & blocked[act]
                if turn.any():
                    ha[turn] = _passable(params, xa[turn], ya[turn], ha[turn])
            seeking = np.zeros(act.size, dtype=bool)
            seek_d = np.full(act.size, np.inf)
            sx, sy = xa.copy(), ya.copy()
            sk = tl.seek[rows[act], j]
            if has_shelters and sk.any():
                d, px, py = _nearest_shelter(params, xa, ya)
                seeking = sk & (d <= tg.shelter_perception_m)
                seek_d = np.where(seeking, d, np.inf)
                sx, sy = np.where(seeking, px, xa), np.where(seeking, py, ya)
                point = seeking & (d > 0.0)
                ha = np.where(point, np.arctan2(sy - ya, sx - xa), ha)
            q = _slope_factor(params, xa, ya, ha[:, None])[:, 0]
            redo = (q == 0.0) & seeking
            if redo.any():  # on the way to a shelter: detour now
                ha[redo] = _passable(params, xa[redo], ya[redo], ha[redo])
                q[redo] = _slope_factor(params, xa[redo], ya[redo], ha[redo][:, None])[:, 0]
            bl = q == 0.0
            reach = sa * q * h
            moving = ~bl & (reach > 0.0)
            arrive = moving & (seek_d <= reach + 1e-9)
            if arrive.any():
                k = np.flatnonzero(arrive)
                tau, _ = circle_entry(np.column_stack([xa[k], ya[k]]),
                                      np.column_stack([sx[k] - xa[k], sy[k] - ya[k]]),
                                      params.centers_m, params.radii_m)  # fmt: skip
                arrive[k[np.isfinite(tau)]] = False
            walk = moving & ~arrive
            if arrive.any():
                k = np.flatnonzero(arrive)
                t_arr = np.minimum(a[act[k]] + h[k] * seek_d[k] / reach[k], b[act[k]])
                xa[k], ya[k] = sx[k], sy[k]
                sheltered[act[k]] = True
                if knots:
                    early = t_arr < b[act[k]]
                    add_knots(act[k[early]], t_arr[early], xa[k[early]], ya[k[early]])
            if walk.any():
                k = np.flatnonzero(walk)
                wx, wy, wh, frac, kx, ky, kv = _walk(params, xa[k], ya[k], ha[k], reach[k])
                if knots:
                    inner = kv & (frac < 1.0)
                    for c in np.flatnonzero(inner.any(axis=0)):
                        r = np.flatnonzero(inner[:, c])
                        if r.size:
                            g = k[r]
                            add_knots(act[g], a[act[g]] + frac[r, c] * h[g], kx[r, c], ky[r, c])
                xa[k], ya[k], ha[k] = wx, wy, wh
            if full:
                x, y, heading, speed, blocked = xa, ya, ha, sa, bl
            else:
                x[act], y[act], heading[act], speed[act] = xa, ya, ha, sa
                blocked[act] = bl
        vi = np.flatnonzero(valid)
        if knots:
            add_knots(vi, b[vi], x[vi], y[vi])
        dm = valid & tl.drop[rows, j] & ~sheltered
        drop[:, j] = dm
        drop_m[dm, j, 0], drop_m[dm, j, 1] = x[dm], y[dm]
    if knots:  # pad with the last knot
        last = count - 1
        pad = np.arange(q_max)[None, :] > last[:, None]
        lt = knot_t[np.arange(nb), last]
        lm = knot_m[np.arange(nb), last]
        knot_t = np.where(pad, lt[:, None], knot_t)
        knot_m = np.where(pad[..., None], lm[:, None, :], knot_m)
    new = replace(person, x_m=x, y_m=y, heading_rad=heading, speed_mps=speed,
                  sheltered=sheltered, blocked=blocked)  # fmt: skip
    return new, PersonMove(knot_t, knot_m, count, drop, drop_t, drop_m)
