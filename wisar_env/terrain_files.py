"""Reading a height map's arrays from a file: ``.npy``, ``.npz`` and GeoTIFF, sizes checked
before any data is read (:meth:`wisar_env.terrain.HeightMap.from_file` builds the map from
what :func:`read_heightmap` returns).

The terrain model (:class:`~wisar_env.terrain.HeightMap`) knows nothing of files; this module
turns a file into the arrays it is built from. A compressed ``.npz`` can expand to many
gigabytes, so every reader checks the grid's size from the header first (``max_cells``).
"""

from __future__ import annotations

import math
import zipfile
import zlib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from wisar_env._checks import finite_float, real_pair

__all__ = ["read_heightmap"]

Pair = tuple[float, float]
_SUFFIXES = (".npy", ".npz", ".tif", ".tiff")


def read_heightmap(
    path: str | Path,
    *,
    cell_size_m: float | None,
    origin_m: Pair | None,
    origin: Literal["file", "center"],
    max_cells: int,
) -> tuple[NDArray[Any], float, Pair | None]:
    """The (rows, cols) heights, the cell size and the origin (None: centre the map) of the
    height map in ``path`` (the arguments and errors of
    :meth:`~wisar_env.terrain.HeightMap.from_file`)."""
    if origin not in ("file", "center"):
        raise ValueError(f"origin={origin!r} is invalid: must be 'file' or 'center'")
    if origin == "center" and origin_m is not None:
        raise ValueError("origin='center' and origin_m are exclusive: give one of them")
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"heightmap file not found: {p}")
    suffix = p.suffix.lower()
    if suffix not in _SUFFIXES:
        raise ValueError(f"heightmap file {p} has suffix {p.suffix!r}; allowed: {_SUFFIXES}")
    if suffix in (".npy", ".npz"):
        try:
            heights, cell_size_m, origin_m = _read_numpy(p, cell_size_m, origin_m, max_cells)
        except (EOFError, OSError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
            raise ValueError(
                f"heightmap file {p} is not a readable {suffix} file (truncated, empty or "
                f"corrupt): {type(exc).__name__}: {exc}"
            ) from None
    else:
        heights, cs_tif, origin_tif = _read_geotiff(p, max_cells)
        cell_size_m = cs_tif if cell_size_m is None else cell_size_m
        origin_m = origin_tif if origin_m is None else origin_m
    if np.ndim(heights) != 2:
        raise ValueError(f"heights_m in {p} must be 2-D, got ndim={np.ndim(heights)}")
    if cell_size_m is None:
        raise ValueError(f"cell_size_m is required to load {p}")
    return heights, cell_size_m, None if origin == "center" else origin_m


def _read_numpy(
    p: Path, cell_size_m: float | None, origin_m: Pair | None, max_cells: int
) -> tuple[NDArray[Any], float, Pair | None]:
    """Heights, cell size and origin of a ``.npy``/``.npz`` height map (sizes checked first)."""
    if p.suffix.lower() == ".npy":
        if cell_size_m is None:
            raise ValueError(f"cell_size_m is required to load a .npy heightmap ({p})")
        with p.open("rb") as f:
            _check_npy_header(f, p, "array", max_cells)
        try:
            return np.load(p, allow_pickle=False), cell_size_m, origin_m
        except ValueError as exc:  # e.g. fewer bytes than the header promises
            raise ValueError(f"heightmap file {p} is truncated or corrupt: {exc}") from None
    with zipfile.ZipFile(p) as zf, np.load(p, allow_pickle=False) as z:
        key = next((k for k in ("elevation", "heights_m") if k in z.files), None)
        if key is None:
            raise ValueError(f"{p} needs key 'elevation' or 'heights_m'; has {z.files}")
        for name in (key, "cell_size_m", "origin_m"):  # the entries read; others are ignored
            if name in z.files:
                with zf.open(f"{name}.npy") as f:
                    _check_npy_header(f, p, name, max_cells if name == key else 16)
        heights = z[key]
        if cell_size_m is None:
            if "cell_size_m" not in z.files:
                raise ValueError(f"{p} has no 'cell_size_m'; pass cell_size_m=")
            cell_size_m = finite_float(
                np.asarray(z["cell_size_m"]).reshape(()).item(), "cell_size_m", positive=True
            )
        if origin_m is None and "origin_m" in z.files:
            origin_m = real_pair(z["origin_m"], "origin_m")
    assert cell_size_m is not None  # set above or raised
    return heights, cell_size_m, origin_m


def _check_npy_header(f: Any, p: Path, name: str, max_cells: int) -> None:
    """Read an ``.npy`` header and refuse a non-numeric dtype or more than ``max_cells``."""
    try:
        fmt = np.lib.format
        version = fmt.read_magic(f)
        read = fmt.read_array_header_1_0 if version == (1, 0) else fmt.read_array_header_2_0
        shape, _, dtype = read(f)
    except ValueError as exc:
        raise ValueError(f"heightmap file {p}: {name!r} has no valid .npy header ({exc})") from None
    if dtype.kind not in "iuf":
        raise ValueError(f"heightmap file {p}: {name!r} has dtype {dtype}, not a real number")
    cells = math.prod(shape)
    if cells > max_cells:
        raise ValueError(
            f"heightmap file {p}: {name!r} has shape {shape} ({cells} cells), more than "
            f"max_cells={max_cells}; pass a larger max_cells= if it is intended"
        )


def _read_geotiff(p: Path, max_cells: int) -> tuple[NDArray[np.float64], float, Pair]:
    """Read band 1 of a GeoTIFF as south-up heights, cell size and cell-[0, 0] centre (the
    size checked from the header first)."""
    from wisar_env._optional import require_extra

    require_extra("geo", "GeoTIFF heightmaps")
    import rasterio  # type: ignore[import-not-found, import-untyped, unused-ignore]

    with rasterio.open(p) as ds:
        cells = int(ds.width) * int(ds.height)
        if cells > max_cells:
            raise ValueError(
                f"heightmap file {p}: the raster has {ds.height} x {ds.width} cells, more than "
                f"max_cells={max_cells}; pass a larger max_cells= if it is intended"
            )
        band = ds.read(1, masked=True)
        t = ds.transform
        crs = ds.crs
    if t.b != 0.0 or t.d != 0.0:
        raise ValueError(f"GeoTIFF {p} has a rotated transform; only north-up grids are allowed")
    if not np.isclose(abs(t.a), abs(t.e), rtol=1e-9, atol=0.0) or t.a == 0.0:
        raise ValueError(f"GeoTIFF {p} needs square pixels, got {abs(t.a)} x {abs(t.e)}")
    if crs is not None and crs.is_geographic:
        raise ValueError(f"GeoTIFF {p} uses a geographic CRS; reproject to metres first")
    n_bad = int(np.count_nonzero(np.ma.getmaskarray(band)))
    if n_bad:
        raise ValueError(f"GeoTIFF {p} has {n_bad} nodata cell(s); fill them first")
    h = np.asarray(np.ma.getdata(band), dtype=np.float64)
    rows, cols = h.shape
    xs = (t.c + t.a * 0.5, t.c + t.a * (cols - 0.5))
    ys = (t.f + t.e * 0.5, t.f + t.e * (rows - 0.5))
    h = h[:: -1 if t.e < 0 else 1, :: -1 if t.a < 0 else 1]  # to south-up, east-increasing
    return h, float(abs(t.a)), (float(min(xs)), float(min(ys)))
