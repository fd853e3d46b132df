"""The simulated lost person of [M11] §VI-A/B over a batch of searches (the batched core).

Behaviour, in the order it is applied on each sub-interval ``[a, b]`` of the motion (the
sub-intervals cut at perturbations, clue drops, the start of shelter seeking and, over the
head start, every decision interval: :class:`~wisar_env.core.params.Timeline`):

* **Nominal speed and direction** are drawn once per episode (speed from the person profile's
  nominal mean-target-speed PDF, heading uniform), or given (the evaluator sets them). Both
  are always drawn, so giving one does not shift the rest of the target's random stream.
  With a likely-direction prior (Eq. (8)) the nominal speed is scaled by ``q(heading)``, the
  factor the prediction applies to the ray in that direction.
* **Perturbations** at every multiple of ``perturbation_period_s`` (120 s): the speed is
  redrawn from ``N(v, (0.1 v / 3)^2)`` around the nominal ``v`` (clipped at 0) and the heading
  shifted by ``N(0, (15 deg / 3)^2)`` ([M11] §VI-B). The paper's "variance of 0.0056 m/s" for
  v = 0.17 m/s is the standard deviation 0.1 x 0.17 / 3 = 0.0057 m/s (its unit says so), not
  a variance.
* **Shelter seeking**: from ``shelter_after_s`` (900 s) on, if a shelter lies within
  ``shelter_perception_m`` at the start of a sub-interval, the heading points straight at the
  nearest one; the person stops on reaching it (an unobstructed straight final approach) and
  stays there, dropping no more clues.
* **Slope**: the slope of the terrain ahead along the heading scales the speed by the Eq. (6)
  law the prediction assumes, measured the way the prediction measures it: the least-squares
  slope (Eq. (5)) of heights sampled about one cell apart over the next ``slope_length_m``
  (40 m by default, the distance the prediction averages over per propagation at the median
  speed: 0.14 m/s x 300 s). v0.1 used the gradient at the person's cell instead, a length
  scale of a few metres at which the procedural terrain was far steeper (median 31 deg) than
  the ray slopes of the curves (~5 deg), so the simulated child walked much slower than the
  prediction assumed. Where the factor is 0 (impassable) the person stands still for the
  sub-interval and, at the next perturbation, turns to the nearest passable heading (steps of
  15 deg, alternately left and right). On the way to a shelter it makes that detour at once.
* **Obstacles** (known or not) are never entered: a move that would enter a circle stops on
  its boundary and continues, for the rest of its length, along the boundary tangent on the
  side closer to the heading; the heading itself is kept, so the person works around.
* **Map edge**: the heading component that would leave the map is reflected (the person turns
  back in, like a walker following the boundary of the search area).
* **Clues** are dropped at the person's position at every multiple of ``clue_period_s``.

Motion is piecewise linear in time; the knots recorded make detection exact.

The randomness is drawn at reset (:func:`draw_person`): the nominal speed and heading and a
table of standard normals, one pair per perturbation of the episode, in the order a scalar
walker draws them from the target stream as it goes, so a step needs no generator.

The rules are written once as scalar code: the kernel :func:`move_people`, a loop over the
``B`` searches and their sub-intervals, each one :func:`move_sub_interval`: a perturbation
(:func:`perturbed`, then :func:`passable_heading` if stuck), shelter seeking
(:func:`head_for_shelter`), the slope ahead (:func:`speed_factor_ahead` over
:func:`slope_speed`, which reads the terrain with :func:`wisar_env.rays.height_at` and Eq. (6)
with :func:`~wisar_env.rays.slope_factor`, the prediction's own) and the move
(:func:`move_on`: :func:`reaches_shelter` or :func:`walk`, with :func:`edge_exit` and
:func:`~wisar_env.geometry.segment_circle_entry`). Every step is a kernel
(:mod:`wisar_env._jit`); those that only name a step of their caller are
:func:`~wisar_env._jit.stage` kernels, inlined into it.
:func:`advance_person` around them allocates the outputs and calls :func:`move_people` once.
:class:`TargetState` is one person at one instant, as the renderer reads it.

Shapes: ``B`` searches, ``S`` sub-intervals of a phase, ``Q`` knots. Units m, s, rad.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg, kernel, prange, stage
from wisar_env.core.params import CoreParams
from wisar_env.geometry import segment_circle_entry
from wisar_env.rays import height_at, slope_factor

__all__ = [
    "Person", "PersonMove", "PhaseBuffers", "TargetState", "advance_person", "draw_person",
    "slope_law_args",
]  # fmt: skip

F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
_EPS_M = 1e-6  # stand-off from a circle boundary after a contact, m
_MAX_CONTACTS = 8  # contacts (obstacles or edges) handled per sub-interval
_TURN_STEP_RAD = math.radians(15.0)
_N_TURNS = 12  # turns tried each way, up to 180 deg


@dataclass(frozen=True, slots=True)
class TargetState:
    """One person at one instant (search 0 of :class:`Person`, as the renderer reads it).

    Attributes:
        x_m, y_m: Position, m.
        heading_rad: Walking direction, rad (0 = east, counter-clockwise).
        nominal_speed_mps: The episode's nominal mean speed, m/s.
        speed_mps: Current (perturbed) speed on flat ground, m/s.
        sheltered: In a shelter (stays for good).
        blocked: The last sub-interval was impassable; turn at the next perturbation.
    """

    x_m: float
    y_m: float
    heading_rad: float
    nominal_speed_mps: float
    speed_mps: float
    sheltered: bool = False
    blocked: bool = False

    @property
    def position_m(self) -> NDArray[np.float64]:
        """(2,) position, m."""
        return np.array([self.x_m, self.y_m])


@dataclass(frozen=True, slots=True, eq=False)
class Person:
    """The person in every search, (B,) arrays.

    Attributes:
        x_m, y_m, heading_rad, nominal_mps, speed_mps: As :class:`TargetState`.
        sheltered, blocked: Flags, as there.
        normals: (B, 2 * n_perturb) standard normals drawn at reset (speed, heading) pairs.
        strategy: (B,) the behavioural person's current strategy (a code of
            :data:`~wisar_env.behaviour.STRATEGIES`; -1 for the predictor person).
        goal_x, goal_y: (B,) its goal (view enhancing, backtracking), m.
        feature, feature_sense: (B,) the feature segment it follows (-1: none) and which way.
        uniforms: (B, D, 3) its draws at reset, three uniforms per decision ((B, 0, 3) for
            the predictor person).
        strategy_log: (B, D) the strategy of each decision taken so far (-1: not yet).
    """

    x_m: F64
    y_m: F64
    heading_rad: F64
    nominal_mps: F64
    speed_mps: F64
    sheltered: B8
    blocked: B8
    normals: F64
    strategy: NDArray[np.int64]
    goal_x: F64
    goal_y: F64
    feature: NDArray[np.int64]
    feature_sense: NDArray[np.int64]
    uniforms: F64
    strategy_log: NDArray[np.int64]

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
           "normals", "strategy", "goal_x", "goal_y", "feature", "feature_sense", "uniforms",
           "strategy_log")  # fmt: skip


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
            the heading and the perturbation normals (as a scalar walker would), then, for
            the behavioural person only, three uniforms per decision.
        speed_mps, heading_rad: Optional (B,) overrides (NaN: the config's or drawn).

    Returns:
        The initial person of every search.
    """
    tg = params.config.target
    b = len(rngs)
    drawn = np.empty((b, 2))
    normals = np.empty((b, 2 * params.n_perturb))
    n_dec = params.n_decisions
    uniforms = np.empty((b, n_dec, 3))
    for i, rng in enumerate(rngs):
        drawn[i, 0] = float(np.interp(rng.random(), params.speed_u, params.speed_v))
        drawn[i, 1] = float(rng.uniform(-math.pi, math.pi))
        normals[i] = rng.standard_normal(2 * params.n_perturb)
        if n_dec:
            uniforms[i] = rng.random((n_dec, 3))
    v = drawn[:, 0] if tg.target_speed_mps is None else np.full(b, tg.target_speed_mps)
    h = drawn[:, 1] if tg.target_heading_rad is None else np.full(b, tg.target_heading_rad)
    if speed_mps is not None:
        v = np.where(np.isnan(speed_mps), v, speed_mps)
    if heading_rad is not None:
        h = np.where(np.isnan(heading_rad), h, heading_rad)
    prior = tg.person.direction
    if prior is not None:  # Eq. (8)
        v = v * np.array([float(prior.relative(float(x))) for x in h])
    lkp = params.lkp_m
    no = np.zeros(b, dtype=bool)
    return Person(np.full(b, lkp[0]), np.full(b, lkp[1]), h.astype(np.float64),
                  v.astype(np.float64), v.astype(np.float64), no, no.copy(), normals,
                  np.full(b, -1, dtype=np.int64), np.full(b, lkp[0]), np.full(b, lkp[1]),
                  np.full(b, -1, dtype=np.int64), np.ones(b, dtype=np.int64), uniforms,
                  np.full((b, n_dec), -1, dtype=np.int64))  # fmt: skip


