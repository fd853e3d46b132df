"""Real lost-person cases: the incident loader and its faults, MapScore and the log-likelihood
(closed forms, Monte Carlo), the distance laws against the built curves, the leave-one-out fits,
the dry-domain profiles, the bounded lognormal speed PDF, the page's tables and the CLIs."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wisar_env
from baselines.studies import case_maps, real_cases
from baselines.studies.case_maps import (
    MODELS,
    ContinuousLaw,
    RingLaw,
    UniformDisc,
    leave_one_out,
    profile_scale_m,
)
from baselines.studies.cases import LEVEL_GRID, Case, find_level, read_any
from baselines.studies.cases import main as cases_main
from baselines.studies.isrid_cases import (
    ARIZONA,
    CATEGORY_PROFILES,
    fault_table,
    read_incidents,
    scored,
)
from baselines.studies.mapscore import FLOOR, ScoreGrid, log_likelihood, mapscore
from wisar_env.lost_person import (
    CHILD_7_12_DRY,
    DEMENTIA_DRY,
    HIKER_DRY,
    ISRID_RINGS,
    PROFILES,
    BoundedLognormalSpeedPDF,
)

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "real_cases.md"
HEADER = "case,ipp_lat,ipp_lon,find_lat,find_lon,watershed,category,eco_region,terrain,distance_km"


@pytest.fixture(scope="module")
def incidents():
    return read_incidents()


@pytest.fixture(scope="module")
def cases(incidents):
    return scored(incidents)


# --- the incident file and its faults ---------------------------------------------------------


def test_the_shipped_file_keeps_every_row_and_names_its_faults(incidents):
    assert len(incidents) == 70
    kinds = ("duplicate", "zero distance", "implausible distance", "no category")
    faulty = {f: sorted(i.case_id for i in incidents if f in i.faults) for f in kinds}
    assert faulty == {
        "duplicate": ["Arizona66"],  # Arizona65's coordinates, as a "Youth"
        "zero distance": ["Arizona112", "Arizona33", "Arizona94"],
        "implausible distance": ["Arizona103", "Arizona131", "Arizona67"],
        "no category": ["Arizona131"],
    }
    by = {}
    for c in scored(incidents):
        by[c.profile] = by.get(c.profile, 0) + 1
    assert by == {"hiker": 37, "dementia": 4, "child_7_12": 4}
    assert all(i.domain == "dry" for i in incidents)
    assert {i.terrain for i in incidents} == {"flat", "mountainous"}


def test_the_source_distances_are_not_the_coordinates_distances(incidents):
    """The distance_km column disagrees with the coordinates in 67 of 70 rows: always shorter,
    by a ratio near that of a mile to a kilometre but not constant (docs/real_cases.md)."""
    ratios = [i.source_distance_m / i.distance_m for i in incidents if i.distance_m > 1]
    mismatched = [i for i in incidents if "distance mismatch" in i.faults]
    assert len(mismatched) == 67
    assert max(ratios) < 0.77 and min(ratios) > 0.26
    assert 0.6 < float(np.median(ratios)) < 0.7


def test_a_file_with_each_fault_names_it(tmp_path):
    rows = [
        "a,31.0,-111.0,31.01,-111.0,0,Hiker,Dry,Flat,0.69",  # 1112 m (source in miles-ish)
        "b,31.0,-111.0,31.01,-111.0,0,Hunter,Dry,Flat,1.112",  # duplicate of a
        "c,31.0,-111.0,31.0,-111.0,0,Hiker,Dry,Flat,0",  # zero distance
        "d,31.0,-111.0,32.0,-111.0,0,Hiker,Dry,Mountainous,111.2",  # implausible
        "e,31.0,-111.0,31.02,-111.0,,,Dry,Flat,2.224",  # no category
        "f,91.0,-111.0,31.0,-111.0,0,Hiker,Dry,Flat,1",  # bad coordinates
        "g,31.0,-111.0,31.5,-111.0,0,Aircraft,Dry,Flat,55.6",  # far, but not on foot
        "h,31.0,-111.0,31.0,-110.99,2,Dementia,Dry,Flat,0.953",  # clean
    ]
    path = tmp_path / "inc.csv"
    path.write_text(HEADER + "\n" + "\n".join(rows) + "\n")
    got = {i.case_id: i.faults for i in read_incidents(path)}
    assert got == {
        "a": ("distance mismatch",), "b": ("duplicate",), "c": ("zero distance",),
        "d": ("implausible distance",), "e": ("no category",), "f": ("bad coordinates",),
        "g": (), "h": (),
    }  # fmt: skip
    keep = scored(read_incidents(path))
    assert [i.case_id for i in keep] == ["a", "h"]
    assert keep[1].watershed == 2 and keep[1].profile == "dementia"
    table = fault_table(read_incidents(path))
    assert "| duplicate | 1 |" in table and "| scored | 2 | dementia: 1, hiker: 1 |" in table
    assert "| not on foot | 1 |" in table


def test_a_blank_category_is_a_fault_even_with_spaces(tmp_path):
    path = tmp_path / "inc.csv"
    path.write_text(HEADER + "\na,31.0,-111.0,31.01,-111.0,0,  ,Dry,Flat,0.69\n")
    assert "no category" in read_incidents(path)[0].faults


def test_a_case_file_find_at_the_lkp_is_a_fault_not_a_nan(tmp_path, capsys):
    path = tmp_path / "cases.csv"
    path.write_text("id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m\n"
                    "a,hiker,2,0,0,0,0\nb,hiker,2,0,0,500,0\nc,hiker,3,0,0,0,900\n"
                    "d,hiker,1,0,0,-700,0\n")  # fmt: skip
    got = read_any(path)
    assert got[0].faults == ("zero distance",) and [i.case_id for i in scored(got)] == list("bcd")
    assert cases_main(["score", str(path), "--model", "lognormal-refit"]) == 0
    assert "| lognormal-refit | 3 (3 on the square) |" in capsys.readouterr().out


def test_the_score_command_says_when_no_find_is_on_the_square(tmp_path, capsys):
    path = tmp_path / "cases.csv"
    path.write_text("id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m\n"
                    "a,hiker,20,0,0,20000,0\n")  # fmt: skip
    assert cases_main(["score", str(path), "--model", "rings"]) == 1
    assert "off the 25 km square" in capsys.readouterr().err


def test_a_kernel_law_of_identical_distances_is_finite():
    law = case_maps._kde_law(np.full(50, 300.0))
    assert np.all(np.isfinite(law.cdf(np.array([10.0, 300.0, 1e4]))))


def test_a_file_without_a_needed_column_is_refused(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("case,ipp_lat,ipp_lon,find_lat\nA,1,2,3\n")
    with pytest.raises(ValueError, match="find_lon, category are missing"):
        read_incidents(path)
    empty = tmp_path / "e.csv"
    empty.write_text(HEADER + "\n")
    with pytest.raises(ValueError, match="no incident"):
        read_incidents(empty)


def test_every_mapped_category_has_rings():
    assert set(CATEGORY_PROFILES.values()) <= set(ISRID_RINGS)
    with pytest.raises(ValueError, match="profile='child_1_6' is invalid here"):
        profile_scale_m("child_1_6")


# --- MapScore and the log-likelihood ----------------------------------------------------------


def _brute_rings(grid: ScoreGrid):
    half = grid.n_side // 2
    i, j = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1))
    k, n = np.unique((i * i + j * j).ravel(), return_counts=True)
    return np.sqrt(k) * grid.cell_m, n


def test_the_grid_classes_are_the_cells_by_distance():
    grid = ScoreGrid(half_m=500.0, cell_m=50.0)
    r, n = _brute_rings(grid)
    np.testing.assert_allclose(grid.radii_m, r)
    np.testing.assert_array_equal(grid.counts, n)
    assert grid.counts.sum() == grid.n_cells == 21**2
    assert grid.cell_of((0.0, 0.0)) == 0
    assert grid.radii_m[grid.cell_of((120.0, -60.0))] == pytest.approx(math.hypot(100, 50))
    assert grid.cell_of((526.0, 0.0)) is None
    for bad in ({"cell_m": 0.0}, {"half_m": 1.0, "cell_m": 5.0}, {"half_m": 1e5, "cell_m": 1.0}):
        with pytest.raises(ValueError, match=r"is invalid|at most 5001"):
            ScoreGrid(**bad)


def test_a_flat_map_scores_zero_and_a_peak_at_the_find_scores_near_one():
    grid = ScoreGrid(half_m=1000.0, cell_m=10.0)
    flat = np.ones(grid.radii_m.size)
    assert mapscore(flat, grid.counts, 17) == 0.0
    peak = np.zeros(grid.radii_m.size)
    peak[0] = 1.0  # the find at the IPP, the map's only mass there
    assert mapscore(peak, grid.counts, 0) == pytest.approx(1.0 - 1.0 / grid.n_cells)
    # the worst map: the find where the map is least likely, alone
    assert mapscore(1.0 - peak, grid.counts, 0) == pytest.approx(-1.0 + 1.0 / grid.n_cells)


def test_a_random_map_scores_zero_in_expectation():
    """Maps of independent uniform cell values: MapScore's mean over 2000 maps is 0 within
    3 standard errors (its sd is 1/sqrt(3) for a continuous rank)."""
    rng = np.random.default_rng(7)
    counts = np.ones(400, dtype=np.int64)  # 400 cells of their own
    scores = [mapscore(rng.random(400), counts, int(rng.integers(400))) for _ in range(2000)]
    assert abs(np.mean(scores)) < 3 * np.std(scores) / math.sqrt(2000)
    assert np.std(scores) == pytest.approx(1 / math.sqrt(3), rel=0.05)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.0, 900.0), st.floats(0.0, 2 * math.pi))
def test_a_decreasing_radial_map_scores_the_share_of_farther_cells(r, theta):
    """Closed form: for a strictly decreasing map, r = (cells nearer + half the cells at the
    find's distance) / N."""
    grid = ScoreGrid(half_m=1000.0, cell_m=20.0)
    find = grid.cell_of((r * math.cos(theta), r * math.sin(theta)))
    values = np.exp(-grid.radii_m / 300.0)
    nearer = grid.counts[:find].sum()
    want = 1.0 - 2.0 * (nearer + 0.5 * grid.counts[find]) / grid.n_cells
    assert mapscore(values, grid.counts, find) == pytest.approx(want)


def test_mapscore_refuses_bad_maps():
    with pytest.raises(ValueError, match="finite"):
        mapscore(np.array([1.0, math.nan]), np.array([1, 1]), 0)
    with pytest.raises(ValueError, match="equal 1-D"):
        mapscore(np.ones(3), np.ones(2, dtype=np.int64), 0)
    for find in (-1, 3):
        with pytest.raises(ValueError, match=f"find={find} is invalid"):
            mapscore(np.ones(3), np.ones(3, dtype=np.int64), find)
    with pytest.raises(ValueError, match="find=1 is invalid"):  # a class with no cell
        mapscore(np.ones(3), np.array([1, 0, 1]), 1)
    with pytest.raises(ValueError, match="at least one cell"):
        mapscore(np.ones(2), np.zeros(2, dtype=np.int64), 0)


def test_the_log_likelihood_of_a_uniform_map_is_minus_log_the_area():
    grid = ScoreGrid()
    uniform_cell = grid.cell_m**2 / grid.area_m2
    assert log_likelihood(uniform_cell, grid) == pytest.approx(-math.log(grid.area_m2 / 1e6))
    # a map with no mass at the find costs the floor, the same for any cell size
    for cell in (25.0, 50.0):
        g = ScoreGrid(cell_m=cell)
        assert log_likelihood(0.0, g) == pytest.approx(math.log(FLOOR / (g.area_m2 / 1e6)))
    with pytest.raises(ValueError, match="cell_probability=nan"):
        log_likelihood(math.nan, grid)


# --- the laws ---------------------------------------------------------------------------------


def test_a_ring_law_spreads_each_ring_and_the_rest_over_the_square():
    grid = ScoreGrid(half_m=5000.0, cell_m=25.0)
    law = RingLaw((500.0, 1000.0, 2000.0, 4000.0))
    np.testing.assert_allclose(law.cdf(np.array([500.0, 1000.0, 2000.0, 4000.0])),
                               (0.25, 0.5, 0.75, 0.95))  # fmt: skip
    cells = law.cells(grid)
    assert float(cells @ grid.counts) == pytest.approx(1.0, abs=2e-3)  # cell centres vs rings
    beyond = grid.radii_m > 4000.0
    assert float(cells[beyond] @ grid.counts[beyond]) == pytest.approx(0.05)
    assert law.level(4500.0) == 1.0 and law.level(750.0) == pytest.approx(0.25 + 0.25 * 5 / 12)


def test_continuous_and_uniform_laws_hold_their_mass():
    grid = ScoreGrid(half_m=5000.0, cell_m=25.0)
    s = 1000.0
    law = ContinuousLaw(lambda r: 1 - np.exp(-0.5 * (r / s) ** 2), top_m=4 * s)  # Rayleigh
    assert float(law.cells(grid) @ grid.counts) == pytest.approx(1.0, abs=1e-3)
    assert law.level(s) == pytest.approx(1 - math.exp(-0.5)) and law.level(4.1 * s) == math.inf
    disc = UniformDisc(2000.0)
    assert float(disc.cells(grid) @ grid.counts) == pytest.approx(0.95, abs=5e-3)
    assert disc.level(1000.0) == pytest.approx(0.95 / 4) and disc.level(2001.0) == math.inf


def test_the_curves_law_places_every_find_where_the_built_curves_do(cases):
    """On flat ground the p curve is the circle of radius V_p t: the law's level of each real
    find, rounded up to the level grid, is the level the built curves (256 rays) give it."""
    for c in cases:
        law = MODELS["curves"].fit(())(c)
        exact = law.level(c.distance_m)
        want = math.inf if math.isinf(exact) else min(p for p in LEVEL_GRID if p >= exact - 1e-12)
        case = Case(c.case_id, str(c.profile), (0.0, 0.0), c.find_m,
                    ISRID_RINGS[str(c.profile)].elapsed_s / 3600.0)  # fmt: skip
        assert find_level(case, PROFILES[str(c.profile)], n_rays=256) == want, c.case_id


# --- the fits ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", [m for m in MODELS if MODELS[m].fitted])
def test_no_case_is_scored_by_a_law_fitted_on_it(cases, name):
    """Moving one case's find changes every other case's law and not its own."""
    model = MODELS[name]
    base = leave_one_out(model, cases)
    moved = list(cases)
    k = int(np.argmin([c.distance_m for c in cases]))  # the nearest find, moved far out
    c = cases[k]
    moved[k] = type(c)(**{**{f: getattr(c, f) for f in c.__slots__},
                          "find_m": (50 * c.find_m[0], 50 * c.find_m[1])})  # fmt: skip
    again = leave_one_out(model, moved)
    r = np.array([300.0, 1000.0, 3000.0])
    np.testing.assert_array_equal(base[k].cdf(r), again[k].cdf(r))
    other = (k + 1) % len(cases)
    assert not np.array_equal(base[other].cdf(r), again[other].cdf(r))
    with pytest.raises(ValueError, match="at least 3"):
        leave_one_out(model, cases[:2])


def test_the_dry_profiles_are_the_lognormal_fit_of_all_the_cases(cases):
    logs = np.log([c.distance_m / profile_scale_m(str(c.profile)) for c in cases])
    mu, s = float(logs.mean()), float(logs.std(ddof=1))
    assert (float(logs.max()) - mu) / 3 < s  # the 3-sd bound holds every case
    for prof, group in ((HIKER_DRY, "hiker"), (DEMENTIA_DRY, "dementia"),
                        (CHILD_7_12_DRY, "child_7_12")):  # fmt: skip
        rings = ISRID_RINGS[group]
        pdf = prof.speed_pdf
        assert pdf.median_mps == pytest.approx(math.exp(mu) * rings.distances_m[1]
                                               / rings.elapsed_s, rel=1e-12)  # fmt: skip
        assert pdf.log_std == pytest.approx(s, rel=1e-12)
        assert pdf.upper_mps == pytest.approx(pdf.median_mps * math.exp(3 * s), rel=1e-12)
        assert (prof.domain, prof.terrain) == ("dry", "any")
        assert PROFILES[prof.name] is prof
    assert (PROFILES["hiker"].domain, PROFILES["hiker"].terrain) == ("temperate", "mountainous")


# --- the bounded lognormal --------------------------------------------------------------------


def test_the_bounded_lognormal_is_a_distribution_on_its_bounds():
    from scipy import integrate, stats

    pdf = BoundedLognormalSpeedPDF(median_mps=0.2, log_std=0.7, upper_mps=1.0)
    total, _ = integrate.quad(lambda v: float(pdf.pdf(v)), 0.0, 1.0, limit=200)
    assert total == pytest.approx(1.0, abs=1e-8)
    p = np.array([0.1, 0.25, 0.5, 0.9, 0.99])
    np.testing.assert_allclose(pdf.cdf(pdf.contour_speeds(p)), p, atol=1e-12)
    assert pdf.contour_speeds([0.5, 1.0])[1] == 1.0 and pdf.max_speed_mps == 1.0
    assert pdf.cdf(np.array([-1.0, 0.0, 2.0])).tolist() == [0.0, 0.0, 1.0]
    assert pdf.pdf(np.array([0.0, 1.5])).tolist() == [0.0, 0.0]
    # the untruncated lognormal's CDF, renormalised on [0, 1]
    ref = stats.lognorm(s=0.7, scale=0.2)
    v = np.array([0.05, 0.2, 0.6])
    np.testing.assert_allclose(pdf.cdf(v), ref.cdf(v) / ref.cdf(1.0), rtol=1e-12)
    draws = pdf.sample(np.random.default_rng(3), 20_000)
    assert draws.max() <= 1.0 and stats.kstest(draws, pdf.cdf).pvalue > 1e-3
    wide = BoundedLognormalSpeedPDF.from_three_sigma(0.2, 0.5)
    assert wide.upper_mps == pytest.approx(0.2 * math.exp(1.5))


@pytest.mark.parametrize("field", ["median_mps", "log_std", "upper_mps"])
def test_the_bounded_lognormal_refuses_bad_parameters(field):
    good = {"median_mps": 0.2, "log_std": 0.7, "upper_mps": 1.0}
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=field):
            BoundedLognormalSpeedPDF(**{**good, field: bad})


