"""How far another CPU's code paths move a published grid: the same ``wisar-eval`` grid run
twice on this machine, once natively and once as a CPU without AVX2 / FMA would run it, and
the two compared episode by episode.

Another CPU changes results through the code it runs, not through IEEE arithmetic itself:
numpy dispatches its loops (sums, transcendental functions) to the widest SIMD extension the
CPU has, and numba compiles the kernels for the host CPU. The second run limits numpy to its
x86-64-v2 baseline (``NPY_DISABLE_CPU_FEATURES=X86_V3 X86_V4``) and compiles the kernels for a
generic x86-64 (``NUMBA_CPU_NAME=generic``, in a cache folder of its own), which is what an
older or a different CPU would run. Prints the outcomes that differ (found, steps, clues),
the largest difference of the find times and of the swept mass, and writes nothing else.

Run from the repository root (about two grids' time)::

    python docs/cpu_paths.py [--episodes 500] [-- extra wisar-eval arguments]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
OTHER_CPU = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4", "NUMBA_CPU_NAME": "generic"}


def _grid(out: Path, episodes: int, extra: list[str], env: dict[str, str]) -> list[Any]:
    cmd = [sys.executable, "-m", "baselines.evaluate", "--episodes", str(episodes),
           "--no-progress", "--out", str(out), *extra]  # fmt: skip
    subprocess.run(cmd, cwd=ROOT, env={**os.environ, **env}, check=True, capture_output=True)
    return list(json.loads((out / "episodes.json").read_text()))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=500, help="episodes of the grid")
    ap.add_argument("extra", nargs="*", help="more wisar-eval arguments (after --)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        native = _grid(Path(tmp) / "native", args.episodes, args.extra, {})
        other = _grid(Path(tmp) / "other", args.episodes, args.extra,
                      {**OTHER_CPU, "NUMBA_CACHE_DIR": str(Path(tmp) / "cache")})  # fmt: skip
    key = ("policy", "n_rays", "index")
    a = {tuple(r[k] for k in key): r for r in native}
    b = {tuple(r[k] for k in key): r for r in other}
    outcome = ("found", "steps", "clues_found")
    moved = [k for k in a if tuple(a[k][f] for f in outcome) != tuple(b[k][f] for f in outcome)]
    same = [k for k in a if k not in moved]
    dt = max((abs(a[k]["found_at_s"] - b[k]["found_at_s"]) for k in same if a[k]["found"]),
             default=0.0)  # fmt: skip
    dm = max((abs(a[k]["mass_swept"] - b[k]["mass_swept"]) for k in same), default=0.0)
    print(f"{len(a)} episodes; outcomes that differ (found, steps, clues): {len(moved)}")
    for k in moved:
        print(f"  {k}: native {[a[k][f] for f in outcome]}, other {[b[k][f] for f in outcome]}")
    print(f"largest difference elsewhere: find time {dt:.3g} s, swept mass {dm:.3g}")


if __name__ == "__main__":
    main()
