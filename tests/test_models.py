"""The model registries (wisar_env.models): the shipped entries, the configs' choices drawn
from them, refusals, and a person model and a detector added by this file alone (no edit to
the core) and run through ``vector_env``."""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import replace

import numpy as np
import pytest

import wisar_env
from wisar_env import models
from wisar_env.core.params import make_params
from wisar_env.core.person import PersonMove
from wisar_env.models import (
    DETECTORS,
    PERSON_MODELS,
    Detector,
    PersonModel,
    register_detector,
    register_person_model,
    resolve,
)


# ------------------------------------------------------------------ models of this file only
def stay_put(params, person, rows, terrain, *, knots=True):  # type: ignore[no-untyped-def]
    """A person who never leaves the LKP: one knot at each end of the phase, no clue."""
    tl = params.timeline
    nb, width = rows.shape[0], int(tl.n_cuts[rows].max())
    t0, t1 = tl.t0_s[rows], tl.t0_s[np.minimum(rows + 1, tl.t0_s.shape[0] - 1)]
    knot_t = np.stack([t0, np.maximum(t1, t0)], axis=1)
    here = np.stack([person.x_m, person.y_m], axis=1)
    knot_m = np.stack([here, here], axis=1)
    path = PersonMove(knot_t, knot_m, np.full(nb, 2, dtype=np.intp),
                      np.zeros((nb, width), dtype=bool), tl.b_s[rows],
                      np.zeros((nb, width, 2)))  # fmt: skip
    return replace(person, speed_mps=np.zeros(nb)), path


def never(params, team, path, hazard, threshold, t_disc):  # type: ignore[no-untyped-def]
    """A detector that sees nothing (the threshold drawn, to check it is)."""
    return hazard, np.full(t_disc.shape, math.inf)


@pytest.fixture
def toys() -> Iterator[None]:
    """``stays_put`` and ``never`` registered for one test, by the public calls (and taken
    out of the registry after it)."""
    register_person_model(PersonModel("stays_put", "never moves", advance=stay_put))
    register_detector(Detector("never", "sees nothing", detect=never, draws_threshold=True))
    try:
        yield
    finally:
        del models._PERSON["stays_put"], models._DETECTORS["never"]


# ------------------------------------------------------------------------------- the tests
def test_the_shipped_entries_and_the_configs_choices() -> None:
    assert sorted(PERSON_MODELS) == ["behavioural", "predictor", "to_find"]
    assert sorted(DETECTORS) == ["disc", "lateral_range"]
    assert PERSON_MODELS["behavioural"].decisions and not PERSON_MODELS["predictor"].decisions
    lr = DETECTORS["lateral_range"]
    assert lr.draws_threshold and not lr.swept_disc and DETECTORS["disc"].detect is None
    with pytest.raises(
        ValueError, match=r"person_model.*\('predictor', 'behavioural', 'to_find'\)"
    ):
        wisar_env.make_config("tiny", person_model="wanderer")
    with pytest.raises(ValueError, match=r"detection.*\('disc', 'lateral_range'\)"):
        wisar_env.make_config("tiny", detection="radar")


def test_make_params_resolves_the_choice_once() -> None:
    from wisar_env.core.behavioural_person import advance_behavioural
    from wisar_env.core.detection import detect_lateral_range
    from wisar_env.core.person import advance_person

    plain = make_params(wisar_env.make_config("tiny"))
    assert plain.move_person is advance_person and plain.detect_target is None
    assert plain.n_decisions == 0 and plain.features_m.shape[1] == 0
    other = make_params(
        wisar_env.make_config("tiny", person_model="behavioural", detection="lateral_range")
    )
    assert other.move_person is advance_behavioural
    assert other.detect_target is detect_lateral_range
    assert other.n_decisions == other.n_perturb + 1


@pytest.mark.parametrize(
    ("entry", "match"),
    [
        (PersonModel("Predictor", "x", advance=stay_put), "lower-case identifier"),
        (PersonModel("predictor", "x", advance=stay_put), "already registered"),
        (PersonModel("fine", "x", advance="no_colon"), "advance is invalid"),
        (Detector("disc", "x"), "already registered"),
        (Detector("ok", "x", detect=3), "detect is invalid"),  # type: ignore[arg-type]
    ],
)
def test_registering_refuses_a_bad_entry_and_changes_nothing(entry: object, match: str) -> None:
    before = (dict(PERSON_MODELS), dict(DETECTORS))
    register = register_person_model if isinstance(entry, PersonModel) else register_detector
    with pytest.raises(ValueError, match=match):
        register(entry)  # type: ignore[arg-type]
    assert (dict(PERSON_MODELS), dict(DETECTORS)) == before


