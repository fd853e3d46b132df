"""Imitation of basic motion with DAgger relabelling: a pure learned policy that starts at the
strategy's level (``python -m training.imitation``).

Behaviour cloning alone trains on the teacher's own states; the clone's small errors then lead
it to states the teacher never visited, and they compound. DAgger (Ross, Gordon & Bagnell,
AISTATS 2011) labels the *learner's* states instead: round ``k`` plays the searches with the
learner (each search driven by the teacher instead with probability ``beta**k``), basic motion
runs beside them (:class:`training.teacher.Teacher`: its memory follows the trajectory actually
played) and says what it would do in every state visited; the policy is refitted on every label
gathered so far (the newest ``imitation.max_samples``).

The run uses ``wisar-train``'s settings file: ``[run]`` (scenario, seed, ``n_envs`` copies of
each of ``team_sizes``, the terrain pool, the validation protocol), ``[env]``, ``[policy]``
(the network) and ``[imitation]``. After every round the policy is validated on the protocol's
episodes (:mod:`training.protocol`; the same episodes and the same selection rule as
``wisar-train``'s checks) and the best round is kept in ``best/``. The network is SB3's
``ActorCriticPolicy`` in the safe checkpoint format, so it is evaluated like any PPO checkpoint
(``ppo:OUT/best``) and PPO fine-tunes it (``--set policy.init='"OUT/best"'``); its critic is
untrained (``run.actor_warmup`` trains it first).

Files in ``--out``: ``config.json`` (settings and command), ``env_config.json``,
``protocol.json``, ``progress.csv`` (one row a round: samples, beta, the fit's loss, the share
of the teacher's own actions the clone matches within 0.1), ``validation.jsonl``, ``best/`` and
``model.*`` (the last round). Every file is written atomically or appended line by line.

Example::

    python -m training.imitation --config training/configs/imitation.toml --out runs/bc_s0
    python -m baselines.evaluation.benchmark --policy ppo:runs/bc_s0/best --out results/bc_s0
"""

from __future__ import annotations

import argparse
import csv
import functools
import io
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.evaluation.io import atomic_write_text
from training.env_spec import EnvSpec
from training.run_folder import prepare_out
from training.settings import (
    add_settings_arguments,
    load_settings,
    protocol_of,
    train_terrain_overrides,
)
from training.teacher import Teacher

__all__ = ["Dataset", "dagger", "main", "rounds_markdown"]

F32 = NDArray[np.float32]


class Dataset:
    """The newest ``capacity`` (observation, label) pairs, in preallocated arrays (a ring)."""

    def __init__(self, capacity: int, obs_dim: int) -> None:
        self.obs = np.zeros((capacity, obs_dim), dtype=np.float32)
        self.labels = np.zeros((capacity, 2), dtype=np.float32)
        self.size = 0
        self._at = 0

    def add(self, obs: F32, labels: F32) -> None:
        """Append rows (the oldest are overwritten once full)."""
        cap = self.obs.shape[0]
        obs, labels = obs[-cap:], labels[-cap:]  # more rows than fit: only the newest stay
        idx = (self._at + np.arange(obs.shape[0])) % cap
        self.obs[idx], self.labels[idx] = obs, labels
        self._at = int((self._at + obs.shape[0]) % cap)
        self.size = min(cap, self.size + obs.shape[0])


def _mean_action(policy: Any, obs: Any) -> Any:
    """The actor's mean action (before SB3's clip to the action space) of observations."""
    features = policy.extract_features(obs, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(features))


