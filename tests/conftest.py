"""Shared test settings: a non-interactive matplotlib backend for the CLI's plots."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
