"""Tests for wisar_env.terrain (height map, obstacles, layout validation)."""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from wisar_env.layout import validate_layout
from wisar_env.terrain import HeightMap, Obstacles

ROWS, COLS = 7, 11
CS = 2.5
ORIGIN = (10.0, -4.0)


def asym() -> np.ndarray:
    """7 x 11 array whose value encodes its index: h[r, c] = 100 r + c."""
    return 100.0 * np.arange(ROWS)[:, None] + np.arange(COLS)[None, :]


def hm_asym() -> HeightMap:
    return HeightMap.from_array(asym(), CS, ORIGIN)


def centre(r: int, c: int) -> tuple[float, float]:
    return (ORIGIN[0] + c * CS, ORIGIN[1] + r * CS)


# ------------------------------------------------------------------ HeightMap basics
def test_geometry_properties() -> None:
    hm = hm_asym()
    assert hm.shape == (7, 11)
    assert hm.extent_m == (10.0, 10.0 + 10 * CS, -4.0, -4.0 + 6 * CS)
    assert hm.size_m == (25.0, 15.0)
    assert hm.heights_m.dtype == np.float64
    assert not hm.heights_m.flags.writeable


def test_stores_a_copy() -> None:
    arr = asym()
    hm = HeightMap.from_array(arr, CS)
    arr[0, 0] = 1e6
    assert hm.heights_m[0, 0] == 0.0
    with pytest.raises(ValueError):
        hm.heights_m[0, 0] = 1.0


def test_from_array_centres_map() -> None:
    hm = HeightMap.from_array(asym(), 2.0)
    assert hm.origin_m == (-10.0, -6.0)
    assert hm.extent_m == (-10.0, 10.0, -6.0, 6.0)


def test_known_asymmetric_cell() -> None:
    hm = hm_asym()
    assert hm.sample(centre(1, 3)) == pytest.approx(103.0)
    assert hm.sample(np.array(centre(1, 3))).shape == ()


def test_sample_at_cell_centres_equals_array() -> None:
    hm = hm_asym()
    cc, rr = np.meshgrid(np.arange(COLS), np.arange(ROWS))
    pts = np.stack([ORIGIN[0] + cc * CS, ORIGIN[1] + rr * CS], axis=-1)
    np.testing.assert_allclose(hm.sample(pts), asym(), rtol=0, atol=1e-9)


def test_sample_bilinear_midpoints() -> None:
    hm = hm_asym()
    x, y = centre(2, 4)
    np.testing.assert_allclose(
        hm.sample([[x + CS / 2, y], [x, y + CS / 2], [x + CS / 4, y + 3 * CS / 4]]),
        [204.5, 254.0, 204.0 + 0.25 + 75.0],
    )


def test_sample_clamps_outside_extent() -> None:
    hm = hm_asym()
    xmin, xmax, ymin, ymax = hm.extent_m
    pts = [
        [xmin - 100.0, ymin - 100.0],
        [xmax + 5.0, ymax + 1e9],
        [xmin - 1.0, centre(3, 0)[1]],
        [centre(0, 7)[0], ymax + 3.0],
        [xmax, ymax],
    ]
    np.testing.assert_allclose(hm.sample(pts), [0.0, 610.0, 300.0, 607.0, 610.0])


