"""``wisar_v1``, named PettingZoo's way: ``from wisar_env import wisar_v1``, then
``wisar_v1.parallel_env()``.

The env of this version (its name is ``metadata["name"]``; ``wisar_env.parallel_env`` is always
the newest). A later version that changes the episodes of a seed gets a module of its own.
"""

from __future__ import annotations

from wisar_env.env import env, parallel_env, raw_env

__all__ = ["env", "parallel_env", "raw_env"]
