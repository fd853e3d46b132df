"""Scripted policies: detour geometry and the basic motion strategy ([M11] §IV)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import wisar_env
from baselines import POLICIES, make_policy
from baselines.evaluate import EpisodeSpec, run_episode
from baselines.policies.basic_motion import (
    BasicMotionPolicy,
    circle_tangent_cw,
    clockwise_tangent,
    nearest_on_polyline,
)
from baselines.policies.detours import arc_waypoints
from baselines.policies.nonprobabilistic import NonProbabilisticPolicy, random_circle_curves
from baselines.policies.reference import sweep_waypoints
from baselines.policies.team import TeamView


# ------------------------------------------------------------------------ detour geometry
@given(
    cy=st.floats(-9.0, 9.0).filter(lambda v: abs(v) > 1e-3),
    r=st.floats(5.0, 40.0),
    clearance=st.floats(0.5, 5.0),
)
def test_arc_waypoints_take_the_shorter_side_and_never_cut_the_obstacle(
    cy: float, r: float, clearance: float
) -> None:
    """§IV-C: round the obstacle on the side leading to the shorter path, from the entry to the
    emergence point of the extended course, never inside the obstacle (waypoints *and* the
    chords between them)."""
    cy = cy * r / 10.0  # centre offset from the course, |cy| < r
    c = np.array([100.0, cy])
    start = np.array([100.0 - math.sqrt(r * r - cy * cy), 0.0]) - [clearance, 0.0]
    wp = arc_waypoints(c, r, start, [1.0, 0.0], clearance_m=clearance)
    path = np.vstack([start, wp])
    # Shorter side: away from the centre.
    assert np.all(np.sign(path[1:-1, 1]) != np.sign(cy)) or len(path) <= 2
    # Chords stay outside the circle.
    a, b = path[:-1], path[1:]
    s = np.linspace(0.0, 1.0, 21)[:, None, None]
    pts = a + s * (b - a)
    assert np.linalg.norm(pts - c, axis=-1).min() >= r - 1e-9
    # Ends where the course emerges, pushed out by the clearance.
    exit_x = 100.0 + math.sqrt(r * r - cy * cy)
    ang_exit = math.atan2(-cy, exit_x - 100.0)
    np.testing.assert_allclose(
        wp[-1], c + (r + clearance) * np.array([math.cos(ang_exit), math.sin(ang_exit)]), atol=1e-9
    )


def test_arc_waypoints_forced_side() -> None:
    """``side="cw"`` goes round clockwise even when counter-clockwise is shorter."""
    wp = arc_waypoints([0.0, 5.0], 10.0, [-9.0, 0.0], [1.0, 0.0], side="cw")
    assert wp[:, 1].max() > 10.0  # over the top: the long way for a centre above the course
    with pytest.raises(ValueError, match="side"):
        arc_waypoints([0.0, 5.0], 10.0, [-9.0, 0.0], [1.0, 0.0], side="left")


def test_polyline_helpers() -> None:
    """Nearest points on a unit square and clockwise tangents of a counter-clockwise polygon."""
    sq = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    near, seg = nearest_on_polyline(np.array([[0.5, -2.0], [3.0, 0.5], [0.5, 0.6]]), sq)
    np.testing.assert_allclose(near, [[0.5, 0.0], [1.0, 0.5], [0.5, 1.0]])
    np.testing.assert_array_equal(seg, [0, 1, 2])
    np.testing.assert_allclose(clockwise_tangent(sq, seg), [[-1, 0], [0, -1], [1, 0]])
    np.testing.assert_allclose(circle_tangent_cw(np.array([[0.0, 5.0]]), np.zeros(2)), [[1.0, 0.0]])


def test_kernel_helpers_match_numpy() -> None:
    """The kernels' sum is numpy's pairwise sum bit for bit (the inner robot's spiral limit is
    a mean over the polyline), and a planned detour always fits the route buffer."""
    from baselines.policies.motion_kernels import arc_route, arc_route_capacity
    from wisar_env.pairwise import pairwise_sum

    rng = np.random.default_rng(3)
    for n in [0, 1, 7, 8, 9, 127, 128, 129, 255, 256, 1000, 4099]:
        x = rng.uniform(0.0, 1e4, n) * rng.choice([1e-6, 1.0, 1e6], n)
        assert pairwise_sum(x, 0, x.shape[0]) == x.sum()
    for r in [0.5, 10.0, 300.0, 5000.0]:
        cap = arc_route_capacity(np.array([1.0, r]), 2.0)
        out = np.empty((cap, 2))
        longest = 0
        for ang in np.linspace(0.0, 2.0 * math.pi, 37):
            # a course through (nearly) the centre sweeps (nearly) half the circle
            for off in (-1e-9, 0.0, 1e-9):
                sx, sy = r * math.cos(ang), r * math.sin(ang)
                hx, hy = -math.cos(ang) - off * math.sin(ang), -math.sin(ang) + off * math.cos(ang)
                w = arc_route(0.0, 0.0, r, sx, sy, hx, hy, 2.0, 0, out)
                longest = max(longest, w)
        assert cap - 1 <= longest <= cap


def test_sweep_waypoints_cover_the_strip() -> None:
    """Parallel tracks two detection radii apart span the strip and start at the centre line."""
    wp = sweep_waypoints(np.zeros(2), 100.0, 4, 20.0, 1)
    assert wp[:, 0].min() == pytest.approx(-50.0) and wp[:, 0].max() == pytest.approx(0.0)
    ys = np.unique(wp[:, 1])
    np.testing.assert_allclose(np.diff(ys), 20.0)
    assert abs(wp[0, 1]) == pytest.approx(10.0)


# ------------------------------------------------------------------------ policies on envs
def _play(env: object, policy: object, spec: EpisodeSpec, steps: int) -> list[np.ndarray]:
    obs, _ = env.reset(
        seed=spec.seed,
        options={
            "target_speed_mps": spec.target_speed_mps,
            "target_heading_rad": spec.target_heading_rad,
        },
    )
    policy.reset(env, spec.seed)
    trail = [env.unwrapped.world.snapshot().robots_m.copy()]
    for _ in range(steps):
        if not env.agents:
            break
        obs, *_ = env.step(policy.act(obs, env))
        trail.append(env.unwrapped.world.snapshot().robots_m.copy())
    return trail


def test_allocation_matches_the_env_deployment() -> None:
    """§VI-A: the policy's curve assignment is the env's deployment allocation
    (1-1-1-2-2-2-2-2-2-3 plus the inner robot for 19 robots)."""
    env = wisar_env.parallel_env("paper_example")
    policy = BasicMotionPolicy()
    _play(env, policy, EpisodeSpec(0, 0, 0.1, 0.0), 0)
    counts = np.bincount(policy._assign[policy._assign >= 0], minlength=10)
    np.testing.assert_array_equal(counts, [1, 1, 1, 2, 2, 2, 2, 2, 2, 3])
    assert (policy._assign == -1).sum() == 1


def test_basic_motion_sweeps_clockwise_along_its_curve() -> None:
    """Fig. 8: after reaching its curve a robot moves clockwise about the LKP, staying near the
    curve between propagations (flat terrain, so curves are circles)."""
    env = wisar_env.parallel_env("flat", n_robots=11, time_limit_s=600.0)
    trail = np.array(_play(env, BasicMotionPolicy(), EpisodeSpec(0, 5, 0.28, 0.0), 9))
    assert trail.shape[0] == 10  # the person is far out: no early find
    view = TeamView.from_env(env)
    rel = trail - view.lkp_m
    ang = np.unwrap(np.arctan2(rel[..., 1], rel[..., 0]), axis=0)
    # Robots on curves (not the inner robot) turn clockwise: angle decreases step by step.
    dang = np.diff(ang[2:, :-1], axis=0)
    assert (dang < 1e-9).mean() > 0.95
    # Each stays within one step's drift of its curve radius.
    radius = np.linalg.norm(rel[2:, :-1], axis=-1)
    assert np.ptp(radius, axis=0).max() < view.speed_mps * view.dt_s


def test_known_obstacle_detour_keeps_clear() -> None:
    """§IV-C: a robot whose course to its curve crosses a known obstacle goes round it, planned
    before contact: it never touches the obstacle (the env's contact would mark it) and still
    reaches its curve."""
    lay = {
        "obstacle_centers_m": ((150.0, 8.0),),
        "obstacle_radii_m": (40.0,),
        "obstacle_known": (True,),
    }
    env = wisar_env.parallel_env(
        "flat", n_robots=1, initial_deployment="lkp", ray_offset_rad=0.0, time_limit_s=1200.0, **lay
    )
    policy = BasicMotionPolicy()
    trail = np.array(_play(env, policy, EpisodeSpec(0, 1, 0.28, math.pi), 12))[:, 0]
    c, r = np.array([150.0, 8.0]), 40.0
    seg = np.linspace(0, 1, 50)[:, None, None]
    pts = trail[:-1] + seg * (trail[1:] - trail[:-1])
    assert np.linalg.norm(pts - c, axis=-1).min() >= r  # never inside, never touching
    assert np.linalg.norm(trail[-1]) > 300.0  # got past it, out to its (outer) curve
    assert trail[:, 1].min() < -30.0  # went round the south side: the centre is north of the ray


def test_unknown_obstacle_becomes_known_then_rounded() -> None:
    """§IV-C: an obstacle unknown a priori is discovered on contact (known to the whole team
    from then on), and the robot then traces its boundary to the far side instead of stalling.
    The obstacle is put across the course the robot takes without it."""
    kw = {"n_robots": 1, "initial_deployment": "lkp", "ray_offset_rad": 0.0, "time_limit_s": 1200.0}
    spec = EpisodeSpec(0, 1, 0.28, math.pi)
    probe = np.array(_play(wisar_env.parallel_env("flat", **kw), BasicMotionPolicy(), spec, 1))
    u = probe[1, 0] / np.linalg.norm(probe[1, 0])
    centre = 150.0 * u + 8.0 * np.array([-u[1], u[0]])
    lay = {
        "obstacle_centers_m": (tuple(centre),),
        "obstacle_radii_m": (40.0,),
        "obstacle_known": (False,),
    }
    env = wisar_env.parallel_env("flat", **kw, **lay)
    trail = np.array(_play(env, BasicMotionPolicy(), spec, 12))[:, 0]
    assert bool(env.unwrapped.world.snapshot().obstacles.known[0])
    assert np.linalg.norm(trail - centre, axis=-1).min() >= 40.0 - 1e-6
    assert trail[-1] @ u > 150.0 + 40.0  # out beyond the obstacle's far side on its course


def test_basic_motion_finds_a_slow_target_in_tiny() -> None:
    """The strategy finds slow targets (0.03 m/s) in the tiny scenario with an inner robot."""
    env = wisar_env.parallel_env("tiny", n_robots=5)
    policy = make_policy("basic_motion")
    found = [
        run_episode(env, policy, EpisodeSpec(i, i, 0.03, 2 * math.pi * i / 6))[0].found
        for i in range(6)
    ]
    assert sum(found) >= 4


def test_random_circles_are_lkp_centred_and_grow() -> None:
    """§V-B: circles about the LKP with radius v_k t, v_k ~ U(0, V_max) fixed per episode."""
    env = wisar_env.parallel_env("paper_example")
    env.reset(seed=3)
    policy = NonProbabilisticPolicy()
    policy.reset(env, 3)
    view = TeamView.from_env(env)
    c = random_circle_curves(view.curves, policy._speeds, view.lkp_m)
    r = np.linalg.norm(c.points_m - view.lkp_m, axis=-1)
    np.testing.assert_allclose(r, np.broadcast_to(policy._speeds * view.t_s, r.shape))
    assert np.all(np.diff(policy._speeds) >= 0) and policy._speeds.max() <= 0.28


def test_every_policy_runs_and_unknown_name_is_rejected() -> None:
    env = wisar_env.parallel_env("tiny")
    for name in POLICIES:
        res, _ = run_episode(env, make_policy(name), EpisodeSpec(0, 0, 0.1, 1.0))
        assert res.policy == name and res.steps >= 1
    with pytest.raises(ValueError, match="unknown policy 'nope'"):
        make_policy("nope")


def test_basic_motion_acts_only_after_reset() -> None:
    env = wisar_env.parallel_env("tiny")
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        BasicMotionPolicy().act(obs, env)


def test_basic_motion_rejects_discrete_actions() -> None:
    env = wisar_env.parallel_env("tiny", action_type="discrete")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="continuous"):
        BasicMotionPolicy().reset(env, 0)


def test_policies_deploy_their_own_way() -> None:
    """The evaluator passes each policy's deployment as ``robots_m``: the §V-B team starts on
    its random circles (radius v_k T_hs about the LKP), the sweep team at its strip starts."""
    env = wisar_env.parallel_env("paper_example")
    cfg = env.unwrapped.config
    policy = NonProbabilisticPolicy()
    start = policy.deployment(cfg, 11)
    env.reset(seed=11, options={"robots_m": start})
    np.testing.assert_allclose(env.unwrapped.world.snapshot().robots_m, start, atol=1e-9)
    radii = NonProbabilisticPolicy.circle_speeds(0.28, 10, 11) * cfg.target.head_start_s
    r = np.linalg.norm(start - np.asarray(cfg.lkp), axis=-1)
    assert np.all(np.min(np.abs(r[:-1, None] - radii[None]), axis=1) < 1e-9) and r[-1] == 0.0
    sweep = make_policy("sweep").deployment(cfg, 0)
    half = 0.28 * cfg.search_end_s  # the square reachable at V_max by the end of the search
    np.testing.assert_allclose(sweep[:, 0], -half + 2 * half * np.arange(19) / 19)
    np.testing.assert_allclose(np.abs(sweep[:, 1]), 10.0)  # the track nearest the LKP


def test_reset_rejects_bad_robot_positions() -> None:
    env = wisar_env.parallel_env("tiny")
    with pytest.raises(ValueError, match=r"options\['robots_m'\] must be a finite \(4, 2\)"):
        env.reset(seed=0, options={"robots_m": np.zeros((3, 2))})
    with pytest.raises(ValueError, match="robots_m"):
        env.reset(seed=0, options={"robots_m": np.full((4, 2), np.nan)})


def _shelter_trips(seeds: range) -> tuple[int, int, int, int]:
    """Play basic motion on ``paper_example`` and follow every shelter trip: (started,
    finished at the shelter, ended because the shelter left the 100 % curve, still under way
    when the episode ended)."""
    from baselines.policies.basic_motion import SHELTER, _inside

    env = wisar_env.parallel_env()
    policy = BasicMotionPolicy()
    started = finished = dropped = ongoing = 0
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        policy.reset(env, seed)
        goal = np.zeros((len(env.possible_agents), 2))
        while env.agents:
            view = TeamView.from_env(env)
            before = policy._mode.copy()
            actions = policy.act(obs, env)  # mode changes take effect here
            going = (policy._mode == SHELTER) & (before != SHELTER)
            ended = (before == SHELTER) & (policy._mode != SHELTER)
            started += int(going.sum())
            goal[going] = policy._goal[going]
            for r in np.flatnonzero(ended):
                if np.linalg.norm(view.robots_m[r] - goal[r]) <= view.speed_mps * view.dt_s:
                    finished += 1
                elif not _inside(policy._poly[-1], goal[r]):
                    dropped += 1
            obs, *_ = env.step(actions)
        ongoing += int((policy._mode == SHELTER).sum())
    return started, finished, dropped, ongoing


def test_started_shelter_trips_are_finished() -> None:
    """§IV-E: a robot sent to inspect a shelter gets there. v0.1 recalled every robot to its
    curve at each curve change while the shelter stayed marked inspected (76 of 150 trips in
    9 traced episodes were aborted, some 57 m short). Now a trip ends either at the shelter or
    because the shelter is no longer inside the 100 % curve."""
    started, finished, dropped, ongoing = _shelter_trips(range(6))
    assert started >= 10
    assert finished + dropped + ongoing == started
