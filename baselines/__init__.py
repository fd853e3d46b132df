"""Scripted search policies for ``wisar_env`` and the evaluator that compares them.

Policies: ``basic_motion`` ([M11] §IV), ``nonprobabilistic`` (§V-B), ``random`` and ``sweep``
(parallel-track); ``basic_motion_no_shelters`` / ``nonprobabilistic_no_shelters`` are the
same without the shelter trips of §IV-E. ``make_policy("ppo:PATH")`` loads a trained
checkpoint (needs the ``train`` extra).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial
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
    "basic_motion_no_shelters": partial(
        BasicMotionPolicy, shelter_radius_m=0.0, name="basic_motion_no_shelters"
    ),
    "basic_motion_follow_curve": partial(
        BasicMotionPolicy, follow_curve=True, name="basic_motion_follow_curve"
    ),
    "nonprobabilistic": NonProbabilisticPolicy,
    "nonprobabilistic_no_shelters": partial(
        NonProbabilisticPolicy, shelter_radius_m=0.0, name="nonprobabilistic_no_shelters"
    ),
    "random": RandomPolicy,
    "sweep": ParallelSweepPolicy,
}


def make_policy(spec: str, *, allow_sb3_zip: bool = False) -> Policy:
    """A fresh policy from its name, or ``"ppo:PATH"`` for a trained checkpoint.

    ``ppo:PATH`` loads the safe format of :mod:`training.checkpoint` (tensors + JSON, no code
    run); a stable-baselines3 zip only with ``allow_sb3_zip`` (it is unpickled).

    Raises:
        ValueError: for an unknown name (listing the known ones) or a refused checkpoint.
        FileNotFoundError: if ``PATH`` holds no checkpoint.
        MissingExtraError: for ``ppo:`` without the ``train`` extra (one line, with the
            install command).
    """
    if not isinstance(spec, str):
        raise ValueError(f"policy {spec!r} is invalid: must be a name or 'ppo:PATH'")
    if spec.startswith("ppo:"):
        from wisar_env._optional import require_extra

        require_extra("train", "ppo: policies")
        from training.policy import PPOPolicy  # lazy: needs torch + stable-baselines3

        return PPOPolicy.load(spec[4:], allow_sb3_zip=allow_sb3_zip)
    if spec not in POLICIES:
        raise ValueError(f"unknown policy {spec!r}; choose from {sorted(POLICIES)} or 'ppo:PATH'")
    return POLICIES[spec]()
