"""What an evaluation runs, as typed values: the env of a run (:class:`RunEnv`), one episode of
one policy on it (:class:`Task`), and what names a finished episode in ``episodes.jsonl`` and on
``--resume`` (:class:`TaskKey`).

A task is built once, in the process that plans the grid
(:func:`baselines.evaluation.runner.evaluate`),
and travels as it is to the workers (local processes or Ray tasks), which cache their env and
core parameters by its :class:`RunEnv`, and back to the records, whose key it gives.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import wisar_env
from baselines.evaluation.episodes import EpisodeResult, EpisodeSpec
from wisar_env.config import EnvConfig

__all__ = ["RunEnv", "Task", "TaskKey"]


def _hashable(value: Any) -> Any:
    """``value`` with its lists and dicts as tuples (JSON values of ``--set`` may be either)."""
    if isinstance(value, (list, tuple)):
        return tuple(_hashable(v) for v in value)
    if isinstance(value, dict):
        return tuple(sorted((str(k), _hashable(v)) for k, v in value.items()))
    try:
        hash(value)
    except TypeError:
        return type(value).__name__  # equal values share a type: a coarse, valid hash
    return value


@dataclass(frozen=True, slots=True)
class RunEnv:
    """The env of a run: a scenario, its config overrides, and a ray sweep's ray count.

    Attributes:
        scenario: A key of ``wisar_env.SCENARIOS``.
        overrides: ``(field name, value)`` pairs in the order given (values as parsed: the
            JSON of ``--set``, the env saved with a checkpoint).
        n_rays: The ray count of a ``--rays`` sweep, set over ``overrides`` (None: the ray
            count of the overrides, else of the scenario).
    """

    scenario: str = "paper_example"
    overrides: tuple[tuple[str, Any], ...] = ()
    n_rays: int | None = None

    @classmethod
    def of(
        cls, scenario: str, overrides: Mapping[str, Any] | None = None, n_rays: int | None = None
    ) -> RunEnv:
        """A run env from overrides by field name (their order kept)."""
        return cls(scenario, tuple((overrides or {}).items()), n_rays)

    def __hash__(self) -> int:
        return hash((self.scenario, _hashable(self.overrides), self.n_rays))

    def with_rays(self, n_rays: int | None) -> RunEnv:
        """The same env with a sweep's ray count (None: none)."""
        return RunEnv(self.scenario, self.overrides, None if n_rays is None else int(n_rays))

    def config_overrides(self) -> dict[str, Any]:
        """The overrides as ``make_config`` keywords: the sweep's ``n_rays`` over the given."""
        out = dict(self.overrides)
        if self.n_rays is not None:
            out["n_rays"] = self.n_rays
        return out

    @property
    def ray_count(self) -> int | None:
        """The ray count an episode's key names: the sweep's, else that of the overrides (None:
        the scenario's own)."""
        n = self.config_overrides().get("n_rays")
        return None if n is None else int(n)

    def config(self) -> EnvConfig:
        """The env's config.

        Raises:
            ValueError: On an unknown scenario or override, or an invalid value.
        """
        return wisar_env.make_config(self.scenario, **self.config_overrides())

    def parallel_env(self) -> Any:
        """A fresh ``wisar_env`` parallel env (:func:`wisar_env.parallel_env`)."""
        return wisar_env.parallel_env(scenario=self.scenario, **self.config_overrides())


class TaskKey(NamedTuple):
    """What names a finished episode: in ``episodes.jsonl`` (``"task"``: the policy and ray
    count, beside the record's own index and seed) and in ``evaluate(done=...)``."""

    policy: str
    n_rays: int | None
    episode_index: int
    seed: int

    @classmethod
    def of_record(cls, tag: list[Any], result: EpisodeResult) -> TaskKey:
        """The key of a streamed record: its ``"task"`` tag and its result."""
        return cls(str(tag[0]), tag[1], result.index, result.seed)

    def tag(self) -> list[Any]:
        """The record's ``"task"`` field: ``[policy, n_rays]``."""
        return [self.policy, self.n_rays]


@dataclass(frozen=True, slots=True)
class Task:
    """One episode of one policy on one env.

    Attributes:
        policy: The policy spec (a name of ``baselines.POLICIES`` or ``PREFIX:PATH``).
        env: The env it runs on.
        episode: The episode of the grid (index, seed, the person's speed and heading).
    """

    policy: str
    env: RunEnv
    episode: EpisodeSpec

    @property
    def key(self) -> TaskKey:
        """What names this task's result in the stream and on resume."""
        return TaskKey(self.policy, self.env.ray_count, self.episode.index, self.episode.seed)
