"""A MAVLink 2 endpoint on one UDP socket, for asyncio; and .tlog files.

Every datagram is parsed with the generated dialect (robust parsing: a bad frame is counted and
skipped, the rest of the datagram still parsed). Outgoing frames are packed with one sequence
counter per (system, component) that the endpoint sends as, so that one socket can speak for
several vehicles (the mock's GCS link).
"""

from __future__ import annotations

import asyncio
import logging
import re
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from uavtrack.link.dialect import load

if TYPE_CHECKING:
    import numpy as np

    from uavtrack.link.signing import Signing

log = logging.getLogger(__name__)

Address = tuple[str, int]


class LinkError(Exception):
    """A link could not be opened (bad URL, port in use); the message says which and why."""


@dataclass(frozen=True)
class LinkUrl:
    """``udpin://HOST:PORT`` (bind and listen; answer whoever speaks) or ``udpout://HOST:PORT``
    (bind any free port and send there)."""

    mode: str
    host: str
    port: int

    @classmethod
    def parse(cls, text: str) -> LinkUrl:
        match = re.fullmatch(r"(udpin|udpout|udp)://([^:/]*):(\d+)", text.strip())
        if not match:
            raise LinkError(
                f"bad link address {text!r}: expected udpin://HOST:PORT or udpout://HOST:PORT"
            )
        mode, host, port = match.group(1), match.group(2) or "0.0.0.0", int(match.group(3))
        if not 1 <= port <= 65535:
            raise LinkError(f"bad link address {text!r}: port must be in 1..65535")
        return cls("udpin" if mode == "udp" else mode, host, port)

    def __str__(self) -> str:
        return f"{self.mode}://{self.host}:{self.port}"


