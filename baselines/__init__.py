"""Scripted search policies for ``wisar_env`` and the evaluator that compares them.

Policies: ``basic_motion`` ([M11] §IV), ``nonprobabilistic`` (§V-B), ``random`` and ``sweep``
(parallel-track); ``basic_motion_no_shelters`` / ``nonprobabilistic_no_shelters`` are the
same without the shelter trips of §IV-E. ``make_policy("PREFIX:PATH")`` loads a policy from a
file through the :class:`PolicySource` an installed package registers under ``PREFIX`` in the
``wisar_env.policies`` entry-point group: ``training`` registers ``ppo`` (a trained
checkpoint; needs the ``train`` extra), so this package never imports it.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, partial
from importlib.metadata import entry_points
from typing import Any, Protocol

from wisar_env._moved import install as _install_moves

# the old paths (0.1) of the modules now in policies/, evaluation/ and studies/, kept for one
# release with a warning
_install_moves({
    **{f"baselines.{m}": f"baselines.policies.{m}" for m in (
        "basic_motion", "basic_motion_batch", "motion_kernels", "nonprobabilistic", "detours",
        "reference")},
    "baselines.common": "baselines.policies.team",
    **{f"baselines.{m}": f"baselines.evaluation.{m}" for m in (
        "batch", "benchmark", "episodes", "metrics", "outputs", "plots", "ray_backend",
        "render", "report", "runner", "stats", "summarise", "tasks", "worker")},
    "baselines.robustness": "baselines.studies.robustness",
    "baselines.cases": "baselines.studies.cases",
})  # fmt: skip

from baselines.evaluation.tasks import RunEnv  # noqa: E402
from baselines.policies.basic_motion import BasicMotionPolicy  # noqa: E402
from baselines.policies.nonprobabilistic import NonProbabilisticPolicy  # noqa: E402
from baselines.policies.reference import ParallelSweepPolicy, RandomPolicy  # noqa: E402
from baselines.policies.team import Policy, TeamView  # noqa: E402

__all__ = [
    "POLICIES",
    "POLICY_SOURCES_GROUP",
    "BasicMotionPolicy",
    "NonProbabilisticPolicy",
    "ParallelSweepPolicy",
    "Policy",
    "PolicySource",
    "RandomPolicy",
    "TeamView",
    "make_policy",
    "policy_kind",
    "policy_source",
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


#: The entry-point group of the policy sources: an entry ``PREFIX = "module:object"`` makes
#: ``PREFIX:PATH`` a policy spec (``training`` registers ``ppo``, pyproject.toml).
POLICY_SOURCES_GROUP = "wisar_env.policies"


class PolicySource(Protocol):
    """Policies loaded from a path: what an entry of :data:`POLICY_SOURCES_GROUP` names (an
    object or a class with these two methods, e.g. :class:`training.policy.PPOPolicy`)."""

    def load(self, path: str, *, allow_sb3_zip: bool = False) -> Policy:
        """The policy saved at ``path`` (``allow_sb3_zip``: the user lets pickled files load).

        Raises:
            FileNotFoundError: If there is nothing at ``path``.
            ValueError: If the file is invalid or refused.
            MissingExtraError: If the source needs an extra that is not installed.
        """
        ...

    def saved_env(self, path: str) -> RunEnv | None:
        """The env saved with the policy at ``path`` (None: none), read without loading it
        (the evaluator runs on it unless the user says otherwise)."""
        ...


def policy_kind(spec: str) -> str:
    """What a policy spec names, for the tables: ``"scripted"`` for a name of
    :data:`POLICIES`, else its source's ``kind(path)`` (e.g. ``"learned, residual over
    basic_motion"``; optional, read without loading the policy), ``"learned"`` where the
    source has none or the file cannot be read."""
    loaded = policy_source(spec)
    if loaded is None:
        return "scripted" if spec in POLICIES else "unknown"
    source, path = loaded
    kind = getattr(source, "kind", None)
    try:
        return "learned" if kind is None else str(kind(path))
    except (OSError, ValueError):
        return "learned"


@cache
def _sources() -> dict[str, Any]:
    """The installed entries of :data:`POLICY_SOURCES_GROUP`, by prefix (not loaded)."""
    return {ep.name: ep for ep in entry_points(group=POLICY_SOURCES_GROUP)}


@cache
def _load_source(prefix: str) -> PolicySource:
    source: PolicySource = _sources()[prefix].load()
    return source


def policy_source(spec: str) -> tuple[PolicySource, str] | None:
    """``(source, path)`` of a ``PREFIX:PATH`` spec whose prefix is registered, else None."""
    prefix, sep, path = spec.partition(":")
    if not sep or prefix not in _sources():
        return None
    return _load_source(prefix), path


def _unknown(spec: str) -> ValueError:
    forms = "".join(f" or '{p}:PATH'" for p in sorted(_sources()))
    prefix, sep, _ = spec.partition(":")
    hint = (
        f" (no package registers the policy source {prefix!r}: entry-point group "
        f"{POLICY_SOURCES_GROUP!r}; a checkout's editable install picks up a new entry point "
        "with pip install -e . again)"
        if sep
        else ""
    )
    return ValueError(f"unknown policy {spec!r}; choose from {sorted(POLICIES)}{forms}{hint}")


def make_policy(spec: str, *, allow_sb3_zip: bool = False) -> Policy:
    """A fresh policy from its name, or ``"PREFIX:PATH"`` loaded by a :class:`PolicySource`.

    ``ppo:PATH`` (registered by ``training``) loads the safe format of
    :mod:`training.checkpoint` (tensors + JSON, no code run); a stable-baselines3 zip only
    with ``allow_sb3_zip`` (it is unpickled).

    Raises:
        ValueError: for an unknown name (listing the known ones) or a refused checkpoint.
        FileNotFoundError: if ``PATH`` holds no checkpoint.
        MissingExtraError: for ``ppo:`` without the ``train`` extra (one line, with the
            install command).
    """
    if not isinstance(spec, str):
        raise ValueError(f"policy {spec!r} is invalid: must be a name or 'PREFIX:PATH'")
    loaded = policy_source(spec)
    if loaded is not None:
        source, path = loaded
        return source.load(path, allow_sb3_zip=allow_sb3_zip)
    if spec not in POLICIES:
        raise _unknown(spec)
    return POLICIES[spec]()
