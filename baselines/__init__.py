"""Scripted search policies for ``wisar_env`` and the evaluator that compares them.

Policies: ``basic_motion`` ([M11] §IV), ``nonprobabilistic`` (§V-B), ``random`` and ``sweep``
(parallel-track). ``make_policy("ppo:PATH")`` loads a trained checkpoint (needs the ``train``
extra).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from baselines.basic_motion import BasicMotionPolicy
from baselines.common import Policy, TeamView
from baselines.nonprobabilistic import NonProbabilisticPolicy
from baselines.reference import ParallelSweepPolicy, RandomPolicy

__all__ = [
    "POLICIES",
    "BasicMotionPolicy",
    "NonProbabilisticPolicy",
    "ParallelSweepPolicy",
    "Policy",
    "RandomPolicy",
    "TeamView",
    "make_policy",
]

POLICIES: dict[str, Callable[[], Any]] = {
    "basic_motion": BasicMotionPolicy,
    "nonprobabilistic": NonProbabilisticPolicy,
    "random": RandomPolicy,
    "sweep": ParallelSweepPolicy,
}


def make_policy(spec: str) -> Policy:
    """A fresh policy from its name, or ``"ppo:PATH"`` for a trained checkpoint.

    Raises:
        ValueError: for an unknown name, listing the known ones.
        MissingExtraError: for ``ppo:`` without the ``train`` extra (one line, with the
            install command).
    """
    if spec.startswith("ppo:"):
        from wisar_env._optional import require_extra

        require_extra("train", "ppo: policies")
        from training.policy import PPOPolicy  # lazy: needs torch + stable-baselines3

        return PPOPolicy.load(spec[4:])
    if spec not in POLICIES:
        raise ValueError(f"unknown policy {spec!r}; choose from {sorted(POLICIES)} or 'ppo:PATH'")
    return POLICIES[spec]()
