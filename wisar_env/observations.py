"""Per-agent observation vectors, the global state, and their spaces.

Every agent observes one flat float32 vector; every robot of every search is written by one
compiled kernel call (:func:`wisar_env.core.observe.observe_batch`, which the env also runs,
for its one search; the team state by :func:`~wisar_env.core.observe.team_state_batch`),
and the env splits the (n, D) array into its dict. The policy sees only what a real team
knows (robot poses, curves, LKP / clue origin, known obstacles, shelters, clues found, time),
never the target or the unknown obstacles.

Normalisation (``L`` = ``obs_scale_m`` = half the map diagonal; relative = other minus own):

=============  ==========================  =================================================
slice          entries                     scaling
=============  ==========================  =================================================
position       own (x, y)                  (p - map centre) / (map width / 2, height / 2)
velocity       own mean velocity           v / robot_speed_mps
curves         R x K x (x, y)              (curve point - p) / L; R = n_obs_rays angles
                                           ``2 pi i / R`` (absolute), K contours, inner first
origin         (x, y)                      (curve origin - p) / L (LKP, or the last clue)
teammates      (n - 1) x (x, y)            (p_j - p) / L, j in index order without self;
               or k x (x, y, present)      with ``n_obs_teammates = k``: the k nearest,
                                           nearest first, 0 pad (size independent of n)
obstacles      n_o x (x, y, r, present)    nearest known, by boundary distance; / L; 0 pad
shelter        (x, y, present)             nearest shelter, / L
time           3                           search time / time_limit_s; time to next
                                           propagation / propagation_period_s; time since
                                           the origin time / time_limit_s
clues          (count, x, y, present)      clues found / 10; last found clue (- p) / L
=============  ==========================  =================================================

Everything is finally clipped to ``[-obs_clip, obs_clip]`` (10 by default), the bounds of the
Box, so an observation always lies in its space (values stay well inside in practice).
The size does not depend on the model's ray count, and with ``n_obs_teammates`` set not on
the team size either.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from wisar_env.config import EnvConfig

__all__ = ["ObservationLayout"]

F64 = NDArray[np.float64]
_N_TIME = 3


def _slices(parts: list[tuple[str, int]]) -> tuple[MappingProxyType[str, slice], int]:
    out: dict[str, slice] = {}
    i = 0
    for name, size in parts:
        out[name] = slice(i, i + size)
        i += size
    return MappingProxyType(out), i


def _layout_from_fields(kw: dict[str, Any]) -> ObservationLayout:
    kw = dict(kw)
    kw["slices"] = MappingProxyType(dict(kw["slices"]))
    kw["state_slices"] = MappingProxyType(dict(kw["state_slices"]))
    return ObservationLayout(**kw)


@dataclass(frozen=True, slots=True, eq=False)
class ObservationLayout:
    """Constants of the observation and state vectors of one scenario.

    Attributes:
        slices: Name -> slice of the per-agent vector (see the module table).
        size: Length D of the per-agent vector.
        state_slices: Name -> slice of the global state vector.
        state_size: Its length.
        n_robots, n_obs_rays, n_contours, n_obs_obstacles, max_clues: Shape constants.
        n_obs_teammates: Nearest teammates observed (None: all, in index order).
        clip: Bound of every entry.
        scale_m: ``L``, half the map diagonal, m.
        centre_m, half_size_m: (2,) map centre and half extent, m.
        speed_mps, time_limit_s, period_s, head_start_s: Scaling constants.
        n_all_obstacles: All obstacles of the layout (state slots).
        n_shelters: Shelters of the layout.
    """

    slices: MappingProxyType[str, slice]
    size: int
    state_slices: MappingProxyType[str, slice]
    state_size: int
    n_robots: int
    n_obs_rays: int
    n_contours: int
    n_obs_obstacles: int
    n_obs_teammates: int | None
    max_clues: int
    clip: float
    scale_m: float
    centre_m: F64
    half_size_m: F64
    speed_mps: float
    time_limit_s: float
    period_s: float
    head_start_s: float
    n_all_obstacles: int
    n_shelters: int

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle / deepcopy support (``MappingProxyType`` itself cannot be pickled)."""
        kw = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        kw["slices"], kw["state_slices"] = dict(self.slices), dict(self.state_slices)
        return (_layout_from_fields, (kw,))

    @classmethod
    def from_config(cls, cfg: EnvConfig) -> ObservationLayout:
        """The layout of a scenario (shapes from the config alone)."""
        n = cfg.robots.n_robots
        r, k, n_o = (
            cfg.observation.n_obs_rays,
            len(cfg.prediction.levels),
            cfg.observation.n_obs_obstacles,
        )
        n_t = cfg.observation.n_obs_teammates
        mates = 2 * (n - 1) if n_t is None else 3 * n_t
        sl, size = _slices([
            ("position", 2), ("velocity", 2), ("curves", r * k * 2), ("origin", 2),
            ("teammates", mates), ("obstacles", 4 * n_o), ("shelter", 3), ("time", _N_TIME),
            ("clues", 4),
        ])  # fmt: skip
        m, s_n = len(cfg.layout.obstacle_radii_m), len(cfg.layout.shelters_m)
        ssl, ssize = _slices([
            ("positions", 2 * n), ("velocities", 2 * n), ("curves", r * k * 2), ("origin", 2),
            ("obstacles", 4 * m), ("shelters", 2 * s_n), ("clues", 3 * cfg.max_clues),
            ("time", _N_TIME),
        ])  # fmt: skip
        xmin, xmax, ymin, ymax = cfg.terrain.extent_m
        return cls(
            slices=sl, size=size, state_slices=ssl, state_size=ssize, n_robots=n,
            n_obs_rays=r, n_contours=k, n_obs_obstacles=n_o, n_obs_teammates=n_t,
            max_clues=cfg.max_clues,
            clip=cfg.observation.obs_clip, scale_m=cfg.obs_scale_m,
            centre_m=np.array([(xmin + xmax) / 2, (ymin + ymax) / 2]),
            half_size_m=np.array([max((xmax - xmin) / 2, 1e-9), max((ymax - ymin) / 2, 1e-9)]),
            speed_mps=cfg.robots.robot_speed_mps, time_limit_s=cfg.episode.time_limit_s,
            period_s=cfg.episode.propagation_period_s, head_start_s=cfg.target.head_start_s,
            n_all_obstacles=m, n_shelters=s_n,
        )  # fmt: skip

    def observation_space(self) -> spaces.Box:
        """``Box(-clip, clip, (D,), float32)``."""
        return spaces.Box(-self.clip, self.clip, (self.size,), np.float32)

    def state_space(self) -> spaces.Box:
        """``Box(-clip, clip, (state_size,), float32)``."""
        return spaces.Box(-self.clip, self.clip, (self.state_size,), np.float32)