def test_sample_shapes_and_bad_points() -> None:
    hm = hm_asym()
    assert hm.sample(np.zeros((3, 4, 2))).shape == (3, 4)
    assert hm.sample(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(ValueError, match=r"points_m must have shape \(\.\.\., 2\)"):
        hm.sample(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="points_m must be finite"):
        hm.sample([[0.0, 0.0], [np.nan, 1.0]])
    with pytest.raises(ValueError, match="points_m must be finite"):
        hm.gradient([[np.inf, 0.0]])


@settings(max_examples=40, deadline=None)
@given(
    sx=st.floats(-2.0, 2.0),
    sy=st.floats(-2.0, 2.0),
    h0=st.floats(-100.0, 100.0),
    uv=arrays(np.float64, (16, 2), elements=st.floats(0.0, 1.0)),
)
def test_plane_sample_exact(sx: float, sy: float, h0: float, uv: np.ndarray) -> None:
    hm = HeightMap.plane((sx, sy), shape=(ROWS, COLS), cell_size_m=CS, height_m=h0)
    xmin, xmax, ymin, ymax = hm.extent_m
    pts = np.stack([xmin + uv[:, 0] * (xmax - xmin), ymin + uv[:, 1] * (ymax - ymin)], -1)
    expect = h0 + sx * pts[:, 0] + sy * pts[:, 1]
    np.testing.assert_allclose(hm.sample(pts), expect, rtol=0, atol=1e-9)
    np.testing.assert_allclose(hm.gradient(pts), np.broadcast_to([sx, sy], (16, 2)), atol=1e-9)


def test_plane_layout_and_gradient_outside() -> None:
    hm = HeightMap.plane((0.5, -0.25), shape=(ROWS, COLS), cell_size_m=CS, origin_m=ORIGIN)
    assert hm.heights_m[1, 3] == pytest.approx(0.5 * centre(1, 3)[0] - 0.25 * centre(1, 3)[1])
    xmin, xmax, ymin, ymax = hm.extent_m
    g = hm.gradient([[xmin - 1.0, ymin + 1.0], [xmin + 1.0, ymax + 1.0], [xmax + 1, ymin - 1]])
    np.testing.assert_allclose(g, [[0.0, -0.25], [0.5, 0.0], [0.0, 0.0]])
    assert hm.gradient(np.zeros((2, 3, 2))).shape == (2, 3, 2)


def test_contains_inclusive() -> None:
    hm = hm_asym()
    xmin, xmax, ymin, ymax = hm.extent_m
    got = hm.contains([[xmin, ymin], [xmax, ymax], [xmin - 1e-9, ymin], [xmax, ymax + 1e-9]])
    assert got.tolist() == [True, True, False, False]


def test_flat_and_pickle() -> None:
    hm = HeightMap.flat(shape=(ROWS, COLS), cell_size_m=CS, height_m=12.0)
    assert np.all(hm.heights_m == 12.0)
    assert hm.sample([[0.0, 0.0], [1e4, -1e4]]).tolist() == [12.0, 12.0]
    hm2 = pickle.loads(pickle.dumps(hm_asym()))
    assert hm2.sample(centre(1, 3)) == pytest.approx(103.0)
    assert hm2.origin_m == ORIGIN and not hm2.heights_m.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"heights_m": np.zeros(5)}, ValueError, "heights_m must be 2-D"),
        ({"heights_m": np.zeros((1, 5))}, ValueError, "at least 2 x 2"),
        ({"heights_m": np.array([["a", "b"], ["c", "d"]])}, TypeError, "heights_m"),
        ({"cell_size_m": 0.0}, ValueError, "cell_size_m must be > 0"),
        ({"cell_size_m": -1.0}, ValueError, "cell_size_m must be > 0"),
        ({"cell_size_m": np.nan}, ValueError, "cell_size_m must be finite"),
        ({"origin_m": (0.0, np.inf)}, ValueError, "origin_m must be finite"),
        ({"origin_m": (0.0,)}, ValueError, "origin_m must be a pair"),
    ],
)
def test_heightmap_validation(kwargs: dict, exc: type, match: str) -> None:
    args = {"heights_m": asym(), "cell_size_m": CS, "origin_m": ORIGIN, **kwargs}
    with pytest.raises(exc, match=match):
        HeightMap(**args)


def test_non_finite_cells_counted() -> None:
    h = asym()
    h[2, 5] = np.nan
    h[4, 1] = np.inf
    with pytest.raises(ValueError, match=r"2 non-finite cell\(s\), first at \(2, 5\)"):
        HeightMap.from_array(h, CS)


