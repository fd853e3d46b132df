"""The paper's basic motion strategy as a teacher beside a training env's searches.

A :class:`Teacher` runs :class:`~baselines.policies.basic_motion_batch.BatchBasicMotion` on the
searches of a :class:`wisar_env.vector.VectorEnv` while something else drives them: at every
step it says what basic motion would do *from the state the searches are in*, its memory (curve
assignments, modes, detours) following the trajectory actually played. That one object serves
both ways of starting learning from the strategy:

* a **residual** policy (:class:`training.core_vec_env.CoreVecEnv` with ``residual=True``)
  acts ``teacher + correction`` and sees the teacher's action in its observation;
* **imitation** (:mod:`training.imitation`) labels the learner's own states with the teacher's
  actions (DAgger relabelling).

The teacher sees only the team's view (:func:`wisar_env.core.view.team_view`), as basic motion
does in the evaluator; a search it shadows from its first step acts exactly as basic motion
alone would when its actions are the ones played (tested).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from wisar_env.core.view import team_view

__all__ = ["TEACHERS", "Teacher", "with_teacher"]

F32 = NDArray[np.float32]

#: The scripted policies a learner may start from (``policy.residual`` / imitation).
TEACHERS = ("basic_motion",)


class Teacher:
    """Basic motion's actions for the current states of a vector env's searches.

    Args:
        venv: The vector env (its searches are shadowed; it must be reset before
            :meth:`start`).
        name: The scripted policy (one of :data:`TEACHERS`).

    Raises:
        ValueError: For another name, or discrete actions.
    """

    def __init__(self, venv: Any, name: str = "basic_motion") -> None:
        from baselines import make_policy

        if name not in TEACHERS:
            raise ValueError(f"teacher={name!r} is invalid: must be one of {TEACHERS}")
        if venv.config.robots.action_type != "continuous":
            raise ValueError("a teacher needs action_type='continuous'")
        self.venv = venv
        self.name = name
        scalar: list[Any] = [make_policy(name) for _ in range(venv.num_envs)]
        self._policy = scalar[0].batched(scalar)  # BatchBasicMotion: restart() is its own
        self._episodes = 0

    def _seeds(self, k: int) -> list[int]:
        """Per-episode seeds of the policy's own set-up hook (basic motion draws nothing)."""
        out = list(range(self._episodes, self._episodes + k))
        self._episodes += k
        return out

    def start(self) -> F32:
        """Start every search (after ``venv.reset``); its (B, n, 2) actions now."""
        view = team_view(self.venv.params, self.venv.state)
        self._policy.start(view, self.venv.config, self._seeds(self.venv.num_envs))
        return self._act(view, np.ones(self.venv.num_envs, dtype=bool))

    def final(self, done: NDArray[np.bool_]) -> F32:
        """(B, n, 2) its actions at the last states of the searches ``done`` that the last
        step ended (``venv.final_state``; zeros elsewhere), before :meth:`step` restarts them."""
        return self._act(team_view(self.venv.params, self.venv.final_state), done)

    def step(self, done: NDArray[np.bool_]) -> F32:
        """After a ``venv.step``: restart the searches ``done`` that were auto-reset; its
        (B, n, 2) actions in the states the searches are in now."""
        view = team_view(self.venv.params, self.venv.state)
        rows = np.flatnonzero(done)
        if rows.size:
            self._policy.restart(view, self._seeds(rows.size), rows)
        return self._act(view, np.ones(self.venv.num_envs, dtype=bool))

    def _act(self, view: Any, live: NDArray[np.bool_]) -> F32:
        return np.asarray(self._policy.act(view, live), dtype=np.float32)


def with_teacher(obs: NDArray[Any], teacher: NDArray[Any]) -> F32:
    """(..., D + 2) observations with the teacher's action appended (a residual policy's
    input)."""
    return np.concatenate([obs, teacher], axis=-1).astype(np.float32, copy=False)
