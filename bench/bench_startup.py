"""Start-up: import times, the first env step, and ``wisar-eval`` of one episode.

Each figure is a fresh Python process (the median of ``--repeat`` runs). The compiled kernels
are cached by numba: "cold" runs use an empty cache folder (``NUMBA_CACHE_DIR``, the first
run after an install), "warm" ones the folder the cold run filled (every run after).

Run::

    python bench/bench_startup.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIRST_STEP = (
    "import time; t = time.perf_counter(); import wisar_env; "
    "e = wisar_env.parallel_env(); e.reset(seed=0); "
    "e.step({a: e.action_space(a).sample() for a in e.agents}); "
    "print(time.perf_counter() - t)"
)


def _timed(code: str, cache: str) -> float:
    """Seconds the code prints (its own clock, after interpreter start-up)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    return float(out.split()[-1])


def _wall(argv: list[str], cache: str) -> float:
    """Wall seconds of a whole command (interpreter start-up included)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    t0 = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per warm figure (median)")
    args = ap.parse_args(argv)
    rows: list[tuple[str, str]] = []
    with tempfile.TemporaryDirectory() as tmp:
        warm = str(Path(tmp) / "warm")

        def imp(mods: str) -> float:
            code = f"import time; t = time.perf_counter(); import {mods}; "
            code += "print(time.perf_counter() - t)"
            return statistics.median(_timed(code, warm) for _ in range(args.repeat))

        rows.append(("`import wisar_env`", f"{imp('wisar_env'):.2f} s"))
        rows.append(("`import wisar_env, baselines.evaluate`",
                     f"{imp('wisar_env, baselines.evaluate'):.2f} s"))  # fmt: skip
        cold = _timed(FIRST_STEP, str(Path(tmp) / "cold"))
        rows.append(("first `parallel_env().reset(); step()`, cold cache (compiles)",
                     f"{cold:.2f} s"))  # fmt: skip
        _timed(FIRST_STEP, warm)  # fill the warm cache
        hot = statistics.median(_timed(FIRST_STEP, warm) for _ in range(args.repeat))
        rows.append(("first `parallel_env().reset(); step()`, warm cache", f"{hot:.2f} s"))
        with tempfile.TemporaryDirectory() as out:
            cmd = [sys.executable, "-m", "baselines.evaluate", "--episodes", "1", "--workers",
                   "1", "--no-progress", "--out", out]  # fmt: skip
            _wall(cmd, warm)
            one = statistics.median(_wall(cmd, warm) for _ in range(args.repeat))
        rows.append(("`wisar-eval --episodes 1 --workers 1`, warm cache (whole process)",
                     f"{one:.2f} s"))  # fmt: skip
        with tempfile.TemporaryDirectory() as out:
            bare = [*cmd[:-2], "--no-plots", "--out", out]
            one = statistics.median(_wall(bare, warm) for _ in range(args.repeat))
        rows.append(("the same with `--no-plots` (no matplotlib, no paths replay)",
                     f"{one:.2f} s"))  # fmt: skip
    print(f"# start-up, {sys.version.split()[0]}, median of {args.repeat} fresh processes")
    print("| what | time |\n|---|---|")
    for what, t in rows:
        print(f"| {what} | {t} |")


if __name__ == "__main__":
    main()
