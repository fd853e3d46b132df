"""Per-package line and branch coverage of the last ``pytest --cov`` run, with line floors.

Usage (after ``make test``'s pytest run, from the repository root)::

    python .ci/coverage_floor.py wisar_env=90 baselines training

prints one row per package (statements, lines covered %, branches, branches covered %) and
exits 1 if a package given as ``name=floor`` covers fewer than ``floor`` % of its lines.
pytest-cov's own ``--cov-fail-under`` checks the combined (line + branch) total of all three.
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import coverage


def package_totals(cov: coverage.Coverage, package: str) -> dict[str, int]:
    """Statement and branch counts of the measured files under ``package/``."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "coverage.json"
        cov.json_report(outfile=str(out), include=[f"{package}/*"])
        totals = json.loads(out.read_text())["totals"]
    return {k: int(totals.get(k, 0)) for k in
            ("num_statements", "covered_lines", "num_branches", "covered_branches")}  # fmt: skip


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    cov = coverage.Coverage()
    cov.load()
    failed = []
    print(f"{'package':<12} {'lines':>6} {'covered':>8} {'branches':>9} {'covered':>8}")
    for arg in argv:
        name, _, floor = arg.partition("=")
        t = package_totals(cov, name)
        lines = 100.0 * t["covered_lines"] / max(t["num_statements"], 1)
        branches = 100.0 * t["covered_branches"] / max(t["num_branches"], 1)
        print(f"{name:<12} {t['num_statements']:>6} {lines:>7.1f}% {t['num_branches']:>9} "
              f"{branches:>7.1f}%")  # fmt: skip
        if floor and lines < float(floor):
            failed.append(f"{name}: {lines:.1f} % of lines covered, floor {float(floor):g} %")
    for line in failed:
        print(f"FAIL {line}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