@pytest.mark.parametrize("person_model", ["predictor", "behavioural"])
def test_a_dry_profile_runs_the_env(person_model):
    from pettingzoo.test import parallel_api_test

    env = wisar_env.parallel_env(profile="hiker_dry", person_model=person_model,
                                 time_limit_s=600.0)  # fmt: skip
    parallel_api_test(env, num_cycles=20)
    env.reset(seed=4)
    assert env.unwrapped.config.target.profile is HIKER_DRY


# --- the page and the CLIs --------------------------------------------------------------------


def _page_block() -> str:
    text = PAGE.read_text(encoding="utf-8")
    m = re.search(r"<!-- tables: begin -->\n(.*?)<!-- tables: end -->", text, re.S)
    assert m, "docs/real_cases.md has no generated tables block"
    return m.group(1)


def test_the_page_tables_are_recomputed(incidents):
    """The page's tables are what the command computes now (python -m
    baselines.studies.real_cases), and its raw scores are those shipped beside it."""
    text, results = real_cases.tables(incidents, ScoreGrid())
    assert _page_block() == text
    shipped = (ROOT / "docs" / "data" / "real_cases.csv").read_text(encoding="utf-8")
    assert shipped == real_cases.scores_csv(results)


def test_the_goals_the_page_states(incidents):
    """The best refit beats the shipped rings by >= 0.05 MapScore on held-out cases, with a
    paired interval above 0; every checked curve's expected share lies in its interval."""
    cases = scored(incidents)
    grid = ScoreGrid()
    best = real_cases.score_model(MODELS["lognormal-refit"], cases, grid)
    rings = real_cases.score_model(MODELS["rings"], cases, grid)
    keep = [i for i, r in enumerate(best) if not math.isnan(r.mapscore)]
    d, lo, _ = real_cases.paired_bootstrap([best[i].mapscore for i in keep],
                                           [rings[i].mapscore for i in keep], np.mean)  # fmt: skip
    assert d >= 0.05 and lo > 0
    levels = np.array([r.level for r in best])
    for p in real_cases.CHECKED_LEVELS:
        lo, hi = real_cases.wilson_interval(int(np.sum(levels <= p)), levels.size)
        assert lo <= p <= hi, p


