"""A native batched TorchRL env: ``B`` searches of the batched core as one ``EnvBase``.

:class:`WisarEnv` is to ``wisar_env`` what TorchRL's ``VmasEnv`` is to VMAS: one env whose
``batch_size`` is ``[num_envs]``, its tensors carrying the searches first and, in the
``"agents"`` group, the robots second. It drives a :class:`~wisar_env.vector.VectorEnv` (the
same seeds, draws and numbers: search ``i``'s first episode is ``WisarEnv.reset(seed=seed +
i)`` of the PettingZoo env) without its auto-reset: a search that ends reports ``done`` and
stays as it ended until TorchRL resets it, by the ``"_reset"`` mask its collectors and
``step_and_maybe_reset`` pass (TorchRL's convention).

Keys (``B`` searches, ``n`` robots, ``D`` the observation size, ``S`` the team state's)::

    ("agents", "observation")  (B, n, D) float32   each robot's observation (docs/env.md)
    ("agents", "action")       (B, n, 2) float32   in [-1, 1]² (continuous actions), or
                               (B, n) int64        one of 9 moves (action_type="discrete")
    ("agents", "reward")       (B, n, 1) float32   each robot's reward
    "state"                    (B, S) float32      the team state (a centralised critic's)
    "done", "terminated", "truncated"  (B, 1) bool (found / time up)
    "found", "time_s"          (B, 1)              the search's outcome and clock, s

    from wisar_env.torchrl import WisarEnv
    from torchrl.envs.utils import check_env_specs

    env = WisarEnv(num_envs=256, scenario="paper_example", seed=0)
    check_env_specs(env)
    rollout = env.rollout(100, break_when_any_done=False)  # ended searches restart

Only this module needs torch and TorchRL (the ``torchrl`` extra); ``import wisar_env`` does
not import it. The tensors live on ``device`` (the core runs on the CPU; a GPU device gets
copies).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from wisar_env._jit import set_threads
from wisar_env.config import EnvConfig
from wisar_env.vector import VectorEnv

__all__ = ["GROUP", "WisarEnv"]

#: The agents' group (VMAS's name): every robot is one agent of it.
GROUP = "agents"


class WisarEnv(EnvBase):
    """``num_envs`` searches of one scenario as a TorchRL env with ``batch_size=[num_envs]``.

    Args:
        num_envs: ``B``, the searches stepped together (>= 1).
        scenario: A scenario name or config.
        seed: Search ``i``'s first episode is the PettingZoo env's ``reset(seed=seed + i)``,
            its next ones its child seeds' (None: fresh entropy). A later full reset moves every
            search on to its next episode (it does not replay the first ones); ``set_seed(s)``
            makes each search's next episode seed ``s + i``'s, whether a full reset or
            TorchRL's ``"_reset"`` mask starts it (so ``collector.set_seed`` works).
        device: Where the tensors live (the core computes on the CPU).
        num_threads: Threads of the core's kernels (results do not depend on it).
        **overrides: Config fields by name (``n_robots=6``, ...), as ``wisar_env.vector_env``.
    """

    def __init__(
        self, num_envs: int = 1, scenario: str | EnvConfig = "paper_example", *,
        seed: int | None = None, device: torch.device | str = "cpu", num_threads: int | None = 1,
        **overrides: Any,
    ) -> None:  # fmt: skip
        self.venv = VectorEnv(num_envs, scenario, seed=seed, num_threads=num_threads, **overrides)
        super().__init__(batch_size=torch.Size([num_envs]), device=device)
        self.n_agents = self.venv.n_agents
        self.discrete = self.venv.config.robots.action_type == "discrete"
        self._make_specs()

    @property
    def config(self) -> EnvConfig:
        """The scenario."""
        return self.venv.config

    def _make_specs(self) -> None:
        b, n = self.batch_size[0], self.n_agents
        d, s = self.venv.layout.size, self.venv.layout.state_size
        dev = self.device
        action = (
            Categorical(9, shape=(b, n), dtype=torch.int64, device=dev)
            if self.discrete
            else Bounded(-1.0, 1.0, shape=(b, n, 2), dtype=torch.float32, device=dev)
        )
        self.observation_spec = Composite(
            {
                GROUP: Composite(
                    {"observation": Unbounded((b, n, d), dtype=torch.float32, device=dev)},
                    shape=(b, n), device=dev,
                ),
                "state": Unbounded((b, s), dtype=torch.float32, device=dev),
                "found": Categorical(2, shape=(b, 1), dtype=torch.bool, device=dev),
                "time_s": Unbounded((b, 1), dtype=torch.float64, device=dev),
            },
            shape=(b,), device=dev,
        )  # fmt: skip
        self.action_spec = Composite(
            {GROUP: Composite({"action": action}, shape=(b, n), device=dev)},
            shape=(b,), device=dev,
        )  # fmt: skip
        self.reward_spec = Composite(
            {GROUP: Composite({"reward": Unbounded((b, n, 1), dtype=torch.float32, device=dev)},
                              shape=(b, n), device=dev)},
            shape=(b,), device=dev,
        )  # fmt: skip
        flag = Categorical(2, shape=(b, 1), dtype=torch.bool, device=dev)
        self.done_spec = Composite(
            {"done": flag, "terminated": flag.clone(), "truncated": flag.clone()},
            shape=(b,), device=dev,
        )  # fmt: skip

    # ------------------------------------------------------------------ TorchRL's hooks
    def _set_seed(self, seed: int | None) -> None:
        """Each search's next episode is seed ``seed + i``'s (then its child seeds')."""
        self.venv.reseed(seed)  # refuses a bad seed before changing anything

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        shell, b = self.venv.shell, self.batch_size[0]
        set_threads(self.venv.num_threads)  # the setting is the process's
        if self.venv.state is None:
            self.venv.reset()  # the constructor's seed or set_seed's (VectorEnv.reseed)
            obs, team = shell.observe(), shell.team_states()
        else:  # every search (a full reset) or the masked ones move on to their next episode
            idx = np.arange(b) if mask is None else np.flatnonzero(mask.reshape(-1).cpu().numpy())
            fresh = self.venv.restart(idx)
            # only the searches reset are observed: TorchRL keeps the other rows' from the step
            obs = np.zeros((b, self.n_agents, self.venv.layout.size), dtype=np.float32)
            team = np.zeros((b, self.venv.layout.state_size), dtype=np.float32)
            if fresh is not None:
                obs[idx], team[idx] = shell.observe(fresh), shell.team_states(fresh)
        state = self.venv.state
        assert state is not None
        return self._out(obs, team, state, np.zeros(b, dtype=bool), np.zeros(b, dtype=bool), None)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        set_threads(self.venv.num_threads)
        act = tensordict.get((GROUP, "action")).detach().cpu().numpy()
        out = self.venv.shell.step(self.venv.velocities(act))
        state = self.venv.state
        assert state is not None and out.observations is not None
        team = self.venv.shell.team_states(state)
        return self._out(out.observations, team, state, out.terminated, out.truncated,
                         out.rewards)  # fmt: skip

    def _out(self, obs: np.ndarray, team: np.ndarray, state: Any, terminated: np.ndarray,
             truncated: np.ndarray, rewards: np.ndarray | None) -> TensorDict:  # fmt: skip
        """The tensordict of a reset (``rewards`` None) or a step (``team``: the team states)."""
        b, dev = self.batch_size, self.device

        def t(x: np.ndarray, dtype: torch.dtype) -> torch.Tensor:
            return torch.as_tensor(np.ascontiguousarray(x)).to(device=dev, dtype=dtype)

        agents: dict[str, torch.Tensor] = {"observation": t(obs, torch.float32)}
        if rewards is not None:
            agents["reward"] = t(rewards[..., None], torch.float32)
        done = terminated | truncated
        return TensorDict(
            {
                GROUP: TensorDict(agents, batch_size=(*b, self.n_agents), device=dev),
                "state": t(team, torch.float32),
                "found": t(state.found[:, None], torch.bool),
                "time_s": t(state.t_s[:, None], torch.float64),
                "done": t(done[:, None], torch.bool),
                "terminated": t(terminated[:, None], torch.bool),
                "truncated": t(truncated[:, None], torch.bool),
            },
            batch_size=b, device=dev,
        )  # fmt: skip
