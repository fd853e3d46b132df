"""Watch an episode of any policy, scenario and seed: as a replay page you can play, scrub and
compare in a browser (``--html``), or as a GIF or MP4 (console ``wisar-render``).

``--html OUT.html`` writes one self-contained page (:mod:`wisar_env.viz.replay`) that works
offline; ``--compare A B`` puts the same episode (same seed, same person) of two policies side
by side on one clock; ``--save-recording FILE.json`` keeps the recorded trajectories (the
``wisar-replay`` format of :mod:`wisar_env.viz.recording`), and ``--from-recording FILE.json``
makes the page from such a file without playing anything.

Each frame shows what [M11] Fig. 13 shows: the terrain, the isoprobability curves and their
control points, the robots and the lost person with their trails, clues, obstacles and shelters,
and the clock (search time in the title). The episode is the one ``wisar-eval`` runs with the
same ``--scenario``, ``--seed``, grid and ``--episode`` index, so a row of an evaluation can be
watched as it happened. A ``.gif`` needs only Pillow; an ``.mp4`` needs the ``video`` extra.

The file is written atomically (a temporary file beside it, then renamed), and an existing file
is kept unless ``--overwrite`` is given; a failed write (a full disk) ends in one line naming
the file and the cause, exit status 1, and leaves no file behind.

Examples::

    wisar-render --html replay.html --open                          # basic motion, episode 0
    wisar-render --html cmp.html --compare basic_motion ppo:training/checkpoints/team19
    wisar-render --html r.html --save-recording r.json      # and the recorded trajectories
    wisar-render --html again.html --from-recording r.json  # the page again, nothing played
    wisar-render --out episode.gif                                  # basic motion, episode 0
    wisar-render --policy nonprobabilistic --episode 17 --out e17.mp4
    wisar-render --policy ppo:runs/demo/model.zip --robots 6 --out ppo.gif
    wisar-render --scenario jacksboro --view map --size 720 --out real.gif
"""

from __future__ import annotations

import argparse
import json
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
from baselines.evaluation.io import atomic_write_text
from baselines.evaluation.outputs import WriteError, failure_line, naming
from wisar_env._optional import MissingExtraError, require_extra

__all__ = ["main", "record_episodes", "render_episode", "render_html"]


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


def _task_name(scenario: str, overrides: dict[str, Any] | None) -> str:
    extra = ", ".join(f"{k}={v}" for k, v in sorted((overrides or {}).items()))
    return f"{scenario} ({extra})" if extra else scenario


def record_episodes(
    policies: Sequence[str],
    *,
    scenario: str | None = None,
    overrides: dict[str, Any] | None = None,
    episode: int = 0,
    seed: int = 0,
    n_speeds: int = 10,
    n_directions: int = 50,
    progress: bool = True,
    spec: EpisodeSpec | None = None,
) -> tuple[dict[str, Any], list[EpisodeResult]]:
    """Play one episode of the evaluator's grid for each of ``policies`` (the same seed and
    person for all) and record it: a ``wisar-replay`` document
    (:mod:`wisar_env.viz.recording`) and the episodes' results, as ``wisar-eval`` reports them.

    The env is ``wisar-eval``'s (:func:`baselines.evaluate.resolve_env`): ``scenario`` (None:
    ``paper_example``, or the one saved with a ``ppo:`` checkpoint) and ``overrides``, over
    the env a checkpoint was trained on where one names it. ``spec`` plays that episode
    instead of the grid's ``episode`` (:func:`episode_of_record`: a row of a run's records).

    Raises:
        ValueError: On a bad index, policy, scenario, or not 1 or 2 policies.
        MissingExtraError: For ``ppo:`` without the ``train`` extra.
    """
    from wisar_env.viz.recording import Recorder, recording

    if not 1 <= len(policies) <= 2:
        raise ValueError(f"give one policy, or two to compare, got {len(policies)}")
    from baselines.evaluate import resolve_env

    pols = [make_policy(p) for p in policies]  # every spec checked before anything plays
    run_env, _ = resolve_env(policies, scenario, dict(overrides or {}))
    env = run_env.parallel_env()  # one env: each episode starts with its own reset
    cfg = env.unwrapped.config
    if spec is None:
        grid = episode_grid(cfg.target.person_speed_pdf, n_speeds, n_directions, seed)
        if not 0 <= episode < len(grid):
            raise ValueError(f"episode must be in [0, {len(grid) - 1}], got {episode}")
        spec = grid[episode]
    steps = math.ceil(cfg.episode.time_limit_s / cfg.episode.decision_dt_s) + 1
    episodes, results = [], []
    for name, pol in zip(policies, pols, strict=True):
        rec = Recorder()
        bar = _progress(steps, progress)

        def on_step(e: Any, rec: Any = rec, bar: Any = bar) -> None:
            rec(e)
            bar.update(1)

        result, _ = run_episode(env, pol, spec, on_step=on_step)
        bar.close()
        title = {"task": _task_name(run_env.scenario, overrides), "policy": name, "seed": spec.seed,
                 "index": spec.index, "n_robots": int(cfg.robots.n_robots),
                 "target_speed_mps": spec.target_speed_mps,
                 "target_heading_rad": spec.target_heading_rad}  # fmt: skip
        outcome = {"found": result.found, "found_at_s": result.found_at_s,
                   "clues_found": result.clues_found, "steps": result.steps}  # fmt: skip
        episodes.append((rec, title, outcome))
        results.append(result)
    env.close()
    return recording(episodes), results


