"""The sub-configs of the search: the team, its clock, its observations and its reward.

Part of :class:`~wisar_env.config.EnvConfig` (re-exported by :mod:`wisar_env.config`). Every
field is checked at construction: a bad value raises ``ValueError`` naming the field and the
allowed range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from wisar_env._checks import (
    check_bool,
    check_choice,
    check_int,
    check_optional_int,
    check_real,
    set_field,
)
from wisar_env.config_limits import MAX_TIME_S
from wisar_env.models import DETECTORS

__all__ = ["EpisodeConfig", "ObservationConfig", "RewardConfig", "RobotConfig"]

ActionType = Literal["continuous", "discrete"]
Deployment = Literal["curves", "lkp"]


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
        detection: How the target is detected: ``"disc"`` (certain within
            ``target_detection_radius_m``) or ``"lateral_range"`` (Koopman's inverse-cube
            law with sweep width ``sweep_width_m``, :mod:`wisar_env.core.detection`), or any
            name of :data:`wisar_env.models.DETECTORS`. Clues and obstacles keep their discs.
        sweep_width_m: The sweep width ``W`` of ``"lateral_range"`` detection, m, in
            (0, 1e6] (unused with ``"disc"``).
    """

    n_robots: int = 19
    robot_speed_mps: float = 1.4
    target_detection_radius_m: float = 10.0
    clue_detection_radius_m: float = 3.0
    obstacle_contact_m: float = 1.0
    action_type: ActionType = "continuous"
    initial_deployment: Deployment = "curves"
    detection: str = "disc"
    sweep_width_m: float = 20.0

    def __post_init__(self) -> None:
        pos: dict[str, Any] = {"lo": 0.0, "lo_open": True, "hi": 1e6}
        set_field(self, "n_robots", check_int("n_robots", self.n_robots, lo=1, hi=1000))
        set_field(
            self,
            "robot_speed_mps",
            check_real("robot_speed_mps", self.robot_speed_mps, lo=0.0, lo_open=True, hi=100.0),
        )
        for name in ("target_detection_radius_m", "clue_detection_radius_m", "sweep_width_m"):
            set_field(self, name, check_real(name, getattr(self, name), **pos))
        set_field(
            self,
            "obstacle_contact_m",
            check_real("obstacle_contact_m", self.obstacle_contact_m, lo=0.0, hi=1e6),
        )
        check_choice("action_type", self.action_type, ("continuous", "discrete"))
        check_choice("initial_deployment", self.initial_deployment, ("curves", "lkp"))
        check_choice("detection", self.detection, tuple(DETECTORS))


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
