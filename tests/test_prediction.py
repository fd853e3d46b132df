"""Tests for wisar_env.prediction: isoprobability curves ([M11] §III, §V-A, Tables I and III).

[M11] = Macwan, Nejat & Benhabib, IEEE Trans. SMC-B 41(3), 2011. Grids are non-square
(rows != cols) wherever a grid is involved, so swapped axes fail.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace
from functools import lru_cache

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy import stats

from wisar_env.lost_person import CHILD_1_6, DirectionPrior
from wisar_env.prediction import (
    Curves,
    IsoprobabilityModel,
    PredictionConfig,
    contour_polylines,
    curve_fit_error,
    density_grid,
    location_moments,
    points_in_contours,
    points_in_union,
    rays_for_error,
    resample_curves,
    wrap_rays,
)
from wisar_env.terrain import HeightMap, Obstacles

HYP = settings(deadline=None, derandomize=True, max_examples=30)
LEVELS = np.round(0.1 * np.arange(1, 11), 10)
V_CHILD = CHILD_1_6.speed_pdf.contour_speeds(LEVELS)  # Table III speeds, m/s
V_MAX = CHILD_1_6.speed_pdf.max_speed_mps

#: Table I of [M11]: 3000 m x 3000 m on a 513 x 513 grid, 36 rays 10 deg apart, t = 300 s.
TABLE_I_CELL = 3000.0 / 513
TABLE_I_B = -0.4292
TABLE_I_HEIGHTS = np.array([105.1, 100.4, 106.7, 97.3, 94.1])
#: Contour speeds with Table I's V_10% = 0.0796 m/s (the rest from Table III).
TABLE_I_SPEEDS = np.array([0.0796, 0.10, 0.11, 0.13, 0.14, 0.15, 0.16, 0.18, 0.20, 0.28])

#: Rugged procedural terrain: 129 rows x 161 cols, cell 3000/128 m (3000 m x 3750 m).
RUGGED_SHAPE = (129, 161)
RUGGED_CELL = 3000.0 / 128


def q_eq6(gamma_rad: float) -> float:
    """Independent scalar Eq. (6) with Table I's law (+-60 deg, 0.5, 1.5); 0 if impassable."""
    g = math.degrees(gamma_rad)
    if g > 60.0 or g < -60.0:
        return 0.0
    return 1.0 - 0.5 * g / 60.0 if g >= 0.0 else 1.0 + 0.5 * (-g) / 60.0


def unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


@lru_cache(maxsize=8)
def rugged(seed: int) -> HeightMap:
    # Rolling hills (roughness 3): the claims below were measured on this terrain.
    return HeightMap.generate(
        np.random.default_rng(seed),
        shape=RUGGED_SHAPE,
        cell_size_m=RUGGED_CELL,
        relief_m=250.0,
        roughness=3.0,
    )


def flat_model(
    n_rays: int = 16,
    offset: float | None = 0.3,
    *,
    shape: tuple[int, int] = (41, 57),
    cell: float = 50.0,
    **kwargs: object,
) -> IsoprobabilityModel:
    cfg = PredictionConfig(n_rays=n_rays, ray_offset_rad=offset)
    return IsoprobabilityModel.from_profile(HeightMap.flat(shape, cell), CHILD_1_6, cfg, **kwargs)


def shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def spline_bound(n_rays: int) -> float:
    """Relative radial error bound of a periodic cubic spline through ``n_rays`` equally spaced
    points of a circle, parametrised by angle: each coordinate (R cos, R sin) is interpolated
    with error <= 5/384 h^4 max|f''''| = 5/384 h^4 R (h = 2 pi / n), so the point is within
    sqrt(2) times that of the circle. 16 rays: 4.4e-4."""
    h = 2.0 * math.pi / n_rays
    return math.sqrt(2.0) * 5.0 / 384.0 * h**4


# ================================================================= Table I (§III-B.1)
def table_i_model(heightmap: HeightMap, **cfg: object) -> IsoprobabilityModel:
    config = PredictionConfig(n_rays=36, ray_offset_rad=0.0, **cfg)
    return IsoprobabilityModel.from_profile(
        heightmap, CHILD_1_6, config, contour_speeds_mps=TABLE_I_SPEEDS
    )


def table_i_plane() -> HeightMap:
    """513 x 513 plane over 3000 m whose slope along the 40 deg ray is b = -0.4292."""
    a = math.radians(40.0)
    return HeightMap.plane(
        (TABLE_I_B * math.cos(a), TABLE_I_B * math.sin(a)), (513, 513), TABLE_I_CELL
    )


def test_table_i_step1_first_estimate() -> None:
    """Table I Step 1: d_k,est = V_10% t = 0.0796 x 300 = 23.9 m on the 40 deg ray, at
    (18.3, 15.3) m. On flat terrain the first estimate is accepted unchanged."""
    m = table_i_model(HeightMap.flat((513, 513), TABLE_I_CELL))
    c = m.build((0.0, 0.0), 300.0)
    assert math.degrees(c.ray_angles_rad[4]) == pytest.approx(40.0)
    assert c.arc_m[4, 0] == pytest.approx(0.0796 * 300.0, rel=1e-12)
    assert c.arc_m[4, 0] == pytest.approx(23.9, abs=0.05)
    np.testing.assert_allclose(c.points_m[4, 0], [18.3, 15.3], atol=0.05)
    assert c.iterations[4, 0] == 1


def test_table_i_worked_example_on_plane() -> None:
    """Table I and the second iteration (§III-B.1): on a plane with b = -0.4292 along the
    40 deg ray, the 10 % control point at t = 300 s goes 23.9 m -> 28.5 m at P = (21.8, 18.3) m
    and settles on iteration 2. On a plane every ray's slope is exact, so every control point is
    V_k q(atan(b_ray)) t with b_ray = -0.4292 cos(alpha - 40 deg)."""
    m = table_i_model(table_i_plane())
    c = m.build((0.0, 0.0), 300.0)
    assert c.arc_m[4, 0] == pytest.approx(28.5, abs=0.05)
    np.testing.assert_allclose(c.points_m[4, 0], [21.8, 18.3], atol=0.05)
    assert c.iterations[4, 0] == 2
    assert not c.stopped.any()
    b_ray = TABLE_I_B * np.cos(c.ray_angles_rad - math.radians(40.0))
    q = np.array([q_eq6(math.atan(b)) for b in b_ray])
    np.testing.assert_allclose(c.arc_m, q[:, None] * TABLE_I_SPEEDS[None, :] * 300.0, rtol=1e-9)
    assert q[4] == pytest.approx(1.1936, abs=5e-5)


def test_table_i_step6_change_threshold() -> None:
    """Table I Step 6 / Eq. (7): iteration 1 moves the point by 19.2 % (paper, from the rounded
    23.9 -> 28.5; exactly 19.36 %); with Delta d_max = 1 % another iteration is needed, with
    Delta d_max = 20 % the first update 28.5 m is accepted after one iteration."""
    one = table_i_model(table_i_plane(), max_change_pct=20.0).build((0.0, 0.0), 300.0)
    assert one.iterations[4, 0] == 1
    d0, d1 = 0.0796 * 300.0, float(one.arc_m[4, 0])
    assert d1 == pytest.approx(28.5, abs=0.05)
    assert 100.0 * abs(d1 - d0) / d0 == pytest.approx(19.2, abs=0.2)
    two = table_i_model(table_i_plane(), max_change_pct=19.0).build((0.0, 0.0), 300.0)
    assert two.iterations[4, 0] == 2
    capped = table_i_model(table_i_plane(), max_iterations=1).build((0.0, 0.0), 300.0)
    assert capped.iterations.max() == 1
    assert capped.arc_m[4, 0] == pytest.approx(d1, rel=1e-12)


def test_table_i_height_samples_give_b() -> None:
    """Table I Steps 2-3, Eq. (5): the five sampled heights {105.1, 100.4, 106.7, 97.3, 94.1} m
    taken one cell (3000/513 m) apart give the least-squares slope b = -0.4292, gamma =
    -23.2 deg: the paper samples heights at the cell size."""
    r = np.arange(5) * TABLE_I_CELL
    b, _ = np.polyfit(r, TABLE_I_HEIGHTS, 1)
    assert b == pytest.approx(TABLE_I_B, abs=5e-5)
    assert math.degrees(math.atan(b)) == pytest.approx(-23.2, abs=0.05)
    b_1m, _ = np.polyfit(np.arange(5) * 1.0, TABLE_I_HEIGHTS, 1)  # other spacings do not
    assert abs(b_1m - TABLE_I_B) > 1.0