def test_the_score_command(capsys, tmp_path):
    assert cases_main(["score", str(ARIZONA), "--model", "rings", "--model", "uniform95"]) == 0
    out = capsys.readouterr().out
    assert "| rings | 45 (44 on the square) | 0.760" in out
    assert "| uniform95 | -0.670" in out  # the paired row against the first model
    assert cases_main(["score", str(ARIZONA), "--model", "rings", "--per-case"]) == 0
    rows = capsys.readouterr().out.strip().splitlines()
    assert rows[0].startswith("case_id,profile,terrain") and len(rows) == 46
    bad = tmp_path / "bad.csv"
    bad.write_text(HEADER + "\nX,31,-111,31,-111,0,Aircraft,Dry,Flat,0\n")
    assert cases_main(["score", str(bad)]) == 1
    assert "no case to score" in capsys.readouterr().err


def test_the_score_command_reads_case_files(capsys, tmp_path):
    path = tmp_path / "cases.csv"
    path.write_text("id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m\n"
                    "a,hiker,2,100,100,1100,100\nb,dementia,1,0,0,0,-300\n")  # fmt: skip
    incidents = read_any(path)
    assert [i.elapsed_s for i in incidents] == [7200.0, 3600.0]
    assert incidents[0].find_m == (1000.0, 0.0)
    assert cases_main(["score", str(path), "--model", "curves"]) == 0
    assert "| curves | 2 (2 on the square) |" in capsys.readouterr().out


