"""Fault tests (issue 10 item 9-10): no lost run, usage errors instead of tracebacks.

SIGTERM on a tiny ``wisar-train``, a folder that cannot be written, a full disk (a patched
writer, ``/dev/full`` under the real PNG writers, a small tmpfs where the tests may mount one),
a killed evaluator worker, ``--resume``, and the CLI edges.
"""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from baselines.evaluate import evaluate, main, write_outputs
from baselines.evaluation.io import JsonLines, atomic_write_text, read_json_lines

ROOT = Path(__file__).resolve().parents[1]
TINY = ["--scenario", "tiny", "--speeds", "1", "--directions", "2", "--workers", "1",
        "--no-progress"]  # fmt: skip


def _env() -> dict[str, str]:
    return os.environ | {"PYTHONPATH": str(ROOT)}


# ---------------------------------------------------------------------- the writer
def test_atomic_write_keeps_the_old_file_on_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import baselines.evaluation.io

    target = tmp_path / "summary.json"
    atomic_write_text(target, '{"good": 1}')

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(baselines.evaluation.io.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        atomic_write_text(target, '{"half": ')
    assert target.read_text() == '{"good": 1}'
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]  # no temporary left


def test_evaluator_outputs_survive_a_full_disk(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import baselines.evaluation.io

    res = evaluate(["random"], scenario="tiny", n_speeds=1, n_directions=2, progress=False)
    meta = {"scenario": "tiny", "command": "x", "wall_s": 1.0, "time_limit_s": 1800.0}
    write_outputs(res, tmp_path, meta=meta)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    monkeypatch.setattr(baselines.evaluation.io.os, "fsync", lambda fd: (_ for _ in ()).throw(
        OSError(errno.ENOSPC, "No space left on device")))  # fmt: skip
    with pytest.raises(OSError):
        write_outputs(res[:1], tmp_path, meta=meta)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_json_lines_drop_a_torn_last_line(tmp_path: Path) -> None:
    path = tmp_path / "e.jsonl"
    path.write_text('{"a": 1}\n{"a": 2')  # the writer died mid-line
    assert list(read_json_lines(path)) == [{"a": 1}]
    with JsonLines(path) as w:
        w.write({"a": 3})
    assert list(read_json_lines(path)) == [{"a": 1}, {"a": 3}]


# ---------------------------------------------------------------------- wisar-eval
def test_eval_checks_the_folder_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--directions", "50", "--out", str(blocker / "out")])
    assert exc.value.code == 2 and time.perf_counter() - t0 < 5.0
    assert "not writable" in capsys.readouterr().err


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_eval_refuses_a_read_only_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(SystemExit):
            main([*TINY, "--out", str(ro)])
    finally:
        ro.chmod(0o755)
    assert "not writable" in capsys.readouterr().err


def test_eval_streams_one_line_per_episode_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "ev"
    assert main([*TINY, "--directions", "3", "--policy", "random", "--out", str(out)]) == 0
    full = json.loads((out / "episodes.json").read_text())
    lines = list(read_json_lines(out / "episodes.jsonl"))
    assert len(lines) == len(full) == 3
    # a run killed after one episode: keep its first line only, then --resume finishes it
    (out / "episodes.jsonl").write_text(json.dumps(lines[0]) + "\n" + '{"torn": ')
    (out / "episodes.json").unlink()
    assert main([*TINY, "--directions", "3", "--policy", "random", "--out", str(out),
                 "--resume"]) == 0  # fmt: skip
    assert json.loads((out / "episodes.json").read_text()) == full
    assert len(list(read_json_lines(out / "episodes.jsonl"))) == 3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["meta"]["resumed_episodes"] == 1
    with pytest.raises(SystemExit):  # other settings cannot resume this evaluation
        main([*TINY, "--directions", "4", "--policy", "random", "--out", str(out), "--resume"])


def _children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True)
    return [int(x) for x in out.stdout.split()]


