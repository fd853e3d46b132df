"""Frozen, validated configuration of a search scenario ([M11] §IV, §VI-A).

:class:`EnvConfig` holds one ``@dataclass(frozen=True, slots=True, kw_only=True)`` per
subsystem: :mod:`wisar_env.config_scene` (terrain, layout, target), :mod:`wisar_env.config_search`
(robots, episode, observation, reward) and :class:`~wisar_env.prediction.PredictionConfig`; all
are re-exported here, as are the caps ``MAX_*`` of :mod:`wisar_env.config_limits`. Every field
name is unique across the sub-configs, so a flat override such as ``n_robots=5`` or
``n_rays=16`` names exactly one field (:meth:`EnvConfig.replace`).

Everything is checked at construction: a bad value raises ``ValueError`` naming the field and
the allowed range, an unknown override name raises ``ValueError`` suggesting close names.
Positions are map coordinates in metres (x east, y north); the procedural maps are centred on
(0, 0). Named presets live in :mod:`wisar_env.scenarios` (``wisar_env.SCENARIOS``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wisar_env.config_limits import (
    MAX_CLUES,
    MAX_COVERAGE_CELLS,
    MAX_HEAD_START_PIECES,
    MAX_SLOPE_SAMPLES,
    MAX_STEPS,
)
from wisar_env.config_limits import MAX_ITEMS as MAX_ITEMS
from wisar_env.config_limits import MAX_TIME_S as MAX_TIME_S
from wisar_env.config_scene import LayoutConfig, TargetConfig, TerrainConfig
from wisar_env.config_search import ActionType as ActionType
from wisar_env.config_search import Deployment as Deployment
from wisar_env.config_search import EpisodeConfig, ObservationConfig, RewardConfig, RobotConfig
from wisar_env.lost_person import LostPersonProfile
from wisar_env.prediction import PredictionConfig
from wisar_env.prediction_config import RAY_FACTOR_MAX
from wisar_env.terrain import HeightMap

__all__ = [
    "EnvConfig",
    "EpisodeConfig",
    "LayoutConfig",
    "ObservationConfig",
    "RewardConfig",
    "RobotConfig",
    "TargetConfig",
    "TerrainConfig",
    "override_names",
]


# --------------------------------------------------------------------------- the whole
_SUBCONFIGS: dict[str, type] = {
    "terrain": TerrainConfig,
    "layout": LayoutConfig,
    "target": TargetConfig,
    "robots": RobotConfig,
    "episode": EpisodeConfig,
    "prediction": PredictionConfig,
    "observation": ObservationConfig,
    "reward": RewardConfig,
}


def _owners() -> dict[str, str]:
    owners: dict[str, str] = {}
    for sub, cls in _SUBCONFIGS.items():
        for f in dataclasses.fields(cls):
            if f.name in owners or f.name in _SUBCONFIGS:
                raise RuntimeError(
                    f"config field name {f.name!r} is not unique"
                )  # pragma: no cover
            owners[f.name] = sub
    return owners


_OWNER: dict[str, str] = _owners()


def override_names() -> tuple[str, ...]:
    """Every name :meth:`EnvConfig.replace` accepts: sub-config names and their fields."""
    return (*_SUBCONFIGS, *_OWNER)


def _check_map_overrides(terrain: TerrainConfig, overrides: dict[str, Any]) -> None:
    """``grid_shape`` / ``cell_size_m`` set beside a heightmap would be ignored: refuse them
    unless they equal the heightmap's own (so a dumped config reloads)."""
    hm = terrain.heightmap if isinstance(terrain, TerrainConfig) else None
    if hm is None:  # no heightmap, or not a TerrainConfig (EnvConfig names the type error)
        return
    own = {"grid_shape": tuple(hm.shape), "cell_size_m": float(hm.cell_size_m)}
    for name, value in own.items():
        if name in overrides and getattr(terrain, name) != value:
            raise ValueError(
                f"{name}={getattr(terrain, name)!r} is invalid with heightmap (shape "
                f"{own['grid_shape']}, cell size {own['cell_size_m']:.6g} m): a heightmap sets "
                f"the map, so {name} would be ignored; drop it or give a heightmap of that {name}"
            )


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvConfig:
    """A whole search scenario. Build variants with :meth:`replace`.

    Attributes:
        terrain, layout, target, robots, episode, prediction, observation, reward: The
            sub-configs (see each class).
    """

    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    layout: LayoutConfig = field(default_factory=LayoutConfig)
    target: TargetConfig = field(default_factory=TargetConfig)
    robots: RobotConfig = field(default_factory=RobotConfig)
    episode: EpisodeConfig = field(default_factory=EpisodeConfig)
    prediction: PredictionConfig = field(default_factory=PredictionConfig)
    observation: ObservationConfig = field(default_factory=ObservationConfig)
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        for name, cls in _SUBCONFIGS.items():
            if not isinstance(getattr(self, name), cls):
                raise ValueError(
                    f"{name} is invalid: must be a {cls.__name__}, "
                    f"got {type(getattr(self, name)).__name__}"
                )
        from wisar_env.layout import validate_layout

        validate_layout(
            self.terrain.extent_proxy(),
            self.layout.obstacles,
            np.asarray(self.layout.shelters_m),
            self.lkp,
            map_fields=self.terrain.extent_fields(self._layout_points_m()),
            lkp_default=self.layout.lkp_m is None,
        )
        if self.robots.target_detection_radius_m < self.robots.clue_detection_radius_m:
            raise ValueError(
                f"target_detection_radius_m={self.robots.target_detection_radius_m:g} is invalid "
                f"with clue_detection_radius_m={self.robots.clue_detection_radius_m:g}: must be "
                ">= clue_detection_radius_m"
            )
        self._check_budgets()

    def _layout_points_m(self) -> list[tuple[float, float]]:
        """The obstacle centres, shelters and the given LKP: what the map must contain."""
        lay = self.layout
        pts = [*lay.obstacle_centers_m, *lay.shelters_m]
        return pts + ([lay.lkp_m] if lay.lkp_m is not None else [])

    def _check_budgets(self) -> None:
        """Cross-field caps that bound every loop and allocation (see ``MAX_*`` above)."""
        ep, tg, pr = self.episode, self.target, self.prediction
        steps = ep.time_limit_s / ep.decision_dt_s
        if steps > MAX_STEPS:
            raise ValueError(
                f"time_limit_s={ep.time_limit_s:g} is invalid with decision_dt_s="
                f"{ep.decision_dt_s:g}: {steps:.3g} steps per episode, at most {MAX_STEPS}"
            )
        periods = [ep.decision_dt_s, tg.perturbation_period_s]
        if tg.clue_period_s is not None:
            periods.append(tg.clue_period_s)
        pieces = tg.head_start_s / min(periods)
        if pieces > MAX_HEAD_START_PIECES:
            raise ValueError(
                f"head_start_s={tg.head_start_s:g} is invalid: the head start would be simulated "
                f"in {pieces:.3g} pieces (head_start_s / min(decision_dt_s, "
                f"perturbation_period_s, clue_period_s)), at most {MAX_HEAD_START_PIECES}"
            )
        per_step = ep.decision_dt_s / min(periods)
        if per_step > 10_000:
            raise ValueError(
                f"decision_dt_s={ep.decision_dt_s:g} is invalid: {per_step:.3g} motion pieces "
                "per step (decision_dt_s / min(perturbation_period_s, clue_period_s)), at most "
                "10000"
            )
        if self.max_clues > MAX_CLUES:
            raise ValueError(
                f"clue_period_s={tg.clue_period_s:g} is invalid: {self.max_clues} clues by the "
                f"end of the search (head_start_s + time_limit_s = {self.search_end_s:g} s), "
                f"at most {MAX_CLUES}"
            )
        tc = self.terrain
        cell = tc.heightmap.cell_size_m if tc.heightmap is not None else tc.cell_size_m
        spacing = pr.slope_sample_spacing_m or cell
        law = tg.profile.slope_law
        reach = tg.profile.speed_pdf.upper_mps * max(1.0, law.q_max_incline, law.q_max_decline)
        if pr.ray_speed_jitter_3sigma > 0.0:  # a ray's factor reaches RAY_FACTOR_MAX
            reach *= RAY_FACTOR_MAX
        samples = pr.n_rays * (reach * self.search_end_s / spacing + 2.0)
        if samples > MAX_SLOPE_SAMPLES:
            raise ValueError(
                f"slope_sample_spacing_m={spacing:g} is invalid: one curve construction would "
                f"sample the terrain {samples:.3g} times (n_rays={pr.n_rays} rays as far as "
                f"{reach * self.search_end_s:.3g} m), at most {MAX_SLOPE_SAMPLES}; use a "
                "larger spacing, fewer rays or a shorter search"
            )
        xmin, xmax, ymin, ymax = tc.extent_m
        cov = self.reward.coverage_cell_m
        cells = (math.floor((xmax - xmin) / cov) + 1) * (math.floor((ymax - ymin) / cov) + 1)
        if self.reward.w_coverage != 0.0 and cells > MAX_COVERAGE_CELLS:
            raise ValueError(
                f"coverage_cell_m={cov:g} is invalid: {cells:.3g} coverage cells over the map, "
                f"at most {MAX_COVERAGE_CELLS} (w_coverage != 0 builds the grid)"
            )

    # ----------------------------------------------------------------- derived values
    @property
    def lkp(self) -> tuple[float, float]:
        """The LKP, m: the layout's, or the centre of the map."""
        if self.layout.lkp_m is not None:
            return self.layout.lkp_m
        xmin, xmax, ymin, ymax = self.terrain.extent_m
        return (0.5 * (xmin + xmax), 0.5 * (ymin + ymax))

    @property
    def obs_scale_m(self) -> float:
        """Length scale of relative positions in observations: half the map diagonal, m."""
        xmin, xmax, ymin, ymax = self.terrain.extent_m
        return 0.5 * math.hypot(xmax - xmin, ymax - ymin)

    @property
    def search_end_s(self) -> float:
        """Truncation time ``head_start_s + time_limit_s``, s (t = 0 at the LKP)."""
        return self.target.head_start_s + self.episode.time_limit_s

    @property
    def max_steps(self) -> int:
        """Env steps of a full (truncated) episode."""
        return math.ceil(self.episode.time_limit_s / self.episode.decision_dt_s - 1e-9)

    @property
    def max_clues(self) -> int:
        """Most clues an episode can drop (capacity of the clue arrays)."""
        period = self.target.clue_period_s
        return 0 if period is None else math.floor(self.search_end_s / period + 1e-9)

    # ----------------------------------------------------------------- variants
    def replace(self, **overrides: Any) -> EnvConfig:
        """A copy with fields replaced by flat name (``n_robots=5``) or whole sub-config.

        Raises:
            ValueError: On an unknown name (close names suggested) or an invalid value.
        """
        per_sub: dict[str, dict[str, Any]] = {}
        whole: dict[str, Any] = {}
        for name, value in overrides.items():
            if name in _SUBCONFIGS:
                whole[name] = value
            elif name in _OWNER:
                per_sub.setdefault(_OWNER[name], {})[name] = value
            else:
                close = difflib.get_close_matches(name, override_names(), n=3, cutoff=0.6)
                hint = f"; did you mean {' or '.join(map(repr, close))}?" if close else ""
                raise ValueError(f"unknown config field {name!r}{hint}")
        for sub, vals in per_sub.items():
            base: Any = whole.get(sub, getattr(self, sub))
            if not isinstance(base, _SUBCONFIGS[sub]):
                raise ValueError(f"{sub} is invalid: must be a {_SUBCONFIGS[sub].__name__}")
            whole[sub] = dataclasses.replace(base, **vals)  # type: ignore[type-var]
        _check_map_overrides(whole.get("terrain", self.terrain), overrides)
        return dataclasses.replace(self, **whole)

    def as_dict(self) -> dict[str, Any]:
        """Plain nested dict of the configuration (for logs); arrays summarised."""
        out: dict[str, Any] = {}
        for sub in _SUBCONFIGS:
            d = {}
            for f in dataclasses.fields(getattr(self, sub)):
                v = getattr(getattr(self, sub), f.name)
                if isinstance(v, HeightMap):
                    v = f"HeightMap(shape={v.shape}, cell_size_m={v.cell_size_m})"
                elif isinstance(v, LostPersonProfile):
                    v = v.name
                d[f.name] = v
            out[sub] = d
        return out
