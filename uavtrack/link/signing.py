"""MAVLink 2 message signing: key files, and the check of every incoming frame.

The check is written here rather than taken from pymavlink's parser because pymavlink records a
stream's timestamp before it compares the signature (pymavlink 2.4.50, ``check_signature``): one
forged frame with a timestamp far in the future would make every later genuine frame of that
stream look like a replay. Here a frame's timestamp counts only once its signature is good.

Rules (MAVLink 2 signing spec): a frame is accepted if it carries a signature
SHA-256(key, frame without the signature)[:6] that matches, and its 48-bit timestamp (10 µs
since 2015-01-01) is newer than the last accepted one of its stream (link id, system,
component) or, for a stream not seen before, not more than one minute behind our clock.
"""

from __future__ import annotations

import hashlib
import logging
import os
import secrets
import stat
import time
from pathlib import Path
from typing import Any

from uavtrack.link.endpoint import LinkError

log = logging.getLogger(__name__)

KEY_BYTES = 32
EPOCH_2015_S = 1420070400.0
STALE_NEW_STREAM = 60 * 100_000  # one minute in 10 µs units
SIGNED_FLAG = 0x01


def now_timestamp() -> int:
    """The MAVLink signing clock: 10 µs units since 2015-01-01 00:00 UTC."""
    return int((time.time() - EPOCH_2015_S) * 100_000)


def write_key(path: Path) -> None:
    """A fresh 32-byte secret, written as 64 hex digits, readable by the owner only (0600).
    An existing file is not overwritten."""
    key = secrets.token_bytes(KEY_BYTES)
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise LinkError(f"{path}: exists; not overwriting a key") from None
    except OSError as exc:
        raise LinkError(f"{path}: cannot write: {exc.strerror}") from None
    with os.fdopen(fd, "w") as f:
        f.write(key.hex() + "\n")


def read_key(path: Path) -> bytes:
    """A key file: 64 hex digits (as ``uavtrack keygen`` writes) or 32 raw bytes."""
    try:
        data = path.read_bytes()
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise LinkError(f"signing key {path}: no such file") from None
    except OSError as exc:
        raise LinkError(f"signing key {path}: cannot read: {exc.strerror}") from None
    text = data.strip()
    key: bytes | None = None
    not_hex = False
    if len(text) == 2 * KEY_BYTES:
        try:
            key = bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            not_hex = True
    if key is None and len(data) == KEY_BYTES:
        key = data
    if key is None and not_hex:
        raise LinkError(
            f"signing key {path}: {2 * KEY_BYTES} characters but not hex digits; expected 32 bytes"
            " or 64 hex digits (uavtrack keygen FILE writes one)"
        )
    if key is None:
        raise LinkError(
            f"signing key {path}: wrong length ({len(data)} bytes); expected 32 bytes or 64 hex"
            " digits (uavtrack keygen FILE writes one)"
        )
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        log.warning("signing key %s can be read by other users (mode %o)", path, mode & 0o777)
    return key


class Signing:
    """One endpoint's signing: sign what it sends, check what it hears."""

    def __init__(self, key: bytes, link_id: int, allow_unsigned: bool = False) -> None:
        if len(key) != KEY_BYTES:
            raise LinkError(f"signing key: {len(key)} bytes, expected {KEY_BYTES}")
        self.key = key
        self.link_id = link_id
        self.allow_unsigned = allow_unsigned
        self.streams: dict[tuple[int, int, int], int] = {}

    @classmethod
    def optional(cls, key: bytes | None, link_id: int) -> Signing | None:
        """Signing with ``key``, or None (an unsigned link) without one."""
        return None if key is None else cls(key, link_id)

    def prepare(self, packer: Any) -> None:
        """Make a pymavlink packer sign its frames, its clock no older than ours."""
        sig = packer.signing
        if sig.secret_key is None:
            sig.secret_key = self.key
            sig.sign_outgoing = True
            sig.link_id = self.link_id
        sig.timestamp = max(sig.timestamp, now_timestamp())

    def check(self, msg: Any) -> str | None:
        """None if ``msg`` is accepted, else why not: unsigned, bad_signature or replayed."""
        frame = bytes(msg.get_msgbuf())
        if len(frame) < 13 or frame[0] != 0xFD or not frame[2] & SIGNED_FLAG:
            return None if self.allow_unsigned else "unsigned"
        expected = hashlib.sha256(self.key + frame[:-6]).digest()[:6]
        if not secrets.compare_digest(expected, frame[-6:]):
            return "bad_signature"
        link_id = frame[-13]
        stamp = int.from_bytes(frame[-12:-6], "little")
        stream = (link_id, msg.get_srcSystem(), msg.get_srcComponent())
        last = self.streams.get(stream)
        if last is not None and stamp <= last:
            return "replayed"
        if last is None and stamp + STALE_NEW_STREAM < now_timestamp():
            return "replayed"  # a new stream with an old clock: a capture played back
        self.streams[stream] = stamp
        return None
