"""The paper studies' machinery (baselines.studies.paper) on tiny grids: conditions, the same
stratified episodes for every condition, tables with Wilson intervals, figures, CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from baselines.evaluation.stats import mcnemar_exact
from baselines.studies.paper import (
    HEAD_STARTS_S,
    HYPOTHESES,
    RAYS,
    TEAMS,
    Condition,
    hypotheses_conditions,
    hypotheses_table,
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


def test_hypotheses_cover_table_ii_and_pair_cells_on_the_same_episodes() -> None:
    conds = hypotheses_conditions()
    assert len(conds) == len(HYPOTHESES) * len(RAYS)
    assert {c.scenario for c in conds} == {"paper_example"}
    no_sh = [c for c in conds if c.labels["hypothesis"] == "no shelters"]
    assert all(c.policy == "basic_motion_no_shelters" and c.overrides["shelter_after_s"] is None
               for c in no_sh)  # fmt: skip
    jit = [c for c in conds if "jitter" in c.labels["hypothesis"]]
    assert jit and all(c.overrides["ray_speed_jitter_3sigma"] == 1.0 for c in jit)
    assert [c.overrides["n_rays"] for c in conds[: len(RAYS)]] == list(RAYS)
    tiny = [
        Condition(c.policy, "tiny", {**c.overrides, "n_rays": r}, {**c.labels, "n_rays": r})
        for c in hypotheses_conditions("tiny")
        if c.labels["n_rays"] == 3 and c.labels["hypothesis"] in ("plain", "ray jitter 1.0")
        for r in (3, 8)
    ]
    recs = run_study(tiny, episodes=4, workers=1, progress=False)
    lines = hypotheses_table(recs).splitlines()
    assert len(lines) == 2 + 4
    found = {(r["condition"]["labels"]["hypothesis"], r["condition"]["labels"]["n_rays"]):
             [e["found"] for e in r["episodes"]] for r in recs}  # fmt: skip
    a, b = found[("ray jitter 1.0", 3)], found[("plain", 3)]
    only_a = sum(x and not y for x, y in zip(a, b, strict=True))
    only_b = sum(y and not x for x, y in zip(a, b, strict=True))
    row = next(ln for ln in lines if ln.startswith("| ray jitter 1.0 | 3 |"))
    assert row.endswith(f"| {only_a} / {only_b}, p = {mcnemar_exact(only_a, only_b):.2g} |")
    assert lines[2].startswith("| plain | 3 |") and lines[2].endswith("| — |")
    assert "| plain | 8 |" in lines[3] and lines[3].endswith("| — | — |")
    with pytest.raises(ValueError, match="same episodes"):
        short = [dict(r, episodes=r["episodes"][:2]) if i == 1 else r for i, r in enumerate(recs)]
        hypotheses_table(short)


def test_hypotheses_and_vb_cli_write_table_and_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from baselines.studies import paper as studies

    tiny = [Condition("basic_motion", "tiny", {"n_rays": r, "ray_speed_jitter_3sigma": 0.5},
                      {"hypothesis": "j", "n_rays": r}) for r in (3, 4)]  # fmt: skip
    vb = [Condition("random", "tiny", {"head_start_s": 600.0, "n_robots": 19},
                    {"head_start_s": 600.0, "n_robots": 19, "shelter_trips": False})]  # fmt: skip
    monkeypatch.setattr(studies, "hypotheses_conditions", lambda scenario="paper_example": tiny)
    monkeypatch.setattr(studies, "vb_conditions", lambda n_rays=40: vb)
    out = tmp_path / "h"
    args = ["--episodes", "2", "--workers", "1", "--out", str(out), "--no-progress"]
    assert main(["table2-hypotheses", *args]) == 0
    assert "| j | 3 |" in (out / "study.md").read_text()
    assert (out / "study.png").stat().st_size > 0
    assert main(["table2-hypotheses", "--replot", "--out", str(out)]) == 0
    assert main(["vb", *args, "--overwrite"]) == 0
    assert "| 600 | 19 |" in (out / "study.md").read_text()
