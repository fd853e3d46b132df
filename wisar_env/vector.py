"""``vector_env``: ``B`` searches as arrays in and out, on the batched core.

::

    venv = wisar_env.vector_env(256, "paper_example", seed=0)
    obs, infos = venv.reset()                      # obs (B, n, D) float32
    obs, rewards, terminated, truncated, infos = venv.step(actions)  # actions (B, n, 2)

Search ``i``'s first episode is the episode of ``WisarEnv.reset(seed=seed + i)`` (same draws,
same rules, one core: observations and rewards equal bit for bit, see tests/test_vector.py).
A search that ends is reset at once with a fresh seed (auto-reset): the returned observation
is the new episode's first, and ``infos["final_observation"]`` / ``infos["final_info"]`` keep
the last ones of the episode that ended (valid where ``terminated | truncated``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from wisar_env.config import EnvConfig
from wisar_env.core._jit import set_threads
from wisar_env.core.observe import observe_batch, team_state_batch
from wisar_env.core.params import make_params
from wisar_env.core.state import SimState
from wisar_env.core.step import reset as core_reset
from wisar_env.core.step import step as core_step
from wisar_env.env import _HEADINGS
from wisar_env.observations import ObservationLayout
from wisar_env.rewards import robot_rewards
from wisar_env.scenarios import make_config

__all__ = ["MAX_ENVS", "TerrainMix", "VectorEnv", "vector_env"]

F32 = NDArray[np.float32]


#: Most searches of one vector env (memory grows linearly: ~0.1 MB per search).
MAX_ENVS = 100_000


def _check_seed(seed: object) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**63:
        raise ValueError(f"seed={seed!r} is invalid: must be an int in [0, 2**63) or None")
    return int(seed)


class VectorEnv:
    """``num_envs`` searches of one scenario stepped together (see the module docstring).

    Attributes:
        num_envs: ``B``.
        n_agents: Robots per search.
        config: The scenario.
        observation_space, action_space: One agent's spaces (as :class:`WisarEnv`'s).
        state: The core's :class:`~wisar_env.core.state.SimState` (read-only use).
        num_threads: Threads the core's kernels run the searches on in :meth:`reset` and
            :meth:`step` (1 by default; ``None`` at construction: every core). The results
            do not depend on it (tested); batches under 8 searches use one thread.
    """

    def __init__(
        self, num_envs: int, scenario: str | EnvConfig = "paper_example", *,
        seed: int | None = None, num_threads: int | None = 1, **overrides: Any,
    ) -> None:  # fmt: skip
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not num_envs >= 1:
            raise ValueError(f"num_envs={num_envs!r} is invalid: must be an int >= 1")
        if num_envs > MAX_ENVS:
            raise ValueError(f"num_envs={num_envs} is invalid: at most {MAX_ENVS}")
        seed = _check_seed(seed)
        self.num_threads = set_threads(num_threads)
        self.num_envs = num_envs
        self.config = make_config(scenario, **overrides)
        self.params = make_params(self.config)
        self.layout = ObservationLayout.from_config(self.config)
        self.n_agents = self.config.robots.n_robots
        self.observation_space = self.layout.observation_space()
        self._discrete = self.config.robots.action_type == "discrete"
        self.action_space: spaces.Space[Any] = (
            spaces.Discrete(9) if self._discrete else spaces.Box(-1.0, 1.0, (2,), np.float32)
        )
        self._seed = seed
        self._stride = 1  # search i's first seed is seed + stride i (TerrainMix interleaves)
        self._entropy = 0
        self._episodes = np.zeros(num_envs, dtype=np.int64)
        self.state: SimState | None = None
        self.final_state: SimState | None = None  # before the last auto-reset
        # the next episode of each search, drawn ahead in batches (see _fresh)
        self._pool: SimState | None = None
        self._ready = np.zeros(num_envs, dtype=bool)
        self.render_mode: str | None = None  # no renderer on the core

    # ------------------------------------------------------------------ seeds
    def _seed_of(self, i: int) -> int | np.random.SeedSequence:
        """Seed of search ``i``'s next episode: ``seed + i`` first, then fresh children."""
        k = int(self._episodes[i])
        self._episodes[i] += 1
        if k == 0 and self._seed is not None:
            return self._seed + self._stride * i
        return np.random.SeedSequence(self._entropy, spawn_key=(i, k))

    def reset(self, seed: int | None = None) -> tuple[F32, dict[str, NDArray[Any]]]:
        """Start every search; ``seed`` replaces the constructor's (search i: ``seed + i``).

        Returns:
            ``(obs (B, n, D), infos)`` with (B,) arrays ``found``, ``found_s`` (the contact
            time, NaN before a find), ``time_s``, ``prediction_version``, ``clues_found``
            and the (B, n) ``coverage_share`` (zero at reset): the keys, dtypes and shapes of
            :meth:`step`'s infos.
        """
        seed = _check_seed(seed)
        set_threads(self.num_threads)
        if seed is not None:
            self._seed = seed
        self._episodes[:] = 0
        self._entropy = (
            np.random.SeedSequence(self._seed).entropy  # type: ignore[assignment]
            if self._seed is not None else np.random.SeedSequence().entropy
        )  # fmt: skip
        self._pool, self._ready[:] = None, False
        self.state = core_reset(self.params, [self._seed_of(i) for i in range(self.num_envs)])
        return observe_batch(self.params, self.layout, self.state), self._infos(self.state)

    # ------------------------------------------------------------------ step
    def velocities(self, actions: NDArray[Any]) -> NDArray[np.float64]:
        """(B, n, 2) velocities, m/s, from (B, n, 2) continuous or (B, n) discrete actions."""
        b, n = self.num_envs, self.n_agents
        arr = np.asarray(actions)
        speed = self.config.robots.robot_speed_mps
        if self._discrete:
            if arr.shape != (b, n) or arr.dtype.kind not in "iu":
                raise ValueError(f"actions must be ({b}, {n}) integers in [0, 8], got {arr.shape}")
            if arr.min() < 0 or arr.max() > 8:
                raise ValueError("actions must be integers in [0, 8]")
            return _HEADINGS[arr] * speed  # type: ignore[no-any-return]
        if arr.shape != (b, n, 2) or arr.dtype.kind not in "iuf":
            raise ValueError(f"actions must be a ({b}, {n}, 2) real array, got {arr.shape}")
        arr = arr.astype(np.float64, copy=False)
        if not np.isfinite(arr).all():
            bad = np.argwhere(~np.isfinite(arr).all(axis=-1))[0]
            raise ValueError(f"action of search {bad[0]} robot_{bad[1]} is invalid: non-finite")
        norm = np.hypot(arr[..., 0], arr[..., 1])
        return arr * (speed / np.maximum(norm, 1.0))[..., None]  # type: ignore[no-any-return]

    def step(
        self, actions: NDArray[Any]
    ) -> tuple[F32, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Advance every search one decision interval; ended searches restart at once.

        Returns:
            ``(obs (B, n, D), rewards (B, n), terminated (B,), truncated (B,), infos)``;
            ``infos`` has the (B,) arrays of :meth:`reset`, ``coverage_share`` (B, n) (each
            robot's part of the newly swept mass, see :func:`~wisar_env.rewards.robot_rewards`)
            and, where a search ended,
            ``final_observation`` (B, n, D) and ``final_info`` (dict of (B,) arrays).
        """
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        set_threads(self.num_threads)
        vel = self.velocities(actions)
        state, ev = core_step(self.params, self.state, vel)
        rewards = robot_rewards(ev, self.config.reward, self.n_agents)
        obs = observe_batch(self.params, self.layout, state)
        infos: dict[str, Any] = self._infos(state)
        infos["coverage_share"][:] = ev.coverage_shares
        done = ev.terminated | ev.truncated
        if done.any():
            idx = np.flatnonzero(done)
            infos["final_observation"] = obs.copy()
            infos["final_info"] = {
                k: v.copy() for k, v in infos.items() if k != "final_observation"
            }
            fresh = self._fresh(idx)
            self.final_state = state
            state = state.put(idx, fresh)
            obs[idx] = observe_batch(self.params, self.layout, fresh)
            for k, v in self._infos(fresh).items():
                infos[k][idx] = v
        self.state = state
        return obs, rewards, ev.terminated.copy(), ev.truncated.copy(), infos

    def _fresh(self, idx: NDArray[np.intp]) -> SimState:
        """The first states of the next episodes of the searches ``idx``.

        A reset simulates the head start, ~60 sub-intervals of the person's motion, whose cost
        is mostly per array call: one search alone costs about as much as a hundred together.
        So the next episodes are drawn ahead, for every search whose next one is not drawn
        yet, in one batch (the same seeds in the same order, and a search's reset does not
        depend on its batch: the episodes are those of one reset at a time, bit for bit).
        The pool holds one state per search (memory x2).
        """
        need = np.flatnonzero(~self._ready)
        if need.size and not self._ready[idx].all():
            drawn = core_reset(self.params, [self._seed_of(int(i)) for i in need])
            full = need.size == self.num_envs or self._pool is None
            self._pool = drawn if full else self._pool.put(need, drawn)  # type: ignore[union-attr]
            self._ready[need] = True
        assert self._pool is not None
        self._ready[idx] = False
        return self._pool.take(idx)

    def team_states(self, final: bool = False) -> F32:
        """(B, S) every search's team state (``WisarEnv.state()``; ``final``: as it was before
        the last step's auto-resets, valid for the searches that ended then)."""
        state = self.final_state if final else self.state
        if state is None:
            raise RuntimeError("team_states() called before reset() / an auto-reset")
        return team_state_batch(self.params, self.layout, state)

    @staticmethod
    def _infos(state: SimState) -> dict[str, NDArray[Any]]:
        return {
            "found": state.found.copy(),
            "found_s": state.found_s.copy(),
            "time_s": state.t_s.copy(),
            "prediction_version": state.version.copy(),
            "clues_found": state.clue_found.sum(axis=1),
            "coverage_share": np.zeros(state.robots_m.shape[:2]),
        }


class TerrainMix:
    """``num_envs`` searches spread over several terrains: search ``i`` runs on
    ``terrain_seeds[i % G]`` (``G`` terrains, one :class:`VectorEnv` each), with the same
    arrays in and out as :class:`VectorEnv` and search ``i``'s first episode seeded
    ``seed + i`` as there. Each group is stepped as one batch on its terrain (the core steps
    one terrain per batch), so a mix of ``G`` terrains costs ``G`` batch calls per step.

    Attributes:
        num_envs, n_agents, config, observation_space, action_space: As :class:`VectorEnv`
            (``config`` is the first terrain's).
        groups: One vector env per terrain; ``index[g]`` its searches' positions.
        terrain_seeds: Terrain of each group.
    """

    def __init__(
        self, num_envs: int, scenario: str | EnvConfig = "paper_example", *,
        terrain_seeds: Sequence[int], seed: int | None = None, **overrides: Any,
    ) -> None:  # fmt: skip
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or not num_envs >= 1:
            raise ValueError(f"num_envs={num_envs!r} is invalid: must be an int >= 1")
        seeds = list(terrain_seeds)
        if not 1 <= len(seeds) <= num_envs:
            raise ValueError(
                f"terrain_seeds has {len(seeds)} seeds: give 1 to num_envs={num_envs} of them"
            )
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"terrain_seeds={seeds} is invalid: the seeds must differ")
        self.num_envs = num_envs
        self.terrain_seeds = seeds
        g = len(seeds)
        self._seed = _check_seed(seed)
        self.index = [np.arange(k, num_envs, g) for k in range(g)]
        self.groups = [
            VectorEnv(int(idx.size), scenario, seed=None if self._seed is None else self._seed + k,
                      **{**overrides, "terrain_seed": int(ts)})
            for k, (idx, ts) in enumerate(zip(self.index, seeds, strict=True))
        ]  # fmt: skip
        for v in self.groups:
            v._stride = g
        first = self.groups[0]
        self.config = first.config
        self.layout = first.layout
        self.n_agents = first.n_agents
        self.observation_space = first.observation_space
        self.action_space = first.action_space
        self.render_mode: str | None = None

    def reset(self, seed: int | None = None) -> tuple[F32, dict[str, NDArray[Any]]]:
        """Start every search (search ``i``: ``seed + i``); as :meth:`VectorEnv.reset`."""
        seed = _check_seed(seed)
        if seed is not None:
            self._seed = seed
        parts = [v.reset(None if self._seed is None else self._seed + k)
                 for k, v in enumerate(self.groups)]  # fmt: skip
        return self._merge([p[0] for p in parts]), self._merge_infos([p[1] for p in parts])

    def step(
        self, actions: NDArray[Any]
    ) -> tuple[F32, NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], dict[str, Any]]:
        """Step every group with its searches' actions; as :meth:`VectorEnv.step`."""
        arr = np.asarray(actions)
        if arr.shape[:1] != (self.num_envs,):
            raise ValueError(f"actions must have {self.num_envs} rows (one per search)")
        parts = [v.step(arr[idx]) for v, idx in zip(self.groups, self.index, strict=True)]
        out = tuple(self._merge([p[j] for p in parts]) for j in range(4))  # type: ignore[misc]
        return (*out, self._merge_infos([p[4] for p in parts]))  # type: ignore[return-value]

    def team_states(self, final: bool = False) -> F32:
        """(B, S) every search's team state, as :meth:`VectorEnv.team_states`."""
        parts = [v.team_states(final) if (not final or v.final_state is not None)
                 else np.zeros((v.num_envs, v.layout.state_size), dtype=np.float32)
                 for v in self.groups]  # fmt: skip
        return self._merge(parts)

    def _merge(self, parts: Sequence[NDArray[Any]]) -> NDArray[Any]:
        out = np.empty((self.num_envs, *parts[0].shape[1:]), dtype=parts[0].dtype)
        for idx, p in zip(self.index, parts, strict=True):
            out[idx] = p
        return out

    def _merge_infos(self, parts: Sequence[dict[str, Any]]) -> dict[str, Any]:
        keys = [k for k in parts[0] if k not in ("final_observation", "final_info")]
        out: dict[str, Any] = {k: self._merge([p[k] for p in parts]) for k in keys}
        if any("final_observation" in p for p in parts):  # fill the groups with no ended search
            shape = (self.num_envs, self.n_agents, self.observation_space.shape[0])
            fin_obs = np.zeros(shape, dtype=np.float32)
            fin = {k: np.zeros_like(out[k]) for k in keys}
            for idx, p in zip(self.index, parts, strict=True):
                if "final_observation" in p:
                    fin_obs[idx] = p["final_observation"]
                    for k in keys:
                        fin[k][idx] = p["final_info"][k]
            out["final_observation"], out["final_info"] = fin_obs, fin
        return out


def vector_env(
    num_envs: int, scenario: str | EnvConfig = "paper_example", *, seed: int | None = None,
    terrain_seeds: Sequence[int] | None = None, **overrides: Any,
) -> VectorEnv | TerrainMix:  # fmt: skip
    """``num_envs`` searches on the batched core (see :class:`VectorEnv`); with
    ``terrain_seeds``, spread over those procedural terrains (:class:`TerrainMix`)."""
    if terrain_seeds is not None:
        return TerrainMix(num_envs, scenario, terrain_seeds=terrain_seeds, seed=seed, **overrides)
    return VectorEnv(num_envs, scenario, seed=seed, **overrides)
