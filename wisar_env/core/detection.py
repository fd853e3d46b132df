"""Imperfect detection of the target: Koopman's inverse-cube law, compiled kernels.

With ``RobotConfig.detection == "lateral_range"`` the person is not detected for certain
inside a disc: a robot at distance ``r`` detects it at the hazard rate

    lambda(r) = c / r^3,  c = v_R W^2 / (8 pi),

``v_R`` the robots' speed (``robot_speed_mps``), ``W`` the sweep width (``sweep_width_m``)
([K46], [W02]). Over a straight piece on which the pair's relative motion is linear (offset
``x`` from the line, along-track coordinate ``s``, relative speed ``w``) the hazard
integrates in closed form,

    H = (c / w) [s / (x^2 sqrt(x^2 + s^2))]_{s0}^{s1},

so a whole pass at ``w = v_R`` gives ``H = W^2 / (4 pi x^2)`` and the lateral range curve
``p(x) = 1 - exp(-W^2 / (4 pi x^2))``, whose integral over ``x`` is ``W``; a pair standing
still for ``d`` seconds gives ``H = c d / r^3``. :func:`piece_hazard` is that closed form in
a form without cancellation (nor a division by ``w``, so standing still is its limit).

A search's cumulative hazard since its start is carried in the state
(:attr:`~wisar_env.core.state.SimState.detect_hazard`) with one ``Exp(1)`` threshold drawn
at reset (:attr:`~wisar_env.core.state.SimState.detect_threshold`, from the episode's own
detection stream, :mod:`wisar_env.seeding`); the person is detected when the hazard reaches
the threshold, at the time found by bisection inside the step (:data:`BISECTIONS` halvings
of the step, so to ``dt / 2^52``). Each step sums the closed form over every robot's straight
pieces (:func:`~wisar_env.core.sensing.move_robots`) and every piece of the person's path
between its knots, on their overlaps in time. ``r -> 0`` is an infinite hazard: a certain
detection.

Broad phase: a (robot, person piece) pair whose distance is at least ``d`` over the whole
step (bounding circles) adds at most ``c h / d^3`` over a step of ``h`` seconds; pairs whose
bound is below :data:`HAZARD_CUT` (1e-9 of the threshold's scale, an ``Exp(1)`` draw) are
skipped. The inverse-cube tail is heavy: for ``W = 20`` m, 1.4 m/s and 30 s steps that
distance is about 9 km, so on the shipped maps the cut rarely skips anything.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg, batched, kernel, prange, stage

if TYPE_CHECKING:
    from wisar_env.core.params import CoreParams
    from wisar_env.core.person import PersonMove
    from wisar_env.core.sensing import TeamMove

__all__ = [
    "BISECTIONS", "HAZARD_CUT", "detect_lateral_range", "hazard_rate_constant", "lateral_range",
    "piece_hazard",
]  # fmt: skip

F64 = NDArray[np.float64]
Pieces = tuple[F64, F64, F64, F64]

#: Halvings of the step in the bisection for the detection time.
BISECTIONS = 52
#: Pairs whose hazard over the step is bounded below this are skipped (the broad phase).
HAZARD_CUT = 1e-9


def hazard_rate_constant(robot_speed_mps: float, sweep_width_m: float) -> float:
    """``c = v_R W^2 / (8 pi)``, m^3/s: the inverse-cube law's ``lambda(r) = c / r^3``."""
    return robot_speed_mps * sweep_width_m * sweep_width_m / (8.0 * math.pi)


@stage
def piece_hazard(dx: float, dy: float, vx: float, vy: float, dt: float, c: float) -> float:
    """The cumulative hazard of one piece of linear relative motion.

    Args:
        dx, dy: Relative position (robot minus person) at the piece's start, m.
        vx, vy: Relative velocity, m/s.
        dt: Duration, s (<= 0: nothing).
        c: The hazard constant (:func:`hazard_rate_constant`), m^3/s.

    Returns:
        ``int_0^dt c / r(t)^3 dt``, ``inf`` where the pair meets (``r = 0``).
    """
    if not dt > 0.0:
        return 0.0
    ex, ey = dx + vx * dt, dy + vy * dt
    r0, r1 = math.hypot(dx, dy), math.hypot(ex, ey)
    a0, a1 = dx * vx + dy * vy, ex * vx + ey * vy  # w * s at the ends
    if a0 < 0.0 < a1:  # the closest approach lies inside: (c / w x^2) (s1 / r1 - s0 / r0)
        cross = dx * vy - dy * vx  # w * x
        wx2 = cross * cross
        if wx2 == 0.0:  # through the person (or so close that w^2 x^2 underflows)
            return math.inf
        return c * (a1 / r1 - a0 / r0) / wx2
    if r0 == 0.0 or r1 == 0.0:
        return math.inf
    den = (a1 * r0 + a0 * r1) * r0 * r1
    if den == 0.0:  # no relative motion (or r0, r1 so small that den underflows)
        r3 = r0 * r0 * r0
        return math.inf if r3 == 0.0 else c * dt / r3
    # s0, s1 of one sign: F(s1) - F(s0) = (s1^2 - s0^2) / ((s1 r0 + s0 r1) r0 r1), w cancelled
    return c * dt * (a0 + a1) / den


