"""Compiled kernels of the basic motion strategy ([M11] §IV;
:mod:`baselines.policies.basic_motion`).

Two batched kernels carry the strategy of
:class:`~baselines.policies.basic_motion_batch.BatchBasicMotion`,
each a loop over searches and robots in scalar code:

* :func:`act_step`, once per decision: each live robot's velocity from its mode (back to its
  curve, along the curve's clockwise tangent, along the circle about the origin, to a shelter,
  or the inner robot's spiral), the mode changes that follow, and the detour round a known
  obstacle on the course (a planned route of waypoints on the obstacle's grown boundary);
* :func:`new_curves`, for the searches whose curves changed: the recall of shelter trips whose
  shelter left the 100 % curve, the way back to the curves, and the dispatch to shelters
  (§IV-E).

The scalar helpers they share (nearest point of a closed polyline, its clockwise tangent, the
even-odd inside test, the first circle a course enters, the detour arc, the shelter
inspectors) live here too, as numba's cache knows only the file of the kernel it compiled;
the public functions of :mod:`baselines.policies.basic_motion` and
:mod:`baselines.policies.detours` call them.
Each helper does the arithmetic of the numpy code it replaced, operation for operation (the
same results bit for bit: no fused multiply-adds, sums in numpy's order).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import batched, kernel, prange, stage
from wisar_env.geometry import segment_circle_entry
from wisar_env.pairwise import pairwise_sum

__all__ = [
    "CIRCLE",
    "INNER",
    "RETURN",
    "SHELTER",
    "TANGENT",
    "act_step",
    "arc_route",
    "arc_route_capacity",
    "inside_polygon",
    "nearest_on",
    "new_curves",
    "shelter_pick",
    "towards",
    "towards_all",
]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
B8 = NDArray[np.bool_]

#: A robot's modes: back to its curve, along the curve's tangent, along the circle about the
#: curves' origin, to a shelter, the inner robot's spiral.
RETURN, TANGENT, CIRCLE, SHELTER, INNER = 0, 1, 2, 3, 4
#: A detour waypoint within this distance counts as reached, m.
REACHED_M = 0.5


# ---------------------------------------------------------------------------- scalar helpers
@kernel
def nearest_on(px: float, py: float, poly: F64) -> tuple[float, float, int]:
    """Nearest point of the closed polyline ``poly`` (M, 2) to ``(px, py)``: ``(x, y,
    segment)``, the first segment of the smallest distance."""
    m = poly.shape[0]
    best, bx, by, seg = math.inf, px, py, 0
    for j in range(m):
        ax, ay = poly[j, 0], poly[j, 1]
        ex = poly[(j + 1) % m, 0] - ax
        ey = poly[(j + 1) % m, 1] - ay
        t = ((px - ax) * ex + (py - ay) * ey) / max(ex * ex + ey * ey, 1e-12)
        t = min(max(t, 0.0), 1.0)
        qx, qy = ax + t * ex, ay + t * ey
        d2 = (px - qx) * (px - qx) + (py - qy) * (py - qy)
        if d2 < best or j == 0:
            best, bx, by, seg = d2, qx, qy, j
    return bx, by, seg


@kernel
def clockwise_tangent_at(poly: F64, seg: int) -> tuple[float, float]:
    """Unit clockwise tangent of the counter-clockwise polyline ``poly`` (M, 2) on segment
    ``seg`` (against the vertex order)."""
    m = poly.shape[0]
    ex = poly[seg, 0] - poly[(seg + 1) % m, 0]
    ey = poly[seg, 1] - poly[(seg + 1) % m, 1]
    norm = max(math.sqrt(ex * ex + ey * ey), 1e-12)
    return ex / norm, ey / norm


@kernel
def circle_tangent_at(px: float, py: float, cx: float, cy: float) -> tuple[float, float]:
    """Unit clockwise tangent at ``(px, py)`` of the circle about ``(cx, cy)`` through it."""
    tx, ty = py - cy, -(px - cx)
    norm = max(math.sqrt(tx * tx + ty * ty), 1e-12)
    return tx / norm, ty / norm


@kernel
def towards(px: float, py: float, gx: float, gy: float, step: float) -> tuple[float, float]:
    """The action (a fraction of the maximum speed) that reaches ``(gx, gy)`` from ``(px,
    py)`` in one step of ``step`` m if it can (:func:`baselines.policies.team.velocity_towards`)."""
    dx, dy = gx - px, gy - py
    dist = math.sqrt(dx * dx + dy * dy)
    if not dist > 1e-9:
        return 0.0, 0.0
    frac = min(1.0, dist / step)
    d = max(dist, 1e-12)
    return dx / d * frac, dy / d * frac


@kernel
def towards_all(positions: F64, goals: F64, step: float, out: F64) -> None:
    """:func:`towards` for every row of ``positions`` / ``goals`` (R, 2), into ``out``."""
    for i in range(positions.shape[0]):
        out[i, 0], out[i, 1] = towards(positions[i, 0], positions[i, 1], goals[i, 0],
                                       goals[i, 1], step)  # fmt: skip


@kernel
def inside_polygon(poly: F64, x: float, y: float) -> bool:
    """Even-odd test of ``(x, y)`` against the closed polyline ``poly`` (M, 2)
    (:func:`wisar_env.contours.points_in_contours`'s arithmetic)."""
    m = poly.shape[0]
    crossings = 0
    for j in range(m):
        ax, ay = poly[j, 0], poly[j, 1]
        bx, by = poly[(j + 1) % m, 0], poly[(j + 1) % m, 1]
        dy = 1.0 if by == ay else by - ay
        if (ay > y) != (by > y) and x < ax + (y - ay) * (bx - ax) / dy:
            crossings += 1
    return crossings % 2 == 1


@kernel
def arc_route(
    cx: float, cy: float, radius: float, sx: float, sy: float, hx: float, hy: float,
    clearance: float, side: int, out: F64,
) -> int:  # fmt: skip
    """Detour waypoints round the circle ``(cx, cy, radius)`` from near ``(sx, sy)`` to where
    the course along ``(hx, hy)`` emerges (:func:`baselines.policies.detours.arc_waypoints`), on the
    circle grown by ``clearance``; ``side`` 0: the shorter side, -1: clockwise, 1:
    counter-clockwise. Writes them into ``out[:w]`` and returns ``w`` (>= 1; ``out`` holds
    :func:`arc_route_capacity` rows)."""
    norm = max(math.sqrt(hx * hx + hy * hy), 1e-12)
    hx, hy = hx / norm, hy / norm
    fx, fy = sx - cx, sy - cy
    proj = -(fx * hx + fy * hy)
    perp2 = (fx * fx + fy * fy) - proj * proj
    chord = math.sqrt(max(radius * radius - perp2, 0.0))
    ex, ey = sx + (proj + chord) * hx, sy + (proj + chord) * hy
    a0 = math.atan2(sy - cy, sx - cx)
    a1 = math.atan2(ey - cy, ex - cx)
    delta = (a1 - a0 + math.pi) % (2.0 * math.pi) - math.pi  # the shortest signed sweep
    if side < 0 and delta > 0:
        delta -= 2.0 * math.pi
    elif side > 0 and delta < 0:
        delta += 2.0 * math.pi
    grown = radius + clearance
    max_step = 2.0 * math.acos(radius / grown) * 0.9  # every chord clears the obstacle
    n = max(1, math.ceil(abs(delta) / max_step))
    if n > out.shape[0]:
        raise ValueError("arc_route: the route buffer is too small")
    for i in range(1, n + 1):
        ang = a0 + delta * i / n
        out[i - 1, 0] = cx + grown * math.cos(ang)
        out[i - 1, 1] = cy + grown * math.sin(ang)
    return n


def arc_route_capacity(radii_m: F64, clearance_m: float, sweep_rad: float = math.pi) -> int:
    """Rows :func:`arc_route` may write for a sweep of up to ``sweep_rad`` round any circle
    of ``radii_m`` (1 if there is none)."""
    radii = np.asarray(radii_m, dtype=np.float64).reshape(-1)
    if radii.size == 0:
        return 1
    r = float(radii.max())  # the smallest angular step is on the largest circle
    max_step = 2.0 * math.acos(r / (r + clearance_m)) * 0.9
    return max(1, math.ceil(sweep_rad / max_step)) + 1


@kernel
def shelter_pick(
    sx: float, sy: float, poly: F64, assign: I64, free: B8, robots: F64, radius: float,
    out: I64,
) -> int:  # fmt: skip
    """The robots sent to inspect the shelter ``(sx, sy)`` (§IV-E of [M11]): on each of the
    two curves of ``poly`` (K, M, 2) nearest to it (ties: the lower index first), the nearest
    ``free`` robot of that curve (``assign``), if it is within ``radius``. Writes them into
    ``out`` (2,) and returns how many."""
    k_n = poly.shape[0]
    first, second = -1, -1
    g1, g2 = math.inf, math.inf
    for k in range(k_n):
        qx, qy, _ = nearest_on(sx, sy, poly[k])
        gap = math.sqrt((qx - sx) * (qx - sx) + (qy - sy) * (qy - sy))
        if first < 0 or gap < g1:
            second, g2 = first, g1
            first, g1 = k, gap
        elif second < 0 or gap < g2:
            second, g2 = k, gap
    sent = 0
    for pick in range(2):
        k = first if pick == 0 else second
        if k < 0:
            continue
        best, arg = math.inf, -1
        for r in range(assign.shape[0]):
            if assign[r] == k and free[r]:
                dx, dy = robots[r, 0] - sx, robots[r, 1] - sy
                d = math.sqrt(dx * dx + dy * dy)
                if arg < 0 or d < best:
                    best, arg = d, r
        if arg >= 0 and best <= radius:
            out[sent] = arg
            sent += 1
    return sent


@kernel
def nearest_points(points: F64, poly: F64, near: F64, seg: I64) -> None:
    """:func:`nearest_on` for each of ``points`` (n, 2) into ``near`` (n, 2), ``seg`` (n,)."""
    for i in range(points.shape[0]):
        near[i, 0], near[i, 1], seg[i] = nearest_on(points[i, 0], points[i, 1], poly)


# ---------------------------------------------------------------------------- the kernels
@batched
def new_curves(
    rows: I64, robots: F64, t: F64, poly: F64, assign: I64, mode: I64, goal: F64,
    shelter_of: I64, inspected: F64, shelters: F64, shelter_radius: float, revisit_s: float,
) -> None:  # fmt: skip
    """After a change of the curves ``poly`` (B, K, M, 2) of the searches ``rows``: a shelter
    trip whose shelter is no longer inside the 100 % curve ends (the shelter counts as not
    inspected); every other robot with a curve returns to its nearest point (RETURN), the
    inner robot spirals (INNER); then each shelter inside the 100 % curve and not inspected
    for ``revisit_s`` gets its inspectors (:func:`shelter_pick`, robots not already on a
    trip), and counts as inspected at ``t`` if any went."""
    n = robots.shape[1]
    k_n = poly.shape[1]
    for g in prange(rows.shape[0]):
        b = rows[g]
        last = poly[b, k_n - 1]
        for r in range(n):
            s = shelter_of[b, r]
            if s >= 0 and not inside_polygon(last, shelters[s, 0], shelters[s, 1]):
                shelter_of[b, r] = -1
                inspected[b, s] = -math.inf  # not inspected after all
        for r in range(n):
            if shelter_of[b, r] >= 0:
                mode[b, r] = SHELTER
            elif assign[b, r] >= 0:
                mode[b, r] = RETURN
                goal[b, r, 0], goal[b, r, 1], _ = nearest_on(
                    robots[b, r, 0], robots[b, r, 1], poly[b, assign[b, r]]
                )
            else:
                mode[b, r] = INNER
        free = np.empty(n, dtype=np.bool_)
        sent = np.empty(2, dtype=np.int64)
        for s in range(shelters.shape[0]):
            sx, sy = shelters[s, 0], shelters[s, 1]
            if t[b] - inspected[b, s] < revisit_s or not inside_polygon(last, sx, sy):
                continue
            for r in range(n):
                free[r] = mode[b, r] != SHELTER
            count = shelter_pick(sx, sy, poly[b], assign[b], free, robots[b], shelter_radius, sent)
            for q in range(count):
                r = sent[q]
                mode[b, r] = SHELTER
                goal[b, r, 0], goal[b, r, 1] = sx, sy
                shelter_of[b, r] = s
            if count > 0:
                inspected[b, s] = t[b]


@kernel
def _inner_limit(poly: F64, ox: float, oy: float, assign: I64, r_min: float, frac: float) -> float:
    """The outer radius of the inner robot's spiral: ``frac`` of the mean radius about the
    origin of the innermost curve searched, at least ``r_min``."""
    first = -1
    for r in range(assign.shape[0]):
        if assign[r] >= 0 and (first < 0 or assign[r] < first):
            first = assign[r]
    m = poly.shape[1]
    dist = np.empty(m)
    for j in range(m):
        dx, dy = poly[first, j, 0] - ox, poly[first, j, 1] - oy
        dist[j] = math.sqrt(dx * dx + dy * dy)
    return max(frac * (pairwise_sum(dist, 0, dist.shape[0]) / m), r_min)


@kernel
def _plan(
    way: F64, px: float, py: float, vx: float, vy: float, dist: float, cx: float, cy: float,
    radius: float, clearance: float,
) -> int:  # fmt: skip
    """Plan the detour of a course ``(vx, vy)`` from ``(px, py)`` that enters the circle
    ``(cx, cy, radius)`` after ``dist`` times the course: the entry point pushed out to the
    grown boundary, then the arc to where the course emerges. Writes ``way`` and returns the
    waypoint count."""
    ox, oy = px + dist * vx - cx, py + dist * vy - cy
    norm = max(math.sqrt(ox * ox + oy * oy), 1e-9)
    sx = cx + ox * (radius + clearance) / norm
    sy = cy + oy * (radius + clearance) / norm
    way[0, 0], way[0, 1] = sx, sy
    return 1 + arc_route(cx, cy, radius, sx, sy, vx, vy, clearance, 0, way[1:])


@stage
def _inner_course(
    px: float, py: float, ox: float, oy: float, cur: float, lim: float, step: float,
    r_min: float,
) -> tuple[float, float, float]:  # fmt: skip
    """INNER: towards the next point of the clockwise spiral about ``(ox, oy)`` (its radius
    ``cur`` grows by ``2 r_min`` a lap, back to ``r_min`` past ``lim``, at most 60 deg a
    step); returns the course and the new radius."""
    phi = math.atan2(py - oy, px - ox)
    dphi = min(math.pi / 3.0, step / max(cur, r_min))
    nxt = cur + 2.0 * r_min * dphi / (2.0 * math.pi)
    if nxt > lim:
        nxt = r_min
    gx = ox + nxt * math.cos(phi - dphi)
    gy = oy + nxt * math.sin(phi - dphi)
    vx, vy = towards(px, py, gx, gy, step)
    return vx, vy, nxt


@stage
def _next_mode(
    mode: I64, goal: F64, shelter_of: I64, r: int, m_r: int, px: float, py: float, nx: float,
    ny: float, step: float, follow_curve: bool,
) -> None:  # fmt: skip
    """Robot ``r``'s mode for the next decision: RETURN -> TANGENT once at the goal, TANGENT
    -> CIRCLE unless ``follow_curve``, SHELTER -> RETURN at the shelter (to ``(nx, ny)``,
    the curve's nearest point)."""
    dx, dy = goal[r, 0] - px, goal[r, 1] - py
    arrived = math.sqrt(dx * dx + dy * dy) <= step
    if m_r == RETURN and arrived:
        mode[r] = TANGENT
    elif m_r == TANGENT and not follow_curve:
        mode[r] = CIRCLE
    elif m_r == SHELTER and arrived:
        mode[r] = RETURN
        goal[r, 0], goal[r, 1] = nx, ny
        shelter_of[r] = -1


@stage
def _detour(
    px: float, py: float, vx: float, vy: float, step: float, centers: F64, radii: F64,
    known: B8, route: F64, route_at: I64, route_len: I64, r: int, clearance: float,
) -> tuple[float, float]:  # fmt: skip
    """The course round a known obstacle: where the course ``(vx, vy)`` enters one or a
    detour is under way, towards the route's next waypoint (planned at the entry,
    :func:`_plan`); else the course itself."""
    tau, hit = segment_circle_entry(px, py, vx * step, vy * step, centers, radii, px, py,
                                    math.inf, known)  # fmt: skip
    at, length = route_at[r], route_len[r]
    if at < length or hit >= 0:
        while at < length:
            wx, wy = route[at, 0] - px, route[at, 1] - py
            if not math.sqrt(wx * wx + wy * wy) < REACHED_M:
                break
            at += 1
        if at >= length:
            at = length = 0
            if hit >= 0:
                length = _plan(route, px, py, vx, vy, tau * step, centers[hit, 0],
                               centers[hit, 1], radii[hit], clearance)  # fmt: skip
        route_at[r], route_len[r] = at, length
        if length > 0:
            vx, vy = towards(px, py, route[at, 0], route[at, 1], step)
    return vx, vy


@batched
def act_step(
    live: B8, robots: F64, mode: I64, goal: F64, assign: I64, poly: F64, origin: F64,
    inner_r: F64, shelter_of: I64, known: B8, n_known: I64, centers: F64, radii: F64,
    route: F64, route_len: I64, route_at: I64, step: float, r_min: float,
    inner_fraction: float, clearance: float, follow_curve: bool, out: NDArray[np.float32],
) -> None:  # fmt: skip
    """One decision of basic motion for every live search (``out`` (B, n, 2) float32
    actions; the ended searches' rows are left as they are).

    Per robot: the velocity its mode gives (RETURN / SHELTER: to its goal; TANGENT: the
    clockwise tangent of its curve at the nearest point; CIRCLE: the clockwise tangent of the
    circle about the origin; INNER: towards the next point of a clockwise spiral about the
    origin whose radius grows by two detection radii ``r_min`` a lap up to
    :func:`_inner_limit`, then starts again, each step at most 60 deg further round); the
    mode for the next decision (RETURN -> TANGENT once at the goal, TANGENT -> CIRCLE unless
    ``follow_curve``, SHELTER -> RETURN at the shelter, to the curve's nearest point); then,
    where the course enters a known obstacle or a detour is under way, the course to the
    route's next waypoint (a route planned at the entry: the point on the grown boundary
    there, then :func:`arc_route`'s shorter side). A change in the known obstacles drops the
    routes of that search.
    """
    nb, n = robots.shape[0], robots.shape[1]
    for b in prange(nb):
        if not live[b]:
            continue
        count = 0
        for j in range(known.shape[1]):
            if known[b, j]:
                count += 1
        if count != n_known[b]:
            n_known[b] = count
            for r in range(n):
                route_len[b, r] = 0
                route_at[b, r] = 0
        ox, oy = origin[b, 0], origin[b, 1]
        lim, have_lim = 0.0, False  # the inner spiral's limit, once needed
        for r in range(n):
            px, py = robots[b, r, 0], robots[b, r, 1]
            m_r = mode[b, r]
            vx, vy = 0.0, 0.0
            nx, ny = px, py  # the nearest point of the robot's curve
            if assign[b, r] >= 0 and m_r in (TANGENT, SHELTER):
                nx, ny, seg = nearest_on(px, py, poly[b, assign[b, r]])
                if m_r == TANGENT:
                    vx, vy = clockwise_tangent_at(poly[b, assign[b, r]], seg)
            if m_r == CIRCLE:
                vx, vy = circle_tangent_at(px, py, ox, oy)
            elif m_r in (RETURN, SHELTER):
                vx, vy = towards(px, py, goal[b, r, 0], goal[b, r, 1], step)
            elif m_r == INNER:
                if not have_lim:
                    lim = _inner_limit(poly[b], ox, oy, assign[b], r_min, inner_fraction)
                    have_lim = True
                vx, vy, nxt = _inner_course(px, py, ox, oy, inner_r[b, r], lim, step, r_min)
                inner_r[b, r] = nxt
            _next_mode(mode[b], goal[b], shelter_of[b], r, m_r, px, py, nx, ny, step,
                       follow_curve)  # fmt: skip
            if count > 0:
                vx, vy = _detour(px, py, vx, vy, step, centers, radii, known[b], route[b, r],
                                 route_at[b], route_len[b], r, clearance)  # fmt: skip
            out[b, r, 0] = vx
            out[b, r, 1] = vy