# ----------------------------------------------------------------------------- kernels
@stage
def slope_ahead(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64,
    x: float, y: float, heading: float,
) -> float:  # fmt: skip
    """``tan gamma``: the least-squares slope (Eq. (5)) of the heights at ``ahead_r`` (L,) m
    ahead of ``(x, y)`` along ``heading``, weighted by ``ahead_w`` (L,) 1/m."""
    ux, uy = math.cos(heading), math.sin(heading)
    tan_gamma = 0.0
    for k in range(ahead_r.shape[0]):
        r = ahead_r[k]
        h = height_at(heights, ox, oy, 1.0 / cell_m, x + r * ux, y + r * uy)
        tan_gamma += h * ahead_w[k]
    return tan_gamma


@kernel
def slope_speed(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    x: float, y: float, heading: float,
) -> float:  # fmt: skip
    """Eq. (6) of [M11]: the speed factor of the slope ahead of ``(x, y)`` along ``heading``
    (:func:`slope_ahead`); 0 where impassable.

    Args:
        law: (4,) ``max_incline_rad, max_decline_rad, q_max_incline, q_max_decline``.
    """
    tan_gamma = slope_ahead(heights, ox, oy, cell_m, ahead_r, ahead_w, x, y, heading)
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


@stage
def add_knot(knot_t: F64, knot_m: F64, count: int, t: float, x: float, y: float) -> int:
    """Record the knot ``(t, (x, y))`` at index ``count`` of ``knot_t`` (Q,), ``knot_m``
    (Q, 2); the new count."""
    knot_t[count], knot_m[count, 0], knot_m[count, 1] = t, x, y
    return count + 1


