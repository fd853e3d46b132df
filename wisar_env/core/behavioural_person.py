"""The behavioural lost person over a batch of searches (``person_model="behavioural"``; the
batched core): the kernels of :mod:`wisar_env.behaviour`'s strategies.

The person decides at ``t = 0`` and at every perturbation of the
:class:`~wisar_env.core.params.Timeline` (decision ``d = k + 1`` at perturbation ``k``), from
the three uniforms ``u`` of that decision drawn at reset (:func:`decide`): the strategy is the
first ``i`` with ``u[0] < cdf[i]``; a random walk turns to the heading ``-pi + 2 pi u[1]``; a
view-enhancing person takes as its goal the highest of the points on 8 rings of 16 out to
:data:`~wisar_env.behaviour.VIEW_RADIUS_M` (itself if none is higher); a backtracking one the
LKP. Route travelling and direction travelling keep the heading. Each decision is recorded in
:attr:`~wisar_env.core.person.Person.strategy_log`.

Between decisions each sub-interval ``[a, e]`` is walked in up to :data:`_MAX_PIECES` straight
pieces (:func:`behave_sub_interval`): a piece's heading and longest length come from the
strategy (the goal, or :func:`route_piece` along the features), its speed is the nominal
speed times Tobler's factor of the slope ahead (:func:`walk_factor`: the least-squares slope
over ``slope_length_m``, as the predictor person measures it, 0 beyond the profile's slope
limits), and the move is the predictor person's :func:`~wisar_env.core.person.walk` (obstacles
slid around, the map edge reflected). An impassable heading turns at once to the nearest
passable one (:func:`~wisar_env.core.person.passable_heading`); when none is, the person
stands still for the sub-interval. Staying put, and a goal reached, stop the person until
the next decision.
Shelter seeking overrides the strategy as for the predictor person (straight at a shelter in
sight, at Tobler's speed). No perturbation applies: the person walks at its nominal speed.

Shapes: ``B`` searches, ``S`` sub-intervals, ``Q`` knots, ``D`` decisions, ``K`` feature
segments. Units m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg, kernel, prange, stage
from wisar_env.behaviour import VIEW_RADIUS_M, tobler_factor
from wisar_env.core.params import CoreParams
from wisar_env.core.person import (
    _MAX_CONTACTS,
    Person,
    PersonMove,
    PhaseBuffers,
    add_knot,
    head_for_shelter,
    move_on,
    pad_knots,
    passable_heading,
    slope_ahead,
    slope_law_args,
    walk,
)
from wisar_env.rays import height_at

__all__ = ["BT", "DT", "RT", "RW", "SP", "VE", "advance_behavioural", "move_people_behavioural"]

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
I64 = NDArray[np.int64]
RW, RT, DT, SP, VE, BT = 0, 1, 2, 3, 4, 5
_MAX_PIECES = 8  # straight pieces per sub-interval (the rest of it is stood still)
_ON_FEATURE_M = 0.5  # a route traveller this close to its segment is on it, m
_RINGS, _SPOKES = 8, 16  # the view-enhancing person's look-around


@kernel
def walk_factor(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    x: float, y: float, heading: float,
) -> float:  # fmt: skip
    """Tobler's factor (:func:`~wisar_env.behaviour.tobler_factor`) of the least-squares slope
    ahead of ``(x, y)`` along ``heading`` (:func:`~wisar_env.core.person.slope_ahead`); 0
    beyond the slope limits ``law[0]`` (incline), ``law[1]`` (decline), rad: where Eq. (6)
    is 0 too, so the predictor person's :func:`~wisar_env.core.person.passable_heading`
    finds the passable turns."""
    s = slope_ahead(heights, ox, oy, cell_m, ahead_r, ahead_w, x, y, heading)
    gamma = math.atan(s)
    if gamma < law[1] or gamma > law[0]:
        return 0.0
    return tobler_factor(s)


@stage
def highest_nearby(
    heights: F64, ox: float, oy: float, cell_m: float, extent: F64, x: float, y: float
) -> tuple[float, float]:
    """The highest point of ``(x, y)`` and the 8 x 16 points on rings out to
    ``VIEW_RADIUS_M`` about it, clamped to the map ``extent`` (4,) (the first of equals)."""
    inv = 1.0 / cell_m
    best, gx, gy = height_at(heights, ox, oy, inv, x, y), x, y
    for i in range(1, _RINGS + 1):
        r = VIEW_RADIUS_M * i / _RINGS
        for j in range(_SPOKES):
            ang = 2.0 * math.pi * j / _SPOKES
            px = min(max(x + r * math.cos(ang), extent[0]), extent[1])
            py = min(max(y + r * math.sin(ang), extent[2]), extent[3])
            h = height_at(heights, ox, oy, inv, px, py)
            if h > best:
                best, gx, gy = h, px, py
    return gx, gy


@stage
def decide(
    cdf: F64, u: F64, heights: F64, ox: float, oy: float, cell_m: float, extent: F64,
    lkp: F64, x: float, y: float, heading: float,
) -> tuple[int, float, float, float]:  # fmt: skip
    """A decision from its uniforms ``u`` (3,) and the mix's ``cdf`` (6,): ``(strategy,
    heading, goal_x, goal_y)`` (the goal is ``(x, y)`` but for VE and BT)."""
    s = 0
    while s < 5 and u[0] >= cdf[s]:
        s += 1
    gx, gy = x, y
    if s == RW:
        heading = -math.pi + 2.0 * math.pi * u[1]
    elif s == VE:
        gx, gy = highest_nearby(heights, ox, oy, cell_m, extent, x, y)
    elif s == BT:
        gx, gy = lkp[0], lkp[1]
    return s, heading, gx, gy


@stage
def project(seg: F64, x: float, y: float) -> tuple[float, float, float]:
    """``(px, py, distance)``: the point of segment ``seg`` (4,) nearest to ``(x, y)``."""
    dx, dy = seg[2] - seg[0], seg[3] - seg[1]
    len2 = dx * dx + dy * dy
    t = 0.0 if len2 == 0.0 else ((x - seg[0]) * dx + (y - seg[1]) * dy) / len2
    t = min(max(t, 0.0), 1.0)
    px, py = seg[0] + t * dx, seg[1] + t * dy
    return px, py, math.hypot(px - x, py - y)


@stage
def linked(segs: F64, k: int, nxt: int, sense: int) -> bool:
    """Whether segment ``nxt`` goes on from segment ``k`` in the direction ``sense`` (+1: from
    ``k``'s end, -1: from its start): the same polyline."""
    if sense > 0:
        return segs[k, 2] == segs[nxt, 0] and segs[k, 3] == segs[nxt, 1]
    return segs[k, 0] == segs[nxt, 2] and segs[k, 1] == segs[nxt, 3]


@stage
def route_piece(
    segs: F64, n_seg: int, x: float, y: float, heading: float, feat: int, sense: int
) -> tuple[float, float, int, int]:  # fmt: skip
    """Route travelling's next piece from ``(x, y)``: ``(heading, length, feat, sense)``.

    Off the features (``feat < 0``, or more than ``_ON_FEATURE_M`` from segment ``feat``) the
    piece goes straight to the nearest point of the nearest of the ``n_seg`` segments ``segs``
    (K, 4). On segment ``feat`` it goes to its end in the direction ``sense`` (chosen on
    joining: the one closer to ``heading``), there on to the next segment of the polyline, or
    back along it at the polyline's end."""
    if feat >= 0:
        _, _, d = project(segs[feat], x, y)
        if d > _ON_FEATURE_M:
            feat = -1
    if feat < 0:
        best, px, py = math.inf, x, y
        for k in range(n_seg):
            qx, qy, d = project(segs[k], x, y)
            if d < best:
                best, px, py, feat = d, qx, qy, k
        if best > _ON_FEATURE_M:
            return math.atan2(py - y, px - x), best, -1, sense
        along = (segs[feat, 2] - segs[feat, 0]) * math.cos(heading) + (
            segs[feat, 3] - segs[feat, 1]
        ) * math.sin(heading)
        sense = 1 if along >= 0.0 else -1
    ex, ey = (segs[feat, 2], segs[feat, 3]) if sense > 0 else (segs[feat, 0], segs[feat, 1])
    if math.hypot(ex - x, ey - y) <= _ON_FEATURE_M:  # at the end: on, or back
        nxt = feat + sense
        if 0 <= nxt < n_seg and linked(segs, feat, nxt, sense):
            feat = nxt
        else:
            sense = -sense
        ex, ey = (segs[feat, 2], segs[feat, 3]) if sense > 0 else (segs[feat, 0], segs[feat, 1])
    return math.atan2(ey - y, ex - x), math.hypot(ex - x, ey - y), feat, sense


@stage
def behave_sub_interval(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    centers: F64, radii: F64, extent: F64, shelters: F64, perception: float, segs: F64,
    n_seg: int, nominal: float, strategy: int, gx: float, gy: float, feat: int, sense: int,
    seeking: bool, a: float, e: float, x: float, y: float, heading: float,
    record: bool, knot_t: F64, knot_m: F64, count: int,
) -> tuple[float, float, float, bool, bool, int, int, int]:  # fmt: skip
    """One sub-interval ``[a, e]`` of a behavioural person not yet sheltered (the module's
    rules; the arguments as :func:`move_people_behavioural`'s, for one search).

    Returns:
        ``(x, y, heading, sheltered, stuck, feat, sense, count)`` at ``e``.
    """
    seek_d, sx, sy, to_shelter = head_for_shelter(shelters, perception, seeking, x, y, heading)
    if seek_d < math.inf:  # shelter seeking, as the predictor person, at Tobler's speed
        heading = to_shelter
        q = walk_factor(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
        if q == 0.0:
            heading = passable_heading(
                heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading
            )
            q = walk_factor(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
        reach = nominal * q * (e - a)
        safe = False
        if reach > 0.0:
            x, y, heading, safe, count = move_on(x, y, heading, reach, seek_d, sx, sy, centers,
                                                 radii, extent, a, e, record, knot_t, knot_m,
                                                 count)  # fmt: skip
        return x, y, heading, safe, q == 0.0, feat, sense, count
    stuck = False
    t = a
    for _ in range(_MAX_PIECES):
        if strategy == SP or nominal <= 0.0 or t >= e:
            break
        limit = math.inf
        if strategy in (VE, BT):
            limit = math.hypot(gx - x, gy - y)
            if limit <= 1e-9:  # at the goal: stays
                break
            heading = math.atan2(gy - y, gx - x)
        elif strategy == RT and n_seg > 0:
            heading, limit, feat, sense = route_piece(segs, n_seg, x, y, heading, feat, sense)
        q = walk_factor(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
        if q == 0.0:
            heading = passable_heading(
                heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading
            )
            q = walk_factor(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
            if q == 0.0:
                stuck = True
                break
        speed = nominal * q
        length = min(limit, speed * (e - t))
        h = length / speed
        x, y, turned, count = walk(x, y, heading, length, centers, radii, extent, t, h, record,
                                   knot_t, knot_m, count)  # fmt: skip
        if strategy in (RW, DT):
            heading = turned  # the map edge's reflection is kept
        if length < limit:  # the time is used up
            break
        t = t + h
        if record and t < e:
            count = add_knot(knot_t, knot_m, count, t, x, y)
    return x, y, heading, False, stuck, feat, sense, count


@kernel
def move_people_behavioural(
    rows: NDArray[np.intp], width: int, t0_s: F64, a_s: F64, b_s: F64, valid: B8,
    perturb: NDArray[np.intp], drop_at: B8, seek_at: B8,
    stack: F64, terrain: I64, ox: float, oy: float, cell_m: float, ahead_r: F64,
    ahead_w: F64, law: F64, centers: F64, radii: F64, extent: F64, shelters: F64,
    perception: float, features: F64, n_features: I64, cdf: F64, lkp: F64,
    nominal: F64, uniforms: F64, x_m: F64, y_m: F64, heading_rad: F64, speed_mps: F64,
    sheltered: B8, blocked: B8, strategy: I64, goal_x: F64, goal_y: F64, feature: I64,
    feature_sense: I64, strategy_log: I64,
    record: bool, knot_t: F64, knot_m: F64, n_knots: NDArray[np.intp], drop: B8, drop_m: F64,
) -> None:  # fmt: skip
    """Move each search's behavioural person through the sub-intervals of its phase
    ``rows[b]``, in place: a decision where one is due (:func:`decide`, recorded in
    ``strategy_log`` (B, D)), :func:`behave_sub_interval` until sheltered, the knot at each
    end, a clue where one is due.

    Args:
        rows ... law, centers, radii, extent, shelters: As
            :func:`~wisar_env.core.person.move_people`.
        perception: Shelter perception range, m.
        features, n_features: (T, K, 4) each terrain's feature segments, (T,) how many.
        cdf: (6,) the strategy mix's cumulative probabilities; ``lkp`` (2,) the LKP.
        nominal, uniforms: (B,), (B, D, 3) the person's draws.
        x_m ... blocked, strategy, goal_x, goal_y, feature, feature_sense: (B,) the person,
            updated (:class:`~wisar_env.core.person.Person`).
        record ... drop_m: As :func:`~wisar_env.core.person.move_people`.
    """
    n_dec = uniforms.shape[1]
    for b in prange(rows.shape[0]):
        r = rows[b]
        heights = stack[terrain[b]]
        segs = features[terrain[b]]
        n_seg = n_features[terrain[b]]
        x, y, heading = x_m[b], y_m[b], heading_rad[b]
        safe, stuck = sheltered[b], blocked[b]
        s, gx, gy, feat, sense = strategy[b], goal_x[b], goal_y[b], feature[b], feature_sense[b]
        kt, km = knot_t[b], knot_m[b]
        count = add_knot(kt, km, 0, t0_s[r], x, y)
        for j in range(width):
            if not valid[r, j]:
                continue
            a, e = a_s[r, j], b_s[r, j]
            if not safe:
                d = perturb[r, j] + 1 if perturb[r, j] >= 0 else (0 if a == 0.0 else -1)
                if 0 <= d < n_dec:
                    s, heading, gx, gy = decide(cdf, uniforms[b, d], heights, ox, oy, cell_m,
                                                extent, lkp, x, y, heading)  # fmt: skip
                    feat = -1
                    strategy_log[b, d] = s
                x, y, heading, safe, stuck, feat, sense, count = behave_sub_interval(
                    heights, ox, oy, cell_m, ahead_r, ahead_w, law, centers, radii, extent,
                    shelters, perception, segs, n_seg, nominal[b], s, gx, gy, feat, sense,
                    seek_at[r, j], a, e, x, y, heading, record, kt, km, count,
                )  # fmt: skip
            if record:
                count = add_knot(kt, km, count, e, x, y)
            if drop_at[r, j] and not safe:
                drop[b, j] = True
                drop_m[b, j, 0], drop_m[b, j, 1] = x, y
        pad_knots(kt, km, count)
        x_m[b], y_m[b], heading_rad[b] = x, y, heading
        speed_mps[b] = 0.0 if s == SP or safe else nominal[b]
        sheltered[b], blocked[b] = safe, stuck
        strategy[b], goal_x[b], goal_y[b], feature[b], feature_sense[b] = s, gx, gy, feat, sense
        n_knots[b] = count


def advance_behavioural(
    params: CoreParams,
    person: Person,
    rows: NDArray[np.intp],
    terrain: NDArray[np.int64],
    *,
    knots: bool = True,
) -> tuple[Person, PersonMove]:
    """:func:`~wisar_env.core.person.advance_person` of the behavioural person
    (:func:`move_people_behavioural`; the same arguments and results)."""
    tl, tg, hm = params.timeline, params.config.target, params.heightmap
    buf = PhaseBuffers.for_rows(params, rows, knots, _MAX_PIECES * (_MAX_CONTACTS + 1) + 2)
    out = {f.name: getattr(person, f.name).copy() for f in fields(person)
           if f.name not in ("normals", "uniforms")}  # fmt: skip
    move_people_behavioural(
        np.ascontiguousarray(rows, dtype=np.intp), buf.width, tl.t0_s, tl.a_s, tl.b_s,
        tl.valid, tl.perturb, tl.drop, tl.seek, params.heights, arg(terrain, np.int64),
        float(hm.origin_m[0]), float(hm.origin_m[1]), float(hm.cell_size_m), params.ahead_r,
        params.ahead_w, slope_law_args(params),
        params.centers_m, params.radii_m, np.array(params.extent_m, dtype=np.float64),
        params.shelters_m, float(tg.shelter_perception_m), params.features_m,
        params.n_features, params.mix_cdf, params.lkp_m, out["nominal_mps"],
        person.uniforms, out["x_m"], out["y_m"], out["heading_rad"], out["speed_mps"],
        out["sheltered"], out["blocked"], out["strategy"], out["goal_x"], out["goal_y"],
        out["feature"], out["feature_sense"], out["strategy_log"],
        knots, buf.knot_t, buf.knot_m, buf.count, buf.drop, buf.drop_m,
    )  # fmt: skip
    return replace(person, **out), buf.path(params, rows)
