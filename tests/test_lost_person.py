"""Tests for wisar_env.lost_person: speed PDF, slope law, direction prior ([M11] §III, Table III).

[M11] = Macwan, Nejat & Benhabib, IEEE Trans. SMC-B 41(3), 2011.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, stats

from wisar_env.lost_person import (
    CHILD_1_6,
    BoundedNormalSpeedPDF,
    DirectionPrior,
    LostPersonProfile,
    SlopeSpeedLaw,
    direction_speed_factor,
    slope_speed_factor,
    speed_pdf_from_distance_percentiles,
)

HYP = settings(deadline=None, derandomize=True, max_examples=40)
LEVELS = np.round(0.1 * np.arange(1, 11), 10)
#: Table III of [M11]: nominal isoprobability-curve speeds (m/s) for 10 %, 20 %, ..., 100 %.
TABLE_III = np.array([0.08, 0.10, 0.11, 0.13, 0.14, 0.15, 0.16, 0.18, 0.20, 0.28])


@st.composite
def speed_pdfs(draw: st.DrawFn) -> BoundedNormalSpeedPDF:
    """Random valid bounded-normal PDFs, from nearly untruncated to heavily truncated."""
    lo = draw(st.floats(0.0, 1.0))
    width = draw(st.floats(0.05, 2.0))
    hi = lo + width
    mean = lo + width * draw(st.floats(0.0, 1.0))
    std = width * draw(st.floats(0.02, 2.0))
    return BoundedNormalSpeedPDF(mean_mps=mean, std_mps=std, lower_mps=lo, upper_mps=hi)


# ----------------------------------------------------------------- Table III / §VI-B
def test_table_iii_contour_speeds() -> None:
    """Table III: the child's PDF (mu 0.14 m/s, +-3 sigma over 0-0.28) gives the tabulated
    contour speeds 0.08 ... 0.28 m/s for 10 ... 100 % within +-0.007 m/s (the table's
    rounding to 0.01 m/s is +-0.005; the 30 % entry 0.11 vs 0.1156 is the worst)."""
    v = CHILD_1_6.speed_pdf.contour_speeds()
    assert v.shape == (10,)
    np.testing.assert_allclose(v, TABLE_III, rtol=0.0, atol=0.007)
    assert v[-1] == pytest.approx(0.28, abs=1e-12)  # the 100 % contour is V_max exactly
    assert v[4] == pytest.approx(0.14, abs=1e-9)  # symmetric truncation: median = mean


def test_from_three_sigma_child() -> None:
    """§VI-B: mu = 0.14 m/s with +-3 sigma over 0-0.28 m/s gives sigma = 0.28/6 = 0.0467
    (the paper prints "about 0.046", a truncation of 0.04667)."""
    pdf = BoundedNormalSpeedPDF.from_three_sigma(0.14, 0.0, 0.28)
    assert pdf.std_mps == pytest.approx(0.28 / 6.0, rel=1e-12)
    assert abs(pdf.std_mps - 0.046) < 0.001
    assert (pdf.mean_mps, pdf.lower_mps, pdf.upper_mps) == (0.14, 0.0, 0.28)
    assert CHILD_1_6.speed_pdf == pdf
    assert CHILD_1_6.speed_pdf.max_speed_mps == 0.28
    assert CHILD_1_6.shelter_after_s == 900.0  # §VI-A: seeks shelter after 900 s


def test_from_three_sigma_asymmetric_uses_nearer_bound() -> None:
    """§III-A bounded normal: with an off-centre mean, +-3 sigma spans the nearer bound."""
    pdf = BoundedNormalSpeedPDF.from_three_sigma(0.3, 0.0, 1.2)
    assert pdf.std_mps == pytest.approx(0.1, rel=1e-12)


def test_pdf_matches_truncated_normal_closed_form() -> None:
    """§III-A: the nominal mean-speed PDF is a normal N(mu, sigma) renormalised on [lo, hi]."""
    mu, sd, lo, hi = 0.14, 0.05, 0.02, 0.3
    pdf = BoundedNormalSpeedPDF(mean_mps=mu, std_mps=sd, lower_mps=lo, upper_mps=hi)
    v = np.linspace(-0.1, 0.4, 121).reshape(11, 11)
    z = stats.norm.cdf((hi - mu) / sd) - stats.norm.cdf((lo - mu) / sd)
    expected = np.where((v >= lo) & (v <= hi), stats.norm.pdf(v, mu, sd) / z, 0.0)
    got = pdf.pdf(v)
    assert got.shape == (11, 11)
    np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------- PDF properties
@HYP
@given(pdf=speed_pdfs())
def test_pdf_nonnegative_and_normalised(pdf: BoundedNormalSpeedPDF) -> None:
    """§III-A: the speed PDF is non-negative everywhere and integrates to 1 over its bounds."""
    lo, hi = pdf.lower_mps, pdf.upper_mps
    v = np.linspace(lo - 0.5, hi + 0.5, 257)
    dens = pdf.pdf(v)
    assert np.all(dens >= 0.0)
    assert np.all(dens[(v < lo) | (v > hi)] == 0.0)
    total, _ = integrate.quad(lambda x: float(pdf.pdf(x)), lo, hi, points=[pdf.mean_mps], limit=200)
    assert total == pytest.approx(1.0, abs=1e-7)


@HYP
@given(pdf=speed_pdfs(), xs=st.lists(st.floats(-1.0, 4.0), min_size=2, max_size=20))
def test_cdf_monotone(pdf: BoundedNormalSpeedPDF, xs: list[float]) -> None:
    """§III-A: the CDF is non-decreasing, 0 below the lower bound and 1 above the upper."""
    x = np.sort(np.asarray(xs))
    c = pdf.cdf(x)
    assert np.all(np.diff(c) >= 0.0)
    assert np.all((c >= 0.0) & (c <= 1.0))
    assert float(pdf.cdf(pdf.lower_mps - 1e-9)) == 0.0
    assert float(pdf.cdf(pdf.upper_mps)) == pytest.approx(1.0, abs=1e-12)


@HYP
@given(
    pdf=speed_pdfs(),
    levels=st.lists(st.floats(0.01, 1.0), min_size=1, max_size=12, unique=True).map(sorted),
)
def test_contour_speeds_increase_with_level(
    pdf: BoundedNormalSpeedPDF, levels: list[float]
) -> None:
    """Table III: contour speeds are the PDF's quantiles, so they increase with the level,
    stay in the bounds and invert the CDF."""
    v = pdf.contour_speeds(levels)
    assert v.shape == (len(levels),)
    assert np.all(np.diff(v) >= 0.0)
    apart = np.diff(levels) > 1e-6  # quantiles of levels an ulp apart may coincide
    assert np.all(np.diff(v)[apart] > 0.0)
    assert np.all((v >= pdf.lower_mps) & (v <= pdf.upper_mps))
    np.testing.assert_allclose(pdf.cdf(v), levels, atol=1e-9)
    if levels[-1] == 1.0:
        assert v[-1] == pytest.approx(pdf.upper_mps, abs=1e-12)


@HYP
@given(pdf=speed_pdfs(), seed=st.integers(0, 2**31 - 1))
def test_sample_within_bounds(pdf: BoundedNormalSpeedPDF, seed: int) -> None:
    """§VI-A: sampled mean target speeds lie inside the PDF's bounds; shape follows ``size``."""
    s = pdf.sample(np.random.default_rng(seed), (3, 50))
    assert s.shape == (3, 50)
    assert np.all((s >= pdf.lower_mps) & (s <= pdf.upper_mps))


