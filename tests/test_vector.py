"""Tests for wisar_env.vector_env: each search equals its own WisarEnv, auto-reset, inputs."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import wisar_env
from wisar_env.seeding import SIMULATION, child, make_streams
from wisar_env.vector import vector_env


def _assert_follows_single_envs(
    venv: Any, envs: list[Any], *, seed: int, rng: np.random.Generator, reach: float = 1.0
) -> None:
    """Search i of ``venv`` and ``envs[i].reset(seed=seed + i)``, driven by the same random
    actions (components in ``[-reach, reach]``), give the same observations, rewards, flags and
    infos, bit for bit (``WisarEnv`` is the one-search view of the same core), until each
    episode ends (the final observation and info kept in the infos, the search restarted)."""
    obs, _ = venv.reset()
    for i, e in enumerate(envs):
        o, _ = e.reset(seed=seed + i)
        np.testing.assert_array_equal(np.stack([o[a] for a in e.possible_agents]), obs[i])
    discrete = venv.config.robots.action_type == "discrete"
    b, live = len(envs), [True] * len(envs)
    while any(live):
        if discrete:
            act = rng.integers(0, 9, (b, venv.n_agents))
        else:
            act = rng.uniform(-reach, reach, (b, venv.n_agents, 2)).astype(np.float32)
        obs, rew, term, trunc, info = venv.step(act)
        for i, e in enumerate(envs):
            if not live[i]:
                continue
            o, r, t, u, inf = e.step({a: act[i, j] for j, a in enumerate(e.possible_agents)})
            a0 = e.possible_agents[0]
            assert (r[a0], t[a0], u[a0]) == (rew[i, 0], term[i], trunc[i])
            ended = t[a0] or u[a0]
            got = info["final_observation"][i] if ended else obs[i]
            np.testing.assert_array_equal(np.stack([o[a] for a in e.possible_agents]), got)
            src = info["final_info"] if ended else info
            assert src["clues_found"][i] == inf[a0]["clues_found"]
            assert src["prediction_version"][i] == inf[a0]["prediction_version"]
            if ended:
                live[i] = False
                assert info["time_s"][i] == venv.config.target.head_start_s  # restarted


@pytest.mark.parametrize("scenario", sorted(wisar_env.SCENARIOS))
def test_each_search_equals_its_single_env_over_whole_episodes(scenario: str) -> None:
    """Search i of ``vector_env(3, seed=0)`` and ``WisarEnv.reset(seed=i)`` follow each other
    bit for bit over whole episodes (actions beyond the unit disk included)."""
    b = 3
    venv = vector_env(b, scenario, seed=0)
    assert venv.observation_space.shape is not None
    envs = [wisar_env.parallel_env(scenario) for _ in range(b)]
    _assert_follows_single_envs(venv, envs, seed=0, rng=np.random.default_rng(3), reach=1.2)
    obs, _ = venv.reset()
    assert obs.shape == (b, venv.n_agents, venv.observation_space.shape[0])


def test_auto_reset_gives_new_episodes_and_reset_repeats() -> None:
    venv = vector_env(2, "tiny", seed=4)
    obs0, _ = venv.reset()
    assert venv.state is not None
    first_speeds = venv.state.person.nominal_mps.copy()
    zero = np.zeros((2, venv.n_agents, 2))
    ends = 0
    for _ in range(venv.params.n_steps):
        _, _, term, trunc, _info = venv.step(zero)
        ends += int((term | trunc).sum())
    assert ends >= 2  # standing still: every search is truncated, then restarted
    assert venv.state is not None and (venv.state.step <= 1).all()
    assert (venv.state.person.nominal_mps != first_speeds).all()  # new draws
    obs1, _ = venv.reset(seed=4)
    np.testing.assert_array_equal(obs0, obs1)


def test_auto_resets_are_the_child_seeds_episodes() -> None:
    """Every auto-reset (drawn ahead in batches) starts exactly the episode of its search's
    next child seed, SeedSequence(entropy, spawn_key=(i, k)), as a reset of its own would,
    bit for bit, for searches that end at different steps and more than once."""
    from dataclasses import fields

    from wisar_env.core.step import reset as core_reset

    venv = vector_env(3, "tiny", seed=9, time_limit_s=600.0)
    venv.reset()
    entropy = np.random.SeedSequence(9).entropy
    episodes = np.ones(3, dtype=int)
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(120):
        _, _, term, trunc, _ = venv.step(rng.uniform(-1.0, 1.0, (3, venv.n_agents, 2)))
        assert venv.state is not None
        for i in np.flatnonzero(term | trunc):
            seed = np.random.SeedSequence(entropy, spawn_key=(int(i), int(episodes[i])))
            want = core_reset(venv.params, [seed])
            got = venv.state.take(np.array([i]))
            for f in fields(got):
                if f.name == "prediction":
                    for g in fields(got.prediction):
                        np.testing.assert_array_equal(getattr(got.prediction, g.name),
                                                      getattr(want.prediction, g.name))  # fmt: skip
                elif f.name != "person":
                    np.testing.assert_array_equal(getattr(got, f.name), getattr(want, f.name))
            np.testing.assert_array_equal(got.person.normals, want.person.normals)
            episodes[i] += 1
            checked += 1
    assert checked >= 6 and (episodes >= 3).all()


def test_the_autoreset_mode_is_declared_gymnasiums_way() -> None:
    """SAME_STEP: the step that ends a search returns the next episode's first observation,
    the ended one's last in ``final_observation`` (what the test above checks)."""
    from gymnasium.vector import AutoresetMode

    venv = vector_env(1, "tiny", seed=0, time_limit_s=600.0)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP
    venv.reset()
    for _ in range(25):
        *_, term, trunc, infos = venv.step(np.zeros((1, venv.n_agents, 2)))
        if (term | trunc).any():
            assert infos["final_obs"] is infos["final_observation"]  # Gymnasium 1.x's key
            break
    else:
        raise AssertionError("no episode ended")


