"""Real lost-person incidents in ISRID's layout: reading them, their faults, their profiles.

An *incident file* (the layout of MapScore's public ISRID subsets, as
``baselines/studies/data/arizona.csv`` ships it) has one row per search: ``case``,
``ipp_lat, ipp_lon, find_lat, find_lon`` (degrees), ``watershed``, ``category`` (ISRID's
subject category, in its older wording), ``eco_region`` and ``terrain``, and the source's
``distance_km``. :func:`read_incidents` keeps every row and names what is wrong with it instead
of dropping it (:data:`FAULTS`); :func:`scored` keeps the rows a study can score: a profile
of ours for the category, no fault.

The categories meet our profiles through :data:`CATEGORY_PROFILES`, a grouping stated here
once: ISRID keeps a table per category; we have profiles for hikers, people with dementia and
children, so the adults on foot on a recreational outing (hunters, gatherers, campers,
climbers) are grouped with the hikers, children and youths with ``child_7_12`` (the ages are
not in the file), and the categories with no profile of ours (despondent, intellectual
disability, autism, substance abuse, workers) or not on foot (vehicles, aircraft, ATVs,
motorcycles, horse riders, mountain bikers) are reported, not scored.

The elapsed time from the IPP to the find is not in these files; see
:mod:`baselines.studies.case_maps` for how the models do without it.
"""

from __future__ import annotations

import csv
import math
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "ARIZONA",
    "CATEGORY_PROFILES",
    "FAULTS",
    "NOT_ON_FOOT",
    "Incident",
    "distance_faults",
    "fault_table",
    "read_incidents",
    "scored",
    "tangent_plane_m",
]

#: Mean Earth radius, m (the tangent-plane projection of lat/lon).
EARTH_RADIUS_M = 6_371_008.8


def tangent_plane_m(lat0: float, lon0: float, lat: float, lon: float) -> tuple[float, float]:
    """(east, north) of (lat, lon) from (lat0, lon0), m, on the sphere's tangent plane there
    (equirectangular: exact to a few parts in 1e4 at 20 km)."""
    north = math.radians(lat - lat0) * EARTH_RADIUS_M
    dlon = (lon - lon0 + 180.0) % 360.0 - 180.0
    east = math.radians(dlon) * EARTH_RADIUS_M * math.cos(math.radians(lat0))
    return east, north


#: The Arizona incidents shipped with the package (README.md beside it: provenance, citation).
ARIZONA = Path(__file__).with_name("data") / "arizona.csv"

#: ISRID category (older wording) -> our profile.
CATEGORY_PROFILES: dict[str, str] = {
    "Hiker": "hiker", "Hunter": "hiker", "Gatherer": "hiker", "Camper": "hiker",
    "Climber": "hiker", "Dementia": "dementia", "Child": "child_7_12", "Youth": "child_7_12",
}  # fmt: skip
#: Categories whose subjects travel by other means than on foot (no walking model applies).
NOT_ON_FOOT = frozenset({
    "Vehicle", "Vehicle-4wd", "ATV", "Motorcycle", "Aircraft", "Horseback Rider",
    "Mountain Biker",
})  # fmt: skip
#: A distance over this for a subject on foot is implausible (the data's README: a coordinate
#: copied from a neighbouring row, or a vehicle), m.
MAX_ON_FOOT_M = 60_000.0
#: The source's distance and the one computed from the coordinates may differ by this share
#: (the source's own great-circle formula against our tangent plane) before it is a fault.
DISTANCE_TOLERANCE = 0.02

#: The faults a row may have, and what each means.
FAULTS: dict[str, str] = {
    "duplicate": "the same IPP and find coordinates as an earlier row (kept: the first)",
    "zero distance": "the find at the IPP (under 1 m): a find there or a find location missing",
    "implausible distance": f"over {MAX_ON_FOOT_M / 1000:.0f} km from the IPP on foot",
    "distance mismatch": "the source's distance_km differs from the coordinates' by over "
    f"{100 * DISTANCE_TOLERANCE:.0f} %",
    "no category": "the category is blank",
    "bad coordinates": "a latitude or longitude is missing or out of range",
}


@dataclass(frozen=True, slots=True)
class Incident:
    """One row of an incident file.

    Attributes:
        case_id: The source's case name.
        category: ISRID's category as written ("" when blank).
        profile: Our profile for it (:data:`CATEGORY_PROFILES`), None when there is none.
        terrain: ``"flat"``, ``"mountainous"`` or ``""``.
        domain: The eco-region domain, lower case (``"dry"``, ``"temperate"``, ...).
        find_m: (east, north) of the find from the IPP, m, on the tangent plane at the IPP.
        source_distance_m: The source's distance, m (NaN when blank).
        watershed: Watershed boundaries crossed (None when blank).
        faults: The :data:`FAULTS` keys that apply, in that order.
        elapsed_s: Seconds from the IPP to the find where known (never in ISRID's layout).
        ipp_m: The IPP in the file's planar frame, m (a height map's, for a case file in
            metres; the origin for degrees).
        in_frame: The file gave metres (``ipp_m`` is in its frame), not degrees.
    """

    case_id: str
    category: str
    profile: str | None
    terrain: str
    domain: str
    find_m: tuple[float, float]
    source_distance_m: float
    watershed: int | None
    faults: tuple[str, ...]
    elapsed_s: float | None = None
    ipp_m: tuple[float, float] = (0.0, 0.0)
    in_frame: bool = False

    @property
    def distance_m(self) -> float:
        """The straight-line distance from the IPP to the find, m."""
        return math.hypot(*self.find_m)


