"""The batched core (``wisar_env.vector_env``): env-steps/s and a per-part breakdown.

Full ``paper_example`` dynamics (person with perturbations, shelters and slope; clues;
known and unknown obstacles; propagation every 10 steps; exact swept detection), 19 robots,
uniformly random actions drawn up front, for B = 1, 64, 256, 1024 searches stepped together
(auto-reset included), on one core (``OMP/OPENBLAS/MKL_NUM_THREADS=1``). The parts are timed
by wrapping the core's functions (µs per env-step = per search per step):

* ``person``: the lost person's motion (:func:`wisar_env.core.person.advance_person`);
* ``motion``: robot motion with the obstacle slide (:func:`~wisar_env.core.sensing.move_robots`);
* ``detection``: broad phase + exact swept contacts (:func:`~wisar_env.core.sensing.sense`);
* ``prediction``: the scheduled propagations (one array call for all the searches due,
  :func:`wisar_env.core.predict.propagate_many`) and the re-wraps / relocations after a
  discovery or a clue (a Python loop over those searches);
* ``observations``: :func:`~wisar_env.core.observe.observe_batch`;
* ``reset``: auto-resets of ended searches; ``other``: the rest of the step (bookkeeping).

With ``--vmas`` it also steps VMAS ``simple_spread`` (N = 19, CPU, one torch thread, B = the
largest size, random actions drawn up front) in the same run, the peer of issue 9 (``pip
install vmas``; not in the ``bench`` extra, it needs torch). ``--threads 1,2`` repeats the
largest size on each thread count (``vector_env(num_threads=...)``). ``--scaling`` prints
how the cost grows with the work at B = 256: robots 4 / 19 / 50 / 100 / 200 (with
``n_obs_teammates = 8``, so the observation's size stays put), model rays 16 / 64 / 360 and
terrain grids of 257^2 / 513^2 / 1025^2 cells over the same map. ``--reset`` times one
``reset`` of B = 1024 searches (µs a search). Every kernel is compiled (or loaded from
numba's cache) before anything is timed.

Run::

    python bench/bench_core.py [--steps 30] [--sizes 1,64,256,1024] [--vmas] [--threads 1,2]
        [--scaling] [--reset]
"""

from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import importlib  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import wisar_env  # noqa: E402
import wisar_env.vector as vector  # noqa: E402

# the submodule (wisar_env.core re-exports a function of the same name)
core_step = importlib.import_module("wisar_env.core.step")
PARTS = ("person", "motion", "detection", "prediction", "observations", "reset", "other")
_T: dict[str, float] = defaultdict(float)
_DEPTH = [0]


def _timed(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    """``fn`` timed under ``name`` (outermost calls only: a reset's head start is reset)."""

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if _DEPTH[0]:
            return fn(*args, **kwargs)
        _DEPTH[0] += 1
        t0 = time.perf_counter()
        try:
            return fn(*args, **kwargs)
        finally:
            _T[name] += time.perf_counter() - t0
            _DEPTH[0] -= 1

    return wrapper


def _instrument() -> None:
    core_step._advance_person = _timed("person", core_step._advance_person)  # type: ignore[attr-defined]
    core_step.move_robots = _timed("motion", core_step.move_robots)  # type: ignore[assignment]
    core_step.sense = _timed("detection", core_step.sense)  # type: ignore[assignment]
    for name in ("rewrap_batch", "update_search", "propagate_batch", "relocate_batch"):
        setattr(core_step, name, _timed("prediction", getattr(core_step, name)))
    vector.observe_batch = _timed("observations", vector.observe_batch)  # type: ignore[assignment]
    vector.core_reset = _timed("reset", vector.core_reset)  # type: ignore[assignment]


def run(b: int, steps: int, seed: int = 0, threads: int = 1, **overrides: Any) -> dict[str, float]:
    """Time ``steps`` steps of ``b`` searches; the reset before is not timed."""
    venv = wisar_env.vector_env(b, "paper_example", seed=seed, num_threads=threads, **overrides)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, (steps, b, venv.n_agents, 2)).astype(np.float32)
    venv.reset()
    # the first step after reset is not typical (no propagation yet): warm up one step
    venv.step(actions[0])
    _T.clear()
    t0 = time.perf_counter()
    for k in range(steps):
        venv.step(actions[k])
    total = time.perf_counter() - t0
    parts = {p: _T.get(p, 0.0) for p in PARTS[:-1]}
    parts["other"] = total - sum(parts.values())
    out = {p: 1e6 * v / (steps * b) for p, v in parts.items()}
    out["total_us"] = 1e6 * total / (steps * b)
    out["env_steps_per_s"] = steps * b / total
    out["agent_steps_per_s"] = steps * b * venv.n_agents / total
    return out


