"""The sweep folder's journal: DIR/runs.jsonl (one JSON row per finished run, appended and fsynced per batch)
and DIR/sweep.json (the definition and its fingerprint; a different sweep refuses the folder)."""
from __future__ import annotations

import json
import os
from pathlib import Path

from ..errors import ScenarioError
from .definition import SweepDef

JOURNAL, DEFINITION = "runs.jsonl", "sweep.json"


def read_journal(out: Path) -> dict[int, dict]:
    """Rows of the finished runs (a torn last line, from a crash while writing, is ignored)."""
    rows = {}
    path = out / JOURNAL
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            rows[row["index"]] = row
    return rows


def repair_journal(out: Path) -> None:
    """Drop a torn last line (a crash while writing) so that new rows start on a line of their own."""
    path = out / JOURNAL
    if path.exists():
        text = path.read_text()
        if text and not text.endswith("\n"):
            path.write_text(text[:text.rfind("\n") + 1])


def append_rows(out: Path, rows: list[dict]) -> None:
    """Append finished rows and fsync them (a row is in the journal once this returns)."""
    with open(out / JOURNAL, "a") as f:
        for row in rows:
            f.write(json.dumps(row, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())


def claim_dir(out: Path, fingerprint: str, sweep: SweepDef) -> None:
    """Create DIR and record the definition, or refuse a folder that holds another sweep."""
    out.mkdir(parents=True, exist_ok=True)
    meta = out / DEFINITION
    if meta.exists():
        old = json.loads(meta.read_text())
        if old.get("fingerprint") != fingerprint:
            raise ScenarioError(f"{out}: holds the results of a different sweep; use another --out")
    else:
        meta.write_text(json.dumps({"fingerprint": fingerprint, "n_runs": sweep.n_runs, "sweep": sweep.as_dict()},
                                   indent=2, default=str) + "\n")
