"""Lost-person profiles fitted to distance rings, profile files, and a simulated person that
follows another profile than the prediction (wisar_env.lost_person, TargetConfig)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from wisar_env.config_scene import TargetConfig
from wisar_env.core.params import make_params
from wisar_env.core.step import reset
from wisar_env.lost_person import (
    CHILD_1_6,
    ISRID_RINGS,
    PROFILES,
    BoundedNormalSpeedPDF,
    LostPersonProfile,
    SlopeSpeedLaw,
    fit_rings,
    fit_speed_quantiles,
)
from wisar_env.profile_files import load_profile, read_profile
from wisar_env.scenarios import make_config

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "docs/examples/profile_example.toml"


@pytest.mark.parametrize("name", sorted(ISRID_RINGS))
def test_profiles_are_the_fits_of_their_rings(name: str) -> None:
    """The shipped profile is fit_rings of its rings (to 1e-6: the optimiser's tolerance), its
    upper bound is the outer ring's speed, and it reproduces the fitted rings (25/50/75 %)
    within the reported error, itself under 0.025 m/s (docs/model.md's table)."""
    rings = ISRID_RINGS[name]
    fit = fit_rings(name, rings)
    shipped = PROFILES[name].speed_pdf
    got = fit.profile.speed_pdf
    assert shipped.mean_mps == pytest.approx(got.mean_mps, abs=1e-6)
    assert shipped.std_mps == pytest.approx(got.std_mps, rel=1e-6)
    assert shipped.upper_mps == rings.distances_m[-1] / rings.elapsed_s == got.upper_mps
    assert fit.fitted == (True, True, True, False)
    speeds = np.asarray(rings.distances_m[:3]) / rings.elapsed_s
    err = np.abs(shipped.contour_speeds(rings.levels[:3]) - speeds)
    assert err.max() <= fit.max_error_mps + 1e-6
    assert fit.rms_error_mps <= fit.max_error_mps < 0.025
    # the normal's tail does not reach the outer ring: the fitted 95 % speed is below it
    assert fit.errors_mps[3] < -0.3


def test_fit_recovers_a_bounded_normal() -> None:
    """Quantiles of a known bounded normal at 25/50/75 % (upper bound given) give it back,
    with zero error."""
    true = BoundedNormalSpeedPDF(mean_mps=0.3, std_mps=0.1, upper_mps=0.8)
    levels = (0.25, 0.5, 0.75, 1.0)
    pdf, fitted = fit_speed_quantiles(levels, true.contour_speeds(levels), upper_mps=0.8)
    assert fitted == (True, True, True, False)
    assert pdf.mean_mps == pytest.approx(0.3, rel=1e-6)
    assert pdf.std_mps == pytest.approx(0.1, rel=1e-6)


def test_fit_needs_three_levels_without_an_upper_bound() -> None:
    with pytest.raises(ValueError, match="at least 3 levels"):
        fit_speed_quantiles((0.5, 0.9), (0.1, 0.2))
    with pytest.raises(ValueError, match="one speed per level"):
        fit_speed_quantiles((0.25, 0.5, 0.9), (0.1, 0.2))


def test_example_file_loads() -> None:
    fit = read_profile(EXAMPLE)
    prof = fit.profile
    assert prof.name == "hiker_temperate_flat"
    assert prof.shelter_after_s == 3600.0
    assert prof.slope_law == SlopeSpeedLaw()
    assert prof.speed_pdf.upper_mps == pytest.approx(9900.0 / 21600.0)
    assert fit.elapsed_s == 21600.0
    assert fit.max_error_mps < 0.02
    assert load_profile(EXAMPLE) == prof


def _write(path: Path, data: dict) -> Path:  # type: ignore[type-arg]
    """``data`` as TOML (tables of numbers and lists only) or JSON by the suffix."""
    if path.suffix == ".json":
        path.write_text(json.dumps(data), encoding="utf-8")
        return path
    lines, tables = [], []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{key} = {json.dumps(value)}")
    for key, table in tables:
        lines.append(f"[{key}]")
        lines += [f"{k} = {json.dumps(v)}" for k, v in table.items()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("suffix", [".toml", ".json"])
def test_round_trip_of_speed_quantiles(tmp_path: Path, suffix: str) -> None:
    """A file holding a bounded normal's quantiles (and a slope law in degrees) loads back to
    that profile."""
    true = BoundedNormalSpeedPDF(mean_mps=0.4, std_mps=0.15, upper_mps=1.0)
    levels = [0.2, 0.5, 0.8]
    data = {
        "name": "walker", "shelter_after_s": 600,
        "speed": {"levels": levels, "speeds_mps": true.contour_speeds(levels).tolist(),
                  "upper_mps": 1.0},
        "slope_law": {"max_incline_deg": 45.0, "max_decline_deg": -50.0, "q_max_incline": 0.4},
    }  # fmt: skip
    fit = read_profile(_write(tmp_path / f"p{suffix}", data))
    pdf = fit.profile.speed_pdf
    assert (pdf.mean_mps, pdf.std_mps) == pytest.approx((0.4, 0.15), rel=1e-6)
    assert fit.max_error_mps < 1e-8
    assert fit.elapsed_s is None
    law = fit.profile.slope_law
    assert law.max_incline_rad == pytest.approx(math.radians(45.0))
    assert law.max_decline_rad == pytest.approx(math.radians(-50.0))
    assert (law.q_max_incline, law.q_max_decline) == (0.4, 1.5)
    assert fit.profile.shelter_after_s == 600.0


def test_distance_rings_file_matches_fit_rings(tmp_path: Path) -> None:
    rings = ISRID_RINGS["dementia"]
    data = {"name": "dementia", "distance": {"levels": list(rings.levels),
            "distances_m": list(rings.distances_m), "elapsed_s": rings.elapsed_s}}  # fmt: skip
    got = load_profile(_write(tmp_path / "d.toml", data))
    assert got == fit_rings("dementia", rings).profile


_GOOD = {"name": "x", "distance": {"levels": [0.25, 0.5, 0.75, 0.95],
         "distances_m": [300, 800, 1900, 8300], "elapsed_s": 14400}}  # fmt: skip


def _bad(**change: object) -> dict:  # type: ignore[type-arg]
    data = json.loads(json.dumps(_GOOD))
    for key, value in change.items():
        top, _, sub = key.partition("__")
        if sub:
            if value is None:
                del data[top][sub]
            else:
                data[top][sub] = value
        elif value is None:
            del data[top]
        else:
            data[top] = value
    return data


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"name": None}, "'name'"),
        ({"name": 3}, "'name'"),
        ({"distance": None}, "'speed'"),
        ({"speed": {"levels": [0.5], "speeds_mps": [0.1]}}, "'speed'"),
        ({"colour": "red"}, "'colour'"),
        ({"distance__levels": [0.5, 0.25, 0.75, 0.95]}, "'distance.levels'"),
        ({"distance__levels": None}, "'distance.levels'"),
        ({"distance__levels": "0.5"}, "'distance.levels'"),
        ({"distance__distances_m": [1, 2, "x", 4]}, "'distance.distances_m'"),
        ({"distance__distances_m": [1, 2, 3]}, "'distance.distances_m'"),
        ({"distance__distances_m": [4, 3, 2, 1]}, "'distance.distances_m'"),
        ({"distance__distances_m": None}, "'distance.distances_m'"),
        ({"distance__elapsed_s": -1}, "'distance.elapsed_s'"),
        ({"distance__elapsed_s": None}, "'distance.elapsed_s'"),
        ({"distance__elapsed_s": True}, "'distance.elapsed_s'"),
        ({"distance__speed": 1}, "'distance.speed'"),
        ({"distance__lower_mps": 5.0}, "'distance'"),
        ({"distance": [1, 2]}, "'distance'"),
        ({"shelter_after_s": -5}, "'shelter_after_s'"),
        ({"slope_law": {"max_incline_deg": 95.0}}, "'slope_law'"),
        ({"slope_law": {"steepness": 1.0}}, "'slope_law.steepness'"),
        ({"slope_law": {"q_max_decline": float("nan")}}, "'slope_law.q_max_decline'"),
    ],
)
def test_bad_files_name_the_field(tmp_path: Path, change: dict, field: str) -> None:  # type: ignore[type-arg]
    path = _write(tmp_path / "bad.json", _bad(**change))
    with pytest.raises(ValueError, match=f"bad.json: field {field}"):
        read_profile(path)


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"must be a \.toml or \.json"):
        read_profile(tmp_path / "p.yaml")
    with pytest.raises(ValueError, match="cannot be read"):
        read_profile(tmp_path / "missing.toml")
    (tmp_path / "broken.toml").write_text("name = [", encoding="utf-8")
    with pytest.raises(ValueError, match="is not valid TOML"):
        read_profile(tmp_path / "broken.toml")
    (tmp_path / "list.json").write_text("[1, 2]", encoding="utf-8")
    with pytest.raises(ValueError, match="must be a table"):
        read_profile(tmp_path / "list.json")


