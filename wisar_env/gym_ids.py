"""The Gymnasium ids of the package, registered when ``wisar_env`` is imported.

``gymnasium.make("wisar_env/SingleRobot-v0", spec="tiny", others="same")`` gives one robot of
the PettingZoo env as a Gymnasium env (:class:`wisar_env.single_agent.SingleAgentView`: the
other robots stay, or copy its action). Gymnasium 1.x loads no plugins, so an id is known
once its package is imported: ``import wisar_env`` first, or name the module in the id,
``gymnasium.make("wisar_env:wisar_env/SingleRobot-v0")``. Gymnasium imports the env's module
on first use, so registering imports nothing more.
"""

from __future__ import annotations

import gymnasium

__all__ = ["IDS", "register_ids"]

#: Each id and its entry point.
IDS: dict[str, str] = {"wisar_env/SingleRobot-v0": "wisar_env.single_agent:SingleAgentView"}


def register_ids() -> None:
    """Register every id of :data:`IDS` not registered yet (so importing twice is harmless)."""
    for env_id, entry_point in IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point=entry_point)
