"""The lost person: mean-speed PDF, slope law and direction likelihood ([M11] §III).

Three independent pieces describe how a member of a peer group moves:

* :class:`BoundedNormalSpeedPDF` - the *nominal mean-target-speed PDF* of §III-A, a normal
  distribution truncated to ``[lower_mps, upper_mps]``. Its quantiles at the cumulative levels
  of the isoprobability curves are the *contour speeds* (Table III of [M11]).
* :class:`SlopeSpeedLaw` - Eq. (6) of [M11]: the piecewise-linear factor by which an average
  ground slope scales the nominal speed; slopes beyond the stipulated bounds are impassable.
* :class:`DirectionPrior` - §III-C of [M11]: a linear likelihood over travel directions, from
  ``alpha_hi`` (``ratio`` times more likely) to ``alpha_lo``, and the per-ray factor Eq. (8).

:class:`LostPersonProfile` bundles them for a peer group; :data:`CHILD_1_6` is the paper's
child (ages one to six) of §VI. :func:`speed_pdf_from_distance_percentiles` turns published
distance-from-LKP percentiles (e.g. Koester's tables) plus an elapsed time into a speed PDF;
:func:`fit_speed_quantiles` fits one to speed quantiles and reports the fit's error
(:class:`ProfileFit`). :data:`HIKER`, :data:`DEMENTIA` and :data:`CHILD_7_12` are fitted so
to the distance rings of :data:`ISRID_RINGS` (docs/model.md, "Lost-person profiles");
:func:`wisar_env.profile_files.load_profile` reads a profile from a TOML or JSON file.

All angles are radians, all speeds m/s.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._moved import moved_names

if TYPE_CHECKING:
    from scipy.stats import rv_continuous

__all__ = [
    "CHILD_1_6",
    "CHILD_7_12",
    "CHILD_7_12_DRY",
    "DEMENTIA",
    "DEMENTIA_DRY",
    "HIKER",
    "HIKER_DRY",
    "ISRID_RINGS",
    "PROFILES",
    "BoundedLognormalSpeedPDF",
    "BoundedNormalSpeedPDF",
    "DirectionPrior",
    "DistanceRings",
    "LostPersonProfile",
    "ProfileFit",
    "SlopeSpeedLaw",
    "SpeedPDF",
    "direction_speed_factor",
    "fit_lognormal_quantiles",
    "fit_rings",
    "fit_speed_quantiles",
    "slope_speed_factor",
    "speed_pdf_from_distance_percentiles",
    "truncnorm_ppf",
]

DEFAULT_LEVELS: tuple[float, ...] = tuple(round(0.1 * k, 10) for k in range(1, 11))


def _finite(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def check_levels(levels: ArrayLike) -> NDArray[np.float64]:
    """Validate cumulative-probability levels: 1-D, strictly increasing, in (0, 1].

    Raises:
        ValueError: naming ``levels`` and the allowed range.
    """
    arr = np.asarray(levels, dtype=np.float64)
    if arr.ndim != 1 or arr.size == 0:
        raise ValueError(f"levels must be a non-empty 1-D sequence, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or arr[0] <= 0.0 or arr[-1] > 1.0:
        raise ValueError(f"levels must lie in (0, 1], got {arr.tolist()}")
    if np.any(np.diff(arr) <= 0.0):
        raise ValueError(f"levels must be strictly increasing, got {arr.tolist()}")
    return arr


@dataclass(frozen=True, slots=True, kw_only=True)
class BoundedNormalSpeedPDF:
    """Normal mean-speed PDF truncated to ``[lower_mps, upper_mps]`` (§III-A of [M11]).

    Attributes:
        mean_mps: mean of the parent normal, m/s.
        std_mps: standard deviation of the parent normal, m/s (> 0).
        lower_mps: lower bound, m/s (>= 0).
        upper_mps: upper bound, m/s (> lower); the 100 % contour speed ``V_max``.
    """

    mean_mps: float
    std_mps: float
    lower_mps: float = 0.0
    upper_mps: float

    def __post_init__(self) -> None:
        mean = _finite("mean_mps", self.mean_mps)
        std = _finite("std_mps", self.std_mps)
        lo = _finite("lower_mps", self.lower_mps)
        hi = _finite("upper_mps", self.upper_mps)
        if std <= 0.0:
            raise ValueError(f"std_mps must be > 0, got {std}")
        if lo < 0.0:
            raise ValueError(f"lower_mps must be >= 0, got {lo}")
        if hi <= lo:
            raise ValueError(f"upper_mps must be > lower_mps={lo}, got {hi}")
        if not lo <= mean <= hi:
            raise ValueError(
                f"mean_mps must lie in [lower_mps, upper_mps] = [{lo}, {hi}], got {mean}"
            )

    @classmethod
    def from_three_sigma(
        cls, mean_mps: float, lower_mps: float, upper_mps: float
    ) -> BoundedNormalSpeedPDF:
        """PDF whose ``mean ± 3 sigma`` spans ``[lower, upper]`` ([M11] §VI-B: 0.14 m/s, 0-0.28)."""
        half = min(mean_mps - lower_mps, upper_mps - mean_mps)
        return cls(mean_mps=mean_mps, std_mps=half / 3.0, lower_mps=lower_mps, upper_mps=upper_mps)

    @property
    def _dist(self) -> rv_continuous:
        return _truncnorm(self.mean_mps, self.std_mps, self.lower_mps, self.upper_mps)

    @property
    def max_speed_mps(self) -> float:
        """``V_max``: the upper bound, used by clues of unknown drop time (§III-D)."""
        return float(self.upper_mps)

    def pdf(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Density at ``speed_mps`` (any shape), 1/(m/s); zero outside the bounds."""
        return np.asarray(self._dist.pdf(np.asarray(speed_mps, dtype=np.float64)), dtype=np.float64)

    def cdf(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Cumulative probability at ``speed_mps`` (any shape)."""
        return np.asarray(self._dist.cdf(np.asarray(speed_mps, dtype=np.float64)), dtype=np.float64)

    def contour_speeds(self, levels: ArrayLike = DEFAULT_LEVELS) -> NDArray[np.float64]:
        """Speeds ``V_k`` at cumulative levels ``p_k`` (Table III of [M11]).

        Args:
            levels: (K,) strictly increasing cumulative probabilities in (0, 1]; level 1 gives
                ``upper_mps`` exactly.

        Returns:
            (K,) contour speeds, m/s.
        """
        p = check_levels(levels)
        v = np.clip(self._ppf(p), self.lower_mps, self.upper_mps)
        return np.where(p == 1.0, self.upper_mps, v)

    def sample(
        self, rng: np.random.Generator, size: int | tuple[int, ...] = 1
    ) -> NDArray[np.float64]:
        """Draw mean speeds (m/s) with ``rng`` by inverse-CDF sampling."""
        return self._ppf(rng.random(size))

    def _ppf(self, q: ArrayLike) -> NDArray[np.float64]:
        """The quantiles at ``q``: :func:`truncnorm_ppf` of the standardised bounds."""
        a = (self.lower_mps - self.mean_mps) / self.std_mps
        b = (self.upper_mps - self.mean_mps) / self.std_mps
        return truncnorm_ppf(q, a, b) * self.std_mps + self.mean_mps


@dataclass(frozen=True, slots=True, kw_only=True)
class BoundedLognormalSpeedPDF:
    """Lognormal mean-speed PDF truncated to ``[0, upper_mps]``: ``log V`` is normal with median
    ``median_mps`` and standard deviation ``log_std``.

    The heavier-tailed law the field fits to real distances from the IPP (MapScore's lognormal
    distance model); on the real cases it scores better on held-out folds than the bounded
    normal (docs/real_cases.md). It feeds the paper's curves as the bounded normal does: its
    quantiles are the contour speeds, its bound ``V_max``.

    Attributes:
        median_mps: median of the parent lognormal, m/s (> 0).
        log_std: standard deviation of ``log V`` (> 0).
        upper_mps: upper bound, m/s (> 0); the 100 % contour speed ``V_max``.
    """

    median_mps: float
    log_std: float
    upper_mps: float

    def __post_init__(self) -> None:
        for name in ("median_mps", "log_std", "upper_mps"):
            if _finite(name, getattr(self, name)) <= 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")

    @classmethod
    def from_three_sigma(cls, median_mps: float, log_std: float) -> BoundedLognormalSpeedPDF:
        """The PDF bounded at ``log median + 3 log_std`` (the paper's 3-sigma rule in log space)."""
        return cls(median_mps=median_mps, log_std=log_std,
                   upper_mps=median_mps * math.exp(3.0 * log_std))  # fmt: skip

    @property
    def lower_mps(self) -> float:
        """The lower bound, 0 m/s."""
        return 0.0

    @property
    def max_speed_mps(self) -> float:
        """``V_max``: the upper bound."""
        return float(self.upper_mps)

    def _z(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        v = np.maximum(np.asarray(speed_mps, dtype=np.float64), 1e-300)
        return (np.log(v) - math.log(self.median_mps)) / self.log_std

    def _mass(self) -> float:
        from scipy.special import ndtr

        return float(ndtr(math.log(self.upper_mps / self.median_mps) / self.log_std))

    def pdf(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Density at ``speed_mps`` (any shape), 1/(m/s); zero outside the bounds."""
        v = np.asarray(speed_mps, dtype=np.float64)
        z = self._z(v)
        dens = np.exp(-0.5 * z * z) / (math.sqrt(2.0 * math.pi) * self.log_std * self._mass())
        inside = (v > 0.0) & (v <= self.upper_mps)
        return np.where(inside, dens / np.where(inside, v, 1.0), 0.0)

    def cdf(self, speed_mps: ArrayLike) -> NDArray[np.float64]:
        """Cumulative probability at ``speed_mps`` (any shape)."""
        from scipy.special import ndtr

        v = np.asarray(speed_mps, dtype=np.float64)
        out = np.asarray(ndtr(self._z(np.minimum(v, self.upper_mps))), dtype=np.float64)
        return np.where(v <= 0.0, 0.0, np.minimum(out / self._mass(), 1.0))

    def contour_speeds(self, levels: ArrayLike = DEFAULT_LEVELS) -> NDArray[np.float64]:
        """Speeds ``V_k`` at cumulative levels ``p_k`` (level 1 gives ``upper_mps``)."""
        from scipy.special import ndtri

        p = check_levels(levels)
        v = self.median_mps * np.exp(self.log_std * ndtri(p * self._mass()))
        return np.where(p == 1.0, self.upper_mps, np.minimum(v, self.upper_mps))

    def sample(
        self, rng: np.random.Generator, size: int | tuple[int, ...] = 1
    ) -> NDArray[np.float64]:
        """Draw mean speeds (m/s) with ``rng`` by inverse-CDF sampling."""
        from scipy.special import ndtri

        u = rng.random(size)
        return np.asarray(self.median_mps * np.exp(self.log_std * ndtri(u * self._mass())))


#: A speed PDF of a profile: the paper's bounded normal or the bounded lognormal.
SpeedPDF = BoundedNormalSpeedPDF | BoundedLognormalSpeedPDF


def truncnorm_ppf(q: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """Quantiles of the standard normal truncated to ``[a, b]`` (``a < b``, ``a <= 0``), at
    ``q`` in [0, 1], by ``scipy.special`` alone: bit for bit ``scipy.stats.truncnorm(a, b).ppf``
    (tests/test_lost_person.py), without importing scipy.stats (~1 s at start-up).

    The computation is SciPy's, in log space so the tails stay accurate: with ``M`` the mass in
    ``[a, b]``, the quantile is ``Phi^-1(Phi(a) + q M)`` for ``a < 0``, and
    ``-Phi^-1(Phi(-b) + (1 - q) M)`` (the mirror) otherwise; ``q = 0`` and ``q = 1`` give ``a``
    and ``b``, a NaN ``q`` NaN.
    """
    from scipy.special import log_ndtr, logsumexp, ndtri_exp

    q = np.asarray(q, dtype=np.float64)
    out = np.full(q.shape, math.nan)
    out[q == 0.0] = a
    out[q == 1.0] = b
    inner = (q > 0.0) & (q < 1.0)
    n, mass = int(inner.sum()), _log_gauss_mass(a, b)
    # the left tail from a, or the mirror from -b (its sign flips the result, exactly)
    edge, log_q, sign = (a, np.log(q[inner]), 1.0) if a < 0.0 else (-b, np.log1p(-q[inner]), -1.0)
    out[inner] = sign * ndtri_exp(logsumexp([log_ndtr(np.full(n, edge)), log_q + mass], axis=0))
    return out


def _log_gauss_mass(a: float, b: float) -> float:
    """``log(Phi(b) - Phi(a))``, SciPy's way (in the left tail, mirrored from the right)."""
    from scipy.special import log1p, log_ndtr, logsumexp, ndtr

    if b <= 0.0 or a > 0.0:
        hi, lo = (b, a) if b <= 0.0 else (-a, -b)
        diff = logsumexp([log_ndtr(np.full(1, hi)), log_ndtr(np.full(1, lo)) + np.pi * 1j], axis=0)
        return float(np.real(diff)[0])
    return float(log1p(-ndtr(np.full(1, a)) - ndtr(np.full(1, -b)))[0])


@lru_cache(maxsize=256)
def _truncnorm(mean: float, std: float, lo: float, hi: float) -> rv_continuous:
    """The frozen SciPy truncated normal (cached: building one costs ~0.5 ms). scipy.stats is
    imported here, on first use, not with the package (it costs ~0.8 s)."""
    from scipy import stats

    return stats.truncnorm((lo - mean) / std, (hi - mean) / std, loc=mean, scale=std)


def speed_pdf_from_distance_percentiles(
    percentiles: Sequence[float],
    distances_m: Sequence[float],
    elapsed_s: float,
    *,
    lower_mps: float = 0.0,
    upper_mps: float | None = None,
) -> BoundedNormalSpeedPDF:
    """Fit a bounded-normal speed PDF to distance-from-LKP percentiles of a peer group.

    Lost-person statistics ([M11] refs. [6], [36], [37]) publish the distances from the LKP at
    which subjects were found, by percentile. Dividing by the typical elapsed time gives speed
    percentiles; the truncated normal whose quantiles best match them (least squares) is the
    nominal mean-target-speed PDF.

    Args:
        percentiles: cumulative levels in (0, 100], increasing (e.g. ``[25, 50, 75, 95]``).
        distances_m: distances from the LKP at those percentiles, m, non-decreasing.
        elapsed_s: time over which those distances were covered, s (> 0).
        lower_mps: lower speed bound (default 0).
        upper_mps: upper bound; ``None`` uses the 100th percentile when given, otherwise
            ``1.25 x`` the largest speed percentile.

    Returns:
        The fitted :class:`BoundedNormalSpeedPDF`.

    Raises:
        ValueError: on mismatched lengths, levels outside (0, 100], non-positive time, or
            decreasing distances.
    """
    p = np.asarray(percentiles, dtype=np.float64) / 100.0
    d = np.asarray(distances_m, dtype=np.float64)
    if p.shape != d.shape or p.ndim != 1 or p.size < 2:
        raise ValueError("percentiles and distances_m must be 1-D of the same length >= 2")
    check_levels(p)
    if not np.all(np.isfinite(d)) or np.any(d < 0) or np.any(np.diff(d) < 0):
        raise ValueError(f"distances_m must be finite, >= 0 and non-decreasing, got {d.tolist()}")
    if not (math.isfinite(elapsed_s) and elapsed_s > 0):
        raise ValueError(f"elapsed_s must be > 0, got {elapsed_s}")
    v = d / elapsed_s
    if upper_mps is None:
        upper_mps = float(v[-1]) if p[-1] == 1.0 else 1.25 * float(v[-1])
    inner = p < 1.0

    def residual(theta: NDArray[np.float64]) -> NDArray[np.float64]:
        mean, log_std = theta
        mean = float(np.clip(mean, lower_mps, upper_mps))
        pdf = BoundedNormalSpeedPDF(
            mean_mps=mean, std_mps=math.exp(log_std), lower_mps=lower_mps, upper_mps=upper_mps
        )
        return pdf.contour_speeds(p[inner]) - v[inner]

    start = np.array([float(np.interp(0.5, p, v)), math.log(max(np.ptp(v), 1e-3) / 2.0)])
    from scipy import optimize

    fit = optimize.least_squares(residual, start, method="lm")
    mean = float(np.clip(fit.x[0], lower_mps, upper_mps))
    return BoundedNormalSpeedPDF(
        mean_mps=mean, std_mps=math.exp(fit.x[1]), lower_mps=lower_mps, upper_mps=upper_mps
    )


@dataclass(frozen=True, slots=True, kw_only=True)
class SlopeSpeedLaw:
    """Eq. (6) of [M11]: speed scale factor ``q`` as a piecewise-linear function of slope.

    ``q(0) = 1``; ``q`` falls linearly to ``q_max_incline`` at ``max_incline_rad`` and rises
    linearly to ``q_max_decline`` at ``max_decline_rad``. Steeper slopes are impassable. The
    defaults are Table I's: +-60 deg, 0.5 and 1.5.
    """

    max_incline_rad: float = math.radians(60.0)
    max_decline_rad: float = math.radians(-60.0)
    q_max_incline: float = 0.5
    q_max_decline: float = 1.5

    def __post_init__(self) -> None:
        inc = _finite("max_incline_rad", self.max_incline_rad)
        dec = _finite("max_decline_rad", self.max_decline_rad)
        if not 0.0 < inc < math.pi / 2:
            raise ValueError(f"max_incline_rad must lie in (0, pi/2), got {inc}")
        if not -math.pi / 2 < dec < 0.0:
            raise ValueError(f"max_decline_rad must lie in (-pi/2, 0), got {dec}")
        if _finite("q_max_incline", self.q_max_incline) <= 0.0:
            raise ValueError(f"q_max_incline must be > 0, got {self.q_max_incline}")
        if _finite("q_max_decline", self.q_max_decline) <= 0.0:
            raise ValueError(f"q_max_decline must be > 0, got {self.q_max_decline}")


def slope_speed_factor(
    gamma_rad: ArrayLike, law: SlopeSpeedLaw = SlopeSpeedLaw()
) -> NDArray[np.float64]:
    """Eq. (6) of [M11]: speed factor for average slope angle ``gamma`` (positive = uphill).

    Args:
        gamma_rad: slope angles, radians, any shape.
        law: the law's bounds and end factors.

    Returns:
        ``q`` of the same shape; ``0.0`` where the slope is beyond the bounds (impassable).
    """
    g = np.asarray(gamma_rad, dtype=np.float64)
    m_inc = (law.q_max_incline - 1.0) / law.max_incline_rad
    m_dec = (law.q_max_decline - 1.0) / law.max_decline_rad
    q = 1.0 + np.where(g >= 0.0, m_inc, m_dec) * g
    passable = (g >= law.max_decline_rad) & (g <= law.max_incline_rad)
    return np.where(passable, q, 0.0)


def _wrap(angle_rad: ArrayLike) -> NDArray[np.float64]:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle_rad, dtype=np.float64) + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True, slots=True, kw_only=True)
class DirectionPrior:
    """§III-C of [M11]: a linear likelihood of travel direction.

    The circle of directions is split by ``high_rad`` and ``low_rad`` into two arcs; on each the
    density falls linearly from ``p(high)`` to ``p(low) = p(high) / ratio``. With
    ``low = high + pi`` this is the paper's example (Fig. 5: 0 deg, -180 deg, ratio 3).

    Attributes:
        high_rad: most likely direction, radians.
        low_rad: least likely direction, radians (distinct from ``high_rad``).
        ratio: ``Q_h >= 1``, how many times ``high`` is more likely than ``low``.
    """

    high_rad: float
    low_rad: float
    ratio: float

    def __post_init__(self) -> None:
        _finite("high_rad", self.high_rad)
        _finite("low_rad", self.low_rad)
        if _finite("ratio", self.ratio) < 1.0:
            raise ValueError(f"ratio (Q_h) must be >= 1, got {self.ratio}")
        if abs(float(_wrap(self.low_rad - self.high_rad))) < 1e-9:
            raise ValueError("low_rad must differ from high_rad")

    def relative(self, alpha_rad: ArrayLike) -> NDArray[np.float64]:
        """Eq. (8): ``q(alpha) = p(alpha) / p(alpha_hi)``, in ``[1/ratio, 1]``."""
        a = np.asarray(alpha_rad, dtype=np.float64)
        arc_ccw = float(_wrap(self.low_rad - self.high_rad)) % (2.0 * np.pi)  # hi -> lo, ccw
        offset = (a - self.high_rad) % (2.0 * np.pi)  # ccw angle from hi, [0, 2pi)
        frac = np.where(
            offset <= arc_ccw, offset / arc_ccw, (2.0 * np.pi - offset) / (2.0 * np.pi - arc_ccw)
        )
        return 1.0 - (1.0 - 1.0 / self.ratio) * frac

    def density(self, alpha_rad: ArrayLike) -> NDArray[np.float64]:
        """The normalised linear density ``p(alpha)``, 1/rad (integrates to 1 over the circle)."""
        # Both arcs fall linearly from 1 to 1/ratio, so each has mean (1 + 1/ratio) / 2.
        norm = 2.0 * np.pi * 0.5 * (1.0 + 1.0 / self.ratio)
        return self.relative(alpha_rad) / norm


def direction_speed_factor(
    ray_angles_rad: ArrayLike, prior: DirectionPrior | None
) -> NDArray[np.float64]:
    """Per-ray factor of Eq. (8) applied to every contour speed on the ray (ones if no prior)."""
    angles = np.asarray(ray_angles_rad, dtype=np.float64)
    if prior is None:
        return np.ones_like(angles)
    return prior.relative(angles)


@dataclass(frozen=True, slots=True, kw_only=True)
class LostPersonProfile:
    """A peer group's behaviour: speed PDF, slope law, shelter seeking, likely direction.

    Attributes:
        name: identifier (e.g. ``"child_1_6"``).
        speed_pdf: nominal mean-target-speed PDF.
        slope_law: Eq. (6) parameters.
        shelter_after_s: time after which the person seeks a shelter (None: never), s.
        direction: optional likely-direction prior (§III-C).
        domain: the eco-region domain the profile describes (``"temperate"``, ``"dry"``;
            ``""``: not stated).
        terrain: the terrain it describes (``"flat"``, ``"mountainous"``, ``"any"``: fitted
            on both alike; ``""``: not stated).
    """

    name: str
    speed_pdf: SpeedPDF
    slope_law: SlopeSpeedLaw = field(default_factory=SlopeSpeedLaw)
    shelter_after_s: float | None = None
    direction: DirectionPrior | None = None
    domain: str = ""
    terrain: str = ""

    def __post_init__(self) -> None:
        if self.shelter_after_s is not None and not (
            math.isfinite(self.shelter_after_s) and self.shelter_after_s >= 0.0
        ):
            raise ValueError(f"shelter_after_s must be >= 0 or None, got {self.shelter_after_s}")


#: The child of ages one to six of [M11] §VI: mean 0.14 m/s, +-3 sigma over 0-0.28 m/s,
#: seeking shelter after 900 s.
CHILD_1_6 = LostPersonProfile(
    name="child_1_6",
    speed_pdf=BoundedNormalSpeedPDF.from_three_sigma(0.14, 0.0, 0.28),
    shelter_after_s=900.0,
)


@dataclass(frozen=True, slots=True, kw_only=True)
class ProfileFit:
    """A profile whose speed PDF was fitted to source speed quantiles, and the fit's error.

    Attributes:
        profile: The fitted profile.
        levels: (L,) the source's cumulative levels, in (0, 1].
        speeds_mps: (L,) the source's speeds at those levels, m/s.
        fitted: (L,) which levels the least-squares fit used (the others set a bound).
        elapsed_s: The elapsed time that turned distances into speeds, s (None: the source
            gave speeds).
    """

    profile: LostPersonProfile
    levels: tuple[float, ...]
    speeds_mps: tuple[float, ...]
    fitted: tuple[bool, ...]
    elapsed_s: float | None = None

    @property
    def quantiles_mps(self) -> NDArray[np.float64]:
        """(L,) the fitted PDF's speeds at the source's levels, m/s."""
        return self.profile.speed_pdf.contour_speeds(self.levels)

    @property
    def errors_mps(self) -> NDArray[np.float64]:
        """(L,) fitted minus source speed at each level, m/s."""
        return self.quantiles_mps - np.asarray(self.speeds_mps)

    @property
    def max_error_mps(self) -> float:
        """The largest absolute quantile error over the fitted levels, m/s."""
        return float(np.max(np.abs(self.errors_mps[np.asarray(self.fitted)])))

    @property
    def rms_error_mps(self) -> float:
        """The root-mean-square quantile error over the fitted levels, m/s."""
        err = self.errors_mps[np.asarray(self.fitted)]
        return float(math.sqrt(float(np.mean(err * err))))


def fit_speed_quantiles(
    levels: Sequence[float],
    speeds_mps: Sequence[float],
    *,
    lower_mps: float = 0.0,
    upper_mps: float | None = None,
) -> tuple[BoundedNormalSpeedPDF, tuple[bool, ...]]:
    """The bounded normal fitted (least squares on the quantiles,
    :func:`speed_pdf_from_distance_percentiles`) to speed quantiles.

    Args:
        levels: (L,) increasing cumulative levels in (0, 1], L >= 3 without ``upper_mps``.
        speeds_mps: (L,) non-decreasing speeds at those levels, m/s.
        lower_mps: The lower bound, m/s.
        upper_mps: The upper bound (``V_max``); every level below 1 is fitted. None: the
            last level's speed is the upper bound and the other levels are fitted (a
            distance table's outer ring, 95 %, bounds the 100 % curve).

    Returns:
        ``(pdf, fitted)``: the PDF and which levels were fitted.
    """
    p, v = _levels_and_speeds(levels, speeds_mps)
    if upper_mps is None:
        if p.size < 3:
            raise ValueError("levels must hold at least 3 levels when upper_mps is not given")
        use = np.arange(p.size) < p.size - 1
        upper = float(v[-1])
    else:
        use = p < 1.0
        upper = float(upper_mps)
    pdf = speed_pdf_from_distance_percentiles(
        (100.0 * p[use]).tolist(), v[use].tolist(), 1.0, lower_mps=lower_mps, upper_mps=upper
    )
    return pdf, tuple(bool(u) for u in use)


def _levels_and_speeds(
    levels: Sequence[float], speeds_mps: Sequence[float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The checked levels and one speed per level (the fits' shared input check)."""
    p = check_levels(levels)
    v = np.asarray(speeds_mps, dtype=np.float64)
    if v.shape != p.shape:
        raise ValueError(f"speeds_mps must have one speed per level ({p.size}), got {v.size}")
    return p, v


def fit_lognormal_quantiles(
    levels: Sequence[float], speeds_mps: Sequence[float]
) -> tuple[BoundedLognormalSpeedPDF, tuple[bool, ...]]:
    """The bounded lognormal fitted to speed quantiles, bounded at ``log median + 3 log_std``
    (:meth:`BoundedLognormalSpeedPDF.from_three_sigma`): with that bound the ``p`` quantile's
    log is ``log median + log_std z_p``, ``z_p = Phi^-1(p Phi(3))``, so the fit is the least
    squares line of ``log v`` on ``z_p`` over the levels below 1 (a level of 1 is the bound
    the rule sets, not fitted).

    Args:
        levels: (L,) increasing cumulative levels in (0, 1], at least two below 1.
        speeds_mps: (L,) positive, non-decreasing speeds at those levels, m/s.

    Returns:
        ``(pdf, fitted)``: the PDF and which levels were fitted.

    Raises:
        ValueError: On fewer than two levels below 1, a speed that is not positive, or
            speeds that do not increase.
    """
    from scipy.special import ndtr, ndtri

    p, v = _levels_and_speeds(levels, speeds_mps)
    use = p < 1.0
    if use.sum() < 2:
        raise ValueError("levels must hold at least 2 levels below 1 for a lognormal")
    if not np.all(np.isfinite(v[use])) or v[use].min() <= 0.0 or np.any(np.diff(v[use]) <= 0):
        raise ValueError(f"speeds_mps must be positive and increasing, got {v.tolist()}")
    z = ndtri(p[use] * float(ndtr(3.0)))
    log_std, log_median = np.polyfit(z, np.log(v[use]), 1)
    pdf = BoundedLognormalSpeedPDF.from_three_sigma(math.exp(log_median), float(log_std))
    return pdf, tuple(bool(u) for u in use)


@dataclass(frozen=True, slots=True, kw_only=True)
class DistanceRings:
    """A peer group's distances from the IPP / LKP at which subjects were found, by level.

    Attributes:
        levels: Cumulative levels in (0, 1] (e.g. 25, 50, 75, 95 %).
        distances_m: The rings' radii, m.
        elapsed_s: The time over which the distances are taken to be walked, s.
        source: Where the numbers come from.
    """

    levels: tuple[float, ...]
    distances_m: tuple[float, ...]
    elapsed_s: float
    source: str


def fit_rings(
    name: str, rings: DistanceRings, *, shelter_after_s: float | None = None,
    slope_law: SlopeSpeedLaw | None = None,
) -> ProfileFit:  # fmt: skip
    """A profile fitted to distance rings (:func:`fit_speed_quantiles`: the outer ring is the
    upper bound), with the fit's error."""
    speeds = tuple(d / rings.elapsed_s for d in rings.distances_m)
    pdf, fitted = fit_speed_quantiles(rings.levels, speeds)
    prof = LostPersonProfile(name=name, speed_pdf=pdf, slope_law=slope_law or SlopeSpeedLaw(),
                             shelter_after_s=shelter_after_s)  # fmt: skip
    return ProfileFit(profile=prof, levels=tuple(rings.levels), speeds_mps=speeds,
                      fitted=fitted, elapsed_s=rings.elapsed_s)  # fmt: skip


_RINGS = (0.25, 0.5, 0.75, 0.95)
_ISRID = "Koester (2008) / ISRID, temperate domain, mountainous terrain"
#: Distance rings of [K08] (ISRID) per peer group, temperate domain and mountainous terrain
#: (n = 568 hikers, 95 subjects with dementia, 72 children of 10-12), with the elapsed times
#: assumed to turn them into speeds (docs/model.md, "Lost-person profiles").
ISRID_RINGS: dict[str, DistanceRings] = {
    "hiker": DistanceRings(levels=_RINGS, distances_m=(1100.0, 3100.0, 5800.0, 18300.0),
                           elapsed_s=6 * 3600.0, source=_ISRID),
    "dementia": DistanceRings(levels=_RINGS, distances_m=(300.0, 800.0, 1900.0, 8300.0),
                              elapsed_s=4 * 3600.0, source=_ISRID),
    "child_7_12": DistanceRings(levels=_RINGS, distances_m=(800.0, 1600.0, 3200.0, 9000.0),
                                elapsed_s=3 * 3600.0, source=_ISRID + " (ages 10-12)"),
}  # fmt: skip

# The fits of fit_rings(name, ISRID_RINGS[name]), written out so that importing the package
# runs no optimiser (tests/test_profiles.py refits them). The least-squares mean falls on
# the lower bound for all three: a half-normal.
#: Lost hiker ([K08]): half-normal sigma 0.224 m/s on [0, 0.847] m/s.
HIKER = LostPersonProfile(
    name="hiker", domain="temperate", terrain="mountainous",
    speed_pdf=BoundedNormalSpeedPDF(mean_mps=0.0, std_mps=0.22449662736073603,
                                    upper_mps=18300.0 / (6 * 3600.0)),
)  # fmt: skip
#: Lost person with dementia ([K08]): half-normal sigma 0.104 m/s on [0, 0.576] m/s.
DEMENTIA = LostPersonProfile(
    name="dementia", domain="temperate", terrain="mountainous",
    speed_pdf=BoundedNormalSpeedPDF(mean_mps=0.0, std_mps=0.10421065543711551,
                                    upper_mps=8300.0 / (4 * 3600.0)),
)  # fmt: skip
#: Lost child of ages 7 to 12 ([K08]): half-normal sigma 0.247 m/s on [0, 0.833] m/s.
CHILD_7_12 = LostPersonProfile(
    name="child_7_12", domain="temperate", terrain="mountainous",
    speed_pdf=BoundedNormalSpeedPDF(mean_mps=0.0, std_mps=0.2472738563067482,
                                    upper_mps=9000.0 / (3 * 3600.0)),
)  # fmt: skip

# The dry-domain refits of docs/real_cases.md: one lognormal distance law fitted (the mean and
# the sample standard deviation of log distance) to all 45 scored Arizona cases, each case's
# distance in units of its profile's ISRID 50 % ring (log-median -0.013985, log-sd 0.889933,
# bound at +3 sd), turned into speeds at the profiles' stated elapsed times (6, 4 and 3 h).
# Written out so that importing runs no fit; tests/test_real_cases.py refits them. The scores
# on the page are leave-one-out fits, never these. Flat and mountainous cases share one law: a
# scale per terrain scored no better on held-out cases.
_DRY_MEDIAN, _DRY_LOG_STD = 0.9861125771912601, 0.8899329230009526


def _dry(name: str, rings: DistanceRings) -> LostPersonProfile:
    median = _DRY_MEDIAN * rings.distances_m[1] / rings.elapsed_s
    return LostPersonProfile(
        name=name, speed_pdf=BoundedLognormalSpeedPDF.from_three_sigma(median, _DRY_LOG_STD),
        domain="dry", terrain="any",
    )  # fmt: skip


#: Lost hiker, dry domain (Arizona's cases): lognormal, median 0.142 m/s, bound 2.04 m/s.
HIKER_DRY = _dry("hiker_dry", ISRID_RINGS["hiker"])
#: Lost person with dementia, dry domain: lognormal, median 0.055 m/s, bound 0.79 m/s.
DEMENTIA_DRY = _dry("dementia_dry", ISRID_RINGS["dementia"])
#: Lost child of 7 to 12, dry domain: lognormal, median 0.146 m/s, bound 2.11 m/s.
CHILD_7_12_DRY = _dry("child_7_12_dry", ISRID_RINGS["child_7_12"])

PROFILES: dict[str, LostPersonProfile] = {
    p.name: p for p in (CHILD_1_6, HIKER, DEMENTIA, CHILD_7_12, HIKER_DRY, DEMENTIA_DRY,
                        CHILD_7_12_DRY)
}  # fmt: skip


#: ``read_profile`` / ``load_profile`` (0.1) are :mod:`wisar_env.profile_files`'.
if not TYPE_CHECKING:  # mypy keeps checking every other name of the module
    __getattr__ = moved_names(
        __name__,
        {"read_profile": "wisar_env.profile_files", "load_profile": "wisar_env.profile_files"},
    )