def test_table_i_with_the_papers_heights() -> None:
    """Table I end to end: a 513 x 513 height map whose bilinear surface takes the paper's five
    heights at 0, 1, ..., 4 cells along the 40 deg ray (minimum-norm correction of a 100 m
    base) gives b = -0.4292, so the 10 % point is 28.5 m at (21.8, 18.3) m after 2 iterations;
    the second iteration samples the same five heights (floor(28.5 / 5.85) = 4 intervals)."""
    n = 513
    u = unit(math.radians(40.0))
    pts = np.arange(5)[:, None] * TABLE_I_CELL * u
    ox, oy = HeightMap.flat((n, n), TABLE_I_CELL).origin_m
    nodes: dict[tuple[int, int], int] = {}
    rows: list[tuple[int, int, float]] = []
    for p, (x, y) in enumerate(pts):
        fx, fy = (x - ox) / TABLE_I_CELL, (y - oy) / TABLE_I_CELL
        c0, r0 = math.floor(fx), math.floor(fy)
        tx, ty = fx - c0, fy - r0
        for rr, cc, w in (
            (r0, c0, (1 - tx) * (1 - ty)),
            (r0, c0 + 1, tx * (1 - ty)),
            (r0 + 1, c0, (1 - tx) * ty),
            (r0 + 1, c0 + 1, tx * ty),
        ):
            rows.append((p, nodes.setdefault((rr, cc), len(nodes)), w))
    a = np.zeros((5, len(nodes)))
    for p, j, w in rows:
        a[p, j] += w
    corr, *_ = np.linalg.lstsq(a, TABLE_I_HEIGHTS - 100.0, rcond=None)
    h = np.full((n, n), 100.0)
    for (rr, cc), j in nodes.items():
        h[rr, cc] += corr[j]
    hm = HeightMap.from_array(h, TABLE_I_CELL)
    np.testing.assert_allclose(hm.sample(pts), TABLE_I_HEIGHTS, atol=1e-9)
    c = table_i_model(hm).build((0.0, 0.0), 300.0)
    assert c.arc_m[4, 0] == pytest.approx(28.5, abs=0.05)
    np.testing.assert_allclose(c.points_m[4, 0], [21.8, 18.3], atol=0.05)
    assert c.iterations[4, 0] == 2


def test_impassable_slope_holds_point_at_estimate() -> None:
    """Eq. (6) / Step 4: beyond +-60 deg the terrain is impassable; the iteration stops and the
    control point stays at its current estimate P_k,est (the nominal V_k t on iteration 1). The
    stop ends with that update: a later propagation starts from there afresh (on this uniform
    plane it meets the same slope, so it stops at the new estimate again). Plane dh/dx = 2.5
    (68 deg) on a 61 x 83 grid: rays at 0, 45 deg (60.5 deg slope) and 180 deg stop; 90 deg
    (flat) and 60 deg (51.3 deg) move."""
    hm = HeightMap.plane((2.5, 0.0), (61, 83), 10.0)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=24, ray_offset_rad=0.0)
    )
    c = m.build((0.0, 0.0), 300.0)
    deg = np.round(np.degrees(c.ray_angles_rad)).astype(int)
    i0, i45, i60, i90, i180 = (int(np.flatnonzero(deg == d)[0]) for d in (0, 45, 60, 90, 180))
    for i in (i0, i45, i180):
        assert c.stopped[i].all()
        np.testing.assert_allclose(c.arc_m[i], V_CHILD * 300.0, rtol=1e-12)
        assert (c.iterations[i] == 1).all()
    assert not c.stopped[[i60, i90]].any()
    np.testing.assert_allclose(c.arc_m[i90], V_CHILD * 300.0, rtol=1e-12)
    q60 = q_eq6(math.atan(2.5 * math.cos(math.radians(60.0))))
    np.testing.assert_allclose(c.arc_m[i60], q60 * V_CHILD * 300.0, rtol=1e-9)
    later = m.propagate(c, 600.0)
    for i in (i0, i45, i180):
        np.testing.assert_allclose(later.arc_m[i], c.arc_m[i] + V_CHILD * 300.0, rtol=1e-12)
    assert later.stopped[c.stopped].all()
    np.testing.assert_allclose(later.arc_m[i90], V_CHILD * 600.0, rtol=1e-12)


def test_stopped_points_move_again() -> None:
    """Step 4 of [M11] ends one update's iteration at an impassable slope, not the point's
    motion. On rugged terrain (1000 m relief, roughness 2.2, seed 0; 40 rays) propagated every
    300 s from 1800 s to 9000 s, holding stopped points for good froze 396 of 400 points and
    left the 50 % curve at a mean radius of 413 m where a fresh build at 9000 s gives 1225 m.
    Propagation must track the fresh build (it averages slopes per period, so not exactly)."""
    hm = HeightMap.generate(np.random.default_rng(0), relief_m=1000.0, roughness=2.2)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=40, ray_offset_rad=0.0)
    )
    c = m.build((0.0, 0.0), 1800.0)
    ever = c.stopped.copy()
    for t in range(2100, 9001, 300):
        c = m.propagate(c, float(t))
        ever |= c.stopped
    fresh = m.build((0.0, 0.0), 9000.0)
    assert ever.mean() > 0.5  # the terrain does stop most points at some update
    assert c.stopped.mean() < 0.5  # ... but they are not held there
    np.testing.assert_allclose(c.arc_m[:, 4].mean(), fresh.arc_m[:, 4].mean(), rtol=0.05)


# ================================================================= flat terrain, Eqs. (1)-(4)
def test_flat_build_is_circles() -> None:
    """Fig. 2(b) / Eqs. (1)-(2): on flat terrain every ray carries the same PDF, so the control
    points lie on circles of radius V_k t about the LKP (r = r0 + V_k t from the map origin)."""
    lkp = np.array([120.0, -80.0])
    m = flat_model(16, 0.3)
    c = m.build(lkp, 1200.0)
    np.testing.assert_allclose(c.arc_m, np.broadcast_to(V_CHILD * 1200.0, (16, 10)), rtol=1e-12)
    r = np.linalg.norm(c.points_m - lkp, axis=-1)
    np.testing.assert_allclose(r, c.arc_m, rtol=1e-12)
    ang = np.arctan2(c.points_m[..., 1] - lkp[1], c.points_m[..., 0] - lkp[0])
    np.testing.assert_allclose(np.cos(ang - c.ray_angles_rad[:, None]), 1.0, atol=1e-12)
    assert (c.iterations == 1).all() and not c.stopped.any()
    assert (c.n_rays, c.n_contours, c.elapsed_s) == (16, 10, 1200.0)


def test_flat_propagate_equals_build() -> None:
    """Eqs. (3)-(4): propagating the curves built at t to t + Delta t gives the curves built at
    t + Delta t, radii V_k (t + Delta t) (flat terrain; two steps, one of zero length)."""
    m = flat_model(12, 0.1)
    lkp = (30.0, 40.0)
    c1 = m.build(lkp, 600.0)
    c2 = m.propagate(m.propagate(c1, 900.0), 900.0)
    c2b = m.propagate(c2, 1500.0)
    ref = m.build(lkp, 1500.0)
    np.testing.assert_allclose(c2b.arc_m, ref.arc_m, rtol=1e-12)
    np.testing.assert_allclose(c2b.points_m, ref.points_m, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(c2b.arc_m, np.broadcast_to(V_CHILD * 1500.0, (12, 10)), rtol=1e-12)
    assert (c2b.time_s, c2b.origin_time_s) == (1500.0, 0.0)
    np.testing.assert_array_equal(c2b.ray_angles_rad, c1.ray_angles_rad)


def test_propagate_on_plane_equals_build() -> None:
    """§III-B.1 (propagation iterates over the added distance only): on a tilted plane the slope
    of the added segment equals that of the whole ray, so propagating to t + Delta t gives the
    curves built at t + Delta t (61 x 83 grid, gradient (0.3, -0.2))."""
    hm = HeightMap.plane((0.3, -0.2), (61, 83), 10.0)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=10, ray_offset_rad=0.2)
    )
    np.testing.assert_allclose(
        m.propagate(m.build((0.0, 0.0), 400.0), 700.0).arc_m,
        m.build((0.0, 0.0), 700.0).arc_m,
        rtol=1e-9,
    )


def test_propagate_starts_from_current_control_point() -> None:
    """§III-B.1: when the curves are updated "the LKP is replaced with the current control-point
    position" in Steps 1-4: only the added segment's slope counts. Flat for x < 50 m, then
    dh/dx = -0.3: a 0.1 m/s point reaches 50 m at 500 s; propagated to 1000 s it adds
    50 q(atan -0.3) m, whereas a build from the LKP averages the slope over [0, 100] m
    (9 x 90 grid, 2 m cells)."""
    cell, rows, cols = 2.0, 9, 90
    x = -60.0 + cell * np.arange(cols)
    profile = np.where(x < 50.0, 0.0, -0.3 * (x - 50.0))
    hm = HeightMap.from_array(np.broadcast_to(profile, (rows, cols)), cell, (-60.0, -8.0))
    cfg = PredictionConfig(n_rays=4, ray_offset_rad=0.0, levels=(1.0,))
    m = IsoprobabilityModel(
        heightmap=hm, contour_speeds_mps=np.array([0.1]), max_speed_mps=0.1, config=cfg
    )
    c1 = m.build((0.0, 0.0), 500.0)
    assert c1.arc_m[0, 0] == pytest.approx(50.0, rel=1e-12)
    c2 = m.propagate(c1, 1000.0)
    assert c2.arc_m[0, 0] == pytest.approx(50.0 + 50.0 * q_eq6(math.atan(-0.3)), rel=1e-9)
    # a build from the LKP gives 107.69 m; a window [0, d] from the LKP would give 100 m
    assert abs(m.build((0.0, 0.0), 1000.0).arc_m[0, 0] - c2.arc_m[0, 0]) > 0.5
    np.testing.assert_allclose(c2.arc_m[1:, 0], [100.0, 100.0, 100.0], rtol=1e-12)  # flat rays


