"""The sub-configs of the search area and the lost person: terrain, layout, target.

Part of :class:`~wisar_env.config.EnvConfig` (re-exported by :mod:`wisar_env.config`). Every
field is checked at construction: a bad value raises ``ValueError`` naming the field and the
allowed range. Positions are map coordinates in metres (x east, y north).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wisar_env._checks import (
    check_choice,
    check_int,
    check_optional,
    check_optional_int,
    check_points,
    check_real,
    check_reals,
    set_field,
)
from wisar_env.behaviour import FEATURES_PER_TYPE, StrategyMix, mix_for
from wisar_env.config_limits import MAX_ITEMS, MAX_TERRAIN_BYTES, MAX_TIME_S
from wisar_env.lost_person import (
    CHILD_1_6,
    PROFILES,
    LostPersonProfile,
    SpeedPDF,
)
from wisar_env.models import PERSON_MODELS
from wisar_env.profile_files import load_profile
from wisar_env.terrain import DEFAULT_CELL_SIZE_M, DEFAULT_SHAPE, HeightMap, Obstacles

__all__ = ["LayoutConfig", "TargetConfig", "TerrainConfig"]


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
        terrain_seeds: Several procedural terrains, one per seed (each the map
            ``terrain_seed=s`` gives): search slot ``i`` of a batch runs every episode on
            ``terrain_seeds[i % G]`` (a single env is slot 0). Empty: one terrain.
        terrain_pool: ``K`` > 0: a pool of ``K`` procedural terrains, seeds ``terrain_seed``
            .. ``terrain_seed + K - 1``, generated once; every episode draws one, uniformly,
            from its own terrain stream at reset. 0: no pool.
        pool_roughness: Roughness settings of the pool (``terrain_pool`` only): the pool's
            terrain of seed ``s`` is generated with ``pool_roughness[s % R]`` instead of
            ``roughness`` (each in [1, 4]); empty: every pool terrain has ``roughness``.

    A terrain stack (either of the last two) holds ``G`` or ``K`` maps of ``rows x cols``
    float64 heights in memory, shared by every search: at most
    :data:`~wisar_env.config_limits.MAX_TERRAIN_BYTES` (8 GiB; the paper's 513 x 513 grid is
    2.1 MB a terrain).
    """

    grid_shape: tuple[int, int] = DEFAULT_SHAPE
    cell_size_m: float = DEFAULT_CELL_SIZE_M
    relief_m: float = 250.0
    roughness: float = 3.0
    terrain_seed: int | None = 0
    heightmap: HeightMap | None = None
    terrain_seeds: tuple[int, ...] = ()
    terrain_pool: int = 0
    pool_roughness: tuple[float, ...] = ()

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
        self._check_stack()
        self._check_pool_roughness()

    def _check_stack(self) -> None:
        """``terrain_seeds`` / ``terrain_pool``: valid, not both, procedural, within memory."""
        seeds = self.terrain_seeds
        if isinstance(seeds, str | bytes) or not hasattr(seeds, "__iter__"):
            raise ValueError(f"terrain_seeds={seeds!r} is invalid: must be a sequence of ints")
        seeds = tuple(check_int(f"terrain_seeds[{i}]", s, lo=0, hi=2**63 - 1)
                      for i, s in enumerate(seeds))  # fmt: skip
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"terrain_seeds={list(seeds)} is invalid: the seeds must differ")
        set_field(self, "terrain_seeds", seeds)
        rows, cols = self.grid_shape
        cap = MAX_TERRAIN_BYTES // (8 * rows * cols)
        pool = check_int("terrain_pool", self.terrain_pool, lo=0, hi=cap)
        set_field(self, "terrain_pool", pool)
        if len(seeds) > cap:
            raise ValueError(
                f"terrain_seeds has {len(seeds)} seeds: at most {cap} terrains of "
                f"{rows} x {cols} cells fit in {MAX_TERRAIN_BYTES // 2**30} GiB"
            )
        if not (seeds or pool):
            return
        name = "terrain_seeds" if seeds else "terrain_pool"
        if seeds and pool:
            raise ValueError("terrain_seeds and terrain_pool are invalid together: give one")
        if self.heightmap is not None or self.relief_m == 0.0:
            raise ValueError(
                f"{name} is invalid with a user heightmap or relief_m=0: it stacks procedural "
                "terrains"
            )
        if pool and self.terrain_seed is None:
            raise ValueError(
                "terrain_pool is invalid with terrain_seed=None: terrain_seed is the pool's "
                "first seed"
            )
        if pool and self.terrain_seed + pool - 1 > 2**63 - 1:  # type: ignore[operator]
            raise ValueError(f"terrain_pool={pool} is invalid: its seeds pass 2**63 - 1")

    def _check_pool_roughness(self) -> None:
        mix = self.pool_roughness
        if isinstance(mix, str | bytes) or not hasattr(mix, "__iter__") or len(mix) > 64:
            raise ValueError(
                f"pool_roughness={mix!r} is invalid: must be a sequence of at most 64 "
                "roughness values in [1, 4]"
            )
        mix = tuple(check_real(f"pool_roughness[{i}]", r, lo=1.0, hi=4.0)
                    for i, r in enumerate(mix))  # fmt: skip
        set_field(self, "pool_roughness", mix)
        if mix and not self.terrain_pool:
            raise ValueError(
                "pool_roughness is invalid without terrain_pool: it sets the roughness of the "
                "pool's terrains"
            )

    def roughness_of(self, seed: int) -> float:
        """The roughness of the procedural terrain of ``seed`` in this config's stack."""
        mix = self.pool_roughness
        return mix[seed % len(mix)] if mix else self.roughness

    @property
    def stack_seeds(self) -> tuple[int, ...]:
        """The seeds of the terrain stack (empty when the scenario has one terrain)."""
        if self.terrain_pool:
            first = self.terrain_seed
            assert first is not None
            return tuple(range(first, first + self.terrain_pool))
        return self.terrain_seeds

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the map, m, without generating it."""
        if self.heightmap is not None:
            return self.heightmap.extent_m
        rows, cols = self.grid_shape
        hx, hy = (cols - 1) * self.cell_size_m / 2.0, (rows - 1) * self.cell_size_m / 2.0
        return (-hx, hx, -hy, hy)

    def extent_fields(self, points_m: ArrayLike = ()) -> str:
        """The fields that set the map's extent, as a user gives them, and the smallest
        ``cell_size_m`` whose procedural map holds ``points_m`` (for error messages)."""
        if self.heightmap is not None:
            hm = self.heightmap
            return (
                f"heightmap (shape {tuple(hm.shape)}, cell size {hm.cell_size_m:.6g} m; "
                "grid_shape and cell_size_m do not apply to a heightmap)"
            )
        rows, cols = self.grid_shape
        pts = np.abs(np.asarray(points_m, dtype=np.float64).reshape(-1, 2))
        need = ""
        if pts.size:
            cell = float(
                max(pts[:, 0].max() / ((cols - 1) / 2), pts[:, 1].max() / ((rows - 1) / 2))
            )
            need = f"; the layout needs cell_size_m >= {cell:.6g} on this grid"
        return (
            f"grid_shape={(rows, cols)} and cell_size_m={self.cell_size_m:.6g} (a map "
            f"(cols - 1) x cell_size_m wide and (rows - 1) x cell_size_m high about (0, 0){need})"
        )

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
                f"obstacle_centers_m / obstacle_radii_m are invalid together: {n} centres but "
                f"{len(radii)} radii (one radius per centre: change both, and obstacle_known)"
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
        profile: Peer-group profile (speed PDF, Eq. (6) slope law), its name in ``PROFILES``
            or a ``.toml`` / ``.json`` profile file (:func:`~wisar_env.profile_files.load_profile`):
            the team's belief, from which the prediction is built (and, without
            ``person_profile``, the simulated person too).
        person_profile: The profile the simulated person follows instead (or its name in
            ``PROFILES``, or a profile file): its speed PDF (the nominal speed drawn at
            reset), its slope law and its direction prior, while the prediction keeps
            ``profile`` (a misspecified belief). ``None``: ``profile``. Shelter seeking
            follows ``shelter_after_s`` below for either profile (a profile's own
            ``shelter_after_s`` is not used).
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
        person_model: How the simulated person moves. ``"predictor"`` (default): by the
            Eq. (6) law the prediction assumes, with the paper's perturbations.
            ``"behavioural"``: it does not obey the predictor: at every perturbation it picks
            one of six reorientation strategies (:mod:`wisar_env.behaviour`) and walks at
            Tobler's hiking speed; the prediction is not told. Any name of
            :data:`wisar_env.models.PERSON_MODELS` (a registered model of one's own too).
        strategy_mix: The behavioural person's strategy probabilities (a
            :class:`~wisar_env.behaviour.StrategyMix`, a mapping of its field names or six
            probabilities in its field order); ``None`` = the mix of the followed profile's
            name in :data:`~wisar_env.behaviour.STRATEGY_MIXES` (the default mix for a name
            not listed). Only read with ``person_model="behavioural"``.
        feature_segments_m: The behavioural person's linear features as ``(x0, y0, x1, y1)``
            segments, m (at most 192, coordinates in [-1e9, 1e9]; a segment starting where
            the one before ends continues its polyline), used on every terrain instead of
            those derived from the heights; empty = derived.
    """

    profile: LostPersonProfile = CHILD_1_6
    person_profile: LostPersonProfile | None = None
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
    person_model: str = "predictor"
    strategy_mix: StrategyMix | None = None
    feature_segments_m: tuple[tuple[float, float, float, float], ...] = ()

    def __post_init__(self) -> None:
        self._check_features()
        set_field(
            self,
            "person_model",
            check_choice("person_model", self.person_model, tuple(PERSON_MODELS)),
        )
        set_field(self, "strategy_mix", _strategy_mix(self.strategy_mix))
        set_field(self, "profile", _profile("profile", self.profile))
        if self.person_profile is not None:
            set_field(self, "person_profile", _profile("person_profile", self.person_profile))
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

    @property
    def person(self) -> LostPersonProfile:
        """The profile the simulated person follows: ``person_profile``, else ``profile``."""
        return self.profile if self.person_profile is None else self.person_profile

    @property
    def person_speed_pdf(self) -> SpeedPDF:
        """The speed PDF the simulated person's nominal speed is drawn from (the evaluator's
        episode grid takes its target speeds from it)."""
        return self.person.speed_pdf

    def _check_features(self) -> None:
        name, cap = "feature_segments_m", 3 * FEATURES_PER_TYPE
        segs = self.feature_segments_m
        if isinstance(segs, np.ndarray) and segs.ndim == 2 and segs.shape[0] == 0:
            segs = ()
        if isinstance(segs, str | bytes | dict) or not hasattr(segs, "__len__"):
            raise ValueError(f"{name}={segs!r} is invalid: must be a sequence of (x0, y0, x1, y1)")
        if len(segs) > cap:
            raise ValueError(f"{name} is invalid: at most {cap} segments, got {len(segs)}")
        out = tuple(check_reals(f"{name}[{i}]", seg, min_len=4, max_len=4, lo=-1e9, hi=1e9)
                    for i, seg in enumerate(segs))  # fmt: skip
        set_field(self, name, out)

    @property
    def mix(self) -> StrategyMix:
        """The behavioural person's strategy mix: ``strategy_mix``, else that of the profile
        it follows (:attr:`person`)."""
        return self.strategy_mix if self.strategy_mix is not None else mix_for(self.person.name)


