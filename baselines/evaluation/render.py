"""Watch an episode of any policy, scenario and seed as GIF or MP4 (console ``wisar-render``).

Each frame shows what [M11] Fig. 13 shows: the terrain, the isoprobability curves and their
control points, the robots and the lost person with their trails, clues, obstacles and shelters,
and the clock (search time in the title). The episode is the one ``wisar-eval`` runs with the
same ``--scenario``, ``--seed``, grid and ``--episode`` index, so a row of an evaluation can be
watched as it happened. A ``.gif`` needs only Pillow; an ``.mp4`` needs the ``video`` extra.

The file is written atomically (a temporary file beside it, then renamed), and an existing file
is kept unless ``--overwrite`` is given; a failed write (a full disk) ends in one line naming
the file and the cause, exit status 1, and leaves no file behind.

Examples::

    wisar-render --out episode.gif                                  # basic motion, episode 0
    wisar-render --policy nonprobabilistic --episode 17 --out e17.mp4
    wisar-render --policy ppo:runs/demo/model.zip --robots 6 --out ppo.gif
    wisar-render --scenario jacksboro --view map --size 720 --out real.gif
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

import wisar_env
from baselines import make_policy
from baselines.evaluate import EpisodeResult, EpisodeSpec, _parse_set, episode_grid, run_episode
from baselines.evaluation.outputs import WriteError, failure_line, naming
from wisar_env._optional import MissingExtraError, require_extra

__all__ = ["main", "render_episode"]


def render_episode(
    policy: str,
    out: str | Path,
    *,
    scenario: str = "paper_example",
    overrides: dict[str, Any] | None = None,
    episode: int = 0,
    seed: int = 0,
    n_speeds: int = 10,
    n_directions: int = 50,
    every: int = 2,
    size_px: int = 480,
    view: str = "auto",
    fps: int = 10,
    overwrite: bool = False,
    progress: bool = True,
) -> tuple[Path, EpisodeResult, int]:
    """Play one episode of the evaluator's grid and write it as a GIF or MP4.

    Args:
        policy: A policy spec (``basic_motion``, ..., ``ppo:PATH``).
        out: ``.gif`` or ``.mp4`` path.
        scenario, overrides: The env, as for ``wisar-eval``.
        episode: Index into the ``n_speeds x n_directions`` grid of ``wisar-eval``.
        seed: The grid's base seed (episode ``i`` is seeded ``seed + i``).
        every: Draw one frame every ``every`` env steps (and the last step).
        size_px: Frame width and height, pixels.
        view: ``"auto"`` (follow the curves and robots) or ``"map"`` (the whole map).
        fps: Frames per second of the file.
        overwrite: Replace an existing ``out``.
        progress: Show a progress bar (stderr).

    Returns:
        The path written, the episode's result, and the number of frames.

    Raises:
        FileExistsError: If ``out`` exists and ``overwrite`` is False.
        ValueError: On a bad suffix, index, ``every``, size, policy or scenario.
        MissingExtraError: For ``.mp4`` without the ``video`` extra, ``ppo:`` without ``train``.
        baselines.evaluation.outputs.WriteError: If the file cannot be written (e.g. a full
            disk); no file, not even the temporary one, is left.
    """
    from wisar_env.viz.frames import render_frame

    path = Path(out)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, got {path.name!r}")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path} exists; pass --overwrite to replace it")
    if suffix == ".mp4":
        require_extra("video", "MP4 videos (a .gif needs only Pillow)")
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    env = wisar_env.parallel_env(scenario=scenario, **dict(overrides or {}))
    grid = episode_grid(env.unwrapped.config.target.person_speed_pdf, n_speeds, n_directions, seed)
    if not 0 <= episode < len(grid):
        raise ValueError(f"episode must be in [0, {len(grid) - 1}], got {episode}")
    spec: EpisodeSpec = grid[episode]
    pol = make_policy(policy)
    cfg = env.unwrapped.config
    total = math.ceil(cfg.episode.time_limit_s / cfg.episode.decision_dt_s) + 1
    bar = _progress(total, progress)
    frames: list[NDArray[np.uint8]] = []
    step = [0]

    def draw(e: Any) -> None:
        state = e.unwrapped.world.snapshot()
        if step[0] % every == 0 or not e.agents:
            frame = render_frame(state, size_px=(size_px, size_px), view=view, trails=True)  # type: ignore[arg-type]
            frames.append(frame)
        step[0] += 1
        bar.update(1)

    result, _ = run_episode(env, pol, spec, on_step=draw)
    bar.close()
    env.close()
    _write_atomically(frames, path, fps=fps, overwrite=overwrite)
    return path, result, len(frames)


def _write_atomically(
    frames: Sequence[NDArray[np.uint8]], path: Path, *, fps: int, overwrite: bool
) -> None:
    """The frames into a temporary file beside ``path``, then renamed over it (a failure: a
    :class:`~baselines.evaluation.outputs.WriteError` naming ``path``, and the temporary file
    removed).

    Not :func:`baselines.evaluation.io.atomic_write`: the video writers need a file name, not a
    file.
    """
    from wisar_env.viz.frames import write_episode

    with naming(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; the final file gets the usual mode
    try:
        with naming(path):
            write_episode(frames, tmp, fps=fps)
        if path.exists() and not overwrite:  # appeared while we rendered
            raise FileExistsError(f"{path} exists; pass --overwrite to replace it")
        with naming(path):
            os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _progress(total: int, enabled: bool) -> Any:
    if enabled:
        from tqdm.auto import tqdm

        return tqdm(total=total, desc="steps", unit="step", file=sys.stderr)
    from baselines.evaluation.runner import progress_bar as null_bar

    return null_bar(total, False)


def _parser() -> argparse.ArgumentParser:
    """``wisar-render``'s arguments (the module docstring is the description)."""
    parser = argparse.ArgumentParser(
        prog="wisar-render",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--policy",
        default="basic_motion",
        metavar="NAME",
        help="basic_motion (default), nonprobabilistic, random, sweep, or ppo:PATH",
    )
    parser.add_argument("--scenario", default="paper_example", choices=sorted(wisar_env.SCENARIOS))
    parser.add_argument("--robots", type=int, help="number of robots (overrides the scenario)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="any config override, e.g. --set time_limit_s=3600; repeatable",
    )
    parser.add_argument("--episode", type=int, default=0, help="index into wisar-eval's grid")
    parser.add_argument("--seed", type=int, default=0, help="the grid's base seed (default 0)")
    parser.add_argument("--speeds", type=int, default=10, help="grid speeds, as wisar-eval")
    parser.add_argument("--directions", type=int, default=50, help="grid directions, as wisar-eval")
    parser.add_argument("--every", type=int, default=2, help="a frame every N steps (default 2)")
    parser.add_argument("--size", type=int, default=480, help="frame size, pixels (default 480)")
    parser.add_argument(
        "--view", choices=["auto", "map"], default="auto", help="zoom (auto) or map"
    )
    parser.add_argument("--fps", type=int, default=10, help="frames per second (default 10)")
    parser.add_argument("--out", type=Path, default=Path("episode.gif"), help=".gif or .mp4")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing --out")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point (``wisar-render --help``)."""
    parser = _parser()
    args = parser.parse_args(argv)
    overrides = dict(_parse_set(s) for s in args.set)
    if args.robots is not None:
        overrides["n_robots"] = args.robots
    try:
        path, result, n = render_episode(
            args.policy,
            args.out,
            scenario=args.scenario,
            overrides=overrides,
            episode=args.episode,
            seed=args.seed,
            n_speeds=args.speeds,
            n_directions=args.directions,
            every=args.every,
            size_px=args.size,
            view=args.view,
            fps=args.fps,
            overwrite=args.overwrite,
            progress=not args.no_progress,
        )
    except (MissingExtraError, FileExistsError) as exc:
        parser.exit(2, f"wisar-render: error: {exc}\n")
    except WriteError as exc:
        print(failure_line("wisar-render", exc), file=sys.stderr)
        return 1
    except (ValueError, TypeError) as exc:
        parser.error(str(exc))
    found = f"found at t = {result.found_at_s:.0f} s" if result.found else "not found"
    print(f"{result.policy}, episode {result.index} (seed {result.seed}): {found}; "
          f"{n} frames -> {path}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
