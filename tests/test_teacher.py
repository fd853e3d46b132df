"""Learning that starts from the strategy: basic motion as a teacher beside a training env
(:mod:`training.teacher`), the residual policy over it, the fine-tuning guards
(:mod:`training.keep_start`) and imitation with DAgger relabelling (:mod:`training.imitation`).

The residual's defining property is checked exactly: at initialisation it plays basic motion,
episode for episode, in the batched evaluator and in the single env; a teacher restarted at an
auto-reset acts as basic motion started afresh on that episode."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from baselines import make_policy
from baselines.evaluation.batch import run_batch
from baselines.evaluation.episodes import EpisodeSpec, episode_grid, run_episode
from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec
from training.settings import DEFAULTS, check_settings, load_settings
from training.teacher import Teacher, with_teacher
from wisar_env.core.view import team_view

SPEC = EnvSpec("tiny", {"time_limit_s": 900.0, "n_robots": 3})


def _settings(**policy: object) -> dict:
    s = {k: dict(v) for k, v in DEFAULTS.items()}
    s["run"].update(scenario="tiny", n_envs=2)
    s["env"] = dict(SPEC.overrides)
    s["ppo"].update(n_steps=8, batch_size=24, n_epochs=2)
    s["policy"].update(policy)
    return check_settings(s)


def _residual_model(venv: CoreVecEnv):  # type: ignore[no-untyped-def]
    from training.ppo import _model

    return _model(_settings(residual=True), venv, None, None)


def test_a_restarted_teacher_acts_as_basic_motion_started_afresh() -> None:
    """Zero corrections through auto-resets: each search's teacher, after its restart, gives
    the actions a fresh basic motion started on that episode gives, step after step."""
    venv = CoreVecEnv(SPEC, 3, seed=7, residual=True)
    obs = venv.reset()
    inner = venv.venv
    n = inner.n_agents
    fresh = None
    checked, row = 0, -1
    for _ in range(200):
        venv.step_async(np.zeros((venv.num_envs, 2), np.float32))
        obs, _, dones, _ = venv.step_wait()
        taught = obs.reshape(3, n, -1)[:, :, -2:]
        ended = dones.reshape(3, n)[:, 0]
        if fresh is not None and ended[row]:
            break  # its next episode
        if fresh is None and ended.any():
            row = int(np.flatnonzero(ended)[0])
            one = inner.state.take(np.array([row]))
            fresh = make_policy("basic_motion").batched([make_policy("basic_motion")])
            fresh.start(team_view(inner.params, one), inner.config, [0])
        if fresh is not None:
            one = inner.state.take(np.array([row]))
            want = fresh.act(team_view(inner.params, one), np.ones(1, bool))[0]
            np.testing.assert_array_equal(taught[row], want)
            checked += 1
            if checked == 25:
                break
    assert checked >= 5, "no search was reset and followed"


def test_the_residual_observation_ends_with_the_teacher_and_plays_teacher_plus_action() -> None:
    venv = CoreVecEnv(SPEC, 2, seed=3, residual=True)
    plain = CoreVecEnv(SPEC, 2, seed=3)
    assert venv.observation_space.shape[0] == plain.observation_space.shape[0] + 2
    obs, ref = venv.reset(), plain.reset()
    np.testing.assert_array_equal(obs[:, :-2], ref)
    assert np.all(np.abs(obs[:, -2:]) <= 1.0) and np.any(obs[:, -2:] != 0.0)
    before = venv.venv.state.robots_m.copy()
    venv.step_async(-obs[:, -2:])  # minus the teacher: every robot stays where it is
    venv.step_wait()
    np.testing.assert_allclose(venv.venv.state.robots_m, before, atol=1e-9)
    with pytest.raises(ValueError, match="continuous"):
        CoreVecEnv(EnvSpec("tiny", {"action_type": "discrete"}), 1, residual=True)


def test_the_residual_at_initialisation_is_basic_motion_episode_for_episode() -> None:
    """The action head starts at 0: in the batched evaluator (validation, the benchmark) and
    in the single env (wisar-eval's per-episode path) the residual's episodes are basic
    motion's, to the step."""
    from training.policy import PPOPolicy

    venv = CoreVecEnv(SPEC, 2, seed=0, residual=True)
    model = _residual_model(venv)
    assert model.policy.residual_of == "basic_motion"
    policy = PPOPolicy(model.policy, name="ppo")
    config = SPEC.make().unwrapped.config
    specs = episode_grid(config.target.person_speed_pdf, 2, 3, seed=11)
    mine = run_batch(config, lambda: policy, specs)
    ref = run_batch(config, lambda: make_policy("basic_motion"), specs)
    assert [(r.found, r.time_to_find_s, r.steps, r.mass_swept) for r in mine] == [
        (r.found, r.time_to_find_s, r.steps, r.mass_swept) for r in ref
    ]
    env = SPEC.make()
    one, _ = run_episode(env, policy, specs[1])
    bm, _ = run_episode(env, make_policy("basic_motion"), specs[1])
    assert (one.found, one.time_to_find_s, one.steps) == (bm.found, bm.time_to_find_s, bm.steps)
    assert one.time_to_find_s == ref[1].time_to_find_s


def test_a_trained_correction_changes_the_play_and_round_trips(tmp_path: Path) -> None:
    """A non-zero action head moves the robots off basic motion; the checkpoint keeps
    ``residual_of`` and the loaded policy plays the same episodes."""
    import torch

    from training.checkpoint import load_checkpoint, save_checkpoint
    from training.policy import PPOPolicy

    venv = CoreVecEnv(SPEC, 1, seed=0, residual=True)
    model = _residual_model(venv)
    with torch.no_grad():
        model.policy.action_net.bias.fill_(0.5)
    stem = save_checkpoint(tmp_path / "m", model.policy, num_timesteps=5, env_spec=SPEC)
    desc = json.loads(stem.read_text())
    assert desc["policy"]["residual_of"] == "basic_motion"
    from baselines import policy_kind

    assert policy_kind(f"ppo:{tmp_path / 'm'}") == "learned, residual over basic_motion"
    assert policy_kind("basic_motion") == "scripted" and policy_kind("ppo:nowhere") == "learned"
    loaded = PPOPolicy.load(tmp_path / "m")
    config = SPEC.make().unwrapped.config
    specs = [EpisodeSpec(0, 4, 0.6, 1.0)]
    a = run_batch(config, lambda: PPOPolicy(model.policy), specs)[0]
    b = run_batch(config, lambda: loaded, specs)[0]
    c = run_batch(config, lambda: make_policy("basic_motion"), specs)[0]
    assert (a.steps, a.mass_swept) == (b.steps, b.mass_swept)
    assert a.mass_swept != c.mass_swept
    desc["policy"]["residual_of"] = "sweep"
    stem.write_text(json.dumps(desc))
    with pytest.raises(ValueError, match=r"policy\.residual_of"):
        load_checkpoint(tmp_path / "m")


def test_settings_of_the_teacher_are_checked() -> None:
    with pytest.raises(ValueError, match=r"policy\.residual = true needs run\.vec = 'core'"):
        load_settings(None, ["policy.residual=true", "run.vec=supersuit"])
    with pytest.raises(ValueError, match="lstm_hidden_size = 0"):
        load_settings(None, ["policy.residual=true", "policy.lstm_hidden_size=16"])
    with pytest.raises(ValueError, match=r"policy.anchor=1.5 is invalid"):
        load_settings(None, ["policy.anchor=1.5"])
    with pytest.raises(ValueError, match=r"imitation.beta=2.0? is invalid"):
        load_settings(None, ["imitation.beta=2.0"])
    with pytest.raises(ValueError, match=r"run.actor_warmup=-1 is invalid"):
        load_settings(None, ["run.actor_warmup=-1"])
    with pytest.raises(ValueError, match="teacher='sweep' is invalid"):
        Teacher(CoreVecEnv(SPEC, 1).venv, "sweep")


def test_with_teacher_appends_two_entries() -> None:
    obs = np.zeros((2, 3, 5), np.float32)
    out = with_teacher(obs, np.ones((2, 3, 2)))
    assert out.shape == (2, 3, 7) and out.dtype == np.float32 and out[..., 5:].min() == 1.0


# ----------------------------------------------------------------------------- keep_start
def _ppo(policy_settings: dict, run: dict):  # type: ignore[no-untyped-def]
    from training.learn_hooks import _callbacks
    from training.ppo import _model

    s = _settings(**policy_settings)
    s["run"].update(run)
    venv = CoreVecEnv(SPEC, 2, seed=0, residual=bool(policy_settings.get("residual")))
    model = _model(s, venv, None, None)
    from stable_baselines3.common.logger import Logger

    model.set_logger(Logger(folder=None, output_formats=[]))  # logs nowhere, makes no folder
    cbs = [c for c in _callbacks(s, Path("/nonexistent"), venv.num_envs, SPEC, None)
           if type(c).__name__ == "KeepStart"]  # fmt: skip
    return model, cbs


def _actor(model) -> dict:  # type: ignore[no-untyped-def]
    from training.keep_start import actor_parameters

    return {k: p.detach().clone() for k, p in actor_parameters(model.policy).items()}


def test_actor_warmup_holds_the_actor_while_the_critic_learns() -> None:
    model, cbs = _ppo({}, {"actor_warmup": 10**9, "timesteps": 10**9})
    assert len(cbs) == 1
    actor = _actor(model)
    critic = model.policy.value_net.weight.detach().clone()
    model.learn(96, callback=cbs)
    assert model._n_updates >= 2
    for k, v in _actor(model).items():
        assert np.array_equal(v.numpy(), actor[k].numpy()), k
    assert not np.array_equal(model.policy.value_net.weight.detach().numpy(), critic.numpy())
    assert set(actor) >= {"action_net.weight", "action_net.bias", "log_std"}


def test_the_anchor_pulls_the_actor_back_to_its_start() -> None:
    """Without the pull the actor moves; with a full pull (anchor 1, a budget far away) each
    update's move is undone, to a remaining fraction of ``t / budget`` (here < 1e-6)."""
    free, _ = _ppo({}, {"timesteps": 10**9})
    start = _actor(free)
    free.learn(96)
    moved = max(float((v - start[k]).abs().max()) for k, v in _actor(free).items())
    assert moved > 1e-4
    held, cbs = _ppo({"anchor": 1.0}, {"timesteps": 10**9})
    start = _actor(held)
    held.learn(96, callback=cbs)  # the pull comes at the next rollout's start
    cbs[0].on_rollout_start()
    left = max(float((v - start[k]).abs().max()) for k, v in _actor(held).items())
    assert left < 1e-6 * moved * 10


# ----------------------------------------------------------------------------- imitation
def test_the_dataset_keeps_the_newest_rows() -> None:
    from training.imitation import Dataset

    data = Dataset(5, 1)
    data.add(np.arange(3, dtype=np.float32)[:, None], np.zeros((3, 2), np.float32))
    data.add(np.arange(3, 10, dtype=np.float32)[:, None], np.ones((7, 2), np.float32))
    assert data.size == 5
    assert sorted(data.obs[:, 0]) == [5, 6, 7, 8, 9]
    assert data.labels.min() == 1.0


def test_fit_learns_the_teachers_labels() -> None:
    """Behaviour cloning on states the teacher visited: the loss falls well below the
    labels' variance and the clone's actions approach the labels."""
    import torch

    from training.imitation import Dataset, _Group, fit

    torch.manual_seed(0)
    grp = _Group(SPEC, 3, 4, 0, {})
    from training.imitation import _actor_critic

    policy = _actor_critic(_settings(), grp.venv)
    data = Dataset(10_000, grp.venv.observation_space.shape[0])
    for _ in range(40):  # the teacher drives (DAgger's round 0)
        obs, labels = grp.play(policy, np.ones(4, bool))
        data.add(obs, labels)
    assert data.size == 40 * 4 * 3
    spread = float(np.mean((data.labels[: data.size] - data.labels[: data.size].mean(0)) ** 2))
    opt = torch.optim.Adam(policy.parameters(), lr=1e-3)
    first = fit(policy, data, epochs=1, batch_size=64, optimizer=opt, rng=np.random.default_rng(0))
    last = fit(policy, data, epochs=30, batch_size=64, optimizer=opt, rng=np.random.default_rng(1))
    assert last < 0.5 * first and last < 0.5 * spread


def test_a_teacher_driven_group_plays_basic_motion() -> None:
    """DAgger's round 0: the teacher drives, so the searches are basic motion's and the
    labels are the actions played."""
    from training.imitation import _actor_critic, _Group

    grp = _Group(SPEC, 3, 2, 5, {})
    policy = _actor_critic(_settings(), grp.venv)
    ref = CoreVecEnv(SPEC, 2, seed=5, residual=True)
    ref_obs = ref.reset()
    for _ in range(30):
        obs, labels = grp.play(policy, np.ones(2, bool))
        np.testing.assert_array_equal(obs, ref_obs[:, :-2])
        np.testing.assert_array_equal(labels, ref_obs[:, -2:])
        ref.step_async(np.zeros((ref.num_envs, 2), np.float32))
        ref_obs = ref.step_wait()[0]


def test_a_short_dagger_run_writes_its_records(tmp_path: Path) -> None:
    from training.imitation import main
    from training.policy import PPOPolicy

    out = tmp_path / "bc"
    sets = [
        "run.scenario=tiny", "run.n_envs=1", "run.team_sizes=[2, 3]", "run.seed=1",
        "run.train_pool=3", "run.train_pool_first=40", "run.val_terrains=[1]",
        "run.test_terrains=[2]", "run.val_episodes=2", "env.time_limit_s=600.0",
        "env.n_obs_teammates=1", "imitation.rounds=2", "imitation.steps_per_round=3",
        "imitation.epochs=2", "imitation.batch_size=8",
    ]  # fmt: skip
    assert main(["--out", str(out), "--no-progress", *[f"--set={s}" for s in sets]]) == 0
    rows = [json.loads(x) for x in (out / "validation.jsonl").read_text().splitlines()]
    assert [r["round"] for r in rows] == [0, 1]
    assert [r["episodes"] for r in rows] == [4, 4]  # 2 episodes x 1 terrain x 2 sizes
    assert [r["agent_steps"] for r in rows] == [15, 30]  # 3 steps x (2 + 3) robots a round
    assert rows[0]["best"]
    progress = (out / "progress.csv").read_text().splitlines()
    assert progress[0].startswith("round,agent_steps,samples,beta") and len(progress) == 3
    assert [float(x.split(",")[3]) for x in progress[1:]] == [1.0, 0.5]
    assert PPOPolicy.load(out / "best").num_timesteps in (15, 30)
    with pytest.raises(SystemExit):
        main(["--out", str(out), "--no-progress", *[f"--set={s}" for s in sets]])


def test_the_runs_curves_name_the_residual_settings_and_count_the_dips(tmp_path: Path) -> None:
    from training.compare_runs import curves_markdown, load_run

    settings = load_settings(
        "training/configs/residual.toml", ["run.progress=false", "policy.anchor=0.2"]
    )
    run = tmp_path / "res_s7"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"settings": settings}))
    (run / "progress.csv").write_text(
        "time/iterations,time/time_elapsed,time/fps,time/total_timesteps\n1,10,100,1000\n"
    )
    found = [233, 240, 228, 245, 231]
    best = [True, True, False, True, False]
    (run / "validation.jsonl").write_text("".join(
        json.dumps({"agent_steps": i, "episodes": 288, "found": f, "best": b,
                    "median_time_to_find_s": 1.0}) + "\n"
        for i, (f, b) in enumerate(zip(found, best, strict=True))))  # fmt: skip
    rec = load_run(run)
    assert rec.variant.startswith("residual over basic motion, IPPO (shared critic)")
    assert "anchor 0.2, lr 3e-05, sd 0.1, warm-up 0.5 M, 3 M steps" in rec.variant
    row = curves_markdown([rec], 233).splitlines()[2]
    assert row == f"| res_s7 | {rec.variant} | 233* 240* 228 245* 231 | 245 | 228 | 2 |"