@pytest.mark.parametrize(
    "pdf",
    [
        CHILD_1_6.speed_pdf,
        BoundedNormalSpeedPDF(mean_mps=0.1, std_mps=0.2, lower_mps=0.05, upper_mps=0.6),
    ],
    ids=["child_table_iii", "heavily_truncated"],
)
def test_sample_quantiles_match_contour_speeds(pdf: BoundedNormalSpeedPDF) -> None:
    """Table III by Monte Carlo: the share of sampled speeds at or below the k-th contour speed
    is p_k. Tolerance: 4 binomial sigma sqrt(p (1 - p) / n) per level (n = 40000), so the
    family of 9 checks has a false-alarm chance below 1e-3."""
    n = 40_000
    s = pdf.sample(np.random.default_rng(12345), n)
    v = pdf.contour_speeds(LEVELS)
    share = (s[:, None] <= v[None, :]).mean(axis=0)
    sigma = np.sqrt(LEVELS * (1.0 - LEVELS) / n)
    assert np.all(np.abs(share - LEVELS)[:-1] <= 4.0 * sigma[:-1]), share - LEVELS
    assert share[-1] == 1.0


def test_sample_is_reproducible() -> None:
    """§VI-A (the simulator draws a nominal speed): same rng seed, same draws."""
    pdf = CHILD_1_6.speed_pdf
    a = pdf.sample(np.random.default_rng(3), 7)
    b = pdf.sample(np.random.default_rng(3), 7)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, pdf.sample(np.random.default_rng(4), 7))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(mean_mps=0.1, std_mps=0.0, upper_mps=0.3), "std_mps"),
        (dict(mean_mps=0.1, std_mps=-0.1, upper_mps=0.3), "std_mps"),
        (dict(mean_mps=0.1, std_mps=0.05, lower_mps=-0.1, upper_mps=0.3), "lower_mps"),
        (dict(mean_mps=0.1, std_mps=0.05, lower_mps=0.2, upper_mps=0.2), "upper_mps"),
        (dict(mean_mps=0.5, std_mps=0.05, upper_mps=0.3), "mean_mps"),
        (dict(mean_mps=float("nan"), std_mps=0.05, upper_mps=0.3), "mean_mps"),
        (dict(mean_mps=0.1, std_mps=0.05, upper_mps=float("inf")), "upper_mps"),
    ],
)
def test_speed_pdf_rejects_bad_fields(kwargs: dict[str, float], field: str) -> None:
    """§III-A bounded normal: invalid parameters raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        BoundedNormalSpeedPDF(**kwargs)


@pytest.mark.parametrize(
    "levels", [[], [0.5, 0.4], [0.0, 0.5], [0.5, 1.1], [0.3, 0.3], [[0.1, 0.2]]]
)
def test_contour_speeds_rejects_bad_levels(levels: list[float]) -> None:
    """Table III levels must be a 1-D strictly increasing sequence in (0, 1]."""
    with pytest.raises(ValueError, match="levels"):
        CHILD_1_6.speed_pdf.contour_speeds(levels)


# ----------------------------------------------------------------- distance percentiles
@pytest.mark.parametrize(
    ("mean", "std", "lo", "hi"),
    [(0.14, 0.28 / 6, 0.0, 0.28), (0.4, 0.2, 0.0, 1.0), (0.25, 0.05, 0.1, 0.45)],
)
def test_percentile_fit_round_trip(mean: float, std: float, lo: float, hi: float) -> None:
    """§III-A (distance-from-LKP percentiles / t -> speed PDF): the distances a known
    bounded normal reaches at its own quantiles over t = 3600 s are fitted back to it."""
    truth = BoundedNormalSpeedPDF(mean_mps=mean, std_mps=std, lower_mps=lo, upper_mps=hi)
    pct = [10.0, 25.0, 50.0, 75.0, 90.0, 100.0]
    t = 3600.0
    dist = truth.contour_speeds(np.asarray(pct) / 100.0) * t
    fit = speed_pdf_from_distance_percentiles(pct, dist, t, lower_mps=lo)
    assert fit.upper_mps == pytest.approx(hi, rel=1e-12)  # the 100th percentile is the bound
    assert fit.lower_mps == lo
    assert fit.mean_mps == pytest.approx(mean, abs=1e-5 * hi)
    assert fit.std_mps == pytest.approx(std, rel=1e-4)
    np.testing.assert_allclose(fit.contour_speeds(LEVELS), truth.contour_speeds(LEVELS), atol=1e-6)


def test_percentile_fit_default_upper_without_100th() -> None:
    """§III-A percentile fit: without a 100th percentile the upper bound is 1.25 x the largest
    speed percentile (documented default). A truth built with exactly that bound (found by
    fixed-point iteration on upper = 1.25 x its own 75 % quantile) is recovered."""
    upper = 1.0
    for _ in range(60):
        truth = BoundedNormalSpeedPDF(mean_mps=0.5, std_mps=0.15, lower_mps=0.0, upper_mps=upper)
        upper = 1.25 * float(truth.contour_speeds([0.75])[0])
    truth = BoundedNormalSpeedPDF(mean_mps=0.5, std_mps=0.15, lower_mps=0.0, upper_mps=upper)
    pct = np.array([25.0, 50.0, 75.0])
    d = truth.contour_speeds(pct / 100.0) * 1000.0
    fit = speed_pdf_from_distance_percentiles(pct, d, 1000.0)
    assert fit.upper_mps == pytest.approx(1.25 * d[-1] / 1000.0, rel=1e-12)
    assert fit.upper_mps == pytest.approx(upper, rel=1e-9)
    assert fit.mean_mps == pytest.approx(0.5, abs=1e-5)
    assert fit.std_mps == pytest.approx(0.15, rel=1e-4)


@pytest.mark.parametrize(
    ("pct", "dist", "t", "match"),
    [
        ([25, 50], [100.0], 100.0, "same length"),
        ([50], [100.0], 100.0, "same length"),
        ([50, 120], [100.0, 200.0], 100.0, "levels"),
        ([50, 25], [100.0, 200.0], 100.0, "levels"),
        ([0, 50], [0.0, 200.0], 100.0, "levels"),
        ([25, 50], [200.0, 100.0], 100.0, "distances_m"),
        ([25, 50], [-1.0, 100.0], 100.0, "distances_m"),
        ([25, 50], [10.0, float("nan")], 100.0, "distances_m"),
        ([25, 50], [100.0, 200.0], 0.0, "elapsed_s"),
        ([25, 50], [100.0, 200.0], float("nan"), "elapsed_s"),
    ],
)
def test_percentile_fit_rejects_bad_input(
    pct: list[float], dist: list[float], t: float, match: str
) -> None:
    """§III-A percentile fit: malformed percentile tables raise ValueError naming the problem."""
    with pytest.raises(ValueError, match=match):
        speed_pdf_from_distance_percentiles(pct, dist, t)


# ----------------------------------------------------------------- Eq. (6) slope law
def test_eq6_worked_example() -> None:
    """Table I, Steps 3-4: b = -0.4292 gives gamma = atan(b) = -23.2 deg and, with Table I's
    law (+-60 deg, 0.5, 1.5), q = 1.1936."""
    gamma = math.atan(-0.4292)
    assert math.degrees(gamma) == pytest.approx(-23.2, abs=0.05)
    q = float(slope_speed_factor(gamma))
    assert q == pytest.approx(1.1936, abs=5e-5)
    # Table I Step 5: V_10%,scaled = 0.0796 x 1.1936 = 0.0950 m/s -> 28.5 m in 300 s.
    assert 0.0796 * q == pytest.approx(0.0950, abs=5e-5)
    assert 0.0796 * q * 300.0 == pytest.approx(28.5, abs=0.05)


def test_eq6_anchor_points() -> None:
    """Eq. (6) with Table I's law: q(0) = 1, q(60 deg) = 0.5, q(-60 deg) = 1.5, q(+-30 deg) =
    0.75 / 1.25, and 0 (impassable) beyond +-60 deg."""
    d = np.radians([0.0, 60.0, -60.0, 30.0, -30.0, 60.001, -60.001, 75.0, -89.0])
    q = slope_speed_factor(d)
    np.testing.assert_allclose(q, [1.0, 0.5, 1.5, 0.75, 1.25, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    assert slope_speed_factor(d.reshape(3, 3)).shape == (3, 3)


@HYP
@given(
    inc=st.floats(math.radians(5), math.radians(85)),
    dec=st.floats(math.radians(-85), math.radians(-5)),
    q_inc=st.floats(0.05, 3.0),
    q_dec=st.floats(0.05, 3.0),
    f1=st.floats(0.0, 1.0),
    f2=st.floats(0.0, 1.0),
    lam=st.floats(0.0, 1.0),
)
def test_eq6_piecewise_linear(
    inc: float, dec: float, q_inc: float, q_dec: float, f1: float, f2: float, lam: float
) -> None:
    """Eq. (6): q is linear on [gamma_max,dec, 0) and on [0, gamma_max,inc], with q(0) = 1,
    q(gamma_max,inc) = q_max,inc, q(gamma_max,dec) = q_max,dec, and 0 beyond the bounds."""
    law = SlopeSpeedLaw(
        max_incline_rad=inc, max_decline_rad=dec, q_max_incline=q_inc, q_max_decline=q_dec
    )

    def q(g: float) -> float:
        return float(slope_speed_factor(g, law))

    assert q(0.0) == pytest.approx(1.0, abs=1e-12)
    assert q(inc) == pytest.approx(q_inc, abs=1e-12)
    assert q(dec) == pytest.approx(q_dec, abs=1e-12)
    for bound in (inc, dec):
        g1, g2 = f1 * bound, f2 * bound
        mid = lam * g1 + (1.0 - lam) * g2
        assert q(mid) == pytest.approx(lam * q(g1) + (1.0 - lam) * q(g2), abs=1e-10)
        assert q(bound) > 0.0
    assert q(inc + 1e-6 + f1) == 0.0
    assert q(dec - 1e-6 - f1) == 0.0


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(max_incline_rad=0.0), "max_incline_rad"),
        (dict(max_incline_rad=math.pi / 2), "max_incline_rad"),
        (dict(max_incline_rad=float("nan")), "max_incline_rad"),
        (dict(max_decline_rad=0.0), "max_decline_rad"),
        (dict(max_decline_rad=0.3), "max_decline_rad"),
        (dict(max_decline_rad=-math.pi / 2), "max_decline_rad"),
        (dict(q_max_incline=0.0), "q_max_incline"),
        (dict(q_max_incline=float("inf")), "q_max_incline"),
        (dict(q_max_decline=-1.0), "q_max_decline"),
    ],
)
def test_slope_law_rejects_bad_fields(kwargs: dict[str, float], field: str) -> None:
    """Eq. (6) parameters: invalid bounds or end factors raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        SlopeSpeedLaw(**kwargs)