# ------------------------------------------------------------------ generate
def slope_stats_deg(hm: HeightMap, rng: np.random.Generator, n: int = 4000) -> np.ndarray:
    """Slopes between end points of random 100-500 m lines inside the map, degrees."""
    xmin, xmax, ymin, ymax = hm.extent_m
    length = rng.uniform(100.0, 500.0, n)
    theta = rng.uniform(0.0, 2 * np.pi, n)
    a = rng.uniform([xmin + 500, ymin + 500], [xmax - 500, ymax - 500], (n, 2))
    b = a + np.stack([length * np.cos(theta), length * np.sin(theta)], -1)
    return np.degrees(np.arctan(np.abs(hm.sample(b) - hm.sample(a)) / length))


def test_generate_default_grid_and_slopes() -> None:
    hm = HeightMap.generate(np.random.default_rng(7))
    assert hm.shape == (513, 513)
    assert hm.cell_size_m == pytest.approx(3000.0 / 513)
    assert hm.heights_m.min() == 0.0
    assert hm.heights_m.max() - hm.heights_m.min() == pytest.approx(250.0, abs=1e-9)
    slopes = slope_stats_deg(hm, np.random.default_rng(0))
    # Measured over 60 seeds: per-seed median 3.5-6.2 deg, 99th percentile 14-24 deg.
    assert 2.5 < np.median(slopes) < 9.0
    assert 8.0 < np.percentile(slopes, 99) < 35.0
    assert slopes.max() < 60.0


def test_generate_deterministic_and_seed_dependent() -> None:
    kw: dict[str, Any] = {"shape": (33, 65), "cell_size_m": 10.0}
    a = HeightMap.generate(np.random.default_rng(3), **kw)
    b = HeightMap.generate(np.random.default_rng(3), **kw)
    c = HeightMap.generate(np.random.default_rng(4), **kw)
    np.testing.assert_array_equal(a.heights_m, b.heights_m)
    assert not np.allclose(a.heights_m, c.heights_m)


@pytest.mark.parametrize("relief", [0.5, 17.0, 250.0])
@pytest.mark.parametrize("shape", [(7, 11), (40, 25)])
def test_generate_relief_and_shape(relief: float, shape: tuple[int, int]) -> None:
    hm = HeightMap.generate(np.random.default_rng(1), shape=shape, relief_m=relief)
    assert hm.shape == shape
    assert np.ptp(hm.heights_m) == pytest.approx(relief, abs=1e-9)
    assert hm.heights_m.min() == 0.0


