"""SB3 collection in the ``team19`` training setting: ``CoreVecEnv`` agent-steps/s.

The env of ``training/configs/team19.toml`` (``paper_example``, 19 robots, the 5 nearest
teammates observed, the coverage term on), its 32 copies spread over its 8 training terrains
(``terrain_seeds``: copy ``i`` on terrain ``i % 8``), stepped through SB3's
``step_async`` / ``step_wait`` with random actions drawn up front (the policy's cost is not the
env's), auto-resets and SB3 infos included. One core. Run::

    python bench/bench_collect.py [--steps 40] [--copies 32]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from training.core_vec_env import CoreVecEnv  # noqa: E402
from training.env_spec import EnvSpec  # noqa: E402
from training.settings import tomllib  # noqa: E402


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=40, help="timed vec-env steps")
    ap.add_argument("--copies", type=int, default=32, help="env copies (team19: 32)")
    args = ap.parse_args(argv)
    cfg = tomllib.loads((ROOT / "training/configs/team19.toml").read_text())
    spec = EnvSpec(cfg["run"]["scenario"], dict(cfg["env"]))
    terrains = {"terrain_seeds": tuple(cfg["run"]["train_terrains"])}
    env = CoreVecEnv(spec, args.copies, seed=0, terrains=terrains)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (args.steps + 5, env.num_envs, 2)).astype(np.float32)
    env.reset()
    for k in range(5):  # untimed: the kernels load, the first propagation happens
        env.step_async(actions[k])
        env.step_wait()
    t0 = time.perf_counter()
    for k in range(5, args.steps + 5):
        env.step_async(actions[k])
        env.step_wait()
    rate = args.steps * env.num_envs / (time.perf_counter() - t0)
    print(f"team19 collection, {args.copies} copies x {env.n_agents} robots on "
          f"{len(cfg['run']['train_terrains'])} terrains: {rate:,.0f} agent-steps/s")  # fmt: skip


if __name__ == "__main__":
    main()
