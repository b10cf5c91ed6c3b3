"""The error that every command-line entry point reports as a one-line usage message."""

from __future__ import annotations


class UsageError(ValueError):
    """A bad command-line value; the message is one line."""
