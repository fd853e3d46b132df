"""A recorded search: what the replay page (:mod:`wisar_env.viz.replay`) draws, as plain JSON.

A recording is a ``wisar-replay`` document (version 1). It holds one or more episodes, one per
panel of the page; the two of ``wisar-render --compare`` share their seed and person. Positions
are whole centimetres and the contours whole decimetres (JSON integers, so the page shows
exactly what was recorded). Times are simulated seconds from the last known position (LKP);
the search starts after the head start. The document::

    {"format": "wisar-replay", "version": 1,
     "terrains": ["data:image/png;base64,...", ...],  # shaded relief, north up; shared
     "episodes": [{
        "title": {"task": str, "policy": str, "seed": int, "index": int, "n_robots": int,
                  "target_speed_mps": float, "target_heading_rad": float},
        "outcome": {"found": bool, "found_at_s": float | null, "clues_found": int,
                    "steps": int},
        "map": {"bounds_m": [xmin, xmax, ymin, ymax],   # the terrain image's outer edges
                "terrain": int | null,                   # index into "terrains"
                "lkp_cm": [x, y],
                "obstacles": [[x_cm, y_cm, r_cm, known_from_s | null], ...],
                "shelters_cm": [[x, y], ...]},
        "t_s": [t0, t1, ...],                  # T recorded instants: the reset, each step
        "robots_cm": [[x0, y0, x1, y1, ...], ...],   # T rows of 2 R integers
        "person_cm": [[x, y], ...],                  # T rows
        "person_before_cm": [[x, y], ...],           # the head start's path, from the LKP
        "found_step": int | null,              # first recorded instant with the person found
        "clues": [[x_cm, y_cm, dropped_s, found_s | null], ...],
        "prediction_of_step": [p0, p1, ...],   # T indices into "predictions"
        "predictions": [{"t_s": float, "origin_cm": [x, y], "levels": [K floats],
                         "contours_dm": [[x, y, ...], ...],   # K closed polylines
                         "points_cm": [[x, y, ...], ...]}]}]} # K rows of the control points

:class:`Recorder` builds an episode from an env while it plays (``on_step`` of
:func:`baselines.evaluation.episodes.run_episode`); :func:`read_recording` reads and checks a
document field by field (JSON only: reading runs no code).
"""

from __future__ import annotations

import base64
import io
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from wisar_env.contours import contour_polylines
from wisar_env.viz.draw import pixel_extent, shaded_terrain

__all__ = [
    "FORMAT",
    "VERSION",
    "Recorder",
    "check_recording",
    "read_recording",
    "recording",
]

FORMAT = "wisar-replay"
VERSION = 1
#: Samples per contour polyline (the renderer's default).
CONTOUR_SAMPLES = 64
#: The largest document :func:`read_recording` reads, bytes (a full 19-robot episode is ~1 MB).
MAX_BYTES = 64 * 1024 * 1024


def _ints(values: ArrayLike, scale: float) -> list[Any]:
    """``values`` in units of ``1/scale`` m, rounded to integers (nested lists)."""
    a = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(a)):
        raise ValueError("a position to record is not finite")
    return np.rint(a * scale).astype(np.int64).tolist()  # type: ignore[no-any-return]


def _flat(points: ArrayLike, scale: float) -> list[int]:
    """(n, 2) points as one row ``[x0, y0, x1, y1, ...]`` of :func:`_ints`."""
    return _ints(np.reshape(points, -1), scale)


