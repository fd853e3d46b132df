"""The safe checkpoint format: a policy as tensors plus a JSON description, never a pickle.

A checkpoint is two files with one stem, e.g. ``model.pt`` + ``model.json``:

* ``<stem>.json`` (format ``wisar-policy``, version 1): the algorithm, the observation and
  action spaces, the network (``net_arch``, ``activation``, ``log_std_init``), the step count,
  the env spec the policy was trained on (scenario + overrides, :class:`EnvSpec`) and the
  SHA-256 of the weights file. Read with :func:`json.loads` and validated field by field.
* ``<stem>.pt``: ``{"policy": state_dict, "optimizer": state_dict}``, written with
  ``torch.save`` and read with ``torch.load(..., weights_only=True)``, which rebuilds only
  tensors and plain containers and refuses any other object.

:func:`load_checkpoint` builds a fresh stable-baselines3 ``ActorCriticPolicy`` from the JSON
and loads the tensors into it (``strict``: every name and shape must match). Loading therefore
runs no code from the files. An SB3 ``.zip`` is different: its ``data`` entry holds
cloudpickle blobs that are unpickled on load, so a planted payload runs. Such a zip is loaded
only with ``allow_sb3_zip=True`` (``--allow-sb3-zip`` on the command lines), for files you
trust; ``python -m training.checkpoint convert OLD.zip NEW`` turns a trusted zip into the safe
format once. See docs/reliability.md for the trust model.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import itertools
import json
import math
import sys
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from baselines.evaluation.io import atomic_write, atomic_write_text
from training.env_spec import EnvSpec, find_env_config
from training.teacher import TEACHERS

__all__ = [
    "FORMAT",
    "Checkpoint",
    "checkpoint_env_spec",
    "checkpoint_kind",
    "checkpoint_paths",
    "convert_sb3_zip",
    "describe",
    "load_checkpoint",
    "save_checkpoint",
]

FORMAT = "wisar-policy"
VERSION = 1
_ACTIVATIONS = ("tanh", "relu")
_MAX_WIDTH = 65_536
_MAX_OBS = 10_000_000
_MAX_LSTM = 4096  # the hidden size of a recurrent policy
_MAX_PARAMS = 50_000_000  # 200 MB of float32: a description cannot ask for more


@dataclass
class Checkpoint:
    """A loaded checkpoint.

    Attributes:
        policy: The rebuilt ``stable_baselines3`` ``ActorCriticPolicy`` (eval mode, CPU).
        description: The validated JSON description.
        env_spec: The env the policy was trained on (None if the checkpoint has none).
        optimizer_state: The optimizer's state dict (for resuming), or None.
        path: The JSON file (or the zip it came from).
    """

    policy: Any
    description: dict[str, Any]
    env_spec: EnvSpec | None
    optimizer_state: dict[str, Any] | None
    path: Path

    @property
    def num_timesteps(self) -> int:
        return int(self.description["num_timesteps"])


# ----------------------------------------------------------------------------- paths
def checkpoint_paths(path: str | Path) -> tuple[Path, Path]:
    """``(json, pt)`` of a checkpoint given as a run folder, a ``.json``/``.pt`` file or a stem
    (``X.zip`` names the safe pair ``X.json``/``X.pt`` when it exists, so old commands work).

    Raises:
        FileNotFoundError: If there is no checkpoint there (an SB3 zip is named as such).
    """
    p = Path(path)
    if p.is_dir():
        stem = p / "model"
    elif p.suffix in (".json", ".pt", ".zip"):  # X.zip: the safe pair X.json/X.pt first
        stem = p.with_suffix("")
    else:
        stem = p
    js, pt = stem.with_name(stem.name + ".json"), stem.with_name(stem.name + ".pt")
    if js.is_file() and pt.is_file():
        return js, pt
    zip_ = stem.with_name(stem.name + ".zip")
    if zip_.is_file():
        raise _ZipFound(zip_)
    missing = js if not js.is_file() else pt
    raise FileNotFoundError(f"no checkpoint at {str(path)!r} ({missing} is missing)")


class _ZipFound(FileNotFoundError):
    def __init__(self, path: Path) -> None:
        super().__init__(str(path))
        self.zip_path = path


# ----------------------------------------------------------------------------- spaces
def _space_to_json(space: Any) -> dict[str, Any]:
    import numpy as np
    from gymnasium import spaces

    if isinstance(space, spaces.Box):
        low, high = space.low, space.high
        uniform = bool((low == low.flat[0]).all() and (high == high.flat[0]).all())
        return {
            "type": "Box",
            "shape": list(space.shape),
            "dtype": str(space.dtype),
            "low": float(low.flat[0]) if uniform else np.asarray(low, float).ravel().tolist(),
            "high": float(high.flat[0]) if uniform else np.asarray(high, float).ravel().tolist(),
        }
    if isinstance(space, spaces.Discrete):
        return {"type": "Discrete", "n": int(space.n)}
    raise ValueError(f"cannot describe a {type(space).__name__} space")


def _bad(field: str, why: str) -> ValueError:
    return ValueError(f"checkpoint description is invalid: {field} {why}")


def _int(field: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise _bad(field, f"must be an integer in [{lo}, {hi}], got {v!r}")
    return v


def _num(field: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise _bad(field, f"must be a finite number, got {v!r}")
    return float(v)


def _space_from_json(field: str, d: Any) -> Any:
    import numpy as np
    from gymnasium import spaces

    if not isinstance(d, dict):
        raise _bad(field, "must be an object")
    if d.get("type") == "Discrete":
        return spaces.Discrete(_int(f"{field}.n", d.get("n"), 1, 1_000_000))
    if d.get("type") != "Box":
        raise _bad(f"{field}.type", f"must be 'Box' or 'Discrete', got {d.get('type')!r}")
    shape = d.get("shape")
    if not isinstance(shape, list) or not 1 <= len(shape) <= 4:
        raise _bad(f"{field}.shape", f"must be a list of 1 to 4 sizes, got {shape!r}")
    dims = tuple(_int(f"{field}.shape", s, 1, _MAX_OBS) for s in shape)
    size = math.prod(dims)
    if size > _MAX_OBS:
        raise _bad(f"{field}.shape", f"has {size} entries, at most {_MAX_OBS}")
    dtype = d.get("dtype")
    if dtype not in ("float32", "float64"):
        raise _bad(f"{field}.dtype", f"must be 'float32' or 'float64', got {dtype!r}")
    bounds = []
    for key in ("low", "high"):
        v = d.get(key)
        if isinstance(v, list):
            if len(v) != size:
                raise _bad(f"{field}.{key}", f"must hold {size} numbers, got {len(v)}")
            bounds.append(np.array([_num(f"{field}.{key}", x) for x in v]).reshape(dims))
        else:
            bounds.append(np.full(dims, _num(f"{field}.{key}", v)))
    return spaces.Box(bounds[0].astype(dtype), bounds[1].astype(dtype), dims, dtype)


def _net_from_json(d: Any) -> dict[str, Any]:
    if not isinstance(d, dict):
        raise _bad("policy", "must be an object")
    arch = d.get("net_arch")
    if not isinstance(arch, dict) or set(arch) != {"pi", "vf"}:
        raise _bad("policy.net_arch", f"must be {{'pi': [...], 'vf': [...]}}, got {arch!r}")
    net = {}
    for k in ("pi", "vf"):
        layers = arch[k]
        if not isinstance(layers, list) or len(layers) > 16:
            raise _bad(f"policy.net_arch.{k}", f"must be a list of at most 16 widths: {layers!r}")
        net[k] = [_int(f"policy.net_arch.{k}", w, 1, _MAX_WIDTH) for w in layers]
    act = d.get("activation")
    if act not in _ACTIVATIONS:
        raise _bad("policy.activation", f"must be one of {_ACTIVATIONS}, got {act!r}")
    ortho = d.get("ortho_init", True)
    if not isinstance(ortho, bool):
        raise _bad("policy.ortho_init", f"must be a bool, got {ortho!r}")
    obs_dim = d.get("critic_obs_dim")
    if obs_dim is not None:
        obs_dim = _int("policy.critic_obs_dim", obs_dim, 1, 10**7)
    lstm = d.get("lstm_hidden_size")
    if lstm is not None:
        lstm = _int("policy.lstm_hidden_size", lstm, 1, _MAX_LSTM)
        if obs_dim is not None:
            raise _bad("policy.lstm_hidden_size", "a recurrent policy has no centralised critic")
    gru = d.get("gru_hidden_size")
    if gru is not None:
        gru = _int("policy.gru_hidden_size", gru, 1, _MAX_LSTM)
        if obs_dim is not None or lstm is not None:
            raise _bad("policy.gru_hidden_size", "a GRU policy has no LSTM or centralised critic")
        if not net["pi"] or net["pi"] != net["vf"]:
            raise _bad("policy.net_arch", "of a GRU policy must be one non-empty list for both")
    residual = d.get("residual_of")
    if residual is not None and residual not in TEACHERS:
        raise _bad("policy.residual_of", f"must be null or one of {TEACHERS}, got {residual!r}")
    return {
        "net_arch": net,
        "activation": act,
        "log_std_init": _num("policy.log_std_init", d.get("log_std_init", 0.0)),
        "ortho_init": ortho,
        "critic_obs_dim": obs_dim,
        "lstm_hidden_size": lstm,
        "gru_hidden_size": gru,
        "residual_of": residual,
    }


def validate_description(d: Any) -> dict[str, Any]:
    """The description with every field checked (raises ValueError naming a bad field)."""
    if not isinstance(d, dict):
        raise _bad("the file", "must hold a JSON object")
    if d.get("format") != FORMAT:
        raise _bad("format", f"must be {FORMAT!r}, got {d.get('format')!r}")
    if d.get("version") != VERSION:
        raise _bad("version", f"must be {VERSION}, got {d.get('version')!r}")
    if d.get("algorithm") != "PPO":
        raise _bad("algorithm", f"must be 'PPO', got {d.get('algorithm')!r}")
    net = _net_from_json(d.get("policy"))
    obs = _space_from_json("observation_space", d.get("observation_space"))
    act = _space_from_json("action_space", d.get("action_space"))
    n_in = math.prod(obs.shape)
    n_out = int(act.n) if act.shape == () else math.prod(act.shape)
    params, h, g = 0, net["lstm_hidden_size"], net["gru_hidden_size"]
    if h is not None:  # an LSTM each for the actor and the critic, then the MLPs on its output
        params, n_in = 2 * 4 * (n_in * h + h * h + 2 * h), h
    if g is not None:  # the encoder, the GRU, then the heads on [encoding, memory]
        e = net["net_arch"]["pi"][0]
        params, n_in = n_in * e + e + 3 * (e * g + g * g + 2 * g), e + g
        net = {**net, "net_arch": {k: v[1:] for k, v in net["net_arch"].items()}}
    for head, out in (("pi", n_out), ("vf", 1)):
        widths = [n_in, *net["net_arch"][head], out]
        params += sum(a * b + b for a, b in itertools.pairwise(widths))
    if params > _MAX_PARAMS:
        raise _bad("policy.net_arch", f"needs {params} parameters, at most {_MAX_PARAMS}")
    _int("num_timesteps", d.get("num_timesteps"), 0, 2**62)
    w = d.get("weights")
    if not (isinstance(w, dict) and isinstance(w.get("sha256"), str)):
        raise _bad("weights", "must be an object with the sha256 of the .pt file")
    env = d.get("env")
    if env is not None:
        EnvSpec.from_dict(env)
        if not isinstance(env.get("overrides", {}), dict):
            raise _bad("env.overrides", "must be an object")
    return d


# ----------------------------------------------------------------------------- build
def _activation(name: str) -> Any:
    import torch

    return torch.nn.Tanh if name == "tanh" else torch.nn.ReLU


def build_policy(description: dict[str, Any]) -> Any:
    """A fresh ``ActorCriticPolicy`` with the described spaces and network (random weights):
    with a centralised critic a :class:`~training.central_critic.CentralCriticPolicy`, with
    ``lstm_hidden_size`` sb3-contrib's ``RecurrentActorCriticPolicy`` (``RecurrentPPO``), with
    ``gru_hidden_size`` a :class:`~training.gru_policy.GRUPolicy` (the torch learner's). A
    residual policy's ``residual_of`` attribute names its teacher (None: a pure policy)."""
    policy = _build_network(description)
    policy.residual_of = _net_from_json(description["policy"])["residual_of"]
    return policy


def _build_network(description: dict[str, Any]) -> Any:
    from stable_baselines3.common.policies import ActorCriticPolicy

    net = _net_from_json(description["policy"])
    obs = _space_from_json("observation_space", description["observation_space"])
    kwargs: dict[str, Any] = {
        "net_arch": net["net_arch"], "activation_fn": _activation(net["activation"]),
        "log_std_init": net["log_std_init"], "ortho_init": net["ortho_init"],
    }  # fmt: skip
    if net["critic_obs_dim"] is not None:  # a centralised critic (training.central_critic)
        from training.central_critic import CentralCriticPolicy

        if not net["critic_obs_dim"] < math.prod(obs.shape):
            raise _bad("policy.critic_obs_dim", "must be below the observation size")
        return CentralCriticPolicy(
            obs, _space_from_json("action_space", description["action_space"]), lambda _: 0.0,
            obs_dim=net["critic_obs_dim"], **kwargs,
        )  # fmt: skip
    if net["gru_hidden_size"] is not None:
        from training.gru_policy import GRUPolicy

        return GRUPolicy(
            obs, _space_from_json("action_space", description["action_space"]),
            gru_hidden_size=net["gru_hidden_size"], **kwargs,
        )  # fmt: skip
    if net["lstm_hidden_size"] is not None:
        from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy

        return RecurrentActorCriticPolicy(
            obs, _space_from_json("action_space", description["action_space"]), lambda _: 0.0,
            lstm_hidden_size=net["lstm_hidden_size"], **kwargs,
        )  # fmt: skip
    return ActorCriticPolicy(
        obs,
        _space_from_json("action_space", description["action_space"]),
        lambda _: 0.0,
        **kwargs,
    )


def describe(
    policy: Any, *, num_timesteps: int, env_spec: EnvSpec | None, activation: str
) -> dict[str, Any]:
    """The JSON description of an SB3 ``ActorCriticPolicy`` (weights hash filled on save)."""
    arch = policy.net_arch
    if isinstance(arch, list):
        arch = {"pi": list(arch), "vf": list(arch)}
    log_std = getattr(policy, "log_std_init", 0.0)
    return {
        "format": FORMAT,
        "version": VERSION,
        "algorithm": "PPO",
        "policy": {
            "net_arch": {"pi": list(arch["pi"]), "vf": list(arch["vf"])},
            "activation": activation,
            "log_std_init": float(log_std),
            "ortho_init": bool(policy.ortho_init),
            "critic_obs_dim": getattr(policy, "obs_dim", None),
            "residual_of": getattr(policy, "residual_of", None),
            **(
                {"lstm_hidden_size": int(policy.lstm_output_dim)}
                if hasattr(policy, "lstm_output_dim")
                else {}
            ),
            **(
                {"gru_hidden_size": int(policy.gru_hidden_size)}
                if hasattr(policy, "gru_hidden_size")
                else {}
            ),
        },
        "observation_space": _space_to_json(policy.observation_space),
        "action_space": _space_to_json(policy.action_space),
        "num_timesteps": int(num_timesteps),
        "env": None
        if env_spec is None
        else {"scenario": env_spec.scenario, "overrides": dict(env_spec.overrides)},
        "weights": {"file": "", "sha256": ""},
    }


def activation_name(policy: Any) -> str:
    """``"tanh"`` or ``"relu"`` for an SB3 policy's activation class."""
    import torch

    cls = policy.activation_fn
    if cls is torch.nn.Tanh:
        return "tanh"
    if cls is torch.nn.ReLU:
        return "relu"
    raise ValueError(f"activation {cls.__name__} is not one of {_ACTIVATIONS}")


# ----------------------------------------------------------------------------- save/load
def save_checkpoint(
    stem: str | Path,
    policy: Any,
    *,
    num_timesteps: int,
    env_spec: EnvSpec | None,
    optimizer: bool = True,
) -> Path:
    """Write ``<stem>.pt`` then ``<stem>.json``, each atomically; return the JSON path.

    The JSON (written last) names the SHA-256 of the weights, so a crash between the two
    writes leaves either the previous pair or a detectable mismatch, never a silent mix.
    """
    import torch

    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    pt, js = stem.with_name(stem.name + ".pt"), stem.with_name(stem.name + ".json")
    state: dict[str, Any] = {
        "policy": {k: v.detach().cpu() for k, v in policy.state_dict().items()}
    }
    if optimizer and getattr(policy, "optimizer", None) is not None:
        state["optimizer"] = policy.optimizer.state_dict()
    buf = io.BytesIO()
    torch.save(state, buf)
    data = buf.getvalue()
    atomic_write(pt, lambda f: f.write(data))
    desc = describe(
        policy, num_timesteps=num_timesteps, env_spec=env_spec, activation=activation_name(policy)
    )
    desc["weights"] = {"file": pt.name, "sha256": hashlib.sha256(data).hexdigest()}
    atomic_write_text(js, json.dumps(desc, indent=1, sort_keys=True) + "\n")
    return js


def load_checkpoint(
    path: str | Path, *, allow_sb3_zip: bool = False, threads: int | None = None
) -> Checkpoint:
    """Load a checkpoint without running code from it.

    Args:
        path: Run folder, ``.json``/``.pt`` file or stem; an SB3 ``.zip`` only with
            ``allow_sb3_zip``.
        allow_sb3_zip: Accept an SB3 zip (unpickles it: trusted files only).
        threads: ``torch.set_num_threads`` (None leaves it).

    Raises:
        FileNotFoundError: If there is no checkpoint at ``path``.
        ValueError: On an invalid description, a weights file that is not weights-only
            tensors, a hash or shape mismatch, or an SB3 zip without ``allow_sb3_zip``.
    """
    import torch

    if threads is not None:
        torch.set_num_threads(threads)
    try:
        js, pt = checkpoint_paths(path)
    except _ZipFound as found:
        if not allow_sb3_zip:
            raise ValueError(
                f"{found.zip_path} is a stable-baselines3 zip: loading it unpickles its 'data' "
                "entry, which can run code. Load only a file you trust, with --allow-sb3-zip "
                "(allow_sb3_zip=True), or convert it once: python -m training.checkpoint "
                f"convert {found.zip_path} NEW_STEM"
            ) from None
        return _load_sb3_zip(found.zip_path)
    try:
        desc = validate_description(json.loads(js.read_text(encoding="utf-8")))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{js} is not valid JSON: {exc}") from None
    data = pt.read_bytes()
    if hashlib.sha256(data).hexdigest() != desc["weights"]["sha256"]:
        raise ValueError(f"{pt} does not match the sha256 in {js} (a partial or foreign file)")
    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises UnpicklingError / RuntimeError for foreign objects
        raise ValueError(
            f"{pt} is not a weights-only tensor file; refused without running it "
            f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
        ) from None
    if not (isinstance(state, dict) and isinstance(state.get("policy"), dict)):
        raise ValueError(f"{pt} must hold {{'policy': state_dict, ...}}")
    policy = build_policy(desc)
    try:
        policy.load_state_dict(state["policy"], strict=True)
    except (RuntimeError, TypeError) as exc:
        raise ValueError(f"{pt} does not fit the network described in {js}: {exc}") from None
    policy.set_training_mode(False)
    env = desc.get("env")
    spec = EnvSpec.from_dict(env) if env is not None else None
    opt = state.get("optimizer")
    return Checkpoint(policy, desc, spec, opt if isinstance(opt, dict) else None, js)


def _load_sb3_zip(path: Path) -> Checkpoint:
    """Trusted path: an SB3 PPO zip (refuses other algorithms before unpickling anything)."""
    from stable_baselines3 import PPO

    try:
        with zipfile.ZipFile(path) as zf:
            data = json.loads(zf.read("data"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError) as exc:
        raise ValueError(f"{path} is not a stable-baselines3 zip: {exc}") from None
    if not {"clip_range", "n_epochs", "batch_size"} <= set(data):
        raise ValueError(f"{path} is not a PPO model (it lacks PPO's clip_range/n_epochs)")
    model = PPO.load(path, device="cpu")
    cfg = find_env_config(path)
    spec = EnvSpec.load(cfg) if cfg is not None else None
    policy = model.policy
    policy.set_training_mode(False)
    desc = describe(
        policy, num_timesteps=model.num_timesteps, env_spec=spec, activation=activation_name(policy)
    )
    return Checkpoint(policy, desc, spec, policy.optimizer.state_dict(), path)


def convert_sb3_zip(zip_path: str | Path, stem: str | Path) -> Path:
    """Convert a trusted SB3 PPO zip (and its ``env_config.json``) to the safe format."""
    ck = _load_sb3_zip(Path(zip_path))
    return save_checkpoint(stem, ck.policy, num_timesteps=ck.num_timesteps, env_spec=ck.env_spec)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m training.checkpoint convert OLD.zip NEW_STEM`` (trusted files only) or
    ``slim CHECKPOINT NEW_STEM`` (the same policy without its optimizer state)."""
    parser = argparse.ArgumentParser(
        prog="python -m training.checkpoint",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="cmd", required=True)
    conv = sub.add_parser("convert", help="SB3 zip (trusted) -> STEM.pt + STEM.json")
    conv.add_argument("zip", type=Path)
    conv.add_argument("stem", type=Path)
    slim = sub.add_parser("slim", help="a checkpoint without its optimizer state (to ship)")
    slim.add_argument("source", type=Path, help="checkpoint (run folder, stem, .json or .pt)")
    slim.add_argument("stem", type=Path, help="new checkpoint stem (e.g. FOLDER/model)")
    args = parser.parse_args(argv)
    try:
        if args.cmd == "slim":
            ck = load_checkpoint(args.source)
            out = save_checkpoint(args.stem, ck.policy, num_timesteps=ck.num_timesteps,
                                  env_spec=ck.env_spec, optimizer=False)  # fmt: skip
        else:
            out = convert_sb3_zip(args.zip, args.stem)
    except (OSError, ValueError) as exc:
        parser.error(str(exc))
    print(f"wrote {out} and {out.with_suffix('.pt')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())


def checkpoint_kind(path: str | Path) -> str:
    """What the checkpoint at ``path`` is, from its JSON alone: ``"residual over basic_motion"``
    (its ``policy.residual_of``) or ``"pure"`` (an SB3 zip is pure).

    Raises:
        FileNotFoundError: If there is no checkpoint at ``path``.
        ValueError: If the description is not valid JSON or its network record is invalid.
    """
    try:
        js, _ = checkpoint_paths(path)
    except _ZipFound:
        return "pure"
    try:
        desc = json.loads(js.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{js} is not valid JSON: {exc}") from None
    teacher = _net_from_json(desc.get("policy") if isinstance(desc, dict) else None)["residual_of"]
    return "pure" if teacher is None else f"residual over {teacher}"


def checkpoint_env_spec(path: str | Path) -> EnvSpec | None:
    """The env spec saved with a checkpoint, read from its JSON alone (no torch, no unpickling;
    for an SB3 zip, the ``env_config.json`` beside it).

    Raises:
        FileNotFoundError: If there is no checkpoint at ``path``.
        ValueError: If the description is not valid JSON or its env record is invalid.
    """
    try:
        js, _ = checkpoint_paths(path)
    except _ZipFound as found:
        cfg = find_env_config(found.zip_path)
        return EnvSpec.load(cfg) if cfg is not None else None
    try:
        desc = json.loads(js.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{js} is not valid JSON: {exc}") from None
    env = desc.get("env") if isinstance(desc, dict) else None
    return EnvSpec.from_dict(env) if isinstance(env, dict) else None
