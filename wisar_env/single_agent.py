"""A Gymnasium single-agent view of ``wisar_v1`` (for SB3's ``check_env`` and quick baselines).

The view controls one robot; the others follow a fixed rule: ``"zero"`` (stay in place) or
``"same"`` (copy the controlled robot's action). Observation, action space and reward are
those of the controlled robot (the reward is the shared team reward). It is the env of the
Gymnasium id ``wisar_env/SingleRobot-v0`` (:mod:`wisar_env.gym_ids`); until 0.2 it lived in
``training.single_agent``, which still imports it, with a deprecation warning.
"""

from __future__ import annotations

from typing import Any, Literal

import gymnasium
import numpy as np
from numpy.typing import NDArray

import wisar_env

__all__ = ["SingleAgentView"]


class SingleAgentView(gymnasium.Env[NDArray[np.float32], Any]):
    """One robot of a ``wisar_env`` parallel env as a Gymnasium env.

    Args:
        spec: The env to build: a scenario name, or anything with ``scenario`` and
            ``overrides`` (``training.env_spec.EnvSpec``).
        agent: The controlled agent.
        others: ``"zero"`` (the others stay) or ``"same"`` (they copy the action).
        render_mode: None, ``"human"`` or ``"rgb_array"`` (Gymnasium's keyword, so that
            ``gymnasium.make(..., render_mode=...)`` and its env checker work).

    Raises:
        ValueError: On an unknown agent, rule or render mode.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        spec: Any = "tiny",
        agent: str = "robot_0",
        others: Literal["zero", "same"] = "zero",
        render_mode: str | None = None,
    ) -> None:
        if others not in ("zero", "same"):
            raise ValueError(f"others={others!r} is invalid: must be 'zero' or 'same'")
        self.env_spec = spec
        scenario, overrides = (
            (spec, {}) if isinstance(spec, str) else (spec.scenario, spec.overrides)
        )
        self.par_env: Any = wisar_env.parallel_env(
            scenario, render_mode=render_mode, **dict(overrides)
        )
        if agent not in self.par_env.possible_agents:
            raise ValueError(
                f"agent={agent!r} is invalid: agents are {self.par_env.possible_agents}"
            )
        self.agent = agent
        self.others = others
        self.observation_space = self.par_env.observation_space(agent)
        self.action_space = self.par_env.action_space(agent)
        self.render_mode = self.par_env.render_mode
        discrete = isinstance(self.action_space, gymnasium.spaces.Discrete)
        self._stay: Any = 0 if discrete else np.zeros(2, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        """Reset the parallel env; the controlled robot's observation and info."""
        super().reset(seed=seed)
        obs, infos = self.par_env.reset(seed=seed, options=options)
        return obs[self.agent], infos[self.agent]

    def step(self, action: Any) -> tuple[NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """Step every robot (the others by the fixed rule)."""
        other = action if self.others == "same" else self._stay
        actions = {a: (action if a == self.agent else other) for a in self.par_env.agents}
        obs, rew, term, trunc, infos = self.par_env.step(actions)
        a = self.agent
        return obs[a], float(rew[a]), bool(term[a]), bool(trunc[a]), infos[a]

    def render(self) -> Any:
        """The parallel env's frame."""
        return self.par_env.render()

    def close(self) -> None:
        """Close the parallel env."""
        self.par_env.close()
