"""DIR/evaluations.jsonl: one scored candidate per line (appended and fsynced), keyed by its gains, and
DIR/tune.json: the definition's fingerprint (a different tuning refuses the folder)."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..errors import ScenarioError

JOURNAL, DEFINITION = "evaluations.jsonl", "tune.json"


def key(gains: dict[str, float]) -> str:
    """The journal key of a candidate: its (rounded) gains as canonical JSON."""
    return json.dumps(gains, sort_keys=True)


def claim(out: Path, fingerprint: str, definition: dict[str, Any]) -> None:
    """Create DIR and record the definition, or refuse a folder that holds another tuning."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        meta = out / DEFINITION
        if meta.exists():
            try:
                old = json.loads(meta.read_text()).get("fingerprint")
            except (json.JSONDecodeError, AttributeError):
                old = None
            if old != fingerprint:
                raise ScenarioError(f"{out}: holds a different tuning (other scenario, FMUs or options); "
                                    "use another --out")
        else:
            meta.write_text(json.dumps({"fingerprint": fingerprint, **definition}, indent=2, default=str) + "\n")
    except OSError as e:
        raise ScenarioError(f"{out}: output folder is not writable ({e.strerror})") from None


def read(out: Path) -> dict[str, dict]:
    """Scored candidates by key; torn or malformed lines (a crash while writing) are skipped."""
    records: dict[str, dict] = {}
    path = out / JOURNAL
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                rec = json.loads(line)
                records[key(rec["gains"])] = rec
            except (json.JSONDecodeError, KeyError, TypeError):
                continue
    return records


def append(out: Path, records: list[dict]) -> None:
    """Append scored candidates; a torn last line is first cut so new records start on their own line."""
    path = out / JOURNAL
    if path.exists():
        text = path.read_text()
        if text and not text.endswith("\n"):
            path.write_text(text[:text.rfind("\n") + 1])
    with open(path, "a") as f:
        for rec in records:
            f.write(json.dumps(rec, sort_keys=True) + "\n")
        f.flush()
        os.fsync(f.fileno())