@stage
def pad_knots(knot_t: F64, knot_m: F64, count: int) -> None:
    """Fill ``knot_t`` (Q,), ``knot_m`` (Q, 2) from index ``count`` with the last knot."""
    for i in range(count, knot_t.shape[0]):
        knot_t[i] = knot_t[count - 1]
        knot_m[i, 0], knot_m[i, 1] = knot_m[count - 1, 0], knot_m[count - 1, 1]


@kernel
def walk(
    x: float, y: float, heading: float, length: float, centers: F64, radii: F64,
    extent: F64, a: float, h: float, record: bool, knot_t: F64, knot_m: F64, count: int,
) -> tuple[float, float, float, int]:  # fmt: skip
    """Walk ``length`` m from ``(x, y)`` along ``heading``: a move that would enter an obstacle
    stops ``_EPS_M`` short of its boundary and goes on along the tangent on the heading's side;
    the heading component that would leave the map is reflected. At most ``_MAX_CONTACTS``
    contacts; the rest of the move after them is lost.

    Args:
        extent: (4,) ``xmin, xmax, ymin, ymax``, m.
        a, h: Start and length of the sub-interval, s: a contact at path fraction ``f`` is
            the knot ``(a + f h, position)``.
        record: Append the contacts before the end to ``knot_t`` (Q,), ``knot_m`` (Q, 2)
            from index ``count`` (:func:`add_knot`).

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
            count = add_knot(knot_t, knot_m, count, a + frac * h, x, y)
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


@stage
def perturbed(
    nominal: float, z_speed: float, z_heading: float, speed_3sd: float, heading_sd: float,
    heading: float,
) -> tuple[float, float]:  # fmt: skip
    """A perturbation ([M11] §VI-B): ``(speed, heading)``, the speed redrawn around the
    ``nominal`` one, ``N(v, (speed_3sd v / 3)^2)`` clipped at 0, and ``heading`` shifted by
    ``N(0, heading_sd^2)``, from the standard normals ``z_speed``, ``z_heading``."""
    speed = max(nominal + (speed_3sd * nominal / 3.0) * z_speed, 0.0)
    return speed, heading + heading_sd * z_heading


@stage
def head_for_shelter(
    shelters: F64, perception: float, seeking: bool, x: float, y: float, heading: float
) -> tuple[float, float, float, float]:
    """Shelter seeking: ``(distance, sx, sy, heading)``, the nearest shelter within
    ``perception`` m of ``(x, y)`` and the heading straight at it, once ``seeking``;
    ``(inf, x, y, heading)`` when none is in sight."""
    seek_d, sx, sy = math.inf, x, y
    if seeking and shelters.shape[0] > 0:
        d, px, py = nearest_shelter(shelters, x, y)
        if d <= perception:
            seek_d, sx, sy = d, px, py
            if d > 0.0:
                heading = math.atan2(sy - y, sx - x)
    return seek_d, sx, sy, heading


@stage
def speed_factor_ahead(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    x: float, y: float, heading: float, to_shelter: bool,
) -> tuple[float, float]:  # fmt: skip
    """``(q, heading)``: the Eq. (6) factor of the slope ahead (:func:`slope_speed`) and the
    heading it holds for; on the way to a shelter (``to_shelter``) an impassable slope is
    detoured at once (:func:`passable_heading`), otherwise the person stands still."""
    q = slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
    if q == 0.0 and to_shelter:
        heading = passable_heading(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
        q = slope_speed(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y, heading)
    return q, heading


@stage
def reaches_shelter(
    x: float, y: float, sx: float, sy: float, seek_d: float, reach: float, centers: F64,
    radii: F64,
) -> bool:  # fmt: skip
    """Whether a move of ``reach`` m from ``(x, y)`` ends in the shelter ``(sx, sy)``,
    ``seek_d`` m away: within reach, by an unobstructed straight final approach."""
    arrive = seek_d <= reach + 1e-9
    if arrive:
        tau, _ = segment_circle_entry(x, y, sx - x, sy - y, centers, radii, x, y, math.inf)
        arrive = tau == math.inf
    return arrive


@stage
def move_on(
    x: float, y: float, heading: float, reach: float, seek_d: float, sx: float, sy: float,
    centers: F64, radii: F64, extent: F64, a: float, e: float, record: bool, knot_t: F64,
    knot_m: F64, count: int,
) -> tuple[float, float, float, bool, int]:  # fmt: skip
    """The move of ``reach`` m over ``[a, e]``: into the shelter ``(sx, sy)`` when it
    :func:`reaches_shelter` (arriving at ``a + h seek_d / reach``), otherwise a :func:`walk`.

    Returns:
        ``(x, y, heading, sheltered, count)`` at ``e``.
    """
    h = e - a
    safe = reaches_shelter(x, y, sx, sy, seek_d, reach, centers, radii)
    if safe:
        t_arr = min(a + h * seek_d / reach, e)
        x, y = sx, sy
        if record and t_arr < e:
            count = add_knot(knot_t, knot_m, count, t_arr, x, y)
    else:
        x, y, heading, count = walk(x, y, heading, reach, centers, radii, extent, a, h, record,
                                    knot_t, knot_m, count)  # fmt: skip
    return x, y, heading, safe, count


@stage
def move_sub_interval(
    heights: F64, ox: float, oy: float, cell_m: float, ahead_r: F64, ahead_w: F64, law: F64,
    centers: F64, radii: F64, extent: F64, shelters: F64, jitter: F64,
    nominal: float, normals: F64, k: int, seeking: bool, a: float, e: float,
    x: float, y: float, heading: float, speed: float, stuck: bool,
    record: bool, knot_t: F64, knot_m: F64, count: int,
) -> tuple[float, float, float, float, bool, bool, int]:  # fmt: skip
    """One sub-interval ``[a, e]`` of a person not yet sheltered, in the order of the rules:
    a perturbation (draw ``k`` of ``normals`` (2 P,), none if ``k < 0``), then a turn if
    ``stuck``; shelter seeking; the slope factor ahead; the move (see :func:`move_people` for
    the other arguments).

    Returns:
        ``(x, y, heading, speed, sheltered, stuck, count)`` at ``e``.
    """
    if k >= 0:
        speed, heading = perturbed(nominal, normals[2 * k], normals[2 * k + 1], jitter[0],
                                   jitter[1], heading)  # fmt: skip
        if stuck:
            heading = passable_heading(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y,
                                       heading)  # fmt: skip
    seek_d, sx, sy, heading = head_for_shelter(shelters, jitter[2], seeking, x, y, heading)
    q, heading = speed_factor_ahead(heights, ox, oy, cell_m, ahead_r, ahead_w, law, x, y,
                                    heading, seek_d < math.inf)  # fmt: skip
    stuck = q == 0.0
    reach = speed * q * (e - a)
    safe = False
    if not stuck and reach > 0.0:
        x, y, heading, safe, count = move_on(x, y, heading, reach, seek_d, sx, sy, centers,
                                             radii, extent, a, e, record, knot_t, knot_m,
                                             count)  # fmt: skip
    return x, y, heading, speed, safe, stuck, count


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
    ([M11] §VI-A/B): :func:`move_sub_interval` until sheltered, the knot at each end, a clue
    where one is due.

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
    for b in prange(rows.shape[0]):
        r = rows[b]
        heights = stack[terrain[b]]
        x, y, heading, speed = x_m[b], y_m[b], heading_rad[b], speed_mps[b]
        safe, stuck = sheltered[b], blocked[b]
        kt, km = knot_t[b], knot_m[b]
        count = add_knot(kt, km, 0, t0_s[r], x, y)
        for j in range(width):
            if not valid[r, j]:
                continue
            e = b_s[r, j]
            if not safe:
                x, y, heading, speed, safe, stuck, count = move_sub_interval(
                    heights, ox, oy, cell_m, ahead_r, ahead_w, law, centers, radii, extent,
                    shelters, jitter, nominal[b], normals[b], perturb[r, j], seek_at[r, j],
                    a_s[r, j], e, x, y, heading, speed, stuck, record, kt, km, count,
                )  # fmt: skip
            if record:
                count = add_knot(kt, km, count, e, x, y)
            if drop_at[r, j] and not safe:
                drop[b, j] = True
                drop_m[b, j, 0], drop_m[b, j, 1] = x, y
        pad_knots(kt, km, count)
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
    out = PhaseBuffers.for_rows(params, rows, knots, _MAX_CONTACTS + 2)
    x, y = person.x_m.copy(), person.y_m.copy()
    heading, speed = person.heading_rad.copy(), person.speed_mps.copy()
    sheltered, blocked = person.sheltered.copy(), person.blocked.copy()
    move_people(
        np.ascontiguousarray(rows, dtype=np.intp), out.width, tl.t0_s, tl.a_s, tl.b_s,
        tl.valid, tl.perturb, tl.drop, tl.seek, params.heights, arg(terrain, np.int64),
        float(hm.origin_m[0]), float(hm.origin_m[1]), float(hm.cell_size_m), params.ahead_r,
        params.ahead_w, slope_law_args(params), params.centers_m, params.radii_m,
        np.array(params.extent_m, dtype=np.float64), params.shelters_m,
        np.array([tg.speed_jitter_3sigma, tg.heading_jitter_3sigma_rad / 3.0,
                  tg.shelter_perception_m]),
        person.nominal_mps, person.normals, x, y, heading, speed, sheltered, blocked,
        knots, out.knot_t, out.knot_m, out.count, out.drop, out.drop_m,
    )  # fmt: skip
    new = replace(person, x_m=x, y_m=y, heading_rad=heading, speed_mps=speed,
                  sheltered=sheltered, blocked=blocked)  # fmt: skip
    return new, out.path(params, rows)


def slope_law_args(params: CoreParams) -> F64:
    """(4,) the person's Eq. (6) law as the kernels take it: max incline / decline (rad) and
    the speed factors there."""
    law = params.slope_law
    return np.array([law.max_incline_rad, law.max_decline_rad, law.q_max_incline,
                     law.q_max_decline])  # fmt: skip


@dataclass(frozen=True, slots=True, eq=False)
class PhaseBuffers:
    """What a person model's kernel writes over a phase: the path's knots (``knot_t`` (B, Q),
    ``knot_m`` (B, Q, 2), ``count`` (B,)) and the clues dropped (``drop`` (B, S), ``drop_m``
    (B, S, 2)), for ``width`` = S sub-intervals."""

    width: int
    knot_t: F64
    knot_m: F64
    count: NDArray[np.intp]
    drop: B8
    drop_m: F64

    @classmethod
    def for_rows(
        cls, params: CoreParams, rows: NDArray[np.intp], knots: bool, knots_per_cut: int
    ) -> PhaseBuffers:
        """Buffers for the phases ``rows``: room for ``knots_per_cut`` knots a sub-interval
        (one knot in all with ``knots`` off)."""
        nb = rows.shape[0]
        width = int(params.timeline.n_cuts[rows].max())  # sub-intervals are packed first
        q_max = 1 + width * knots_per_cut if knots else 1
        return cls(width, np.empty((nb, q_max)), np.empty((nb, q_max, 2)),
                   np.empty(nb, dtype=np.intp), np.zeros((nb, width), dtype=bool),
                   np.zeros((nb, width, 2)))  # fmt: skip

    def path(self, params: CoreParams, rows: NDArray[np.intp]) -> PersonMove:
        """The phase's :class:`PersonMove` (clues dropped at the sub-interval ends)."""
        return PersonMove(self.knot_t, self.knot_m, self.count, self.drop,
                          params.timeline.b_s[rows], self.drop_m)  # fmt: skip
