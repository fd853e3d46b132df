"""The benchmark's tasks as BenchMARL tasks on the native batched env, and a command to train.

:class:`WisarTask` has one member per task of ``baselines.evaluation.benchmark.TASKS`` that
plays a grid (``paper-19`` is ``PAPER_19``, ``team-10`` ``TEAM_10``, ...); its
:class:`WisarTaskClass` builds :class:`wisar_env.torchrl.WisarEnv` with ``num_envs`` searches,
so BenchMARL steps them as it steps VMAS (one batched env, no ``SerialEnv``). The team is one
group (``"agents"``) and ``"state"`` is the team state, which MAPPO's critic reads.

A task's settings are the registry's (its scenario, team size and terrains), so there is one
place for them: ``WisarTask.PAPER_19.get_task()`` needs no YAML. ``get_from_yaml(path)``
reads a YAML of config overrides on top (``time_limit_s: 1200``, ...), and
``get_task(config={...})`` takes them as a dict.

Train from one command (BenchMARL's own configs for the algorithm, the model and the
experiment, with the sizes below)::

    python -m training.benchmarl_task --task paper-19 --algorithm mappo --frames 2000000

Needs the ``benchmarl`` extra (``pip install -e ".[benchmarl]"``).
"""

from __future__ import annotations

import argparse
import copy
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

import wisar_env
from baselines.evaluation.benchmark import TASKS, BenchTask
from wisar_env.torchrl import GROUP, WisarEnv

__all__ = ["WisarTask", "WisarTaskClass", "main"]


def bench_task(name: str) -> BenchTask:
    """The registry's task of a member name (``PAPER_19`` -> ``paper-19``)."""
    return TASKS[name.lower().replace("_", "-")]


def task_overrides(task: BenchTask, config: dict[str, Any]) -> dict[str, Any]:
    """The env's config overrides: the task's team size and terrains, then ``config``."""
    out: dict[str, Any] = dict(task.overrides())
    if task.terrains:
        out["terrain_seeds"] = list(task.terrains)
    return {**out, **copy.deepcopy(config)}


class WisarTaskClass(TaskClass):
    """How BenchMARL builds a task's env: ``num_envs`` searches of one batched env."""

    def get_env_fun(
        self, num_envs: int, continuous_actions: bool, seed: int | None, device: Any
    ) -> Callable[[], EnvBase]:
        task = bench_task(self.name)
        kw = task_overrides(task, self.config)
        if not continuous_actions:
            kw["action_type"] = "discrete"
        return lambda: WisarEnv(num_envs=num_envs, scenario=task.scenario, seed=seed,
                                device=device, **kw)  # fmt: skip

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return True

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        task = bench_task(self.name)
        return int(
            wisar_env.make_config(task.scenario, **task_overrides(task, self.config)).max_steps
        )

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        n = env.full_action_spec_unbatched[GROUP, "action"].shape[0]
        return {GROUP: [f"robot_{i}" for i in range(n)]}

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched
        return Composite({GROUP: Composite({"observation": spec[GROUP, "observation"]},
                                           shape=spec[GROUP].shape)})  # fmt: skip

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.full_observation_spec_unbatched["state"]})

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    @staticmethod
    def env_name() -> str:
        return "wisar"


class WisarTask(Task):
    """The benchmark's grid tasks (``baselines.evaluation.benchmark.TASKS``) for BenchMARL."""

    PAPER_19 = None
    TEAM_10 = None
    TEAM_6 = None
    TEAM_4 = None
    TEAM_30 = None
    TEAM_50 = None
    UNSEEN_TERRAIN = None
    REAL_TERRAIN = None

    @staticmethod
    def associated_class() -> type[WisarTaskClass]:
        return WisarTaskClass

    def get_task(self, config: dict[str, Any] | None = None) -> TaskClass:
        """The task with ``config`` overrides on the registry's settings (none: as registered)."""
        return WisarTaskClass(name=self.name, config=dict(config or {}))

    def get_from_yaml(self, path: str | None = None) -> TaskClass:
        """The task with the overrides of the YAML file ``path`` (None: the registry's alone)."""
        if path is None:
            return self.get_task()
        import yaml

        with open(path, encoding="utf-8") as f:
            data = yaml.safe_load(f) or {}
        if not isinstance(data, dict):
            raise ValueError(f"{path}: a task file is a mapping of config overrides, got "
                             f"{type(data).__name__}")  # fmt: skip
        return self.get_task(data)

    @staticmethod
    def env_name() -> str:
        return "wisar"


