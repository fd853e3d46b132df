"""docs/extending.md: every section's example runs in a fresh interpreter, adds exactly one
entry to exactly one registry (its "registry line"), edits no file of the repository, and
fits on a screen."""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PAGE = ROOT / "docs" / "extending.md"
#: What "fits on a screen" means here: lines of code in a section.
SCREEN_LINES = 50

DRIVER = """\
import json, sys
import wisar_env, baselines
from wisar_env import models
from baselines.evaluation import benchmark

def registries():
    return {"scenarios": sorted(wisar_env.SCENARIOS), "policies": sorted(baselines.POLICIES),
            "person models": sorted(models.PERSON_MODELS), "detectors": sorted(models.DETECTORS),
            "tasks": sorted(benchmark.TASKS)}

before = registries()
code = open(sys.argv[1], encoding="utf-8").read()
exec(compile(code, "extending.md", "exec"), {"__name__": "__main__"})
print("REGISTRIES=" + json.dumps({"before": before, "after": registries()}))
"""


def sections() -> dict[str, str]:
    """Each ``## `` section's python code, joined."""
    out: dict[str, str] = {}
    for part in re.split(r"^## ", PAGE.read_text(encoding="utf-8"), flags=re.M)[1:]:
        title, _, body = part.partition("\n")
        code = re.findall(r"^```python\n(.*?)^```", body, flags=re.M | re.S)
        if code:
            out[title.strip()] = "\n".join(code)
    return out


SECTIONS = sections()
#: The registry each section's example adds to.
ADDS = {
    "A scenario": "scenarios",
    "A scripted policy": "policies",
    "A person model": "person models",
    "A detector": "detectors",
    "A benchmark task": "tasks",
}


def _tracked() -> dict[str, str]:
    """SHA-256 of every file git tracks in the repository (or of the packages and docs when
    there is no git)."""
    try:
        names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.split()  # fmt: skip
    except (OSError, subprocess.CalledProcessError):
        found = [p for d in ("wisar_env", "baselines", "docs") for p in (ROOT / d).rglob("*")]
        names = [p.relative_to(ROOT).as_posix() for p in found
                 if p.is_file() and "__pycache__" not in p.parts]  # fmt: skip
    return {n: hashlib.sha256((ROOT / n).read_bytes()).hexdigest()
            for n in names if (ROOT / n).is_file()}  # fmt: skip


def test_the_page_has_every_kind_of_extension() -> None:
    assert set(SECTIONS) == set(ADDS)


@pytest.mark.parametrize("title", sorted(ADDS))
def test_an_example_adds_one_registry_entry_and_edits_no_file(title: str, tmp_path: Path) -> None:
    code = SECTIONS[title]
    assert len(code.splitlines()) <= SCREEN_LINES, f"{title}: longer than a screen"
    (tmp_path / "example.py").write_text(code, encoding="utf-8")
    (tmp_path / "driver.py").write_text(DRIVER, encoding="utf-8")
    files = _tracked()
    env = {**os.environ, "MPLBACKEND": "Agg", "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "driver.py", "example.py"], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=600)  # fmt: skip
    assert done.returncode == 0, done.stderr[-3000:]
    assert _tracked() == files, "the example edited a file of the repository"
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("REGISTRIES="))
    regs = json.loads(line.removeprefix("REGISTRIES="))
    grown = {k: sorted(set(regs["after"][k]) - set(regs["before"][k])) for k in regs["after"]}
    assert {k: v for k, v in grown.items() if v} == {ADDS[title]: grown[ADDS[title]]}
    assert len(grown[ADDS[title]]) == 1
    assert all(set(regs["before"][k]) <= set(regs["after"][k]) for k in regs["after"])
    _check_output(title, done.stdout)


def _check_output(title: str, out: str) -> None:
    """What each example prints, as numbers."""
    if title == "A detector":
        seen = {m[0]: int(m[1]) for m in re.findall(r"^(\w+): (\d+) of 6 found$", out, re.M)}
        assert set(seen) == {"disc", "daylight_only"}
        assert seen["daylight_only"] < seen["disc"]  # blind after sunset: a find is lost
    elif title == "A person model":
        seen = {m[0]: int(m[1]) for m in re.findall(r"^(\w+): (\d+) of 6 found", out, re.M)}
        assert set(seen) == {"predictor", "straight_line"}
    elif title == "A benchmark task":
        assert "tiny-6" in out and "basic_motion" in out and "random" in out
    elif title == "A scripted policy":
        assert re.search(r"^\d of 4 found$", out, re.M)
    else:
        assert out.startswith("8 robots; 1.0 m/s")
        assert "n_robots" in out
