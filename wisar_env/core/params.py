"""Everything :func:`~wisar_env.core.step.reset` and :func:`~wisar_env.core.step.step` need,
derived once from an :class:`~wisar_env.config.EnvConfig` (the batched core).

The episode clock is the same for every search: t = 0 at the LKP, the head start
``[0, T_hs]``, then decision steps ``k = 1 .. n_steps`` over ``[t_{k-1}, t_k]`` with
``t_k = min(T_hs + k dt, T_end)``. The person's motion in a step is cut at perturbations,
clue drops and the start of shelter seeking; those cuts depend on ``k`` only, so they are
tabulated here (:class:`Timeline`) with the rules of :mod:`wisar_env.core.person`, and a step
gathers its row instead of computing them.
"""

from __future__ import annotations

import itertools
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.behaviour import FEATURES_PER_TYPE, linear_features
from wisar_env.config import EnvConfig, TargetConfig
from wisar_env.core.coverage import CoverageGrid
from wisar_env.lost_person import SlopeSpeedLaw
from wisar_env.models import DETECTORS, PERSON_MODELS, Detector, PersonModel, resolve
from wisar_env.prediction import IsoprobabilityModel
from wisar_env.terrain import HeightMap

__all__ = ["CoreParams", "Timeline", "make_params", "speed_quantile_table"]

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Timeline:
    """Sub-intervals of the person's motion, one row per phase (padded).

    Row 0 is the head start ``[0, T_hs]`` (also cut at every decision interval, so that it
    moves as the decision steps would); row ``k >= 1`` is decision step ``k``.

    Attributes:
        a_s, b_s: (R, S) start / end of each sub-interval, s (padding: both = the phase end).
        valid: (R, S) real sub-intervals.
        perturb: (R, S) index of the perturbation draw applied at ``a`` (-1: none).
        drop: (R, S) a clue is dropped at ``b`` (unless sheltered).
        seek: (R, S) shelter seeking is on at ``a``.
        t0_s, t1_s: (R,) phase start / end, s.
        n_cuts: (R,) real sub-intervals of each row (packed first).
    """

    a_s: F64
    b_s: F64
    valid: NDArray[np.bool_]
    perturb: NDArray[np.intp]
    drop: NDArray[np.bool_]
    seek: NDArray[np.bool_]
    t0_s: F64
    t1_s: F64
    n_cuts: NDArray[np.intp]


