"""Benchmark: evaluator throughput on paper_example (episodes/s, 1 and 2 worker processes).

Runs the first ``--episodes`` episodes of the paper's 10 x 50 grid with the basic motion
strategy and reports episodes/s, env steps/s and the projected wall time of the full
500-episode grid.

With ``--batch B ...`` each worker count is also timed with ``B`` episodes stepped together per
worker on the batched core (``wisar-eval --batch``; same results).

Run:  python bench/bench_evaluate.py [--episodes 60] [--policy basic_motion] [--batch 1 16]
"""

from __future__ import annotations

import argparse
import os
import time

from baselines.evaluate import evaluate


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--episodes", type=int, default=60, help="episodes per measurement (default 60)"
    )
    parser.add_argument(
        "--policy", default="basic_motion", help="policy name (default basic_motion)"
    )
    parser.add_argument(
        "--workers", type=int, nargs="+", default=[1, 2], help="worker counts (default 1 2)"
    )
    parser.add_argument(
        "--batch", type=int, nargs="+", default=[1], help="episodes per batch (default 1)"
    )
    args = parser.parse_args()
    print(
        f"{os.cpu_count()} cpus; policy {args.policy}; paper_example; {args.episodes} episodes each"
    )
    head = ("workers", "batch", "wall s", "episodes/s", "env steps/s", "500-grid min")
    print("{:>7s} {:>5s} {:>8s} {:>11s} {:>12s} {:>13s}".format(*head))
    for w in args.workers:
        for b in args.batch:
            t0 = time.perf_counter()
            res = evaluate(
                [args.policy], episodes=args.episodes, workers=w, progress=False, batch=b
            )
            wall = time.perf_counter() - t0
            steps = sum(r.steps for r in res)
            rate = len(res) / wall
            print(
                f"{w:7d} {b:5d} {wall:8.1f} {rate:11.2f} {steps / wall:12.0f} "
                f"{500 / rate / 60:13.1f}"
            )


if __name__ == "__main__":
    main()
