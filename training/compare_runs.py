"""Compare protocol runs (seeds and variants) from their stored records, as a table and a plot.

Reads each run folder's ``config.json`` (the variant: critic, LSTM, team sizes, terrain pool;
the seed), ``progress.csv`` (agent-steps, wall time, throughput; a resumed run's rows go on in
a new segment whose iterations and clock start again, and its minutes are the segments' sum) and
``validation.jsonl`` (the checks); nothing is trained or played. The table has one row per run
(its kept check: episodes found on the validation set with the Wilson 95 % interval, per team
size) and one per variant across its seeds (mean, standard deviation, worst and best, and the
worst-to-best gap in points). ``--plot`` draws every run's validation curve, one colour per
variant, with the scripted baselines' stored lines (``--ref-file``, written by
``python -m training.protocol RUN --validation-baselines``). Run::

    python -m training.compare_runs docs/data/runs --plot docs/figures/validation_runs.png \\
        --ref-file training/checkpoints/anysize/baselines_validation.json \\
        --tests docs/data/anysize_test.jsonl.gz --kept ppo:training/checkpoints/anysize/lstm_s0
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import statistics
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.evaluation.io import atomic_write, atomic_write_text, read_json_lines
from baselines.evaluation.stats import wilson_interval

__all__ = [
    "RunRecord",
    "curves_markdown",
    "is_imitation_run",
    "load_run",
    "main",
    "runs_markdown",
    "segments",
    "tests_markdown",
]


@dataclass(frozen=True, slots=True)
class RunRecord:
    """One run's variant, budget and kept validation check."""

    path: Path
    variant: str
    seed: int
    agent_steps: int
    minutes: float
    fps: float
    checks: tuple[dict[str, Any], ...]

    @property
    def best(self) -> dict[str, Any]:
        """The kept check (the last one marked best)."""
        return [c for c in self.checks if c["best"]][-1]

    @property
    def best_rate(self) -> float:
        return float(self.best["found"]) / float(self.best["episodes"])


def _variant(settings: dict[str, Any]) -> str:
    run, pol = settings["run"], settings["policy"]
    parts = ["MAPPO (central critic)" if pol["critic"] == "central" else "IPPO (shared critic)"]
    if pol.get("lstm_hidden_size"):
        parts.append(f"LSTM {pol['lstm_hidden_size']}")
    if pol.get("gru_hidden_size"):
        parts.append(f"GRU {pol['gru_hidden_size']}")
    if run.get("learner", "sb3") != "sb3":
        parts.append(f"{run['learner']} learner")
    if pol.get("residual") or pol.get("init"):  # started from the strategy: the settings that
        # keep it (training/keep_start.py) and the step size
        sd = math.exp(float(pol["log_std_init"]))
        parts.insert(0, "residual over basic motion" if pol.get("residual") else
                     "pure, from imitation")  # fmt: skip
        parts.append(f"anchor {pol.get('anchor', 0.0):g}, lr {settings['ppo']['learning_rate']:g}, "
                     f"sd {sd:.2g}, warm-up {run.get('actor_warmup', 0) / 1e6:g} M, "
                     f"{run['timesteps'] / 1e6:g} M steps")  # fmt: skip
        if float(pol.get("critic_lr_scale", 1.0)) != 1.0:
            parts.append(f"critic step x{float(pol['critic_lr_scale']):g}")
        if float(settings["env"].get("w_find", 1.0)) == 0.0:
            parts.append("no find reward")
    sizes = run.get("team_sizes") or [settings["env"].get("n_robots", "default")]
    parts.append("robots " + "/".join(map(str, sizes)))
    pool = run.get("train_pool")
    parts.append(f"pool {pool}" if pool else f"{len(run['train_terrains'])} terrains")
    return ", ".join(parts)


def segments(rows: Sequence[dict[str, str]]) -> list[tuple[int, int]]:
    """The first and last ``progress.csv`` row index of each training segment: a resumed run
    appends rows whose ``time/iterations`` (and clock) start again from 1."""
    it = [int(float(r["time/iterations"])) for r in rows]
    starts = [i for i in range(len(rows)) if i == 0 or it[i] <= it[i - 1]]
    return [(a, b - 1) for a, b in zip(starts, [*starts[1:], len(rows)], strict=True)]