def _profile(name: str, value: Any) -> LostPersonProfile:
    """``value`` as a profile: itself, the one of that name in ``PROFILES``, or the one a
    ``.toml`` / ``.json`` profile file holds (:func:`~wisar_env.profile_files.load_profile`;
    parsed, no code runs)."""
    if isinstance(value, str):
        if value in PROFILES:
            return PROFILES[value]
        if value.lower().endswith((".toml", ".json")):
            try:
                return load_profile(value)
            except (OSError, ValueError) as exc:
                raise ValueError(f"{name}={value!r} is invalid: {exc}") from exc
        raise ValueError(
            f"{name}={value!r} is invalid: must be one of {tuple(PROFILES)} or a .toml / .json "
            "profile file"
        )
    if not isinstance(value, LostPersonProfile):
        raise ValueError(
            f"{name} is invalid: must be a LostPersonProfile, one of {tuple(PROFILES)} or a "
            ".toml / .json profile file"
        )
    return value


def _strategy_mix(value: Any) -> StrategyMix | None:
    """``strategy_mix`` as a :class:`~wisar_env.behaviour.StrategyMix` (or None): itself, a
    mapping of its six field names, or six probabilities in its field order (as ``--set``
    and a saved config give them)."""
    names = [f.name for f in dataclasses.fields(StrategyMix)]
    if value is None or isinstance(value, StrategyMix):
        return value
    if isinstance(value, Mapping) and set(value) == set(names):
        return StrategyMix(**{k: value[k] for k in names})
    if isinstance(value, Sequence) and not isinstance(value, str) and len(value) == len(names):
        return StrategyMix(**dict(zip(names, value, strict=True)))
    raise ValueError(
        f"strategy_mix={value!r} is invalid: must be a wisar_env.behaviour.StrategyMix, a "
        f"mapping of {names} or six probabilities in that order, or None"
    )
