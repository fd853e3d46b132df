"""The benchmark: named tasks with fixed test episodes, one command to score any policy on them,
and a leaderboard.

A task is a scenario, a team size and a fixed set of 500 seeded episodes (the paper's 10 x 50
grid of speeds and directions, [M11] §V-A), on the scenario's terrain or spread over terrains
that no shipped learned team saw in training or selection:

* ``paper-19`` - ``paper_example`` with its 19 robots (the paper's experiment);
* ``team-10``, ``team-6`` - the same with 10 and 6 robots;
* ``unseen-terrain`` - 19 robots, the grid spread over the procedural terrains 300-309
  (grid episode ``i`` on terrain ``300 + i mod 10``: the test of ``training.protocol``);
* ``real-terrain`` - 19 robots on the shipped real DEM (``jacksboro``);
* ``team-4``, ``team-30``, ``team-50`` - ``paper_example`` with team sizes no shipped learned
  team trained on (an any-size policy's reach beyond its training sizes);
* ``arizona-cases`` - the search for 36 real lost hikers of Arizona (``arizona`` scene: each
  person at its case's real find when the search starts, 2 episodes a case; docs/real_cases.md),
  played only when named.

Every policy meets the same people on a task: a loaded policy (``ppo:PATH``) runs on the
task's scenario and team size with its own saved observation and reward settings, which
change no dynamics. A checkpoint whose observations do not fit a task (one trained for a fixed
team size without ``n_obs_teammates``) is left out of that task, and the leaderboard says why.

Usage::

    python -m baselines.evaluation.benchmark --out results/benchmark     # the scripted policies
    python -m baselines.evaluation.benchmark --policy ppo:run/best --policy basic_motion --out DIR
    python -m baselines.evaluation.benchmark --task team-6 --episodes 100 --out /tmp/b
    python -m baselines.evaluation.benchmark --from docs/data/benchmark.jsonl.gz results/mine

Every finished group (policy, task, terrain) is appended to ``episodes.jsonl``; ``--resume``
runs only the groups it lacks. ``leaderboard.md`` has one row per policy and per task the
success rate with its Wilson 95 % interval, the median time to find, and the paired
comparison with basic motion on the same episodes (found by one only, McNemar's exact p).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from baselines.evaluation.episodes import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    grid_on_terrains,
    stratified_slice,
)
from baselines.evaluation.io import complete_groups
from baselines.evaluation.outputs import WriteError, failure_line, open_run, write_text
from baselines.evaluation.stats import discordant, mcnemar_exact, pair_episodes, wilson_interval
from wisar_env.config import EnvConfig

__all__ = [
    "POLICIES",
    "TASKS",
    "BenchTask",
    "leaderboard",
    "main",
    "read_board",
    "read_task_episodes",
    "register_task",
    "run_group",
    "task_groups",
]


@dataclass(frozen=True, slots=True)
class BenchTask:
    """A named task: a scenario, a team size and where its 500 episodes are played.

    Attributes:
        name: The task's name.
        what: One line for the leaderboard.
        scenario: A key of ``wisar_env.SCENARIOS``.
        n_robots: The team size.
        terrains: Procedural terrain seeds the grid is spread over (``()``: the scenario's).
        episodes_file: A JSON file of :data:`EPISODES_DIR` holding the task's episodes instead
            of the grid (a list of ``index``, ``seed``, ``target_speed_mps``,
            ``target_heading_rad``; other keys are notes).
        default: Played when no ``--task`` is given.
    """

    name: str
    what: str
    scenario: str
    n_robots: int
    terrains: tuple[int, ...] = ()
    episodes_file: str = ""
    default: bool = True

    def overrides(self) -> dict[str, Any]:
        """The task's config overrides (its team size)."""
        return {"n_robots": self.n_robots}


_TASKS: dict[str, BenchTask] = {
    t.name: t
    for t in (
        BenchTask("paper-19", "paper_example, 19 robots", "paper_example", 19),
        BenchTask("team-10", "paper_example, 10 robots", "paper_example", 10),
        BenchTask("team-6", "paper_example, 6 robots", "paper_example", 6),
        BenchTask(
            "unseen-terrain",
            "19 robots on terrains 300-309",
            "paper_example",
            19,
            tuple(range(300, 310)),
        ),
        BenchTask("real-terrain", "jacksboro (real DEM), 19 robots", "jacksboro", 19),
        BenchTask("team-4", "paper_example, 4 robots (untrained size)", "paper_example", 4),
        BenchTask("team-30", "paper_example, 30 robots (untrained size)", "paper_example", 30),
        BenchTask("team-50", "paper_example, 50 robots (untrained size)", "paper_example", 50),
        BenchTask(
            "arizona-cases",
            "36 real lost hikers of Arizona, 2 episodes each, 19 robots",
            "arizona",
            19,
            episodes_file="arizona_cases.json",
            default=False,
        ),
    )
}
#: Where the tasks' episode files are (package data).
EPISODES_DIR = Path(__file__).with_name("data")
#: The benchmark's tasks, by name (read-only: add one with :func:`register_task`).
TASKS: MappingProxyType[str, BenchTask] = MappingProxyType(_TASKS)


def register_task(task: BenchTask) -> BenchTask:
    """Add ``task`` to :data:`TASKS` (``--task NAME`` of :func:`main` in this process then
    plays it, and the leaderboard has its rows).

    Raises:
        ValueError: If the name is invalid or taken (a published task is never replaced),
            the scenario is not in ``wisar_env.SCENARIOS`` or the team size is invalid.
    """
    import wisar_env
    from wisar_env._checks import check_new_name

    check_new_name("task", task.name, _TASKS)
    if task.scenario not in wisar_env.SCENARIOS:
        raise ValueError(f"task {task.name!r}: scenario={task.scenario!r} is invalid: must be "
                         f"one of {tuple(wisar_env.SCENARIOS)}")  # fmt: skip
    wisar_env.make_config(task.scenario, **task.overrides())  # names a bad team size
    _TASKS[task.name] = task
    return task


#: The scripted policies scored by default.
POLICIES = ("basic_motion", "nonprobabilistic", "random")
REFERENCE = "basic_motion"


@dataclass(frozen=True, slots=True)
class Group:
    """One batch: a policy's episodes of a task on one terrain (None: the scenario's)."""

    policy: str
    task: str
    terrain: int | None
    specs: tuple[EpisodeSpec, ...]

    @property
    def key(self) -> tuple[str, str, int | None]:
        """What names the group in ``episodes.jsonl``."""
        return self.policy, self.task, self.terrain


def task_config(task: BenchTask, policy: str) -> EnvConfig:
    """The config a policy plays ``task`` on: the task's scenario and team size, with a
    checkpoint's saved settings for the rest (:func:`baselines.evaluate.resolve_env`)."""
    from baselines.evaluate import resolve_env

    env, _ = resolve_env([policy] if ":" in policy else [], task.scenario, task.overrides())
    return env.config()


def task_episodes(
    task: BenchTask, episodes: int | None = None
) -> dict[int | None, list[EpisodeSpec]]:
    """The task's episodes by terrain (None: the scenario's): the 10 x 50 grid of its speed
    PDF, seeds 0-499 (or a stratified slice of ``episodes``)."""
    import wisar_env

    if task.episodes_file:
        specs = read_task_episodes(EPISODES_DIR / task.episodes_file)
        return {None: specs if episodes is None else specs[:episodes]}
    config = wisar_env.make_config(task.scenario, **task.overrides())
    if task.terrains:
        return {t: specs for t, specs in grid_on_terrains(config, task.terrains, episodes).items()}
    grid = episode_grid(config.target.person_speed_pdf, 10, 50, seed=0)
    return {None: stratified_slice(grid, 10, 50, episodes)}


def read_task_episodes(path: Path) -> list[EpisodeSpec]:
    """The episodes of a task's episode file (JSON only: reading runs no code).

    Raises:
        ValueError: Naming the file and the entry of a bad episode.
    """
    data = json.loads(path.read_text(encoding="utf-8"))
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: must hold a non-empty list of episodes")
    out = []
    for i, row in enumerate(data):
        try:
            spec = EpisodeSpec(
                int(row["index"]),
                int(row["seed"]),
                float(row["target_speed_mps"]),
                float(row["target_heading_rad"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{path}: episode {i} is invalid: {exc!r}") from None
        if not (0.0 <= spec.target_speed_mps <= 20.0 and np.isfinite(spec.target_heading_rad)):
            raise ValueError(f"{path}: episode {i}: target_speed_mps={spec.target_speed_mps} "
                             "must be in [0, 20] and the heading finite")  # fmt: skip
        out.append(spec)
    return out


def task_groups(policies: Sequence[str], tasks: Sequence[str], episodes: int | None) -> list[Group]:
    """Every group of the run: each policy on each task's episodes, terrain by terrain."""
    groups = []
    for name in tasks:
        by_terrain = task_episodes(TASKS[name], episodes)
        groups += [
            Group(p, name, t, tuple(specs)) for p in policies for t, specs in by_terrain.items()
        ]
    return groups


def run_group(group: Group) -> list[dict[str, Any]]:
    """Play one group as a batch on the core; one record per episode (with its task and
    terrain), or one ``{"skipped": reason}`` record when the policy does not fit the task."""
    from baselines import make_policy
    from baselines.evaluation.batch import run_batch

    config = task_config(TASKS[group.task], group.policy)
    if group.terrain is not None:
        config = config.replace(terrain_seed=group.terrain)
    loaded = make_policy(group.policy)
    factory: Callable[[], Any] = (
        (lambda: loaded) if ":" in group.policy else (lambda: make_policy(group.policy))
    )
    cell = {"policy": group.policy, "task": group.task, "terrain": group.terrain}
    try:
        played = run_batch(config, factory, group.specs)
    except ValueError as exc:  # a checkpoint whose observations do not fit the task
        reason = str(exc).splitlines()[0].split("; ")[0].removeprefix(f"{group.policy}: ")
        return [{**cell, "skipped": reason}]
    return [{**asdict(r), **cell} for r in played]


def _fmt_rate(found: Sequence[bool]) -> str:
    lo, hi = wilson_interval(sum(found), len(found))
    return f"{100 * np.mean(found):.1f} % ({100 * lo:.1f}–{100 * hi:.1f})"


def _paired(mine: Sequence[dict[str, Any]], ref: Sequence[dict[str, Any]]) -> str:
    """``only this / only basic motion, p`` on the common episodes (— without any)."""
    pairs = pair_episodes(mine, ref)
    if not pairs:
        return "—"
    a, b = discordant(pairs)
    return f"{a} / {b}, p = {mcnemar_exact(a, b):.2g}"


def leaderboard(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one table per task, a row per policy (in the order first met): its kind
    (:func:`baselines.policy_kind`: scripted, learned pure or residual), episodes,
    success with its Wilson 95 % interval, median time to find (s since the search started),
    and against basic motion on the same episodes the episodes found by this policy only /
    by basic motion only with McNemar's exact p; a skipped policy's row gives the reason."""
    from baselines import policy_kind

    parts = []
    policies = list(dict.fromkeys(r["policy"] for r in records))
    kinds = {p: policy_kind(p) for p in policies}
    for name in [t for t in TASKS if any(r["task"] == t for r in records)]:
        mine = [r for r in records if r["task"] == name]
        ref = [r for r in mine if r["policy"] == REFERENCE and "skipped" not in r]
        lines = [
            f"**{name}** ({TASKS[name].what})",
            "",
            "| policy | kind | episodes | success (95 % CI) | median time to find (s) "
            "| vs basic_motion: found by this only / by basic_motion only, McNemar p |",
            "|---|---|---|---|---|---|",
        ]
        for p in policies:
            rs = [r for r in mine if r["policy"] == p]
            if not rs:
                continue
            if any("skipped" in r for r in rs):
                reason = next(r["skipped"] for r in rs if "skipped" in r)
                lines.append(f"| {p} | {kinds[p]} | — | does not fit: {reason} | — | — |")
                continue
            times = [r["time_to_find_s"] for r in rs if r["found"]]
            med = f"{np.median(times):.0f}" if times else "—"
            paired = "—" if p == REFERENCE or not ref else _paired(rs, ref)
            rate = _fmt_rate([r["found"] for r in rs])
            lines.append(f"| {p} | {kinds[p]} | {len(rs)} | {rate} | {med} | {paired} |")
        parts.append("\n".join(lines) + "\n")
    return "\n".join(parts)


def read_board(paths: Sequence[Path]) -> list[dict[str, Any]]:
    """The benchmark records of earlier runs (``episodes.jsonl`` files, a run folder, or the
    shipped ``docs/data/benchmark.jsonl.gz``), checked: each names a policy and a known task
    and is an episode record or a skip; an episode (policy, task, terrain, grid index, seed)
    given twice is kept once if the two records agree (a rerun), refused if not. JSON only:
    reading runs no code.

    Raises:
        ValueError: Naming the file and line of a bad record or of one that differs from a
            record of the same episode read before.
    """
    from baselines.evaluation.summarise import parse_lines

    names = [f.name for f in fields(EpisodeResult)]
    seen: dict[tuple[Any, ...], dict[str, Any]] = {}
    for given in paths:
        path = Path(given) / "episodes.jsonl" if Path(given).is_dir() else Path(given)
        for i, rec in parse_lines(path):
            ok = isinstance(rec, dict) and rec.get("task") in TASKS and "policy" in rec
            if not ok or not ("skipped" in rec or set(names) <= set(rec)):
                raise ValueError(f"{path}:{i}: not a benchmark record")
            key = tuple(rec.get(k) for k in ("policy", "task", "terrain", "index", "seed"))
            if key in seen and seen[key] != rec:
                raise ValueError(f"{path}:{i}: record {key} differs from one read before")
            seen.setdefault(key, rec)  # the same episode in two files (a rerun): once
    return list(seen.values())


def _key(record: dict[str, Any]) -> tuple[str, str, int | None]:
    return record["policy"], record["task"], record["terrain"]


def run(
    groups: Sequence[Group], path: Path, *, workers: int, progress: bool
) -> list[dict[str, Any]]:
    """Play the groups ``episodes.jsonl`` at ``path`` lacks, streaming each; every record."""
    from baselines.evaluation.runner import stream_groups

    sizes = {g.key: len(g.specs) for g in groups}
    records, done = complete_groups(path, sizes, _key, lambda r: "skipped" in r)
    todo = [g for g in groups if g.key not in done]
    return records + stream_groups(todo, run_group, path, workers=workers, progress=progress,
                                   size=lambda g: len(g.specs))  # fmt: skip


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.evaluation.benchmark",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, help="output folder (needed unless --from)")
    parser.add_argument(
        "--from",
        dest="sources",
        nargs="+",
        type=Path,
        metavar="FILE",
        help="print the leaderboard of earlier runs' records (episodes.jsonl, a run folder, "
        "docs/data/benchmark.jsonl.gz), run nothing",
    )
    parser.add_argument(
        "--policy",
        action="append",
        dest="policies",
        metavar="NAME",
        help="a policy (repeatable; default: the scripted "
        f"{', '.join(POLICIES)}); ppo:PATH scores a checkpoint",
    )
    parser.add_argument(
        "--task",
        action="append",
        dest="tasks",
        choices=list(TASKS),
        help="a task (repeatable; default: all but arizona-cases, which is played by name)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="a stratified slice of each task's 500 episodes (default: all)",
    )
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep OUT/episodes.jsonl and run only the groups it lacks",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an earlier run in OUT")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.sources:
        try:
            print(leaderboard(read_board(args.sources)))
        except (OSError, ValueError) as exc:
            parser.error(str(exc))
        return 0
    if args.out is None:
        parser.error("--out is needed to run (or --from to read earlier runs)")
    policies = list(dict.fromkeys(args.policies or POLICIES))
    tasks = list(dict.fromkeys(args.tasks or [t for t in TASKS if TASKS[t].default]))
    if args.workers < 1 or (args.episodes is not None and not 1 <= args.episodes <= 500):
        parser.error("--workers must be >= 1 and --episodes in [1, 500]")
    plan = {"policies": policies, "tasks": tasks, "episodes": args.episodes}
    try:
        from baselines import make_policy

        for p in policies:  # fail fast on a bad name or checkpoint, before touching OUT
            make_policy(p)
        open_run(args.out, plan, resume=args.resume, overwrite=args.overwrite)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    command = "python -m baselines.evaluation.benchmark " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    t0 = time.perf_counter()
    try:
        write_text(args.out / "plan.json", json.dumps(plan, indent=1) + "\n")
        records = run(
            task_groups(policies, tasks, args.episodes),
            args.out / "episodes.jsonl",
            workers=args.workers,
            progress=not args.no_progress,
        )
        table = leaderboard(records)
        write_text(args.out / "leaderboard.md", f"```bash\n{command}\n```\n\n{table}")
        write_text(args.out / "summary.json", json.dumps({"command": command}))
    except WriteError as exc:
        print(failure_line("baselines.evaluation.benchmark", exc), file=sys.stderr)
        return 1
    print(table)
    print(f"{len(records)} records ({time.perf_counter() - t0:.0f} s); wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
