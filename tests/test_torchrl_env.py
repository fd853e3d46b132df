"""The native batched TorchRL env (``wisar_env.torchrl.WisarEnv``): TorchRL's own spec checker,
its rollouts and collector, and the numbers of the vector env it drives, step for step; the
BenchMARL tasks on it (``training.benchmarl_task``).

Needs the ``torchrl`` (or ``benchmarl``) extra; ``.ci/stacks`` runs these (``-m slow -k
torchrl`` / ``-k benchmarl``) in the stacks' venvs, where a missing stack fails them
(``WISAR_REQUIRE_STACKS``)."""

from __future__ import annotations

import importlib
import os

import numpy as np
import pytest

import wisar_env

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def trl():
    if "torchrl" in os.environ.get("WISAR_REQUIRE_STACKS", "").split(","):
        importlib.import_module("torchrl")
    else:
        pytest.importorskip("torchrl", reason='needs the extra: pip install -e ".[torchrl]"')
    return importlib.import_module("wisar_env.torchrl")


def test_torchrl_specs_pass_torchrls_checker(trl) -> None:
    from torchrl.envs.utils import check_env_specs

    for kw in ({}, {"action_type": "discrete"}):
        env = trl.WisarEnv(num_envs=3, scenario="tiny", seed=0, **kw)
        check_env_specs(env)
        assert env.batch_size == (3,)
        assert env.full_action_spec[trl.GROUP, "action"].shape[:2] == (3, 4)
        assert env.full_reward_spec[trl.GROUP, "reward"].shape == (3, 4, 1)
        assert env.full_done_spec["done"].shape == (3, 1)


def test_torchrl_rollout_is_the_vector_envs_step_for_step(trl) -> None:
    """Same seeds, same actions: TorchRL's observations, rewards and flags are the vector env's
    (its auto-reset's final observation where a search ended, its new episode's first on the
    next root), across several episodes of each search."""
    import torch

    b, steps = 3, 140  # tiny: at most 60 steps an episode
    env = trl.WisarEnv(num_envs=b, scenario="tiny", seed=5)
    venv = wisar_env.vector_env(b, "tiny", seed=5)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-1.0, 1.0, (steps, b, env.n_agents, 2)).astype(np.float32)
    it = iter(acts)

    def policy(td):
        return td.set((trl.GROUP, "action"), torch.as_tensor(next(it)))

    r = env.rollout(steps, policy, break_when_any_done=False)
    obs, _ = venv.reset()
    ended = 0
    for t in range(steps):
        np.testing.assert_array_equal(r[trl.GROUP, "observation"][:, t].numpy(), obs)
        obs, rew, term, trunc, infos = venv.step(acts[t])
        nxt = r["next"][:, t]
        done = term | trunc
        last = infos["final_observation"] if done.any() else obs
        np.testing.assert_array_equal(nxt[trl.GROUP, "observation"].numpy(), last)
        np.testing.assert_allclose(nxt[trl.GROUP, "reward"].numpy()[..., 0], rew, rtol=1e-6)
        np.testing.assert_array_equal(nxt["terminated"].numpy()[:, 0], term)
        np.testing.assert_array_equal(nxt["truncated"].numpy()[:, 0], trunc)
        final = venv.final_state if done.any() else venv.state
        assert final is not None
        np.testing.assert_array_equal(nxt["found"].numpy()[:, 0], final.found)
        np.testing.assert_array_equal(nxt["time_s"].numpy()[:, 0], final.t_s)
        np.testing.assert_array_equal(nxt["state"].numpy(), venv.team_states(final=done.any()))
        ended += int(done.sum())
    assert ended >= 2 * b  # every search went through at least two episodes


def test_torchrl_collector_resets_the_ended_searches(trl) -> None:
    from torchrl import collectors

    env = trl.WisarEnv(num_envs=4, scenario="tiny", seed=1)
    make = getattr(collectors, "Collector", None) or collectors.SyncDataCollector  # 0.15 renamed
    collector = make(env, None, frames_per_batch=4 * 50, total_frames=4 * 150)
    batches = list(collector)
    collector.shutdown()
    assert len(batches) == 3 and all(x.shape == (4, 50) for x in batches)
    data = batches[-1]
    assert data["next", "done"].any()  # episodes ended within the collection
    root_t = data["time_s"][..., 0]
    assert (root_t >= 600.0).all()  # every root is a live search's clock (tiny's head start)
    # after a done step the next root is a new episode's first (its clock back at the start)
    done = data["next", "done"][:, :-1, 0]
    np.testing.assert_array_equal(root_t[:, 1:][done].numpy(), 600.0)