def test_location_moments_closed_form() -> None:
    """Eqs. (1)-(4): r = r0 + v t has mean mu_v t + r0 and std |t| sigma_v; at t + Delta t the
    same formulas hold with t + Delta t; broadcasting over arrays of times."""
    mu, sd = location_moments(0.14, 0.05, 600.0, 25.0)
    assert float(mu) == pytest.approx(0.14 * 600.0 + 25.0)
    assert float(sd) == pytest.approx(0.05 * 600.0)
    t = np.array([[0.0, 300.0, 1800.0]])
    r0 = np.array([[0.0], [10.0]])
    mu, sd = location_moments(0.14, 0.05, t + 120.0, r0)
    assert mu.shape == (2, 3)
    np.testing.assert_allclose(mu, 0.14 * (t + 120.0) + r0)
    np.testing.assert_allclose(
        np.broadcast_to(sd, (2, 3)), np.broadcast_to(0.05 * (t + 120.0), (2, 3))
    )


def test_location_moments_monte_carlo_and_flat_median() -> None:
    """Eqs. (1)-(2) by Monte Carlo: speeds v from the child PDF give r = r0 + v t with sample
    mean / std within 4 standard errors of location_moments(E v, sd v, t, r0). On flat terrain
    the 50 % control point is the median: mu_v t for the symmetric child PDF (§III-A)."""
    pdf = CHILD_1_6.speed_pdf
    n, t, r0 = 50_000, 900.0, 40.0
    v = pdf.sample(np.random.default_rng(9), n)
    r = r0 + v * t
    a, b = (
        (pdf.lower_mps - pdf.mean_mps) / pdf.std_mps,
        (pdf.upper_mps - pdf.mean_mps) / pdf.std_mps,
    )
    ev, sv = stats.truncnorm.stats(a, b, loc=pdf.mean_mps, scale=pdf.std_mps, moments="mv")
    ev, sv = float(ev), math.sqrt(float(sv))
    mu, sd = location_moments(ev, sv, t, r0)
    assert abs(r.mean() - float(mu)) < 4.0 * float(sd) / math.sqrt(n)
    assert abs(r.std() - float(sd)) < 4.0 * float(sd) / math.sqrt(2.0 * n)
    c = flat_model(8, 0.0).build((0.0, 0.0), t)
    mu0, _ = location_moments(pdf.mean_mps, pdf.std_mps, t)
    np.testing.assert_allclose(c.arc_m[:, 4], float(mu0), rtol=1e-9)


@pytest.mark.parametrize("n_rays", [8, 16, 32])
def test_flat_contours_lie_on_circles(n_rays: int) -> None:
    """Fig. 2(b): on flat terrain the spline contours are circles. A periodic cubic spline
    through n equally spaced points of a circle deviates from it by at most
    sqrt(2) 5/384 (2 pi / n)^4 of the radius (4.4e-4 for 16 rays; measured 6.4e-5); a straight
    polygon would deviate by 1 - cos(pi / n) (1.9e-2 for 16 rays)."""
    lkp = np.array([-35.0, 60.0])
    c = flat_model(n_rays, 0.3).build(lkp, 1200.0)
    poly = contour_polylines(c, 720)
    assert poly.shape == (10, 720, 2)
    rel = np.linalg.norm(poly - lkp, axis=-1) / (V_CHILD[:, None] * 1200.0) - 1.0
    assert np.abs(rel).max() <= spline_bound(n_rays)
    if n_rays == 16:
        assert np.abs(rel).max() < 1e-4


def test_flat_contour_error_converges_fourth_order() -> None:
    """Fig. 2(b) curves via cubic splines: the radial error on flat terrain falls as h^4 with
    the ray spacing h (ratio ~16 per doubling; > 10 asserted; a linear polygon gives 4)."""
    errs = []
    for n in (8, 16, 32):
        c = flat_model(n, 0.0).build((0.0, 0.0), 1200.0)
        poly = contour_polylines(c, 1440)
        errs.append(np.abs(np.linalg.norm(poly, axis=-1) / (V_CHILD[:, None] * 1200.0) - 1).max())
    assert errs[0] / errs[1] > 10.0 and errs[1] / errs[2] > 10.0


def test_polylines_pass_through_control_points() -> None:
    """§III-A: the isoprobability curves connect the control points (interpolating spline):
    polyline samples at the knots (every M/N-th sample, from ray 0) equal the control points."""
    c = IsoprobabilityModel.from_profile(
        rugged(1), CHILD_1_6, PredictionConfig(n_rays=12, ray_offset_rad=0.4)
    ).build((100.0, -50.0), 1800.0)
    poly = contour_polylines(c, 48)
    np.testing.assert_allclose(poly[:, ::4].transpose(1, 0, 2), c.points_m, atol=1e-9)


# ================================================================= Fig. 5 / Eq. (8)
FIG5 = DirectionPrior(high_rad=0.0, low_rad=-math.pi, ratio=3.0)


def test_fig5_rays_scaled_by_direction() -> None:
    """Fig. 5 (alpha_hi = 0 deg, alpha_lo = -180 deg, Q_h = 3), Eq. (8): on flat terrain the ray
    at 0 deg keeps the full contour speeds, the ray at 180 deg gets one third, +-90 deg two
    thirds; the curves shrink away from the low direction: each contour reaches V_k t at +x,
    is shifted toward +x and encloses 13/27 of the circle's area (r = R (1 - 2|a| / 3 pi))."""
    m = IsoprobabilityModel.from_profile(
        HeightMap.flat((41, 57), 50.0),
        replace(CHILD_1_6, direction=FIG5),
        PredictionConfig(n_rays=16, ray_offset_rad=0.0),
    )
    t = 1800.0
    c = m.build((0.0, 0.0), t)
    full = V_CHILD * t
    np.testing.assert_allclose(c.arc_m[0], full, rtol=1e-12)
    np.testing.assert_allclose(c.arc_m[8], full / 3.0, rtol=1e-12)
    np.testing.assert_allclose(c.arc_m[4], 2.0 * full / 3.0, rtol=1e-12)
    np.testing.assert_allclose(c.arc_m[12], 2.0 * full / 3.0, rtol=1e-12)
    np.testing.assert_allclose(c.arc_m, FIG5.relative(c.ray_angles_rad)[:, None] * full, rtol=1e-12)
    poly = contour_polylines(c, 1024)
    for k in (0, 4, 9):
        assert poly[k, :, 0].max() == pytest.approx(full[k], rel=1e-9)
        assert poly[k, :, 0].mean() > 0.1 * full[k]  # shifted toward alpha_hi
        # measured 13/27 x (1 + 1.6e-3): the spline rounds the kinks at 0 and 180 deg
        assert shoelace(poly[k]) / (math.pi * full[k] ** 2) == pytest.approx(13.0 / 27.0, rel=5e-3)


def test_fig5_density_integrates_to_one() -> None:
    """§III-C: the linear direction density of the Fig. 5 setting integrates to 1 over
    [-180, 180] deg and is three times larger at alpha_hi than at alpha_lo."""
    a = np.linspace(-math.pi, math.pi, 200_001)
    p = FIG5.density(a)
    assert np.trapezoid(p, a) == pytest.approx(1.0, abs=1e-9)
    assert float(FIG5.density(0.0) / FIG5.density(math.pi)) == pytest.approx(3.0)


# ================================================================= clues (§III-D, Fig. 6)
def test_clue_known_drop_time() -> None:
    """§III-D, clue with a drop time T_d: the clue becomes the LKP and the curves restart from it
    with elapsed t - T_d; on flat terrain radii V_k (t - T_d) around the clue."""
    m = flat_model(16, 0.25)
    c0 = m.build((0.0, 0.0), 1200.0)
    clue = np.array([80.0, 30.0])
    c1 = m.relocate(c0, clue, 1500.0, drop_time_s=900.0)
    np.testing.assert_array_equal(c1.origin_m, clue)
    assert (c1.origin_time_s, c1.time_s, c1.elapsed_s) == (900.0, 1500.0, 600.0)
    np.testing.assert_allclose(c1.arc_m, np.broadcast_to(V_CHILD * 600.0, (16, 10)), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c1.points_m - clue, axis=-1), c1.arc_m, rtol=1e-12)
    np.testing.assert_array_equal(c1.ray_angles_rad, c0.ray_angles_rad)


