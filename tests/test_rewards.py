"""Tests for wisar_env.rewards: the pure terms and the coverage shaping."""

from __future__ import annotations

import numpy as np
import pytest

from wisar_env.config import RewardConfig
from wisar_env.rewards import (
    CoverageGrid,
    clue_reward,
    coverage_reward,
    coverage_step,
    find_reward,
    team_reward,
    time_cost,
)
from wisar_env.scenarios import make_config
from wisar_env.world import StepEvents, World, make_streams


def test_terms_and_sum() -> None:
    cfg = RewardConfig(w_find=10.0, w_clue=2.0, w_time=0.5, w_coverage=3.0)
    assert find_reward(True, cfg) == 10.0 and find_reward(False, cfg) == 0.0
    assert clue_reward(3, cfg) == 6.0
    assert time_cost(cfg) == -0.5
    assert coverage_reward(0.25, cfg) == 0.75
    ev = StepEvents(
        found=True, new_clues=1, discovered=0, prediction_changed=False, coverage_gain=0.1
    )
    assert team_reward(ev, cfg) == pytest.approx(10.0 + 2.0 - 0.5 + 0.3)


def test_coverage_negative_information() -> None:
    """A pass pays the mass of the area it sweeps; cells already swept pay only their unswept
    fraction, so repeated passes pay at most the touched cells' mass, then nothing."""
    grid = CoverageGrid((4, 6), 10.0, (5.0, 5.0))
    density = np.full((4, 6), 1.0 / 24)
    swept = np.zeros((4, 6))
    p0 = np.array([[[0.0, 15.0]]])
    p1 = np.array([[[60.0, 15.0]]])
    g1, swept = coverage_step(grid, density, swept, p0, p1, 2.0)
    assert g1 == pytest.approx(2 * 2.0 * 60.0 / 100.0 / 24)  # band 240 m^2 = 2.4 cells
    total, gains = g1, []
    for _ in range(6):
        g, swept = coverage_step(grid, density, swept, p0, p1, 2.0)
        gains.append(g)
        total += g
    assert total == pytest.approx(6 / 24)  # the six cells of row 1, fully swept
    assert gains[-1] == pytest.approx(0.0, abs=1e-12)
    assert swept[1].min() == 1.0 and swept[[0, 2, 3]].max() == 0.0


def test_coverage_in_the_world() -> None:
    w = World(make_config("tiny", w_coverage=1.0))
    w.reset(make_streams(np.random.SeedSequence(0)))
    gains = [w.step(np.full((4, 2), 1.0)).coverage_gain for _ in range(20)]
    assert all(g >= 0.0 for g in gains) and sum(gains) > 0.0
    assert w.state is not None and w.state.swept_frac is not None
    assert (w.state.swept_frac >= 0.0).all() and (w.state.swept_frac <= 1.0).all()