def load_run(path: str | Path) -> RunRecord:
    """A run folder's record.

    Raises:
        FileNotFoundError: Without ``config.json``, ``progress.csv`` or ``validation.jsonl``.
        ValueError: If no check was kept (an empty ``validation.jsonl``).
    """
    path = Path(path)
    settings = json.loads((path / "config.json").read_text())["settings"]
    with (path / "progress.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    ends = [rows[last] for _, last in segments(rows)]
    seconds = [float(r["time/time_elapsed"]) for r in ends]
    # the segments' throughputs weighted by their wall time (one segment: the logged one)
    steps = sum(float(r["time/fps"]) * t for r, t in zip(ends, seconds, strict=True))
    fps = steps / sum(seconds) if sum(seconds) > 0 else float(ends[-1]["time/fps"])
    checks = tuple(read_json_lines(path / "validation.jsonl"))
    if not any(c["best"] for c in checks):
        raise ValueError(f"{path}/validation.jsonl has no kept check")
    return RunRecord(
        path=path, variant=_variant(settings), seed=int(settings["run"]["seed"]),
        agent_steps=int(float(ends[-1]["time/total_timesteps"])), minutes=sum(seconds) / 60.0,
        fps=fps, checks=checks,
    )  # fmt: skip


def _pct(k: int, n: int) -> str:
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.1f} % ({100 * lo:.1f}–{100 * hi:.1f})"


def runs_markdown(runs: Sequence[RunRecord]) -> str:
    """The per-run table and the per-variant table across seeds."""
    sizes = sorted({n for r in runs for n in r.best.get("found_by_robots", {})}, key=int)
    head = ["run", "variant", "seed", "agent-steps", "minutes", "agent-steps/s",
            "kept at", "validation found (95 % CI)", *(f"{n} robots" for n in sizes)]  # fmt: skip
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in runs:
        b, by = r.best, r.best.get("found_by_robots", {})
        cells = [r.path.name, r.variant, str(r.seed), f"{r.agent_steps:,}", f"{r.minutes:.1f}",
                 f"{r.fps:,.0f}", f"{int(b['agent_steps']):,}", _pct(b["found"], b["episodes"]),
                 *(str(by.get(n, "—")) for n in sizes)]  # fmt: skip
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "| variant | seeds | mean | sd | worst | best | worst to best (points) |",
              "|---|---|---|---|---|---|---|"]  # fmt: skip
    for variant in dict.fromkeys(r.variant for r in runs):
        rates = [100 * r.best_rate for r in runs if r.variant == variant]
        many = len(rates) > 1
        sd = f"{statistics.stdev(rates):.1f}" if many else "—"
        gap = f"{max(rates) - min(rates):.1f}" if many else "—"
        lines.append(
            f"| {variant} | {len(rates)} | {statistics.fmean(rates):.1f} % | {sd} | "
            f"{min(rates):.1f} % | {max(rates):.1f} % | {gap} |"
        )
    return "\n".join(lines) + "\n"


