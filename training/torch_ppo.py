"""Our own PPO loop in torch (``run.learner = "torch"``): the whole (T, M) rollout of a VecEnv's
M robots in preallocated tensors, one forward pass per step for every robot, and an update
over whole sequences for a recurrent policy.

It trains the same objective as SB3's PPO (clipped surrogate, value regression, entropy bonus,
advantages from GAE(lambda) normalised per minibatch, Adam with gradient clipping, the value of
the final observation added to a time-limit truncation's reward) on either network:

* a feed-forward SB3 ``ActorCriticPolicy`` (the checkpoint and the evaluators are SB3's route's):
  minibatches of ``batch_size`` samples drawn from the flattened rollout;
* a :class:`~training.gru_policy.GRUPolicy`: minibatches of whole robots' rollouts,
  ``batch_size // n_steps`` columns of the (T, M) rollout each, the GRU run over all T steps
  from the hidden state the rollout began with (truncated backpropagation through time over
  ``n_steps``).

What makes it faster than SB3's loop (``bench/bench_learner.py`` measures both in one run): no
rollout buffer of numpy arrays copied per minibatch, no per-minibatch padding of sequences
(sb3-contrib's RecurrentPPO pads every episode fragment and steps its LSTM one step at a time
wherever an episode starts), the GRU's input products for all steps in one matrix product, and
one encoder shared by the actor and the critic.

The class has the part of SB3's ``OnPolicyAlgorithm`` that ``wisar-train`` uses:
``policy``, ``num_timesteps``, ``_n_updates``, ``logger`` / ``set_logger``, ``get_env`` and
``learn(total, callback, progress_bar, reset_num_timesteps)``, which drives SB3 callbacks as
SB3 does (``on_training_start``, ``on_rollout_start``, ``on_step`` after every env step,
``on_rollout_end``, ``on_training_end``), so the checkpoints, the validation, the anchor, the
wall-time budget, the stop signals and the progress bar of :mod:`training.learn_hooks` work
unchanged.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

__all__ = ["FeedForward", "PPOSettings", "TorchPPO", "gae"]

#: The largest rollout the learner allocates (its tensors, in bytes).
MAX_ROLLOUT_BYTES = 8 * 2**30

#: The update's statistics and their names in SB3's logs.
_STAT_NAMES = {"pg": "policy_gradient_loss", "vf": "value_loss", "ent": "entropy_loss",
               "kl": "approx_kl", "clip": "clip_fraction"}  # fmt: skip


@dataclass(frozen=True)
class PPOSettings:
    """``[ppo]``'s entries, as SB3's PPO names them (``learning_rate`` may be a schedule of the
    remaining progress, 1 -> 0)."""

    learning_rate: float | Callable[[float], float] = 3e-4
    n_steps: int = 128
    batch_size: int = 1024
    n_epochs: int = 5
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    vf_coef: float = 0.5
    max_grad_norm: float = 0.5

    def rate(self, remaining: float) -> float:
        lr = self.learning_rate
        return float(lr(remaining)) if callable(lr) else float(lr)


class FeedForward:
    """An SB3 ``ActorCriticPolicy`` behind :class:`~training.gru_policy.GRUPolicy`'s calls (its
    hidden state has width 0)."""

    recurrent = False

    def __init__(self, policy: Any) -> None:
        self.policy = policy

    def initial_state(self, n: int) -> Tensor:
        return torch.zeros(n, 0)

    def step(self, obs: Tensor, h: Tensor, starts: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        actions, values, logp = self.policy(obs)
        return actions, values.squeeze(-1), logp, h

    def value(self, obs: Tensor, h: Tensor, starts: Tensor) -> Tensor:
        return self.policy.predict_values(obs).squeeze(-1)

    def evaluate_sequence(
        self, obs: Tensor, starts: Tensor, h0: Tensor, actions: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        lead = obs.shape[:-1]
        values, logp, entropy = self.policy.evaluate_actions(
            obs.reshape(-1, obs.shape[-1]), actions.reshape(-1, actions.shape[-1])
        )
        return values.reshape(lead), logp.reshape(lead), entropy.reshape(lead)


def gae(
    rewards: Tensor, values: Tensor, starts: Tensor, last_values: Tensor, last_dones: Tensor,
    gamma: float, lam: float,
) -> tuple[Tensor, Tensor]:  # fmt: skip
    """Advantages and returns (T, M) by GAE(lambda), as SB3's ``RolloutBuffer`` computes them.

    Args:
        rewards, values: (T, M) per step.
        starts: (T, M) 1.0 where the step's observation began an episode.
        last_values: (M,) the value of the observation after the last step.
        last_dones: (M,) 1.0 where the last step ended an episode.
    """
    adv = torch.zeros_like(rewards)
    running = torch.zeros_like(last_values)
    for t in range(rewards.shape[0] - 1, -1, -1):
        if t == rewards.shape[0] - 1:
            live, nxt = 1.0 - last_dones, last_values
        else:
            live, nxt = 1.0 - starts[t + 1], values[t + 1]
        delta = rewards[t] + gamma * nxt * live - values[t]
        running = delta + gamma * lam * live * running
        adv[t] = running
    return adv, adv + values


class Rollout:
    """The preallocated (T, M) rollout of one iteration."""

    def __init__(self, n_steps: int, m: int, obs_dim: int, act_dim: int, hidden: int) -> None:
        self.obs = torch.zeros(n_steps, m, obs_dim)
        self.actions = torch.zeros(n_steps, m, act_dim)
        self.values, self.logp, self.rewards, self.starts = (torch.zeros(n_steps, m)
                                                             for _ in range(4))  # fmt: skip
        self.h0 = torch.zeros(m, hidden)
        self.adv = self.returns = torch.empty(0)  # (T, M), from :func:`gae` after the rollout


class TorchPPO:
    """PPO over a VecEnv of robots (see the module docstring).

    Args:
        policy: An SB3 ``ActorCriticPolicy`` or a :class:`~training.gru_policy.GRUPolicy`
            (with its ``optimizer``).
        env: An SB3-style VecEnv (:class:`~training.core_vec_env.CoreVecEnv`,
            :class:`~training.team_mix.TeamMixVecEnv`) with a continuous action space.
        settings: The PPO settings.
        seed: torch's seed (the action samples and the minibatch order).
    """

    def __init__(self, policy: Any, env: Any, settings: PPOSettings, seed: int = 0) -> None:
        self.policy = policy
        self.net = policy if getattr(policy, "recurrent", False) else FeedForward(policy)
        self.env = env
        self.settings = settings
        self.num_timesteps = 0
        self._n_updates = 0
        self._total = 0
        self.logger: Any = None
        self.seed = int(seed)
        self._generator = torch.Generator().manual_seed(self.seed)
        self._obs: Tensor | None = None  # the observation of the next step (None: reset first)
        self._starts = torch.ones(env.num_envs)
        self._h = self.net.initial_state(env.num_envs)
        self.ep_info_buffer: deque[dict[str, float]] = deque(maxlen=100)
        self.ep_success_buffer: deque[bool] = deque(maxlen=100)
        low, high = env.action_space.low, env.action_space.high
        self._low, self._high = torch.as_tensor(low), torch.as_tensor(high)
        hidden = self._h.shape[1]
        need = settings.n_steps * env.num_envs * (env.observation_space.shape[0] + 8 + hidden) * 4
        if need > MAX_ROLLOUT_BYTES:
            raise ValueError(
                f"ppo.n_steps = {settings.n_steps} over {env.num_envs} sub-environments needs "
                f"a {need / 2**30:.1f} GiB rollout, at most {MAX_ROLLOUT_BYTES / 2**30:.0f} GiB: "
                "lower ppo.n_steps or run.n_envs"
            )
        self.rollout = Rollout(settings.n_steps, env.num_envs, env.observation_space.shape[0],
                               env.action_space.shape[0], hidden)  # fmt: skip

    def set_logger(self, logger: Any) -> None:
        self.logger = logger

    def get_env(self) -> Any:
        return self.env

    # ------------------------------------------------------------------ learn
    def learn(
        self, total_timesteps: int, callback: Any = None, progress_bar: bool = False,
        reset_num_timesteps: bool = True,
    ) -> TorchPPO:  # fmt: skip
        """Collect and update until ``total_timesteps`` more agent-steps (all of them when
        ``reset_num_timesteps``), or until a callback's ``on_step`` returns False."""
        from stable_baselines3.common.callbacks import CallbackList, ProgressBarCallback

        if self.logger is None:
            from stable_baselines3.common.logger import configure

            self.logger = configure(None, ["stdout"])
        if reset_num_timesteps:
            self.num_timesteps = 0
        total_timesteps = int(total_timesteps) + self.num_timesteps
        self._total = total_timesteps
        cb = CallbackList(list(callback) if isinstance(callback, list) else
                          [] if callback is None else [callback])  # fmt: skip
        if progress_bar:
            cb = CallbackList([cb, ProgressBarCallback()])
        cb.init_callback(self)  # type: ignore[arg-type]
        cb.on_training_start(locals(), globals())
        started, first, iterations = time.perf_counter(), self.num_timesteps, 0
        while self.num_timesteps < total_timesteps:
            if not self.collect(cb):
                break
            self.update()
            iterations += 1
            self._log(iterations, time.perf_counter() - started, self.num_timesteps - first)
        cb.on_training_end()
        return self

    def collect(self, cb: Any) -> bool:
        """One rollout of ``n_steps`` steps into :attr:`rollout`, then its advantages; False if
        a callback stopped it."""
        ro, net = self.rollout, self.net
        if self._obs is None:
            self._obs = torch.as_tensor(self.env.reset())
            self._starts = torch.ones(self.env.num_envs)
            self._h = net.initial_state(self.env.num_envs)
        cb.on_rollout_start()
        self.policy.set_training_mode(False)
        ro.h0.copy_(self._h)
        for t in range(self.settings.n_steps):
            with torch.no_grad():
                actions, values, logp, h = net.step(self._obs, self._h, self._starts)
            ro.obs[t], ro.actions[t], ro.values[t], ro.logp[t] = self._obs, actions, values, logp
            ro.starts[t] = self._starts
            self.env.step_async(torch.clamp(actions, self._low, self._high).numpy())
            obs, rewards, dones, infos = self.env.step_wait()
            self.num_timesteps += self.env.num_envs
            ro.rewards[t] = torch.as_tensor(rewards)
            ended = np.flatnonzero(dones)
            if ended.size:
                self._book(ended, infos)
                self._bootstrap(ro.rewards[t], ended, infos, h)
            self._obs, self._h = torch.as_tensor(obs), h
            self._starts = torch.as_tensor(dones, dtype=torch.float32)
            cb.update_locals(locals())
            if not cb.on_step():
                return False
        with torch.no_grad():
            last = net.value(self._obs, self._h, self._starts)
        ro.adv, ro.returns = gae(ro.rewards, ro.values, ro.starts, last, self._starts,
                                 self.settings.gamma, self.settings.gae_lambda)  # fmt: skip
        cb.on_rollout_end()
        return True

    def _book(self, ended: NDArray[np.intp], infos: list[dict[str, Any]]) -> None:
        """The finished episodes' statistics (in the first robot's info of each copy)."""
        for i in ended:
            if "episode" in infos[i]:
                self.ep_info_buffer.append(infos[i]["episode"])
                self.ep_success_buffer.append(bool(infos[i].get("is_success", False)))

    def _bootstrap(
        self, rewards: Tensor, ended: NDArray[np.intp], infos: list[dict[str, Any]], h: Tensor
    ) -> None:
        """Add ``gamma * V(final observation)`` to the rewards (in place) of the robots whose
        episode hit the time limit, with the hidden state the step left."""
        cut = [int(i) for i in ended if infos[i].get("TimeLimit.truncated", False)]
        if cut:
            final = torch.as_tensor(np.stack([infos[i]["terminal_observation"] for i in cut]))
            with torch.no_grad():
                v = self.net.value(final, h[cut], torch.zeros(len(cut)))
            rewards[cut] += self.settings.gamma * v

    # ------------------------------------------------------------------ update
    def update(self) -> None:
        """``n_epochs`` passes of minibatch PPO over :attr:`rollout` (module docstring)."""
        s, ro = self.settings, self.rollout
        lr = s.rate(1.0 - self.num_timesteps / max(self._total, 1))
        for group in self.policy.optimizer.param_groups:
            group["lr"] = lr
        self.policy.set_training_mode(True)
        stats: dict[str, list[float]] = {k: [] for k in _STAT_NAMES}
        for _ in range(s.n_epochs):
            for batch in self._minibatches():
                self._step(batch, stats)
        self._n_updates += s.n_epochs
        values, returns = ro.values.flatten(), ro.returns.flatten()
        var = torch.var(returns)
        ev = float("nan") if var == 0 else float(1 - torch.var(returns - values) / var)
        for key, name in _STAT_NAMES.items():
            self.logger.record(f"train/{name}", float(np.mean(stats[key])))
        self.logger.record("train/explained_variance", ev)
        self.logger.record("train/learning_rate", lr)
        self.logger.record("train/n_updates", self._n_updates)
        self.logger.record("train/std", float(self.policy.log_std.detach().exp().mean()))

    def _minibatches(self) -> list[tuple[Any, Any]]:
        """(time index, robot index) pairs: whole columns for a recurrent net, else samples."""
        t_len, m = self.rollout.rewards.shape
        s = self.settings
        if self.net.recurrent:
            cols = max(1, min(m, s.batch_size // t_len))
            perm = torch.randperm(m, generator=self._generator)
            return [(slice(None), perm[i : i + cols]) for i in range(0, m, cols)]
        perm = torch.randperm(t_len * m, generator=self._generator)
        return [(perm[i : i + s.batch_size] // m, perm[i : i + s.batch_size] % m)
                for i in range(0, t_len * m, s.batch_size)]  # fmt: skip

    def _step(self, batch: tuple[Any, Any], stats: dict[str, list[float]]) -> None:
        """One gradient step on one minibatch."""
        s, ro = self.settings, self.rollout
        t, j = batch  # (all steps, columns) of a recurrent net, else (step, robot) pairs
        values, logp, entropy = self.net.evaluate_sequence(
            ro.obs[t, j], ro.starts[t, j], ro.h0[j], ro.actions[t, j]
        )
        old, adv, ret = ro.logp[t, j], ro.adv[t, j], ro.returns[t, j]
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        log_ratio = logp - old
        ratio = log_ratio.exp()
        pg = -torch.min(adv * ratio, adv * ratio.clamp(1 - s.clip_range, 1 + s.clip_range)).mean()
        vf = torch.nn.functional.mse_loss(values, ret)
        ent = -entropy.mean()
        loss = pg + s.ent_coef * ent + s.vf_coef * vf
        opt = self.policy.optimizer
        opt.zero_grad()
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.policy.parameters(), s.max_grad_norm)
        opt.step()
        with torch.no_grad():
            stats["kl"].append(float(((ratio - 1) - log_ratio).mean()))
            stats["clip"].append(float(((ratio - 1).abs() > s.clip_range).float().mean()))
            for key, value in (("pg", pg), ("vf", vf), ("ent", ent)):
                stats[key].append(float(value.detach()))

    def _log(self, iterations: int, seconds: float, steps: int) -> None:
        """The rollout statistics and the speed since ``learn`` began (``seconds`` for ``steps``
        agent-steps, SB3's ``time/*``), then one logger row."""
        if self.ep_info_buffer:
            self.logger.record("rollout/ep_rew_mean",
                               float(np.mean([e["r"] for e in self.ep_info_buffer])))  # fmt: skip
            self.logger.record("rollout/ep_len_mean",
                               float(np.mean([e["l"] for e in self.ep_info_buffer])))  # fmt: skip
        if self.ep_success_buffer:
            self.logger.record("rollout/success_rate", float(np.mean(self.ep_success_buffer)))
        self.logger.record("time/iterations", iterations)
        self.logger.record("time/fps", int(steps / max(seconds, 1e-9)))
        self.logger.record("time/time_elapsed", int(seconds))
        self.logger.record("time/total_timesteps", self.num_timesteps)
        self.logger.dump(step=self.num_timesteps)