def _terrain_png(heightmap: Any) -> str:
    """The shaded relief of ``heightmap`` as a PNG data URI, north up."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(shaded_terrain(heightmap)[::-1])).save(
        buf, format="PNG", optimize=True
    )
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


class Recorder:
    """Records an episode as it plays: call it with the env after the reset and after every
    step (the ``on_step`` of ``run_episode``), then :meth:`episode`."""

    def __init__(self) -> None:
        self.t_s: list[float] = []
        self.robots_cm: list[list[int]] = []
        self.person_cm: list[list[int]] = []
        self.prediction_of_step: list[int] = []
        self.predictions: list[dict[str, Any]] = []
        self.found_step: int | None = None
        self._version: int | None = None
        self._first: Any = None
        self._last: Any = None
        self._known_from: list[float | None] = []

    def __call__(self, env: Any) -> None:
        state = env.unwrapped.world.snapshot()
        if self._first is None:
            self._first = state
            self._known_from = [None] * len(state.obstacles.radii_m)
        self._last = state
        self.t_s.append(float(state.t_s))
        self.robots_cm.append(_flat(state.robots_m, 100.0))
        self.person_cm.append(_ints(state.target_m, 100.0))
        if state.target_found and self.found_step is None:
            self.found_step = len(self.t_s) - 1
        for i, known in enumerate(state.obstacles.known):
            if known and self._known_from[i] is None:
                self._known_from[i] = float(state.t_s)
        if state.prediction_version != self._version:
            self._version = state.prediction_version
            self.predictions.append(_prediction(state.curves))
        self.prediction_of_step.append(len(self.predictions) - 1)

    def episode(
        self, title: Mapping[str, Any], outcome: Mapping[str, Any], terrain: int | None
    ) -> dict[str, Any]:
        """The recorded episode (``terrain``: its index into the document's terrains).

        Raises:
            ValueError: If nothing was recorded.
        """
        if self._first is None:
            raise ValueError("nothing recorded: call the recorder after the reset and each step")
        first, last = self._first, self._last
        obstacles = first.obstacles
        clues = [
            [*_ints(xy, 100.0), float(drop), None if math.isnan(found) else float(found)]
            for xy, drop, found in zip(
                last.clues_m, last.clue_drop_s, last.clue_found_s, strict=True
            )
        ]
        return {
            "title": dict(title),
            "outcome": dict(outcome),
            "map": {
                "bounds_m": [float(v) for v in pixel_extent(first.heightmap)],
                "terrain": terrain,
                "lkp_cm": _ints(first.lkp_m, 100.0),
                "obstacles": [
                    [*_ints(c, 100.0), round(float(r) * 100.0), k]
                    for c, r, k in zip(
                        obstacles.centers_m, obstacles.radii_m, self._known_from, strict=True
                    )
                ],
                "shelters_cm": _ints(np.reshape(first.shelters_m, (-1, 2)), 100.0),
            },
            "t_s": list(self.t_s),
            "robots_cm": self.robots_cm,
            "person_cm": self.person_cm,
            "person_before_cm": _ints(np.reshape(first.target_trail_m, (-1, 2)), 100.0),
            "found_step": self.found_step,
            "clues": clues,
            "prediction_of_step": self.prediction_of_step,
            "predictions": self.predictions,
        }

    @property
    def heightmap(self) -> Any:
        """The recorded episode's terrain (after the first call)."""
        return None if self._first is None else self._first.heightmap


def _prediction(curves: Any) -> dict[str, Any]:
    poly = contour_polylines(curves, CONTOUR_SAMPLES)
    pts = np.asarray(curves.points_m).transpose(1, 0, 2)  # (K, N, 2)
    return {
        "t_s": float(curves.time_s),
        "origin_cm": _ints(curves.origin_m, 100.0),
        "levels": [float(v) for v in curves.levels],
        "contours_dm": [_flat(c, 10.0) for c in poly],
        "points_cm": [_flat(p, 100.0) for p in pts],
    }


def recording(
    episodes: Sequence[tuple[Recorder, Mapping[str, Any], Mapping[str, Any]]],
) -> dict[str, Any]:
    """A ``wisar-replay`` document of ``(recorder, title, outcome)`` episodes; episodes on one
    terrain share its image."""
    terrains: list[str] = []
    keys: list[Any] = []
    out = []
    for rec, title, outcome in episodes:
        ep = rec.episode(title, outcome, None)  # raises if nothing was recorded
        hm = rec.heightmap
        key = (hm.heights_m.shape, hm.cell_size_m, hm.heights_m.tobytes())
        if key not in keys:
            keys.append(key)
            terrains.append(_terrain_png(hm))
        ep["map"]["terrain"] = keys.index(key)
        out.append(ep)
    doc = {"format": FORMAT, "version": VERSION, "terrains": terrains, "episodes": out}
    check_recording(doc)
    return doc


# ---------------------------------------------------------------------- checking and files
def _need(cond: bool, where: str, what: str) -> None:
    if not cond:
        raise ValueError(f"recording: {where} {what}")


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: Any) -> bool:
    return (_is_int(v) or isinstance(v, float)) and math.isfinite(v)


