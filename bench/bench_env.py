"""Env steps per second: ``wisar_v1`` (paper_example, 19 robots) vs MPE2 ``simple_spread``
with N = 19, measured in the same run on one core.

Both envs get uniformly random actions drawn up front with numpy (the policy's cost is not
the env's), are stepped through whole episodes (reset on the end of an episode, resets
included in the time) and are timed with ``time.perf_counter``. Run::

    python bench/bench_env.py [--steps 20000] [--peer-steps 600]

MPE2 is optional (``pip install wisar-env[bench]``); without it the peer is reported as unavailable.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import wisar_env


def _run(env: Any, actions: Any, steps: int, seed: int) -> tuple[float, int]:
    """Step ``env`` ``steps`` times with pre-drawn actions; (seconds, episodes)."""
    env.reset(seed=seed)
    agents = list(env.possible_agents)
    episodes = 1
    t0 = time.perf_counter()
    for k in range(steps):
        if not env.agents:
            env.reset()
            episodes += 1
        act = actions[k % len(actions)]
        env.step({a: act[i] for i, a in enumerate(agents)})
    return time.perf_counter() - t0, episodes


def bench_wisar(steps: int, scenario: str, action_type: str) -> dict[str, Any]:
    env = wisar_env.parallel_env(scenario, action_type=action_type)
    n = len(env.possible_agents)
    rng = np.random.default_rng(0)
    if action_type == "discrete":
        actions = list(rng.integers(0, 9, (4096, n)))
    else:
        actions = list(rng.uniform(-1.0, 1.0, (4096, n, 2)).astype(np.float32))
    _run(env, actions, min(200, steps), seed=1)  # warm-up (terrain cache, imports)
    secs, eps = _run(env, actions, steps, seed=0)
    return {
        "env": f"wisar_v1/{scenario}/{action_type}",
        "agents": n,
        "steps": steps,
        "episodes": eps,
        "seconds": secs,
        "steps_per_s": steps / secs,
    }


def _simple_spread() -> tuple[Any, str] | None:
    """MPE2's ``simple_spread`` (v4 in mpe2 >= 1.1, v3 before), or None."""
    import importlib

    names = ("mpe2.simple_spread_v4", "mpe2.simple_spread_v3", "pettingzoo.mpe.simple_spread_v3")
    for mod in names:
        try:
            return importlib.import_module(mod), mod.rsplit(".", 1)[-1]
        except ImportError:
            continue
    return None


def bench_mpe(steps: int, n: int) -> dict[str, Any] | None:
    found = _simple_spread()
    if found is None:
        return None
    module, name = found
    env = module.parallel_env(N=n, max_cycles=25, continuous_actions=False)
    rng = np.random.default_rng(0)
    actions = list(rng.integers(0, 5, (4096, n)))
    _run(env, actions, min(20, steps), seed=1)
    secs, eps = _run(env, actions, steps, seed=0)
    return {
        "env": f"mpe2 {name} N={n}",
        "agents": n,
        "steps": steps,
        "episodes": eps,
        "seconds": secs,
        "steps_per_s": steps / secs,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20000, help="wisar env steps to time")
    p.add_argument("--peer-steps", type=int, default=600, help="MPE2 env steps to time")
    p.add_argument("--scenario", default="paper_example")
    args = p.parse_args(argv)
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        core = "pinned to one core"
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        core = "not pinned"
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"wisar_env {wisar_env.__version__}, {platform.processor() or platform.machine()}, {core}"
    )
    rows = [
        bench_wisar(args.steps, args.scenario, "continuous"),
        bench_wisar(args.steps // 2, args.scenario, "discrete"),
    ]
    peer = bench_mpe(args.peer_steps, 19)
    for r in rows + ([peer] if peer else []):
        print(
            f"{r['env']:<42} agents={r['agents']:>3}  steps={r['steps']:>6}  "
            f"episodes={r['episodes']:>4}  {r['steps_per_s']:>9.1f} env steps/s"
        )
    if peer is None:
        print("mpe2 simple_spread: unavailable (pip install mpe2)")
    else:
        print(f"speed-up vs {peer['env']}: {rows[0]['steps_per_s'] / peer['steps_per_s']:.1f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
