"""Validators shared by every config dataclass and the env's argument checks.

Each raises one ``ValueError`` naming the field and its allowed range. Numbers follow what a
TOML or JSON file gives: an integer field accepts ``10`` or ``10.0`` (an integral float) but not
``2.5``; booleans are never numbers; NaN and infinities are never in range.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

Pair = tuple[float, float]

__all__ = [
    "check_bool",
    "check_choice",
    "check_int",
    "check_new_name",
    "check_optional",
    "check_optional_int",
    "check_points",
    "check_real",
    "check_reals",
    "finite_float",
    "finite_points",
    "fmt_point",
    "grid_shape",
    "readonly",
    "real_pair",
    "set_field",
]


def set_field(obj: Any, name: str, value: Any) -> None:
    """Set a field of a frozen dataclass from its ``__post_init__``."""
    object.__setattr__(obj, name, value)


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _interval(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    return f"{left}{lo:g}, {hi:g}{right}"


def check_real(
    name: str,
    value: Any,
    *,
    lo: float = -math.inf,
    hi: float = math.inf,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """A finite real in the stated interval, or ValueError naming ``name`` and the range."""
    rng = f"a finite number in {_interval(lo, hi, lo_open, hi_open)}"
    if not _is_number(value):
        raise ValueError(f"{name}={value!r} is invalid: must be {rng}")
    try:
        v = float(value)
    except (OverflowError, ValueError):  # e.g. an int too large for a float
        raise ValueError(f"{name}={value!r} is invalid: must be {rng}") from None
    bad = (
        not math.isfinite(v) or (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    )
    if bad:
        raise ValueError(f"{name}={value!r} is invalid: must be {rng}")
    return v


def check_int(name: str, value: Any, *, lo: int, hi: int | None = None) -> int:
    """An integer in ``[lo, hi]``; an integral float (``10.0``, as TOML gives) is accepted."""
    top = "inf" if hi is None else str(hi)
    msg = f"{name}={value!r} is invalid: must be an integer in [{lo}, {top}]"
    if not _is_number(value):
        raise ValueError(msg)
    if isinstance(value, int | np.integer):
        v = int(value)
    else:
        f = float(value)
        if not (math.isfinite(f) and f == math.floor(f)):
            raise ValueError(msg)
        v = int(f)
    if v < lo or (hi is not None and v > hi):
        raise ValueError(msg)
    return v


def check_optional_int(name: str, value: Any, *, lo: int, hi: int | None = None) -> int | None:
    """None, or :func:`check_int`."""
    return None if value is None else check_int(name, value, lo=lo, hi=hi)


def check_bool(name: str, value: Any) -> bool:
    """A bool (``True``/``False`` or a numpy bool); 0/1 and strings are not."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name}={value!r} is invalid: must be a bool (true or false)")
    return bool(value)


def check_choice(name: str, value: Any, choices: tuple[Any, ...]) -> Any:
    """One of ``choices`` (compared by equality, only for values of the choices' types)."""
    types = tuple({type(c) for c in choices})
    if not isinstance(value, types) or value not in choices:
        raise ValueError(f"{name}={value!r} is invalid: must be one of {choices}")
    return value


_NAME = re.compile(r"[a-z][a-z0-9_-]{0,39}")


def check_new_name(kind: str, name: Any, taken: Iterable[str]) -> str:
    """A name for a new registry entry: a lower-case identifier of 1-40 characters (``-``
    allowed) that is not ``taken`` (entries are never replaced: a published result names
    them)."""
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ValueError(
            f"{kind} name {name!r} is invalid: must be a lower-case identifier of 1-40 "
            "characters ([a-z][a-z0-9_-]*)"
        )
    taken = sorted(taken)
    if name in taken:
        raise ValueError(f"{kind} {name!r} is already registered; choose another name "
                         f"(registered: {taken})")  # fmt: skip
    return name


