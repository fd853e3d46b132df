"""Evaluation: playing policies on seeded episodes and reading what they did.

* the grid of episodes and one episode played (:mod:`~baselines.evaluation.episodes`), what a
  run plays (:mod:`~baselines.evaluation.tasks`), and the runner that spreads it over worker
  processes, batches on the batched core or Ray (:mod:`~baselines.evaluation.runner`,
  :mod:`~baselines.evaluation.worker`, :mod:`~baselines.evaluation.batch`,
  :mod:`~baselines.evaluation.ray_backend`);
* metrics beside the env (:mod:`~baselines.evaluation.metrics`), statistics
  (:mod:`~baselines.evaluation.stats`), summaries and tables
  (:mod:`~baselines.evaluation.report`, :mod:`~baselines.evaluation.summarise`), plots
  (:mod:`~baselines.evaluation.plots`) and episode videos
  (:mod:`~baselines.evaluation.render`);
* the benchmark's named tasks and leaderboard (:mod:`~baselines.evaluation.benchmark`);
* files written so that nothing is half-written (:mod:`~baselines.evaluation.io`,
  :mod:`~baselines.evaluation.outputs`).

The evaluator's command line, ``wisar-eval``, is :mod:`baselines.evaluate`.
"""
