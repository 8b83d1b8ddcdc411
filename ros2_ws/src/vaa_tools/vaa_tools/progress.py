"""A one-line progress bar on a terminal (nothing when stderr is not a TTY)."""

from __future__ import annotations

import sys
from typing import TextIO


class Progress:
    """Prints ``label [#####-----] 42%`` in place, at most every 1 %."""

    def __init__(self, label: str, total: float, stream: TextIO | None = None):
        """``total`` is the value at 100 %."""
        self.label = label
        self.total = max(total, 1e-9)
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty()
        self._last = -1

    def update(self, value: float) -> None:
        """Show progress ``value`` out of ``total``."""
        if not self.enabled:
            return
        percent = int(min(100.0, 100.0 * value / self.total))
        if percent == self._last:
            return
        self._last = percent
        filled = percent // 4
        self.stream.write(f'\r{self.label} [{"#" * filled}{"-" * (25 - filled)}] {percent:3d}%')
        self.stream.flush()

    def close(self) -> None:
        """End the line."""
        if self.enabled and self._last >= 0:
            self.stream.write('\n')
            self.stream.flush()