def test_clue_unknown_drop_time() -> None:
    """§III-D / Fig. 6, clue without a drop time found at T_1: T_d,est = |clue - LKP| / V_max
    and the curves grow from the clue for T_rem = T_1 - T_d,est (flat: radii V_k T_rem). A
    walker that went straight through the clue at any speed v <= V_max and then on in any
    direction is inside the relocated 100 % contour (the conservative guarantee)."""
    m = flat_model(16, 0.25)
    c0 = m.build((0.0, 0.0), 1200.0)
    clue = np.array([80.0, 30.0])
    d = float(np.hypot(80.0, 30.0))
    t1 = 1500.0
    t_d = d / V_MAX
    assert m.clue_time(replace(c0, time_s=t1), clue) == pytest.approx(t_d, rel=1e-12)
    c1 = m.relocate(c0, clue, t1)
    assert c1.origin_time_s == pytest.approx(t_d, rel=1e-12)
    np.testing.assert_allclose(
        c1.arc_m, np.broadcast_to(V_CHILD * (t1 - t_d), (16, 10)), rtol=1e-12
    )
    v = np.linspace(d / t1 + 1e-6, V_MAX, 7)  # speeds that reach the clue by T_1
    heading = np.linspace(0.0, 2.0 * math.pi, 11, endpoint=False)
    reach = v[:, None] * (t1 - d / v[:, None])  # distance beyond the clue at T_1
    pos = clue + reach[..., None] * np.stack([np.cos(heading), np.sin(heading)], -1)[None]
    # v = V_max lands exactly on the 100 % circle: pull 1e-3 toward the clue, more than the
    # 16-ray spline error (4.4e-4) plus the 256-gon's sag (7.5e-5).
    inside = points_in_contours(contour_polylines(c1, 256)[-1:], pos * (1.0 - 1e-3) + 1e-3 * clue)
    assert inside.all()


def test_clue_time_from_latest_lkp_and_capped() -> None:
    """§III-D: T_d,est is measured from the *latest* LKP (and its time): after a first clue with
    drop time 900 s at (80, 30), a second clue 56 m further gives T_d,est = 900 + 56 / V_max.
    A clue farther than V_max can reach gives T_d,est = T_1 (T_rem = 0, curves collapse)."""
    m = flat_model(16, 0.25)
    c1 = m.relocate(m.build((0.0, 0.0), 1200.0), (80.0, 30.0), 1500.0, drop_time_s=900.0)
    clue2 = np.array([80.0, 86.0])
    c2 = m.relocate(c1, clue2, 1800.0)
    assert c2.origin_time_s == pytest.approx(900.0 + 56.0 / V_MAX, rel=1e-12)
    np.testing.assert_allclose(c2.arc_m[:, -1], V_MAX * (1800.0 - 900.0 - 56.0 / V_MAX), rtol=1e-12)
    far = m.relocate(c1, (80.0 + 1000.0, 30.0), 1800.0)
    assert far.origin_time_s == 1800.0
    assert np.all(far.arc_m == 0.0)


def test_closer_clue_gives_larger_curves() -> None:
    """§III-D: "the isoprobability curves stretch out further for clues found closer to the LKP
    (since T_rem will be larger)"."""
    m = flat_model(16, 0.25)
    c0 = m.build((0.0, 0.0), 1200.0)
    near = m.relocate(c0, 50.0 * unit(1.0), 1500.0)
    far = m.relocate(c0, 150.0 * unit(1.0), 1500.0)
    assert np.all(near.arc_m > far.arc_m)
    np.testing.assert_allclose(
        near.arc_m - far.arc_m, np.broadcast_to(V_CHILD * 100.0 / V_MAX, (16, 10)), rtol=1e-9
    )


def test_out_of_order_clues_keep_the_person_inside_with_the_lkp() -> None:
    """§III-D claims the 100 % curve holds the person whatever order clues without drop time
    are found in. A walker heads east at 0.9 V_max from the LKP, dropping clues at 300 s and
    1500 s; the 1500 s clue is found first (t = 1600 s), the 300 s one later (t = 1700 s).
    From the latest origin alone (the paper's literal rule) the older clue's drop estimate
    lands after the newer one's (here past the find time, so the curves collapse onto the
    clue) and the person is left outside; with the original LKP as a
    second anchor (the env's setting) it stays inside."""
    m = flat_model(16, 0.0)
    v = 0.9 * V_MAX
    c0 = m.build((0.0, 0.0), 1200.0)
    newer = m.relocate(c0, (v * 1500.0, 0.0), 1600.0, lkp_m=(0.0, 0.0))
    person = np.array([[v * 1700.0, 0.0]])
    literal = m.relocate(newer, (v * 300.0, 0.0), 1700.0)
    # newer.origin_time_s + 1200 v / V_max is past the find time: clamped, the curves collapse
    assert literal.origin_time_s == 1700.0
    assert not points_in_contours(contour_polylines(literal, 256)[-1:], person)[0, 0]
    anchored = m.relocate(newer, (v * 300.0, 0.0), 1700.0, lkp_m=(0.0, 0.0))
    assert anchored.origin_time_s == pytest.approx(v * 300.0 / V_MAX)
    assert points_in_contours(contour_polylines(anchored, 256)[-1:], person)[0, 0]


def test_relocate_rejects_drop_after_find() -> None:
    """§III-D: a clue cannot have been dropped after it was found (T_d <= T_1)."""
    m = flat_model(8, 0.0)
    c0 = m.build((0.0, 0.0), 600.0)
    with pytest.raises(ValueError, match="drop_time_s"):
        m.relocate(c0, (10.0, 0.0), 900.0, drop_time_s=1000.0)
    with pytest.raises(ValueError, match="clue_m"):
        m.relocate(c0, (float("nan"), 0.0), 900.0)


def test_uncertain_clue_union() -> None:
    """§III-D, clue of uncertain relevance: the two hypotheses are the old curves propagated to
    T_1 and the curves relocated to the clue; their union contains every point inside either
    and no point outside both (checked on a 45 x 61 grid of points, per contour)."""
    hm = rugged(2)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=16, ray_offset_rad=0.3)
    )
    c0 = m.build((0.0, 0.0), 1200.0)
    clue = np.array([-150.0, 90.0])
    not_theirs, theirs = m.relocate_uncertain(c0, clue, 1500.0)
    np.testing.assert_allclose(not_theirs.arc_m, m.propagate(c0, 1500.0).arc_m)
    np.testing.assert_allclose(theirs.arc_m, m.relocate(c0, clue, 1500.0).arc_m)
    np.testing.assert_array_equal(theirs.origin_m, clue)
    xs, ys = np.linspace(-700.0, 600.0, 61), np.linspace(-550.0, 650.0, 45)
    pts = np.stack(np.meshgrid(xs, ys), axis=-1)  # (45, 61, 2)
    a = points_in_contours(contour_polylines(not_theirs, 64), pts)
    b = points_in_contours(contour_polylines(theirs, 64), pts)
    u = points_in_union([not_theirs, theirs], pts)
    assert u.shape == (45, 61, 10)
    np.testing.assert_array_equal(u, a | b)
    assert (a & ~b).any() and (b & ~a).any() and (~a & ~b).any()  # a meaningful layout


# ================================================================= obstacles (§III-B.2, Fig. 4)
def wrapped_path(obs: Obstacles, angle: float, length: float, step: float = 0.01) -> np.ndarray:
    s = np.arange(0.0, length + step / 2, step)
    return wrap_rays((0.0, 0.0), [angle], s[None, :], obs)[0]


SINGLE_LEFT = Obstacles.from_lists([[50.0, 5.0]], 10.0)  # centre left of the +x ray
SINGLE_RIGHT = Obstacles.from_lists([[50.0, -5.0]], 10.0)  # centre right of the +x ray
DOUBLE = Obstacles.from_lists([[40.0, 3.0], [90.0, -4.0]], [8.0, 10.0])


# Regression (fixed): wrap_rays turned the wrong way at the entry point (sense = -1 for a
# centre on the left is clockwise, i.e. onto the major arc), then jumped to the exit point after
# a minor arc's length: a 17.3 m jump, path length 167.3 m for 150 m of arc (two obstacles:
# 14.7 m jump, 175.8 m)
@pytest.mark.parametrize("obs", [SINGLE_LEFT, SINGLE_RIGHT, DOUBLE], ids=["left", "right", "two"])
def test_wrap_keeps_arc_length(obs: Obstacles) -> None:
    """§III-B.2: "Neither the original path length of the ray nor the positions of the control
    points along the length of the ray are altered": sampling the wrapped ray every ds = 1 cm
    of arc length, every segment is at most 1 cm long (the path is 1-Lipschitz in s: no jumps)
    and the path is 150 m long, short only by the chords cutting the corners at each entry and
    exit (< ds each) and the arc (~ s (ds / r)^2 / 24 < 1e-4 m): within 2 ds per obstacle."""
    path = wrapped_path(obs, 0.0, 150.0)
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert seg.max() <= 0.01 + 1e-9
    assert 150.0 - 2 * 0.01 * len(obs) - 1e-4 <= seg.sum() <= 150.0 + 1e-9


# Regression (fixed): wrap_rays went around the far (major-arc) side: for the centre
# (50, +-5) r 10 the path bulged to |y| = 15.0 on the centre's side (over the top of the circle)
# instead of 5.0 on the other side, and was not at the exit point after the minor arc
@pytest.mark.parametrize(
    ("obs", "side"), [(SINGLE_LEFT, -1.0), (SINGLE_RIGHT, 1.0)], ids=["left", "right"]
)
def test_wrap_takes_shorter_side(obs: Obstacles, side: float) -> None:
    """§III-B.2: the ray wraps around the obstacle "favoring the side leading to the shortest
    path": with the centre 5 m left of the +x ray (radius 10) the ray goes around the right,
    bulging at most r - 5 = 5 m from the ray, and rejoins it at the exit point (58.66, 0)."""
    path = wrapped_path(obs, 0.0, 100.0)
    y = side * path[:, 1]
    assert y.min() >= -1e-9  # never on the centre's side of the ray
    assert y.max() == pytest.approx(5.0, abs=1e-3)
    half = math.sqrt(10.0**2 - 5.0**2)
    s_exit = (50.0 - half) + 10.0 * 2.0 * math.asin(half / 10.0)
    i = round(s_exit / 0.01)
    np.testing.assert_allclose(path[i], [50.0 + half, 0.0], atol=0.02)


