"""The SB3 ``VecEnv`` of ``wisar-train``: :func:`wisar_env.vector_env` with every robot of every
copy a sub-environment, all copies stepped in one call on the batched core (``run.vec = "core"``,
the default).

Parameter sharing: ``num_envs = n_envs * n_robots`` and sub-environment ``k`` is robot
``k % n_robots`` of copy ``k // n_robots`` (one shared network). A copy is reset automatically
as soon as its episode ends, SB3-style: the returned observation is the new episode's, the
final one is in ``infos[k]["terminal_observation"]`` and ``infos[k]["TimeLimit.truncated"]``
tells a time-limit truncation from a find (SB3 then bootstraps the value of the final state).
The episode statistics (``episode``, ``is_success``, the optional CSV) are those of
:class:`training.episode_book.EpisodeBook`.

Seeds: copy ``i``'s first episode after :meth:`CoreVecEnv.seed` (or the ``seed`` argument) is
the episode of ``WisarEnv.reset(seed=seed + i)`` (bit for bit, tested); later episodes restart
from fresh child seeds of the vector env, so a whole run is reproducible from one seed. (One
``WisarEnv`` per copy continuing its own streams is the SuperSuit route,
:mod:`training.supersuit_route`.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from training.env_spec import EnvSpec
from training.episode_book import EpisodeBook
from training.teacher import Teacher, with_teacher
from wisar_env._checks import check_int
from wisar_env.vector import vector_env

__all__ = ["CoreVecEnv"]


class CoreVecEnv(VecEnv):
    """SB3 view of ``n_envs`` searches of the batched core (see the module docstring).

    Args:
        spec: The env (scenario and overrides) or a scenario name.
        n_envs: Env copies (>= 1).
        seed: Base seed of the first reset (copy ``i`` gets ``seed + i``); None: OS entropy.
        monitor_path: Optional episode CSV (see :class:`~training.episode_book.EpisodeBook`).
        terrains: Optional terrain fields of the training copies, over the spec's:
            ``{"terrain_seeds": seeds}`` (copy ``i`` on ``seeds[i % G]``) or a pool drawn per
            episode, ``{"terrain_pool": K, "terrain_seed": first, "pool_roughness": mix}``
            (:func:`training.settings.train_terrain_overrides`); every copy in the one batch.
        central_state: Append the copy's team state (``WisarEnv.state()``) to every robot's
            observation, for a centralised critic
            (:class:`training.central_critic.CentralCriticPolicy`; ``obs_dim`` is the
            robot's own part).
        residual: Play ``teacher + action``, the teacher's action appended to the
            observation (see the module docstring).

    Raises:
        ValueError: If ``n_envs < 1``, or the spec is not one the batched core runs (e.g. a
            terrain generated afresh per episode, ``terrain_seed=None``: the core's message
            names the batched alternatives, ``terrain_pool=K`` first).
    """

    def __init__(
        self,
        spec: EnvSpec | str = "paper_example",
        n_envs: int = 1,
        *,
        seed: int | None = None,
        monitor_path: str | Path | None = None,
        terrains: Mapping[str, Any] | None = None,
        central_state: bool = False,
        residual: bool = False,
    ) -> None:
        n_envs = check_int("n_envs", n_envs, lo=1)
        self.spec = EnvSpec(spec) if isinstance(spec, str) else spec
        self.venv = vector_env(n_envs, self.spec.scenario, seed=seed,
                               **{**self.spec.overrides, **(terrains or {})})  # fmt: skip
        self.n_envs = n_envs
        self.n_agents = self.venv.n_agents
        self.central_state = bool(central_state)
        space = self.venv.observation_space
        self.teacher = Teacher(self.venv) if residual else None
        if self.teacher is not None:  # the teacher's action: two more entries in [-1, 1]
            space = spaces.Box(with_teacher(space.low, -np.ones(2, np.float32)),
                               with_teacher(space.high, np.ones(2, np.float32)),
                               dtype=np.float32)  # fmt: skip
        self.obs_dim = int(space.shape[0])
        self._taught: NDArray[np.float32] | None = None  # the teacher's (B, n, 2) actions now
        if self.central_state:
            size = self.obs_dim + self.venv.layout.state_size
            space = spaces.Box(float(space.low.min()), float(space.high.max()), (size,),
                               np.float32)  # fmt: skip
        super().__init__(n_envs * self.n_agents, space, self.venv.action_space)
        cfg = self.venv.config
        self._head_start_s = float(cfg.target.head_start_s)
        self._pending_seed = seed
        self.book = EpisodeBook(n_envs, self.n_agents, cfg.max_steps, monitor_path)
        self._actions: NDArray[Any] | None = None

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: copy ``i`` gets ``seed + i`` (None: no change)."""
        if seed is not None:
            self._pending_seed = int(seed)
        s = self._pending_seed
        return [None if s is None else s + i for i in range(self.n_envs)]

    def reset(self) -> NDArray[np.float32]:
        """Reset every copy; (num_envs, D) observations."""
        obs, _ = self.venv.reset(seed=self._pending_seed)
        self._pending_seed = None
        self._reset_seeds()
        self._reset_options()
        self.book.restart()
        if self.teacher is not None:
            self._taught = self.teacher.start()
            obs = with_teacher(obs, self._taught)
        return self._with_state(obs).reshape(self.num_envs, -1)

    def step_async(self, actions: NDArray[Any]) -> None:
        """Remember the (num_envs, 2) or (num_envs,) actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy in one call; auto-reset finished ones."""
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        b, n = self.n_envs, self.n_agents
        shape = (b, n) if actions.ndim == 1 else (b, n, -1)
        actions = actions.reshape(shape)
        if self._taught is not None:  # residual: the teacher's action (reset() starts it) + it
            actions = self._taught + actions
        obs, rew, term, trunc, info = self.venv.step(actions)
        rewards = rew.reshape(-1).astype(np.float32)
        done = term | trunc
        if self.teacher is not None:
            if done.any():
                info["final_observation"] = with_teacher(info["final_observation"],
                                                         self.teacher.final(done))  # fmt: skip
                info["final_obs"] = info["final_observation"]  # Gymnasium 1.x's name, the same
            self._taught = self.teacher.step(done)
            obs = with_teacher(obs, self._taught)
        dones = np.repeat(done, n)
        infos: list[dict[str, Any]] = []
        for i in range(b):
            base = _info(info, i)
            infos.extend(dict(base) for _ in range(n))
        if done.any():
            self._mark_ends(infos, done, term, trunc, info)
        self.book.update(rewards, dones, infos, lambda _i, inf: bool(inf["found"]))
        return self._with_state(obs).reshape(self.num_envs, -1), rewards, dones, infos

    def _mark_ends(
        self, infos: list[dict[str, Any]], done: NDArray[np.bool_], term: NDArray[np.bool_],
        trunc: NDArray[np.bool_], info: dict[str, Any],
    ) -> None:  # fmt: skip
        """The final infos, ``terminal_observation`` and ``TimeLimit.truncated`` of the copies
        that ended (and the first robot's ``time_to_find_s`` after a find)."""
        n = self.n_agents
        fin = info["final_info"]
        final_obs = self._with_state(info["final_observation"], final=True)
        for i in map(int, np.flatnonzero(done)):
            truncated = bool(trunc[i]) and not bool(term[i])
            for k in range(n):
                d = infos[i * n + k]
                d.update(_info(fin, i))
                d["terminal_observation"] = final_obs[i, k]
                d["TimeLimit.truncated"] = truncated
            if fin["found"][i]:  # the contact time, as the evaluator records it
                infos[i * n]["time_to_find_s"] = float(fin["found_s"][i]) - self._head_start_s

    def _with_state(self, obs: NDArray[np.float32], final: bool = False) -> NDArray[np.float32]:
        """(B, n, D) observations, with the team state appended when ``central_state``."""
        if not self.central_state:
            return obs
        st = self.venv.team_states(final=final)  # (B, S)
        b, n, _ = obs.shape
        return np.concatenate([obs, np.broadcast_to(st[:, None, :], (b, n, st.shape[1]))],
                              axis=2)  # fmt: skip

    def close(self) -> None:
        """Close the episode CSV."""
        self.book.close()

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """No frames: the core has no renderer (the SuperSuit route's copies are ``WisarEnv``
        objects that draw them; so does ``parallel_env(..., render_mode="rgb_array")``)."""
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``getattr`` on the vector env, once per sub-environment."""
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """``setattr`` on the vector env (shared by all sub-environments)."""
        setattr(self.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:  # fmt: skip
        """Call a vector-env method once; the result is repeated per sub-environment."""
        out = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [out for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[Any], indices: VecEnvIndices = None) -> list[bool]:
        """Always False."""
        return [False for _ in self._get_indices(indices)]


def _info(arrays: dict[str, NDArray[Any]], i: int) -> dict[str, Any]:
    """Copy ``i``'s info dict, as ``WisarEnv`` gives it."""
    return {
        "found": bool(arrays["found"][i]),
        "time_s": float(arrays["time_s"][i]),
        "prediction_version": int(arrays["prediction_version"][i]),
        "clues_found": int(arrays["clues_found"][i]),
    }
