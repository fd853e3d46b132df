"""The scalar person of the first version: the tests' oracle for :mod:`wisar_env.core.person`.

The rules (nominal speed and heading, perturbations, shelter seeking, slope ahead, obstacle
slide, edge reflection, clue drops) are those of the core's person, described in
:mod:`wisar_env.core.person`; this is a second, independent implementation of them, one
person at a time in plain Python and numpy (its own sub-interval cuts, slope ahead, passable
heading, walk and shelter approach), so that the tests can check the core against it. Its
record and speed table are the oracle's own too (:mod:`tests.oracle.motion`).

Motion is piecewise linear in time; the knots returned make detection exact
(:mod:`wisar_env.geometry`). Scalars are Python floats; angles radians, lengths m, times s.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from tests.oracle.motion import PersonState as TargetState
from wisar_env.config import TargetConfig
from wisar_env.geometry import circle_entry
from wisar_env.lost_person import SlopeSpeedLaw, slope_speed_factor
from wisar_env.terrain import HeightMap

__all__ = [
    "TargetMove",
    "TargetWorld",
    "advance_target",
    "init_target",
    "slope_ahead",
    "slope_factor_scalar",
]

_EPS_M = 1e-6  # stand-off from a circle boundary after a contact, m
_MAX_CONTACTS = 8  # contacts (obstacles or edges) handled per sub-interval
_TURN_STEP_RAD = math.radians(15.0)
_NO_TIMES = np.zeros(0)
_NO_POINTS = np.zeros((0, 2))
_NO_TIMES.flags.writeable = False
_NO_POINTS.flags.writeable = False


@dataclass(frozen=True, slots=True, eq=False)
class TargetWorld:
    """What the person walks in (static over an episode).

    Attributes:
        heightmap: Terrain.
        centers_m: (m, 2) centres of all obstacles, known or not, m.
        radii_m: (m,) their radii, m.
        shelters_m: (s, 2) shelters, m.
        config: The target's settings.
        circles, shelters: Derived Python tuples for the scalar code.
        ahead_r, ahead_w: Derived sample offsets (m) along the heading and least-squares
            weights (1/m) of the slope ahead: ``b = sum(ahead_w * h(p + ahead_r u))``.
    """

    heightmap: HeightMap
    centers_m: NDArray[np.float64]
    radii_m: NDArray[np.float64]
    shelters_m: NDArray[np.float64]
    config: TargetConfig
    circles: tuple[tuple[float, float, float], ...] = field(init=False, repr=False)
    shelters: tuple[tuple[float, float], ...] = field(init=False, repr=False)
    ahead_r: NDArray[np.float64] = field(init=False, repr=False)
    ahead_w: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pairs = zip(self.centers_m.tolist(), self.radii_m.tolist(), strict=True)
        object.__setattr__(self, "circles", tuple((c[0], c[1], r) for c, r in pairs))
        object.__setattr__(self, "shelters", tuple((p[0], p[1]) for p in self.shelters_m.tolist()))
        length = self.config.slope_length_m
        n = max(1, round(length / self.heightmap.cell_size_m))
        j = np.arange(n + 1, dtype=np.float64)
        spacing = length / n
        object.__setattr__(self, "ahead_r", j * spacing)
        object.__setattr__(
            self, "ahead_w", (j - 0.5 * n) * 12.0 / (spacing * n * (n + 1.0) * (n + 2.0))
        )


@dataclass(frozen=True, slots=True, eq=False)
class TargetMove:
    """Result of :func:`advance_target` over ``[t0, t1]``.

    Attributes:
        state: The person at ``t1``.
        knot_t: (k,) knot times from ``t0`` to ``t1`` (non-decreasing), s.
        knot_m: (k, 2) positions at the knots; straight lines in between, m.
        clue_t: (c,) drop times of the clues dropped in ``(t0, t1]``, s.
        clue_m: (c, 2) their positions, m.
    """

    state: TargetState
    knot_t: NDArray[np.float64]
    knot_m: NDArray[np.float64]
    clue_t: NDArray[np.float64]
    clue_m: NDArray[np.float64]


def init_target(
    config: TargetConfig,
    lkp_m: tuple[float, float],
    rng: np.random.Generator,
    *,
    speed_mps: float | None = None,
    heading_rad: float | None = None,
    quantiles: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
) -> TargetState:
    """The person at the LKP at t = 0 ([M11] §VI-A).

    Args:
        config: Target settings; its ``target_speed_mps`` / ``target_heading_rad`` apply when
            the arguments are None.
        lkp_m: (x, y) of the LKP, m.
        rng: The target stream (speed and heading are always drawn, then overridden).
        speed_mps: Nominal speed, m/s (>= 0), overrides the config and the draw.
        heading_rad: Initial heading, rad, overrides the config and the draw.
        quantiles: Optional ``(u, v)`` table of the speed PDF's inverse CDF (see
            :func:`~wisar_env.core.params.speed_quantile_table`): the same inverse-CDF draw
            from one uniform, interpolated (error < 1e-6 m/s) instead of SciPy's (0.5 ms)
            per episode.

    Returns:
        The initial state.
    """
    if quantiles is None:
        drawn_speed = float(config.person_speed_pdf.sample(rng, 1)[0])
    else:
        drawn_speed = float(np.interp(rng.random(), *quantiles))
    drawn_heading = float(rng.uniform(-math.pi, math.pi))
    speed = speed_mps if speed_mps is not None else config.target_speed_mps
    heading = heading_rad if heading_rad is not None else config.target_heading_rad
    v = drawn_speed if speed is None else float(speed)
    h = drawn_heading if heading is None else float(heading)
    prior = config.person.direction
    if prior is not None:  # Eq. (8): the prediction scales the ray in this direction so
        v *= float(prior.relative(h))
    return TargetState(
        x_m=float(lkp_m[0]),
        y_m=float(lkp_m[1]),
        heading_rad=h,
        nominal_speed_mps=v,
        speed_mps=v,
    )


def _multiples(period: float | None, lo: float, hi: float, *, closed_hi: bool) -> list[float]:
    """Positive multiples ``k * period`` in ``[lo, hi)`` (or ``(lo, hi]``), snapped to the
    ends when within rounding of them."""
    if period is None:
        return []
    tol = 1e-9 * max(1.0, abs(hi))
    if closed_hi:
        k0, k1 = math.floor((lo + tol) / period) + 1, math.floor((hi + tol) / period)
    else:
        k0, k1 = math.ceil((lo - tol) / period), math.ceil((hi - tol) / period) - 1
    out = []
    for k in range(max(k0, 1), k1 + 1):
        t = k * period
        out.append(lo if abs(t - lo) <= tol else hi if abs(t - hi) <= tol else t)
    return out


def _edge_fraction(
    x: float, y: float, dx: float, dy: float, ext: tuple[float, ...]
) -> tuple[float, int]:
    """Fraction of ``(dx, dy)`` after which the point leaves the extent, and the axis (0/1)."""
    xmin, xmax, ymin, ymax = ext
    best, axis = math.inf, -1
    if dx > 0.0:
        best, axis = (xmax - x) / dx, 0
    elif dx < 0.0:
        best, axis = (xmin - x) / dx, 0
    if dy > 0.0 and (ymax - y) / dy < best:
        best, axis = (ymax - y) / dy, 1
    elif dy < 0.0 and (ymin - y) / dy < best:
        best, axis = (ymin - y) / dy, 1
    return max(best, 0.0), axis


def _first_obstacle(
    x: float, y: float, dx: float, dy: float, length: float, world: TargetWorld
) -> tuple[float, int]:
    """Entry fraction and index of the first obstacle on a segment (``inf`` if none);
    obstacles out of reach are skipped before the exact test."""
    near = [
        k for k, (cx, cy, r) in enumerate(world.circles)
        if (x - cx) ** 2 + (y - cy) ** 2 <= (r + length) ** 2
    ]  # fmt: skip
    if not near:
        return math.inf, 0
    idx = np.asarray(near)
    tau, j = circle_entry(
        np.array([[x, y]]), np.array([[dx, dy]]), world.centers_m[idx], world.radii_m[idx]
    )
    return float(tau[0]), int(idx[j[0]])


def _walk(
    x: float, y: float, heading: float, length: float, world: TargetWorld
) -> tuple[list[float], list[tuple[float, float]], float]:
    """Walk ``length`` m from ``(x, y)``: slide along obstacles, reflect at the map edge.

    Returns:
        ``(fractions, points, heading)``: path-length fractions in (0, 1] and positions of the
        knots after the start, and the heading at the end (reflections change it).
    """
    ext = world.heightmap.extent_m
    ux, uy = math.cos(heading), math.sin(heading)
    mx, my = ux, uy  # current move direction (differs from the heading while sliding)
    fracs: list[float] = []
    pts: list[tuple[float, float]] = []
    left = length
    for _ in range(_MAX_CONTACTS):
        dx, dy = mx * left, my * left
        tau_o, j = _first_obstacle(x, y, dx, dy, left, world)
        tau_e, axis = _edge_fraction(x, y, dx, dy, ext)
        if min(tau_o, tau_e) >= 1.0:
            x, y, left = x + dx, y + dy, 0.0
            break
        if tau_o <= tau_e:
            tau = max(tau_o - _EPS_M / left, 0.0)
            x, y = x + tau * dx, y + tau * dy
            cx, cy = world.centers_m[j]
            nx, ny = x - cx, y - cy
            norm = math.hypot(nx, ny)
            tx, ty = -ny / norm, nx / norm
            if tx * ux + ty * uy < 0.0:
                tx, ty = -tx, -ty
            mx, my = tx, ty
        else:
            tau = tau_e
            x, y = x + tau * dx, y + tau * dy
            xmin, xmax, ymin, ymax = ext
            x, y = min(max(x, xmin), xmax), min(max(y, ymin), ymax)
            if axis == 0:
                ux, mx = -ux, -mx
            else:
                uy, my = -uy, -my
        left -= tau * left
        fracs.append(1.0 - left / length)
        pts.append((x, y))
    if not fracs or fracs[-1] < 1.0:
        fracs.append(1.0)
        pts.append((x, y))
    return fracs, pts, math.atan2(uy, ux)


def slope_ahead(
    x: float, y: float, headings_rad: NDArray[np.float64], world: TargetWorld
) -> NDArray[np.float64]:
    """(H,) slope angles, rad, of the terrain ahead of ``(x, y)`` along each heading: the
    least-squares slope (Eq. (5) of [M11]) over the next ``slope_length_m``."""
    u = np.stack([np.cos(headings_rad), np.sin(headings_rad)], axis=-1)  # (H, 2)
    pts = np.array([x, y]) + world.ahead_r[None, :, None] * u[:, None, :]
    return np.arctan(world.heightmap.sample(pts) @ world.ahead_w)


def _speed_factor(x: float, y: float, heading: float, world: TargetWorld) -> float:
    """Eq. (6) factor for the slope ahead along ``heading``."""
    gamma = float(slope_ahead(x, y, np.array([heading]), world)[0])
    return slope_factor_scalar(gamma, world.config.person.slope_law)


def slope_factor_scalar(gamma_rad: float, law: SlopeSpeedLaw) -> float:
    """Scalar fast path of :func:`~wisar_env.lost_person.slope_speed_factor` (Eq. (6)),
    equal to it for every slope (tested); 0 where impassable."""
    if not law.max_decline_rad <= gamma_rad <= law.max_incline_rad:
        return 0.0
    if gamma_rad >= 0.0:
        return 1.0 + (law.q_max_incline - 1.0) / law.max_incline_rad * gamma_rad
    return 1.0 + (law.q_max_decline - 1.0) / law.max_decline_rad * gamma_rad


def _passable_heading(x: float, y: float, heading: float, world: TargetWorld) -> float:
    """The passable heading nearest to ``heading`` (15 deg steps, left first), or itself."""
    k = np.arange(1, 13)
    cand = heading + np.concatenate([[0.0], np.ravel(np.column_stack([k, -k])) * _TURN_STEP_RAD])
    slope = slope_ahead(x, y, cand, world)
    ok = np.flatnonzero(slope_speed_factor(slope, world.config.person.slope_law) > 0.0)
    return float(cand[ok[0]]) if ok.size else heading


def _nearest_shelter(x: float, y: float, world: TargetWorld) -> tuple[float, float, float]:
    """(distance, sx, sy) of the nearest shelter (``inf`` if none)."""
    best = (math.inf, x, y)
    for sx, sy in world.shelters:
        d = math.hypot(sx - x, sy - y)
        if d < best[0]:
            best = (d, sx, sy)
    return best


def advance_target(
    state: TargetState,
    t0_s: float,
    t1_s: float,
    world: TargetWorld,
    rng: np.random.Generator,
    max_dt_s: float | None = None,
) -> TargetMove:
    """Move the person from ``t0_s`` to ``t1_s`` (the rules of :mod:`wisar_env.core.person`).

    Args:
        state: The person at ``t0_s``.
        t0_s, t1_s: Interval, s, ``t1_s >= t0_s`` (t = 0 at the LKP).
        world: Terrain, obstacles, shelters and settings.
        rng: The target stream (perturbations).
        max_dt_s: Also cut at the multiples of this (the decision interval), so that one call
            over many steps equals one call per step.

    Returns:
        The state at ``t1_s``, the knots of the piecewise-linear path and the clues dropped.
    """
    cfg = world.config
    perturb = _multiples(cfg.perturbation_period_s, t0_s, t1_s, closed_hi=False)
    drops = _multiples(cfg.clue_period_s, t0_s, t1_s, closed_hi=True)
    cuts = {t0_s, t1_s, *perturb, *drops}
    if max_dt_s is not None:
        cuts.update(_multiples(max_dt_s, t0_s, t1_s, closed_hi=True))
    t_seek = cfg.shelter_after_s
    if t_seek is not None and t0_s < t_seek < t1_s:
        cuts.add(t_seek)
    bounds = sorted(cuts) if len(cuts) > 2 else [t0_s, t1_s]
    x, y, heading = state.x_m, state.y_m, state.heading_rad
    speed, sheltered, blocked = state.speed_mps, state.sheltered, state.blocked
    knot_t, knot_m = [t0_s], [(x, y)]
    clue_t: list[float] = []
    clue_m: list[tuple[float, float]] = []
    for a, b in itertools.pairwise(bounds):
        h = b - a
        if not sheltered:
            if a in perturb:
                v = state.nominal_speed_mps
                speed = max(float(rng.normal(v, cfg.speed_jitter_3sigma * v / 3.0)), 0.0)
                heading += float(rng.normal(0.0, cfg.heading_jitter_3sigma_rad / 3.0))
                if blocked:
                    heading = _passable_heading(x, y, heading, world)
            seek_d = math.inf
            if t_seek is not None and a >= t_seek - 1e-9 and world.shelters:
                d, sx, sy = _nearest_shelter(x, y, world)
                if d <= cfg.shelter_perception_m:
                    seek_d = d
                    heading = math.atan2(sy - y, sx - x) if d > 0.0 else heading
            q = _speed_factor(x, y, heading, world)
            if q == 0.0 and math.isfinite(seek_d):  # on the way to a shelter: detour now
                heading = _passable_heading(x, y, heading, world)
                q = _speed_factor(x, y, heading, world)
            blocked = q == 0.0
            reach = speed * q * h
            if blocked or reach <= 0.0:
                pass
            elif seek_d <= reach + 1e-9 and not math.isfinite(
                _first_obstacle(x, y, sx - x, sy - y, seek_d, world)[0]
            ):
                t_arr = min(a + h * seek_d / reach, b)
                x, y, sheltered = sx, sy, True
                if t_arr < b:
                    knot_t.append(t_arr)
                    knot_m.append((x, y))
            else:
                fracs, pts, heading = _walk(x, y, heading, reach, world)
                knot_t.extend(a + f * h for f in fracs[:-1])
                knot_m.extend(pts[:-1])
                x, y = pts[-1]
        knot_t.append(b)
        knot_m.append((x, y))
        if b in drops and not sheltered:
            clue_t.append(b)
            clue_m.append((x, y))
    new = TargetState(
        x_m=x, y_m=y, heading_rad=heading, nominal_speed_mps=state.nominal_speed_mps,
        speed_mps=speed, sheltered=sheltered, blocked=blocked,
    )  # fmt: skip
    return TargetMove(
        state=new,
        knot_t=np.array(knot_t),
        knot_m=np.array(knot_m),
        clue_t=np.array(clue_t) if clue_t else _NO_TIMES,
        clue_m=np.array(clue_m) if clue_m else _NO_POINTS,
    )
