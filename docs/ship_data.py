"""Ship the episodes behind the published tables: ``results/`` -> ``docs/data/``.

``docs/regenerate_results.sh`` runs every page's commands into ``results/`` (git-ignored);
this script then writes each run's episodes as one gzip-compressed JSON-lines file in
``docs/data/`` (tracked) and rewrites ``docs/data/manifest.json``: per file the command that
made it, the code version, the pages it backs, the number of episodes, the size and the
SHA-256. A checkpoint's test (the shipped PPO checkpoints' evaluations, the team19 protocol
test) is also copied, the same bytes, into the checkpoint's folder as
``test_episodes.jsonl.gz`` (the manifest's ``copy``), so a checkpoint carries its test.
``tests/test_published.py`` recomputes every published table from these files.

The files are reproducible byte for byte from the same episodes with the same zlib: the gzip
header holds no file name and mtime 0, and each line is the episode record as written by the
run (an evaluation's ``episodes.jsonl`` line as it is; a study's episode with its condition,
keys sorted). Every file is written atomically (a temporary name, then ``os.replace``), the
manifest last.

    python docs/ship_data.py [RESULTS] [--code-version COMMIT]

``--runs RUN...`` ships training runs' records instead (what ``python -m
training.compare_runs`` reads: ``config.json``, ``validation.jsonl`` and the last row of
``progress.csv``) to ``docs/data/runs/<run>/`` (``--runs-into FOLDER``: ``docs/data/FOLDER/``),
so the runs' tables can be recomputed too.
"""

from __future__ import annotations

import argparse
import csv
import gzip
import hashlib
import json
import subprocess
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.evaluation.io import atomic_write, atomic_write_text

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "data"


#: The copy of a checkpoint's test episodes kept in its folder (the same bytes as docs/data's).
CHECKPOINT_FILE = "test_episodes.jsonl.gz"


@dataclass(frozen=True)
class Run:
    """One shipped run: its folder under ``results/``, its kind, the pages it backs, and the
    checkpoint folder (from the repository root) whose test it is, which gets a copy."""

    name: str
    folder: str
    kind: str  # a key of READERS: "eval", "study", "protocol" or "stream"
    pages: tuple[str, ...]
    checkpoint: str | None = None
    #: Only the records of policies whose name starts with one of these (empty: all), e.g.
    #: a checkpoint's own episodes out of the whole benchmark.
    select: tuple[str, ...] = ()


RUNS = (
    Run("policies", "policies", "eval",
        ("docs/results.md: the headline grid", "docs/training.md: the team of 19",
         "README.md: results at a glance")),
    Run("vb", "vb", "eval",
        ("docs/results.md: §V-B (table, found by speed)", "README.md: results at a glance")),
    Run("sec6", "sec6", "eval", ("docs/results.md: §VI", "README.md: results at a glance")),
    Run("robots6", "robots6", "eval",
        ("docs/results.md: team size 6", "docs/training.md: learned vs scripted, 6 robots",
         "README.md: results at a glance")),
    Run("ppo6_8M", "ppo6_8M", "eval",
        ("docs/training.md: learned vs scripted, 6 robots", "README.md: results at a glance"),
        "training/checkpoints/ppo_paper6_8M"),
    Run("ppo6_final", "ppo6_final", "eval", ("docs/training.md: learned vs scripted, 6 robots",),
        "training/checkpoints/ppo_paper6"),
    Run("study_vb", "study_vb", "study", ("docs/results.md: §V-B as a study",)),
    Run("study_rays", "study_rays", "study",
        ("docs/results.md: Table II", "README.md: results at a glance")),
    Run("study_rays_follow", "study_rays_follow", "study",
        ("docs/results.md: Table II, curve-following variant", "README.md: results at a glance")),
    Run("study_table2", "study_table2", "study",
        ("docs/results.md: Table II, the open hypotheses",)),
    Run("real_terrain_jacksboro", "real_terrain/jacksboro", "eval",
        ("docs/real_terrain.md: jacksboro",)),
    Run("real_terrain_paper_example", "real_terrain/paper_example", "eval",
        ("docs/real_terrain.md: paper_example",)),
    Run("team19_test", "team19_test", "protocol",
        ("docs/training.md: the team19 test on unseen terrains", "README.md: results at a glance"),
        "training/checkpoints/team19"),
    Run("robustness", "robustness", "stream", ("docs/robustness.md: every table",)),
    Run("benchmark", "benchmark", "stream", ("docs/leaderboard.md: every table",)),
    Run("anysize_test", "benchmark", "stream",
        ("docs/learned_teams.md: the tests of the any-size runs",),
        "training/checkpoints/anysize", ("ppo:training/checkpoints/anysize/", "basic_motion")),
    Run("from_strategy_test", "benchmark", "stream",
        ("docs/learned_teams.md: the tests of the teams started from the strategy",),
        "training/checkpoints/from_strategy",
        ("ppo:training/checkpoints/from_strategy/", "basic_motion")),
    Run("arizona_cases", "arizona_cases", "stream",
        ("docs/leaderboard.md: the arizona-cases table",)),
    Run("memory_test", "memory_test", "stream",
        ("docs/learned_teams.md: the test of the residual with memory (GRU)",),
        "training/checkpoints/from_strategy_gru"),
)  # fmt: skip