@dataclass(frozen=True, slots=True, eq=False)
class CoreParams:
    """Static arrays of one scenario (shared by every search of a batch).

    Attributes:
        config: The scenario.
        heightmap: Its terrain, the first of the stack.
        heights: (T, rows, cols) read-only heights of the terrain stack, m: one map, or the
            scenario's ``terrain_seeds`` / ``terrain_pool`` (each search reads its own,
            :attr:`SimState.terrain <wisar_env.core.state.SimState.terrain>`).
        by_slot: Search slot ``i`` of a batch runs on terrain ``i % T`` (``terrain_seeds``);
            otherwise each episode draws its terrain (a pool) or takes the one terrain.
        model: Prediction model with the initially known obstacles.
        lkp_m: (2,) LKP.
        lo_m, hi_m: (2,) map corners; ``extent_m`` as ``(xmin, xmax, ymin, ymax)``.
        centers_m, radii_m: (m, 2), (m,) all obstacles; ``known0`` (m,) initially known.
        shelters_m: (s, 2).
        n_robots, max_clues, n_steps: Shape constants.
        speed_u, speed_v: Inverse-CDF table of the nominal speed PDF.
        n_perturb: Perturbation draws per search (a normal pair each).
        ahead_r, ahead_w: (L,) slope-ahead offsets, m, and least-squares weights, 1/m.
        slope_law: Eq. (6) parameters of the person.
        timeline: The motion cuts.
        coverage: Grid of the coverage reward (:mod:`wisar_env.core.coverage`; None when
            ``w_coverage`` is 0).
        n_decisions: Decisions of the behavioural person per episode (``t = 0`` and every
            perturbation); 0 for the predictor person.
        features_m, n_features: (T, K, 4) each terrain's linear-feature segments
            (:func:`~wisar_env.behaviour.linear_features`; K = 0 for the predictor person) and
            (T,) how many are used.
        mix_cdf: (6,) cumulative probabilities of the behavioural person's strategy mix.
        person_model: The configured person model (:data:`wisar_env.models.PERSON_MODELS`);
            ``move_person`` its ``advance``, resolved.
        detector: The configured detector (:data:`wisar_env.models.DETECTORS`);
            ``detect_target`` its ``detect``, resolved (None: the swept disc alone).
        models: Cache of :meth:`model_for`.
    """

    config: EnvConfig
    heightmap: HeightMap
    heights: F64
    by_slot: bool
    model: IsoprobabilityModel
    lkp_m: F64
    lo_m: F64
    hi_m: F64
    extent_m: tuple[float, float, float, float]
    centers_m: F64
    radii_m: F64
    known0: NDArray[np.bool_]
    shelters_m: F64
    n_robots: int
    max_clues: int
    n_steps: int
    speed_u: F64
    speed_v: F64
    n_perturb: int
    ahead_r: F64
    ahead_w: F64
    slope_law: SlopeSpeedLaw
    timeline: Timeline
    coverage: CoverageGrid | None
    n_decisions: int
    features_m: F64
    n_features: NDArray[np.int64]
    mix_cdf: F64
    person_model: PersonModel
    move_person: Callable[..., Any]
    detector: Detector
    detect_target: Callable[..., Any] | None
    models: dict[tuple[int, bytes], IsoprobabilityModel] = field(default_factory=dict, repr=False)
    maps: dict[int, HeightMap] = field(default_factory=dict, repr=False)

    @property
    def n_terrains(self) -> int:
        """``T``, the terrains of the stack."""
        return int(self.heights.shape[0])

    def terrain_map(self, terrain: int) -> HeightMap:
        """Terrain ``terrain`` of the stack as a :class:`~wisar_env.terrain.HeightMap` (for the
        one-search prediction path and the renderer; built on demand, the last 16 kept)."""
        if terrain == 0:
            return self.heightmap
        hm = self.maps.get(terrain)
        if hm is None:
            first = self.heightmap
            hm = HeightMap(self.heights[terrain], first.cell_size_m,
                           (first.origin_m[0], first.origin_m[1]))  # fmt: skip
            if len(self.maps) >= 16:
                self.maps.pop(next(iter(self.maps)))
            self.maps[terrain] = hm
        return hm

    def model_for(self, known: NDArray[np.bool_], terrain: int = 0) -> IsoprobabilityModel:
        """The prediction model on terrain ``terrain`` wrapping around the obstacles ``known``
        (m,) (cached)."""
        key = (int(terrain), np.asarray(known, dtype=bool).tobytes())
        model = self.models.get(key)
        if model is None:
            if np.array_equal(known, self.known0):
                model = self.model
            else:
                obst = self.config.layout.obstacles.mark_known(np.asarray(known, dtype=bool))
                model = self.model.with_obstacles(obst.select(obst.known))
            if terrain:
                model = replace(model, heightmap=self.terrain_map(int(terrain)))
            if len(self.models) > 256:
                self.models.clear()
            self.models[key] = model
        return model

    def slot_terrains(self, slots: NDArray[np.intp]) -> NDArray[np.int64] | None:
        """The terrains of batch slots ``slots`` (``by_slot``), else None (drawn or 0)."""
        if not self.by_slot:
            return None
        return np.asarray(slots, dtype=np.int64) % self.n_terrains


def _generate(cfg: EnvConfig, seed: int) -> HeightMap:
    tc = cfg.terrain
    return HeightMap.generate(
        np.random.default_rng(seed), shape=tc.grid_shape,
        cell_size_m=tc.cell_size_m, relief_m=tc.relief_m, roughness=tc.roughness_of(seed),
    )  # fmt: skip


#: The terrain stacks alive in this process, by what generates them: parameters of one stack
#: (e.g. the team sizes of one training run, each its own batch) share its heights.
_STACKS: weakref.WeakValueDictionary[tuple[Any, ...], np.ndarray] = weakref.WeakValueDictionary()


def _stack(cfg: EnvConfig, first: HeightMap) -> F64:
    """(T, rows, cols) read-only heights: ``first`` alone, or the scenario's stack (the one
    already in memory when another config generates the same terrains)."""
    tc = cfg.terrain
    seeds = tc.stack_seeds
    key = (tc.grid_shape, tc.cell_size_m, tc.relief_m, seeds,
           tuple(tc.roughness_of(s) for s in seeds))  # fmt: skip
    if seeds and (cached := _STACKS.get(key)) is not None:
        return cached
    heights = np.empty((max(1, len(seeds)), *first.shape))
    heights[0] = first.heights_m
    for t, seed in enumerate(seeds[1:], start=1):  # one map at a time: nothing else is kept
        heights[t] = _generate(cfg, seed).heights_m
    heights.flags.writeable = False
    if seeds:
        _STACKS[key] = heights
    return heights