def _sequence(name: str, value: Any, what: str) -> list[Any]:
    if isinstance(value, str | bytes | dict | set | frozenset) or not hasattr(value, "__len__"):
        raise ValueError(f"{name}={value!r} is invalid: must be a sequence of {what}")
    if isinstance(value, np.ndarray) and value.ndim == 0:
        raise ValueError(f"{name}={value!r} is invalid: must be a sequence of {what}")
    return list(value)


def check_reals(
    name: str, value: Any, *, max_len: int, min_len: int = 0, **kw: Any
) -> tuple[float, ...]:
    """A sequence of :func:`check_real` values (each named ``name[i]``), length-capped."""
    items = _sequence(name, value, "numbers")
    if not min_len <= len(items) <= max_len:
        raise ValueError(
            f"{name} is invalid: must hold {min_len} to {max_len} numbers, got {len(items)}"
        )
    return tuple(check_real(f"{name}[{i}]", v, **kw) for i, v in enumerate(items))


def check_points(
    name: str, value: Any, *, max_len: int = 10_000, bound: float = 1e9
) -> tuple[tuple[float, float], ...]:
    """A sequence of at most ``max_len`` finite (x, y) pairs with ``|x|, |y| <= bound``."""
    what = "(x, y) pairs"
    if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[0] == 0:
        return ()
    items = _sequence(name, value, what)
    if len(items) > max_len:
        raise ValueError(f"{name} is invalid: at most {max_len} {what}, got {len(items)}")
    out = []
    for i, p in enumerate(items):
        if isinstance(p, str | bytes | dict) or not hasattr(p, "__len__") or len(p) != 2:
            raise ValueError(f"{name}[{i}]={p!r} is invalid: must be an (x, y) pair")
        xy = tuple(check_real(f"{name}[{i}]", c, lo=-bound, hi=bound) for c in p)
        out.append((xy[0], xy[1]))
    return tuple(out)


def check_optional(name: str, value: Any, **kw: Any) -> float | None:
    """None, or :func:`check_real`."""
    return None if value is None else check_real(name, value, **kw)


# ---- terrain and obstacle inputs (TypeError for a wrong type, as numpy would)
def finite_float(value: Any, name: str, *, positive: bool = False, nonneg: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a real number, got {type(value).__name__}")
    out = float(value)
    if not np.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out}")
    if positive and out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {out}")
    if nonneg and out < 0.0:
        raise ValueError(f"{name} must be >= 0, got {out}")
    return out


def real_pair(value: Any, name: str) -> Pair:
    arr = np.asarray(value)
    if arr.shape != (2,) or arr.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be a pair of real numbers (x, y), got {value!r}")
    x, y = (float(v) for v in arr)
    if not (np.isfinite(x) and np.isfinite(y)):
        raise ValueError(f"{name} must be finite, got ({x}, {y})")
    return x, y


def grid_shape(shape: Any) -> tuple[int, int]:
    ints = isinstance(shape, (tuple, list)) and len(shape) == 2
    if not ints or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) for s in shape):
        raise TypeError(f"shape must be a (rows, cols) pair of ints, got {shape!r}")
    rows, cols = int(shape[0]), int(shape[1])
    if rows < 2 or cols < 2:
        raise ValueError(f"shape must be at least (2, 2), got ({rows}, {cols})")
    return rows, cols


def finite_points(points_m: ArrayLike, name: str = "points_m") -> NDArray[np.float64]:
    pts = np.asarray(points_m, dtype=np.float64)
    if pts.ndim == 0 or pts.shape[-1] != 2:
        raise ValueError(f"{name} must have shape (..., 2) of (x, y), got shape {pts.shape}")
    if not np.isfinite(pts).all():
        bad = np.argwhere(~np.isfinite(pts))[0][:-1]
        raise ValueError(f"{name} must be finite; first non-finite point at index {tuple(bad)}")
    return pts


def fmt_point(p: ArrayLike) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in np.ravel(p)) + ")"


def readonly(arr: NDArray[Any]) -> NDArray[Any]:
    arr.flags.writeable = False
    return arr
