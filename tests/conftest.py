"""Shared test settings: a non-interactive matplotlib backend for the CLI's plots.

Tests are marked ``slow`` where they are defined (each more than about half a second on a 2-core
machine, or a long list of parametrizations where a few represent the rest), so that the quick loop
``pytest -m "not slow"`` stays well under a minute. CI runs everything.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
