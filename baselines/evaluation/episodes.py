"""The episodes of an evaluation: the seeded grid of [M11] §V-A and one episode played.

:func:`episode_grid` gives the paper's ``n_speeds x n_directions`` episodes (every policy meets
the same people, terrain, clues and ray offsets: episode ``i`` is seeded ``seed + i``);
:func:`stratified_slice` a subset spread over both axes; :func:`run_episode` plays one
episode with a policy and returns its :class:`EpisodeResult` (the JSON record).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from baselines.evaluation.metrics import SweptMass
from wisar_env.config import EnvConfig

__all__ = [
    "EpisodeResult",
    "EpisodeSpec",
    "episode_grid",
    "grid_on_terrains",
    "run_episode",
    "stratified_slice",
]


@dataclass(frozen=True, slots=True)
class EpisodeSpec:
    """One episode of the grid: its index, seed, and the person's nominal speed and heading."""

    index: int
    seed: int
    target_speed_mps: float
    target_heading_rad: float


@dataclass(frozen=True, slots=True)
class EpisodeResult:
    """What one episode produced (the JSON record)."""

    policy: str
    n_rays: int
    index: int
    seed: int
    target_speed_mps: float
    target_heading_rad: float
    found: bool
    found_at_s: float | None
    time_to_find_s: float | None
    clues_found: int
    mass_swept: float
    steps: int


def episode_grid(
    speed_pdf: Any, n_speeds: int = 10, n_directions: int = 50, seed: int = 0
) -> list[EpisodeSpec]:
    """The ``n_speeds x n_directions`` grid of [M11] §V-A.

    Speeds are the PDF's quantiles at ``(i + 1/2) / n_speeds``; directions ``2 pi j /
    n_directions``. Episode ``i * n_directions + j`` gets seed ``seed + index``.
    """
    if n_speeds < 1 or n_directions < 1:
        raise ValueError(f"n_speeds and n_directions must be >= 1, got {n_speeds}, {n_directions}")
    levels = (np.arange(n_speeds) + 0.5) / n_speeds
    speeds = speed_pdf.contour_speeds(levels)
    specs = []
    for i, v in enumerate(speeds):
        for j in range(n_directions):
            idx = i * n_directions + j
            specs.append(EpisodeSpec(idx, seed + idx, float(v), 2.0 * math.pi * j / n_directions))
    return specs


def stratified_slice(
    specs: Sequence[EpisodeSpec], n_speeds: int, n_directions: int, episodes: int | None
) -> list[EpisodeSpec]:
    """``episodes`` episodes of a speed-major grid spread over both speeds and directions.

    Episode ``k`` of the slice is grid cell (speed ``k mod n_speeds``, direction
    ``floor(k n_directions / episodes)``): every speed recurs as evenly as the count allows
    and the directions are spread evenly round the circle (50 episodes of the 10 x 50 grid
    take each direction once, each speed five times). The whole grid when ``episodes`` is
    None or at least its size. The episodes keep their grid index and seed, so a slice
    episode equals the same episode of the full run.

    Raises:
        ValueError: If ``episodes < 1``.
    """
    total = n_speeds * n_directions
    if episodes is None or episodes >= total:
        return list(specs)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes={episodes!r} is invalid: must be an integer >= 1")
    k = np.arange(episodes)
    cells = (k % n_speeds) * n_directions + (k * n_directions) // episodes
    return [specs[int(c)] for c in cells]


def grid_on_terrains(
    config: EnvConfig,
    terrains: Sequence[int],
    episodes: int | None = None,
    seed: int = 0,
    *,
    balanced: bool = False,
) -> dict[int, list[EpisodeSpec]]:
    """The 500-episode grid of ``config``'s (person's) speed PDF (or a stratified slice of
    ``episodes``) spread over ``terrains``, episode ``i`` seeded ``seed + i``.

    By default grid episode ``i`` goes on ``terrains[i mod T]`` (a learned team's test,
    :mod:`training.protocol`): with ten terrains that ties each terrain to one direction in
    five, and in a slice to a few speed deciles too. ``balanced``: slice episode ``k`` goes on
    ``terrains[(k // 10) mod T]``, ten consecutive slice episodes (one of each speed decile)
    per terrain in turn, so every terrain meets every speed (the robustness study)."""
    grid = episode_grid(config.target.person_speed_pdf, 10, 50, seed=seed)
    out: dict[int, list[EpisodeSpec]] = {t: [] for t in terrains}
    for k, spec in enumerate(stratified_slice(grid, 10, 50, episodes)):
        at = (k // 10) if balanced else spec.index
        out[terrains[at % len(terrains)]].append(spec)
    return {t: v for t, v in out.items() if v}


def run_episode(
    env: Any,
    policy: Any,
    spec: EpisodeSpec,
    *,
    record: bool = False,
    on_step: Callable[[Any], None] | None = None,
) -> tuple[EpisodeResult, Any]:
    """Play one episode; return its result (and, with ``record``, the final
    :class:`~wisar_env.world.WorldSnapshot`).

    ``on_step(env)``, if given, is called after the reset and after every step (e.g. to draw a
    frame, as ``wisar-render`` does).
    """
    options: dict[str, Any] = {
        "target_speed_mps": spec.target_speed_mps,
        "target_heading_rad": spec.target_heading_rad,
    }
    deploy = getattr(policy, "deployment", None)
    start = deploy(env.unwrapped.config, spec.seed) if deploy is not None else None
    if start is not None:
        options["robots_m"] = start
    obs, infos = env.reset(seed=spec.seed, options=options)
    policy.reset(env, spec.seed)
    raw = env.unwrapped
    world = raw.world
    mass = SweptMass(raw)
    steps = 0
    info: dict[str, Any] = next(iter(infos.values()))
    if on_step is not None:
        on_step(env)
    while env.agents:
        actions = policy.act(obs, env)
        before = world.snapshot().robots_m.copy()
        obs, _, _, _, infos = env.step(actions)
        mass.update(before, world.snapshot().robots_m)
        steps += 1
        if on_step is not None:
            on_step(env)
        if infos:
            info = next(iter(infos.values()))
    found = bool(info["found"])
    final = world.snapshot()
    t_found = float(final.found_time_s)  # the contact time, not the step's end
    head = float(final.head_start_s)
    result = EpisodeResult(
        policy=policy.name,
        n_rays=int(raw.config.prediction.n_rays),
        index=spec.index,
        seed=spec.seed,
        target_speed_mps=spec.target_speed_mps,
        target_heading_rad=spec.target_heading_rad,
        found=found,
        found_at_s=t_found if found else None,
        time_to_find_s=t_found - head if found else None,
        clues_found=int(info["clues_found"]),
        mass_swept=float(mass.total),
        steps=steps,
    )
    return result, (final if record else None)
