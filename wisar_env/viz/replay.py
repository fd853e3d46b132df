"""The replay page: one self-contained HTML file that plays a recorded search in a browser.

:func:`replay_html` turns a ``wisar-replay`` document (:mod:`wisar_env.viz.recording`) into a
page that works offline, from a ``file://`` URL, with no server and nothing fetched: its
script, its style and its data (the terrain as PNG data URIs) are all inline. The page draws
each episode of the document on its own canvas, on one shared clock, with a time slider, play /
pause / step, a speed control, toggles for the curves, trails, person and clues, zoom and pan,
and a hover read-out of a robot's id and position. ``wisar-render --html`` writes it
(:mod:`baselines.evaluation.render`); ``docs/replay.md`` shows one.

The script exposes ``window.wisarReplay`` (``seek(i)``, ``state()``, ``benchScrub(n)``) for
the browser test (``tests/test_replay_browser.py``) and for anyone scripting the page.
"""

from __future__ import annotations

import html
import json
import re
from collections.abc import Mapping
from importlib import resources
from typing import Any

from wisar_env.viz.recording import check_recording

__all__ = ["replay_html"]


def _asset(name: str) -> str:
    return (resources.files("wisar_env.viz") / "replay_assets" / name).read_text(encoding="utf-8")


def _inline_json(doc: Mapping[str, Any]) -> str:
    """``doc`` as JSON safe inside a ``<script>`` element (no ``</`` or ``<!--`` in it)."""
    text = json.dumps(doc, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def replay_html(doc: Mapping[str, Any], title: str | None = None) -> str:
    """The replay page of ``doc`` (checked first), as one HTML string.

    Args:
        doc: A ``wisar-replay`` document (one episode, or two for a comparison).
        title: The page's heading; by default the episodes' policies and the task.

    Raises:
        ValueError: If ``doc`` is not a valid recording (the field named).
    """
    check_recording(doc)
    eps = doc["episodes"]
    if title is None:
        names = " vs ".join(e["title"]["policy"] for e in eps)
        title = f"wisar_env replay: {names} on {eps[0]['title'].get('task', 'a search')}"
    parts = {"__TITLE__": html.escape(title), "__CSS__": _asset("replay.css"),
             "__JS__": _asset("replay.js"), "__DATA__": _inline_json(doc)}  # fmt: skip
    # one pass: a placeholder's name inside a title, a policy or the data stays as it is
    return re.sub("|".join(parts), lambda m: parts[m.group(0)], _asset("page.html"))
