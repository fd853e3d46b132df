"""One policy for any team size: batched cores with different teams as one SB3 ``VecEnv``.

``run.team_sizes = [6, 10, 19]`` trains one shared network on every size at once: a
:class:`~training.core_vec_env.CoreVecEnv` of ``n_envs`` copies per size, stepped one after
the other, their robots laid end to end (sub-environments ``0 .. 6 n_envs - 1`` are the
6-robot copies' robots, then the 10-robot ones', ...). The observation must not depend on the
team size (``n_obs_teammates`` set), so the actor sees the same vector at every size.

With a centralised critic the team state does depend on it: each size's state is padded to
the largest team's (the positions and velocities of absent robots are zeros) and a presence
mask of ``n_max`` flags is appended, so the critic reads one layout at every size.

Seeds: copy ``i`` of size group ``g`` is seeded ``seed + g * n_envs + i``; every group keeps its
own episode book (``episodes_<n>robots.csv`` beside the run's ``episodes.csv`` path).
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

from training.core_vec_env import CoreVecEnv
from training.env_spec import EnvSpec

__all__ = ["TeamMixVecEnv", "pad_team_state"]

F32 = NDArray[np.float32]


def pad_team_state(state: F32, n_robots: int, n_max: int) -> F32:
    """(..., S_n) team states of ``n_robots`` -> (..., S_max + n_max): the positions and
    velocities (the first ``4 n_robots`` entries, as :class:`ObservationLayout` lays them) padded
    with zeros to ``n_max`` robots, then the rest, then the presence mask."""
    n, lead = int(n_robots), state.shape[:-1]
    out = np.zeros((*lead, state.shape[-1] + 5 * (n_max - n) + n), dtype=np.float32)
    out[..., : 2 * n] = state[..., : 2 * n]
    out[..., 2 * n_max : 2 * n_max + 2 * n] = state[..., 2 * n : 4 * n]
    out[..., 4 * n_max : out.shape[-1] - n_max] = state[..., 4 * n :]
    out[..., out.shape[-1] - n_max : out.shape[-1] - n_max + n] = 1.0
    return out


class TeamMixVecEnv(VecEnv):
    """SB3 view of ``n_envs`` searches of each team size (see the module docstring).

    Args:
        spec: The env (its ``n_robots`` is replaced by each size).
        n_envs: Env copies per team size.
        team_sizes: Distinct team sizes.
        seed, monitor_path, terrains, central_state, residual: As :class:`CoreVecEnv`'s.

    Raises:
        ValueError: For fewer than two sizes, or sizes whose observations differ in length
            (``n_obs_teammates`` unset or above the smallest team's ``n - 1``).
    """

    def __init__(
        self, spec: EnvSpec, n_envs: int, team_sizes: Sequence[int], *, seed: int | None = None,
        monitor_path: str | Path | None = None, terrains: Mapping[str, Any] | None = None,
        central_state: bool = False, residual: bool = False,
    ) -> None:  # fmt: skip
        sizes = [int(n) for n in team_sizes]
        if len(sizes) < 2 or len(set(sizes)) != len(sizes):
            raise ValueError(f"team_sizes={sizes} is invalid: give two or more distinct sizes")
        self.groups: list[CoreVecEnv] = []
        for g, n in enumerate(sizes):
            mon = None
            if monitor_path is not None:
                path = Path(monitor_path)
                mon = path.with_name(f"{path.stem}_{n}robots{path.suffix}")
            self.groups.append(CoreVecEnv(
                EnvSpec(spec.scenario, {**spec.overrides, "n_robots": n}), n_envs,
                seed=None if seed is None else seed + g * n_envs, monitor_path=mon,
                terrains=terrains, central_state=central_state, residual=residual,
            ))  # fmt: skip
        dims = {grp.obs_dim for grp in self.groups}
        if len(dims) != 1:
            raise ValueError(
                f"team_sizes={sizes}: the observation lengths differ ({sorted(dims)}); set "
                "env.n_obs_teammates to at most the smallest team's size - 1"
            )
        self.spec, self.team_sizes, self.n_max = spec, sizes, max(sizes)
        self.obs_dim = dims.pop()
        self.central_state = bool(central_state)
        self._bounds = np.cumsum([0] + [grp.num_envs for grp in self.groups])
        first = self.groups[0].observation_space
        assert isinstance(first, spaces.Box)
        size = self.obs_dim
        if central_state:
            size += self.groups[0].venv.layout.state_size + 5 * (self.n_max - sizes[0]) + sizes[0]
        space = spaces.Box(float(first.low.min()), float(first.high.max()), (size,), np.float32)
        super().__init__(int(self._bounds[-1]), space, self.groups[0].action_space)
        self._actions: NDArray[Any] | None = None

    def _pad(self, g: int, obs: F32) -> F32:
        """Group ``g``'s (..., D [+ S_n]) observations in the mix's layout."""
        if not self.central_state:
            return obs
        d = self.obs_dim
        state = pad_team_state(obs[..., d:], self.team_sizes[g], self.n_max)
        return np.concatenate([obs[..., :d], state], axis=-1)

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Seed the next reset: copy ``i`` of group ``g`` gets ``seed + g * n_envs + i``."""
        out: list[int | None] = []
        for g, grp in enumerate(self.groups):
            out += grp.seed(None if seed is None else seed + g * grp.n_envs)
        return out

    def reset(self) -> F32:
        """Reset every copy of every group."""
        return np.concatenate([self._pad(g, grp.reset()) for g, grp in enumerate(self.groups)])

    def step_async(self, actions: NDArray[Any]) -> None:
        """Remember the actions for :meth:`step_wait`."""
        self._actions = np.asarray(actions)

    def step_wait(self) -> VecEnvStepReturn:
        """Step every group (each in one call on its core); auto-reset finished copies."""
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        obs, rewards, dones, infos = [], [], [], []
        for g, grp in enumerate(self.groups):
            lo, hi = self._bounds[g], self._bounds[g + 1]
            o, r, d, inf = grp.step(actions[lo:hi])
            if self.central_state:
                for i in np.flatnonzero(d):
                    inf[i]["terminal_observation"] = self._pad(g, inf[i]["terminal_observation"])
            obs.append(self._pad(g, np.asarray(o, dtype=np.float32)))
            rewards.append(r)
            dones.append(d)
            infos += inf
        return np.concatenate(obs), np.concatenate(rewards), np.concatenate(dones), infos

    def close(self) -> None:
        """Close every group's episode book."""
        for grp in self.groups:
            grp.close()

    def _owner(self, indices: VecEnvIndices) -> list[CoreVecEnv]:
        return [self.groups[int(np.searchsorted(self._bounds, i, side="right")) - 1]
                for i in self._get_indices(indices)]  # fmt: skip

    def get_images(self) -> Sequence[NDArray[np.uint8] | None]:
        """No frames (as :meth:`CoreVecEnv.get_images`)."""
        return [None] * self.num_envs

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """``getattr`` on the vector env of each sub-environment's group."""
        return [getattr(grp.venv, attr_name) for grp in self._owner(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """``setattr`` on the vector env of each sub-environment's group."""
        for grp in {id(g): g for g in self._owner(indices)}.values():
            setattr(grp.venv, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:  # fmt: skip
        """Call a vector-env method once per group; its result repeated per sub-environment."""
        owners = self._owner(indices)
        done = {id(g): getattr(g.venv, method_name)(*method_args, **method_kwargs)
                for g in {id(g): g for g in owners}.values()}  # fmt: skip
        return [done[id(g)] for g in owners]

    def env_is_wrapped(self, wrapper_class: type[Any], indices: VecEnvIndices = None) -> list[bool]:
        """Always False."""
        return [False for _ in self._get_indices(indices)]
