"""The safe checkpoint format (issue 10 item 6): nothing in a checkpoint file runs on load."""

from __future__ import annotations

import base64
import errno
import io
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import torch

from baselines import make_policy
from training.checkpoint import load_checkpoint, save_checkpoint
from training.env_spec import EnvSpec

ROOT = Path(__file__).resolve().parents[1]
SPEC = EnvSpec("tiny", {"time_limit_s": 600.0})


class Payload:
    """Unpickling this touches ``marker``: proof that code from the file ran."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, ...]:
        return (Path.touch, (self.marker,))


def _ppo(algo: str = "PPO") -> Any:
    import stable_baselines3

    from training.core_vec_env import CoreVecEnv

    venv = CoreVecEnv(SPEC, 1, seed=0)
    cls = getattr(stable_baselines3, algo)
    kw = {"n_steps": 8, "batch_size": 8} if algo == "PPO" else {"n_steps": 8}
    return cls("MlpPolicy", venv, device="cpu", policy_kwargs={"net_arch": [16]}, **kw)


@pytest.fixture(scope="module")
def model() -> Any:
    return _ppo()


@pytest.fixture
def saved(tmp_path: Path, model: Any) -> Path:
    return save_checkpoint(tmp_path / "ck", model.policy, num_timesteps=123, env_spec=SPEC)


@pytest.mark.parametrize("name", ["ppo_paper6", "ppo_paper6_8M"])
def test_converted_checkpoints_give_the_old_zips_actions(name: str) -> None:
    """The shipped SB3 zips were converted to the safe format; their deterministic actions on
    64 fixed observations (real paper_example observations and random ones from the space),
    recorded from the zip before it was removed (on an Intel CPU), are reproduced.

    Bit for bit on the recording machine only: torch's float32 matmuls sum in the order of the
    CPU's kernels, and on an AMD EPYC the actions (in [-1, 1]) differ by up to 7.7e-7 (half of
    them by one or a few ulps). The tolerance, 5e-6, is 6.5x that; the control below shows it
    still catches weights off by 1e-5 relative (actions then move by >= 1.5e-5).
    """
    folder = ROOT / "training" / "checkpoints" / name
    ref = np.load(folder / "reference_actions.npz")
    policy = make_policy(f"ppo:{folder}")
    actions, _ = policy.model.predict(ref["observations"], deterministic=True)
    np.testing.assert_allclose(actions, ref["actions"], rtol=0.0, atol=5e-6)
    with torch.no_grad():
        for weights in policy.model.parameters():
            weights.mul_(1.0 + 1e-5)
    off, _ = policy.model.predict(ref["observations"], deterministic=True)
    assert np.abs(off - ref["actions"]).max() > 5e-6
    trained = {"n_robots": 6, "w_clue": 1.0, "w_coverage": 50.0, "w_find": 30.0, "w_time": 0.01}
    assert policy.env_spec == EnvSpec("paper_example", trained)


def test_round_trip_same_actions(saved: Path, model: Any) -> None:
    ck = load_checkpoint(saved)
    obs = np.random.default_rng(0).uniform(-10, 10, (32, *model.observation_space.shape))
    a0, _ = model.policy.predict(obs.astype(np.float32), deterministic=True)
    a1, _ = ck.policy.predict(obs.astype(np.float32), deterministic=True)
    np.testing.assert_array_equal(a0, a1)
    assert ck.num_timesteps == 123 and ck.env_spec == SPEC and ck.optimizer_state is not None


def test_planted_payload_in_the_weights_does_not_run(saved: Path, tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    pt = saved.with_suffix(".pt")
    buf = io.BytesIO()
    torch.save({"policy": {"x": Payload(marker)}}, buf)
    pt.write_bytes(buf.getvalue())
    desc = json.loads(saved.read_text())
    import hashlib

    desc["weights"]["sha256"] = hashlib.sha256(buf.getvalue()).hexdigest()  # hash matches
    saved.write_text(json.dumps(desc))
    with pytest.raises(ValueError, match="weights-only"):
        load_checkpoint(saved)
    with pytest.raises(ValueError, match="weights-only"):
        make_policy(f"ppo:{saved}")
    assert not marker.exists()
    torch.load(pt, weights_only=False)  # the control: an unsafe load does run it
    assert marker.exists()


def _plant_in_sb3_zip(zip_path: Path, marker: Path) -> None:
    """Replace one cloudpickled entry of the zip's ``data`` with the payload."""
    with zipfile.ZipFile(zip_path) as zf:
        entries = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(entries["data"])
    blob = base64.b64encode(pickle.dumps(Payload(marker))).decode()
    data["lr_schedule"] = {":type:": "<class 'function'>", ":serialized:": blob}
    entries["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(zip_path, "w") as zf:
        for n, b in entries.items():
            zf.writestr(n, b)


def test_sb3_zip_is_refused_without_the_opt_in(tmp_path: Path, model: Any) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.zip"
    model.save(path)
    _plant_in_sb3_zip(path, marker)
    with pytest.raises(ValueError, match="allow-sb3-zip"):
        make_policy(f"ppo:{path}")
    from baselines.evaluate import main

    with pytest.raises(SystemExit):
        main(["--policy", f"ppo:{path}", "--episodes", "1", "--out", str(tmp_path / "e"),
              "--no-progress", "--workers", "1"])  # fmt: skip
    assert not marker.exists()
    make_policy(f"ppo:{path}", allow_sb3_zip=True)  # the documented opt-in: trusted files only
    assert marker.exists()


def test_a2c_zip_does_not_load_as_ppo(tmp_path: Path) -> None:
    path = tmp_path / "a2c.zip"
    _ppo("A2C").save(path)
    with pytest.raises(ValueError, match="not a PPO"):
        load_checkpoint(path, allow_sb3_zip=True)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda d: d.update(format="other"), "format"),
        (lambda d: d.update(algorithm="A2C"), "algorithm"),
        (lambda d: d["policy"].update(activation="os.system"), "activation"),
        (lambda d: d["policy"]["net_arch"].update(pi=[10**9]), "net_arch"),
        (lambda d: d["policy"]["net_arch"].update(pi=[65536] * 3), "parameters"),
        (lambda d: d["observation_space"].update(shape=[10**8, 10**8]), "observation_space"),
        (lambda d: d["action_space"].update(type="Tuple"), "action_space"),
        (lambda d: d.update(num_timesteps=-1), "num_timesteps"),
        (lambda d: d["weights"].update(sha256="0" * 64), "sha256"),
        (lambda d: d["policy"]["net_arch"].update(pi=[17]), "does not fit"),
    ],
)
def test_tampered_description_is_refused(saved: Path, edit: Any, match: str) -> None:
    desc = json.loads(saved.read_text())
    edit(desc)
    saved.write_text(json.dumps(desc))
    with pytest.raises(ValueError, match=match):
        load_checkpoint(saved)


