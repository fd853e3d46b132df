"""Observations and team states of ``B`` searches: their layout and two compiled writers.

Every agent observes one flat float32 vector, laid out by :class:`ObservationLayout` (the
table below). :func:`observe_batch` writes every robot's observation of every search,
(B, n, D) float32; :func:`team_state_batch` writes every search's team state
(``WisarEnv.state()``), (B, S) float32. The policy sees only what a real team knows (robot
poses, curves, LKP / clue origin, known obstacles, shelters, clues found, time), never the
target or the unknown obstacles. (The rewards are :func:`wisar_env.rewards.team_reward`,
which takes (B,) events.)

Normalisation (``L`` = ``obs_scale_m`` = half the map diagonal; relative = other minus own):

=============  ==========================  =================================================
slice          entries                     scaling
=============  ==========================  =================================================
position       own (x, y)                  (p - map centre) / (map width / 2, height / 2)
velocity       own mean velocity           v / robot_speed_mps
curves         R x K x (x, y)              (curve point - p) / L; R = n_obs_rays angles
                                           ``2 pi i / R`` (absolute), K contours, inner first
origin         (x, y)                      (curve origin - p) / L (LKP, or the last clue)
teammates      (n - 1) x (x, y)            (p_j - p) / L, j in index order without self;
               or k x (x, y, present)      with ``n_obs_teammates = k``: the k nearest,
                                           nearest first, 0 pad (size independent of n)
obstacles      n_o x (x, y, r, present)    nearest known, by boundary distance; / L; 0 pad
shelter        (x, y, present)             nearest shelter, / L
time           3                           search time / time_limit_s; time to next
                                           propagation / propagation_period_s; time since
                                           the origin time / time_limit_s
clues          (count, x, y, present)      clues found / 10; last found clue (- p) / L
=============  ==========================  =================================================

Everything is finally clipped to ``[-obs_clip, obs_clip]`` (10 by default), the bounds of the
Box, so an observation always lies in its space (values stay well inside in practice).
The size does not depend on the model's ray count, and with ``n_obs_teammates`` set not on
the team size either.

Each writer is one kernel call (:mod:`wisar_env._jit`): a loop over searches and robots
with the entries written in the order of the table, in float64 and rounded once to float32,
except the curve and teammate blocks, which are float32 differences of float32 positions
scaled by ``1 / L`` (as the first version wrote them). Nearest items are chosen nearest first,
ties in index order (by the Euclidean norm); absent slots are zero. Every entry is clipped to
``[-clip, clip]``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from wisar_env._jit import batched, kernel, prange, stage
from wisar_env.config import EnvConfig
from wisar_env.core.neighbours import bucket, nearest
from wisar_env.core.params import CoreParams
from wisar_env.core.state import SimState

__all__ = ["ObservationLayout", "observe_batch", "team_state_batch"]

F64 = NDArray[np.float64]
F32 = NDArray[np.float32]
_N_TIME = 3


def _slices(parts: list[tuple[str, int]]) -> tuple[MappingProxyType[str, slice], int]:
    out: dict[str, slice] = {}
    i = 0
    for name, size in parts:
        out[name] = slice(i, i + size)
        i += size
    return MappingProxyType(out), i


def _layout_from_fields(kw: dict[str, Any]) -> ObservationLayout:
    kw = dict(kw)
    kw["slices"] = MappingProxyType(dict(kw["slices"]))
    kw["state_slices"] = MappingProxyType(dict(kw["state_slices"]))
    return ObservationLayout(**kw)


@dataclass(frozen=True, slots=True, eq=False)
class ObservationLayout:
    """Constants of the observation and state vectors of one scenario.

    Attributes:
        slices: Name -> slice of the per-agent vector (see the module table).
        size: Length D of the per-agent vector.
        state_slices: Name -> slice of the global state vector.
        state_size: Its length.
        n_robots, n_obs_rays, n_contours, n_obs_obstacles, max_clues: Shape constants.
        n_obs_teammates: Nearest teammates observed (None: all, in index order).
        clip: Bound of every entry.
        scale_m: ``L``, half the map diagonal, m.
        centre_m, half_size_m: (2,) map centre and half extent, m.
        speed_mps, time_limit_s, period_s, head_start_s: Scaling constants.
        n_all_obstacles: All obstacles of the layout (state slots).
        n_shelters: Shelters of the layout.
    """

    slices: MappingProxyType[str, slice]
    size: int
    state_slices: MappingProxyType[str, slice]
    state_size: int
    n_robots: int
    n_obs_rays: int
    n_contours: int
    n_obs_obstacles: int
    n_obs_teammates: int | None
    max_clues: int
    clip: float
    scale_m: float
    centre_m: F64
    half_size_m: F64
    speed_mps: float
    time_limit_s: float
    period_s: float
    head_start_s: float
    n_all_obstacles: int
    n_shelters: int

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle / deepcopy support (``MappingProxyType`` itself cannot be pickled)."""
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        kw["slices"], kw["state_slices"] = dict(self.slices), dict(self.state_slices)
        return (_layout_from_fields, (kw,))

    @classmethod
    def from_config(cls, cfg: EnvConfig) -> ObservationLayout:
        """The layout of a scenario (shapes from the config alone)."""
        n = cfg.robots.n_robots
        r, k, n_o = (
            cfg.observation.n_obs_rays,
            len(cfg.prediction.levels),
            cfg.observation.n_obs_obstacles,
        )
        n_t = cfg.observation.n_obs_teammates
        mates = 2 * (n - 1) if n_t is None else 3 * n_t
        sl, size = _slices([
            ("position", 2), ("velocity", 2), ("curves", r * k * 2), ("origin", 2),
            ("teammates", mates), ("obstacles", 4 * n_o), ("shelter", 3), ("time", _N_TIME),
            ("clues", 4),
        ])  # fmt: skip
        m, s_n = len(cfg.layout.obstacle_radii_m), len(cfg.layout.shelters_m)
        ssl, ssize = _slices([
            ("positions", 2 * n), ("velocities", 2 * n), ("curves", r * k * 2), ("origin", 2),
            ("obstacles", 4 * m), ("shelters", 2 * s_n), ("clues", 3 * cfg.max_clues),
            ("time", _N_TIME),
        ])  # fmt: skip
        xmin, xmax, ymin, ymax = cfg.terrain.extent_m
        return cls(
            slices=sl, size=size, state_slices=ssl, state_size=ssize, n_robots=n,
            n_obs_rays=r, n_contours=k, n_obs_obstacles=n_o, n_obs_teammates=n_t,
            max_clues=cfg.max_clues,
            clip=cfg.observation.obs_clip, scale_m=cfg.obs_scale_m,
            centre_m=np.array([(xmin + xmax) / 2, (ymin + ymax) / 2]),
            half_size_m=np.array([max((xmax - xmin) / 2, 1e-9), max((ymax - ymin) / 2, 1e-9)]),
            speed_mps=cfg.robots.robot_speed_mps, time_limit_s=cfg.episode.time_limit_s,
            period_s=cfg.episode.propagation_period_s, head_start_s=cfg.target.head_start_s,
            n_all_obstacles=m, n_shelters=s_n,
        )  # fmt: skip

    def observation_space(self) -> spaces.Box:
        """``Box(-clip, clip, (D,), float32)``."""
        return spaces.Box(-self.clip, self.clip, (self.size,), np.float32)

    def state_space(self) -> spaces.Box:
        """``Box(-clip, clip, (state_size,), float32)``."""
        return spaces.Box(-self.clip, self.clip, (self.state_size,), np.float32)


