"""Pictures of the model and of searches: matplotlib only, imported on first use.

* :mod:`wisar_env.viz.draw` - the artists (terrain, curves, obstacles, markers);
* :mod:`wisar_env.viz.frames` - frames of an env or a state, the env's renderer, videos;
* :mod:`wisar_env.viz.figures` - the documentation's model figures
  (``python -m wisar_env.viz.figures``), from :mod:`~wisar_env.viz.catalog` (one function per
  figure), :mod:`~wisar_env.viz.settings` (their seed and grid) and :mod:`~wisar_env.viz.style`.

Nothing here is imported by the simulator; ``WisarEnv.render`` imports the renderer when a
frame is asked for.
"""
