"""The run folder of ``wisar-train``: refusing or clearing it, the logger, the model files.

:func:`prepare_out` refuses a non-empty ``--out`` unless resuming or overwriting; the SB3 logger
appends to ``progress.csv``; checkpoints are saved in the safe format of
:mod:`training.checkpoint`. Used by :mod:`training.ppo` (which re-exports :func:`prepare_out`).
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Any

from baselines.evaluation.io import check_writable
from training.env_spec import EnvSpec

__all__ = ["prepare_out"]


def _save(stem: Path, model: Any, spec: EnvSpec) -> Path:
    from training.checkpoint import save_checkpoint

    return save_checkpoint(stem, model.policy, num_timesteps=model.num_timesteps, env_spec=spec)


_RUN_FILES = ("model.pt", "model.json", "model.zip", "config.json", "env_config.json",
              "progress.csv", "episodes.csv", "validation.jsonl", "protocol.json")  # fmt: skip


def prepare_out(out: Path, *, resume: bool, overwrite: bool) -> None:
    """Refuse a non-empty run folder unless resuming or overwriting (then clear our files).

    Raises:
        ValueError: If ``out`` holds files and neither flag is given.
    """
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    busy = out.is_dir() and any(out.iterdir())
    if busy and not (resume or overwrite):
        raise ValueError(
            f"--out {out} is not empty: pass --resume CHECKPOINT to continue that run (its "
            "logs are appended to) or --overwrite to replace it"
        )
    if busy and overwrite and not resume:
        for name in _RUN_FILES:
            (out / name).unlink(missing_ok=True)
        for pattern in ("events.out.tfevents.*", "episodes_*robots.csv"):
            for f in out.glob(pattern):
                f.unlink()
        for folder in ("checkpoints", "best"):
            shutil.rmtree(out / folder, ignore_errors=True)
    try:
        check_writable(out)
    except OSError as exc:
        raise ValueError(str(exc)) from None


def _logger(out: Path) -> Any:
    """SB3's stdout + CSV + TensorBoard logger; the CSV is appended to, not truncated."""
    from stable_baselines3.common.logger import CSVOutputFormat, Logger, make_output_format

    class AppendingCSV(CSVOutputFormat):
        def __init__(self, filename: Path) -> None:
            self.separator, self.quotechar = ",", '"'
            if filename.is_file() and filename.stat().st_size > 0:
                data = filename.read_bytes()
                if not data.endswith(b"\n"):  # a row torn by a kill
                    filename.write_bytes(data[: data.rfind(b"\n") + 1])
                self.file = filename.open("r+")
                header = self.file.readline().rstrip("\n")
                self.keys = header.split(",") if header else []
                self.file.seek(0, 2)
            else:
                self.file = filename.open("w+")
                self.keys = []

    formats = [make_output_format("stdout", str(out)), AppendingCSV(out / "progress.csv"),
               make_output_format("tensorboard", str(out))]  # fmt: skip
    return Logger(str(out), formats)
