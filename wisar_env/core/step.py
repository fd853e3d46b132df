"""Pure ``reset`` / ``step`` of ``B`` searches (the batched core).

:func:`reset` draws each search's randomness from its own seed (the streams
:class:`~wisar_env.env.WisarEnv` derives from ``reset(seed=s)``: the person's speed, heading
and perturbation normals from the target stream, the ray offset from the robot stream),
simulates the head start, builds the curves and deploys the team. :func:`step` then needs no
generator; a live search's step is these stages, in the order of the reference
``tests.oracle.world.ReferenceWorld`` (one function each):

1. :func:`_move_team`: the robots move with the obstacle slide
   (:func:`~wisar_env.core.sensing.move_robots`);
2. the person moves (the configured person model, :data:`wisar_env.models.PERSON_MODELS`:
   :func:`~wisar_env.core.person.advance_person` for the paper's) and
   :func:`_drop_clues` keeps the clues it drops;
3. :func:`_detect`: detection, exact over the swept motion
   (:func:`~wisar_env.core.sensing.sense`): the target, the clues, unknown obstacles; the
   configured detector (:data:`wisar_env.models.DETECTORS`) has the last word on the
   target (``"lateral_range"``: Koopman's inverse-cube law,
   :func:`~wisar_env.core.detection.lateral_range`, its threshold drawn at reset from the
   episode's detection stream);
4. :func:`_record_finds`: the target and clues found, the obstacles discovered made known;
5. :func:`_update_prediction`: the prediction changes: re-wrap on a discovery, relocation
   per found clue (in find order), propagation every ``propagation_period_s``. Only the
   searches that need an update are touched, gathered into one array call per kind
   (:mod:`wisar_env.core.update`: re-wraps, propagations, relocations to a single found clue)
   and scattered back into a new :class:`~wisar_env.core.state.PredictionState`; a search
   that found several clues in one step (rare) is updated on its own with
   :class:`~wisar_env.prediction.IsoprobabilityModel`;
6. :func:`_sweep_coverage`: the coverage term (:mod:`wisar_env.core.coverage`);
7. :func:`_events`: the step's events (termination, truncation).

Searches that have ended (target found or time up) are left unchanged by :func:`step`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from wisar_env.contours import contour_polylines
from wisar_env.core.coverage import CoverageSweep, coverage_sweep
from wisar_env.core.params import CoreParams
from wisar_env.core.person import Person, PersonMove, draw_person
from wisar_env.core.predict import build_many, resample_many
from wisar_env.core.sensing import TeamMove, move_robots, sense
from wisar_env.core.state import PredictionState, SimState
from wisar_env.core.update import (
    coverage_density,
    levels_of,
    propagate_batch,
    relocate_batch,
    rewrap_batch,
    update_search,
)
from wisar_env.deployment import allocate_robots, deployment_positions
from wisar_env.geometry import place_outside
from wisar_env.prediction import ray_speed_factors
from wisar_env.seeding import SIMULATION, Streams, child, make_streams

__all__ = ["StepEvents", "TeamMove", "reset", "reset_recorded", "seed_streams", "step"]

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
    person, path = _advance_person(params, person, np.zeros(nb, dtype=np.intp), terrains,
                                   knots=knots)  # fmt: skip
    cap, n = params.max_clues, params.n_robots
    clue_m, clue_t, n_clues = _drop_clues(np.zeros((nb, cap, 2)), np.zeros((nb, cap)),
                                          np.zeros(nb, dtype=np.int64), path)  # fmt: skip
    prediction = _initial_prediction(params, streams, terrains)
    density = coverage_density(params, prediction, np.arange(nb), np.zeros((nb, 0, 0)))
    t_hs = cfg.target.head_start_s
    state = SimState(
        terrain=terrains, step=np.zeros(nb, dtype=np.int64), t_s=np.full(nb, t_hs),
        robots_m=_deploy(params, prediction, robots_m), robot_vel_mps=np.zeros((nb, n, 2)),
        person=person, found=np.zeros(nb, dtype=bool), found_s=np.full(nb, math.nan),
        detect_hazard=np.zeros(nb), detect_threshold=_thresholds(params, streams),
        clue_m=clue_m, clue_drop_s=clue_t, n_clues=n_clues,
        clue_found=np.zeros((nb, cap), dtype=bool), clue_found_s=np.full((nb, cap), math.nan),
        last_clue_m=np.full((nb, 2), math.nan),
        known=np.broadcast_to(params.known0, (nb, params.known0.shape[0])).copy(),
        prediction=prediction, cov_density=density, cov_swept=np.zeros_like(density),
    )  # fmt: skip
    return state, path


def _thresholds(params: CoreParams, streams: Sequence[Streams]) -> F64:
    """(B,) the ``Exp(1)`` detection thresholds, one from each episode's detection stream
    where the detector draws one (``"lateral_range"``); else ``inf`` and nothing drawn."""
    if not params.detector.draws_threshold:
        return np.full(len(streams), math.inf)
    return np.array([s.detection.standard_exponential() for s in streams], dtype=np.float64)


def _advance_person(
    params: CoreParams, person: Person, rows: NDArray[np.intp], terrain: I64, *, knots: bool = True
) -> tuple[Person, PersonMove]:
    """The person's motion over the phases ``rows``: the configured person model's
    (:data:`wisar_env.models.PERSON_MODELS`, resolved by
    :func:`~wisar_env.core.params.make_params`)."""
    return params.move_person(params, person, rows, terrain, knots=knots)  # type: ignore[no-any-return]


def _initial_prediction(
    params: CoreParams, streams: Sequence[Streams], terrains: I64
) -> PredictionState:
    """The curves at ``T_hs`` from the LKP (each search's ray offset drawn from its robot
    stream, its per-ray speed factors from its ray-jitter stream when they are on), the first
    propagation due a period later."""
    cfg = params.config
    nb, t_hs = len(streams), cfg.target.head_start_s
    angles = np.stack([params.model.ray_angles(s.robots) for s in streams])
    factor = _ray_factors(params, streams)
    origin = np.broadcast_to(params.lkp_m, (nb, 2)).copy()
    known0 = np.broadcast_to(params.known0, (nb, params.known0.shape[0]))
    arc, stopped, iters, points = build_many(params, origin, angles, np.full(nb, t_hs), known0,
                                             terrains, factor)  # fmt: skip
    return PredictionState(
        origin_m=origin.copy(), origin_time_s=np.zeros(nb), time_s=np.full(nb, t_hs),
        ray_angles_rad=angles, arc_m=arc, stopped=stopped, iterations=iters, points_m=points,
        obs_points_m=resample_many(points, angles, cfg.observation.n_obs_rays),
        version=np.zeros(nb, dtype=np.int64),
        next_prop_s=np.full(nb, t_hs + cfg.episode.propagation_period_s),
        ray_speed_factor=factor,
    )  # fmt: skip


def _ray_factors(params: CoreParams, streams: Sequence[Streams]) -> F64:
    """(B, N) the searches' per-ray speed factors: drawn from each one's ray-jitter stream
    (:func:`~wisar_env.prediction.ray_speed_factors`) when the jitter is on, else ones (no
    draw)."""
    pc = params.config.prediction
    if pc.ray_speed_jitter_3sigma <= 0.0:
        return np.ones((len(streams), pc.n_rays))
    return np.stack([ray_speed_factors(pc.n_rays, pc.ray_speed_jitter_3sigma, s.ray_jitter)
                     for s in streams])  # fmt: skip


def _deploy(params: CoreParams, prediction: PredictionState, robots_m: F64 | None) -> F64:
    """(B, n, 2) the robots' start: ``robots_m`` moved out of the obstacles, else the
    configured deployment (on the curves, or all at the LKP)."""
    cfg = params.config
    nb, n, lkp = prediction.version.shape[0], params.n_robots, params.lkp_m
    robots = np.zeros((nb, n, 2))
    levels = levels_of(params)
    for b in range(nb):
        if robots_m is not None:
            robots[b] = place_outside(np.asarray(robots_m[b], dtype=np.float64),
                                      params.centers_m, params.radii_m, params.extent_m, 0.5,
                                      lkp)  # fmt: skip
        elif cfg.robots.initial_deployment == "curves":
            curves = prediction.curves(b, levels)
            alloc = allocate_robots(n, curves.arc_m.mean(axis=0))
            poly = contour_polylines(curves, cfg.prediction.contour_samples)
            pos = deployment_positions(curves, alloc, poly)
            robots[b] = place_outside(pos, params.centers_m, params.radii_m, params.extent_m,
                                      0.5, lkp)  # fmt: skip
        else:
            robots[b] = lkp
    return robots


def _drop_clues(clue_m: F64, clue_t: F64, n_clues: I64, path: PersonMove) -> tuple[F64, F64, I64]:
    """The clue buffers (B, C, 2), (B, C), (B,) with the clues dropped along ``path``
    appended in time order (new arrays)."""
    clue_m, clue_t, n_clues = clue_m.copy(), clue_t.copy(), n_clues.copy()
    for j in range(path.drop.shape[1]):
        b = np.flatnonzero(path.drop[:, j])
        if b.size:
            i = n_clues[b]
            clue_m[b, i] = path.drop_m[b, j]
            clue_t[b, i] = path.drop_t[b, j]
            n_clues[b] = i + 1
    return clue_m, clue_t, n_clues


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


@dataclass(frozen=True, slots=True, eq=False)
class _Detections:
    """A step's first contacts (:func:`~wisar_env.core.sensing.sense`).

    Attributes:
        target_s, clue_s, obstacle_s: (B,), (B, C), (B, m) first contact times of the person,
            the clues not found yet and the obstacles not known yet, s (``inf``: none).
        hit, new_clue, discovered: The same, as flags.
        hazard: (B,) the target's cumulative detection hazard after the step.
    """

    target_s: F64
    clue_s: F64
    obstacle_s: F64
    hit: B8
    new_clue: B8
    discovered: B8
    hazard: F64


def _step_live(params: CoreParams, state: SimState, vel_mps: F64) -> tuple[SimState, StepEvents]:
    """One step of searches that are all live, stage by stage (the module's list)."""
    rows = (state.step + 1).astype(np.intp)
    t1 = params.timeline.t1_s[rows]
    team = _move_team(params, state, vel_mps, t1)
    person, path = _advance_person(params, state.person, rows, state.terrain)
    clue_m, clue_t, n_clues = _drop_clues(state.clue_m, state.clue_drop_s, state.n_clues, path)
    moved = state.replace(
        step=rows.astype(np.int64), t_s=t1, robots_m=team.robots_m,
        robot_vel_mps=team.vel_mps, person=person, clue_m=clue_m, clue_drop_s=clue_t,
        n_clues=n_clues,
    )  # fmt: skip
    seen = _detect(params, moved, team, path)
    found = _record_finds(moved, seen)
    predicted = found.replace(prediction=_update_prediction(params, found, seen))
    changed = predicted.prediction.version != state.prediction.version
    new, sweep = _sweep_coverage(params, predicted, changed, team)
    return new, _events(params, new, seen, changed, sweep, path)


def _move_team(params: CoreParams, state: SimState, vel_mps: F64, t1: F64) -> TeamMove:
    """Stage 1: every robot moves at its velocity until ``t1``, clamped to the map, sliding
    along the obstacles it meets."""
    nb, n = state.robots_m.shape[:2]
    t0, p0 = state.t_s, state.robots_m
    h = t1 - t0
    flat, centre, radius = move_robots(
        p0.reshape(-1, 2), np.asarray(vel_mps, dtype=np.float64).reshape(-1, 2),
        np.repeat(t0, n), np.repeat(h, n), params.centers_m, params.radii_m, params.extent_m,
    )  # fmt: skip
    pieces = (flat[0].reshape(nb, n, -1), flat[1].reshape(nb, n, -1),
              flat[2].reshape(nb, n, -1, 2), flat[3].reshape(nb, n, -1, 2))  # fmt: skip
    robots = np.ascontiguousarray(pieces[3][:, :, -1])
    with np.errstate(invalid="ignore", divide="ignore"):
        vel = np.where(h[:, None, None] > 0.0, (robots - p0) / h[:, None, None], 0.0)
    return TeamMove(pieces, centre.reshape(nb, n, 2), radius.reshape(nb, n), robots, vel)


def _detect(params: CoreParams, state: SimState, team: TeamMove, path: PersonMove) -> _Detections:
    """Stage 3: the first contacts of the robots' swept discs with the person's path, the
    clues dropped and not found yet, and the obstacles not known yet (``state``: the clues
    of this step appended, nothing found yet); the configured detector
    (:data:`wisar_env.models.DETECTORS`) then decides the target's time from the disc's
    (``"lateral_range"``: the time its cumulative hazard reaches the threshold)."""
    rc, detector = params.config.robots, params.detector
    knot_t, knot_m = (
        (path.knot_t, path.knot_m)
        if detector.swept_disc
        else (path.knot_t[:, :1], path.knot_m[:, :1])
    )
    t_target, clue_s, obstacle_s = sense(  # the person's pieces only for a swept disc
        team.pieces, team.centre_m, team.radius_m, knot_t, knot_m, state.clue_m,
        state.clue_drop_s, state.n_clues, state.clue_found, params.centers_m,
        params.radii_m + rc.obstacle_contact_m, state.known, rc.target_detection_radius_m,
        rc.clue_detection_radius_m,
    )  # fmt: skip
    hazard = state.detect_hazard
    if params.detect_target is not None:
        hazard, t_target = params.detect_target(params, team, path, hazard,
                                                state.detect_threshold, t_target)  # fmt: skip
    return _Detections(t_target, clue_s, obstacle_s, np.isfinite(t_target),
                       np.isfinite(clue_s), np.isfinite(obstacle_s), hazard)  # fmt: skip


def _record_finds(state: SimState, seen: _Detections) -> SimState:
    """Stage 4: the target found, the clues found (and the one found last), the obstacles
    discovered made known."""
    hit, new_clue = seen.hit, seen.new_clue
    last = state.last_clue_m
    if new_clue.any():  # the latest find, ties to the higher slot (the reference's order)
        cap = new_clue.shape[1]
        slot = cap - 1 - np.argmax(np.where(new_clue, seen.clue_s, -np.inf)[:, ::-1], axis=1)
        b = np.flatnonzero(new_clue.any(axis=1))
        last = last.copy()
        last[b] = state.clue_m[b, slot[b]]
    return state.replace(
        found=state.found | hit, found_s=np.where(hit, seen.target_s, state.found_s),
        detect_hazard=seen.hazard,
        clue_found=state.clue_found | new_clue,
        clue_found_s=np.where(new_clue, seen.clue_s, state.clue_found_s), last_clue_m=last,
        known=state.known | seen.discovered,
    )  # fmt: skip


def _update_prediction(params: CoreParams, state: SimState, seen: _Detections) -> PredictionState:
    """Stage 5: the prediction after the step's finds (``state``: them recorded, the
    prediction not yet updated), as the reference's update: a re-wrap after a discovery,
    a relocation per clue found (in find order), the propagation when due.

    One array call each, in that order, for the re-wraps, the propagations and the
    relocations to a single found clue (the common cases); searches that found several clues
    at once, or are due with their curves still at the origin, go search by search."""
    pred, t1, known = state.prediction, state.t_s, state.known
    due = t1 >= pred.next_prop_s - 1e-9
    n_new = seen.new_clue.sum(axis=1)
    few = n_new <= 1
    rewrap = seen.discovered.any(axis=1) & few
    prop = due & (n_new == 0) & pred.arc_m.any(axis=(1, 2))
    reloc = n_new == 1
    alone = np.flatnonzero(~few | (due & ~prop & ~reloc))
    if rewrap.any():
        pred = rewrap_batch(params, pred, np.flatnonzero(rewrap), known)
    if prop.any():
        pred = propagate_batch(params, pred, np.flatnonzero(prop), t1, known, state.terrain)
    if reloc.any():
        pred = relocate_batch(params, pred, np.flatnonzero(reloc), t1, known, seen.new_clue,
                              state.clue_m, state.clue_drop_s, due, state.terrain)  # fmt: skip
    for b in alone:  # (a re-wrap done above is not repeated)
        pred = update_search(params, pred, int(b), known[b], seen.discovered[b] & ~rewrap[b],
                             state.clue_m[b], state.clue_drop_s[b],
                             np.flatnonzero(seen.new_clue[b]), seen.clue_s[b], float(t1[b]),
                             int(state.terrain[b]))  # fmt: skip
    return pred


def _sweep_coverage(
    params: CoreParams, state: SimState, changed: B8, team: TeamMove
) -> tuple[SimState, CoverageSweep]:
    """Stage 6: the coverage term, as the reference: the density of the curves where they
    changed (the swept fractions decayed there), then this step's sweep
    (:func:`~wisar_env.core.coverage.coverage_sweep`; nothing when ``w_coverage`` is 0)."""
    nb, n = team.robots_m.shape[:2]
    if params.coverage is None:
        return state, CoverageSweep(np.zeros(nb), state.cov_swept, np.zeros((nb, n)))
    density, swept = state.cov_density, state.cov_swept
    idx = np.flatnonzero(changed)
    if idx.size:
        density = coverage_density(params, state.prediction, idx, density.copy())
        swept = swept.copy()
        swept[idx] = swept[idx] * params.config.reward.coverage_decay
    sweep = coverage_sweep(params.coverage, density, swept, team.pieces[2], team.pieces[3],
                           params.config.robots.target_detection_radius_m)  # fmt: skip
    return state.replace(cov_density=density, cov_swept=sweep.swept), sweep


def _events(
    params: CoreParams, state: SimState, seen: _Detections, changed: B8, sweep: CoverageSweep,
    path: PersonMove,
) -> StepEvents:  # fmt: skip
    """Stage 7: the step's events (``state``: after the step)."""
    nb = state.batch_size
    return StepEvents(
        found=seen.hit, new_clues=seen.new_clue.sum(axis=1), discovered=seen.discovered.sum(axis=1),
        prediction_changed=changed, terminated=state.found,
        truncated=~state.found & (state.t_s >= params.config.search_end_s - 1e-9),
        stepped=np.ones(nb, dtype=bool), coverage_gain=sweep.gain, coverage_shares=sweep.shares,
        path_m=path.knot_m, path_n=path.n_knots,
    )  # fmt: skip