def test_person_profile_by_name_and_validation() -> None:
    tc = TargetConfig(person_profile="hiker")
    assert tc.person_profile is PROFILES["hiker"]
    assert tc.person is PROFILES["hiker"] and tc.profile is CHILD_1_6
    assert tc.person_speed_pdf is PROFILES["hiker"].speed_pdf
    assert TargetConfig().person is CHILD_1_6
    assert TargetConfig(profile="dementia").person_speed_pdf is PROFILES["dementia"].speed_pdf
    with pytest.raises(ValueError, match="person_profile='runner' is invalid"):
        TargetConfig(person_profile="runner")
    with pytest.raises(ValueError, match="person_profile is invalid"):
        TargetConfig(person_profile=3.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="profile='runner' is invalid"):
        make_config("tiny", profile="runner")


def _mean(pdf: BoundedNormalSpeedPDF) -> float:
    """The PDF's mean speed, by the trapezoid rule on 20001 points."""
    v = np.linspace(pdf.lower_mps, pdf.upper_mps, 20001)
    f = v * pdf.pdf(v)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(v)))


def test_person_follows_its_profile_and_the_curves_do_not() -> None:
    """tiny with person_profile="hiker": over 2000 seeds the drawn nominal speeds average the
    hiker PDF's mean (0.179 m/s; standard error 0.0030 m/s, tolerance 3 SE), while the curves
    are those of the run without person_profile, bit for bit; the person's slope law is the
    hiker's, the prediction's the child's."""
    law = SlopeSpeedLaw(q_max_incline=0.3)
    hiker = LostPersonProfile(name="hiker_steep", speed_pdf=PROFILES["hiker"].speed_pdf,
                              slope_law=law)  # fmt: skip
    seeds = list(range(2000))
    base, mis = (
        make_params(make_config("tiny")),
        make_params(make_config("tiny", person_profile=hiker)),
    )
    a, b = reset(base, seeds), reset(mis, seeds)
    pdf = hiker.speed_pdf
    want = _mean(pdf)
    sd = math.sqrt(_mean_sq(pdf) - want * want)
    assert abs(b.person.nominal_mps.mean() - want) < 3.0 * sd / math.sqrt(len(seeds))
    assert abs(a.person.nominal_mps.mean() - _mean(CHILD_1_6.speed_pdf)) < 0.01
    for name in ("arc_m", "points_m", "ray_angles_rad", "obs_points_m"):
        np.testing.assert_array_equal(getattr(a.prediction, name), getattr(b.prediction, name))
    np.testing.assert_array_equal(a.robots_m, b.robots_m)
    assert mis.slope_law == law and mis.model.slope_law == SlopeSpeedLaw()
    assert base.slope_law == SlopeSpeedLaw()


