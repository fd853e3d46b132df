"""PPO training for ``wisar_env`` (the only package that imports torch / stable-baselines3).

Modules:

* :mod:`training.env_spec` - which env to build (scenario + overrides), saved beside models.
* :mod:`training.core_vec_env` - the SB3 ``VecEnv`` (robots x copies as sub-environments) on
  :func:`wisar_env.vector_env`, the batched core (``run.vec = "core"``).
* :mod:`training.supersuit_route` - the SuperSuit route (one ``WisarEnv`` per copy), with the
  fixes it needs for SB3 2.x (``run.vec = "supersuit"``).
* :mod:`training.episode_book` - both routes' episode statistics (SB3's ``episode``,
  ``is_success``, the episode CSV).
* :mod:`training.ppo` - the ``wisar-train`` CLI: :mod:`training.settings` (its settings),
  :mod:`training.run_folder` (the run folder) and :mod:`training.learn_hooks` (callbacks and
  stop signals).
* :mod:`training.policy` - :class:`~training.policy.PPOPolicy` for the evaluator (``ppo:PATH``).
* :mod:`training.plot_curve` - the learning-curve PNG.

Importing this package imports neither torch nor SB3; the submodules that need them do.
"""

from __future__ import annotations

from wisar_env._moved import install as _install_moves

# moved in 0.3: the Gymnasium id's env belongs to the env package (kept for a release)
_install_moves({"training.single_agent": "wisar_env.single_agent"})
