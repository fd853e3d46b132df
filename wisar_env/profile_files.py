"""Reading a lost-person profile from a TOML or JSON file (:func:`read_profile`,
:func:`load_profile`): every error names the file and the field.

The profile model (:class:`~wisar_env.lost_person.LostPersonProfile`, its speed PDF, slope law
and the fits of :mod:`wisar_env.lost_person`) knows nothing of files; this module parses one
and fits it. The format is in docs/model.md ("Profile files").
"""

from __future__ import annotations

import itertools
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from wisar_env.lost_person import (
    LostPersonProfile,
    ProfileFit,
    SlopeSpeedLaw,
    SpeedPDF,
    check_levels,
    fit_lognormal_quantiles,
    fit_speed_quantiles,
)

__all__ = ["FAMILIES", "load_profile", "read_profile"]


_TOP_KEYS = ("name", "speed", "distance", "shelter_after_s", "slope_law")
_SPEED_KEYS = ("levels", "speeds_mps", "lower_mps", "upper_mps", "family")
_DISTANCE_KEYS = ("levels", "distances_m", "elapsed_s", "lower_mps", "upper_mps", "family")
#: The speed laws a file may ask for (``family``): the paper's bounded normal (the default) or
#: the bounded lognormal (docs/real_cases.md).
FAMILIES = ("bounded_normal", "lognormal")
_SLOPE_KEYS = ("max_incline_deg", "max_decline_deg", "q_max_incline", "q_max_decline")


class _File:
    """Field access on a parsed profile file: every error names the file and the field."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def error(self, name: str, what: str) -> ValueError:
        return ValueError(f"profile file {self.path}: field {name!r} {what}")

    def table(self, data: Any, name: str, keys: tuple[str, ...]) -> Mapping[str, Any]:
        if not isinstance(data, Mapping):
            raise self.error(name, "must be a table")
        unknown = sorted(set(data) - set(keys))
        if unknown:
            where = f"{name}." if name else ""
            raise self.error(where + unknown[0], f"is unknown: allowed are {list(keys)}")
        return data

    def number(self, data: Mapping[str, Any], key: str, name: str) -> float:
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.error(name, f"must be a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise self.error(name, f"must be finite, got {value!r}")
        return float(value)

    def numbers(self, data: Mapping[str, Any], key: str, name: str) -> tuple[float, ...]:
        value = data.get(key)
        if value is None:
            raise self.error(name, "is missing")
        if not isinstance(value, list) or not value:
            raise self.error(name, f"must be a non-empty list of numbers, got {value!r}")
        return tuple(self.number({"v": v}, "v", name) for v in value)

    def optional(self, data: Mapping[str, Any], key: str, name: str) -> float | None:
        return None if data.get(key) is None else self.number(data, key, name)


def _parse(path: Path) -> Any:
    """The file's data (TOML or JSON by suffix): parsing only, nothing is executed."""
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".json"):
        raise ValueError(f"profile file {path}: must be a .toml or .json file")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"profile file {path}: cannot be read ({exc.strerror})") from None
    try:
        return tomllib.loads(text) if suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"profile file {path}: is not valid {suffix[1:].upper()} ({exc})"
        ) from None