def test_the_page_command_never_overwrites_unasked(tmp_path, capsys, monkeypatch):
    out = tmp_path / "t.md"
    out.write_text("mine")
    monkeypatch.setattr(real_cases, "MODELS", {"rings": MODELS["rings"]})
    assert real_cases.main(["--out", str(out)]) == 2
    assert out.read_text() == "mine" and "--force" in capsys.readouterr().err
    data = tmp_path / "d.csv"
    assert real_cases.main(["--out", str(out), "--data", str(data), "--force"]) == 0
    assert out.read_text().startswith("### The cases")
    assert data.read_text().count("\n") == 46


def test_the_behavioural_person_is_simulated_once_per_profile_and_time():
    a = case_maps._behavioural_distances("dementia", 1800.0)
    assert a is case_maps._behavioural_distances("dementia", 1800.0)
    assert a.shape == (case_maps.BEHAVIOURAL_PEOPLE,) and np.all(np.isfinite(a))


# --- the benchmark's arizona-cases ------------------------------------------------------------


def test_the_task_episodes_are_the_cases(incidents):
    """The shipped episode file is what the cases give now: each hiker's find reached over
    the scene's head start, two seeds a case."""
    import json

    from baselines.evaluation.benchmark import EPISODES_DIR, TASKS, task_episodes

    head = wisar_env.make_config("arizona").target.head_start_s
    want = real_cases.task_episodes(incidents, head)
    shipped = json.loads((EPISODES_DIR / "arizona_cases.json").read_text())
    assert shipped == json.loads(json.dumps(want))
    assert len(want) == 2 * 36 and [r["seed"] for r in want] == list(range(72))
    assert "Arizona17" not in {r["case"] for r in want}  # off MapScore's square
    specs = task_episodes(TASKS["arizona-cases"])[None]
    assert [s.index for s in specs] == list(range(72))
    assert len(task_episodes(TASKS["arizona-cases"], 5)[None]) == 5


