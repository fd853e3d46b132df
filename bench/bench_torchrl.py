"""The native TorchRL env (``wisar_env.torchrl.WisarEnv``) against the raw core, in one run.

Three ways to step ``B`` searches of ``paper_example`` (19 robots) with uniformly random
actions, on one core (``OMP/MKL_NUM_THREADS=1``, one torch thread):

* ``raw core``: ``wisar_env.vector_env(B).step`` with the actions drawn up front (numpy);
* ``WisarEnv.rollout``: TorchRL's own loop, random actions from the action spec;
* ``collector``: TorchRL's collector (``Collector``, ``SyncDataCollector`` before 0.15) with
  no policy (random actions), ``frames_per_batch = B x steps``, as BenchMARL makes it (each
  batch handed out as a copy) and with ``return_same_td=True`` (no copy).

Each figure is agent-steps a second (searches x robots x steps over the wall time, the first
batch not timed). Needs the ``torchrl`` extra.

Run::

    python bench/bench_torchrl.py [--num-envs 1024] [--steps 20]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import torch  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import wisar_env  # noqa: E402
from wisar_env.torchrl import WisarEnv  # noqa: E402


def raw_core(b: int, steps: int) -> float:
    venv = wisar_env.vector_env(b, "paper_example", seed=0)
    venv.reset()
    acts = np.random.default_rng(0).uniform(-1, 1, (steps + 1, b, venv.n_agents, 2))
    venv.step(acts[0])
    t0 = time.perf_counter()
    for a in acts[1:]:
        venv.step(a)
    return b * venv.n_agents * steps / (time.perf_counter() - t0)


def rollout(b: int, steps: int) -> float:
    env = WisarEnv(num_envs=b, scenario="paper_example", seed=0)
    env.rollout(1, break_when_any_done=False)
    t0 = time.perf_counter()
    env.rollout(steps, break_when_any_done=False)
    return b * env.n_agents * steps / (time.perf_counter() - t0)


def collector(b: int, steps: int, same_td: bool = False) -> float:
    from torchrl import collectors

    make = getattr(collectors, "Collector", None) or collectors.SyncDataCollector
    env = WisarEnv(num_envs=b, scenario="paper_example", seed=0)
    coll = make(env, None, frames_per_batch=b * steps, total_frames=3 * b * steps,
                return_same_td=same_td)  # fmt: skip
    it = iter(coll)
    next(it)  # the first batch (its reset) is not timed
    t0 = time.perf_counter()
    next(it)
    rate = b * env.n_agents * steps / (time.perf_counter() - t0)
    coll.shutdown()
    return rate


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--num-envs", type=int, default=1024, help="searches stepped together")
    ap.add_argument("--steps", type=int, default=20, help="steps timed per figure")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    b, steps = args.num_envs, args.steps
    rows = [("raw core (`vector_env.step`)", raw_core(b, steps)),
            ("`WisarEnv.rollout`", rollout(b, steps)),
            ("TorchRL collector (as BenchMARL makes it)", collector(b, steps)),
            ("TorchRL collector, `return_same_td=True`", collector(b, steps, True))]  # fmt: skip
    base = rows[0][1]
    import torchrl

    print(f"# paper_example, B = {b}, {steps} steps, 19 robots, one thread, torchrl "
          f"{torchrl.__version__}, torch {torch.__version__}")  # fmt: skip
    print("| route | agent-steps/s | of the raw core |\n|---|---|---|")
    for name, rate in rows:
        print(f"| {name} | {rate:,.0f} | {rate / base:.2f}x |")


if __name__ == "__main__":
    main()
