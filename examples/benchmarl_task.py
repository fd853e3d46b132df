"""A short BenchMARL experiment on the benchmark's tasks, on the native batched env.

``training.benchmarl_task.WisarTask`` has one member per benchmark task (``PAPER_19``,
``TEAM_10``, ``TEAM_6``, ...); BenchMARL steps its ``num_envs`` searches as one batched
TorchRL env (``wisar_env.torchrl.WisarEnv``, as it steps VMAS). Every robot is in one group
(``"agents"``), so BenchMARL's parameter sharing shares one network across the team, and
MAPPO's critic reads the team state (``"state"``).

    python examples/benchmarl_task.py --frames 100000 --algorithm ippo
"""

from __future__ import annotations

import argparse
from typing import Any

from training.benchmarl_task import main as train


def main(argv: list[str] | None = None) -> Any:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--frames", type=int, default=240, help="env frames to train on")
    parser.add_argument("--algorithm", choices=["mappo", "ippo"], default="mappo")
    parser.add_argument("--out", default=None, help="experiment folder (default: a temp dir)")
    args = parser.parse_args(argv)
    # team-6 with 20-step episodes, 4 searches at once, 120 frames an iteration
    extra = ["--out", args.out] if args.out else []
    return train(["--task", "team-6", "--algorithm", args.algorithm, "--frames",
                  str(args.frames), "--envs", "4", "--frames-per-batch", "120", "--set",
                  "time_limit_s=600", *extra])  # fmt: skip


if __name__ == "__main__":
    main()