def test_torchrl_seed_and_bad_input(trl) -> None:
    import torch

    env = trl.WisarEnv(num_envs=2, scenario="tiny")
    env.set_seed(7)
    a = env.reset()[trl.GROUP, "observation"]
    pz = wisar_env.parallel_env("tiny")
    obs, _ = pz.reset(seed=8)  # search 1 of seed 7
    np.testing.assert_array_equal(a[1].numpy(), np.stack([obs[k] for k in pz.agents]))
    td = env.reset()
    td[trl.GROUP, "action"] = torch.full((2, 4, 2), float("nan"))
    with pytest.raises(ValueError, match="robot_0 is invalid: non-finite"):
        env.step(td)


def test_benchmarl_tasks_are_the_registrys_grid_tasks(trl) -> None:
    if "benchmarl" in os.environ.get("WISAR_REQUIRE_STACKS", "").split(","):
        importlib.import_module("benchmarl")
    else:
        pytest.importorskip("benchmarl", reason='needs the extra: pip install -e ".[benchmarl]"')
    from baselines.evaluation.benchmark import TASKS
    from training.benchmarl_task import WisarTask

    grid = sorted(t.name for t in TASKS.values() if not t.episodes_file)
    assert sorted(m.name.lower().replace("_", "-") for m in WisarTask) == grid
    task = WisarTask.UNSEEN_TERRAIN.get_task({"time_limit_s": 600.0})
    env = task.get_env_fun(num_envs=2, continuous_actions=True, seed=3, device="cpu")()
    assert env.batch_size == (2,)
    assert env.config.robots.n_robots == 19 and env.config.terrain.terrain_seeds == tuple(
        range(300, 310)
    )
    assert task.group_map(env) == {trl.GROUP: [f"robot_{i}" for i in range(19)]}
    assert task.max_steps(env) == env.config.max_steps
    assert set(task.state_spec(env).keys()) == {"state"}
    assert task.action_spec(env)[trl.GROUP, "action"].shape == (19, 2)
    discrete = task.get_env_fun(num_envs=1, continuous_actions=False, seed=0, device="cpu")()
    assert discrete.discrete


def test_torchrl_resets_move_on_and_set_seed_reaches_the_collectors_resets(trl) -> None:
    """A second full reset starts the searches' next episodes (it does not replay the first);
    ``set_seed(s)`` after construction makes the next episodes seed ``s + i``'s, also where
    TorchRL's mask restarts them one by one; a bad seed is refused and changes nothing."""
    import torch

    env = trl.WisarEnv(num_envs=2, scenario="tiny", seed=3)
    first = env.reset()[trl.GROUP, "observation"].clone()
    again = env.reset()[trl.GROUP, "observation"]
    assert not torch.equal(first, again)
    pz = wisar_env.parallel_env("tiny")
    env.set_seed(11)
    td = env.reset()  # a full reset after set_seed: seeds 11 and 12
    for i in (0, 1):
        obs, _ = pz.reset(seed=11 + i)
        np.testing.assert_array_equal(td[trl.GROUP, "observation"][i].numpy(),
                                      np.stack([obs[k] for k in pz.agents]))  # fmt: skip
    env.set_seed(20)
    td.set("_reset", torch.tensor([[False], [True]]))
    out = env.reset(td)  # TorchRL's mask: search 1 alone, to seed 21's episode
    obs, _ = pz.reset(seed=21)
    np.testing.assert_array_equal(out[trl.GROUP, "observation"][1].numpy(),
                                  np.stack([obs[k] for k in pz.agents]))  # fmt: skip
    np.testing.assert_array_equal(
        out[trl.GROUP, "observation"][0].numpy(), td[trl.GROUP, "observation"][0].numpy()
    )  # kept by TorchRL
    for bad in (-1, 2**64, "x"):
        with pytest.raises((ValueError, TypeError)):
            env.set_seed(bad)
    env.reset()  # still usable
    flags = env.reset()
    flags["terminated"][0] = True
    assert not flags["truncated"][0].item()  # the two flags are not one buffer
