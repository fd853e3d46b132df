"""How well the project's models predict where real lost people were found: the scores, the
tables, the page.

:func:`score_model` scores one model (:data:`~baselines.studies.case_maps.MODELS`) on cases,
each case by a law fitted without it (:func:`~baselines.studies.case_maps.leave_one_out`):
its MapScore and log-likelihood on MapScore's 25 km square
(:mod:`baselines.studies.mapscore`; a find off the square is not scored by either) and the
level of its find (the smallest curve holding it). :func:`model_table` puts models side by
side with bootstrap 95 % intervals over cases; :func:`paired_table` compares each with a
reference on the same cases (paired bootstrap). ``python -m baselines.studies.real_cases``
writes ``docs/real_cases.md``'s tables and the per-case scores beside them::

    python -m baselines.studies.real_cases --out docs/real_cases_tables.md \\
        --data docs/data/real_cases.csv
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluation.io import atomic_write_text
from baselines.evaluation.stats import bootstrap_interval, paired_bootstrap, wilson_interval
from baselines.studies.case_maps import MODELS, Model, leave_one_out
from baselines.studies.isrid_cases import ARIZONA, Incident, fault_table, read_incidents, scored
from baselines.studies.mapscore import ScoreGrid, log_likelihood, mapscore

__all__ = [
    "CHECKED_LEVELS",
    "CaseScore",
    "main",
    "model_table",
    "paired_table",
    "score_model",
    "scores_csv",
    "task_episodes",
]

#: The curves whose share of finds the tables check.
CHECKED_LEVELS = (0.25, 0.5, 0.75, 0.95)
#: Bootstrap resamples and seed of every interval.
N_BOOT, SEED = 2000, 0


@dataclass(frozen=True, slots=True)
class CaseScore:
    """One case scored by one model.

    Attributes:
        case_id, profile, terrain: The case's.
        distance_m: IPP to find, m.
        model: The model's name.
        level: The smallest curve level holding the find (inf beyond the 100 % curve).
        mapscore: MapScore (NaN off the square).
        log_lik: Log-likelihood of the find's cell (NaN off the square).
    """

    case_id: str
    profile: str
    terrain: str
    distance_m: float
    model: str
    level: float
    mapscore: float
    log_lik: float


def score_model(model: Model, cases: Sequence[Incident], grid: ScoreGrid) -> list[CaseScore]:
    """Every case scored by ``model``, each by a law fitted without it."""
    out = []
    for case, law in zip(cases, leave_one_out(model, cases), strict=True):
        scored_map = law.score_map(case, grid)
        ms = ll = math.nan
        if scored_map is not None:
            values, counts, cell = scored_map
            ms = mapscore(values, counts, cell)
            ll = log_likelihood(float(values[cell]), grid)
        out.append(CaseScore(case.case_id, str(case.profile), case.terrain, case.distance_m,
                             model.name, law.find_level(case), ms, ll))  # fmt: skip
    return out


def _interval(x: Sequence[float] | np.ndarray, digits: int = 3) -> str:
    """The mean with its bootstrap 95 % interval over cases."""
    est, lo, hi = bootstrap_interval(np.asarray(x, dtype=np.float64), np.mean, N_BOOT, SEED)
    return f"{est:.{digits}f} ({lo:.{digits}f} to {hi:.{digits}f})"


def _share(hits: np.ndarray) -> str:
    """A share of cases with its Wilson 95 % interval (a bootstrap's is empty at 0 or all)."""
    k, n = int(np.sum(hits)), int(np.size(hits))
    lo, hi = wilson_interval(k, n)
    return f"{100 * k / n:.0f} % ({100 * lo:.0f}–{100 * hi:.0f})"


def model_table(results: Sequence[Sequence[CaseScore]]) -> str:
    """Markdown: one row per model (its cases' scores): mean MapScore and log-likelihood over
    the finds on the square with their bootstrap 95 % intervals over cases, and the share of
    finds inside each checked curve and beyond the 100 % curve with its Wilson 95 % interval."""
    head = ("| model | cases | MapScore | log-likelihood (per km²) | "
            + " | ".join(f"inside {100 * p:.0f} %" for p in CHECKED_LEVELS)
            + " | beyond 100 % |")  # fmt: skip
    lines = [head, "|" + "---|" * (5 + len(CHECKED_LEVELS))]
    for rows in results:
        on = [r for r in rows if not math.isnan(r.mapscore)]
        if not on:
            raise ValueError(f"{rows[0].model}: every find is off the square")
        lv = np.array([r.level for r in rows])
        inside = " | ".join(_share(lv <= p) for p in CHECKED_LEVELS)
        lines.append(f"| {rows[0].model} | {len(rows)} ({len(on)} on the square) | "
                     f"{_interval([r.mapscore for r in on])} | "
                     f"{_interval([r.log_lik for r in on], digits=2)} | {inside} | "
                     f"{_share(np.isinf(lv))} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def paired_table(results: Sequence[Sequence[CaseScore]], reference: str) -> str:
    """Markdown: each model's MapScore and log-likelihood minus ``reference``'s on the same
    finds (on the square), with paired bootstrap 95 % intervals."""
    by = {rows[0].model: rows for rows in results}
    ref = by[reference]
    lines = [f"| model | MapScore minus {reference}'s | log-likelihood minus {reference}'s |",
             "|---|---|---|"]  # fmt: skip
    for name, rows in by.items():
        if name == reference:
            continue
        keep = [i for i, r in enumerate(rows) if not math.isnan(r.mapscore)]
        cells = []
        for field in ("mapscore", "log_lik"):
            a = [getattr(rows[i], field) for i in keep]
            b = [getattr(ref[i], field) for i in keep]
            d, lo, hi = paired_bootstrap(a, b, np.mean, N_BOOT, SEED)
            cells.append(f"{d:+.3f} ({lo:+.3f} to {hi:+.3f})")
        lines.append(f"| {name} | {cells[0]} | {cells[1]} |")
    return "\n".join(lines) + "\n"


def scores_csv(results: Sequence[Sequence[CaseScore]]) -> str:
    """Every case's scores under every model, as CSV (the raw rows beside the tables)."""
    buf = io.StringIO()
    names = list(CaseScore.__slots__)
    writer = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    writer.writeheader()
    for rows in results:
        for r in rows:
            row = asdict(r)
            for k in ("distance_m", "mapscore", "log_lik"):
                row[k] = f"{row[k]:.6g}"
            row["level"] = "inf" if math.isinf(r.level) else f"{r.level:.6f}"
            writer.writerow(row)
    return buf.getvalue()


def tables(incidents: Sequence[Incident], grid: ScoreGrid,
           models: Sequence[str] | None = None) -> tuple[str, list[list[CaseScore]]]:  # fmt: skip
    """The page's tables (the data's faults, the models side by side, the paired comparisons
    with the shipped rings and the shipped curves) and the scores behind them (``models``: all of
    :data:`~baselines.studies.case_maps.MODELS` by default)."""
    cases = scored(incidents)
    models = tuple(MODELS) if models is None else tuple(models)
    results = [score_model(MODELS[m], cases, grid) for m in models]
    text = ["### The cases\n", fault_table(incidents), "\n### The models side by side\n",
            model_table(results)]  # fmt: skip
    for ref in ("rings", "curves"):
        if ref in models:
            text += [f"\n### Against `{ref}`, case by case\n", paired_table(results, ref)]
    return "".join(text), results


#: Episodes per case of the benchmark's ``arizona-cases`` (seeds: case ``i``'s episode ``k``
#: is episode ``k * n + i`` with that seed).
EPISODES_PER_CASE = 2


def task_episodes(incidents: Sequence[Incident], head_start_s: float,
                  per_case: int = EPISODES_PER_CASE) -> list[dict[str, Any]]:  # fmt: skip
    """The benchmark's ``arizona-cases`` episodes: each scored hiker case with its find on
    MapScore's square (the scene's map holds it) has its person walk straight to the find
    over ``head_start_s`` (speed: the distance over it; heading: the find's bearing, east 0,
    counter-clockwise), ``per_case`` times with different seeds."""
    square = ScoreGrid()
    hikers = [c for c in scored(incidents) if c.profile == "hiker"
              and square.cell_of(c.find_m) is not None]  # fmt: skip
    n = len(hikers)
    return [{"index": k * n + i, "seed": k * n + i, "case": c.case_id,
             "target_speed_mps": c.distance_m / head_start_s,
             "target_heading_rad": math.atan2(c.find_m[1], c.find_m[0])}
            for k in range(per_case) for i, c in enumerate(hikers)]  # fmt: skip


def _write_episodes(args: argparse.Namespace) -> int:
    import json

    import wisar_env

    if args.episodes.exists() and not args.force:
        print(f"real_cases: {args.episodes} exists (give --force to overwrite)", file=sys.stderr)
        return 2
    head_start = wisar_env.make_config("arizona").target.head_start_s
    rows = task_episodes(read_incidents(args.cases), head_start)
    atomic_write_text(args.episodes, json.dumps(rows, indent=1) + "\n")
    print(f"{args.episodes}: {len(rows)} episodes")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.studies.real_cases",
        description="Score every model against the real finds of an incident file "
        "(leave-one-out fits) and print the page's tables.",
    )
    parser.add_argument("--cases", type=Path, default=ARIZONA,
                        help="an incident file in ISRID's layout (default: the shipped "
                        "Arizona cases)")  # fmt: skip
    parser.add_argument("--cell-m", type=float, default=25.0, help="grid cell, m (default 25)")
    parser.add_argument("--out", type=Path, help="write the tables here (markdown)")
    parser.add_argument("--data", type=Path, help="write every case's scores here (CSV)")
    parser.add_argument("--force", action="store_true", help="overwrite --out / --data")
    parser.add_argument("--episodes", type=Path, help="write the benchmark's arizona-cases "
                        "episodes here (JSON) and nothing else")  # fmt: skip
    args = parser.parse_args(argv)
    if args.episodes is not None:
        return _write_episodes(args)
    for path in (args.out, args.data):
        if path is not None and path.exists() and not args.force:
            print(f"real_cases: {path} exists (give --force to overwrite)", file=sys.stderr)
            return 2
    try:
        text, results = tables(read_incidents(args.cases), ScoreGrid(cell_m=args.cell_m))
    except (OSError, ValueError) as exc:
        print(f"real_cases: {exc}", file=sys.stderr)
        return 1
    if args.out is not None:
        atomic_write_text(args.out, text)
    if args.data is not None:
        atomic_write_text(args.data, scores_csv(results))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