def test_missing_checkpoint_is_file_not_found(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        load_checkpoint(tmp_path / "nothing")


def test_full_disk_keeps_the_last_good_checkpoint(
    saved: Path, model: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A write that fails half-way (ENOSPC at flush) leaves the previous pair loadable and no
    temporary files behind."""
    import baselines.evaluation.io

    before = {p.name: p.read_bytes() for p in saved.parent.iterdir()}

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(baselines.evaluation.io.os, "fsync", full)
    with pytest.raises(OSError, match="No space"):
        save_checkpoint(saved.with_suffix(""), model.policy, num_timesteps=999, env_spec=SPEC)
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in saved.parent.iterdir()} == before
    assert load_checkpoint(saved).num_timesteps == 123


# ---------------------------------------------------------------------- issue 11 item 3
def _eval(tmp_path: Path, *argv: str) -> int:
    from baselines.evaluate import main

    return main(["--speeds", "1", "--directions", "1", "--workers", "1", "--no-progress",
                 "--out", str(tmp_path / "ev"), *argv])  # fmt: skip


def test_eval_uses_the_env_saved_with_the_checkpoint(
    saved: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _eval(tmp_path, "--policy", f"ppo:{saved}", "--policy", "basic_motion") == 0
    out = capsys.readouterr().out
    assert "scenario 'tiny'" in out and "'time_limit_s': 600.0" in out
    meta = json.loads((tmp_path / "ev" / "summary.json").read_text())["meta"]
    assert meta["scenario"] == "tiny" and meta["overrides"] == {"time_limit_s": 600.0}
    # the user's own override wins, field by field, and is reported
    assert _eval(tmp_path, "--policy", f"ppo:{saved}", "--set", "time_limit_s=300") == 0
    assert "(yours: {'time_limit_s': 300})" in capsys.readouterr().out
    meta = json.loads((tmp_path / "ev" / "summary.json").read_text())["meta"]
    assert meta["overrides"] == {"time_limit_s": 300}


def test_checkpoints_needing_different_teams_cannot_share_a_run(
    saved: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = tmp_path / "other"
    other.with_suffix(".pt").write_bytes(saved.with_suffix(".pt").read_bytes())
    desc = json.loads(saved.read_text())
    desc["env"]["overrides"]["n_robots"] = 3
    other.with_suffix(".json").write_text(json.dumps(desc))
    with pytest.raises(SystemExit) as exc:
        _eval(tmp_path, "--policy", f"ppo:{saved}", "--policy", f"ppo:{other}")
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "different envs" in err and "n_robots=3" in err
    # pinning the team makes it one env again (both networks fit 4 robots)
    assert _eval(tmp_path, "--policy", f"ppo:{saved}", "--policy", f"ppo:{other}",
                 "--robots", "4") == 0  # fmt: skip