def test_the_person_is_at_its_find_when_the_search_starts_and_stays(incidents):
    from baselines.evaluation.benchmark import TASKS, task_episodes
    from wisar_env.vector import BatchShell

    specs = task_episodes(TASKS["arizona-cases"])[None][:36]
    hikers = [c for c in scored(incidents) if c.profile == "hiker"
              and ScoreGrid().cell_of(c.find_m) is not None]  # fmt: skip
    shell = BatchShell(wisar_env.make_config("arizona"))
    shell.reset([s.seed for s in specs],
                target_speed_mps=np.array([s.target_speed_mps for s in specs]),
                target_heading_rad=np.array([s.target_heading_rad for s in specs]))  # fmt: skip
    want = np.array([c.find_m for c in hikers])
    got = np.stack([shell.state.person.x_m, shell.state.person.y_m], axis=1)
    np.testing.assert_allclose(got, want, atol=1e-6)
    for _ in range(3):
        shell.step(np.zeros((36, shell.n_agents, 2)), observe=False)
    moved = np.stack([shell.state.person.x_m, shell.state.person.y_m], axis=1)
    np.testing.assert_array_equal(moved, got)


def test_a_bad_task_episode_file_is_refused(tmp_path):
    from baselines.evaluation.benchmark import read_task_episodes

    path = tmp_path / "e.json"
    for text, match in (("[]", "non-empty list"), ('[{"index": 0}]', "episode 0 is invalid"),
                        ('[{"index": 0, "seed": 0, "target_speed_mps": -1, '
                         '"target_heading_rad": 0}]', r"must be in \[0, 20\]")):  # fmt: skip
        path.write_text(text)
        with pytest.raises(ValueError, match=match):
            read_task_episodes(path)


