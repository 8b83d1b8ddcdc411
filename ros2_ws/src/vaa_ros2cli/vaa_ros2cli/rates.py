"""Receive-rate statistics of ``ros2 topic hz`` (pure: times are given in nanoseconds).

Like ros2cli: the intervals between consecutive receptions are kept in a window of
at most ``window_size``; a report is due once a second of receive time has passed since
the previous one (the first message only starts the clock); a clock that goes backwards
(e.g. a restarted simulation) clears the window.
"""

from __future__ import annotations

import math
from collections import deque
from typing import NamedTuple

DEFAULT_WINDOW_SIZE = 10000
REPORT_PERIOD_NS = 1_000_000_000


class RateReport(NamedTuple):
    """Rate [Hz] and interval statistics [s] over the current window."""

    rate: float
    min_delta: float
    max_delta: float
    std_dev: float
    window: int


class RateWindow:
    """Intervals between receptions, and when to report them."""

    def __init__(self, window_size: int = DEFAULT_WINDOW_SIZE) -> None:
        """Keep at most ``window_size`` intervals."""
        if window_size <= 0:
            raise ValueError('window size must be a positive integer')
        self.intervals: deque[int] = deque(maxlen=window_size)
        self.last_ns: int | None = None
        self.last_report_ns: int | None = None

    def add(self, now_ns: int) -> None:
        """Record a reception at ``now_ns``."""
        if self.last_ns is None or now_ns < self.last_ns:
            self.intervals.clear()
            self.last_report_ns = None
        else:
            self.intervals.append(now_ns - self.last_ns)
        self.last_ns = now_ns

    def report(self) -> RateReport | None:
        """Statistics when a report is due (about once a second of receptions), else None."""
        if not self.intervals or self.last_ns is None:
            return None
        if self.last_report_ns is None:
            self.last_report_ns = self.last_ns
            return None
        if self.last_ns < self.last_report_ns + REPORT_PERIOD_NS:
            return None
        self.last_report_ns = self.last_ns
        return self.statistics()

    def statistics(self) -> RateReport:
        """Rate and interval statistics over the window now (needs one interval)."""
        n = len(self.intervals)
        mean = sum(self.intervals) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in self.intervals) / n)
        rate = 1e9 / mean if mean > 0 else 0.0
        return RateReport(rate, min(self.intervals) * 1e-9, max(self.intervals) * 1e-9,
                          std * 1e-9, n)