Replayed = tuple[dict[str, Any], EpisodeSpec, "str | None", dict[str, Any]]


def episode_of_record(source: str | Path, row: int) -> Replayed:
    """Row ``row`` (from 0) of the episode records in ``source`` (a ``wisar-eval`` run folder,
    its ``episodes.jsonl``, an ``episodes.json``, or a shipped ``.jsonl.gz``), as
    ``(record, spec, scenario, overrides)``: the episode to play again, and the env of the run
    where the folder's ``evaluation.json`` names it (else ``None, {}``), with the record's team
    size and ray count.

    Raises:
        ValueError: If ``row`` is out of range or the records are not episode records.
    """
    from baselines.evaluation.summarise import read_records

    records = read_records([Path(source)])
    if not 0 <= row < len(records):
        raise ValueError(f"--row must be in [0, {len(records) - 1}] for {source}, got {row}")
    rec = records[row]
    folder = Path(source) if Path(source).is_dir() else Path(source).parent
    scenario, overrides = None, {}
    plan = folder / "evaluation.json"
    if plan.is_file():
        saved = json.loads(plan.read_text(encoding="utf-8"))
        scenario, overrides = saved.get("scenario"), dict(saved.get("overrides") or {})
    overrides["n_rays"] = int(rec["n_rays"])
    if rec.get("robots") is not None:
        overrides["n_robots"] = int(rec["robots"])
    spec = EpisodeSpec(int(rec["index"]), int(rec["seed"]), float(rec["target_speed_mps"]),
                       float(rec["target_heading_rad"]))  # fmt: skip
    return rec, spec, scenario, overrides


def _check_replayed(rec: dict[str, Any], result: EpisodeResult, source: Any, row: int) -> None:
    """The episode played again must end as its record says (else the env differs)."""
    same = result.found == rec["found"] and (
        not result.found or abs(float(result.found_at_s or 0.0) - float(rec["found_at_s"])) < 1e-6
    )
    if not same:
        now = f"found at {result.found_at_s:.1f} s" if result.found else "not found"
        then = f"found at {rec['found_at_s']:.1f} s" if rec["found"] else "not found"
        raise ValueError(
            f"row {row} of {source} played again is {now}, but its record says {then}: it was "
            "played on another env; give that run's --scenario, --robots and --set"
        )


def _refuse_existing(paths: Sequence[Path | None], overwrite: bool) -> None:
    """Raise FileExistsError for the first of ``paths`` that exists, unless ``overwrite``."""
    for p in paths:
        if p is not None and p.exists() and not overwrite:
            raise FileExistsError(f"{p} exists; pass --overwrite to replace it")