class TlogWriter:
    """A telemetry log in pymavlink's .tlog format: each frame preceded by its time, 8 bytes
    big-endian, microseconds since 1970 (MAVExplorer and mavlogdump read it)."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._file = path.open("wb")

    def write(self, frame: bytes, wall_time_s: float | None = None) -> None:
        if self._file.closed:
            return
        t = time.time() if wall_time_s is None else wall_time_s
        self._file.write(struct.pack(">Q", int(t * 1e6)) + frame)

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


OnMessage = Callable[[Any, Address], None]


class FaultModel:
    """Faults injected on one link (sitl-mock's fault injection; planner.config.FaultSpec):
    loss both ways, latency on sending, and cuts, timed by ``clock`` (world seconds)."""

    def __init__(
        self, specs: list[Any], clock: Callable[[], float], rng: np.random.Generator
    ) -> None:
        keep = 1.0
        for spec in specs:
            keep *= 1.0 - spec.loss
        self.loss = 1.0 - keep
        self.latency_s = sum(spec.latency_ms for spec in specs) / 1000.0
        self.cuts = [
            (spec.cut_at_s, spec.cut_at_s + spec.cut_for_s)
            for spec in specs
            if spec.cut_at_s is not None
        ]
        self.clock = clock
        self.rng = rng

    def cut(self) -> bool:
        t = self.clock()
        return any(start <= t < end for start, end in self.cuts)

    def lose(self) -> bool:
        return self.cut() or (self.loss > 0.0 and float(self.rng.random()) < self.loss)


class Endpoint(asyncio.DatagramProtocol):
    """One UDP socket speaking the uavtrack dialect of MAVLink 2."""

    def __init__(
        self,
        name: str,
        on_message: OnMessage,
        tlog: TlogWriter | None = None,
        signing: Signing | None = None,
    ) -> None:
        self.name = name
        self.signing = signing
        self.fault: FaultModel | None = None
        self.on_message = on_message
        self.tlog = tlog
        self.mav = load()
        self.parser = self.mav.MAVLink(None)
        self.parser.robust_parsing = True
        self._packers: dict[tuple[int, int], Any] = {}
        self.transport: asyncio.DatagramTransport | None = None
        self.counts: Counter[str] = Counter()
        #: Where ``send`` goes without an address: the udpout peer, or the last one heard.
        self.peer: Address | None = None
        self.local: Address | None = None

    @classmethod
    async def open(
        cls,
        name: str,
        url: LinkUrl,
        on_message: OnMessage,
        tlog: TlogWriter | None = None,
        signing: Signing | None = None,
    ) -> Endpoint:
        loop = asyncio.get_running_loop()
        peer: Address | None = None
        if url.mode == "udpout":
            try:
                infos = await loop.getaddrinfo(url.host, url.port, family=socket.AF_INET,
                                               type=socket.SOCK_DGRAM)  # fmt: skip
            except OSError as exc:
                raise LinkError(f"{name}: cannot resolve {url.host!r} ({url}): {exc}") from None
            peer = infos[0][4][:2]
        bind = (url.host, url.port) if url.mode == "udpin" else ("127.0.0.1", 0)
        if url.mode == "udpout" and url.host not in ("127.0.0.1", "localhost"):
            bind = ("0.0.0.0", 0)
        try:
            _, proto = await loop.create_datagram_endpoint(
                lambda: cls(name, on_message, tlog, signing), local_addr=bind
            )
        except OSError as exc:
            raise LinkError(f"{name}: cannot open {url}: {exc.strerror or exc}") from exc
        if peer is not None:
            proto.peer = peer
        return proto

    # asyncio.DatagramProtocol
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        sock = transport.get_extra_info("sockname")
        self.local = (sock[0], sock[1]) if sock else None

    def datagram_received(self, data: bytes, addr: Address) -> None:
        if self.fault is not None and self.fault.lose():
            self.counts["fault_dropped"] += 1
            return
        if self.tlog is not None:
            self.tlog.write(data)
        try:
            msgs = self.parser.parse_buffer(data) or []
        except Exception:  # pymavlink raises on some malformed input even when robust
            self.counts["bad_frames"] += 1
            return
        for msg in msgs:
            if msg.get_type() == "BAD_DATA":
                self.counts["bad_frames"] += 1
                continue
            if self.signing is not None:
                verdict = self.signing.check(msg)
                if verdict is not None:
                    self.counts[verdict] += 1
                    if self.counts[verdict] == 1:
                        log.warning(
                            "%s: dropped a %s %s from %s:%d (system %d, component %d); further"
                            " ones are only counted",
                            self.name, verdict.replace("_", " "), msg.get_type(), *addr,
                            msg.get_srcSystem(), msg.get_srcComponent(),
                        )  # fmt: skip
                    continue
            self.counts["received"] += 1
            try:
                self.on_message(msg, addr)
            except Exception:
                self.counts["handler_errors"] += 1
                log.exception("%s: error handling %s from %s", self.name, msg.get_type(), addr)

    def error_received(self, exc: Exception) -> None:
        self.counts["socket_errors"] += 1
        if self.counts["socket_errors"] == 1:
            log.warning("%s: %s (further socket errors are only counted)", self.name, exc)

    # sending
    def _packer(self, sysid: int, compid: int) -> Any:
        key = (sysid, compid)
        packer = self._packers.get(key)
        if packer is None:
            packer = self._packers[key] = self.mav.MAVLink(None, sysid, compid)
        return packer

    def send(self, msg: Any, sysid: int, compid: int, addr: Address | None = None) -> bool:
        """Pack ``msg`` as (sysid, compid) and send it to ``addr`` (default: the peer)."""
        dest = addr or self.peer
        if dest is None or self.transport is None or self.transport.is_closing():
            return False
        packer = self._packer(sysid, compid)
        if self.signing is not None:
            self.signing.prepare(packer)
        frame = msg.pack(packer)
        if self.fault is not None:
            if self.fault.lose():
                self.counts["fault_dropped"] += 1
                return True
        if self.fault is not None and self.fault.latency_s > 0:
            transport = self.transport
            asyncio.get_running_loop().call_later(
                self.fault.latency_s,
                lambda: None if transport.is_closing() else transport.sendto(frame, dest),
            )
        else:
            try:
                self.transport.sendto(frame, dest)
            except OSError as exc:  # e.g. the network of a udpout peer is unreachable
                self.error_received(exc)
                return False
        self.counts["sent"] += 1
        if self.tlog is not None:
            self.tlog.write(frame)
        return True

    def stats(self) -> dict[str, int]:
        keys = ("received", "sent", "bad_frames", "unsigned", "bad_signature", "replayed",
                "handler_errors", "fault_dropped", "socket_errors")  # fmt: skip
        return {k: int(self.counts[k]) for k in keys}

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()
