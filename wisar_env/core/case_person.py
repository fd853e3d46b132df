"""The person of a real case (``person_model="to_find"``): straight to the find, then still.

Through the head start the person walks as the predictor's person does (the Eq. (6) slope
law, obstacles slid around: :func:`~wisar_env.core.person.advance_person`) at its nominal
speed and heading; once the search has started it stays where it is. An episode whose speed
and heading are a real case's (the find's distance over ``head_start_s``, the find's bearing)
has the person at the find when the search starts, on flat ground without obstacles and with
no perturbation (``speed_jitter_3sigma = heading_jitter_3sigma_rad = 0``): the benchmark's
``arizona-cases`` task.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from wisar_env.core.params import CoreParams
from wisar_env.core.person import Person, PersonMove, advance_person

__all__ = ["advance_to_find"]


def advance_to_find(
    params: CoreParams,
    person: Person,
    rows: NDArray[np.intp],
    terrain: NDArray[np.int64],
    *,
    knots: bool = True,
) -> tuple[Person, PersonMove]:
    """Row 0 (the head start): :func:`~wisar_env.core.person.advance_person`; a later row:
    the person stands still (two knots at its place, no clue)."""
    if np.all(rows == 0):
        return advance_person(params, person, rows, terrain, knots=knots)
    tl = params.timeline
    nb, width = rows.shape[0], int(tl.n_cuts[rows].max())
    t0 = tl.t0_s[rows]
    t1 = tl.t0_s[np.minimum(rows + 1, tl.t0_s.shape[0] - 1)]
    here = np.stack([person.x_m, person.y_m], axis=1)
    path = PersonMove(
        np.stack([t0, np.maximum(t1, t0)], axis=1), np.stack([here, here], axis=1),
        np.full(nb, 2, dtype=np.intp), np.zeros((nb, width), dtype=bool), tl.b_s[rows],
        np.zeros((nb, width, 2)),
    )  # fmt: skip
    return replace(person, speed_mps=np.zeros(nb)), path
