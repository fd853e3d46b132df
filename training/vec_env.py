"""Our SB3 ``VecEnv`` adapter: ``n_envs`` parallel envs x ``n_robots`` robots as sub-environments.

Parameter sharing: every robot of every env copy is one SB3 sub-environment, so
``num_envs = n_envs * n_robots`` and sub-environment ``k`` is robot ``k % n_robots`` of copy
``k // n_robots``. All robots of a copy end together (the team reward is shared and the env
terminates / truncates every agent at once), so a copy is reset automatically as soon as its
episode ends, SB3-style: the returned observation is the new episode's, the final one is in
``infos[k]["terminal_observation"]`` and ``infos[k]["TimeLimit.truncated"]`` tells a time-limit
truncation from a find (SB3 then bootstraps the value of the final state).

Once per finished episode (in the info of the copy's first robot only, so SB3's 100-episode
buffer holds episodes, not robots) the adapter adds ``info["episode"] = {"r", "l", "t"}`` (team
return, length in steps, seconds since the adapter was built), which SB3's logger shows as
``rollout/ep_rew_mean`` / ``ep_len_mean``, and ``info["is_success"]`` (target found), shown as
``rollout/success_rate``. With ``monitor_path`` every finished episode is also a CSV row.

Seeds: copy ``i`` is reset with ``seed + i`` on the first reset after :meth:`WisarVecEnv.seed`
(or the ``seed`` argument); later resets continue each copy's own streams, so a whole run is
reproducible from one seed.
"""

from __future__ import annotations

import csv
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import VecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices, VecEnvStepReturn

from training.env_spec import EnvSpec
from wisar_env._checks import check_int

__all__ = ["EpisodeBook", "WisarVecEnv"]

_CSV_FIELDS = ("r", "l", "t", "found", "time_to_find_s", "copy")


class EpisodeBook:
    """Per-copy episode returns and lengths; adds SB3's episode stats to the infos.

    Shared by :class:`WisarVecEnv` and the SuperSuit route so both log the same statistics.

    Args:
        n_envs: Env copies.
        n_agents: Robots per copy (sub-environments per copy).
        max_steps: Steps of a truncated episode (to tell truncation from a find when the
            final infos are lost, as on the SuperSuit route).
        monitor_path: Optional CSV file, one row per finished episode.
    """

    def __init__(
        self, n_envs: int, n_agents: int, max_steps: int, monitor_path: str | Path | None = None
    ) -> None:
        self.n_envs = n_envs
        self.n_agents = n_agents
        self.max_steps = max_steps
        self.returns = np.zeros(n_envs)
        self.lengths = np.zeros(n_envs, dtype=np.int64)
        self.episodes = 0
        self.t0 = time.perf_counter()
        self._file: Any = None
        self._writer: Any = None
        if monitor_path is not None:
            path = Path(monitor_path)
            path.parent.mkdir(parents=True, exist_ok=True)
            append = path.is_file() and path.stat().st_size > 0
            self._file = path.open("a" if append else "w", newline="")
            self._writer = csv.DictWriter(self._file, fieldnames=_CSV_FIELDS)
            if not append:
                self._writer.writeheader()

    def update(
        self,
        rewards: NDArray[np.float32],
        dones: NDArray[np.bool_],
        infos: list[dict[str, Any]],
        found: Callable[[int, dict[str, Any]], bool],
    ) -> None:
        """Book one step; annotate the infos of finished copies in place.

        Args:
            rewards: (num_envs,) rewards.
            dones: (num_envs,) episode ends.
            infos: The num_envs info dicts (modified).
            found: ``found(copy, info_of_first_robot)`` -> was the target found.
        """
        first = slice(None, None, self.n_agents)
        self.returns += rewards[first]
        self.lengths += 1
        for i in np.flatnonzero(dones[first]):
            info = infos[i * self.n_agents]
            ok = bool(found(int(i), info))
            ep = {
                "r": float(self.returns[i]),
                "l": int(self.lengths[i]),
                "t": round(time.perf_counter() - self.t0, 6),
            }
            info["episode"] = ep
            info["is_success"] = ok
            if self._writer is not None:
                ttf = info.get("time_to_find_s", "") if ok else ""
                self._writer.writerow({**ep, "found": int(ok), "time_to_find_s": ttf, "copy": i})
                self._file.flush()
            self.returns[i] = 0.0
            self.lengths[i] = 0
            self.episodes += 1

    def close(self) -> None:
        """Close the CSV file, if any."""
        if self._file is not None:
            self._file.close()
            self._file = None


