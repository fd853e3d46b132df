"""The PettingZoo ParallelEnv ``wisar_v1``: the batch shell at ``B = 1`` with dicts per agent.

:class:`WisarEnv` is :class:`~wisar_env.vector.BatchShell` (the one code that drives the core,
:mod:`wisar_env.core`) for one search, through :class:`~wisar_env.world.World` (``env.world``,
which adds the trails and the renderer's :class:`~wisar_env.world.WorldSnapshot`), plus what
PettingZoo needs: the agents' names, the checks of their actions and options (messages name the
agent), the translation of the shell's arrays into dicts, the spaces and rendering. The
observations, rewards and flags are the shell's (the same as ``vector_env``'s, bit for bit);
actions become velocities in :mod:`wisar_env.core.actions`.

Multi-robot wilderness search and rescue after Macwan, Nejat & Benhabib (2011) [M11]: a team of
holonomic robots searches a forested height map for a lost child who keeps walking, guided by
isoprobability curves that predict where the child may be.

=====================  =============================================================
Import                 ``wisar_env.parallel_env()`` / ``wisar_env.env()`` (AEC)
Agents                 ``robot_0 ... robot_{n-1}`` (n = ``n_robots``, 19 by default)
Action space           ``Box(-1, 1, (2,), float32)`` or ``Discrete(9)``
Observation space      ``Box(-10, 10, (D,), float32)``, D = 388 for ``paper_example``
State space            ``Box(-10, 10, (S,), float32)`` (team knowledge, no target)
Parallel / AEC         native parallel; AEC by ``parallel_to_aec``
=====================  =============================================================

**Actions.** ``continuous``: the commanded velocity as a fraction of ``robot_speed_mps``
(1.4 m/s); a finite action outside the unit disk is scaled onto it (direction kept), as a
Gaussian policy's samples often are. ``discrete``: 0 = stay, ``k`` = 1..8 = full speed at
heading ``(k - 1) * 45 deg`` (0 = east, counter-clockwise). ``actions`` is a dict agent ->
action; a missing or ``None`` action means stay. An action for an unknown agent, of the wrong
shape or type (complex, bool, string), with NaN/inf, or a discrete one outside 0..8 raises
``ValueError`` naming the agent. Robots never enter obstacles (they stop on the boundary and
slide along it) and are clamped to the map.

**Observations.** See :mod:`wisar_env.core.observe` (table of slices, units and scaling) and
``env.observation_slices`` (name -> slice).

**Rewards** (shared by all agents, :mod:`wisar_env.rewards`): ``+w_find`` (10) when the target
is detected, ``+w_clue`` (1) per clue found, ``-w_time`` (0.01) per step, optional
``w_coverage`` (0) x newly swept probability mass, credited per robot by ``coverage_credit``
(0: every robot gets the team's mass).

**Episode end.** One step = ``decision_dt_s`` (30 s). Termination (all agents) when any
robot passes within ``target_detection_radius_m`` (10 m) of the person, detected exactly over
the swept motion; truncation at ``head_start_s + time_limit_s`` (1800 s + 2 h of search).
After either, ``agents`` is empty. ``infos[agent]`` = ``{"found": bool, "time_s": float,
"prediction_version": int, "clues_found": int, "coverage_share": float}`` after ``reset`` and
after every ``step`` alike (the same keys and types: spec-building wrappers such as TorchRL's
read them from ``reset``); ``coverage_share`` is the robot's own part of the newly swept mass
(0.0 at reset).

**Arguments.** ``parallel_env(scenario="paper_example", render_mode=None, **overrides)``:
``scenario`` is a name in ``wisar_env.SCENARIOS`` or an ``EnvConfig``; ``overrides`` are any
config field by name (e.g. ``n_robots=5, n_rays=16, time_limit_s=3600, heightmap=hm``).
``reset(seed, options)`` accepts ``options={"target_speed_mps": v, "target_heading_rad": a,
"robots_m": (n, 2) start positions}`` (other keys are ignored).

**Version history** (the name is bumped when the same seed and actions no longer give the same
episode; ``wisar_env.wisar_v1`` is this version's module, as PettingZoo's ``pistonball_v6``):

* ``wisar_v1`` (0.2.0): the compiled batched core, the person's slope over 40 m, a stopped
  control point held for one update, the new seed streams and deployment (CHANGELOG 0.2.0);
* ``wisar_v0`` (0.1.0): first release.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from wisar_env._checks import check_int, check_optional
from wisar_env.config import EnvConfig
from wisar_env.core.actions import continuous_velocities, discrete_velocities
from wisar_env.scenarios import make_config
from wisar_env.seeding import SIMULATION, SPACES, child, make_streams
from wisar_env.world import World

__all__ = ["WisarEnv", "env", "parallel_env", "raw_env"]


class WisarEnv(ParallelEnv[str, NDArray[np.float32], Any]):
    """``wisar_v1`` parallel env (see the module docstring for spaces, rewards, arguments).

    Attributes:
        config: The frozen scenario configuration.
        world: The env's search (:class:`~wisar_env.world.World`: ``world.shell`` the ``B = 1``
            :class:`~wisar_env.vector.BatchShell`, ``world.sim`` its
            :class:`~wisar_env.core.state.SimState`, ``world.snapshot()`` the true state with
            the trails as a frozen :class:`~wisar_env.world.WorldSnapshot`, for rendering and
            evaluation; ``world.place_robots(robots_m)`` moves the robots by hand).
        observation_slices: Name -> slice of the observation vector.
        state_space: Box of :meth:`state`.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "wisar_v1",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scenario: str | EnvConfig = "paper_example",
        render_mode: str | None = None,
        **overrides: Any,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode={render_mode!r} is invalid: must be None or one of "
                f"{self.metadata['render_modes']}"
            )
        self.config = make_config(scenario, **overrides)
        self.render_mode = render_mode
        self.world = World(self.config)
        self._layout = self.world.shell.layout
        self.observation_slices: dict[str, slice] = dict(self._layout.slices)
        n = self.config.robots.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(n)]
        self.agents: list[str] = []
        self._agent_set = frozenset(self.possible_agents)
        self._obs_spaces = {a: self._layout.observation_space() for a in self.possible_agents}
        discrete = self.config.robots.action_type == "discrete"
        self._act_spaces: dict[str, spaces.Space[Any]] = {
            a: spaces.Discrete(9) if discrete else spaces.Box(-1.0, 1.0, (2,), np.float32)
            for a in self.possible_agents
        }
        self.state_space = self._layout.state_space()
        self._seed_seq: np.random.SeedSequence | None = None
        self._streams = None
        self._renderer: Any = None

    def __getstate__(self) -> dict[str, Any]:
        """Copies and pickles carry everything but the renderer (a copy draws with its own)."""
        state = self.__dict__.copy()
        state["_renderer"] = None
        return state

    # ----------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Space[Any]:
        """The (cached) observation space of ``agent``."""
        try:
            return self._obs_spaces[agent]
        except KeyError:
            raise ValueError(
                f"unknown agent {agent!r}; agents are {self.possible_agents}"
            ) from None

    def action_space(self, agent: str) -> spaces.Space[Any]:
        """The (cached) action space of ``agent``."""
        try:
            return self._act_spaces[agent]
        except KeyError:
            raise ValueError(
                f"unknown agent {agent!r}; agents are {self.possible_agents}"
            ) from None

    # ----------------------------------------------------------------- episode
    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[np.float32]], dict[str, dict[str, Any]]]:
        """Start an episode.

        Args:
            seed: Seeds the env's generators (terrain, lost person, robots / ray offset; see
                :mod:`wisar_env.seeding`) and the action and observation spaces. ``None``
                continues the current streams (fresh OS entropy on the first reset).
            options: Optional ``target_speed_mps`` (>= 0) and ``target_heading_rad``
                overriding the config for this episode, and ``robots_m`` ((n, 2) start
                positions replacing the configured deployment); other keys are ignored.

        Returns:
            ``(observations, infos)`` for every agent.
        """
        if seed is not None:
            seed = check_int("seed", seed, lo=0, hi=2**128 - 1)
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(f"options={options!r} is invalid: must be a dict or None")
        options = options or {}
        opts: dict[str, Any] = {}
        speed = options.get("target_speed_mps")
        opts["target_speed_mps"] = check_optional(
            "options['target_speed_mps']", speed, lo=0.0, hi=20.0
        )
        heading = options.get("target_heading_rad")
        opts["target_heading_rad"] = check_optional(
            "options['target_heading_rad']", heading, lo=-1e6, hi=1e6
        )
        robots = options.get("robots_m")
        if robots is not None:
            n = len(self.possible_agents)
            msg = f"options['robots_m'] must be a finite ({n}, 2) array of start positions"
            try:
                arr = np.asarray(robots)
            except (TypeError, ValueError):
                raise ValueError(msg) from None
            if arr.dtype.kind not in "iuf" or arr.shape != (n, 2):
                raise ValueError(f"{msg}, got {arr.dtype} of shape {arr.shape}")
            arr = arr.astype(np.float64)
            if not np.isfinite(arr).all():
                raise ValueError(f"{msg}, got non-finite entries")
            opts["robots_m"] = arr
        if seed is not None or self._streams is None:
            root = np.random.SeedSequence(seed)
            self._streams = make_streams(child(root, SIMULATION))  # type: ignore[assignment]
            space_seeds = child(root, SPACES).generate_state(2 * len(self.possible_agents))
            for i, a in enumerate(self.possible_agents):
                self._act_spaces[a].seed(int(space_seeds[2 * i]))
                self._obs_spaces[a].seed(int(space_seeds[2 * i + 1]))
        out = self.world.reset(self._streams, **opts)  # type: ignore[arg-type]
        assert out.observations is not None
        self.agents = self.possible_agents[:]
        info = _agent_info(out.infos)
        infos = {a: {**info, "coverage_share": 0.0} for a in self.agents}
        return dict(zip(self.agents, out.observations[0], strict=True)), infos

    def step(
        self, actions: dict[str, Any]
    ) -> tuple[
        dict[str, NDArray[np.float32]], dict[str, float], dict[str, bool], dict[str, bool],
        dict[str, dict[str, Any]],
    ]:  # fmt: skip
        """Advance one decision interval with every live agent's action.

        Raises:
            RuntimeError: If no agent is live (call :meth:`reset`).
            ValueError: On an action for an unknown or finished agent, or a malformed one.
        """
        if not self.agents:
            raise RuntimeError("step() called with no live agents; call reset() first")
        step = self.world.step(self._velocities(actions))
        assert step.observations is not None
        rewards = step.rewards[0].tolist()
        term, trunc = bool(step.terminated[0]), bool(step.truncated[0])
        agents = self.agents
        obs = dict(zip(agents, step.observations[0], strict=True))
        info = _agent_info(step.infos)
        shares = step.infos["coverage_share"][0].tolist()
        out = (
            obs,
            dict(zip(agents, rewards, strict=True)),
            dict.fromkeys(agents, term),
            dict.fromkeys(agents, trunc),
            {a: {**info, "coverage_share": shares[i]} for i, a in enumerate(agents)},
        )
        if term or trunc:
            self.agents = []
        return out

    # ----------------------------------------------------------------- helpers
    def _velocities(self, actions: dict[str, Any]) -> NDArray[np.float64]:
        if not isinstance(actions, Mapping):
            raise ValueError(
                f"actions={actions!r} is invalid: must be a dict agent name -> action "
                f"(agents {self.agents})"
            )
        if not self._agent_set.issuperset(actions) or len(actions) > len(self.agents):
            bad = [a for a in actions if a not in self.agents]
            raise ValueError(f"actions given for unknown or finished agent(s) {bad}")
        speed = self.config.robots.robot_speed_mps
        if self.config.robots.action_type == "discrete":
            raw = [actions.get(a) for a in self.agents]
            idx = np.zeros(len(raw), dtype=np.intp)
            for i, v in enumerate(raw):
                if v is not None:
                    idx[i] = _discrete(self.agents[i], v)
            return discrete_velocities(idx, speed)
        zero = (0.0, 0.0)
        raw = [zero if (v := actions.get(a)) is None else v for a in self.agents]
        if not all(type(v) is np.ndarray and v.dtype.kind in "iuf" for v in raw):
            for a, v in zip(self.agents, raw, strict=True):
                _continuous(a, v)  # each action on its own: no bool/complex/str slips through
        try:
            arr = np.asarray(raw)
        except (TypeError, ValueError):
            arr = np.zeros(0)
        if arr.shape != (len(raw), 2) or arr.dtype.kind not in "iuf":
            for a, v in zip(self.agents, raw, strict=True):
                _continuous(a, v)
            raise ValueError("actions are invalid: each must be 2 real numbers")  # pragma: no cover
        arr = arr.astype(np.float64, copy=False)
        finite = np.isfinite(arr).all(axis=1)
        if not finite.all():
            i = int(np.flatnonzero(~finite)[0])
            raise ValueError(f"action of {self.agents[i]} is invalid: non-finite {arr[i].tolist()}")
        return continuous_velocities(arr, speed)

    # ----------------------------------------------------------------- extras
    def state(self) -> NDArray[np.float32]:
        """Global state of the team's knowledge
        (:func:`~wisar_env.core.observe.team_state_batch`)."""
        if self.world.sim is None:
            raise RuntimeError("state() called before reset()")
        return self.world.shell.team_states()[0]

    def render(self) -> NDArray[np.uint8] | None:
        """Draw the world (``rgb_array``: an (H, W, 3) uint8 frame; ``human``: a window)."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; returning None")
            return None
        if self.world.sim is None:
            raise RuntimeError("render() called before reset()")
        if self._renderer is None:
            from wisar_env.viz.frames import Renderer

            self._renderer = Renderer(self.render_mode)  # type: ignore[arg-type]
        return self._renderer.render(self.world.snapshot())  # type: ignore[no-any-return]

    def close(self) -> None:
        """Release the renderer's window, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def _agent_info(infos: dict[str, NDArray[Any]]) -> dict[str, Any]:
    """An agent's info (but its ``coverage_share``) from the shell's (B = 1) infos."""
    return {
        "found": bool(infos["found"][0]),
        "time_s": float(infos["time_s"][0]),
        "prediction_version": int(infos["prediction_version"][0]),
        "clues_found": int(infos["clues_found"][0]),
    }


