"""A trained PPO checkpoint as an evaluator policy (``make_policy("ppo:PATH")``).

:class:`PPOPolicy` is the policy source ``ppo`` of the ``wisar_env.policies`` entry-point
group (pyproject.toml; :class:`baselines.PolicySource`): ``baselines`` finds it there, and
never imports this package.

The evaluator (:mod:`baselines.evaluate`) calls ``policy.reset(env, seed)`` after each
``env.reset`` and ``policy.act(observations, env)`` every step. All live robots share the one
network (parameter sharing), so their observations go through ``model.predict`` as one batch.
A recurrent model (sb3-contrib's ``RecurrentPPO``, or our GRU) carries each robot's memory from
step to step, from zeros at every episode start. A residual model (``residual_of``, :mod:`training.
teacher`) runs basic motion beside it: it reads the teacher's action after its observation and
the robots play ``teacher + its action``.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from baselines.contract import Batchable, BatchPolicy, as_batch
from baselines.evaluation.tasks import RunEnv
from training.checkpoint import checkpoint_env_spec, checkpoint_kind, load_checkpoint
from training.env_spec import EnvSpec
from wisar_env._optional import require_extra
from wisar_env.config import EnvConfig
from wisar_env.core.view import TeamViewBatch

__all__ = ["BatchPPOPolicy", "PPOPolicy"]


class PPOPolicy:
    """Deterministic actions of a stable-baselines3 PPO model for every robot.

    Attributes:
        name: ``"ppo:<path>"`` (the evaluator's table label).
        model: The rebuilt ``stable_baselines3`` ``ActorCriticPolicy`` (its ``predict`` is
            what ``PPO.predict`` calls).
        env_spec: The env the model was trained on (None if the checkpoint names none).
        num_timesteps: Agent-steps the model was trained for.
        deterministic: Use the mean action (True) or sample.
    """

    def __init__(
        self,
        model: Any,
        name: str = "ppo",
        env_spec: EnvSpec | None = None,
        deterministic: bool = True,
    ) -> None:
        self.model = model
        self.name = name
        self.env_spec = env_spec
        self.deterministic = deterministic
        self.num_timesteps = 0
        self._checked: int | None = None
        self._memory: Any = None  # a recurrent model's memory of the episode's robots
        self._teacher: Any = None  # a residual model's basic motion in the episode's env

    @classmethod
    def load(
        cls, path: str | Path, *, threads: int | None = 1, allow_sb3_zip: bool = False
    ) -> PPOPolicy:
        """Load a checkpoint (:mod:`training.checkpoint`) without running code from it.

        Args:
            path: A run folder (``model.json`` + ``model.pt``), a ``.json``/``.pt`` file or
                their stem; a stable-baselines3 ``.zip`` only with ``allow_sb3_zip``.
            threads: ``torch.set_num_threads`` (1 by default: evaluation batches are small and
                the evaluator runs one process per core); None leaves torch's setting.
            allow_sb3_zip: Accept an SB3 zip, which is unpickled (trusted files only).

        Raises:
            FileNotFoundError: If there is no checkpoint at ``path``.
            ValueError: If the checkpoint is invalid, or an SB3 zip is refused.
            MissingExtraError: Without the ``train`` extra (torch, stable-baselines3).
        """
        require_extra("train", "ppo: policies")
        ck = load_checkpoint(path, allow_sb3_zip=allow_sb3_zip, threads=threads)
        if ck.env_spec is None:
            warnings.warn(f"checkpoint {path} names no env; cannot check the env", stacklevel=2)
        policy = cls(ck.policy, name=f"ppo:{path}", env_spec=ck.env_spec)
        policy.num_timesteps = ck.num_timesteps
        return policy

    @staticmethod
    def saved_env(path: str | Path) -> RunEnv | None:
        """The env saved with the checkpoint at ``path`` (None: it names none), read from its
        JSON alone (no torch; :func:`training.checkpoint.checkpoint_env_spec`).

        Raises:
            FileNotFoundError: If there is no checkpoint at ``path``.
            ValueError: If the description is not valid JSON or its env record is invalid.
        """
        spec = checkpoint_env_spec(path)
        return None if spec is None else RunEnv.of(spec.scenario, spec.overrides)

    @staticmethod
    def kind(path: str | Path) -> str:
        """``"learned, pure"`` or ``"learned, residual over basic_motion"``, read from the
        checkpoint's JSON alone (:func:`training.checkpoint.checkpoint_kind`)."""
        return f"learned, {checkpoint_kind(path)}"

    def deployment(self, config: Any, seed: int) -> None:
        """None: the learned team starts where the env deploys it, as in training."""
        return None

    def reset(self, env: Any, seed: int) -> None:
        """Check (once per env) that the env matches the model's spaces and training env.

        Raises:
            ValueError: If the observation or action shape differs from the model's.
        """
        self._memory = None
        if self.residual_of is not None:
            from baselines import make_policy

            self._teacher = make_policy(self.residual_of)
            self._teacher.reset(env, seed)
        raw = env.unwrapped
        if self._checked == id(raw):
            return
        agent = raw.possible_agents[0]
        obs_shape = raw.observation_space(agent).shape
        obs_shape = (obs_shape[0] + self.teacher_dims,)
        act_space = raw.action_space(agent)
        if obs_shape != self.actor_shape:
            raise ValueError(
                f"{self.name}: observation shape {obs_shape} of the env differs from the model's "
                f"{self.actor_shape}; evaluate on the training env "
                f"({self.env_spec})"
            )
        if type(act_space) is not type(self.model.action_space):
            raise ValueError(f"{self.name}: action space {act_space} differs from the model's")
        if self.env_spec is not None:
            trained = self.env_spec.make().unwrapped.config.as_dict()
            here = raw.config.as_dict()
            diff = sorted(
                f"{sub}.{k}"
                for sub in trained
                for k in trained[sub]
                if sub != "reward" and str(trained[sub][k]) != str(here[sub].get(k))
            )
            if diff:
                warnings.warn(
                    f"{self.name}: the env differs from the training env in {diff}",
                    stacklevel=2,
                )
        self._checked = id(raw)

    def act(
        self, observations: dict[str, NDArray[np.float32]], env: Any
    ) -> dict[str, NDArray[Any]]:
        """Actions of every live agent, predicted as one batch."""
        agents = [a for a in env.agents if a in observations]
        if not agents:
            return {}
        obs = np.stack([observations[a] for a in agents])
        if self._teacher is None:
            return dict(zip(agents, self.predict(obs), strict=True))
        taught = self._teacher.act(observations, env)
        t = np.stack([taught[a] for a in agents]).astype(np.float32)
        actions = t + np.asarray(self.predict(np.concatenate([obs, t], axis=1)), np.float32)
        return dict(zip(agents, actions, strict=True))

    @property
    def residual_of(self) -> str | None:
        """The scripted policy a residual model corrects (None: a pure policy)."""
        return getattr(self.model, "residual_of", None)

    @property
    def teacher_dims(self) -> int:
        """Entries the teacher's action adds to the env's observation (2 for a residual)."""
        return 0 if self.residual_of is None else 2

    @property
    def actor_shape(self) -> tuple[int, ...]:
        """The observation shape the actor reads (a centralised critic's model also takes
        the team state, which acting does not need)."""
        obs_dim = getattr(self.model, "obs_dim", None)
        return tuple(self.model.observation_space.shape) if obs_dim is None else (int(obs_dim),)

    @property
    def recurrent(self) -> bool:
        """Whether the model carries a memory from step to step (an LSTM, RecurrentPPO's, or a
        GRU, :class:`training.gru_policy.GRUPolicy`)."""
        return hasattr(self.model, "lstm_actor") or bool(getattr(self.model, "recurrent", False))

    def predict(self, obs: NDArray[np.float32]) -> NDArray[Any]:
        """(m, 2) actions of ``m`` robots' observations (m, D) (zeros stand in for the team
        state of a centralised critic: the actor never reads it); a recurrent model continues
        the episode's memory (:meth:`reset` starts it afresh)."""
        actions, self._memory = self.step(obs, self._memory)
        return actions

    def step(self, obs: NDArray[np.float32], memory: Any = None) -> tuple[NDArray[Any], Any]:
        """(m, 2) actions and the memory after them (None for a feed-forward model);
        ``memory`` is the state of the same ``m`` robots after their previous step (None: an
        episode start)."""
        full = self.model.observation_space.shape[0]
        if obs.shape[1] != full:
            obs = np.concatenate([obs, np.zeros((obs.shape[0], full - obs.shape[1]), obs.dtype)],
                                 axis=1)  # fmt: skip
        if not self.recurrent:
            actions, _ = self.model.predict(obs, deterministic=self.deterministic)
            return np.asarray(actions), None
        actions, memory = self.model.predict(obs, state=memory, deterministic=self.deterministic)
        return np.asarray(actions), memory

    def batched(self, policies: Sequence[Batchable]) -> BatchPPOPolicy:
        """The batched version (:func:`baselines.evaluation.batch.run_batch`): one ``predict`` for
        every robot of every search (``policies`` are this policy's copies, one per search)."""
        return BatchPPOPolicy(self)


class BatchPPOPolicy:
    """:class:`PPOPolicy` over ``B`` searches of the batched core: it reads the robots'
    observations (``observe = True``: :func:`~baselines.evaluation.batch.run_batch` passes the (B,
    n, D) array of :func:`wisar_env.core.observe.observe_batch`), never the simulator."""

    observe = True

    def __init__(self, policy: PPOPolicy) -> None:
        self.policy = policy
        self.name = policy.name
        self._memory: Any = None  # a recurrent model's memory of every robot
        self._teacher: BatchPolicy | None = None  # a residual's basic motion, every search

    def start(self, view: TeamViewBatch, config: EnvConfig, seeds: Sequence[int]) -> None:
        """Check that the scenario's observation size is the model's.

        Raises:
            ValueError: If it differs (evaluate on the training env).
        """
        from wisar_env.core.observe import ObservationLayout

        size = ObservationLayout.from_config(config).size + self.policy.teacher_dims
        want = self.policy.actor_shape
        if (size,) != want:
            raise ValueError(
                f"{self.name}: observation shape ({size},) of the env differs from the "
                f"model's {want}; evaluate on the training env ({self.policy.env_spec})"
            )
        if config.robots.action_type != "continuous":
            raise ValueError(f"{self.name}: the batched evaluator needs continuous actions")
        self._memory = None
        teacher = self.policy.residual_of
        if teacher is not None:
            from baselines import make_policy

            self._teacher = as_batch([make_policy(teacher) for _ in seeds])
            self._teacher.start(view, config, seeds)

    def act(
        self, view: TeamViewBatch, live: NDArray[np.bool_], obs: NDArray[np.float32] | None = None
    ) -> NDArray[np.float32]:
        """(B, n, 2) deterministic actions (zeros for the searches that have ended; a
        recurrent model steps every robot, so each keeps its own memory; a residual
        one adds its action to the teacher's).

        Raises:
            ValueError: Without ``obs`` (the evaluator passes them: ``observe = True``).
        """
        if obs is None:
            raise ValueError(f"{self.name}: act() needs the robots' observations (observe)")
        if self._teacher is None:
            return self._act(live, obs)
        taught = np.asarray(self._teacher.act(view, live), dtype=np.float32)
        out = self._act(live, np.concatenate([obs, taught], axis=2))
        return np.where(live[:, None, None], taught + out, 0.0).astype(np.float32)

    def _act(self, live: NDArray[np.bool_], obs: NDArray[np.float32]) -> NDArray[np.float32]:
        b, n, d = obs.shape
        out = np.zeros((b, n, 2), dtype=np.float32)
        idx = np.flatnonzero(live)
        if self.policy.recurrent:
            act, self._memory = self.policy.step(obs.reshape(-1, d), self._memory)
            out[idx] = np.asarray(act, dtype=np.float32).reshape(b, n, 2)[idx]
        elif idx.size:
            act = self.policy.predict(obs[idx].reshape(-1, d))
            out[idx] = np.asarray(act, dtype=np.float32).reshape(idx.size, n, 2)
        return out
