"""The package's main job for now: ``python -m wisar_env.demo`` draws the model's figures.

It writes the [M11]-style figures of :mod:`wisar_env.figures` (Figs. 2(b), 3, 4, 5, 6, 9) as
PNGs and prints one line per file. It needs numpy, scipy and matplotlib only (no torch).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from wisar_env.figures import main as figures_main


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; ``argv`` defaults to ``sys.argv[1:]`` (see ``--help``)."""
    return figures_main(argv, prog="python -m wisar_env.demo", default_out="results/demo")


if __name__ == "__main__":
    sys.exit(main())
