"""Which env a run trains on: a scenario name plus config overrides, saved as JSON.

The spec is what :mod:`training.ppo` writes as ``env_config.json`` beside every model, and what
:class:`training.policy.PPOPolicy` reads back, so that a checkpoint always names the env it was
trained on. The file also holds a full dump of the resulting :class:`~wisar_env.config.EnvConfig`
(for the record; non-serialisable values such as height maps are summarised as strings).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import wisar_env
from baselines.evaluation.io import atomic_write_text

__all__ = ["ENV_CONFIG_FILE", "EnvSpec", "find_env_config"]

#: Name of the env spec file written beside every model.
ENV_CONFIG_FILE = "env_config.json"


@dataclass(frozen=True, slots=True)
class EnvSpec:
    """A buildable description of an env.

    Attributes:
        scenario: A key of ``wisar_env.SCENARIOS``.
        overrides: Config fields by name (JSON-serialisable values only).
    """

    scenario: str = "paper_example"
    overrides: dict[str, Any] = field(default_factory=dict)

    def make(self) -> Any:
        """A fresh ``wisar_env`` parallel env.

        Raises:
            ValueError: On an unknown scenario or override (from :func:`wisar_env.parallel_env`).
        """
        return wisar_env.parallel_env(scenario=self.scenario, **self.overrides)

    def to_dict(self, config: Any | None = None) -> dict[str, Any]:
        """The JSON record: scenario, overrides and the config dump.

        Args:
            config: The built env's ``EnvConfig`` (built here when omitted).
        """
        if config is None:
            env = self.make()
            config = env.unwrapped.config
            env.close()
        return {
            "scenario": self.scenario,
            "overrides": dict(self.overrides),
            "wisar_env_version": wisar_env.__version__,
            "config": _jsonable(config.as_dict()),
        }

    def save(self, folder: str | Path, config: Any | None = None) -> Path:
        """Write ``env_config.json`` into ``folder`` (created if needed); return its path."""
        path = Path(folder) / ENV_CONFIG_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, json.dumps(self.to_dict(config), indent=1, sort_keys=True) + "\n")
        return path

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> EnvSpec:
        """Inverse of :meth:`to_dict` (only ``scenario`` and ``overrides`` are used).

        Raises:
            ValueError: If ``scenario`` is missing or not a string.
        """
        scenario = record.get("scenario")
        if not isinstance(scenario, str):
            raise ValueError(f"env config record has no valid 'scenario': {scenario!r}")
        return cls(scenario, dict(record.get("overrides") or {}))

    @classmethod
    def load(cls, path: str | Path) -> EnvSpec:
        """Read an ``env_config.json`` file."""
        return cls.from_dict(json.loads(Path(path).read_text()))


def find_env_config(model_path: str | Path) -> Path | None:
    """The ``env_config.json`` of a model: beside it, or one folder up (checkpoints/)."""
    model_path = Path(model_path)
    folder = model_path if model_path.is_dir() else model_path.parent
    for candidate in (folder / ENV_CONFIG_FILE, folder.parent / ENV_CONFIG_FILE):
        if candidate.is_file():
            return candidate
    return None


def _jsonable(value: Any) -> Any:
    """``value`` with tuples as lists, non-finite floats as strings, other objects as ``str``."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if hasattr(value, "tolist"):
        return _jsonable(value.tolist())
    return str(value)
