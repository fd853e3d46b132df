"""Episode metrics computed beside the env: the probability mass the team swept.

Between two changes of the prediction (a propagation, a re-wrap or a clue relocation) the
curves define a probability map (:meth:`wisar_env.core.coverage.CoverageGrid.density`). A cell
is swept when a robot's detection disc passes over its centre; the mass swept in that *epoch*
is the map's total over swept cells, in [0, 1]. The episode's figure is the mean over its
epochs: how much of the predicted probability the team covered, on average, before the
prediction moved on. The grid and the sweep are :mod:`wisar_env.core.coverage`'s swept mass
(exact and binary, on cells of ``max(R, terrain cell)``), not the reward's coverage gain
(fractional, decayed; that module says why they differ).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import arg
from wisar_env.core.coverage import CoverageGrid, collect_swept_mass

__all__ = ["SweptMass"]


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
            config, heightmap = raw_env.config, world.snapshot().heightmap

            def version() -> int:
                return int(world.snapshot().prediction_version)

            def curves() -> Any:
                return world.snapshot().curves

        self._radius = float(config.robots.target_detection_radius_m)
        self._grid = CoverageGrid.from_origin(
            heightmap.origin_m, heightmap.size_m, max(self._radius, heightmap.cell_size_m)
        )
        self._version_of, self._curves_of = version, curves
        self._version = -1
        self._epochs: list[float] = []
        self._density: NDArray[np.float64] = np.zeros(self._grid.shape)

    def _refresh(self) -> None:
        self._version = int(self._version_of())
        self._density = self._grid.density(self._curves_of())
        self._epochs.append(0.0)

    def update(self, before_m: NDArray[np.float64], after_m: NDArray[np.float64]) -> None:
        """Count the cells swept by the step ``before -> after`` (robot positions, (n, 2))."""
        if self._version < 0:
            self._refresh()
        grid = self._grid
        ox, oy = grid.origin_m
        self._epochs[-1] += collect_swept_mass(arg(before_m), arg(after_m), self._radius,
                                               grid.cell_size_m, ox, oy, self._density)  # fmt: skip
        if int(self._version_of()) != self._version:
            self._refresh()

    @property
    def total(self) -> float:
        """Mean over epochs of the mass swept in each (0 before the first step)."""
        return float(np.mean(self._epochs)) if self._epochs else 0.0