@kernel
def _hazard_until(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, centre: F64, radius: F64, knot_t: F64,
    knot_m: F64, tau: float, c: float, cut: float,
) -> float:  # fmt: skip
    """One search's hazard from the step's start to ``tau``: robot pieces (n, P), (n, P, 2),
    bounding circles (n, 2), (n,); the person's knots (Q,), (Q, 2)."""
    total = 0.0
    q = knot_t.shape[0] - 1
    span = knot_t[q] - knot_t[0]
    for j in range(q):
        b_t0, b_t1 = knot_t[j], min(knot_t[j + 1], tau)
        if not b_t1 > b_t0:
            continue
        bx0, by0 = knot_m[j, 0], knot_m[j, 1]
        inv_b = 1.0 / (knot_t[j + 1] - knot_t[j])
        bvx, bvy = (knot_m[j + 1, 0] - bx0) * inv_b, (knot_m[j + 1, 1] - by0) * inv_b
        mx, my = 0.5 * (bx0 + knot_m[j + 1, 0]), 0.5 * (by0 + knot_m[j + 1, 1])
        half = 0.5 * math.hypot(knot_m[j + 1, 0] - bx0, knot_m[j + 1, 1] - by0)
        for i in range(a_t0.shape[0]):
            gap = math.hypot(centre[i, 0] - mx, centre[i, 1] - my) - radius[i] - half
            if gap > 0.0 and c * span < cut * gap * gap * gap:
                continue  # the broad phase: at most c span / gap^3 over the step
            for p in range(a_t0.shape[1]):
                lo, hi = max(a_t0[i, p], b_t0), min(a_t1[i, p], b_t1)
                if not hi > lo:
                    continue
                dur_a = a_t1[i, p] - a_t0[i, p]
                vax = (a_p1[i, p, 0] - a_p0[i, p, 0]) / dur_a
                vay = (a_p1[i, p, 1] - a_p0[i, p, 1]) / dur_a
                sa, sb = lo - a_t0[i, p], lo - b_t0
                dx = a_p0[i, p, 0] + vax * sa - bx0 - bvx * sb
                dy = a_p0[i, p, 1] + vay * sa - by0 - bvy * sb
                total += piece_hazard(dx, dy, vax - bvx, vay - bvy, hi - lo, c)
    return total


@batched
def _lateral_range(
    a_t0: F64, a_t1: F64, a_p0: F64, a_p1: F64, centre: F64, radius: F64, knot_t: F64,
    knot_m: F64, hazard: F64, threshold: F64, c: float, cut: float, out_hazard: F64,
    out_t: F64,
) -> None:  # fmt: skip
    """Fill ``out_hazard`` (B,) with each search's cumulative hazard after the step and
    ``out_t`` (B,) with the detection time (``inf``: none); the step runs over the person's
    knots ``knot_t`` (B, Q)."""
    for b in prange(knot_t.shape[0]):
        q = knot_t.shape[1] - 1
        t0, t1 = knot_t[b, 0], knot_t[b, q]
        total = hazard[b] + _hazard_until(a_t0[b], a_t1[b], a_p0[b], a_p1[b], centre[b],
                                          radius[b], knot_t[b], knot_m[b], t1, c, cut)  # fmt: skip
        if not total >= threshold[b]:
            out_hazard[b], out_t[b] = total, math.inf
            continue
        lo, hi = t0, t1  # the cumulative hazard is below the threshold at lo, at it at hi
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if hazard[b] + _hazard_until(a_t0[b], a_t1[b], a_p0[b], a_p1[b], centre[b],
                                         radius[b], knot_t[b], knot_m[b], mid, c,
                                         cut) >= threshold[b]:  # fmt: skip
                hi = mid
            else:
                lo = mid
        out_hazard[b], out_t[b] = threshold[b], hi


def lateral_range(
    pieces: Pieces, centre: F64, radius: F64, knot_t: F64, knot_m: F64, hazard: F64,
    threshold: F64, c: float,
) -> tuple[F64, F64]:  # fmt: skip
    """A step's lateral-range detection of the person in ``B`` searches.

    Args:
        pieces: The robots' straight pieces: start / end times (B, n, P) each, start / end
            positions (B, n, P, 2) each (:func:`~wisar_env.core.sensing.move_robots`).
        centre, radius: (B, n, 2), (B, n) circles holding each robot's path, m.
        knot_t, knot_m: (B, Q), (B, Q, 2) the person's knots over the step (straight lines in
            between), s and m.
        hazard: (B,) the cumulative hazard before the step.
        threshold: (B,) the ``Exp(1)`` thresholds.
        c: The hazard constant (:func:`hazard_rate_constant`), m^3/s.

    Returns:
        ``(hazard, t_found)``: (B,) the cumulative hazard after the step (the threshold
        where the person is detected) and the detection time, s (``inf`` where none).
    """
    nb = knot_t.shape[0]
    out_h, out_t = np.empty(nb), np.empty(nb)
    a_t0, a_t1, a_p0, a_p1 = pieces
    _lateral_range(arg(a_t0), arg(a_t1), arg(a_p0), arg(a_p1), arg(centre), arg(radius),
                   arg(knot_t), arg(knot_m), arg(hazard), arg(threshold), float(c),
                   HAZARD_CUT, out_h, out_t)  # fmt: skip
    return out_h, out_t


def detect_lateral_range(
    params: CoreParams, team: TeamMove, path: PersonMove, hazard: F64, threshold: F64,
    t_disc: F64,
) -> tuple[F64, F64]:  # fmt: skip
    """The ``"lateral_range"`` detector of :data:`wisar_env.models.DETECTORS`:
    :func:`lateral_range` with the configured speed and sweep width (``t_disc`` unused)."""
    rc = params.config.robots
    c = hazard_rate_constant(rc.robot_speed_mps, rc.sweep_width_m)
    return lateral_range(team.pieces, team.centre_m, team.radius_m, path.knot_t, path.knot_m,
                         hazard, threshold, c)  # fmt: skip
