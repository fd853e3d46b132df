"""The batch shell and ``vector_env``: ``B`` searches as arrays in and out, on the batched core.

:class:`BatchShell` is the only code that drives the core (:func:`wisar_env.core.step.reset`,
:func:`~wisar_env.core.step.reset_recorded`, :func:`~wisar_env.core.step.step`). It holds a
scenario's config, core parameters, observation layout and the current
:class:`~wisar_env.core.state.SimState` of ``B`` searches; :meth:`BatchShell.reset` starts
them (from seeds or a single env's streams, with per-search options) and
:meth:`BatchShell.step` advances them by velocities (:mod:`wisar_env.core.actions` turns
actions into velocities), returning the observations, rewards, flags and infos, assembled
here once, with the core's events. It never restarts a search by itself. Every shell sits on
it:

* :class:`VectorEnv` (:func:`vector_env`, and through it ``training.core_vec_env``): actions
  checked and converted, auto-reset with seeds ``seed + i`` then child seeds, the next
  episodes drawn ahead;
* :class:`~wisar_env.env.WisarEnv`: the shell at ``B = 1``, through
  :class:`~wisar_env.world.World` (which adds the trails and the renderer's snapshot), plus
  the dict translation, the checks naming the agent and rendering;
* :func:`baselines.evaluation.batch.run_batch` (``wisar-eval``'s batches of scripted or learned
  policies).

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
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode
from numpy.typing import NDArray

from wisar_env._jit import set_threads
from wisar_env.config import EnvConfig
from wisar_env.core.actions import continuous_velocities, discrete_velocities
from wisar_env.core.observe import ObservationLayout, observe_batch, team_state_batch
from wisar_env.core.params import CoreParams, make_params
from wisar_env.core.person import PersonMove
from wisar_env.core.state import SimState
from wisar_env.core.step import StepEvents, reset_recorded
from wisar_env.core.step import reset as core_reset
from wisar_env.core.step import step as core_step
from wisar_env.rewards import robot_rewards
from wisar_env.scenarios import make_config
from wisar_env.seeding import Streams
from wisar_env.terrain import HeightMap

__all__ = ["MAX_ENVS", "BatchShell", "ShellReset", "ShellStep", "VectorEnv", "vector_env"]

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]
B8 = NDArray[np.bool_]
#: One search's seed: an int (the episode of ``WisarEnv.reset(seed=s)``), a ``SeedSequence``,
#: or a single env's :class:`~wisar_env.seeding.Streams` (their next draws).
Seed = int | np.random.SeedSequence | Streams


#: Most searches of one vector env (memory grows linearly: on ``paper_example`` about 62 KB a
#: search held, 120 KB at the peak of a step, measured at B = 4096; docs/benchmarks.md).
MAX_ENVS = 100_000
#: A batch's peak memory per search, in units of (one search's state + its observations):
#: the state, the next episode drawn ahead, the observations and a step's temporaries
#: (measured: 120 KB peak against 11 KB + 29.5 KB on paper_example).
_PEAK_FACTOR = 3.0


def _available_bytes() -> int | None:
    """Memory the OS says is available (Linux ``MemAvailable``), or None where unknown."""
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
    return None


def _check_memory(num_envs: int, shell: BatchShell) -> None:
    """Refuse, before allocating, a batch whose estimated peak exceeds the available memory."""
    layout = shell.layout
    per = _PEAK_FACTOR * (shell.draw([0])[0].nbytes + 4 * layout.n_robots * layout.size)
    need, have = per * num_envs, _available_bytes()
    if have is not None and need > have:
        raise ValueError(
            f"num_envs={num_envs} is invalid here: it needs about {need / 2**30:.1f} GiB "
            f"({per / 1024:.0f} KB a search: state, the next episodes, observations), more "
            f"than the {have / 2**30:.1f} GiB available; use at most {int(have // per)}"
        )


def _check_seed(seed: object) -> int | None:
    if seed is None:
        return None
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not 0 <= seed < 2**63:
        raise ValueError(f"seed={seed!r} is invalid: must be an int in [0, 2**63) or None")
    return int(seed)


@dataclass(frozen=True, slots=True, eq=False)
class ShellReset:
    """What :meth:`BatchShell.reset` returns.

    Attributes:
        observations: (B, n, D) float32 first observations (None when not asked for).
        infos: The (B,) arrays ``found``, ``found_s`` (the contact time, NaN before a find),
            ``time_s``, ``prediction_version``, ``clues_found`` and the (B, n)
            ``coverage_share`` (zero at reset): the keys, dtypes and shapes of a step's.
        path: The person's path over the head start (with ``record``; for a trail), else None.
    """

    observations: F32 | None
    infos: dict[str, NDArray[Any]]
    path: PersonMove | None


@dataclass(frozen=True, slots=True, eq=False)
class ShellStep:
    """What :meth:`BatchShell.step` returns.

    Attributes:
        observations: (B, n, D) float32 observations (None when not asked for).
        rewards: (B, n) each robot's reward (:func:`~wisar_env.rewards.robot_rewards`).
        terminated: (B,) the target has been found.
        truncated: (B,) time is up without a find.
        infos: The arrays of :class:`ShellReset`'s, ``coverage_share`` (B, n) each robot's
            part of the newly swept mass this step.
        events: The core's :class:`~wisar_env.core.step.StepEvents` of the step.
    """

    observations: F32 | None
    rewards: F64
    terminated: B8
    truncated: B8
    infos: dict[str, NDArray[Any]]
    events: StepEvents


class BatchShell:
    """``B`` searches of one scenario on the core, reset and stepped as arrays (no auto-reset).

    ``B`` is set by each :meth:`reset` (one seed per search).

    Args:
        config: The scenario.
        params: Its core parameters when already built (shared between shells); None builds
            them on first use, or at every reset when the scenario draws its terrain per
            episode (``terrain_seed=None``, one search reset from its streams: ``WisarEnv``).

    Attributes:
        config: The scenario.
        layout: The observation layout.
        n_agents: Robots per search.
        state: The core's state of the searches (None before the first reset). Each reset,
            step or placement replaces it (a state is never changed in place).
    """

    def __init__(self, config: EnvConfig, params: CoreParams | None = None) -> None:
        tc = config.terrain
        self.config = config
        self.layout = ObservationLayout.from_config(config)
        self.n_agents = config.robots.n_robots
        self.state: SimState | None = None
        self._params = params
        self._per_episode = params is None and (
            tc.heightmap is None and tc.relief_m != 0.0 and tc.terrain_seed is None
        )

    @property
    def params(self) -> CoreParams:
        """The core's parameters (built on first use; per episode for a drawn terrain)."""
        if self._params is None:
            if self._per_episode:
                raise RuntimeError("reset() first: the terrain is drawn per episode")
            self._params = make_params(self.config)
        return self._params

    # ------------------------------------------------------------------ reset
    def draw(
        self, seeds: Sequence[Seed], *, target_speed_mps: F64 | None = None,
        target_heading_rad: F64 | None = None, robots_m: F64 | None = None,
        terrain: NDArray[np.int64] | None = None, record: bool = False,
    ) -> tuple[SimState, PersonMove | None]:  # fmt: skip
        """The first states of new episodes (the core's reset; the shell's state is left as
        it is). Arguments as :meth:`reset`; returns ``(state, path)``."""
        if self._per_episode:
            self._params = make_params(self.config, self._episode_terrain(seeds))
        kw: dict[str, Any] = {"target_speed_mps": target_speed_mps,
                              "target_heading_rad": target_heading_rad, "robots_m": robots_m,
                              "terrain": terrain}  # fmt: skip
        if record:
            return reset_recorded(self.params, seeds, **kw)
        return core_reset(self.params, seeds, **kw), None

    def _episode_terrain(self, seeds: Sequence[Seed]) -> HeightMap:
        """The episode's terrain drawn from its terrain stream (``terrain_seed=None``)."""
        if len(seeds) != 1 or not isinstance(seeds[0], Streams):
            make_params(self.config)  # refuses a terrain drawn per episode, saying why
        stream = seeds[0].terrain  # type: ignore[union-attr]
        tc = self.config.terrain
        return HeightMap.generate(stream, shape=tc.grid_shape, cell_size_m=tc.cell_size_m,
                                  relief_m=tc.relief_m, roughness=tc.roughness)  # fmt: skip

    def reset(
        self, seeds: Sequence[Seed], *, target_speed_mps: F64 | None = None,
        target_heading_rad: F64 | None = None, robots_m: F64 | None = None,
        terrain: NDArray[np.int64] | None = None, observe: bool = True, record: bool = False,
    ) -> ShellReset:  # fmt: skip
        """Start ``B = len(seeds)`` searches: head start, curves at ``T_hs``, deployment.

        Args:
            seeds: One per search (see :data:`Seed`).
            target_speed_mps, target_heading_rad: Optional (B,) person's nominal speeds /
                headings (NaN: the config's or drawn).
            robots_m: Optional (B, n, 2) start positions replacing the configured deployment
                (clamped to the map, then moved out of obstacles).
            terrain: Optional (B,) terrains in the parameters' stack; None: drawn from each
                episode's terrain stream with a pool, else slot ``i``'s (``i % T``) or 0.
            observe: Compute the observations.
            record: Keep the person's path over the head start (a trail).
        """
        state, path = self.draw(seeds, target_speed_mps=target_speed_mps,
                                target_heading_rad=target_heading_rad, robots_m=robots_m,
                                terrain=terrain, record=record)  # fmt: skip
        self.state = state
        return ShellReset(self.observe(state) if observe else None, self.infos(state), path)

    def put(self, idx: NDArray[np.intp], fresh: SimState) -> None:
        """Install the new episodes ``fresh`` (from :meth:`draw`) in the searches ``idx``."""
        self.state = self._current(None).put(idx, fresh)

    def place_robots(self, robots_m: F64) -> None:
        """Move the robots to ``robots_m`` (B, n, 2), m, before the next step, as placed by
        hand: no clamping, no obstacle check (the velocities are left as they are)."""
        state = self._current(None)
        shape = state.robots_m.shape
        try:
            arr = np.array(robots_m, dtype=np.float64)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != shape or not np.isfinite(arr).all():
            raise ValueError(f"robots_m must be a finite {shape} array of positions, "
                             f"got shape {arr.shape}")  # fmt: skip
        self.state = state.replace(robots_m=arr)

    # ------------------------------------------------------------------ step
    def step(self, vel_mps: F64, *, observe: bool = True) -> ShellStep:
        """Advance every live search one decision interval (ended ones stay as they are).

        Args:
            vel_mps: (B, n, 2) commanded velocities, m/s (speed <= ``robot_speed_mps``).
            observe: Compute the observations.
        """
        if self.state is None:
            raise RuntimeError("step() called before reset()")
        state, ev = core_step(self.params, self.state, vel_mps)
        self.state = state
        rewards = robot_rewards(ev, self.config.reward, self.n_agents)
        obs = self.observe(state) if observe else None
        infos = self.infos(state)
        infos["coverage_share"][:] = ev.coverage_shares
        return ShellStep(obs, rewards, ev.terminated.copy(), ev.truncated.copy(), infos, ev)

    # ------------------------------------------------------------------ reading
    def _current(self, state: SimState | None) -> SimState:
        state = self.state if state is None else state
        if state is None:
            raise RuntimeError("reset() first")
        return state

    def observe(self, state: SimState | None = None) -> F32:
        """(B, n, D) float32 observations of ``state`` (None: the current one)."""
        return observe_batch(self.params, self.layout, self._current(state))

    def team_states(self, state: SimState | None = None) -> F32:
        """(B, S) float32 team states of ``state`` (None: the current one; ``WisarEnv.state()``
        of each search)."""
        return team_state_batch(self.params, self.layout, self._current(state))

    @staticmethod
    def infos(state: SimState) -> dict[str, NDArray[Any]]:
        """The infos of ``state`` (see :class:`ShellReset`), fresh arrays."""
        return {
            "found": state.found.copy(),
            "found_s": state.found_s.copy(),
            "time_s": state.t_s.copy(),
            "prediction_version": state.prediction.version.copy(),
            "clues_found": state.clue_found.sum(axis=1),
            "coverage_share": np.zeros(state.robots_m.shape[:2]),
        }


