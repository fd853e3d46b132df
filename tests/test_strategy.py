"""The basic motion strategy's behaviours ([M11] §IV-D/E), each seen in a short scripted
episode on flat terrain, where the isoprobability curves are circles about the LKP, so the
expected moves follow from plane geometry alone."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wisar_env
from baselines.policies.basic_motion import BasicMotionPolicy, shelter_inspectors
from baselines.policies.team import TeamView

STEP_M = 1.4 * 30.0  # a robot's reach per decision interval, m


def _circles(radii: list[float], m: int = 720) -> np.ndarray:
    ang = np.arange(m) * (2 * math.pi / m)
    return np.stack([np.stack([r * np.cos(ang), r * np.sin(ang)], axis=-1) for r in radii])


def test_shelter_inspectors_by_hand() -> None:
    """Curves: circles of radius 100, 200, 300, 400; the shelter at (210, 0) is nearest to the
    200 m (10 m) and 300 m (90 m) curves. Of each, the nearest free robot within the radius
    goes: never one of another curve however close, never a busy one, never one too far."""
    poly = _circles([100.0, 200.0, 300.0, 400.0])
    shelter = np.array([210.0, 0.0])
    robots = np.array([
        [100.0, 0.0],  # 0: curve 0, 110 m: not one of the two nearest curves
        [200.0, 0.0],  # 1: curve 1, 10 m, busy
        [0.0, 200.0],  # 2: curve 1, 290 m
        [-200.0, 0.0],  # 3: curve 1, 410 m
        [0.0, -300.0],  # 4: curve 2, 366 m
        [-300.0, 0.0],  # 5: curve 2, 510 m
        [400.0, 0.0],  # 6: curve 3, 190 m
    ])  # fmt: skip
    assign = np.array([0, 1, 1, 1, 2, 2, 3])
    free = np.array([True, False, True, True, True, True, True])
    assert shelter_inspectors(shelter, poly, assign, free, robots, 500.0) == [2, 4]
    assert shelter_inspectors(shelter, poly, assign, free, robots, 300.0) == [2]
    assert shelter_inspectors(shelter, poly, assign, free, robots, 280.0) == []
    assert shelter_inspectors(shelter, poly, assign, np.ones(7, bool), robots, 500.0) == [1, 4]


def _radii(view: TeamView) -> np.ndarray:
    """(K,) mean radii of the (circular) curves about their origin, m."""
    return view.curves.arc_m.mean(axis=0)


@pytest.mark.parametrize("radius_m", [500.0, 330.0])
def test_robots_nearest_a_shelter_go_to_it(radius_m: float) -> None:
    """§IV-E on the flat map: 19 robots on ten circles (144 ... 504 m), a shelter 300 m east of
    the LKP. The two circles nearest it are identified from the curves' radii, the robots on
    them from their distance to the LKP; the nearest robot of each, if within ``radius_m``,
    drives straight at the shelter in the first step (42 m, or all the way), and nobody else
    does. With 330 m only one of the two is close enough."""
    env = wisar_env.parallel_env("flat", shelters_m=((300.0, 0.0),), time_limit_s=600.0)
    obs, _ = env.reset(seed=0, options={"target_speed_mps": 0.28, "target_heading_rad": math.pi})
    policy = BasicMotionPolicy(shelter_radius_m=radius_m)
    policy.reset(env, 0)
    view = TeamView.from_env(env)
    shelter = np.array([300.0, 0.0])
    r = _radii(view)
    dist_lkp = np.linalg.norm(view.robots_m - view.lkp_m, axis=1)
    curve_of = np.argmin(np.abs(dist_lkp[:, None] - r[None]), axis=1)
    on_curve = np.abs(dist_lkp - r[curve_of]) < 1.0  # (the inner robot is near the LKP)
    to_shelter = np.linalg.norm(view.robots_m - shelter, axis=1)
    expected = set()
    for k in np.argsort(np.abs(r - 300.0))[:2]:
        cand = np.flatnonzero(on_curve & (curve_of == k))
        best = cand[np.argmin(to_shelter[cand])]
        if to_shelter[best] <= radius_m:
            expected.add(int(best))
    assert len(expected) == (2 if radius_m == 500.0 else 1)
    p0 = view.robots_m.copy()
    env.step(policy.act(obs, env))
    move = env.unwrapped.world.snapshot().robots_m - p0
    aim = (shelter - p0) / to_shelter[:, None]
    heading_there = (np.einsum("ij,ij->i", move, aim) > 0.9999 * np.linalg.norm(move, axis=1)) & (
        np.abs(np.linalg.norm(move, axis=1) - np.minimum(STEP_M, to_shelter)) < 1e-6
    )
    assert set(np.flatnonzero(heading_there).tolist()) == expected


def test_robots_return_to_their_grown_circles_after_a_propagation() -> None:
    """§IV-D: after each change of the curves every curve robot heads for the nearest point of
    its own (new) curve. On the flat map that point lies on the ray from the LKP through the
    robot: in the step after the first propagation (at 2100 s) each of the 18 curve robots
    moves radially, by 42 m or the whole gap to its grown circle."""
    env = wisar_env.parallel_env("flat", time_limit_s=900.0)
    obs, _ = env.reset(seed=5, options={"target_speed_mps": 0.28, "target_heading_rad": 0.0})
    policy = BasicMotionPolicy()
    policy.reset(env, 5)
    view = TeamView.from_env(env)
    r0 = _radii(view)
    d0 = np.linalg.norm(view.robots_m - view.lkp_m, axis=1)
    curve_of = np.argmin(np.abs(d0[:, None] - r0[None]), axis=1)
    robots = np.flatnonzero(np.abs(d0 - r0[curve_of]) < 1.0)
    assert robots.size == 18
    version = view.prediction_version
    while TeamView.from_env(env).prediction_version == version:
        obs, *_ = env.step(policy.act(obs, env))
        assert env.agents, "the episode ended before the first propagation"
    view = TeamView.from_env(env)
    assert view.t_s == pytest.approx(view.head_start_s + 300.0)
    r1 = _radii(view)[curve_of[robots]]
    p0 = view.robots_m[robots] - view.lkp_m
    obs, *_ = env.step(policy.act(obs, env))
    p1 = env.unwrapped.world.snapshot().robots_m[robots] - view.lkp_m
    d_before, d_after = np.linalg.norm(p0, axis=1), np.linalg.norm(p1, axis=1)
    gap = r1 - d_before
    assert (np.abs(gap) > 5.0).sum() >= 15  # nearly every robot is off its new circle
    np.testing.assert_allclose(
        d_after, d_before + np.sign(gap) * np.minimum(np.abs(gap), STEP_M), atol=0.5
    )
    turn = np.abs(np.angle(np.exp(1j * (np.arctan2(p1[:, 1], p1[:, 0]) -
                                        np.arctan2(p0[:, 1], p0[:, 0])))))  # fmt: skip
    assert turn.max() < 2e-3  # radially: no sweep along the circle in that step
