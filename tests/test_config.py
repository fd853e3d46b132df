"""Tests for wisar_env.config / wisar_env.scenarios: presets, overrides, validation."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from wisar_env.config import EnvConfig, override_names
from wisar_env.lost_person import CHILD_1_6
from wisar_env.scenarios import SCENARIOS, make_config
from wisar_env.terrain import HeightMap


def test_paper_example_matches_section_vi() -> None:
    """[M11] §VI-A/B numbers carried by the ``paper_example`` preset."""
    c = SCENARIOS["paper_example"]
    xmin, xmax, _, _ = c.terrain.extent_m
    assert c.terrain.grid_shape == (513, 513)
    assert xmax - xmin == pytest.approx(3000.0 * 512 / 513)
    assert c.lkp == (0.0, 0.0)
    assert c.prediction.n_rays == 16
    assert c.prediction.levels == pytest.approx(tuple(0.1 * k for k in range(1, 11)))
    pdf = c.target.profile.speed_pdf
    assert (pdf.mean_mps, pdf.lower_mps, pdf.upper_mps) == (0.14, 0.0, 0.28)
    assert pdf.std_mps == pytest.approx(0.0467, abs=1e-3)
    assert c.target.head_start_s == 1800.0
    assert c.target.clue_period_s == 300.0
    assert c.target.shelter_after_s == 900.0
    assert c.target.perturbation_period_s == 120.0
    assert c.target.speed_jitter_3sigma == 0.10
    assert c.target.heading_jitter_3sigma_rad == pytest.approx(math.radians(15.0))
    assert c.robots.n_robots == 19
    assert c.robots.robot_speed_mps == 1.4
    assert (c.robots.target_detection_radius_m, c.robots.clue_detection_radius_m) == (10.0, 3.0)
    assert c.episode.decision_dt_s == 30.0
    assert c.episode.propagation_period_s == 300.0
    assert c.episode.time_limit_s == 7200.0
    assert c.search_end_s == 9000.0
    assert c.max_steps == 240
    known = np.asarray(c.layout.obstacle_known)
    assert known.any() and (~known).any() and len(c.layout.shelters_m) >= 2


def test_flat_and_tiny_presets() -> None:
    flat, tiny = SCENARIOS["flat"], SCENARIOS["tiny"]
    assert flat.terrain.relief_m == 0.0 and not flat.layout.obstacle_centers_m
    assert not flat.layout.shelters_m
    rows, cols = tiny.terrain.grid_shape
    assert rows != cols  # non-square so that swapped axes fail
    assert tiny.robots.n_robots < 19


def test_field_names_unique_and_flat_overrides_route() -> None:
    names = override_names()
    assert len(names) == len(set(names))
    c = make_config("tiny", n_robots=5, n_rays=12, time_limit_s=600.0, w_find=3.0)
    assert c.robots.n_robots == 5
    assert c.prediction.n_rays == 12
    assert c.episode.time_limit_s == 600.0
    assert c.reward.w_find == 3.0
    assert SCENARIOS["tiny"].robots.n_robots == 4  # the preset is untouched


def test_whole_subconfig_override_and_mix() -> None:
    base = SCENARIOS["tiny"]
    c = make_config(base, robots=dataclasses.replace(base.robots, n_robots=2), robot_speed_mps=2.0)
    assert (c.robots.n_robots, c.robots.robot_speed_mps) == (2, 2.0)


def test_unknown_name_suggests_close_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown config field 'n_robot'.*'n_robots'"):
        make_config("tiny", n_robot=3)
    with pytest.raises(ValueError, match="scenario"):
        make_config("no_such_scenario")


@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("n_robots", 0),
        ("n_robots", 2.5),
        ("robot_speed_mps", -1.0),
        ("robot_speed_mps", math.nan),
        ("target_detection_radius_m", 0.0),
        ("decision_dt_s", 0.0),
        ("time_limit_s", math.inf),
        ("head_start_s", -5.0),
        ("relief_m", -1.0),
        ("roughness", 9.0),
        ("grid_shape", (1, 5)),
        ("action_type", "joystick"),
        ("initial_deployment", "random"),
        ("detection", "perfect"),
        ("sweep_width_m", 0.0),
        ("sweep_width_m", 2e6),
        ("n_obs_rays", 2),
        ("obs_clip", 0.5),
        ("coverage_decay", 1.5),
        ("n_rays", 2),
        ("target_speed_mps", -0.1),
        ("terrain_seed", -1),
        ("profile", "teenager"),
    ],
)
def test_invalid_values_name_the_field(name: str, value: object) -> None:
    with pytest.raises(ValueError, match=name):
        make_config("tiny", **{name: value})


def test_layout_checked_against_the_non_square_extent() -> None:
    tiny = SCENARIOS["tiny"]
    xmax = tiny.terrain.extent_m[1]
    ok = make_config("tiny", obstacle_centers_m=((xmax - 1.0, 0.0),), obstacle_radii_m=(5.0,),
                     obstacle_known=(True,), shelters_m=())  # fmt: skip
    assert ok.layout.obstacles.centers_m.shape == (1, 2)
    with pytest.raises(ValueError, match="outside"):
        make_config("tiny", obstacle_centers_m=((xmax + 1.0, 0.0),), obstacle_radii_m=(5.0,),
                    obstacle_known=(True,))  # fmt: skip
    with pytest.raises(ValueError, match="lkp_m"):
        make_config("tiny", lkp_m=(60.0, 40.0))  # inside the first obstacle
    with pytest.raises(ValueError, match="obstacle_radii_m"):
        make_config("tiny", obstacle_radii_m=(1.0,))
    with pytest.raises(ValueError, match="obstacle_known"):
        make_config("tiny", obstacle_known=(True,))


CROSS_FIELD_ERRORS = [
    # (overrides on paper_example, the phrases the message must hold: every field involved
    # as a user spells it, and the allowed range)
    ({"cell_size_m": 0.5},
     [r"obstacle_centers_m\[0\]=\(160, 90\) lies outside", r"x in \[-128, 128\]",
      r"grid_shape=\(513, 513\)", r"cell_size_m=0\.5", r"needs cell_size_m >= 2\.53906"]),
    ({"grid_shape": (33, 33)},
     [r"obstacle_centers_m\[0\]", r"grid_shape=\(33, 33\)", r"cell_size_m=5\.84795",
      r"x in \[-93\.5673, 93\.5673\]"]),
    ({"obstacle_centers_m": [[0, 0]] * 8},
     [r"lkp_m=\(0, 0\) lies inside", r"obstacle_centers_m\[0\]=\(0, 0\)",
      r"obstacle_radii_m\[0\]=30", "the layout.s LKP must lie outside every obstacle"]),
    ({"shelters_m": [[5000, 0]]},
     [r"shelters_m\[0\]=\(5000, 0\) lies outside", r"x in \[-1497\.08, 1497\.08\]",
      "grid_shape", "cell_size_m"]),
    ({"lkp_m": (0, 3000)}, [r"lkp_m=\(0, 3000\) lies outside", r"y in \[-1497\.08, 1497\.08\]"]),
    ({"shelters_m": [[160, 100]]},
     [r"shelters_m\[0\]=\(160, 100\) lies inside obstacle 0", r"obstacle_centers_m\[0\]",
      r"obstacle_radii_m\[0\]", "strictly inside"]),
    ({"heightmap": HeightMap.flat((65, 65), 10.0)},
     [r"obstacle_centers_m\[2\]", r"heightmap \(shape \(65, 65\), cell size 10 m",
      "grid_shape and cell_size_m do not apply"]),
    ({"heightmap": HeightMap.flat((65, 65), 10.0), "grid_shape": (129, 129)},
     [r"grid_shape=\(129, 129\) is invalid with heightmap \(shape \(65, 65\)",
      "grid_shape would be ignored"]),
    ({"heightmap": HeightMap.flat((65, 65), 10.0), "cell_size_m": 3.0},
     [r"cell_size_m=3\.0 is invalid with heightmap \(shape \(65, 65\), cell size 10 m\)"]),
    ({"obstacle_centers_m": ()},
     [r"obstacle_centers_m / obstacle_radii_m are invalid together: 0 centres but \d+ radii"]),
    ({"target_detection_radius_m": 2.0},
     ["target_detection_radius_m=2", "clue_detection_radius_m=3"]),
]  # fmt: skip


@pytest.mark.parametrize(("overrides", "phrases"), CROSS_FIELD_ERRORS)
def test_cross_field_errors_name_every_field_involved(
    overrides: dict[str, object], phrases: list[str]
) -> None:
    """A value valid alone but not with the others: the message names the fields the user
    sets (the override names, not the internal ``obstacles.centers_m``) and the range."""
    with pytest.raises(ValueError) as info:
        make_config("paper_example", **overrides)
    msg = str(info.value)
    for phrase in phrases:
        assert re.search(phrase, msg), (phrase, msg)
    assert "obstacles.centers_m" not in msg and "layout is invalid" not in msg


def test_the_default_lkp_is_named_as_the_map_centre() -> None:
    """``lkp_m=None`` puts the LKP at the map centre: an obstacle there names both."""
    with pytest.raises(ValueError, match=r"lkp_m=None \(the map centre \(0, 0\)\) lies inside "
                       r"obstacle 0 \(obstacle_centers_m\[0\]=\(0, 0\)"):  # fmt: skip
        make_config(
            "flat", n_robots=3, lkp_m=None, obstacle_centers_m=[[0, 0]], obstacle_radii_m=[5.0]
        )


def test_the_needed_cell_size_is_enough() -> None:
    """The smallest ``cell_size_m`` the error names builds (a control of the range it gives)."""
    with pytest.raises(ValueError, match=r"needs cell_size_m >= (\S+) on") as info:
        make_config("paper_example", cell_size_m=0.5)
    need = float(re.search(r"needs cell_size_m >= ([0-9.]+)", str(info.value)).group(1))  # type: ignore[union-attr]
    assert make_config("paper_example", cell_size_m=need * 1.001).terrain.cell_size_m > need
    with pytest.raises(ValueError, match="outside"):
        make_config("paper_example", cell_size_m=need * 0.99)


def test_map_fields_equal_to_the_heightmap_are_accepted() -> None:
    """A dumped config that repeats the heightmap's own shape and cell size reloads."""
    hm = HeightMap.flat((21, 41), 5.0)
    c = make_config("flat", heightmap=hm, n_robots=3, grid_shape=(21, 41), cell_size_m=5.0)
    assert c.terrain.extent_m == hm.extent_m


def test_user_heightmap_sets_the_extent() -> None:
    hm = HeightMap.flat((21, 41), 5.0)
    c = make_config("flat", heightmap=hm, n_robots=3)
    assert c.terrain.extent_m == hm.extent_m
    assert c.lkp == (0.0, 0.0)
    assert c.obs_scale_m == pytest.approx(0.5 * math.hypot(200.0, 100.0))
    with pytest.raises(ValueError, match="heightmap"):
        make_config("flat", heightmap=np.zeros((3, 3)))


def test_frozen_and_logged() -> None:
    c = SCENARIOS["tiny"]
    with pytest.raises(dataclasses.FrozenInstanceError):
        c.robots.n_robots = 3  # type: ignore[misc]
    d = c.as_dict()
    assert d["robots"]["n_robots"] == 4 and d["target"]["profile"] == CHILD_1_6.name
    assert isinstance(EnvConfig(), EnvConfig)


def test_profile_by_name() -> None:
    assert make_config("tiny", profile="child_1_6").target.profile is CHILD_1_6