def read_profile(path: str | Path) -> ProfileFit:
    """A lost-person profile from a small TOML or JSON file, fitted, with the fit's error.

    The file holds ``name``, either a ``speed`` table (``levels``, ``speeds_mps``) or a
    ``distance`` table (``levels``, ``distances_m``, ``elapsed_s``), each with an optional
    ``family`` (:data:`FAMILIES`: ``"lognormal"`` fits
    :func:`~wisar_env.lost_person.fit_lognormal_quantiles`, bounded by its 3-sigma rule) and
    optional ``lower_mps`` / ``upper_mps`` (without ``upper_mps`` the last level's speed is the
    upper bound, :func:`fit_speed_quantiles`); optionally ``shelter_after_s`` and a
    ``slope_law`` table (``max_incline_deg``, ``max_decline_deg``, ``q_max_incline``,
    ``q_max_decline``; Eq. (6)'s, Table I's by default). Levels are fractions in (0, 1].
    An example ships in docs/examples/profile_example.toml.

    Raises:
        ValueError: Naming the file and the field, for a missing, unknown or invalid field,
            or a file that cannot be read or parsed.
    """
    path = Path(path)
    f = _File(path)
    data = f.table(_parse(path), "", _TOP_KEYS)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise f.error("name", f"must be a non-empty string, got {name!r}")
    kinds = [k for k in ("speed", "distance") if k in data]
    if len(kinds) != 1:
        raise f.error("speed", "or 'distance' must be given, exactly one of them")
    kind = kinds[0]
    table = f.table(data[kind], kind, _SPEED_KEYS if kind == "speed" else _DISTANCE_KEYS)
    levels = f.numbers(table, "levels", f"{kind}.levels")
    try:
        check_levels(levels)
    except ValueError as exc:
        raise f.error(f"{kind}.levels", str(exc).removeprefix("levels ")) from None
    speeds, elapsed = _speeds(f, kind, table, len(levels))
    lower = f.optional(table, "lower_mps", f"{kind}.lower_mps")
    upper = f.optional(table, "upper_mps", f"{kind}.upper_mps")
    family = table.get("family", "bounded_normal")
    if family not in FAMILIES:
        raise f.error(f"{kind}.family", f"is invalid: must be one of {list(FAMILIES)}, "
                      f"got {family!r}")  # fmt: skip
    if family == "lognormal" and (lower is not None or upper is not None):
        key = "lower_mps" if lower is not None else "upper_mps"
        raise f.error(f"{kind}.{key}", "is invalid with family = 'lognormal' (its bounds "
                      "are 0 and median x exp(3 log_std))")  # fmt: skip
    pdf: SpeedPDF
    try:
        if family == "lognormal":
            pdf, fitted = fit_lognormal_quantiles(levels, speeds)
        else:
            pdf, fitted = fit_speed_quantiles(levels, speeds, lower_mps=lower or 0.0,
                                              upper_mps=upper)  # fmt: skip
    except ValueError as exc:
        raise f.error(kind, f"cannot be fitted: {exc}") from None
    law = _slope_law(f, data["slope_law"]) if "slope_law" in data else SlopeSpeedLaw()
    shelter = f.optional(data, "shelter_after_s", "shelter_after_s")
    try:
        prof = LostPersonProfile(name=name.strip(), speed_pdf=pdf, slope_law=law,
                                 shelter_after_s=shelter)  # fmt: skip
    except ValueError as exc:
        raise f.error("shelter_after_s", str(exc)) from None
    return ProfileFit(profile=prof, levels=levels, speeds_mps=speeds, fitted=fitted,
                      elapsed_s=elapsed)  # fmt: skip


def _speeds(
    f: _File, kind: str, table: Mapping[str, Any], n_levels: int
) -> tuple[tuple[float, ...], float | None]:
    """The speeds at the levels (a ``distance`` table's distances over its ``elapsed_s``) and
    that elapsed time (None for a ``speed`` table)."""
    elapsed: float | None = None
    if kind == "speed":
        speeds = f.numbers(table, "speeds_mps", "speed.speeds_mps")
        values_name = "speed.speeds_mps"
    else:
        dist = f.numbers(table, "distances_m", "distance.distances_m")
        if "elapsed_s" not in table:
            raise f.error("distance.elapsed_s", "is missing")
        elapsed = f.number(table, "elapsed_s", "distance.elapsed_s")
        if not elapsed > 0.0:
            raise f.error("distance.elapsed_s", f"must be > 0, got {elapsed:g}")
        speeds = tuple(d / elapsed for d in dist)
        values_name = "distance.distances_m"
    if len(speeds) != n_levels:
        raise f.error(values_name, f"must hold one value per level ({n_levels})")
    if min(speeds) < 0.0 or any(b < a for a, b in itertools.pairwise(speeds)):
        raise f.error(values_name, "must be >= 0 and non-decreasing")
    return speeds, elapsed


def _slope_law(f: _File, data: Any) -> SlopeSpeedLaw:
    """The ``slope_law`` table (angles in degrees in the file, radians in the law)."""
    s = f.table(data, "slope_law", _SLOPE_KEYS)
    kw: dict[str, float] = {}
    for key in _SLOPE_KEYS:
        if key in s:
            v = f.number(s, key, f"slope_law.{key}")
            kw[key.replace("_deg", "_rad")] = math.radians(v) if key.endswith("_deg") else v
    try:
        return SlopeSpeedLaw(**kw)
    except ValueError as exc:
        raise f.error("slope_law", str(exc).replace("_rad", "_deg (in radians)")) from None


def load_profile(path: str | Path) -> LostPersonProfile:
    """The profile of :func:`read_profile` (its fit error: ``read_profile(path)``)."""
    return read_profile(path).profile
