"""Lost-person cases against the predicted isoprobability curves: a calibration table.

A *case* is a past search: the subject's category (a profile name in
:data:`wisar_env.lost_person.PROFILES`), the last known point (LKP), the find location and the
hours from the LKP to the find. For each case the curves of its category's profile are built
at its elapsed time from its LKP ([M11] §III; flat terrain unless a height map is given, many
rays and a fine grid of cumulative levels), and the case gets the *level* of its find: the
smallest cumulative level ``p`` whose curve holds the find location (``inf`` beyond the
100 % curve). If the model is calibrated, the finds fall inside the ``p`` curve a fraction
``p`` of the time; the summary compares the fractions inside the 25 / 50 / 75 / 95 % curves
with those levels (Wilson 95 % intervals).

Cases are read from CSV (a header row) or JSON (a list of objects, or ``{"cases": [...]}``)
with the fields ``category``, ``elapsed_h`` and either ``lkp_x_m, lkp_y_m, find_x_m,
find_y_m`` (metres, any planar frame; a height map's frame when one is given) or
``lkp_lat, lkp_lon, find_lat, find_lon`` (degrees; projected onto a plane tangent at the LKP,
which is then the origin: fine at the tens of kilometres of a search); ``id`` is optional.
Each row may use either form.

No real cases ship with the project: the MapScore case library (Twardy, Koester et al.,
drawn from ISRID) is given to registered researchers, and the find locations are kept secret
for scoring; ``docs/data/synthetic_cases.csv`` is drawn from the model itself
(:func:`synthetic_cases`). Usage::

    python -m baselines.studies.cases docs/data/synthetic_cases.csv
    python -m baselines.studies.cases cases.json --heightmap dem.tif

``score`` scores probability maps on the cases instead (MapScore, log-likelihood, calibration;
:mod:`baselines.studies.real_cases`)::

    python -m baselines.studies.cases score baselines/studies/data/arizona.csv \\
        --model rings --model lognormal-refit
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.evaluation.stats import wilson_interval
from baselines.studies.isrid_cases import (
    Incident,
    distance_faults,
    read_incidents,
    tangent_plane_m,
)
from baselines.studies.mapscore import LEVEL_GRID, curve_level
from wisar_env.lost_person import PROFILES, LostPersonProfile, direction_speed_factor
from wisar_env.prediction import IsoprobabilityModel, PredictionConfig
from wisar_env.terrain import HeightMap

__all__ = [
    "CHECKED_LEVELS", "LEVEL_GRID", "Case", "calibration", "calibration_table", "find_level",
    "from_cases", "load_cases", "main", "read_any", "score_main", "summary_table",
    "synthetic_cases", "tangent_plane_m", "write_cases",
]  # fmt: skip

#: The curves whose share of finds the summary checks.
CHECKED_LEVELS = (0.25, 0.5, 0.75, 0.95)
_XY = ("lkp_x_m", "lkp_y_m", "find_x_m", "find_y_m")
_LATLON = ("lkp_lat", "lkp_lon", "find_lat", "find_lon")


@dataclass(frozen=True)
class Case:
    """One lost-person case.

    Attributes:
        case_id: Its name (the row number when the file gives none).
        category: The subject's profile, a name in the profiles given (default
            :data:`~wisar_env.lost_person.PROFILES`).
        lkp_m, find_m: (x, y) of the last known point and of the find, m.
        elapsed_h: Hours from the LKP to the find, > 0.
        projected: Given in lat/lon (then projected, the LKP at the origin), so not in a
            height map's frame.
    """

    case_id: str
    category: str
    lkp_m: tuple[float, float]
    find_m: tuple[float, float]
    elapsed_h: float
    projected: bool = False

    @property
    def distance_m(self) -> float:
        """Straight-line distance from the LKP to the find, m."""
        return math.hypot(self.find_m[0] - self.lkp_m[0], self.find_m[1] - self.lkp_m[1])


def _number(raw: Mapping[str, Any], name: str, where: str) -> float:
    value = raw.get(name)
    try:
        out = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{where}: {name}={value!r} is invalid: must be a number") from None
    if not math.isfinite(out):
        raise ValueError(f"{where}: {name}={value!r} is invalid: must be finite")
    return out


def _present(raw: Mapping[str, Any], names: Sequence[str]) -> bool:
    return all(raw.get(n) not in (None, "") for n in names)


def _case(raw: Mapping[str, Any], row: int, where: str, profiles: Mapping[str, Any]) -> Case:
    where = f"{where} case {row}"
    category = str(raw.get("category") or "")
    if category not in profiles:
        raise ValueError(
            f"{where}: category={category!r} is invalid: must be one of {tuple(profiles)}"
        )
    elapsed = _number(raw, "elapsed_h", where)
    if not 0.0 < elapsed <= 24.0 * 365:
        raise ValueError(f"{where}: elapsed_h={elapsed} is invalid: must be in (0, 8760]")
    if _present(raw, _XY):
        x0, y0, x1, y1 = (_number(raw, n, where) for n in _XY)
    elif _present(raw, _LATLON):
        lat0, lon0, lat1, lon1 = (_number(raw, n, where) for n in _LATLON)
        for name, v, lim in (("lkp_lat", lat0, 90), ("find_lat", lat1, 90),
                             ("lkp_lon", lon0, 180), ("find_lon", lon1, 180)):  # fmt: skip
            if abs(v) > lim:
                raise ValueError(f"{where}: {name}={v} is invalid: must be in [-{lim}, {lim}]")
        x0, y0 = 0.0, 0.0
        x1, y1 = tangent_plane_m(lat0, lon0, lat1, lon1)
    else:
        raise ValueError(
            f"{where}: give either {', '.join(_XY)} (m) or {', '.join(_LATLON)} (degrees)"
        )
    case_id = str(raw.get("id") or row)
    return Case(case_id, category, (x0, y0), (x1, y1), elapsed, not _present(raw, _XY))


def load_cases(
    path: str | Path, profiles: Mapping[str, LostPersonProfile] = PROFILES
) -> list[Case]:
    """The cases of a CSV (``.csv``) or JSON (otherwise) file (see the module docstring).

    Raises:
        ValueError: On a missing or invalid field (naming the file, the case and the field),
            an unknown category, or a file with no case.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    if path.suffix.lower() == ".csv":
        rows: Any = list(csv.DictReader(text.splitlines()))
    else:
        data = json.loads(text)
        rows = data.get("cases") if isinstance(data, dict) else data
        if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
            raise ValueError(f"{path}: must hold a list of case objects (or {{'cases': [...]}})")
    if not rows:
        raise ValueError(f"{path}: no case")
    return [_case(r, i + 1, str(path), profiles) for i, r in enumerate(rows)]


