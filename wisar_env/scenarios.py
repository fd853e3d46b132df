"""Named scenario presets (``wisar_env.SCENARIOS``) and :func:`make_config`.

* ``paper_example`` - §VI-A/B of [M11] as written: 3000 m x 3000 m, 513 x 513 procedural
  forest-like terrain (fixed, ``terrain_seed=0``), LKP at the centre, 16 rays, 10 curves
  (10 ... 100 %), the child of ages 1-6 (mean 0.14 m/s, sigma 0.046 m/s on 0-0.28 m/s),
  1800 s head start, a clue every 300 s, shelter seeking after 900 s, 19 robots at 1.4 m/s
  (18 on the curves, one inside the 10 % curve), detection 3 m (clues) / 10 m (target),
  decisions every 30 s, propagation every 300 s, perturbations every 120 s, 2 h of search.
  The obstacles and shelters are ours (the paper's figures show but do not list them): known
  and unknown circles and shelters near the LKP and across the likely paths of the first hour.
* ``flat`` - the same without relief, obstacles or shelters.
* ``likely_direction`` - ``paper_example`` with the likely-direction prior of §III-C / Fig. 5
  (Eq. (8): most likely 0 deg, least likely -180 deg, ``Q_h = 3``): the curves reach three
  times farther east than west, far from circles, as in Fig. 5. The simulated person keeps a
  uniform heading and walks ``q(alpha)`` times its nominal speed (the factor the prediction
  applies to the ray in its direction), so person and prediction agree.
* ``rugged`` - ``paper_example`` on mountainous terrain (1000 m relief: grid-scale slope
  median 44 deg, 11 % of cells steeper than 60 deg), where the slope law bends the curves
  (Fig. 3) and points meet impassable slopes (§III-B Step 4).
* ``tiny`` - a small, fast, non-square (65 x 97 cells) world for tests.
* ``arizona`` - the search for a real lost hiker (the benchmark's ``arizona-cases``): flat,
  26 km a side (261 x 261 cells of 100 m), no obstacle or shelter, the ISRID hiker's curves
  (``hiker``: not fitted on these cases) at a 6 h head start, and a person who walks
  straight through the head start and then stays (``person_model="to_find"``): an episode
  whose speed and heading are a real case's has it at the case's find when the search starts.
* ``jacksboro`` - ``paper_example`` on the shipped real DEM tile
  (:mod:`wisar_env.real_terrain`), read when the preset is first used: importing the package
  reads no data file.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import replace
from types import MappingProxyType
from typing import Any

from wisar_env._checks import check_new_name
from wisar_env.config import (
    EnvConfig,
    EpisodeConfig,
    LayoutConfig,
    ObservationConfig,
    RobotConfig,
    TargetConfig,
    TerrainConfig,
)
from wisar_env.lost_person import CHILD_1_6, DirectionPrior
from wisar_env.prediction import PredictionConfig

__all__ = ["SCENARIOS", "make_config", "register_scenario"]

_PAPER_LAYOUT = LayoutConfig(
    lkp_m=(0.0, 0.0),
    obstacle_centers_m=(
        (160.0, 90.0),  # known, close to the LKP
        (-210.0, -250.0),
        (380.0, -140.0),
        (-90.0, 430.0),
        (70.0, -190.0),  # unknown
        (-330.0, 60.0),
        (520.0, 340.0),
        (-620.0, -470.0),
    ),
    obstacle_radii_m=(30.0, 45.0, 25.0, 35.0, 20.0, 30.0, 40.0, 50.0),
    obstacle_known=(True, True, True, True, False, False, False, False),
    shelters_m=((-380.0, -220.0), (90.0, 260.0), (-150.0, 640.0), (650.0, -430.0)),
)

_PAPER = EnvConfig(
    terrain=TerrainConfig(),
    layout=_PAPER_LAYOUT,
    target=TargetConfig(),
    robots=RobotConfig(),
    episode=EpisodeConfig(),
    prediction=PredictionConfig(n_rays=16),
    observation=ObservationConfig(),
)

_FLAT = _PAPER.replace(layout=LayoutConfig(lkp_m=(0.0, 0.0)), relief_m=0.0)

#: Fig. 5 of [M11]: alpha_hi = 0 deg, alpha_lo = -180 deg, Q_h = 3.
FIG5_DIRECTION = DirectionPrior(high_rad=0.0, low_rad=-math.pi, ratio=3.0)

_LIKELY_DIRECTION = _PAPER.replace(
    profile=replace(CHILD_1_6, name="child_1_6_east", direction=FIG5_DIRECTION)
)

_RUGGED = _PAPER.replace(relief_m=1000.0)

# the Arizona cases' scene: flat, 26 km a side, nothing in the way; the ISRID hiker's curves
# at the hikers' stated 6 h; a person walking straight to its find through the head start
_ARIZONA = _PAPER.replace(
    layout=LayoutConfig(lkp_m=(0.0, 0.0)), relief_m=0.0, grid_shape=(261, 261),
    cell_size_m=100.0, profile="hiker", person_model="to_find", head_start_s=21_600.0,
    shelter_after_s=None, speed_jitter_3sigma=0.0, heading_jitter_3sigma_rad=0.0,
    clue_period_s=None, target_detection_radius_m=50.0, time_limit_s=14_400.0,
)  # fmt: skip

_TINY = EnvConfig(
    terrain=TerrainConfig(grid_shape=(65, 97), cell_size_m=10.0, relief_m=30.0, terrain_seed=3),
    layout=LayoutConfig(
        lkp_m=(0.0, 0.0),
        obstacle_centers_m=((60.0, 40.0), (-90.0, -30.0), (30.0, -70.0), (-40.0, 95.0)),
        obstacle_radii_m=(12.0, 15.0, 10.0, 14.0),
        obstacle_known=(True, True, False, False),
        shelters_m=((-150.0, 120.0), (200.0, -90.0)),
    ),
    target=TargetConfig(head_start_s=600.0, shelter_after_s=900.0, shelter_perception_m=150.0),
    robots=RobotConfig(n_robots=4),
    episode=EpisodeConfig(time_limit_s=1800.0),
    prediction=PredictionConfig(n_rays=8, levels=(0.25, 0.5, 0.75, 1.0), contour_samples=32),
    observation=ObservationConfig(n_obs_rays=8, n_obs_obstacles=2),
)

#: Preset scenarios by name (read-only mapping).
_BUILT_IN: MappingProxyType[str, EnvConfig] = MappingProxyType(
    {
        "paper_example": _PAPER,
        "flat": _FLAT,
        "likely_direction": _LIKELY_DIRECTION,
        "rugged": _RUGGED,
        "tiny": _TINY,
        "arizona": _ARIZONA,
    }
)


def make_config(scenario: str | EnvConfig = "paper_example", **overrides: Any) -> EnvConfig:
    """A preset (by name) or a given config, with flat overrides applied.

    Args:
        scenario: A name in :data:`SCENARIOS` or an :class:`EnvConfig`.
        **overrides: Config fields by name (``n_robots=5``), whole sub-configs
            (``prediction=PredictionConfig(...)``), or ``heightmap=HeightMap(...)``.

    Raises:
        ValueError: On an unknown scenario or field name, or an invalid value.
    """
    if isinstance(scenario, EnvConfig):
        base = scenario
    elif isinstance(scenario, str) and scenario in SCENARIOS:
        base = SCENARIOS[scenario]
    else:
        raise ValueError(
            f"scenario={scenario!r} is invalid: must be an EnvConfig or one of {tuple(SCENARIOS)}"
        )
    return base.replace(**overrides) if overrides else base


class _Scenarios(Mapping[str, EnvConfig]):
    """The presets by name, read-only; the real-terrain ones (a shipped DEM tile,
    :mod:`wisar_env.real_terrain`) are built on first use, so importing the package reads no
    data file."""

    def __init__(self, presets: Mapping[str, EnvConfig], lazy: tuple[str, ...]) -> None:
        self._presets = dict(presets)
        self._names = (*presets, *lazy)

    def __getitem__(self, name: str) -> EnvConfig:
        if name not in self._presets and name in self._names:
            from wisar_env.real_terrain import real_terrain_scenarios

            self._presets.update(real_terrain_scenarios(_PAPER))
        return self._presets[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __repr__(self) -> str:
        return f"SCENARIOS({', '.join(self._names)})"

    def add(self, name: str, config: EnvConfig) -> None:
        """Register ``config`` as ``name`` (see :func:`register_scenario`)."""
        check_new_name("scenario", name, self._names)
        if not isinstance(config, EnvConfig):
            raise ValueError(f"scenario {name!r}: config is invalid: must be an EnvConfig, "
                             f"got {type(config).__name__}")  # fmt: skip
        self._presets[name] = config
        self._names = (*self._names, name)


#: The real-terrain presets' names (:func:`wisar_env.real_terrain.real_terrain_scenarios` builds
#: them; a test checks the two agree).
REAL_TERRAIN_NAMES = ("jacksboro",)

SCENARIOS: Mapping[str, EnvConfig] = _Scenarios(_BUILT_IN, REAL_TERRAIN_NAMES)


def register_scenario(name: str, config: EnvConfig) -> EnvConfig:
    """Add ``config`` to :data:`SCENARIOS` as ``name``: ``parallel_env(name)``,
    ``vector_env(B, name)`` and ``make_config(name, ...)`` then build it.

    Raises:
        ValueError: If the name is not a lower-case identifier or is taken (a preset is never
            replaced), or ``config`` is not an :class:`EnvConfig`.
    """
    assert isinstance(SCENARIOS, _Scenarios)
    SCENARIOS.add(name, config)
    return config
