"""The paper's search studies as measured grids ([M11] §V-A Table II, §V-B).

Each study is a list of *conditions* (a policy and config overrides) run on the same seeded,
stratified episodes (:func:`baselines.evaluation.episodes.stratified_slice`), so every policy and
setting meets exactly the same people. Results: one JSON record per episode with its condition,
a markdown table with Wilson intervals, and one figure.

* ``vb`` - §V-B across difficulty: basic motion (isoprobability curves) vs non-probabilistic
  random circles vs random walkers, for head starts 900 / 1800 / 3600 / 5400 s and teams of
  6 / 10 / 19 robots, the two curve strategies with and without their shelter trips (§IV-E).
* ``rays`` - Table II across scenarios: success vs the number of rays (3 ... 40) of basic
  motion on ``paper_example``, ``likely_direction`` (Eq. (8), Fig. 5) and ``rugged``.
* ``table2-hypotheses`` - Table II's ray counts on ``paper_example`` under the two open
  explanations of its rise: no shelters (the robots' shelter trips off, then also the
  person's shelter seeking) and irregular curves (per-ray speed factors,
  ``ray_speed_jitter_3sigma``), each cell paired with the same hypothesis at 40 rays and
  with plain basic motion at the same ray count (McNemar's exact test).

Usage::

    python -m baselines.studies vb --episodes 100 --out results/study_vb
    python -m baselines.studies rays --episodes 200 --out results/study_rays
    python -m baselines.studies table2-hypotheses --episodes 100 --out results/study_table2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluate import EpisodeResult, evaluate, summarise
from baselines.evaluation.outputs import WriteError, failure_line, write_text
from baselines.evaluation.stats import discordant, mcnemar_exact, pair_episodes
from wisar_env import SCENARIOS

__all__ = [
    "HYPOTHESES", "Condition", "hypotheses_conditions", "hypotheses_table", "main",
    "rays_conditions", "replot", "run_study", "vb_conditions",
]  # fmt: skip

HEAD_STARTS_S = (900.0, 1800.0, 3600.0, 5400.0)
TEAMS = (6, 10, 19)
RAYS = (3, 5, 10, 15, 25, 40)
RAY_SCENARIOS = ("paper_example", "likely_direction", "rugged")
#: The table2-hypotheses study's variants: (label, policy, config overrides); the first is
#: the plain study every other is paired with.
HYPOTHESES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("plain", "basic_motion", {}),
    ("no shelter trips", "basic_motion_no_shelters", {}),
    ("no shelters", "basic_motion_no_shelters", {"shelter_after_s": None}),
    ("ray jitter 1.0", "basic_motion", {"ray_speed_jitter_3sigma": 1.0}),
    ("ray jitter 1.0, no shelters", "basic_motion_no_shelters",
     {"ray_speed_jitter_3sigma": 1.0, "shelter_after_s": None}),
)  # fmt: skip


@dataclass(frozen=True)
class Condition:
    """One cell of a study: a policy on a scenario with overrides."""

    policy: str
    scenario: str = "paper_example"
    overrides: dict[str, Any] = field(default_factory=dict)
    labels: dict[str, Any] = field(default_factory=dict)


def vb_conditions(n_rays: int = 40) -> list[Condition]:
    """§V-B: head start x team x {curves, circles (each with / without shelter trips), random}."""
    out = []
    for head in HEAD_STARTS_S:
        for n in TEAMS:
            ov = {"head_start_s": head, "n_robots": n, "n_rays": n_rays}
            for policy, shelters in (
                ("basic_motion", True),
                ("basic_motion_no_shelters", False),
                ("nonprobabilistic", True),
                ("nonprobabilistic_no_shelters", False),
                ("random", False),
            ):
                labels = {"head_start_s": head, "n_robots": n, "shelter_trips": shelters}
                out.append(Condition(policy, "paper_example", ov, labels))
    return out


def rays_conditions(
    scenarios: Sequence[str] = RAY_SCENARIOS, policy: str = "basic_motion"
) -> list[Condition]:
    """Table II: a curve-following policy with 3 ... 40 rays on each scenario."""
    return [
        Condition(policy, sc, {"n_rays": r}, {"scenario": sc, "n_rays": r})
        for sc in scenarios
        for r in RAYS
    ]


def hypotheses_conditions(scenario: str = "paper_example") -> list[Condition]:
    """Table II's ray counts under each of :data:`HYPOTHESES` (label ``hypothesis``)."""
    return [
        Condition(policy, scenario, {**ov, "n_rays": r}, {"hypothesis": name, "n_rays": r})
        for name, policy, ov in HYPOTHESES
        for r in RAYS
    ]


