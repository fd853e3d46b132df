"""A parameter-shared recurrent actor-critic: an encoder, a GRU over the robot's steps, two heads.

Every robot runs the one network on its own observations, carrying its own hidden state::

    e_t = tanh(W_e o_t)                          encoder (``net_arch[0]`` wide)
    h_t = GRU(e_t, h_{t-1} * (1 - start_t))      memory (``gru_hidden_size``), 0 at an episode start
    x_t = [e_t, h_t]                             what the heads read (the present and the memory)
    actor:  mean = A(mlp_pi(x_t)),  a ~ N(mean, exp(log_std)^2)
    critic: v = V(mlp_vf(x_t))                   (``mlp_*``: ``net_arch[1:]``, SB3's MlpExtractor)

The encoder and the GRU are shared by the actor and the critic, so a step costs one encoder
product, not two. :meth:`GRUPolicy.evaluate_sequence` runs the GRU over a whole rollout,
(T, B) robots' steps, with the input products of all T steps in one matrix product and only
the recurrence in the loop; that is the truncated backpropagation through time of
:mod:`training.torch_ppo` (the gradient flows back to the rollout's first step, whose hidden
state is held fixed). :meth:`GRUPolicy.step` is one step of it, and both give the same numbers
(tested).

The parameter names follow SB3's ``ActorCriticPolicy`` where they mean the same
(``mlp_extractor.policy_net``, ``action_net``, ``value_net``, ``log_std``), so
:mod:`training.keep_start`'s actor is this network's heads. :meth:`GRUPolicy.predict` has
SB3's signature (``state`` in, ``(actions, state)`` out, ``None`` for a fresh episode), so the
evaluators (:class:`training.policy.PPOPolicy`) run it as they run a RecurrentPPO model. It is
saved in the safe checkpoint format (:mod:`training.checkpoint`, ``policy.gru_hidden_size``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.torch_layers import MlpExtractor
from torch import nn

__all__ = ["GRUPolicy"]

Tensor = torch.Tensor


class GRUPolicy(nn.Module):
    """The recurrent team policy of the module docstring.

    Args:
        observation_space: The robot's observation (a 1-D Box).
        action_space: Its continuous action (a 1-D Box).
        net_arch: ``[encoder, *head widths]`` (each head gets the same widths).
        activation_fn: ``torch.nn.Tanh`` or ``torch.nn.ReLU``.
        log_std_init: The log standard deviation of the actions at the start.
        gru_hidden_size: The memory's width.
        learning_rate: Adam's starting rate (``policy.optimizer``; the learner sets it per
            update).

    Raises:
        ValueError: If a space is not a 1-D Box or ``net_arch`` is empty.
    """

    recurrent = True

    def __init__(
        self,
        observation_space: spaces.Box,
        action_space: spaces.Box,
        *,
        net_arch: Sequence[int] | dict[str, list[int]] = (128, 128),
        activation_fn: type[nn.Module] = nn.Tanh,
        log_std_init: float = 0.0,
        gru_hidden_size: int = 128,
        learning_rate: float = 3e-4,
        ortho_init: bool = True,
    ) -> None:
        super().__init__()
        for name, space in (("observation", observation_space), ("action", action_space)):
            if not (isinstance(space, spaces.Box) and len(space.shape) == 1):
                raise ValueError(f"GRUPolicy: the {name} space must be a 1-D Box, got {space}")
        arch = list(net_arch["pi"] if isinstance(net_arch, dict) else net_arch)
        if not arch:
            raise ValueError("GRUPolicy: net_arch needs at least the encoder's width")
        self.observation_space, self.action_space = observation_space, action_space
        self.net_arch = {"pi": arch, "vf": arch}
        self.activation_fn = activation_fn
        self.log_std_init = float(log_std_init)
        self.ortho_init = bool(ortho_init)
        self.gru_hidden_size = int(gru_hidden_size)
        self.residual_of: str | None = None
        n_obs, n_act, width = observation_space.shape[0], action_space.shape[0], arch[0]
        self.encoder = nn.Sequential(nn.Linear(n_obs, width), activation_fn())
        self.gru = nn.GRUCell(width, self.gru_hidden_size)
        self.mlp_extractor = MlpExtractor(width + self.gru_hidden_size, arch[1:], activation_fn,
                                          device="cpu")  # fmt: skip
        self.action_net = nn.Linear(self.mlp_extractor.latent_dim_pi, n_act)
        self.value_net = nn.Linear(self.mlp_extractor.latent_dim_vf, 1)
        self.log_std = nn.Parameter(torch.full((n_act,), self.log_std_init))
        if self.ortho_init:
            self._orthogonal()
        self._low = torch.as_tensor(action_space.low, dtype=torch.float32)
        self._high = torch.as_tensor(action_space.high, dtype=torch.float32)
        self.optimizer = torch.optim.Adam(self.parameters(), lr=learning_rate, eps=1e-5)

    def _orthogonal(self) -> None:
        """SB3's initialisation: orthogonal weights (gain sqrt 2 in the body, 0.01 for the
        action head, 1 for the value head), zero biases."""
        gains = {self.encoder: math.sqrt(2), self.mlp_extractor: math.sqrt(2),
                 self.action_net: 0.01, self.value_net: 1.0}  # fmt: skip
        for module, gain in gains.items():
            for m in module.modules():
                if isinstance(m, nn.Linear):
                    nn.init.orthogonal_(m.weight, gain=gain)
                    m.bias.data.fill_(0.0)

    # ------------------------------------------------------------------ the network
    def initial_state(self, n: int) -> Tensor:
        """(n, H) zeros: the memory at an episode start."""
        return torch.zeros(n, self.gru_hidden_size)

    def features(self, obs: Tensor, starts: Tensor, h0: Tensor) -> tuple[Tensor, Tensor]:
        """``x`` of every step and the last hidden state.

        Args:
            obs: (T, B, D) observations.
            starts: (T, B) 1.0 where an episode starts at that step (the memory is cleared).
            h0: (B, H) the hidden state before the first step.

        Returns:
            (T, B, width + H) features, (B, H) the hidden state after step T.
        """
        e = self.encoder(obs)
        gi = nn.functional.linear(e, self.gru.weight_ih, self.gru.bias_ih)  # all T at once
        gi_r, gi_z, gi_n = gi.chunk(3, dim=-1)
        h, out = h0, []
        keep = 1.0 - starts.unsqueeze(-1)
        for t in range(obs.shape[0]):
            h = h * keep[t]
            gh_r, gh_z, gh_n = nn.functional.linear(h, self.gru.weight_hh,
                                                    self.gru.bias_hh).chunk(3, dim=-1)  # fmt: skip
            r = torch.sigmoid(gi_r[t] + gh_r)
            z = torch.sigmoid(gi_z[t] + gh_z)
            n = torch.tanh(gi_n[t] + r * gh_n)
            h = n + z * (h - n)
            out.append(h)
        return torch.cat([e, torch.stack(out)], dim=-1), h

    def heads(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """The action mean (..., A) and the value (...) of features ``x``."""
        pi, vf = self.mlp_extractor(x)
        return self.action_net(pi), self.value_net(vf).squeeze(-1)

    def _distribution(self, mean: Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(mean, self.log_std.exp().expand_as(mean))

    # ------------------------------------------------------------------ the learner's calls
    def step(
        self, obs: Tensor, h: Tensor, starts: Tensor, deterministic: bool = False
    ) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """One step of ``B`` robots: actions (B, A) (unclipped samples), values (B), their
        log-probabilities (B) and the new hidden state (B, H)."""
        x, h = self.features(obs[None], starts[None], h)
        mean, value = self.heads(x[0])
        dist = self._distribution(mean)
        actions = mean if deterministic else dist.sample()
        return actions, value, dist.log_prob(actions).sum(-1), h

    def value(self, obs: Tensor, h: Tensor, starts: Tensor) -> Tensor:
        """The values (B) of one step of ``B`` robots (no action drawn)."""
        x, _ = self.features(obs[None], starts[None], h)
        return self.heads(x[0])[1]

    def evaluate_sequence(
        self, obs: Tensor, starts: Tensor, h0: Tensor, actions: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Values (T, B), log-probabilities (T, B) of ``actions`` (T, B, A) and entropies
        (T, B) over a rollout (arguments as :meth:`features`)."""
        x, _ = self.features(obs, starts, h0)
        mean, value = self.heads(x)
        dist = self._distribution(mean)
        return value, dist.log_prob(actions).sum(-1), dist.entropy().sum(-1)

    # ------------------------------------------------------------------ SB3's interface
    def set_training_mode(self, mode: bool) -> None:
        """``train(mode)``, as SB3's policies name it."""
        self.train(mode)

    def predict(
        self,
        observation: NDArray[np.float32],
        state: NDArray[np.float32] | None = None,
        episode_start: NDArray[np.bool_] | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """(m, A) actions, clipped to the action space, and the (m, H) hidden state after them.

        Args:
            observation: (m, D) observations of ``m`` robots.
            state: Their hidden state after the previous step (None: every episode starts).
            episode_start: (m,) True where a robot's episode starts (None: none, unless
                ``state`` is None).
            deterministic: The mean action (True) or a sample.
        """
        obs = torch.as_tensor(np.asarray(observation, dtype=np.float32))
        m = obs.shape[0]
        h = self.initial_state(m) if state is None else torch.as_tensor(state)
        if episode_start is None:
            starts = torch.full((m,), 1.0 if state is None else 0.0)
        else:
            starts = torch.as_tensor(np.asarray(episode_start, dtype=np.float32))
        with torch.no_grad():
            actions, _, _, h = self.step(obs, h, starts, deterministic=deterministic)
            actions = torch.clamp(actions, self._low, self._high)
        return actions.numpy(), h.numpy()

    def extra_repr(self) -> str:
        return f"gru_hidden_size={self.gru_hidden_size}, residual_of={self.residual_of!r}"