def main(argv: list[str] | None = None) -> Any:
    """Train a BenchMARL algorithm on a task (``--help``); returns the experiment."""
    import yaml
    from benchmarl.algorithms import IppoConfig, MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models import GruConfig, MlpConfig, SequenceModelConfig

    members: Any = WisarTask  # an Enum (typed Any where BenchMARL is not installed)
    names = [m.name.lower().replace("_", "-") for m in members]
    ap = argparse.ArgumentParser(prog="python -m training.benchmarl_task",
                                 description=__doc__.split("\n\n")[0])  # fmt: skip
    ap.add_argument("--task", choices=names, default="paper-19", help="the benchmark task")
    ap.add_argument("--algorithm", choices=["mappo", "ippo"], default="mappo")
    ap.add_argument("--model", choices=["mlp", "gru"], default="mlp",
                    help="the actor: BenchMARL's MLP, or a GRU then an MLP (memory)")  # fmt: skip
    ap.add_argument("--frames", type=int, default=2_000_000, help="env frames to train on")
    ap.add_argument("--envs", type=int, default=64, help="searches stepped together")
    ap.add_argument("--frames-per-batch", type=int, default=None,
                    help="frames collected per iteration (default: envs x 60)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                    help="a config override of the task (repeatable)")  # fmt: skip
    ap.add_argument("--out", default=None, help="experiment folder (default: a temp dir)")
    args = ap.parse_args(argv)
    if args.frames < 1 or args.envs < 1 or (args.frames_per_batch is not None
                                             and args.frames_per_batch < 1):  # fmt: skip
        ap.error("--frames, --envs and --frames-per-batch must be >= 1")
    overrides: dict[str, Any] = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r} is invalid: must be FIELD=VALUE")
        overrides[key] = yaml.safe_load(value)  # 600 an int, [1, 2] a list, x a string
    task = members[args.task.upper().replace("-", "_")].get_task(overrides)
    per_batch = args.frames_per_batch or args.envs * 60
    cfg = ExperimentConfig.get_from_yaml()
    cfg.sampling_device = cfg.train_device = "cpu"
    cfg.max_n_frames = args.frames
    cfg.on_policy_collected_frames_per_batch = min(per_batch, args.frames)
    cfg.on_policy_n_envs_per_worker = args.envs
    cfg.on_policy_minibatch_size = min(cfg.on_policy_minibatch_size,
                                       cfg.on_policy_collected_frames_per_batch)  # fmt: skip
    cfg.evaluation = False
    cfg.render = False
    cfg.loggers = []
    cfg.checkpoint_interval = 0
    if args.out:
        Path(args.out).mkdir(parents=True, exist_ok=True)  # BenchMARL makes only the last level
    cfg.save_folder = args.out or tempfile.mkdtemp(prefix="benchmarl_wisar_")
    algorithm = (MappoConfig if args.algorithm == "mappo" else IppoConfig).get_from_yaml()
    actor: Any = MlpConfig.get_from_yaml()
    if args.model == "gru":
        actor = SequenceModelConfig(model_configs=[GruConfig.get_from_yaml(), actor],
                                    intermediate_sizes=[64])  # fmt: skip
    experiment = Experiment(task=task, algorithm_config=algorithm, model_config=actor,
                            critic_model_config=MlpConfig.get_from_yaml(), seed=args.seed,
                            config=cfg)  # fmt: skip
    experiment.run()
    print(f"{args.algorithm} on {args.task}: {experiment.total_frames} frames, "
          f"{experiment.n_iters_performed} iterations, in {cfg.save_folder}")  # fmt: skip
    return experiment


if __name__ == "__main__":
    main()