def test_slope_law_defaults_are_table_i() -> None:
    """Table I Step 4: gamma_max,inc = 60 deg, gamma_max,dec = -60 deg, q 0.5 / 1.5."""
    law = SlopeSpeedLaw()
    assert math.degrees(law.max_incline_rad) == pytest.approx(60.0)
    assert math.degrees(law.max_decline_rad) == pytest.approx(-60.0)
    assert (law.q_max_incline, law.q_max_decline) == (0.5, 1.5)
    assert CHILD_1_6.slope_law == law


# ----------------------------------------------------------------- §III-C / Eq. (8)
FIG5 = DirectionPrior(high_rad=0.0, low_rad=-math.pi, ratio=3.0)


def test_fig5_direction_factors() -> None:
    """Fig. 5 setting (alpha_hi = 0, alpha_lo = -180 deg, Q_h = 3), Eq. (8): q = 1 at 0 deg,
    1/3 at 180 deg, 2/3 at +-90 deg, linear in between (5/6 at +-45 deg, 1/2 at +-135 deg)."""
    a = np.radians([0.0, 180.0, -180.0, 90.0, -90.0, 45.0, -45.0, 135.0, -135.0, 360.0])
    np.testing.assert_allclose(
        FIG5.relative(a), [1, 1 / 3, 1 / 3, 2 / 3, 2 / 3, 5 / 6, 5 / 6, 0.5, 0.5, 1], atol=1e-12
    )
    np.testing.assert_allclose(direction_speed_factor(a, FIG5), FIG5.relative(a))
    np.testing.assert_array_equal(direction_speed_factor(a, None), np.ones_like(a))


