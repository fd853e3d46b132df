"""Tests for wisar_env.env: PettingZoo API, spaces, determinism, episode logic, errors."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pettingzoo.test import api_test, parallel_api_test

import wisar_env
from wisar_env.terrain import HeightMap

ROOT = Path(__file__).resolve().parents[1]


def rollout(env: Any, steps: int, seed: int, act_seed: int = 0) -> list[tuple[Any, ...]]:
    """(obs, rewards, terms, truncs, infos) of ``steps`` steps with seeded random actions."""
    rng = np.random.default_rng(act_seed)
    out = [env.reset(seed=seed)]
    for _ in range(steps):
        if not env.agents:
            break
        acts = {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents}
        out.append(env.step(acts))
    return out


def assert_same(a: list[tuple[Any, ...]], b: list[tuple[Any, ...]]) -> None:
    assert len(a) == len(b)
    for ra, rb in zip(a, b, strict=True):
        for da, db in zip(ra, rb, strict=True):
            assert da.keys() == db.keys()
            for k in da:
                if isinstance(da[k], np.ndarray):
                    np.testing.assert_array_equal(da[k], db[k])
                else:
                    assert da[k] == db[k]


# ------------------------------------------------------------------ PettingZoo API
@pytest.mark.parametrize("kw", [{}, {"action_type": "discrete"}, {"n_robots": 1}])
def test_parallel_api_tiny(kw: dict[str, Any]) -> None:
    parallel_api_test(wisar_env.parallel_env("tiny", **kw), num_cycles=200)


def test_parallel_api_flat_and_paper() -> None:
    parallel_api_test(wisar_env.parallel_env("flat", n_robots=5), num_cycles=25)
    parallel_api_test(wisar_env.parallel_env("paper_example"), num_cycles=12)


def test_aec_api() -> None:
    api_test(wisar_env.env("tiny"), num_cycles=200)
    api_test(wisar_env.env("tiny", action_type="discrete"), num_cycles=100)


def test_metadata_agents_and_spaces() -> None:
    env = wisar_env.parallel_env("tiny")
    assert env.metadata["name"] == "wisar_v1"
    from wisar_env import wisar_v1

    assert wisar_v1.parallel_env is wisar_env.parallel_env
    assert wisar_v1.raw_env is wisar_env.raw_env
    assert env.metadata["render_modes"] == ["human", "rgb_array"]
    assert env.possible_agents == ["robot_0", "robot_1", "robot_2", "robot_3"]
    assert env.observation_space("robot_2") is env.observation_space("robot_2")
    assert env.action_space("robot_2") is env.action_space("robot_2")
    assert env.action_space("robot_0").shape == (2,)
    with pytest.raises(ValueError, match="robot_9"):
        env.observation_space("robot_9")
    sl = env.observation_slices
    covered = np.zeros(env.observation_space("robot_0").shape[0], int)
    for s in sl.values():
        covered[s] += 1
    assert (covered == 1).all()
    assert wisar_env.raw_env is type(env)
    assert wisar_env.__version__ == "0.2.0"


def test_observation_size_independent_of_rays() -> None:
    a = wisar_env.parallel_env("tiny", n_rays=5).observation_space("robot_0")
    b = wisar_env.parallel_env("tiny", n_rays=23).observation_space("robot_0")
    assert a.shape == b.shape


@pytest.mark.parametrize("action_type", ["continuous", "discrete"])
def test_observations_in_space_over_long_rollouts(action_type: str) -> None:
    env = wisar_env.parallel_env("tiny", action_type=action_type, time_limit_s=3000.0)
    env.reset(seed=1)
    space = env.observation_space("robot_0")
    episodes = 0
    for _ in range(1500):
        if not env.agents:
            obs, _ = env.reset()
            episodes += 1
        acts = {a: env.action_space(a).sample() for a in env.agents}
        obs, *_ = env.step(acts)
        for o in obs.values():
            assert o.dtype == np.float32 and space.contains(o)
        assert env.state_space.contains(env.state())
    assert episodes >= 1


def test_quiet_observations_are_well_scaled() -> None:
    env = wisar_env.parallel_env("paper_example")
    obs, _ = env.reset(seed=0)
    o = np.stack(list(obs.values()))
    assert np.abs(o).max() < 3.0  # the clip at 10 is a guard, not the scaling
    pos = o[:, env.observation_slices["position"]]
    assert np.abs(pos).max() <= 1.0


# ------------------------------------------------------------------ determinism
def test_full_episode_determinism() -> None:
    """Same seed + actions: identical everything over a whole 120-step episode; other seeds
    differ (our own test: PettingZoo's seed test checks one step)."""
    mk = lambda: wisar_env.parallel_env("tiny", time_limit_s=3600.0)  # noqa: E731
    a = rollout(mk(), 200, seed=3)
    b = rollout(mk(), 200, seed=3)
    assert len(a) > 100
    assert_same(a, b)
    c = rollout(mk(), 200, seed=4)
    assert not np.array_equal(a[0][0]["robot_0"], c[0][0]["robot_0"]) or not np.array_equal(
        a[-1][0]["robot_0"], c[-1][0]["robot_0"]
    )


def test_gymnasium_reset_pattern() -> None:
    """reset(seed=s), reset(), reset(seed=s), reset() repeat; the two unseeded ones differ
    from the seeded ones."""
    env = wisar_env.parallel_env("tiny", terrain_seed=None)
    o1, _ = env.reset(seed=11)
    o2, _ = env.reset()
    o3, _ = env.reset(seed=11)
    o4, _ = env.reset()
    for k in env.possible_agents:
        np.testing.assert_array_equal(o1[k], o3[k])
        np.testing.assert_array_equal(o2[k], o4[k])
    assert not np.array_equal(o1["robot_0"], o2["robot_0"])


def test_action_spaces_are_seeded() -> None:
    env = wisar_env.parallel_env("tiny")
    env.reset(seed=5)
    x = env.action_space("robot_1").sample()
    env.reset(seed=5)
    np.testing.assert_array_equal(x, env.action_space("robot_1").sample())


# ------------------------------------------------------------------ episode logic
def test_termination_on_find() -> None:
    env = wisar_env.parallel_env("tiny", target_speed_mps=0.0, initial_deployment="lkp")
    env.reset(seed=0)
    _, rew, term, trunc, info = env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert all(term.values()) and not any(trunc.values())
    assert env.agents == []
    assert info["robot_0"]["found"] is True
    cfg = env.config.reward
    assert rew["robot_3"] == pytest.approx(
        cfg.w_find - cfg.w_time + cfg.w_clue * info["robot_0"]["clues_found"]
    )
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def _info_types(infos: dict[str, dict[str, Any]]) -> dict[str, dict[str, type]]:
    return {a: {k: type(v) for k, v in info.items()} for a, info in infos.items()}


@pytest.mark.parametrize("scenario", sorted(wisar_env.SCENARIOS))
@pytest.mark.parametrize("end", ["truncated", "terminated"])
def test_info_contract(scenario: str, end: str) -> None:
    """reset's and every step's infos, the last step's included, carry the same keys with the
    same Python types for every agent (TorchRL's PettingZooWrapper builds its info spec from
    reset's and fails on a key that appears later); observations are float32 throughout."""
    kw: dict[str, Any] = {"time_limit_s": 90.0}
    if end == "terminated":  # robots start on a person who stays put: found on the first step
        kw.update(target_speed_mps=0.0, initial_deployment="lkp")
    env = wisar_env.parallel_env(scenario, **kw)
    steps = rollout(env, 10, seed=3)
    info0 = steps[0][1]
    contract = _info_types(info0)
    assert set(contract) == set(env.possible_agents)
    assert contract["robot_0"] == {"found": bool, "time_s": float, "prediction_version": int,
                                   "clues_found": int, "coverage_share": float}  # fmt: skip
    assert info0["robot_0"]["coverage_share"] == 0.0
    for obs, *_, infos in steps:
        assert _info_types(infos) == {a: contract[a] for a in infos}
        assert {o.dtype for o in obs.values()} == {np.dtype(np.float32)}
    last = steps[-1]
    assert set(last[-1]) == set(env.possible_agents)  # the final step reports every agent
    assert all(last[2 if end == "terminated" else 3].values())
    assert env.agents == []


def test_truncation_at_time_limit() -> None:
    env = wisar_env.parallel_env("tiny", time_limit_s=75.0)
    env.reset(seed=0)
    far = {a: np.zeros(2, np.float32) for a in env.agents}
    env.world.place_robots(np.full((4, 2), -470.0))
    for k in range(3):
        _, rew, term, trunc, info = env.step(far)
        assert not any(term.values())
        assert all(trunc.values()) is (k == 2)
        assert rew["robot_0"] == pytest.approx(-0.01)
    assert info["robot_0"]["time_s"] == pytest.approx(600.0 + 75.0)  # partial last step
    assert env.agents == []


def test_options_set_the_target() -> None:
    env = wisar_env.parallel_env("tiny")
    env.reset(seed=0, options={"target_speed_mps": 0.05, "target_heading_rad": 1.0})
    assert env.world.snapshot().target_nominal_speed_mps == 0.05
    with pytest.raises(ValueError, match="target_speed_mps"):
        env.reset(seed=0, options={"target_speed_mps": -1.0})


def test_a_clue_find_changes_curves_and_observations() -> None:
    env = wisar_env.parallel_env("tiny", shelters_m=())
    env.reset(seed=2)
    s = env.world.snapshot()
    assert len(s.clues_m) >= 1
    zero = {a: np.zeros(2, np.float32) for a in env.agents}
    robots = np.full((4, 2), -470.0)
    robots[0] = s.clues_m[0]
    env.world.place_robots(robots)
    old_origin = s.curves.origin_m.copy()
    obs, rew, *_, info = env.step(zero)
    s = env.world.snapshot()
    assert info["robot_0"]["clues_found"] == 1 and info["robot_0"]["prediction_version"] == 1
    assert rew["robot_0"] == pytest.approx(1.0 - 0.01)
    assert not np.allclose(s.curves.origin_m, old_origin)
    sl = env.observation_slices
    o = obs["robot_1"]
    np.testing.assert_allclose(
        o[sl["origin"]], (s.clues_m[0] - s.robots_m[1]) / env.config.obs_scale_m, rtol=1e-5
    )
    assert o[sl["clues"]][0] == pytest.approx(0.1) and o[sl["clues"]][-1] == 1.0
    obs2, *_ = env.step(zero)  # curves hold between updates
    np.testing.assert_allclose(obs2["robot_1"][sl["curves"]], o[sl["curves"]], rtol=1e-6)


def test_user_heightmap() -> None:
    hm = HeightMap.plane((0.05, -0.02), (40, 70), 12.0)
    env = wisar_env.parallel_env("tiny", heightmap=hm, obstacle_centers_m=(), obstacle_radii_m=(),
                                 obstacle_known=(), shelters_m=())  # fmt: skip
    rollout(env, 5, seed=0)
    assert env.world.snapshot().heightmap is hm


# ------------------------------------------------------------------ errors
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_name_the_agent(bad: float) -> None:
    env = wisar_env.parallel_env("tiny")
    env.reset(seed=0)
    acts = {a: np.zeros(2, np.float32) for a in env.agents}
    acts["robot_2"] = np.array([0.1, bad], np.float32)
    with pytest.raises(ValueError, match="robot_2"):
        env.step(acts)


def test_malformed_actions() -> None:
    env = wisar_env.parallel_env("tiny")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="robot_7"):
        env.step({"robot_7": np.zeros(2)})
    with pytest.raises(ValueError, match="robot_1"):
        env.step({"robot_1": np.zeros(3)})
    denv = wisar_env.parallel_env("tiny", action_type="discrete")
    denv.reset(seed=0)
    with pytest.raises(ValueError, match="robot_0"):
        denv.step({"robot_0": 9})
    denv.step({"robot_0": 3, "robot_1": None})  # None and missing mean stay


