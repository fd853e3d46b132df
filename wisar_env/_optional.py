"""Optional dependencies: one helpful line when an extra is missing.

Each optional feature names the extra that installs it; a missing module raises
:class:`MissingExtraError` (an ``ImportError``) whose message is one line with the exact
install command for a checkout and for a release, e.g.::

    ppo: policies need the 'train' extra (torch not installed): pip install -e ".[train]" in
    a checkout, pip install "wisar-env[train]" from a release
"""

from __future__ import annotations

import importlib.util
from collections.abc import Sequence

__all__ = ["EXTRAS", "MissingExtraError", "install_hint", "missing_modules", "require_extra"]

#: Extra -> the top-level modules it provides (the ones we import).
EXTRAS: dict[str, tuple[str, ...]] = {
    "train": ("torch", "stable_baselines3"),
    "geo": ("rasterio",),
    "video": ("imageio", "imageio_ffmpeg"),
    "ray": ("ray",),
    "rllib": ("ray", "torch"),
    "torchrl": ("torchrl", "torch"),
    "benchmarl": ("benchmarl", "torch"),
    "docs": ("mkdocs", "mkdocstrings"),
}


#: Import name -> the name pip installs it by, where they differ.
_PIP_NAMES = {"imageio_ffmpeg": "imageio-ffmpeg", "stable_baselines3": "stable-baselines3"}


class MissingExtraError(ImportError):
    """An optional feature was used without the extra that installs it."""


def install_hint(extra: str) -> str:
    """The install commands for ``extra``, for a checkout and for a release (one line)."""
    return (
        f'pip install -e ".[{extra}]" in a checkout, '
        f'pip install "wisar-env[{extra}]" from a release'
    )


def missing_modules(modules: Sequence[str]) -> list[str]:
    """The names in ``modules`` that cannot be imported (checked without importing them)."""
    out = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            out.append(name)
    return out


def require_extra(extra: str, feature: str, modules: Sequence[str] | None = None) -> None:
    """Raise :class:`MissingExtraError` if a module of ``extra`` is missing.

    Args:
        extra: A key of :data:`EXTRAS`.
        feature: What needs it, as the message's subject (e.g. ``"ppo: policies"``).
        modules: The modules to check (default: all of the extra's).

    Raises:
        MissingExtraError: Naming the extra, the missing modules and the install commands.
        ValueError: For an unknown extra.
    """
    if extra not in EXTRAS:
        raise ValueError(f"extra={extra!r} is unknown; known: {sorted(EXTRAS)}")
    missing = missing_modules(modules if modules is not None else EXTRAS[extra])
    if missing:
        raise MissingExtraError(
            f"{feature} need the {extra!r} extra "
            f"({', '.join(_PIP_NAMES.get(m, m) for m in missing)} not installed): "
            f"{install_hint(extra)}"
        )