def test_a_killed_worker_keeps_finished_episodes_and_resume_finishes(tmp_path: Path) -> None:
    """Kill one of two evaluator workers mid-run: the finished episodes stay in
    episodes.jsonl, the command says how to resume, and --resume gives the clean results.

    Batches of 4 make 10 jobs, so when the first 4 episodes are in, both workers still have
    work: the one killed dies with a job to do (a worker killed after its last job loses
    nothing, and the run then ends as usual)."""
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "baselines.evaluate", "--scenario", "tiny", "--policy",
           "basic_motion", "--speeds", "4", "--directions", "10", "--workers", "2",
           "--batch", "4", "--no-progress", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    stream = out / "episodes.jsonl"
    deadline = time.monotonic() + 180  # a loaded 2-core CI machine: workers start slowly
    killed = False
    while time.monotonic() < deadline and proc.poll() is None:
        if stream.is_file() and len(stream.read_text().splitlines()) >= 4:
            kids = _children(proc.pid)
            if kids:
                os.kill(kids[0], signal.SIGKILL)
                killed = True
                break
        time.sleep(0.01)
    _, err = proc.communicate(timeout=300)
    assert killed, "the evaluation finished before a worker could be killed"
    assert proc.returncode == 1, err
    assert "--resume" in err and "worker process died" in err
    kept = list(read_json_lines(stream))
    assert 4 <= len(kept) < 40
    rc = subprocess.run([*cmd, "--resume"], env=_env(), capture_output=True, text=True)
    assert rc.returncode == 0, rc.stderr
    resumed = json.loads((out / "episodes.json").read_text())
    clean = evaluate(["basic_motion"], scenario="tiny", n_speeds=4, n_directions=10,
                     progress=False)  # fmt: skip
    from dataclasses import asdict

    assert resumed == [asdict(r) for r in clean]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--set", "time_limit_s=nan"], "time_limit_s"),
        (["--set", "bogus_field=1"], "bogus_field"),
        (["--set", "no_equals_sign"], "FIELD=VALUE"),
        (["--policy", "ppo:/nonexistent/run"], "no checkpoint"),
        (["--episodes", "0"], "--episodes"),
        (["--workers", "0"], "--workers"),
        (["--rays", "2"], "--rays"),
        (["--target-speed", "nan"], "--target-speed"),
        (["--resume"], "--resume"),
    ],
)
def test_eval_usage_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*TINY, "--out", str(tmp_path / "o"), *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


# ---------------------------------------------------------------------- a full disk
def _full_disk_for(monkeypatch: pytest.MonkeyPatch, suffix: str) -> None:
    """Every temporary file :func:`baselines.evaluation.io.atomic_write` opens for a target ending
    in ``suffix`` writes to ``/dev/full``: the kernel answers each write with ENOSPC, as a full
    disk does, and the real writers (matplotlib, Pillow) meet it."""
    import tempfile

    import baselines.evaluation.io

    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    real = tempfile.mkstemp

    def mkstemp(*args: Any, **kw: Any) -> tuple[int, str]:
        fd, path = real(*args, **kw)
        if str(kw.get("prefix", "")).endswith(f"{suffix}."):
            os.close(fd)
            fd = os.open("/dev/full", os.O_WRONLY)
        return fd, path

    monkeypatch.setattr(baselines.evaluation.io.tempfile, "mkstemp", mkstemp)


