"""The output folder's records: the JSONL checkpoint of finished rows and the suite's scenarios."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .rows import row_key

__all__ = ["CHECKPOINT", "SCENARIOS", "load_checkpoint"]

#: name of the checkpoint file in the output folder
CHECKPOINT = "runs.jsonl"
#: name of the file of the suite's scenarios (label -> scenario JSON) in the output folder
SCENARIOS = "scenarios.json"


def _save_scenarios(out: Path, entries) -> None:
    """Merge the suite's scenarios (label -> scenario JSON, or the load error) into ``scenarios.json``."""
    path = out / SCENARIOS
    known: dict = {}
    if path.exists():
        try:
            known = json.loads(path.read_text())
        except ValueError:
            known = {}
    for e in entries:
        if e.scenario is not None:
            known[e.label] = e.scenario.to_dict()
        else:
            known[e.label] = {"source": str(e.ref), "load_error": e.load_error}
    path.write_text(json.dumps(known, allow_nan=False) + "\n")


def load_checkpoint(out_dir: str | Path) -> list[dict]:
    """Rows of ``OUTDIR/runs.jsonl`` (the last row of a key wins; a torn last line is ignored)."""
    path = Path(out_dir) / CHECKPOINT
    rows: dict[tuple, dict] = {}
    if not path.exists():
        return []
    with path.open() as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
                rows[row_key(row)] = row
            except (ValueError, KeyError, TypeError):
                continue  # a line cut by an interruption
    return list(rows.values())


class _Checkpoint:
    def __init__(self, out_dir: Path):
        self.path = out_dir / CHECKPOINT
        if self.path.exists():  # drop a line torn by an interruption, so that appends start clean
            data = self.path.read_bytes()
            if data and not data.endswith(b"\n"):
                with self.path.open("r+b") as fh:
                    fh.truncate(data.rfind(b"\n") + 1)
        self.fh = self.path.open("a")

    def append(self, row: dict) -> None:
        self.fh.write(json.dumps(row, allow_nan=False) + "\n")
        self.fh.flush()
        try:
            os.fsync(self.fh.fileno())
        except OSError:  # pragma: no cover
            pass

    def close(self) -> None:
        self.fh.close()
