"""One-line progress for long experiment runs (stderr, overwritten in a terminal, one line per update elsewhere)."""
from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, label: str, total: int, min_interval_s: float = 2.0):
        self.label = label
        self.total = total
        self.done = 0
        self.t0 = time.monotonic()
        self._last = 0.0
        self.min_interval_s = min_interval_s
        self.tty = sys.stderr.isatty()

    def update(self, done: int, note: str = "") -> None:
        self.done = done
        now = time.monotonic()
        if now - self._last < self.min_interval_s and done < self.total:
            return
        self._last = now
        elapsed = now - self.t0
        eta = elapsed / done * (self.total - done) if done else float("nan")
        line = f"{self.label}: {done}/{self.total} ({elapsed:.0f} s, ~{eta:.0f} s left) {note}"
        if self.tty:
            sys.stderr.write("\r" + line[:150].ljust(150))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.tty:
            sys.stderr.write("\n")
