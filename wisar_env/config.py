"""Frozen, validated configuration of a search scenario ([M11] §IV, §VI-A).

One ``@dataclass(frozen=True, slots=True, kw_only=True)`` per subsystem, all inside
:class:`EnvConfig`. Every field name is unique across the sub-configs, so a flat override such
as ``n_robots=5`` or ``n_rays=16`` names exactly one field (:meth:`EnvConfig.replace`). The
prediction sub-config is :class:`~wisar_env.prediction.PredictionConfig` itself.

Everything is checked at construction: a bad value raises ``ValueError`` naming the field and
the allowed range, an unknown override name raises ``ValueError`` suggesting close names.
Positions are map coordinates in metres (x east, y north); the procedural maps are centred on
(0, 0). Named presets live in :mod:`wisar_env.scenarios` (``wisar_env.SCENARIOS``).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from wisar_env._checks import (
    check_bool,
    check_choice,
    check_int,
    check_optional,
    check_optional_int,
    check_points,
    check_real,
    check_reals,
    set_field,
)
from wisar_env.lost_person import CHILD_1_6, PROFILES, LostPersonProfile
from wisar_env.prediction import PredictionConfig
from wisar_env.terrain import DEFAULT_CELL_SIZE_M, DEFAULT_SHAPE, HeightMap, Obstacles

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

# Caps that keep every loop and allocation bounded (docs/reliability.md). A value outside a
# documented range is rejected at construction with ValueError naming the field.
#: Longest head start, search or shelter time, s (30 days).
MAX_TIME_S = 30 * 86_400.0
#: Most env steps of one episode (``time_limit_s / decision_dt_s``).
MAX_STEPS = 100_000
#: Most motion pieces of the head-start simulation (``head_start_s`` over the shortest of
#: ``decision_dt_s``, ``perturbation_period_s`` and ``clue_period_s``).
MAX_HEAD_START_PIECES = 200_000
#: Most clues one episode can drop (the clue arrays and the state vector hold them all).
MAX_CLUES = 1_000
#: Most height samples of one curve construction (rays x samples along the farthest ray).
MAX_SLOPE_SAMPLES = 5_000_000
#: Most cells of the coverage grid (only built when ``w_coverage != 0``).
MAX_COVERAGE_CELLS = 2**22
#: Most obstacles or shelters of a layout.
MAX_ITEMS = 10_000

ActionType = Literal["continuous", "discrete"]
Deployment = Literal["curves", "lkp"]


# --------------------------------------------------------------------------- sub-configs
@dataclass(frozen=True, slots=True, kw_only=True)
class TerrainConfig:
    """The height map: procedural ([M11] §III-B grid) or the user's own.

    Attributes:
        grid_shape: (rows, cols) of the procedural grid, each in [2, 4097] (rows are y).
        cell_size_m: Cell spacing of the procedural grid, m, in [0.01, 10000]. The defaults
            give the paper's 513 x 513 cells over 3000 m.
        relief_m: Max - min height of the procedural terrain, m, in [0, 10000] (0 is flat).
        roughness: Spectral exponent of the procedural terrain, in [1, 4].
        terrain_seed: Seed of the procedural terrain, in [0, 2**63 - 1]; the same map every
            episode. ``None`` draws a new map from the episode's terrain stream at every reset.
        heightmap: The user's own map (e.g. ``HeightMap.from_file(dem)``); overrides the four
            procedural fields above.
    """

    grid_shape: tuple[int, int] = DEFAULT_SHAPE
    cell_size_m: float = DEFAULT_CELL_SIZE_M
    relief_m: float = 250.0
    roughness: float = 3.0
    terrain_seed: int | None = 0
    heightmap: HeightMap | None = None

    def __post_init__(self) -> None:
        shape = self.grid_shape
        if not (isinstance(shape, tuple | list) and len(shape) == 2):
            raise ValueError(
                f"grid_shape={shape!r} is invalid: must be a (rows, cols) pair of integers "
                "in [2, 4097]"
            )
        rows = check_int("grid_shape[0]", shape[0], lo=2, hi=4097)
        cols = check_int("grid_shape[1]", shape[1], lo=2, hi=4097)
        set_field(self, "grid_shape", (rows, cols))
        set_field(self, "cell_size_m", check_real("cell_size_m", self.cell_size_m, lo=0.01, hi=1e4))
        set_field(self, "relief_m", check_real("relief_m", self.relief_m, lo=0.0, hi=1e4))
        set_field(self, "roughness", check_real("roughness", self.roughness, lo=1.0, hi=4.0))
        set_field(
            self,
            "terrain_seed",
            check_optional_int("terrain_seed", self.terrain_seed, lo=0, hi=2**63 - 1),
        )
        if self.heightmap is not None and not isinstance(self.heightmap, HeightMap):
            raise ValueError(
                f"heightmap is invalid: must be a wisar_env.terrain.HeightMap or None, "
                f"got {type(self.heightmap).__name__}"
            )

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the map, m, without generating it."""
        if self.heightmap is not None:
            return self.heightmap.extent_m
        rows, cols = self.grid_shape
        hx, hy = (cols - 1) * self.cell_size_m / 2.0, (rows - 1) * self.cell_size_m / 2.0
        return (-hx, hx, -hy, hy)

    def extent_proxy(self) -> HeightMap:
        """The user's map, or a coarse flat map with exactly the procedural extent (cheap
        layout checks without generating the terrain)."""
        if self.heightmap is not None:
            return self.heightmap
        rows, cols = self.grid_shape
        g = math.gcd(rows - 1, cols - 1)
        shape = ((rows - 1) // g + 1, (cols - 1) // g + 1)
        return HeightMap.flat(shape, self.cell_size_m * g)


@dataclass(frozen=True, slots=True, kw_only=True)
class LayoutConfig:
    """Where things are: LKP, circular obstacles (known or not), shelters.

    Attributes:
        lkp_m: Last known position (x, y), m; ``None`` = the centre of the map ([M11] §VI).
        obstacle_centers_m: Obstacle centres, m (at most 10000; inside the map, checked by
            :class:`EnvConfig`).
        obstacle_radii_m: Obstacle radii, m, in (0, 1e9], one per centre.
        obstacle_known: Whether each obstacle is on the team's a-priori map (one bool per
            centre); empty = all known.
        shelters_m: Shelter positions, m ([M11] §IV-E; at most 10000).
    """

    lkp_m: tuple[float, float] | None = None
    obstacle_centers_m: tuple[tuple[float, float], ...] = ()
    obstacle_radii_m: tuple[float, ...] = ()
    obstacle_known: tuple[bool, ...] = ()
    shelters_m: tuple[tuple[float, float], ...] = ()

    def __post_init__(self) -> None:
        if self.lkp_m is not None:
            set_field(self, "lkp_m", check_points("lkp_m", [self.lkp_m], max_len=1)[0])
        centers = check_points("obstacle_centers_m", self.obstacle_centers_m, max_len=MAX_ITEMS)
        n = len(centers)
        radii = self.obstacle_radii_m
        if isinstance(radii, numbers.Real) and not isinstance(radii, bool | np.bool_):
            radii = (radii,)  # one obstacle may give its radius bare
        radii = check_reals("obstacle_radii_m", radii, max_len=MAX_ITEMS, lo=0.0, hi=1e9,
                            lo_open=True)  # fmt: skip
        if len(radii) != n:
            raise ValueError(
                f"obstacle_radii_m is invalid: needs one radius per obstacle centre ({n}), "
                f"got {len(radii)}"
            )
        known_in = self.obstacle_known
        bad_known = isinstance(known_in, str | bytes | dict | set) or not hasattr(
            known_in, "__len__"
        )
        known = () if bad_known else tuple(known_in)
        if not known and not bad_known:
            known = (True,) * n
        if bad_known or len(known) != n or not all(isinstance(k, bool | np.bool_) for k in known):
            raise ValueError(
                f"obstacle_known={known_in!r} is invalid: must be one bool per obstacle centre "
                f"({n}), or empty for all known"
            )
        set_field(self, "obstacle_centers_m", centers)
        set_field(self, "obstacle_radii_m", radii)
        set_field(self, "obstacle_known", tuple(bool(k) for k in known))
        set_field(
            self, "shelters_m", check_points("shelters_m", self.shelters_m, max_len=MAX_ITEMS)
        )

    @property
    def obstacles(self) -> Obstacles:
        """All obstacles with their a-priori known flags."""
        if not self.obstacle_centers_m:
            return Obstacles.empty()
        return Obstacles(
            np.asarray(self.obstacle_centers_m),
            np.asarray(self.obstacle_radii_m),
            np.asarray(self.obstacle_known, dtype=bool),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class TargetConfig:
    """The simulated lost person ([M11] §VI-A/B).

    Attributes:
        profile: Peer-group profile (speed PDF, Eq. (6) slope law) or its name in ``PROFILES``.
        head_start_s: Time from the LKP to the start of the search, s, in (0, 30 days].
        clue_period_s: A clue is dropped every this many seconds (first at this time), s, in
            [1, 30 days]; ``None`` = no clues. At most 1000 clues per episode.
        shelter_after_s: Shelter seeking starts at this time, s, in [0, 30 days];
            ``None`` = never.
        shelter_perception_m: A shelter this close is seen and walked to, m, in [0, 1e9].
        perturbation_period_s: Speed and heading are perturbed every this many seconds, s, in
            [1, 30 days].
        speed_jitter_3sigma: 3 sigma of the speed perturbation as a fraction of the nominal
            speed, in [0, 3] (the paper's 10 %: N(v, (0.1 v / 3)^2)).
        heading_jitter_3sigma_rad: 3 sigma of the heading shift, rad, in [0, pi] (the
            paper's 15 deg).
        target_speed_mps: Nominal speed, m/s, in [0, 20]; ``None`` draws it from the profile's
            PDF.
        target_heading_rad: Initial heading, rad (0 = east), in [-1e6, 1e6]; ``None`` draws
            it uniformly.
        slope_length_m: The person's speed follows the Eq. (6) law for the least-squares
            slope of the terrain over this distance ahead, m, in [1, 1000]; 40 m matches what
            the prediction averages over per propagation at the median speed.
    """

    profile: LostPersonProfile = CHILD_1_6
    head_start_s: float = 1800.0
    clue_period_s: float | None = 300.0
    shelter_after_s: float | None = 900.0
    shelter_perception_m: float = 250.0
    perturbation_period_s: float = 120.0
    speed_jitter_3sigma: float = 0.10
    heading_jitter_3sigma_rad: float = math.radians(15.0)
    target_speed_mps: float | None = None
    target_heading_rad: float | None = None
    slope_length_m: float = 40.0

    def __post_init__(self) -> None:
        prof = self.profile
        if isinstance(prof, str):
            if prof not in PROFILES:
                raise ValueError(f"profile={prof!r} is invalid: must be one of {tuple(PROFILES)}")
            set_field(self, "profile", PROFILES[prof])
        elif not isinstance(prof, LostPersonProfile):
            raise ValueError(
                f"profile is invalid: must be a LostPersonProfile or one of {tuple(PROFILES)}"
            )
        pos: dict[str, Any] = {"lo": 0.0, "lo_open": True, "hi": MAX_TIME_S}
        period: dict[str, Any] = {"lo": 1.0, "hi": MAX_TIME_S}
        set_field(self, "head_start_s", check_real("head_start_s", self.head_start_s, **pos))
        set_field(
            self,
            "slope_length_m",
            check_real("slope_length_m", self.slope_length_m, lo=1.0, hi=1e3),
        )
        set_field(
            self, "clue_period_s", check_optional("clue_period_s", self.clue_period_s, **period)
        )
        set_field(
            self,
            "shelter_after_s",
            check_optional("shelter_after_s", self.shelter_after_s, lo=0.0, hi=MAX_TIME_S),
        )
        set_field(
            self,
            "shelter_perception_m",
            check_real("shelter_perception_m", self.shelter_perception_m, lo=0.0, hi=1e9),
        )
        set_field(
            self,
            "perturbation_period_s",
            check_real("perturbation_period_s", self.perturbation_period_s, **period),
        )
        set_field(
            self,
            "speed_jitter_3sigma",
            check_real("speed_jitter_3sigma", self.speed_jitter_3sigma, lo=0.0, hi=3.0),
        )
        set_field(
            self,
            "heading_jitter_3sigma_rad",
            check_real(
                "heading_jitter_3sigma_rad", self.heading_jitter_3sigma_rad, lo=0.0, hi=math.pi
            ),
        )
        set_field(
            self,
            "target_speed_mps",
            check_optional("target_speed_mps", self.target_speed_mps, lo=0.0, hi=20.0),
        )
        set_field(
            self,
            "target_heading_rad",
            check_optional("target_heading_rad", self.target_heading_rad, lo=-1e6, hi=1e6),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class RobotConfig:
    """The search team ([M11] §IV-A, §VI-A/B).

    Attributes:
        n_robots: Team size, in [1, 1000]; agents ``robot_0 ... robot_{n-1}``.
        robot_speed_mps: Maximum speed, m/s, in (0, 100].
        target_detection_radius_m: The target is detected within this range, m, in (0, 1e6].
        clue_detection_radius_m: A clue is found within this range, m, in (0, 1e6].
        obstacle_contact_m: An unknown obstacle becomes known to the whole team when a robot
            passes within this distance of its boundary, m, in [0, 1e6].
        action_type: ``"continuous"`` (velocity fraction) or ``"discrete"`` (8 headings +
            stay).
        initial_deployment: ``"curves"`` (§IV-A, :mod:`wisar_env.deployment`) or ``"lkp"``.
    """

    n_robots: int = 19
    robot_speed_mps: float = 1.4
    target_detection_radius_m: float = 10.0
    clue_detection_radius_m: float = 3.0
    obstacle_contact_m: float = 1.0
    action_type: ActionType = "continuous"
    initial_deployment: Deployment = "curves"

    def __post_init__(self) -> None:
        pos: dict[str, Any] = {"lo": 0.0, "lo_open": True, "hi": 1e6}
        set_field(self, "n_robots", check_int("n_robots", self.n_robots, lo=1, hi=1000))
        set_field(
            self,
            "robot_speed_mps",
            check_real("robot_speed_mps", self.robot_speed_mps, lo=0.0, lo_open=True, hi=100.0),
        )
        for name in ("target_detection_radius_m", "clue_detection_radius_m"):
            set_field(self, name, check_real(name, getattr(self, name), **pos))
        set_field(
            self,
            "obstacle_contact_m",
            check_real("obstacle_contact_m", self.obstacle_contact_m, lo=0.0, hi=1e6),
        )
        check_choice("action_type", self.action_type, ("continuous", "discrete"))
        check_choice("initial_deployment", self.initial_deployment, ("curves", "lkp"))


@dataclass(frozen=True, slots=True, kw_only=True)
class EpisodeConfig:
    """Time keeping of the search.

    Attributes:
        decision_dt_s: One env step, s, in [0.1, 86400]; the paper's heading-update period.
        time_limit_s: Search duration from the head start, s, in [1, 30 days]; truncation at
            ``head_start_s + time_limit_s``. At most 100000 steps per episode.
        propagation_period_s: The curves are propagated every this many seconds after the
            head start (at the first step end at or after each multiple), s, in
            [0.1, 30 days].
        clue_drop_time_known: Whether a found clue tells its drop time (§III-D).
    """

    decision_dt_s: float = 30.0
    time_limit_s: float = 7200.0
    propagation_period_s: float = 300.0
    clue_drop_time_known: bool = False

    def __post_init__(self) -> None:
        set_field(
            self,
            "decision_dt_s",
            check_real("decision_dt_s", self.decision_dt_s, lo=0.1, hi=86_400.0),
        )
        set_field(
            self,
            "time_limit_s",
            check_real("time_limit_s", self.time_limit_s, lo=1.0, hi=MAX_TIME_S),
        )
        set_field(
            self,
            "propagation_period_s",
            check_real("propagation_period_s", self.propagation_period_s, lo=0.1, hi=MAX_TIME_S),
        )
        set_field(
            self,
            "clue_drop_time_known",
            check_bool("clue_drop_time_known", self.clue_drop_time_known),
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class ObservationConfig:
    """Shape and scaling of the observations (see docs/env.md).

    Attributes:
        n_obs_rays: Angles at which each curve is resampled for the observation, in [3, 4096].
        n_obs_obstacles: Nearest known obstacles observed, in [0, 256].
        n_obs_teammates: ``None`` (default): every teammate's relative position, in index
            order (the observation grows with ``n_robots``); ``k`` in [0, 256]: the ``k``
            nearest teammates as (x, y, present), nearest first, zero-padded, so one policy
            fits any team size.
        obs_clip: Every observation entry is clipped to ``[-obs_clip, obs_clip]``, in
            (1, 1e6].
    """

    n_obs_rays: int = 16
    n_obs_obstacles: int = 4
    n_obs_teammates: int | None = None
    obs_clip: float = 10.0

    def __post_init__(self) -> None:
        set_field(self, "n_obs_rays", check_int("n_obs_rays", self.n_obs_rays, lo=3, hi=4096))
        set_field(
            self,
            "n_obs_obstacles",
            check_int("n_obs_obstacles", self.n_obs_obstacles, lo=0, hi=256),
        )
        set_field(
            self,
            "n_obs_teammates",
            check_optional_int("n_obs_teammates", self.n_obs_teammates, lo=0, hi=256),
        )
        set_field(
            self, "obs_clip", check_real("obs_clip", self.obs_clip, lo=1.0, lo_open=True, hi=1e6)
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class RewardConfig:
    """Weights of the shared team reward (:mod:`wisar_env.rewards`).

    Attributes:
        w_find: Reward when the target is detected, in [-1e6, 1e6] (so are the other weights).
        w_clue: Reward per newly found clue.
        w_time: Cost per step.
        w_coverage: Weight of the coverage shaping term; 0 skips its computation.
        coverage_cell_m: Cell size of the coverage density grid, m, in [0.1, 1e6] (at most
            2**22 cells over the map when ``w_coverage != 0``).
        coverage_decay: At each prediction change the swept fraction of every cell is
            multiplied by this, in [0, 1] (negative information fades as the person moves).
        coverage_credit: How much of the coverage term each robot gets for its own sweep, in
            [0, 1]: 0 (default) pays every robot the team's newly swept mass; 1 pays robot i
            ``n`` times its own share (the mass it swept first); between, a mix. The team's
            total is the same for every value (:func:`wisar_env.rewards.robot_rewards`).
    """

    w_find: float = 10.0
    w_clue: float = 1.0
    w_time: float = 0.01
    w_coverage: float = 0.0
    coverage_cell_m: float = 30.0
    coverage_decay: float = 0.5
    coverage_credit: float = 0.0

    def __post_init__(self) -> None:
        for name in ("w_find", "w_clue", "w_time", "w_coverage"):
            set_field(self, name, check_real(name, getattr(self, name), lo=-1e6, hi=1e6))
        set_field(
            self,
            "coverage_cell_m",
            check_real("coverage_cell_m", self.coverage_cell_m, lo=0.1, hi=1e6),
        )
        set_field(
            self,
            "coverage_decay",
            check_real("coverage_decay", self.coverage_decay, lo=0.0, hi=1.0),
        )
        set_field(
            self,
            "coverage_credit",
            check_real("coverage_credit", self.coverage_credit, lo=0.0, hi=1.0),
        )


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
        from wisar_env.terrain import validate_layout

        hm = self.terrain.extent_proxy()
        try:
            validate_layout(hm, self.layout.obstacles, np.asarray(self.layout.shelters_m), self.lkp)
        except ValueError as exc:
            raise ValueError(f"layout is invalid: {exc}") from None
        if self.robots.target_detection_radius_m < self.robots.clue_detection_radius_m:
            raise ValueError(
                "target_detection_radius_m is invalid: must be >= clue_detection_radius_m "
                f"({self.robots.clue_detection_radius_m})"
            )
        self._check_budgets()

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
