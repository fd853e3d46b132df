"""Tests for wisar_env.core: the batched core against World, batch slots against B = 1,
detection against a brute-force oracle."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import wisar_env
from tests.oracle.world import ReferenceWorld as World
from wisar_env.core import SimState, make_params, reset, step
from wisar_env.core.sensing import first_contact
from wisar_env.core.step import seed_streams
from wisar_env.scenarios import make_config
from wisar_env.seeding import make_streams

SEEDS = (0, 1, 2)


def _random_velocities(cfg: wisar_env.EnvConfig, rng: np.random.Generator, b: int) -> np.ndarray:
    ang = rng.uniform(-np.pi, np.pi, (b, cfg.robots.n_robots))
    speed = cfg.robots.robot_speed_mps * rng.uniform(0.0, 1.0, (b, cfg.robots.n_robots))
    return np.stack([np.cos(ang), np.sin(ang)], axis=-1) * speed[..., None]


def _assert_same_state(a: SimState, b: SimState) -> None:
    for f in fields(SimState):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in ("person", "prediction"):
            for g in fields(x):
                np.testing.assert_array_equal(getattr(x, g.name), getattr(y, g.name), g.name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=f.name)


def test_streams_are_those_of_the_env() -> None:
    """seed_streams gives WisarEnv.reset(seed=s)'s target and robot streams."""
    ref = make_streams(np.random.SeedSequence(7).spawn(5)[0])
    target, robots = seed_streams(7)
    assert target.random() == ref.target.random()
    assert robots.random() == ref.robots.random()


def test_streams_are_built_on_first_use_and_draw_as_if_built_at_once() -> None:
    """A stream is built when first drawn from, then kept; the order in which streams are
    first used changes no draw (each is its own child of the simulation sequence)."""
    seq = np.random.SeedSequence(11).spawn(5)[0]
    late = make_streams(seq)
    assert late._made == {}  # nothing built yet
    a = late.robots.random(3)
    assert late.robots.random() == make_streams(seq).robots.random(4)[3]  # kept, not rebuilt
    b = make_streams(seq)
    names = ("detection", "ray_jitter", "target", "terrain", "robots")
    draws = {n: getattr(b, n).random(3) for n in names}  # the reverse order of use
    np.testing.assert_array_equal(draws["robots"], a)
    for n in names[:-1]:
        np.testing.assert_array_equal(draws[n], getattr(make_streams(seq), n).random(3), n)
    assert len({tuple(v) for v in draws.values()}) == len(names)  # five different streams
    assert len(late._made) == 1


