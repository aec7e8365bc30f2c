"""Progress display of a sweep: runs done / total and the time left, on stderr."""
from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar (nothing with quiet)."""

    def __init__(self, total: int, done: int, quiet: bool):
        self.total, self.done, self.quiet, self.start, self.first = total, done, quiet, time.perf_counter(), done

    def update(self, n: int) -> None:
        self.done += n
        if self.quiet:
            return
        rate = (self.done - self.first) / max(1e-9, time.perf_counter() - self.start)
        left = (self.total - self.done) / rate if rate > 0 else float("nan")
        width = 30
        bar = "#" * int(width * self.done / self.total)
        print(f"\rsweep [{bar:<{width}}] {self.done}/{self.total} runs, about {left:.0f} s left ",
              end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.quiet:
            print(file=sys.stderr)
