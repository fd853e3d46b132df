"""wisar_env.deployment: the cases mutation testing found untested (issue #13, docs/testing.md).

Every expected number is worked by hand from the rule in the docstring (Hamilton apportionment,
ties to the lower index; a curve left empty takes a robot from the curve with the largest
surplus ``count - quota`` among those holding >= 2; arc-length spacing on a closed polyline).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from wisar_env.deployment import INNER, allocate_robots, deployment_positions, search_curves


def _counts(alloc: np.ndarray, k: int) -> list[int]:
    assert alloc[-1] == INNER
    return np.bincount(alloc[:-1], minlength=k).tolist()


def test_largest_remainder_with_weights_summing_below_one() -> None:
    """3 seats on weights (0.2, 0.6): quotas 0.75, 2.25 -> floors 0, 2, the spare seat to the
    larger remainder (0.75) -> 1, 2. Weights summing to < 1 are still weights."""
    assert allocate_robots(4, [0.2, 0.6]).tolist() == [0, 1, 1, INNER]


def test_remainder_ties_go_to_the_lower_index_on_ten_curves() -> None:
    """11 seats on weights 1, 2, 1, 2, ...: quotas 11/15 and 22/15 -> floors 0 and 1, six
    spare seats: five to the 0.733 remainders, one to the first of the tied 0.467 ones."""
    assert _counts(allocate_robots(12, [1.0, 2.0] * 5), 10) == [1, 2, 1, 1, 1, 1, 1, 1, 1, 1]


@pytest.mark.parametrize(
    ("n", "d", "counts"),
    [
        # 5 seats on (0, 3, 7): quotas 0, 1.5, 3.5 -> 0, 2, 3 (tie to index 1); curve 0 is empty,
        # surpluses 0.5 (index 1) and -0.5 (index 2) -> index 1 gives its robot: 1, 1, 3.
        (6, [0.0, 3.0, 7.0], [1, 1, 3]),
        # the same distances in km-like units summing to 1: the rule is scale-free
        (6, [0.0, 0.3, 0.7], [1, 1, 3]),
        # 7 seats: quotas 0, 2.1, 4.9 -> 0, 2, 5; surpluses -0.1 and 0.1 -> index 2 gives: 1, 2, 4.
        (8, [0.0, 3.0, 7.0], [1, 2, 4]),
    ],
)
def test_an_empty_curve_takes_a_robot_from_the_largest_surplus(
    n: int, d: list[float], counts: list[int]
) -> None:
    assert _counts(allocate_robots(n, d), len(d)) == counts


def test_two_robots_keep_an_inner_robot() -> None:
    """n = 2: one robot on the outermost of ten curves, one inside ([M11] §IV-A)."""
    assert allocate_robots(2, np.linspace(1.0, 10.0, 10)).tolist() == [9, INNER]


def test_indices_are_int64() -> None:
    assert search_curves(4, 10).dtype == np.int64
    assert allocate_robots(4, [1.0, 2.0]).dtype == np.int64
    assert allocate_robots(3, np.linspace(1.0, 10.0, 10)).dtype == np.int64


_ORIGIN = SimpleNamespace(origin_m=np.array([1.0, 2.0]))
_SQUARE = np.array([[[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]])  # perimeter 16


def test_positions_at_the_corners_of_a_square() -> None:
    """Four robots on one square curve sit at arc lengths 0, 4, 8, 12: its corners."""
    for _ in range(3):  # fill freed memory with other numbers: np.empty must not leak
        np.full((5, 2), -7.0).sum()
    pos = deployment_positions(_ORIGIN, [0, 0, 0, 0, INNER], _SQUARE)  # type: ignore[arg-type]
    np.testing.assert_array_equal(pos, [[0, 0], [4, 0], [4, 4], [0, 4], [1, 2]])


def test_phase_staggers_curves_and_float_indices_are_accepted() -> None:
    """Two curves: curve 1's single robot is shifted by the phase k / K = 1/2 of its
    perimeter (arc 8 of 16 on the square scaled by 2: arc 16 of 32 -> corner (8, 8))."""
    poly = np.concatenate([_SQUARE, 2.0 * _SQUARE])
    pos = deployment_positions(_ORIGIN, np.array([0.0, 1.0, -1.0]), poly)  # type: ignore[arg-type]
    np.testing.assert_array_equal(pos, [[0, 0], [8, 8], [1, 2]])


def test_two_point_polyline_is_a_valid_curve() -> None:
    """M = 2 is allowed: the closed polyline (0,0)-(2,0)-(0,0) has perimeter 4."""
    poly = np.array([[[0.0, 0.0], [2.0, 0.0]]])
    pos = deployment_positions(_ORIGIN, [0, 0], poly)  # type: ignore[arg-type]
    np.testing.assert_array_equal(pos, [[0, 0], [2, 0]])


def test_float32_polylines_are_computed_in_float64() -> None:
    t = np.linspace(0.0, 2.0 * np.pi, 37)[:-1]
    poly32 = (np.stack([np.cos(t), np.sin(t)], axis=-1) * 123.456)[None].astype(np.float32)
    alloc = [0, 0, 0]
    a = deployment_positions(_ORIGIN, alloc, poly32)  # type: ignore[arg-type]
    b = deployment_positions(_ORIGIN, alloc, poly32.astype(np.float64))  # type: ignore[arg-type]
    np.testing.assert_array_equal(a, b)


def test_malformed_inputs_are_named() -> None:
    with pytest.raises(ValueError, match="polylines"):
        deployment_positions(_ORIGIN, [0], _SQUARE[0])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="allocation"):
        deployment_positions(_ORIGIN, [[0]], _SQUARE)  # type: ignore[arg-type]
