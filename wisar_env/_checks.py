"""Validators shared by the config dataclasses: each raises ``ValueError`` naming the field
and its allowed range."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def set_field(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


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
    left, right = "(" if lo_open else "[", ")" if hi_open else "]"
    rng = f"a finite number in {left}{lo:g}, {hi:g}{right}"
    ok_type = isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )
    if not ok_type:
        raise ValueError(f"{name}={value!r} is invalid: must be {rng}")
    v = float(value)
    bad = (
        not math.isfinite(v) or (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi)
    )
    if bad:
        raise ValueError(f"{name}={value!r} is invalid: must be {rng}")
    return v


def check_int(name: str, value: Any, *, lo: int, hi: int | None = None) -> int:
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool | np.bool_)
    if not ok or value < lo or (hi is not None and value > hi):
        top = "inf" if hi is None else str(hi)
        raise ValueError(f"{name}={value!r} is invalid: must be an integer in [{lo}, {top}]")
    return int(value)


def check_choice(name: str, value: Any, choices: tuple[Any, ...]) -> Any:
    if value not in choices:
        raise ValueError(f"{name}={value!r} is invalid: must be one of {choices}")
    return value


def check_points(name: str, value: Any) -> tuple[tuple[float, float], ...]:
    arr = np.asarray(value, dtype=object)
    try:
        pts = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}={value!r} is invalid: must be a sequence of (x, y) pairs"
        ) from None
    if pts.size == 0:
        return ()
    if pts.ndim != 2 or pts.shape[1] != 2 or arr.dtype.kind == "b":
        raise ValueError(f"{name} is invalid: must be a sequence of (x, y) pairs, got {value!r}")
    if not np.isfinite(pts).all():
        raise ValueError(f"{name} is invalid: every coordinate must be finite, got {value!r}")
    return tuple((float(x), float(y)) for x, y in pts)


def check_optional(name: str, value: Any, **kw: Any) -> float | None:
    return None if value is None else check_real(name, value, **kw)