def test_invalid_config_names_it() -> None:
    with pytest.raises(ValueError, match="n_robots"):
        wisar_env.parallel_env("tiny", n_robots=-1)
    with pytest.raises(ValueError, match="did you mean 'n_rays'"):
        wisar_env.parallel_env("tiny", n_ray=5)
    with pytest.raises(ValueError, match="render_mode"):
        wisar_env.parallel_env("tiny", render_mode="ascii")


def test_continuous_actions_are_clipped_to_the_unit_disk() -> None:
    env = wisar_env.parallel_env("tiny", n_robots=1, obstacle_centers_m=(), obstacle_radii_m=(),
                                 obstacle_known=(), shelters_m=())  # fmt: skip
    env.reset(seed=0)
    env.world.place_robots(np.array([[-300.0, -200.0]]))
    obs, *_ = env.step({"robot_0": np.array([1.0, 1.0], np.float32)})
    v = obs["robot_0"][env.observation_slices["velocity"]]
    assert np.hypot(*v) == pytest.approx(1.0, abs=1e-6)
    assert v[0] == pytest.approx(math.sqrt(0.5), abs=1e-6)


# ------------------------------------------------------------------ packaging and docs
def test_import_needs_no_matplotlib() -> None:
    code = (
        "import sys, wisar_env\n"
        "assert 'matplotlib' not in sys.modules and 'torch' not in sys.modules"
    )
    subprocess.run(
        [sys.executable, "-c", code], check=True, env=os.environ | {"PYTHONPATH": str(ROOT)}
    )


