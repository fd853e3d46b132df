"""Evaluate search policies on a fixed, seeded grid of episodes (console script ``wisar-eval``).

By default every policy runs the paper's 500 episodes ([M11] §V-A): 10 target speeds (the
mid-decile quantiles 5 %, 15 %, ..., 95 % of the nominal speed PDF) x 50 evenly spaced initial
directions, episode ``i`` seeded ``seed + i`` so that every policy meets exactly the same
people, terrain, clues and ray offsets. Results are written as JSON (one record per episode),
a markdown summary (success rate with a Wilson 95 % interval, median time to find; with several
policies, beside each rate the paired comparison with ``basic_motion``, else the first policy,
on the same episodes: discordant pairs, McNemar's exact p and paired bootstrap intervals of the
difference in median and mean time to find with misses at the time limit; and the time by which
25/50/75/90 % of all episodes are found) and PNG plots (success vs ray count when several are
given, the fraction of all episodes found against search time per policy, and the paths of one
episode in the manner of [M11] Fig. 13; ``--no-plots`` skips them and matplotlib). A failed
write (a full disk) ends in one line naming the file, exit status 1; the files written before
it are whole.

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
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import wisar_env
from baselines import make_policy, policy_source
from baselines.evaluation.episodes import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    run_episode,
    stratified_slice,
)
from baselines.evaluation.io import JsonLines, check_writable, read_json_lines
from baselines.evaluation.outputs import WriteError, failure_line, naming, write_text
from baselines.evaluation.report import markdown_table, summarise, summarise_paired, write_outputs
from baselines.evaluation.runner import AUTO_BATCH, WorkerDied, evaluate
from baselines.evaluation.tasks import RunEnv, Task, TaskKey
from wisar_env._optional import MissingExtraError

__all__ = [
    "EpisodeResult",
    "EpisodeSpec",
    "EvalPlan",
    "WorkerDied",
    "episode_grid",
    "evaluate",
    "main",
    "run_episode",
    "stratified_slice",
    "summarise",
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


def _saved_envs(policies: Sequence[str]) -> dict[str, RunEnv]:
    """The env saved with each policy loaded from a path (``PolicySource.saved_env``), of
    those that name one.

    Raises:
        FileNotFoundError: If a ``ppo:`` checkpoint does not exist.
    """
    saved: dict[str, RunEnv] = {}
    for p in policies:
        loaded = policy_source(p)
        env = None if loaded is None else loaded[0].saved_env(loaded[1])
        if env is not None:
            saved[p] = env
    return saved


def _clashes(saved: dict[str, RunEnv], scenario: str | None, user: dict[str, Any]) -> list[str]:
    """The fields (``"scenario"`` or override names) the saved envs disagree on and the user
    did not pin."""
    envs = list(saved.values())
    clash = ["scenario"] if len({e.scenario for e in envs}) > 1 and scenario is None else []
    overrides = [dict(e.overrides) for e in envs]
    keys = {k for ov in overrides for k in ov}
    clash += [k for k in sorted(keys - set(user))
              if len({json.dumps(ov.get(k)) for ov in overrides}) > 1]  # fmt: skip
    return clash


def _clash_error(saved: dict[str, RunEnv], clash: list[str]) -> ValueError:
    """What each checkpoint needs of the fields in ``clash``."""

    def need(env: RunEnv, k: str) -> str:
        value = env.scenario if k == "scenario" else dict(env.overrides).get(k)
        return f"{k}={value!r}"

    needs = "; ".join(f"{p} needs " + ", ".join(need(e, k) for k in clash)
                      for p, e in saved.items())  # fmt: skip
    return ValueError(
        f"these checkpoints were trained on different envs ({needs}); evaluate them in "
        f"separate runs, or pin {', '.join(clash)} with --scenario/--robots/--set"
    )


def resolve_env(
    policies: Sequence[str], scenario: str | None, user: dict[str, Any]
) -> tuple[RunEnv, list[str]]:
    """The env to evaluate on: the one saved with the ``ppo:`` checkpoints (issue 11) unless
    the user's ``--scenario``/``--robots``/``--set`` say otherwise, field by field.

    Returns:
        ``(env, notes)``; ``notes`` say what was used and why.

    Raises:
        ValueError: If checkpoints need different envs the user did not pin.
        FileNotFoundError: If a ``ppo:`` checkpoint does not exist.
    """
    saved = _saved_envs(policies)
    if not saved:
        return RunEnv.of(scenario or "paper_example", user), []
    clash = _clashes(saved, scenario, user)
    if clash:
        raise _clash_error(saved, clash)
    base, *rest = saved.values()
    merged = {**dict(base.overrides), **user}
    for e in rest:
        merged.update({k: v for k, v in e.overrides if k not in user})
    used = scenario or base.scenario
    note = (
        f"evaluating on the env saved with {', '.join(saved)}: scenario {used!r}, overrides "
        f"{merged}"
    )
    if scenario or user:
        pinned = {**({"scenario": scenario} if scenario else {}), **user}
        note += f" (yours: {pinned})"
    return RunEnv.of(used, merged), [note]


@dataclass(frozen=True, slots=True)
class EvalPlan:
    """What ``wisar-eval`` evaluates: its record is ``evaluation.json``, which ``--resume``
    must match.

    Attributes:
        policies: The policy specs, in table order.
        env: The env (scenario and overrides; no ray sweep).
        rays: The ray counts swept (None: the env's).
        speeds, directions: The grid's size.
        episodes: The episodes of the grid run (None: all).
        seed: The base seed.
        target_speed: A fixed nominal target speed, m/s, for every episode (None: the grid).
        target_heading_deg: The fixed target's initial heading, degrees.
    """

    policies: tuple[str, ...]
    env: RunEnv
    rays: tuple[int, ...] | None
    speeds: int
    directions: int
    episodes: int | None
    seed: int
    target_speed: float | None
    target_heading_deg: float

    @property
    def fixed_target(self) -> tuple[float, float] | None:
        """``(speed_mps, heading_rad)`` of the fixed target (None: the grid)."""
        if self.target_speed is None:
            return None
        return self.target_speed, math.radians(self.target_heading_deg)

    def record(self) -> dict[str, Any]:
        """The JSON record (``evaluation.json``), as read back."""
        plan = {
            "policies": list(self.policies), "scenario": self.env.scenario,
            "overrides": dict(self.env.overrides),
            "rays": None if self.rays is None else list(self.rays), "speeds": self.speeds,
            "directions": self.directions, "episodes": self.episodes, "seed": self.seed,
            "target_speed": self.target_speed, "target_heading_deg": self.target_heading_deg,
        }  # fmt: skip
        return dict(json.loads(json.dumps(plan)))


def _load_stream(path: Path) -> dict[TaskKey, EpisodeResult]:
    """The finished episodes of ``episodes.jsonl`` by key (torn or foreign lines skipped)."""
    names = {f.name for f in fields(EpisodeResult)}
    done = {}
    for rec in read_json_lines(path):
        tag = rec.get("task")
        if not (isinstance(tag, list) and len(tag) == 2) or not names <= set(rec):
            continue
        r = EpisodeResult(**{k: rec[k] for k in names})
        done[TaskKey.of_record(tag, r)] = r
    return done


def _add_env_and_grid_arguments(parser: argparse.ArgumentParser) -> None:
    """The policies, the env and the episode grid."""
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


def _add_run_arguments(parser: argparse.ArgumentParser) -> None:
    """The config overrides, the workers and backend, and the output folder."""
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
    parser.add_argument("--no-plots", action="store_true",
                        help="write no PNG plots (matplotlib is then not imported)")  # fmt: skip
    parser.add_argument(
        "--backend",
        choices=["local", "ray"],
        default="local",
        help="local processes (default) or Ray tasks (needs the ray extra)",
    )
    parser.add_argument(
        "--address", help="Ray cluster address with --backend ray (default: start a local Ray)"
    )


def _parser() -> argparse.ArgumentParser:
    """``wisar-eval``'s argument parser."""
    parser = argparse.ArgumentParser(
        prog="wisar-eval", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    _add_env_and_grid_arguments(parser)
    _add_run_arguments(parser)
    return parser


def _plan_of(parser: argparse.ArgumentParser, args: argparse.Namespace) -> EvalPlan:
    """The plan of the command line, on the env saved with its checkpoints unless it says
    otherwise (printed)."""
    try:
        user = dict(_parse_set(s) for s in args.set)
    except ValueError as exc:
        parser.error(str(exc))
    if args.robots is not None:
        user["n_robots"] = args.robots
    policies = args.policy or ["basic_motion"]
    try:
        env, notes = resolve_env(policies, args.scenario, user)
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    for note in notes:
        print(note, flush=True)
    return EvalPlan(
        policies=tuple(policies), env=env, rays=None if args.rays is None else tuple(args.rays),
        speeds=args.speeds, directions=args.directions, episodes=args.episodes, seed=args.seed,
        target_speed=args.target_speed, target_heading_deg=args.target_heading_deg,
    )  # fmt: skip


def _open_run(
    parser: argparse.ArgumentParser, plan: EvalPlan, out: Path, resume: bool
) -> dict[TaskKey, EpisodeResult]:
    """Start the run folder (``evaluation.json``, an empty ``episodes.jsonl``), or with
    ``resume`` check that its plan is this one; the episodes already finished."""
    stream, plan_file = out / "episodes.jsonl", out / "evaluation.json"
    record = plan.record()
    if not resume:
        write_text(plan_file, json.dumps(record, indent=1) + "\n")
        write_text(stream, "")
        return {}
    if not (plan_file.is_file() and stream.is_file()):
        parser.error(f"--resume: {out} holds no partial evaluation (evaluation.json, "
                     "episodes.jsonl)")  # fmt: skip
    old = json.loads(plan_file.read_text())
    diff = sorted(k for k in record.keys() | old.keys() if record.get(k) != old.get(k))
    if diff:
        parser.error(f"--resume: the evaluation in {out} used other settings ({diff})")
    done = _load_stream(stream)
    print(f"resuming: {len(done)} finished episodes in {stream}", flush=True)
    return done


def _run(
    plan: EvalPlan, args: argparse.Namespace, stream: Path, done: dict[TaskKey, EpisodeResult]
) -> list[EpisodeResult]:
    """Every episode of the plan, each appended to ``stream`` as it finishes."""
    writer = JsonLines(stream)

    def sink(task: Task, result: EpisodeResult) -> None:
        with naming(stream):
            writer.write({**asdict(result), "task": task.key.tag()})

    try:
        return evaluate(
            list(plan.policies),
            scenario=plan.env.scenario,
            rays=plan.rays,
            overrides=dict(plan.env.overrides),
            n_speeds=plan.speeds,
            n_directions=plan.directions,
            episodes=plan.episodes,
            seed=plan.seed,
            workers=args.workers,
            progress=not args.no_progress,
            fixed_target=plan.fixed_target,
            sink=sink,
            done=done,
            allow_sb3_zip=args.allow_sb3_zip,
            batch=args.batch,
            backend=args.backend,
            address=args.address,
        )
    finally:
        writer.close()


def _write_results(plan: EvalPlan, args: argparse.Namespace, command: Sequence[str],
                   results: list[EpisodeResult], resumed: int, wall_s: float) -> None:  # fmt: skip
    """The summary, the plots (the paths of the first policy's first episode) and the
    console table."""
    env = plan.env.parallel_env()
    state = None
    if not args.no_plots:
        first = make_policy(plan.policies[0], allow_sb3_zip=args.allow_sb3_zip)
        _, state = run_episode(env, first, _spec_of(results[0]), record=True)
    meta = {
        "scenario": plan.env.scenario,
        "policies": list(plan.policies),
        "overrides": dict(plan.env.overrides),
        "seed": plan.seed,
        "workers": args.workers,
        "backend": args.backend,
        "wall_s": wall_s,
        "resumed_episodes": resumed,
        "time_limit_s": float(env.unwrapped.config.episode.time_limit_s),
        "command": "wisar-eval " + " ".join(command),
        "wisar_env_version": wisar_env.__version__,
    }
    rows = summarise_paired(results, meta["time_limit_s"])
    files = write_outputs(results, args.out, meta=meta, paths_state=state, rows=rows,
                          plots=not args.no_plots)  # fmt: skip
    files["stream"] = args.out / "episodes.jsonl"
    print(markdown_table(rows))
    ran = len(results) - resumed
    print(
        f"{ran} episodes in {wall_s:.1f} s ({ran / max(wall_s, 1e-9):.2f} episodes/s, "
        f"{args.workers} worker(s)); wrote:"
    )
    for f in files.values():
        print(f"  {f}")


def main(argv: Sequence[str] | None = None) -> int:
    """``wisar-eval`` (see the module docstring); the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.address is not None and args.backend != "ray":
        parser.error("--address needs --backend ray")
    plan = _plan_of(parser, args)
    out: Path = args.out
    try:
        check_writable(out)
    except OSError as exc:
        parser.error(str(exc))
    stream = out / "episodes.jsonl"
    try:
        done = _open_run(parser, plan, out, args.resume)
    except WriteError as exc:
        print(failure_line("wisar-eval", exc), file=sys.stderr)
        return 1
    t0 = time.perf_counter()
    try:
        results = _run(plan, args, stream, done)
    except MissingExtraError as exc:
        parser.exit(2, f"wisar-eval: error: {exc}\n")
    except (ValueError, FileNotFoundError) as exc:
        parser.error(str(exc))
    except WriteError as exc:
        print(f"{failure_line('wisar-eval', exc)}; the finished episodes are kept in "
              f"{stream}; free some space and run the same command with --resume",
              file=sys.stderr)  # fmt: skip
        return 1
    except (WorkerDied, KeyboardInterrupt) as exc:
        what = str(exc) or "interrupted"
        print(f"wisar-eval: {what}; the finished episodes are kept in {stream}; run the same "
              "command with --resume to finish", file=sys.stderr)  # fmt: skip
        return 1 if isinstance(exc, WorkerDied) else 130
    wall = time.perf_counter() - t0
    command = argv if argv is not None else sys.argv[1:]
    try:
        _write_results(plan, args, command, results, len(done), wall)
    except WriteError as exc:
        print(f"{failure_line('wisar-eval', exc)}; the episodes are kept in {stream}; free "
              "some space and run the same command with --resume", file=sys.stderr)  # fmt: skip
        return 1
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
