"""Our own PPO loop (:mod:`training.torch_ppo`) and its GRU policy (:mod:`training.gru_policy`).

Checked against references, not against themselves: the GRU's recurrence against
``torch.nn.GRUCell``; the sequence pass of the update against the step-by-step rollout that
produced the data (the same log-probabilities and values, episode starts included, so the
first epoch's ratio is exactly 1); GAE against SB3's ``RolloutBuffer``; one update raising the
clipped surrogate it optimises; a run reproduced from its seed; the checkpoint round trip; and
``wisar-train`` with ``run.learner = "torch"`` writing a model the evaluators play.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import torch
from gymnasium import spaces

from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec
from training.gru_policy import GRUPolicy
from training.settings import DEFAULTS, check_settings
from training.torch_ppo import PPOSettings, TorchPPO, gae

SPEC = EnvSpec("tiny", {"time_limit_s": 600.0, "n_robots": 3})


def _settings(**policy: object) -> dict:
    s = {k: dict(v) for k, v in DEFAULTS.items()}
    s["run"].update(scenario="tiny", n_envs=2, learner="torch")
    s["env"] = dict(SPEC.overrides)
    s["ppo"].update(n_steps=16, batch_size=48, n_epochs=2)
    s["policy"].update(policy)
    return check_settings(s)


def _model(seed: int = 0, residual: bool = False, **policy: object) -> TorchPPO:
    from stable_baselines3.common.logger import Logger

    from training.ppo import _model as build

    s = _settings(residual=residual, **policy)
    s["run"]["seed"] = seed
    venv = CoreVecEnv(SPEC, 2, seed=seed, residual=residual)
    model = build(s, venv, None, None)
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _collect(model: TorchPPO) -> None:
    from stable_baselines3.common.callbacks import CallbackList

    cb = CallbackList([])
    cb.init_callback(model)  # type: ignore[arg-type]
    assert model.collect(cb)


def test_the_gru_recurrence_is_torch_s_gru_cell() -> None:
    torch.manual_seed(0)
    p = GRUPolicy(spaces.Box(-1, 1, (7,)), spaces.Box(-1, 1, (2,)), net_arch=[5, 4],
                  gru_hidden_size=3)  # fmt: skip
    obs = torch.randn(6, 4, 7)
    starts = torch.zeros(6, 4)
    starts[3, 1] = 1.0
    h0 = torch.randn(4, 3)
    x, h_last = p.features(obs, starts, h0)
    h = h0
    for t in range(6):
        h = h * (1.0 - starts[t, :, None])
        h = p.gru(p.encoder(obs[t]), h)
        torch.testing.assert_close(x[t, :, 5:], h)
        torch.testing.assert_close(x[t, :, :5], p.encoder(obs[t]))
    torch.testing.assert_close(h_last, h)


@pytest.mark.parametrize("gru", [0, 8])
def test_the_update_s_sequence_pass_reproduces_the_rollout(gru: int) -> None:
    """The values and log-probabilities the update recomputes from the stored rollout are the
    ones the rollout recorded, through the episode starts inside it."""
    model = _model(gru_hidden_size=gru, net_arch=[16, 16])
    _collect(model)
    _collect(model)  # a second rollout: its hidden state does not start at 0
    ro = model.rollout
    assert ro.starts[1:].sum() > 0, "no episode ended inside the rollout"
    with torch.no_grad():
        values, logp, _ = model.net.evaluate_sequence(ro.obs, ro.starts, ro.h0, ro.actions)
    torch.testing.assert_close(values, ro.values, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(logp, ro.logp, atol=1e-4, rtol=1e-5)
    if gru:
        assert float(ro.h0.abs().max()) > 0.0


@pytest.mark.parametrize("gru", [0, 8])
def test_a_time_limit_adds_the_final_observation_s_value(gru: int) -> None:
    """At a truncation the stored reward is the env's plus gamma V(final observation), the
    value taken with the hidden state the step left; elsewhere it is the env's."""
    model = _model(gru_hidden_size=gru, net_arch=[16, 16])
    seen: list[tuple[np.ndarray, list[dict]]] = []
    step_wait = model.env.step_wait

    def spy():  # type: ignore[no-untyped-def]
        out = step_wait()
        seen.append((out[1].copy(), out[3]))
        return out

    model.env.step_wait = spy  # type: ignore[method-assign]
    for _ in range(4):  # the tiny episodes (20 steps) end inside these rollouts
        seen.clear()
        h = model._h.clone()
        _collect(model)
        cut = 0
        for t, (env_rewards, infos) in enumerate(seen):
            starts = model.rollout.starts[t]
            h = model.net.step(model.rollout.obs[t], h, starts)[3] if gru else h
            want = torch.as_tensor(env_rewards).clone()
            for i, info in enumerate(infos):
                if info.get("TimeLimit.truncated"):
                    final = torch.as_tensor(info["terminal_observation"])[None]
                    with torch.no_grad():
                        v = model.net.value(final, h[i : i + 1], torch.zeros(1))
                    want[i] += 0.99 * float(v)
                    cut += 1
            torch.testing.assert_close(model.rollout.rewards[t], want, rtol=1e-6, atol=1e-5)
    assert cut > 0, "no episode hit the time limit"