def test_generate_roughness_smoother_and_flat() -> None:
    kw: dict[str, Any] = {"shape": (64, 96), "cell_size_m": 10.0, "relief_m": 100.0}
    rough = HeightMap.generate(np.random.default_rng(2), roughness=1.0, **kw).heights_m
    smooth = HeightMap.generate(np.random.default_rng(2), roughness=4.0, **kw).heights_m
    assert np.abs(np.diff(smooth, axis=1)).mean() < 0.5 * np.abs(np.diff(rough, axis=1)).mean()
    flat = HeightMap.generate(np.random.default_rng(2), **{**kw, "relief_m": 0.0})
    assert np.all(flat.heights_m == 0.0)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"roughness": 0.9}, ValueError, r"roughness must be in \[1, 4\]"),
        ({"roughness": 4.1}, ValueError, r"roughness must be in \[1, 4\]"),
        ({"relief_m": -1.0}, ValueError, "relief_m must be >= 0"),
        ({"relief_m": np.nan}, ValueError, "relief_m must be finite"),
        ({"shape": (1, 5)}, ValueError, "shape must be at least"),
        ({"shape": (5.0, 5)}, TypeError, "shape must be"),
    ],
)
def test_generate_validation(kwargs: dict, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        HeightMap.generate(np.random.default_rng(0), **kwargs)


def test_generate_needs_generator() -> None:
    with pytest.raises(TypeError, match=r"rng must be a numpy\.random\.Generator"):
        HeightMap.generate(0)  # type: ignore[arg-type]


# ------------------------------------------------------------------ file loaders
def test_npy_round_trip(tmp_path: Path) -> None:
    p = tmp_path / "h.npy"
    np.save(p, asym())
    hm = HeightMap.from_file(p, cell_size_m=CS, origin_m=ORIGIN)
    np.testing.assert_array_equal(hm.heights_m, asym())
    assert hm.sample(centre(1, 3)) == pytest.approx(103.0)
    assert HeightMap.from_file(str(p), cell_size_m=2.0).origin_m == (-10.0, -6.0)
    with pytest.raises(ValueError, match="cell_size_m is required"):
        HeightMap.from_file(p)


def test_npz_round_trip(tmp_path: Path) -> None:
    p = tmp_path / "h.npz"
    np.savez(p, elevation=asym(), cell_size_m=CS, origin_m=np.array(ORIGIN))
    hm = HeightMap.from_file(p)
    np.testing.assert_array_equal(hm.heights_m, asym())
    assert (hm.cell_size_m, hm.origin_m) == (CS, ORIGIN)
    assert HeightMap.from_file(p, cell_size_m=1.0).cell_size_m == 1.0
    q = tmp_path / "g.npz"
    np.savez(q, heights_m=asym(), cell_size_m=2.0)
    assert HeightMap.from_file(q).origin_m == (-10.0, -6.0)
    r = tmp_path / "bad.npz"
    np.savez(r, z=asym(), cell_size_m=2.0)
    with pytest.raises(ValueError, match="'elevation' or 'heights_m'"):
        HeightMap.from_file(r)
    np.savez(r, elevation=asym())
    with pytest.raises(ValueError, match="cell_size_m"):
        HeightMap.from_file(r)


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"nope\.npy"):
        HeightMap.from_file(tmp_path / "nope.npy", cell_size_m=1.0)
    bad = tmp_path / "h.csv"
    bad.write_text("1,2\n3,4\n")
    with pytest.raises(ValueError, match=r"allowed: \('.npy', '.npz', '.tif', '.tiff'\)"):
        HeightMap.from_file(bad, cell_size_m=1.0)
    p = tmp_path / "h3.npy"
    np.save(p, np.zeros((2, 3, 4)))
    with pytest.raises(ValueError, match="must be 2-D, got ndim=3"):
        HeightMap.from_file(p, cell_size_m=1.0)
    h = asym()
    h[3, 2] = np.nan
    np.save(p, h)
    with pytest.raises(ValueError, match=r"heights_m must be finite: 1 non-finite.*\(3, 2\)"):
        HeightMap.from_file(p, cell_size_m=1.0)
    np.save(p, asym())
    with pytest.raises(ValueError, match="cell_size_m must be > 0"):
        HeightMap.from_file(p, cell_size_m=0.0)
    q = tmp_path / "h.npz"
    np.savez(q, elevation=asym(), cell_size_m=-2.0)
    with pytest.raises(ValueError, match="cell_size_m must be > 0"):
        HeightMap.from_file(q)


def test_geotiff(tmp_path: Path) -> None:
    rasterio = pytest.importorskip("rasterio")
    from rasterio.transform import Affine

    north_up = asym()[::-1].astype(np.float32)  # row 0 = northernmost
    west, north = 500.0, 2000.0
    profile = {
        "driver": "GTiff",
        "height": ROWS,
        "width": COLS,
        "count": 1,
        "dtype": "float32",
        "crs": "EPSG:32633",
        "transform": Affine(CS, 0.0, west, 0.0, -CS, north),
        "nodata": -9999.0,
    }
    good = tmp_path / "good.tif"
    with rasterio.open(good, "w", **profile) as ds:
        ds.write(north_up, 1)
    hm = HeightMap.from_file(good)
    np.testing.assert_array_equal(hm.heights_m, asym())
    assert hm.cell_size_m == CS
    assert hm.origin_m == (west + CS / 2, north - ROWS * CS + CS / 2)
    assert HeightMap.from_file(good, origin_m=(0.0, 0.0)).origin_m == (0.0, 0.0)

    holes = north_up.copy()
    holes[0, 0] = holes[2, 3] = -9999.0
    bad = tmp_path / "bad.TIFF"
    with rasterio.open(bad, "w", **profile) as ds:
        ds.write(holes, 1)
    with pytest.raises(ValueError, match="2 nodata cell"):
        HeightMap.from_file(bad)

    rect = tmp_path / "rect.tif"
    with rasterio.open(rect, "w", **{**profile, "transform": Affine(2.0, 0, 0, 0, -3.0, 0)}) as ds:
        ds.write(north_up, 1)
    with pytest.raises(ValueError, match="square pixels"):
        HeightMap.from_file(rect)

    # the size cap is read from the header: one cell fewer than the raster is refused
    with pytest.raises(ValueError, match=rf"{ROWS} x {COLS} cells, more than max_cells"):
        HeightMap.from_file(good, max_cells=ROWS * COLS - 1)
    assert HeightMap.from_file(good, max_cells=ROWS * COLS).shape == (ROWS, COLS)


