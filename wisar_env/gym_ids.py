"""The Gymnasium ids of the package, registered when ``wisar_env`` is imported.

``gymnasium.make("wisar_env/SingleRobot-v0", spec="tiny", others="same")`` gives one robot of
the PettingZoo env as a Gymnasium env (:class:`training.single_agent.SingleAgentView`: the
other robots stay, or copy its action). Gymnasium 1.x loads no plugins, so an id is known
once its package is imported: ``import wisar_env`` first, or name the module in the id,
``gymnasium.make("wisar_env:wisar_env/SingleRobot-v0")``. The entry point,
:func:`single_robot`, imports the env's module on first use, so registering imports nothing
more, and a user's own ``training.py`` that hides the package's gets an error saying so.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

import gymnasium

__all__ = ["IDS", "register_ids"]

#: Each id and its entry point (a function here, which imports the env's module on first use).
IDS: dict[str, str] = {"wisar_env/SingleRobot-v0": "wisar_env.gym_ids:single_robot"}


def single_robot(**kwargs: Any) -> Any:
    """``training.single_agent.SingleAgentView(**kwargs)``, or a clear error where another
    module named ``training`` (a user's ``training.py``) hides the package's.

    Raises:
        ImportError: Naming the module that hides it and what to do.
    """
    try:
        module = importlib.import_module("training.single_agent")
    except ImportError as exc:
        found = importlib.util.find_spec("training")
        where = getattr(found, "origin", None)
        raise ImportError(
            f"wisar_env/SingleRobot-v0 needs wisar-env's package 'training', but 'training' "
            f"is {where!r} here: rename that module or run from another folder"
        ) from exc
    return module.SingleAgentView(**kwargs)


def register_ids() -> None:
    """Register every id of :data:`IDS` not registered yet (so importing twice is harmless)."""
    for env_id, entry_point in IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=entry_point)
