"""The evaluator: episode grid, Wilson intervals, JSON schema, worker-count invariance."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

import wisar_env
from baselines import make_policy
from baselines.evaluate import (
    EpisodeSpec,
    episode_grid,
    evaluate,
    main,
    run_episode,
    summarise,
    wilson_interval,
)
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


@pytest.mark.parametrize(("k", "n"), [(0, 10), (5, 10), (10, 10), (45, 100), (499, 500)])
def test_wilson_interval_closed_form(k: int, n: int) -> None:
    """Wilson's interval is the set of p with |k/n - p| <= z sqrt(p (1 - p) / n): the roots of
    (1 + z^2/n) p^2 - (2 k/n + z^2/n) p + (k/n)^2 = 0, z = 1.959964 (95 %)."""
    z, ph = 1.959964, k / n
    roots = np.sort(np.roots([1 + z * z / n, -(2 * ph + z * z / n), ph * ph]).real)
    np.testing.assert_allclose(wilson_interval(k, n), roots, atol=1e-9)
    assert wilson_interval(0, 10)[1] == pytest.approx(0.2775, abs=1e-4)  # textbook value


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


def test_wilson_interval_matches_the_closed_form() -> None:
    """Wilson (1927) score interval for 45 of 50 at 95 %, computed by hand: 0.7864-0.9565."""
    lo, hi = wilson_interval(45, 50)
    assert lo == pytest.approx(0.7864, abs=1e-4)
    assert hi == pytest.approx(0.9565, abs=1e-4)