@pytest.mark.parametrize("scenario", sorted(wisar_env.SCENARIOS))
def test_core_follows_world_over_whole_episodes(scenario: str) -> None:
    """Search b of the core (seed s) and World reset with seed s's streams, driven by the same
    random velocities, agree on every step's events (finds, clues, discoveries, prediction
    changes) and on the positions to 1e-9 m for whole episodes (they differ only by float
    rounding: numpy vs math sin/cos, a sum vs a matrix product)."""
    cfg = make_config(scenario)
    params = make_params(cfg)
    state = reset(params, list(SEEDS))
    worlds = []
    for s in SEEDS:
        w = World(cfg)
        w.reset(make_streams(np.random.SeedSequence(s).spawn(5)[0]))
        worlds.append(w)
    for b, w in enumerate(worlds):
        assert w.state is not None
        np.testing.assert_array_equal(w.state.robots_m, state.robots_m[b])
        assert w._n_clues == state.n_clues[b]
    rng = np.random.default_rng(1)
    events_seen = np.zeros(3, dtype=int)
    for _ in range(params.n_steps):
        vel = _random_velocities(cfg, rng, len(SEEDS))
        state, ev = step(params, state, vel)
        for b, w in enumerate(worlds):
            ws = w.state
            assert ws is not None
            if not ev.stepped[b]:
                assert ws.target_found or ws.t_s >= cfg.search_end_s - 1e-9
                continue
            e = w.step(vel[b])
            assert (e.found, e.new_clues, e.discovered, e.prediction_changed) == (
                ev.found[b],
                ev.new_clues[b],
                ev.discovered[b],
                ev.prediction_changed[b],
            )
            assert ws.prediction_version == state.prediction.version[b]
            assert ws.t_s == state.t_s[b]
            np.testing.assert_allclose(ws.robots_m, state.robots_m[b], atol=1e-9, rtol=0)
            np.testing.assert_allclose(ws.target_m, [state.person.x_m[b], state.person.y_m[b]],
                                       atol=1e-9, rtol=0)  # fmt: skip
            np.testing.assert_allclose(
                ws.curves.points_m, state.prediction.points_m[b], atol=1e-6, rtol=0
            )
            assert ws.target_sheltered == state.person.sheltered[b]
            events_seen += (e.new_clues, e.discovered, e.found)
        if not ev.stepped.any() and state.t_s.min() > cfg.target.head_start_s:
            break
    for b, w in enumerate(worlds):
        assert w.state is not None
        assert w.state.target_found == state.found[b]
        if state.found[b]:
            assert w.state.found_time_s == pytest.approx(state.found_s[b], abs=1e-6)
    if scenario not in ("tiny", "arizona"):  # arizona's person drops no clue
        assert events_seen[0] > 0  # the episodes exercised clue finds


@pytest.mark.parametrize("scenario", sorted(wisar_env.SCENARIOS))
def test_batch_slot_equals_single_search_bit_for_bit(scenario: str) -> None:
    """Slot i of a batch reset with seeds (s_0, ..., s_B) equals the B = 1 batch of seed s_i,
    bit for bit, over whole episodes (some slots end early: they stop while others go on)."""
    cfg = make_config(scenario)
    params = make_params(cfg)
    seeds = [5, 0, 11]
    batch = reset(params, seeds)
    singles = [reset(params, [s]) for s in seeds]
    rng = np.random.default_rng(2)
    for _ in range(params.n_steps):
        vel = _random_velocities(cfg, rng, len(seeds))
        batch, _ = step(params, batch, vel)
        singles = [step(params, one, vel[i : i + 1])[0] for i, one in enumerate(singles)]
    for i, one in enumerate(singles):
        _assert_same_state(batch.take(np.array([i])), one)


def test_ended_searches_are_not_stepped() -> None:
    params = make_params(make_config("tiny"))
    state = reset(params, [0, 1])
    state = state.replace(found=np.array([True, False]))
    new, ev = step(params, state, np.zeros((2, 4, 2)))
    assert ev.stepped.tolist() == [False, True]
    _assert_same_state(new.take(np.array([0])), state.take(np.array([0])))
    assert new.t_s[1] > state.t_s[1]


def test_unsupported_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="terrain_seed"):
        make_params(make_config("tiny", terrain_seed=None))
    with pytest.raises(ValueError, match="seeds"):
        reset(make_params(make_config("tiny")), [])


