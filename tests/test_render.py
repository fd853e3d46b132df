"""Tests for wisar_env.viz.frames (frames, renderer, video) and wisar_env.viz.figures."""

from __future__ import annotations

import copy
import dataclasses
import importlib.util
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import wisar_env
from wisar_env.prediction import contour_polylines
from wisar_env.terrain import HeightMap
from wisar_env.viz import draw
from wisar_env.viz import frames as render
from wisar_env.viz.figures import FIGURES, FigureSettings, main, make_figures

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def state() -> Any:
    """A real WorldSnapshot of the tiny (non-square, 65 x 97) scenario after reset."""
    env = wisar_env.parallel_env(scenario="tiny", render_mode="rgb_array")
    env.reset(seed=0)
    return env.unwrapped.world.snapshot()


def _pixel(size_px: tuple[int, int], xy: Any) -> tuple[int, int]:
    """(row, col) of a map point in the last frame rendered at ``size_px``."""
    frame = render._frames[size_px]
    x, y = frame.ax.transData.transform(np.asarray(xy, dtype=float))
    return round(float(size_px[1] - y)), round(float(x))


@pytest.mark.parametrize("size_px", [(640, 640), (320, 240)])
def test_frame_is_uint8_rgb_of_requested_size(state: Any, size_px: tuple[int, int]) -> None:
    for view in ("auto", "map"):
        img = render.render_frame(state, size_px=size_px, view=view)
        assert img.dtype == np.uint8
        assert img.shape == (size_px[1], size_px[0], 3)


def test_env_render_returns_a_frame(state: Any) -> None:
    env = wisar_env.parallel_env(scenario="tiny", render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert isinstance(img, np.ndarray) and img.shape == (640, 640, 3) and img.dtype == np.uint8
    env.close()


def test_rendering_does_not_mutate_the_state(state: Any) -> None:
    before = copy.deepcopy({f.name: getattr(state, f.name) for f in dataclasses.fields(state)})
    render.render_frame(state, trails=True, density=True)
    for name, value in before.items():
        after = getattr(state, name)
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(after, value, err_msg=name)
        elif isinstance(value, list | tuple):
            assert len(after) == len(value), name
            for a, b in zip(after, value, strict=True):
                np.testing.assert_array_equal(a, b, err_msg=name)


def test_moving_the_target_changes_pixels_near_it_only(state: Any) -> None:
    size = (400, 300)
    old = np.asarray(state.target_m, dtype=float)
    new = old + np.array([120.0, -90.0])
    a = render.render_frame(state, size_px=size, view="map")
    b = render.render_frame(dataclasses.replace(state, target_m=new), size_px=size, view="map")
    changed = np.abs(a.astype(int) - b.astype(int)).max(axis=-1) > 0
    assert changed.any()
    rows, cols = np.nonzero(changed)
    near = np.zeros(rows.shape, dtype=bool)
    for xy in (old, new):
        r, c = _pixel(size, xy)
        assert changed[r - 6 : r + 7, c - 6 : c + 7].any(), f"no change at the target {xy}"
        near |= (np.abs(rows - r) <= 12) & (np.abs(cols - c) <= 12)
    assert near.all(), "pixels far from both target positions changed"
    np.testing.assert_array_equal(render.render_frame(state, size_px=size, view="map"), a)


def test_auto_view_frames_curves_robots_and_target(state: Any) -> None:
    from matplotlib.figure import Figure

    ax = Figure(figsize=(4, 3)).add_axes((0, 0, 1, 1))
    x0, x1, y0, y1 = render.draw_state(ax, state, view="auto")
    pts = np.concatenate(
        [contour_polylines(state.curves)[-1], state.robots_m, state.target_m[None]]
    )
    assert (pts[:, 0] >= x0).all() and (pts[:, 0] <= x1).all()
    assert (pts[:, 1] >= y0).all() and (pts[:, 1] <= y1).all()
    assert (x1 - x0) / (y1 - y0) == pytest.approx(4 / 3)  # equal aspect in a 4:3 axes
    mx0, mx1, _, _ = render.draw_state(ax, state, view="map")
    assert x1 - x0 < mx1 - mx0  # zoomed in


def test_options_change_the_image(state: Any) -> None:
    plain = render.render_frame(state, view="map")
    assert not np.array_equal(render.render_frame(state, view="map", density=True), plain)
    assert not np.array_equal(render.render_frame(state, view="auto"), plain)


def test_terrain_shading_is_cached(monkeypatch: pytest.MonkeyPatch, state: Any) -> None:
    hm = HeightMap.generate(np.random.default_rng(5), shape=(33, 49), cell_size_m=20.0)
    calls: list[HeightMap] = []
    real = draw._shade

    def counting(m: HeightMap) -> Any:
        calls.append(m)
        return real(m)

    monkeypatch.setattr(draw, "_shade", counting)
    assert render.shaded_terrain(hm) is render.shaded_terrain(hm)
    other = dataclasses.replace(state, heightmap=hm)
    render.render_frame(other)
    render.render_frame(other)
    assert len(calls) == 1
    img = render.shaded_terrain(hm)
    assert img.shape == (33, 49, 3) and img.dtype == np.uint8 and not img.flags.writeable


def test_bad_arguments_are_rejected(state: Any) -> None:
    with pytest.raises(ValueError, match="view"):
        render.render_frame(state, view="zoom")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="size_px"):
        render.render_frame(state, size_px=(10, 640))
    with pytest.raises(TypeError, match="size_px"):
        render.render_frame(state, size_px=(640.0, 640))  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="curves"):
        render.render_frame(type("S", (), {"t_s": 0.0})())
    with pytest.raises(ValueError, match="render_mode"):
        render.Renderer("ansi")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="colour"):
        render.Renderer("rgb_array", colour="red")