def test_restart_starts_the_next_episodes_in_place() -> None:
    """``restart(idx)`` (TorchRL's reset of the ended searches) starts their next child-seed
    episodes and leaves the others as they are; before a reset it is refused."""
    from wisar_env.core.step import reset as core_reset

    venv = vector_env(3, "tiny", seed=4)
    with pytest.raises(RuntimeError, match="before reset"):
        venv.restart(np.array([0]))
    venv.reset()
    venv.step(np.zeros((3, venv.n_agents, 2)))
    before = venv.state
    fresh = venv.restart(np.array([2]))
    after = venv.state
    assert before is not None and after is not None
    want = core_reset(venv.params, [np.random.SeedSequence(np.random.SeedSequence(4).entropy,
                                                           spawn_key=(2, 1))])  # fmt: skip
    np.testing.assert_array_equal(fresh.robots_m, want.robots_m)
    np.testing.assert_array_equal(after.robots_m[2], want.robots_m[0])
    np.testing.assert_array_equal(after.robots_m[:2], before.robots_m[:2])
    assert after.t_s[2] == 600.0 and (after.t_s[:2] > 600.0).all()
    assert venv.restart(np.array([], dtype=np.intp)) is None  # nothing to restart
    for bad in (np.array([3]), np.array([0, 0]), np.array([0.5]), np.zeros((1, 1), int)):
        with pytest.raises(ValueError, match="idx must be"):
            venv.restart(bad)
    mask = venv.restart(np.array([True, False, False]))  # a mask of the searches
    assert mask is not None and mask.batch_size == 1


def test_reseed_draws_the_next_episodes_from_a_seed_without_touching_the_current_ones() -> None:
    from wisar_env.core.step import reset as core_reset

    venv = vector_env(2, "tiny", seed=0)
    venv.reset()
    now = venv.state
    venv.reseed(40)
    assert venv.state is now
    with pytest.raises(ValueError, match="seed=-1 is invalid"):
        venv.reseed(-1)
    fresh = venv.restart(np.array([1]))
    assert fresh is not None
    np.testing.assert_array_equal(fresh.robots_m, core_reset(venv.params, [41]).robots_m)


