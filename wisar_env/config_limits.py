"""The caps ``MAX_*`` on a scenario's counts, horizons and sizes, checked by the configs.

:mod:`wisar_env.config` re-exports them (``wisar_env.config.MAX_*``).
"""

from __future__ import annotations

# Caps that keep every loop and allocation bounded (docs/reliability.md). A value outside a
# documented range is rejected at construction with ValueError naming the field.
#: Longest head start, search or shelter time, s (30 days).
MAX_TIME_S = 30 * 86_400.0
#: Most env steps of one episode (``time_limit_s / decision_dt_s``).
MAX_STEPS = 100_000
#: Most motion pieces of the head-start simulation (``head_start_s`` over the shortest of
#: ``decision_dt_s``, ``perturbation_period_s`` and ``clue_period_s``).
MAX_HEAD_START_PIECES = 200_000
#: Most clues one episode can drop (the clue arrays and the state vector hold them all).
MAX_CLUES = 1_000
#: Most height samples of one curve construction (rays x samples along the farthest ray).
MAX_SLOPE_SAMPLES = 5_000_000
#: Most cells of the coverage grid (only built when ``w_coverage != 0``).
MAX_COVERAGE_CELLS = 2**22
#: Most obstacles or shelters of a layout.
MAX_ITEMS = 10_000
#: Most bytes of a terrain stack (``terrain_seeds`` / ``terrain_pool`` x rows x cols float64
#: heights, generated once and shared read-only by every search).
MAX_TERRAIN_BYTES = 8 * 2**30