def test_gae_is_sb3_s_rollout_buffer() -> None:
    from stable_baselines3.common.buffers import RolloutBuffer

    rng = np.random.default_rng(1)
    t_len, m = 9, 5
    buf = RolloutBuffer(t_len, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), device="cpu",
                        gamma=0.97, gae_lambda=0.9, n_envs=m)  # fmt: skip
    rewards, values = rng.normal(size=(t_len, m)), rng.normal(size=(t_len, m))
    starts = (rng.random((t_len, m)) < 0.25).astype(np.float32)
    last_values, last_dones = rng.normal(size=m), (rng.random(m) < 0.5).astype(np.float32)
    buf.rewards[:], buf.values[:], buf.episode_starts[:] = rewards, values, starts
    buf.compute_returns_and_advantage(torch.as_tensor(last_values), last_dones)
    adv, ret = gae(*(torch.as_tensor(a, dtype=torch.float64) for a in
                     (rewards, values, starts, last_values, last_dones)), 0.97, 0.9)  # fmt: skip
    np.testing.assert_allclose(adv.numpy(), buf.advantages, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(ret.numpy(), buf.returns, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("gru", [0, 8])
def test_one_update_raises_the_clipped_surrogate(gru: int) -> None:
    model = _model(gru_hidden_size=gru, net_arch=[16, 16])
    _collect(model)
    ro = model.rollout

    def surrogate() -> float:
        with torch.no_grad():
            _, logp, _ = model.net.evaluate_sequence(ro.obs, ro.starts, ro.h0, ro.actions)
        adv = (ro.adv - ro.adv.mean()) / (ro.adv.std() + 1e-8)
        ratio = (logp - ro.logp).exp()
        return float(torch.min(adv * ratio, adv * ratio.clamp(0.8, 1.2)).mean())

    before = surrogate()
    assert abs(before) < 1e-5  # ratio 1 on normalised advantages
    model.update()
    assert surrogate() > before + 1e-4


def test_a_run_is_reproduced_from_its_seed() -> None:
    runs = []
    for _ in range(2):
        model = _model(seed=3, gru_hidden_size=8, net_arch=[16, 16])
        model.learn(3 * 16 * 6)
        runs.append({k: v.clone() for k, v in model.policy.state_dict().items()})
    assert runs[0].keys() == runs[1].keys()
    for k in runs[0]:
        torch.testing.assert_close(runs[0][k], runs[1][k], rtol=0, atol=0)
    other = _model(seed=4, gru_hidden_size=8, net_arch=[16, 16])
    other.learn(3 * 16 * 6)
    assert not torch.equal(other.policy.action_net.weight, runs[0]["action_net.weight"])


def test_a_callback_stops_the_run_at_its_step() -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class StopAt(BaseCallback):
        def _on_step(self) -> bool:
            return self.n_calls < 5

    model = _model()
    model.learn(10**6, callback=[StopAt()])
    assert model.num_timesteps == 5 * model.env.num_envs


def test_the_fresh_gru_residual_is_basic_motion() -> None:
    from baselines import make_policy
    from baselines.evaluation.batch import run_batch
    from baselines.evaluation.episodes import episode_grid
    from training.policy import PPOPolicy

    model = _model(residual=True, gru_hidden_size=8, net_arch=[16, 16])
    policy = PPOPolicy(model.policy, name="ppo")
    assert policy.recurrent and policy.residual_of == "basic_motion"
    config = SPEC.make().unwrapped.config
    specs = episode_grid(config.target.person_speed_pdf, 2, 2, seed=5)
    mine = run_batch(config, lambda: policy, specs)
    ref = run_batch(config, lambda: make_policy("basic_motion"), specs)
    assert [(r.found, r.steps, r.mass_swept) for r in mine] == [
        (r.found, r.steps, r.mass_swept) for r in ref
    ]


def test_the_gru_checkpoint_round_trips_and_is_checked(tmp_path: Path) -> None:
    from training.checkpoint import load_checkpoint, save_checkpoint

    model = _model(gru_hidden_size=8, net_arch=[16, 16])
    model.learn(16 * 6)
    stem = save_checkpoint(tmp_path / "m", model.policy, num_timesteps=96, env_spec=SPEC)
    ck = load_checkpoint(tmp_path / "m")
    assert isinstance(ck.policy, GRUPolicy) and ck.description["policy"]["gru_hidden_size"] == 8
    obs = np.random.default_rng(0).normal(size=(4, model.env.observation_space.shape[0]))
    state_a = state_b = None
    for _ in range(3):  # the memory carries over steps identically
        a, state_a = model.policy.predict(obs.astype(np.float32), state_a)
        b, state_b = ck.policy.predict(obs.astype(np.float32), state_b)
        np.testing.assert_array_equal(a, b)
    assert np.abs(state_a).max() > 0
    desc = json.loads(stem.read_text())
    for field, value, match in (("gru_hidden_size", 0, r"policy\.gru_hidden_size"),
                                ("lstm_hidden_size", 8, r"policy\.gru_hidden_size"),
                                ("gru_hidden_size", 4000, r"policy\.net_arch")):  # fmt: skip
        bad = json.loads(json.dumps(desc))
        bad["policy"][field] = value
        if value == 4000:
            bad["policy"]["net_arch"] = {"pi": [65536], "vf": [65536]}
        stem.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=match):
            load_checkpoint(tmp_path / "m")


def test_the_learner_s_settings_are_checked() -> None:
    s = {k: dict(v) for k, v in DEFAULTS.items()}
    s["policy"]["gru_hidden_size"] = 8
    with pytest.raises(ValueError, match=r"policy\.gru_hidden_size > 0.*run\.learner = 'torch'"):
        check_settings(s)
    s["run"]["learner"] = "torch"
    check_settings(s)
    for table, key, value in (("policy", "lstm_hidden_size", 8), ("policy", "critic", "central"),
                              ("ppo", "target_kl", 0.01), ("run", "learner", "jax")):  # fmt: skip
        bad = {k: dict(v) for k, v in s.items()}
        bad[table][key] = value
        with pytest.raises(ValueError, match=rf"{table}\.{key}"):
            check_settings(bad)
    assert PPOSettings(learning_rate=lambda r: 2 * r).rate(0.25) == 0.5
    model = _model()
    with pytest.raises(ValueError, match=r"ppo\.n_steps = 10000000 .* GiB rollout"):
        TorchPPO(model.policy, model.env, PPOSettings(n_steps=10**7))


def test_wisar_train_with_the_torch_learner_writes_a_model_the_evaluators_play(
    tmp_path: Path,
) -> None:
    from baselines import make_policy
    from training.ppo import main

    out = tmp_path / "run"
    args = ["--set", "run.scenario='tiny'", "--set", "run.learner='torch'", "--set",
            "policy.gru_hidden_size=8", "--set", "policy.net_arch=[16, 16]", "--set",
            "ppo.n_steps=16", "--set", "ppo.batch_size=48", "--n-envs", "2", "--no-progress",
            "--set", "env.time_limit_s=600.0", "--set", "env.n_robots=3"]  # fmt: skip
    assert main([*args, "--timesteps", "200", "--out", str(out)]) == 0
    rows = (out / "progress.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert {"time/iterations", "time/fps", "time/total_timesteps", "train/approx_kl"} <= set(header)
    policy = make_policy(f"ppo:{out}")
    assert policy.recurrent and policy.num_timesteps >= 200
    assert main([*args, "--timesteps", "400", "--out", str(out), "--resume", str(out)]) == 0
    assert make_policy(f"ppo:{out}").num_timesteps >= 400


@pytest.mark.slow  # 40 s: four learners built and run (make test-slow, in CI)
def test_the_learner_bench_times_the_four_learners(capsys: pytest.CaptureFixture[str]) -> None:
    import runpy

    bench = runpy.run_path(str(Path(__file__).parents[1] / "bench" / "bench_learner.py"))
    assert bench["main"](["--n-envs", "1", "--iterations", "1"]) == 0
    rows = [
        ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ") and "µs" not in ln
    ]
    assert [r.split(" | ")[0].lstrip("| ") for r in rows] == [name for name, _ in bench["LEARNERS"]]
    for row in rows:  # a throughput and shares that add up to about 100 %
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert float(cells[1].replace(",", "")) > 0
        shares = [float(c.split(" %")[0]) for c in (cells[2], *cells[3:8])]
        assert 95 <= sum(shares) <= 105, row
