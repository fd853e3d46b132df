"""Evaluate search policies on a fixed, seeded grid of episodes (console script ``wisar-eval``).

By default every policy runs the paper's 500 episodes ([M11] §V-A): 10 target speeds (the
mid-decile quantiles 5 %, 15 %, ..., 95 % of the nominal speed PDF) x 50 evenly spaced initial
directions, episode ``i`` seeded ``seed + i`` so that every policy meets exactly the same
people, terrain, clues and ray offsets. Results are written as JSON (one record per episode),
a markdown summary (success rate with a Wilson 95 % interval, median time to find) and PNG
plots (success vs ray count when several are given, time-to-find CDF per policy, and the paths
of one episode in the manner of [M11] Fig. 13).

Every finished episode is appended at once to ``episodes.jsonl`` in the output folder (one
JSON line each), so a killed run or a dead worker loses no finished episode; ``--resume``
runs only the episodes that file lacks (without it a new evaluation replaces the folder's
files). The output folder is checked to be writable before
any episode runs, and every file is written atomically.

``--policy ppo:PATH`` evaluates on the scenario and overrides saved with the checkpoint unless
``--scenario``, ``--robots`` or ``--set`` say otherwise (printed at the start). Checkpoints that
need different envs cannot share one run.

Examples::

    wisar-eval                                   # basic motion on paper_example, 500 episodes
    wisar-eval --policy basic_motion --policy nonprobabilistic --workers 2
    wisar-eval --rays 3 5 10 15 25 40            # Table II sweep
    wisar-eval --speeds 2 --directions 4 --set n_robots=5 --scenario flat
    wisar-eval --backend ray --address auto      # the grid as Ray tasks on a cluster
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

import wisar_env
from baselines import POLICIES, make_policy
from baselines.metrics import SweptMass
from wisar_env._optional import MissingExtraError
from wisar_env.io import JsonLines, atomic_write_text, check_writable, read_json_lines

__all__ = [
    "EpisodeResult",
    "EpisodeSpec",
    "WorkerDied",
    "episode_grid",
    "evaluate",
    "main",
    "run_episode",
    "stratified_slice",
    "summarise",
    "wilson_interval",
]


@dataclass(frozen=True, slots=True)
class EpisodeSpec:
    """One episode of the grid: its index, seed, and the person's nominal speed and heading."""

    index: int
    seed: int
    target_speed_mps: float
    target_heading_rad: float


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """What one episode produced (the JSON record)."""

    policy: str
    n_rays: int
    index: int
    seed: int
    target_speed_mps: float
    target_heading_rad: float
    found: bool
    found_at_s: float | None
    time_to_find_s: float | None
    clues_found: int
    mass_swept: float
    steps: int


def episode_grid(
    speed_pdf: Any, n_speeds: int = 10, n_directions: int = 50, seed: int = 0
) -> list[EpisodeSpec]:
    """The ``n_speeds x n_directions`` grid of [M11] §V-A.

    Speeds are the PDF's quantiles at ``(i + 1/2) / n_speeds``; directions ``2 pi j /
    n_directions``. Episode ``i * n_directions + j`` gets seed ``seed + index``.
    """
    if n_speeds < 1 or n_directions < 1:
        raise ValueError(f"n_speeds and n_directions must be >= 1, got {n_speeds}, {n_directions}")
    levels = (np.arange(n_speeds) + 0.5) / n_speeds
    speeds = speed_pdf.contour_speeds(levels)
    specs = []
    for i, v in enumerate(speeds):
        for j in range(n_directions):
            idx = i * n_directions + j
            specs.append(EpisodeSpec(idx, seed + idx, float(v), 2.0 * math.pi * j / n_directions))
    return specs


def stratified_slice(
    specs: Sequence[EpisodeSpec], n_speeds: int, n_directions: int, episodes: int | None
) -> list[EpisodeSpec]:
    """``episodes`` episodes of a speed-major grid spread over both speeds and directions.

    Episode ``k`` of the slice is grid cell (speed ``k mod n_speeds``, direction
    ``floor(k n_directions / episodes)``): every speed recurs as evenly as the count allows
    and the directions are spread evenly round the circle (50 episodes of the 10 x 50 grid
    take each direction once, each speed five times). The whole grid when ``episodes`` is
    None or at least its size. The episodes keep their grid index and seed, so a slice
    episode equals the same episode of the full run.

    Raises:
        ValueError: If ``episodes < 1``.
    """
    total = n_speeds * n_directions
    if episodes is None or episodes >= total:
        return list(specs)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes={episodes!r} is invalid: must be an integer >= 1")
    k = np.arange(episodes)
    cells = (k % n_speeds) * n_directions + (k * n_directions) // episodes
    return [specs[int(c)] for c in cells]