@st.composite
def circle_layouts(draw: st.DrawFn) -> Obstacles:
    """One or two disjoint circles, all away from the origin (the LKP)."""
    n = draw(st.integers(1, 2))
    centres, radii = [], []
    for _ in range(n):
        r = draw(st.floats(1.0, 40.0))
        dist = draw(st.floats(r + 0.5, 250.0))
        ang = draw(st.floats(-math.pi, math.pi))
        centres.append([dist * math.cos(ang), dist * math.sin(ang)])
        radii.append(r)
    if n == 2:
        gap = math.dist(centres[0], centres[1]) - radii[0] - radii[1]
        assume(gap > 0.5)
    return Obstacles.from_lists(centres, radii)


@HYP
@given(
    obs=circle_layouts(),
    offset=st.floats(0.0, 2 * math.pi),
    arcs=arrays(np.float64, (24, 5), elements=st.floats(0.0, 400.0)),
)
def test_wrap_never_enters_circles(obs: Obstacles, offset: float, arcs: np.ndarray) -> None:
    """§III-B.2 / Fig. 4: wrapped control points never lie strictly inside a known obstacle (a
    ray bent around a circle follows its boundary), for random disjoint circles and arc
    lengths with the LKP outside them."""
    ang = offset + 2 * math.pi * np.arange(24) / 24
    pts = wrap_rays((0.0, 0.0), ang, arcs, obs)
    assert pts.shape == (24, 5, 2)
    assert np.all(obs.signed_distance(pts) >= -1e-9 * (1.0 + obs.radii_m))


@HYP
@given(obs=circle_layouts(), offset=st.floats(0.0, 2 * math.pi), frac=st.floats(0.0, 1.0))
def test_wrap_leaves_points_before_obstacle(obs: Obstacles, offset: float, frac: float) -> None:
    """§III-B.2: only rays that meet an obstacle are bent, and only beyond the entry point:
    points with arc length up to the first entry (or any on a ray that misses) are unchanged."""
    ang = offset + 2 * math.pi * np.arange(36) / 36
    u = np.stack([np.cos(ang), np.sin(ang)], -1)
    w = obs.centers_m[None] - 0.0
    proj = (w * u[:, None]).sum(-1)
    perp = u[:, None, 0] * w[..., 1] - u[:, None, 1] * w[..., 0]
    hit = (np.abs(perp) < obs.radii_m[None]) & (proj > 0.0)  # LKP outside: ahead iff proj > 0
    entry = np.where(hit, proj - np.sqrt(np.maximum(obs.radii_m**2 - perp**2, 0.0)), np.inf)
    first = entry.min(axis=1)
    assert np.all(first > 0.0)
    reach = np.where(np.isfinite(first), first, 300.0)
    s = frac * reach[:, None] * np.array([[0.25, 0.5, 1.0]])
    pts = wrap_rays((0.0, 0.0), ang, s, obs)
    np.testing.assert_allclose(pts, s[..., None] * u[:, None, :], atol=1e-9)


def test_wrap_two_obstacles_straight_after() -> None:
    """§III-B.2 with two obstacles on one ray: past both, a point at arc length s lies on the
    straight ray at s - lag_1 - lag_2, where lag_i = (minor arc) - (chord) = r 2 asin(h / r) - 2h
    for half-chord h = sqrt(r^2 - perp^2)."""
    lag = 0.0
    for (_cx, cy), r in zip(DOUBLE.centers_m, DOUBLE.radii_m, strict=True):
        h = math.sqrt(r * r - cy * cy)
        lag += r * 2.0 * math.asin(h / r) - 2.0 * h
    s = np.array([[130.0, 160.0, 200.0]])
    pts = wrap_rays((0.0, 0.0), [0.0], s, DOUBLE)[0]
    np.testing.assert_allclose(pts, np.stack([s[0] - lag, np.zeros(3)], -1), atol=1e-9)
    before = wrap_rays((0.0, 0.0), [0.0], np.array([[10.0, 30.0]]), DOUBLE)[0]
    np.testing.assert_allclose(before, [[10.0, 0.0], [30.0, 0.0]], atol=1e-12)


def test_model_wraps_without_changing_arcs() -> None:
    """§III-B.2 / Fig. 4: known obstacles change the control-point positions (wrap_rays) but not
    their arc lengths; rewrap re-places old curves around a newly known obstacle."""
    obs = Obstacles.from_lists([[120.0, 20.0], [-60.0, -150.0]], [30.0, 25.0])
    base = flat_model(16, 0.1)
    with_obs = base.with_obstacles(obs)
    c0 = base.build((0.0, 0.0), 1800.0)
    c1 = with_obs.build((0.0, 0.0), 1800.0)
    np.testing.assert_array_equal(c1.arc_m, c0.arc_m)
    np.testing.assert_allclose(
        c1.points_m, wrap_rays(c1.origin_m, c1.ray_angles_rad, c1.arc_m, obs)
    )
    assert not np.allclose(c1.points_m, c0.points_m)
    np.testing.assert_allclose(with_obs.rewrap(c0).points_m, c1.points_m)
    np.testing.assert_array_equal(with_obs.rewrap(c0).arc_m, c0.arc_m)


# ================================================================= nesting (Fig. 3)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_contours_nested_on_rugged_terrain(seed: int) -> None:
    """Fig. 3: on rugged terrain the contours are nested: arc lengths are non-decreasing along
    the levels on every ray, and each level's spline polygon contains the previous level's
    control points (129 x 161 procedural terrain, 16 rays, t = 1800 s)."""
    m = IsoprobabilityModel.from_profile(
        rugged(seed), CHILD_1_6, PredictionConfig(n_rays=16, ray_offset_rad=0.2)
    )
    c = m.build((30.0, -40.0), 1800.0)
    assert np.all(np.diff(c.arc_m, axis=1) >= 0.0)
    assert np.any(np.abs(c.arc_m / (V_CHILD * 1800.0) - 1.0) > 0.05)  # the terrain matters
    poly = contour_polylines(c, 256)
    for k in range(1, 10):
        assert points_in_contours(poly[k : k + 1], c.points_m[:, k - 1])[:, 0].all(), k


def test_contours_nested_where_a_faster_point_is_blocked() -> None:
    """Fig. 3 nesting with Step 4's impassable stop: on a downhill (b = -0.4) ending in a 1000 m
    wall at x = 102-110 m, the 100 % point (0.11 m/s x 1000 s = 110 m) is blocked at once,
    while the 50 % point (0.10 m/s) first moves to 100 q(-21.8 deg) = 118.2 m and is blocked
    there (it "remains at its current position P_k,est"); the 100 % contour must not lie
    inside the 50 % one (7 x 170 grid, 2 m cells)."""
    cell, rows, cols = 2.0, 7, 170
    x = -200.0 + cell * np.arange(cols)
    wall = -0.4 * 102.0 + np.clip((x - 102.0) / 8.0, 0.0, 1.0) * 1000.0
    profile = np.where(x < 102.0, -0.4 * x, wall)
    hm = HeightMap.from_array(np.broadcast_to(profile, (rows, cols)), cell, (-200.0, -6.0))
    cfg = PredictionConfig(n_rays=4, ray_offset_rad=0.0, levels=(0.5, 1.0))
    m = IsoprobabilityModel(
        heightmap=hm, contour_speeds_mps=np.array([0.10, 0.11]), max_speed_mps=0.11, config=cfg
    )
    c = m.build((0.0, 0.0), 1000.0)
    assert c.stopped[0].all()
    assert c.arc_m[0, 0] == pytest.approx(100.0 * q_eq6(math.atan(-0.4)), rel=1e-9)
    assert c.arc_m[0, 1] >= c.arc_m[0, 0]
    assert np.all(np.diff(c.arc_m, axis=1) >= 0.0)


@pytest.mark.parametrize("seed", [0, 1, 5])
def test_iteration_settles_on_rugged_terrain(seed: int) -> None:
    """Step 6 / Eq. (7): the iteration of every control point stops because the change fell
    within Delta d_max = 1 %, not because the iteration cap (10) was reached, on rugged terrain
    (36 rays, t = 1800 s; plain fixed-point updates alone oscillate on 1-21 points here)."""
    m = IsoprobabilityModel.from_profile(
        rugged(seed), CHILD_1_6, PredictionConfig(n_rays=36, ray_offset_rad=0.1)
    )
    c = m.build((0.0, 0.0), 1800.0)
    assert not c.stopped.any()
    assert c.iterations.max() < m.config.max_iterations
    assert c.iterations.min() >= 1


