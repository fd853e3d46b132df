"""Draw a run's learning curve (team return and success rate vs agent-steps) as a PNG.

Reads ``episodes.csv`` (one row per finished episode, written by the vec env) when present,
else SB3's ``progress.csv`` (``rollout/ep_rew_mean`` and ``rollout/success_rate``, the
100-episode means). A protocol run's validation checks (``validation.jsonl``: deterministic
actions on the validation terrains) are drawn on the success panel with their Wilson 95 %
intervals, the kept (best) one ringed. Optional horizontal reference lines mark the scripted
baselines' success rates: given by hand (``--ref NAME=RATE``) or read from a stored file
(``--ref-file``, e.g. ``training/checkpoints/team19/baselines_validation.json``: each policy's
finds on the run's validation episodes, so the lines are numbers anyone can check). Run::

    python -m training.plot_curve runs/team19 --out docs/figures/learning_curve_team19.png \
        --ref-file training/checkpoints/team19/baselines_validation.json
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from baselines.evaluation.io import atomic_write

__all__ = ["load_curve", "load_refs", "main", "plot_curve"]

F64 = NDArray[np.float64]


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def load_curve(run: str | Path, window: int = 200) -> dict[str, F64]:
    """``steps``, ``return`` and ``success`` arrays of a run folder (running means).

    Args:
        run: The run folder (with ``episodes.csv`` and/or ``progress.csv``).
        window: Episodes in the running mean (``episodes.csv`` only).

    Raises:
        FileNotFoundError: If neither log exists.
    """
    run = Path(run)
    episodes, progress = run / "episodes.csv", run / "progress.csv"
    if episodes.is_file() and len(rows := _rows(episodes)) > 1:
        config = run / "env_config.json"
        n_agents = 1
        if config.is_file():
            import json

            n_agents = int(json.loads(config.read_text())["config"]["robots"]["n_robots"])
        lengths = np.array([float(r["l"]) for r in rows])
        ret = np.array([float(r["r"]) for r in rows])
        found = np.array([float(r["found"]) for r in rows])
        # episodes of the copies finish interleaved: cumulative agent-steps ~ steps so far
        steps = np.cumsum(lengths) * n_agents
        k = np.ones(min(window, len(rows))) / min(window, len(rows))
        valid = slice(len(k) - 1, None)
        return {
            "steps": steps[valid],
            "return": np.convolve(ret, k, "full")[: len(ret)][valid],
            "success": np.convolve(found, k, "full")[: len(found)][valid],
        }
    if not progress.is_file():
        raise FileNotFoundError(f"no episodes.csv or progress.csv in {run}")
    rows = [r for r in _rows(progress) if r.get("rollout/ep_rew_mean")]
    get = lambda key: np.array([float(r.get(key) or "nan") for r in rows])  # noqa: E731
    return {
        "steps": get("time/total_timesteps"),
        "return": get("rollout/ep_rew_mean"),
        "success": get("rollout/success_rate"),
    }


def load_refs(path: str | Path) -> dict[str, float]:
    """Reference lines from a stored file: ``{"policies": {NAME: {"found": k, "episodes": n}}}``
    gives ``{"NAME (validation episodes)": k / n}``.

    Raises:
        ValueError: Naming the file and the entry when an entry is not a count pair.
    """
    import json

    policies = json.loads(Path(path).read_text()).get("policies")
    if not isinstance(policies, dict) or not policies:
        raise ValueError(f"{path}: needs a non-empty 'policies' table")
    refs = {}
    for name, rec in policies.items():
        rec = rec if isinstance(rec, dict) else {}
        found, episodes = rec.get("found"), rec.get("episodes")
        if not (isinstance(found, int) and isinstance(episodes, int) and 0 <= found <= episodes):
            raise ValueError(f"{path}: policies.{name} needs integers 0 <= found <= episodes")
        if episodes == 0:
            raise ValueError(f"{path}: policies.{name} has no episodes")
        refs[f"{name} (validation episodes)"] = found / episodes
    return refs


def _validation(run: Path) -> list[dict[str, object]]:
    """The validation checks of a protocol run (empty without ``validation.jsonl``)."""
    path = run / "validation.jsonl"
    if not path.is_file():
        return []
    from baselines.evaluation.io import read_json_lines

    return list(read_json_lines(path))


def plot_curve(
    run: str | Path, out: str | Path, refs: dict[str, float] | None = None, window: int = 200
) -> Path:
    """Write the two-panel learning-curve PNG; return its path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = load_curve(run, window)
    fig, (ax_r, ax_s) = plt.subplots(1, 2, figsize=(10, 3.6), constrained_layout=True)
    ax_r.plot(c["steps"] / 1e6, c["return"], color="C0")
    ax_r.set(xlabel="agent-steps (millions)", ylabel="team return per episode", title="Return")
    ax_s.plot(c["steps"] / 1e6, 100 * c["success"], color="C0", label="PPO (training episodes)")
    checks = _validation(Path(run))
    if checks:
        from baselines.evaluation.stats import wilson_interval

        x = np.array([c["agent_steps"] for c in checks]) / 1e6
        k = np.array([c["found"] for c in checks])
        m = np.array([c["episodes"] for c in checks])
        ci = np.array([wilson_interval(int(a), int(b)) for a, b in zip(k, m, strict=True)])
        y = 100 * k / m
        ax_s.errorbar(x, y, yerr=[y - 100 * ci[:, 0], 100 * ci[:, 1] - y], fmt="o", ms=3,
                      color="C3", capsize=2, label="validation (unseen terrain)")  # fmt: skip
        best = max(range(len(checks)), key=lambda i: (checks[i]["best"], checks[i]["agent_steps"]))
        ax_s.plot(x[best], y[best], "o", mfc="none", mec="black", ms=9, label="kept (best)")
    for i, (name, value) in enumerate((refs or {}).items()):
        ax_s.axhline(100 * value, color=f"C{i + 4}", ls="--", label=name)
    ax_s.set(xlabel="agent-steps (millions)", ylabel="target found (%)", title="Success rate")
    ax_s.set_ylim(0, 102)
    ax_s.legend(loc="lower right", fontsize=8)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
    fig.suptitle(f"{Path(run).name}: running mean over {window} episodes", fontsize=10)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fmt = out.suffix.lstrip(".") or "png"
    atomic_write(out, lambda f: fig.savefig(f, dpi=120, format=fmt))
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path, help="run folder (episodes.csv / progress.csv)")
    parser.add_argument("--out", type=Path, default=Path("docs/figures/learning_curve.png"))
    parser.add_argument("--window", type=int, default=200, help="episodes in the running mean")
    parser.add_argument(
        "--ref", action="append", default=[], metavar="NAME=RATE", help="baseline success rate"
    )
    parser.add_argument(
        "--ref-file", type=Path, default=None, metavar="JSON",
        help="baseline success rates stored as {'policies': {NAME: {'found', 'episodes'}}}",
    )  # fmt: skip
    args = parser.parse_args(argv)
    refs = load_refs(args.ref_file) if args.ref_file is not None else {}
    for item in args.ref:
        name, _, value = item.partition("=")
        refs[name] = float(value)
    print(plot_curve(args.run, args.out, refs, args.window))
    return 0


if __name__ == "__main__":
    sys.exit(main())