@HYP
@given(
    hi=st.floats(-4.0, 4.0),
    gap=st.floats(0.2, 2 * math.pi - 0.2),
    ratio=st.floats(1.0, 20.0),
    alphas=st.lists(st.floats(-10.0, 10.0), min_size=1, max_size=30),
)
def test_direction_density_normalised(
    hi: float, gap: float, ratio: float, alphas: list[float]
) -> None:
    """§III-C: p(alpha) is a linear (piecewise, over the two arcs hi -> lo) density over
    directions: non-negative, integrating to 1 over the circle; q = p / p(hi) in [1/Q_h, 1]
    with q(hi) = 1 and q(lo) = 1/Q_h (Eq. (8))."""
    prior = DirectionPrior(high_rad=hi, low_rad=hi + gap, ratio=ratio)
    total, _ = integrate.quad(
        lambda a: float(prior.density(a)), hi, hi + 2 * math.pi, points=[hi + gap], limit=200
    )
    assert total == pytest.approx(1.0, abs=1e-8)
    q = prior.relative(np.asarray(alphas))
    assert np.all((q >= 1.0 / ratio - 1e-12) & (q <= 1.0 + 1e-12))
    assert float(prior.relative(hi)) == pytest.approx(1.0, abs=1e-12)
    assert float(prior.relative(hi + gap)) == pytest.approx(1.0 / ratio, abs=1e-9)
    np.testing.assert_allclose(prior.density(alphas) / prior.density(hi), q, rtol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(high_rad=0.0, low_rad=math.pi, ratio=0.5), "ratio"),
        (dict(high_rad=0.0, low_rad=2 * math.pi, ratio=3.0), "low_rad"),
        (dict(high_rad=float("nan"), low_rad=1.0, ratio=3.0), "high_rad"),
    ],
)
def test_direction_prior_rejects_bad_fields(kwargs: dict[str, float], field: str) -> None:
    """§III-C: Q_h < 1 or coinciding hi/lo directions raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        DirectionPrior(**kwargs)


def test_profile_rejects_bad_shelter_time() -> None:
    """§VI-A shelter seeking after 900 s: a negative or non-finite delay is rejected."""
    for bad in (-1.0, float("nan")):
        with pytest.raises(ValueError, match="shelter_after_s"):
            LostPersonProfile(name="x", speed_pdf=CHILD_1_6.speed_pdf, shelter_after_s=bad)


# --- the truncated normal's quantiles without scipy.stats ------------------------------------


@settings(max_examples=300, deadline=None)
@given(
    mean=st.floats(0.0, 3.0),
    std=st.floats(1e-3, 5.0),
    below=st.floats(0.0, 1.0),
    above=st.floats(0.0, 5.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_truncnorm_ppf_is_scipys_bit_for_bit(mean, std, below, above, seed):
    from wisar_env.lost_person import truncnorm_ppf

    lo, hi = mean * (1.0 - below), mean + above  # below = 0 / above = 0: the mean on a bound
    if not hi > lo:
        hi = lo + 1.0
    a, b = (lo - mean) / std, (hi - mean) / std
    q = np.concatenate([np.random.default_rng(seed).random(40), [0.0, 1.0, 1e-300, 0.5, math.nan]])
    want = stats.truncnorm(a, b, loc=mean, scale=std).ppf(q)
    got = truncnorm_ppf(q, a, b) * std + mean
    assert np.array_equal(got, want, equal_nan=True)


def test_the_speed_quantiles_import_no_scipy_stats():
    import subprocess
    import sys

    code = ("import sys; from wisar_env.lost_person import HIKER; "
            "HIKER.speed_pdf.contour_speeds(); print('scipy.stats' in sys.modules)")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"]