def _discrete(agent: str, v: Any) -> int:
    """A discrete action 0..8 (an int, or an integral real such as 3.0)."""
    msg = f"action {v!r} of {agent} is invalid: must be an integer in [0, 8]"
    a = np.asarray(v) if not isinstance(v, str | bytes) else np.asarray(0.5)
    if a.ndim != 0 or a.dtype.kind not in "iuf":
        raise ValueError(msg)
    f = float(a)
    if not (math.isfinite(f) and f == math.floor(f) and 0 <= f <= 8):
        raise ValueError(msg)
    return int(f)


def _continuous(agent: str, v: Any) -> None:
    """Raise naming ``agent`` if ``v`` is not 2 real numbers."""
    try:
        a = np.asarray(v)
    except (TypeError, ValueError):
        a = np.asarray(None)
    if a.shape != (2,) or a.dtype.kind not in "iuf":
        raise ValueError(
            f"action of {agent} is invalid: must be 2 real numbers (shape (2,)), got {v!r}"
        )


#: PettingZoo convention: the raw (unwrapped) env class.
raw_env = WisarEnv


def parallel_env(
    scenario: str | EnvConfig = "paper_example", render_mode: str | None = None, **overrides: Any
) -> WisarEnv:
    """The parallel env (see :class:`WisarEnv`); ``overrides`` are config fields by name."""
    return WisarEnv(scenario, render_mode, **overrides)


def env(
    scenario: str | EnvConfig = "paper_example", render_mode: str | None = None, **overrides: Any
) -> AECEnv[str, NDArray[np.float32], Any]:
    """The AEC version (``parallel_to_aec`` of :func:`parallel_env`, order-enforced)."""
    return parallel_to_aec(parallel_env(scenario, render_mode, **overrides))
