"""Real terrain shipped with the package: a DEM tile of a real place, usable offline.

``jacksboro``: the paper's set-up ([M11] §VI, as in the ``paper_example`` preset: 19 robots,
16 rays, 10 curves, the child profile, 1800 s head start, clues every 300 s, 2 h of search) on
3000 m x 3000 m of real relief in the Jacksboro Fault area (Campbell County, Tennessee, USA),
in UTM zone 16N map coordinates (EPSG:32616, metres). The LKP is the tile's centre; the
preset's obstacles and shelters keep their offsets from the LKP (they are ours in both
scenarios, see :mod:`wisar_env.scenarios`).

Source and licence: the elevations are the Jacksboro Fault DEM that matplotlib ships as
sample data (``mpl-data/sample_data/jacksboro_fault_dem.npz``, 3 arc-second cells on a
latitude/longitude grid), redistributable under the matplotlib licence; it is commonly
described as U.S. Geological Survey data (public domain), an attribution not confirmed from a
primary source (docs/real_terrain.md). The tile
``wisar_env/data/jacksboro_utm16n_20m.npz`` (151 x 151 cells of 20 m, heights 508-747 m) was
re-projected from it by ``docs/make_real_terrain.py tile`` (cubic interpolation); the file
records its CRS, source and licence. Results of the basic motion strategy on it are in
docs/real_terrain.md.
"""

from __future__ import annotations

import dataclasses
from importlib.resources import files
from pathlib import Path
from typing import Literal

import numpy as np

from wisar_env.config import EnvConfig
from wisar_env.terrain import HeightMap

__all__ = ["JACKSBORO_TILE", "jacksboro_heightmap", "real_terrain_scenarios"]

#: The shipped DEM tile (package data).
JACKSBORO_TILE = Path(str(files("wisar_env") / "data" / "jacksboro_utm16n_20m.npz"))


def jacksboro_heightmap(*, origin: Literal["file", "center"] = "file") -> HeightMap:
    """The Jacksboro tile in UTM 16N map coordinates (``origin="center"``: centred on (0, 0))."""
    return HeightMap.from_file(JACKSBORO_TILE, origin=origin)


def real_terrain_scenarios(paper: EnvConfig) -> dict[str, EnvConfig]:
    """The real-terrain presets, derived from the ``paper_example`` config ``paper``."""
    hm = jacksboro_heightmap()
    xmin, xmax, ymin, ymax = hm.extent_m
    lkp = np.array([(xmin + xmax) / 2.0, (ymin + ymax) / 2.0])
    lay = paper.layout
    shift = lkp - np.asarray(lay.lkp_m if lay.lkp_m is not None else (0.0, 0.0))

    def moved(points: tuple[tuple[float, float], ...]) -> tuple[tuple[float, float], ...]:
        return tuple((float(x + shift[0]), float(y + shift[1])) for x, y in points)

    layout = dataclasses.replace(
        lay,
        lkp_m=(float(lkp[0]), float(lkp[1])),
        obstacle_centers_m=moved(lay.obstacle_centers_m),
        shelters_m=moved(lay.shelters_m),
    )
    return {"jacksboro": paper.replace(heightmap=hm, layout=layout)}
