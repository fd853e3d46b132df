"""PPO training: the SB3 VecEnv's contract, the SuperSuit route, SB3's env checker, and a
train -> save -> load -> evaluate round trip (a longer smoke run is marked ``slow``)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
pytest.importorskip("torch")

from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec

# Short episodes (20 steps) so that episode ends happen within a few steps.
SPEC = EnvSpec("tiny", {"time_limit_s": 600.0})


def _random_actions(vec: object, steps: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (steps, vec.num_envs, 2)).astype(np.float32)  # type: ignore[attr-defined]


def _rollout(vec: object, actions: np.ndarray) -> tuple[list[np.ndarray], list[list[dict]]]:
    obs = [vec.reset()]  # type: ignore[attr-defined]
    infos = []
    for a in actions:
        o, _, _, i = vec.step(a)  # type: ignore[attr-defined]
        obs.append(o)
        infos.append(i)
    return obs, infos


# ----------------------------------------------------------------------------- the VecEnv
def test_vec_env_shapes_and_spaces() -> None:
    vec = CoreVecEnv(SPEC, 3, seed=0)
    n = vec.n_agents
    assert vec.num_envs == 3 * n == 12
    obs = vec.reset()
    assert obs.shape == (12, *vec.observation_space.shape) and obs.dtype == np.float32
    assert all(vec.observation_space.contains(o) for o in obs)
    o, r, d, infos = vec.step(np.zeros((12, 2), np.float32))
    assert o.shape == obs.shape and r.shape == (12,) and d.shape == (12,) and len(infos) == 12
    assert r.dtype == np.float32 and d.dtype == bool
    # the team reward is shared inside a copy
    np.testing.assert_array_equal(r.reshape(3, n), r.reshape(3, n)[:, :1].repeat(n, 1))
    vec.close()


def test_vec_env_auto_reset_terminal_observation_and_episode_info() -> None:
    vec = CoreVecEnv(SPEC, 2, seed=1)
    n, steps = vec.n_agents, 45
    obs, infos = _rollout(vec, _random_actions(vec, steps))
    ended = 0
    for t, step_infos in enumerate(infos):
        for c in range(2):
            block = step_infos[c * n : (c + 1) * n]
            if "terminal_observation" not in block[0]:
                assert all("episode" not in i for i in block)
                continue
            ended += 1
            assert all("terminal_observation" in i for i in block)
            ep = block[0]["episode"]
            assert set(ep) == {"r", "l", "t"} and 1 <= ep["l"] <= 20
            assert all("episode" not in i for i in block[1:])  # once per episode, not per robot
            assert block[0]["is_success"] == block[0]["found"]
            assert block[0]["TimeLimit.truncated"] == (not block[0]["found"])
            assert block[0]["TimeLimit.truncated"] == (ep["l"] == 20)
            # the returned observation is the new episode's: a fresh reset's time feature is 0
            term = block[0]["terminal_observation"]
            assert not np.array_equal(term, obs[t + 1][c * n])
    assert ended >= 2
    vec.close()


def test_vec_env_episode_return_matches_rewards() -> None:
    vec = CoreVecEnv(SPEC, 1, seed=2)
    vec.reset()
    total = 0.0
    for a in _random_actions(vec, 60, seed=3):
        _, r, d, infos = vec.step(a)
        total += float(r[0])
        if d[0]:
            assert infos[0]["episode"]["r"] == pytest.approx(total, rel=1e-5, abs=1e-5)
            total = 0.0
    vec.close()


def test_vec_env_deterministic_for_a_seed() -> None:
    def run(seed: int) -> list[np.ndarray]:
        vec = CoreVecEnv(SPEC, 2, seed=seed)
        obs, _ = _rollout(vec, _random_actions(vec, 50))
        vec.close()
        return obs

    a, b, c = run(7), run(7), run(8)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=True))
    # copies get seeds seed + i: copy 1 of seed 7 starts like copy 0 of seed 8
    n = len(a[0]) // 2
    np.testing.assert_array_equal(a[0][n:], c[0][:n])


def test_vec_env_attribute_methods() -> None:
    """CoreVecEnv's attribute methods reach the one vector env behind every sub-environment."""
    vec = CoreVecEnv(SPEC, 2, seed=0)
    n = vec.n_agents
    assert vec.get_attr("render_mode") == [None] * vec.num_envs
    assert vec.get_attr("config", indices=[0, n])[0].robots.n_robots == n
    vec.set_attr("marker", 5, indices=[n])
    assert vec.get_attr("marker", indices=0) == [5] and vec.venv.marker == 5  # type: ignore[attr-defined]
    vec.reset()
    states = vec.env_method("team_states", indices=[0, n])
    assert len(states) == 2 and np.array_equal(states[0], states[1])
    assert states[0].shape == (2, vec.venv.layout.state_size)
    assert vec.env_is_wrapped(object) == [False] * vec.num_envs
    assert vec.seed(10) == [10, 11]
    with pytest.raises(ValueError, match="n_envs"):
        CoreVecEnv(SPEC, 0)
    vec.close()


