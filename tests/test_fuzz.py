"""Config and action fuzz (issue 10): every override name x every kind of bad value.

Each case must either be rejected at construction with a ``ValueError`` naming the field, or
give a working env: reset and 5 steps with finite observations inside their space. A per-case
alarm turns a hang into a failure instead of a stuck suite.
"""

from __future__ import annotations

import math
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np
import pytest

import wisar_env
from wisar_env.config import override_names

#: The kinds of bad value tried on every override name.
BAD_VALUES: dict[str, Any] = {
    "wrong type": "abc",
    "nan": math.nan,
    "+inf": math.inf,
    "-inf": -math.inf,
    "zero": 0,
    "negative": -1.0,
    "huge": 1e300,
    "huge int": 10**12,
    "tiny": 1e-300,
    "bool": True,
    "wrong length": [1.0, 2.0, 3.0],
    "dict": {},
    "empty": (),
}

CASE_SECONDS = 8

#: An overflow or invalid operation on the way fails a case too.
pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


class Hang(Exception):
    pass


@contextmanager
def alarm(seconds: float) -> Iterator[None]:
    """Raise :class:`Hang` if the block runs longer than ``seconds``."""

    def _raise(signum: int, frame: Any) -> None:
        raise Hang(f"still running after {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


def run_case(name: str, value: Any) -> str:
    """``"rejected"`` or ``"worked"``; raises AssertionError on any other outcome."""
    with alarm(CASE_SECONDS):
        try:
            env = wisar_env.parallel_env("tiny", **{name: value})
        except ValueError as exc:
            assert name in str(exc), f"{name}={value!r}: message {exc} lacks the name"
            return "rejected"
        obs, _ = env.reset(seed=0)
        for _ in range(5):
            for a, o in obs.items():
                assert np.isfinite(o).all(), f"{name}={value!r}: non-finite observation of {a}"
                assert env.observation_space(a).contains(o), f"{name}={value!r}: obs off space"
            if not env.agents:
                break
            obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
        env.close()
    return "worked"


CASES = [(n, k) for n in override_names() for k in BAD_VALUES]


@pytest.mark.parametrize(("name", "kind"), CASES, ids=[f"{n}-{k}" for n, k in CASES])
def test_config_fuzz(name: str, kind: str) -> None:
    assert run_case(name, BAD_VALUES[kind]) in ("rejected", "worked")


# ---------------------------------------------------------------------- issue probes
@pytest.mark.parametrize(
    ("name", "value"),
    [
        ("propagation_period_s", 1e-14),  # used to hang the first step
        ("perturbation_period_s", 1e-3),  # used to stall reset
        ("clue_period_s", 1e-3),
        ("head_start_s", 1e7),
        ("contour_samples", 10**7),
        ("decision_dt_s", 1e-9),  # used to end in MemoryError
        ("n_rays", 10**12),
        ("time_limit_s", 1e12),
        ("clue_period_s", 1e-9),
        ("slope_sample_spacing_m", 1e-9),
        ("max_iterations", 2.5),  # used to crash inside reset
        ("max_iterations", math.nan),
        ("contour_samples", math.nan),
        ("target_speed_mps", 1e300),  # used to overflow
        ("obs_clip", 1e300),  # used to fail without naming the field
        ("relax_after", math.nan),  # used to be accepted
        ("n_rays", True),
        ("max_change_pct", True),
        ("obstacle_known", {}),
        ("obstacle_known", "yes"),
        ("levels", "abc"),
        ("levels", (0.5, True)),
        ("n_rays", "16"),
        ("ray_offset_rad", "0"),
    ],
)
def test_issue_probe_rejected_quickly_naming_the_field(name: str, value: Any) -> None:
    with alarm(3.0), pytest.raises(ValueError, match=name):
        wisar_env.parallel_env("tiny", **{name: value})


def test_integral_floats_from_toml_are_accepted() -> None:
    env = wisar_env.parallel_env("tiny", max_iterations=10.0, n_rays=8.0, n_robots=3.0)
    cfg = env.unwrapped.config
    assert cfg.prediction.max_iterations == 10 and type(cfg.prediction.max_iterations) is int
    assert cfg.robots.n_robots == 3 and len(env.possible_agents) == 3
    env.reset(seed=0)
    env.step({a: env.action_space(a).sample() for a in env.agents})


def test_prediction_config_errors_are_value_errors_naming_the_field() -> None:
    from wisar_env.prediction import PredictionConfig

    for f in ("n_rays", "max_change_pct", "max_iterations", "relax_after", "contour_samples",
              "slope_sample_spacing_m", "ray_offset_rad", "levels"):  # fmt: skip
        for bad in ("x", [1, 2], object(), math.nan, True):
            with pytest.raises(ValueError, match=f):
                PredictionConfig(**{f: bad})


# ---------------------------------------------------------------------- action fuzz
BAD_CONTINUOUS: dict[str, Any] = {
    "complex": np.array([0.5 + 1j, 0.0]),
    "complex list": [1j, 0.0],
    "bool": np.array([True, False]),
    "bool list": [True, False],
    "string": "up",
    "strings": ["0.1", "0.2"],
    "nan": [math.nan, 0.0],
    "inf": [math.inf, 0.0],
    "short": [0.1],
    "long": [0.1, 0.2, 0.3],
    "scalar": 0.5,
    "nested": [[0.1, 0.2]],
    "object": object(),
    "dict": {"x": 1},
}
BAD_DISCRETE: dict[str, Any] = {
    "complex": 1 + 1j,
    "bool": True,
    "np bool": np.bool_(True),
    "string": "3",
    "inf": math.inf,
    "nan": math.nan,
    "fraction": 2.5,
    "negative": -1,
    "nine": 9,
    "huge": 10**30,
    "vector": [1, 2],
    "object": object(),
}


@pytest.mark.parametrize("kind", sorted(BAD_CONTINUOUS))
def test_bad_continuous_action_names_the_agent(kind: str) -> None:
    env = wisar_env.parallel_env("tiny", n_robots=3)
    env.reset(seed=0)
    actions: dict[str, Any] = {a: np.zeros(2, np.float32) for a in env.agents}
    actions["robot_1"] = BAD_CONTINUOUS[kind]
    with pytest.raises(ValueError, match="robot_1"):
        env.step(actions)
    env.step({a: np.zeros(2, np.float32) for a in env.agents})  # the env still works


@pytest.mark.parametrize("kind", sorted(BAD_DISCRETE))
def test_bad_discrete_action_names_the_agent(kind: str) -> None:
    env = wisar_env.parallel_env("tiny", n_robots=3, action_type="discrete")
    env.reset(seed=0)
    actions: dict[str, Any] = dict.fromkeys(env.agents, 0)
    actions["robot_2"] = BAD_DISCRETE[kind]
    with pytest.raises(ValueError, match="robot_2"):
        env.step(actions)
    env.step(dict.fromkeys(env.agents, 1))


def test_discrete_integral_floats_and_numpy_ints_work() -> None:
    env = wisar_env.parallel_env("tiny", n_robots=3, action_type="discrete")
    env.reset(seed=0)
    env.step({"robot_0": 3.0, "robot_1": np.int64(8), "robot_2": np.array(1)})


@pytest.mark.parametrize("actions", [None, [], [np.zeros(2)], "robot_0", 3, (("robot_0", 1),)])
def test_step_needs_a_dict(actions: Any) -> None:
    env = wisar_env.parallel_env("tiny", n_robots=2)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="dict"):
        env.step(actions)