def _int_rows(rows: Any, where: str, width: int | None = None, n: int | None = None) -> None:
    _need(isinstance(rows, list), where, "must be a list of rows")
    _need(n is None or len(rows) == n, where, f"must have {n} rows, has {len(rows)}")
    for i, row in enumerate(rows):
        ok = isinstance(row, list) and all(_is_int(v) for v in row) and len(row) % 2 == 0
        _need(ok, f"{where}[{i}]", "must be a list of integer x, y pairs")
        _need(
            width is None or len(row) == width,
            f"{where}[{i}]",
            f"must hold {width} integers, holds {len(row)}",
        )


def _check_episode(ep: Any, where: str, n_terrains: int) -> None:
    _need(isinstance(ep, dict), where, "must be an object")
    for key in (
        "title",
        "outcome",
        "map",
        "t_s",
        "robots_cm",
        "person_cm",
        "person_before_cm",
        "found_step",
        "clues",
        "prediction_of_step",
        "predictions",
    ):
        _need(key in ep, where, f"lacks the field {key!r}")
    title, outcome, m = ep["title"], ep["outcome"], ep["map"]
    _check_header(title, outcome, where)
    t = ep["t_s"]
    _need(
        isinstance(t, list) and len(t) >= 1 and all(_is_num(v) for v in t),
        f"{where}.t_s",
        "must be a non-empty list of finite times",
    )
    _need(all(b > a for a, b in itertools.pairwise(t)), f"{where}.t_s", "must increase")
    n, r = len(t), title["n_robots"]
    _int_rows(ep["robots_cm"], f"{where}.robots_cm", 2 * r, n)
    _int_rows(ep["person_cm"], f"{where}.person_cm", 2, n)
    _int_rows(ep["person_before_cm"], f"{where}.person_before_cm", 2)
    fs = ep["found_step"]
    _need(
        fs is None or (_is_int(fs) and 0 <= fs < n),
        f"{where}.found_step",
        f"must be null or an integer in [0, {n - 1}]",
    )
    _check_map(m, f"{where}.map", n_terrains)
    _need(isinstance(ep["clues"], list), f"{where}.clues", "must be a list")
    for i, c in enumerate(ep["clues"]):
        ok = (
            isinstance(c, list)
            and len(c) == 4
            and _is_int(c[0])
            and _is_int(c[1])
            and _is_num(c[2])
            and (c[3] is None or _is_num(c[3]))
        )
        _need(ok, f"{where}.clues[{i}]", "must be [x_cm, y_cm, dropped_s, found_s or null]")
    _check_predictions(ep["predictions"], ep["prediction_of_step"], where, n)


def _check_header(title: Any, outcome: Any, where: str) -> None:
    _need(isinstance(title, dict), f"{where}.title", "must be an object")
    for key in ("policy", "task"):
        _need(isinstance(title.get(key), str), f"{where}.title.{key}", "must be a string")
    for key in ("seed", "index"):
        _need(_is_int(title.get(key)), f"{where}.title.{key}", "must be an integer")
    _need(_is_int(title.get("n_robots")) and title["n_robots"] >= 1,
          f"{where}.title.n_robots", "must be an integer >= 1")  # fmt: skip
    for key in ("target_speed_mps", "target_heading_rad"):
        _need(_is_num(title.get(key)), f"{where}.title.{key}", "must be a finite number")
    _need(isinstance(outcome, dict) and isinstance(outcome.get("found"), bool),
          f"{where}.outcome.found", "must be true or false")  # fmt: skip
    at = outcome.get("found_at_s")
    _need(_is_num(at) if outcome["found"] else at is None, f"{where}.outcome.found_at_s",
          "must be a finite time when found, else null")  # fmt: skip
    for key in ("clues_found", "steps"):
        _need(_is_int(outcome.get(key)) and outcome[key] >= 0, f"{where}.outcome.{key}",
              "must be an integer >= 0")  # fmt: skip


