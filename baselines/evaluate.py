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
from collections.abc import Callable, Sequence
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import wisar_env
from baselines import make_policy
from baselines.episodes import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    run_episode,
    stratified_slice,
)
from baselines.report import markdown_table, summarise, wilson_interval, write_outputs
from baselines.runner import AUTO_BATCH, Task, WorkerDied, evaluate, task_key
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
        default=None,
        help="episodes of one policy stepped together per worker on the batched core (the "
        "same results for the scripted policies; ppo: to float32 rounding). Default: "
        f"{AUTO_BATCH} for the scripted policies, ppo: one env per episode, 1 for a terrain "
        "drawn per episode",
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