def test_renderer_modes(state: Any) -> None:
    r = render.Renderer("rgb_array", size_px=(200, 160), view="map", trails=True)
    img = r.render(state)
    assert img is not None and img.shape == (160, 200, 3)
    r.close()
    assert render.Renderer(None).render(state) is None


def test_human_mode_draws_a_window_and_closes() -> None:
    code = (
        "import wisar_env, matplotlib.pyplot as plt\n"
        "from wisar_env.viz.frames import Renderer\n"
        "env = wisar_env.parallel_env(scenario='tiny'); env.reset(seed=0)\n"
        "r = Renderer('human', size_px=(300, 300))\n"
        "assert r.render(env.unwrapped.world.snapshot()) is None\n"
        "assert plt.get_fignums(), 'no window'\n"
        "r.close(); assert not plt.get_fignums()\n"
    )
    envvars = os.environ | {"MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], env=envvars, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_write_episode_gif_has_all_frames(tmp_path: Path) -> None:
    from PIL import Image

    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 256, (48, 64, 3), dtype=np.uint8) for _ in range(5)]
    red = (198, 40, 40)  # TARGET_COLOR: a few pixels of it must keep their exact colour
    frames[3][10:13, 20:23] = red
    path = render.write_episode(frames, tmp_path / "sub" / "ep.gif", fps=5)
    with Image.open(path) as im:
        assert getattr(im, "n_frames", 1) == 5 and im.size == (64, 48)
        assert im.info["duration"] == 200
        im.seek(3)
        assert im.convert("RGB").getpixel((21, 11)) == red
    with pytest.raises(ValueError, match=r"frames\[1\]"):
        render.write_episode([frames[0], frames[1][:10]], tmp_path / "x.gif")
    with pytest.raises(ValueError, match="empty"):
        render.write_episode([], tmp_path / "x.gif")
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        render.write_episode(frames, tmp_path / "x.avi")


@pytest.mark.skipif(
    importlib.util.find_spec("imageio_ffmpeg") is not None, reason="imageio-ffmpeg installed"
)
def test_write_episode_mp4_names_the_missing_extra(tmp_path: Path) -> None:
    frame = np.zeros((32, 32, 3), dtype=np.uint8)
    with pytest.raises(ImportError, match="imageio-ffmpeg"):
        render.write_episode([frame], tmp_path / "ep.mp4")
    assert not (tmp_path / "ep.mp4").exists()