def test_out_of_range_continuous_action_is_scaled_onto_the_unit_disk() -> None:
    """docs/env.md: a finite action outside the unit disk keeps its direction at full speed."""
    env = wisar_env.parallel_env("tiny", n_robots=2, relief_m=0.0, obstacle_centers_m=(),
                                 obstacle_radii_m=(), obstacle_known=())  # fmt: skip
    env.reset(seed=0)
    p0 = env.unwrapped.world.snapshot().robots_m.copy()
    env.step({"robot_0": np.array([30.0, 40.0]), "robot_1": np.array([0.3, 0.4])})
    moved = env.unwrapped.world.snapshot().robots_m - p0
    speed = env.unwrapped.config.robots.robot_speed_mps
    dt = env.unwrapped.config.episode.decision_dt_s
    np.testing.assert_allclose(moved[0], np.array([0.6, 0.8]) * speed * dt, atol=1e-9)
    np.testing.assert_allclose(moved[1], np.array([0.3, 0.4]) * speed * dt, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"seed": 1.5}, "seed"),
        ({"seed": True}, "seed"),
        ({"seed": -1}, "seed"),
        ({"seed": "0"}, "seed"),
        ({"options": [1]}, "options"),
        ({"options": "x"}, "options"),
        ({"options": {"target_speed_mps": True}}, "target_speed_mps"),
        ({"options": {"target_speed_mps": 1e300}}, "target_speed_mps"),
        ({"options": {"target_heading_rad": math.nan}}, "target_heading_rad"),
        ({"options": {"robots_m": [["a", "b"]] * 2}}, "robots_m"),
        ({"options": {"robots_m": np.ones((2, 2), dtype=complex)}}, "robots_m"),
    ],
)
def test_bad_reset_arguments(kwargs: dict[str, Any], match: str) -> None:
    env = wisar_env.parallel_env("tiny", n_robots=2)
    with pytest.raises(ValueError, match=match):
        env.reset(**kwargs)
    env.reset(seed=3)


def test_integral_float_seed_is_the_int_seed() -> None:
    a, b = wisar_env.parallel_env("tiny"), wisar_env.parallel_env("tiny")
    oa, _ = a.reset(seed=7)
    ob, _ = b.reset(seed=7.0)
    assert all(np.array_equal(oa[k], ob[k]) for k in oa)
