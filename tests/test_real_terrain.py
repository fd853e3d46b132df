"""Real terrain: projected DEMs in map coordinates or re-centred, and the shipped ``jacksboro``
tile and scenario."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import wisar_env
from wisar_env.real_terrain import JACKSBORO_TILE, jacksboro_heightmap
from wisar_env.terrain import HeightMap

UTM_ORIGIN = (712_010.0, 4_041_020.0)  # centre of cell [0, 0] of the synthetic DEM


def _utm_geotiff(path: Path, rows: int = 60, cols: int = 90, cell: float = 25.0) -> np.ndarray:
    """A north-up GeoTIFF in EPSG:32616 whose heights encode the (row, col) of each cell."""
    rasterio = pytest.importorskip(
        "rasterio", reason='needs the geo extra: pip install -e ".[geo]"'
    )
    from rasterio.transform import Affine

    south_up = 300.0 + np.add.outer(np.arange(rows) * 2.0, np.arange(cols) * 0.5)
    west, north = UTM_ORIGIN[0] - cell / 2, UTM_ORIGIN[1] - cell / 2 + rows * cell
    profile = {
        "driver": "GTiff", "height": rows, "width": cols, "count": 1, "dtype": "float32",
        "crs": "EPSG:32616", "transform": Affine(cell, 0.0, west, 0.0, -cell, north),
    }  # fmt: skip
    with rasterio.open(path, "w", **profile) as ds:
        ds.write(south_up[::-1].astype(np.float32), 1)  # GeoTIFF rows run north to south
    return south_up


def test_projected_geotiff_keeps_map_coordinates(tmp_path: Path) -> None:
    """Cell [r, c] of a UTM GeoTIFF lies at origin + (c, r) * cell, the heights south-up; the
    env runs with the LKP given in map coordinates."""
    path = tmp_path / "dem_utm.tif"
    south_up = _utm_geotiff(path)
    hm = HeightMap.from_file(path)
    assert hm.origin_m == pytest.approx(UTM_ORIGIN) and hm.cell_size_m == 25.0
    np.testing.assert_array_equal(hm.heights_m, south_up)
    # a cell centre samples to its own height: row 7, column 11
    np.testing.assert_allclose(hm.sample([[UTM_ORIGIN[0] + 11 * 25.0, UTM_ORIGIN[1] + 7 * 25.0]]),
                               [300.0 + 14.0 + 5.5])  # fmt: skip
    lkp = (UTM_ORIGIN[0] + 1100.0, UTM_ORIGIN[1] + 700.0)
    env = wisar_env.parallel_env("tiny", heightmap=hm, lkp_m=lkp, obstacle_centers_m=(),
                                 obstacle_radii_m=(), obstacle_known=(), shelters_m=())  # fmt: skip
    obs, _ = env.reset(seed=0)
    state = env.unwrapped.world.snapshot()
    assert np.all(hm.contains(state.robots_m)) and hm.contains(state.target_m)
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())


def test_projected_geotiff_recentred_on_request(tmp_path: Path) -> None:
    """``origin="center"`` puts the map's centre at (0, 0): a preset layout fits as it is."""
    path = tmp_path / "dem_utm.tif"
    south_up = _utm_geotiff(path)
    hm = HeightMap.from_file(path, origin="center")
    xmin, xmax, ymin, ymax = hm.extent_m
    assert (xmin + xmax, ymin + ymax) == pytest.approx((0.0, 0.0))
    assert (xmax - xmin, ymax - ymin) == pytest.approx((89 * 25.0, 59 * 25.0))
    np.testing.assert_array_equal(hm.heights_m, south_up)
    env = wisar_env.parallel_env("tiny", heightmap=hm)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="origin='center' and origin_m are exclusive"):
        HeightMap.from_file(path, origin="center", origin_m=(0.0, 0.0))
    with pytest.raises(ValueError, match="origin='middle' is invalid"):
        HeightMap.from_file(path, origin="middle")  # type: ignore[arg-type]


def test_layout_outside_a_georeferenced_map_says_what_to_do(tmp_path: Path) -> None:
    path = tmp_path / "dem_utm.tif"
    _utm_geotiff(path)
    hm = HeightMap.from_file(path)
    with pytest.raises(ValueError, match=r"lies outside .*origin='center'"):
        wisar_env.parallel_env("tiny", heightmap=hm)