def curves_markdown(runs: Sequence[RunRecord], reference: int) -> str:
    """Every run's validation checks in order (episodes found), the kept one starred, with the
    lowest check after the first and how many checks fell below ``reference`` (the teacher's
    finds on the same episodes)."""
    lines = ["| run | variant | validation checks in order (found; * kept) | kept | lowest | "
             f"checks below {reference} |", "|---|---|---|---|---|---|"]  # fmt: skip
    for r in runs:
        found = [int(c["found"]) for c in r.checks]
        shown = " ".join(
            f"{f}{'*' if c['best'] else ''}" for f, c in zip(found, r.checks, strict=True)
        )
        later = found[1:] or found
        lines.append(f"| {r.path.name} | {r.variant} | {shown} | {r.best['found']} | "
                     f"{min(later)} | {sum(f < reference for f in found)} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def _variant_of(policy: str) -> str:
    """``ppo:.../ippo_s2`` -> ``ippo`` (the run's name without its seed)."""
    name = policy.rstrip("/").rsplit("/", 1)[-1]
    stem, sep, seed = name.rpartition("_s")
    return stem if sep and seed.isdigit() else name


#: The header of the seeds' table (:func:`tests_markdown`).
_SEEDS_HEADER = (
    "| variant | task | seeds | mean (95 % CI) | IQM (95 % CI) | worst seed (95 % CI) "
    "| best seed | worst to best (points) | worst − basic motion (points) |"
)


def _seeds_row(variant: str, task: str, runs: Sequence[Sequence[dict[str, Any]]],
               reference_pct: float) -> str:  # fmt: skip
    """One variant's seeds on one task: the success rate's mean, interquartile mean and worst
    seed, each with its stratified-bootstrap 95 % interval over seeds and the task's episodes
    (:func:`baselines.evaluation.stats.seed_spread`); every seed played the same episodes."""
    from baselines.evaluation.stats import seed_spread

    key = lambda r: (r.get("terrain") is None, r.get("terrain") or 0, r["index"])  # noqa: E731
    ordered = [sorted(rs, key=key) for rs in runs]
    if any([key(r) for r in rs] != [key(r) for r in ordered[0]] for rs in ordered):
        raise ValueError(f"{variant} on {task}: the seeds did not play the same episodes")
    sp = seed_spread([[float(r["found"]) for r in rs] for rs in ordered])
    ci = lambda lo_hi: f"{100 * lo_hi[0]:.1f}–{100 * lo_hi[1]:.1f}"  # noqa: E731
    return (f"| {variant} | {task} | {sp.seeds} | {100 * sp.mean:.1f} % ({ci(sp.mean_ci)}) | "
            f"{100 * sp.iqm:.1f} % ({ci(sp.iqm_ci)}) | {100 * sp.worst:.1f} % "
            f"({ci(sp.worst_ci)}) | {100 * sp.best:.1f} % | {100 * sp.spread:.1f} | "
            f"{100 * sp.worst - reference_pct:+.1f} |")  # fmt: skip


def tests_markdown(
    records: Sequence[dict[str, Any]], kept: str, limit_s: float = 7200.0,
    reference: str = "basic_motion",
) -> str:  # fmt: skip
    """Test tables of learned teams from benchmark records (``baselines.evaluation.benchmark``):
    every policy's success per task with the points it finds over ``reference`` on the same
    episodes; per variant across its seeds (mean, interquartile mean and worst seed with
    their stratified-bootstrap intervals, the best seed, the worst seed's points over
    ``reference``; the protocol of Gorsane et al. 2022); and for the ``kept``
    policy the paired tests: McNemar on found / not found and the paired bootstrap 95 %
    interval of the median time to find (misses counted at ``limit_s``), this minus the
    reference."""
    from baselines.evaluation.benchmark import TASKS
    from baselines.evaluation.stats import compare_paired

    tasks = [t for t in TASKS if any(r["task"] == t for r in records)]
    ok = [r for r in records if "skipped" not in r]
    of = lambda p, t: [r for r in ok if r["policy"] == p and r["task"] == t]  # noqa: E731
    rate = lambda rs: 100 * sum(r["found"] for r in rs) / len(rs)  # noqa: E731
    learned = [p for p in dict.fromkeys(r["policy"] for r in ok) if p != reference]
    lines = ["| policy | " + " | ".join(tasks) + " |", "|---|" + "---|" * len(tasks)]
    for p in [reference, *learned]:
        cells = []
        for t in tasks:
            rs, ref = of(p, t), of(reference, t)
            cell = "—" if not rs else _pct(sum(r["found"] for r in rs), len(rs))
            if rs and ref and p != reference:
                cell += f", {rate(rs) - rate(ref):+.1f}"
            cells.append(cell)
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    lines += ["", _SEEDS_HEADER, "|---|---|---|---|---|---|---|---|---|"]
    for v in dict.fromkeys(map(_variant_of, learned)):
        for t in tasks:
            seeds = [p for p in learned if _variant_of(p) == v and of(p, t)]
            if len(seeds) >= 2:
                lines.append(_seeds_row(v, t, [of(p, t) for p in seeds], rate(of(reference, t))))
    lines += ["", f"| task | {kept}: success | {reference} | found by this only / by "
              f"{reference} only, McNemar p | median time to find, misses at {limit_s:.0f} s: "
              f"this − {reference} (95 % CI), s |", "|---|---|---|---|---|"]  # fmt: skip
    for t in tasks:
        mine, ref = of(kept, t), of(reference, t)
        c = compare_paired(ref, mine, limit_s) if mine and ref else None
        if c is None:
            continue
        est, lo, hi = c["median_ttf_diff_s"]
        lines.append(
            f"| {t} | {_pct(sum(r['found'] for r in mine), len(mine))} | "
            f"{_pct(sum(r['found'] for r in ref), len(ref))} | {c['only_this']} / "
            f"{c['only_reference']}, p = {c['mcnemar_p']:.2g} | {est:+.0f} ({lo:+.0f} to "
            f"{hi:+.0f}) |"
        )
    return "\n".join(lines) + "\n"


def plot_runs(runs: Sequence[RunRecord], out: Path, refs: dict[str, float]) -> Path:
    """Every run's validation success vs agent-steps, one colour per variant."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {v: f"C{i}" for i, v in enumerate(dict.fromkeys(r.variant for r in runs))}
    entries = len(colours) + len(refs)  # the legend goes below the axes, a line an entry
    fig, ax = plt.subplots(figsize=(10, 3.6 + 0.17 * entries), constrained_layout=True)
    labelled: set[str] = set()
    for r in runs:
        x = [c["agent_steps"] / 1e6 for c in r.checks]
        y = [100 * c["found"] / c["episodes"] for c in r.checks]
        label = None if r.variant in labelled else r.variant
        labelled.add(r.variant)
        ax.plot(x, y, "-o", ms=2.5, lw=1.2, color=colours[r.variant], label=label)
    for i, (name, value) in enumerate(refs.items()):
        ax.axhline(100 * value, color=f"C{i + 5}", ls="--", lw=1, label=name)
    ax.set(xlabel="agent-steps (millions)", ylabel="validation episodes found (%)", ylim=(0, 102))
    ax.grid(alpha=0.3)
    fig.legend(loc="outside lower center", fontsize=7)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, lambda f: fig.savefig(f, dpi=120, format=out.suffix.lstrip(".") or "png"))
    plt.close(fig)
    return out


def is_imitation_run(path: Path) -> bool:
    """A ``training.imitation`` run (its ``progress.csv`` has a row a round, not SB3's log):
    :func:`training.imitation.rounds_markdown` reads it."""
    progress = path / "progress.csv"
    if not progress.is_file():
        return False
    with progress.open(encoding="utf-8") as f:
        return f.read(6) == "round,"


def _run_folders(paths: Sequence[Path]) -> list[Path]:
    """The run folders: each path itself, or (without ``config.json``) its run subfolders in
    name order (imitation runs left out)."""
    out: list[Path] = []
    for p in paths:
        if p.is_dir() and not (p / "config.json").exists():
            out += sorted(q for q in p.iterdir() if (q / "config.json").exists()
                          and not is_imitation_run(q))  # fmt: skip
        else:
            out.append(p)
    return out


def _records(path: Path) -> list[dict[str, Any]]:
    """The records of a JSON-lines file, gzip-compressed or not."""
    if path.suffix != ".gz":
        return list(read_json_lines(path))
    import gzip

    with gzip.open(path, "rt", encoding="utf-8") as f:
        return [json.loads(line) for line in f if line.strip()]


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``python -m training.compare_runs --help``)."""
    from training.plot_curve import load_refs

    parser = argparse.ArgumentParser(
        prog="python -m training.compare_runs", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    parser.add_argument(
        "runs",
        type=Path,
        nargs="+",
        help="protocol run folders, or folders of them (e.g. docs/data/runs)",
    )
    parser.add_argument("--out", type=Path, help="also write the tables to this markdown file")
    parser.add_argument("--plot", type=Path, help="draw the validation curves to this PNG")
    parser.add_argument("--ref-file", type=Path, help="stored baselines (baselines_validation)")
    parser.add_argument(
        "--tests",
        type=Path,
        nargs="+",
        metavar="JSONL",
        help="also the test tables from these benchmark records (.jsonl[.gz], one or more)",
    )
    parser.add_argument("--kept", help="the kept policy's name in --tests (its paired tests)")
    args = parser.parse_args(argv)
    try:
        runs = [load_run(p) for p in _run_folders(args.runs)]
        refs = load_refs(args.ref_file) if args.ref_file else {}
    except (OSError, ValueError, KeyError, IndexError) as exc:
        parser.error(f"{type(exc).__name__}: {exc}")
    table = runs_markdown(runs)
    if args.tests:
        recs = [r for path in args.tests for r in _records(path)]
        table += "\n" + tests_markdown(recs, args.kept or recs[-1]["policy"])
    print(table)
    if args.out:
        atomic_write_text(args.out, table)
    if args.plot:
        print(plot_runs(runs, args.plot, refs))
    return 0


if __name__ == "__main__":
    sys.exit(main())