def wilson_interval(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % by default)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, centre - half), min(1.0, centre + half))


def run_episode(
    env: Any,
    policy: Any,
    spec: EpisodeSpec,
    *,
    record: bool = False,
    on_step: Callable[[Any], None] | None = None,
) -> tuple[EpisodeResult, Any]:
    """Play one episode; return its result (and, with ``record``, the final world state).

    ``on_step(env)``, if given, is called after the reset and after every step (e.g. to draw a
    frame, as ``wisar-render`` does).
    """
    options: dict[str, Any] = {
        "target_speed_mps": spec.target_speed_mps,
        "target_heading_rad": spec.target_heading_rad,
    }
    deploy = getattr(policy, "deployment", None)
    start = deploy(env.unwrapped.config, spec.seed) if deploy is not None else None
    if start is not None:
        options["robots_m"] = start
    obs, infos = env.reset(seed=spec.seed, options=options)
    policy.reset(env, spec.seed)
    raw = env.unwrapped
    mass = SweptMass(raw)
    steps = 0
    info: dict[str, Any] = next(iter(infos.values()))
    if on_step is not None:
        on_step(env)
    while env.agents:
        actions = policy.act(obs, env)
        before = raw.world.state.robots_m.copy()
        obs, _, _, _, infos = env.step(actions)
        mass.update(before, raw.world.state.robots_m)
        steps += 1
        if on_step is not None:
            on_step(env)
        if infos:
            info = next(iter(infos.values()))
    found = bool(info["found"])
    t_found = float(raw.world.state.found_time_s)  # the contact time, not the step's end
    head = float(raw.world.state.head_start_s)
    result = EpisodeResult(
        policy=policy.name,
        n_rays=int(raw.config.prediction.n_rays),
        index=spec.index,
        seed=spec.seed,
        target_speed_mps=spec.target_speed_mps,
        target_heading_rad=spec.target_heading_rad,
        found=found,
        found_at_s=t_found if found else None,
        time_to_find_s=t_found - head if found else None,
        clues_found=int(info["clues_found"]),
        mass_swept=float(mass.total),
        steps=steps,
    )
    return result, (raw.world.state if record else None)


# ------------------------------------------------------------------------------ workers
_WORKER: dict[str, Any] = {}


Task = tuple[str, str, dict[str, Any], EpisodeSpec]


def _worker_run(task: Task) -> EpisodeResult:
    policy_spec, scenario, overrides, spec = task
    key = (scenario, json.dumps(overrides, sort_keys=True))
    if _WORKER.get("key") != key:
        _WORKER["env"] = wisar_env.parallel_env(scenario=scenario, **overrides)
        _WORKER["key"] = key
    if _WORKER.get("policy_spec") != policy_spec:
        allow = bool(_WORKER.get("allow_sb3_zip", False))
        _WORKER["policy"] = make_policy(policy_spec, allow_sb3_zip=allow)
        _WORKER["policy_spec"] = policy_spec
    return run_episode(_WORKER["env"], _WORKER["policy"], spec)[0]


def _worker_chunk(
    chunk: list[Task], allow_sb3_zip: bool = False, batch: bool = False
) -> list[EpisodeResult]:
    _WORKER["allow_sb3_zip"] = allow_sb3_zip
    if batch and _batchable(chunk):
        from baselines.batch import run_batch

        policy, scenario, overrides, _ = chunk[0]
        cfg = wisar_env.make_config(scenario, **overrides)
        return run_batch(cfg, POLICIES[policy], [t[3] for t in chunk])
    return [_worker_run(t) for t in chunk]


def _batchable(chunk: list[Task]) -> bool:
    """All of one scripted policy, scenario and overrides (one batch on the core)."""
    p, sc, ov, _ = chunk[0]
    return p in POLICIES and all(t[0] == p and t[1] == sc and t[2] == ov for t in chunk)