def test_resolve_names_a_missing_function() -> None:
    assert resolve("wisar_env.core.person:advance_person").__name__ == "advance_person"
    with pytest.raises(ValueError, match="cannot be found"):
        resolve("wisar_env.core.person:nowhere")
    with pytest.raises(ValueError, match="cannot be found"):
        resolve("wisar_env.no_such_module:f")


@pytest.mark.usefixtures("toys")
def test_a_person_model_of_ones_own_runs_through_vector_env() -> None:
    """With the robots deployed at the LKP, the person who stays there is found in the first
    step of every search (the predictor person, 30 minutes away, is not)."""
    env = wisar_env.vector_env(4, "tiny", seed=3, person_model="stays_put",
                               initial_deployment="lkp")  # fmt: skip
    env.reset()
    state = env.state
    assert state is not None
    lkp = np.asarray(env.config.lkp)
    np.testing.assert_array_equal(state.person.x_m, np.full(4, lkp[0]))  # the head start too
    assert (state.n_clues == 0).all()
    _, _, terminated, truncated, _ = env.step(np.zeros((4, env.config.robots.n_robots, 2)))
    assert terminated.all() and not truncated.any()
    moving = wisar_env.vector_env(4, "tiny", seed=3, initial_deployment="lkp")
    moving.reset()
    _, _, terminated, _, _ = moving.step(np.zeros((4, moving.config.robots.n_robots, 2)))
    assert not terminated.any()


@pytest.mark.usefixtures("toys")
def test_a_detector_of_ones_own_decides_the_find() -> None:
    """The same searches with a detector that sees nothing run to the time limit, and its
    threshold is drawn at reset (finite), as its entry asks."""
    cfg = wisar_env.make_config("tiny", person_model="stays_put", initial_deployment="lkp",
                                detection="never", time_limit_s=300.0)  # fmt: skip
    env = wisar_env.vector_env(3, cfg, seed=0)
    env.reset()
    assert env.state is not None and np.isfinite(env.state.detect_threshold).all()
    still = np.zeros((3, cfg.robots.n_robots, 2))
    for _ in range(int(cfg.episode.time_limit_s / cfg.episode.decision_dt_s) - 1):
        _, _, terminated, truncated, _ = env.step(still)
        assert not terminated.any() and not truncated.any()
    _, _, terminated, truncated, _ = env.step(still)
    assert truncated.all() and not terminated.any()


@pytest.mark.usefixtures("toys")
def test_an_own_model_works_in_the_pettingzoo_env() -> None:
    env = wisar_env.parallel_env("tiny", person_model="stays_put", initial_deployment="lkp")
    env.reset(seed=1)
    _, _, terminations, _, _ = env.step({a: np.zeros(2, dtype=np.float32) for a in env.agents})
    assert all(terminations.values())


def test_a_scenario_registers_once_and_builds_everywhere(monkeypatch: pytest.MonkeyPatch) -> None:
    from wisar_env.scenarios import SCENARIOS

    monkeypatch.setattr(SCENARIOS, "_presets", dict(SCENARIOS._presets))  # type: ignore[attr-defined]
    monkeypatch.setattr(SCENARIOS, "_names", SCENARIOS._names)  # type: ignore[attr-defined]
    small = wisar_env.make_config("tiny", n_robots=3)
    assert wisar_env.register_scenario("tiny_three", small) is small
    assert "tiny_three" in SCENARIOS and list(SCENARIOS)[-1] == "tiny_three"
    assert wisar_env.make_config("tiny_three", n_robots=2).robots.n_robots == 2
    assert len(wisar_env.parallel_env("tiny_three").possible_agents) == 3
    assert wisar_env.vector_env(2, "tiny_three").config is small
    for name, config, match in [
        ("tiny_three", small, "already registered"),
        ("tiny", small, "already registered"),
        ("Tiny Three", small, "lower-case identifier"),
        ("other", {"n_robots": 3}, "must be an EnvConfig"),
    ]:
        with pytest.raises(ValueError, match=match):
            wisar_env.register_scenario(name, config)  # type: ignore[arg-type]
    assert list(SCENARIOS).count("tiny_three") == 1 and "other" not in SCENARIOS
