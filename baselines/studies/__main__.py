"""``python -m baselines.studies``: the paper's studies (:func:`baselines.studies.paper.main`)."""

import sys

from baselines.studies.paper import main

sys.exit(main())