def run_study(
    conditions: Sequence[Condition],
    *,
    episodes: int,
    workers: int,
    seed: int = 0,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Run every condition on the same stratified episodes; one record per episode."""
    records: list[dict[str, Any]] = []
    for i, cond in enumerate(conditions):
        if progress:
            print(f"[{i + 1}/{len(conditions)}] {cond.policy} {cond.labels}", file=sys.stderr)
        results: list[EpisodeResult] = evaluate(
            [cond.policy],
            scenario=cond.scenario,
            overrides=dict(cond.overrides),
            episodes=episodes,
            seed=seed,
            workers=workers,
            progress=False,
        )
        row = summarise(results)[0]
        records.append(
            {"condition": asdict(cond), "summary": row, "episodes": [asdict(r) for r in results]}
        )
    return records


def _fmt(row: dict[str, Any]) -> str:
    lo, hi = row["ci95"]
    med = row["median_time_to_find_s"]
    med_s = "—" if med is None else f"{med:.0f}"
    return f"{100 * row['success_rate']:.1f} % ({100 * lo:.0f}–{100 * hi:.0f}) | {med_s}"


def vb_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per (head start, team), success (Wilson 95 %) and median time."""
    cols = [
        "basic_motion",
        "basic_motion_no_shelters",
        "nonprobabilistic",
        "nonprobabilistic_no_shelters",
        "random",
    ]
    cells: dict[tuple[float, int], dict[str, str]] = {}
    for rec in records:
        lab = rec["condition"]["labels"]
        cells.setdefault((lab["head_start_s"], lab["n_robots"]), {})[rec["condition"]["policy"]] = (
            _fmt(rec["summary"])
        )
    head = (
        "| head start (s) | robots | "
        + " | ".join(f"{c}: success (95 % CI) | median t (s)" for c in cols)
        + " |"
    )
    lines = [head, "|" + "---|" * (2 + 2 * len(cols))]
    for (h, n), row in sorted(cells.items()):
        lines.append(f"| {h:.0f} | {n} | " + " | ".join(row.get(c, "— | —") for c in cols) + " |")
    return "\n".join(lines) + "\n"


def rays_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per scenario, one column per ray count."""
    by: dict[str, dict[int, str]] = {}
    for rec in records:
        lab = rec["condition"]["labels"]
        by.setdefault(lab["scenario"], {})[lab["n_rays"]] = _fmt(rec["summary"])
    rays = sorted({r for row in by.values() for r in row})
    lines = [
        "| scenario | "
        + " | ".join(f"{r} rays: success (95 % CI) | median t (s)" for r in rays)
        + " |",
        "|" + "---|" * (1 + 2 * len(rays)),
    ]
    for sc, row in by.items():
        lines.append(f"| {sc} | " + " | ".join(row.get(r, "— | —") for r in rays) + " |")
    return "\n".join(lines) + "\n"


def _discordant(a: Sequence[dict[str, Any]], b: Sequence[dict[str, Any]]) -> str:
    """``found by a only / by b only, McNemar p`` of two cells on the same episodes (matched
    on index and seed: the ray count differs between cells)."""
    pairs = pair_episodes(a, b, ("index", "seed"))
    if not len(pairs) == len(a) == len(b):
        raise ValueError("the two cells do not hold the same episodes")
    only_a, only_b = discordant(pairs)
    return f"{only_a} / {only_b}, p = {mcnemar_exact(only_a, only_b):.2g}"


def hypotheses_table(records: Sequence[dict[str, Any]]) -> str:
    """Markdown: one row per (hypothesis, rays): success (Wilson 95 %), median time, and
    the paired comparisons with the same hypothesis at the most rays and with the first
    hypothesis (plain) at the same rays (found by this only / by the other only, McNemar's
    exact p). ``records`` carry their episodes (``run_study``'s)."""
    cells = {
        (rec["condition"]["labels"]["hypothesis"], rec["condition"]["labels"]["n_rays"]): rec
        for rec in records
    }
    names = list(dict.fromkeys(name for name, _ in cells))
    most = max(r for _, r in cells)
    lines = [
        "| hypothesis | rays | success (95 % CI) | median t (s) "
        f"| vs {most} rays: only this / only {most}, McNemar p "
        f"| vs {names[0]}: only this / only {names[0]}, McNemar p |",
        "|---|---|---|---|---|---|",
    ]
    for name, rays in cells:
        rec = cells[(name, rays)]
        top, ref = cells.get((name, most)), cells.get((names[0], rays))
        vs_top = (
            "—" if rays == most or top is None else _discordant(rec["episodes"], top["episodes"])
        )
        vs_ref = (
            "—"
            if name == names[0] or ref is None
            else _discordant(rec["episodes"], ref["episodes"])
        )
        lines.append(f"| {name} | {rays} | {_fmt(rec['summary'])} | {vs_top} | {vs_ref} |")
    return "\n".join(lines) + "\n"


def plot_vb(records: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success vs head start, one panel per team size, one line per policy."""
    from baselines.evaluation.plots import new_figure, save_png

    fig = new_figure((11.0, 3.8))
    axes = fig.subplots(1, len(TEAMS), sharey=True)
    for ax, n in zip(axes, TEAMS, strict=True):
        lines: dict[str, list[tuple[float, float, float, float]]] = {}
        for rec in records:
            lab, s = rec["condition"]["labels"], rec["summary"]
            if lab["n_robots"] == n:
                lines.setdefault(rec["condition"]["policy"], []).append(
                    (
                        lab["head_start_s"] / 60.0,
                        100 * s["success_rate"],
                        100 * s["ci95"][0],
                        100 * s["ci95"][1],
                    )
                )
        for policy, pts in sorted(lines.items()):
            pts.sort()
            x, y, lo, hi = (list(v) for v in zip(*pts, strict=True))
            family = policy.removesuffix("_no_shelters")
            color = {"basic_motion": "C0", "nonprobabilistic": "C1"}.get(family, "C7")
            style = "--" if policy != family else "-"
            ax.plot(x, y, style, color=color, marker="o", label=policy)
            ax.fill_between(x, lo, hi, color=color, alpha=0.10)
        ax.set(title=f"{n} robots", xlabel="head start (min)", ylim=(0, 100))
    axes[0].set_ylabel("found within 2 h (%)")
    axes[-1].legend(fontsize=7, loc="lower left")
    save_png(path, lambda f: fig.savefig(f, format="png"))
    return path


def _success_vs_rays(
    records: Sequence[dict[str, Any]], path: Path, label: str, fontsize: float
) -> Path:
    """Success vs ray count, one line per value of the cells' ``label``, with Table II of
    [M11]."""
    from baselines.evaluation.plots import new_figure, save_png

    fig = new_figure((6.4, 4.2))
    ax = fig.add_subplot()
    by: dict[str, list[tuple[int, float, float, float]]] = {}
    for rec in records:
        lab, s = rec["condition"]["labels"], rec["summary"]
        by.setdefault(lab[label], []).append(
            (lab["n_rays"], 100 * s["success_rate"], 100 * s["ci95"][0], 100 * s["ci95"][1])
        )
    for name, pts in by.items():
        pts.sort()
        x, y, lo, hi = (np.asarray(v) for v in zip(*pts, strict=True))
        ax.errorbar(x, y, yerr=[y - lo, hi - y], marker="o", capsize=3, label=name)
    ax.plot(RAYS, (45, 59, 65, 90, 97, 100), "k:", marker="s", label="[M11] Table II")
    ax.set(xscale="log", xticks=RAYS, xticklabels=[str(r) for r in RAYS], ylim=(0, 100),
           xlabel="rays", ylabel="found within 2 h (%)")  # fmt: skip
    ax.minorticks_off()
    ax.legend(fontsize=fontsize)
    save_png(path, lambda f: fig.savefig(f, format="png"))
    return path


def plot_rays(records: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success vs ray count, one line per scenario, with Table II of [M11]."""
    return _success_vs_rays(records, path, "scenario", 8)


def plot_hypotheses(records: Sequence[dict[str, Any]], path: Path) -> Path:
    """Success vs ray count, one line per hypothesis, with Table II of [M11]."""
    return _success_vs_rays(records, path, "hypothesis", 7)


PLOTS = {"vb": plot_vb, "rays": plot_rays, "table2-hypotheses": plot_hypotheses}
TABLES = {"vb": vb_table, "rays": rays_table, "table2-hypotheses": hypotheses_table}


def replot(study: str, folder: Path) -> Path:
    """Redraw ``folder/study.png`` from ``folder/study.json`` (no episodes are run)."""
    data = json.loads((folder / "study.json").read_text())
    return PLOTS[study](data["records"], folder / "study.png")


def _parser() -> argparse.ArgumentParser:
    """``python -m baselines.studies.paper``' arguments (the module docstring is the
    description)."""
    parser = argparse.ArgumentParser(
        prog="python -m baselines.studies",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("study", choices=sorted(PLOTS), help="which study to run")
    parser.add_argument(
        "--episodes",
        type=int,
        default=100,
        help="episodes per condition, stratified over speeds x directions (default 100)",
    )
    parser.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1))
    parser.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    parser.add_argument("--out", type=Path, required=True, help="output folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the results of an earlier run"
    )
    parser.add_argument(
        "--no-progress", action="store_true", help="do not print a line per condition"
    )
    parser.add_argument(
        "--policy", default="basic_motion", help="rays study: the policy (default basic_motion)"
    )
    parser.add_argument(
        "--scenarios",
        nargs="+",
        default=list(RAY_SCENARIOS),
        choices=sorted(SCENARIOS),
        help="rays study: the scenarios (default: %(default)s)",
    )
    parser.add_argument(
        "--replot", action="store_true", help="only redraw the figure from OUT/study.json"
    )
    return parser


def _conditions(args: argparse.Namespace) -> list[Condition]:
    """The study's conditions."""
    if args.study == "vb":
        return vb_conditions()
    if args.study == "rays":
        return rays_conditions(args.scenarios, args.policy)
    return hypotheses_conditions()


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``python -m baselines.studies --help``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.replot:
        try:
            print(replot(args.study, args.out))
        except WriteError as exc:
            print(failure_line("baselines.studies.paper", exc), file=sys.stderr)
            return 1
        return 0
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    target = args.out / "study.json"
    if target.exists() and not args.overwrite:
        parser.error(f"{target} exists; pass --overwrite to replace it")
    args.out.mkdir(parents=True, exist_ok=True)
    conds = _conditions(args)
    t0 = time.perf_counter()
    records = run_study(
        conds,
        episodes=args.episodes,
        workers=args.workers,
        seed=args.seed,
        progress=not args.no_progress,
    )
    wall = time.perf_counter() - t0
    table = TABLES[args.study](records)
    command = "python -m baselines.studies " + " ".join(argv if argv is not None else sys.argv[1:])
    try:  # the records first: a full disk on the figure keeps them (then --replot)
        write_text(target, json.dumps({"command": command, "wall_s": wall, "records": records}))
        write_text(args.out / "study.md", f"```bash\n{command}\n```\n\n{table}")
        plot = PLOTS[args.study](records, args.out / "study.png")
    except WriteError as exc:
        print(failure_line("baselines.studies.paper", exc), file=sys.stderr)
        return 1
    print(table)
    print(
        f"{len(conds)} conditions x {args.episodes} episodes in {wall:.0f} s; wrote {target}, "
        f"{plot}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
