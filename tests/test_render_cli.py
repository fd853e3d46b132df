"""``wisar-render``: an evaluator episode as an animated file, written atomically."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from baselines.evaluate import evaluate
from baselines.evaluation.render import main, render_episode

SHORT = {"time_limit_s": 300.0}  # 10 steps of 30 s


def test_gif_has_one_frame_per_step_and_matches_the_evaluator(tmp_path: Path) -> None:
    """``every=1``: the reset plus one frame per step; the episode is wisar-eval's episode 3."""
    out = tmp_path / "sub" / "e.gif"
    path, result, n = render_episode(
        "basic_motion", out, scenario="tiny", overrides=SHORT, episode=3, n_speeds=2,
        n_directions=2, every=1, size_px=96, progress=False,
    )  # fmt: skip
    assert path == out and n == result.steps + 1
    ref = evaluate(["basic_motion"], scenario="tiny", overrides=SHORT, n_speeds=2,
                   n_directions=2, progress=False)[3]  # fmt: skip
    assert result == ref
    with Image.open(out) as im:
        assert im.size == (96, 96) and im.n_frames >= 2
    assert [p.name for p in out.parent.iterdir()] == ["e.gif"]  # no temporary file left


def test_refuses_to_overwrite_unless_asked(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "e.gif"
    out.write_bytes(b"keep")
    argv = ["--scenario", "tiny", "--set", json.dumps(300.0).join(["time_limit_s=", ""]),
            "--size", "96", "--no-progress", "--out", str(out)]  # fmt: skip
    with pytest.raises(SystemExit) as done:
        main(argv)
    assert done.value.code == 2 and "pass --overwrite" in capsys.readouterr().err
    assert out.read_bytes() == b"keep"
    assert main([*argv, "--overwrite", "--every", "5"]) == 0
    assert "frames ->" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.format == "GIF"


def test_bad_arguments(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        render_episode("basic_motion", tmp_path / "e.png", scenario="tiny")
    with pytest.raises(ValueError, match=r"episode must be in \[0, 3\]"):
        render_episode("basic_motion", tmp_path / "e.gif", scenario="tiny", episode=4,
                       n_speeds=2, n_directions=2, progress=False)  # fmt: skip
    with pytest.raises(ValueError, match="unknown policy"):
        render_episode("nope", tmp_path / "e.gif", scenario="tiny", progress=False)
    assert not list(tmp_path.iterdir())


def test_help_lists_the_options(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        main(["--help"])
    text = capsys.readouterr().out
    for flag in ("--policy", "--scenario", "--episode", "--seed", "--overwrite", "--out"):
        assert flag in text


def test_renders_a_ppo_policy(tmp_path: Path) -> None:
    """``ppo:`` policies render like scripted ones (the shipped 6-robot checkpoint, 10 steps)."""
    pytest.importorskip(
        "stable_baselines3", reason='needs the train extra: pip install -e ".[train]"'
    )
    ckpt = Path(__file__).resolve().parents[1] / "training" / "checkpoints" / "ppo_paper6"
    out = tmp_path / "ppo.gif"
    argv = ["--policy", f"ppo:{ckpt}", "--robots", "6", "--set", "time_limit_s=300",
            "--size", "96", "--every", "5", "--no-progress", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0  # (it may warn that the time limit differs from training)
    with Image.open(out) as im:
        assert im.n_frames >= 2