@kernel
def _nearest_slots(
    out: F32, base: int, xs: F64, ys: F64, dist: F64, radii: F64, count: int, clip: float
) -> None:  # fmt: skip
    """Write the ``count`` items of smallest finite ``dist`` into ``out[base:]``, nearest
    first (ties in index order), each as (x, y, [radius,] present) with ``radii`` given
    (len > 0) or not; the slots past the finite items stay zero. ``dist`` is consumed."""
    width = 4 if radii.shape[0] > 0 else 3
    for s in range(count):
        best, arg = math.inf, -1
        for j in range(dist.shape[0]):
            if dist[j] < best:
                best, arg = dist[j], j
        o = base + s * width
        if arg < 0:  # no finite item left
            for q in range(width * (count - s)):
                out[o + q] = 0.0
            return
        dist[arg] = math.inf
        out[o] = min(max(xs[arg], -clip), clip)
        out[o + 1] = min(max(ys[arg], -clip), clip)
        if width == 4:
            out[o + 2] = min(max(radii[arg], -clip), clip)
        out[o + width - 1] = 1.0


@stage
def _write_all_mates(row: F32, base: int, i: int, mates: F32, rx32: float, ry32: float,
                     c32: np.float32) -> None:  # fmt: skip
    """Every teammate of robot ``i`` in index order: (x, y) from the float32 ``mates``."""
    k = base
    for j in range(mates.shape[0] // 2):
        if j != i:
            row[k] = min(max(mates[2 * j] - rx32, -c32), c32)
            row[k + 1] = min(max(mates[2 * j + 1] - ry32, -c32), c32)
            k += 2


@stage
def _write_near_mates(
    row: F32, base: int, i: int, gx: F64, gy: F64, order: NDArray[np.int64],
    start: NDArray[np.int64], x0: float, y0: float, h: float, g: int, near_d: F64,
    near_j: NDArray[np.int64], clip: float,
) -> None:  # fmt: skip
    """Robot ``i``'s ``len(near_d)`` nearest teammates from the grid of
    :func:`~wisar_env.core.neighbours.bucket`: (x, y, present), nearest first, 0 pad."""
    got = nearest(gx, gy, i, order, start, x0, y0, h, g, near_d, near_j)
    for s in range(near_d.shape[0]):
        o = base + 3 * s
        if s < got:
            j = near_j[s]
            row[o] = min(max(gx[j] - gx[i], -clip), clip)
            row[o + 1] = min(max(gy[j] - gy[i], -clip), clip)
            row[o + 2] = 1.0
        else:
            row[o : o + 3] = 0.0


@stage
def _write_obstacles(
    row: F32, base: int, centers: F64, radii: F64, known: NDArray[np.bool_], inv: float,
    rx: float, ry: float, xs: F64, ys: F64, dist: F64, rad: F64, count: int, clip: float,
) -> None:  # fmt: skip
    """The ``count`` nearest known obstacles by boundary distance: (x, y, r, present)."""
    m = centers.shape[0]
    for j in range(m):
        xs[j] = centers[j, 0] * inv - rx
        ys[j] = centers[j, 1] * inv - ry
        rad[j] = radii[j] * inv
        dist[j] = math.sqrt(xs[j] * xs[j] + ys[j] * ys[j]) - rad[j] if known[j] else math.inf
    if m > 0:
        _nearest_slots(row, base, xs, ys, dist[:m], rad, count, clip)
    else:
        row[base : base + 4 * count] = 0.0


@stage
def _write_shelter(
    row: F32, base: int, shelters: F64, inv: float, rx: float, ry: float, xs: F64, ys: F64,
    dist: F64, clip: float,
) -> None:  # fmt: skip
    """The nearest shelter: (x, y, present)."""
    n_s = shelters.shape[0]
    for j in range(n_s):
        xs[j] = shelters[j, 0] * inv - rx
        ys[j] = shelters[j, 1] * inv - ry
        dist[j] = math.sqrt(xs[j] * xs[j] + ys[j] * ys[j])
    if n_s > 0:
        _nearest_slots(row, base, xs, ys, dist[:n_s], xs[:0], 1, clip)
    else:
        row[base : base + 3] = 0.0


@stage
def _write_clues(row: F32, base: int, found: int, last: F64, inv: float, rx: float, ry: float,
                 clip: float) -> None:  # fmt: skip
    """The clues found (/ 10) and the last one: (count, x, y, present)."""
    row[base] = min(max(found / 10.0, -clip), clip)
    if found > 0:
        row[base + 1] = min(max(last[0] * inv - rx, -clip), clip)
        row[base + 2] = min(max(last[1] * inv - ry, -clip), clip)
        row[base + 3] = 1.0
    else:
        row[base + 1 : base + 4] = 0.0


@batched
def _observe(
    out: F32, robots: F64, vel: F64, curves: F64, origin: F64, centers: F64, radii: F64,
    known: NDArray[np.bool_], shelters: F64, t: F64, next_prop: F64, origin_t: F64,
    clues_found: NDArray[np.int64], last_clue: F64, centre: F64, half: F64, inv: float,
    inv_speed: float, head_start: float, time_limit: float, period: float, clip: float,
    n_mates: int, n_obst: int, offsets: NDArray[np.int64],
) -> None:  # fmt: skip
    """Fill ``out`` (B, n, D); ``offsets`` = the starts of the slices curves, teammates,
    obstacles, shelter, time, clues; ``n_mates`` < 0: every teammate in index order."""
    nb, n = robots.shape[0], robots.shape[1]
    n_pts = curves.shape[1]
    m, n_s = centers.shape[0], shelters.shape[0]
    o_curve, o_mate, o_obst, o_shel, o_time, o_clue = offsets
    c32 = np.float32(clip)
    for b in prange(nb):
        xs, ys, dist = np.empty(max(m, n_s, n)), np.empty(max(m, n_s, n)), np.empty(max(m, n_s, n))
        rad = np.empty(m)
        # the scaled float32 points the curve and teammate blocks subtract from (per search)
        pts = np.empty(2 * (n_pts + 1), dtype=np.float32)  # the curve points, then the origin
        for p in range(n_pts):
            pts[2 * p], pts[2 * p + 1] = curves[b, p, 0] * inv, curves[b, p, 1] * inv
        pts[2 * n_pts], pts[2 * n_pts + 1] = origin[b, 0] * inv, origin[b, 1] * inv
        mates = np.empty(2 * n, dtype=np.float32)
        for j in range(n):
            mates[2 * j], mates[2 * j + 1] = robots[b, j, 0] * inv, robots[b, j, 1] * inv
        # the robots in a grid (n_mates > 0): each one's nearest in time flat in n
        gx, gy = robots[b, :, 0] * inv, robots[b, :, 1] * inv
        order, cell = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        start = np.empty(n + 2, dtype=np.int64)
        x0, y0, h, g = bucket(gx, gy, order, start, cell) if n_mates > 0 else (0.0, 0.0, 1.0, 1)
        near_d, near_j = np.empty(max(n_mates, 0)), np.empty(max(n_mates, 0), dtype=np.int64)
        tf0 = (t[b] - head_start) / time_limit
        tf1 = (next_prop[b] - t[b]) / period
        tf2 = (t[b] - origin_t[b]) / time_limit
        for i in range(n):
            row = out[b, i]
            rx, ry = robots[b, i, 0] * inv, robots[b, i, 1] * inv
            rx32, ry32 = mates[2 * i], mates[2 * i + 1]
            row[0] = min(max((robots[b, i, 0] - centre[0]) / half[0], -clip), clip)
            row[1] = min(max((robots[b, i, 1] - centre[1]) / half[1], -clip), clip)
            row[2] = min(max(vel[b, i, 0] * inv_speed, -clip), clip)
            row[3] = min(max(vel[b, i, 1] * inv_speed, -clip), clip)
            for q in range(0, 2 * (n_pts + 1), 2):
                row[o_curve + q] = min(max(pts[q] - rx32, -c32), c32)
                row[o_curve + q + 1] = min(max(pts[q + 1] - ry32, -c32), c32)
            if n_mates < 0:
                _write_all_mates(row, o_mate, i, mates, rx32, ry32, c32)
            elif n_mates > 0:
                _write_near_mates(row, o_mate, i, gx, gy, order, start, x0, y0, h, g, near_d,
                                  near_j, clip)  # fmt: skip
            _write_obstacles(row, o_obst, centers, radii, known[b], inv, rx, ry, xs, ys, dist,
                             rad, n_obst, clip)  # fmt: skip
            _write_shelter(row, o_shel, shelters, inv, rx, ry, xs, ys, dist, clip)
            row[o_time] = min(max(tf0, -clip), clip)
            row[o_time + 1] = min(max(tf1, -clip), clip)
            row[o_time + 2] = min(max(tf2, -clip), clip)
            _write_clues(row, o_clue, clues_found[b], last_clue[b], inv, rx, ry, clip)


def _offsets(slices: dict[str, slice] | object, names: tuple[str, ...]) -> NDArray[np.int64]:
    return np.array([slices[k].start for k in names], dtype=np.int64)  # type: ignore[index]


def observe_batch(params: CoreParams, layout: ObservationLayout, state: SimState) -> F32:
    """(B, n, D) float32 observations of every robot of every search."""
    nb, n = state.robots_m.shape[:2]
    pred = state.prediction
    out = np.empty((nb, n, layout.size), dtype=np.float32)
    names = ("curves", "teammates", "obstacles", "shelter", "time", "clues")
    _observe(
        out, state.robots_m, state.robot_vel_mps, pred.obs_points_m.reshape(nb, -1, 2),
        pred.origin_m, params.centers_m, params.radii_m, state.known, params.shelters_m,
        state.t_s, pred.next_prop_s, pred.origin_time_s,
        state.clue_found.sum(axis=1, dtype=np.int64), state.last_clue_m, layout.centre_m,
        layout.half_size_m, 1.0 / layout.scale_m, 1.0 / layout.speed_mps, layout.head_start_s,
        layout.time_limit_s, layout.period_s, layout.clip,
        -1 if layout.n_obs_teammates is None else layout.n_obs_teammates,
        layout.n_obs_obstacles, _offsets(layout.slices, names),
    )  # fmt: skip
    return out


@batched
def _team_state(
    out: F32, robots: F64, vel: F64, curves: F64, origin: F64, centers: F64, radii: F64,
    known: NDArray[np.bool_], shelters: F64, clue_m: F64, clue_found: NDArray[np.bool_],
    t: F64, next_prop: F64, origin_t: F64, centre: F64, inv: float, speed: float,
    head_start: float, time_limit: float, period: float, clip: float,
    offsets: NDArray[np.int64],
) -> None:  # fmt: skip
    """Fill ``out`` (B, S); ``offsets`` = the starts of the state slices positions,
    velocities, curves, origin, obstacles, shelters, clues, time."""
    nb, n = robots.shape[0], robots.shape[1]
    o_pos, o_vel, o_curve, o_orig, o_obst, o_shel, o_clue, o_time = offsets
    for b in prange(nb):
        row = out[b]
        for i in range(n):
            for d in range(2):
                row[o_pos + 2 * i + d] = min(max((robots[b, i, d] - centre[d]) * inv, -clip), clip)
                row[o_vel + 2 * i + d] = min(max(vel[b, i, d] / speed, -clip), clip)
        for p in range(curves.shape[1]):
            for d in range(2):
                row[o_curve + 2 * p + d] = min(
                    max((curves[b, p, d] - centre[d]) * inv, -clip), clip
                )
        for d in range(2):
            row[o_orig + d] = min(max((origin[b, d] - centre[d]) * inv, -clip), clip)
        for j in range(centers.shape[0]):
            k = o_obst + 4 * j
            if known[b, j]:
                row[k] = min(max((centers[j, 0] - centre[0]) * inv, -clip), clip)
                row[k + 1] = min(max((centers[j, 1] - centre[1]) * inv, -clip), clip)
                row[k + 2] = min(max(radii[j] * inv, -clip), clip)
                row[k + 3] = 1.0
            else:
                row[k : k + 4] = 0.0
        for j in range(shelters.shape[0]):
            for d in range(2):
                row[o_shel + 2 * j + d] = min(max((shelters[j, d] - centre[d]) * inv, -clip), clip)
        for c in range(clue_found.shape[1]):
            k = o_clue + 3 * c
            if clue_found[b, c]:
                row[k] = min(max((clue_m[b, c, 0] - centre[0]) * inv, -clip), clip)
                row[k + 1] = min(max((clue_m[b, c, 1] - centre[1]) * inv, -clip), clip)
                row[k + 2] = 1.0
            else:
                row[k : k + 3] = 0.0
        row[o_time] = min(max((t[b] - head_start) / time_limit, -clip), clip)
        row[o_time + 1] = min(max((next_prop[b] - t[b]) / period, -clip), clip)
        row[o_time + 2] = min(max((t[b] - origin_t[b]) / time_limit, -clip), clip)


def team_state_batch(params: CoreParams, layout: ObservationLayout, state: SimState) -> F32:
    """(B, S) float32 team states, search ``b`` equal to ``WisarEnv.state()`` on that search:
    the team's knowledge, never the person (robots, curves, origin, every obstacle as
    (x, y, r, known) with unknown ones zero, shelters, clues as (x, y, found) slots, time),
    positions relative to the map centre over ``L``."""
    nb, pred = state.batch_size, state.prediction
    out = np.empty((nb, layout.state_size), dtype=np.float32)
    names = ("positions", "velocities", "curves", "origin", "obstacles", "shelters", "clues",
             "time")  # fmt: skip
    _team_state(
        out, state.robots_m, state.robot_vel_mps, pred.obs_points_m.reshape(nb, -1, 2),
        pred.origin_m, params.centers_m, params.radii_m, state.known, params.shelters_m,
        state.clue_m, state.clue_found, state.t_s, pred.next_prop_s, pred.origin_time_s,
        layout.centre_m, 1.0 / layout.scale_m, layout.speed_mps, layout.head_start_s,
        layout.time_limit_s, layout.period_s, layout.clip, _offsets(layout.state_slices, names),
    )  # fmt: skip
    return out
