"""Shared team reward: one pure function per term, weights in :class:`RewardConfig`.

Per step, every agent receives the same reward

``r = find_reward + clue_reward + time_cost + coverage_reward``

* :func:`find_reward` - ``w_find`` on the step the target is detected (episode ends).
* :func:`clue_reward` - ``w_clue`` per clue found during the step.
* :func:`time_cost` - ``-w_time`` every step.
* :func:`coverage_reward` - ``w_coverage`` times the probability mass newly swept by the
  robots' target-detection discs (optional shaping, off by default). The mass comes from the
  density map derived from the curves (:func:`~wisar_env.prediction.density_grid`, on a
  coarse grid of ``coverage_cell_m`` cells, recomputed when the prediction changes). A cell
  already swept pays only for its still-unswept fraction (negative information), and at each
  prediction change every swept fraction is multiplied by ``coverage_decay`` (the person
  may have walked back in). The swept area of a robot over a step is the band ``2 R L`` of
  its path length ``L``, spread over points sampled along the path at <= 1/4 cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from wisar_env.config import RewardConfig
from wisar_env.prediction import Curves, density_grid

if TYPE_CHECKING:
    from wisar_env.world import StepEvents

__all__ = [
    "CoverageGrid",
    "clue_reward",
    "coverage_reward",
    "coverage_step",
    "find_reward",
    "team_reward",
    "time_cost",
]

F64 = NDArray[np.float64]


def find_reward(found: bool, cfg: RewardConfig) -> float:
    """``w_find`` if the target was detected this step, else 0."""
    return cfg.w_find if found else 0.0


def clue_reward(new_clues: int, cfg: RewardConfig) -> float:
    """``w_clue`` per clue found this step."""
    return cfg.w_clue * new_clues


def time_cost(cfg: RewardConfig) -> float:
    """``-w_time``, every step."""
    return -cfg.w_time


def coverage_reward(gain: float, cfg: RewardConfig) -> float:
    """``w_coverage`` times the newly swept probability mass ``gain`` (in [0, 1])."""
    return cfg.w_coverage * gain


def team_reward(events: StepEvents, cfg: RewardConfig) -> float:
    """Sum of the four terms for one step's events."""
    return (
        find_reward(events.found, cfg)
        + clue_reward(events.new_clues, cfg)
        + time_cost(cfg)
        + coverage_reward(events.coverage_gain, cfg)
    )


@dataclass(frozen=True, slots=True)
class CoverageGrid:
    """Coarse grid of the coverage term (``[row, col] = [y, x]``, cell centres).

    Attributes:
        shape: (rows, cols).
        cell_size_m: Cell spacing, m.
        origin_m: (x, y) of the centre of cell [0, 0], m.
    """

    shape: tuple[int, int]
    cell_size_m: float
    origin_m: tuple[float, float]

    @classmethod
    def for_extent(cls, extent_m: tuple[float, float, float, float], cell_m: float) -> CoverageGrid:
        """Cells of about ``cell_m`` covering ``(xmin, xmax, ymin, ymax)``."""
        xmin, xmax, ymin, ymax = extent_m
        cols = max(1, math.ceil((xmax - xmin) / cell_m))
        rows = max(1, math.ceil((ymax - ymin) / cell_m))
        return cls((rows, cols), cell_m, (xmin + cell_m / 2, ymin + cell_m / 2))

    def density(self, curves: Curves) -> F64:
        """(rows, cols) probability per cell from the curves."""
        return density_grid(curves, self.shape, self.cell_size_m, self.origin_m)


def coverage_step(
    grid: CoverageGrid,
    density: F64,
    swept: F64,
    p0_m: F64,
    p1_m: F64,
    radius_m: float,
) -> tuple[float, F64]:
    """Probability mass newly swept by the robots' paths, and the updated swept fractions.

    Args:
        grid: The coverage grid.
        density: (rows, cols) probability per cell.
        swept: (rows, cols) swept fraction per cell in [0, 1] (not modified).
        p0_m, p1_m: (n, P, 2) start / end of each robot's path pieces this step, m.
        radius_m: Detection radius, m.

    Returns:
        ``(gain, new_swept)``: mass in [0, 1] and the new (rows, cols) fractions.
    """
    rows, cols = grid.shape
    seg = p1_m - p0_m
    length = np.hypot(seg[..., 0], seg[..., 1])  # (n, P)
    n_s = max(2, math.ceil(float(length.max(initial=0.0)) / (grid.cell_size_m / 4.0)) + 1)
    f = (np.arange(n_s) + 0.5) / n_s
    pts = p0_m[..., None, :] + f[:, None] * seg[..., None, :]  # (n, P, n_s, 2)
    w = np.broadcast_to((2.0 * radius_m * length / n_s)[..., None], pts.shape[:-1])
    ox, oy = grid.origin_m
    c = np.clip(np.rint((pts[..., 0] - ox) / grid.cell_size_m), 0, cols - 1).astype(np.intp)
    r = np.clip(np.rint((pts[..., 1] - oy) / grid.cell_size_m), 0, rows - 1).astype(np.intp)
    area = np.bincount((r * cols + c).ravel(), weights=w.ravel(), minlength=rows * cols)
    delta = area.reshape(rows, cols) / grid.cell_size_m**2
    fresh = np.minimum(delta, 1.0 - swept)
    return float((density * fresh).sum()), np.minimum(swept + delta, 1.0)
