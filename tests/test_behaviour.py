"""The behavioural lost person (wisar_env.behaviour, wisar_env.core.behavioural_person): the
strategy mix, Tobler's law, the linear features, closed-form walks of each strategy,
reproducibility, and the predictor person left as it was. Small worlds (the ``tiny``
scenario's grid), so that the kernels also run as Python
(NUMBA_DISABLE_JIT=1, Makefile NOJIT_TESTS)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import wisar_env
from wisar_env.behaviour import (
    DEFAULT_MIX,
    FEATURES_PER_TYPE,
    STRATEGIES,
    STRATEGY_MIXES,
    StrategyMix,
    choose_strategies,
    linear_features,
    mix_for,
    tobler_factor,
)
from wisar_env.config import LayoutConfig, TargetConfig
from wisar_env.core import make_params
from wisar_env.core.behavioural_person import advance_behavioural, walk_factor
from wisar_env.core.params import CoreParams
from wisar_env.core.person import Person, PersonMove, draw_person
from wisar_env.core.step import reset, seed_streams, step
from wisar_env.terrain import HeightMap

TINY = wisar_env.SCENARIOS["tiny"]
RW, RT, DT, SP, VE, BT = range(6)


def only(code: int) -> StrategyMix:
    """The mix that always picks strategy ``code``."""
    p = [0.0] * 6
    p[code] = 1.0
    return StrategyMix(**dict(zip(_NAMES, p, strict=True)))


_NAMES = ("random_walking", "route_travelling", "direction_travelling", "staying_put",
          "view_enhancing", "backtracking")  # fmt: skip


def world(mix: StrategyMix, heights: Any = None, **target: Any) -> CoreParams:
    """The tiny grid, flat (or ``heights``), without obstacles or shelters, the person
    behavioural with ``mix``."""
    cfg = TINY.replace(layout=LayoutConfig(lkp_m=(0.0, 0.0)), relief_m=0.0)
    if heights is not None:
        cfg = cfg.replace(heightmap=HeightMap.from_array(heights, 10.0))
    tg = replace(cfg.target, person_model="behavioural", strategy_mix=mix, **target)
    return make_params(cfg.replace(target=tg))


def walk_episode(
    params: CoreParams, person: Person, rows: range | None = None
) -> tuple[Person, list[PersonMove]]:
    """The person through the head start and every decision step (the core's phases)."""
    nb = person.x_m.shape[0]
    terrain = np.zeros(nb, dtype=np.int64)
    paths = []
    for r in range(params.n_steps + 1) if rows is None else rows:
        person, path = advance_behavioural(params, person, np.full(nb, r, dtype=np.intp),
                                           terrain)  # fmt: skip
        paths.append(path)
    return person, paths


def start(params: CoreParams, seeds: list[int], **kw: Any) -> Person:
    return draw_person(params, [seed_streams(s)[0] for s in seeds], **kw)


def knots(paths: list[PersonMove], b: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(Q,) times and (Q, 2) positions of search ``b``'s path over all phases."""
    t = np.concatenate([p.knot_t[b, : p.n_knots[b]] for p in paths])
    m = np.concatenate([p.knot_m[b, : p.n_knots[b]] for p in paths])
    return t, m


# ----------------------------------------------------------------------------- the mix
def test_strategy_mix_is_checked() -> None:
    with pytest.raises(ValueError, match="staying_put"):
        StrategyMix(random_walking=0.5, route_travelling=0.5, direction_travelling=0.1,
                    staying_put=-0.1, view_enhancing=0.0, backtracking=0.0)  # fmt: skip
    with pytest.raises(ValueError, match=r"sum to 0\.9"):
        StrategyMix(random_walking=0.5, route_travelling=0.4, direction_travelling=0.0,
                    staying_put=0.0, view_enhancing=0.0, backtracking=0.0)  # fmt: skip
    for name, mix in STRATEGY_MIXES.items():
        assert mix.probabilities.sum() == pytest.approx(1.0, abs=1e-12), name
        assert mix.cdf[-1] == 1.0
    assert mix_for("child_1_6") is STRATEGY_MIXES["child_1_6"]
    assert mix_for("someone_else") is DEFAULT_MIX
    assert np.allclose(DEFAULT_MIX.probabilities, 1 / 6)
    assert STRATEGIES == ("RW", "RT", "DT", "SP", "VE", "BT")
    for code in range(6):  # a mix's fields are in the order of STRATEGIES
        assert np.flatnonzero(only(code).probabilities).tolist() == [code]


def test_config_fields_are_checked() -> None:
    with pytest.raises(ValueError, match="person_model='walker' is invalid"):
        TargetConfig(person_model="walker")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="strategy_mix='RW' is invalid"):
        TargetConfig(strategy_mix="RW")  # type: ignore[arg-type]
    assert TargetConfig().mix is STRATEGY_MIXES["child_1_6"]
    assert TargetConfig(strategy_mix=only(SP)).mix == only(SP)


def test_strategy_frequencies_match_the_mix() -> None:
    """(1) Over 60 000 uniforms each strategy's count lies within 4 sigma of ``N p``
    (binomial sigma ``sqrt(N p (1 - p))``), and the chi-square statistic (5 dof) is below
    20.5 (p = 0.001)."""
    mix = STRATEGY_MIXES["child_7_12"]
    n = 60_000
    codes = choose_strategies(mix, np.random.default_rng(7).random(n))
    counts = np.bincount(codes, minlength=6)
    expect = n * mix.probabilities
    assert np.all(np.abs(counts - expect) <= 4.0 * np.sqrt(expect * (1 - mix.probabilities)))
    assert ((counts - expect) ** 2 / expect).sum() < 20.5
    assert choose_strategies(only(BT), [0.0, 0.5, 1.0 - 1e-16]).tolist() == [BT] * 3


def test_the_kernels_decisions_follow_the_mix() -> None:
    """The decisions the kernel takes over the head start (t = 0 and 4 perturbations, 200
    searches) are the mix's draws from the person's uniforms, and their frequencies lie
    within 4 binomial sigma of the mix."""
    mix = STRATEGY_MIXES["child_1_6"]
    params = world(mix)
    person, _ = walk_episode(params, start(params, list(range(200))), rows=range(1))
    log = person.strategy_log[:, :5]
    assert np.all(log >= 0) and np.all(person.strategy_log[:, 6:] == -1)
    np.testing.assert_array_equal(log, choose_strategies(mix, person.uniforms[:, :5, 0]))
    n = log.size
    counts = np.bincount(log.ravel(), minlength=6)
    p = mix.probabilities
    assert np.all(np.abs(counts - n * p) <= 4.0 * np.sqrt(n * p * (1 - p)))


# ----------------------------------------------------------------------------- Tobler
def test_tobler_factor_closed_form() -> None:
    """(4) 1 on the flat, e^0.175 on a 5 % descent (its top), symmetric about it."""
    assert tobler_factor(0.0) == 1.0
    assert tobler_factor(-0.05) == pytest.approx(math.exp(0.175), rel=1e-15)
    assert tobler_factor(0.1) == pytest.approx(math.exp(-3.5 * 0.15 + 0.175), rel=1e-14)
    for d in (0.01, 0.2, 1.0):
        assert tobler_factor(-0.05 + d) == pytest.approx(tobler_factor(-0.05 - d), rel=1e-12)


def test_walk_factor_is_tobler_of_the_slope_ahead_within_the_limits() -> None:
    """On a plane of slope 0.1 east: f(0.1) heading east, f(-0.1) west, 1 north; on a plane
    steeper than the child's 60 deg limit, 0 up and down it, 1 across."""
    p = world(only(DT))
    args = (p.ahead_r, p.ahead_w, np.array([p.slope_law.max_incline_rad,
                                            p.slope_law.max_decline_rad]))  # fmt: skip
    for sx, cases in ((0.1, ((0.0, 0.1), (math.pi, -0.1), (math.pi / 2, 0.0))),
                      (2.5, ((0.0, None), (math.pi, None), (-math.pi / 2, 0.0)))):  # fmt: skip
        hm = HeightMap.plane((sx, 0.0), (65, 97), 10.0)
        for heading, slope in cases:
            got = walk_factor(hm.heights_m, hm.origin_m[0], hm.origin_m[1], 10.0, *args, 0.0,
                              0.0, heading)  # fmt: skip
            want = 0.0 if slope is None else tobler_factor(slope)
            assert got == pytest.approx(want, rel=1e-9, abs=1e-12)


# ----------------------------------------------------------------------------- strategies
def test_direction_travelling_walks_a_straight_line_at_nominal_speed() -> None:
    """(2) 100 % DT on flat ground, no obstacles: position = v t (cos h, sin h) at every
    knot, over the whole episode."""
    v, h = 0.09, 0.3
    params = world(only(DT), target_speed_mps=v, target_heading_rad=h)
    person, paths = walk_episode(params, start(params, [1]))
    t, m = knots(paths)
    np.testing.assert_allclose(m, v * t[:, None] * [math.cos(h), math.sin(h)], atol=1e-9)
    assert t[-1] == params.config.search_end_s
    log = person.strategy_log[0]
    assert np.all(log[:20] == DT) and np.all(log[20:] == -1)  # t = 0 and 19 perturbations
    assert person.speed_mps[0] == v


def test_direction_travelling_up_a_plane_walks_at_tobler_speed() -> None:
    """100 % DT east up a 5 % plane: x = v f(0.05) t."""
    x = -480.0 + 10.0 * np.arange(97)
    v = 0.08
    params = world(only(DT), np.broadcast_to(0.05 * x, (65, 97)), target_speed_mps=v,
                   target_heading_rad=0.0)  # fmt: skip
    _, paths = walk_episode(params, start(params, [2]))
    t, m = knots(paths)
    np.testing.assert_allclose(m[:, 0], v * tobler_factor(0.05) * t, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(m[:, 1], 0.0, atol=1e-9)


def test_staying_put_stays_at_the_lkp() -> None:
    """(3) 100 % SP: every knot at the LKP, speed 0."""
    params = world(only(SP))
    person, paths = walk_episode(params, start(params, [3, 4]))
    for b in range(2):
        _, m = knots(paths, b)
        np.testing.assert_array_equal(m, np.zeros_like(m))
    np.testing.assert_array_equal(person.speed_mps, 0.0)


def test_random_walking_turns_to_the_drawn_heading() -> None:
    """100 % RW: each decision period is a straight leg at ``-pi + 2 pi u[1]``."""
    v = 0.1
    params = world(only(RW), target_speed_mps=v)
    p0 = start(params, [5])
    person, _ = walk_episode(params, p0, rows=range(1))  # the head start: 5 decisions
    headings = -math.pi + 2 * math.pi * p0.uniforms[0, :5, 1]
    legs = v * 120.0 * np.column_stack([np.cos(headings), np.sin(headings)])
    want = np.cumsum(legs, axis=0)[-1]
    np.testing.assert_allclose([person.x_m[0], person.y_m[0]], want, atol=1e-9)


def test_view_enhancing_climbs_to_the_highest_point_nearby_and_stays() -> None:
    """A ramp rising east at 5 % to a plateau at x = 100 m: each decision's goal is the first
    ring point on the plateau, 100 m east along the ramp ahead (x + 100, 0); the person walks
    east (y = 0) until it stands on the plateau at its goal, then stays for good (nothing
    higher in sight)."""
    x = -480.0 + 10.0 * np.arange(97)
    params = world(only(VE), np.broadcast_to(np.minimum(0.05 * x, 5.0), (65, 97)),
                   target_speed_mps=0.12)  # fmt: skip
    person, paths = walk_episode(params, start(params, [6]))
    t, m = knots(paths)
    end = m[-1]
    assert 100.0 <= end[0] <= 200.0 and end[1] == 0.0
    np.testing.assert_array_equal(m[:, 1], 0.0)
    assert np.all(np.diff(m[:, 0]) >= 0.0)
    arrived = t[np.flatnonzero(np.all(m == end, axis=1))[0]]
    assert arrived < 0.5 * params.config.search_end_s
    assert (person.goal_x[0], person.goal_y[0]) == (end[0], end[1])


def test_backtracking_walks_back_to_the_lkp() -> None:
    """Three DT decisions east (360 s at v), then BT: back at the LKP at t = 720 s exactly,
    and there for good."""
    v = 0.1
    mix = StrategyMix(random_walking=0.0, route_travelling=0.0, direction_travelling=0.5,
                      staying_put=0.0, view_enhancing=0.0, backtracking=0.5)  # fmt: skip
    params = world(mix, target_speed_mps=v, target_heading_rad=0.0)
    p0 = start(params, [7])
    u = p0.uniforms.copy()
    u[:, :3, 0], u[:, 3:, 0] = 0.1, 0.9
    person, paths = walk_episode(params, replace(p0, uniforms=u))
    t, m = knots(paths)
    want_x = np.where(t <= 360.0, v * t, np.maximum(v * (720.0 - t), 0.0))
    np.testing.assert_allclose(m[:, 0], want_x, atol=1e-9)
    np.testing.assert_allclose(m[:, 1], 0.0, atol=1e-12)
    assert person.strategy_log[0, :4].tolist() == [DT, DT, DT, BT]


def _distance_to_features(params: CoreParams, pts: np.ndarray) -> np.ndarray:
    segs = params.features_m[0, : params.n_features[0]]
    a, d = segs[:, :2], segs[:, 2:] - segs[:, :2]
    rel = pts[:, None, :] - a[None]
    tt = np.clip((rel * d).sum(-1) / np.maximum((d * d).sum(-1), 1e-300), 0.0, 1.0)
    return np.hypot(*np.moveaxis(rel - tt[..., None] * d, -1, 0)).min(axis=1)


def test_route_travelling_joins_a_feature_and_keeps_to_it() -> None:
    """(5) 100 % RT at 1 m/s on flat ground (the trails only): the person reaches the nearest
    feature point straight away and every knot afterwards lies on a feature (within the
    0.5 m join tolerance); it goes on along the polylines, and back at their ends."""
    params = world(only(RT), target_speed_mps=1.0)
    assert params.n_features[0] == FEATURES_PER_TYPE  # flat: trails only
    person, paths = walk_episode(params, start(params, [8, 9]))
    for b in range(2):
        t, m = knots(paths, b)
        dist = _distance_to_features(params, m)
        joined = int(np.flatnonzero(dist <= 0.5)[0])
        assert dist[0] > 0.5 and t[joined] == pytest.approx(dist[0] / 1.0, rel=1e-9)
        assert np.all(dist[joined:] <= 0.5 + 1e-9)
        travelled = np.hypot(*np.diff(m, axis=0).T).sum()
        assert travelled == pytest.approx(params.config.search_end_s, rel=1e-6)
    assert np.all(person.feature >= 0)


def test_a_mixed_person_on_rugged_ground_with_obstacles_stays_valid() -> None:
    """The default child mix on the tiny scenario (relief, obstacles, shelters) at 0.6 m/s:
    the person stays on the map and out of every obstacle; each decision is taken."""
    cfg = TINY.replace(target=replace(TINY.target, person_model="behavioural",
                                      target_speed_mps=0.6))  # fmt: skip
    params = make_params(cfg)
    person, paths = walk_episode(params, start(params, list(range(6))))
    xmin, xmax, ymin, ymax = params.extent_m
    for b in range(6):
        _, m = knots(paths, b)
        assert np.all((m[:, 0] >= xmin) & (m[:, 0] <= xmax) & (m[:, 1] >= ymin) &
                      (m[:, 1] <= ymax))  # fmt: skip
        gap = np.hypot(*(m[:, None] - params.centers_m[None]).transpose(2, 0, 1))
        assert np.all(gap >= params.radii_m - 1e-9)
    assert np.all((person.strategy_log >= 0) | person.sheltered[:, None])


def test_shelter_seeking_still_works() -> None:
    """100 % DT at 0.1 m/s straight at a shelter 200 m off, seen from 150 m after 900 s:
    it walks on to it (arriving 200 / 0.1 = 2000 s after the LKP) and stays, no more clues."""
    shelter = (-160.0, 120.0)
    cfg = TINY.replace(layout=LayoutConfig(lkp_m=(0.0, 0.0), shelters_m=(shelter,)),
                       relief_m=0.0)  # fmt: skip
    h = math.atan2(shelter[1], shelter[0])
    cfg = cfg.replace(target=replace(cfg.target, person_model="behavioural",
                                     strategy_mix=only(DT), target_speed_mps=0.1,
                                     target_heading_rad=h))  # fmt: skip
    params = make_params(cfg)
    person, paths = walk_episode(params, start(params, [10]))
    t, m = knots(paths)
    at = t[np.flatnonzero(np.hypot(m[:, 0] - shelter[0], m[:, 1] - shelter[1]) < 1e-9)[0]]
    assert at == pytest.approx(2000.0, rel=1e-9)
    assert person.sheltered[0]
    dropped = np.concatenate([p.drop_t[0, : p.drop.shape[1]][p.drop[0]] for p in paths])
    assert dropped.max() < 2000.0


def test_an_impassable_slope_is_walked_across() -> None:
    """DT east up a plane of slope 2.2 (65.6 deg, beyond the child's 60 deg): the person turns
    at once to the nearest passable heading in 15 deg steps, 45 deg left (2.2 cos 45 deg =
    tan 57.3 deg; 30 deg gives 62.3 deg), and walks on it at Tobler's speed."""
    x = -480.0 + 10.0 * np.arange(97)
    params = world(only(DT), np.broadcast_to(2.2 * x, (65, 97)), target_speed_mps=0.5,
                   target_heading_rad=0.0)  # fmt: skip
    person, _ = walk_episode(params, start(params, [11]), rows=range(1))
    h = math.radians(45.0)
    assert person.heading_rad[0] == pytest.approx(h, abs=1e-12)
    dist = math.hypot(person.x_m[0], person.y_m[0])
    assert dist == pytest.approx(0.5 * 600 * tobler_factor(2.2 * math.cos(h)), rel=1e-9)
    assert math.atan2(person.y_m[0], person.x_m[0]) == pytest.approx(h, abs=1e-9)
    assert not person.blocked[0]


def test_with_no_passable_heading_the_person_stands_still() -> None:
    """At the top of a cone of slope 3 (72 deg down every way, beyond the child's 60 deg)
    no heading is passable: the person stays at the LKP, blocked."""
    x = -480.0 + 10.0 * np.arange(97)
    y = -320.0 + 10.0 * np.arange(65)
    cone = -3.0 * np.hypot(x[None, :], y[:, None])
    params = world(only(DT), cone, target_speed_mps=0.5)
    person, paths = walk_episode(params, start(params, [12]), rows=range(2))
    _, m = knots(paths)
    np.testing.assert_array_equal(m, 0.0)
    assert person.blocked[0]
    # nor when it seeks a shelter 100 m off, in sight from 900 s on
    cfg = params.config.replace(layout=LayoutConfig(lkp_m=(0.0, 0.0), shelters_m=((100.0, 0.0),)))
    seeking = make_params(cfg)
    person, paths = walk_episode(seeking, start(seeking, [12]), rows=range(20, 40))
    _, m = knots(paths)
    np.testing.assert_array_equal(m, 0.0)
    assert person.blocked[0] and not person.sheltered[0]


def test_route_travelling_at_speed_uses_at_most_eight_pieces_a_sub_interval() -> None:
    """At 20 m/s a 30 s sub-interval would cover many trail segments: the walk stops after
    8 straight pieces (the rest of the sub-interval stood still), still on the features."""
    params = world(only(RT), target_speed_mps=20.0)
    _, paths = walk_episode(params, start(params, [13]), rows=range(1, 4))
    _, m = knots(paths)
    travelled = np.hypot(*np.diff(m, axis=0).T).sum()
    assert travelled < 20.0 * 90.0
    assert np.all(_distance_to_features(params, m[len(m) // 2 :]) <= 0.5 + 1e-9)


def test_route_travelling_around_an_obstacle_rejoins_the_feature() -> None:
    """An obstacle on the trail the person joins, 60 % of the way from where it joins to the
    segment's end: the slide around it takes the person off the trail (more than 0.5 m);
    it goes back to the nearest feature point and on; it never enters the obstacle."""
    base = world(only(RT), target_speed_mps=0.5)
    segs = base.features_m[0, : base.n_features[0]]
    d = _distance_to_features(base, np.zeros((1, 2)))[0]
    k = int(np.argmin(_distance_to_features_each(segs, np.zeros(2))))
    a, e = segs[k, :2], segs[k, 2:]
    u = e - a
    tt = np.clip(-(a @ u) / (u @ u), 0.0, 1.0)
    join = a + tt * u
    centre = join + 0.6 * (e - join)
    radius = min(5.0, 0.3 * float(np.hypot(*(e - join))))
    cfg = base.config.replace(layout=LayoutConfig(lkp_m=(0.0, 0.0),
                                                  obstacle_centers_m=(tuple(centre),),
                                                  obstacle_radii_m=(radius,)))  # fmt: skip
    cfg = cfg.replace(target=replace(cfg.target, target_heading_rad=math.atan2(u[1], u[0])))
    params = make_params(cfg)
    _, paths = walk_episode(params, start(params, [14]), rows=range(1, 30))
    _, m = knots(paths)
    dist = _distance_to_features(params, m)
    assert d > 0.5 and np.any(dist > 0.5 + 1e-6) and dist[-1] <= 0.5 + 1e-9
    assert np.all(np.hypot(*(m - centre).T) >= radius - 1e-9)


def _distance_to_features_each(segs: np.ndarray, p: np.ndarray) -> np.ndarray:
    a, d = segs[:, :2], segs[:, 2:] - segs[:, :2]
    tt = np.clip(((p - a) * d).sum(-1) / (d * d).sum(-1), 0.0, 1.0)
    return np.hypot(*(p - a - tt[:, None] * d).T)


def _on_l_route(s: np.ndarray) -> np.ndarray:
    """The point at arc length ``s`` going back and forth along (0, 10) - (100, 10) -
    (100, 100): a triangle wave of period 380 m over the 190 m polyline."""
    s = np.mod(s, 380.0)
    s = np.where(s > 190.0, 380.0 - s, s)
    return np.where((s <= 100.0)[:, None], np.column_stack([s, np.full_like(s, 10.0)]),
                    np.column_stack([np.full_like(s, 100.0), s - 90.0]))  # fmt: skip


def test_route_travelling_along_the_users_own_feature() -> None:
    """The user's L-shaped route (two segments, one polyline) at 1 m/s from the LKP heading
    east: north to its nearest point (0, 10) in 10 s, then along it, on round the corner and
    back at each end: the arc length walked is t - 10 at every knot of the head start and
    three steps (600 + 90 s)."""
    route = ((0.0, 10.0, 100.0, 10.0), (100.0, 10.0, 100.0, 100.0))
    params = world(only(RT), target_speed_mps=1.0, target_heading_rad=0.0,
                   feature_segments_m=route)  # fmt: skip
    assert params.n_features.tolist() == [2]
    _, paths = walk_episode(params, start(params, [18]), rows=range(4))
    t, m = knots(paths)
    joining = t <= 10.0
    np.testing.assert_allclose(m[joining], np.column_stack([0.0 * t, t])[joining], atol=1e-9)
    np.testing.assert_allclose(m[~joining], _on_l_route(t[~joining] - 10.0), atol=1e-9)
    assert t[-1] == 690.0


def test_user_feature_segments_are_checked() -> None:
    with pytest.raises(ValueError, match=r"feature_segments_m\[1\]"):
        TargetConfig(feature_segments_m=((0, 0, 1, 1), (0, 0, 1)))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"feature_segments_m\[0\]"):
        TargetConfig(feature_segments_m=((0, 0, 1, math.nan),))
    with pytest.raises(ValueError, match="at most 192 segments"):
        TargetConfig(feature_segments_m=((0.0, 0.0, 1.0, 1.0),) * 193)
    with pytest.raises(ValueError, match="must be a sequence"):
        TargetConfig(feature_segments_m="road")  # type: ignore[arg-type]
    assert TargetConfig(feature_segments_m=np.zeros((0, 4))).feature_segments_m == ()  # type: ignore[arg-type]


# ----------------------------------------------------------------------------- features
def test_linear_features_are_bounded_deterministic_chained_and_on_the_map() -> None:
    hm = make_params(TINY).heightmap
    segs, n = linear_features(hm)
    again, n2 = linear_features(HeightMap(hm.heights_m.copy(), hm.cell_size_m, hm.origin_m))
    np.testing.assert_array_equal(segs, again)
    assert n == n2 and FEATURES_PER_TYPE < n <= 3 * FEATURES_PER_TYPE
    assert segs.shape == (3 * FEATURES_PER_TYPE, 4) and np.isnan(segs[n:]).all()
    used = segs[:n]
    xmin, xmax, ymin, ymax = hm.extent_m
    assert np.all((used[:, [0, 2]] >= xmin) & (used[:, [0, 2]] <= xmax))
    assert np.all((used[:, [1, 3]] >= ymin) & (used[:, [1, 3]] <= ymax))
    starts = hm.sample(used[:, :2])
    ends = hm.sample(used[:, 2:])
    # the first polylines are streams: each segment goes strictly down
    first = int(np.flatnonzero(np.any(used[1:, :2] != used[:-1, 2:], axis=1))[0]) + 1
    assert np.all(ends[:first] < starts[:first])
    flat, n_flat = linear_features(HeightMap.flat((65, 97), 10.0))
    assert n_flat == FEATURES_PER_TYPE  # trails only
    plane, n_plane = linear_features(HeightMap.plane((0.01, 0.0), (65, 97), 10.0))
    assert n_plane > FEATURES_PER_TYPE  # a user map's heights give streams and ridges
    assert not np.array_equal(flat[:64], plane[:64])


def test_each_terrain_of_a_stack_has_its_own_features() -> None:
    cfg = TINY.replace(terrain_seeds=(3, 4), target=replace(TINY.target,
                                                           person_model="behavioural"))  # fmt: skip
    p = make_params(cfg)
    assert p.features_m.shape == (2, 3 * FEATURES_PER_TYPE, 4)
    for t in range(2):
        segs, n = linear_features(p.terrain_map(t))
        assert p.n_features[t] == n
        np.testing.assert_array_equal(p.features_m[t], segs)


# ----------------------------------------------------------------------------- seeding
def test_the_predictor_person_draws_nothing_more() -> None:
    """(7) The predictor person takes exactly 2 + 2 P numbers from the target stream and has
    no decisions; the behavioural one draws the same first numbers and its uniforms after."""
    pred = make_params(TINY)
    beh = make_params(TINY.replace(target=replace(TINY.target, person_model="behavioural")))
    assert pred.n_decisions == 0 and pred.features_m.shape == (1, 0, 4)
    assert beh.n_decisions == beh.n_perturb + 1
    rng = seed_streams(4)[0]
    a = draw_person(pred, [rng])
    ref = seed_streams(4)[0]
    ref.random()
    ref.uniform(-math.pi, math.pi)
    ref.standard_normal(2 * pred.n_perturb)
    assert rng.random() == ref.random()
    assert a.uniforms.shape == (1, 0, 3) and a.strategy_log.shape == (1, 0)
    b = draw_person(beh, [seed_streams(4)[0]])
    for f in ("heading_rad", "nominal_mps", "normals"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert b.uniforms.shape == (1, beh.n_decisions, 3)


def _person_fields(p: Person) -> dict[str, np.ndarray]:
    return {f: getattr(p, f) for f in Person.__slots__}


def test_reproducible_and_a_batch_slot_is_its_single_search() -> None:
    """(6) Same seed, same path; search i of a batch of 3 equals the search alone, over the
    reset and three steps."""
    cfg = TINY.replace(target=replace(TINY.target, person_model="behavioural",
                                      target_speed_mps=0.5))  # fmt: skip
    params = make_params(cfg)
    seeds = [21, 22, 23]
    zero = np.zeros((3, params.n_robots, 2))

    def run(ss: list[int]) -> list[Any]:
        st = reset(params, ss)
        out = [st]
        for _ in range(3):
            st, _ = step(params, st, zero[: len(ss)])
            out.append(st)
        return out

    batch, again = run(seeds), run(seeds)
    for s1, s2 in zip(batch, again, strict=True):
        for k, v in _person_fields(s1.person).items():
            np.testing.assert_array_equal(v, getattr(s2.person, k))
    for i, seed in enumerate(seeds):
        for s1, s2 in zip(batch, run([seed]), strict=True):
            for k, v in _person_fields(s1.person).items():
                np.testing.assert_array_equal(v[i], getattr(s2.person, k)[0])
            np.testing.assert_array_equal(s1.robots_m[i], s2.robots_m[0])
    assert not np.array_equal(batch[-1].person.x_m[0], batch[-1].person.x_m[1])


def test_searches_in_different_phases_move_as_they_would_alone() -> None:
    """Two searches advanced together through different timeline rows (the head start, with
    many sub-intervals, and step 5, padded) move as each does alone."""
    params = world(STRATEGY_MIXES["hiker"], target_speed_mps=0.4)
    both = start(params, [15, 16])
    rows = np.array([0, 5], dtype=np.intp)
    together, path = advance_behavioural(params, both, rows, np.zeros(2, dtype=np.int64))
    for b in range(2):
        one = both.take(np.array([b]))
        alone, p1 = advance_behavioural(params, one, rows[b : b + 1], np.zeros(1, np.int64))
        for k, v in _person_fields(together).items():
            np.testing.assert_array_equal(v[b], getattr(alone, k)[0])
        n = p1.n_knots[0]
        assert path.n_knots[b] == n
        np.testing.assert_array_equal(path.knot_m[b, :n], p1.knot_m[0, :n])


def test_a_search_on_a_stack_reads_its_own_terrains_features() -> None:
    """A route traveller on terrain 1 of ``terrain_seeds=(3, 4)`` walks as on the single
    terrain ``terrain_seed=4`` (its heights and its features)."""
    tg = replace(TINY.target, person_model="behavioural", strategy_mix=only(RT),
                 target_speed_mps=0.7)  # fmt: skip
    stack = make_params(TINY.replace(terrain_seeds=(3, 4), target=tg))
    single = make_params(TINY.replace(terrain_seed=4, target=tg))
    one = np.zeros(1, dtype=np.intp)
    p0 = start(stack, [17])
    a, pa = advance_behavioural(stack, p0, one, np.ones(1, dtype=np.int64))
    b, pb = advance_behavioural(single, p0, one, np.zeros(1, dtype=np.int64))
    np.testing.assert_array_equal(pa.knot_m, pb.knot_m)
    assert a.feature[0] >= 0 and a.feature[0] == b.feature[0]
    c, _ = advance_behavioural(stack, p0, one, np.zeros(1, dtype=np.int64))
    assert (c.x_m[0], c.y_m[0]) != (a.x_m[0], a.y_m[0])
