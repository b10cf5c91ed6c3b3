"""``uavtrack tlog FILE``: a .tlog decoded with the uavtrack dialect.

The stack's telemetry logs are pymavlink .tlog files (8-byte big-endian microsecond stamp, then
the frame). pymavlink's own reader decodes them once its dialect module is ours: that is all
this does, so MAVExplorer-style tools and this command read the same bytes the same way. For
pymavlink's ``mavlogdump.py``, the same works from Python:
``mavutil.mavlink = uavtrack.link.dialect.load()`` before ``mavutil.mavlink_connection(FILE)``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from uavtrack.usage import UsageError


def messages(path: Path, types: set[str] | None = None) -> Iterator[Any]:
    """Every message of ``path`` (of ``types`` only, if given), in file order, each with its
    ``_timestamp`` (wall time, s since 1970)."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    from uavtrack.link.dialect import load

    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    mavutil.mavlink = load()
    log = mavutil.mavlink_connection(str(path))
    try:
        while (msg := log.recv_match()) is not None:
            if msg.get_type() == "BAD_DATA":
                continue
            if types is None or msg.get_type() in types:
                yield msg
    finally:
        log.close()


def line(msg: Any) -> str:
    """One message as a line: ISO time, system:component, type, fields."""
    stamp = datetime.fromtimestamp(msg._timestamp, tz=timezone.utc).isoformat(
        timespec="milliseconds"
    )
    fields = ", ".join(f"{k}={v!r}" for k, v in msg.to_dict().items() if k != "mavpackettype")
    return f"{stamp} {msg.get_srcSystem()}:{msg.get_srcComponent()} {msg.get_type()} {fields}"