def test_vec_env_monitor_csv(tmp_path: Path) -> None:
    path = tmp_path / "episodes.csv"
    vec = CoreVecEnv(SPEC, 1, seed=0, monitor_path=path)
    _rollout(vec, _random_actions(vec, 45))
    vec.close()
    lines = path.read_text().splitlines()
    assert lines[0] == "r,l,t,found,time_to_find_s,copy" and len(lines) >= 3


# ----------------------------------------------------------------------------- SuperSuit
def test_supersuit_raw_route_steps_but_lacks_seed() -> None:
    """As users write it, the route steps but ``seed`` (hence ``PPO(seed=...)``) is broken."""
    pytest.importorskip("supersuit")
    from training.supersuit_route import raw_supersuit_vec_env

    vec = raw_supersuit_vec_env(SPEC, 2)
    assert vec.num_envs == 8
    vec.reset()
    saw_end = False
    for a in _random_actions(vec, 25):
        _, _, d, infos = vec.step(a)
        if d.any():
            k = int(np.flatnonzero(d)[0])
            # the final infos are clobbered by the reset's: found is never True at an end
            assert infos[k]["found"] is False and "TimeLimit.truncated" not in infos[k]
            saw_end = True
    assert saw_end
    with pytest.raises(AttributeError, match="seed"):
        vec.seed(0)


def _copies_rollout(
    spec: EnvSpec, n_copies: int, seed: int, actions: np.ndarray
) -> tuple[list[np.ndarray], list[dict[int, bool]]]:
    """The reference of a route with one WisarEnv per copy: copy ``i`` reset with ``seed + i``,
    stepped on its robots' actions and reset (continuing its streams) when its episode ends.

    Returns:
        The (num_envs, D) observations after the reset and after every step, and per step
        ``{copy: found}`` for the copies whose episode ended.
    """
    envs = [spec.make() for _ in range(n_copies)]
    agents = envs[0].possible_agents
    n = len(agents)
    now = [env.reset(seed=seed + i)[0] for i, env in enumerate(envs)]
    obs = [np.concatenate([np.stack([o[a] for a in agents]) for o in now])]
    ends: list[dict[int, bool]] = []
    for act in actions:
        ended = {}
        for i, env in enumerate(envs):
            block = act[i * n : (i + 1) * n]
            now[i], _, _, _, infos = env.step(dict(zip(agents, block, strict=True)))
            if not env.agents:
                ended[i] = bool(infos[agents[0]]["found"])
                now[i] = env.reset()[0]
        obs.append(np.concatenate([np.stack([o[a] for a in agents]) for o in now]))
        ends.append(ended)
    return obs, ends


def test_supersuit_fixed_route_matches_the_single_envs() -> None:
    """The fixed route gives the observations of one WisarEnv per copy (reset with
    ``seed + i``, then continuing its streams), and at each episode's end the episode
    statistics (once per copy) and truncation flag (every robot) of that episode."""
    pytest.importorskip("supersuit")
    from training.supersuit_route import make_supersuit_vec_env

    theirs = make_supersuit_vec_env(SPEC, 2, seed=4)
    n = theirs.n_agents
    actions = _random_actions(theirs, 45, seed=5)
    o1, ends = _copies_rollout(SPEC, 2, 4, actions)
    o2, i2 = _rollout(theirs, actions)
    assert all(np.array_equal(x, y) for x, y in zip(o1, o2, strict=True))
    assert sum(len(e) for e in ends) >= 2
    for ended, step_infos in zip(ends, i2, strict=True):
        for k, x in enumerate(step_infos):
            c, first = k // n, k % n == 0
            assert ("TimeLimit.truncated" in x) == (c in ended)
            assert ("episode" in x) == ("is_success" in x) == (c in ended and first)
            if c in ended:
                assert x["TimeLimit.truncated"] == (not ended[c])
                assert x.get("is_success", ended[c]) == ended[c]
    assert theirs.get_attr("config", indices=0)[0] == SPEC.make().unwrapped.config
    theirs.close()


