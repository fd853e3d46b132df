"""``wisar-summary``: the evaluator's summary of episode files already written.

Reads the episode records of one or more runs, in any of the forms the project writes them:
``episodes.jsonl`` (``wisar-eval``'s stream), ``episodes.json``, a protocol test's
``test_episodes.jsonl``, the shipped ``docs/data/*.jsonl.gz``, or a run folder holding one of
them. It prints what ``wisar-eval``'s ``summary.md`` shows for the records together: each
policy's success with its Wilson interval, median time to find, clues and mass swept; beside
it the paired comparison with a reference policy on the same episodes (the episodes found by
one side only, McNemar's exact p, paired bootstrap intervals of the differences in median and
mean time to find, a miss counted at the time limit); and the time by which 25 / 50 / 75 / 90 %
of all episodes are found. Records of a protocol test (with a team size, ``robots``) give one
table per team size. Runs made apart pair as long as they played the same episodes (the same
ray count, grid index and seed), e.g. ``wisar-eval --robots 6`` and a 6-robot checkpoint::

    wisar-summary docs/data/robots6.jsonl.gz docs/data/ppo6_8M.jsonl.gz
    wisar-summary docs/data/team19_test.jsonl.gz --robots 19
    wisar-summary docs/data/policies.jsonl.gz --plot time_to_find.png

``--plot PNG`` also draws the fraction of all episodes found against search time, one curve
per policy (``wisar-eval``'s ``time_to_find_cdf.png``); it does not replace an existing file
unless ``--overwrite`` is given.

Reading a file runs no code (JSON only). A line that is not a whole episode record, or an
episode given twice, is an error naming the file and line.
"""

from __future__ import annotations

import argparse
import gzip
import json
import sys
from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

from baselines.evaluation.episodes import EpisodeResult
from baselines.evaluation.outputs import WriteError, failure_line, naming

__all__ = ["main", "parse_lines", "read_records", "summary_text"]

#: The files a run folder is searched for, in this order.
RUN_FILES = ("episodes.jsonl", "test_episodes.jsonl", "episodes.json")
_FIELDS = tuple(f.name for f in fields(EpisodeResult))


def _resolve(path: Path) -> Path:
    if not path.is_dir():
        return path
    for name in RUN_FILES:
        if (path / name).is_file():
            return path / name
    raise ValueError(f"{path}: no {' / '.join(RUN_FILES)} in this folder")


def parse_lines(path: Path) -> list[tuple[int, Any]]:
    """``(line number, parsed JSON)`` of a JSON-lines file (gzip if it ends in ``.gz``), or of
    each element of a JSON array file."""
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        text = f.read()
    if path.suffix == ".json":
        data = json.loads(text)
        if not isinstance(data, list):
            raise ValueError(f"{path}: expected a JSON list of episode records")
        return list(enumerate(data, 1))
    out = []
    for i, line in enumerate(text.splitlines(), 1):
        if line.strip():
            try:
                out.append((i, json.loads(line)))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{i}: not JSON ({exc.msg})") from None
    return out


def read_records(paths: Sequence[Path]) -> list[dict[str, Any]]:
    """The episode records of every path (a file or a run folder), checked: each is a JSON
    object with every :class:`EpisodeResult` field, and no episode (policy, team size, ray
    count, grid index, seed) comes twice."""
    records: list[dict[str, Any]] = []
    seen: dict[tuple[Any, ...], str] = {}
    for given in paths:
        path = _resolve(Path(given))
        for i, rec in parse_lines(path):
            where = f"{path}:{i}"
            if not isinstance(rec, dict) or not set(_FIELDS) <= set(rec):
                missing = sorted(set(_FIELDS) - set(rec)) if isinstance(rec, dict) else _FIELDS
                raise ValueError(f"{where}: not an episode record (missing {', '.join(missing)})")
            key = (rec["policy"], rec.get("robots"), rec["n_rays"], rec["index"], rec["seed"])
            if key in seen:
                raise ValueError(f"{where}: episode {key} given twice (first at {seen[key]})")
            seen[key] = where
            records.append(rec)
    if not records:
        raise ValueError("no episode records in " + ", ".join(str(p) for p in paths))
    return records


