"""The evaluator: episode grid, JSON schema, summaries (paired comparisons, time-to-find
quantiles), worker-count invariance."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import wisar_env
from baselines import make_policy
from baselines.evaluate import (
    EpisodeResult,
    EpisodeSpec,
    episode_grid,
    evaluate,
    main,
    markdown_table,
    run_episode,
    summarise,
)
from baselines.evaluation.io import read_json_lines
from wisar_env.lost_person import CHILD_1_6

RECORD_KEYS = {
    "policy": str, "n_rays": int, "index": int, "seed": int, "target_speed_mps": float,
    "target_heading_rad": float, "found": bool, "clues_found": int, "mass_swept": float,
    "steps": int,
}  # fmt: skip


def test_grid_is_the_papers_500_episodes() -> None:
    """§V-A: 10 target speeds x 50 directions; speeds are mid-decile quantiles of the PDF."""
    grid = episode_grid(CHILD_1_6.speed_pdf, 10, 50, seed=7)
    assert len(grid) == 500
    speeds = sorted({g.target_speed_mps for g in grid})
    np.testing.assert_allclose(speeds, CHILD_1_6.speed_pdf.contour_speeds(np.arange(0.05, 1, 0.1)))
    heads = sorted({round(g.target_heading_rad, 12) for g in grid})
    np.testing.assert_allclose(np.diff(heads), 2 * math.pi / 50)
    assert [g.seed for g in grid] == list(range(7, 507))
    with pytest.raises(ValueError, match="n_speeds"):
        episode_grid(CHILD_1_6.speed_pdf, 0, 5)


def test_same_results_with_one_or_two_workers() -> None:
    """Episodes are seeded individually, so the worker count cannot change any result."""
    kw = {"scenario": "tiny", "n_speeds": 2, "n_directions": 3, "progress": False}
    one = evaluate(["basic_motion", "random"], workers=1, **kw)
    two = evaluate(["basic_motion", "random"], workers=2, **kw)
    assert one == two
    assert len(one) == 12 and {r.policy for r in one} == {"basic_motion", "random"}


def test_cli_writes_json_markdown_and_plots(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``wisar-eval`` on a tiny grid: per-episode JSON with the documented schema, a summary
    with Wilson intervals, and the PNG plots (success vs rays when several ray counts run)."""
    out = tmp_path / "eval"
    rc = main(["--scenario", "tiny", "--policy", "basic_motion", "--policy", "nonprobabilistic",
               "--speeds", "1", "--directions", "2", "--rays", "4", "8", "--workers", "1",
               "--no-progress", "--out", str(out)])  # fmt: skip
    assert rc == 0
    records = json.loads((out / "episodes.json").read_text())
    assert len(records) == 2 * 2 * 2
    for r in records:
        for key, typ in RECORD_KEYS.items():
            assert isinstance(r[key], typ), key
        if r["found"]:
            assert r["time_to_find_s"] == pytest.approx(r["found_at_s"] - 600.0)
            assert 0.0 < r["time_to_find_s"] <= 1800.0
        else:
            assert r["time_to_find_s"] is None and r["found_at_s"] is None
        assert 0.0 <= r["mass_swept"] <= 1.0
    summary = json.loads((out / "summary.json").read_text())
    assert {row["n_rays"] for row in summary["rows"]} == {4, 8}
    for row in summary["rows"]:
        assert row["ci95"][0] <= row["success_rate"] <= row["ci95"][1]
    assert "| basic_motion | 4 |" in (out / "summary.md").read_text()
    for png in ("time_to_find_cdf.png", "success_vs_rays.png", "episode_paths.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "episodes/s" in capsys.readouterr().out


def test_summary_counts_match_records() -> None:
    res = evaluate(["random"], scenario="tiny", n_speeds=1, n_directions=3, progress=False)
    (row,) = summarise(res)
    assert row["found"] == sum(r.found for r in res) and row["episodes"] == 3


def test_cli_rejects_unknown_policy(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["--scenario", "tiny", "--policy", "nope", "--episodes", "1", "--no-progress"])
    assert "unknown policy 'nope'" in capsys.readouterr().err


def test_evaluator_needs_no_torch() -> None:
    """The main job (scripted-baseline evaluation) must run without the training extra."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    code = (
        "import sys, baselines.evaluate, baselines\n"
        "assert 'torch' not in sys.modules and 'stable_baselines3' not in sys.modules"
    )
    subprocess.run(
        [sys.executable, "-c", code], check=True, env=os.environ | {"PYTHONPATH": str(root)}
    )


def test_no_plots_writes_the_records_without_matplotlib_or_scipy_stats(tmp_path: Path) -> None:
    """``wisar-eval --no-plots`` writes every file but the PNGs, importing neither matplotlib
    nor scipy.stats (the start-up they cost, docs/benchmarks.md)."""
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    code = (
        "import sys; from baselines.evaluate import main\n"
        f"assert main(['--scenario', 'tiny', '--episodes', '2', '--workers', '1', '--no-progress',"
        f" '--no-plots', '--out', {str(tmp_path / 'run')!r}]) == 0\n"
        "print(sorted(m for m in ('matplotlib', 'scipy.stats') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True,
                         env=os.environ | {"PYTHONPATH": str(root)}).stdout  # fmt: skip
    assert out.splitlines()[-1] == "[]"
    names = sorted(p.name for p in (tmp_path / "run").iterdir())
    assert names == ["episodes.json", "episodes.jsonl", "evaluation.json", "summary.json",
                     "summary.md"]  # fmt: skip


def test_short_runs_are_stratified_over_speeds_and_directions() -> None:
    """v0.1 took the first N of the speed-major grid: 50 episodes were the slowest 5 % of
    walkers, all heading differently. A slice now covers every speed (evenly) and spreads the
    directions round the circle, and keeps each episode's grid index and seed."""
    from baselines.evaluate import stratified_slice

    pdf = wisar_env.SCENARIOS["paper_example"].target.profile.speed_pdf
    grid = episode_grid(pdf, 10, 50)
    for n in (10, 50, 100, 137, 499):
        part = stratified_slice(grid, 10, 50, n)
        assert len(part) == n and len({s.index for s in part}) == n
        speed_idx = np.array([s.index // 50 for s in part])
        dir_idx = np.array([s.index % 50 for s in part])
        counts = np.bincount(speed_idx, minlength=10)
        assert counts.max() - counts.min() <= 1
        if n >= 50:
            assert len(set(dir_idx.tolist())) == 50
        for s in part:
            assert s == grid[s.index]
    assert stratified_slice(grid, 10, 50, None) == grid
    assert stratified_slice(grid, 10, 50, 900) == grid


@pytest.mark.parametrize("bad", ["0", "-3", "x"])
def test_episodes_must_be_positive(bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--episodes", bad, "--no-progress"])
    assert exc.value.code == 2
    assert "--episodes" in capsys.readouterr().err


def test_time_to_find_is_the_contact_time() -> None:
    """The recorded find time is the world's exact contact time, not the end of the step."""
    env = wisar_env.parallel_env("tiny")
    for seed in range(20):
        res, state = run_episode(
            env, make_policy("basic_motion"), EpisodeSpec(seed, seed, 0.05, 0.3), record=True
        )
        if res.found:
            assert res.found_at_s == state.found_time_s
            assert res.time_to_find_s == pytest.approx(state.found_time_s - state.head_start_s)
            return
    pytest.fail("no episode of the tiny scenario found the person")


def _record(
    policy: str, n_rays: int, i: int, t: float | None, clues: int, mass: float
) -> EpisodeResult:
    return EpisodeResult(
        policy=policy, n_rays=n_rays, index=i, seed=i, target_speed_mps=0.1,
        target_heading_rad=0.0, found=t is not None,
        found_at_s=None if t is None else 1800.0 + t, time_to_find_s=t, clues_found=clues,
        mass_swept=mass, steps=10,
    )  # fmt: skip


def test_summary_statistics_of_synthetic_records() -> None:
    """Two groups of hand-made records: success rate, Wilson interval, median time to find
    (of the finds only, relative to the head start; an even count takes the mean of the middle
    two), mean clues and mean swept mass over all episodes."""
    recs = [
        _record("a", 16, 0, 100.0, 1, 0.1), _record("a", 16, 1, 300.0, 2, 0.2),
        _record("a", 16, 2, None, 3, 0.3), _record("a", 16, 3, 200.0, 0, 0.4),
        _record("a", 16, 4, None, 4, 0.5),
        _record("a", 40, 0, 400.0, 0, 0.0), _record("a", 40, 1, 100.0, 0, 0.0),
        _record("a", 40, 2, 300.0, 1, 0.0), _record("a", 40, 3, 200.0, 1, 1.0),
        _record("b", 16, 0, None, 5, 0.25),
    ]  # fmt: skip
    rows = {(r["policy"], r["n_rays"]): r for r in summarise(recs)}
    assert set(rows) == {("a", 16), ("a", 40), ("b", 16)}
    a16, a40, b16 = rows[("a", 16)], rows[("a", 40)], rows[("b", 16)]
    assert (a16["episodes"], a16["found"], a16["success_rate"]) == (5, 3, 0.6)
    assert a16["median_time_to_find_s"] == 200.0  # of 100, 300, 200 (not of found_at_s)
    assert a16["mean_clues_found"] == pytest.approx(2.0)
    assert a16["mean_mass_swept"] == pytest.approx(0.3)
    lo, hi = a16["ci95"]  # Wilson 95 % for 3 of 5, by hand: 0.2307-0.8824
    assert lo == pytest.approx(0.2307, abs=1e-4) and hi == pytest.approx(0.8824, abs=1e-4)
    assert a40["success_rate"] == 1.0 and a40["median_time_to_find_s"] == 250.0
    assert a40["mean_clues_found"] == 0.5 and a40["mean_mass_swept"] == 0.25
    assert a40["ci95"][0] == pytest.approx(0.5101, abs=1e-4)  # 4 of 4
    assert a40["ci95"][1] == pytest.approx(1.0)
    assert b16["found"] == 0 and b16["median_time_to_find_s"] is None
    assert b16["ci95"][0] == 0.0 and b16["ci95"][1] == pytest.approx(0.7935, abs=1e-4)
    table = markdown_table([a16, b16])
    assert "| a | 16 | 5 | 60.0 % | 23.1–88.2 % | 200 | 2.00 | 0.300 |" in table
    assert "| b | 16 | 1 | 0.0 % | 0.0–79.3 % | — | 5.00 | 0.250 |" in table


def test_stream_records_name_policy_and_ray_count(tmp_path: Path) -> None:
    """Each line of episodes.jsonl names its task as ``[policy, n_rays]``: the swept ray
    count, else that of ``--set n_rays``, else None; ``--resume`` finds a sweep's episodes by
    it."""
    tiny = ["--scenario", "tiny", "--speeds", "1", "--directions", "1", "--workers", "1",
            "--no-progress", "--policy", "random"]  # fmt: skip
    runs = {"sweep": ["--rays", "4", "8"], "set": ["--set", "n_rays=5"], "none": []}
    tags = {}
    for name, extra in runs.items():
        assert main([*tiny, *extra, "--out", str(tmp_path / name)]) == 0
        tags[name] = [rec["task"] for rec in read_json_lines(tmp_path / name / "episodes.jsonl")]
    assert tags == {"sweep": [["random", 4], ["random", 8]], "set": [["random", 5]],
                    "none": [["random", None]]}  # fmt: skip
    stream = tmp_path / "sweep" / "episodes.jsonl"
    full = json.loads((tmp_path / "sweep" / "episodes.json").read_text())
    stream.write_text(stream.read_text().splitlines()[1] + "\n")  # only the 8-ray episode
    assert main([*tiny, *runs["sweep"], "--out", str(tmp_path / "sweep"), "--resume"]) == 0
    assert json.loads((tmp_path / "sweep" / "episodes.json").read_text()) == full
    assert len(list(read_json_lines(stream))) == 2  # the 4-ray episode ran, the other did not
    assert (
        json.loads((tmp_path / "sweep" / "summary.json").read_text())["meta"]["resumed_episodes"]
        == 1
    )


def test_a_policy_source_of_another_package(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A package registers ``PREFIX`` in the ``wisar_env.policies`` entry-point group (as
    ``training`` registers ``ppo``): ``PREFIX:PATH`` then loads through its source, and
    ``wisar-eval`` runs on the env saved with it."""
    import baselines
    from baselines.evaluation.tasks import RunEnv
    from baselines.policies.reference import RandomPolicy

    class Source:  # what the entry point names
        @staticmethod
        def load(path: str, *, allow_sb3_zip: bool = False) -> RandomPolicy:
            return RandomPolicy(name=f"mine:{path}")

        @staticmethod
        def saved_env(path: str) -> RunEnv:
            return RunEnv.of("tiny", {"time_limit_s": 600.0})

    monkeypatch.setattr(baselines, "_sources", lambda: {"mine": None})
    monkeypatch.setattr(baselines, "_load_source", lambda prefix: Source)
    assert make_policy("mine:a/b").name == "mine:a/b"
    with pytest.raises(ValueError, match=r"or 'mine:PATH' \(no package registers .* 'other'"):
        make_policy("other:x")
    out = tmp_path / "ev"
    assert main(["--policy", "mine:x", "--speeds", "1", "--directions", "2", "--workers", "1",
                 "--no-progress", "--out", str(out)]) == 0  # fmt: skip
    assert "env saved with mine:x: scenario 'tiny'" in capsys.readouterr().out
    meta = json.loads((out / "summary.json").read_text())["meta"]
    assert meta["scenario"] == "tiny" and meta["overrides"] == {"time_limit_s": 600.0}
    assert [r["policy"] for r in json.loads((out / "episodes.json").read_text())] == ["mine:x"] * 2


@pytest.fixture(scope="module")
def paired_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``wisar-eval --episodes 8 --policy basic_motion --policy random`` on ``tiny``."""
    out = tmp_path_factory.mktemp("paired") / "ev"
    rc = main(["--scenario", "tiny", "--episodes", "8", "--policy", "basic_motion", "--policy",
               "random", "--workers", "1", "--no-progress", "--out", str(out)])  # fmt: skip
    assert rc == 0
    return out


def test_summary_pairs_each_policy_with_basic_motion(paired_run: Path) -> None:
    """The summary's paired comparison equals a recomputation from episodes.jsonl: discordant
    pairs counted by hand, McNemar's p from scipy's binomial test, the bootstrap of the
    censored times (misses at the time limit) redrawn with the recorded seed."""
    from scipy.stats import binomtest

    summary = json.loads((paired_run / "summary.json").read_text())
    boot = summary["meta"]["paired_bootstrap"]
    limit = summary["meta"]["time_limit_s"]
    assert boot == {"n_boot": 2000, "seed": 0, "level": 0.95, "interval": "percentile"}
    recs = list(read_json_lines(paired_run / "episodes.jsonl"))
    by = {p: sorted((r for r in recs if r["policy"] == p), key=lambda r: r["index"])
          for p in ("basic_motion", "random")}  # fmt: skip
    assert [r["index"] for r in by["basic_motion"]] == [r["index"] for r in by["random"]]
    rows = {r["policy"]: r for r in summary["rows"]}
    assert rows["basic_motion"]["paired"] is None
    got = rows["random"]["paired"]
    pairs = list(zip(by["basic_motion"], by["random"], strict=True))
    only_ref = sum(a["found"] and not b["found"] for a, b in pairs)
    only_this = sum(b["found"] and not a["found"] for a, b in pairs)
    assert (got["reference"], got["pairs"]) == ("basic_motion", 8)
    assert (got["only_reference"], got["only_this"]) == (only_ref, only_this)
    p = binomtest(only_ref, only_ref + only_this).pvalue if only_ref + only_this else 1.0
    assert got["mcnemar_p"] == pytest.approx(p, rel=1e-9)

    def ttf(r: dict[str, object]) -> float:
        return float(r["time_to_find_s"]) if r["found"] else limit  # type: ignore[arg-type]

    x = np.array([ttf(b) for _, b in pairs])  # random minus basic motion
    y = np.array([ttf(a) for a, _ in pairs])
    idx = np.random.default_rng(boot["seed"]).integers(0, 8, size=(boot["n_boot"], 8))
    for key, stat in (("median_ttf_diff_s", np.median), ("mean_ttf_diff_s", np.mean)):
        d = np.array([stat(x[i]) - stat(y[i]) for i in idx])
        want = [stat(x) - stat(y), *np.quantile(d, [0.025, 0.975])]
        np.testing.assert_allclose(got[key], want, rtol=1e-12)
    md = (paired_run / "summary.md").read_text()
    assert "vs basic_motion: found by basic_motion only / by this only | McNemar p |" in md
    med = got["median_ttf_diff_s"]
    cells = (f"| {only_ref} / {only_this} | {got['mcnemar_p']:.2g} | {med[0]:+.0f} "
             f"({med[1]:+.0f} to {med[2]:+.0f}) |")  # fmt: skip
    assert cells in md
    assert "2000 resamples, seed 0" in md


def test_summary_tabulates_the_time_by_which_episodes_are_found(paired_run: Path) -> None:
    """The 25/50/75/90 % quantiles of the fraction of ALL episodes found, recomputed from
    episodes.jsonl (the ceil(p n / 100)-th shortest time to find; "not reached" beyond the
    success rate), in summary.json and summary.md."""
    summary = json.loads((paired_run / "summary.json").read_text())
    md = (paired_run / "summary.md").read_text()
    assert "| policy | rays | 25 % | 50 % | 75 % | 90 % |" in md
    recs = list(read_json_lines(paired_run / "episodes.jsonl"))
    for row in summary["rows"]:
        mine = [r for r in recs if r["policy"] == row["policy"]]
        times = sorted(r["time_to_find_s"] for r in mine if r["found"])
        want = {}
        for pct in (25, 50, 75, 90):
            k = math.ceil(pct * len(mine) / 100 - 1e-9)
            want[str(pct)] = times[k - 1] if k <= len(times) else None
        assert row["found_by_s"] == want
        cells = " | ".join("not reached" if t is None else f"{t:.0f}" for t in want.values())
        assert f"| {row['policy']} | {row['n_rays']} | {cells} |" in md


def test_found_by_curves_count_every_episode() -> None:
    """The time-to-find plot's curves: the fraction of ALL episodes found by t (misses in
    the denominator), from 0 at t = 0 to the success rate at the time limit."""
    from baselines.evaluation.plots import found_by_curves

    recs = [_record("a", 16, 0, 100.0, 0, 0.0), _record("a", 16, 1, None, 0, 0.0),
            _record("a", 16, 2, 300.0, 0, 0.0), _record("a", 16, 3, None, 0, 0.0),
            _record("b", 16, 0, 50.0, 0, 0.0)]  # fmt: skip
    curves = found_by_curves(recs, 1800.0)
    x, y = curves["a (16 rays)"]
    np.testing.assert_array_equal(x, [0.0, 100.0, 300.0, 1800.0])
    np.testing.assert_array_equal(y, [0.0, 0.25, 0.5, 0.5])
    np.testing.assert_array_equal(curves["b (16 rays)"][1], [0.0, 1.0, 1.0])
