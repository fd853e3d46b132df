"""docs/api.md's signatures are the code's: every parameter a documented call names exists, and
every default it gives is the default in the code.

The page's ``text`` blocks are read for calls ``name(...)`` (continued over lines while the
parentheses are open); a name is resolved as a dotted path from an importable module, or as a
public name of one of the package's modules (``HeightMap.generate``). What cannot be
imported here (the TorchRL env without TorchRL) or is not a call the code defines is skipped.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import re
import warnings
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "api.md"
#: Where a bare name (``HeightMap``) is looked up.
HOMES = ("wisar_env", "wisar_env.terrain", "wisar_env.lost_person", "wisar_env.prediction",
         "wisar_env.vector", "wisar_env.core", "wisar_env.contours", "wisar_env.deployment",
         "wisar_env.models", "wisar_env.behaviour", "baselines", "baselines.evaluation.io",
         "training.checkpoint")  # fmt: skip
CALL = re.compile(r"(?<![\w.])([A-Za-z_][\w]*(?:\.[A-Za-z_]\w*)*)\(")


def _blocks() -> list[str]:
    return re.findall(r"```text\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S)


def _calls(block: str) -> list[tuple[str, str]]:
    """``(name, argument text)`` of every call in the block, comments dropped."""
    text = "\n".join(line.split("  #")[0] for line in block.splitlines())
    out = []
    for m in CALL.finditer(text):
        depth, i = 1, m.end()
        while i < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0)
            i += 1
        if depth == 0:
            out.append((m.group(1), text[m.end() : i - 1]))
    return out


def _resolve(name: str) -> Any:
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            obj: Any = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for p in parts[cut:]:
                obj = getattr(obj, p)
        except AttributeError:
            return None
        return obj
    for home in HOMES:
        with warnings.catch_warnings():  # the moved names' DeprecationWarning
            warnings.simplefilter("ignore", DeprecationWarning)
            obj = getattr(importlib.import_module(home), parts[0], None)
        if obj is not None:
            for p in parts[1:]:
                obj = getattr(obj, p, None)
            return obj
    return None


def _split(args: str) -> list[str]:
    """The top-level comma-separated pieces of ``args``."""
    out, depth, cur = [], 0, ""
    for ch in args:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            out.append(cur.strip())
            cur = ""
        else:
            cur += ch
    return [p for p in [*out, cur.strip()] if p]


def _literal(text: str) -> tuple[bool, Any]:
    """``(True, value)`` of a literal default; ``(False, None)`` of an expression or an elided
    one (``(0.1, ..., 1.0)``, ``...``)."""
    if "..." in text:
        return False, None
    try:
        return True, ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return False, None


def _mismatches(name: str, args: str) -> list[str]:
    obj = _resolve(name)
    if obj is None or not callable(obj):
        return []
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return []
    params = sig.parameters
    open_kw = any(p.kind is p.VAR_KEYWORD for p in params.values())
    out = []
    for piece in _split(args):
        if piece in ("*", "/", "...") or piece.startswith("*"):
            continue
        m = re.fullmatch(r"([A-Za-z_]\w*)\s*(?::[^=]+)?(?:=\s*(.+))?", piece, re.S)
        if m is None:
            continue  # an example value, not a parameter
        pname, default = m.group(1), m.group(2)
        if pname not in params:
            if not open_kw and default is not None:
                out.append(f"{name}: no parameter {pname!r} (the code has {list(params)})")
            continue
        real = params[pname].default
        ok, doc = _literal(default.strip()) if default else (False, None)
        if ok and real is not inspect.Parameter.empty and doc != real:
            out.append(f"{name}: {pname}={default.strip()} on the page, {real!r} in the code")
    return out


def test_the_page_documents_calls() -> None:
    """Enough of the page's calls resolve to code for the check below to mean something."""
    calls = [name for b in _blocks() for name, _ in _calls(b)]
    resolved = [n for n in calls if callable(_resolve(n))]
    assert len(calls) > 100 and len(resolved) >= 100, (len(calls), len(resolved))


@pytest.mark.parametrize("block", range(len(_blocks())))
def test_api_md_signatures_are_the_codes(block: int) -> None:
    found = [m for name, args in _calls(_blocks()[block]) for m in _mismatches(name, args)]
    assert not found, "\n".join(found)


def test_env_md_config_defaults_are_paper_examples() -> None:
    """docs/env.md's table of config fields: every literal default it prints is
    ``paper_example``'s (a field it names must exist in its sub-config)."""
    import wisar_env

    cfg = wisar_env.make_config("paper_example")
    text = (ROOT / "docs" / "env.md").read_text(encoding="utf-8")
    rows = re.findall(r"^\| `(\w+)` \| (.+) \|$", text, re.M)
    assert len(rows) >= 8
    found, checked = [], 0
    for sub, cells in rows:
        section = getattr(cfg, sub, None)
        if section is None:
            continue
        for name, value in re.findall(r"`(\w+)=([^`]+)`", cells):
            ok, doc = _literal(value)
            if not hasattr(section, name):
                found.append(f"env.md: {sub} has no field {name!r}")
            elif ok:
                real = getattr(section, name)
                checked += 1
                if not (doc == real or (isinstance(real, tuple) and tuple(doc) == real)):
                    found.append(f"env.md: {sub}.{name}={value} on the page, {real!r} in the code")
    assert checked >= 30 and not found, "\n".join(found)