@pytest.mark.parametrize("doc", ["docs/env.md", "README.md"])
def test_docs_quick_start_runs(doc: str) -> None:
    """The first python block of the page runs as written."""
    text = (ROOT / doc).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    exec(compile(blocks[0], doc, "exec"), {})


def test_render_api() -> None:
    """PettingZoo's render_test on the AEC env (human mode on the Agg backend)."""
    code = (
        "import wisar_env\n"
        "from pettingzoo.test import render_test\n"
        "render_test(lambda render_mode=None: wisar_env.env('tiny', render_mode=render_mode))\n"
        "e = wisar_env.parallel_env('tiny', render_mode='rgb_array'); e.reset(seed=0)\n"
        "f = e.render(); assert f.ndim == 3 and f.shape[2] == 3 and f.dtype.name == 'uint8'\n"
        "e.close()\n"
    )
    envvars = os.environ | {"MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    subprocess.run([sys.executable, "-c", code], check=True, env=envvars, timeout=120)


@given(
    n_robots=st.integers(1, 7),
    n_rays=st.integers(3, 24),
    n_obs_rays=st.integers(3, 20),
    action_type=st.sampled_from(["continuous", "discrete"]),
    seed=st.integers(0, 2**16),
)
@settings(max_examples=15)
def test_observations_in_space_for_random_configs(
    n_robots: int, n_rays: int, n_obs_rays: int, action_type: str, seed: int
) -> None:
    """STYLE §3: obs stay in their space for random valid configs, not just the presets."""
    env = wisar_env.parallel_env(
        "tiny", n_robots=n_robots, n_rays=n_rays, n_obs_rays=n_obs_rays, action_type=action_type
    )
    obs, _ = env.reset(seed=seed)
    for _ in range(25):
        for agent, o in obs.items():
            assert env.observation_space(agent).contains(o), agent
        if not env.agents:
            break
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert env.state_space.contains(env.state())


@pytest.mark.parametrize("n_robots", [1, 2, 6, 19])
def test_nearest_teammates_observation_fits_any_team_size(n_robots: int) -> None:
    """With n_obs_teammates = 5 the observation has one size for every team, and its teammate
    block holds the 5 nearest teammates (brute force over all pairs), nearest first, with
    present flags and zero rows when the team has fewer; the PettingZoo checker passes."""
    k = 5
    e = wisar_env.parallel_env("paper_example", n_robots=n_robots, n_obs_teammates=k)
    ref = wisar_env.parallel_env("paper_example", n_robots=19, n_obs_teammates=k)
    assert e.observation_space("robot_0").shape == ref.observation_space("robot_0").shape
    obs, _ = e.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(3):
        obs, *_ = e.step({a: rng.uniform(-1, 1, 2) for a in e.agents})
    pos = e.world.snapshot().robots_m / e.config.obs_scale_m
    sl = e.observation_slices["teammates"]
    for i, a in enumerate(e.possible_agents):
        block = obs[a][sl].reshape(k, 3)
        others = [j for j in range(n_robots) if j != i]
        d = [math.dist(pos[j], pos[i]) for j in others]
        near = [others[j] for j in sorted(range(len(others)), key=lambda j: (d[j], j))[:k]]
        want = np.zeros((k, 3))
        for row, j in enumerate(near):
            want[row] = (*(pos[j] - pos[i]), 1.0)
        np.testing.assert_allclose(block, want, atol=1e-6)
    if n_robots <= 2:
        parallel_api_test(
            wisar_env.parallel_env("tiny", n_robots=n_robots, n_obs_teammates=2), num_cycles=30
        )
