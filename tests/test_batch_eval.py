"""Tests for baselines.evaluation.batch: B evaluation episodes at once on the core equal, episode by
episode, the same episodes each in its own single env."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import wisar_env
from baselines import POLICIES
from baselines.evaluate import episode_grid, run_episode, stratified_slice
from baselines.evaluation.batch import run_batch
from baselines.policies.team import TeamView
from wisar_env.scenarios import make_config


@pytest.mark.parametrize(
    ("scenario", "policy", "n"),
    [
        ("tiny", "basic_motion", 6),
        ("tiny", "nonprobabilistic", 4),
        ("tiny", "sweep", 4),
        ("tiny", "random", 4),
        ("paper_example", "basic_motion", 8),
        ("paper_example", "nonprobabilistic", 4),
        ("rugged", "basic_motion_no_shelters", 3),
        ("likely_direction", "basic_motion_follow_curve", 3),
    ],
)
def test_batch_equals_single_env_episode_by_episode(scenario: str, policy: str, n: int) -> None:
    cfg = wisar_env.make_config(scenario)
    specs = stratified_slice(episode_grid(cfg.target.profile.speed_pdf), 10, 50, n)
    got = run_batch(cfg, POLICIES[policy], specs)
    probe = POLICIES[policy]()
    assert hasattr(probe, "batched")  # the batched port is what ran
    for spec, res in zip(specs, got, strict=True):
        env = wisar_env.parallel_env(cfg)
        ref, _ = run_episode(env, POLICIES[policy](), spec)
        assert dataclasses.asdict(res) == dataclasses.asdict(ref)  # one core: bit for bit


def test_evaluate_batch_gives_the_same_results() -> None:
    """evaluate(batch=4) (in-process and on 2 workers, policies mixed with ppo-free specs)
    and the default (batches of AUTO_BATCH) return exactly what batch=1 does; a terrain drawn
    per episode falls back to one env per episode by default."""
    from baselines.evaluate import evaluate

    kw = {"scenario": "tiny", "n_speeds": 2, "n_directions": 4, "progress": False}
    one = evaluate(["basic_motion", "sweep"], batch=1, **kw)
    four = evaluate(["basic_motion", "sweep"], batch=4, **kw)
    two = evaluate(["basic_motion", "sweep"], batch=3, workers=2, **kw)
    auto = evaluate(["basic_motion", "sweep"], **kw)
    assert len(one) == 16
    for a, b, c, d in zip(one, four, two, auto, strict=True):
        assert (a.policy, a.index, a.found, a.clues_found, a.steps) == (
            b.policy, b.index, b.found, b.clues_found, b.steps
        ) == (c.policy, c.index, c.found, c.clues_found, c.steps) == (
            d.policy, d.index, d.found, d.clues_found, d.steps
        )  # fmt: skip
        assert a.mass_swept == b.mass_swept == c.mass_swept == d.mass_swept
    drawn = evaluate(["sweep"], overrides={"terrain_seed": None}, episodes=2,
                     **{**kw, "n_directions": 1})  # fmt: skip
    assert len(drawn) == 2
    with pytest.raises(ValueError, match="batch"):
        evaluate(["sweep"], batch=0, **kw)
    with pytest.raises(ValueError, match="terrain_seed"):
        evaluate(["sweep"], batch=2, overrides={"terrain_seed": None}, **kw)


class _Spiral:
    """A policy of one's own, written for one search (``start`` / ``velocities``, and the
    single env's ``reset`` / ``act``): each robot heads clockwise round the LKP, a little
    outwards, with a per-episode twist."""

    name = "spiral"

    def deployment(self, config: object, seed: int) -> None:
        return None

    def start(self, view: object, config: object, seed: int) -> None:
        self.twist = 0.1 + 0.05 * (seed % 3)

    def velocities(self, view: TeamView) -> np.ndarray:
        rel = view.robots_m - view.lkp_m
        t = np.stack([rel[:, 1], -rel[:, 0]], axis=-1) + self.twist * rel
        return t / np.maximum(np.linalg.norm(t, axis=-1, keepdims=True), 1e-9)

    def reset(self, env: object, seed: int) -> None:
        self.start(None, None, seed)

    def act(self, observations: dict, env: object) -> dict:
        vel = self.velocities(TeamView.from_env(env)).astype(np.float32)
        agents = env.unwrapped.possible_agents  # type: ignore[attr-defined]
        return {a: vel[i] for i, a in enumerate(agents) if a in observations}


def test_a_policy_of_ones_own_runs_in_batches_per_search() -> None:
    """A scalar policy without a batched port (PerSearch) gives in run_batch, episode by
    episode, what it gives in its own single env."""
    cfg = make_config("tiny")
    specs = stratified_slice(episode_grid(cfg.target.profile.speed_pdf), 10, 50, 5)
    got = run_batch(cfg, _Spiral, specs)
    for spec, res in zip(specs, got, strict=True):
        ref, _ = run_episode(wisar_env.parallel_env(cfg), _Spiral(), spec)
        assert dataclasses.asdict(res) == dataclasses.asdict(ref)
    assert res.policy == "spiral"
