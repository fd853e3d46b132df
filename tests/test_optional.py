"""Optional dependencies fail with one line naming the extra and both install commands."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from wisar_env import _optional
from wisar_env._optional import MissingExtraError, install_hint, require_extra


@pytest.fixture
def without(monkeypatch: pytest.MonkeyPatch) -> Any:
    """``without("torch", ...)``: those modules look uninstalled to ``require_extra``."""

    def hide(*names: str) -> None:
        real = importlib.util.find_spec

        def find_spec(name: str, *args: Any) -> Any:
            return None if name in names else real(name, *args)

        monkeypatch.setattr(_optional.importlib.util, "find_spec", find_spec)

    return hide


def _one_line(exc: BaseException, extra: str) -> str:
    text = str(exc)
    assert "\n" not in text
    assert f'pip install -e ".[{extra}]"' in text and f'pip install "wisar-env[{extra}]"' in text
    assert f"{extra!r} extra" in text
    return text


def test_hint_names_checkout_and_release() -> None:
    assert install_hint("geo") == (
        'pip install -e ".[geo]" in a checkout, pip install "wisar-env[geo]" from a release'
    )
    require_extra("train", "x", modules=["numpy"])  # present: no error
    with pytest.raises(ValueError, match="extra='nope' is unknown"):
        require_extra("nope", "x")


def test_ppo_policy_without_torch(without: Any, capsys: pytest.CaptureFixture[str]) -> None:
    from baselines import make_policy
    from baselines.evaluate import main

    without("torch")
    with pytest.raises(MissingExtraError) as info:
        make_policy("ppo:training/checkpoints/ppo_paper6/model.zip")
    text = _one_line(info.value, "train")
    assert text.startswith("ppo: policies need the 'train' extra (torch not installed)")
    with pytest.raises(SystemExit) as done:
        main(
            ["--policy", "ppo:training/checkpoints/ppo_paper6", "--episodes", "1", "--no-progress"]
        )
    assert done.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wisar-eval: error: ppo: policies need")


def test_geotiff_without_rasterio(without: Any, tmp_path: Path) -> None:
    from wisar_env.terrain import HeightMap

    path = tmp_path / "dem.tif"
    path.write_bytes(b"II*\x00")  # never parsed: the check comes first
    without("rasterio")
    with pytest.raises(MissingExtraError) as info:
        HeightMap.from_file(path)
    assert _one_line(info.value, "geo").startswith("GeoTIFF heightmaps need the 'geo' extra")


def test_mp4_without_imageio(without: Any, tmp_path: Path) -> None:
    from wisar_env.viz.frames import write_episode

    without("imageio_ffmpeg")
    frames = [np.zeros((8, 8, 3), np.uint8)] * 2
    with pytest.raises(MissingExtraError) as info:
        write_episode(frames, tmp_path / "a.mp4")
    assert "(imageio-ffmpeg not installed)" in _one_line(info.value, "video")
    assert not (tmp_path / "a.mp4").exists()
    write_episode(frames, tmp_path / "a.gif")  # a GIF needs only Pillow