def _flat_map(case: Case, reach_m: float) -> HeightMap:
    """A flat map centred on the LKP reaching ``reach_m`` beyond the 100 % curve's radius."""
    half = max(reach_m, case.distance_m, 100.0) * 1.2
    return HeightMap.flat((65, 65), 2.0 * half / 64.0, origin_m=(case.lkp_m[0] - half,
                                                                case.lkp_m[1] - half))  # fmt: skip


def find_level(
    case: Case,
    profile: LostPersonProfile,
    heightmap: HeightMap | None = None,
    *,
    n_rays: int = 64,
    samples: int = 256,
) -> float:
    """The smallest level of :data:`LEVEL_GRID` whose curve (built for ``profile`` from the
    case's LKP at its elapsed time) holds the find; ``inf`` beyond the 100 % curve.

    Args:
        case: The case.
        profile: Its category's profile (speed PDF, slope law, likely direction).
        heightmap: The terrain; None: flat.
        n_rays: Rays of the construction (ray 0 due east).
        samples: Points per contour polyline of the inside test.
    """
    t_s = 3600.0 * case.elapsed_h
    # Eq. (8)'s factor is at most 1, so no curve reaches past V_max t
    hm = heightmap if heightmap is not None else _flat_map(
        case, profile.speed_pdf.max_speed_mps * t_s)  # fmt: skip
    cfg = PredictionConfig(n_rays=n_rays, levels=LEVEL_GRID, ray_offset_rad=0.0,
                           contour_samples=samples)  # fmt: skip
    curves = IsoprobabilityModel.from_profile(hm, profile, cfg).build(case.lkp_m, t_s)
    return curve_level(curves, np.asarray(case.find_m), samples)