def eval_lines(folder: Path) -> tuple[list[str], str]:
    """An evaluation's episode lines as written, and its command (from ``summary.md``)."""
    lines = [ln for ln in (folder / "episodes.jsonl").read_text().splitlines() if ln.strip()]
    summary = (folder / "summary.md").read_text()
    command = summary.split("Command: `", 1)[1].split("`", 1)[0]
    return lines, command


def study_lines(folder: Path) -> tuple[list[str], str]:
    """A study's episodes, each with its condition (keys sorted), and its command."""
    data = json.loads((folder / "study.json").read_text())
    lines = [
        json.dumps({**ep, "condition": rec["condition"]}, sort_keys=True)
        for rec in data["records"]
        for ep in rec["episodes"]
    ]
    return lines, data["command"]


def protocol_lines(folder: Path) -> tuple[list[str], str]:
    """A protocol test's episodes (``test_episodes.jsonl``) and its command (``command.txt``)."""
    path = folder / "test_episodes.jsonl"
    lines = [ln for ln in path.read_text().splitlines() if ln.strip()]
    return lines, (folder / "command.txt").read_text().strip()


def stream_lines(folder: Path) -> tuple[list[str], str]:
    """A streamed run's records (``episodes.jsonl``: the robustness study's, each with its
    world, layout and terrain; the benchmark's, each with its task) and its command
    (``summary.json``)."""
    lines = [ln for ln in (folder / "episodes.jsonl").read_text().splitlines() if ln.strip()]
    return lines, json.loads((folder / "summary.json").read_text())["command"]


READERS = {"eval": eval_lines, "study": study_lines, "protocol": protocol_lines,
           "stream": stream_lines}  # fmt: skip


def gzip_bytes(lines: Sequence[str]) -> bytes:
    """The lines as gzip with no file name and mtime 0 (the same bytes for the same lines)."""
    raw = ("\n".join(lines) + "\n").encode()
    return gzip.compress(raw, compresslevel=9, mtime=0)


def code_version() -> str:
    """``git rev-parse HEAD``, with ``-dirty`` when tracked files differ from it."""
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    dirty = subprocess.run(["git", "diff", "--quiet", "HEAD"], cwd=ROOT).returncode != 0
    return head.stdout.strip() + ("-dirty" if dirty else "")


def write_copy(checkpoint: Path, blob: bytes) -> None:
    """A checkpoint's copy of its test episodes (``CHECKPOINT_FILE`` in its folder)."""
    checkpoint.mkdir(parents=True, exist_ok=True)
    atomic_write(checkpoint / CHECKPOINT_FILE, lambda f: f.write(blob))


def ship_run(
    run: Run, results: Path, version: str, data: Path = DATA, root: Path = ROOT
) -> dict[str, Any] | None:
    """Write ``data/<name>.jsonl.gz`` from one run, and the same bytes as
    ``root/<checkpoint>/test_episodes.jsonl.gz`` for a checkpoint's test; its manifest entry
    (None: no such run)."""
    folder = results / run.folder
    if not folder.is_dir():
        return None
    lines, command = READERS[run.kind](folder)
    if run.select:
        lines = [ln for ln in lines if str(json.loads(ln)["policy"]).startswith(run.select)]
    blob = gzip_bytes(lines)
    path = data / f"{run.name}.jsonl.gz"
    atomic_write(path, lambda f: f.write(blob))
    if run.checkpoint is not None:
        write_copy(root / run.checkpoint, blob)
    return {
        "file": path.name,
        "command": command,
        "code_version": version,
        "pages": list(run.pages),
        "episodes": len(lines),
        "bytes": len(blob),
        "sha256": hashlib.sha256(blob).hexdigest(),
        **({} if run.checkpoint is None else {"copy": f"{run.checkpoint}/{CHECKPOINT_FILE}"}),
    }


