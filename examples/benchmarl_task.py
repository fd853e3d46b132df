"""A BenchMARL task for ``wisar_v0`` and a short MAPPO experiment on it.

BenchMARL tasks are an enum (:class:`WisarTask`, one member per scenario) plus a
:class:`~benchmarl.environments.common.TaskClass` that builds the TorchRL env
(:class:`WisarTaskClass`, through ``PettingZooWrapper``) and names its specs. Every robot is in
one group (``"robot"``), so BenchMARL's parameter sharing shares one network across the team.

    python examples/benchmarl_task.py --frames 100000 --algorithm ippo
"""

from __future__ import annotations

import argparse
import copy
import tempfile
from collections.abc import Callable
from typing import Any

from benchmarl.algorithms import IppoConfig, MappoConfig
from benchmarl.environments.common import Task, TaskClass
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig
from torchrl.data import Composite
from torchrl.envs import EnvBase
from torchrl.envs.libs.pettingzoo import PettingZooWrapper

import wisar_env


class WisarTaskClass(TaskClass):
    """How BenchMARL builds a ``wisar_v0`` env; ``config`` holds config overrides by name."""

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        overrides = copy.deepcopy(self.config)
        scenario = self.name.lower()
        return lambda: PettingZooWrapper(
            env=wisar_env.parallel_env(scenario, **overrides),
            categorical_actions=False,
            seed=seed,
            device=device,
        )

    def supports_continuous_actions(self) -> bool:
        return True  # (dx, dy) heading vectors

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        return int(wisar_env.make_config(self.name.lower(), **self.config).max_steps)

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def _only(self, env: EnvBase, key: str) -> Composite | None:
        spec = env.observation_spec.clone()
        for group in self.group_map(env):
            for k in list(spec[group].keys()):
                if k != key:
                    del spec[group][k]
            if spec[group].is_empty():
                del spec[group]
        return None if spec.is_empty() else spec

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = self._only(env, "observation")
        assert spec is not None
        return spec

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def state_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec

    @staticmethod
    def env_name() -> str:
        return "wisar"


class WisarTask(Task):
    """``wisar_v0`` scenarios as BenchMARL tasks."""

    TINY = None
    PAPER_EXAMPLE = None
    JACKSBORO = None

    @staticmethod
    def associated_class() -> type[WisarTaskClass]:
        return WisarTaskClass


def main(argv: list[str] | None = None) -> Experiment:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=240, help="env frames to train on")
    parser.add_argument("--algorithm", choices=["mappo", "ippo"], default="mappo")
    parser.add_argument("--out", default=None, help="experiment folder (default: a temp dir)")
    args = parser.parse_args(argv)

    task = WisarTask.TINY.get_task(config={"time_limit_s": 600.0})  # 20-step episodes
    experiment_config = ExperimentConfig.get_from_yaml()
    experiment_config.sampling_device = experiment_config.train_device = "cpu"
    experiment_config.max_n_frames = args.frames
    experiment_config.on_policy_collected_frames_per_batch = min(args.frames, 120)
    experiment_config.on_policy_n_envs_per_worker = 1
    experiment_config.on_policy_minibatch_size = 60
    experiment_config.on_policy_n_minibatch_iters = 1
    experiment_config.evaluation = False
    experiment_config.render = False
    experiment_config.loggers = []
    experiment_config.checkpoint_interval = 0
    experiment_config.checkpoint_at_end = False
    experiment_config.save_folder = args.out or tempfile.mkdtemp(prefix="benchmarl_wisar_")
    algorithm = (MappoConfig if args.algorithm == "mappo" else IppoConfig).get_from_yaml()
    experiment = Experiment(
        task=task,
        algorithm_config=algorithm,
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=experiment_config,
    )
    experiment.run()
    print(f"{args.algorithm} on {task}: {experiment.total_frames} frames, "
          f"{experiment.n_iters_performed} iterations")  # fmt: skip
    return experiment


if __name__ == "__main__":
    main()
