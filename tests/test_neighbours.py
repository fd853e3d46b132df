"""The neighbour grid (wisar_env.core.neighbours) against the brute force: exactly the k
nearest by (distance, index), whatever the points (ties, duplicates, one point, clusters,
spreads over many orders of magnitude)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wisar_env.core.neighbours import bucket, nearest


def brute(xs: np.ndarray, ys: np.ndarray, i: int, k: int) -> list[int]:
    d = [math.inf if j == i else math.sqrt((xs[j] - xs[i]) ** 2 + (ys[j] - ys[i]) ** 2)
         for j in range(len(xs))]  # fmt: skip
    return sorted((j for j in range(len(xs)) if j != i), key=lambda j: (d[j], j))[:k]


def grid(xs: np.ndarray, ys: np.ndarray, k: int) -> list[list[int]]:
    n = len(xs)
    order, start, cell = (np.empty(n, np.int64), np.empty(n + 2, np.int64),
                          np.empty(n, np.int64))  # fmt: skip
    x0, y0, h, g = bucket(xs, ys, order, start, cell)
    assert sorted(order.tolist()) == list(range(n)) and start[g * g] == n
    best_d, best_j = np.empty(k), np.empty(k, np.int64)
    out = []
    for i in range(n):
        got = nearest(xs, ys, i, order, start, x0, y0, h, g, best_d, best_j)
        assert got == min(k, n - 1)
        assert np.all(np.diff(best_d[:got]) >= 0)  # nearest first
        out.append(best_j[:got].tolist())
    return out


coords = st.one_of(
    st.integers(-3, 3).map(float),  # a lattice: many ties and duplicates
    st.floats(-1e6, 1e6, allow_nan=False),
    st.floats(-1e-3, 1e-3, allow_nan=False),
)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=80), st.integers(1, 12))
def test_the_grid_finds_what_the_brute_force_finds(
    points: list[tuple[float, float]], k: int
) -> None:
    xs = np.array([p[0] for p in points], dtype=np.float64)
    ys = np.array([p[1] for p in points], dtype=np.float64)
    assert grid(xs, ys, k) == [brute(xs, ys, i, k) for i in range(len(xs))]


@pytest.mark.parametrize("n", [2, 19, 200, 1000])
def test_many_robots_over_a_map(n: int) -> None:
    rng = np.random.default_rng(n)
    xs, ys = rng.uniform(-2e3, 2e3, n), rng.normal(0.0, 300.0, n)
    xs[: n // 4] = np.round(xs[: n // 4] / 50.0) * 50.0  # some on a line, some together
    ys[: n // 8] = ys[0]
    got = grid(xs, ys, 8)
    for i in rng.choice(n, size=min(n, 60), replace=False):
        assert got[i] == brute(xs, ys, int(i), 8)


def test_no_neighbour_asked_for() -> None:
    xs = ys = np.zeros(3)
    order, start, cell = np.empty(3, np.int64), np.empty(5, np.int64), np.empty(3, np.int64)
    x0, y0, h, g = bucket(xs, ys, order, start, cell)
    assert (x0, y0, h, g) == (0.0, 0.0, 1.0, 1)
    assert nearest(xs, ys, 0, order, start, x0, y0, h, g, np.empty(0), np.empty(0, np.int64)) == 0
