"""A stop request that a signal handler may set safely (pure).

``threading.Event.set`` takes a lock; a signal handler runs in the main
thread between two bytecodes, possibly while that same thread holds the
lock inside ``Event.wait``, and then waits for itself forever. This flag
takes no lock: the handler only assigns an attribute, and :meth:`wait`
sleeps in short slices, checking it.
"""

from __future__ import annotations

import time

#: Longest single sleep inside :meth:`StopFlag.wait` [s]: the reaction time to a stop.
SLICE = 0.02


class StopFlag:
    """Set once (from a signal handler or any thread); polled by the waiting code."""

    def __init__(self) -> None:
        """Start unset."""
        self._set = False

    def set(self, *_: object) -> None:
        """Request the stop; usable directly as a signal handler."""
        self._set = True

    def is_set(self) -> bool:
        """Whether the stop was requested."""
        return self._set

    def wait(self, timeout: float) -> bool:
        """Sleep up to ``timeout`` seconds, less if the stop is requested meanwhile.

        Returns:
            Whether the stop was requested.
        """
        deadline = time.monotonic() + max(0.0, timeout)
        while not self._set:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            time.sleep(min(remaining, SLICE))
        return self._set
