"""wisar_env.lost_person: the cases mutation testing found untested (issue #13, docs/testing.md).

Validation messages must name the bad field exactly; boundary values the docstrings allow must
be accepted; closed forms: ``from_three_sigma`` puts ``mean ± 3 sigma`` on the nearer bound.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wisar_env.lost_person import (
    CHILD_1_6,
    BoundedNormalSpeedPDF,
    DirectionPrior,
    LostPersonProfile,
    SlopeSpeedLaw,
    check_levels,
    direction_speed_factor,
    speed_pdf_from_distance_percentiles,
)

NAN = math.nan
_PDF = {"mean_mps": 0.5, "std_mps": 0.1, "lower_mps": 0.0, "upper_mps": 1.0}
_PRIOR = {"high_rad": 0.0, "low_rad": math.pi, "ratio": 3.0}


@pytest.mark.parametrize("field", list(_PDF))
def test_speed_pdf_names_the_non_finite_field(field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must be finite"):
        BoundedNormalSpeedPDF(**{**_PDF, field: NAN})


@pytest.mark.parametrize(
    "field", ["max_incline_rad", "max_decline_rad", "q_max_incline", "q_max_decline"]
)
def test_slope_law_names_the_non_finite_field(field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must be finite"):
        SlopeSpeedLaw(**{field: NAN})


@pytest.mark.parametrize("field", list(_PRIOR))
def test_direction_prior_names_the_non_finite_field(field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must be finite"):
        DirectionPrior(**{**_PRIOR, field: NAN})


def test_bounds_and_factors_at_the_edge_of_validity() -> None:
    with pytest.raises(ValueError, match="upper_mps must be > lower_mps"):
        BoundedNormalSpeedPDF(mean_mps=0.3, std_mps=0.1, lower_mps=0.3, upper_mps=0.3)
    with pytest.raises(ValueError, match="q_max_decline must be > 0"):
        SlopeSpeedLaw(q_max_decline=0.0)
    # low = -high: distinct directions (their sum is 0, their difference is not)
    DirectionPrior(high_rad=1.0, low_rad=-1.0, ratio=2.0)
    with pytest.raises(ValueError, match=r"^low_rad must differ from high_rad$"):
        DirectionPrior(high_rad=1.0, low_rad=1.0 + 2.0 * math.pi, ratio=2.0)


def test_shelter_time_none_zero_and_fractional_are_valid() -> None:
    for t in (None, 0.0, 0.5):
        assert LostPersonProfile(name="p", speed_pdf=CHILD_1_6.speed_pdf, shelter_after_s=t)


@pytest.mark.parametrize(
    ("mean", "lo", "hi", "std"),
    [(0.5, 0.2, 1.0, 0.1), (0.5, 0.1, 0.8, 0.1), (0.14, 0.0, 0.28, 0.14 / 3.0)],
)
def test_from_three_sigma_uses_the_nearer_bound(
    mean: float, lo: float, hi: float, std: float
) -> None:
    pdf = BoundedNormalSpeedPDF.from_three_sigma(mean, lo, hi)
    assert (pdf.mean_mps, pdf.lower_mps, pdf.upper_mps) == (mean, lo, hi)
    assert pdf.std_mps == pytest.approx(std, rel=1e-12)


def test_one_sample_by_default() -> None:
    assert CHILD_1_6.speed_pdf.sample(np.random.default_rng(0)).shape == (1,)


def test_float64_results_from_integer_input() -> None:
    assert check_levels([1]).dtype == np.float64
    ones = direction_speed_factor([0, 1, 2], None)
    assert ones.dtype == np.float64
    np.testing.assert_array_equal(ones, [1.0, 1.0, 1.0])


def test_percentile_fit_rejects_mismatched_lengths_by_name() -> None:
    msg = "^percentiles and distances_m must be 1-D of the same length >= 2$"
    with pytest.raises(ValueError, match=msg):
        speed_pdf_from_distance_percentiles([25, 50, 75], [10.0, 20.0], 100.0)


def test_percentile_fit_accepts_zero_equal_and_sub_metre_distances() -> None:
    """Distances may be 0, repeat, differ by < 1 m; times may be < 1 s (docstring: >= 0,
    non-decreasing; > 0)."""
    pdf = speed_pdf_from_distance_percentiles([10, 25, 50, 75], [0.0, 0.0, 0.5, 2.0], 0.5)
    assert 0.0 <= pdf.mean_mps <= pdf.upper_mps


@pytest.mark.parametrize(
    ("lower", "upper"),
    [(0.25, 1.0), (0.0, 0.5)],  # a lower bound above the data / an upper one below it
)
def test_percentile_fit_keeps_the_mean_within_the_bounds(lower: float, upper: float) -> None:
    speeds = [0.1, 0.2, 0.3] if lower > 0.0 else [0.8, 0.9, 0.95]
    pdf = speed_pdf_from_distance_percentiles(
        [25, 50, 75], speeds, 1.0, lower_mps=lower, upper_mps=upper
    )
    assert lower <= pdf.mean_mps <= upper
