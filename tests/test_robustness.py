"""The robustness study (baselines.studies.robustness) on the tiny scenario: layouts, the same
episodes for every policy, tables recomputed from the streamed records, resume and refusal, the
CLI."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines.evaluation.episodes import EpisodeSpec
from baselines.evaluation.io import read_json_lines
from baselines.evaluation.report import summarise_groups
from baselines.evaluation.stats import mcnemar_exact
from baselines.studies.robustness import (
    LAYOUTS,
    WORLDS,
    cell_tasks,
    curves_table,
    main,
    run_group,
    scatter_layout,
    start_distances,
    start_table,
    study_config,
)
from wisar_env import make_config

TINY = make_config("tiny")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), config=st.sampled_from([TINY, make_config("flat")]))
def test_scatter_layout_places_items_apart_in_their_ring(seed: int, config) -> None:
    lay = scatter_layout(seed, config)
    xmin, xmax, ymin, ymax = config.terrain.extent_m
    h = 0.5 * min(xmax - xmin, ymax - ymin)
    c, r, s = (np.array(v) for v in (lay.obstacle_centers_m, lay.obstacle_radii_m, lay.shelters_m))
    assert c.shape == (8, 2) and s.shape == (4, 2)
    assert lay.obstacle_known == (True,) * 4 + (False,) * 4
    for p in (*c, *s):
        assert 0.08 * h <= np.hypot(*(p - config.lkp)) <= 0.53 * h
    assert np.all((r >= 0.013 * h) & (r <= 0.033 * h))
    for i, j in itertools.combinations(range(8), 2):
        assert np.hypot(*(c[i] - c[j])) > r[i] + r[j] + 0.01 * h
    for p in s:
        assert np.all(np.hypot(*(p - c).T) > r + 0.01 * h)
    assert config.replace(layout=lay).layout == lay  # the config accepts it


def test_scatter_layout_is_seeded_and_fails_cleanly_when_crowded() -> None:
    assert scatter_layout(1, TINY) == scatter_layout(1, TINY) != scatter_layout(2, TINY)
    with pytest.raises(ValueError, match="cannot place"):
        scatter_layout(0, TINY, n_obstacles=400)


def test_study_config_sets_world_layout_and_terrain() -> None:
    cfg = study_config(TINY, "predictor", "scatter_2", 7)
    assert cfg.terrain.terrain_seed == 7 and cfg.layout == scatter_layout(2, TINY)
    assert study_config(TINY, "predictor", "paper", 3) == TINY
    with pytest.raises(ValueError, match="layout='moon' is invalid"):
        study_config(TINY, "predictor", "moon", 3)
    for name, world in WORLDS.items():  # every world is a valid config of the fields it names
        cfg = study_config(TINY, name, "paper", 3)
        for field, value in world.overrides:
            sub = next(s for s in ("target", "robots") if hasattr(getattr(cfg, s), field))
            got = getattr(getattr(cfg, sub), field)
            assert getattr(got, "name", got) == value


def test_every_policy_meets_the_same_episodes_and_layouts_their_own_seeds() -> None:
    groups = cell_tasks(TINY, ["basic_motion", "random"], ["predictor"], LAYOUTS, [3, 4], 20)
    assert len(groups) == 2 * len(LAYOUTS) * 2
    by_cell: dict[tuple[str, str, int], set[tuple[object, ...]]] = {}
    for g in groups:
        by_cell.setdefault((g.world, g.layout, g.terrain), set()).add(g.specs)
    assert all(len(v) == 1 for v in by_cell.values())  # one episode set per cell
    seeds = {lay: {s.seed for g in groups if g.layout == lay for s in g.specs} for lay in LAYOUTS}
    assert all(len(v) == 20 for v in seeds.values())
    assert not seeds["paper"] & seeds["scatter_1"] and not seeds["scatter_1"] & seeds["scatter_2"]


def test_a_group_records_its_cell() -> None:
    group = cell_tasks(TINY, ["basic_motion"], ["predictor"], ["scatter_1"], [5], 3)[0]
    recs = run_group(TINY, group)
    assert [r["index"] for r in recs] == [s.index for s in group.specs]
    assert {(r["world"], r["layout"], r["terrain"], r["policy"]) for r in recs} == {
        ("predictor", "scatter_1", 5, "basic_motion")
    }
    cfg = study_config(TINY, "predictor", "scatter_1", 5)
    assert [r["start_distance_m"] for r in recs] == list(start_distances(cfg, group.specs))
    assert run_group(TINY, group) == recs  # seeded


def _tiny_run(out: Path, *extra: str) -> int:  # 12 episodes: terrain 3 gets 10, terrain 4 two
    return main(["--scenario", "tiny", "--worlds", "predictor", "--episodes", "12",
                 "--terrains", "3", "4", "--learned", "none", "--workers", "1", "--no-progress",
                 "--out", str(out), *extra])  # fmt: skip


def test_cli_tables_recompute_from_the_records_and_runs_are_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rob"
    assert _tiny_run(out) == 0
    recs = list(read_json_lines(out / "episodes.jsonl"))
    assert len(recs) == 3 * len(LAYOUTS) * 12
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"] == json.loads(json.dumps(summarise_groups(recs, "world", 1800.0)))
    # the curves table: basic motion minus circles, recomputed by hand from the pairs
    key = lambda r: (r["layout"], r["index"], r["seed"])  # noqa: E731
    bm = {key(r): r["found"] for r in recs if r["policy"] == "basic_motion"}
    npb = {key(r): r["found"] for r in recs if r["policy"] == "nonprobabilistic"}
    only_bm = sum(bm[k] and not npb[k] for k in bm)
    only_np = sum(npb[k] and not bm[k] for k in bm)
    row = curves_table(recs).splitlines()[2]
    assert f"| {100 * (only_bm - only_np) / len(bm):+.1f} | {only_bm} / {only_np} |" in row
    assert f"{mcnemar_exact(only_bm, only_np):.2g}" in row
    md = (out / "robustness.md").read_text()
    assert md.startswith("# Robustness") and "python -m baselines.studies.robustness" in md
    assert (out / "robustness.png").read_bytes()[:4] == b"\x89PNG"
    # an existing run is neither overwritten nor resumed under another plan
    lines = (out / "episodes.jsonl").read_text()
    with pytest.raises(SystemExit):
        _tiny_run(out)
    assert "--resume" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["--scenario", "tiny", "--episodes", "5", "--learned", "none", "--resume",
              "--out", str(out)])  # fmt: skip
    assert "another run's plan" in capsys.readouterr().err
    assert _tiny_run(out, "--resume") == 0  # nothing left to run: the same records
    assert (out / "episodes.jsonl").read_text() == lines
    assert _tiny_run(out, "--overwrite") == 0
    assert sorted((out / "episodes.jsonl").read_text().splitlines()) == sorted(lines.splitlines())


def test_cli_rejects_bad_counts(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        main(["--episodes", "0", "--out", str(tmp_path)])
    assert "--episodes and --workers must be >= 1" in capsys.readouterr().err


def test_the_learned_team_sets_the_shared_env() -> None:
    from baselines.studies.robustness import LEARNED, _base

    base = _base("paper_example", LEARNED)
    assert base.observation.n_obs_teammates == 5 and base.robots.n_robots == 19
    assert base.prediction == make_config("paper_example").prediction


def test_start_distance_is_speed_times_head_start_for_a_straight_walker() -> None:
    """On flat, empty ground without perturbations the person is ``v T_hs`` from the LKP when
    the search starts (closed form)."""
    cfg = make_config("flat", speed_jitter_3sigma=0.0, heading_jitter_3sigma_rad=0.0,
                      n_robots=2)  # fmt: skip
    specs = [EpisodeSpec(i, 40 + i, v, h) for i, (v, h) in enumerate([(0.1, 0.3), (0.2, 2.0)])]
    got = start_distances(cfg, specs)
    np.testing.assert_allclose(got, [0.1 * 1800.0, 0.2 * 1800.0], rtol=1e-12)


def test_start_table_reads_each_episode_once() -> None:
    last = {"basic_motion": 40.0, "random": 1e6}  # the second policy's records are not read
    recs = [{"world": "predictor", "policy": p, "start_distance_m": d}
            for p in last for d in (10.0, 20.0, 30.0, last[p])]  # fmt: skip
    row = start_table(recs).splitlines()[2]
    assert row == f"| predictor | 25 | {np.quantile([10, 20, 30, 40], 0.9):.0f} |"


def test_each_terrain_meets_every_speed_decile() -> None:
    from baselines.evaluation.episodes import grid_on_terrains

    by = grid_on_terrains(make_config("paper_example"), list(range(300, 310)), 200, balanced=True)
    assert sorted(by) == list(range(300, 310))
    for specs in by.values():
        assert len(specs) == 20 and {s.index // 50 for s in specs} == set(range(10))
    plain = grid_on_terrains(make_config("paper_example"), list(range(300, 310)), 200)
    assert any(len({s.index // 50 for s in v}) < 10 for v in plain.values())  # why balanced


def test_a_layout_keeps_its_seeds_whatever_else_runs() -> None:
    alone = cell_tasks(TINY, ["random"], ["predictor"], ["scatter_2"], [3], 5)
    among = cell_tasks(TINY, ["random"], ["predictor"], LAYOUTS, [3], 5)
    assert alone[0].specs == next(g for g in among if g.layout == "scatter_2").specs


def test_resume_reruns_a_group_left_short(tmp_path: Path) -> None:
    out = tmp_path / "rob"
    assert _tiny_run(out) == 0
    path = out / "episodes.jsonl"
    whole = path.read_text().splitlines()
    path.write_text("\n".join(whole[:-2]) + "\n")  # killed two episodes before the end
    assert _tiny_run(out, "--resume") == 0
    again = path.read_text().splitlines()
    assert len(again) == len(whole) and sorted(again) == sorted(whole)


def test_worker_processes_give_the_same_records(tmp_path: Path) -> None:
    assert _tiny_run(tmp_path / "one") == 0
    assert _tiny_run(tmp_path / "two", "--workers", "2") == 0
    one, two = ((tmp_path / d / "episodes.jsonl").read_text() for d in ("one", "two"))
    assert one == two  # groups stream in order whatever finishes first
