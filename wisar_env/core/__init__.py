"""The batched simulation core: ``B`` searches stepped as arrays.

``make_params(config)`` derives the static arrays once; ``reset(params, seeds)`` and
``step(params, state, velocities)`` are pure functions over a :class:`SimState` whose every
field has a leading batch axis, the prediction its sub-struct :class:`PredictionState`
(modules: ``params``, ``state``, ``person``, ``sensing``, ``predict``, ``update``, ``coverage``,
``step``, ``observe`` with the observation layout, ``view``, ``actions``). Search ``b`` reset
with seed ``s`` follows the episode of ``WisarEnv.reset(seed=s)`` (same draws, same rules;
tests/test_core.py checks the same events every step and positions within 1e-9 m against the
tests' scalar oracle ``tests.oracle.world.ReferenceWorld`` over whole episodes of every
scenario), and
a search's result never depends on the other searches of its batch (tested bit for bit).

Everything runs on this core through one driver, :class:`wisar_env.vector.BatchShell`:
``WisarEnv`` (PettingZoo) through :class:`wisar_env.world.World` (``B = 1``, with the trails),
:func:`wisar_env.vector_env`, ``training.core_vec_env.CoreVecEnv`` and
``baselines.evaluation.batch.run_batch`` (``wisar-eval --batch``); actions become velocities in
:mod:`wisar_env.core.actions`. One batch steps searches on different terrains (a stack in
the parameters, an index per search: ``terrain_seeds``, ``terrain_pool``); a terrain generated
afresh per episode (``terrain_seed=None``) needs one search reset from its streams (``World``),
for which the shell rebuilds the parameters at each reset. The hot paths are compiled kernels
(:mod:`wisar_env._jit`): a step is a handful of kernel calls.
"""

from wisar_env.core.params import CoreParams, make_params
from wisar_env.core.state import PredictionState, SimState
from wisar_env.core.step import StepEvents, reset, step

__all__ = [
    "CoreParams", "PredictionState", "SimState", "StepEvents", "make_params", "reset", "step",
]  # fmt: skip