def fit(policy: Any, data: Dataset, *, epochs: int, batch_size: int, optimizer: Any,
        rng: np.random.Generator) -> float:  # fmt: skip
    """``epochs`` passes of the mean squared error between the actor's mean action and the
    teacher's labels; the last pass's mean loss."""
    import torch

    policy.set_training_mode(True)
    loss_sum = 0.0
    for _ in range(epochs):
        order = rng.permutation(data.size)
        loss_sum, count = 0.0, 0
        for start in range(0, data.size, batch_size):
            idx = order[start : start + batch_size]
            obs = torch.as_tensor(data.obs[idx])
            target = torch.as_tensor(data.labels[idx])
            loss = torch.mean((_mean_action(policy, obs) - target) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            loss_sum += float(loss.detach()) * idx.size
            count += idx.size
        loss_sum /= max(count, 1)
    policy.set_training_mode(False)
    return loss_sum


class _Group:
    """One team size's searches, their teacher and the current observations and labels."""

    def __init__(self, spec: EnvSpec, n: int, n_envs: int, seed: int,
                 terrains: dict[str, Any]) -> None:  # fmt: skip
        from wisar_env.vector import vector_env

        overrides = {**spec.overrides, "n_robots": n, **terrains}
        self.venv = vector_env(n_envs, spec.scenario, seed=seed, **overrides)
        self.teacher = Teacher(self.venv)
        self.obs, _ = self.venv.reset()
        self.labels = self.teacher.start()

    def play(self, policy: Any, teacher_drives: NDArray[np.bool_]) -> tuple[F32, F32]:
        """One step: the (B n, D) observations and labels of the states before it; the
        searches ``teacher_drives`` play the teacher's actions, the others the learner's."""
        obs, labels = self.obs, self.labels
        b, n, d = obs.shape
        act = labels
        if not teacher_drives.all():  # the learner's actions, where it drives
            learner, _ = policy.predict(obs.reshape(-1, d), deterministic=True)
            act = np.where(teacher_drives[:, None, None], labels, learner.reshape(b, n, 2))
        self.obs, _, term, trunc, _ = self.venv.step(act)
        self.labels = self.teacher.step(term | trunc)
        return obs.reshape(-1, d), labels.reshape(-1, 2)


def dagger(settings: dict[str, Any], out: Path, argv: Sequence[str] = ()) -> Path:
    """Run the rounds of DAgger (module docstring); return the best round's JSON path.

    Raises:
        ValueError: Without a validation protocol (``run.val_terrains``).
    """
    import torch
    from tqdm.auto import tqdm

    from baselines.evaluation.io import JsonLines
    from training.checkpoint import save_checkpoint
    from training.protocol import validation_set

    run, imit = settings["run"], settings["imitation"]
    protocol = protocol_of(settings)
    if protocol is None:
        raise ValueError("imitation needs run.val_terrains (its rounds are chosen on them)")
    torch.manual_seed(int(run["seed"]))
    torch.set_num_threads(int(run["threads"]))
    rng = np.random.default_rng(int(run["seed"]))
    spec = EnvSpec(str(run["scenario"]), dict(settings["env"]))
    sizes = list(run["team_sizes"]) or [spec.make().unwrapped.config.robots.n_robots]
    n_envs = int(run["n_envs"])
    terrains = train_terrain_overrides(settings)
    groups = [_Group(spec, n, n_envs, int(run["seed"]) + g * n_envs, terrains)
              for g, n in enumerate(sizes)]  # fmt: skip
    config = groups[-1].venv.config
    _record_run(out, settings, spec, config, protocol, argv)
    policy = _actor_critic(settings, groups[0].venv)
    optimizer = torch.optim.Adam(policy.parameters(), lr=float(imit["learning_rate"]))
    data = Dataset(int(imit["max_samples"]), int(groups[0].venv.observation_space.shape[0]))
    configs, specs = validation_set(protocol, config)
    log, rows, best, steps = JsonLines(out / "validation.jsonl"), [], None, 0
    rounds = tqdm(range(int(imit["rounds"])), desc="DAgger rounds", disable=not run["progress"])
    for k in rounds:
        t0 = time.perf_counter()
        beta = float(imit["beta"]) ** k
        steps += _play_round(groups, policy, data, beta, int(imit["steps_per_round"]), rng)
        loss = fit(policy, data, epochs=int(imit["epochs"]), batch_size=int(imit["batch_size"]),
                   optimizer=optimizer, rng=rng)  # fmt: skip
        agree = _agreement(policy, data)
        s, found = _validate(policy, configs, specs, steps)
        is_best = s.better_than(best)
        stem = save_checkpoint(out / "model", policy, num_timesteps=steps, env_spec=spec,
                               optimizer=False)  # fmt: skip
        if is_best:
            best = s
            save_checkpoint(out / "best" / "model", policy, num_timesteps=steps, env_spec=spec,
                            optimizer=False)  # fmt: skip
        log.write(_check_record(s, is_best, found, k))
        rows.append({"round": k, "agent_steps": steps, "samples": data.size, "beta": beta,
                     "loss": loss, "agreement": agree, "found": s.found,
                     "minutes": (time.perf_counter() - t0) / 60})  # fmt: skip
        _write_csv(out / "progress.csv", rows)
        rounds.set_postfix(loss=f"{loss:.4f}", found=f"{s.found}/{s.episodes}")
    log.close()
    print(f"saved {stem}; best round: {best}", flush=True)
    return out / "best" / "model.json"


def _play_round(
    groups: Sequence[_Group], policy: Any, data: Dataset, beta: float, steps: int,
    rng: np.random.Generator,
) -> int:  # fmt: skip
    """One round's play: ``steps`` steps of every group, each search driven by the teacher with
    probability ``beta`` and labelled by it; the agent-steps played."""
    played = 0
    for _ in range(steps):
        for grp in groups:
            drives = rng.random(grp.venv.num_envs) < beta
            data.add(*grp.play(policy, drives))
            played += grp.venv.num_envs * grp.venv.n_agents
    return played


def _check_record(s: Any, is_best: bool, found: Any, k: int) -> dict[str, Any]:
    """A round's line of ``validation.jsonl`` (the fields of ``wisar-train``'s checks)."""
    return {"agent_steps": s.agent_steps, "episodes": s.episodes, "found": s.found,
            "median_time_to_find_s": s.median_time_to_find_s, "success_rate": s.success_rate,
            "best": is_best, "found_by_robots": found, "round": k}  # fmt: skip


def _same(policy: Any) -> Any:
    """The one policy for every episode of a batch (one network)."""
    return policy


def _record_run(out: Path, settings: dict[str, Any], spec: EnvSpec, config: Any, protocol: Any,
                argv: Sequence[str]) -> None:  # fmt: skip
    """``env_config.json``, ``protocol.json`` and ``config.json`` (the settings, the command)."""
    spec.save(out, config)
    protocol.save(out)
    record = {"settings": settings, "command": "python -m training.imitation " + " ".join(argv)}
    atomic_write_text(out / "config.json", json.dumps(record, indent=1) + "\n")


def _validate(
    policy: Any, configs: dict[int, Any], specs: Any, steps: int
) -> tuple[Any, dict[str, int]]:
    """The round's validation score (:func:`training.protocol.score`) and finds per team size."""
    from training.policy import PPOPolicy
    from training.protocol import run_episodes, score

    checker = PPOPolicy(policy, name="imitation")
    by_size = {n: run_episodes(c, functools.partial(_same, checker), specs)
               for n, c in configs.items()}  # fmt: skip
    found = {str(n): sum(r.found for r in rs) for n, rs in by_size.items()}
    return score([r for rs in by_size.values() for r in rs], steps), found


def _actor_critic(settings: dict[str, Any], venv: Any) -> Any:
    """A fresh SB3 ``ActorCriticPolicy`` with ``[policy]``'s network on ``venv``'s spaces."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    from training.ppo import _policy

    pol = settings["policy"]
    if (pol["residual"] or pol["lstm_hidden_size"] or pol["gru_hidden_size"]
            or pol["critic"] != "shared"):  # fmt: skip
        raise ValueError("imitation trains a pure feed-forward policy: policy.residual = false, "
                         "policy.lstm_hidden_size = 0, policy.gru_hidden_size = 0, "
                         "policy.critic = 'shared'")  # fmt: skip
    _, kwargs = _policy(settings, venv, None)
    return ActorCriticPolicy(venv.observation_space, venv.action_space, lambda _: 0.0, **kwargs)


def _agreement(policy: Any, data: Dataset, n: int = 20_000) -> float:
    """The share of the newest ``n`` labels the clone's clipped action is within 0.1 of."""
    import torch

    lo = max(0, data.size - n)
    with torch.no_grad():
        act = _mean_action(policy, torch.as_tensor(data.obs[lo : data.size])).numpy()
    err = np.hypot(*(np.clip(act, -1, 1) - data.labels[lo : data.size]).T)
    return float(np.mean(err < 0.1))


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]))
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def rounds_markdown(run: Path, reference: int) -> str:
    """An imitation run's rounds from its records (``progress.csv``): the teacher's share of
    the play, the labels so far, the fit's loss, the clone's agreement with the teacher and the
    validation finds against ``reference`` (the teacher's on the same episodes)."""
    with (run / "progress.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    lines = [f"| round | teacher drives (beta^k) | labels | fit loss (MSE) | actions within 0.1 "
             f"of the teacher's | validation found (of 288; basic motion {reference}) |",
             "|---|---|---|---|---|---|"]  # fmt: skip
    for r in rows:
        lines.append(f"| {r['round']} | {float(r['beta']):.3g} | {int(r['samples']):,} | "
                     f"{float(r['loss']):.3f} | {100 * float(r['agreement']):.1f} % | "
                     f"{r['found']} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``python -m training.imitation --help``)."""
    parser = argparse.ArgumentParser(
        prog="python -m training.imitation", description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )  # fmt: skip
    add_settings_arguments(parser, "imitation.rounds=4")
    parser.add_argument("--out", type=Path, default=Path("runs/imitation"), help="run folder")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the run in a non-empty --out folder"
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    args = parser.parse_args(argv)
    sets = [*args.set, *(["run.progress=false"] if args.no_progress else [])]
    try:
        settings = load_settings(args.config, sets)
        prepare_out(args.out, resume=False, overwrite=args.overwrite)
        dagger(settings, args.out, list(argv if argv is not None else sys.argv[1:]))
    except (ValueError, OSError) as exc:
        parser.error(str(exc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
