"""Experimental batched simulation core: ``B`` searches stepped as arrays.

``make_params(config)`` derives the static arrays once; ``reset(params, seeds)`` and
``step(params, state, velocities)`` are pure functions over a :class:`SimState` whose every
field has a leading batch axis. Search ``b`` reset with seed ``s`` follows the episode of
:class:`wisar_env.world.World` driven by ``WisarEnv.reset(seed=s)``'s streams (same draws, same
rules; see tests/test_core.py for how closely). ``WisarEnv`` itself still steps
:class:`~wisar_env.world.World`; :func:`wisar_env.vector_env` is the batched API on this core.
"""

from wisar_env.core.params import CoreParams, make_params
from wisar_env.core.state import SimState
from wisar_env.core.step import StepEvents, reset, step

__all__ = ["CoreParams", "SimState", "StepEvents", "make_params", "reset", "step"]