# ------------------------------------------------------------------ Obstacles
def obs3() -> Obstacles:
    return Obstacles.from_lists([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0]], [1.0, 2.0, 5.0],
                                [True, False, False])  # fmt: skip


def test_obstacles_basics() -> None:
    o = obs3()
    assert len(o) == 3
    assert o.known.tolist() == [True, False, False]
    assert not o.centers_m.flags.writeable and not o.known.flags.writeable
    assert len(Obstacles.empty()) == 0
    assert Obstacles.from_lists([[1.0, 2.0]], 3.0).known.tolist() == [True]
    assert Obstacles.from_lists([], []).centers_m.shape == (0, 2)
    k = o.select(o.known)
    assert len(k) == 1 and k.radii_m.tolist() == [1.0]
    assert o.select([2, 0]).radii_m.tolist() == [5.0, 1.0]
    m = o.mark_known(1)
    assert m.known.tolist() == [True, True, False]
    assert o.known.tolist() == [True, False, False]
    assert o.mark_known(np.array([False, False, True])).known.tolist() == [True, False, True]
    p = pickle.loads(pickle.dumps(o))
    assert p.known.tolist() == o.known.tolist() and not p.radii_m.flags.writeable


def test_obstacles_geometry_numbers() -> None:
    o = obs3()
    pts = np.array([[0.5, 0.0], [13.0, 4.0], [0.0, 25.0], [0.0, 26.0]])
    expect = [
        [-0.5, 7.5, np.hypot(0.5, 20) - 5],
        [np.hypot(13, 4) - 1, 3.0, np.hypot(13, 16) - 5],
        [24, np.hypot(10, 25) - 2, 0],
        [25, np.hypot(10, 26) - 2, 1],
    ]
    np.testing.assert_allclose(o.signed_distance(pts), expect)
    assert o.contains(pts).tolist() == [True, False, False, False]
    assert o.contains(pts, margin_m=1.5).tolist() == [True, False, True, True]
    assert o.contains(np.zeros((2, 3, 2))).shape == (2, 3)
    e = Obstacles.empty()
    assert e.signed_distance(pts).shape == (4, 0)
    assert e.contains(pts).tolist() == [False] * 4


@pytest.mark.parametrize(
    ("args", "exc", "match"),
    [
        (([[0, 0, 0]], [1.0], [True]), ValueError, r"centers_m must have shape \(n, 2\)"),
        (([[0, 0]], [1.0, 2.0], [True]), ValueError, r"radii_m must have shape \(1,\)"),
        (([[0, 0]], [1.0], [True, False]), ValueError, r"known must have shape \(1,\)"),
        (([[0, 0]], [1.0], [1]), TypeError, "known must be a bool array"),
        (([[0, 0], [1, np.nan]], [1.0, 1.0], [True, True]), ValueError, r"centers_m\[1\]"),
        (([[0, 0], [5, 5]], [1.0, 0.0], [True, True]), ValueError, r"radii_m\[1\]=0.0 must"),
        (([[0, 0]], [-2.0], [True]), ValueError, r"radii_m\[0\]=-2.0 must be finite and > 0"),
    ],
)
def test_obstacles_validation(args: tuple, exc: type, match: str) -> None:
    with pytest.raises(exc, match=match):
        Obstacles(*(np.asarray(a) for a in args))


