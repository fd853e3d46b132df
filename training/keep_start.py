"""Fine-tuning that keeps what the policy was given: the actor held while the critic learns,
then pulled back towards its start after every update.

A policy that starts at the strategy's level (a residual over basic motion, or a clone of it,
:mod:`training.imitation`) meets a critic that knows nothing. The first PPO updates then follow
advantages that are noise, and the policy walks away from the strategy before it has learned
where it fails. Two settings guard against that:

* ``run.actor_warmup`` (agent-steps): the actor's parameters (its MLP, its action head and the
  log standard deviation) take no gradient until then: the critic alone learns, on the
  strategy's own returns (value pretraining).
* ``policy.anchor`` (a fraction in [0, 1]): after every update each actor parameter moves that
  fraction of the way back to where the run started, the fraction falling linearly to 0 at
  the budget (``run.timesteps``). It is decoupled weight decay towards the start point instead
  of towards 0 (L2-SP, Li, Grandvalet & Davoine 2018); for a residual policy, whose action head
  starts at 0, it is a pull towards the teacher's own action.

The start point is the actor when training (or a resumed segment) begins.

SB3 gives the actor and the critic one learning rate. A step small enough for the actor to stay
near its start starves the critic (the residual runs' explained variance stayed near 0 at
3e-5), so ``policy.critic_lr_scale`` multiplies the critic's: :func:`scaled_optimizer` gives
the policy an Adam with two parameter groups, the critic's steps ``scale`` times the rate SB3's
schedule sets.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ACTOR_PREFIXES", "actor_parameters", "keep_start_callback", "scaled_optimizer"]

#: The parameter names of an SB3 actor-critic policy's actor (its shared feature extractor is a
#: flatten, with no parameters).
ACTOR_PREFIXES = ("mlp_extractor.policy_net.", "action_net.", "log_std")


def actor_parameters(policy: Any) -> dict[str, Any]:
    """The actor's parameters of an SB3 actor-critic policy, by name."""
    return {name: p for name, p in policy.named_parameters() if name.startswith(ACTOR_PREFIXES)}


def keep_start_callback(warmup: int, anchor: float, budget: int) -> Any:
    """The SB3 callback of ``run.actor_warmup`` and ``policy.anchor`` (module docstring).

    Args:
        warmup: Agent-steps before the actor learns (0: from the start).
        anchor: The fraction pulled back to the start after each update, at step 0.
        budget: The run's agent-steps (the pull is 0 from there on).
    """
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    class KeepStart(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.start: dict[str, Any] = {}
            self.updates = 0

        def _on_training_start(self) -> None:
            actor = actor_parameters(self.model.policy)
            self.start = {k: p.detach().clone() for k, p in actor.items()}
            self.updates = int(getattr(self.model, "_n_updates", 0))
            self._hold()

        def _on_rollout_start(self) -> None:
            done = int(getattr(self.model, "_n_updates", 0))
            pull = anchor * max(0.0, 1.0 - self.num_timesteps / budget)
            if done > self.updates and pull > 0.0:
                with torch.no_grad():
                    for k, p in actor_parameters(self.model.policy).items():
                        p.lerp_(self.start[k], pull)
            self.updates = done
            self._hold()
            self.logger.record("train/anchor_pull", pull)

        def _hold(self) -> None:
            learn = self.num_timesteps >= warmup
            for p in actor_parameters(self.model.policy).values():
                p.requires_grad_(learn)

        def _on_step(self) -> bool:
            return True

    return KeepStart()


def scaled_optimizer(policy: Any, critic_scale: float) -> Any:
    """An Adam over ``policy``'s parameters in two groups, the actor's and the rest (the
    critic), whose steps use ``critic_scale`` times the learning rate SB3 sets on every group
    (its ``_update_learning_rate`` writes one rate into each group before an update)."""
    import torch

    class ScaledAdam(torch.optim.Adam):
        def step(self, closure: Any = None) -> Any:  # type: ignore[override]
            rates = [g["lr"] for g in self.param_groups]
            for g in self.param_groups:
                g["lr"] = g["lr"] * g["lr_scale"]
            try:
                return super().step(closure)
            finally:
                for g, lr in zip(self.param_groups, rates, strict=True):
                    g["lr"] = lr

    actor = {id(p) for p in actor_parameters(policy).values()}
    mine = [p for p in policy.parameters() if id(p) in actor]
    rest = [p for p in policy.parameters() if id(p) not in actor]
    lr = policy.optimizer.param_groups[0]["lr"]
    kwargs = {k: v for k, v in policy.optimizer.defaults.items() if k in ("eps", "betas")}
    return ScaledAdam(
        [{"params": mine, "lr_scale": 1.0}, {"params": rest, "lr_scale": float(critic_scale)}],
        lr=lr,
        **kwargs,
    )
