"""Draw the documentation figures into docs/figures (a thin CLI over wisar_env.viz.figures).

Usage: ``python docs/make_figures.py [--out docs/figures] [--only NAME ...] [--quick]``.
"""

from __future__ import annotations

import sys
from pathlib import Path

try:
    from wisar_env.viz.figures import main
except ImportError:  # run from a checkout without installing the package
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from wisar_env.viz.figures import main

if __name__ == "__main__":
    sys.exit(main(prog="make_figures.py", default_out="docs/figures"))
