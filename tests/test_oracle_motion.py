"""The oracle's own robot motion, coverage sweep and speed table (:mod:`tests.oracle.motion`)
against the core's kernels, on random cases: two implementations of the same rules."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from tests.oracle.motion import Grid, move_robots, speed_table, sweep_coverage
from wisar_env.core.coverage import CoverageGrid, coverage_sweep
from wisar_env.core.params import speed_quantile_table
from wisar_env.core.sensing import move_robots as core_move
from wisar_env.scenarios import make_config

EXTENT = (-100.0, 100.0, -80.0, 120.0)


def _case(seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    centers = rng.uniform(-90, 90, (6, 2))
    radii = rng.uniform(3, 25, 6)
    p0 = rng.uniform(-100, 100, (40, 2))
    far = np.hypot(*(p0[:, None] - centers).transpose(2, 0, 1)) > radii + 0.1
    p0 = p0[far.all(axis=1)]
    vel = rng.normal(0.0, 1.5, p0.shape)
    return p0, vel, centers, radii


@pytest.mark.parametrize("seed", range(6))
def test_the_oracle_moves_robots_as_the_core_does(seed: int) -> None:
    p0, vel, centers, radii = _case(seed)
    mine, centre, radius = move_robots(p0, vel, 10.0, 30.0, centers, radii, EXTENT)
    n = p0.shape[0]
    theirs, _, _ = core_move(p0, vel, np.full(n, 10.0), np.full(n, 30.0), centers, radii, EXTENT)
    for a, b in zip(mine, theirs, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9)
    slid = mine[0][:, 1] < 40.0 - 1e-9
    assert slid.any(), "no robot met an obstacle"
    ends = mine[3][:, 1]
    assert (np.hypot(*(ends[:, None] - centers).transpose(2, 0, 1)) >= radii - 1e-7).all()
    for k in range(2):  # the broad-phase circle holds every piece's ends
        for q in (mine[2][:, k], mine[3][:, k]):
            assert (np.hypot(*(q - centre).T) <= radius + 1e-9).all()


@pytest.mark.parametrize("seed", range(4))
def test_the_oracle_sweeps_coverage_as_the_core_does(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    grid, core_grid = Grid.over(EXTENT, 12.0), CoverageGrid.for_extent(EXTENT, 12.0)
    assert (grid.shape, grid.origin_m) == (core_grid.shape, core_grid.origin_m)
    density = rng.random(grid.shape)
    density /= density.sum()
    swept = rng.random(grid.shape) * (rng.random(grid.shape) < 0.3)
    starts = rng.uniform(-100, 100, (5, 2, 2))
    ends = starts + rng.normal(0, 20, starts.shape)
    gain, new, shares = sweep_coverage(grid, density, swept, starts, ends, 10.0)
    ref = coverage_sweep(core_grid, density, swept, starts, ends, 10.0)
    assert gain == pytest.approx(float(ref.gain), rel=1e-12, abs=1e-15)
    np.testing.assert_allclose(new, ref.swept, rtol=0, atol=1e-12)
    np.testing.assert_allclose(shares, ref.shares, rtol=1e-10, atol=1e-15)
    assert shares.sum() == pytest.approx(gain, rel=1e-12) and gain > 0.0


@pytest.mark.parametrize("scenario", ["paper_example", "tiny"])
def test_the_oracle_s_speed_table_is_the_core_s(scenario: str) -> None:
    target = make_config(scenario).target
    pdf = target.person_speed_pdf
    u, v = speed_table(pdf.mean_mps, pdf.std_mps, pdf.lower_mps, pdf.upper_mps)
    cu, cv = speed_quantile_table(target)
    np.testing.assert_array_equal(u, cu)
    np.testing.assert_allclose(v, cv, rtol=0, atol=1e-12)
    assert v[0] == pdf.lower_mps and v[-1] == pdf.upper_mps and (np.diff(v) >= 0).all()


def test_the_oracle_imports_nothing_from_the_core() -> None:
    for path in (Path(__file__).parent / "oracle").glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])  # fmt: skip
            bad = [m for m in names if m == "wisar_env.core" or m.startswith("wisar_env.core.")]
            assert not bad, f"{path.name} imports {bad}"
