"""Training on a terrain per episode and on every team size at once: the pool's roughness mix,
the stack shared between team sizes, the team-mix VecEnv (its groups are the single-size
VecEnvs, its padded team state), validation on the validation terrain at every size, and a
short run with all of it and the centralised critic."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import wisar_env
from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec
from training.team_mix import TeamMixVecEnv, pad_team_state
from wisar_env.terrain import HeightMap

SPEC = EnvSpec("tiny", {"time_limit_s": 600.0, "n_obs_teammates": 1})
POOL = {"terrain_pool": 4, "terrain_seed": 20, "pool_roughness": (1.5, 3.5)}


def test_pool_roughness_sets_each_pool_terrain_by_its_seed() -> None:
    """The pool's terrain of seed s is the map HeightMap.generate draws from seed s with
    pool_roughness[s % R]; without pool_roughness every pool terrain has ``roughness``."""
    from wisar_env.core.params import make_params

    cfg = wisar_env.make_config("tiny", **POOL)
    heights = make_params(cfg).heights
    tc = cfg.terrain
    for k, seed in enumerate(range(20, 24)):
        rough = (1.5, 3.5)[seed % 2]
        assert tc.roughness_of(seed) == rough
        ref = HeightMap.generate(np.random.default_rng(seed), shape=tc.grid_shape,
                                 cell_size_m=tc.cell_size_m, relief_m=tc.relief_m,
                                 roughness=rough)  # fmt: skip
        np.testing.assert_array_equal(heights[k], ref.heights_m)
    plain = make_params(wisar_env.make_config("tiny", terrain_pool=4, terrain_seed=20)).heights
    assert not np.array_equal(plain[1], heights[1])  # seed 21: roughness 3.5, not 3.0
    assert wisar_env.make_config("tiny").terrain.roughness_of(21) == 3.0


def test_pool_roughness_is_checked() -> None:
    with pytest.raises(ValueError, match=r"pool_roughness\[1\]=0\.5 is invalid.*\[1, 4\]"):
        wisar_env.make_config("tiny", terrain_pool=3, pool_roughness=(2.0, 0.5))
    with pytest.raises(ValueError, match="pool_roughness is invalid without terrain_pool"):
        wisar_env.make_config("tiny", pool_roughness=(2.0,))
    with pytest.raises(ValueError, match="at most 64"):
        wisar_env.make_config("tiny", terrain_pool=3, pool_roughness=[2.0] * 65)


def test_configs_of_one_stack_share_its_heights() -> None:
    """Two team sizes on one pool hold one stack in memory (a run's groups), a different pool
    its own."""
    from wisar_env.core.params import make_params

    a = make_params(wisar_env.make_config("tiny", n_robots=2, **POOL))
    b = make_params(wisar_env.make_config("tiny", n_robots=4, **POOL))
    c = make_params(wisar_env.make_config("tiny", n_robots=4, **{**POOL, "terrain_seed": 21}))
    assert a.heights is b.heights and not a.heights.flags.writeable
    assert c.heights is not a.heights
    np.testing.assert_array_equal(c.heights[:3], a.heights[1:])


def test_pad_team_state_lays_every_size_out_alike() -> None:
    """Positions and velocities padded to n_max robots, then the rest, then the mask."""
    n, n_max, rest = 2, 3, 5
    state = np.arange(4 * n + rest, dtype=np.float32) + 1.0  # p p p p v v v v r r r r r
    out = pad_team_state(state[None], n, n_max)[0]
    assert out.shape == (4 * n_max + rest + n_max,)
    np.testing.assert_array_equal(out[:6], [1, 2, 3, 4, 0, 0])
    np.testing.assert_array_equal(out[6:12], [5, 6, 7, 8, 0, 0])
    np.testing.assert_array_equal(out[12:17], state[8:])
    np.testing.assert_array_equal(out[17:], [1, 1, 0])
    full = pad_team_state(np.ones((2, 4 * n_max + rest), np.float32), n_max, n_max)
    np.testing.assert_array_equal(full, np.ones((2, 4 * n_max + rest + n_max)))


def test_team_mix_groups_are_the_single_size_vec_envs() -> None:
    """Each size's block of the mix steps as that size's CoreVecEnv with its seeds (copy i of
    group g is seeded seed + g n_envs + i), on the same pool; the team state is padded."""
    mix = TeamMixVecEnv(SPEC, 2, [2, 4], seed=7, terrains=POOL, central_state=True)
    assert mix.num_envs == 2 * 2 + 2 * 4 and mix.obs_dim == mix.groups[0].obs_dim
    solo = [CoreVecEnv(EnvSpec("tiny", {**SPEC.overrides, "n_robots": n}), 2, seed=7 + 2 * g,
                       terrains=POOL, central_state=True)
            for g, n in enumerate((2, 4))]  # fmt: skip
    d, bounds = mix.obs_dim, (0, 4, 12)
    rng = np.random.default_rng(0)
    obs = [mix.reset(), *(s.reset() for s in solo)]
    ended = 0
    for _ in range(25):
        a = rng.uniform(-1, 1, (mix.num_envs, 2)).astype(np.float32)
        got = mix.step(a)
        for g, s in enumerate(solo):
            lo, hi = bounds[g], bounds[g + 1]
            ref = s.step(a[lo:hi])
            np.testing.assert_array_equal(got[0][lo:hi, :d], ref[0][:, :d])
            n = s.n_agents
            np.testing.assert_array_equal(got[0][lo:hi, d:], pad_team_state(ref[0][:, d:], n, 4))
            np.testing.assert_array_equal(got[1][lo:hi], ref[1])
            np.testing.assert_array_equal(got[2][lo:hi], ref[2])
            for k in np.flatnonzero(ref[2]):
                ended += 1
                term = got[3][lo + k]["terminal_observation"]
                assert term.shape == (mix.observation_space.shape[0],)
                np.testing.assert_array_equal(term[d:], pad_team_state(
                    ref[3][k]["terminal_observation"][d:], n, 4))  # fmt: skip
    assert obs[0].shape == (12, mix.observation_space.shape[0])
    assert ended >= 1  # 600 s episodes of 30 s decisions: every copy ended once
    assert mix.get_attr("n_agents", [0, 5]) == [2, 4]
    assert mix.env_method("team_states", indices=[11])[0].shape[0] == 2


def test_team_mix_is_checked() -> None:
    with pytest.raises(ValueError, match="two or more distinct sizes"):
        TeamMixVecEnv(SPEC, 1, [4])
    with pytest.raises(ValueError, match=r"observation lengths differ.*n_obs_teammates"):
        TeamMixVecEnv(EnvSpec("tiny", {}), 1, [2, 4])


def test_validation_runs_on_the_validation_terrain_alone() -> None:
    """A training env's stack or pool is dropped for validation (regression: with
    terrain_seeds the checks ran on the stack's first terrain, a training terrain)."""
    from baselines import make_policy
    from baselines.evaluation.batch import run_batch
    from training.protocol import on_terrain, run_episodes, terrain_specs

    cfg = wisar_env.make_config("tiny", terrain_seeds=(1, 2))
    specs = terrain_specs(cfg, 6, offset=0)
    got = run_episodes(cfg, lambda: make_policy("basic_motion"), {3: specs})
    ref = run_batch(wisar_env.make_config("tiny", terrain_seed=3),
                    lambda: make_policy("basic_motion"), specs)  # fmt: skip
    assert got == ref
    wrong = run_batch(wisar_env.make_config("tiny", terrain_seed=1),
                      lambda: make_policy("basic_motion"), specs)  # fmt: skip
    assert [r.time_to_find_s for r in got] != [r.time_to_find_s for r in wrong]
    pool = on_terrain(wisar_env.make_config("tiny", **POOL), 9).terrain
    assert (pool.terrain_seed, pool.terrain_pool, pool.pool_roughness, pool.stack_seeds) == (
        9,
        0,
        (),
        (),
    )


def test_pool_and_team_settings_are_checked() -> None:
    from training.ppo import load_settings

    with pytest.raises(ValueError, match=r"train_terrains and run\.train_pool"):
        load_settings(None, ["run.train_terrains=[1]", "run.train_pool=4"])
    with pytest.raises(ValueError, match=r"train_roughness needs run\.train_pool"):
        load_settings(None, ["run.train_roughness=[2.0]"])
    with pytest.raises(ValueError, match=r"run\.train_roughness\[0\]=9.*\[1, 4\]"):
        load_settings(None, ["run.train_pool=4", "run.train_roughness=[9]"])
    with pytest.raises(ValueError, match="team sizes must differ"):
        load_settings(None, ["run.team_sizes=[6, 6]"])
    with pytest.raises(ValueError, match=r"run\.team_sizes needs run\.vec = 'core'"):
        load_settings(None, ["run.team_sizes=[2, 4]", "run.vec='supersuit'"])
    with pytest.raises(ValueError, match=r"run\.train_pool: terrain_pool=.*invalid"):
        load_settings(None, ["run.train_pool=99999"])  # beyond the memory cap of the stack
    with pytest.raises(ValueError, match="disjoint"):  # the pool's seeds meet a val terrain
        load_settings(None, ["run.train_pool=10", "run.train_pool_first=200",
                             "run.val_terrains=[205]", "run.test_terrains=[300]"])  # fmt: skip


def test_pool_mix_run_validates_every_size(tmp_path: Path) -> None:
    """wisar-train with a terrain pool, two team sizes and the centralised critic: the
    protocol records the pool's seeds and the sizes, every check plays every size on the
    validation terrain, and the kept policy plays either size."""
    from tests.test_training import _train
    from training.policy import PPOPolicy

    out = _train(
        tmp_path, "--vec", "core", "--n-envs", "1", "--set", "run.train_pool=3",
        "--set", "run.train_pool_first=20", "--set", "run.train_roughness=[2.0, 3.0]",
        "--set", "run.team_sizes=[2, 4]", "--set", "env.n_obs_teammates=1",
        "--set", "run.val_terrains=[3]", "--set", "run.test_terrains=[4]",
        "--set", "run.val_episodes=2", "--set", "run.val_every=256",
        "--set", "policy.critic='central'",
    )  # fmt: skip
    protocol = json.loads((out / "protocol.json").read_text())
    assert protocol["train_terrains"] == [20, 21, 22] and protocol["train_pool"] == 3
    assert protocol["val_robots"] == [2, 4] and protocol["train_roughness"] == [2.0, 3.0]
    checks = [json.loads(x) for x in (out / "validation.jsonl").read_text().splitlines()]
    assert len(checks) >= 2
    for c in checks:
        assert c["episodes"] == 4 and sum(c["found_by_robots"].values()) == c["found"]
    assert sorted(p.name for p in out.glob("episodes_*robots.csv")) == [
        "episodes_2robots.csv",
        "episodes_4robots.csv",
    ]
    policy = PPOPolicy.load(out / "best")
    for n in (2, 4):
        env = wisar_env.parallel_env("tiny", n_robots=n, n_obs_teammates=1, time_limit_s=600.0)
        obs, _ = env.reset(seed=0)
        actions = policy.act(obs, env)
        assert len(actions) == n and all(a.shape == (2,) for a in actions.values())
    # the run compared with a copy of itself under another seed: the kept checks' numbers
    from training.compare_runs import main as compare

    twin = tmp_path / "twin"
    twin.mkdir()
    for name in ("progress.csv", "validation.jsonl"):
        (twin / name).write_bytes((out / name).read_bytes())
    record = json.loads((out / "config.json").read_text())
    record["settings"]["run"]["seed"] = 1
    (twin / "config.json").write_text(json.dumps(record))
    best = [c for c in checks if c["best"]][-1]
    assert compare([str(out), str(twin), "--out", str(tmp_path / "t.md"),
                    "--plot", str(tmp_path / "v.png")]) == 0  # fmt: skip
    table = (tmp_path / "t.md").read_text()
    rate = f"{100 * best['found'] / 4:.1f} %"
    variant = "MAPPO (central critic), robots 2/4, pool 3"
    assert f"| run | {variant} | 0 |" in table and f"| twin | {variant} | 1 |" in table
    assert f"| {variant} | 2 | {rate} | 0.0 | {rate} | {rate} | 0.0 |" in table
    assert (tmp_path / "v.png").read_bytes()[:4] == b"\x89PNG"
    # shipped records (docs/ship_data.py --runs) give the same row
    from tests.test_published import ship_data
    from training.compare_runs import load_run, runs_markdown

    shipped = ship_data.ship_run_records(out, tmp_path / "data")
    assert shipped == tmp_path / "data" / "runs" / "run"
    assert len((shipped / "progress.csv").read_text().splitlines()) == 3  # header, first, last
    assert runs_markdown([load_run(shipped)]) == runs_markdown([load_run(out)])
    # a resumed run: a second segment whose clock starts again adds its minutes
    resumed = tmp_path / "resumed"
    resumed.mkdir()
    for name in ("config.json", "validation.jsonl"):
        (resumed / name).write_bytes((out / name).read_bytes())
    lines = (out / "progress.csv").read_text().splitlines()
    (resumed / "progress.csv").write_text("\n".join([*lines, *lines[1:]]) + "\n")
    one, two = load_run(out), load_run(resumed)
    assert two.minutes == pytest.approx(2 * one.minutes) and two.fps == pytest.approx(one.fps)
    again = ship_data.ship_run_records(resumed, tmp_path / "data")
    assert len((again / "progress.csv").read_text().splitlines()) == 5
    assert runs_markdown([load_run(again)]) == runs_markdown([two])


def test_recurrent_policy_trains_saves_and_remembers(tmp_path: Path) -> None:
    """policy.lstm_hidden_size > 0 trains sb3-contrib's RecurrentPPO; the safe checkpoint
    rebuilds its LSTM; acting carries each robot's state (the same observation after another
    history gives another action) from zeros at every episode start; the batched evaluator
    plays the episodes of the single env."""
    import dataclasses

    from baselines.evaluate import episode_grid, run_episode, stratified_slice
    from baselines.evaluation.batch import run_batch
    from tests.test_training import _train
    from training.policy import PPOPolicy

    out = _train(tmp_path, "--vec", "core", "--set", "policy.lstm_hidden_size=8")
    policy = PPOPolicy.load(out)
    assert policy.recurrent and policy.model.lstm_output_dim == 8
    env = wisar_env.parallel_env("tiny", time_limit_s=600.0)
    obs, _ = env.reset(seed=0)
    policy.reset(env, 0)
    first = policy.act(obs, env)
    again = policy.act(obs, env)  # same observations, one step of memory later
    assert any(not np.array_equal(first[a], again[a]) for a in first)
    policy.reset(env, 0)
    fresh = policy.act(obs, env)
    assert all(np.array_equal(first[a], fresh[a]) for a in first)
    cfg = wisar_env.make_config("tiny", time_limit_s=600.0)
    specs = stratified_slice(episode_grid(cfg.target.profile.speed_pdf), 10, 50, 4)
    got = run_batch(cfg, lambda: policy, specs)
    for spec, res in zip(specs, got, strict=True):
        ref, _ = run_episode(wisar_env.parallel_env(cfg), policy, spec)
        a, b = dataclasses.asdict(res), dataclasses.asdict(ref)
        assert (a["found"], a["clues_found"]) == (b["found"], b["clues_found"])
        assert abs(a["steps"] - b["steps"]) <= 1


def test_recurrent_settings_are_checked() -> None:
    from training.ppo import load_settings

    with pytest.raises(ValueError, match=r"recurrent policy.*critic = 'shared'"):
        load_settings(None, ["policy.lstm_hidden_size=16", "policy.critic='central'"])
    with pytest.raises(ValueError, match=r"policy\.lstm_hidden_size=-1 is invalid"):
        load_settings(None, ["policy.lstm_hidden_size=-1"])


def test_validation_baselines_are_the_scripted_finds_on_the_checks_episodes(
    tmp_path: Path,
) -> None:
    """``python -m training.protocol RUN --validation-baselines`` stores each scripted
    policy's finds on the run's validation episodes (every size, the checks' seeds), which
    plot_curve --ref-file draws; the protocol reloads from protocol.json."""
    from baselines import make_policy
    from baselines.evaluation.batch import run_batch
    from training.plot_curve import load_refs
    from training.protocol import Protocol, main, terrain_specs

    proto = Protocol(
        train_terrains=(1,), val_terrains=(3, 5), test_terrains=(4,), val_episodes=3,
        val_robots=(2, 4), train_pool=2, train_pool_first=20,
    )  # fmt: skip
    run = tmp_path / "run"
    run.mkdir()
    proto.save(run)
    assert Protocol.load(run / "protocol.json") == proto
    EnvSpec("tiny", {"time_limit_s": 600.0}).save(run, wisar_env.make_config("tiny"))
    assert main([str(run), "--validation-baselines", "--policies", "basic_motion"]) == 0
    stored = json.loads((run / "baselines_validation.json").read_text())
    found = 0
    for n in (2, 4):
        for k, t in enumerate((3, 5)):
            cfg = wisar_env.make_config("tiny", terrain_seed=t, n_robots=n, time_limit_s=600.0)
            specs = terrain_specs(cfg, 3, offset=1_000_000 * (k + 1))
            found += sum(r.found for r in run_batch(cfg, lambda: make_policy("basic_motion"),
                                                    specs))  # fmt: skip
    assert stored["policies"] == {"basic_motion": {"found": found, "episodes": 12}}
    assert load_refs(run / "baselines_validation.json") == {
        "basic_motion (validation episodes)": found / 12
    }
    (run / "protocol.json").write_text('{"bogus": 1}')
    with pytest.raises(ValueError, match="unknown protocol fields"):
        Protocol.load(run / "protocol.json")


def test_a_resumed_protocol_run_keeps_its_best_and_overwrite_starts_afresh(
    tmp_path: Path,
) -> None:
    """--resume continues the selection: the first check after the resume is kept only if it
    beats the best so far (the whole validation.jsonl follows the selection rule); --overwrite
    removes the old checks, the kept policy and the per-size episode logs."""
    from tests.test_training import assert_selection_rule
    from training.ppo import main

    sets = ["--vec", "core", "--n-envs", "1", "--set", "run.train_pool=2",
            "--set", "run.team_sizes=[2, 4]", "--set", "env.n_obs_teammates=1",
            "--set", "run.val_terrains=[3]", "--set", "run.test_terrains=[4]",
            "--set", "run.val_episodes=2", "--set", "run.val_every=256"]  # fmt: skip
    out = _train_run(tmp_path, sets)
    first = (out / "validation.jsonl").read_text().splitlines()
    config = tmp_path / "test.toml"
    assert main(["--config", str(config), "--out", str(out), "--timesteps", "1300",
                 "--no-progress", "--seed", "0", "--resume", str(out), *sets]) == 0  # fmt: skip
    checks = [json.loads(x) for x in (out / "validation.jsonl").read_text().splitlines()]
    assert len(checks) > len(first)
    assert_selection_rule(checks)
    assert main(["--config", str(config), "--out", str(out), "--timesteps", "300",
                 "--no-progress", "--seed", "0", "--overwrite", "--vec", "core"]) == 0  # fmt: skip
    for gone in ("validation.jsonl", "protocol.json", "best", "episodes_2robots.csv"):
        assert not (out / gone).exists(), gone


def _train_run(tmp_path: Path, sets: list[str]) -> Path:
    from tests.test_training import _train

    return _train(tmp_path, *sets)


def test_tests_markdown_counts_rates_seeds_and_paired_tests() -> None:
    """The test tables from benchmark-like records: rates with points over basic motion, the
    seeds' spread per variant, and the kept policy's paired counts and time difference."""
    from baselines.evaluation.stats import mcnemar_exact
    from training.compare_runs import tests_markdown

    def recs(policy: str, task: str, found: list[bool], t: float) -> list[dict[str, object]]:
        return [{"policy": policy, "task": task, "seed": i, "index": i, "n_rays": 20, "found": f,
                 "time_to_find_s": t if f else None} for i, f in enumerate(found)]  # fmt: skip

    bm = [True] * 8 + [False] * 2  # 80 %
    s0 = [True] * 6 + [False] * 2 + [True] * 2  # 80 %: 2 found only by it, 2 only by bm
    s1 = [True] * 5 + [False] * 5  # 50 %
    records = [*recs("basic_motion", "team-6", bm, 1000.0),
               *recs("ppo:x/ippo_s0", "team-6", s0, 400.0),
               *recs("ppo:x/ippo_s1", "team-6", s1, 400.0)]  # fmt: skip
    text = tests_markdown(records, "ppo:x/ippo_s0", limit_s=7200.0)
    assert "| basic_motion | 80.0 % (49.0–94.3) |" in text
    assert "| ppo:x/ippo_s0 | 80.0 % (49.0–94.3), +0.0 |" in text
    assert "| ppo:x/ippo_s1 | 50.0 % (23.7–76.3), -30.0 |" in text
    row = next(ln for ln in text.splitlines() if ln.startswith("| ippo | team-6 | 2 |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[3].startswith("65.0 % (") and cells[4].startswith("65.0 % (")  # mean, IQM
    assert cells[5].startswith("50.0 % (") and cells[6:] == ["80.0 %", "30.0", "-30.0"]
    lo, hi = (float(x) for x in cells[3][8:-1].split("–"))
    assert lo < 65.0 < hi  # the stratified bootstrap's interval of the mean
    # medians with misses at the limit: both 80 % found, so 400 s against 1000 s
    p = f"{mcnemar_exact(2, 2):.2g}"
    assert f"| team-6 | 80.0 % (49.0–94.3) | 80.0 % (49.0–94.3) | 2 / 2, p = {p} | -600 (" in text


def test_slim_checkpoint_acts_alike_without_the_optimizer(tmp_path: Path) -> None:
    """``python -m training.checkpoint slim`` (how the any-size checkpoints are shipped):
    the same actions and step count, no optimizer state, a third of the bytes."""
    from training.checkpoint import load_checkpoint, main
    from training.policy import PPOPolicy

    src = Path(__file__).resolve().parents[1] / "training/checkpoints/ppo_paper6"
    assert main(["slim", str(src), str(tmp_path / "model")]) == 0
    a, b = PPOPolicy.load(src), PPOPolicy.load(tmp_path)
    x = np.random.default_rng(0).normal(size=(7, a.actor_shape[0])).astype(np.float32)
    np.testing.assert_array_equal(a.predict(x), b.predict(x))
    assert a.num_timesteps == b.num_timesteps
    assert load_checkpoint(src).optimizer_state is not None
    assert load_checkpoint(tmp_path).optimizer_state is None
    assert (tmp_path / "model.pt").stat().st_size < 0.5 * (src / "model.pt").stat().st_size


ANYSIZE = Path(__file__).resolve().parents[1] / "training/checkpoints/anysize"
RUNS = Path(__file__).resolve().parents[1] / "docs/data/runs"


@pytest.mark.parametrize("run", sorted(p.name for p in ANYSIZE.iterdir() if p.is_dir()))
def test_shipped_anysize_checkpoint_is_its_runs_kept_check(run: str) -> None:
    """Each shipped any-size checkpoint is its run's kept policy: its step count is the
    agent-steps of the last check marked best in the run's shipped validation.jsonl, its
    network is the run's (critic, LSTM), and it acts for 6, 10 and 19 robots alike."""
    from training.policy import PPOPolicy

    checks = [json.loads(x) for x in (RUNS / run / "validation.jsonl").read_text().splitlines()]
    settings = json.loads((RUNS / run / "config.json").read_text())["settings"]
    policy = PPOPolicy.load(ANYSIZE / run)
    assert policy.num_timesteps == [c for c in checks if c["best"]][-1]["agent_steps"]
    assert policy.recurrent == bool(settings["policy"].get("lstm_hidden_size"))
    central = settings["policy"]["critic"] == "central"
    assert (getattr(policy.model, "obs_dim", None) is not None) == central
    assert policy.actor_shape == (367,)
    obs = np.zeros((19, 367), np.float32)
    for n in (6, 10, 19):
        assert policy.step(obs[:n])[0].shape == (n, 2)


def test_linear_learning_rate_stops_at_zero_past_the_budget() -> None:
    """SB3 ends on a whole rollout, so the last update's remaining progress is below 0; the
    linear schedule gives 0 there, never a negative rate (which undid the last update)."""
    from training.ppo import _ppo_kwargs, load_settings

    lr = _ppo_kwargs(load_settings(None, ["ppo.lr_schedule='linear'",
                                          "ppo.learning_rate=0.001"]))["learning_rate"]  # fmt: skip
    assert (lr(1.0), lr(0.25), lr(0.0), lr(-0.0012)) == (0.001, 0.00025, 0.0, 0.0)