# --- the curves on a height map ---------------------------------------------------------------


def _xy_cases(n: int = 5):
    rng = np.random.default_rng(0)
    pts = rng.normal(0.0, 2000.0, (n, 2))
    return [Case(f"c{i}", "hiker", (100.0, -50.0), (100.0 + x, -50.0 + y), 6.0)
            for i, (x, y) in enumerate(pts)]  # fmt: skip


def test_the_terrain_curves_on_flat_ground_are_the_radial_curves():
    """On a flat map the curves built on it give each find the radial law's level rounded up
    to the level grid, and nearly its MapScore (64-ray polygons and ray sectors apart)."""
    from baselines.studies.case_maps import terrain_curves
    from baselines.studies.cases import from_cases
    from wisar_env.terrain import HeightMap

    cases = from_cases(_xy_cases())
    flat = HeightMap.flat((301, 301), 100.0, origin_m=(-15_000.0, -15_000.0))
    grid = ScoreGrid(cell_m=50.0)
    on_map = real_cases.score_model(terrain_curves(flat), cases, grid)
    radial = real_cases.score_model(MODELS["curves"], cases, grid)
    for a, b in zip(on_map, radial, strict=True):
        assert a.level == min(p for p in LEVEL_GRID if p >= b.level - 1e-12)
        assert a.mapscore == pytest.approx(b.mapscore, abs=0.01)


