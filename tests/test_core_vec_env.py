"""Tests for training.core_vec_env: the SB3 VecEnv stepping every copy in one call."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec
from training.vec_env import WisarVecEnv

SPEC = EnvSpec("tiny", {"time_limit_s": 600.0})


def test_first_episodes_equal_wisar_vec_env() -> None:
    """Until each copy's first episode ends, CoreVecEnv gives WisarVecEnv's observations,
    rewards, dones and infos (the terminal observation included)."""
    ours, ref = CoreVecEnv(SPEC, 3, seed=2), WisarVecEnv(SPEC, 3, seed=2)
    assert ours.num_envs == ref.num_envs and ours.observation_space == ref.observation_space
    np.testing.assert_allclose(ours.reset(), ref.reset(), atol=1e-5)
    rng = np.random.default_rng(0)
    n = ours.n_agents
    live = np.ones(3, dtype=bool)
    steps = 0
    while live.any():
        act = rng.uniform(-1, 1, (ours.num_envs, 2)).astype(np.float32)
        o1, r1, d1, i1 = ours.step(act)
        o2, r2, d2, i2 = ref.step(act)
        steps += 1
        for c in np.flatnonzero(live):
            sl = slice(c * n, (c + 1) * n)
            np.testing.assert_array_equal(r1[sl], r2[sl])
            np.testing.assert_array_equal(d1[sl], d2[sl])
            for k in range(c * n, (c + 1) * n):
                for key in ("found", "time_s", "prediction_version", "clues_found"):
                    assert i1[k][key] == i2[k][key], key
            if d1[c * n]:
                live[c] = False
                for k in range(c * n, (c + 1) * n):
                    np.testing.assert_allclose(
                        i1[k]["terminal_observation"], i2[k]["terminal_observation"], atol=1e-5
                    )
                    assert i1[k]["TimeLimit.truncated"] == i2[k]["TimeLimit.truncated"]
                assert i1[c * n]["episode"] == pytest.approx(i2[c * n]["episode"], abs=1.0)
                assert i1[c * n]["is_success"] == i2[c * n]["is_success"]
            else:
                np.testing.assert_allclose(o1[sl], o2[sl], atol=1e-5)
    assert steps >= 10
    ours.close()
    ref.close()


def test_ppo_collects_on_the_core_vec_env() -> None:
    """A few hundred PPO steps run on it (SB3 accepts the VecEnv)."""
    from stable_baselines3 import PPO

    vec = CoreVecEnv(SPEC, 2, seed=0)
    model = PPO("MlpPolicy", vec, n_steps=32, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=2 * 4 * 32)
    assert model.num_timesteps >= 256
    with pytest.raises(ValueError, match="n_envs"):
        CoreVecEnv(SPEC, 0)
