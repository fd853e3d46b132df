"""Studies: measured grids that answer one question each.

* :mod:`~baselines.studies.paper` - the paper's search studies ([M11] §V-A Table II, §V-B);
  ``python -m baselines.studies`` runs them;
* :mod:`~baselines.studies.robustness` - how the curves hold up when the world is not the
  model (``python -m baselines.studies.robustness``);
* :mod:`~baselines.studies.cases` - real lost-person cases against the predicted curves
  (``python -m baselines.studies.cases``).
"""

from typing import TYPE_CHECKING

if not TYPE_CHECKING:
    from wisar_env._moved import moved_names

    # ``baselines.studies`` was the paper's studies module (0.1); its names, for one release
    __getattr__ = moved_names(__name__, dict.fromkeys((
        "HEAD_STARTS_S", "TEAMS", "RAYS", "RAY_SCENARIOS", "HYPOTHESES", "Condition",
        "vb_conditions", "rays_conditions", "hypotheses_conditions", "run_study", "vb_table",
        "rays_table", "hypotheses_table", "plot_vb", "plot_rays", "plot_hypotheses", "PLOTS",
        "TABLES", "replot", "main"), "baselines.studies.paper"))  # fmt: skip