def _static_heightmap(cfg: EnvConfig) -> HeightMap:
    tc = cfg.terrain
    if tc.stack_seeds:
        return _generate(cfg, tc.stack_seeds[0])
    if tc.heightmap is not None:
        return tc.heightmap
    if tc.relief_m == 0.0:
        return HeightMap.flat(tc.grid_shape, tc.cell_size_m)
    if tc.terrain_seed is None:
        raise ValueError(
            "terrain_seed=None is invalid for the batched core: it generates its terrains once "
            "(give terrain_seed, terrain_pool=K for a terrain drawn per episode, a heightmap, "
            "or relief_m=0)"
        )
    return _generate(cfg, tc.terrain_seed)


def speed_quantile_table(
    config: TargetConfig, n: int = 4097
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(u, v)``: the simulated person's speed PDF's inverse CDF (``person_speed_pdf``: the
    ``person_profile``'s, else the ``profile``'s) at ``n`` uniform levels (u = 0 gives the
    lower bound), from which its nominal speed is drawn (one uniform, interpolated)."""
    pdf = config.person_speed_pdf
    u = np.linspace(0.0, 1.0, n)
    return u, np.concatenate([[pdf.lower_mps], pdf.contour_speeds(u[1:])])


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


def _cuts(cfg: EnvConfig, t0: float, t1: float, max_dt: float | None) -> list[tuple[Any, ...]]:
    """Sub-intervals of the person's motion over ``[t0, t1]`` (cut at perturbations, clue
    drops, the start of shelter seeking and, given ``max_dt``, its multiples):
    ``(a, b, perturb index, drop, seek)``."""
    tg = cfg.target
    perturb = _multiples(tg.perturbation_period_s, t0, t1, closed_hi=False)
    drops = _multiples(tg.clue_period_s, t0, t1, closed_hi=True)
    cuts = {t0, t1, *perturb, *drops}
    if max_dt is not None:
        cuts.update(_multiples(max_dt, t0, t1, closed_hi=True))
    t_seek = tg.shelter_after_s
    if t_seek is not None and t0 < t_seek < t1:
        cuts.add(t_seek)
    bounds = sorted(cuts) if len(cuts) > 2 else [t0, t1]
    period = tg.perturbation_period_s
    out = []
    for a, b in itertools.pairwise(bounds):
        k = round(a / period) - 1 if a in perturb else -1
        seek = t_seek is not None and a >= t_seek - 1e-9
        out.append((a, b, k, b in drops, seek))
    return out


def _timeline(cfg: EnvConfig) -> Timeline:
    t_hs, dt, end = cfg.target.head_start_s, cfg.episode.decision_dt_s, cfg.search_end_s
    rows = [_cuts(cfg, 0.0, t_hs, dt)]
    t0s, t1s = [0.0], [t_hs]
    t0, k = t_hs, 0
    while t0 < end - 1e-9:  # the decision steps until truncation
        k += 1
        t1 = min(t_hs + k * dt, end)
        rows.append(_cuts(cfg, t0, t1, None))
        t0s.append(t0)
        t1s.append(t1)
        t0 = t1
    width = max(len(r) for r in rows)
    shape = (len(rows), width)
    a = np.empty(shape)
    b = np.empty(shape)
    valid = np.zeros(shape, dtype=bool)
    perturb = np.full(shape, -1, dtype=np.intp)
    drop = np.zeros(shape, dtype=bool)
    seek = np.zeros(shape, dtype=bool)
    for i, row in enumerate(rows):
        a[i], b[i] = t1s[i], t1s[i]
        for j, (aa, bb, k, dr, sk) in enumerate(row):
            a[i, j], b[i, j], valid[i, j], perturb[i, j], drop[i, j], seek[i, j] = (
                aa, bb, True, k, dr, sk
            )  # fmt: skip
    return Timeline(a, b, valid, perturb, drop, seek, np.array(t0s), np.array(t1s),
                    valid.sum(axis=1).astype(np.intp))  # fmt: skip


def make_params(cfg: EnvConfig, heightmap: HeightMap | None = None) -> CoreParams:
    """Derive the batched core's parameters from a scenario.

    Args:
        cfg: The scenario.
        heightmap: The terrain, when the scenario draws one per episode (``terrain_seed=None``;
            ``World`` gives each episode's); None: the scenario's own.

    Raises:
        ValueError: For a terrain generated afresh per episode (``terrain_seed=None``)
            without a ``heightmap``: the core generates its terrains once (a pool,
            ``terrain_pool=K``, is the batched way to draw one per episode).
    """
    hm = _static_heightmap(cfg) if heightmap is None else heightmap
    obst = cfg.layout.obstacles
    known = obst.select(obst.known)
    model = IsoprobabilityModel.from_profile(
        hm, cfg.target.profile, cfg.prediction, obstacles=known if len(known) else None
    )
    xmin, xmax, ymin, ymax = hm.extent_m
    timeline = _timeline(cfg)
    length = cfg.target.slope_length_m
    n = max(1, round(length / hm.cell_size_m))
    j = np.arange(n + 1, dtype=np.float64)
    spacing = length / n
    u, v = speed_quantile_table(cfg.target)
    period = cfg.target.perturbation_period_s
    n_perturb = math.floor(cfg.search_end_s / period + 1e-9) + 1
    stack = _stack(cfg, hm)
    person = PERSON_MODELS[cfg.target.person_model]
    detector = DETECTORS[cfg.robots.detection]
    features, n_features = _features(cfg, hm, stack, person.decisions)
    return CoreParams(
        config=cfg, heightmap=hm, heights=stack, by_slot=bool(cfg.terrain.terrain_seeds),
        model=model, lkp_m=np.asarray(cfg.lkp, dtype=np.float64),
        lo_m=np.array([xmin, ymin]), hi_m=np.array([xmax, ymax]), extent_m=hm.extent_m,
        # copies: writable, so the kernels take them without a copy a call (_jit.arg)
        centers_m=np.array(obst.centers_m, dtype=np.float64).reshape(-1, 2),
        radii_m=np.array(obst.radii_m, dtype=np.float64).reshape(-1),
        known0=np.asarray(obst.known, dtype=bool).copy(),
        shelters_m=np.asarray(cfg.layout.shelters_m, dtype=np.float64).reshape(-1, 2),
        n_robots=cfg.robots.n_robots, max_clues=cfg.max_clues, n_steps=timeline.t0_s.shape[0] - 1,
        speed_u=u, speed_v=v, n_perturb=n_perturb,
        ahead_r=j * spacing, ahead_w=(j - 0.5 * n) * 12.0 / (spacing * n * (n + 1.0) * (n + 2.0)),
        slope_law=cfg.target.person.slope_law, timeline=timeline,
        coverage=(CoverageGrid.for_extent(hm.extent_m, cfg.reward.coverage_cell_m)
                  if cfg.reward.w_coverage != 0.0 else None),
        n_decisions=n_perturb + 1 if person.decisions else 0, features_m=features,
        n_features=n_features, mix_cdf=cfg.target.mix.cdf, person_model=person,
        move_person=resolve(person.advance), detector=detector,
        detect_target=None if detector.detect is None else resolve(detector.detect),
    )  # fmt: skip


def _features(
    cfg: EnvConfig, first: HeightMap, stack: F64, decisions: bool
) -> tuple[F64, NDArray[np.int64]]:
    """``(features, n)``: (T, K, 4) and (T,) the linear features of each terrain of the stack
    for a person model that makes ``decisions`` (the config's ``feature_segments_m`` on every
    terrain when given); (T, 0, 4) and zeros for one that does not."""
    n_t = stack.shape[0]
    if not decisions:
        return np.zeros((n_t, 0, 4)), np.zeros(n_t, dtype=np.int64)
    given = cfg.target.feature_segments_m
    if given:
        users = np.full((n_t, 3 * FEATURES_PER_TYPE, 4), np.nan)
        users[:, : len(given)] = np.asarray(given, dtype=np.float64)
        return users, np.full(n_t, len(given), dtype=np.int64)
    segs: list[F64] = []
    counts: list[int] = []
    for t in range(n_t):
        hm = first if t == 0 else HeightMap(stack[t], first.cell_size_m, first.origin_m)
        seg, n = linear_features(hm)
        segs.append(seg)
        counts.append(n)
    return np.stack(segs), np.array(counts, dtype=np.int64)
