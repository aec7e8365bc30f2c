"""Progress display of a sweep: runs done / total and the time left (tqdm, on stderr; nothing when quiet or
when stderr is not a terminal)."""
from __future__ import annotations

from tqdm import tqdm


def progress(total: int, done: int, quiet: bool) -> tqdm:
    """A bar over the runs of a sweep, starting at the `done` runs already in the journal."""
    return tqdm(total=total, initial=done, unit="run", desc="sweep", disable=True if quiet else None,
                dynamic_ncols=True, smoothing=0.1)
