"""The models scored against real finds, as maps around the IPP, and their fits on folds.

Every model here is a *distance law*: the probability that the find lies within ``r`` of the
IPP (:meth:`DistanceLaw.cdf`), spread evenly over directions. On flat ground that is exactly
what the isoprobability curves are: with no slope and no likely direction, the ``p`` curve is
the circle of radius ``V_p t`` (the speed PDF's ``p`` quantile times the elapsed time), as
``tests/test_real_cases.py`` checks against the built curves. A law gives each cell of a
:class:`~baselines.studies.mapscore.ScoreGrid` its probability (:meth:`DistanceLaw.cells`)
and the find its *level*, the smallest curve holding it (``inf`` beyond the 100 % curve).

**The elapsed time.** The incident files give none. We use the time-free form: a model is a law
of the distance itself. The shipped profiles turn speed into distance at their stated elapsed
times (:data:`~wisar_env.lost_person.ISRID_RINGS`: hikers 6 h, dementia 4 h, children 3 h),
exactly as their rings were turned into speeds, so their curves at that time *are* their
distance laws. The refits fit the distance law; a speed law at any assumed time ``t`` is the
same law divided by ``t``, and gives the same curves at ``t``. Speed and time cannot be told
apart from where people were found, so no elapsed-time distribution is invented to marginalise
over.

**The models** (:data:`MODELS`):

* ``rings``: ISRID's distance rings of each profile (as shipped; the 25, 50, 75 and 95 %
  rings, each annulus uniform, the last 5 % spread over the rest of the square: MapScore's
  ring model);
* ``curves``: the shipped profile's curves at its stated elapsed time;
* ``uniform95``: uniform inside the shipped 95 % ring, nothing outside;
* ``rings-refit``, ``curves-refit``, ``lognormal-refit``, ``lognormal-terrain-refit``: fitted
  on the other cases (:func:`leave_one_out`). The profiles' scales stay ISRID's (a case's
  distance is divided by its profile's shipped 50 % ring, so hikers, dementia and children
  pool); the data fit the shape and the overall scale. ``curves-refit`` is the shipped family
  (a half-normal speed law) with its bound at ``3 sigma``, the paper's own rule for its child
  (``BoundedNormalSpeedPDF.from_three_sigma``), where the shipped fits put it at the 95 %
  ring. ``lognormal-refit`` is the field's lognormal distance law (Cawi's, MapScore's
  project), bounded at ``mu + 3 s`` in log space; ``lognormal-terrain-refit`` gives flat and
  mountainous terrain their own ``mu`` where the fold holds 5 cases of that terrain.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray

from baselines.studies.isrid_cases import Incident
from baselines.studies.mapscore import LEVEL_GRID, ScoreGrid, curve_level
from wisar_env.contours import Curves, density_grid
from wisar_env.lost_person import ISRID_RINGS, PROFILES
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig
from wisar_env.terrain import HeightMap

__all__ = [
    "MODELS",
    "ContinuousLaw",
    "DistanceLaw",
    "Model",
    "RingLaw",
    "TerrainCurves",
    "UniformDisc",
    "leave_one_out",
    "profile_scale_m",
    "terrain_curves",
]

F64 = NDArray[np.float64]
RING_LEVELS = (0.25, 0.5, 0.75, 0.95)
#: At least this many training cases of a terrain give it its own lognormal scale.
MIN_TERRAIN_CASES = 5


def profile_scale_m(profile: str) -> float:
    """A profile's shipped 50 % ring, m: the unit its cases' distances are pooled in.

    Raises:
        ValueError: For a profile with no ISRID rings.
    """
    if profile not in ISRID_RINGS:
        raise ValueError(f"profile={profile!r} is invalid here: the models need the profile's "
                         f"ISRID rings, one of {tuple(ISRID_RINGS)}")  # fmt: skip
    return float(ISRID_RINGS[profile].distances_m[1])


class DistanceLaw:
    """The probability of the find by distance from the IPP, uniform over directions."""

    #: The 100 % curve's radius, m (inf: none).
    top_m: float = math.inf

    def cdf(self, r_m: F64) -> F64:
        """P(the find within ``r_m`` of the IPP), any shape."""
        raise NotImplementedError

    def density_m2(self, r_m: F64, grid: ScoreGrid) -> F64:
        """The probability per m^2 at ``r_m`` (averaged over a cell's width of radius)."""
        h = 0.5 * grid.cell_m
        r = np.asarray(r_m, dtype=np.float64)
        lo = np.maximum(r - h, 0.0)
        mass = self.cdf(r + h) - self.cdf(lo)
        return np.maximum(mass, 0.0) / (math.pi * ((r + h) ** 2 - lo**2))

    def cells(self, grid: ScoreGrid) -> F64:
        """(R,) the probability of one cell at each of ``grid.radii_m``."""
        return self.density_m2(grid.radii_m, grid) * grid.cell_m**2

    def level(self, distance_m: float) -> float:
        """The smallest curve level holding a find at ``distance_m`` (inf beyond the 100 %)."""
        if distance_m > self.top_m:
            return math.inf
        return float(np.clip(self.cdf(np.array([distance_m]))[0], 0.0, 1.0))

    def find_level(self, case: Incident) -> float:
        """The level of ``case``'s find (:meth:`level` of its distance)."""
        return self.level(case.distance_m)

    def score_map(
        self, case: Incident, grid: ScoreGrid
    ) -> tuple[F64, NDArray[np.int64], int] | None:
        """``(values, counts, find)``: the map as classes of equal cells (``counts[k]`` cells
        of probability ``values[k]``) and the class of the find's cell; None when the find is
        off the grid's square."""
        cell = grid.cell_of(case.find_m)
        return None if cell is None else (self.cells(grid), grid.counts, cell)


@dataclass(frozen=True)
class ContinuousLaw(DistanceLaw):
    """A law given by its CDF, with the 100 % curve at ``top_m``."""

    law_cdf: Callable[[F64], F64]
    top_m: float = math.inf

    def cdf(self, r_m: F64) -> F64:
        r = np.asarray(r_m, dtype=np.float64)
        return np.where(r >= self.top_m, 1.0, np.asarray(self.law_cdf(r), dtype=np.float64))


@dataclass(frozen=True)
class RingLaw(DistanceLaw):
    """Distance rings: each annulus uniform; the mass beyond the last ring spread evenly over
    the rest of the grid's square (so every cell of the square has some)."""

    radii_m: tuple[float, ...]
    levels: tuple[float, ...] = RING_LEVELS

    def cdf(self, r_m: F64) -> F64:
        r = np.asarray(r_m, dtype=np.float64)
        area = np.interp(r**2, (0.0, *np.square(self.radii_m)), (0.0, *self.levels))
        return np.where(r > self.radii_m[-1], 1.0, area)

    def density_m2(self, r_m: F64, grid: ScoreGrid) -> F64:
        r = np.asarray(r_m, dtype=np.float64)
        edges = np.square((0.0, *self.radii_m)) * math.pi
        dens = np.diff((0.0, *self.levels)) / np.diff(edges)
        ring = np.searchsorted(self.radii_m, r)
        out = dens[np.minimum(ring, len(dens) - 1)]
        outside = float(grid.counts[grid.radii_m > self.radii_m[-1]].sum()) * grid.cell_m**2
        rest = (1.0 - self.levels[-1]) / outside if outside > 0 else 0.0
        return np.where(ring >= len(dens), rest, out)

    def level(self, distance_m: float) -> float:
        if distance_m > self.radii_m[-1]:
            return 1.0  # in the spread beyond the last ring
        return float(self.cdf(np.array([distance_m]))[0])


@dataclass(frozen=True)
class UniformDisc(DistanceLaw):
    """``mass`` spread evenly inside ``radius_m``, nothing outside (the ``mass`` curve is the
    disc's edge; there is no 100 % curve)."""

    radius_m: float
    mass: float = 0.95

    def cdf(self, r_m: F64) -> F64:
        r = np.asarray(r_m, dtype=np.float64)
        return self.mass * np.minimum(r / self.radius_m, 1.0) ** 2

    def density_m2(self, r_m: F64, grid: ScoreGrid) -> F64:
        r = np.asarray(r_m, dtype=np.float64)
        return np.where(r <= self.radius_m, self.mass / (math.pi * self.radius_m**2), 0.0)

    def level(self, distance_m: float) -> float:
        if distance_m > self.radius_m:
            return math.inf
        return float(self.cdf(np.array([distance_m]))[0])


def _rings(case: Incident) -> tuple[float, ...]:
    profile_scale_m(str(case.profile))  # the check
    return tuple(ISRID_RINGS[str(case.profile)].distances_m)


@dataclass(frozen=True)
class TerrainCurves(DistanceLaw):
    """The isoprobability curves built on a height map from the case's IPP at its elapsed
    time (the slope law bends them, so the map is not radial): each cell's probability is
    the curves' density (:func:`~wisar_env.contours.density_grid`), the find's level the
    smallest curve holding it (:func:`~baselines.studies.mapscore.curve_level`; 64 rays).

    Its log-likelihoods are not comparable with the radial laws' to about 0.1 nats (on flat
    ground, 100 m cells: -4.98 against -5.10): the density spreads each band evenly over its
    ray sector and sums to 1 on the square. Its MapScore agrees with theirs within 0.01."""

    profile: str
    elapsed_s: float
    heightmap: HeightMap

    def _curves(self, case: Incident) -> Curves:
        cfg = PredictionConfig(n_rays=64, levels=LEVEL_GRID, ray_offset_rad=0.0)
        model = IsoprobabilityModel.from_profile(self.heightmap, PROFILES[self.profile], cfg)
        return model.build(case.ipp_m, self.elapsed_s)

    def find_level(self, case: Incident) -> float:
        find = np.add(case.ipp_m, case.find_m)
        return curve_level(self._curves(case), find)

    def score_map(
        self, case: Incident, grid: ScoreGrid
    ) -> tuple[F64, NDArray[np.int64], int] | None:
        cell = grid.cell_of(case.find_m)
        if cell is None:
            return None
        curves = self._curves(case)
        half = grid.n_side // 2
        origin = (case.ipp_m[0] - half * grid.cell_m, case.ipp_m[1] - half * grid.cell_m)
        dens = density_grid(curves, (grid.n_side, grid.n_side), grid.cell_m, origin).ravel()
        i, j = (round(c / grid.cell_m) + half for c in case.find_m)  # column (x), row (y)
        return dens, np.ones(dens.size, dtype=np.int64), j * grid.n_side + i


def terrain_curves(heightmap: HeightMap) -> Model:
    """The ``curves-terrain`` model: the shipped profiles' curves on ``heightmap`` (the cases
    in its frame) at the case's elapsed time, else the profile's stated one."""

    def law(case: Incident) -> DistanceLaw:
        _rings(case)
        t = ISRID_RINGS[str(case.profile)].elapsed_s if case.elapsed_s is None else case.elapsed_s
        return TerrainCurves(str(case.profile), float(t), heightmap)

    return Model("curves-terrain", "the shipped profiles' curves on the height map", _fixed(law),
                 False)  # fmt: skip


def _shipped_rings(case: Incident) -> RingLaw:
    return RingLaw(_rings(case))


def _shipped_curves(case: Incident) -> ContinuousLaw:
    _rings(case)
    pdf = PROFILES[str(case.profile)].speed_pdf
    t = ISRID_RINGS[str(case.profile)].elapsed_s if case.elapsed_s is None else case.elapsed_s
    return ContinuousLaw(lambda r: pdf.cdf(r / t), top_m=pdf.max_speed_mps * t)


def _uniform95(case: Incident) -> UniformDisc:
    return UniformDisc(_rings(case)[-1])


#: Simulated people per profile for the behavioural person's map, and their seeds' start.
BEHAVIOURAL_PEOPLE, BEHAVIOURAL_SEED = 4000, 0


@lru_cache(maxsize=16)
def _behavioural_distances(profile: str, elapsed_s: float) -> F64:
    """Where the behavioural person is after ``elapsed_s`` (its distances from the LKP, m):
    the ``paper_example`` scene with the profile, flat ground 25 km a side, no shelter, the
    scene's perturbation period (a decision every 120 s); seeds 0, 1, ...."""
    from wisar_env.scenarios import make_config
    from wisar_env.vector import BatchShell

    cfg = make_config("paper_example").replace(
        profile=profile, person_model="behavioural", head_start_s=elapsed_s,
        shelter_after_s=None, relief_m=0.0, grid_shape=(251, 251), cell_size_m=100.0,
    )  # fmt: skip
    shell = BatchShell(cfg)
    seeds = range(BEHAVIOURAL_SEED, BEHAVIOURAL_SEED + BEHAVIOURAL_PEOPLE)
    state, _ = shell.draw(list(seeds))
    lkp = shell.params.lkp_m
    return np.hypot(state.person.x_m - lkp[0], state.person.y_m - lkp[1])


def _kde_law(distances_m: F64) -> ContinuousLaw:
    """A smooth law of simulated distances: a Gaussian kernel on ``log`` distance (Silverman's
    bandwidth), its CDF tabulated on 1024 log-spaced radii and interpolated."""
    from scipy.special import ndtr

    logs = np.log(np.maximum(distances_m, 1.0))
    h = max(1.06 * float(logs.std()) * logs.size ** (-0.2), 1e-3)  # 1e-3: all alike
    table = np.linspace(logs.min() - 5 * h, logs.max() + 5 * h, 1024)
    cdf = ndtr((table[:, None] - logs[None, :]) / h).mean(axis=1)
    return ContinuousLaw(lambda r: np.interp(np.log(np.maximum(r, 1e-9)), table, cdf))


def _behavioural(case: Incident) -> ContinuousLaw:
    t = ISRID_RINGS[str(case.profile)].elapsed_s if case.elapsed_s is None else case.elapsed_s
    _rings(case)
    return _kde_law(_behavioural_distances(str(case.profile), float(t)))


def _pooled(train: Sequence[Incident]) -> F64:
    """The training distances in their profiles' units (:func:`profile_scale_m`)."""
    return np.array([c.distance_m / profile_scale_m(str(c.profile)) for c in train])


def _fit_rings(train: Sequence[Incident]) -> Callable[[Incident], DistanceLaw]:
    q = np.quantile(_pooled(train), RING_LEVELS)
    return lambda case: RingLaw(tuple(float(v) * profile_scale_m(str(case.profile)) for v in q))


def _half_normal_cdf(sigma: float, top: float) -> Callable[[F64], F64]:
    from scipy.special import erf

    norm = math.erf(top / (sigma * math.sqrt(2.0)))
    return lambda r: (
        np.asarray(erf(np.minimum(r, top) / (sigma * math.sqrt(2.0))), dtype=np.float64) / norm
    )


def _fit_half_normal(train: Sequence[Incident]) -> Callable[[Incident], DistanceLaw]:
    """A half-normal bounded at 3 sigma (the truncation's share is fixed, so the maximum
    likelihood sigma is the root mean square), sigma raised if a training case lies beyond."""
    d = _pooled(train)
    sigma = max(math.sqrt(float(np.mean(d**2))), float(d.max()) / 3.0)

    def law(case: Incident) -> DistanceLaw:
        s = sigma * profile_scale_m(str(case.profile))
        return ContinuousLaw(_half_normal_cdf(s, 3.0 * s), top_m=3.0 * s)

    return law


def _lognormal_law(mu: float, s: float, scale_m: float) -> ContinuousLaw:
    from scipy.special import ndtr

    top = math.exp(mu + 3.0 * s)
    norm = float(ndtr(3.0))

    def cdf(r: F64) -> F64:
        x = np.maximum(np.asarray(r, dtype=np.float64) / scale_m, 1e-300)
        return np.asarray(ndtr((np.log(np.minimum(x, top)) - mu) / s), dtype=np.float64) / norm

    return ContinuousLaw(cdf, top_m=top * scale_m)


def _lognormal_fit(logs: F64) -> tuple[float, float]:
    mu, s = float(logs.mean()), float(logs.std(ddof=1))
    return mu, max(s, (float(logs.max()) - mu) / 3.0)


def _fit_lognormal(train: Sequence[Incident]) -> Callable[[Incident], DistanceLaw]:
    mu, s = _lognormal_fit(np.log(_pooled(train)))
    return lambda case: _lognormal_law(mu, s, profile_scale_m(str(case.profile)))


def _fit_lognormal_terrain(train: Sequence[Incident]) -> Callable[[Incident], DistanceLaw]:
    logs = np.log(_pooled(train))
    mu, s = _lognormal_fit(logs)
    terrain = np.array([c.terrain for c in train])
    mus = {t: float(logs[terrain == t].mean()) for t in set(terrain.tolist())
           if (terrain == t).sum() >= MIN_TERRAIN_CASES}  # fmt: skip
    # one shape: the spread around each terrain's own centre
    resid = np.array([v - mus.get(t, mu) for v, t in zip(logs, terrain, strict=True)])
    s = max(float(resid.std(ddof=1)), float(resid.max()) / 3.0)
    return lambda case: _lognormal_law(mus.get(case.terrain, mu), s,
                                       profile_scale_m(str(case.profile)))  # fmt: skip


@dataclass(frozen=True)
class Model:
    """A model of where the find lies: ``fit(training cases)`` gives each case its law
    (``fitted=False``: the training cases are ignored; the model is as shipped)."""

    name: str
    what: str
    fit: Callable[[Sequence[Incident]], Callable[[Incident], DistanceLaw]]
    fitted: bool


def _fixed(law: Callable[[Incident], DistanceLaw]) -> Callable[
        [Sequence[Incident]], Callable[[Incident], DistanceLaw]]:  # fmt: skip
    return lambda _train: law


#: The models, by name (the order of the page's tables).
MODELS: Mapping[str, Model] = {m.name: m for m in (
    Model("rings", "ISRID's distance rings, as shipped", _fixed(_shipped_rings), False),
    Model("uniform95", "uniform inside the shipped 95 % ring", _fixed(_uniform95), False),
    Model("curves", "the shipped profiles' curves at their stated times",
          _fixed(_shipped_curves), False),
    Model("behavioural", "the behavioural person's simulated positions at the stated times",
          _fixed(_behavioural), False),
    Model("rings-refit", "distance rings refitted", _fit_rings, True),
    Model("curves-refit", "half-normal curves, bound at 3 sigma, refitted", _fit_half_normal,
          True),
    Model("lognormal-refit", "lognormal curves, bound at mu + 3 s, refitted", _fit_lognormal,
          True),
    Model("lognormal-terrain-refit", "lognormal curves with a scale per terrain, refitted",
          _fit_lognormal_terrain, True),
)}  # fmt: skip


def leave_one_out(model: Model, cases: Sequence[Incident]) -> list[DistanceLaw]:
    """Each case's law, fitted on all the other cases (a shipped model: as shipped). No case
    is scored by a law fitted on it."""
    if not model.fitted:
        law = model.fit(())
        return [law(c) for c in cases]
    if len(cases) < 3:
        raise ValueError(f"{model.name} is fitted on the other cases: give at least 3")
    return [model.fit([c for j, c in enumerate(cases) if j != i])(case)
            for i, case in enumerate(cases)]  # fmt: skip
