"""Old import paths of modules that moved, kept working for one release with a warning.

``import wisar_env.render`` (0.1) still gives :mod:`wisar_env.viz.frames`, and warns that the
path is deprecated; :data:`MOVED` lists every such path. A meta path finder installed by
``wisar_env/__init__.py`` resolves them, so no stub module sits where the old one was. A name
that moved out of a module that stayed is served by :func:`moved_names` (a module
``__getattr__``).
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from types import CodeType, ModuleType
from typing import Any

__all__ = ["MOVED", "install", "moved_names"]

#: Old module path -> new (drop these in the release after 0.2); other packages of the project
#: add theirs with :func:`install`.
MOVED: dict[str, str] = {
    "wisar_env.draw": "wisar_env.viz.draw",
    "wisar_env.render": "wisar_env.viz.frames",
    "wisar_env.figures": "wisar_env.viz.figures",
    "wisar_env.figure_catalog": "wisar_env.viz.catalog",
    "wisar_env.figure_settings": "wisar_env.viz.settings",
    "wisar_env.figure_style": "wisar_env.viz.style",
    "wisar_env.io": "baselines.evaluation.io",  # its users are the evaluator and the trainer
    "wisar_env.core.behaviour": "wisar_env.core.behavioural_person",
}


class _Alias(importlib.abc.Loader):
    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} moved to {self.new}; the old path goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module is the new one, already executed."""

    def get_code(self, fullname: str) -> CodeType | None:
        """The new module's code, for ``python -m OLD`` (runpy runs it as ``__main__``)."""
        warnings.warn(
            f"python -m {fullname}: the module moved to {self.new}; the old path goes in the "
            "next release",
            DeprecationWarning,
            stacklevel=2,
        )
        spec = importlib.util.find_spec(self.new)
        loader = None if spec is None else spec.loader
        get_code = getattr(loader, "get_code", None)
        return None if get_code is None else get_code(self.new)


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        return None if new is None else importlib.machinery.ModuleSpec(fullname, _Alias(new))


def install(moves: Mapping[str, str] | None = None) -> None:
    """Put the finder on ``sys.meta_path`` (once), with ``moves`` (old path -> new) added to
    :data:`MOVED`."""
    MOVED.update(moves or {})
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())


def moved_names(module: str, names: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` for names that moved out of ``module``: ``names`` maps each
    to its new module, imported when first asked for (by name, so no import cycle), with a
    DeprecationWarning.

    Raises:
        AttributeError: For any other name (as a module does).
    """

    def __getattr__(name: str) -> Any:
        new = names.get(name)
        if new is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(
            f"{module}.{name} moved to {new}.{name}; the old path goes in the next release",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(importlib.import_module(new), name)

    return __getattr__