def run_vmas(b: int, steps: int, n: int = 19) -> float | None:
    """VMAS simple_spread env-steps/s with ``b`` envs (None if VMAS is not installed)."""
    try:
        import torch
        import vmas
    except ImportError:
        return None
    torch.set_num_threads(1)
    env = vmas.make_env("simple_spread", num_envs=b, device="cpu", continuous_actions=True,
                        n_agents=n, seed=0)  # fmt: skip
    env.reset()
    gen = torch.Generator().manual_seed(0)
    actions = [[torch.rand(b, 2, generator=gen) * 2 - 1 for _ in range(n)] for _ in range(10)]
    env.step(actions[0])
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 10])
    return steps * b / (time.perf_counter() - t0)


def _row(label: str, r: dict[str, float]) -> str:
    cells = [label, f"{r['env_steps_per_s']:,.0f}", f"{r['agent_steps_per_s']:,.0f}",
             f"{r['total_us']:.0f}", *(f"{r[p]:.1f}" for p in PARTS)]  # fmt: skip
    return "| " + " | ".join(cells) + " |"


def _scaling(steps: int) -> None:
    """The cost per env-step at B = 256 as robots, rays and terrain cells grow."""
    print("\n# scaling at B = 256 (paper_example otherwise)")
    print("| case | env-steps/s | agent-steps/s | µs/env-step | " + " | ".join(PARTS) + " |")
    print("|" + "---|" * (4 + len(PARTS)))
    cases: list[tuple[str, dict[str, Any]]] = [
        (f"{n} robots", {"n_robots": n, "n_obs_teammates": 8}) for n in (4, 19, 50, 100, 200)
    ]
    cases += [(f"{r} rays", {"n_rays": r}) for r in (16, 64, 360)]
    size = 3000.0  # the paper's map, sampled on finer or coarser grids
    cases += [(f"{c}^2 cells", {"grid_shape": (c, c), "cell_size_m": size / (c - 1)})
              for c in (257, 513, 1025)]  # fmt: skip
    for label, kw in cases:
        run(1, 12, **kw)  # compiles what the case's shapes need, untimed
        print(_row(label, run(256, steps, **kw)), flush=True)


def _reset(b: int = 1024) -> None:
    from wisar_env.core import make_params, reset
    from wisar_env.scenarios import make_config

    params = make_params(make_config("paper_example"))
    reset(params, list(range(8)))
    t0 = time.perf_counter()
    reset(params, list(range(b)))
    print(f"\nreset of B = {b}: {1e6 * (time.perf_counter() - t0) / b:,.0f} µs a search")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=30, help="timed steps per batch size")
    ap.add_argument("--sizes", default="1,64,256,1024", help="batch sizes, comma-separated")
    ap.add_argument("--vmas", action="store_true", help="also time VMAS simple_spread")
    ap.add_argument("--threads", default="", help="thread counts for the largest size, e.g. 1,2")
    ap.add_argument("--scaling", action="store_true", help="robots / rays / terrain scaling")
    ap.add_argument("--reset", action="store_true", help="time a reset of 1024 searches")
    args = ap.parse_args(argv)
    _instrument()
    print(f"# batched core, paper_example, {platform.processor() or platform.machine()}, "
          f"numpy {np.__version__}, {args.steps} steps per size, one thread")  # fmt: skip
    head = ["B", "env-steps/s", "agent-steps/s", "µs/env-step", *PARTS]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    sizes = [int(s) for s in args.sizes.split(",")]
    run(1, 12)  # untimed: loads the compiled kernels (numba's cache) once, at a propagation
    _T.clear()
    for b in sizes:
        print(_row(str(b), run(b, args.steps)), flush=True)
    for t in [int(x) for x in args.threads.split(",") if x]:
        run(64, 3, threads=t)  # compiles the threaded kernels, untimed
        print(_row(f"{sizes[-1]}, {t} threads", run(sizes[-1], args.steps, threads=t)),
              flush=True)  # fmt: skip
    if args.scaling:
        _scaling(args.steps)
    if args.reset:
        _reset()
    if args.vmas:
        rate = run_vmas(sizes[-1], args.steps)
        if rate is None:
            print("VMAS: not installed")
        else:
            print(f"VMAS simple_spread N=19 CPU B={sizes[-1]}: {rate:,.0f} env-steps/s, "
                  f"{19 * rate:,.0f} agent-steps/s")  # fmt: skip


if __name__ == "__main__":
    main()