def test_supersuit_route_attribute_methods() -> None:
    """The SuperSuit route's attribute methods reach the WisarEnv of the copy behind each
    sub-environment (once per copy)."""
    pytest.importorskip("supersuit")
    from training.supersuit_route import make_supersuit_vec_env

    vec = make_supersuit_vec_env(SPEC, 2, seed=0)
    n = vec.n_agents
    assert vec.get_attr("render_mode") == [None] * vec.num_envs
    assert vec.get_attr("config", indices=[0, n])[0].robots.n_robots == n
    vec.set_attr("marker", 5, indices=[n])
    assert vec.get_attr("marker", indices=n) == [5] and not hasattr(vec.copies[0], "marker")
    vec.reset()
    states = vec.env_method("state", indices=[0, 1])
    assert len(states) == 2 and np.array_equal(states[0], states[1])
    assert vec.env_is_wrapped(object) == [False] * vec.num_envs
    assert vec.seed(10) == [10, 11]
    vec.close()


# ----------------------------------------------------------------------------- single agent
def test_single_agent_view_passes_sb3_check_env() -> None:
    from stable_baselines3.common.env_checker import check_env

    from wisar_env.single_agent import SingleAgentView

    for others in ("zero", "same"):
        check_env(SingleAgentView(SPEC, others=others), warn=True)
    disc = EnvSpec("tiny", {"action_type": "discrete", "time_limit_s": 600.0})
    check_env(SingleAgentView(disc), warn=True)
    with pytest.raises(ValueError, match="agent"):
        SingleAgentView(SPEC, agent="robot_99")


# ----------------------------------------------------------------------------- CLI round trip
_TEST_CONFIG = """
[run]
scenario = "tiny"
n_envs = 1
checkpoint_every = 256
[env]
time_limit_s = 600.0
w_coverage = 5.0
[ppo]
n_steps = 32
batch_size = 64
n_epochs = 2
[policy]
net_arch = [32, 32]
"""


def _train(tmp_path: Path, *extra: str) -> Path:
    """A 512-step run on the tiny scenario from a test config (not the shipped default)."""
    from training.ppo import main

    config = tmp_path / "test.toml"
    tmp_path.mkdir(parents=True, exist_ok=True)
    config.write_text(_TEST_CONFIG)
    out = tmp_path / "run"
    argv = ["--config", str(config), "--out", str(out), "--timesteps", "512", "--no-progress"]
    assert main([*argv, "--seed", "0", *extra]) == 0
    return out


def test_train_save_load_evaluate(tmp_path: Path) -> None:
    from baselines import make_policy
    from baselines.evaluate import evaluate

    out = _train(tmp_path)
    assert (out / "model.pt").is_file() and (out / "model.json").is_file()
    assert (out / "progress.csv").is_file() and not list(out.rglob("*.zip"))
    assert list((out / "checkpoints").glob("ppo_*_steps.json"))
    assert list(out.glob("events.out.tfevents.*"))
    record = json.loads((out / "env_config.json").read_text())
    assert record["scenario"] == "tiny" and record["overrides"]["w_coverage"] == 5.0
    assert record["config"]["robots"]["n_robots"] == 4
    policy = make_policy(f"ppo:{out / 'model.json'}")
    assert policy.name.startswith("ppo:") and policy.env_spec == EnvSpec.from_dict(record)
    results = evaluate(
        [f"ppo:{out / 'model.json'}", "basic_motion"],
        scenario="tiny",
        overrides={"time_limit_s": 600.0},
        n_speeds=1,
        n_directions=2,
        progress=False,
    )
    assert [r.policy for r in results] == [policy.name] * 2 + ["basic_motion"] * 2
    assert all(1 <= r.steps <= 20 for r in results)
    # resume continues the step count from the checkpoint
    ckpt = sorted((out / "checkpoints").glob("ppo_*_steps.json"))[0]
    from training.ppo import main

    res = tmp_path / "resumed"
    argv = ["--resume", str(ckpt), "--config", str(tmp_path / "test.toml"), "--out", str(res)]
    assert main([*argv, "--timesteps", "768", "--no-progress"]) == 0
    steps = [int(x) for x in _column(res / "progress.csv", "time/total_timesteps")]
    assert steps[-1] >= 768 and steps[0] > 256


def _column(path: Path, name: str) -> list[str]:
    import csv

    return [row[name] for row in csv.DictReader(path.open())]


