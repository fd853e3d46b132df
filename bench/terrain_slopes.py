"""Slope statistics of the procedural terrain against a real DEM, at matched length scales.

The real DEM is the Jacksboro fault tile that matplotlib ships as sample data (Cumberland
Mountains, Tennessee: forested ridges; 3 arc-second cells, about 74 m x 93 m; commonly
described as USGS elevation data, a provenance matplotlib does not state). Slopes are the
gradient magnitude of each map at its own cells, and of the procedural map block-averaged to
~80 m cells so the two are compared at the same scale. Prints a table.

    python bench/terrain_slopes.py
"""

from __future__ import annotations

import math

import numpy as np

from wisar_env import SCENARIOS
from wisar_env.terrain import HeightMap


def slope_deg(heights: np.ndarray, dy_m: float, dx_m: float) -> np.ndarray:
    gy, gx = np.gradient(heights.astype(np.float64), dy_m, dx_m)
    return np.degrees(np.arctan(np.hypot(gx, gy)))


def block_mean(h: np.ndarray, k: int) -> np.ndarray:
    r, c = (h.shape[0] // k) * k, (h.shape[1] // k) * k
    return h[:r, :c].reshape(r // k, k, c // k, k).mean(axis=(1, 3))


def row(name: str, s: np.ndarray) -> str:
    p50, p95 = np.percentile(s, [50, 95])
    return f"| {name} | {p50:.1f} | {p95:.1f} |"


def main() -> None:
    import matplotlib.cbook as cbook

    dem = cbook.get_sample_data("jacksboro_fault_dem.npz")
    lat = 0.5 * (float(dem["ymin"]) + float(dem["ymax"]))
    dy = float(dem["dy"]) * 111_320.0
    dx = float(dem["dx"]) * 111_320.0 * math.cos(math.radians(lat))
    tc = SCENARIOS["paper_example"].terrain
    print("| terrain (cell) | median slope, deg | 95th percentile, deg |")
    print("|---|---|---|")
    print(row(f"Jacksboro DEM ({dx:.0f} m x {dy:.0f} m)", slope_deg(dem["elevation"], dy, dx)))
    for beta in (2.2, tc.roughness):
        hm = HeightMap.generate(
            np.random.default_rng(tc.terrain_seed), shape=tc.grid_shape,
            cell_size_m=tc.cell_size_m, relief_m=tc.relief_m, roughness=beta,
        )  # fmt: skip
        cs = hm.cell_size_m
        k = round(80.0 / cs)
        tag = "v0.1 default" if beta == 2.2 else "paper_example"
        print(row(f"{tag}, roughness {beta:g} ({cs:.1f} m)", slope_deg(hm.heights_m, cs, cs)))
        coarse = block_mean(hm.heights_m, k)
        print(
            row(
                f"{tag}, roughness {beta:g} ({k * cs:.0f} m blocks)",
                slope_deg(coarse, k * cs, k * cs),
            )
        )


if __name__ == "__main__":
    main()
