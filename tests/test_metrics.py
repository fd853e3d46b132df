"""The evaluator's swept-mass metric (baselines.evaluation.metrics): the mass of the cells swept in
each prediction epoch, the mean over epochs (the sweep itself: tests/test_core_coverage.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from baselines.evaluation.metrics import SweptMass
from wisar_env.contours import Curves, density_grid
from wisar_env.core.coverage import swept_cells

ROWS, COLS = 10, 20  # 1 m cells, cell [0, 0] centred at the origin


def seg(*pts: tuple[float, float]) -> np.ndarray:
    return np.array(pts, dtype=np.float64)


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
