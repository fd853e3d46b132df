"""Robustness study: how the isoprobability curves hold up when the world is not the model.

The prediction assumes the paper's child of ages 1-6 walking by Eq. (6) (a hiker in
``hiker_matched``); the study changes the *world* under it and scores every policy on the
same seeded episodes:

* ``predictor`` - today's simulated person, who walks by the law the prediction assumes;
* ``behavioural`` - the behavioural person (reorientation strategies, linear features,
  Tobler's walking speed: ``person_model="behavioural"``);
* ``hiker_matched`` - a hiker, and the prediction assumes a hiker (``profile="hiker"``);
* ``misspecified`` - the same hiker (``person_profile="hiker"``) while the prediction keeps
  the child's speed PDF (against ``hiker_matched``: the cost of the wrong PDF alone);
* ``sweep_width`` - imperfect detection (``detection="lateral_range"``, a 20 m sweep width)
  instead of certain detection inside 10 m;
* ``behavioural_sweep`` - the behavioural person and lateral-range detection at once.

Each world runs over ``terrains`` (default: the ten terrains 300-309, never seen by the
learned team's training or selection) and ``layouts`` (the paper layout and two seeded
scatters of obstacles and shelters, :func:`scatter_layout`). A cell (world, layout) takes a
stratified slice of the paper's 10 x 50 grid of speeds and directions of the *person's*
speed PDF, spread over the terrains; every policy meets exactly the same people. Policies:
basic motion (curves), non-probabilistic circles, random walkers and, when the training extra
is installed, the learned 19-robot team (``ppo:training/checkpoints/team19``).

Every finished group of episodes is appended to ``episodes.jsonl`` (``--resume`` runs only
what it lacks); the tables (Wilson intervals, McNemar's exact test and paired bootstrap
intervals against basic motion on the same episodes), ``summary.json`` and a figure follow.

Usage::

    python -m baselines.studies.robustness --out results/robustness
    python -m baselines.studies.robustness --episodes 60 --worlds predictor sweep_width --out /tmp/r
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from baselines.evaluation.episodes import EpisodeSpec, grid_on_terrains
from baselines.evaluation.io import complete_groups
from baselines.evaluation.outputs import WriteError, failure_line, open_run, write_text
from baselines.evaluation.report import groups_markdown, summarise_groups
from baselines.evaluation.stats import discordant, mcnemar_exact, pair_episodes, wilson_interval
from wisar_env.config import EnvConfig, LayoutConfig
from wisar_env.core.params import CoreParams

__all__ = [
    "LAYOUTS",
    "WORLDS",
    "World",
    "cell_tasks",
    "curves_table",
    "main",
    "run_group",
    "scatter_layout",
    "study_config",
]


@dataclass(frozen=True, slots=True)
class World:
    """One way the world departs from the prediction's model: config overrides of the person
    or the sensors (the prediction's own settings never change)."""

    name: str
    what: str
    overrides: tuple[tuple[str, Any], ...] = ()


#: The worlds of the study, by name.
WORLDS: MappingProxyType[str, World] = MappingProxyType(
    {
        w.name: w
        for w in (
            World("predictor", "the person walks by the law the prediction assumes"),
            World(
                "behavioural",
                "reorientation strategies, linear features, Tobler's law",
                (("person_model", "behavioural"),),
            ),
            World(
                "hiker_matched",
                "a hiker, and the prediction assumes a hiker (the control of misspecified)",
                (("profile", "hiker"),),
            ),
            World(
                "misspecified",
                "a hiker, while the prediction assumes a child of 1-6",
                (("person_profile", "hiker"),),
            ),
            World(
                "sweep_width",
                "lateral-range detection, sweep width 20 m",
                (("detection", "lateral_range"), ("sweep_width_m", 20.0)),
            ),
            World(
                "behavioural_sweep",
                "the behavioural person and lateral-range detection together",
                (
                    ("person_model", "behavioural"),
                    ("detection", "lateral_range"),
                    ("sweep_width_m", 20.0),
                ),
            ),
        )
    }
)

#: The obstacle / shelter layouts: the scenario's own, then seeded scatters.
LAYOUTS = ("paper", "scatter_1", "scatter_2")
TERRAINS = tuple(range(300, 310))
POLICIES = ("basic_motion", "nonprobabilistic", "random")
LEARNED = "ppo:training/checkpoints/team19"
LAYOUT_SEED = 1_000_000  # seed offset between the layouts of a world


def scatter_layout(
    seed: int, config: EnvConfig, n_obstacles: int = 8, n_shelters: int = 4
) -> LayoutConfig:
    """A seeded layout of the paper's kind on ``config``'s map: ``n_obstacles`` circles (the
    first half known a priori) and ``n_shelters`` shelters at uniform bearings from the LKP.
    With ``h`` half the map's shorter side, items lie ``0.08 h`` to ``0.53 h`` from the LKP
    and radii are ``0.013 h`` to ``0.033 h`` (on the paper's 3 km map: 120-800 m and
    20-50 m, as its own layout); no two obstacles are closer than ``0.01 h`` and no shelter
    lies within ``0.01 h`` of one (rejection sampling, at most 1000 draws per item).

    Raises:
        ValueError: If the items cannot be placed (too many for the ring).
    """
    rng = np.random.default_rng(seed)
    lkp = np.asarray(config.lkp, dtype=np.float64)
    xmin, xmax, ymin, ymax = config.terrain.extent_m
    h = 0.5 * min(xmax - xmin, ymax - ymin)
    gap = 0.01 * h
    centres: list[np.ndarray] = []
    radii: list[float] = []

    def clear(p: np.ndarray, rad: float) -> bool:
        return all(
            np.hypot(*(p - c)) > rad + r2 + gap for c, r2 in zip(centres, radii, strict=True)
        )

    def draw(rad: float) -> np.ndarray:
        for _ in range(1000):
            r, a = rng.uniform(0.08 * h, 0.53 * h), rng.uniform(-np.pi, np.pi)
            p = lkp + r * np.array([np.cos(a), np.sin(a)])
            if clear(p, rad):
                return p
        raise ValueError(f"scatter_layout(seed={seed}) cannot place its items: too many")

    for _ in range(n_obstacles):
        rad = float(rng.uniform(0.013 * h, 0.033 * h))
        centres.append(draw(rad))
        radii.append(rad)
    shelters = [draw(0.0) for _ in range(n_shelters)]
    return LayoutConfig(
        lkp_m=(float(lkp[0]), float(lkp[1])),
        obstacle_centers_m=tuple((float(c[0]), float(c[1])) for c in centres),
        obstacle_radii_m=tuple(radii),
        obstacle_known=tuple(i < n_obstacles // 2 for i in range(n_obstacles)),
        shelters_m=tuple((float(s[0]), float(s[1])) for s in shelters),
    )


def study_config(base: EnvConfig, world: str, layout: str, terrain: int) -> EnvConfig:
    """The config of one cell: ``base`` on procedural terrain ``terrain`` with ``layout``
    (:data:`LAYOUTS`; a scatter is seeded by its number) and ``world``'s overrides."""
    cfg = base.replace(terrain_seed=int(terrain), **dict(WORLDS[world].overrides))
    if layout == "paper":
        return cfg
    if layout not in LAYOUTS:
        raise ValueError(f"layout={layout!r} is invalid: must be one of {LAYOUTS}")
    return cfg.replace(layout=scatter_layout(int(layout.rsplit("_", 1)[1]), cfg))


@dataclass(frozen=True, slots=True)
class Group:
    """One batch of the study: a policy's episodes on one (world, layout, terrain)."""

    policy: str
    world: str
    layout: str
    terrain: int
    specs: tuple[EpisodeSpec, ...]

    @property
    def key(self) -> tuple[str, str, str, int]:
        """What names the group in ``episodes.jsonl``."""
        return self.policy, self.world, self.layout, self.terrain


def cell_tasks(
    base: EnvConfig,
    policies: Sequence[str],
    worlds: Sequence[str],
    layouts: Sequence[str],
    terrains: Sequence[int],
    episodes: int,
) -> list[Group]:
    """Every group of the study: per (world, layout), ``episodes`` of the grid of the
    person's speed PDF spread over ``terrains``, every terrain meeting every speed decile
    (the same for every policy; the episodes of ``LAYOUTS[k]`` seeded from
    ``LAYOUT_SEED * k``)."""
    groups = []
    for world in worlds:
        for layout in layouts:  # each layout its own seeds: pairs stay unique
            cfg = study_config(base, world, layout, terrains[0])
            seed = LAYOUT_SEED * LAYOUTS.index(layout)
            by_terrain = grid_on_terrains(cfg, list(terrains), episodes, seed, balanced=True)
            groups += [
                Group(p, world, layout, t, tuple(specs))
                for p in policies
                for t, specs in by_terrain.items()
            ]
    return groups


def start_distances(
    config: EnvConfig, specs: Sequence[EpisodeSpec], params: CoreParams | None = None
) -> np.ndarray:
    """(E,) how far each episode's person is from the LKP when the search starts, m (a
    batch reset: the head start walked, nothing searched yet; ``params``: ``config``'s core
    parameters when already built)."""
    from wisar_env.vector import BatchShell

    shell = BatchShell(config, params)
    shell.reset([s.seed for s in specs], observe=False,
                target_speed_mps=np.array([s.target_speed_mps for s in specs]),
                target_heading_rad=np.array([s.target_heading_rad for s in specs]))  # fmt: skip
    assert shell.state is not None
    lkp = np.asarray(config.lkp)
    return np.hypot(shell.state.person.x_m - lkp[0], shell.state.person.y_m - lkp[1])


def run_group(base: EnvConfig, group: Group) -> list[dict[str, Any]]:
    """Play one group as a batch on the core (:func:`baselines.evaluation.batch.run_batch`); one
    record per episode, with its world, layout, terrain and the person's distance from the LKP at
    the start of the search (``start_distance_m``, :func:`start_distances`)."""
    from baselines import make_policy
    from baselines.evaluation.batch import run_batch
    from wisar_env.core.params import make_params

    config = study_config(base, group.world, group.layout, group.terrain)
    if group.policy.startswith("ppo:"):  # one network for the batch
        loaded = make_policy(group.policy)
        factory: Callable[[], Any] = lambda: loaded  # noqa: E731
    else:
        factory = lambda: make_policy(group.policy)  # noqa: E731
    cell = {"world": group.world, "layout": group.layout, "terrain": group.terrain}
    params = make_params(config)  # built once for the reset and the batch
    gone = start_distances(config, group.specs, params)
    played = run_batch(config, factory, group.specs, params=params)
    return [{**asdict(r), "policy": group.policy, **cell, "start_distance_m": float(d)}
            for r, d in zip(played, gone, strict=True)]  # fmt: skip


def _worlds(records: Sequence[dict[str, Any]]) -> list[str]:
    """The worlds of ``records``, in :data:`WORLDS` order."""
    present = {r["world"] for r in records}
    return [w for w in WORLDS if w in present]


def _gain(reference: Sequence[dict[str, Any]], other: Sequence[dict[str, Any]]) -> str:
    """``reference``'s success minus ``other``'s on their common episodes, in points, the
    episodes found by each only, and McNemar's exact p."""
    pairs = pair_episodes(reference, other)
    if not pairs:
        return "— | — | —"
    mine, theirs = discordant(pairs)
    gain = 100 * (mine - theirs) / len(pairs)
    return f"{gain:+.1f} | {mine} / {theirs} | {mcnemar_exact(mine, theirs):.2g}"


def curves_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: per world, what the curves buy: basic motion's success, and its success
    minus that of the circles (``nonprobabilistic``) and of the random walkers, in points,
    with the episodes found by each only and McNemar's exact p on the same episodes."""
    lines = [
        "| world | basic motion | vs circles: Δ (points) | found by curves only / circles only "
        "| McNemar p | vs random: Δ (points) | curves only / random only | McNemar p |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for world in _worlds(records):
        by = {p: [r for r in records if (r["world"], r["policy"]) == (world, p)] for p in POLICIES}
        if not by["basic_motion"]:
            continue
        rate = 100 * np.mean([r["found"] for r in by["basic_motion"]])
        cells = [_gain(by["basic_motion"], by[p]) for p in ("nonprobabilistic", "random")]
        lines.append(f"| {world} | {rate:.1f} % | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def misspecification_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: per policy, the same hikers searched with the hiker's speed PDF
    (``hiker_matched``) and with the child's (``misspecified``): both successes, the difference
    in points, the episodes found in one world only, McNemar's exact p (empty without both
    worlds)."""
    lines = [
        "| policy | hiker PDF (matched) | child PDF (misspecified) | Δ (points) "
        "| found with the wrong PDF only / the right one only | McNemar p |",
        "|---|---|---|---|---|---|",
    ]
    for p in dict.fromkeys(r["policy"] for r in records):
        by = {w: [r for r in records if (r["world"], r["policy"]) == (w, p)]
              for w in ("misspecified", "hiker_matched")}  # fmt: skip
        if not (by["misspecified"] and by["hiker_matched"]):
            continue
        rates = [
            100 * np.mean([r["found"] for r in by[w]]) for w in ("hiker_matched", "misspecified")
        ]
        cells = _gain(by["misspecified"], by["hiker_matched"])
        lines.append(f"| {p} | {rates[0]:.1f} % | {rates[1]:.1f} % | {cells} |")
    return "\n".join(lines) + "\n"


def start_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: per world, where the people are when the search starts: the median and the
    90th percentile of their distance from the LKP (every episode once, by its first
    policy's record)."""
    lines = ["| world | median distance from the LKP (m) | 90th percentile (m) |", "|---|---|---|"]
    first = records[0]["policy"] if records else None
    for world in _worlds(records):
        d = [r["start_distance_m"] for r in records if (r["world"], r["policy"]) == (world, first)]
        lines.append(f"| {world} | {np.median(d):.0f} | {np.quantile(d, 0.9):.0f} |")
    return "\n".join(lines) + "\n"


def layout_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: success (Wilson 95 %) of every policy per (world, layout)."""
    policies = list(dict.fromkeys(r["policy"] for r in records))
    lines = [
        "| world | layout | " + " | ".join(policies) + " |",
        "|---|---|" + "---|" * len(policies),
    ]
    for world in _worlds(records):
        for layout in LAYOUTS:
            cells = []
            for p in policies:
                found = [
                    r["found"]
                    for r in records
                    if (r["world"], r["layout"], r["policy"]) == (world, layout, p)
                ]
                if not found:
                    cells.append("—")
                    continue
                lo, hi = wilson_interval(sum(found), len(found))
                cells.append(f"{100 * np.mean(found):.0f} % ({100 * lo:.0f}–{100 * hi:.0f})")
            if any(c != "—" for c in cells):
                lines.append(f"| {world} | {layout} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_worlds(rows: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success per world (in :data:`WORLDS` order; Wilson 95 % bars), one bar per policy."""
    from baselines.evaluation.plots import new_figure, save_png

    present = {r["world"] for r in rows}
    worlds = [w for w in WORLDS if w in present]
    policies = list(dict.fromkeys(r["policy"] for r in rows))
    fig = new_figure((8.4, 4.4))
    ax = fig.add_subplot()
    width = 0.8 / len(policies)
    for k, p in enumerate(policies):
        mine = {r["world"]: r for r in rows if r["policy"] == p}
        at = [i for i, w in enumerate(worlds) if w in mine]
        y = np.array([100 * mine[worlds[i]]["success_rate"] for i in at])
        ci = np.array([[100 * c for c in mine[worlds[i]]["ci95"]] for i in at]).reshape(-1, 2)
        x = np.array(at) + (k - (len(policies) - 1) / 2) * width
        ax.bar(x, y, width, yerr=[y - ci[:, 0], ci[:, 1] - y], capsize=2,
               label=p.removeprefix("ppo:"))  # fmt: skip
    ax.set(xticks=range(len(worlds)), xticklabels=[w.replace("_", "\n") for w in worlds],
           ylim=(0, 100), ylabel="found within the time limit (%)")  # fmt: skip
    fig.legend(loc="outside lower center", ncols=len(policies), fontsize=8)
    save_png(path, lambda f: fig.savefig(f, format="png"))
    return path


def _key(record: dict[str, Any]) -> tuple[str, str, str, int]:
    return record["policy"], record["world"], record["layout"], int(record["terrain"])


def run(
    base: EnvConfig, groups: Sequence[Group], path: Path, *, workers: int, progress: bool
) -> list[dict[str, Any]]:
    """Play the groups ``episodes.jsonl`` at ``path`` lacks, streaming each to it; every
    record of the study."""
    from baselines.evaluation.runner import stream_groups

    records, done = complete_groups(path, {g.key: len(g.specs) for g in groups}, _key)
    todo = [g for g in groups if g.key not in done]
    return records + stream_groups(todo, partial(run_group, base), path, workers=workers,
                                   progress=progress, size=lambda g: len(g.specs))  # fmt: skip


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.studies.robustness",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--scenario", default="paper_example", help="the base scenario (default %(default)s)"
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=200,
        help="episodes per (world, layout), spread over the terrains (default 200)",
    )
    parser.add_argument(
        "--worlds",
        nargs="+",
        default=list(WORLDS),
        choices=list(WORLDS),
        help="the worlds (default: all)",
    )
    parser.add_argument(
        "--layouts",
        nargs="+",
        default=list(LAYOUTS),
        choices=list(LAYOUTS),
        help="the layouts (default: all)",
    )
    parser.add_argument(
        "--terrains",
        nargs="+",
        type=int,
        default=list(TERRAINS),
        help="procedural terrain seeds (default 300 ... 309)",
    )
    parser.add_argument(
        "--policies",
        nargs="+",
        default=list(POLICIES),
        help="scripted policies (default: %(default)s)",
    )
    parser.add_argument(
        "--learned",
        default=LEARNED,
        help="a ppo: checkpoint scored beside them, on its saved env settings "
        "(default %(default)s; 'none' skips it)",
    )
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument(
        "--resume",
        action="store_true",
        help="keep OUT/episodes.jsonl and run only the groups it lacks",
    )
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an earlier run's files in OUT"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def _plan(args: argparse.Namespace) -> dict[str, Any]:
    """What the run is (``plan.json``; ``--resume`` must match it)."""
    return {
        "scenario": args.scenario,
        "episodes": args.episodes,
        "worlds": args.worlds,
        "layouts": args.layouts,
        "terrains": args.terrains,
        "policies": args.policies,
        "learned": args.learned,
    }


def _base(scenario: str, learned: str | None) -> EnvConfig:
    """``scenario`` with the learned team's saved observation / reward settings (they
    change no dynamics, so every policy runs on the same config)."""
    from baselines.evaluate import resolve_env

    env, _ = resolve_env([learned] if learned else [], scenario, {})
    return env.config()


def report(
    records: Sequence[dict[str, Any]], limit_s: float, command: str
) -> tuple[str, list[dict[str, Any]]]:
    """``robustness.md`` and the rows of ``summary.json``."""
    order = _worlds(records)
    rows = summarise_groups(records, "world", limit_s, order=order)
    text = (
        f"# Robustness of the isoprobability curves\n\n```bash\n{command}\n```\n\n"
        f"## What the curves buy, per world\n\n{curves_table(records)}\n"
        f"## What the wrong speed PDF costs\n\n{misspecification_table(records)}\n"
        f"## Where the people are when the search starts\n\n{start_table(records)}\n"
        f"## Per layout\n\n{layout_table(records)}\n"
        "## Per world, paired with basic motion\n\n"
        + groups_markdown(rows, "world", lambda w: f"{w}: {WORLDS[w].what}", limit_s, order)
    )
    return text, rows


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.workers < 1:
        parser.error("--episodes and --workers must be >= 1")
    args.learned = None if args.learned == "none" else args.learned
    plan = _plan(args)
    try:
        open_run(args.out, plan, resume=args.resume, overwrite=args.overwrite)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    try:
        base = _base(args.scenario, args.learned)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    policies = [*args.policies, *([args.learned] if args.learned else [])]
    groups = cell_tasks(base, policies, args.worlds, args.layouts, args.terrains, args.episodes)
    command = "python -m baselines.studies.robustness " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    t0 = time.perf_counter()
    try:
        write_text(args.out / "plan.json", json.dumps(plan, indent=1) + "\n")
        records = run(
            base,
            groups,
            args.out / "episodes.jsonl",
            workers=args.workers,
            progress=not args.no_progress,
        )
        text, rows = report(records, float(base.episode.time_limit_s), command)
        write_text(args.out / "summary.json", json.dumps({"command": command, "rows": rows}))
        write_text(args.out / "robustness.md", text)
        plot_worlds(rows, args.out / "robustness.png")
    except WriteError as exc:
        print(failure_line("baselines.studies.robustness", exc), file=sys.stderr)
        return 1
    print(text)
    print(f"{len(records)} episodes ({time.perf_counter() - t0:.0f} s); wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
