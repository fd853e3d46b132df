"""The benchmark (baselines.evaluation.benchmark): its fixed episode sets, the same people for every
policy, a checkpoint that does not fit a task, the leaderboard recomputed from its records,
resume and refusal, and agreement with the shipped team19 test on the unseen terrains."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest

from baselines.evaluation.benchmark import TASKS, Group, leaderboard, main, run_group, task_episodes
from baselines.evaluation.io import read_json_lines
from baselines.evaluation.stats import mcnemar_exact, wilson_interval

ROOT = Path(__file__).resolve().parents[1]


def test_every_task_has_the_500_grid_with_fixed_seeds() -> None:
    assert list(TASKS) == ["paper-19", "team-10", "team-6", "unseen-terrain", "real-terrain",
                          "team-4", "team-30", "team-50", "arizona-cases"]  # fmt: skip
    assert [t for t in TASKS if not TASKS[t].default] == ["arizona-cases"]
    for name, task in TASKS.items():
        if task.episodes_file:
            continue  # tests/test_real_cases.py
        by = task_episodes(task)
        specs = [s for v in by.values() for s in v]
        assert sorted(s.index for s in specs) == list(range(500)), name
        assert all(s.seed == s.index for s in specs), name
        assert set(by) == (set(task.terrains) or {None}), name
    assert len(task_episodes(TASKS["team-6"], 50)[None]) == 50


def test_unseen_terrain_replays_the_shipped_team19_test() -> None:
    """The task is the protocol's test grid: basic motion's episodes equal the shipped ones."""
    with gzip.open(ROOT / "docs/data/team19_test.jsonl.gz", "rt") as f:
        shipped = {(r["terrain"], r["index"]): r for r in map(json.loads, f)
                   if r["policy"] == "basic_motion" and r["robots"] == 19}  # fmt: skip
    by = task_episodes(TASKS["unseen-terrain"])
    group = Group("basic_motion", "unseen-terrain", 303, tuple(by[303][:8]))
    for rec in run_group(group):
        want = shipped[(303, rec["index"])]
        assert (rec["found"], rec["found_at_s"], rec["steps"]) == (
            want["found"], want["found_at_s"], want["steps"]
        )  # fmt: skip


def test_a_checkpoint_that_does_not_fit_is_skipped_with_its_reason() -> None:
    pytest.importorskip("torch")
    policy = "ppo:training/checkpoints/ppo_paper6"
    specs = tuple(task_episodes(TASKS["paper-19"], 2)[None])
    (rec,) = run_group(Group(policy, "paper-19", None, specs))
    assert rec["skipped"].startswith("observation shape (388,) of the env differs")
    fits = run_group(Group(policy, "team-6", None, specs))
    assert [r["index"] for r in fits] == [s.index for s in specs]


def _records() -> list[dict]:  # type: ignore[type-arg]
    found = {"basic_motion": [1, 1, 1, 0, 1], "random": [0, 1, 0, 0, 1]}
    recs = [{"policy": p, "task": "team-6", "terrain": None, "n_rays": 16, "index": i, "seed": i,
             "found": bool(f), "time_to_find_s": 100.0 * (i + 1) if f else None}
            for p, fs in found.items() for i, f in enumerate(fs)]  # fmt: skip
    return [*recs, {"policy": "ppo:x", "task": "team-6", "terrain": None, "skipped": "too big"}]


def test_leaderboard_numbers_are_the_records() -> None:
    lines = leaderboard(_records()).splitlines()
    lo, hi = wilson_interval(2, 5)
    assert lines[0] == "**team-6** (paper_example, 6 robots)"
    assert "| basic_motion | scripted | 5 | 80.0 % (" in lines[4] and "| 250 | — |" in lines[4]
    assert lines[5] == (f"| random | scripted | 5 | 40.0 % ({100 * lo:.1f}–{100 * hi:.1f}) | 350 "
                        f"| 0 / 2, p = {mcnemar_exact(0, 2):.2g} |")  # fmt: skip
    assert lines[6] == "| ppo:x | learned | — | does not fit: too big | — | — |"


def _run(out: Path, *extra: str) -> int:
    flags = ["--task", "team-6", "--episodes", "12", "--policy", "basic_motion", "--policy",
             "random", "--workers", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    return main([*flags, *extra])


def test_cli_streams_resumes_and_keeps_a_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "bench"
    assert _run(out) == 0
    recs = list(read_json_lines(out / "episodes.jsonl"))
    assert len(recs) == 24 and {r["task"] for r in recs} == {"team-6"}
    board = (out / "leaderboard.md").read_text()
    assert (
        board.startswith("```bash\npython -m baselines.evaluation.benchmark")
        and leaderboard(recs) in board
    )
    lines = (out / "episodes.jsonl").read_text().splitlines()
    (out / "episodes.jsonl").write_text("\n".join(lines[:-3]) + "\n")  # killed mid-group
    assert _run(out, "--resume") == 0
    assert sorted((out / "episodes.jsonl").read_text().splitlines()) == sorted(lines)
    with pytest.raises(SystemExit):
        _run(out)
    assert "--resume" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--task", "paper-19", "--resume", "--out", str(out)])
    assert "another run's plan" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--episodes", "0", "--out", str(out)])
    assert "--episodes in [1, 500]" in capsys.readouterr().err


def test_from_merges_a_rerun_with_the_shipped_records(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A rerun of shipped episodes agrees with them record for record, so ``--from`` merges it
    into the same leaderboard; a record that differs, or is not a benchmark record, is
    refused with its file and line."""
    from baselines.evaluation.benchmark import read_board

    shipped = ROOT / "docs/data/benchmark.jsonl.gz"
    out = tmp_path / "mine"
    flags = ["--task", "team-6", "--episodes", "4", "--policy", "basic_motion", "--workers", "1",
             "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(flags) == 0
    capsys.readouterr()
    assert main(["--from", str(shipped), str(out)]) == 0
    assert capsys.readouterr().out == leaderboard(read_board([shipped])) + "\n"
    recs = (out / "episodes.jsonl").read_text().splitlines()
    first = json.loads(recs[0])
    (out / "episodes.jsonl").write_text(json.dumps({**first, "found": not first["found"]}) + "\n")
    with pytest.raises(ValueError, match=r"episodes\.jsonl:1: record .* differs"):
        read_board([shipped, out])
    (out / "episodes.jsonl").write_text(json.dumps({"policy": "x", "task": "moon"}) + "\n")
    with pytest.raises(SystemExit):
        main(["--from", str(out)])
    assert "episodes.jsonl:1: not a benchmark record" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--task", "team-6"])
    assert "--out is needed" in capsys.readouterr().err


def test_a_task_of_ones_own_registers_once_and_is_checked(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from baselines.evaluation import benchmark
    from baselines.evaluation.benchmark import TASKS, BenchTask, register_task

    mine = BenchTask("tiny-2", "tiny, 2 robots", "tiny", 2)
    try:
        assert register_task(mine) is mine and TASKS["tiny-2"] is mine
        for task, match in [
            (mine, "already registered"),
            (BenchTask("paper-19", "x", "tiny", 2), "already registered"),
            (BenchTask("nowhere", "x", "atlantis", 2), "scenario='atlantis' is invalid"),
            (BenchTask("huge", "x", "tiny", 0), "n_robots"),
        ]:
            with pytest.raises(ValueError, match=match):
                register_task(task)
        assert "nowhere" not in TASKS and "huge" not in TASKS
        groups = benchmark.task_groups(["random"], ["tiny-2"], 2)
        assert [len(g.specs) for g in groups] == [2]
    finally:
        benchmark._TASKS.pop("tiny-2", None)
