"""The oracle's own robot motion, coverage sweep, person record and speed table.

Written from the model's statement, not from :mod:`wisar_env.core`: plain Python over one
search, robot by robot, so a fault in the core's compiled kernels shows up as a difference
instead of being mirrored.

* Robot motion: a robot moves straight at its velocity for the step, its end clamped to the
  map. If the straight path would enter an obstacle, it stops 1 micrometre short of the
  boundary and, for the rest of the step, slides along the tangent there (the velocity's
  inward component removed), the slide's end clamped to the map and stopped short of any
  obstacle it would enter in turn.
* Coverage: each path piece is sampled at the midpoints of ``s`` equal parts (``s`` one more
  than the search's longest piece in quarter cells, at least 2); every sample sweeps the
  area ``2 r length / s`` in the cell nearest to it. A cell's swept fraction grows by its
  swept area over the cell area, capped at 1; the new mass is the density times the growth,
  and each robot takes the part of a cell's new mass that its samples' areas make of it.
* Speeds: the nominal speed's inverse CDF, the normal truncated to ``[lower, upper]``,
  ``v(u) = mu + sigma Phi^-1(Phi(a) + u (Phi(b) - Phi(a)))``, on ``n`` uniform levels.

The one shared primitive is :func:`wisar_env.geometry.circle_entry` (the first circle a
segment enters, with its grazing tolerance): the tests compare contact *times* at 1e-9, and a
second tolerance rule would disagree on grazing paths by construction (tests/oracle/README.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import ndtr, ndtri

from wisar_env.contours import Curves, density_grid
from wisar_env.geometry import circle_entry

__all__ = ["Grid", "PersonState", "move_robots", "speed_table", "sweep_coverage"]

F64 = NDArray[np.float64]
_STAND_OFF_M = 1e-6


@dataclass(frozen=True, slots=True)
class PersonState:
    """The person at one instant (the oracle's record; the core's has the same fields)."""

    x_m: float
    y_m: float
    heading_rad: float
    nominal_speed_mps: float
    speed_mps: float
    sheltered: bool = False
    blocked: bool = False

    @property
    def position_m(self) -> F64:
        return np.array([self.x_m, self.y_m])


def speed_table(
    mean: float, std: float, lower: float, upper: float, n: int = 4097
) -> tuple[F64, F64]:
    """``(u, v)``: the truncated normal's inverse CDF at ``n`` uniform levels (``v(0)`` is the
    lower bound, ``v(1)`` the upper)."""
    u = np.linspace(0.0, 1.0, n)
    fa, fb = ndtr((lower - mean) / std), ndtr((upper - mean) / std)
    v = np.clip(mean + std * ndtri(fa + u * (fb - fa)), lower, upper)
    v[0], v[-1] = lower, upper
    return u, v


def lognormal_speed_table(
    median: float, log_std: float, upper: float, n: int = 4097
) -> tuple[F64, F64]:
    """``(u, v)``: the bounded lognormal's inverse CDF at ``n`` uniform levels (``v(0) = 0``,
    ``v(1)`` the upper bound): ``median exp(s Phi^-1(u Phi(log(upper / median) / s)))``."""
    u = np.linspace(0.0, 1.0, n)
    mass = ndtr(math.log(upper / median) / log_std)
    v = np.minimum(median * np.exp(log_std * ndtri(u * mass)), upper)
    v[0], v[-1] = 0.0, upper
    return u, v


def _clamp(x: float, y: float, extent: tuple[float, float, float, float]) -> tuple[float, float]:
    xmin, xmax, ymin, ymax = extent
    return min(max(x, xmin), xmax), min(max(y, ymin), ymax)


def _entry(x: float, y: float, dx: float, dy: float, centers: F64, radii: F64) -> tuple[float, int]:
    tau, j = circle_entry(np.array([[x, y]]), np.array([[dx, dy]]), centers, radii)
    return float(tau[0]), int(j[0])


def move_robots(
    p0: F64, vel: F64, t0: float, h: float, centers: F64, radii: F64,
    extent: tuple[float, float, float, float],
) -> tuple[tuple[F64, F64, F64, F64], F64, F64]:  # fmt: skip
    """Every robot's two straight pieces over ``[t0, t0 + h]`` (the second empty without a
    slide) and a circle holding its path (for a broad phase).

    Returns:
        ``((start times, end times, start points, end points), centres, radii)``: times
        (n, 2), points (n, 2, 2), centres (n, 2), radii (n,).
    """
    n = p0.shape[0]
    t_a, t_b = np.empty((n, 2)), np.empty((n, 2))
    q_a, q_b = np.empty((n, 2, 2)), np.empty((n, 2, 2))
    centre, radius = np.empty((n, 2)), np.empty(n)
    for r in range(n):
        x0, y0 = float(p0[r, 0]), float(p0[r, 1])
        ex, ey = _clamp(x0 + float(vel[r, 0]) * h, y0 + float(vel[r, 1]) * h, extent)
        dx, dy = ex - x0, ey - y0
        t_mid, mid, end = t0 + h, (ex, ey), (ex, ey)
        tau, j = _entry(x0, y0, dx, dy, centers, radii)
        if tau <= 1.0:
            stop = max(tau - _STAND_OFF_M / math.hypot(dx, dy), 0.0)
            mid = (x0 + stop * dx, y0 + stop * dy)
            nx, ny = mid[0] - centers[j, 0], mid[1] - centers[j, 1]
            norm = math.hypot(nx, ny)
            nx, ny = nx / norm, ny / norm
            rx, ry = (1.0 - stop) * dx, (1.0 - stop) * dy
            inward = rx * nx + ry * ny
            sx, sy = rx - inward * nx, ry - inward * ny  # the slide along the tangent
            ex2, ey2 = _clamp(mid[0] + sx, mid[1] + sy, extent)
            sx, sy = ex2 - mid[0], ey2 - mid[1]
            tau2, _ = _entry(mid[0], mid[1], sx, sy, centers, radii)
            go = (
                1.0
                if tau2 > 1.0
                else max(tau2 - _STAND_OFF_M / max(math.hypot(sx, sy), 1e-300), 0.0)
            )
            end = (mid[0] + go * sx, mid[1] + go * sy)
            t_mid = t0 + stop * h
        t_a[r], t_b[r] = (t0, t_mid), (t_mid, t0 + h)
        q_a[r], q_b[r] = ((x0, y0), mid), (mid, end)
        pts = np.array([(x0, y0), mid, end])
        centre[r] = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius[r] = float(np.hypot(*(pts - centre[r]).T).max())
    return (t_a, t_b, q_a, q_b), centre, radius


@dataclass(frozen=True)
class Grid:
    """The coverage grid: ``shape`` (rows, cols), ``cell_m``, the centre of cell [0, 0]."""

    shape: tuple[int, int]
    cell_m: float
    origin_m: tuple[float, float]

    @classmethod
    def over(cls, extent: tuple[float, float, float, float], cell_m: float) -> Grid:
        """Cells of ``cell_m`` over ``extent``, the first centred half a cell in."""
        xmin, xmax, ymin, ymax = extent
        cols, rows = (
            max(1, math.ceil((xmax - xmin) / cell_m)),
            max(1, math.ceil((ymax - ymin) / cell_m)),
        )
        return cls((rows, cols), cell_m, (xmin + cell_m / 2, ymin + cell_m / 2))

    def density(self, curves: Curves) -> F64:
        """(rows, cols) the prediction's probability per cell."""
        return density_grid(curves, self.shape, self.cell_m, self.origin_m)

    def cell(self, x: float, y: float) -> tuple[int, int]:
        """The cell nearest to ``(x, y)`` (clamped into the grid)."""
        rows, cols = self.shape
        c = int(np.rint((x - self.origin_m[0]) / self.cell_m))
        r = int(np.rint((y - self.origin_m[1]) / self.cell_m))
        return min(max(r, 0), rows - 1), min(max(c, 0), cols - 1)


