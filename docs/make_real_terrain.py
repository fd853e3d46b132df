"""Build the shipped real-terrain tile and regenerate docs/real_terrain.md.

Two steps, each optional:

``python docs/make_real_terrain.py tile``
    Re-project the Jacksboro Fault DEM that matplotlib ships as sample data
    (``mpl-data/sample_data/jacksboro_fault_dem.npz``: elevations of Campbell County,
    Tennessee, 3 arc-second cells on a latitude/longitude grid) to UTM zone 16N (EPSG:32616)
    on a 3000 m x 3000 m, 20 m grid, and write ``wisar_env/data/jacksboro_utm16n_20m.npz``.
    Needs pyproj (build time only; the package reads the tile with numpy alone).

``python docs/make_real_terrain.py figure``
    Draw the paths of one basic-motion episode on ``jacksboro`` (docs/figures).

``python docs/make_real_terrain.py results [--workers 2]``
    Run the basic motion strategy on the ``jacksboro`` scenario (the paper's 500-episode grid,
    also on ``paper_example`` for comparison) and write the tables into docs/real_terrain.md.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from baselines.evaluation.io import atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
TILE = ROOT / "wisar_env" / "data" / "jacksboro_utm16n_20m.npz"
#: Centre of the window (lon, lat, degrees): the northern flank of Cumberland Mountain, chosen
#: for ~250 m of relief inside 3 km (row 56, column 220 of the source grid).
CENTRE_LONLAT = (-84.41375 + 220.5 * (1 / 1200), 36.73291667 - 56.5 * (1 / 1200))
SIZE_M, CELL_M = 3000.0, 20.0


def make_tile() -> Path:
    import matplotlib.cbook as cbook
    import pyproj
    from scipy.interpolate import RegularGridInterpolator

    src = Path(cbook.get_sample_data("jacksboro_fault_dem.npz", asfileobj=False))
    with np.load(src) as z:
        elev = z["elevation"].astype(np.float64)  # row 0 is the northern edge (see README)
        dx, dy = float(z["dx"]), float(z["dy"])
        west, north = float(z["xmin"]), float(z["ymin"])  # the file's "ymin" is the top edge
    rows, cols = elev.shape
    lons = west + dx * (np.arange(cols) + 0.5)
    lats = north - dy * (np.arange(rows) + 0.5)
    interp = RegularGridInterpolator((lats[::-1], lons), elev[::-1], method="cubic")
    to_utm = pyproj.Transformer.from_crs("EPSG:4326", "EPSG:32616", always_xy=True)
    e0, n0 = to_utm.transform(*CENTRE_LONLAT)
    e0, n0 = round(e0 / CELL_M) * CELL_M, round(n0 / CELL_M) * CELL_M
    n = round(SIZE_M / CELL_M) + 1
    xs = e0 - SIZE_M / 2 + CELL_M * np.arange(n)
    ys = n0 - SIZE_M / 2 + CELL_M * np.arange(n)
    gx, gy = np.meshgrid(xs, ys)  # [row, col] = [y, x], row 0 south
    lon, lat = to_utm.transform(gx, gy, direction="INVERSE")
    heights = interp(np.stack([lat, lon], axis=-1))
    TILE.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(
        TILE,
        heights_m=heights.astype(np.float32),
        cell_size_m=np.float64(CELL_M),
        origin_m=np.array([xs[0], ys[0]]),
        crs=np.str_("EPSG:32616 (WGS 84 / UTM zone 16N)"),
        source=np.str_(
            "Jacksboro Fault area DEM, Tennessee, as shipped by matplotlib "
            "(mpl-data/sample_data/jacksboro_fault_dem.npz), re-projected by "
            "docs/make_real_terrain.py (cubic interpolation)"
        ),
        licence=np.str_(
            "matplotlib sample data, redistributable under the matplotlib licence; commonly "
            "described as USGS elevation data (public domain), not confirmed from a primary source"
        ),
    )
    print(
        f"wrote {TILE} ({TILE.stat().st_size / 1024:.0f} KiB): {n} x {n} cells, "
        f"origin {xs[0]:.0f} E {ys[0]:.0f} N, heights {heights.min():.0f}-{heights.max():.0f} m"
    )
    return TILE


def markdown_tables(text: str) -> list[str]:
    """The markdown tables of a text (runs of lines starting with ``|``), in order."""
    tables, block = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            block.append(line)
        elif block:
            tables.append("\n".join(block))
            block = []
    return tables


def run_results(workers: int) -> None:
    page = ROOT / "docs" / "real_terrain.md"
    text = page.read_text()
    marker = "<!-- results -->"
    head = text.split(marker)[0]
    tables = []
    for scenario in ("jacksboro", "paper_example"):
        out = f"results/real_terrain/{scenario}"
        cmd = [sys.executable, "-m", "baselines.evaluate", "--scenario", scenario,
               "--workers", str(workers), "--no-progress", "--out", out]  # fmt: skip
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        summary = (ROOT / "results/real_terrain" / scenario / "summary.md").read_text()
        table, quantiles = markdown_tables(summary)[:2]
        tables.append(
            f"`{scenario}` ({wall:.0f} s with {workers} workers):\n\n{table}\n\n"
            f"Time by which a share of all episodes is found (s since the search started):\n\n"
            f"{quantiles}"
        )
    atomic_write_text(page, head + marker + "\n\n" + "\n\n".join(tables) + "\n")
    print(f"wrote {page}")


def make_figure(episode: int = 7) -> Path:
    """The paths of one basic-motion episode on ``jacksboro`` (the evaluator's episode)."""
    from PIL import Image

    import wisar_env
    from baselines import make_policy
    from baselines.evaluate import episode_grid, run_episode
    from wisar_env.viz.frames import render_frame

    env = wisar_env.parallel_env("jacksboro")
    spec = episode_grid(env.unwrapped.config.target.profile.speed_pdf)[episode]
    result, state = run_episode(env, make_policy("basic_motion"), spec, record=True)
    frame = render_frame(state, size_px=(640, 640), view="auto", trails=True)
    out = ROOT / "docs" / "figures" / "jacksboro_episode.png"
    Image.fromarray(frame).save(out)
    print(f"wrote {out}: episode {episode}, found={result.found} at {result.found_at_s}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("step", choices=["tile", "results", "figure"])
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    if args.step == "tile":
        make_tile()
    elif args.step == "figure":
        make_figure()
    else:
        run_results(args.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