def _mean_sq(pdf: BoundedNormalSpeedPDF) -> float:
    v = np.linspace(pdf.lower_mps, pdf.upper_mps, 20001)
    f = v * v * pdf.pdf(v)
    return float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(v)))


def test_episode_grids_take_the_persons_speeds() -> None:
    """The evaluator's and the training protocol's grids take their target speeds from the
    person's PDF (the quantiles at (i + 1/2) / 10), not the belief's."""
    from baselines.evaluation.runner import _episodes
    from baselines.evaluation.tasks import RunEnv
    from training.protocol import terrain_specs

    want = PROFILES["dementia"].speed_pdf.contour_speeds((np.arange(10) + 0.5) / 10.0)
    env = RunEnv.of("tiny", {"person_profile": "dementia"})
    specs = _episodes(env, 10, 2, None, 0, None)
    np.testing.assert_allclose(sorted({s.target_speed_mps for s in specs}), want)
    cfg = make_config("tiny", person_profile="dementia")
    specs = terrain_specs(cfg, 20, 0)
    np.testing.assert_allclose(sorted({s.target_speed_mps for s in specs}), want)


def test_a_profile_file_by_path_and_its_errors(tmp_path: Path) -> None:
    """``person_profile`` / ``profile`` take a profile file's path (what ``--set`` can give):
    the same profile as ``load_profile``; a missing file or a bad one names the field."""
    path = ROOT / "docs/examples/profile_example.toml"
    tc = TargetConfig(person_profile=str(path))
    assert tc.person == load_profile(path) and tc.profile is CHILD_1_6
    assert make_config("tiny", profile=str(path)).target.profile == load_profile(path)
    with pytest.raises(ValueError, match=r"person_profile='.*nowhere\.toml' is invalid: .*read"):
        TargetConfig(person_profile=str(tmp_path / "nowhere.toml"))
    bad = tmp_path / "bad.json"
    bad.write_text('{"name": "x"}')
    with pytest.raises(ValueError, match=r"person_profile='.*bad\.json' is invalid: .*bad\.json"):
        TargetConfig(person_profile=str(bad))


def test_strategy_mix_from_a_mapping_or_six_numbers() -> None:
    from wisar_env.behaviour import StrategyMix

    six = (0.5, 0.1, 0.1, 0.1, 0.1, 0.1)
    names = ("random_walking", "route_travelling", "direction_travelling", "staying_put",
             "view_enhancing", "backtracking")  # fmt: skip
    want = StrategyMix(**dict(zip(names, six, strict=True)))
    assert TargetConfig(strategy_mix=list(six)).mix == want  # type: ignore[arg-type]
    assert TargetConfig(strategy_mix=dict(zip(names, six, strict=True))).mix == want  # type: ignore[arg-type]
    assert make_config("tiny", strategy_mix=list(six)).target.strategy_mix == want
    with pytest.raises(ValueError, match=r"strategy_mix=\[0\.5, 0\.5\] is invalid: must be"):
        TargetConfig(strategy_mix=[0.5, 0.5])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="sum to"):
        TargetConfig(strategy_mix=[0.5] * 6)  # type: ignore[arg-type]