def render_html(
    doc: dict[str, Any], out: str | Path, *, overwrite: bool = False,
    recording_out: str | Path | None = None,
) -> Path:  # fmt: skip
    """Write the replay page of the recording ``doc`` to ``out`` (and, with ``recording_out``,
    the recording itself as JSON), each atomically.

    Raises:
        FileExistsError: If a file to write exists and ``overwrite`` is False (nothing is
            written).
        ValueError: If ``out`` does not end in .html, or ``doc`` is not a valid recording.
        baselines.evaluation.outputs.WriteError: If a file cannot be written.
    """
    from wisar_env.viz.replay import replay_html

    path = Path(out)
    if path.suffix.lower() not in (".html", ".htm"):
        raise ValueError(f"--html must end in .html, got {path.name!r}")
    targets = [path] + ([Path(recording_out)] if recording_out is not None else [])
    _refuse_existing(targets, overwrite)
    page = replay_html(doc)
    texts = [page] + ([json.dumps(doc, separators=(",", ":"))] if recording_out is not None else [])
    for p, text in zip(targets[::-1], texts[::-1], strict=True):  # the page last
        with naming(p):
            p.parent.mkdir(parents=True, exist_ok=True)
            atomic_write_text(p, text)
    return path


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
    parser.add_argument("--scenario", choices=sorted(wisar_env.SCENARIOS),
                        help="the env (default paper_example, or a checkpoint's own)")  # fmt: skip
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
    parser.add_argument("--html", type=Path, metavar="OUT.html",
                        help="write the replay page (instead of --out's video)")  # fmt: skip
    parser.add_argument("--compare", nargs=2, metavar=("POLICY_A", "POLICY_B"),
                        help="with --html: one episode of two policies, side by side")  # fmt: skip
    parser.add_argument("--save-recording", type=Path, metavar="FILE.json",
                        help="with --html: also write the recorded episode(s)")  # fmt: skip
    parser.add_argument("--from-episodes", type=Path, metavar="RUN",
                        help="with --html: play row --row of a run's records again (a "
                        "wisar-eval folder, episodes.jsonl, or a shipped .jsonl.gz)")  # fmt: skip
    parser.add_argument("--row", type=int, default=0, help="with --from-episodes (from 0)")
    parser.add_argument("--open", action="store_true",
                        help="with --html: open the page in the default browser")  # fmt: skip
    parser.add_argument("--from-recording", type=Path, metavar="FILE.json",
                        help="with --html: the page of a recording; nothing is played")  # fmt: skip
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
    if args.html is None and (args.compare or args.save_recording or args.from_recording
                              or args.open or args.from_episodes):  # fmt: skip
        parser.error("--compare, --save-recording, --from-recording, --from-episodes and "
                     "--open go with --html OUT.html")  # fmt: skip
    if args.html is not None:
        return _main_html(parser, args, overrides)
    try:
        path, result, n = render_episode(
            args.policy,
            args.out,
            scenario=args.scenario or "paper_example",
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
    except (MissingExtraError, FileExistsError, WriteError, ValueError, TypeError) as exc:
        return _failure(parser, exc)
    found = f"found at t = {result.found_at_s:.0f} s" if result.found else "not found"
    print(f"{result.policy}, episode {result.index} (seed {result.seed}): {found}; "
          f"{n} frames -> {path}")  # fmt: skip
    return 0


def _failure(parser: argparse.ArgumentParser, exc: Exception) -> int:
    """The CLI's answer to a failed render: 1 for a file that could not be written (one line),
    else a usage error (exit 2) naming the problem."""
    if isinstance(exc, WriteError):
        print(failure_line("wisar-render", exc), file=sys.stderr)
        return 1
    if isinstance(exc, (MissingExtraError, OSError)):
        parser.exit(2, f"wisar-render: error: {exc}\n")
    parser.error(str(exc))


def _main_html(parser: argparse.ArgumentParser, args: argparse.Namespace,
               overrides: dict[str, Any]) -> int:  # fmt: skip
    """``wisar-render --html``: record (or read) the episode(s), then write the page."""
    from wisar_env.viz.recording import read_recording

    try:
        _refuse_existing([args.html, args.save_recording], args.overwrite)  # before playing
        if args.from_recording is not None:
            doc = read_recording(args.from_recording)
        elif args.from_episodes is not None:
            rec, spec, scenario, saved = episode_of_record(args.from_episodes, args.row)
            policies = args.compare or [rec["policy"]]
            doc, results = record_episodes(
                policies, scenario=args.scenario or scenario, overrides={**saved, **overrides},
                spec=spec, progress=not args.no_progress,
            )  # fmt: skip
            if rec["policy"] in policies:
                _check_replayed(rec, results[policies.index(rec["policy"])], args.from_episodes,
                                args.row)  # fmt: skip
        else:
            doc, _ = record_episodes(
                args.compare or [args.policy], scenario=args.scenario, overrides=overrides,
                episode=args.episode, seed=args.seed, n_speeds=args.speeds,
                n_directions=args.directions, progress=not args.no_progress,
            )  # fmt: skip
        path = render_html(doc, args.html, overwrite=args.overwrite,
                           recording_out=args.save_recording)  # fmt: skip
    except (MissingExtraError, FileExistsError, FileNotFoundError, WriteError, ValueError,
            TypeError) as exc:  # fmt: skip
        return _failure(parser, exc)
    for ep in doc["episodes"]:
        o, t = ep["outcome"], ep["title"]
        found = f"found at t = {o['found_at_s']:.0f} s" if o["found"] else "not found"
        print(f"{t['policy']}, episode {t['index']} (seed {t['seed']}): {found}")
    size = path.stat().st_size / 1e6
    print(f"replay page ({size:.2f} MB) -> {path}; open it in a browser")
    if args.open:
        import webbrowser

        if not webbrowser.open(path.resolve().as_uri()):
            print("wisar-render: no browser to open; open the file yourself", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