def test_the_terrain_curves_bend_with_the_slope(tmp_path, capsys):
    from baselines.studies.case_maps import terrain_curves
    from baselines.studies.cases import from_cases
    from wisar_env.terrain import HeightMap

    x = np.arange(301) * 100.0 - 15_000.0
    ramp = HeightMap(np.tile(0.2 * x, (301, 1)), 100.0, origin_m=(-15_000.0, -15_000.0))
    cases = from_cases(_xy_cases())
    grid = ScoreGrid(cell_m=50.0)
    got = real_cases.score_model(terrain_curves(ramp), cases, grid)
    for c, r in zip(_xy_cases(), got, strict=True):  # the level is the built curves'
        assert r.level == find_level(c, PROFILES["hiker"], ramp, n_rays=64)
    flat = real_cases.score_model(MODELS["curves"], cases, grid)
    assert any(abs(a.mapscore - b.mapscore) > 0.01 for a, b in zip(got, flat, strict=True))
    # the command, with the height map and the cases in its frame
    dem, path = tmp_path / "dem.npy", tmp_path / "cases.csv"
    np.save(dem, ramp.heights_m)
    path.write_text("id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m\n"
                    "a,hiker,6,20000,0,21000,0\n")  # fmt: skip
    argv = ["score", str(path), "--heightmap", str(dem), "--cell-size-m", "100",
            "--model", "curves-terrain"]  # fmt: skip
    assert cases_main(argv) == 1  # the .npy is centred on (0, 0), 30 km a side
    assert "off the height map" in capsys.readouterr().err
    path.write_text("id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m\n"
                    "a,hiker,6,100,-50,1100,-50\n")  # fmt: skip
    assert cases_main(argv) == 0
    assert "| curves-terrain | 1 (1 on the square) |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        cases_main(["score", str(path), "--model", "curves-terrain"])
    assert "needs --heightmap" in capsys.readouterr().err
    # cases in degrees are in no height map's frame
    assert cases_main(["score", str(ARIZONA), "--heightmap", str(dem), "--cell-size-m", "100",
                       "--model", "curves-terrain"]) == 1  # fmt: skip
    assert "not in degrees" in capsys.readouterr().err


