"""The scalar reference simulator of one search ([M11] §IV, §VI-A): the tests' oracle.

:class:`ReferenceWorld` is the first version's simulator, written search by search with the
scalar person of :mod:`tests.oracle.person`. Nothing in the package steps it (the env, the
evaluator and training run on :mod:`wisar_env.core`); it lives with the tests because it is
an independent second implementation of the same rules, and the tests check the core
against it (the same events every step, positions within 1e-9 m over whole episodes). Its
:class:`ReferenceState` and :class:`ReferenceEvents` are its own records, with the field
names of :class:`~wisar_env.world.World`'s state and events, so that a test reads both the
same way.

Time t = 0 is when the person was at the LKP. :meth:`ReferenceWorld.reset`
simulates the person over the head start ``[0, T_hs]`` (clues dropped meanwhile), builds the
curves at ``T_hs`` and deploys the robots. :meth:`ReferenceWorld.step` advances one decision
interval:

1. robots move straight at their commanded velocities, clamped to the map; a robot whose
   path would enter an obstacle stops on its boundary and slides along the tangent for the
   rest of the step (the inward velocity component removed), so it is never inside one
   (:func:`tests.oracle.motion.move_robots`, the oracle's own);
2. the person moves (:func:`tests.oracle.person.advance_target`);
3. detection is exact over the swept motion (:func:`~wisar_env.geometry.first_contact_times`):
   the target within ``target_detection_radius_m``, clues within ``clue_detection_radius_m``,
   and unknown obstacles within ``obstacle_contact_m`` of their boundary (they become known
   to the whole team);
4. the prediction changes: a newly known obstacle re-wraps the rays, a found clue relocates
   the curves at once (§III-D), and every ``propagation_period_s`` after ``T_hs`` they are
   propagated (§III-A/B); ``prediction_version`` counts the changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from tests.oracle.motion import (
    Grid,
    PersonState,
    lognormal_speed_table,
    move_robots,
    speed_table,
    sweep_coverage,
)
from wisar_env.config import EnvConfig
from wisar_env.contours import Curves, contour_polylines
from wisar_env.deployment import allocate_robots, deployment_positions
from wisar_env.geometry import (
    NEVER,
    first_contact_times,
    place_outside,
)
from wisar_env.lost_person import BoundedLognormalSpeedPDF
from wisar_env.prediction import IsoprobabilityModel
from wisar_env.seeding import Streams
from wisar_env.terrain import HeightMap, Obstacles

from .person import TargetMove, TargetWorld, advance_target, init_target

__all__ = ["ReferenceEvents", "ReferenceState", "ReferenceWorld"]

F64 = NDArray[np.float64]
_EPS_M = 1e-6  # stand-off from an obstacle boundary after a contact, m
_FAR_M = 1e15  # position of empty broad-phase slots, m
_NO_INDEX = np.zeros(0, dtype=np.intp)
_NO_TIMES = np.zeros(0)


def _dist(points_m: F64, refs_m: F64) -> F64:
    """(n, S) distances between points and references (C-contiguous (., 2) float64)."""
    zp = np.ascontiguousarray(points_m).view(np.complex128)  # (n, 1)
    zr = refs_m.view(np.complex128).ravel()  # (S,)
    return np.abs(zp - zr)


@dataclass(eq=False)
class ReferenceState:
    """Everything the reference simulator knows, refreshed in place. Units m, s, m/s.

    Attributes:
        t_s: Current time (t = 0 at the LKP).
        head_start_s: ``T_hs``, start of the search.
        heightmap: Terrain.
        lkp_m: (2,) original LKP.
        robots_m, robot_vel_mps: (n, 2) positions and mean velocities over the last step.
        target_m: (2,) true target position; ``target_found``, ``target_sheltered`` flags.
        clues_m, clue_drop_s, clue_found: (c, 2), (c,), (c,) all clues dropped so far.
        obstacles: All obstacles; ``known`` flags updated as the team discovers them.
        shelters_m: (m, 2) shelters.
        curves: Current prediction; ``prediction_version`` counts its changes.
        robot_trail_m: One (n, 2) array per step, starting with the deployment.
        target_trail_m: (2,) positions from t = 0, one per motion knot.
        step_count, found_time_s, clue_found_s, last_clue_m: Steps taken, the find time,
            (c,) the clues' find times, the last clue found.
        target: The person.
        swept_frac: The coverage grid's swept fractions (with a coverage reward).
    """

    t_s: float
    head_start_s: float
    heightmap: HeightMap
    lkp_m: F64
    robots_m: F64
    robot_vel_mps: F64
    target_m: F64
    target_found: bool
    target_sheltered: bool
    clues_m: F64
    clue_drop_s: F64
    clue_found: NDArray[np.bool_]
    obstacles: Obstacles
    shelters_m: F64
    curves: Curves
    prediction_version: int
    robot_trail_m: list[F64] = field(default_factory=list)
    target_trail_m: list[F64] = field(default_factory=list)
    step_count: int = 0
    found_time_s: float = math.nan
    clue_found_s: F64 = field(default_factory=lambda: np.zeros(0))
    last_clue_m: F64 | None = None
    target: PersonState | None = None
    swept_frac: F64 | None = None


@dataclass(frozen=True, slots=True)
class ReferenceEvents:
    """What happened during one step (the inputs of the reward terms)."""

    found: bool
    new_clues: int
    discovered: int
    prediction_changed: bool
    coverage_gain: float
    coverage_shares: F64 = field(default_factory=lambda: np.zeros(0))  # (n,) parts of the gain


class ReferenceWorld:
    """Scalar simulator of one scenario; :meth:`reset` then :meth:`step` repeatedly."""

    def __init__(self, config: EnvConfig) -> None:
        self.config = config
        self._terrain_cache: dict[tuple[Any, ...], HeightMap] = {}
        self._model_cache: dict[int, IsoprobabilityModel] = {}
        self._all_obstacles = config.layout.obstacles
        self._centers = np.ascontiguousarray(self._all_obstacles.centers_m)
        self._radii = np.ascontiguousarray(self._all_obstacles.radii_m)
        self._shelters = np.asarray(config.layout.shelters_m, dtype=np.float64).reshape(-1, 2)
        cap = config.max_clues
        self._clue_xy = np.zeros((cap, 2))
        self._clue_t = np.zeros(cap)
        self._clue_found = np.zeros(cap, dtype=bool)
        self._clue_found_t = np.full(cap, math.nan)
        self._n_clues = 0
        # broad phase over [obstacles | target | clue slots]: reference points and radii
        # (obstacle contact covers the motion test too; empty clue slots lie far away)
        m = self._radii.shape[0]
        self._obs_within = self._radii + config.robots.obstacle_contact_m
        self._clue_within = np.full(cap, config.robots.clue_detection_radius_m)
        self._refs = np.full((m + 1 + cap, 2), _FAR_M)
        self._refs[:m] = self._centers
        self._within = np.concatenate([self._obs_within, [0.0], self._clue_within])
        pdf = config.target.person_speed_pdf
        if isinstance(pdf, BoundedLognormalSpeedPDF):
            self._quantiles = lognormal_speed_table(pdf.median_mps, pdf.log_std, pdf.upper_mps)
        else:
            self._quantiles = speed_table(pdf.mean_mps, pdf.std_mps, pdf.lower_mps,
                                          pdf.upper_mps)  # fmt: skip
        self._no_shares = np.zeros(config.robots.n_robots)
        self._no_shares.flags.writeable = False
        self.state: ReferenceState | None = None

    # ----------------------------------------------------------------- set-up
    def heightmap(self, streams: Streams) -> HeightMap:
        """The episode's terrain (cached when it does not depend on the episode)."""
        tc = self.config.terrain
        if tc.heightmap is not None:
            return tc.heightmap
        if tc.relief_m == 0.0:
            key: tuple[Any, ...] = ("flat", tc.grid_shape, tc.cell_size_m)
            if key not in self._terrain_cache:
                self._terrain_cache[key] = HeightMap.flat(tc.grid_shape, tc.cell_size_m)
            return self._terrain_cache[key]
        gen: dict[str, Any] = {
            "shape": tc.grid_shape, "cell_size_m": tc.cell_size_m, "relief_m": tc.relief_m,
            "roughness": tc.roughness,
        }  # fmt: skip
        if tc.terrain_seed is None:
            return HeightMap.generate(streams.terrain, **gen)
        key = (tc.terrain_seed, tc.grid_shape, tc.cell_size_m, tc.relief_m, tc.roughness)
        if key not in self._terrain_cache:
            self._terrain_cache.clear()
            self._terrain_cache[key] = HeightMap.generate(
                np.random.default_rng(tc.terrain_seed), **gen
            )
        return self._terrain_cache[key]

    def _model(self, hm: HeightMap) -> IsoprobabilityModel:
        key = id(hm)
        if key not in self._model_cache:
            known = self._all_obstacles.select(self._all_obstacles.known)
            self._model_cache.clear()
            self._model_cache[key] = IsoprobabilityModel.from_profile(
                hm, self.config.target.profile, self.config.prediction,
                obstacles=known if len(known) else None,
            )  # fmt: skip
        return self._model_cache[key]

    def reset(
        self,
        streams: Streams,
        *,
        target_speed_mps: float | None = None,
        target_heading_rad: float | None = None,
        robots_m: F64 | None = None,
    ) -> ReferenceState:
        """Start an episode (as :meth:`wisar_env.world.World.reset`, drawing the person's
        perturbations from ``streams.target`` as they happen)."""
        cfg = self.config
        hm = self.heightmap(streams)
        self.model = self._model(hm)
        obstacles = self._all_obstacles
        self._tworld = TargetWorld(hm, self._centers, self._radii, self._shelters, cfg.target)
        self._extent = hm.extent_m
        self._lo = np.array([self._extent[0], self._extent[2]])
        self._hi = np.array([self._extent[1], self._extent[3]])
        lkp = np.asarray(cfg.lkp, dtype=np.float64)
        self._n_clues = 0
        self._clue_found[:] = False
        self._clue_found_t[:] = math.nan
        self._refs[self._radii.shape[0] + 1 :] = _FAR_M
        self._refs[: self._radii.shape[0]] = np.where(
            self._all_obstacles.known[:, None], _FAR_M, self._centers
        )  # known obstacles need no contact test
        tgt = init_target(cfg.target, cfg.lkp, streams.target, speed_mps=target_speed_mps,
                          heading_rad=target_heading_rad, quantiles=self._quantiles)  # fmt: skip
        t_hs = cfg.target.head_start_s
        dt = cfg.episode.decision_dt_s
        mv = advance_target(tgt, 0.0, t_hs, self._tworld, streams.target, max_dt_s=dt)
        tgt = mv.state
        trail = list(mv.knot_m)
        self._drop_clues(mv.clue_t, mv.clue_m)
        curves = self.model.build(lkp, t_hs, rng=streams.robots)
        n = cfg.robots.n_robots
        if robots_m is not None:
            robots = place_outside(np.asarray(robots_m, dtype=np.float64), self._centers,
                                   self._radii, self._extent, 0.5, lkp)  # fmt: skip
        elif cfg.robots.initial_deployment == "curves":
            alloc = allocate_robots(n, curves.arc_m.mean(axis=0))
            poly = contour_polylines(curves, cfg.prediction.contour_samples)
            robots = deployment_positions(curves, alloc, poly)
            robots = place_outside(robots, self._centers, self._radii, self._extent, 0.5, lkp)
        else:
            robots = np.repeat(lkp[None], n, axis=0)
        robots = np.ascontiguousarray(robots, dtype=np.float64)
        self._streams = streams
        self._next_prop = t_hs + cfg.episode.propagation_period_s
        self._known = obstacles.known.copy()
        self.state = ReferenceState(
            t_s=t_hs, head_start_s=t_hs, heightmap=hm, lkp_m=lkp, robots_m=robots,
            robot_vel_mps=np.zeros((n, 2)), target_m=tgt.position_m, target_found=False,
            target_sheltered=tgt.sheltered, clues_m=self._clue_xy[:0], clue_drop_s=self._clue_t[:0],
            clue_found=self._clue_found[:0], obstacles=obstacles, shelters_m=self._shelters,
            curves=curves, prediction_version=0, robot_trail_m=[robots], target_trail_m=trail,
            target=tgt,
        )  # fmt: skip
        self._sync_clues()
        if cfg.reward.w_coverage != 0.0:
            self._coverage = Grid.over(self._extent, cfg.reward.coverage_cell_m)
            self._density = self._coverage.density(curves)
            self.state.swept_frac = np.zeros(self._coverage.shape)
        return self.state

    def _drop_clues(self, t: F64, xy: F64) -> None:
        k = t.shape[0]
        if k:
            i, m = self._n_clues, self._radii.shape[0]
            self._clue_t[i : i + k] = t
            self._clue_xy[i : i + k] = xy
            self._refs[m + 1 + i : m + 1 + i + k] = xy
            self._n_clues = i + k

    def _sync_clues(self) -> None:
        s, n = self.state, self._n_clues
        assert s is not None
        s.clues_m, s.clue_drop_s = self._clue_xy[:n], self._clue_t[:n]
        s.clue_found, s.clue_found_s = self._clue_found[:n], self._clue_found_t[:n]

    # ----------------------------------------------------------------- dynamics
    def _move_robots(
        self, p0: F64, vel: F64, t0: float, h: float
    ) -> tuple[tuple[F64, F64, F64, F64], F64, F64]:
        """Robot motion over ``[t0, t0 + h]`` (:func:`tests.oracle.motion.move_robots`)."""
        return move_robots(p0, vel, t0, h, self._centers, self._radii, self._extent)

    def step(self, vel_mps: F64) -> ReferenceEvents:
        """Advance one decision interval (as :meth:`wisar_env.world.World.step`)."""
        s, cfg = self.state, self.config
        assert s is not None, "reset() first"
        rc = cfg.robots
        t0 = s.t_s
        s.step_count += 1
        t1 = min(s.head_start_s + s.step_count * cfg.episode.decision_dt_s, cfg.search_end_s)
        h = t1 - t0
        if cfg.target.person_model == "to_find":  # still once the search has started
            here = s.target.position_m
            mv = TargetMove(replace(s.target, speed_mps=0.0), np.array([t0, t1]),
                            np.stack([here, here]), np.zeros(0), np.zeros((0, 2)))  # fmt: skip
        else:
            mv = advance_target(s.target, t0, t1, self._tworld, self._streams.target)  # type: ignore[arg-type]
        n_old = self._n_clues
        self._drop_clues(mv.clue_t, mv.clue_m)
        kt, km = mv.knot_t, mv.knot_m
        k_t = kt.shape[0] - 1
        if k_t == 1:
            spread = math.dist(km[0], km[1])
        else:
            step = np.diff(km, axis=0)
            spread = float(np.hypot(step[:, 0], step[:, 1]).sum())
        # ---- motion, then one broad phase over [obstacles | target | clue slots]
        p0 = s.robots_m
        pieces, centre, radius = self._move_robots(p0, vel_mps, t0, h)
        m = self._radii.shape[0]
        self._refs[m] = km[0]
        self._within[m] = spread + rc.target_detection_radius_m
        near = _dist(centre, self._refs) <= radius[:, None] + self._within
        hot = near.any(axis=0)
        t_target = math.inf
        found_clues = disc = _NO_INDEX
        found_t = _NO_TIMES
        if hot.any():
            t_target, found_clues, found_t, disc = self._exact(pieces, near, hot, mv)
        # ---- state update
        s.t_s = t1
        s.robots_m = np.ascontiguousarray(pieces[3][:, -1])
        s.robot_vel_mps = (s.robots_m - p0) / h if h > 0.0 else np.zeros_like(p0)
        s.target = mv.state
        s.target_m = mv.state.position_m
        s.target_sheltered = mv.state.sheltered
        s.robot_trail_m.append(s.robots_m)
        s.target_trail_m.extend(km[1:])
        if math.isfinite(t_target):
            s.target_found = True
            s.found_time_s = t_target
        changed = self._update_prediction(disc, found_clues, found_t, t1)
        if self._n_clues != n_old or found_clues.size:
            self._sync_clues()
        gain, shares = 0.0, self._no_shares
        if cfg.reward.w_coverage != 0.0:
            if changed:
                self._density = self._coverage.density(s.curves)
                s.swept_frac = s.swept_frac * cfg.reward.coverage_decay  # type: ignore[operator, assignment]
            gain, s.swept_frac, shares = sweep_coverage(
                self._coverage, self._density, s.swept_frac, pieces[2], pieces[3],  # type: ignore[arg-type]
                rc.target_detection_radius_m,
            )  # fmt: skip
        return ReferenceEvents(
            found=s.target_found, new_clues=int(found_clues.size), discovered=int(disc.size),
            prediction_changed=changed, coverage_gain=gain, coverage_shares=shares,
        )  # fmt: skip

    def _exact(
        self, pieces: tuple[F64, F64, F64, F64], near: NDArray[np.bool_], hot: NDArray[np.bool_],
        mv: TargetMove,
    ) -> tuple[float, NDArray[np.intp], F64, NDArray[np.intp]]:  # fmt: skip
        """Exact swept contacts for the items the broad phase flagged: one vectorised query
        of the flagged robots against [target pieces | clues | unknown obstacles].

        Returns:
            ``(t_target, clue indices found, their find times, obstacle indices discovered)``.
        """
        rc, m = self.config.robots, self._radii.shape[0]
        kt, km = mv.knot_t, mv.knot_m
        k_t = kt.shape[0] - 1 if hot[m] else 0
        ci = np.nonzero(hot[m + 1 :])[0]
        ui = np.nonzero(hot[:m] & ~self._known)[0]
        if k_t + ci.size + ui.size == 0:
            return math.inf, _NO_INDEX, _NO_TIMES, _NO_INDEX
        cols = np.concatenate([np.full(k_t, m), m + 1 + ci, ui])
        rows = np.nonzero(near[:, cols].any(axis=1))[0]
        xy = np.concatenate([self._clue_xy[ci], self._centers[ui]])
        b_t0 = np.concatenate([kt[:k_t], self._clue_t[ci], np.full(ui.size, -NEVER)])
        b_t1 = np.concatenate([kt[1 : k_t + 1], np.full(ci.size + ui.size, NEVER)])
        b_p0 = np.concatenate([km[:k_t], xy])
        b_p1 = np.concatenate([km[1 : k_t + 1], xy])
        radius = np.concatenate([
            np.full(k_t, rc.target_detection_radius_m), self._clue_within[: ci.size],
            self._obs_within[ui],
        ])  # fmt: skip
        a = tuple(x[rows] for x in pieces)
        first = first_contact_times(*a, b_t0, b_t1, b_p0, b_p1, radius).min(axis=0)  # type: ignore[call-arg]
        t_target = float(first[:k_t].min()) if k_t else math.inf
        clue_first = first[k_t : k_t + ci.size]
        hit = np.isfinite(clue_first)
        return t_target, ci[hit], clue_first[hit], ui[np.isfinite(first[k_t + ci.size :])]

    def _update_prediction(self, disc: NDArray[np.intp], clues: NDArray[np.intp],
                           clue_t: F64, t1: float) -> bool:  # fmt: skip
        """Re-wrap, relocate and propagate the curves as the step's events require."""
        s, cfg = self.state, self.config
        assert s is not None
        version = s.prediction_version
        if disc.size:
            self._known[disc] = True
            self._refs[disc] = _FAR_M
            s.obstacles = self._all_obstacles.mark_known(self._known)
            known = s.obstacles.select(self._known)
            self.model = self.model.with_obstacles(known)
            s.curves = self.model.rewrap(s.curves)
            s.prediction_version += 1
        if clues.size:
            order = np.argsort(clue_t, kind="stable")
            self._clue_found[clues] = True
            self._clue_found_t[clues] = clue_t
            self._refs[self._radii.shape[0] + 1 + clues] = _FAR_M
            for i in clues[order]:
                drop = float(self._clue_t[i]) if cfg.episode.clue_drop_time_known else None
                s.curves = self.model.relocate(
                    s.curves, self._clue_xy[i], t1, drop_time_s=drop, lkp_m=s.lkp_m
                )
                s.prediction_version += 1
            s.last_clue_m = self._clue_xy[clues[order[-1]]].copy()
        if t1 >= self._next_prop - 1e-9:
            if not clues.size:
                s.curves = self.model.propagate(s.curves, t1)
                s.prediction_version += 1
            # the first multiple of the period after t1, computed directly (a loop adding a
            # period below float resolution would never end)
            period, t_hs = cfg.episode.propagation_period_s, s.head_start_s
            k = math.floor((t1 + 1e-9 - t_hs) / period) + 1
            while t_hs + k * period <= t1 + 1e-9:  # at most once or twice (rounding)
                k += 1
            self._next_prop = t_hs + k * period
        return s.prediction_version != version

    @property
    def next_propagation_s(self) -> float:
        """Time of the next scheduled propagation, s."""
        return self._next_prop

    @property
    def known_mask(self) -> NDArray[np.bool_]:
        """(m,) which obstacles the team knows now (read-only view)."""
        v = self._known.view()
        v.flags.writeable = False
        return v
