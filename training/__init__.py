"""PPO training for ``wisar_env`` (the only package that imports torch / stable-baselines3).

Modules:

* :mod:`training.env_spec` - which env to build (scenario + overrides), saved beside models.
* :mod:`training.vec_env` - our SB3 ``VecEnv`` adapter (robots x envs as sub-environments).
* :mod:`training.supersuit_route` - the SuperSuit route, with the fixes it needs for SB3 2.x.
* :mod:`training.single_agent` - a Gymnasium single-agent view (for SB3's ``check_env``).
* :mod:`training.ppo` - the ``wisar-train`` CLI: :mod:`training.settings` (its settings),
  :mod:`training.run_folder` (the run folder) and :mod:`training.learn_hooks` (callbacks and
  stop signals).
* :mod:`training.policy` - :class:`~training.policy.PPOPolicy` for the evaluator (``ppo:PATH``).
* :mod:`training.plot_curve` - the learning-curve PNG.

Importing this package imports neither torch nor SB3; the submodules that need them do.
"""

from __future__ import annotations
