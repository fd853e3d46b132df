"""``wisar-eval --backend ray``: the same results as the local backend, on a local Ray with 2
CPUs (``slow``; needs the ``ray`` extra)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from baselines.evaluate import evaluate, main
from baselines.evaluation.ray_backend import _chunks

GRID = {"scenario": "tiny", "overrides": {"time_limit_s": 900.0}, "n_speeds": 2, "n_directions": 3}


def test_chunks_cover_every_task_once_in_order() -> None:
    for n, k in [(1, 8), (7, 3), (12, 4), (500, 32), (5, 0)]:
        parts = _chunks(n, k)
        assert [i for r in parts for i in r] == list(range(n))
        assert len(parts) <= max(1, k)


def test_address_needs_the_ray_backend() -> None:
    with pytest.raises(SystemExit):
        main(["--address", "auto", "--episodes", "1"])
    with pytest.raises(ValueError, match="backend='dask' is invalid"):
        evaluate(["random"], backend="dask", episodes=1, progress=False, **GRID)


@pytest.mark.slow
def test_ray_backend_matches_local(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason='needs the ray extra: pip install -e ".[ray]"')
    policies = ["basic_motion", "random"]
    local = evaluate(policies, workers=1, progress=False, **GRID)
    remote = evaluate(policies, backend="ray", workers=2, progress=False, **GRID)
    assert remote == local  # every field of every episode, in the same order
    args = ["--scenario", "tiny", "--speeds", "2", "--directions", "3", "--no-progress",
            "--set", "time_limit_s=900", "--policy", "basic_motion"]  # fmt: skip
    assert main([*args, "--workers", "1", "--out", str(tmp_path / "local")]) == 0
    assert main([*args, "--backend", "ray", "--workers", "2", "--out", str(tmp_path / "ray")]) == 0
    rows = [
        json.loads((tmp_path / d / "summary.json").read_text())["rows"] for d in ("local", "ray")
    ]
    assert rows[0] == rows[1]
    table = [
        (tmp_path / d / "summary.md").read_text().split("Command")[0] for d in ("local", "ray")
    ]
    assert table[0] == table[1]
