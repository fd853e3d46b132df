"""Pure ``reset`` / ``step`` of ``B`` searches (the batched core).

:func:`reset` draws each search's randomness from its own seed (the streams
:class:`~wisar_env.env.WisarEnv` derives from ``reset(seed=s)``: the person's speed, heading
and perturbation normals from the target stream, the ray offset from the robot stream),
simulates the head start and builds the curves. :func:`step` then needs no generator:

1. robots move with the obstacle slide (:func:`~wisar_env.core.sensing.move_robots`);
2. the person moves (:func:`~wisar_env.core.person.advance_person`), dropping clues;
3. detection is exact over the swept motion (:func:`~wisar_env.core.sensing.sense`):
   the target, the clues, and unknown obstacles (which become known);
4. the prediction changes as in :class:`~wisar_env.reference_world.ReferenceWorld`: re-wrap
   on a discovery, relocation per found clue (in find order), propagation every
   ``propagation_period_s``. Only the searches that need an update are touched, gathered
   into one array call per kind (:mod:`wisar_env.core.predict`: re-wraps, relocations to a
   single found clue, propagations) and scattered back; a search that found several clues
   in one step (rare) is updated on its own with
   :class:`~wisar_env.prediction.IsoprobabilityModel`.

Searches that have ended (target found or time up) are left unchanged by :func:`step`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import contour_polylines
from wisar_env.core.params import CoreParams
from wisar_env.core.person import PersonMove, advance_person, draw_person
from wisar_env.core.predict import build_many, resample_many, wrap_rays_many
from wisar_env.core.sensing import move_robots, sense
from wisar_env.core.state import SimState
from wisar_env.core.update import (
    coverage_density,
    curves_from,
    levels_of,
    propagate_batch,
    relocate_batch,
    update_search,
)
from wisar_env.deployment import allocate_robots, deployment_positions
from wisar_env.geometry import place_outside
from wisar_env.rewards import coverage_sweep
from wisar_env.seeding import SIMULATION, Streams, child, make_streams

__all__ = ["StepEvents", "reset", "reset_recorded", "seed_streams", "step"]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
B8 = NDArray[np.bool_]
Seed = int | np.random.SeedSequence | Streams | None


@dataclass(frozen=True, slots=True, eq=False)
class StepEvents:
    """What happened in each search during one step, (B,) arrays.

    Attributes:
        found: Target detected this step.
        new_clues: Clues found this step.
        discovered: Obstacles discovered this step.
        prediction_changed: The curves changed.
        terminated: The target has been found.
        truncated: Time is up without a find.
        stepped: The search was live at the start of the step (ended ones are not stepped).
        coverage_gain: Probability mass newly swept (the coverage reward's term; 0 when
            ``w_coverage`` is 0).
        coverage_shares: (B, n) each robot's part of ``coverage_gain``.
        path_m: (B, Q, 2) the person's path over the step: straight lines between knots
            (the start, contacts, sub-interval ends), the first ``path_n`` (B,) valid (what a
            recorder draws as the person's trail; none for searches not stepped).
    """

    found: B8
    new_clues: NDArray[np.int64]
    discovered: NDArray[np.int64]
    prediction_changed: B8
    terminated: B8
    truncated: B8
    stepped: B8
    coverage_gain: F64
    coverage_shares: F64
    path_m: F64
    path_n: NDArray[np.intp]


def _terrains(params: CoreParams, streams: Sequence[Streams], terrain: I64 | None) -> I64:
    """(B,) the searches' terrains: ``terrain`` when given; else, with a pool, one drawn
    uniformly from each episode's terrain stream; else slot ``i``'s (``terrain_seeds``:
    ``i % T``) or 0."""
    nb, n_t = len(streams), params.n_terrains
    if terrain is not None:
        out = np.asarray(terrain, dtype=np.int64).reshape(-1)
        if out.shape != (nb,) or out.min() < 0 or out.max() >= n_t:
            raise ValueError(f"terrain must be ({nb},) indices in [0, {n_t - 1}]")
        return out
    if params.by_slot:
        return np.arange(nb, dtype=np.int64) % n_t
    if n_t == 1:
        return np.zeros(nb, dtype=np.int64)
    return np.array([s.terrain.integers(n_t) for s in streams], dtype=np.int64)


def _streams(seed: Seed) -> Streams:
    if isinstance(seed, Streams):
        return seed
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return make_streams(child(ss, SIMULATION))


def seed_streams(seed: Seed) -> tuple[np.random.Generator, np.random.Generator]:
    """The target and robot streams of a search, as ``WisarEnv.reset(seed=seed)`` makes them
    (given :class:`~wisar_env.seeding.Streams`, the next draws of those streams)."""
    streams = _streams(seed)
    return streams.target, streams.robots


def reset(
    params: CoreParams,
    seeds: Sequence[Seed],
    *,
    target_speed_mps: F64 | None = None,
    target_heading_rad: F64 | None = None,
    robots_m: F64 | None = None,
    terrain: I64 | None = None,
) -> SimState:
    """Start ``B = len(seeds)`` searches: head start, curves at ``T_hs``, deployment.

    Args:
        params: The scenario.
        seeds: One seed per search (an int gives the episode of ``WisarEnv.reset(seed=s)``).
        target_speed_mps, target_heading_rad: Optional (B,) overrides of the person's nominal
            speed / heading (NaN: the config's or drawn).
        robots_m: Optional (B, n, 2) start positions replacing the configured deployment.
        terrain: Optional (B,) terrains of the searches in the parameters' stack (a batch
            shell gives its slots' with ``terrain_seeds``); None: drawn from each episode's
            terrain stream with a pool, else slot ``i``'s or 0.

    Returns:
        The state at the start of the search.
    """
    return reset_recorded(params, seeds, target_speed_mps=target_speed_mps,
                          target_heading_rad=target_heading_rad, robots_m=robots_m,
                          terrain=terrain, knots=False)[0]  # fmt: skip


def reset_recorded(
    params: CoreParams,
    seeds: Sequence[Seed],
    *,
    target_speed_mps: F64 | None = None,
    target_heading_rad: F64 | None = None,
    robots_m: F64 | None = None,
    terrain: I64 | None = None,
    knots: bool = True,
) -> tuple[SimState, PersonMove]:
    """:func:`reset`, also returning the person's path over the head start (for a trail;
    ``knots=False`` skips recording it, as :func:`reset` does)."""
    cfg = params.config
    nb = len(seeds)
    if nb == 0:
        raise ValueError("seeds is invalid: give at least one seed")
    streams = [_streams(s) for s in seeds]
    terrains = _terrains(params, streams, terrain)
    person = draw_person(params, [s.target for s in streams], target_speed_mps,
                         target_heading_rad)  # fmt: skip
    person, mv = advance_person(params, person, np.zeros(nb, dtype=np.intp), terrains,
                                knots=knots)  # fmt: skip
    cap = params.max_clues
    clue_m = np.zeros((nb, cap, 2))
    clue_t = np.zeros((nb, cap))
    n_clues = np.zeros(nb, dtype=np.int64)
    _drop(clue_m, clue_t, n_clues, mv.drop, mv.drop_t, mv.drop_m)
    t_hs = cfg.target.head_start_s
    model = params.model
    n, lkp = params.n_robots, params.lkp_m
    r_obs = cfg.observation.n_obs_rays
    k = len(cfg.prediction.levels)
    n_rays = cfg.prediction.n_rays
    arrays: dict[str, Any] = {
        "origin_m": np.zeros((nb, 2)), "origin_time_s": np.zeros(nb),
        "curve_time_s": np.zeros(nb), "ray_angles_rad": np.zeros((nb, n_rays)),
        "arc_m": np.zeros((nb, n_rays, k)), "stopped": np.zeros((nb, n_rays, k), dtype=bool),
        "iterations": np.zeros((nb, n_rays, k), dtype=np.int64),
        "points_m": np.zeros((nb, n_rays, k, 2)),
    }  # fmt: skip
    robots = np.zeros((nb, n, 2))
    angles = np.stack([model.ray_angles(s.robots) for s in streams])
    known0 = np.broadcast_to(params.known0, (nb, params.known0.shape[0]))
    arc, stopped, iters, points = build_many(
        params,
        np.broadcast_to(lkp, (nb, 2)).copy(),
        angles,
        np.full(nb, t_hs),
        known0,
        terrains,
    )
    arrays["origin_m"][:] = lkp
    arrays["curve_time_s"][:] = t_hs
    arrays["ray_angles_rad"][:] = angles
    arrays["arc_m"][:], arrays["stopped"][:], arrays["iterations"][:] = arc, stopped, iters
    arrays["points_m"][:] = points
    curve_obs = resample_many(points, angles, r_obs)
    levels = levels_of(params)
    for b in range(nb):
        if robots_m is not None:
            robots[b] = place_outside(np.asarray(robots_m[b], dtype=np.float64),
                                      params.centers_m, params.radii_m, params.extent_m, 0.5,
                                      lkp)  # fmt: skip
        elif cfg.robots.initial_deployment == "curves":
            curves = curves_from(arrays, b, levels)
            alloc = allocate_robots(n, curves.arc_m.mean(axis=0))
            poly = contour_polylines(curves, cfg.prediction.contour_samples)
            pos = deployment_positions(curves, alloc, poly)
            robots[b] = place_outside(pos, params.centers_m, params.radii_m, params.extent_m,
                                      0.5, lkp)  # fmt: skip
        else:
            robots[b] = lkp
    density = coverage_density(params, arrays, np.arange(nb), np.zeros((nb, 0, 0)))
    state = SimState(
        terrain=terrains, step=np.zeros(nb, dtype=np.int64), t_s=np.full(nb, t_hs), robots_m=robots,
        robot_vel_mps=np.zeros((nb, n, 2)), person=person, found=np.zeros(nb, dtype=bool),
        found_s=np.full(nb, math.nan), clue_m=clue_m, clue_drop_s=clue_t, n_clues=n_clues,
        clue_found=np.zeros((nb, cap), dtype=bool), clue_found_s=np.full((nb, cap), math.nan),
        last_clue_m=np.full((nb, 2), math.nan),
        known=np.broadcast_to(params.known0, (nb, params.known0.shape[0])).copy(),
        version=np.zeros(nb, dtype=np.int64),
        next_prop_s=np.full(nb, t_hs + cfg.episode.propagation_period_s),
        curve_obs_m=curve_obs, cov_density=density, cov_swept=np.zeros_like(density),
        **arrays,  # type: ignore[arg-type]
    )  # fmt: skip
    return state, mv


def _drop(clue_m: F64, clue_t: F64, n_clues: NDArray[np.int64], drop: B8, drop_t: F64,
          drop_m: F64) -> None:  # fmt: skip
    """Append the dropped clues (B, S) to the buffers, in time order, in place."""
    for j in range(drop.shape[1]):
        b = np.flatnonzero(drop[:, j])
        if b.size:
            i = n_clues[b]
            clue_m[b, i] = drop_m[b, j]
            clue_t[b, i] = drop_t[b, j]
            n_clues[b] = i + 1


def step(params: CoreParams, state: SimState, vel_mps: F64) -> tuple[SimState, StepEvents]:
    """Advance every live search by one decision interval.

    Args:
        params: The scenario.
        state: The searches now.
        vel_mps: (B, n, 2) commanded velocities, m/s (speed <= ``robot_speed_mps``).

    Returns:
        ``(state, events)``; searches already ended are returned unchanged.
    """
    end = params.config.search_end_s
    live = ~state.found & (state.t_s < end - 1e-9)
    if live.all():
        new, ev = _step_live(params, state, vel_mps)
        return new, ev
    idx = np.flatnonzero(live)
    nb = state.batch_size
    zi = np.zeros(nb, dtype=np.int64)
    zb = np.zeros(nb, dtype=bool)
    ended = StepEvents(
        found=zb, new_clues=zi, discovered=zi.copy(), prediction_changed=zb.copy(),
        terminated=state.found.copy(), truncated=~state.found, stepped=zb.copy(),
        coverage_gain=np.zeros(nb), coverage_shares=np.zeros((nb, state.robots_m.shape[1])),
        path_m=np.zeros((nb, 1, 2)), path_n=np.zeros(nb, dtype=np.intp),
    )  # fmt: skip
    if idx.size == 0:
        return state, ended
    sub, ev = _step_live(params, state.take(idx), vel_mps[idx])
    out = {}
    for f in fields(StepEvents):
        mine, theirs = getattr(ended, f.name), getattr(ev, f.name)
        arr = np.zeros((nb, *theirs.shape[1:]), mine.dtype) if f.name == "path_m" else mine.copy()
        arr[idx] = theirs
        out[f.name] = arr
    return state.put(idx, sub), StepEvents(**out)


def _step_live(params: CoreParams, state: SimState, vel_mps: F64) -> tuple[SimState, StepEvents]:
    cfg = params.config
    rc = cfg.robots
    nb, n = state.robots_m.shape[:2]
    tl = params.timeline
    rows = (state.step + 1).astype(np.intp)
    t0 = state.t_s
    t1 = tl.t1_s[rows]
    h = t1 - t0
    # ---- the person, then its clues
    person, mv = advance_person(params, state.person, rows, state.terrain)
    clue_m, clue_t = state.clue_m.copy(), state.clue_drop_s.copy()
    n_clues = state.n_clues.copy()
    _drop(clue_m, clue_t, n_clues, mv.drop, mv.drop_t, mv.drop_m)
    # ---- robots
    p0 = state.robots_m
    flat, centre, radius = move_robots(
        p0.reshape(-1, 2), np.asarray(vel_mps, dtype=np.float64).reshape(-1, 2),
        np.repeat(t0, n), np.repeat(h, n), params.centers_m, params.radii_m, params.extent_m,
    )  # fmt: skip
    pieces = (flat[0].reshape(nb, n, -1), flat[1].reshape(nb, n, -1),
              flat[2].reshape(nb, n, -1, 2), flat[3].reshape(nb, n, -1, 2))  # fmt: skip
    # ---- detections: the person's path, the clues dropped, the obstacles not known yet
    t_target, clue_first, obst_first = sense(
        pieces, centre.reshape(nb, n, 2), radius.reshape(nb, n), mv.knot_t, mv.knot_m, clue_m,
        clue_t, n_clues, state.clue_found, params.centers_m,
        params.radii_m + rc.obstacle_contact_m, state.known, rc.target_detection_radius_m,
        rc.clue_detection_radius_m,
    )  # fmt: skip
    new_clue = np.isfinite(clue_first)
    disc = np.isfinite(obst_first)
    # ---- state update
    robots = np.ascontiguousarray(pieces[3][:, :, -1])
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = np.where(h[:, None, None] > 0.0, (robots - p0) / h[:, None, None], 0.0)
    hit = np.isfinite(t_target)
    found = state.found | hit
    found_s = np.where(hit, t_target, state.found_s)
    clue_found = state.clue_found | new_clue
    clue_found_s = np.where(new_clue, clue_first, state.clue_found_s)
    known = state.known | disc
    due = t1 >= state.next_prop_s - 1e-9
    any_disc = disc.any(axis=1)
    n_new = new_clue.sum(axis=1)
    # one array call each, in the reference's order, for the re-wraps after a discovery, the
    # relocations to a single found clue and the propagations (the common case); searches
    # that found several clues at once go search by search
    few = n_new <= 1
    rewrap = any_disc & few
    prop = due & (n_new == 0) & state.arc_m.any(axis=(1, 2))
    reloc = n_new == 1
    need = np.flatnonzero(~few | (due & ~prop & ~reloc))
    update = rewrap.any() or prop.any() or reloc.any() or need.size > 0
    arrays: dict[str, Any] = {  # copied only when some search's prediction changes
        name: getattr(state, name).copy() if update else getattr(state, name)
        for name in ("origin_m", "origin_time_s", "curve_time_s", "ray_angles_rad", "arc_m",
                     "stopped", "iterations", "points_m", "version", "next_prop_s",
                     "curve_obs_m", "last_clue_m")
    }  # fmt: skip
    if rewrap.any():
        idx = np.flatnonzero(rewrap)
        points = wrap_rays_many(arrays["origin_m"][idx], arrays["ray_angles_rad"][idx],
                                arrays["arc_m"][idx], params.centers_m, params.radii_m,
                                known[idx])  # fmt: skip
        arrays["points_m"][idx] = points
        arrays["version"][idx] += 1
        arrays["curve_obs_m"][idx] = resample_many(
            points, arrays["ray_angles_rad"][idx], cfg.observation.n_obs_rays
        )
    if prop.any():
        propagate_batch(params, arrays, np.flatnonzero(prop), t1, known, state.terrain)
    if reloc.any():
        relocate_batch(params, arrays, np.flatnonzero(reloc), t1, known, new_clue, clue_m,
                       clue_t, due, state.terrain)  # fmt: skip
    for b in need:  # (a re-wrap done above is not repeated)
        update_search(params, arrays, int(b), known[b], disc[b] & ~rewrap[b], clue_m[b],
                      clue_t[b], np.flatnonzero(new_clue[b]), clue_first[b], float(t1[b]),
                      int(state.terrain[b]))  # fmt: skip
    changed = arrays["version"] != state.version
    # ---- the coverage term (as the reference: the density of the new curves, the swept fractions
    # decayed, then this step's sweep)
    density, swept = state.cov_density, state.cov_swept
    gain, shares = np.zeros(nb), np.zeros((nb, n))
    if params.coverage is not None:
        idx = np.flatnonzero(changed)
        if idx.size:
            density = coverage_density(params, arrays, idx, density.copy())
            swept = swept.copy()
            swept[idx] = swept[idx] * cfg.reward.coverage_decay
        sweep = coverage_sweep(params.coverage, density, swept, pieces[2], pieces[3],
                               rc.target_detection_radius_m)  # fmt: skip
        gain, swept, shares = sweep.gain, sweep.swept, sweep.shares
    new = SimState(
        terrain=state.terrain, step=rows.astype(np.int64), t_s=t1, robots_m=robots,
        robot_vel_mps=vel, person=person, found=found, found_s=found_s, clue_m=clue_m,
        clue_drop_s=clue_t, n_clues=n_clues, clue_found=clue_found, clue_found_s=clue_found_s,
        known=known, cov_density=density, cov_swept=swept, **arrays,  # type: ignore[arg-type]
    )  # fmt: skip
    events = StepEvents(
        found=hit, new_clues=new_clue.sum(axis=1), discovered=disc.sum(axis=1),
        prediction_changed=changed, terminated=found,
        truncated=~found & (t1 >= cfg.search_end_s - 1e-9), stepped=np.ones(nb, dtype=bool),
        coverage_gain=gain, coverage_shares=shares, path_m=mv.knot_m, path_n=mv.n_knots,
    )  # fmt: skip
    return new, events