def test_policy_rejects_a_different_env(tmp_path: Path) -> None:
    import wisar_env
    from training.policy import PPOPolicy

    out = _train(tmp_path)
    policy = PPOPolicy.load(out)
    env = wisar_env.parallel_env("tiny", n_obs_rays=16)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="observation shape"):
        policy.reset(env, 0)


def test_settings_parsing() -> None:
    from training.ppo import load_settings, parse_set

    assert parse_set("ppo.learning_rate=1e-4") == ("ppo", "learning_rate", 1e-4)
    assert parse_set("policy.net_arch=[64, 64]") == ("policy", "net_arch", [64, 64])
    assert parse_set("run.scenario=flat") == ("run", "scenario", "flat")
    s = load_settings(None, ["env.w_coverage=2", "run.n_envs=3"])
    assert s["env"] == {"w_coverage": 2} and s["run"]["n_envs"] == 3
    with pytest.raises(ValueError, match="TABLE"):
        parse_set("learning_rate=1")
    with pytest.raises(ValueError, match="unknown setting"):
        load_settings(None, ["run.n_env=3"])
    with pytest.raises(ValueError, match="vec"):
        load_settings(None, ["run.vec=fast"])


def test_the_removed_ours_route_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """``run.vec = "ours"`` (the route of the shipped ppo_paper6 runs, since removed), asked
    for by a settings file, ``--set`` or ``--vec``, is a ValueError naming ``run.vec`` and the
    allowed routes (a usage error on the CLI)."""
    from training.ppo import build_vec_env, load_settings, main

    message = r"run\.vec='ours' is invalid: must be one of \('core', 'supersuit'\)"
    config = tmp_path / "old.toml"
    config.write_text('[run]\nvec = "ours"\n')
    with pytest.raises(ValueError, match=message):
        load_settings(config)
    with pytest.raises(ValueError, match=message):
        load_settings(None, ["run.vec=ours"])
    with pytest.raises(ValueError, match=message):
        build_vec_env(SPEC, 1, "ours")
    with pytest.raises(SystemExit):
        main(["--vec", "ours", "--out", str(tmp_path / "run")])
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "run").exists()


def test_shipped_config_loads() -> None:
    from training.ppo import DEFAULT_CONFIG, load_settings

    s = load_settings(DEFAULT_CONFIG)
    assert s["run"]["scenario"] == "paper_example" and s["run"]["vec"] == "core"
    EnvSpec(s["run"]["scenario"], s["env"]).make()  # the env overrides are valid


def test_no_torch_at_import() -> None:
    import subprocess
    import sys

    code = "import sys, wisar_env, baselines, training; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.slow
def test_longer_smoke_run_with_supersuit_route(tmp_path: Path) -> None:
    """A few thousand steps through each route; the reward stays finite and the model loads."""
    pytest.importorskip("supersuit")
    from training.policy import PPOPolicy

    for vec in ("core", "supersuit"):
        out = _train(tmp_path / vec, "--timesteps", "6000", "--vec", vec, "--n-envs", "2")
        rows = _column(out / "progress.csv", "rollout/ep_rew_mean")
        assert rows and all(np.isfinite(float(r)) for r in rows if r)
        assert PPOPolicy.load(out).num_timesteps >= 6000


@pytest.mark.parametrize("name", ["ppo_paper6_8M", "ppo_paper6"])
def test_shipped_checkpoints_load_and_play(name: str) -> None:
    """The committed checkpoints load through ``wisar-eval``'s route and play an episode of
    the env they were trained on (paper_example, 6 robots)."""
    import wisar_env
    from baselines import make_policy
    from baselines.evaluate import EpisodeSpec, run_episode

    root = Path(__file__).resolve().parents[1]
    policy = make_policy(f"ppo:{root / 'training' / 'checkpoints' / name}")
    env = wisar_env.parallel_env("paper_example", n_robots=6, time_limit_s=600.0)
    result, _ = run_episode(env, policy, EpisodeSpec(0, 0, 0.14, 1.0))
    assert result.steps >= 1 and result.policy.startswith("ppo:")


