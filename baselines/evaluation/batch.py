"""Many evaluation episodes at once on the batched core (``wisar-eval``'s default for the
scripted policies).

:func:`run_batch` plays ``B`` episodes of one scenario together on a
:class:`wisar_env.vector.BatchShell`: one step per decision for all of them, the policies
reading only :func:`wisar_env.core.view.team_view`. Episode by episode the results equal
:func:`baselines.evaluation.episodes.run_episode` in its own single env (tested).

The policy is a :class:`~baselines.contract.BatchPolicy` (``start(view, config, seeds)``,
``act(view, live, obs) -> (B, n, 2)``; one with ``observe = True``, a learned policy,
:class:`training.policy.BatchPPOPolicy`, reads ``obs``, the robots' (B, n, D) observations),
made from one policy per search by :func:`~baselines.contract.as_batch`.
Basic motion, non-probabilistic, sweep and random are written for arrays only
(:class:`~baselines.policies.basic_motion_batch.BatchBasicMotion`,
:class:`~baselines.policies.reference.BatchSweepPolicy`,
:class:`~baselines.policies.reference.BatchRandomPolicy`,
given by the policy's ``batched(policies)``; in a single env the same code runs for one
search, :class:`~baselines.contract.OneSearch`). A policy of one's own with
``start(view, config, seed)`` / ``velocities(view)`` runs through :class:`PerSearch`, one
instance per search fed that search's :class:`~baselines.policies.team.TeamView`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from baselines.contract import BatchPolicy, PerSearch, as_batch
from baselines.evaluation.metrics import SweptMass
from wisar_env.config import EnvConfig
from wisar_env.core.actions import continuous_velocities
from wisar_env.core.params import CoreParams, make_params
from wisar_env.core.view import team_view
from wisar_env.vector import BatchShell

if TYPE_CHECKING:
    from baselines.evaluation.episodes import EpisodeResult, EpisodeSpec

__all__ = ["PerSearch", "run_batch", "scoring_config"]

F64 = NDArray[np.float64]


def _nan(x: float | None) -> float:
    return np.nan if x is None else float(x)


def scoring_config(config: EnvConfig) -> EnvConfig:
    """``config`` as the evaluator plays it: the coverage reward off. The evaluator reads no
    reward and the reward changes no dynamics, so the records are the same; a checkpoint
    trained with ``w_coverage`` would otherwise sweep its coverage grid every step (at 30 m
    cells on the 26 km ``arizona`` map, 95 % of a step)."""
    return config.replace(w_coverage=0.0) if config.reward.w_coverage != 0.0 else config


def run_batch(
    config: EnvConfig, make_policy: Callable[[], object], specs: Sequence[EpisodeSpec], *,
    params: CoreParams | None = None,
) -> list[EpisodeResult]:  # fmt: skip
    """Play the episodes ``specs`` (:class:`~baselines.evaluation.episodes.EpisodeSpec`) together.

    Args:
        config: The scenario (continuous actions).
        make_policy: Builds one scalar policy (called once per episode).
        specs: The episodes (seed, person speed and heading).
        params: The core's parameters of ``config`` when already built (reused across
            batches; :func:`scoring_config`'s); None builds them.

    Returns:
        One :class:`~baselines.evaluation.episodes.EpisodeResult` per spec, in order.
    """
    if params is None or (params.coverage is not None):
        params = make_params(scoring_config(config))
    config = params.config
    scalar = [make_policy() for _ in specs]
    policy = as_batch(scalar)
    seeds = [int(s.seed) for s in specs]
    observe = bool(policy.observe)
    shell = BatchShell(config, params)
    first = shell.reset(
        seeds, robots_m=_deployments(config, scalar, seeds),
        # every episode in a terrain_seeds stack's slot 0, as WisarEnv (the same results at
        # any --batch); a pool's episodes draw their own terrains
        terrain=np.zeros(len(specs), dtype=np.int64) if params.by_slot else None,
        target_speed_mps=np.array([_nan(s.target_speed_mps) for s in specs]),
        target_heading_rad=np.array([_nan(s.target_heading_rad) for s in specs]),
        observe=observe,
    )  # fmt: skip
    steps, masses = _play(shell, policy, seeds, first.observations)
    state = shell.state
    assert state is not None
    return [_result(config, policy.name, spec, state, i, masses[i].total, int(steps[i]))
            for i, spec in enumerate(specs)]  # fmt: skip


def _deployments(config: EnvConfig, policies: Sequence[object], seeds: Sequence[int]) -> F64 | None:
    """(B, n, 2) the policies' own start positions, or None where they leave it to the env."""
    starts = [getattr(p, "deployment", lambda c, s: None)(config, s)
              for p, s in zip(policies, seeds, strict=True)]  # fmt: skip
    if any(s is None for s in starts) and not all(s is None for s in starts):
        raise ValueError("the policies must all deploy, or all leave it to the env")
    return None if starts[0] is None else np.stack([np.asarray(s) for s in starts])


def _play(
    shell: BatchShell, policy: BatchPolicy, seeds: Sequence[int], obs: NDArray[np.float32] | None
) -> tuple[NDArray[np.int64], list[SweptMass]]:
    """Step every episode of ``shell`` (just reset) to its end with ``policy``.

    Returns:
        The steps each episode took and its swept mass.
    """
    params, config = shell.params, shell.config
    state = shell.state
    assert state is not None
    view = team_view(params, state)
    policy.start(view, config, seeds)
    holder = [view]
    masses = [
        SweptMass(
            version=lambda i=i: int(holder[0].prediction_version[i]),
            curves=lambda i=i: holder[0].curves(i),
            config=config,
            heightmap=params.heightmap,
        )
        for i in range(len(seeds))
    ]
    steps = np.zeros(len(seeds), dtype=np.int64)
    end = config.search_end_s - 1e-9
    speed = params.config.robots.robot_speed_mps
    live = ~state.found & (state.t_s < end)
    while live.any():
        act = policy.act(view, live, obs)
        before = state.robots_m
        out = shell.step(continuous_velocities(act, speed), observe=obs is not None)
        state, obs = shell.state, out.observations
        assert state is not None
        view = holder[0] = team_view(params, state)
        for j in map(int, np.flatnonzero(out.events.stepped)):
            masses[j].update(before[j], state.robots_m[j])
        steps = steps + out.events.stepped
        live = ~state.found & (state.t_s < end)
    return steps, masses


def _result(
    config: EnvConfig, name: str, spec: EpisodeSpec, state: Any, i: int, mass: float, steps: int
) -> EpisodeResult:
    """Episode ``i``'s :class:`~baselines.evaluation.episodes.EpisodeResult` from the final
    state."""
    from baselines.evaluation.episodes import EpisodeResult

    found = bool(state.found[i])
    t_found = float(state.found_s[i])
    head = float(config.target.head_start_s)
    return EpisodeResult(
        policy=name, n_rays=int(config.prediction.n_rays), index=spec.index, seed=spec.seed,
        target_speed_mps=spec.target_speed_mps, target_heading_rad=spec.target_heading_rad,
        found=found, found_at_s=t_found if found else None,
        time_to_find_s=t_found - head if found else None,
        clues_found=int(state.clue_found[i].sum()), mass_swept=float(mass), steps=steps,
    )  # fmt: skip