def keep(
    run: Run, old: dict[str, dict[str, Any]], data: Path = DATA, root: Path = ROOT
) -> dict[str, Any] | None:
    """The manifest entry of a run not re-made (None: never shipped); a checkpoint's copy of
    its file is (re)written from the shipped file."""
    entry = old.get(f"{run.name}.jsonl.gz")
    if entry is None or run.checkpoint is None:
        return entry
    write_copy(root / run.checkpoint, (data / entry["file"]).read_bytes())
    return {**entry, "copy": f"{run.checkpoint}/{CHECKPOINT_FILE}"}


def ship(
    results: Path, version: str, runs: Sequence[Run] = RUNS, data: Path = DATA, root: Path = ROOT
) -> dict[str, Any]:
    """Ship every run found under ``results`` into ``data`` (and the checkpoints' copies under
    ``root``); keep the manifest entries of the runs not found (their files stay as they are)."""
    data.mkdir(parents=True, exist_ok=True)
    manifest_path = data / "manifest.json"
    old = {}
    if manifest_path.exists():
        old = {e["file"]: e for e in json.loads(manifest_path.read_text())["files"]}
    files = []
    for run in runs:
        entry = ship_run(run, results, version, data, root) or keep(run, old, data, root)
        if entry is not None:
            files.append(entry)
            print(f"{entry['file']}: {entry['episodes']} episodes, {entry['bytes']} bytes")
    manifest = {"total_bytes": sum(e["bytes"] for e in files), "files": files}
    atomic_write_text(manifest_path, json.dumps(manifest, indent=1, ensure_ascii=False) + "\n")
    return manifest


def ship_run_records(run: Path, data: Path = DATA, into: str = "runs") -> Path:
    """A training run's records in ``data/<into>/<name>/``: its ``config.json`` and
    ``validation.jsonl`` as they are, ``progress.csv`` cut to its header and the first and
    last row of each training segment (one, or one more per resume: the first rows keep the
    segments apart); an imitation run's ``progress.csv`` (a row a round) whole."""
    from training.compare_runs import is_imitation_run, segments

    dest = data / into / run.name
    dest.mkdir(parents=True, exist_ok=True)
    for name in ("config.json", "validation.jsonl"):
        blob = (run / name).read_bytes()
        atomic_write(dest / name, lambda f, b=blob: f.write(b))
    lines = (run / "progress.csv").read_text().splitlines()
    if is_imitation_run(run):  # training.imitation's rounds, a row each
        atomic_write_text(dest / "progress.csv", "\n".join(lines) + "\n")
        return dest
    ends = sorted({i for seg in segments(list(csv.DictReader(lines))) for i in seg})
    kept = [lines[1 + i] for i in ends]
    atomic_write_text(dest / "progress.csv", "\n".join([lines[0], *kept]) + "\n")
    return dest


def read_episodes(name: str, data: Path = DATA) -> Iterator[dict[str, Any]]:
    """The episode records of one shipped file (``name`` without ``.jsonl.gz``)."""
    with gzip.open(data / f"{name}.jsonl.gz", "rt") as f:
        for line in f:
            yield json.loads(line)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("results", nargs="?", type=Path, default=ROOT / "results")
    parser.add_argument(
        "--code-version", help="the commit that made the runs (default: git HEAD, -dirty if so)"
    )
    parser.add_argument(
        "--runs", type=Path, nargs="+", metavar="RUN",
        help="ship these training runs' records instead (docs/data/runs/)",
    )  # fmt: skip
    parser.add_argument(
        "--runs-into",
        default="runs",
        metavar="FOLDER",
        help="the folder of docs/data the --runs go to (default runs)",
    )
    args = parser.parse_args(argv)
    if args.runs:
        for run in args.runs:
            print(ship_run_records(run, into=args.runs_into))
        return 0
    manifest = ship(args.results, args.code_version or code_version())
    print(f"docs/data: {len(manifest['files'])} files, {manifest['total_bytes']} bytes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
