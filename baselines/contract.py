"""The one policy contract: a policy for ``B`` searches at once on the batched core.

Every evaluator drives a :class:`BatchPolicy`: the batched evaluator
(:func:`baselines.evaluation.batch.run_batch`, which the benchmark, validation and the Ray backend
run), and the single env through :class:`~baselines.contract.OneSearch` (the same batched code for
its one search). A policy of one's own that thinks one search at a time is a
:class:`SearchPolicy`, which :class:`~baselines.contract.PerSearch` adapts to the contract.
:func:`as_batch` is where the two meet::

    policies = [make_policy("basic_motion") for _ in seeds]   # one per search
    team = as_batch(policies)                                 # a BatchPolicy
    team.start(view, config, seeds)
    actions = team.act(view, live)                            # (B, n, 2)

A policy that reads the robots' observations (a learned one) sets ``observe = True`` and gets
the (B, n, D) array of :func:`wisar_env.core.observe.observe_batch` as ``obs``; the scripted
ones set ``observe = False`` and never read it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from baselines.policies.team import TeamView, one_search_view
from wisar_env.config import EnvConfig
from wisar_env.core.view import TeamViewBatch

__all__ = ["BatchPolicy", "Batchable", "OneSearch", "PerSearch", "SearchPolicy", "as_batch"]


class BatchPolicy(Protocol):
    """A policy for ``B`` searches: started once per batch of episodes, then asked for every
    robot's action at every decision."""

    name: str
    #: True: :meth:`act` also gets the robots' (B, n, D) observations.
    observe: bool

    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        """Prepare for ``B`` new episodes (the env just reset; one seed per search)."""

    def act(
        self,
        view: TeamViewBatch,
        live: NDArray[np.bool_],
        obs: NDArray[np.float32] | None = None,
    ) -> NDArray[np.float32]:
        """(B, n, 2) actions, fractions of the top speed (zeros where ``live`` is False)."""


@runtime_checkable
class Batchable(Protocol):
    """A policy that has its own batched form (every shipped policy does)."""

    name: str

    def batched(self, policies: Sequence[Batchable]) -> BatchPolicy:
        """The :class:`BatchPolicy` for one search per policy in ``policies`` (this first)."""


@runtime_checkable
class SearchPolicy(Protocol):
    """A policy of one's own, one search at a time (:class:`~baselines.contract.PerSearch` runs
    one per search)."""

    name: str

    def start(self, view: TeamView, config: EnvConfig, seed: int) -> None:
        """Prepare for a new episode of this search."""

    def velocities(self, view: TeamView) -> NDArray[np.floating]:
        """(n, 2) actions for this search's robots."""


def as_batch(policies: Sequence[object]) -> BatchPolicy:
    """The :class:`BatchPolicy` of one policy per search: their own batched form
    (:class:`Batchable`), or :class:`~baselines.contract.PerSearch` over
    :class:`SearchPolicy` ones.

    Raises:
        ValueError: If ``policies`` is empty.
        TypeError: If they are not all of one of the two kinds.
    """
    if not policies:
        raise ValueError("as_batch needs one policy per search, got none")
    batchable = [p for p in policies if isinstance(p, Batchable)]
    if len(batchable) == len(policies):
        return batchable[0].batched(batchable)
    searches = [p for p in policies if isinstance(p, SearchPolicy)]
    if len(searches) == len(policies):
        return PerSearch(searches)
    raise TypeError(
        f"{type(policies[0]).__name__} is not a policy the evaluator can drive: it needs "
        "batched(policies) (a Batchable), or start(view, config, seed) and velocities(view) "
        "(a SearchPolicy), and every search's policy must be of one kind"
    )


class PerSearch:
    """The :class:`~baselines.contract.BatchPolicy` of one
    :class:`~baselines.contract.SearchPolicy` per search.

    Args:
        policies: One per search, with ``start(view, config, seed)`` and
            ``velocities(view) -> (n, 2)`` (actions as fractions of the top speed).
    """

    observe = False

    def __init__(self, policies: Sequence[SearchPolicy]) -> None:
        self.policies = list(policies)
        self.name = str(self.policies[0].name)

    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        """Prepare every search's policy for its episode."""
        for b, (pol, seed) in enumerate(zip(self.policies, seeds, strict=True)):
            pol.start(TeamView.from_batch(view, b), config, seed)

    def act(
        self, view: TeamViewBatch, live: NDArray[np.bool_], obs: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """(B, n, 2) float32 actions (zeros for the searches that have ended)."""
        out = np.zeros(view.robots_m.shape, dtype=np.float32)
        for b in np.flatnonzero(live):
            vel = self.policies[b].velocities(TeamView.from_batch(view, int(b)))
            out[b] = np.asarray(vel).astype(np.float32)
        return out


class OneSearch:
    """The evaluator's policy interface (``reset(env, seed)`` / ``act(observations, env)``)
    over a policy's batched implementation (``batched([self])``, with ``start(view, config,
    seeds)`` / ``act(view, live) -> (B, n, 2)``), run for the env's one search: one
    implementation serves the single env and the batches."""

    name: str
    _team: BatchPolicy | None = None

    def batched(self, policies: Sequence[Batchable]) -> BatchPolicy:  # pragma: no cover
        raise NotImplementedError  # each policy defines it

    def reset(self, env: Any, seed: int) -> None:
        """Start an episode of ``env`` (already reset)."""
        self._team = self.batched([self])
        self._team.start(one_search_view(env), env.unwrapped.config, [seed])

    def act(self, observations: dict[str, Any], env: Any) -> dict[str, NDArray[np.float32]]:
        """float32 actions for the live agents."""
        if self._team is None:
            raise RuntimeError("act() before reset(): call policy.reset(env, seed) first")
        vel = self._team.act(one_search_view(env), np.ones(1, dtype=bool))[0]
        agents = env.unwrapped.possible_agents
        return {a: vel[i] for i, a in enumerate(agents) if a in observations}
