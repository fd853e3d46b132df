"""Lost-person cases against the predicted curves (baselines.studies.cases): the loader, the level
of a find (against the closed form on flat terrain), the calibration of cases drawn from the model
itself (Monte Carlo), the tables and the CLI."""

from __future__ import annotations

import json
import math
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from baselines.studies.cases import (
    CHECKED_LEVELS,
    LEVEL_GRID,
    Case,
    calibration,
    calibration_table,
    find_level,
    load_cases,
    main,
    summary_table,
    synthetic_cases,
    tangent_plane_m,
    write_cases,
)
from wisar_env.lost_person import CHILD_1_6, PROFILES
from wisar_env.scenarios import FIG5_DIRECTION
from wisar_env.terrain import HeightMap

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "docs" / "data" / "synthetic_cases.csv"


def _grid_ceiling(u: float) -> float:
    """The smallest grid level >= u (the level a find of exact level u gets)."""
    grid = np.asarray(LEVEL_GRID)
    i = int(np.searchsorted(grid, u - 1e-12))
    return float(grid[i]) if i < grid.size else math.inf


def test_flat_levels_are_the_speed_cdf_of_distance_over_time() -> None:
    """No slope, no likely direction: the p curve is the circle of radius V_p t, so a find at
    d after t hours has level F(d / t) (rounded up to the grid); 64 rays follow the circle
    closely enough that at most 2 % of the finds land one grid step off."""
    cases = synthetic_cases(150, np.random.default_rng(3))
    levels = calibration(cases)
    pdf = CHILD_1_6.speed_pdf
    want = [_grid_ceiling(float(pdf.cdf(c.distance_m / (3600.0 * c.elapsed_h)))) for c in cases]
    off = [(a, b) for a, b in zip(levels, want, strict=True) if a != b]
    assert len(off) <= 3
    assert all(abs(a - b) <= 0.025 + 1e-9 for a, b in off)


@pytest.mark.parametrize(
    ("profile", "n"),
    [(CHILD_1_6, 400), (replace(CHILD_1_6, name="east", direction=FIG5_DIRECTION), 200)],
)
def test_cases_drawn_from_the_model_fall_inside_the_p_curve_p_of_the_time(profile, n) -> None:  # type: ignore[no-untyped-def]
    """Monte Carlo: finds drawn from the model itself (speed from its PDF, uniform heading,
    Eq. (8)'s scaling for the likely direction) fall inside the p curve with probability p;
    the observed fraction is within 4 standard errors sqrt(p (1 - p) / n) (at most 0.1 for
    n = 400, 0.14 for n = 200) of p, and no find lies beyond the 100 % curve."""
    cases = synthetic_cases(n, np.random.default_rng(17), profile)
    levels = np.asarray(calibration(cases, profiles={profile.name: profile}))
    for p in CHECKED_LEVELS:
        se = math.sqrt(p * (1 - p) / n)
        assert abs(np.mean(levels <= p) - p) < 4 * se, p
    assert np.isfinite(levels).all()


def test_a_find_beyond_the_outer_curve_and_the_tables() -> None:
    far = Case("far", "child_1_6", (0.0, 0.0), (5000.0, 0.0), 1.0)  # 0.28 m/s x 1 h = 1008 m
    near = Case("near", "child_1_6", (100.0, 50.0), (100.0, 50.5), 2.0)
    levels = calibration([far, near])
    assert levels == [math.inf, 0.025]
    table = calibration_table([far, near], levels).splitlines()
    assert table[2] == "| far | child_1_6 | 1 | 5000 | beyond 100 % | no | no | no | no |"
    assert table[3] == "| near | child_1_6 | 2 | 0 | 2 % | yes | yes | yes | yes |"
    summary = summary_table(levels).splitlines()
    assert summary[2] == "| 25 % | 25 % | 1 of 2 | 50.0 % (9–91) |"
    assert summary[-1] == "| beyond 100 % | 0 % | 1 of 2 | 50.0 % |"


def test_an_explicit_flat_heightmap_gives_the_same_levels() -> None:
    drawn = synthetic_cases(12, np.random.default_rng(5), elapsed_h=(0.5, 2.0))
    cases = [replace(c, lkp_m=(200.0, -100.0), find_m=(c.find_m[0] + 200.0, c.find_m[1] - 100.0))
             for c in drawn]  # fmt: skip
    hm = HeightMap.flat((129, 129), 40.0)  # 5.1 km square about (0, 0)
    assert calibration(cases, hm) == calibration(cases)
    with pytest.raises(ValueError, match="off the height map"):
        calibration([replace(cases[0], lkp_m=(9000.0, 0.0))], hm)
    with pytest.raises(ValueError, match="x/y cases in its frame"):
        calibration([replace(cases[0], projected=True)], hm)


def test_a_slope_changes_the_level() -> None:
    """Uphill the curves are nearer (Eq. (6)), so the same find gets a higher level."""
    case = Case("c", "child_1_6", (0.0, 0.0), (600.0, 0.0), 1.0)
    hill = HeightMap.plane((0.15, 0.0), (129, 129), 40.0)
    assert find_level(case, CHILD_1_6, hill) > find_level(case, CHILD_1_6) + 0.05


