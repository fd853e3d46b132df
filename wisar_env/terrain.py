"""Terrain for the wilderness search area: a gridded height map and circular obstacles (the
files it is read from: :mod:`wisar_env.terrain_files`; the check of a scenario's layout
against it: :mod:`wisar_env.layout`).

Grid convention
---------------
``HeightMap.heights_m`` is indexed ``[row, col] = [y, x]``. Row 0 is the southernmost row
(minimum y) and rows increase northward; columns increase eastward. The centre of cell
``[r, c]`` lies at ``(x, y) = origin_m + (c * cell_size_m, r * cell_size_m)``. Heights are
interpolated bilinearly between cell centres; the extent of the map is the rectangle spanned
by the cell centres and points outside it are clamped to the edge. All lengths are metres.

The default grid follows [M11] §III-B (Macwan, Nejat & Benhabib, IEEE Trans. SMC-B 2011):
513 x 513 cells over a 3000 m x 3000 m square.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wisar_env._checks import (
    finite_float,
    finite_points,
    grid_shape,
    readonly,
    real_pair,
)
from wisar_env._moved import moved_names
from wisar_env.obstacles import Obstacles  # re-exported (defined there)
from wisar_env.terrain_files import read_heightmap

__all__ = ["DEFAULT_CELL_SIZE_M", "DEFAULT_SHAPE", "HeightMap", "Obstacles"]


DEFAULT_SHAPE: tuple[int, int] = (513, 513)
DEFAULT_CELL_SIZE_M: float = 3000.0 / 513
Pair = tuple[float, float]
#: Most cells a height-map file may hold (``from_file(max_cells=...)`` raises it): a
#: compressed ``.npz`` can expand to many gigabytes, so the header is read first.
MAX_FILE_CELLS = 4097 * 4097


@dataclass(frozen=True, slots=True, eq=False)
class HeightMap:
    """Terrain elevation on a regular grid, sampled bilinearly between cell centres.

    Attributes:
        heights_m: (rows, cols) elevations in metres, a read-only float64 copy; see the module
            docstring for the axis convention.
        cell_size_m: Spacing of cell centres in metres (square cells), finite and > 0.
        origin_m: (x, y) position in metres of the centre of cell [0, 0] (south-west corner).
    """

    heights_m: NDArray[np.float64]
    cell_size_m: float
    origin_m: Pair
    _coef_cache: list[NDArray[np.float64]] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        raw = np.asarray(self.heights_m)
        if raw.dtype.kind not in "iuf":
            raise TypeError(f"heights_m must be a real numeric array, got dtype {raw.dtype}")
        if raw.ndim != 2:
            raise ValueError(f"heights_m must be 2-D (rows, cols), got ndim={raw.ndim}")
        if raw.shape[0] < 2 or raw.shape[1] < 2:
            raise ValueError(f"heights_m must be at least 2 x 2, got shape {raw.shape}")
        h = np.array(raw, dtype=np.float64, order="C", copy=True)
        bad = ~np.isfinite(h)
        if bad.any():
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(
                f"heights_m must be finite: {int(bad.sum())} non-finite cell(s), first at {first}"
            )
        object.__setattr__(self, "heights_m", readonly(h))
        object.__setattr__(
            self, "cell_size_m", finite_float(self.cell_size_m, "cell_size_m", positive=True)
        )
        object.__setattr__(self, "origin_m", real_pair(self.origin_m, "origin_m"))
        object.__setattr__(self, "_coef_cache", [])

    @property
    def _coef(self) -> NDArray[np.float64]:
        """Per-cell bilinear coefficients h = a + b*fx + c*fy + d*fx*fy, interleaved (cells, 4)
        so that sampling gathers one cache line per point; built on the first numpy query
        (4x the heights' memory: the kernels form them from the corners instead)."""
        if not self._coef_cache:
            h = self.heights_m
            h00, h01, h10, h11 = h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:]
            coef = np.stack([h00, h01 - h00, h10 - h00, h11 - h10 - h01 + h00], axis=-1)
            self._coef_cache.append(readonly(np.ascontiguousarray(coef.reshape(-1, 4))))
        return self._coef_cache[0]

    def __reduce__(self) -> tuple[Any, ...]:
        # Pickle only the defining fields (the cache is rebuilt; works on Python 3.10 too).
        return (HeightMap, (self.heights_m, self.cell_size_m, self.origin_m))

    @staticmethod
    def _centred(shape: tuple[int, int], cell_size_m: float) -> Pair:
        rows, cols = shape
        return (-(cols - 1) / 2 * cell_size_m, -(rows - 1) / 2 * cell_size_m)

    @classmethod
    def from_array(
        cls, heights_m: ArrayLike, cell_size_m: float, origin_m: Pair | None = None
    ) -> HeightMap:
        """Build a height map from a (rows, cols) array of elevations in metres.

        Args:
            heights_m: (rows, cols) elevations, m, row 0 southernmost.
            cell_size_m: Cell spacing, m, > 0.
            origin_m: (x, y) of the centre of cell [0, 0], m; None centres the map on (0, 0).

        Raises:
            ValueError, TypeError: On a bad array, cell size or origin.
        """
        arr = np.asarray(heights_m)
        if origin_m is None:
            if arr.ndim != 2:
                raise ValueError(f"heights_m must be 2-D (rows, cols), got ndim={arr.ndim}")
            cs = finite_float(cell_size_m, "cell_size_m", positive=True)
            origin_m = cls._centred((arr.shape[0], arr.shape[1]), cs)
        return cls(arr, cell_size_m, origin_m)

    @classmethod
    def from_file(
        cls,
        path: str | Path,
        *,
        cell_size_m: float | None = None,
        origin_m: Pair | None = None,
        origin: Literal["file", "center"] = "file",
        max_cells: int = MAX_FILE_CELLS,
    ) -> HeightMap:
        """Load a height map from ``.npy``, ``.npz`` or GeoTIFF (``.tif``/``.tiff``).

        ``.npy``: a plain (rows, cols) array; needs ``cell_size_m``. ``.npz``: ``elevation`` (or
        ``heights_m``), ``cell_size_m``, optional ``origin_m``; arguments override them. GeoTIFF
        (needs rasterio): north-up rows are flipped to south-up; cell size and origin come from
        the transform unless given. Without any origin the map is centred on (0, 0).

        A projected DEM keeps its map coordinates (e.g. UTM eastings and northings), so the
        LKP and the layout are given in the same coordinates; ``origin="center"`` re-centres the
        map on (0, 0) instead (then a layout made for a centred map, such as a preset's, fits)::

            hm = HeightMap.from_file("dem_utm.tif")                   # map coordinates
            env = wisar_env.parallel_env("flat", heightmap=hm, lkp_m=(746500.0, 4062900.0))
            hm0 = HeightMap.from_file("dem_utm.tif", origin="center")  # centred on (0, 0)
            env0 = wisar_env.parallel_env("paper_example", heightmap=hm0)

        Args:
            path: File to read.
            cell_size_m: Cell spacing, m, > 0 (required for ``.npy``).
            origin_m: (x, y) of the centre of cell [0, 0], m.
            origin: ``"file"`` (default): the file's georeferencing (or ``origin_m``);
                ``"center"``: centre the map on (0, 0), ignoring it.
            max_cells: Refuse a grid of more cells than this (checked from the file's header,
                before anything is decompressed or read).

        Raises:
            FileNotFoundError: If ``path`` does not exist.
            ImportError: For a GeoTIFF when rasterio is not installed.
            ValueError: On an unknown suffix, a truncated, empty or corrupt file, a grid over
                ``max_cells``, missing keys, bad grid, nodata or non-finite cells.
        """
        heights, cs, org = read_heightmap(path, cell_size_m=cell_size_m, origin_m=origin_m,
                                          origin=origin, max_cells=max_cells)  # fmt: skip
        return cls.from_array(heights, cs, org)

    @classmethod
    def generate(
        cls,
        rng: np.random.Generator,
        *,
        shape: tuple[int, int] = DEFAULT_SHAPE,
        cell_size_m: float = DEFAULT_CELL_SIZE_M,
        relief_m: float = 250.0,
        roughness: float = 3.0,
        origin_m: Pair | None = None,
    ) -> HeightMap:
        """Synthesise fractal, forest-like rugged terrain by spectral (FFT) filtering.

        White Gaussian noise is filtered so that the power spectrum of any straight 1-D
        transect falls as ``1/f**roughness`` (the isotropic 2-D spectrum as
        ``1/|f|**(roughness + 1)``; Hurst exponent ``(roughness - 1) / 2``, 0.6 by default, as
        for natural terrain). Heights are then shifted to a minimum of 0 m and scaled so that
        ``max - min == relief_m``. The terrain is periodic (tileable).

        Defaults (250 m relief over the 3000 m [M11] grid, roughness 3, i.e. Hurst 1): forested
        hills. On ``paper_example``'s map (seed 0) the grid-scale (5.8 m) slope has median
        13.8 deg and 95th percentile 27.0 deg; block-averaged to 82 m cells, 8.7 / 16.8 deg,
        a little gentler than a real forested ridge landscape at that scale (the
        Jacksboro fault DEM shipped with matplotlib, 74 m x 93 m cells: 13.3 / 24.9 deg;
        ``bench/terrain_slopes.py`` prints the table). v0.1's roughness 2.2 gave 31.9 / 52.5
        deg at grid scale, steeper than real hills. Slopes scale linearly with ``relief_m``.

        Args:
            rng: Random generator (the only source of randomness).
            shape: (rows, cols), each >= 2.
            cell_size_m: Cell spacing, m, > 0.
            relief_m: Max - min height, m, >= 0 (0 gives flat terrain).
            roughness: Transect spectral exponent beta in [1, 4]; larger is smoother.
            origin_m: (x, y) of the centre of cell [0, 0], m; None centres the map.

        Raises:
            TypeError, ValueError: On bad arguments.
        """
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        rows, cols = grid_shape(shape)
        relief = finite_float(relief_m, "relief_m", nonneg=True)
        beta = finite_float(roughness, "roughness")
        if not 1.0 <= beta <= 4.0:
            raise ValueError(f"roughness must be in [1, 4], got {beta}")
        f2 = np.fft.fftfreq(rows)[:, None] ** 2 + np.fft.rfftfreq(cols)[None, :] ** 2
        f2[0, 0] = 1.0
        amp = f2 ** (-(beta + 1.0) / 4.0)  # |F| ~ |f|**(-(beta + 1) / 2)
        amp[0, 0] = 0.0
        noise = rng.standard_normal((rows, cols))
        h = np.fft.irfft2(np.fft.rfft2(noise) * amp, s=(rows, cols))
        h -= h.min()
        span = h.max()
        h = h * (relief / span) if span > 0.0 and relief > 0.0 else np.zeros_like(h)
        return cls.from_array(h, cell_size_m, origin_m)

    @classmethod
    def flat(
        cls,
        shape: tuple[int, int] = DEFAULT_SHAPE,
        cell_size_m: float = DEFAULT_CELL_SIZE_M,
        height_m: float = 0.0,
        origin_m: Pair | None = None,
    ) -> HeightMap:
        """Flat terrain at ``height_m`` metres (see :meth:`from_array` for the arguments)."""
        return cls.plane((0.0, 0.0), shape, cell_size_m, height_m, origin_m)

    @classmethod
    def plane(
        cls,
        slope_xy: Pair,
        shape: tuple[int, int] = DEFAULT_SHAPE,
        cell_size_m: float = DEFAULT_CELL_SIZE_M,
        height_m: float = 0.0,
        origin_m: Pair | None = None,
    ) -> HeightMap:
        """Inclined plane ``h = height_m + sx * x + sy * y`` (x, y in metres).

        Args:
            slope_xy: (sx, sy) = (dh/dx, dh/dy), dimensionless.
            shape, cell_size_m, origin_m: As for :meth:`from_array`.
            height_m: Height at (x, y) = (0, 0), m.
        """
        sx, sy = real_pair(slope_xy, "slope_xy")
        h0 = finite_float(height_m, "height_m")
        rows, cols = grid_shape(shape)
        cs = finite_float(cell_size_m, "cell_size_m", positive=True)
        ox, oy = (
            cls._centred((rows, cols), cs) if origin_m is None else real_pair(origin_m, "origin_m")
        )
        x = ox + np.arange(cols) * cs
        y = oy + np.arange(rows) * cs
        return cls.from_array(h0 + sx * x[None, :] + sy * y[:, None], cs, (ox, oy))

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of the grid."""
        return (int(self.heights_m.shape[0]), int(self.heights_m.shape[1]))

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the cell centres, m."""
        rows, cols = self.shape
        ox, oy = self.origin_m
        return (ox, ox + (cols - 1) * self.cell_size_m, oy, oy + (rows - 1) * self.cell_size_m)

    @property
    def size_m(self) -> tuple[float, float]:
        """(width, height) of the extent, m."""
        rows, cols = self.shape
        return ((cols - 1) * self.cell_size_m, (rows - 1) * self.cell_size_m)

    def _cells(
        self, x: NDArray[np.float64], y: NDArray[np.float64]
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
        """Flat cell index and fractional offsets (fx, fy) in [0, 1] of clamped (flat) x, y."""
        rows, cols = self.heights_m.shape
        inv = 1.0 / self.cell_size_m
        u = x - self.origin_m[0]
        u *= inv
        v = y - self.origin_m[1]
        v *= inv
        np.clip(u, 0.0, cols - 1.0, out=u)
        np.clip(v, 0.0, rows - 1.0, out=v)
        c0 = np.floor(u)
        r0 = np.floor(v)
        np.minimum(c0, cols - 2.0, out=c0)  # the far edge belongs to the last cell
        np.minimum(r0, rows - 2.0, out=r0)
        u -= c0
        v -= r0
        r0 *= cols - 1.0
        r0 += c0
        return r0.astype(np.intp), u, v

    def _locate(
        self, points_m: ArrayLike
    ) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64], tuple[int, ...]]:
        """Flat cell index, fractional offsets (fx, fy) in [0, 1] of clamped points, lead shape."""
        pts = finite_points(points_m)
        flat = pts.reshape(-1, 2)
        return (*self._cells(flat[:, 0], flat[:, 1]), pts.shape[:-1])

    def _bilinear(
        self, idx: NDArray[np.intp], fx: NDArray[np.float64], fy: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        g = self._coef.take(idx, axis=0)  # one gather of (a, b, c, d) per point
        out = g[:, 3] * fx
        out += g[:, 2]
        out *= fy
        t = g[:, 1] * fx
        out += t
        out += g[:, 0]
        return out

    def sample(self, points_m: ArrayLike) -> NDArray[np.float64]:
        """Bilinear height at points; points outside the extent are clamped to its edge.

        Args:
            points_m: (..., 2) array of (x, y) positions, m, finite.

        Returns:
            (...) heights, m.

        Raises:
            ValueError: If the last axis is not 2 or a point is non-finite (also for the
                other point queries below).
        """
        idx, fx, fy, lead = self._locate(points_m)
        return self._bilinear(idx, fx, fy).reshape(lead)

    def sample_xy(self, x_m: NDArray[np.float64], y_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """:meth:`sample` at coordinate arrays ``x_m``, ``y_m`` of one shape, equal to it bit
        for bit; unchecked (finite float64 expected): the simulator's fast path."""
        shape = np.shape(x_m)
        idx, fx, fy = self._cells(np.ravel(x_m), np.ravel(y_m))
        return self._bilinear(idx, fx, fy).reshape(shape)

    def gradient(self, points_m: ArrayLike) -> NDArray[np.float64]:
        """(..., 2) gradient (dh/dx, dh/dy), dimensionless, of the surface at (..., 2) points.

        On a cell edge the cell to the north/east is used (the last cell on the far edges).
        Outside the extent the surface is the clamped one: the component across the violated
        bound is 0.
        """
        pts = finite_points(points_m)
        idx, fx, fy, lead = self._locate(pts)
        k = self._coef.take(idx, axis=0)
        g = np.empty((idx.size, 2))
        g[:, 0] = (k[:, 1] + k[:, 3] * fy) / self.cell_size_m
        g[:, 1] = (k[:, 2] + k[:, 3] * fx) / self.cell_size_m
        xmin, xmax, ymin, ymax = self.extent_m
        flat = pts.reshape(-1, 2)
        g[(flat[:, 0] < xmin) | (flat[:, 0] > xmax), 0] = 0.0
        g[(flat[:, 1] < ymin) | (flat[:, 1] > ymax), 1] = 0.0
        return g.reshape(*lead, 2)

    def contains(self, points_m: ArrayLike) -> NDArray[np.bool_]:
        """(...) True where (x, y) lies inside the extent (bounds inclusive)."""
        pts = finite_points(points_m)
        xmin, xmax, ymin, ymax = self.extent_m
        x, y = pts[..., 0], pts[..., 1]
        return np.asarray((x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax))


#: ``wisar_env.terrain.validate_layout`` (0.1) is :func:`wisar_env.layout.validate_layout`.
if not TYPE_CHECKING:  # mypy keeps checking every other name of the module
    __getattr__ = moved_names(__name__, {"validate_layout": "wisar_env.layout"})