def _float(text: str | None) -> float:
    try:
        return float(text or "nan")
    except ValueError:
        return math.nan


def _coords(row: dict[str, str]) -> tuple[float, float, float, float] | None:
    lat0, lon0, lat1, lon1 = (_float(row.get(k)) for k in
                              ("ipp_lat", "ipp_lon", "find_lat", "find_lon"))  # fmt: skip
    ok = all(math.isfinite(v) for v in (lat0, lon0, lat1, lon1))
    if not ok or max(abs(lat0), abs(lat1)) > 90 or max(abs(lon0), abs(lon1)) > 180:
        return None
    return lat0, lon0, lat1, lon1


def distance_faults(distance_m: float, category: str) -> list[str]:
    """The faults of a find at ``distance_m`` from the IPP: zero, or implausible on foot."""
    out = []
    if distance_m < 1.0:
        out.append("zero distance")
    if distance_m > MAX_ON_FOOT_M and category not in NOT_ON_FOOT:
        out.append("implausible distance")
    return out


def _faults(row: dict[str, str], find_m: tuple[float, float] | None, seen: bool) -> list[str]:
    category = (row.get("category") or "").strip()
    if find_m is None:
        return ["bad coordinates"] + ([] if category else ["no category"])
    out = ["duplicate"] if seen else []
    d, src = math.hypot(*find_m), 1000.0 * _float(row.get("distance_km"))
    out += distance_faults(d, category)
    if math.isfinite(src) and abs(src - d) > max(DISTANCE_TOLERANCE * d, 1.0):
        out.append("distance mismatch")
    if not category:
        out.append("no category")
    return out


def read_incidents(path: str | Path = ARIZONA) -> list[Incident]:
    """Every row of an incident file, in order, each with its faults.

    Raises:
        ValueError: When the file lacks one of the columns the layout needs or holds no row.
    """
    path = Path(path)
    rows = list(csv.DictReader(path.read_text(encoding="utf-8").splitlines()))
    need = ("case", "ipp_lat", "ipp_lon", "find_lat", "find_lon", "category")
    if not rows:
        raise ValueError(f"{path}: no incident")
    missing = [c for c in need if c not in rows[0]]
    if missing:
        raise ValueError(f"{path}: the columns {', '.join(missing)} are missing "
                         f"(an incident file has {', '.join(need)}, ...)")  # fmt: skip
    out, seen = [], set()
    for row in rows:
        coords = _coords(row)
        find = None if coords is None else tangent_plane_m(*coords)
        faults = _faults(row, find, coords in seen)
        seen.add(coords)
        shed = _float(row.get("watershed"))
        category = (row.get("category") or "").strip()
        out.append(Incident(
            case_id=row["case"], category=category, profile=CATEGORY_PROFILES.get(category),
            terrain=(row.get("terrain") or "").strip().lower(),
            domain=(row.get("eco_region") or "").strip().lower(),
            find_m=find if find is not None else (math.nan, math.nan),
            source_distance_m=1000.0 * _float(row.get("distance_km")),
            watershed=int(shed) if math.isfinite(shed) else None, faults=tuple(faults),
        ))  # fmt: skip
    return out


def scored(incidents: Sequence[Incident]) -> list[Incident]:
    """The incidents a study scores: a profile of ours and no fault ("distance mismatch"
    aside, which only says the source rounded or used another formula)."""
    return [i for i in incidents if i.profile is not None
            and not set(i.faults) - {"distance mismatch"}]  # fmt: skip


def fault_table(incidents: Sequence[Incident]) -> str:
    """Markdown: what the file holds and why rows are not scored (a row may have several
    faults; each is counted)."""
    n = len(incidents)
    counts = Counter(f for i in incidents for f in i.faults)
    lines = ["| rows | count | what it means |", "|---|---|---|", f"| all | {n} | |"]
    for key, what in FAULTS.items():
        hit = [i.case_id for i in incidents if key in i.faults]
        names = ", ".join(hit) if len(hit) <= 10 else "most rows"
        lines.append(f"| {key} | {counts[key]} | {what}{': ' + names if names else ''} |")
    foot = sum(i.category in NOT_ON_FOOT for i in incidents)
    none = sum(i.profile is None and i.category not in NOT_ON_FOOT and bool(i.category)
               for i in incidents)  # fmt: skip
    lines.append(f"| not on foot | {foot} | {', '.join(sorted(NOT_ON_FOOT))} |")
    lines.append(f"| no profile of ours | {none} | categories: " + ", ".join(sorted(
        {i.category for i in incidents if i.profile is None and i.category
         and i.category not in NOT_ON_FOOT})) + " |")  # fmt: skip
    by = Counter(i.profile for i in scored(incidents))
    lines.append(f"| scored | {sum(by.values())} | " + ", ".join(
        f"{k}: {v}" for k, v in sorted(by.items())) + " |")  # fmt: skip
    return "\n".join(lines) + "\n"
