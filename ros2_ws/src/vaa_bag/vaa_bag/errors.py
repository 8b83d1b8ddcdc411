"""The one exception type of :mod:`vaa_bag`."""

from __future__ import annotations


class BagError(Exception):
    """A bag cannot be written or read; the message gives a one-line reason."""