def sweep_coverage(
    grid: Grid, density: F64, swept: F64, starts: F64, ends: F64, radius_m: float
) -> tuple[float, F64, F64]:
    """``(gain, new swept fractions, shares)`` of one step of one search (module docstring).

    Args:
        starts, ends: (n, P, 2) the robots' path pieces.
    """
    n, pieces = starts.shape[:2]
    lengths = np.hypot(*(ends - starts).reshape(-1, 2).T)
    s = max(2, math.ceil(float(lengths.max(initial=0.0)) / (grid.cell_m / 4.0)) + 1)
    area = np.zeros(grid.shape)
    samples: list[tuple[int, tuple[int, int], float]] = []
    for i in range(n):
        for k in range(pieces):
            a, b = starts[i, k], ends[i, k]
            w = 2.0 * radius_m * float(math.hypot(*(b - a))) / s
            for q in range(s):
                f = (q + 0.5) / s
                cell = grid.cell(float(a[0] + f * (b[0] - a[0])), float(a[1] + f * (b[1] - a[1])))
                area[cell] += w
                samples.append((i, cell, w))
    grow = np.minimum(area / grid.cell_m**2, 1.0 - swept)
    new_mass = density * grow
    shares = np.zeros(n)
    for i, cell, w in samples:
        if area[cell] > 0.0:
            shares[i] += new_mass[cell] / area[cell] * w
    return float(new_mass.sum()), np.minimum(swept + area / grid.cell_m**2, 1.0), shares