@given(
    st.floats(-30.0, 30.0),
    st.floats(-30.0, 30.0),
    st.floats(-2.0, 2.0),
    st.floats(-2.0, 2.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(0.0, 20.0),
    st.floats(1.0, 15.0),
)
def test_pair_contact_times_against_sampling(
    x0: float, y0: float, vx: float, vy: float, wx: float, wy: float, t_b: float, r: float
) -> None:
    """A robot on two pieces (a turn at 10 s) against a target piece starting at ``t_b``: the
    contact time equals the first sample time (10k samples) within ``r``, to a sample."""
    a_t0 = np.array([[0.0, 10.0]])
    a_t1 = np.array([[10.0, 30.0]])
    p_mid = np.array([x0 + 10 * vx, y0 + 10 * vy])
    a_p0 = np.array([[[x0, y0], p_mid]])
    a_p1 = np.array([[p_mid, p_mid + 20 * np.array([vy, -vx])]])
    b_t0, b_t1 = np.array([t_b]), np.array([30.0])
    b_p0 = np.array([[0.0, 0.0]])
    b_p1 = b_p0 + (30.0 - t_b) * np.array([[wx, wy]])
    got = first_contact(a_t0[0], a_t1[0], a_p0[0], a_p1[0], b_t0[0], b_t1[0], *b_p0[0],
                        *b_p1[0], r)  # fmt: skip
    t = np.linspace(0.0, 30.0, 10001)
    a_pos = np.where(
        (t < 10.0)[:, None],
        np.array([x0, y0]) + t[:, None] * np.array([vx, vy]),
        p_mid + (t - 10.0)[:, None] * np.array([vy, -vx]),
    )
    frac = np.clip((t - t_b) / max(30.0 - t_b, 1e-12), 0.0, 1.0)
    b_pos = b_p0[0] + frac[:, None] * (b_p1[0] - b_p0[0])
    dist = np.hypot(*(a_pos - b_pos).T)
    inside = (dist <= r) & (t >= t_b)
    slack = 30.0 / 10000 * (1.0 + 4.0 * (abs(vx) + abs(vy) + abs(wx) + abs(wy)))
    if inside.any():
        assert got <= t[inside][0] + 1e-9
        assert got >= t[inside][0] - 30.0 / 10000 - 1e-9
    else:
        # no sample inside: no contact, or one shorter than the sampling can see
        assert not np.isfinite(got) or dist[(t >= got - slack) & (t <= got + slack)].min() <= (
            r + slack * 5.0
        )


@pytest.mark.parametrize("scenario", ["paper_example", "rugged", "likely_direction"])
def test_propagate_many_equals_one_search_propagation(scenario: str) -> None:
    """The batched propagation of searches with different known obstacles, ray offsets and
    curve ages equals IsoprobabilityModel.propagate search by search."""
    from wisar_env.contours import resample_curves
    from wisar_env.core.predict import propagate_many, resample_many

    params = make_params(make_config(scenario))
    state = reset(params, [0, 1, 2, 3])
    known = state.known.copy()
    known[1, -1] = True  # search 1 knows one more obstacle, search 3 all of them
    known[3] = True
    dt = np.array([300.0, 120.0, 300.0, 30.0])
    arc, stopped, iters, points = propagate_many(
        params,
        state.prediction.origin_m,
        state.prediction.ray_angles_rad,
        state.prediction.arc_m,
        dt,
        known,
        state.terrain,
    )
    obs = resample_many(points, state.prediction.ray_angles_rad, 16)
    levels = np.asarray(params.config.prediction.levels)
    for b in range(4):
        ref = params.model_for(known[b]).propagate(state.curves(b, levels), state.t_s[b] + dt[b])
        np.testing.assert_array_equal(arc[b], ref.arc_m)
        np.testing.assert_array_equal(stopped[b], ref.stopped)
        np.testing.assert_array_equal(iters[b], ref.iterations)
        np.testing.assert_allclose(points[b], ref.points_m, atol=1e-9, rtol=0)
        np.testing.assert_allclose(obs[b], resample_curves(ref, 16), atol=1e-9, rtol=0)


def test_team_view_is_what_the_team_knows() -> None:
    """team_view(state) slot b equals TeamView.from_env of the same episode in its own env
    after some steps (curves, known obstacles, clues found), and holds no ground truth."""
    from baselines.policies.team import TeamView
    from wisar_env.core.view import TeamViewBatch, team_view

    names = {f.name for f in fields(TeamViewBatch)}
    assert not {n for n in names if "person" in n or "target" in n} - {"target_radius_m"}
    scenario = "paper_example"
    params = make_params(make_config(scenario))
    state = reset(params, [0, 1])
    envs = [wisar_env.parallel_env(scenario) for _ in range(2)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    rng = np.random.default_rng(4)
    for _ in range(40):
        vel = _random_velocities(params.config, rng, 2)
        state, _ = step(params, state, vel)
        for i, e in enumerate(envs):
            if e.agents:
                e.unwrapped.world.step(vel[i])
    view = team_view(params, state)
    for i, e in enumerate(envs):
        ref, got = TeamView.from_env(e), TeamView.from_batch(view, i)
        assert ref.t_s == got.t_s and ref.prediction_version == got.prediction_version
        np.testing.assert_allclose(ref.robots_m, got.robots_m, atol=1e-9)
        np.testing.assert_allclose(ref.curves.points_m, got.curves.points_m, atol=1e-6)
        np.testing.assert_array_equal(ref.known_radii_m, got.known_radii_m)
        np.testing.assert_allclose(ref.clues_found_m, got.clues_found_m, atol=1e-9)
    alloc = view.allocation()
    assert alloc.shape == (2, params.n_robots) and (alloc >= -1).all()


@pytest.mark.parametrize("scenario", ["tiny", "paper_example"])
def test_coverage_term_follows_world(scenario: str) -> None:
    """With the coverage reward on, each search's newly swept mass and swept fractions follow
    World's (the same density of the current curves, decay at every prediction change,
    negative information) step by step, and the batch slots equal their B = 1 runs bit for
    bit; the gains are positive while robots move and the fractions stay in [0, 1]."""
    cfg = make_config(scenario, w_coverage=50.0, coverage_decay=0.5)
    params = make_params(cfg)
    seeds = [4, 9]
    state = reset(params, seeds)
    singles = [reset(params, [s]) for s in seeds]
    worlds = []
    for s in seeds:
        w = World(cfg)
        w.reset(make_streams(np.random.SeedSequence(s).spawn(5)[0]))
        worlds.append(w)
    for b, w in enumerate(worlds):
        np.testing.assert_array_equal(w._density, state.cov_density[b])
    rng = np.random.default_rng(8)
    gains = []
    changes = 0
    for _ in range(40):
        vel = _random_velocities(cfg, rng, len(seeds))
        state, ev = step(params, state, vel)
        singles = [step(params, one, vel[i : i + 1])[0] for i, one in enumerate(singles)]
        for b, w in enumerate(worlds):
            if not ev.stepped[b]:
                continue
            e = w.step(vel[b])
            assert e.coverage_gain == pytest.approx(ev.coverage_gain[b], rel=1e-9, abs=1e-12)
            np.testing.assert_allclose(w.state.swept_frac, state.cov_swept[b], atol=1e-9)
            gains.append(e.coverage_gain)
            changes += bool(e.prediction_changed)
    for i, one in enumerate(singles):
        _assert_same_state(state.take(np.array([i])), one)
    assert changes > 0 and sum(gains) > 0.0
    assert ((state.cov_swept >= 0.0) & (state.cov_swept <= 1.0)).all()


@pytest.mark.parametrize("length_m", [5.0, 20.0, 30.0, 123.0])
def test_core_slope_weights_are_the_least_squares_slope(length_m: float) -> None:
    """The core's own slope-ahead samples and weights give Eq. (5)'s least-squares slope over
    ``slope_length_m`` (numpy's polyfit on the same offsets), down to the shortest segments
    (one or two 10 m cells: 2 or 3 samples)."""
    params = make_params(make_config("tiny", slope_length_m=length_m))
    r, w = params.ahead_r, params.ahead_w
    assert r[0] == 0.0 and r[-1] == pytest.approx(length_m)
    assert r.size == max(1, round(length_m / 10.0)) + 1
    rng = np.random.default_rng(4)
    for h in rng.normal(0.0, 5.0, (10, r.size)):
        assert h @ w == pytest.approx(np.polyfit(r, h, 1)[0], rel=1e-9, abs=1e-12)
