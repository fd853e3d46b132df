"""Tests for wisar_env.deployment: allocation to the curves and positions on them."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from wisar_env.deployment import INNER, allocate_robots, deployment_positions, search_curves
from wisar_env.lost_person import CHILD_1_6
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig, contour_polylines
from wisar_env.terrain import HeightMap

TABLE_III = (0.08, 0.10, 0.11, 0.13, 0.14, 0.15, 0.16, 0.18, 0.20, 0.28)


def test_table_iii_allocation() -> None:
    """§VI-A of [M11]: 18 robots on the curves by proportional distance + 1 inside the 10 %
    curve. The paper prints 1-1-1-2-2-2-2-2-3 (nine numbers, 16 robots), a typo; largest
    remainder over the ten Table III distances gives 1-1-1-2-2-2-2-2-2-3."""
    alloc = allocate_robots(19, np.asarray(TABLE_III) * 1800.0)
    assert alloc[-1] == INNER and (alloc == INNER).sum() == 1
    counts = np.bincount(alloc[alloc >= 0], minlength=10)
    assert counts.tolist() == [1, 1, 1, 2, 2, 2, 2, 2, 2, 3]
    assert (np.diff(alloc[:-1]) >= 0).all()


@given(
    n=st.integers(1, 60),
    d=st.lists(st.floats(0.0, 1e4, allow_nan=False), min_size=1, max_size=12),
)
@example(n=4, d=[1.0, 2.0, 3.0, 4.0])  # n = K: three of the four curves
@example(n=5, d=[1.0, 2.0, 3.0, 4.0])  # n = K + 1: every curve, one robot each
@example(n=5, d=[0.0, 0.0, 0.0, 9.0])  # n = K + 1 with three empty quotas
@example(n=4, d=[1.0, 1.0])  # a tie of remainders
@example(n=7, d=[0.0, 0.0, 4.0, 6.0])  # two empty curves filled by donors
@example(n=1, d=[3.0])
def test_allocation_invariants(n: int, d: list[float]) -> None:
    alloc = allocate_robots(n, d)
    k = len(d)
    assert alloc.shape == (n,)
    assert (alloc == INNER).sum() == int(n >= 2)
    on = alloc[alloc >= 0]
    assert on.size == (n - 1 if n >= 2 else 1)
    assert (on < k).all() and (np.diff(on) >= 0).all()
    staffed = np.unique(on)
    np.testing.assert_array_equal(staffed, search_curves(n, k))
    assert staffed[-1] == k - 1  # the outermost curve is always searched


# Hand-computed: which of ten curves (10 ... 100 %) a team of n searches ([M11] §IV-A: the
# number of curves follows the team size, one inner robot, every searched curve staffed):
# the j-th of n_c = n - 1 searched curves is the lowest level >= j / n_c.
_SEARCHED = {
    2: [9],
    3: [4, 9],
    4: [3, 6, 9],
    5: [2, 4, 7, 9],
    6: [1, 3, 5, 7, 9],
    7: [1, 3, 4, 6, 8, 9],
    10: [1, 2, 3, 4, 5, 6, 7, 8, 9],
    11: list(range(10)),
}


@pytest.mark.parametrize("n", range(3, 20))
def test_every_searched_curve_staffed(n: int) -> None:
    """Regression: v0.1 put n <= 10 robots on the outer curves only (six robots on 50-100 %)
    and kept no inner robot. Now each team of 3 ... 19 robots has its inner robot and a robot
    on every curve it searches: n - 1 curves evenly spread up to 100 % while n - 1 < 10, all
    ten from n = 11 on."""
    alloc = allocate_robots(n, np.asarray(TABLE_III) * 1800.0)
    assert alloc[-1] == INNER and (alloc == INNER).sum() == 1
    staffed = sorted(set(alloc[:-1].tolist()))
    expected = _SEARCHED.get(n, list(range(10)) if n >= 11 else None)
    if expected is not None:
        assert staffed == expected
    assert len(staffed) == min(n - 1, 10)
    assert staffed[-1] == 9


# Hand-computed allocations ([M11] §IV-A rule in the module docstring): n robots, distances d;
# the n - 1 curve robots' quotas q = (n - 1) d / sum(d), floors, the leftover seats to the
# largest remainders (a tie: the inner curve), then each empty curve (innermost first) takes
# a robot from the curve with the largest count - quota among those holding two or more.
_ALLOCATIONS = [
    # n < K + 1: n - 1 curves at levels j / (n - 1), one robot each, plus the inner robot
    (1, [1.0, 2.0, 3.0, 4.0], [3]),
    (2, [1.0, 2.0, 3.0, 4.0], [3, -1]),
    (3, [1.0, 2.0, 3.0, 4.0], [1, 3, -1]),  # levels 1/2, 1: curves 50 %, 100 %
    (4, [1.0, 2.0, 3.0, 4.0], [1, 2, 3, -1]),  # n = K: levels 1/3, 2/3, 1: 50, 75, 100 %
    # n = K + 1: one robot per curve, whatever the distances
    (5, [1.0, 2.0, 3.0, 4.0], [0, 1, 2, 3, -1]),
    (4, [1.0, 1.0, 10.0], [0, 1, 2, -1]),  # q = .25 .25 2.5 -> 0 0 3 -> donor 2 twice
    # ties of remainders go to the inner curve
    (4, [1.0, 1.0], [0, 0, 1, -1]),  # q = 1.5 1.5
    (6, [1.0, 1.0, 1.0], [0, 0, 1, 1, 2, -1]),  # q = 5/3 each: leftover 2 -> curves 0, 1
    (7, [1.0, 1.0, 2.0], [0, 0, 1, 2, 2, 2, -1]),  # q = 1.5 1.5 3 -> 1 1 3 + curve 0
    # largest remainder: q = 3.5 1.75 1.75 -> 3 1 1, the two leftovers to curves 1 and 2
    (8, [2.0, 1.0, 1.0], [0, 0, 0, 1, 1, 2, 2, -1]),
    (7, [1.0, 3.0, 4.0], [0, 1, 1, 2, 2, 2, -1]),  # q = .75 2.25 3 -> 0 2 3 + curve 0
    # donors: the largest surplus count - quota, not the largest count
    (6, [0.1, 3.0, 6.9], [0, 1, 2, 2, 2, -1]),  # q = .05 1.5 3.45 -> 0 2 3 -> curve 1 gives
    (7, [0.0, 0.0, 4.0, 6.0], [0, 1, 2, 3, 3, 3, -1]),  # q = 0 0 2.4 3.6 -> 0 0 2 4 -> 3, 2 give
    (6, [0.0, 5.0, 0.0], [0, 1, 1, 1, 2, -1]),  # q = 0 5 0 -> 0 5 0 -> curve 1 gives twice
    (5, [0.0, 5.0, 5.0], [0, 1, 2, 2, -1]),  # q = 0 2 2: a tie of surplus, the inner donor
    # all-zero distances share equally
    (7, [0.0, 0.0, 0.0], [0, 0, 1, 1, 2, 2, -1]),
]


@pytest.mark.parametrize(("n", "d", "expected"), _ALLOCATIONS)
def test_allocation_by_hand(n: int, d: list[float], expected: list[int]) -> None:
    assert allocate_robots(n, d).tolist() == expected


def test_single_robot_searches_the_outer_curve() -> None:
    assert allocate_robots(1, TABLE_III).tolist() == [9]


def test_equal_distances_share_equally_and_zero_distances() -> None:
    assert np.bincount(allocate_robots(13, [5.0] * 4)[:-1]).tolist() == [3, 3, 3, 3]
    assert np.bincount(allocate_robots(9, [0.0] * 4)[:-1]).tolist() == [2, 2, 2, 2]


@pytest.mark.parametrize("bad", [0, -3, 2.0, True])
def test_allocation_rejects_bad_count(bad: object) -> None:
    with pytest.raises(ValueError, match="n_robots"):
        allocate_robots(bad, TABLE_III)  # type: ignore[arg-type]


def test_allocation_rejects_bad_distances() -> None:
    for d in ([], [1.0, -2.0], [np.nan], [[1.0]]):
        with pytest.raises(ValueError, match="contour_distances_m"):
            allocate_robots(5, d)


def test_positions_on_circular_curves() -> None:
    """Flat map: the curves are circles; robots sit on their curve, evenly spread by arc."""
    hm = HeightMap.flat((65, 97), 20.0)
    model = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=16, ray_offset_rad=0.3)
    )
    curves = model.build((10.0, -20.0), 1800.0)
    poly = contour_polylines(curves, 256)
    alloc = allocate_robots(19, curves.arc_m.mean(axis=0))
    pos = deployment_positions(curves, alloc, poly)
    r = np.hypot(*(pos - curves.origin_m).T)
    radii = curves.arc_m.mean(axis=0)
    inner = alloc == INNER
    np.testing.assert_allclose(pos[inner], curves.origin_m[None])
    np.testing.assert_allclose(r[~inner], radii[alloc[~inner]], rtol=2e-3)
    k = 9  # the outermost curve holds 3 robots: 120 deg apart
    ang = np.sort(np.arctan2(*(pos[alloc == k] - curves.origin_m).T[::-1]))
    gaps = np.diff(np.append(ang, ang[0] + 2 * np.pi))
    np.testing.assert_allclose(gaps, 2 * np.pi / 3, atol=1e-2)


def test_positions_reject_bad_allocation() -> None:
    hm = HeightMap.flat((9, 9), 10.0)
    curves = IsoprobabilityModel.from_profile(hm, CHILD_1_6).build(
        (0.0, 0.0), 100.0, rng=np.random.default_rng(0)
    )
    poly = contour_polylines(curves, 32)
    with pytest.raises(ValueError, match="allocation"):
        deployment_positions(curves, [0, 10], poly)
    with pytest.raises(ValueError, match="polylines"):
        deployment_positions(curves, [0], poly[:, :1])