def _one_error_line(err: str) -> str:
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_eval_on_a_full_disk_names_the_plot_and_keeps_the_episodes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """The disk fills when wisar-eval writes its first PNG: one line naming the file and the
    cause, exit status 1, the episode and summary files written before it whole, no PNG and
    no temporary file; --resume on a disk with room writes the rest."""
    out = tmp_path / "ev"
    args = [*TINY, "--policy", "basic_motion", "--policy", "random", "--out", str(out)]
    with monkeypatch.context() as m:
        _full_disk_for(m, ".png")
        assert main(args) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith(
        f"wisar-eval: error: cannot write {out / 'time_to_find_cdf.png'}: No space left on device;"
    )
    assert "--resume" in line
    names = sorted(p.name for p in out.iterdir())
    assert names == ["episodes.json", "episodes.jsonl", "evaluation.json", "summary.json",
                     "summary.md"]  # fmt: skip
    episodes = json.loads((out / "episodes.json").read_text())
    assert len(episodes) == len(list(read_json_lines(out / "episodes.jsonl"))) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert sum(r["episodes"] for r in summary["rows"]) == 4
    assert (out / "summary.md").read_text().rstrip().endswith("s")  # the wall-time line
    assert main([*args, "--resume"]) == 0
    assert json.loads((out / "episodes.json").read_text()) == episodes
    for png in ("time_to_find_cdf.png", "episode_paths.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_studies_write_their_records_before_the_figure(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A full disk on study.png: one line naming it, exit status 1, study.json and study.md
    whole (the figure can be redrawn with --replot), no temporary file."""
    import baselines.studies.paper as studies

    summary = {"success_rate": 0.5, "ci95": [0.3, 0.7], "median_time_to_find_s": 900.0}
    records = [{"condition": {"policy": "basic_motion",
                              "labels": {"scenario": "flat", "n_rays": n}},
                "summary": summary, "episodes": []} for n in (3, 40)]  # fmt: skip
    monkeypatch.setattr(studies, "run_study", lambda *a, **k: records)
    out = tmp_path / "st"
    with monkeypatch.context() as m:
        _full_disk_for(m, ".png")
        assert studies.main(["rays", "--out", str(out), "--no-progress"]) == 1
    line = _one_error_line(capsys.readouterr().err)
    assert line == (
        f"baselines.studies.paper: error: cannot write {out / 'study.png'}: No space left on device"
    )
    assert sorted(p.name for p in out.iterdir()) == ["study.json", "study.md"]
    assert json.loads((out / "study.json").read_text())["records"] == records
    assert studies.main(["rays", "--out", str(out), "--replot"]) == 0
    assert (out / "study.png").is_file()


def _small_disk(path: Path, kib: int) -> None:
    """Mount a ``kib`` KiB tmpfs on ``path`` (a real full disk), or skip."""
    path.mkdir()
    if os.geteuid() != 0 or sys.platform != "linux":
        pytest.skip("mounting a small disk needs root on Linux")
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={kib}k", "tmpfs", str(path)],
                         capture_output=True)  # fmt: skip
    if res.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs: {res.stderr.decode().strip()}")


def test_render_on_a_really_full_disk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """wisar-render onto a 16 KiB disk (the GIF needs more): one line naming the file and
    the cause, exit status 1, nothing left on the disk (the temporary file removed)."""
    from baselines.evaluation.render import main as render_main

    disk = tmp_path / "disk"
    _small_disk(disk, 16)
    try:
        out = disk / "e.gif"
        rc = render_main(["--scenario", "tiny", "--size", "120", "--every", "10",
                          "--no-progress", "--out", str(out)])  # fmt: skip
        assert rc == 1
        line = _one_error_line(capsys.readouterr().err)
        assert line == f"wisar-render: error: cannot write {out}: No space left on device"
        assert list(disk.iterdir()) == []
    finally:
        subprocess.run(["umount", str(disk)], check=True)


def test_eval_on_a_really_full_disk(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """wisar-eval onto a 28 KiB disk: the episode and summary files fit, the first PNG does
    not; one line naming it, exit status 1, the files before it whole."""
    disk = tmp_path / "disk"
    _small_disk(disk, 28)
    try:
        out = disk / "ev"
        assert main([*TINY, "--policy", "random", "--out", str(out)]) == 1
        line = _one_error_line(capsys.readouterr().err)
        assert line.startswith(f"wisar-eval: error: cannot write {out / 'time_to_find_cdf.png'}: "
                               "No space left on device;")  # fmt: skip
        assert sorted(p.name for p in out.iterdir()) == [
            "episodes.json", "episodes.jsonl", "evaluation.json", "summary.json", "summary.md"
        ]  # fmt: skip
        assert len(json.loads((out / "episodes.json").read_text())) == 2
        assert json.loads((out / "summary.json").read_text())["rows"][0]["episodes"] == 2
    finally:
        subprocess.run(["umount", str(disk)], check=True)


# ---------------------------------------------------------------------- wisar-train
torch_needed = pytest.mark.skipif(
    subprocess.run([sys.executable, "-c", "import torch, stable_baselines3"],
                   capture_output=True).returncode != 0,
    reason="needs the train extra",
)  # fmt: skip

_CONFIG = """
[run]
scenario = "tiny"
n_envs = 1
checkpoint_every = 256
[env]
time_limit_s = 600.0
[ppo]
n_steps = 32
batch_size = 64
n_epochs = 1
[policy]
net_arch = [16]
"""


def _config(tmp_path: Path) -> Path:
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / "t.toml"
    path.write_text(_CONFIG)
    return path


@torch_needed
@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["run.max_minutes=nan"], "run.max_minutes"),
        (["run.checkpoint_every=0"], "run.checkpoint_every"),
        (["ppo.bogus=1"], "ppo.bogus"),
        (["ppo.batch_size=0"], "ppo.batch_size"),
        (["ppo.learning_rate=-1"], "ppo.learning_rate"),
        (["run.n_envs=2.5"], "run.n_envs"),
        (["policy.net_arch=[0]"], "policy.net_arch"),
        (["env.n_robots=0"], "n_robots"),
        (["run.scenario=nowhere"], "run.scenario"),
    ],
)
def test_train_usage_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sets: list[str], message: str
) -> None:
    from training.ppo import main as train_main

    argv = ["--config", str(_config(tmp_path)), "--out", str(tmp_path / "r"), "--no-progress"]
    for s in sets:
        argv += ["--set", s]
    with pytest.raises(SystemExit) as exc:
        train_main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "r" / "model.json").exists()


@torch_needed
def test_train_refuses_a_non_empty_out_and_resume_appends(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from training.checkpoint import load_checkpoint
    from training.ppo import episode_seed
    from training.ppo import main as train_main

    cfg = _config(tmp_path)
    out = tmp_path / "run"
    base = ["--config", str(cfg), "--out", str(out), "--no-progress"]
    assert train_main([*base, "--timesteps", "256"]) == 0
    first = (out / "model.json").read_bytes()
    with pytest.raises(SystemExit) as exc:
        train_main([*base, "--timesteps", "256"])
    assert exc.value.code == 2 and "--overwrite" in capsys.readouterr().err
    assert (out / "model.json").read_bytes() == first  # untouched
    rows = (out / "progress.csv").read_text().splitlines()
    episodes = (out / "episodes.csv").read_text().splitlines()
    seed = json.loads((out / "config.json").read_text())["settings"]["run"]["seed"]
    assert json.loads((out / "config.json").read_text())["episode_seed"] == seed
    ck = load_checkpoint(out)
    assert train_main([*base, "--timesteps", "512", "--resume", str(out)]) == 0
    resumed_seed = json.loads((out / "config.json").read_text())["episode_seed"]
    assert resumed_seed == episode_seed(seed, ck) != seed  # new episodes, reproducibly
    rows2 = (out / "progress.csv").read_text().splitlines()
    assert rows2[: len(rows)] == rows and len(rows2) > len(rows)  # appended, not truncated
    assert (out / "episodes.csv").read_text().splitlines()[: len(episodes)] == episodes
    assert load_checkpoint(out).num_timesteps >= 512
    assert train_main([*base, "--timesteps", "256", "--overwrite"]) == 0
    assert len((out / "progress.csv").read_text().splitlines()) < len(rows2)
    assert load_checkpoint(out).num_timesteps < 512


def test_a_stop_signal_is_deferred_to_the_next_step_and_a_second_one_is_not() -> None:
    from training.learn_hooks import Stopped, stop_on_signals

    before = signal.getsignal(signal.SIGTERM)
    with stop_on_signals() as request:
        os.kill(os.getpid(), signal.SIGTERM)
        assert request.signum == signal.SIGTERM  # recorded, nothing raised here
        with pytest.raises(Stopped) as second:
            os.kill(os.getpid(), signal.SIGINT)
        assert second.value.signum == signal.SIGINT
        with pytest.raises(Stopped) as first:
            request.raise_if_stopped()
        assert first.value.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before
    with stop_on_signals() as quiet:
        quiet.raise_if_stopped()  # no signal, no stop


@torch_needed
def test_sigterm_saves_the_model_like_sigint(tmp_path: Path) -> None:
    out = tmp_path / "term"
    cmd = [sys.executable, "-m", "training.ppo", "--config", str(_config(tmp_path)), "--out",
           str(out), "--timesteps", "100000000", "--no-progress"]  # fmt: skip
    proc = subprocess.Popen(cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and proc.poll() is None:
        if list((out / "checkpoints").glob("*.json")) if (out / "checkpoints").is_dir() else []:
            break
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()[1]
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    assert "SIGTERM" in stdout and "Traceback" not in stderr
    from training.checkpoint import load_checkpoint

    ck = load_checkpoint(out)
    assert ck.num_timesteps >= 256


@torch_needed
def test_train_checks_the_folder_first(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from training.ppo import main as train_main

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    with pytest.raises(SystemExit) as exc:
        train_main(["--config", str(_config(tmp_path)), "--out", str(blocker / "run")])
    assert exc.value.code == 2 and "not writable" in capsys.readouterr().err
