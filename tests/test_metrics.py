"""The evaluator's swept-mass metric (baselines.metrics): the cells a step sweeps, their mass
summed once and zeroed, the mean over prediction epochs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from baselines.metrics import SweptMass, sweep, swept_cells
from wisar_env.contours import Curves, density_grid

ROWS, COLS = 10, 20  # 1 m cells, cell [0, 0] centred at the origin


def flat(cells: list[tuple[int, int]]) -> list[int]:
    return sorted({r * COLS + c for r, c in cells})


def seg(*pts: tuple[float, float]) -> np.ndarray:
    return np.array(pts, dtype=np.float64)


def test_swept_cells_of_a_crossing_by_hand() -> None:
    """A robot crossing from (2, 5) to (12, 5) with a 1 m radius sweeps row 5 from x = 1 to 13
    (the ends at exactly 1 m count) and rows 4 and 6 from x = 2 to 12 (the corners at
    sqrt(2) m do not); a parked robot its centre and 4 neighbours; cells off the grid are
    dropped and a cell two robots sweep comes once, the list ascending."""
    got = swept_cells(seg((2.0, 5.0)), seg((12.0, 5.0)), 1.0, 1.0, 0.0, 0.0, ROWS, COLS)
    want = flat([(5, x) for x in range(1, 14)] + [(r, x) for r in (4, 6) for x in range(2, 13)])
    assert got.tolist() == want and len(want) == 35
    parked = swept_cells(seg((7.0, 3.0)), seg((7.0, 3.0)), 1.0, 1.0, 0.0, 0.0, ROWS, COLS)
    assert parked.tolist() == flat([(3, 7), (2, 7), (4, 7), (3, 6), (3, 8)])
    corner = swept_cells(seg((0.0, 0.0)), seg((0.0, 0.0)), 1.0, 1.0, 0.0, 0.0, ROWS, COLS)
    assert corner.tolist() == flat([(0, 0), (1, 0), (0, 1)])
    two = swept_cells(seg((7.0, 3.0), (7.4, 3.0)), seg((7.0, 3.0), (8.0, 3.0)), 1.0, 1.0,
                      0.0, 0.0, ROWS, COLS)  # fmt: skip
    assert two.tolist() == flat([(3, 6), (3, 7), (3, 8), (3, 9), (2, 7), (4, 7), (2, 8), (4, 8)])
    off = swept_cells(seg((-50.0, 5.0)), seg((-40.0, 5.0)), 1.0, 1.0, 0.0, 0.0, ROWS, COLS)
    assert off.size == 0


def test_sweep_sums_the_swept_mass_once_and_zeroes_it() -> None:
    """The crossing above over a density with exact (dyadic) values: the sum of its 35 cells;
    those cells are zeroed, the rest untouched, and a second pass sweeps nothing."""
    d = np.arange(ROWS * COLS, dtype=np.float64).reshape(ROWS, COLS) / 1024.0
    before = d.copy()
    cells = swept_cells(seg((2.0, 5.0)), seg((12.0, 5.0)), 1.0, 1.0, 0.0, 0.0, ROWS, COLS)
    got = sweep(seg((2.0, 5.0)), seg((12.0, 5.0)), 1.0, 1.0, 0.0, 0.0, d)
    # row 5: 13 cells 100 + x (x = 1..13); rows 4 and 6: 80 + x, 120 + x (x = 2..12)
    assert got == (13 * 100 + 91 + 11 * 80 + 77 + 11 * 120 + 77) / 1024.0
    assert got == before.reshape(-1)[cells].sum()
    mask = np.zeros(ROWS * COLS, dtype=bool)
    mask[cells] = True
    assert np.all(d.reshape(-1)[mask] == 0.0)
    assert np.array_equal(d.reshape(-1)[~mask], before.reshape(-1)[~mask])
    assert sweep(seg((2.0, 5.0)), seg((12.0, 5.0)), 1.0, 1.0, 0.0, 0.0, d) == 0.0


def test_sweep_adds_as_numpy_over_many_cells() -> None:
    """Long sweeps (hundreds to thousands of cells) of random densities: the same float as
    numpy's pairwise sum over the ascending cells, bit for bit."""
    rng = np.random.default_rng(7)
    for _ in range(50):
        d = rng.random((80, 90)) * 10.0 ** rng.integers(-8, 0, (80, 90))
        s = rng.uniform(0.0, 80.0, (4, 2))
        e = s + rng.normal(0.0, 20.0, (4, 2))
        radius = float(rng.uniform(0.5, 8.0))
        cells = swept_cells(s, e, radius, 1.0, 0.0, 0.0, 80, 90)
        want = d.reshape(-1)[cells].sum()
        assert sweep(s, e, radius, 1.0, 0.0, 0.0, d) == want


def disc_curves(centre: tuple[float, float], radius: float, n_rays: int = 8) -> Curves:
    ang = 0.1 + 2.0 * np.pi * np.arange(n_rays) / n_rays
    pts = np.asarray(centre) + radius * np.stack([np.cos(ang), np.sin(ang)], -1)[:, None, :]
    return Curves(
        origin_m=np.asarray(centre, dtype=float), origin_time_s=0.0, time_s=1.0,
        ray_angles_rad=ang, levels=np.array([1.0]), arc_m=np.full((n_rays, 1), radius),
        stopped=np.zeros((n_rays, 1), dtype=bool),
        iterations=np.zeros((n_rays, 1), dtype=np.int64), points_m=pts,
    )  # fmt: skip


def test_swept_mass_is_the_mean_over_epochs() -> None:
    """SweptMass: the mass of the density of the current curves over the cells swept since
    the last change of the prediction, a cell counted once an epoch; a new epoch (version
    change) starts from its own map; the total is the mean over epochs."""
    config = SimpleNamespace(robots=SimpleNamespace(target_detection_radius_m=1.0))
    hm = SimpleNamespace(cell_size_m=1.0, size_m=(COLS - 1.0, ROWS - 1.0), origin_m=(0.0, 0.0))
    version = [0]
    curves = [disc_curves((10.0, 5.0), 4.0), disc_curves((4.0, 4.0), 3.0)]
    m = SweptMass(version=lambda: version[0], curves=lambda: curves[version[0]],
                  config=config, heightmap=hm)  # fmt: skip
    assert m.total == 0.0
    grid0 = density_grid(curves[0], (ROWS, COLS), 1.0, (0.0, 0.0))
    a, b = seg((8.0, 5.0)), seg((12.0, 5.0))
    m.update(a, b)
    m.update(b, a)  # the same cells again: no more mass
    first = grid0.reshape(-1)[swept_cells(a, b, 1.0, 1.0, 0.0, 0.0, ROWS, COLS)].sum()
    assert first > 0.0 and m.total == first
    version[0] = 1
    c, e = seg((2.0, 4.0)), seg((2.0, 4.0))
    m.update(a, a)  # the step that sees the change still counts on the old map
    m.update(c, e)
    grid1 = density_grid(curves[1], (ROWS, COLS), 1.0, (0.0, 0.0))
    second = grid1.reshape(-1)[swept_cells(c, e, 1.0, 1.0, 0.0, 0.0, ROWS, COLS)].sum()
    assert second > 0.0 and m.total == (first + second) / 2.0
