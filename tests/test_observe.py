"""Tests for wisar_env.core.observe: the compiled observation and team-state writers against
a plain per-entry reading of the table in wisar_env.core.observe, on real trajectories and on
hand-made states (absent slots, the clip, ties)."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest

from wisar_env.core.observe import observe_batch, team_state_batch
from wisar_env.vector import vector_env


def _nearest(rel: list[tuple[float, float]], dist: list[float], count: int) -> list[int]:
    """Indices of the ``count`` smallest finite distances, nearest first, ties by index."""
    ok = [j for j in range(len(dist)) if math.isfinite(dist[j])]
    return sorted(ok, key=lambda j: (dist[j], j))[:count]


def _expected_observation(venv: Any, b: int, i: int) -> np.ndarray:
    """Robot ``i`` of search ``b``, entry by entry from the table (float64)."""
    lay, st, p = venv.layout, venv.state, venv.params
    sl, L = lay.slices, lay.scale_m
    out = np.zeros(lay.size)
    me = st.robots_m[b, i]
    out[sl["position"]] = (me - lay.centre_m) / lay.half_size_m
    out[sl["velocity"]] = st.robot_vel_mps[b, i] / lay.speed_mps
    pts = np.vstack([st.prediction.obs_points_m[b].reshape(-1, 2), st.prediction.origin_m[b][None]])
    out[sl["curves"].start : sl["origin"].stop] = ((pts - me) / L).ravel()
    others = [j for j in range(lay.n_robots) if j != i]
    if lay.n_obs_teammates is None:
        out[sl["teammates"]] = ((st.robots_m[b, others] - me) / L).ravel()
    else:
        # scaled, then differenced, and the distance as the writer computes it: exact ties (a
        # symmetric deployment on flat ground) then break the same way
        rel = [tuple(st.robots_m[b, j] * (1 / L) - me * (1 / L)) for j in range(lay.n_robots)]
        d = [math.inf if j == i else math.sqrt(rel[j][0] ** 2 + rel[j][1] ** 2)
             for j in range(lay.n_robots)]  # fmt: skip
        block = out[sl["teammates"]].reshape(-1, 3)
        for row, j in enumerate(_nearest(rel, d, lay.n_obs_teammates)):
            block[row] = (*rel[j], 1.0)
        out[sl["teammates"]] = block.ravel()
    rel = [tuple((c - me) / L) for c in p.centers_m]
    d = [math.hypot(*r) - p.radii_m[j] / L if st.known[b, j] else math.inf
         for j, r in enumerate(rel)]  # fmt: skip
    block = out[sl["obstacles"]].reshape(-1, 4)
    for row, j in enumerate(_nearest(rel, d, lay.n_obs_obstacles)):
        block[row] = (*rel[j], p.radii_m[j] / L, 1.0)
    out[sl["obstacles"]] = block.ravel()
    rel = [tuple((s - me) / L) for s in p.shelters_m]
    if rel:
        j = _nearest(rel, [math.hypot(*r) for r in rel], 1)[0]
        out[sl["shelter"]] = (*rel[j], 1.0)
    t = st.t_s[b]
    out[sl["time"]] = (
        (t - lay.head_start_s) / lay.time_limit_s,
        (st.prediction.next_prop_s[b] - t) / lay.period_s,
        (t - st.prediction.origin_time_s[b]) / lay.time_limit_s,
    )
    found = int(st.clue_found[b].sum())
    c = sl["clues"].start
    out[c] = found / 10.0
    if found:
        out[c + 1 : c + 4] = (*((st.last_clue_m[b] - me) / L), 1.0)
    return np.clip(out, -lay.clip, lay.clip)


def _expected_state(venv: Any, b: int) -> np.ndarray:
    lay, st, p = venv.layout, venv.state, venv.params
    sl, L, c = lay.state_slices, lay.scale_m, lay.centre_m
    out = np.zeros(lay.state_size)
    out[sl["positions"]] = ((st.robots_m[b] - c) / L).ravel()
    out[sl["velocities"]] = (st.robot_vel_mps[b] / lay.speed_mps).ravel()
    out[sl["curves"]] = ((st.prediction.obs_points_m[b] - c) / L).ravel()
    out[sl["origin"]] = (st.prediction.origin_m[b] - c) / L
    ob = np.zeros((p.radii_m.size, 4))
    for j in range(p.radii_m.size):
        if st.known[b, j]:
            ob[j] = (*((p.centers_m[j] - c) / L), p.radii_m[j] / L, 1.0)
    out[sl["obstacles"]] = ob.ravel()
    out[sl["shelters"]] = ((p.shelters_m - c) / L).ravel()
    cl = np.zeros((p.max_clues, 3))
    for k in np.flatnonzero(st.clue_found[b]):
        cl[k] = (*((st.clue_m[b, k] - c) / L), 1.0)
    out[sl["clues"]] = cl.ravel()
    t = st.t_s[b]
    out[sl["time"]] = (
        (t - lay.head_start_s) / lay.time_limit_s,
        (st.prediction.next_prop_s[b] - t) / lay.period_s,
        (t - st.prediction.origin_time_s[b]) / lay.time_limit_s,
    )
    return np.clip(out, -lay.clip, lay.clip)


def _check(venv: Any) -> None:
    obs = observe_batch(venv.params, venv.layout, venv.state)
    states = team_state_batch(venv.params, venv.layout, venv.state)
    assert obs.dtype == states.dtype == np.float32
    for b in range(venv.num_envs):
        for i in range(venv.n_agents):
            # float32 rounding of entries up to ~3 in size (the curve block is a float32
            # difference of float32 positions: two roundings of ~2.4e-7 each)
            np.testing.assert_allclose(obs[b, i], _expected_observation(venv, b, i), atol=1e-6)
        np.testing.assert_allclose(states[b], _expected_state(venv, b), atol=1e-6)


@pytest.mark.parametrize(
    ("scenario", "kw"),
    [("paper_example", {}), ("tiny", {"n_obs_teammates": 5}), ("rugged", {"n_obs_obstacles": 1}),
     ("paper_example", {"n_obs_teammates": 3, "n_robots": 6}), ("tiny", {"n_robots": 1}),
     ("flat", {"n_obs_teammates": 8, "n_robots": 120})],  # the neighbour grid of many robots
)  # fmt: skip
def test_writers_follow_the_table_along_a_trajectory(scenario: str, kw: dict[str, Any]) -> None:
    """Every entry of every robot's observation and of the team state, on a seeded
    trajectory that finds clues and discovers obstacles, equals its definition."""
    venv = vector_env(3, scenario, seed=4, **kw)
    venv.reset()
    rng = np.random.default_rng(0)
    for k in range(40):
        if k % 8 == 0:
            _check(venv)
            st = venv.state  # robot 0 onto each search's first unfound clue: found next step
            robots = st.robots_m.copy()
            for b in range(3):
                todo = np.flatnonzero(~st.clue_found[b, : st.n_clues[b]])
                if todo.size:
                    robots[b, 0] = st.clue_m[b, todo[0]]
            venv.state = replace(st, robots_m=robots)
        venv.step(rng.uniform(-1, 1, (3, venv.n_agents, 2)))
    assert venv.state.clue_found.any()  # the clue slots got exercised
    assert venv.state.known.any() or venv.params.radii_m.size == 0
    _check(venv)


def test_absent_items_are_zero_and_far_robots_are_clipped() -> None:
    """No known obstacle: zero obstacle slots; a robot far off the map: its relative entries
    clipped to +-10 (the Box bounds); ties go to the lower index."""
    venv = vector_env(1, "paper_example", seed=0, n_obs_teammates=3)
    venv.reset()
    st = venv.state
    robots = st.robots_m.copy()
    robots[0, 0] = (1e6, -1e6)  # a robot far outside: every relative entry beyond the clip
    robots[0, 2] = robots[0, 1]  # two teammates at one spot: the tie goes to the lower index
    venv.state = replace(st, robots_m=robots, known=np.zeros_like(st.known))
    obs = observe_batch(venv.params, venv.layout, venv.state)
    sl = venv.layout.slices
    assert not obs[0, :, sl["obstacles"]].any()
    far = obs[0, 0]
    assert far[sl["position"]].tolist() == [10.0, -10.0]
    assert set(np.abs(far[sl["curves"]]).tolist()) == {10.0}
    assert np.abs(obs).max() == 10.0
    _check(venv)