FROM_STRATEGY = Path(__file__).resolve().parents[1] / "training/checkpoints/from_strategy"
STRATEGY_RUNS = Path(__file__).resolve().parents[1] / "docs/data/runs_from_strategy"


@pytest.mark.parametrize("run", sorted(p.name for p in FROM_STRATEGY.iterdir() if p.is_dir()))
def test_shipped_start_from_strategy_checkpoint_is_its_runs_kept_check(run: str) -> None:
    """Each shipped checkpoint of docs/learned_teams.md's new teams is its run's kept policy
    (the step count of the last check marked best in the shipped validation.jsonl), of the
    kind its settings say (a residual over basic motion, or pure)."""
    from training.policy import PPOPolicy

    lines = (STRATEGY_RUNS / run / "validation.jsonl").read_text().splitlines()
    checks = [json.loads(x) for x in lines]
    settings = json.loads((STRATEGY_RUNS / run / "config.json").read_text())["settings"]
    policy = PPOPolicy.load(FROM_STRATEGY / run)
    assert policy.num_timesteps == [c for c in checks if c["best"]][-1]["agent_steps"]
    assert policy.residual_of == ("basic_motion" if settings["policy"]["residual"] else None)
    assert policy.actor_shape == (367 + policy.teacher_dims,)


def test_the_critic_steps_scale_times_the_actor_s() -> None:
    """policy.critic_lr_scale: Adam's first step moves each weight by about the learning rate
    (its gradient's sign), so the critic's weights move ``scale`` times as far as the actor's;
    the rate SB3 writes into the groups is what is left after the step."""
    import torch

    from training.keep_start import actor_parameters
    from training.ppo import _model

    s = _settings(critic_lr_scale=10.0)
    model = _model(s, CoreVecEnv(SPEC, 1), None, None)
    opt = model.policy.optimizer
    assert [g["lr_scale"] for g in opt.param_groups] == [1.0, 10.0]
    for g in opt.param_groups:
        g["lr"] = 1e-3
    before = {k: p.detach().clone() for k, p in model.policy.named_parameters()}
    obs = torch.as_tensor(
        np.random.default_rng(0).normal(size=(16, model.observation_space.shape[0])),
        dtype=torch.float32,
    )
    values, logp, _ = model.policy.evaluate_actions(obs, torch.full((16, 2), 0.3))
    (values.sum() + logp.sum()).backward()
    opt.step()
    actor = set(actor_parameters(model.policy))
    moved = {
        k: float((p.detach() - before[k]).abs().max()) for k, p in model.policy.named_parameters()
    }
    assert all(abs(v - 1e-3) < 1e-4 for k, v in moved.items() if k in actor and k != "log_std")
    critic = [v for k, v in moved.items() if k.startswith(("value_net", "mlp_extractor.value_net"))]
    assert critic and all(abs(v - 1e-2) < 1e-3 for v in critic)
    assert [g["lr"] for g in opt.param_groups] == [1e-3, 1e-3]
    with pytest.raises(ValueError, match=r"policy.critic_lr_scale=0.0 is invalid"):
        load_settings(None, ["policy.critic_lr_scale=0.0"])


def test_the_team_mix_gives_every_size_its_teacher() -> None:
    """``run.team_sizes`` with ``policy.residual``: each size's copies carry their own teacher
    (the observation 2 entries longer, the same length at every size), and a zero correction
    plays the teacher's action: the plain mix driven by those actions sees the same states."""
    from training.team_mix import TeamMixVecEnv

    spec = EnvSpec("tiny", {"time_limit_s": 900.0, "n_obs_teammates": 1})
    mix = TeamMixVecEnv(spec, 2, [2, 3], seed=4, residual=True)
    plain = TeamMixVecEnv(spec, 2, [2, 3], seed=4)
    assert mix.observation_space.shape[0] == plain.observation_space.shape[0] + 2
    assert mix.num_envs == plain.num_envs == 2 * (2 + 3)
    obs, ref = mix.reset(), plain.reset()
    for _ in range(40):
        np.testing.assert_array_equal(obs[:, :-2], ref)
        mix.step_async(np.zeros((mix.num_envs, 2), np.float32))
        plain.step_async(obs[:, -2:].copy())
        obs, ref = mix.step_wait()[0], plain.step_wait()[0]
