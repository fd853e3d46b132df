"""Scoring a probability map against a real find: MapScore, the find's log-likelihood.

MapScore (E. Sava, C. Twardy, R. Koester & M. Sonwalkar, "Evaluating Lost Person Behavior
Models", *Transactions in GIS* 20(1):38-53, 2016, doi:10.1111/tgis.12143) scores a map of a
square around the IPP by the rank of the find's cell among all cells: with ``r`` the share of
cells ranked above the find's plus half the cells tied with it (itself included), the score
is ``(0.5 - r) / 0.5``. A map that puts the find in its single most likely cell scores about
1; a map that knows nothing scores 0 in expectation, and a flat map exactly 0. (MapScore's
server counted every tie as ranked above the find, which scores a flat map -1. The two differ
only where a find lies on a flat part of a map: inside a ring or the uniform disc, or beyond
a bounded law's 100 % curve, where every cell is 0.)

The maps here are *radial*: a cell's probability depends on its distance from the IPP only
(every model of :mod:`baselines.studies.case_maps` on flat ground). :class:`ScoreGrid` keeps
the distinct cell distances of its square with their multiplicities, so a map is a function
evaluated on ~10^5 distances, not on every cell. The square is MapScore's, 25 km a side; its
cells are 25 m (MapScore's are 5 m: on the Arizona cases that moves every model's mean MapScore
by at most 0.001, ``tests/test_real_cases.py``'s slow check).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import Curves, contour_polylines, points_in_contours

__all__ = ["FLOOR", "LEVEL_GRID", "ScoreGrid", "curve_level", "log_likelihood", "mapscore"]

F64 = NDArray[np.float64]

#: Every map is mixed with this share of a map-wide uniform before its log-likelihood is taken,
#: so a find where a model puts no mass costs a finite, equal penalty (MapScore is unchanged:
#: the mixture keeps every rank).
FLOOR = 1e-3


#: The cumulative levels curves are built at to place a find: 0.025, 0.05, ..., 1 (the checked
#: levels 25 / 50 / 75 / 95 % are among them, so "inside the p curve" is exact, not rounded).
LEVEL_GRID = tuple(round(0.025 * i, 3) for i in range(1, 41))


def curve_level(curves: Curves, point_m: F64, samples: int = 256) -> float:
    """The smallest level of ``curves`` (built at :data:`LEVEL_GRID` or any levels) whose
    contour holds ``point_m``; ``inf`` beyond the outermost."""
    inside = points_in_contours(contour_polylines(curves, samples), np.asarray(point_m))
    hit = np.flatnonzero(inside)
    return float(curves.levels[hit[0]]) if hit.size else math.inf


@dataclass(frozen=True)
class ScoreGrid:
    """A square of cells centred on the IPP (the IPP at a cell's centre).

    Attributes:
        half_m: Half the side, m (MapScore: 12,500).
        cell_m: A cell's side, m.
    """

    half_m: float = 12_500.0
    cell_m: float = 25.0
    _cache: dict[str, object] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.cell_m) and self.cell_m > 0):
            raise ValueError(f"cell_m={self.cell_m} is invalid: must be > 0")
        if not (math.isfinite(self.half_m) and self.half_m >= self.cell_m):
            raise ValueError(f"half_m={self.half_m} is invalid: must be >= cell_m={self.cell_m}")
        if self.n_side > 5001:
            raise ValueError(f"half_m / cell_m gives {self.n_side} cells a side: at most 5001 "
                             "(MapScore's 5 m cells)")  # fmt: skip

    @property
    def n_side(self) -> int:
        """Cells a side (odd: the IPP's cell in the middle)."""
        return 2 * round(self.half_m / self.cell_m) + 1

    @property
    def n_cells(self) -> int:
        """Cells in the square."""
        return self.n_side**2

    @property
    def area_m2(self) -> float:
        """The square's area, m^2."""
        return self.n_cells * self.cell_m**2

    @cached_property
    def _rings(self) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        k = np.arange(self.n_side // 2 + 1, dtype=np.int64) ** 2
        sums = (k[:, None] + k[None, :]).ravel()
        # the quadrant's cells stand for 4 cells (2 on an axis, 1 at the IPP)
        weight = np.full((k.size, k.size), 4, dtype=np.int64)
        weight[0, :] = weight[:, 0] = 2
        weight[0, 0] = 1
        u, inverse = np.unique(sums, return_inverse=True)
        return u, np.bincount(inverse, weights=weight.ravel()).astype(np.int64)

    @property
    def radii_m(self) -> F64:
        """(R,) the distinct distances of cell centres from the IPP, increasing, m."""
        return np.sqrt(self._rings[0].astype(np.float64)) * self.cell_m

    @property
    def counts(self) -> NDArray[np.int64]:
        """(R,) how many cells lie at each of :attr:`radii_m` (they sum to :attr:`n_cells`)."""
        return self._rings[1]

    def cell_of(self, find_m: tuple[float, float]) -> int | None:
        """The index in :attr:`radii_m` of the cell holding ``find_m`` ((east, north) from the
        IPP, m); None off the square."""
        i, j = (round(c / self.cell_m) for c in find_m)
        half = self.n_side // 2
        if max(abs(i), abs(j)) > half:
            return None
        return int(np.searchsorted(self._rings[0], i * i + j * j))

    def centre_distance_m(self, find_m: tuple[float, float]) -> float:
        """The distance from the IPP of the centre of the cell holding ``find_m``, m."""
        i, j = (round(c / self.cell_m) for c in find_m)
        return math.hypot(i, j) * self.cell_m


def mapscore(values: F64, counts: NDArray[np.int64], find: int) -> float:
    """MapScore of a map given by classes of equal cells: ``values[k]`` the probability of each
    of the ``counts[k]`` cells of class ``k``, the find in class ``find``.

    Raises:
        ValueError: On a non-finite or negative value, or shapes that do not match.
    """
    v = np.asarray(values, dtype=np.float64)
    n = np.asarray(counts, dtype=np.int64)
    if v.shape != n.shape or v.ndim != 1:
        raise ValueError(f"values and counts must be equal 1-D shapes, got {v.shape}, {n.shape}")
    if not np.all(np.isfinite(v)) or v.min() < 0:
        raise ValueError("values must be finite and >= 0")
    if n.min() < 0 or n.sum() == 0:
        raise ValueError("counts must be >= 0 with at least one cell")
    if not 0 <= find < v.size or n[find] == 0:
        raise ValueError(f"find={find} is invalid: must be a class in [0, {v.size - 1}] with cells")
    at = v[find]
    above = int(n[v > at].sum())
    ties = int(n[v == at].sum())
    r = (above + 0.5 * ties) / float(n.sum())
    return (0.5 - r) / 0.5


def log_likelihood(cell_probability: float, grid: ScoreGrid) -> float:
    """The log-likelihood of the find: the natural log of the probability per km^2 of its cell
    (so it does not depend on the cell size), the map mixed with :data:`FLOOR` of a uniform
    over the grid's square."""
    if not (math.isfinite(cell_probability) and 0 <= cell_probability <= 1):
        raise ValueError(f"cell_probability={cell_probability} is invalid: must be in [0, 1]")
    uniform = grid.cell_m**2 / grid.area_m2
    cell_km2 = grid.cell_m**2 / 1e6
    return math.log(((1.0 - FLOOR) * cell_probability + FLOOR * uniform) / cell_km2)