def test_obstacles_bad_selectors() -> None:
    o = obs3()
    with pytest.raises(ValueError, match=r"indices must be in \[-3, 2\]"):
        o.mark_known(3)
    with pytest.raises(ValueError, match=r"bool mask must have shape \(3,\)"):
        o.select(np.array([True, False]))
    with pytest.raises(TypeError, match="mask must be an int index"):
        o.select(np.array([0.5]))
    with pytest.raises(ValueError, match="margin_m must be >= 0"):
        o.contains([0.0, 0.0], margin_m=-1.0)


# ------------------------------------------------------------------ validate_layout
def layout_map() -> HeightMap:
    return HeightMap.flat(shape=(21, 41), cell_size_m=1.0)  # x in [-20, 20], y in [-10, 10]


def test_validate_layout_ok() -> None:
    obs = Obstacles.from_lists([[0.0, 0.0], [10.0, 0.0]], [1.0, 2.0], [True, False])
    out = validate_layout(layout_map(), obs, [[5.0, 5.0], [-5.0, -5.0]], (3.0, 3.0))
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, [[5.0, 5.0], [-5.0, -5.0]])
    assert validate_layout(layout_map(), Obstacles.empty(), [], [0.0, 0.0]).shape == (0, 2)
    # A shelter exactly on an obstacle edge is allowed; the LKP there is not.
    assert validate_layout(layout_map(), obs, [[1.0, 0.0]], [5.0, 5.0]).shape == (1, 2)


@pytest.mark.parametrize(
    ("shelters", "lkp", "obs", "match"),
    [
        ([[5, 5]], [3, 3], [[0, 0], [30, 0]],
         r"obstacle_centers_m\[1\]=\(30, 0\) lies outside the map extent x in \[-20, 20\], "
         r"y in \[-10, 10\]"),
        ([[5, 5]], [25, 3], [[0, 0]], r"lkp_m=\(25, 3\) lies outside the map extent"),
        ([[5, 5]], [0.5, 0], [[-5, 0], [0, 0]],
         r"lkp_m=\(0.5, 0\) lies inside obstacle 1 \(obstacle_centers_m\[1\]=\(0, 0\), "
         r"obstacle_radii_m\[1\]=1; 0.5 m from the centre\)"),
        ([[5, 5]], [1, 0], [[0, 0]], r"lkp_m=\(1, 0\) lies inside obstacle 0"),
        ([[5, 5], [0, 11]], [3, 3], [[0, 0]], r"shelters_m\[1\]=\(0, 11\) lies outside"),
        ([[5, 5], [0.2, 0.1]], [3, 3], [[0, 0]], r"shelters_m\[1\]=\(0.2, 0.1\) lies inside obs"),
        ([5, 5], [3, 3], [[0, 0]], r"shelters_m must have shape \(m, 2\)"),
        ([[5, np.nan]], [3, 3], [[0, 0]], r"shelters_m\[0\]=\(5, nan\) must be finite"),
        ([[5, 5]], [np.inf, 3], [[0, 0]], r"lkp_m=\(inf, 3\) must be finite"),
        ([[5, 5]], [3, 3, 3], [[0, 0]], r"lkp_m must have shape \(2,\)"),
    ],
)  # fmt: skip
def test_validate_layout_errors(shelters: Any, lkp: Any, obs: Any, match: str) -> None:
    o = Obstacles.from_lists(obs, 1.0)
    with pytest.raises(ValueError, match=match):
        validate_layout(layout_map(), o, shelters, lkp)


def test_validate_layout_types() -> None:
    with pytest.raises(TypeError, match="heightmap must be a HeightMap"):
        validate_layout(None, Obstacles.empty(), [], [0, 0])  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="obstacles must be an Obstacles"):
        validate_layout(layout_map(), None, [], [0, 0])  # type: ignore[arg-type]
