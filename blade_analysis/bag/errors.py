"""The error of the bag package: a bag that cannot be written, read or recovered as asked."""

from __future__ import annotations


class BagError(ValueError):
    """A bag cannot be written, read or recovered as asked (the message says why)."""