def test_import_does_not_load_matplotlib() -> None:
    code = (
        "import sys, wisar_env.viz.frames, wisar_env.viz.figures\n"
        "bad = [m for m in ('matplotlib', 'PIL') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    envvars = os.environ | {"PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", code], env=envvars, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_figures_on_quick_settings(tmp_path: Path) -> None:
    from PIL import Image

    written = make_figures(tmp_path, FigureSettings.quick())
    assert [p.stem for p, _ in written] == list(FIGURES)
    for path, caption in written:
        assert caption and path.stat().st_size < 400_000
        with Image.open(path) as im:
            assert im.size[0] > 100 and im.size[1] > 100
    with pytest.raises(ValueError, match="unknown figure"):
        make_figures(tmp_path, FigureSettings.quick(), ["fig99"])


def test_figures_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0 and "--out" in capsys.readouterr().out
    out = tmp_path / "figs"
    assert main(["--quick", "--out", str(out), "--only", "fig2b_rays_flat"]) == 0
    assert (out / "fig2b_rays_flat.png").is_file()
    assert "fig2b_rays_flat.png: Fig. 2(b)" in capsys.readouterr().out


def _rgb(color: str) -> np.ndarray:
    from matplotlib.colors import to_rgb

    return np.array(to_rgb(color)) * 255.0


def test_markers_are_drawn_where_the_things_are(state: Any) -> None:
    """Map view of the non-square tiny map, with robots, person and LKP at chosen positions
    (clear of each other, the obstacles and the shelters): the pixel under each robot has the
    robot colour, the one under the person the person's red, the LKP's the white of its star;
    and none of those colours where the same things would be with x and y swapped."""
    from wisar_env.viz.draw import ROBOT_COLOR, TARGET_COLOR

    size = (480, 360)
    robots = np.array([[-300.0, -200.0], [-300.0, 200.0], [330.0, 180.0], [260.0, -150.0]])
    target = np.array([140.0, -250.0])
    st = dataclasses.replace(state, robots_m=robots, target_m=target)
    img = render.render_frame(st, size_px=size, view="map").astype(float)

    def colour_at(xy: Any) -> np.ndarray:
        r, c = _pixel(size, xy)
        return img[r, c]

    for xy in robots:
        assert np.abs(colour_at(xy) - _rgb(ROBOT_COLOR)).max() < 12, xy
        assert np.abs(colour_at(xy[::-1]) - _rgb(ROBOT_COLOR)).max() > 40, xy[::-1]
    assert np.abs(colour_at(target) - _rgb(TARGET_COLOR)).max() < 12
    assert np.abs(colour_at(target[::-1]) - _rgb(TARGET_COLOR)).max() > 40
    assert colour_at(state.lkp_m).min() > 245  # the white star over the LKP


def test_contours_are_drawn_along_the_curves(state: Any) -> None:
    """Around each of 64 points along every curve's polyline some pixel is darker (the black
    contour line) than there once the curves are moved clear of where they were, for nearly
    all points."""
    size = (480, 360)
    state = dataclasses.replace(state, robots_m=np.full((4, 2), 450.0))  # off the curves
    curves = state.curves
    far = np.abs(contour_polylines(curves, 64)[..., 0] - curves.origin_m[0]).max()
    d = np.array([2.0 * far + 20.0, 0.0])  # clear of every curve
    moved = dataclasses.replace(curves, origin_m=curves.origin_m + d, points_m=curves.points_m + d)
    a = render.render_frame(state, size_px=size, view="map").astype(float).sum(axis=-1)
    pix = [_pixel(size, p) for p in contour_polylines(curves, 64).reshape(-1, 2)]
    b = (
        render.render_frame(dataclasses.replace(state, curves=moved), size_px=size, view="map")
        .astype(float)
        .sum(axis=-1)
    )
    darker = np.array(
        [a[r - 1 : r + 2, c - 1 : c + 2].min() < b[r - 1 : r + 2, c - 1 : c + 2].min() - 100.0
         for r, c in pix]
    )  # fmt: skip
    assert darker.mean() > 0.95