def summary_text(
    records: Sequence[dict[str, Any]], limit_s: float, reference: str | None = None
) -> str:
    """The markdown summary of the records (one block per team size if they carry one)."""
    from baselines.evaluation.report import (
        summarise_paired,
        summarise_teams,
        summary_body,
        teams_markdown,
    )

    if any("robots" in r for r in records):
        if not all("robots" in r for r in records):
            raise ValueError("records with and without a team size (robots) mixed")
        return teams_markdown(summarise_teams(records, limit_s, reference), limit_s)
    results = [EpisodeResult(**{k: r[k] for k in _FIELDS}) for r in records]
    return summary_body(summarise_paired(results, limit_s, reference), limit_s)


def _default_limit_s() -> float:
    from wisar_env.scenarios import make_config

    return float(make_config("paper_example").episode.time_limit_s)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="wisar-summary", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    parser.add_argument("paths", nargs="+", type=Path,
                        help="episode files (.jsonl, .jsonl.gz, .json) or run folders")  # fmt: skip
    parser.add_argument("--policy", action="append", metavar="NAME",
                        help="keep only this policy (repeatable; default: all)")  # fmt: skip
    parser.add_argument("--robots", type=int, action="append", metavar="N",
                        help="keep only this team size (a protocol test; repeatable)")  # fmt: skip
    parser.add_argument("--reference", metavar="NAME",
                        help="the policy the others are paired with (default: basic_motion "
                        "if present, else the first)")  # fmt: skip
    parser.add_argument("--time-limit-s", type=float, metavar="S",
                        help="the search's time limit, at which a miss is counted "
                        "(default: paper_example's, 7200)")  # fmt: skip
    parser.add_argument(
        "--plot",
        type=Path,
        metavar="PNG",
        help="also draw the fraction found against search time (one team size)",
    )
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --plot file")
    return parser


def plot(records: Sequence[dict[str, Any]], path: Path, limit_s: float) -> Path:
    """The time-to-find curves of the records (one team size) as a PNG."""
    from baselines.evaluation.plots import plot_time_cdf

    if len({r.get("robots") for r in records}) > 1:
        raise ValueError("--plot draws one team size: pick it with --robots")
    results = [EpisodeResult(**{k: r[k] for k in _FIELDS}) for r in records]
    with naming(path):
        path.parent.mkdir(parents=True, exist_ok=True)
    return plot_time_cdf(results, path, time_limit_s=limit_s)


def main(argv: Sequence[str] | None = None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    limit = _default_limit_s() if args.time_limit_s is None else args.time_limit_s
    if not 0.0 < limit < float("inf"):
        parser.error(f"--time-limit-s must be a positive finite number of seconds, got {limit}")
    try:
        records = read_records(args.paths)
    except (OSError, ValueError, EOFError) as exc:
        parser.error(str(exc))
    if args.policy:
        records = [r for r in records if r["policy"] in args.policy]
    if args.robots:
        records = [r for r in records if r.get("robots") in args.robots]
    policies = {r["policy"] for r in records}
    if not records:
        parser.error("no records left after --policy / --robots")
    if args.reference is not None and args.reference not in policies:
        parser.error(f"--reference {args.reference!r} is not among the policies {sorted(policies)}")
    if args.plot is not None and args.plot.exists() and not args.overwrite:
        parser.error(f"--plot {args.plot} exists: pass --overwrite to replace it")
    try:
        text = summary_text(records, limit, args.reference)
        if args.plot is not None:
            plot(records, args.plot, limit)
    except ValueError as exc:
        parser.error(str(exc))
    except WriteError as exc:
        print(failure_line(parser.prog, exc), file=sys.stderr)
        return 1
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