class CopyAttributes:
    """SB3 ``VecEnv`` attribute access for sub-environments that are robots of env copies.

    Sub-environment ``k`` is robot ``k % n_agents`` of copy ``k // n_agents``; attribute and
    method calls go to the copy (``self.copies``, the parallel envs), once per copy.
    """

    n_agents: int
    copies: Sequence[Any]
    _get_indices: Callable[[VecEnvIndices], Iterable[int]]  # provided by VecEnv

    def _copies(self, indices: VecEnvIndices) -> list[int]:
        return [k // self.n_agents for k in self._get_indices(indices)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``getattr`` on the parallel env behind each sub-environment (one per robot)."""
        return [getattr(self.copies[c], attr_name) for c in self._copies(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """``setattr`` on the parallel env behind each sub-environment (once per copy)."""
        for c in dict.fromkeys(self._copies(indices)):
            setattr(self.copies[c], attr_name, value)

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """Call a method of each copy once; the result is repeated for each of its robots."""
        copies = self._copies(indices)
        results = {
            c: getattr(self.copies[c], method_name)(*method_args, **method_kwargs)
            for c in dict.fromkeys(copies)
        }
        return [results[c] for c in copies]

    def env_is_wrapped(self, wrapper_class: type[Any], indices: VecEnvIndices = None) -> list[bool]:
        """Always False: the sub-environments are PettingZoo agents, not Gymnasium envs."""
        return [False for _ in self._get_indices(indices)]


class WisarVecEnv(CopyAttributes, VecEnv):
    """SB3 vectorised view of ``n_envs`` ``wisar_env`` parallel envs (see the module docstring).

    Args:
        spec: The env to build (or a scenario name).
        n_envs: Env copies (>= 1).
        seed: Base seed of the first reset (copy ``i`` gets ``seed + i``); None: OS entropy.
        monitor_path: Optional episode CSV (see :class:`EpisodeBook`).

    Raises:
        ValueError: If ``n_envs < 1`` or the env's agents do not share one space.
    """

    def __init__(
        self,
        spec: EnvSpec | str = "paper_example",
        n_envs: int = 1,
        *,
        seed: int | None = None,
        monitor_path: str | Path | None = None,
    ) -> None:
        n_envs = check_int("n_envs", n_envs, lo=1)
        self.spec = EnvSpec(spec) if isinstance(spec, str) else spec
        self.envs = [self.spec.make() for _ in range(n_envs)]
        self.copies = self.envs
        first = self.envs[0]
        self.agents: list[str] = list(first.possible_agents)
        obs_space = first.observation_space(self.agents[0])
        act_space = first.action_space(self.agents[0])
        for a in self.agents:
            if first.observation_space(a) != obs_space or first.action_space(a) != act_space:
                raise ValueError(f"agent {a!r} does not share robot_0's spaces (no param sharing)")
        self.n_envs = n_envs
        self.n_agents = len(self.agents)
        config = first.unwrapped.config
        self._head_start_s = float(config.target.head_start_s)
        super().__init__(n_envs * self.n_agents, obs_space, act_space)
        self._env_seeds: list[int | None] = [None] * n_envs
        if seed is not None:
            self.seed(seed)
        self.book = EpisodeBook(n_envs, self.n_agents, config.max_steps, monitor_path)
        self._obs = np.zeros((self.num_envs, *obs_space.shape), dtype=np.float32)
        self._actions: NDArray[Any] | None = None

    # ----------------------------------------------------------------- core API
    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: copy ``i`` gets ``seed + i`` (None: no change)."""
        if seed is None:
            return list(self._env_seeds)
        self._env_seeds = [int(seed) + i for i in range(self.n_envs)]
        return list(self._env_seeds)

    def reset(self) -> NDArray[np.float32]:
        """Reset every copy (with the pending seeds and options); (num_envs, D) observations."""
        for i, env in enumerate(self.envs):
            options = self._options[i * self.n_agents] or None
            obs, infos = env.reset(seed=self._env_seeds[i], options=options)
            self._store(i, obs, infos, reset=True)
        self._env_seeds = [None] * self.n_envs
        self._reset_seeds()
        self._reset_options()
        self.book.returns[:] = 0.0
        self.book.lengths[:] = 0
        return self._obs.copy()

    def step_async(self, actions: NDArray[Any]) -> None:
        """Remember the (num_envs, 2) or (num_envs,) actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every copy; auto-reset finished ones (see the module docstring)."""
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        n = self.n_agents
        rewards = np.zeros(self.num_envs, dtype=np.float32)
        dones = np.zeros(self.num_envs, dtype=bool)
        infos: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i, env in enumerate(self.envs):
            block = actions[i * n : (i + 1) * n]
            obs, rew, term, trunc, inf = env.step(dict(zip(self.agents, block, strict=True)))
            sl = slice(i * n, (i + 1) * n)
            rewards[sl] = [rew[a] for a in self.agents]
            ended = not env.agents
            dones[sl] = ended
            for k, a in enumerate(self.agents):
                infos[i * n + k] = inf[a]
            if ended:
                truncated = bool(trunc[self.agents[0]]) and not bool(term[self.agents[0]])
                for k, a in enumerate(self.agents):
                    infos[i * n + k]["terminal_observation"] = obs[a]
                    infos[i * n + k]["TimeLimit.truncated"] = truncated
                found = bool(inf[self.agents[0]]["found"])
                if found:  # the contact time, as the evaluator records it
                    state = env.unwrapped.world.state
                    infos[i * n]["time_to_find_s"] = state.found_time_s - state.head_start_s
                obs, reset_infos = env.reset()
                self._store(i, obs, reset_infos, reset=True)
            else:
                self._store(i, obs, inf, reset=False)
        self.book.update(rewards, dones, infos, lambda _i, info: bool(info["found"]))
        return self._obs.copy(), rewards, dones, infos

    def close(self) -> None:
        """Close every copy and the episode CSV."""
        for env in self.envs:
            env.close()
        self.book.close()

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """One ``rgb_array`` frame per sub-environment (each copy drawn once)."""
        frames = [env.render() for env in self.envs]
        return [frames[k // self.n_agents] for k in range(self.num_envs)]

    # ----------------------------------------------------------------- helpers
    def _store(self, i: int, obs: dict[str, Any], infos: dict[str, Any], *, reset: bool) -> None:
        n = self.n_agents
        self._obs[i * n : (i + 1) * n] = np.stack([obs[a] for a in self.agents])
        if reset:
            for k, a in enumerate(self.agents):
                self.reset_infos[i * n + k] = infos.get(a, {})
