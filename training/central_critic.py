"""A centralised critic for PPO with parameter sharing (MAPPO-style), as an SB3 policy.

Each sub-environment's observation is ``[own observation (D) | team state (S)]``: the
robot's observation followed by the env's :meth:`~wisar_env.env.WisarEnv.state` (the team's
knowledge: every robot, the curves, known obstacles, clues; never the person). The actor reads
only the first ``D`` entries, so the trained policy acts from the robot's observation alone
(decentralised execution); the critic reads only the last ``S`` (the centralised value of the
team's situation, the same for every robot of a search). :class:`CentralCriticPolicy` is an
``ActorCriticPolicy`` whose two feature extractors are these slices and whose MLP extractor
has one input width per head.

``[policy] critic = "central"`` in ``wisar-train`` turns it on (with ``run.vec = "core"``:
:class:`training.core_vec_env.CoreVecEnv` appends the state); checkpoints record ``obs_dim``
so they load without code, and the evaluator feeds the actor the robot's observation only.
"""

from __future__ import annotations

from typing import Any

import torch
from gymnasium import spaces
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

__all__ = ["CentralCriticPolicy", "ObsSlice", "SplitMlp"]


class ObsSlice(BaseFeaturesExtractor):
    """Entries ``[start, stop)`` of a flat observation."""

    def __init__(self, observation_space: spaces.Box, start: int, stop: int) -> None:
        super().__init__(observation_space, stop - start)
        self.start, self.stop = start, stop

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        return observations[:, self.start : self.stop]


def _mlp(n_in: int, widths: list[int], activation: type[nn.Module]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for w in widths:
        layers += [nn.Linear(n_in, w), activation()]
        n_in = w
    return nn.Sequential(*layers)


class SplitMlp(nn.Module):
    """Policy and value MLPs with their own input widths (SB3's ``MlpExtractor`` contract:
    ``latent_dim_pi``, ``latent_dim_vf``, ``forward_actor``, ``forward_critic``)."""

    def __init__(
        self, pi_in: int, vf_in: int, net_arch: dict[str, list[int]], activation: type[nn.Module]
    ) -> None:
        super().__init__()
        self.policy_net = _mlp(pi_in, list(net_arch["pi"]), activation)
        self.value_net = _mlp(vf_in, list(net_arch["vf"]), activation)
        self.latent_dim_pi = net_arch["pi"][-1] if net_arch["pi"] else pi_in
        self.latent_dim_vf = net_arch["vf"][-1] if net_arch["vf"] else vf_in

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        raise RuntimeError("SplitMlp takes the actor and critic features separately")

    def forward_actor(self, features: torch.Tensor) -> torch.Tensor:
        return self.policy_net(features)  # type: ignore[no-any-return]

    def forward_critic(self, features: torch.Tensor) -> torch.Tensor:
        return self.value_net(features)  # type: ignore[no-any-return]


class CentralCriticPolicy(ActorCriticPolicy):
    """Actor on ``obs[:, :obs_dim]``, critic on ``obs[:, obs_dim:]`` (see the module docstring).

    Args:
        observation_space: ``Box`` of ``obs_dim + state_dim`` entries.
        action_space, lr_schedule: As ``ActorCriticPolicy``.
        obs_dim: ``D``, the robot's observation size.
        net_arch: ``{"pi": [...], "vf": [...]}`` (or one list for both).
        **kwargs: Other ``ActorCriticPolicy`` arguments (``share_features_extractor`` is
            always False).
    """

    def __init__(
        self, observation_space: spaces.Box, action_space: spaces.Space[Any], lr_schedule: Any,
        *, obs_dim: int, net_arch: Any = None, **kwargs: Any,
    ) -> None:  # fmt: skip
        total = int(observation_space.shape[0])
        if not 1 <= obs_dim < total:
            raise ValueError(f"obs_dim={obs_dim} is invalid: must be in [1, {total - 1}]")
        self.obs_dim = int(obs_dim)
        arch = net_arch if net_arch is not None else [64, 64]
        self._arch = arch if isinstance(arch, dict) else {"pi": list(arch), "vf": list(arch)}
        kwargs["share_features_extractor"] = False
        super().__init__(observation_space, action_space, lr_schedule, net_arch=self._arch,
                         **kwargs)  # fmt: skip

    def _build_mlp_extractor(self) -> None:
        total = int(self.observation_space.shape[0])  # type: ignore[index]
        box = self.observation_space
        self.pi_features_extractor = ObsSlice(box, 0, self.obs_dim)  # type: ignore[arg-type]
        self.vf_features_extractor = ObsSlice(box, self.obs_dim, total)  # type: ignore[arg-type]
        self.features_extractor = self.pi_features_extractor
        self.mlp_extractor = SplitMlp(  # type: ignore[assignment]
            self.obs_dim, total - self.obs_dim, self._arch, self.activation_fn
        )

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["obs_dim"] = self.obs_dim
        return data