def test_batched_ppo_evaluation_follows_the_single_env() -> None:
    """``wisar-eval --batch`` runs a checkpoint on the batched core: the same episodes as the
    single env, up to float32 rounding of the observations (the core's positions agree with
    World's to 1e-9 m) — the same finds and clues, times within a step."""
    import dataclasses

    import wisar_env
    from baselines import make_policy
    from baselines.evaluate import episode_grid, run_episode, stratified_slice
    from baselines.evaluation.batch import run_batch

    root = Path(__file__).resolve().parents[1]
    spec_name = f"ppo:{root / 'training' / 'checkpoints' / 'ppo_paper6'}"
    policy = make_policy(spec_name)
    cfg = wisar_env.make_config("paper_example", n_robots=6, time_limit_s=1800.0)
    specs = stratified_slice(episode_grid(cfg.target.profile.speed_pdf), 10, 50, 6)
    got = run_batch(cfg, lambda: policy, specs)
    found = 0
    for spec, res in zip(specs, got, strict=True):
        ref, _ = run_episode(wisar_env.parallel_env(cfg), policy, spec)
        a, b = dataclasses.asdict(res), dataclasses.asdict(ref)
        assert (a["found"], a["clues_found"]) == (b["found"], b["clues_found"])
        assert abs(a["steps"] - b["steps"]) <= 1
        if a["found"]:
            assert a["time_to_find_s"] == pytest.approx(b["time_to_find_s"], abs=30.0)
        found += a["found"]
    assert found >= 1 and res.policy == spec_name
    with pytest.raises(ValueError, match="observation shape"):
        run_batch(wisar_env.make_config("paper_example"), lambda: policy, specs[:1])


def test_protocol_run_validates_and_keeps_the_best(tmp_path: Path) -> None:
    """A run with the terrain protocol trains on its train terrains (core route), validates
    every val_every agent-steps on other terrains, keeps the best check as best/model.* and
    saves the protocol; the checks in validation.jsonl follow the selection rule."""
    from training.policy import PPOPolicy

    out = _train(
        tmp_path, "--vec", "core", "--n-envs", "2", "--set", "run.train_terrains=[1, 2]",
        "--set", "run.val_terrains=[3]", "--set", "run.test_terrains=[4]",
        "--set", "run.val_episodes=2", "--set", "run.val_every=128",
        "--set", "ppo.lr_schedule='linear'",
    )  # fmt: skip
    protocol = json.loads((out / "protocol.json").read_text())
    assert (protocol["train_terrains"], protocol["val_terrains"]) == ([1, 2], [3])
    assert "most episodes found" in protocol["selection_rule"]
    checks = [json.loads(x) for x in (out / "validation.jsonl").read_text().splitlines()]
    assert len(checks) >= 3 and all(c["episodes"] == 2 for c in checks)
    assert_selection_rule(checks)
    assert PPOPolicy.load(out / "best").num_timesteps in {c["agent_steps"] for c in checks}
    # the test stage: the best policy and a scripted one on the test terrain, streamed
    from training.protocol import main

    assert main([str(out), "--robots", "4", "--policies", "random", "--episodes", "3"]) == 0
    with pytest.raises(SystemExit):  # an earlier test is never replaced without being asked
        main([str(out), "--robots", "4", "--policies", "random", "--episodes", "3"])
    recs = [json.loads(x) for x in (out / "test_episodes.jsonl").read_text().splitlines()]
    assert len(recs) == 6 and {r["terrain"] for r in recs} == {4}
    assert {r["policy"] for r in recs} == {f"ppo:{out / 'best'}", "random"}
    table = (out / "test_summary.md").read_text()
    assert table.count("**4 robots**") == 1 and "95 % CI" in table
    rows = [x for x in table.splitlines() if x.startswith("| ") and "| 3 |" in x]  # 3 episodes
    assert sorted(x.split(" | ")[0] for x in rows) == sorted(
        f"| {p}" for p in (f"ppo:{out / 'best'}", "random")
    )


def assert_selection_rule(checks: list[dict[str, object]]) -> None:
    """Every check of a validation.jsonl is marked best exactly when it beats the best so far."""
    from training.protocol import ValidationScore

    best = None
    for c in checks:
        s = ValidationScore.of(c)
        assert c["best"] == s.better_than(best)
        best = s if c["best"] else best


def test_protocol_settings_are_checked() -> None:
    from training.ppo import load_settings

    with pytest.raises(ValueError, match="vec = 'core'"):
        load_settings(None, ["run.vec='supersuit'", "run.train_terrains=[1]"])
    with pytest.raises(ValueError, match="disjoint"):
        load_settings(None, ["run.vec='core'", "run.train_terrains=[1]", "run.val_terrains=[1]",
                             "run.test_terrains=[2]"])  # fmt: skip
    with pytest.raises(ValueError, match="test_terrains too"):
        load_settings(None, ["run.vec='core'", "run.train_terrains=[1]", "run.val_terrains=[2]"])
    with pytest.raises(ValueError, match="must differ"):
        load_settings(None, ["run.val_terrains=[2, 2]"])