@HYP
@given(
    seed=st.integers(0, 3),
    x=st.floats(-800.0, 800.0),
    y=st.floats(-600.0, 600.0),
    t=st.floats(1.0, 2400.0),
    offset=st.floats(0.0, 1.0),
)
def test_radii_grow_with_level(seed: int, x: float, y: float, t: float, offset: float) -> None:
    """STYLE §3 / Fig. 3: isoprobability radii grow with the probability level, on random
    rugged terrain, origins and times."""
    m = IsoprobabilityModel.from_profile(
        rugged(seed), CHILD_1_6, PredictionConfig(n_rays=12, ray_offset_rad=offset)
    )
    c = m.build((x, y), t)
    assert np.all(np.diff(c.arc_m, axis=1) >= 0.0)
    r = np.linalg.norm(c.points_m - c.origin_m, axis=-1)
    assert np.all(np.diff(r, axis=1) >= -1e-9)
    later = m.propagate(c, t + 300.0)
    assert np.all(np.diff(later.arc_m, axis=1) >= 0.0)
    assert np.all(later.arc_m >= c.arc_m)


@HYP
@given(
    speeds=arrays(np.float64, 6, elements=st.floats(0.01, 1.0), unique=True).map(np.sort),
    t=st.floats(1.0, 3000.0),
)
def test_flat_radii_strictly_increase(speeds: np.ndarray, t: float) -> None:
    """Table III / Fig. 2: strictly increasing contour speeds give strictly increasing radii
    V_k t on flat terrain."""
    cfg = PredictionConfig(n_rays=5, ray_offset_rad=0.0, levels=(0.1, 0.3, 0.5, 0.7, 0.9, 1.0))
    m = IsoprobabilityModel(
        heightmap=HeightMap.flat((5, 7), 1000.0),
        contour_speeds_mps=speeds,
        max_speed_mps=1.0,
        config=cfg,
    )
    c = m.build((0.0, 0.0), t)
    assert np.all(np.diff(c.arc_m, axis=1) > 0.0)
    np.testing.assert_allclose(c.arc_m[0], speeds * t, rtol=1e-12)


# ================================================================= Fig. 9 (§V-A)
@lru_cache(maxsize=2)
def fit_setup() -> tuple[IsoprobabilityModel, Curves]:
    base = IsoprobabilityModel.from_profile(rugged(7), CHILD_1_6, PredictionConfig(n_rays=16))
    ref_model = replace(base, config=replace(base.config, n_rays=360, ray_offset_rad=0.0))
    return base, ref_model.build((0.0, 0.0), 1800.0)


def fit_errors(n_rays: int, offsets: np.ndarray) -> np.ndarray:
    base, ref = fit_setup()
    out = []
    for off in offsets:
        m = replace(base, config=replace(base.config, n_rays=n_rays, ray_offset_rad=float(off)))
        out.append(float(curve_fit_error(m.build((0.0, 0.0), 1800.0), ref).sum()))
    return np.array(out)


def test_fit_error_falls_as_rays_grow() -> None:
    """Fig. 9: the mean curve-fit error (sum over the 360 reference rays and the 10 contours)
    over 6 random ray-set offsets falls as the ray count grows 3 -> 5 -> 10 -> 15 -> 25 -> 40
    (rugged terrain, t = 1800 s); measured means about 73, 11, 4.2, 2.7, 1.2, 0.5 km."""
    rng = np.random.default_rng(11)
    counts = (3, 5, 10, 15, 25, 40)
    means = [fit_errors(n, rng.uniform(0.0, 2 * math.pi / n, 6)).mean() for n in counts]
    assert all(a > b for a, b in itertools.pairwise(means))
    assert means[0] > 3.0 * means[2] > 3.0 * means[5]  # the early, rapid drop


# Regression (fixed): curve_fit_error's ray/polyline intersection (_ray_hits: 0 <= s < 1)
# missed a reference ray that passes exactly through a polyline vertex (s rounds to -1e-16 on one
# edge and 1 + 1e-16 on the other) and counted the full radius as error: the 360-ray reference
# against itself scored 25.5 km instead of 0; 40 rays at offset 0 scored 3570 m but 526 m at
# offset 1e-9
def test_fit_error_zero_against_itself_and_continuous_in_offset() -> None:
    """§V-A metric ("sum of the distances between corresponding points on the 360 rays
    intersecting the approximated and the true curves"): the reference has zero error against
    itself, and the error is continuous in the ray-set offset (an integer-degree set, e.g.
    Table I's 36 rays at 10 deg, scores like one rotated by 1e-9 rad)."""
    _, ref = fit_setup()
    assert float(curve_fit_error(ref, ref).sum()) < 1e-6 * float(ref.arc_m.sum())
    for n in (36, 40):
        aligned, rotated = fit_errors(n, np.array([0.0, 1e-9]))
        assert aligned == pytest.approx(rotated, rel=1e-6)


def test_fit_error_small_on_flat() -> None:
    """§V-A metric on flat terrain (true curves are circles): 16 rays at offset 0.3 rad miss the
    360-ray reference by at most the spline bound per reference ray, and by more than 0."""
    flat = flat_model(16, 0.3)
    ref_cfg = replace(flat.config, n_rays=360, ray_offset_rad=0.0)
    ref_flat = replace(flat, config=ref_cfg).build((0.0, 0.0), 1800.0)
    err = curve_fit_error(flat.build((0.0, 0.0), 1800.0), ref_flat)
    assert err.shape == (10,)
    assert np.all(err <= 360 * spline_bound(16) * V_CHILD * 1800.0)
    assert np.all(err > 0.0)


def test_rays_for_error_picks_first_count_within_threshold() -> None:
    """§V-A ("how many rays are sufficient"): with candidates (3, 10, 25, 40, 60) and an 800 m
    threshold, 25 rays exceed it at every offset of a 12-point sweep (measured >= 1087 m) while
    40 stay below it at every offset (<= 543 m), so rays_for_error returns 40 whatever offsets
    it draws; with a 0 m threshold it returns the largest candidate."""
    base, _ = fit_setup()
    thr = 800.0
    e25 = fit_errors(25, (np.arange(12) + 0.37) / 12 * 2 * math.pi / 25)
    e40 = fit_errors(40, (np.arange(12) + 0.37) / 12 * 2 * math.pi / 40)
    assert e25.min() > 1.2 * thr and e40.max() < thr / 1.2  # the threshold lies in a clear gap
    got = rays_for_error(
        base,
        (0.0, 0.0),
        1800.0,
        thr,
        rng=np.random.default_rng(5),
        candidates=(3, 10, 25, 40, 60),
        n_offsets=4,
    )
    assert got == 40
    last = rays_for_error(
        base, (0.0, 0.0), 1800.0, 0.0, rng=np.random.default_rng(5), candidates=(3, 5), n_offsets=1
    )
    assert last == 5


# ================================================================= Monte Carlo walkers
def dkw_eps(n: int, alpha: float) -> float:
    """Dvoretzky-Kiefer-Wolfowitz: P(sup |F_n - F| > eps) <= 2 exp(-2 n eps^2) = alpha."""
    return math.sqrt(math.log(2.0 / alpha) / (2.0 * n))


def check_shares(r: np.ndarray, cps: np.ndarray, levels: np.ndarray, n_rays: int) -> None:
    """r: (R, n) walker distances per ray; cps: (R, K) control points. Pooled over rays, the
    share with r <= cp_k is p_k within 3 binomial sigma; per ray, within the DKW band for a
    family-wise false-alarm rate of 1e-3 over the rays."""
    n = r.shape[1]
    per_ray = (r[:, :, None] <= cps[:, None, :]).mean(axis=1)  # (R, K)
    pooled = per_ray.mean(axis=0)
    sigma = np.sqrt(levels * (1.0 - levels) / (n * n_rays))
    z = (pooled - levels) / np.maximum(sigma, 1e-12)
    assert np.all(np.abs(pooled - levels) <= 3.0 * sigma + 1e-12), z
    eps = dkw_eps(n, 1e-3 / n_rays)
    assert np.all(np.abs(per_ray - levels[None, :]) <= eps), np.abs(per_ray - levels).max()


def test_monte_carlo_walkers_on_tilted_plane() -> None:
    """§III-A/B claim checked by simulation: walkers going straight out along a ray at speeds
    drawn from the PDF, slowed by Eq. (6) at the local slope (independent Euler integrator,
    dt = 3 s, slope by central differences of the height map), lie within the 100 % control
    point, and the share within the k % point is k. On a plane the local and the average slope
    coincide (97 x 129 grid, gradient (0.25, -0.2), t = 600 s, 6 rays x 1000 walkers)."""
    hm = HeightMap.plane((0.25, -0.2), (97, 129), 6.0)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=12, ray_offset_rad=0.05)
    )
    t, dt, n = 600.0, 3.0, 1000
    c = m.build((0.0, 0.0), t)
    rays = [0, 2, 5, 7, 9, 11]
    rng = np.random.default_rng(2024)
    dists = []
    for i in rays:
        u = unit(float(c.ray_angles_rad[i]))
        v = CHILD_1_6.speed_pdf.sample(rng, n)
        r = np.zeros(n)
        for _ in range(round(t / dt)):
            p = r[:, None] * u
            slope = (hm.sample(p + 0.5 * u) - hm.sample(p - 0.5 * u)) / 1.0
            q = np.array([q_eq6(math.atan(s)) for s in slope])
            r = r + v * q * dt
        dists.append(r)
    r = np.array(dists)
    cps = c.arc_m[rays]
    assert np.all(r <= cps[:, -1:] * (1.0 + 1e-9))
    check_shares(r, cps, c.levels, len(rays))