def test_actions_are_validated() -> None:
    venv = vector_env(2, "tiny", seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        venv.step(np.zeros((2, 4, 2)))
    venv.reset()
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.zeros((2, 3, 2)))
    bad = np.zeros((2, 4, 2))
    bad[1, 2, 0] = np.nan
    with pytest.raises(ValueError, match="search 1 robot_2"):
        venv.step(bad)
    with pytest.raises(ValueError, match="num_envs"):
        vector_env(0, "tiny")
    with pytest.raises(ValueError, match="num_envs"):
        vector_env(10**9, "tiny")
    with pytest.raises(ValueError, match="seed"):
        vector_env(2, "tiny", seed="0")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed"):
        venv.reset(seed=-1)
    with pytest.raises(ValueError, match="n_robotz"):
        vector_env(2, "tiny", n_robotz=3)
    with pytest.raises(ValueError, match="actions"):
        venv.step(np.zeros((2, 4, 2), dtype=bool))
    dis = vector_env(2, "tiny", seed=0, action_type="discrete")
    dis.reset()
    dis.step(np.full((2, 4), 3))
    with pytest.raises(ValueError, match="0, 8"):
        dis.step(np.full((2, 4), 9))


@pytest.mark.parametrize(
    "overrides",
    [
        {"n_robots": 1},
        {"clue_period_s": None},
        {"shelters_m": (), "shelter_after_s": None},
        {"obstacle_centers_m": (), "obstacle_radii_m": (), "obstacle_known": ()},
        {"action_type": "discrete", "clue_drop_time_known": True},
        {"initial_deployment": "lkp", "decision_dt_s": 45.0, "propagation_period_s": 100.0},
        {"n_obs_teammates": 2},
        {"n_obs_teammates": 6, "initial_deployment": "lkp"},
        {"detection": "lateral_range", "sweep_width_m": 60.0},
        {"person_profile": "hiker"},
        {"person_model": "behavioural"},
        {"person_model": "behavioural", "decision_dt_s": 45.0, "target_speed_mps": 0.8},
    ],
)
def test_edge_settings_equal_single_env(overrides: dict[str, object]) -> None:
    """Corner settings (one robot, no clues / shelters / obstacles, discrete actions, known
    drop times, steps that do not divide the periods, lateral-range detection, a person of
    another profile than the prediction's, the behavioural person) keep vector_env equal
    to WisarEnv."""
    venv = vector_env(2, "tiny", seed=3, **overrides)
    envs = [wisar_env.parallel_env("tiny", **overrides) for _ in range(2)]
    _assert_follows_single_envs(venv, envs, seed=3, rng=np.random.default_rng(5))