def test_test_grid_spreads_every_speed_over_the_test_terrains() -> None:
    """The 500-episode test grid over 10 terrains: 50 episodes each, every terrain meeting
    all 10 speeds (5 directions each), no episode twice."""
    import wisar_env
    from training.protocol import grid_on_terrains

    cfg = wisar_env.make_config("paper_example")
    by = grid_on_terrains(cfg, list(range(300, 310)))
    assert sorted(by) == list(range(300, 310))
    assert all(len(v) == 50 for v in by.values())
    assert len({s.index for v in by.values() for s in v}) == 500
    for v in by.values():
        speeds = [round(s.target_speed_mps, 9) for s in v]
        assert len(set(speeds)) == 10 and all(speeds.count(x) == 5 for x in set(speeds))


def test_central_critic_trains_saves_and_acts_from_the_robot_observation(tmp_path: Path) -> None:
    """policy.critic = 'central' (MAPPO-style): the core VecEnv appends the team state (equal
    to WisarEnv.state()) to each robot's observation; the actor reads only the observation,
    the critic only the state; the safe checkpoint rebuilds the same network, and the
    evaluator runs it on the plain env (the actor never needs the state)."""
    import torch

    import wisar_env
    from baselines.evaluate import EpisodeSpec, run_episode
    from training.central_critic import CentralCriticPolicy
    from training.core_vec_env import CoreVecEnv
    from training.policy import PPOPolicy

    vec = CoreVecEnv(SPEC, 2, seed=0, central_state=True)
    obs = vec.reset()
    env = wisar_env.parallel_env("tiny", time_limit_s=600.0)
    o, _ = env.reset(seed=1)
    d = vec.obs_dim
    np.testing.assert_allclose(obs[vec.n_agents, :d], o["robot_0"], atol=1e-5)
    np.testing.assert_allclose(obs[vec.n_agents, d:], env.state(), atol=1e-5)
    out = _train(tmp_path, "--vec", "core", "--set", "policy.critic='central'")
    policy = PPOPolicy.load(out)
    net = policy.model
    assert isinstance(net, CentralCriticPolicy) and net.obs_dim == d
    x = torch.as_tensor(obs[:3])
    y = x.clone()
    y[:, d:] = 0.0  # a different team state: same actions, different values
    assert torch.equal(net.get_distribution(x).distribution.mean,
                       net.get_distribution(y).distribution.mean)  # fmt: skip
    assert not torch.equal(net.predict_values(x), net.predict_values(y))
    result, _ = run_episode(env, policy, EpisodeSpec(0, 0, 0.3, 1.0))
    assert result.steps >= 1
    with pytest.raises(ValueError, match=r"needs run\.vec = 'core'"):
        from training.ppo import load_settings

        load_settings(None, ["run.vec='supersuit'", "policy.critic='central'"])


@pytest.mark.parametrize("n_robots", [6, 10, 19])
def test_shipped_team19_policy_plays_any_team_size(n_robots: int) -> None:
    """The shipped protocol checkpoint (trained with 19 robots, the validation-best policy)
    loads through wisar-eval's route and plays teams of 6, 10 and 19 (one observation size),
    and its protocol keeps training, selection and test terrains apart."""
    import wisar_env
    from baselines import make_policy
    from baselines.evaluate import EpisodeSpec, run_episode

    root = Path(__file__).resolve().parents[1] / "training" / "checkpoints" / "team19"
    protocol = json.loads((root / "protocol.json").read_text())
    sets = [set(protocol[k]) for k in ("train_terrains", "val_terrains", "test_terrains")]
    assert not (sets[0] & sets[1] or sets[0] & sets[2] or sets[1] & sets[2])
    checks = [json.loads(x) for x in (root / "validation.jsonl").read_text().splitlines()]
    best = [c for c in checks if c["best"]][-1]
    policy = make_policy(f"ppo:{root}")
    assert policy.num_timesteps == best["agent_steps"]
    env = wisar_env.parallel_env("paper_example", n_robots=n_robots, n_obs_teammates=5,
                                 terrain_seed=300, time_limit_s=600.0)  # fmt: skip
    result, _ = run_episode(env, policy, EpisodeSpec(0, 0, 0.3, 1.0))
    assert result.steps >= 1
