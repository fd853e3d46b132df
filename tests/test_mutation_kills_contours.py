"""wisar_env.contours: cases mutation testing found untested (issue #13, docs/testing.md).

Oracles: circles (the contours on flat terrain) drawn by hand as :class:`Curves`, so insideness
is ``|p - c| < r`` and the rays meet a contour at distance ``r``; the even-odd rule on a
hand-drawn U shape; density by its definition in the docstring (each band's mass split equally
over the ray sectors, uniformly over the cells of each sector-band, renormalised over the
sector-bands that hold a cell centre).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from wisar_env.contours import (
    curve_fit_error,
    density_grid,
    points_in_contours,
    points_in_union,
    resample_curves,
)
from wisar_env.prediction import Curves


def circles(
    origin: tuple[float, float], radii: list[float], n_rays: int = 16, offset: float = 0.1
) -> Curves:
    """Curves whose K contours are circles of the given radii (control points on them)."""
    ang = offset + 2.0 * np.pi * np.arange(n_rays) / n_rays
    r = np.asarray(radii, dtype=float)
    u = np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # (N, 2)
    pts = np.asarray(origin, dtype=float) + u[:, None, :] * r[None, :, None]
    k = r.size
    return Curves(
        origin_m=np.asarray(origin, dtype=float),
        origin_time_s=0.0,
        time_s=1.0,
        ray_angles_rad=ang,
        levels=np.linspace(1.0 / k, 1.0, k),
        arc_m=np.broadcast_to(r, (n_rays, k)).copy(),
        stopped=np.zeros((n_rays, k), dtype=bool),
        iterations=np.zeros((n_rays, k), dtype=np.int64),
        points_m=pts,
    )


@pytest.mark.parametrize("radius", [0.5, 40.0])
def test_fit_error_of_a_circle_against_itself_away_from_the_origin(radius: float) -> None:
    """A 360-ray circle of radius 0.5 m or 40 m at (300, -200) against itself: every
    reference ray meets the spline at the radius, so the error is ~0 (spline sag only)."""
    ref = circles((300.0, -200.0), [radius], n_rays=360, offset=0.0)
    err = curve_fit_error(ref, ref)
    assert err.shape == (1,)
    assert err[0] < 1e-6 * 360 * radius


def test_union_uses_the_requested_polyline_resolution() -> None:
    """An 8-sample polyline of a circle is an octagon-like polygon: a point at 0.95 r midway
    between two samples lies outside it (the chord is at r cos(22.5 deg) = 0.924 r) but inside
    the 64-sample polyline."""
    c = circles((0.0, 0.0), [10.0], n_rays=16, offset=0.0)
    p = 9.5 * np.array([math.cos(math.pi / 8), math.sin(math.pi / 8)])
    assert not points_in_union([c], p, n_samples=8)[0]
    assert points_in_union([c], p, n_samples=64)[0]


def test_even_odd_rule_with_three_and_four_crossings() -> None:
    """U shape opening upwards: from (0.5, 2) the ray to +x crosses x = 1, 2, 3 (inside);
    from (-0.5, 2) it crosses x = 0, 1, 2, 3 (outside); from (1.5, 2), x = 2, 3 (the gap)."""
    u = [(0, 0), (3, 0), (3, 3), (2, 3), (2, 1), (1, 1), (1, 3), (0, 3)]
    got = points_in_contours(np.array([u], dtype=float), [[0.5, 2.0], [-0.5, 2.0], [1.5, 2.0]])
    assert got[:, 0].tolist() == [True, False, False]


def test_resample_survives_an_angle_that_wraps_to_n() -> None:
    """Ray 0 at 1e-17 rad: the spline parameter of absolute angle 0 is -1e-17 knots, which
    np.mod rounds to exactly N; the knot index must still be in range."""
    c = circles((0.0, 0.0), [5.0], n_rays=16, offset=1e-17)
    pts = resample_curves(c, 16)
    np.testing.assert_allclose(np.hypot(pts[..., 0], pts[..., 1]), 5.0, rtol=1e-12)


def _expected_density(c: Curves, shape, cell: float, origin) -> np.ndarray:
    rows, cols = shape
    xs = origin[0] + cell * np.arange(cols)
    ys = origin[1] + cell * np.arange(rows)
    dx = xs[None, :] - c.origin_m[0]
    dy = ys[:, None] - c.origin_m[1]
    dist = np.hypot(dx, dy)
    radii = c.arc_m[0]
    k, n = radii.size, c.n_rays
    assert np.abs(dist[..., None] - radii).min() > 0.05  # no centre near a contour (sag < 3e-3)
    band = (dist[..., None] >= radii).sum(axis=-1)  # first containing circle (k: none)
    rel = (np.arctan2(dy, dx) - c.ray_angles_rad[0]) % (2 * np.pi)
    sector = np.minimum((rel / (2 * np.pi / n)).astype(int), n - 1)
    width = 2 * np.pi / n
    assert np.abs(rel / width - np.rint(rel / width)).min() > 1e-6  # no centre on a ray
    mass_band = np.diff(np.concatenate([[0.0], c.levels])) / n
    out = np.zeros(shape)
    held = 0.0
    for s in range(n):
        for j in range(k):
            cells = (sector == s) & (band == j)
            if cells.any():
                out[cells] = mass_band[j] / cells.sum()
                held += mass_band[j]
    return out / held


@pytest.mark.parametrize(
    ("centre", "grid_origin"),
    [
        ((13.3, 8.9), (0.0, 0.0)),  # inside the grid, off its symmetry axes
        ((1.3, 8.9), (0.0, 0.0)),  # the outer circle runs off the left edge
        ((37.7, 8.9), (0.0, 0.0)),  # ... off the right edge
    ],
)
def test_density_grid_by_its_definition(centre, grid_origin) -> None:
    """Two circles (r = 3.05 and 6.85 m, levels 0.5 and 1), 16 sectors, 1 m cells, 40 x 18:
    the inner disc has few cells, so some sector-bands are empty and the rest renormalise."""
    c = circles(centre, [3.05, 6.85])
    shape, cell = (18, 40), 1.0
    got = density_grid(c, shape, cell, grid_origin, n_samples=256)
    want = _expected_density(c, shape, cell, grid_origin)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)
    assert got.sum() == pytest.approx(1.0)


def test_density_fill_with_the_centre_on_a_row_of_cells() -> None:
    """Centre on a row of cell centres and ray 0 at angle 0: polyline vertices lie exactly on
    that scanline; the even-odd fill must still hold exactly the cells inside the circle."""
    c = circles((10.0, 6.0), [4.5], n_rays=16, offset=0.0)
    got = density_grid(c, (13, 21), 1.0, (0.0, 0.0), n_samples=64)
    xs, ys = np.meshgrid(np.arange(21.0), np.arange(13.0))
    inside = np.hypot(xs - 10.0, ys - 6.0) < 4.5
    np.testing.assert_array_equal(got > 0.0, inside)


def test_pairwise_sum_adds_as_numpy() -> None:
    """The density kernel's total is numpy's pairwise sum, bit for bit: runs of 0 to 600
    terms (the plain loop, the 8 accumulators, the halving) and 5000, from any offset, of
    values spread over 12 decades (where the order of the additions shows)."""
    from wisar_env.pairwise import pairwise_sum

    rng = np.random.default_rng(3)
    for n in [*range(601), 1000, 5000]:
        lo = int(rng.integers(0, 4))
        a = rng.random(lo + n) * 10.0 ** rng.integers(-6, 6, lo + n)
        assert pairwise_sum(a, lo, n) == a[lo:].sum()


def test_density_grid_of_many_contours_and_of_none_inside() -> None:
    """16 rays x 10 circles (160 sector-bands: a total over more than 128 masses) by the
    definition; a circle between cell centres (the window holds no centre inside: all zero)
    and curves off the grid (an empty window: all zero)."""
    radii = [0.828, 1.222, 1.642, 1.813, 2.386, 2.774, 3.049, 3.24, 3.618, 4.037]  # > 0.06 m
    c = circles((20.3, 14.9), radii)  # from every cell centre
    got = density_grid(c, (30, 42), 1.0, (0.0, 0.0), n_samples=256)
    np.testing.assert_allclose(got, _expected_density(c, (30, 42), 1.0, (0.0, 0.0)),
                               rtol=1e-12, atol=1e-15)  # fmt: skip
    assert got.sum() == pytest.approx(1.0)
    tiny = density_grid(circles((10.5, 6.5), [0.3]), (13, 21), 1.0, (0.0, 0.0))
    assert tiny.shape == (13, 21) and not tiny.any()
    far = density_grid(c, (13, 21), 1.0, (500.0, 0.0))
    assert far.shape == (13, 21) and not far.any()


def test_the_rows_a_polyline_spans_and_a_nan_spans_all() -> None:
    """The fill skips a contour on the rows outside its y-range (no edge straddles them), so
    the range must be exact; a polyline holding a NaN is never skipped."""
    from wisar_env.contours import _y_ranges

    poly = np.array(
        [[[0.0, -2.0], [1.0, 3.5], [2.0, 0.25]], [[0.0, 1.0], [5.0, np.nan], [1.0, 9.0]]]
    )
    lo, hi = _y_ranges(poly)
    np.testing.assert_array_equal(lo, [-2.0, -np.inf])
    np.testing.assert_array_equal(hi, [3.5, np.inf])