def test_tangent_plane_projection() -> None:
    east, north = tangent_plane_m(45.0, 10.0, 45.01, 10.0)
    assert east == 0.0 and north == pytest.approx(1111.95, abs=0.01)  # 0.01 deg of meridian
    east, north = tangent_plane_m(60.0, 179.99, 60.0, -179.99)  # across the antimeridian
    assert north == 0.0 and east == pytest.approx(0.02 * 111195.08 * 0.5, rel=1e-6)


def test_loader_reads_csv_and_json_in_both_forms(tmp_path: Path) -> None:
    cases = synthetic_cases(3, np.random.default_rng(1))
    write_cases(cases, tmp_path / "c.csv")
    back = load_cases(tmp_path / "c.csv")
    assert [c.case_id for c in back] == [c.case_id for c in cases]
    for a, b in zip(back, cases, strict=True):
        assert a.elapsed_h == b.elapsed_h and a.distance_m == pytest.approx(b.distance_m, abs=0.1)
    rows = [
        {"category": "child_1_6", "elapsed_h": 2, "lkp_lat": 45.0, "lkp_lon": 10.0,
         "find_lat": 45.005, "find_lon": 10.0},
        {"id": "xy", "category": "child_1_6", "elapsed_h": "1.5", "lkp_x_m": 1, "lkp_y_m": 2,
         "find_x_m": 4, "find_y_m": 6},
    ]  # fmt: skip
    (tmp_path / "a.json").write_text(json.dumps(rows))
    (tmp_path / "b.json").write_text(json.dumps({"cases": rows}))
    for name in ("a.json", "b.json"):
        ll, xy = load_cases(tmp_path / name)
        assert ll.case_id == "1" and ll.projected and ll.lkp_m == (0.0, 0.0)
        assert ll.distance_m == pytest.approx(555.97, abs=0.01)
        assert (xy.case_id, xy.projected, xy.distance_m, xy.elapsed_h) == ("xy", False, 5.0, 1.5)


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ({"category": "astronaut"}, "category='astronaut' is invalid: must be one of "
         + re.escape(str(tuple(PROFILES)))),
        ({"elapsed_h": "soon"}, "elapsed_h='soon' is invalid: must be a number"),
        ({"elapsed_h": 0}, r"elapsed_h=0.0 is invalid: must be in \(0, 8760\]"),
        ({"elapsed_h": "nan"}, "elapsed_h='nan' is invalid: must be finite"),
        ({"find_x_m": ""}, "give either lkp_x_m"),
        ({"lkp_x_m": None, "lkp_lat": 91, "lkp_lon": 0, "find_lat": 0, "find_lon": 0},
         r"lkp_lat=91.0 is invalid: must be in \[-90, 90\]"),
    ],
)  # fmt: skip
def test_loader_names_the_case_and_field(tmp_path: Path, row: dict, match: str) -> None:  # type: ignore[type-arg]
    good = {"category": "child_1_6", "elapsed_h": 1, "lkp_x_m": 0, "lkp_y_m": 0,
            "find_x_m": 1, "find_y_m": 1}  # fmt: skip
    path = tmp_path / "c.json"
    path.write_text(json.dumps([good, {**good, **row}]))
    with pytest.raises(ValueError, match=f"c.json case 2: {match}"):
        load_cases(path)


def test_loader_refuses_empty_and_malformed_files(tmp_path: Path) -> None:
    for name, text, match in (("e.csv", "id,category\n", "no case"),
                              ("l.json", '{"rows": []}', "list of case objects"),
                              ("n.json", "[1, 2]", "list of case objects")):  # fmt: skip
        (tmp_path / name).write_text(text)
        with pytest.raises(ValueError, match=match):
            load_cases(tmp_path / name)


def test_cli_prints_the_tables_and_fails_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_cases(synthetic_cases(4, np.random.default_rng(2)), tmp_path / "c.csv")
    assert main([str(tmp_path / "c.csv")]) == 0
    out = capsys.readouterr().out
    assert "| synthetic-1 | child_1_6 |" in out and "| 95 % | 95 % |" in out
    assert main([str(tmp_path / "c.csv"), "--summary-only", "--rays", "32"]) == 0
    assert "synthetic-1" not in capsys.readouterr().out
    np.save(tmp_path / "flat.npy", np.zeros((64, 64)))
    assert main([str(tmp_path / "c.csv"), "--heightmap", str(tmp_path / "flat.npy"),
                 "--cell-size-m", "100", "--summary-only"]) == 0  # fmt: skip
    assert main([str(tmp_path / "missing.csv")]) == 1
    assert "baselines.studies.cases:" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "lost-person" in capsys.readouterr().out.lower()


def test_the_shipped_synthetic_file_and_its_published_summary() -> None:
    """docs/data/synthetic_cases.csv is synthetic (drawn by synthetic_cases, seed 2026) and
    docs/results.md shows its summary as this code computes it."""
    cases = load_cases(SHIPPED)
    assert all(c.case_id.startswith("synthetic-") for c in cases) and len(cases) == 60
    again = synthetic_cases(60, np.random.default_rng(2026))
    assert [round(c.find_m[0], 1) for c in again] == [c.find_m[0] for c in cases]
    table = summary_table(calibration(cases))
    assert table in (ROOT / "docs" / "results.md").read_text(encoding="utf-8")