def test_npz_tile_roundtrip_and_recentre(tmp_path: Path) -> None:
    """The same two modes for an ``.npz`` with an ``origin_m`` (numpy only, no rasterio)."""
    heights = np.arange(12.0).reshape(3, 4)
    path = tmp_path / "t.npz"
    np.savez(path, heights_m=heights, cell_size_m=10.0, origin_m=np.array(UTM_ORIGIN))
    assert HeightMap.from_file(path).origin_m == pytest.approx(UTM_ORIGIN)
    assert HeightMap.from_file(path, origin="center").origin_m == pytest.approx((-15.0, -10.0))


def test_shipped_tile_is_small_real_and_georeferenced() -> None:
    """The tile: < 2 MB, 151 x 151 cells of 20 m in UTM 16N, heights of the real place
    (508-747 m; the source DEM spans 236-1076 m), with its source and licence recorded."""
    assert JACKSBORO_TILE.stat().st_size < 2_000_000
    hm = jacksboro_heightmap()
    assert hm.shape == (151, 151) and hm.cell_size_m == 20.0
    assert hm.extent_m == pytest.approx((746_000.0, 749_000.0, 4_062_100.0, 4_065_100.0))
    assert 500.0 < hm.heights_m.min() < 520.0 and 740.0 < hm.heights_m.max() < 760.0
    with np.load(JACKSBORO_TILE) as z:
        assert "EPSG:32616" in str(z["crs"]) and "matplotlib licence" in str(z["licence"])
        assert "jacksboro_fault_dem.npz" in str(z["source"])
    centred = jacksboro_heightmap(origin="center")
    np.testing.assert_array_equal(centred.heights_m, hm.heights_m)
    assert centred.extent_m == pytest.approx((-1500.0, 1500.0, -1500.0, 1500.0))


def test_jacksboro_scenario_is_the_paper_setup_on_real_terrain() -> None:
    cfg = wisar_env.SCENARIOS["jacksboro"]
    paper = wisar_env.SCENARIOS["paper_example"]
    assert cfg.layout.lkp_m == pytest.approx((747_500.0, 4_063_600.0))
    offsets = np.subtract(cfg.layout.obstacle_centers_m, cfg.layout.lkp_m)
    np.testing.assert_allclose(offsets, paper.layout.obstacle_centers_m)
    assert cfg.robots == paper.robots and cfg.target == paper.target
    assert cfg.prediction == paper.prediction and cfg.episode == paper.episode
    env = wisar_env.parallel_env("jacksboro")
    obs, _ = env.reset(seed=3)
    assert len(obs) == 19
    assert all(env.observation_space(a).contains(o) for a, o in obs.items())
    slope = env.unwrapped.world.snapshot().heightmap.gradient(np.asarray([cfg.layout.lkp_m]))
    assert np.all(np.isfinite(slope))


def test_importing_the_package_reads_no_data_file() -> None:
    """``import wisar_env`` opens nothing under wisar_env/data; the real-terrain preset is
    read when first used, and it is the one real_terrain builds."""
    import subprocess
    import sys

    code = (
        "import builtins, io, numpy as np\n"
        "seen = []\n"
        "real_open, real_load = io.open, np.load\n"
        "def spy_open(f, *a, **k):\n"
        "    seen.append(str(f)); return real_open(f, *a, **k)\n"
        "def spy_load(f, *a, **k):\n"
        "    seen.append(str(f)); return real_load(f, *a, **k)\n"
        "builtins.open = io.open = spy_open\n"
        "np.load = spy_load\n"
        "import wisar_env\n"
        "names = tuple(wisar_env.SCENARIOS)\n"
        "before = [s for s in seen if '/data/' in s.replace(chr(92), '/')]\n"
        "cfg = wisar_env.SCENARIOS['jacksboro']\n"
        "after = [s for s in seen if '/data/' in s.replace(chr(92), '/')]\n"
        "print(len(before), len(after), 'jacksboro' in names, len(wisar_env.SCENARIOS))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before, after, listed, count = out.stdout.split()
    assert (before, listed) == ("0", "True")
    assert int(after) >= 1 and int(count) == 7


def test_the_lazy_presets_are_the_real_terrain_module_s() -> None:
    from wisar_env import SCENARIOS
    from wisar_env.real_terrain import real_terrain_scenarios
    from wisar_env.scenarios import REAL_TERRAIN_NAMES

    built = real_terrain_scenarios(SCENARIOS["paper_example"])
    assert tuple(built) == REAL_TERRAIN_NAMES
    assert SCENARIOS["jacksboro"].as_dict() == built["jacksboro"].as_dict()
    with pytest.raises(KeyError):
        SCENARIOS["nowhere"]
    with pytest.raises(TypeError):
        SCENARIOS["flat"] = SCENARIOS["tiny"]  # type: ignore[index]