def _check_map(m: Any, where: str, n_terrains: int) -> None:
    _need(isinstance(m, dict), f"{where}", "must be an object")
    b = m.get("bounds_m")
    _need(
        isinstance(b, list)
        and len(b) == 4
        and all(_is_num(v) for v in b)
        and b[1] > b[0]
        and b[3] > b[2],
        f"{where}.bounds_m",
        "must be [xmin, xmax, ymin, ymax] with xmax > xmin, ymax > ymin",
    )
    tr = m.get("terrain")
    _need(
        tr is None or (_is_int(tr) and 0 <= tr < n_terrains),
        f"{where}.terrain",
        f"must be null or an integer in [0, {n_terrains - 1}]",
    )
    _int_rows([m.get("lkp_cm")], f"{where}.lkp_cm", 2)
    _int_rows(m.get("shelters_cm"), f"{where}.shelters_cm", 2)
    obs = m.get("obstacles")
    _need(isinstance(obs, list), f"{where}.obstacles", "must be a list")
    for i, o in enumerate(obs):
        ok = (
            isinstance(o, list)
            and len(o) == 4
            and all(_is_int(v) for v in o[:3])
            and o[2] > 0
            and (o[3] is None or _is_num(o[3]))
        )
        _need(ok, f"{where}.obstacles[{i}]", "must be [x_cm, y_cm, r_cm > 0, known_from_s]")


def _check_predictions(preds: Any, of: Any, where: str, n: int) -> None:
    _need(
        isinstance(preds, list) and len(preds) >= 1,
        f"{where}.predictions",
        "must be a non-empty list",
    )
    _need(
        isinstance(of, list)
        and len(of) == n
        and all(_is_int(v) and 0 <= v < len(preds) for v in of),
        f"{where}.prediction_of_step",
        f"must be {n} indices in [0, {len(preds) - 1}]",
    )
    for i, p in enumerate(preds):
        pw = f"{where}.predictions[{i}]"
        _need(isinstance(p, dict) and _is_num(p.get("t_s")), pw, "must be an object with t_s")
        lv = p.get("levels")
        _need(
            isinstance(lv, list) and len(lv) >= 1 and all(_is_num(v) and 0 < v <= 1 for v in lv),
            f"{pw}.levels",
            "must be levels in (0, 1]",
        )
        _int_rows([p.get("origin_cm")], f"{pw}.origin_cm", 2)
        _int_rows(p.get("contours_dm"), f"{pw}.contours_dm", None, len(lv))
        _int_rows(p.get("points_cm"), f"{pw}.points_cm", None, len(lv))


def check_recording(doc: Any) -> None:
    """Check a ``wisar-replay`` document, field by field.

    Raises:
        ValueError: Naming the first field that is missing or out of range.
    """
    _need(isinstance(doc, dict), "the document", "must be a JSON object")
    _need(doc.get("format") == FORMAT, "format", f"must be {FORMAT!r}, got {doc.get('format')!r}")
    _need(
        doc.get("version") == VERSION,
        "version",
        f"must be {VERSION} (this wisar_env reads version {VERSION}), got {doc.get('version')!r}",
    )
    terrains = doc.get("terrains")
    _need(
        isinstance(terrains, list)
        and all(isinstance(t, str) and t.startswith("data:image/png;base64,") for t in terrains),
        "terrains",
        "must be a list of PNG data URIs",
    )
    eps = doc.get("episodes")
    _need(isinstance(eps, list) and 1 <= len(eps) <= 4, "episodes", "must hold 1 to 4 episodes")
    for i, ep in enumerate(eps):
        _check_episode(ep, f"episodes[{i}]", len(terrains))


def _no_constant(name: str) -> None:
    raise ValueError(f"{name} is not a number a recording may hold")


def read_recording(path: str | Path) -> dict[str, Any]:
    """Read and check a ``wisar-replay`` JSON file (at most :data:`MAX_BYTES`; JSON only).

    Raises:
        FileNotFoundError: If there is no such file.
        ValueError: If it is too large, not JSON, or not a valid recording (the field named).
    """
    p = Path(path)
    size = p.stat().st_size
    if size > MAX_BYTES:
        raise ValueError(f"recording {p}: {size} bytes is more than the {MAX_BYTES} read")
    try:
        doc = json.loads(p.read_text(encoding="utf-8"), parse_constant=_no_constant)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"recording {p} is not JSON: {exc}") from None
    check_recording(doc)
    return doc  # type: ignore[no-any-return]