def calibration(
    cases: Sequence[Case],
    heightmap: HeightMap | None = None,
    profiles: Mapping[str, LostPersonProfile] = PROFILES,
    *,
    n_rays: int = 64,
) -> list[float]:
    """Each case's :func:`find_level`, in order.

    Raises:
        ValueError: With a height map, on a case given in lat/lon or whose LKP is off the map.
    """
    if heightmap is not None:
        for c in cases:
            if c.projected:
                raise ValueError(f"case {c.case_id}: a height map needs x/y cases in its frame, "
                                 "not lat/lon")  # fmt: skip
            if not heightmap.contains(np.asarray(c.lkp_m)):
                raise ValueError(f"case {c.case_id}: LKP {c.lkp_m} is off the height map "
                                 f"(extent {heightmap.extent_m})")  # fmt: skip
    return [find_level(c, profiles[c.category], heightmap, n_rays=n_rays) for c in cases]


def _level(v: float) -> str:
    return "beyond 100 %" if math.isinf(v) else f"{100 * v:.0f} %"


def calibration_table(cases: Sequence[Case], levels: Sequence[float]) -> str:
    """Markdown: one row per case with its find's level and whether it is inside each of the
    :data:`CHECKED_LEVELS` curves."""
    head = "| case | category | elapsed (h) | LKP to find (m) | level of the find | " + " | ".join(
        f"inside {100 * p:.0f} %" for p in CHECKED_LEVELS
    ) + " |"  # fmt: skip
    lines = [head, "|" + "---|" * (5 + len(CHECKED_LEVELS))]
    for c, v in zip(cases, levels, strict=True):
        marks = " | ".join("yes" if v <= p else "no" for p in CHECKED_LEVELS)
        lines.append(f"| {c.case_id} | {c.category} | {c.elapsed_h:g} | {c.distance_m:.0f} | "
                     f"{_level(v)} | {marks} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def summary_table(levels: Sequence[float]) -> str:
    """Markdown: for each of :data:`CHECKED_LEVELS`, the finds inside that curve against the
    expected fraction (Wilson 95 % interval of the observed one)."""
    n = len(levels)
    lines = ["| curve | expected | finds inside | observed (95 % CI) |", "|---|---|---|---|"]
    for p in CHECKED_LEVELS:
        k = sum(v <= p for v in levels)
        lo, hi = wilson_interval(k, n)
        lines.append(f"| {100 * p:.0f} % | {100 * p:.0f} % | {k} of {n} | "
                     f"{100 * k / n:.1f} % ({100 * lo:.0f}–{100 * hi:.0f}) |")  # fmt: skip
    beyond = sum(math.isinf(v) for v in levels)
    lines.append(f"| beyond 100 % | 0 % | {beyond} of {n} | {100 * beyond / n:.1f} % |")
    return "\n".join(lines) + "\n"


def synthetic_cases(
    n: int,
    rng: np.random.Generator,
    profile: LostPersonProfile = PROFILES["child_1_6"],
    *,
    elapsed_h: tuple[float, float] = (0.5, 6.0),
    lkp_m: tuple[float, float] = (0.0, 0.0),
) -> list[Case]:
    """``n`` cases drawn from the model itself on flat terrain: a speed from the profile's
    PDF, a heading uniform in [0, 2 pi), the elapsed time uniform in ``elapsed_h`` hours, and
    the find where a walker at that speed (scaled by the likely-direction factor of Eq. (8),
    as the curves are) ends up walking straight from ``lkp_m``."""
    v = profile.speed_pdf.sample(rng, n)
    heading = rng.uniform(0.0, 2.0 * math.pi, n)
    hours = rng.uniform(*elapsed_h, n)
    scale = direction_speed_factor(heading, profile.direction)
    r = v * scale * hours * 3600.0
    return [
        Case(f"synthetic-{i + 1}", profile.name, lkp_m,
             (lkp_m[0] + float(r[i] * math.cos(heading[i])),
              lkp_m[1] + float(r[i] * math.sin(heading[i]))), round(float(hours[i]), 3))
        for i in range(n)
    ]  # fmt: skip


def write_cases(cases: Sequence[Case], path: str | Path) -> None:
    """Write cases as CSV (x/y form, the metres rounded to 0.1 m)."""
    rows = ["id,category,elapsed_h,lkp_x_m,lkp_y_m,find_x_m,find_y_m"]
    for c in cases:
        rows.append(f"{c.case_id},{c.category},{c.elapsed_h:g},{c.lkp_m[0]:.1f},{c.lkp_m[1]:.1f},"
                    f"{c.find_m[0]:.1f},{c.find_m[1]:.1f}")  # fmt: skip
    Path(path).write_text("\n".join(rows) + "\n", encoding="utf-8")


def from_cases(cases: Sequence[Case]) -> list[Incident]:
    """Cases of :func:`load_cases` (a profile for a category, an elapsed time) as incidents:
    the find from the LKP, no terrain, the distance's faults (a find at the LKP)."""
    return [Incident(case_id=c.case_id, category=c.category, profile=c.category, terrain="",
                     domain="", find_m=(c.find_m[0] - c.lkp_m[0], c.find_m[1] - c.lkp_m[1]),
                     source_distance_m=math.nan, watershed=None,
                     faults=tuple(distance_faults(c.distance_m, c.category)),
                     elapsed_s=3600.0 * c.elapsed_h,
                     ipp_m=(0.0, 0.0) if c.projected else c.lkp_m,
                     in_frame=not c.projected) for c in cases]  # fmt: skip


def read_any(path: str | Path) -> list[Incident]:
    """An incident file (ISRID's layout: it has an ``ipp_lat`` column) or a case file of
    :func:`load_cases`, as incidents."""
    path = Path(path)
    if path.suffix.lower() == ".csv":
        head = path.read_text(encoding="utf-8").partition("\n")[0]
        if "ipp_lat" in [h.strip() for h in head.split(",")]:
            return read_incidents(path)
    return from_cases(load_cases(path))


def _check_on_map(cases: Sequence[Incident], heightmap: HeightMap) -> None:
    """Each case's IPP lies on ``heightmap`` (cases in its frame, not in degrees)."""
    for c in cases:
        if not c.in_frame:
            raise ValueError(f"case {c.case_id}: a height map needs cases in metres in its "
                             "frame, not in degrees")  # fmt: skip
        if not heightmap.contains(np.asarray(c.ipp_m)):
            raise ValueError(f"case {c.case_id}: IPP {c.ipp_m} is off the height map (extent "
                             f"{heightmap.extent_m}; a height map needs x/y cases in its "
                             "frame)")  # fmt: skip


def score_main(argv: Sequence[str]) -> int:
    """``python -m baselines.studies.cases score FILE --model NAME ...``: score models on the
    cases of FILE (:mod:`baselines.studies.real_cases`)."""
    from baselines.studies.case_maps import MODELS, terrain_curves
    from baselines.studies.isrid_cases import scored
    from baselines.studies.mapscore import ScoreGrid
    from baselines.studies.real_cases import model_table, paired_table, score_model, scores_csv

    parser = argparse.ArgumentParser(
        prog="python -m baselines.studies.cases score",
        description="Score probability maps on real finds: MapScore (Sava et al. 2016), the "
        "find's log-likelihood and the curves' calibration, with bootstrap 95 %% intervals over "
        "cases; a fitted model is fitted on the other cases for each one (leave-one-out).",
    )
    parser.add_argument("file", type=Path, help="an incident file (ISRID's layout, e.g. the "
                        "shipped baselines/studies/data/arizona.csv) or a case file (.csv, "
                        ".json)")  # fmt: skip
    parser.add_argument("--model", action="append", choices=(*MODELS, "curves-terrain"),
                        help="a model to score (repeat for several; default: all); with "
                        "several, each is compared with the first, case by case; "
                        "curves-terrain needs --heightmap")  # fmt: skip
    parser.add_argument("--heightmap", type=Path, help="terrain (.npy / .npz / GeoTIFF) in the "
                        "case file's x/y frame: adds curves-terrain, the shipped curves on "
                        "it")  # fmt: skip
    parser.add_argument("--cell-size-m", type=float, help="the .npy height map's cell size, m")
    parser.add_argument("--cell-m", type=float, default=25.0, help="grid cell, m (default 25)")
    parser.add_argument("--per-case", action="store_true", help="print every case's scores "
                        "(CSV) instead of the tables")  # fmt: skip
    args = parser.parse_args(argv)
    if "curves-terrain" in (args.model or ()) and args.heightmap is None:
        parser.error("--model curves-terrain needs --heightmap")
    models = dict(MODELS)
    try:
        if args.heightmap is not None:
            hm = HeightMap.from_file(args.heightmap, cell_size_m=args.cell_size_m)
            models["curves-terrain"] = terrain_curves(hm)
        names = args.model or list(models)
        cases = scored(read_any(args.file))
        if not cases:
            raise ValueError(f"{args.file}: no case to score (every row has a fault or no "
                             "profile)")  # fmt: skip
        if args.heightmap is not None:
            _check_on_map(cases, hm)
        grid = ScoreGrid(cell_m=args.cell_m)
        results = [score_model(models[m], cases, grid) for m in names]
    except (OSError, ValueError) as exc:
        print(f"baselines.studies.cases score: {exc}", file=sys.stderr)
        return 1
    if args.per_case:
        print(scores_csv(results), end="")
        return 0
    if all(math.isnan(r.mapscore) for r in results[0]):
        print(f"baselines.studies.cases score: every find of {args.file} is off the "
              f"{2 * grid.half_m / 1000:g} km square around its IPP", file=sys.stderr)  # fmt: skip
        return 1
    print(model_table(results))
    if len(names) > 1:
        print(paired_table(results, names[0]))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["score"]:
        return score_main(argv[1:])
    parser = argparse.ArgumentParser(
        prog="python -m baselines.studies.cases",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("file", type=Path, help="the cases: .csv or .json")
    parser.add_argument(
        "--heightmap", type=Path, help="terrain (.npy / .npz / GeoTIFF) in the cases' x/y frame"
    )
    parser.add_argument("--cell-size-m", type=float, help="the .npy height map's cell size, m")
    parser.add_argument("--rays", type=int, default=64, help="rays of the curves (default 64)")
    parser.add_argument(
        "--summary-only", action="store_true", help="print the summary, not the per-case table"
    )
    args = parser.parse_args(argv)
    try:
        cases = load_cases(args.file)
        hm = None
        if args.heightmap is not None:
            hm = HeightMap.from_file(args.heightmap, cell_size_m=args.cell_size_m)
        levels = calibration(cases, hm, n_rays=args.rays)
    except (OSError, ValueError) as exc:
        print(f"baselines.studies.cases: {exc}", file=sys.stderr)
        return 1
    if not args.summary_only:
        print(calibration_table(cases, levels))
    print(summary_table(levels))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
