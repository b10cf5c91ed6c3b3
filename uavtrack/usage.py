"""What every command-line entry point shares before any heavy import: the one-line usage
error and the version."""

from __future__ import annotations


def version() -> str:
    """The installed uavtrack's version (``--version`` on every entry point)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed

    try:
        return installed("uavtrack")
    except PackageNotFoundError:  # run from a source tree that was never installed
        return "unknown (not installed)"


class UsageError(ValueError):
    """A bad command-line value; the message is one line."""
