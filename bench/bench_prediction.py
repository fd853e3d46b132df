"""Benchmark: build and propagate isoprobability curves on a 513 x 513 terrain.

Measures, on one core, the wall time to construct the control points from scratch at the start
of the search (t = 1800 s, Steps 1-6 from the LKP) and to propagate them by one period
(300 s, Steps 1-6 over the added distance only), for 16 x 10 and 360 x 10 rays x contours, plus
the contour spline and the point-in-contour query the env uses.

Run:  python bench/bench_prediction.py [--repeats 200]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from collections.abc import Callable

import numpy as np

from wisar_env.lost_person import CHILD_1_6
from wisar_env.prediction import (
    IsoprobabilityModel,
    PredictionConfig,
    contour_polylines,
    points_in_contours,
    resample_curves,
)
from wisar_env.terrain import HeightMap, Obstacles


def best_us(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, best) microseconds per call over ``repeats`` timed calls after a warm-up."""
    fn()
    times = np.empty(repeats)
    for i in range(repeats):
        t0 = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t0
    return float(np.median(times) * 1e6), float(times.min() * 1e6)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--repeats", type=int, default=200, help="timed calls per case (default 200)"
    )
    parser.add_argument("--seed", type=int, default=0, help="terrain seed (default 0)")
    args = parser.parse_args()

    terrain = HeightMap.generate(np.random.default_rng(args.seed))
    obstacles = Obstacles.from_lists(
        [[150.0, 80.0], [-200.0, -260.0], [60.0, -330.0]], [25.0, 40.0, 30.0]
    )
    rng = np.random.default_rng(args.seed)
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} cpus; terrain {terrain.shape} cells of {terrain.cell_size_m:.3f} m"
    )
    print(f"{'case':52s} {'median us':>10s} {'best us':>10s}")
    for n_rays in (16, 360):
        for obs in (None, obstacles):
            model = IsoprobabilityModel.from_profile(
                terrain, CHILD_1_6, PredictionConfig(n_rays=n_rays), obstacles=obs
            )
            curves = model.build((0.0, 0.0), 1800.0, rng=rng)
            tag = f"{n_rays} rays x 10 contours" + (", 3 obstacles" if obs else "")
            cases = {
                f"build t=1800 s     {tag}": lambda m=model: m.build((0.0, 0.0), 1800.0, rng=rng),
                f"propagate +300 s   {tag}": lambda m=model, c=curves: m.propagate(c, 2100.0),
            }
            for name, fn in cases.items():
                med, best = best_us(fn, args.repeats)
                print(f"{name:52s} {med:10.1f} {best:10.1f}")
    model = IsoprobabilityModel.from_profile(terrain, CHILD_1_6, PredictionConfig(n_rays=16))
    curves = model.build((0.0, 0.0), 1800.0, rng=rng)
    poly = contour_polylines(curves)
    pts = rng.uniform(-600, 600, size=(1000, 2))
    extra = {
        "contour polylines (10 x 64 pts)": lambda: contour_polylines(curves),
        "resample to 16 observation rays": lambda: resample_curves(curves, 16),
        "points_in_contours, 1000 points": lambda: points_in_contours(poly, pts),
    }
    for name, fn in extra.items():
        med, best = best_us(fn, args.repeats)
        print(f"{name:52s} {med:10.1f} {best:10.1f}")


if __name__ == "__main__":
    main()