def _ls_slope(hm: HeightMap, u: np.ndarray, d: float, spacing: float) -> float:
    """Eq. (5): least-squares slope of heights every ``spacing`` m from the LKP (origin) to the
    last full spacing before d (the two end points when d < spacing), as in Table I."""
    n = math.floor(d / spacing)
    r = np.arange(n + 1) * spacing if n >= 1 else np.array([0.0, d])
    h = hm.sample(r[:, None] * u)
    rc = r - r.mean()
    return float(np.dot(rc, h) / np.dot(rc, rc))


def _walker_fixed_point(hm: HeightMap, u: np.ndarray, v: float, t: float, spacing: float) -> float:
    """Displacement d = v t q(atan b(d)) of a walker at mean speed v (scalar, under-relaxed
    after 4 plain updates; converged to 1e-7 relative or to a jump of b(d) it straddles)."""
    d = v * t
    for it in range(400):
        new = v * t * q_eq6(math.atan(_ls_slope(hm, u, d, spacing)))
        nxt = 0.5 * (d + new) if it >= 4 else new
        if abs(nxt - d) <= 1e-7 * max(d, 1e-12):
            return nxt
        d = nxt
    return d


def test_monte_carlo_walkers_on_rugged_terrain() -> None:
    """§III-B.1 by simulation on rugged terrain: walkers going straight out along each ray whose
    displacement is the self-consistent fixed point of the paper's average-slope law (Eqs.
    (5)-(6), heights every cell from the LKP; an independent scalar loop per walker) all lie
    inside the 100 % contour polygon, and the share within the k % control point is k (pooled
    3 sigma, per-ray DKW). The model's points are the same fixed points within Eq. (7)'s 1 %
    (twice the threshold allowed; measured <= 0.6 %). 129 x 161 terrain, t = 1800 s, 6 of 8
    rays x 500 walkers."""
    hm = rugged(7)
    m = IsoprobabilityModel.from_profile(
        hm, CHILD_1_6, PredictionConfig(n_rays=8, ray_offset_rad=0.1)
    )
    t, n = 1800.0, 500
    c = m.build((0.0, 0.0), t)
    rays = [0, 1, 3, 4, 6, 7]
    rng = np.random.default_rng(77)
    dists = []
    for i in rays:
        u = unit(float(c.ray_angles_rad[i]))
        fp = np.array([_walker_fixed_point(hm, u, vk, t, RUGGED_CELL) for vk in V_CHILD])
        np.testing.assert_allclose(c.arc_m[i], fp, rtol=0.02)
        v = CHILD_1_6.speed_pdf.sample(rng, n)
        dists.append(np.array([_walker_fixed_point(hm, u, float(vi), t, RUGGED_CELL) for vi in v]))
    r = np.array(dists)
    pos = (
        r[..., None]
        * np.stack([np.cos(c.ray_angles_rad[rays]), np.sin(c.ray_angles_rad[rays])], -1)[:, None]
    )
    assert points_in_contours(contour_polylines(c, 256)[-1:], pos).all()
    check_shares(r, c.arc_m[rays], c.levels, len(rays))


# ================================================================= containment and density
@st.composite
def regular_polygons(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray, float]:
    m = draw(st.integers(3, 40))
    cx, cy = draw(st.floats(-100, 100)), draw(st.floats(-100, 100))
    r = draw(st.floats(1.0, 100.0))
    rot = draw(st.floats(0.0, 2 * math.pi))
    a = rot + 2 * math.pi * np.arange(m) / m
    return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], -1), np.array([cx, cy]), r


@HYP
@given(poly=regular_polygons(), pts=arrays(np.float64, (40, 2), elements=st.floats(-250.0, 250.0)))
def test_points_in_contours_convex_closed_form(
    poly: tuple[np.ndarray, np.ndarray, float], pts: np.ndarray
) -> None:
    """Containment used for the 100 % contour (§III-A): the even-odd test agrees with the
    half-plane test of a convex regular polygon (points within 1e-7 r of an edge skipped)."""
    v, _, r = poly
    a, b = v, np.roll(v, -1, axis=0)
    e = b - a
    cross = e[None, :, 0] * (pts[:, None, 1] - a[None, :, 1]) - e[None, :, 1] * (
        pts[:, None, 0] - a[None, :, 0]
    )
    dist = cross / np.linalg.norm(e, axis=1)[None, :]  # signed distance to each edge line
    expected = np.all(dist > 0.0, axis=1)
    clear = np.min(np.abs(dist), axis=1) > 1e-7 * r
    got = points_in_contours(v[None], pts)[:, 0]
    np.testing.assert_array_equal(got[clear], expected[clear])


def test_points_in_contours_rectangle_and_l_shape() -> None:
    """Containment (§III-A curves as polygons): a 6 x 2 rectangle and a non-convex L-shape
    checked together (K = 2) on a (7, 9) array of points: output shape (7, 9, 2)."""
    rect = np.array([[-3.0, -1.0], [3.0, -1.0], [3.0, 1.0], [-3.0, 1.0]])
    ell = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 1.0], [1.0, 1.0], [1.0, 3.0], [0.0, 3.0]])
    rect = np.vstack([rect, [[-3.0, 0.5], [-3.0, 0.0]]])  # 2 collinear vertices: 6 each
    polys = np.stack([rect, ell])
    xs = np.linspace(-3.9, 4.3, 9)
    ys = np.linspace(-1.7, 3.3, 7)
    p = np.stack(np.meshgrid(xs, ys), -1) + 0.013
    got = points_in_contours(polys, p)
    assert got.shape == (7, 9, 2)
    x, y = p[..., 0], p[..., 1]
    np.testing.assert_array_equal(got[..., 0], (np.abs(x) < 3.0) & (np.abs(y) < 1.0))
    in_l = ((x > 0) & (x < 4) & (y > 0) & (y < 1)) | ((x > 0) & (x < 1) & (y > 0) & (y < 3))
    np.testing.assert_array_equal(got[..., 1], in_l)
    np.testing.assert_array_equal(points_in_contours(polys, p.reshape(-1, 2)).reshape(7, 9, 2), got)


def test_density_grid_sector_bands() -> None:
    """§IV-A (search effort in proportion to the curves) via density_grid: on flat terrain and a
    201-row x 181-col grid (2 m cells), the density sums to 1, is zero outside the 100 %
    contour, constant within each ray-sector x contour-band, and each sector-band holds
    (p_k - p_{k-1}) / N of the mass (16 rays, t = 600 s, unequal levels 10/25/60/90/100 %
    so that a band mix-up changes the masses)."""
    levels = (0.1, 0.25, 0.6, 0.9, 1.0)
    cfg = PredictionConfig(n_rays=16, ray_offset_rad=0.1, levels=levels)
    m = IsoprobabilityModel.from_profile(HeightMap.flat((41, 57), 50.0), CHILD_1_6, cfg)
    c = m.build((5.0, -3.0), 600.0)
    shape, cell, origin = (201, 181), 2.0, (-180.3, -200.7)
    g = density_grid(c, shape, cell, origin, n_samples=64)
    assert g.shape == shape
    assert g.sum() == pytest.approx(1.0, abs=1e-12)
    xs = origin[0] + cell * np.arange(shape[1])
    ys = origin[1] + cell * np.arange(shape[0])
    centres = np.stack(np.meshgrid(xs, ys), -1)  # (rows, cols, 2), [row, col] = [y, x]
    inside = points_in_contours(contour_polylines(c, 64), centres)  # (rows, cols, K)
    outer = inside[..., -1]
    assert np.all(g[~outer] == 0.0) and np.all(g[outer] > 0.0)
    band = np.argmax(inside, axis=-1)
    phi = np.arctan2(centres[..., 1] - c.origin_m[1], centres[..., 0] - c.origin_m[0])
    sector = np.floor(((phi - c.ray_angles_rad[0]) % (2 * math.pi)) / (2 * math.pi / 16)).astype(
        int
    )
    want = np.diff(np.concatenate([[0.0], c.levels])) / 16
    for s in range(16):
        for k in range(len(levels)):
            sel = outer & (sector == s) & (band == k)
            assert sel.sum() > 0
            assert g[sel].sum() == pytest.approx(want[k], abs=1e-12)
            assert np.ptp(g[sel]) <= 1e-15


def test_density_grid_empty_when_outside() -> None:
    """density_grid: a grid far from the curves holds no probability (all zeros)."""
    c = flat_model(8, 0.0).build((0.0, 0.0), 300.0)
    g = density_grid(c, (11, 13), 5.0, (5000.0, 5000.0))
    assert g.shape == (11, 13) and np.all(g == 0.0)