@pytest.mark.parametrize("credit", [0.0, 1.0])
def test_coverage_reward_equals_single_env(credit: float) -> None:
    """With the coverage reward on (the shipped PPO setting, w_coverage = 50), vector_env's
    per-robot rewards and coverage shares equal WisarEnv's bit for bit (the same core); they
    contain the swept-mass term (they differ from the rewards
    without it), and with coverage_credit = 1 the robots' rewards differ but sum to n times
    the team reward."""
    b = 2
    kw = {"w_coverage": 50.0, "coverage_credit": credit}
    venv = vector_env(b, "paper_example", seed=0, **kw)
    plain = vector_env(b, "paper_example", seed=0)
    venv.reset()
    plain.reset()
    envs = [wisar_env.parallel_env("paper_example", **kw) for _ in range(b)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    rng = np.random.default_rng(3)
    extra, spread = 0.0, 0.0
    for _ in range(25):
        act = rng.uniform(-1, 1, (b, venv.n_agents, 2)).astype(np.float32)
        _, rew, term, trunc, info = venv.step(act)
        _, rew0, *_ = plain.step(act)
        extra += float((rew - rew0).sum())
        spread += float((rew.max(axis=1) - rew.min(axis=1)).sum())
        share = info["coverage_share"].copy()  # this step's, also for the searches that ended
        ended = term | trunc
        if ended.any():
            share[ended] = info["final_info"]["coverage_share"][ended]
        team = rew0[:, 0] + 50.0 * share.sum(axis=1)
        np.testing.assert_allclose(rew.sum(axis=1), venv.n_agents * team, rtol=1e-9)
        for i, e in enumerate(envs):
            if not e.agents:
                continue
            _, r, _, _, inf = e.step({a: act[i, j] for j, a in enumerate(e.possible_agents)})
            np.testing.assert_array_equal([r[a] for a in e.possible_agents], rew[i])
            shares = [inf[a]["coverage_share"] for a in e.possible_agents]
            np.testing.assert_array_equal(shares, share[i])
    assert extra > 0.1
    assert (spread > 0.1) == (credit > 0.0)


def test_terrain_seeds_run_each_search_on_its_terrain_in_one_batch() -> None:
    """vector_env(terrain_seeds=...) steps all searches in one batch, search i on
    terrain_seeds[i % G] with its first episode seeded seed + i: each search equals
    WisarEnv(terrain_seed=...) reset with that seed (observations, rewards, flags) until it
    ends, and the terrains differ."""
    b, seeds = 5, [11, 12]
    venv = vector_env(b, "tiny", seed=7, terrain_seeds=seeds)
    assert venv.params.heights.shape == (2, 65, 97)
    assert not np.array_equal(venv.params.heights[0], venv.params.heights[1])
    envs = [wisar_env.parallel_env("tiny", terrain_seed=seeds[i % 2]) for i in range(b)]
    for t in range(len(seeds)):
        np.testing.assert_array_equal(
            venv.params.heights[t], envs[t].unwrapped.world.params.heightmap.heights_m
        )
    _assert_follows_single_envs(venv, envs, seed=7, rng=np.random.default_rng(4))
    assert venv.state.terrain.tolist() == [0, 1, 0, 1, 0]  # after the auto-resets too
    with pytest.raises(ValueError, match="must differ"):
        vector_env(2, "tiny", terrain_seeds=[1, 1])
    with pytest.raises(ValueError, match="terrain_seeds and terrain_pool"):
        vector_env(2, "tiny", terrain_seeds=[1, 2], terrain_pool=3)


def test_a_terrain_pool_draws_each_episodes_terrain() -> None:
    """terrain_pool=K: each episode draws one of K terrains (seeds terrain_seed + k) from its
    own terrain stream, in one batch; the episode equals the one-terrain env on that terrain
    with the same seed, bit for bit; auto-resets draw again; the single env draws the same
    terrain as the batch slot with its seed."""
    k, b, first = 4, 12, 20
    venv = vector_env(b, "tiny", seed=3, terrain_pool=k, terrain_seed=first)
    venv.reset()
    drawn = venv.state.terrain.copy()
    assert len(set(drawn.tolist())) > 1 and drawn.min() >= 0 and drawn.max() < k
    envs = [wisar_env.parallel_env("tiny", terrain_seed=first + int(t)) for t in drawn]
    _assert_follows_single_envs(venv, envs, seed=3, rng=np.random.default_rng(0))
    single = wisar_env.parallel_env("tiny", terrain_pool=k, terrain_seed=first)
    for i in range(3):
        single.reset(seed=3 + i)
        world = single.unwrapped.world
        assert int(world.sim.terrain[0]) == drawn[i]
        np.testing.assert_array_equal(world.snapshot().heightmap.heights_m,
                                      venv.params.heights[drawn[i]])  # fmt: skip
        assert world.model.heightmap is world.snapshot().heightmap  # the episode's terrain
    short = vector_env(b, "tiny", seed=3, terrain_pool=k, terrain_seed=first, time_limit_s=60.0)
    short.reset()
    for _ in range(2):  # every search ends on the second step and restarts on its next seed
        short.step(np.zeros((b, short.n_agents, 2)))
    entropy = np.random.SeedSequence(3).entropy
    want = [make_streams(child(np.random.SeedSequence(entropy, spawn_key=(i, 1)), SIMULATION))
            .terrain.integers(k) for i in range(b)]  # fmt: skip
    assert short.state.terrain.tolist() == want


def test_team_states_equal_the_env_state() -> None:
    """venv.team_states() is WisarEnv.state() of each search (bit for bit) at the
    start and after steps with clue finds, and team_states(final=True) is the state of the
    searches that ended, before their restart."""
    b = 3
    venv = vector_env(b, "tiny", seed=0)
    venv.reset()
    envs = [wisar_env.parallel_env("tiny") for _ in range(b)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    rng = np.random.default_rng(1)
    checked_final = 0
    for _ in range(60):
        st = venv.team_states()
        for i, e in enumerate(envs):
            if e.agents:
                np.testing.assert_array_equal(st[i], e.state())
        act = rng.uniform(-1, 1, (b, venv.n_agents, 2)).astype(np.float32)
        _, _, term, trunc, _ = venv.step(act)
        for i, e in enumerate(envs):
            if e.agents:
                e.step({a: act[i, j] for j, a in enumerate(e.possible_agents)})
                if term[i] or trunc[i]:
                    np.testing.assert_array_equal(venv.team_states(final=True)[i], e.state())
                    checked_final += 1
    assert checked_final >= 1


def _layout(infos: dict[str, Any]) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
    return {k: (v.dtype, v.shape) for k, v in infos.items() if not k.startswith("final_")}


@pytest.mark.parametrize("mix", [False, True])
def test_info_contract(mix: bool) -> None:
    """reset's infos have the keys, dtypes and shapes of every step's; a step on which some
    search ends adds final_observation (B, n, D) float32 and a final_info of the same layout
    again; observations are float32 throughout."""
    kw: dict[str, Any] = {"terrain_pool": 3} if mix else {}
    venv = vector_env(4, "tiny", seed=0, time_limit_s=90.0, **kw)
    obs, infos = venv.reset()
    contract = _layout(infos)
    assert set(contract) == {"found", "found_s", "time_s", "prediction_version", "clues_found",
                             "coverage_share"}  # fmt: skip
    assert contract["coverage_share"] == (np.dtype(np.float64), (4, venv.n_agents))
    assert not infos["coverage_share"].any()
    rng, ended = np.random.default_rng(0), False
    for _ in range(4):  # 90 s = 3 steps: every search ends on the third
        assert obs.dtype == np.float32
        obs, *_, infos = venv.step(rng.uniform(-1, 1, (4, venv.n_agents, 2)))
        assert set(infos) - set(contract) <= {"final_observation", "final_obs", "final_info"}
        assert _layout(infos) == contract
        if "final_info" in infos:
            ended = True
            assert _layout(infos["final_info"]) == contract
            assert infos["final_observation"].dtype == np.float32
            assert infos["final_observation"].shape == obs.shape
    assert ended


def test_results_do_not_depend_on_the_thread_count() -> None:
    """Two threads give the one-thread run bit for bit (observations, rewards, flags, infos,
    auto-resets included); a thread count outside [1, cores] is refused by name."""
    runs = []
    for threads in (1, 2):
        venv = vector_env(16, "paper_example", seed=0, num_threads=threads, time_limit_s=600.0)
        rng = np.random.default_rng(0)
        out = [venv.reset()[0]]
        for _ in range(25):  # 20 steps an episode: every search restarts once
            obs, rew, term, trunc, info = venv.step(rng.uniform(-1, 1, (16, 19, 2)))
            out += [obs, rew, term, trunc, info["time_s"], info["coverage_share"]]
        runs.append(out)
    for a, b in zip(*runs, strict=True):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="num_threads"):
        vector_env(2, "tiny", num_threads=0)
    with pytest.raises(ValueError, match="num_threads"):
        vector_env(2, "tiny", num_threads=10_000)


def test_a_batch_that_cannot_fit_is_refused_before_allocating(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With 50 MB available, 1024 paper_example searches (~120 KB each at a step's peak) are
    refused with the estimate and the largest batch that fits; 64 are not."""
    import wisar_env.vector as vector

    monkeypatch.setattr(vector, "_available_bytes", lambda: 50 * 2**20)
    with pytest.raises(ValueError, match=r"num_envs=1024 is invalid here: .* use at most \d+"):
        vector_env(1024, "paper_example")
    assert vector_env(64, "paper_example").num_envs == 64
