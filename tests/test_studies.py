"""The paper studies' machinery (baselines.studies) on tiny grids: conditions, the same
stratified episodes for every condition, tables with Wilson intervals, figures, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from baselines.studies import (
    HEAD_STARTS_S,
    RAYS,
    TEAMS,
    Condition,
    main,
    rays_conditions,
    rays_table,
    run_study,
    vb_conditions,
    vb_table,
)


def test_conditions_cover_the_study_grids() -> None:
    vb = vb_conditions()
    assert len(vb) == len(HEAD_STARTS_S) * len(TEAMS) * 5
    cells = {(c.labels["head_start_s"], c.labels["n_robots"]) for c in vb}
    assert len(cells) == len(HEAD_STARTS_S) * len(TEAMS)
    assert {c.policy for c in vb} == {
        "basic_motion", "basic_motion_no_shelters", "nonprobabilistic",
        "nonprobabilistic_no_shelters", "random",
    }  # fmt: skip
    for c in vb:
        assert c.overrides["head_start_s"] == c.labels["head_start_s"]
        assert c.overrides["n_robots"] == c.labels["n_robots"]
        assert c.labels["shelter_trips"] == (c.policy in ("basic_motion", "nonprobabilistic"))
    rays = rays_conditions()
    assert [c.overrides["n_rays"] for c in rays[: len(RAYS)]] == list(RAYS)
    assert {c.scenario for c in rays} == {"paper_example", "likely_direction", "rugged"}


def test_every_condition_meets_the_same_people() -> None:
    conds = [
        Condition("random", "tiny", {}, {"scenario": "tiny", "n_rays": 8}),
        Condition("basic_motion", "tiny", {"n_rays": 4}, {"scenario": "tiny", "n_rays": 4}),
    ]
    recs = run_study(conds, episodes=3, workers=1, progress=False)
    people = [
        [(e["seed"], e["target_speed_mps"], e["target_heading_rad"]) for e in r["episodes"]]
        for r in recs
    ]
    assert people[0] == people[1] and len(people[0]) == 3
    for r in recs:
        found = sum(e["found"] for e in r["episodes"])
        assert r["summary"]["found"] == found
        lo, hi = r["summary"]["ci95"]
        assert lo <= found / 3 <= hi
    table = rays_table(recs)
    assert table.count("\n") == 3 and "| tiny |" in table


def test_vb_table_has_a_row_per_cell() -> None:
    summary = {"success_rate": 0.5, "ci95": [0.2, 0.8], "median_time_to_find_s": 100.0}
    recs = [
        {"condition": {"policy": p, "labels": {"head_start_s": h, "n_robots": 6}},
         "summary": summary}
        for h in (900.0, 1800.0)
        for p in ("basic_motion", "random")
    ]  # fmt: skip
    lines = vb_table(recs).splitlines()
    assert len(lines) == 4
    assert lines[2].startswith("| 900 | 6 | 50.0 % (20–80) | 100 |")
    assert "— | —" in lines[2]  # conditions not run are marked


def test_cli_refuses_to_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "s"
    out.mkdir()
    (out / "study.json").write_text(json.dumps({"records": []}))
    with pytest.raises(SystemExit) as exc:
        main(["rays", "--out", str(out), "--episodes", "1"])
    assert exc.value.code == 2
    assert json.loads((out / "study.json").read_text()) == {"records": []}