def _chunks(tasks: list[Task], size: int, batch: int) -> list[list[Task]]:
    """Consecutive tasks in chunks of ``size``; with ``batch`` > 1, chunks of up to
    ``batch`` tasks that share policy, scenario and overrides."""
    if batch <= 1:
        return [tasks[i : i + size] for i in range(0, len(tasks), size)]
    out: list[list[Task]] = []
    for t in tasks:
        if out and len(out[-1]) < batch and _batchable([*out[-1][:1], t]):
            out[-1].append(t)
        else:
            out.append([t])
    return out


class WorkerDied(RuntimeError):
    """A worker process died; the episodes finished before are kept (``done`` of them)."""

    def __init__(self, done: int, total: int) -> None:
        super().__init__(
            f"a worker process died (BrokenProcessPool) after {done} of {total} episodes"
        )
        self.done, self.total = done, total


def task_key(task: Task) -> tuple[str, int | None, int, int]:
    """What identifies a task in the stream: (policy spec, ray override, index, seed)."""
    policy, _, overrides, spec = task
    n = overrides.get("n_rays") if "n_rays" in overrides else None
    return (policy, None if n is None else int(n), spec.index, spec.seed)


def _run_tasks(
    tasks: list[Task],
    workers: int,
    bar: Any,
    sink: Callable[[Task, EpisodeResult], None],
    allow_sb3_zip: bool,
    batch: int = 1,
) -> None:
    """Run ``tasks``, handing each result to ``sink`` as soon as it is finished (with
    ``batch`` > 1, as soon as its batch is).

    Raises:
        WorkerDied: If a worker process dies (every result finished before went to ``sink``).
    """
    if workers <= 1:
        _WORKER["allow_sb3_zip"] = allow_sb3_zip
        for chunk in _chunks(tasks, 1, batch):
            for t, r in zip(chunk, _worker_chunk(chunk, allow_sb3_zip, batch > 1), strict=True):
                sink(t, r)
                bar.update(1)
        return
    size = max(1, min(4, len(tasks) // (8 * workers)))
    chunks = _chunks(tasks, size, batch)
    done = 0
    pool = ProcessPoolExecutor(max_workers=workers)
    try:
        pending = {pool.submit(_worker_chunk, c, allow_sb3_zip, batch > 1): c for c in chunks}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_COMPLETED)
            broken = False
            for fut in finished:
                chunk = pending.pop(fut)
                try:
                    results = fut.result()
                except BrokenProcessPool:
                    broken = True
                    continue
                for t, r in zip(chunk, results, strict=True):
                    sink(t, r)
                done += len(results)
                bar.update(len(results))
            if broken:
                for fut in list(pending):  # keep whatever else had finished
                    if fut.done() and fut.exception() is None:
                        for t, r in zip(pending[fut], fut.result(), strict=True):
                            sink(t, r)
                        done += len(pending[fut])
                raise WorkerDied(done, len(tasks))
    except BaseException:  # a dead worker, Ctrl-C: do not wait for the queued episodes
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()


def evaluate(
    policies: Sequence[str],
    *,
    scenario: str = "paper_example",
    rays: Sequence[int] | None = None,
    overrides: dict[str, Any] | None = None,
    n_speeds: int = 10,
    n_directions: int = 50,
    episodes: int | None = None,
    seed: int = 0,
    workers: int = 1,
    progress: bool = True,
    fixed_target: tuple[float, float] | None = None,
    sink: Callable[[Task, EpisodeResult], None] | None = None,
    done: dict[tuple[str, int | None, int, int], EpisodeResult] | None = None,
    allow_sb3_zip: bool = False,
    batch: int = 1,
    backend: str = "local",
    address: str | None = None,
) -> list[EpisodeResult]:
    """Run every policy (and ray count) on the same episode grid.

    Args:
        policies: policy specs (names or ``ppo:PATH``).
        scenario: a key of ``wisar_env.SCENARIOS``.
        rays: ray counts to sweep (None: the scenario's).
        overrides: further config overrides by field name.
        n_speeds, n_directions: grid size.
        episodes: run only ``episodes`` of the grid, stratified over speeds and directions
            (:func:`stratified_slice`).
        seed: base seed.
        workers: processes (1 runs in this process).
        progress: show a progress bar.
        fixed_target: ``(speed_mps, heading_rad)`` for every episode instead of the grid
            (e.g. the §VI example, 0.17 m/s at -150 deg, over many seeds); ``episodes``
            episodes (default 100) with seeds ``seed + i``.
        sink: Called with ``(task, result)`` as each episode finishes (streaming).
        done: Results already finished, by :func:`task_key` (``--resume``); not run again.
        allow_sb3_zip: Let ``ppo:`` load stable-baselines3 zips (unpickled: trusted only).
        batch: Episodes of a scripted policy stepped together per worker on the batched core
            (:func:`baselines.batch.run_batch`; experimental); 1: each in its own env. The
            results are the same.
        backend: ``"local"`` (this process or ``workers`` processes) or ``"ray"`` (Ray tasks,
            :mod:`baselines.ray_backend`; ``workers`` CPUs for a local Ray instance).
        address: Ray cluster address for ``backend="ray"`` (None: a local instance).

    Returns:
        Results ordered by (policy, rays, episode index); identical for any worker count.

    Raises:
        WorkerDied: If a worker process dies (results finished before went to ``sink``).
    """
    overrides = dict(overrides or {})
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch={batch!r} is invalid: must be an integer >= 1")
    if batch > 1:
        from wisar_env.core import make_params

        make_params(wisar_env.make_config(scenario, **overrides))  # the core supports it
    probe = wisar_env.parallel_env(scenario=scenario, **overrides)
    pdf = probe.unwrapped.config.target.profile.speed_pdf
    probe.close()
    if fixed_target is not None:
        v, h = fixed_target
        specs = [EpisodeSpec(i, seed + i, float(v), float(h)) for i in range(episodes or 100)]
    else:
        grid = episode_grid(pdf, n_speeds, n_directions, seed)
        specs = stratified_slice(grid, n_speeds, n_directions, episodes)
    ray_list: list[int | None] = list(rays) if rays else [None]
    tasks = []
    for p in policies:
        make_policy(p, allow_sb3_zip=allow_sb3_zip)  # fail fast on a bad name or checkpoint
        for n in ray_list:
            ov = dict(overrides) if n is None else {**overrides, "n_rays": int(n)}
            tasks += [(p, scenario, ov, s) for s in specs]
    if backend not in ("local", "ray"):
        raise ValueError(f"backend={backend!r} is invalid: must be 'local' or 'ray'")
    by_key = dict(done or {})
    todo = [t for t in tasks if task_key(t) not in by_key]

    def keep(task: Task, result: EpisodeResult) -> None:
        by_key[task_key(task)] = result
        if sink is not None:
            sink(task, result)

    bar = _progress(len(todo), progress)
    try:
        if backend == "ray":
            from baselines.ray_backend import run_tasks

            ray_results = run_tasks(
                todo, address=address, num_cpus=workers, on_result=lambda _: bar.update(1)
            )
            for t, r in zip(todo, ray_results, strict=True):
                keep(t, r)
        else:
            _run_tasks(todo, workers, bar, keep, allow_sb3_zip, batch)
    finally:
        bar.close()
    return [by_key[task_key(t)] for t in tasks]


def _progress(total: int, enabled: bool) -> Any:
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover - tqdm is a dependency
        enabled = False
    if not enabled:

        class _Null:
            def update(self, n: int) -> None: ...

            def close(self) -> None: ...

        return _Null()
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr)