class VectorEnv:
    """``num_envs`` searches of one scenario stepped together, with auto-reset (see the module
    docstring), on a :class:`BatchShell`.

    Attributes:
        metadata: ``autoreset_mode`` is Gymnasium 1.x's ``AutoresetMode.SAME_STEP``: a search
            that ends returns its next episode's first observation in the same step, the last
            one in ``infos["final_observation"]``.
        num_envs: ``B``.
        n_agents: Robots per search.
        config: The scenario.
        params: The core's parameters.
        layout: The observation layout.
        observation_space, action_space: One agent's spaces (as :class:`WisarEnv`'s).
        shell: The batch shell holding the searches.
        state: The core's :class:`~wisar_env.core.state.SimState` (the shell's).
        final_state: The state before the last step's auto-resets (None before any).
        num_threads: Threads the core's kernels run the searches on in :meth:`reset` and
            :meth:`step` (1 by default; ``None`` at construction: every core). The results
            do not depend on it (tested); batches under 8 searches use one thread.
    """

    metadata: dict[str, Any] = {"autoreset_mode": AutoresetMode.SAME_STEP}  # noqa: RUF012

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
        self.shell = BatchShell(self.config, make_params(self.config))
        self.params, self.layout = self.shell.params, self.shell.layout
        _check_memory(num_envs, self.shell)
        self.n_agents = self.config.robots.n_robots
        self.observation_space = self.layout.observation_space()
        self._discrete = self.config.robots.action_type == "discrete"
        self.action_space: spaces.Space[Any] = (
            spaces.Discrete(9) if self._discrete else spaces.Box(-1.0, 1.0, (2,), np.float32)
        )
        self._seed = seed
        self._entropy = 0
        self._episodes = np.zeros(num_envs, dtype=np.int64)
        self.final_state: SimState | None = None  # before the last auto-reset
        # the next episode of each search, drawn ahead in batches (see _fresh)
        self._pool: SimState | None = None
        self._ready = np.zeros(num_envs, dtype=bool)
        self.render_mode: str | None = None  # no renderer on the core

    @property
    def state(self) -> SimState | None:
        """The core's state of the searches (the shell's; None before :meth:`reset`)."""
        return self.shell.state

    @state.setter
    def state(self, value: SimState) -> None:
        self.shell.state = value

    # ------------------------------------------------------------------ seeds
    def _seed_of(self, i: int) -> int | np.random.SeedSequence:
        """Seed of search ``i``'s next episode: ``seed + i`` first, then fresh children."""
        k = int(self._episodes[i])
        self._episodes[i] += 1
        if k == 0 and self._seed is not None:
            return self._seed + i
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
        self.reseed(self._seed if seed is None else seed)
        slots = np.arange(self.num_envs)
        out = self.shell.reset([self._seed_of(int(i)) for i in slots],
                               terrain=self.params.slot_terrains(slots))  # fmt: skip
        assert out.observations is not None
        return out.observations, out.infos

    # ------------------------------------------------------------------ step
    def velocities(self, actions: NDArray[Any]) -> NDArray[np.float64]:
        """(B, n, 2) velocities, m/s, from (B, n, 2) continuous or (B, n) discrete actions
        (checked here, converted by :mod:`wisar_env.core.actions`)."""
        b, n = self.num_envs, self.n_agents
        arr = np.asarray(actions)
        speed = self.config.robots.robot_speed_mps
        if self._discrete:
            if arr.shape != (b, n) or arr.dtype.kind not in "iu":
                raise ValueError(f"actions must be ({b}, {n}) integers in [0, 8], got {arr.shape}")
            if arr.min() < 0 or arr.max() > 8:
                raise ValueError("actions must be integers in [0, 8]")
            return discrete_velocities(arr, speed)
        if arr.shape != (b, n, 2) or arr.dtype.kind not in "iuf":
            raise ValueError(f"actions must be a ({b}, {n}, 2) real array, got {arr.shape}")
        arr = arr.astype(np.float64, copy=False)
        if not np.isfinite(arr).all():
            bad = np.argwhere(~np.isfinite(arr).all(axis=-1))[0]
            raise ValueError(f"action of search {bad[0]} robot_{bad[1]} is invalid: non-finite")
        return continuous_velocities(arr, speed)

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
        if self.shell.state is None:
            raise RuntimeError("step() called before reset()")
        set_threads(self.num_threads)
        out = self.shell.step(self.velocities(actions))
        obs, infos = out.observations, out.infos
        assert obs is not None
        done = out.terminated | out.truncated
        if done.any():
            self._restart(np.flatnonzero(done), obs, infos)
        return obs, out.rewards, out.terminated, out.truncated, infos

    def _restart(self, idx: NDArray[np.intp], obs: F32, infos: dict[str, Any]) -> None:
        """Auto-reset the searches ``idx`` that ended: keep their last observations and infos
        as ``final_*``, then write their new episodes' first ones in their place."""
        infos["final_observation"] = obs.copy()
        infos["final_info"] = {k: v.copy() for k, v in infos.items() if k != "final_observation"}
        infos["final_obs"] = infos["final_observation"]  # Gymnasium 1.x's name (the same array)
        self.final_state = self.shell.state
        fresh = self._start_next(idx)
        obs[idx] = self.shell.observe(fresh)
        for k, v in self.shell.infos(fresh).items():
            infos[k][idx] = v

    def restart(self, idx: NDArray[np.intp]) -> SimState | None:
        """Start the next episodes of the searches ``idx`` in their place (what an auto-reset
        does; a shell with its own reset convention, such as TorchRL's, calls it directly).

        Args:
            idx: Distinct search indices in ``[0, num_envs)`` (a boolean mask of the searches
                is taken too).

        Returns:
            The new episodes' first states (the rows ``idx`` of :attr:`state` now); None when
            ``idx`` is empty (nothing changes).

        Raises:
            ValueError: On indices that are not distinct integers of the batch (before any
                episode is drawn, so no seed is spent).
        """
        if self.shell.state is None:
            raise RuntimeError("restart() called before reset()")
        arr = np.asarray(idx)
        if arr.dtype == np.bool_ and arr.shape == (self.num_envs,):
            arr = np.flatnonzero(arr)
        if arr.ndim != 1 or (arr.size and arr.dtype.kind not in "iu"):
            raise ValueError(f"idx must be 1-D search indices or a ({self.num_envs},) mask")
        if arr.size == 0:
            return None
        if arr.min() < 0 or arr.max() >= self.num_envs or np.unique(arr).size != arr.size:
            raise ValueError(f"idx must be distinct searches in [0, {self.num_envs - 1}], "
                             f"got {arr.tolist()}")  # fmt: skip
        return self._start_next(arr.astype(np.intp))

    def _start_next(self, idx: NDArray[np.intp]) -> SimState:
        """:meth:`restart` of indices known to be distinct searches (the auto-reset's)."""
        fresh = self._fresh(idx)
        self.shell.put(idx, fresh)
        return fresh

    def reseed(self, seed: int | None) -> None:
        """Draw every search's next episodes from ``seed`` without touching the current ones:
        search ``i``'s next episode is ``WisarEnv.reset(seed=seed + i)``'s, then its child
        seeds (None: fresh entropy). What :meth:`reset` does to the seeds, for a shell that
        restarts searches one by one (TorchRL's ``set_seed``).

        Raises:
            ValueError: On a seed that is not an int in ``[0, 2**63)`` or None.
        """
        self._seed = _check_seed(seed)
        self._episodes[:] = 0
        self._entropy = (
            np.random.SeedSequence(self._seed).entropy  # type: ignore[assignment]
            if self._seed is not None else np.random.SeedSequence().entropy
        )  # fmt: skip
        self._pool, self._ready[:] = None, False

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
            drawn, _ = self.shell.draw([self._seed_of(int(i)) for i in need],
                                       terrain=self.params.slot_terrains(need))  # fmt: skip
            full = need.size == self.num_envs or self._pool is None
            self._pool = drawn if full else self._pool.put(need, drawn)  # type: ignore[union-attr]
            self._ready[need] = True
        assert self._pool is not None
        self._ready[idx] = False
        return self._pool.take(idx)

    def team_states(self, final: bool = False) -> F32:
        """(B, S) every search's team state (``WisarEnv.state()``; ``final``: as it was before
        the last step's auto-resets, valid for the searches that ended then)."""
        state = self.final_state if final else self.shell.state
        if state is None:
            raise RuntimeError("team_states() called before reset() / an auto-reset")
        return self.shell.team_states(state)


def vector_env(
    num_envs: int, scenario: str | EnvConfig = "paper_example", *, seed: int | None = None,
    num_threads: int | None = 1, **overrides: Any,
) -> VectorEnv:  # fmt: skip
    """``num_envs`` searches on the batched core (see :class:`VectorEnv`). Several terrains
    run in the one batch: ``terrain_seeds=[s_0, ..., s_{G-1}]`` puts search ``i`` on terrain
    ``s_{i mod G}``, ``terrain_pool=K`` draws each episode's terrain from ``K`` (config
    overrides, see :class:`~wisar_env.config.TerrainConfig`)."""
    return VectorEnv(num_envs, scenario, seed=seed, num_threads=num_threads, **overrides)
