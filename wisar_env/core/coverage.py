"""Probability mass swept by the robots: the coverage grid and its two sweeps.

Both quantities read the same map: the probability per cell of a :class:`CoverageGrid`
derived from the current curves (:meth:`CoverageGrid.density`, i.e.
:func:`~wisar_env.contours.density_grid`, recomputed when the prediction changes). They sweep it
differently because they answer different questions:

* **Coverage gain** (:func:`coverage_sweep`), the reward's coverage term
  (:func:`wisar_env.rewards.coverage_reward`; ``StepEvents.coverage_gain``): cheap and smooth
  for a reward paid every step. The grid has ``coverage_cell_m`` cells inside the map
  (:meth:`CoverageGrid.for_extent`). A robot's path over a step (its obstacle-slide pieces)
  sweeps the band ``2 R L`` of its length ``L``, spread over points sampled along it at
  <= 1/4 cell, as a *fraction* of each cell's area; a cell already swept pays only for its
  still-unswept fraction (negative information), and at each prediction change every swept
  fraction is multiplied by ``coverage_decay`` (the person may have walked back in). Each
  robot's share of the gain is the part of the area it swept.
* **Swept mass** (:func:`swept_cells`, :func:`collect_swept_mass`), the evaluator's episode
  metric (:class:`baselines.evaluation.metrics.SweptMass`, the episode records' ``mass_swept``):
  exact and binary, a figure to compare policies by. The grid's cells are ``max(R, terrain cell)``
  centred on the terrain's nodes (:meth:`CoverageGrid.from_origin`). A cell is swept when a
  robot's detection disc passes over its centre on the straight segment from its position
  before a step to its position after; the mass of an *epoch* (between two prediction
  changes) is the map's total over the cells swept in it, each counted once; the episode's
  figure is the mean over its epochs. There is no decay and no partial cell.

Leading axes ``...`` of the reward's sweep are independent searches (``()`` for one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wisar_env._jit import kernel
from wisar_env.contours import Curves, density_grid
from wisar_env.pairwise import pairwise_sum

__all__ = [
    "CoverageGrid",
    "CoverageSweep",
    "collect_swept_mass",
    "coverage_step",
    "coverage_sweep",
    "swept_cells",
]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class CoverageGrid:
    """A coarse grid of the probability map (``[row, col] = [y, x]``, cell centres).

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
        """Cells of about ``cell_m`` covering ``(xmin, xmax, ymin, ymax)``, the first centred
        half a cell in from the corner (the reward's coverage grid)."""
        xmin, xmax, ymin, ymax = extent_m
        cols = max(1, math.ceil((xmax - xmin) / cell_m))
        rows = max(1, math.ceil((ymax - ymin) / cell_m))
        return cls((rows, cols), cell_m, (xmin + cell_m / 2, ymin + cell_m / 2))

    @classmethod
    def from_origin(
        cls, origin_m: tuple[float, float], size_m: tuple[float, float], cell_m: float
    ) -> CoverageGrid:
        """Cells of ``cell_m`` centred on ``origin_m`` (a terrain's first node) and every
        ``cell_m`` from it up to ``size_m`` (width, height) on (the swept-mass grid)."""
        width, height = size_m
        shape = (int(height // cell_m) + 1, int(width // cell_m) + 1)
        return cls(shape, cell_m, (float(origin_m[0]), float(origin_m[1])))

    def density(self, curves: Curves) -> F64:
        """(rows, cols) probability per cell from the curves."""
        return density_grid(curves, self.shape, self.cell_size_m, self.origin_m)


# ---- the reward's coverage gain: fractional band sweep


@dataclass(frozen=True, slots=True, eq=False)
class CoverageSweep:
    """One step of the coverage term (leading axes ``...`` are independent searches).

    Attributes:
        gain: (...) probability mass newly swept by the team, in [0, 1].
        swept: (..., rows, cols) the updated swept fractions.
        shares: (..., n) each robot's part of ``gain``: a cell's new mass is split over the
            robots in proportion to the area each swept in it (they sum to ``gain``).
    """

    gain: F64
    swept: F64
    shares: F64


def coverage_sweep(
    grid: CoverageGrid,
    density: F64,
    swept: F64,
    p0_m: F64,
    p1_m: F64,
    radius_m: float,
) -> CoverageSweep:
    """Probability mass newly swept by the robots' paths (the coverage gain), the updated
    swept fractions and each robot's share.

    Any leading axes ``...`` are independent searches (``()`` for one search): each has its
    own sampling of the paths, so a search's result does not depend on the others.

    Args:
        grid: The coverage grid.
        density: (..., rows, cols) probability per cell.
        swept: (..., rows, cols) swept fraction per cell in [0, 1] (not modified).
        p0_m, p1_m: (..., n, P, 2) start / end of each robot's path pieces this step, m.
        radius_m: Detection radius, m.
    """
    rows, cols = grid.shape
    lead = swept.shape[:-2]
    nb, n = math.prod(lead), p0_m.shape[-3]
    seg = (p1_m - p0_m).reshape(nb, -1, 2)  # (B, n P, 2)
    p0 = p0_m.reshape(nb, -1, 2)
    length = np.hypot(seg[..., 0], seg[..., 1])  # (B, n P)
    quarter = grid.cell_size_m / 4.0
    n_s = np.maximum(2, np.ceil(length.max(axis=1, initial=0.0) / quarter).astype(np.int64) + 1)
    area = np.empty((nb, rows * cols))
    groups = []
    ox, oy = grid.origin_m
    for s in np.unique(n_s):  # the searches sampled alike (at most a few path lengths)
        b = np.flatnonzero(n_s == s)
        f = (np.arange(s) + 0.5) / s
        pts = p0[b, :, None, :] + f[:, None] * seg[b, :, None, :]  # (G, n P, s, 2)
        w = np.broadcast_to((2.0 * radius_m * length[b] / s)[..., None], pts.shape[:-1])
        c = np.clip(np.rint((pts[..., 0] - ox) / grid.cell_size_m), 0, cols - 1).astype(np.intp)
        r = np.clip(np.rint((pts[..., 1] - oy) / grid.cell_size_m), 0, rows - 1).astype(np.intp)
        cell = (np.arange(b.size)[:, None, None] * rows + r) * cols + c
        area[b] = np.bincount(
            cell.ravel(), weights=w.ravel(), minlength=b.size * rows * cols
        ).reshape(b.size, rows * cols)
        groups.append((b, r * cols + c, w))
    delta = area.reshape(swept.shape) / grid.cell_size_m**2
    fresh = np.minimum(delta, 1.0 - swept)
    new_mass = (density * fresh).reshape(nb, rows * cols)
    gain = new_mass.sum(axis=1).reshape(lead)
    # each sample takes its weight's part of its cell's new mass
    with np.errstate(invalid="ignore", divide="ignore"):
        per_area = np.where(area > 0.0, new_mass / area, 0.0)  # (B, cells)
    shares = np.zeros((nb, n))
    pieces = p0_m.shape[-2]
    for b, cell, w in groups:
        part = np.take_along_axis(per_area[b], cell.reshape(b.size, -1), axis=1)
        shares[b] = (part.reshape(w.shape) * w).reshape(b.size, n, pieces * w.shape[-1]).sum(2)
    return CoverageSweep(gain, np.minimum(swept + delta, 1.0), shares.reshape(*lead, n))


def coverage_step(
    grid: CoverageGrid,
    density: F64,
    swept: F64,
    p0_m: F64,
    p1_m: F64,
    radius_m: float,
) -> tuple[F64, F64]:
    """``(gain, new_swept)`` of :func:`coverage_sweep` (the team's newly swept mass in
    [0, 1] and the new (..., rows, cols) fractions)."""
    out = coverage_sweep(grid, density, swept, p0_m, p1_m, radius_m)
    return out.gain, out.swept


# ---- the evaluator's swept mass: exact disc over the cell centres


@kernel
def swept_cells(
    starts_m: F64, ends_m: F64, radius_m: float, cell_size_m: float, ox: float, oy: float,
    rows: int, cols: int,
) -> I64:  # fmt: skip
    """Cells whose centres lie within ``radius_m`` of any segment ``start -> end``.

    Each segment is tested over a square of ``w`` cells a side from the cell below and left of
    its bounding box less the radius (``w`` covers the longest segment and the disc's width):
    a centre ``p`` is swept when its distance to the segment's nearest point
    ``a + t d`` (``t`` clipped to [0, 1]) is at most the radius.

    Args:
        starts_m, ends_m: (n, 2) segment end points, m.
        radius_m: detection radius, m.
        cell_size_m: grid spacing, m.
        ox, oy: centre of cell [0, 0], m.
        rows, cols: grid shape (``[row, col] = [y, x]``).

    Returns:
        The swept cells' flat indices ``row cols + col``, ascending, each once.
    """
    n = starts_m.shape[0]
    length = 0.0
    for i in range(n):
        dx, dy = ends_m[i, 0] - starts_m[i, 0], ends_m[i, 1] - starts_m[i, 1]
        length = max(length, math.sqrt(dx * dx + dy * dy))
    w = math.ceil((length + 2.0 * radius_m) / cell_size_m) + 2
    hits = np.empty(n * w * w, dtype=np.int64)
    m = 0
    r2 = radius_m * radius_m
    for i in range(n):
        ax, ay = starts_m[i, 0], starts_m[i, 1]
        dx, dy = ends_m[i, 0] - ax, ends_m[i, 1] - ay
        dd = max(dx * dx + dy * dy, 1e-12)
        c_lo = int(np.floor((min(ax, ends_m[i, 0]) - radius_m - ox) / cell_size_m))
        r_lo = int(np.floor((min(ay, ends_m[i, 1]) - radius_m - oy) / cell_size_m))
        for r in range(max(r_lo, 0), min(r_lo + w, rows)):
            py = oy + r * cell_size_m
            for c in range(max(c_lo, 0), min(c_lo + w, cols)):
                px = ox + c * cell_size_m
                t = min(max(((px - ax) * dx + (py - ay) * dy) / dd, 0.0), 1.0)
                ex = px - ax - t * dx
                ey = py - ay - t * dy
                if ex * ex + ey * ey <= r2:
                    hits[m] = r * cols + c
                    m += 1
    hits = np.sort(hits[:m])
    u = 0
    for j in range(m):
        if u == 0 or hits[j] != hits[u - 1]:
            hits[u] = hits[j]
            u += 1
    return hits[:u]


@kernel
def collect_swept_mass(
    starts_m: F64, ends_m: F64, radius_m: float, cell_size_m: float, ox: float, oy: float,
    density: F64,
) -> float:  # fmt: skip
    """The mass of ``density`` (rows, cols) over the cells swept by the segments
    ``start -> end`` (:func:`swept_cells`), those cells then zeroed (swept once an epoch).

    The sum runs over the cells in ascending flat order as numpy's pairwise ``sum``
    (:func:`wisar_env.pairwise.pairwise_sum`).
    """
    rows, cols = density.shape
    cells = swept_cells(starts_m, ends_m, radius_m, cell_size_m, ox, oy, rows, cols)
    flat = density.reshape(-1)
    vals = np.empty(cells.shape[0])
    for j in range(cells.shape[0]):
        vals[j] = flat[cells[j]]
        flat[cells[j]] = 0.0
    return pairwise_sum(vals, 0, cells.shape[0])
