"""Evaluate search policies on a fixed, seeded grid of episodes (console script ``wisar-eval``).

By default every policy runs the paper's 500 episodes ([M11] §V-A): 10 target speeds (the
mid-decile quantiles 5 %, 15 %, ..., 95 % of the nominal speed PDF) x 50 evenly spaced initial
directions, episode ``i`` seeded ``seed + i`` so that every policy meets exactly the same
people, terrain, clues and ray offsets. Results are written as JSON (one record per episode),
a markdown summary (success rate with a Wilson 95 % interval, median time to find) and PNG
plots (success vs ray count when several are given, time-to-find CDF per policy, and the paths
of one episode in the manner of [M11] Fig. 13).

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
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

import wisar_env
from baselines import make_policy
from baselines.metrics import SweptMass
from wisar_env._optional import MissingExtraError

__all__ = [
    "EpisodeResult",
    "EpisodeSpec",
    "episode_grid",
    "evaluate",
    "main",
    "run_episode",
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
    t_end = float(info["time_s"])
    head = float(raw.world.state.head_start_s)
    result = EpisodeResult(
        policy=policy.name,
        n_rays=int(raw.config.prediction.n_rays),
        index=spec.index,
        seed=spec.seed,
        target_speed_mps=spec.target_speed_mps,
        target_heading_rad=spec.target_heading_rad,
        found=found,
        found_at_s=t_end if found else None,
        time_to_find_s=t_end - head if found else None,
        clues_found=int(info["clues_found"]),
        mass_swept=float(mass.total),
        steps=steps,
    )
    return result, (raw.world.state if record else None)


# ------------------------------------------------------------------------------ workers
_WORKER: dict[str, Any] = {}


def _worker_run(task: tuple[str, str, dict[str, Any], EpisodeSpec]) -> EpisodeResult:
    policy_spec, scenario, overrides, spec = task
    key = (scenario, json.dumps(overrides, sort_keys=True))
    if _WORKER.get("key") != key:
        _WORKER["env"] = wisar_env.parallel_env(scenario=scenario, **overrides)
        _WORKER["key"] = key
    if _WORKER.get("policy_spec") != policy_spec:
        _WORKER["policy"] = make_policy(policy_spec)
        _WORKER["policy_spec"] = policy_spec
    return run_episode(_WORKER["env"], _WORKER["policy"], spec)[0]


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
        episodes: run only the first ``episodes`` of the grid (quick looks).
        seed: base seed.
        workers: processes (1 runs in this process).
        progress: show a progress bar.
        fixed_target: ``(speed_mps, heading_rad)`` for every episode instead of the grid
            (e.g. the §VI example, 0.17 m/s at -150 deg, over many seeds); ``episodes``
            episodes (default 100) with seeds ``seed + i``.
        backend: ``"local"`` (this process or ``workers`` processes) or ``"ray"`` (Ray tasks,
            :mod:`baselines.ray_backend`; ``workers`` CPUs for a local Ray instance).
        address: Ray cluster address for ``backend="ray"`` (None: a local instance).

    Returns:
        Results ordered by (policy, rays, episode index); identical for any worker count.
    """
    overrides = dict(overrides or {})
    probe = wisar_env.parallel_env(scenario=scenario, **overrides)
    pdf = probe.unwrapped.config.target.profile.speed_pdf
    probe.close()
    if fixed_target is not None:
        v, h = fixed_target
        specs = [EpisodeSpec(i, seed + i, float(v), float(h)) for i in range(episodes or 100)]
    else:
        specs = episode_grid(pdf, n_speeds, n_directions, seed)[:episodes]
    ray_list: list[int | None] = list(rays) if rays else [None]
    tasks = []
    for p in policies:
        make_policy(p)  # fail fast on a bad name
        for n in ray_list:
            ov = dict(overrides) if n is None else {**overrides, "n_rays": int(n)}
            tasks += [(p, scenario, ov, s) for s in specs]
    if backend not in ("local", "ray"):
        raise ValueError(f"backend={backend!r} is invalid: must be 'local' or 'ray'")
    bar = _progress(len(tasks), progress)
    results: list[EpisodeResult] = []
    if backend == "ray":
        from baselines.ray_backend import run_tasks

        results = run_tasks(
            tasks, address=address, num_cpus=workers, on_result=lambda _: bar.update(1)
        )
    elif workers <= 1:
        for t in tasks:
            results.append(_worker_run(t))
            bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for r in pool.map(_worker_run, tasks, chunksize=max(1, len(tasks) // (8 * workers))):
                results.append(r)
                bar.update(1)
    bar.close()
    return results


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
    files["episodes"].write_text(json.dumps([asdict(r) for r in results], indent=1))
    files["summary_json"].write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
    files["summary_md"].write_text(
        f"# Evaluation: {meta['scenario']}\n\n{markdown_table(rows)}\n"
        f"Command: `{meta['command']}`  \nWall time: {meta['wall_s']:.1f} s\n"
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
    parser.add_argument("--scenario", default="paper_example", choices=sorted(wisar_env.SCENARIOS))
    parser.add_argument("--robots", type=int, help="number of robots (overrides the scenario)")
    parser.add_argument(
        "--rays", type=int, nargs="+", help="ray counts to sweep (Table II: 3 5 10 15 25 40)"
    )
    parser.add_argument(
        "--speeds", type=int, default=10, help="target speeds in the grid (default 10)"
    )
    parser.add_argument(
        "--directions", type=int, default=50, help="target directions in the grid (default 50)"
    )
    parser.add_argument("--episodes", type=int, help="run only the first N episodes of the grid")
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    parser.add_argument(
        "--target-speed",
        type=float,
        metavar="MPS",
        help="fixed nominal target speed for every episode (with --target-heading-deg)",
    )
    parser.add_argument(
        "--target-heading-deg",
        type=float,
        default=0.0,
        metavar="DEG",
        help="fixed initial target heading, degrees (default 0)",
    )
    parser.add_argument(
        "--workers",
        type=int,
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

    overrides = dict(_parse_set(s) for s in args.set)
    if args.robots is not None:
        overrides["n_robots"] = args.robots
    policies = args.policy or ["basic_motion"]
    t0 = time.perf_counter()
    try:
        results = evaluate(
            policies,
            scenario=args.scenario,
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
            backend=args.backend,
            address=args.address,
        )
    except MissingExtraError as exc:
        parser.exit(2, f"wisar-eval: error: {exc}\n")
    except ValueError as exc:
        parser.error(str(exc))
    wall = time.perf_counter() - t0
    env = wisar_env.parallel_env(scenario=args.scenario, **overrides)
    example = results[0]
    _, state = run_episode(env, make_policy(policies[0]), _spec_of(example), record=True)
    meta = {
        "scenario": args.scenario,
        "policies": policies,
        "overrides": overrides,
        "seed": args.seed,
        "workers": args.workers,
        "backend": args.backend,
        "wall_s": wall,
        "time_limit_s": float(env.unwrapped.config.episode.time_limit_s),
        "command": "wisar-eval " + " ".join(argv if argv is not None else sys.argv[1:]),
        "wisar_env_version": wisar_env.__version__,
    }
    files = write_outputs(results, args.out, meta=meta, paths_state=state)
    print(markdown_table(summarise(results)))
    print(
        f"{len(results)} episodes in {wall:.1f} s ({len(results) / wall:.2f} episodes/s, "
        f"{args.workers} worker(s)); wrote:"
    )
    for f in files.values():
        print(f"  {f}")
    return 0


def _spec_of(r: EpisodeResult) -> EpisodeSpec:
    return EpisodeSpec(r.index, r.seed, r.target_speed_mps, r.target_heading_rad)


def _parse_set(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise SystemExit(f"--set expects FIELD=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    try:
        parsed: Any = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
    return key.strip(), parsed


if __name__ == "__main__":
    raise SystemExit(main())
