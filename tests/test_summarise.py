"""``wisar-summary``: the evaluator's summary recomputed from episode files.

Runs made apart (one policy each) summarised together give exactly the summary of the run
that played both policies (the table, the paired columns, the quantiles), from any of the
forms the records are written in; bad files end in one error naming the file and line.
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import pytest

from baselines.evaluate import main as wisar_eval
from baselines.evaluation.summarise import main as wisar_summary
from baselines.evaluation.summarise import read_records

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--scenario", "tiny", "--episodes", "8", "--workers", "1", "--no-progress"]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """``wisar-eval`` of basic motion and random together, and of each alone."""
    base = tmp_path_factory.mktemp("summary")
    out = {}
    for name, policies in {"both": ["basic_motion", "random"], "bm": ["basic_motion"],
                           "random": ["random"]}.items():  # fmt: skip
        args = [a for p in policies for a in ("--policy", p)]
        assert wisar_eval([*ARGS, *args, "--out", str(base / name)]) == 0
        out[name] = base / name
    return out


def body(run: Path) -> str:
    """``summary.md`` without its title and its command / wall-time footer."""
    text = (run / "summary.md").read_text()
    return text.split("\n\n", 1)[1].split("\nCommand: ", 1)[0]


def summary(capsys: pytest.CaptureFixture[str], *args: str | Path) -> str:
    assert wisar_summary([str(a) for a in args]) == 0
    return capsys.readouterr().out


def limit(run: Path) -> str:
    return str(json.loads((run / "summary.json").read_text())["meta"]["time_limit_s"])


def test_runs_made_apart_give_the_joint_summary(
    runs: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    """Two one-policy runs, paired by grid index and seed, give the two-policy run's summary
    character for character (the paired columns included), from folders, ``episodes.json`` or
    gzip JSON lines."""
    want = body(runs["both"])
    assert "vs basic_motion: found by basic_motion only / by this only" in want
    lim = ["--time-limit-s", limit(runs["both"])]
    assert summary(capsys, runs["bm"], runs["random"], *lim) == want
    assert summary(capsys, runs["both"] / "episodes.json", *lim) == want
    gz = runs["both"].parent / "both.jsonl.gz"
    gz.write_bytes(gzip.compress((runs["both"] / "episodes.jsonl").read_bytes()))
    assert summary(capsys, gz, *lim) == want
    alone = summary(capsys, runs["random"], *lim)
    assert "McNemar" not in alone and alone == body(runs["random"])


def test_filters_and_reference(runs: dict[str, Path], capsys: pytest.CaptureFixture[str]) -> None:
    """``--policy`` keeps the named policies; ``--reference`` chooses the pairing's side."""
    lim = ["--time-limit-s", limit(runs["both"])]
    only = summary(capsys, runs["both"], "--policy", "random", *lim)
    assert only == body(runs["random"])
    flipped = summary(capsys, runs["both"], "--reference", "random", *lim)
    assert "vs random: found by random only" in flipped
    assert "| random | " in flipped and "| — | — | — | — |" in flipped.split("| random |")[1]


def test_protocol_records_give_one_table_per_team(capsys: pytest.CaptureFixture[str]) -> None:
    """The shipped team19 test: a table per team size, ``--robots`` keeps one; the learned
    team's paired row as docs/training.md prints it."""
    path = ROOT / "docs/data/team19_test.jsonl.gz"
    every = summary(capsys, path)
    assert [every.count(f"**{n} robots**") for n in (6, 10, 19)] == [1, 1, 1]
    one = summary(capsys, path, "--robots", "19")
    assert "**6 robots**" not in one and "**19 robots**" in one
    row = next(ln for ln in one.splitlines() if ln.startswith("| ppo:"))
    assert row in (ROOT / "docs/training.md").read_text()


def _error(capsys: pytest.CaptureFixture[str], *args: str | Path) -> str:
    with pytest.raises(SystemExit) as exc:
        wisar_summary([str(a) for a in args])
    assert exc.value.code == 2
    return capsys.readouterr().err


def test_bad_input_is_one_clear_error(
    runs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """An episode twice, a torn or foreign line, an unknown reference, nothing left after the
    filters, a bad time limit, a folder without episodes: exit 2, naming what is wrong."""
    err = _error(capsys, runs["bm"], runs["both"])
    assert "given twice" in err and "episodes.jsonl:1" in err
    bad = tmp_path / "bad.jsonl"
    shutil.copy(runs["bm"] / "episodes.jsonl", bad)
    with bad.open("a") as f:
        f.write('{"policy": "x"\n')
    assert f"{bad}:9: not JSON" in _error(capsys, bad)
    bad.write_text('{"policy": "x"}\n')
    assert f"{bad}:1: not an episode record (missing clues_found" in _error(capsys, bad)
    err = _error(capsys, runs["both"], "--reference", "sweep")
    assert "--reference 'sweep' is not among the policies ['basic_motion', 'random']" in err
    assert "no records left" in _error(capsys, runs["both"], "--policy", "sweep")
    assert "--time-limit-s must be" in _error(capsys, runs["both"], "--time-limit-s", "nan")
    assert "no episodes.jsonl" in _error(capsys, tmp_path)
    assert len(read_records([runs["both"]])) == 16