@given(
    r0=st.integers(0, 40),
    r1=st.integers(0, 40),
    c0=st.integers(0, 50),
    c1=st.integers(0, 50),
    dx=st.floats(-300.0, 300.0),
    dy=st.floats(-300.0, 300.0),
)
@settings(max_examples=60, deadline=None)
def test_grid_fill_window_equals_the_whole_fill(
    r0: int, r1: int, c0: int, c1: int, dx: float, dy: float
) -> None:
    """The fill of a window of the grid is that part of the whole fill, bit for bit (the
    crossings left of the window toggle its first column), and density_grid, which fills
    only the contours' bounding box, equals the same sums over the whole grid."""
    from wisar_env.contours import _row_crossings

    def fill(window: tuple[int, int, int, int]) -> np.ndarray:
        """(K, r1 - r0, c1 - c0) even-odd fill of rows r0:r1, columns c0:c1 from the kernel's
        scanline crossings (the parity run along each row)."""
        w0, w1, v0, v1 = window
        odd = np.empty((poly.shape[0], w1 - w0, v1 - v0 + 1), dtype=bool)
        for k in range(poly.shape[0]):
            for r in range(w0, w1):
                _row_crossings(
                    poly, k, origin[1] + cell * r, cell, origin[0], v0, v1, odd[k, r - w0]
                )
        return np.logical_xor.accumulate(odd[..., : v1 - v0], axis=2)

    r0, r1 = sorted((r0, r1))
    c0, c1 = sorted((c0, c1))
    c = flat_model(8, 0.3).build((dx, dy), 900.0)
    poly = contour_polylines(c, 64)
    shape, cell, origin = (40, 50), 12.0, (-310.0, -250.0)
    whole = fill((0, shape[0], 0, shape[1]))
    part = fill((r0, r1, c0, c1))
    np.testing.assert_array_equal(part, whole[:, r0:r1, c0:c1])
    g = density_grid(c, shape, cell, origin)
    k = c.n_contours
    band = np.where(whole.any(axis=0), np.argmax(whole, axis=0), k)  # first containing contour
    xs = origin[0] + cell * np.arange(shape[1]) - c.origin_m[0]
    ys = origin[1] + cell * np.arange(shape[0]) - c.origin_m[1]
    phi = np.arctan2(ys[:, None], xs[None, :])
    sector = np.floor(((phi - c.ray_angles_rad[0]) % (2 * math.pi)) / (2 * math.pi / 8))
    ids = sector.astype(np.int64) % 8 * (k + 1) + band
    counts = np.bincount(ids.ravel(), minlength=8 * (k + 1)).reshape(8, k + 1)[:, :k]
    mass = np.where(counts > 0, np.diff(np.concatenate([[0.0], c.levels]))[None, :] / 8, 0.0)
    if mass.sum() == 0.0:
        assert not g.any()
        return
    per = np.zeros((8, k + 1))
    per[:, :k] = np.where(counts > 0, mass / np.maximum(counts, 1), 0.0) / mass.sum()
    np.testing.assert_array_equal(g, per.ravel()[ids])


def test_resample_curves_on_flat_terrain() -> None:
    """Fig. 2(b) observations: resample_curves gives (n, K, 2) points of the spline at absolute
    angles 2 pi i / n; on flat terrain they lie at V_k t in those directions (within the spline
    bound), whatever the model's ray offset; at the model's own rays it returns the control
    points."""
    lkp = np.array([20.0, -10.0])
    c = flat_model(16, 0.3).build(lkp, 1200.0)
    for n in (7, 24):
        got = resample_curves(c, n)
        assert got.shape == (n, 10, 2)
        a = 2 * math.pi * np.arange(n) / n
        want = (
            lkp
            + (V_CHILD * 1200.0)[None, :, None] * np.stack([np.cos(a), np.sin(a)], -1)[:, None, :]
        )
        err = np.linalg.norm(got - want, axis=-1) / (V_CHILD * 1200.0)[None, :]
        assert err.max() <= spline_bound(16) * 1.5
    own = flat_model(16, 0.0).build(lkp, 1200.0)
    np.testing.assert_allclose(resample_curves(own, 16), own.points_m, atol=1e-9)


# ================================================================= configuration and errors
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        (dict(n_rays=2), "n_rays"),
        (dict(n_rays=16.5), "n_rays"),  # 16.0 (a TOML float) is accepted
        (dict(levels=(0.5, 0.4)), "levels"),
        (dict(levels=(0.0, 0.5)), "levels"),
        (dict(levels=(0.5, 1.5)), "levels"),
        (dict(levels=()), "levels"),
        (dict(ray_offset_rad=float("nan")), "ray_offset_rad"),
        (dict(max_change_pct=0.0), "max_change_pct"),
        (dict(max_change_pct=-1.0), "max_change_pct"),
        (dict(max_change_pct=float("nan")), "max_change_pct"),
        (dict(max_iterations=0), "max_iterations"),
        (dict(relax_after=0), "relax_after"),
        (dict(slope_sample_spacing_m=0.0), "slope_sample_spacing_m"),
        (dict(slope_sample_spacing_m=float("inf")), "slope_sample_spacing_m"),
        (dict(contour_samples=4), "contour_samples"),
    ],
)
def test_config_rejects_bad_fields(kwargs: dict[str, object], field: str) -> None:
    """§III-B settings (N rays >= 3, increasing levels, Delta d_max > 0 of Eq. (7), ...): invalid
    values raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        PredictionConfig(**kwargs)


def test_model_rejects_bad_speeds() -> None:
    """Table III: one contour speed per level, finite, >= 0 and non-decreasing; V_max > 0."""
    hm = HeightMap.flat((5, 7), 10.0)
    with pytest.raises(ValueError, match="contour_speeds_mps"):
        IsoprobabilityModel.from_profile(hm, CHILD_1_6, contour_speeds_mps=V_CHILD[:-1])
    for bad in (V_CHILD[::-1], np.r_[-0.1, V_CHILD[1:]], np.r_[V_CHILD[:-1], np.nan]):
        with pytest.raises(ValueError, match="contour_speeds_mps"):
            IsoprobabilityModel(heightmap=hm, contour_speeds_mps=bad, max_speed_mps=0.28)
    with pytest.raises(ValueError, match="max_speed_mps"):
        IsoprobabilityModel(heightmap=hm, contour_speeds_mps=V_CHILD, max_speed_mps=0.0)


def test_build_and_propagate_reject_bad_input() -> None:
    """§III-A: the LKP must be a finite (x, y) point and time cannot run backwards (t >= the
    LKP time; propagation to an earlier time)."""
    m = flat_model(8, 0.0)
    for origin in ((float("nan"), 0.0), (0.0, 0.0, 0.0), (float("inf"), 1.0)):
        with pytest.raises(ValueError, match="origin_m"):
            m.build(origin, 100.0)
    with pytest.raises(ValueError, match="t_s"):
        m.build((0.0, 0.0), 100.0, origin_time_s=200.0)
    c = m.build((0.0, 0.0), 600.0)
    with pytest.raises(ValueError, match="t_s"):
        m.propagate(c, 599.0)
    with pytest.raises(ValueError, match="t_s"):
        m.propagate(c, float("nan"))


def test_random_ray_offset() -> None:
    """§V-A: "separate them uniformly, and randomly select the angular position of the resulting
    ray set": offset uniform in [0, 2 pi / N), reproducible per seed; an rng is required."""
    m = flat_model(10, None)
    with pytest.raises(ValueError, match="rng"):
        m.build((0.0, 0.0), 100.0)
    a = m.ray_angles(np.random.default_rng(1))
    np.testing.assert_array_equal(a, m.ray_angles(np.random.default_rng(1)))
    np.testing.assert_allclose(np.diff(a), 2 * math.pi / 10)
    offs = np.array([m.ray_angles(np.random.default_rng(s))[0] for s in range(200)])
    assert offs.min() >= 0.0 and offs.max() < 2 * math.pi / 10
    assert offs.std() == pytest.approx((2 * math.pi / 10) / math.sqrt(12.0), rel=0.15)


@pytest.mark.parametrize("n_rays", [3, 5, 16, 40])
def test_contour_spline_matches_scipy_periodic_cubic_spline(n_rays: int) -> None:
    """§III-A: contours are periodic cubic splines through the control points. Our cached
    linear operator must equal SciPy's periodic ``CubicSpline`` parametrised by ray angle, for
    the polylines and for the resampling at absolute angles."""
    from scipy.interpolate import CubicSpline

    hm = HeightMap.generate(np.random.default_rng(3), shape=(129, 161), cell_size_m=8.0)
    model = IsoprobabilityModel.from_profile(hm, CHILD_1_6, PredictionConfig(n_rays=n_rays))
    c = model.build((0.0, 0.0), 1800.0, rng=np.random.default_rng(n_rays))
    tau = np.append(c.ray_angles_rad, c.ray_angles_rad[0] + 2 * np.pi)
    ref = CubicSpline(tau, np.concatenate([c.points_m, c.points_m[:1]]), axis=0, bc_type="periodic")
    t_poly = c.ray_angles_rad[0] + 2 * np.pi * np.arange(64) / 64
    np.testing.assert_allclose(contour_polylines(c, 64), ref(t_poly).transpose(1, 0, 2), atol=1e-9)
    t_obs = c.ray_angles_rad[0] + (2 * np.pi * np.arange(16) / 16 - c.ray_angles_rad[0]) % (
        2 * np.pi
    )
    np.testing.assert_allclose(resample_curves(c, 16), ref(t_obs), atol=1e-9)
