"""Episode metrics computed beside the env: the probability mass the team swept.

Between two changes of the prediction (a propagation or a clue relocation) the curves define a
probability map (:func:`wisar_env.prediction.density_grid`). A cell is swept when a robot's
detection disc passes over its centre; the mass swept in that *epoch* is the map's total over
swept cells, in [0, 1]. The episode's figure is the mean over its epochs: how much of the
predicted probability the team covered, on average, before the prediction moved on.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.prediction import density_grid

__all__ = ["SweptMass", "swept_cells"]


def swept_cells(
    starts_m: NDArray[np.float64],
    ends_m: NDArray[np.float64],
    radius_m: float,
    shape: tuple[int, int],
    cell_size_m: float,
    origin_m: NDArray[np.float64],
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Cells whose centres lie within ``radius_m`` of any segment ``start -> end``.

    Args:
        starts_m, ends_m: (n, 2) segment end points.
        shape: (rows, cols) of the grid (``[row, col] = [y, x]``).
        cell_size_m: grid spacing.
        origin_m: (2,) centre of cell [0, 0].

    Returns:
        ``(rows, cols)`` index arrays (with repeats) of the swept cells.
    """
    rows, cols = shape
    length = float(np.linalg.norm(ends_m - starts_m, axis=-1).max(initial=0.0))
    w = math.ceil((length + 2.0 * radius_m) / cell_size_m) + 2
    lo = np.floor((np.minimum(starts_m, ends_m) - radius_m - origin_m) / cell_size_m).astype(
        np.int64
    )
    off = np.arange(w)
    cc = lo[:, 0, None, None] + off[None, None, :]  # (n, 1, w) columns
    rr = lo[:, 1, None, None] + off[None, :, None]  # (n, w, 1) rows
    px = origin_m[0] + cc * cell_size_m
    py = origin_m[1] + rr * cell_size_m
    a = starts_m[:, None, None, :]
    d = (ends_m - starts_m)[:, None, None, :]
    dd = np.maximum((d * d).sum(-1), 1e-12)
    t = np.clip(((px - a[..., 0]) * d[..., 0] + (py - a[..., 1]) * d[..., 1]) / dd, 0.0, 1.0)
    dx = px - a[..., 0] - t * d[..., 0]
    dy = py - a[..., 1] - t * d[..., 1]
    hit = (
        (dx * dx + dy * dy <= radius_m * radius_m)
        & (rr >= 0)
        & (rr < rows)
        & (cc >= 0)
        & (cc < cols)
    )
    n_idx, r_i, c_i = np.nonzero(hit)
    return rr[n_idx, r_i, 0], cc[n_idx, 0, c_i]


class SweptMass:
    """Accumulates the mean per-epoch probability mass swept by the robots of one episode."""

    def __init__(
        self, raw_env: Any = None, *, version: Any = None, curves: Any = None,
        config: Any = None, heightmap: Any = None,
    ) -> None:  # fmt: skip
        """Track ``raw_env``'s world, or (without an env) ``version() -> int`` and
        ``curves() -> Curves`` on ``heightmap`` with ``config``'s detection radius (the
        batched evaluator)."""
        if raw_env is not None:
            world = raw_env.world
            config, heightmap = raw_env.config, world.state.heightmap

            def version() -> int:
                return int(world.state.prediction_version)

            def curves() -> Any:
                return world.state.curves

        hm = heightmap
        self._radius = float(config.robots.target_detection_radius_m)
        self._cell = max(self._radius, hm.cell_size_m)
        width, height = hm.size_m
        self._shape = (int(height // self._cell) + 1, int(width // self._cell) + 1)
        self._origin = np.asarray(hm.origin_m, dtype=np.float64)
        self._version_of, self._curves_of = version, curves
        self._version = -1
        self._epochs: list[float] = []
        self._density: NDArray[np.float64] = np.zeros(self._shape)

    def _refresh(self) -> None:
        self._version = int(self._version_of())
        self._density = density_grid(self._curves_of(), self._shape, self._cell, self._origin)
        self._epochs.append(0.0)

    def update(self, before_m: NDArray[np.float64], after_m: NDArray[np.float64]) -> None:
        """Count the cells swept by the step ``before -> after`` (robot positions, (n, 2))."""
        if self._version < 0:
            self._refresh()
        r, c = swept_cells(before_m, after_m, self._radius, self._shape, self._cell, self._origin)
        cells = np.unique(r * self._shape[1] + c)
        flat = self._density.reshape(-1)
        self._epochs[-1] += float(flat[cells].sum())
        flat[cells] = 0.0
        if int(self._version_of()) != self._version:
            self._refresh()

    @property
    def total(self) -> float:
        """Mean over epochs of the mass swept in each (0 before the first step)."""
        return float(np.mean(self._epochs)) if self._epochs else 0.0
