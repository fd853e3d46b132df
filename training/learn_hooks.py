"""What runs beside ``model.learn()`` in ``wisar-train``: its callbacks and the stop signals.

The callbacks save periodic checkpoints, stop at the wall-time budget and run the validation of
:mod:`training.protocol`. SIGINT and SIGTERM end in :class:`Stopped`, so the model is saved on
one path: the first signal asks ``learn()`` to stop at its next env step (never inside a
library's lock or a half-written file), a second one raises at once. Used by
:mod:`training.ppo` (which re-exports :class:`Stopped`).
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from training.env_spec import EnvSpec
from training.run_folder import _save
from training.settings import protocol_of

__all__ = ["Stopped"]


def _callbacks(
    settings: dict[str, Any], out: Path, num_envs: int, spec: EnvSpec, env_config: Any
) -> list[Any]:
    from stable_baselines3.common.callbacks import BaseCallback

    class SafeCheckpoint(BaseCallback):
        """Every ``every`` calls, ``checkpoints/ppo_<N>_steps.pt/.json`` (safe format)."""

        def __init__(self, every: int) -> None:
            super().__init__()
            self.every = every

        def _on_step(self) -> bool:
            if self.n_calls % self.every == 0:
                _save(out / "checkpoints" / f"ppo_{self.num_timesteps}_steps", self.model, spec)
            return True

    class StopAfterMinutes(BaseCallback):
        """Stop ``learn()`` once ``minutes`` of wall time have passed since training began."""

        def __init__(self, minutes: float) -> None:
            super().__init__()
            self.deadline = time.monotonic() + 60.0 * minutes

        def _on_step(self) -> bool:
            if time.monotonic() < self.deadline:
                return True
            print(f"wall-time budget reached at {self.num_timesteps} steps; stopping", flush=True)
            return False

    run = settings["run"]
    every = max(1, int(run["checkpoint_every"]) // num_envs)
    cbs: list[Any] = [SafeCheckpoint(every)]
    if float(run["max_minutes"]) > 0:
        cbs.append(StopAfterMinutes(float(run["max_minutes"])))
    if int(run["actor_warmup"]) or float(settings["policy"]["anchor"]):
        from training.keep_start import keep_start_callback

        anchor = float(settings["policy"]["anchor"])
        cbs.append(keep_start_callback(int(run["actor_warmup"]), anchor, int(run["timesteps"])))
    protocol = protocol_of(settings)
    if protocol is not None:
        from training.protocol import validation_callback

        protocol.save(out)
        cbs.append(validation_callback(protocol, env_config, out,
                                       lambda stem, model: _save(stem, model, spec)))  # fmt: skip
    return cbs


class Stopped(KeyboardInterrupt):
    """SIGINT or SIGTERM during training (the model is saved before it propagates)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopRequest:
    """The first stop signal seen inside :func:`stop_on_signals` (``None`` until one comes)."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def callback(self) -> Any:
        """An SB3 callback that ends ``learn()`` at the first env step after a signal."""
        from stable_baselines3.common.callbacks import BaseCallback

        request = self

        class StopOnSignal(BaseCallback):
            def _on_step(self) -> bool:
                return request.signum is None

        return StopOnSignal()

    def raise_if_stopped(self) -> None:
        """Raise :class:`Stopped` if a signal came."""
        if self.signum is not None:
            raise Stopped(self.signum)


@contextmanager
def stop_on_signals() -> Iterator[StopRequest]:
    """SIGINT and SIGTERM record themselves in the yielded :class:`StopRequest` (pass its
    :meth:`~StopRequest.callback` to ``learn()``, then call
    :meth:`~StopRequest.raise_if_stopped`); a second signal raises :class:`Stopped` at once."""
    request = StopRequest()

    def handler(signum: int, frame: Any) -> None:
        if request.signum is not None:
            raise Stopped(signum)
        request.signum = signum
        # os.write, not print: a print here could re-enter one the signal interrupted
        os.write(2, f"{signal.Signals(signum).name}: stopping after this step "
                    "(again to stop now)\n".encode())  # fmt: skip

    old = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield request
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)