@pytest.mark.slow
def test_mapscore_cells_of_5_m_move_no_mean_by_over_a_thousandth(cases):
    """MapScore's own 5 m cells against our 25 m ones, every model but the simulated one
    (about 2 minutes)."""
    for name in [m for m in MODELS if m != "behavioural"]:
        fine = real_cases.score_model(MODELS[name], cases, ScoreGrid(cell_m=5.0))
        ours = real_cases.score_model(MODELS[name], cases, ScoreGrid(cell_m=25.0))
        a = np.nanmean([r.mapscore for r in fine])
        b = np.nanmean([r.mapscore for r in ours])
        assert abs(a - b) <= 1e-3, name


# --- the lognormal in profile files -----------------------------------------------------------


def test_the_lognormal_quantile_fit_recovers_its_law():
    from wisar_env.lost_person import fit_lognormal_quantiles

    truth = BoundedLognormalSpeedPDF.from_three_sigma(0.2, 0.7)
    levels = (0.25, 0.5, 0.75, 0.95, 1.0)
    pdf, fitted = fit_lognormal_quantiles(levels, truth.contour_speeds(levels))
    assert fitted == (True, True, True, True, False)
    assert pdf.median_mps == pytest.approx(0.2, rel=1e-12)
    assert pdf.log_std == pytest.approx(0.7, rel=1e-12)
    assert pdf.upper_mps == pytest.approx(truth.upper_mps, rel=1e-12)
    with pytest.raises(ValueError, match="at least 2 levels below 1"):
        fit_lognormal_quantiles((0.5, 1.0), (0.1, 0.3))
    with pytest.raises(ValueError, match="positive and increasing"):
        fit_lognormal_quantiles((0.25, 0.5), (0.0, 0.3))


def test_a_profile_file_may_ask_for_the_lognormal(tmp_path):
    from wisar_env.profile_files import load_profile, read_profile

    path = tmp_path / "hiker_az.toml"
    body = ('name = "hiker_az"\n[distance]\nlevels = [0.25, 0.5, 0.75, 0.95]\n'
            'distances_m = [1300.0, 2000.0, 3400.0, 8000.0]\nelapsed_s = 21600.0\n')  # fmt: skip
    path.write_text(body + 'family = "lognormal"\n')
    fit = read_profile(path)
    assert isinstance(fit.profile.speed_pdf, BoundedLognormalSpeedPDF)
    assert fit.max_error_mps < 0.05 and all(fit.fitted)
    env = wisar_env.parallel_env(profile=load_profile(path), time_limit_s=300.0)
    env.reset(seed=1)
    env.step({a: env.action_space(a).sample() for a in env.agents})
    bad = (('family = "gamma"\n', "distance.family' is invalid"),
           ('family = "lognormal"\nupper_mps = 2.0\n', "upper_mps' is invalid"),
           ('family = "lognormal"\nlower_mps = 0.1\n', "lower_mps' is invalid"))  # fmt: skip
    for extra, match in bad:
        path.write_text(body + extra)
        with pytest.raises(ValueError, match=match):
            read_profile(path)