# ------------------------------------------------------------------------------ reports
def summarise(results: Iterable[EpisodeResult]) -> list[dict[str, Any]]:
    """One row per (policy, ray count): success rate with Wilson 95 % CI, median time etc."""
    groups: dict[tuple[str, int], list[EpisodeResult]] = {}
    for r in results:
        groups.setdefault((r.policy, r.n_rays), []).append(r)
    rows = []
    for (policy, n_rays), rs in groups.items():
        k = sum(r.found for r in rs)
        lo, hi = wilson_interval(k, len(rs))
        times = [r.time_to_find_s for r in rs if r.time_to_find_s is not None]
        rows.append(
            {
                "policy": policy,
                "n_rays": n_rays,
                "episodes": len(rs),
                "found": k,
                "success_rate": k / len(rs),
                "ci95": [lo, hi],
                "median_time_to_find_s": float(np.median(times)) if times else None,
                "mean_clues_found": float(np.mean([r.clues_found for r in rs])),
                "mean_mass_swept": float(np.mean([r.mass_swept for r in rs])),
            }
        )
    return rows


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The summary as a markdown table."""
    head = (
        "| policy | rays | episodes | success | 95 % CI (Wilson) | median time to find (s) "
        "| clues found | mass swept |\n|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for r in rows:
        med = "—" if r["median_time_to_find_s"] is None else f"{r['median_time_to_find_s']:.0f}"
        lines.append(
            f"| {r['policy']} | {r['n_rays']} | {r['episodes']} | {100 * r['success_rate']:.1f} % "
            f"| {100 * r['ci95'][0]:.1f}–{100 * r['ci95'][1]:.1f} % | {med} "
            f"| {r['mean_clues_found']:.2f} | {r['mean_mass_swept']:.3f} |"
        )
    return head + "\n".join(lines) + "\n"


def write_outputs(
    results: Sequence[EpisodeResult], out: Path, *, meta: dict[str, Any], paths_state: Any = None
) -> dict[str, Path]:
    """Write ``episodes.json``, ``summary.json``, ``summary.md`` and the PNG plots."""
    out.mkdir(parents=True, exist_ok=True)
    rows = summarise(results)
    files = {
        "episodes": out / "episodes.json",
        "summary_json": out / "summary.json",
        "summary_md": out / "summary.md",
    }
    atomic_write_text(files["episodes"], json.dumps([asdict(r) for r in results], indent=1))
    atomic_write_text(files["summary_json"], json.dumps({"meta": meta, "rows": rows}, indent=1))
    atomic_write_text(
        files["summary_md"],
        f"# Evaluation: {meta['scenario']}\n\n{markdown_table(rows)}\n"
        f"Command: `{meta['command']}`  \nWall time: {meta['wall_s']:.1f} s\n",
    )
    from baselines.plots import plot_paths, plot_success_vs_rays, plot_time_cdf

    files["time_cdf"] = plot_time_cdf(
        results, out / "time_to_find_cdf.png", time_limit_s=meta["time_limit_s"]
    )
    if len({r.n_rays for r in results}) > 1:
        files["success_vs_rays"] = plot_success_vs_rays(rows, out / "success_vs_rays.png")
    if paths_state is not None:
        files["paths"] = plot_paths(paths_state, out / "episode_paths.png")
    return files


def _int_at_least(lo: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{v} is invalid: must be >= {lo}")
        return v

    return parse


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text} is invalid: must be finite")
    return v


def resolve_env(
    policies: Sequence[str], scenario: str | None, user: dict[str, Any]
) -> tuple[str, dict[str, Any], list[str]]:
    """The env to evaluate on: the one saved with the ``ppo:`` checkpoints (issue 11) unless
    the user's ``--scenario``/``--robots``/``--set`` say otherwise, field by field.

    Returns:
        ``(scenario, overrides, notes)``; ``notes`` say what was used and why.

    Raises:
        ValueError: If checkpoints need different envs the user did not pin.
        FileNotFoundError: If a ``ppo:`` checkpoint does not exist.
    """
    saved: dict[str, Any] = {}
    for p in policies:
        if p.startswith("ppo:"):
            from training.checkpoint import checkpoint_env_spec  # torch-free: reads the JSON

            spec = checkpoint_env_spec(p[4:])
            if spec is not None:
                saved[p] = spec
    if not saved:
        return scenario or "paper_example", dict(user), []
    specs = list(saved.values())
    clash = []
    if len({s.scenario for s in specs}) > 1 and scenario is None:
        clash.append("scenario")
    keys = {k for s in specs for k in s.overrides}
    for k in sorted(keys - set(user)):
        if len({json.dumps(s.overrides.get(k)) for s in specs}) > 1:
            clash.append(k)
    if clash:
        needs = "; ".join(
            f"{p} needs "
            + ", ".join(
                f"scenario={s.scenario!r}" if k == "scenario" else f"{k}={s.overrides.get(k)!r}"
                for k in clash
            )
            for p, s in saved.items()
        )
        raise ValueError(
            f"these checkpoints were trained on different envs ({needs}); evaluate them in "
            f"separate runs, or pin {', '.join(clash)} with --scenario/--robots/--set"
        )
    base = specs[0]
    merged = {**base.overrides, **user}
    for s in specs[1:]:
        merged.update({k: v for k, v in s.overrides.items() if k not in user})
    used = scenario or base.scenario
    note = (
        f"evaluating on the env saved with {', '.join(saved)}: scenario {used!r}, overrides "
        f"{merged}"
    )
    if scenario or user:
        pinned = {**({"scenario": scenario} if scenario else {}), **user}
        note += f" (yours: {pinned})"
    return used, merged, [note]


def _plan(args: argparse.Namespace, scenario: str, overrides: dict[str, Any],
          policies: list[str]) -> dict[str, Any]:  # fmt: skip
    plan = {
        "policies": policies, "scenario": scenario, "overrides": overrides, "rays": args.rays,
        "speeds": args.speeds, "directions": args.directions, "episodes": args.episodes,
        "seed": args.seed, "target_speed": args.target_speed,
        "target_heading_deg": args.target_heading_deg,
    }  # fmt: skip
    return dict(json.loads(json.dumps(plan)))


def _load_stream(path: Path) -> dict[tuple[str, int | None, int, int], EpisodeResult]:
    names = {f.name for f in fields(EpisodeResult)}
    done = {}
    for rec in read_json_lines(path):
        task = rec.get("task")
        if not (isinstance(task, list) and len(task) == 2) or not names <= set(rec):
            continue
        r = EpisodeResult(**{k: rec[k] for k in names})
        done[(str(task[0]), task[1], r.index, r.seed)] = r
    return done


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="wisar-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--policy",
        action="append",
        metavar="NAME",
        help="basic_motion (default), nonprobabilistic, random, sweep, or ppo:PATH; repeatable",
    )
    parser.add_argument(
        "--scenario",
        choices=sorted(wisar_env.SCENARIOS),
        help="scenario (default: the one saved with a ppo: checkpoint, else paper_example)",
    )
    parser.add_argument(
        "--robots", type=_int_at_least(1), help="number of robots (overrides the scenario)"
    )
    parser.add_argument(
        "--rays",
        type=_int_at_least(3),
        nargs="+",
        help="ray counts to sweep (Table II: 3 5 10 15 25 40)",
    )
    parser.add_argument(
        "--speeds", type=_int_at_least(1), default=10, help="target speeds in the grid (default 10)"
    )
    parser.add_argument(
        "--directions",
        type=_int_at_least(1),
        default=50,
        help="target directions in the grid (default 50)",
    )
    parser.add_argument(
        "--episodes",
        type=_int_at_least(1),
        metavar="N",
        help="run only N episodes of the grid, stratified over speeds x directions (each "
        "speed as often as N allows, directions spread round the circle); with "
        "--target-speed, the number of seeds (default 100)",
    )
    parser.add_argument("--seed", type=_int_at_least(0), default=0, help="base seed (default 0)")
    parser.add_argument(
        "--target-speed",
        type=_finite,
        metavar="MPS",
        help="fixed nominal target speed for every episode (with --target-heading-deg)",
    )
    parser.add_argument(
        "--target-heading-deg",
        type=_finite,
        default=0.0,
        metavar="DEG",
        help="fixed initial target heading, degrees (default 0)",
    )
    parser.add_argument(
        "--workers",
        type=_int_at_least(1),
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default: min(2, cpus))",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="any config override, e.g. --set time_limit_s=3600; repeatable",
    )
    parser.add_argument("--out", type=Path, default=Path("results/eval"), help="output folder")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="finish the evaluation in --out: run only the episodes episodes.jsonl lacks",
    )
    parser.add_argument(
        "--allow-sb3-zip",
        action="store_true",
        help="let ppo: load stable-baselines3 .zip files (unpickled: only files you trust)",
    )
    parser.add_argument(
        "--batch",
        type=_int_at_least(1),
        default=1,
        help="episodes of a scripted policy stepped together per worker on the batched core "
        "(experimental; same results; default 1)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local processes (default) or Ray tasks (needs the ray extra)",
    )
    parser.add_argument(
        "--address", help="Ray cluster address with --backend ray (default: start a local Ray)"
    )
    args = parser.parse_args(argv)
    if args.address is not None and args.backend != "ray":
        parser.error("--address needs --backend ray")

    try:
        user = dict(_parse_set(s) for s in args.set)
    except ValueError as exc:
        parser.error(str(exc))
    if args.robots is not None:
        user["n_robots"] = args.robots
    policies = args.policy or ["basic_motion"]
    try:
        scenario, overrides, notes = resolve_env(policies, args.scenario, user)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    for note in notes:
        print(note, flush=True)
    out: Path = args.out
    try:
        check_writable(out)
    except OSError as exc:
        parser.error(str(exc))
    plan = _plan(args, scenario, overrides, policies)
    stream, plan_file = out / "episodes.jsonl", out / "evaluation.json"
    done: dict[tuple[str, int | None, int, int], EpisodeResult] = {}
    if args.resume:
        if not (plan_file.is_file() and stream.is_file()):
            parser.error(f"--resume: {out} holds no partial evaluation (evaluation.json, "
                         "episodes.jsonl)")  # fmt: skip
        old = json.loads(plan_file.read_text())
        diff = sorted(k for k in plan.keys() | old.keys() if plan.get(k) != old.get(k))
        if diff:
            parser.error(f"--resume: the evaluation in {out} used other settings ({diff})")
        done = _load_stream(stream)
        print(f"resuming: {len(done)} finished episodes in {stream}", flush=True)
    else:
        atomic_write_text(plan_file, json.dumps(plan, indent=1) + "\n")
        atomic_write_text(stream, "")
    t0 = time.perf_counter()
    writer = JsonLines(stream)

    def sink(task: Task, result: EpisodeResult) -> None:
        writer.write({**asdict(result), "task": list(task_key(task)[:2])})

    try:
        results = evaluate(
            policies,
            scenario=scenario,
            rays=args.rays,
            overrides=overrides,
            n_speeds=args.speeds,
            n_directions=args.directions,
            episodes=args.episodes,
            seed=args.seed,
            workers=args.workers,
            progress=not args.no_progress,
            fixed_target=None
            if args.target_speed is None
            else (args.target_speed, math.radians(args.target_heading_deg)),
            sink=sink,
            done=done,
            allow_sb3_zip=args.allow_sb3_zip,
            batch=args.batch,
            backend=args.backend,
            address=args.address,
        )
    except MissingExtraError as exc:
        parser.exit(2, f"wisar-eval: error: {exc}\n")
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    except (WorkerDied, KeyboardInterrupt) as exc:
        what = str(exc) or "interrupted"
        print(f"wisar-eval: {what}; the finished episodes are kept in {stream}; run the same "
              "command with --resume to finish", file=sys.stderr)  # fmt: skip
        return 1 if isinstance(exc, WorkerDied) else 130
    finally:
        writer.close()
    wall = time.perf_counter() - t0
    env = wisar_env.parallel_env(scenario=scenario, **overrides)
    example = results[0]
    first = make_policy(policies[0], allow_sb3_zip=args.allow_sb3_zip)
    _, state = run_episode(env, first, _spec_of(example), record=True)
    meta = {
        "scenario": scenario,
        "policies": policies,
        "overrides": overrides,
        "seed": args.seed,
        "workers": args.workers,
        "backend": args.backend,
        "wall_s": wall,
        "resumed_episodes": len(done),
        "time_limit_s": float(env.unwrapped.config.episode.time_limit_s),
        "command": "wisar-eval " + " ".join(argv if argv is not None else sys.argv[1:]),
        "wisar_env_version": wisar_env.__version__,
    }
    files = write_outputs(results, out, meta=meta, paths_state=state)
    files["stream"] = stream
    print(markdown_table(summarise(results)))
    ran = len(results) - len(done)
    print(
        f"{ran} episodes in {wall:.1f} s ({ran / max(wall, 1e-9):.2f} episodes/s, "
        f"{args.workers} worker(s)); wrote:"
    )
    for f in files.values():
        print(f"  {f}")
    return 0


def _spec_of(r: EpisodeResult) -> EpisodeSpec:
    return EpisodeSpec(r.index, r.seed, r.target_speed_mps, r.target_heading_rad)


def _parse_set(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise ValueError(f"--set expects FIELD=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    try:
        parsed: Any = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
    return key.strip(), parsed


if __name__ == "__main__":
    raise SystemExit(main())
