"""The one policy contract (:mod:`baselines.contract`): every shipped policy has its batched
form, the per-search and single-env forms are adapters of it, and the seam is typed (no
``Any``)."""

from __future__ import annotations

import inspect
import typing

import numpy as np
import pytest

from baselines import make_policy
from baselines.contract import Batchable, BatchPolicy, SearchPolicy, as_batch
from baselines.evaluation.batch import PerSearch, run_batch
from baselines.evaluation.episodes import episode_grid
from baselines.policies.team import TeamView
from wisar_env.config import EnvConfig
from wisar_env.scenarios import make_config

SCRIPTED = ("basic_motion", "nonprobabilistic", "sweep", "random")


class TowardsLKP:
    """A per-search policy of one's own: every robot heads for the LKP."""

    name = "towards_lkp"

    def start(self, view: TeamView, config: EnvConfig, seed: int) -> None:
        self.lkp = view.lkp_m

    def velocities(self, view: TeamView) -> np.ndarray:
        d = self.lkp - view.robots_m
        return d / np.maximum(np.hypot(d[:, 0], d[:, 1])[:, None], 1e-9)


@pytest.mark.parametrize("name", SCRIPTED)
def test_every_scripted_policy_is_batchable_and_its_batch_is_the_contract(name: str) -> None:
    policies = [make_policy(name) for _ in range(3)]
    assert all(isinstance(p, Batchable) for p in policies)
    team = as_batch(policies)
    assert team.observe is False and team.name == policies[0].name
    for method in ("start", "act"):
        assert callable(getattr(team, method))
    assert list(inspect.signature(team.act).parameters) == ["view", "live", "obs"]


def test_a_per_search_policy_is_adapted_and_plays() -> None:
    team = as_batch([TowardsLKP(), TowardsLKP()])
    assert isinstance(team, PerSearch) and isinstance(TowardsLKP(), SearchPolicy)
    config = make_config("tiny", time_limit_s=600.0)
    specs = episode_grid(config.target.person_speed_pdf, 2, 1, seed=3)
    results = run_batch(config, TowardsLKP, specs)
    assert [r.policy for r in results] == ["towards_lkp", "towards_lkp"]
    assert all(r.steps > 0 for r in results)


def test_what_the_contract_cannot_drive_is_refused() -> None:
    with pytest.raises(ValueError, match="one policy per search"):
        as_batch([])
    with pytest.raises(TypeError, match=r"Batchable.*SearchPolicy"):
        as_batch([object()])
    with pytest.raises(TypeError, match="one kind"):
        as_batch([make_policy("basic_motion"), TowardsLKP()])
    with pytest.raises(TypeError, match="basic-motion policies only"):
        make_policy("basic_motion").batched([make_policy("sweep")])  # type: ignore[attr-defined]


def _has_any(hint: object) -> bool:
    """Whether ``Any`` is in a type hint (an array's shape, numpy's ``tuple[Any, ...]``, is
    not a type at the seam)."""
    if hint is typing.Any:
        return True
    args = typing.get_args(hint)
    if typing.get_origin(hint) is np.ndarray:
        args = args[1:]
    return any(_has_any(a) for a in args if a is not Ellipsis)


def test_the_seam_is_typed_without_any() -> None:
    import baselines.contract
    import baselines.evaluation.batch
    import baselines.evaluation.episodes

    seams = [BatchPolicy.start, BatchPolicy.act, Batchable.batched, SearchPolicy.start,
             SearchPolicy.velocities, as_batch, run_batch, PerSearch.__init__,
             PerSearch.act]  # fmt: skip
    ns = {**vars(baselines.contract), **vars(baselines.evaluation.batch),
    **vars(baselines.evaluation.episodes),
          "TeamView": TeamView}  # fmt: skip
    for fn in seams:
        hints = typing.get_type_hints(fn, globalns=ns)
        assert hints, fn
        loose = [k for k, h in hints.items() if _has_any(h)]
        assert not loose, (fn.__qualname__, loose)
    assert _has_any(typing.Any) and _has_any(list[typing.Any]) and not _has_any(list[int])
