"""A MAVLink 2 endpoint for asyncio on a UDP socket, a TCP connection or a serial port; and
.tlog files.

Links are written as MAVSDK and MAVProxy users write them (:class:`LinkUrl`):
``udpin://HOST:PORT``, ``udpout://HOST:PORT``, ``tcp://HOST:PORT`` (a client that reconnects when
the other end restarts, as ArduPilot SITL's TCP 5760 does), ``tcpin://HOST:PORT`` (a server) and
``serial:///dev/ttyACM0:57600`` (pyserial, read through the event loop, never blocking it).

Everything received is parsed with the generated dialect (robust parsing: a bad frame is counted
and skipped, the rest still parsed; one parser per byte stream). Outgoing frames are packed with
one sequence counter per (system, component) that the endpoint sends as, so that one link can
speak for several vehicles (the mock's GCS link).
"""

from __future__ import annotations

import asyncio
import contextlib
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


ACCEPTED_FORMS = (
    "udpin://HOST:PORT, udpout://HOST:PORT, tcp://HOST:PORT, tcpin://HOST:PORT or"
    " serial:///dev/DEVICE[:BAUD]"
)
DEFAULT_BAUD = 57600
#: tcp://: seconds between connection attempts while the other end is away.
RECONNECT_S = 1.0
#: Where a stream link's frames "come from" (a stream has no datagram address).
STREAM_PEER: Address = ("stream", 0)


@dataclass(frozen=True)
class LinkUrl:
    """Where a link goes.

    - ``udpin://HOST:PORT``: bind and listen; answer whoever speaks (``udp://`` is the same);
    - ``udpout://HOST:PORT``: bind any free port and send there;
    - ``tcp://HOST:PORT``: connect as a client, and reconnect when the server goes away;
    - ``tcpin://HOST:PORT``: listen for TCP clients; frames go to every one connected;
    - ``serial:///dev/ttyACM0:57600``: a serial port (USB or a UART), baud rate optional
      (default 57600).
    """

    mode: str
    host: str
    port: int = 0
    baud: int = 0

    @classmethod
    def parse(cls, text: str) -> LinkUrl:
        text = text.strip()
        serial = re.fullmatch(r"serial://(/[^:]+)(?::(\d+))?", text)
        if serial:
            baud = int(serial.group(2)) if serial.group(2) else DEFAULT_BAUD
            if baud < 50:
                raise LinkError(f"bad link address {text!r}: baud rate {baud} is too low")
            return cls("serial", serial.group(1), 0, baud)
        match = re.fullmatch(r"(udpin|udpout|udp|tcpin|tcp)://([^:/]*):(\d+)", text)
        if not match:
            raise LinkError(f"bad link address {text!r}: expected {ACCEPTED_FORMS}")
        mode, host, port = match.group(1), match.group(2), int(match.group(3))
        if not host:
            if mode in ("udpout", "tcp"):
                raise LinkError(f"bad link address {text!r}: {mode}:// needs a host")
            host = "0.0.0.0"
        if not 1 <= port <= 65535:
            raise LinkError(f"bad link address {text!r}: port must be in 1..65535")
        return cls("udpin" if mode == "udp" else mode, host, port)

    @property
    def stream(self) -> bool:
        """A byte stream (TCP, serial) rather than datagrams."""
        return self.mode in ("tcp", "tcpin", "serial")

    def __str__(self) -> str:
        if self.mode == "serial":
            return f"serial://{self.host}:{self.baud}"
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
    """One link speaking the uavtrack dialect of MAVLink 2: a UDP socket (the endpoint is its
    datagram protocol), or a byte stream (TCP, serial) held in :attr:`stream`."""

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
        self.parser = self.new_parser()
        self._packers: dict[tuple[int, int], Any] = {}
        self.transport: asyncio.DatagramTransport | None = None
        self.stream: _TcpLink | _SerialLink | None = None
        self.counts: Counter[str] = Counter()
        #: Where ``send`` goes without an address: the udpout peer, or the last one heard.
        self.peer: Address | None = None
        self.local: Address | None = None

    def new_parser(self) -> Any:
        parser = self.mav.MAVLink(None)
        parser.robust_parsing = True
        return parser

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
        if url.stream:
            ep = cls(name, on_message, tlog, signing)
            link: _TcpLink | _SerialLink = (
                _SerialLink(ep, url) if url.mode == "serial" else _TcpLink(ep, url)
            )
            await link.start()
            ep.stream, ep.peer = link, STREAM_PEER
            return ep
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
        self.deliver(data, addr, self.parser)

    def deliver(self, data: bytes, addr: Address, parser: Any) -> None:
        """Bytes received from ``addr``: parse, check the signature, hand each message on."""
        if self.fault is not None and self.fault.lose():
            self.counts["fault_dropped"] += 1
            return
        self.counts["bytes_in"] += len(data)
        if self.tlog is not None:
            self.tlog.write(data)
        try:
            msgs = parser.parse_buffer(data) or []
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
                            "%s: dropped a %s %s from %s:%d (system %d, component %d)%s; further"
                            " ones are only counted",
                            self.name, verdict.replace("_", " "), msg.get_type(), *addr,
                            msg.get_srcSystem(), msg.get_srcComponent(), _WHY[verdict],
                        )  # fmt: skip
                    continue
            elif not self.counts["signed_unchecked"] and _is_signed(msg):
                self.counts["signed_unchecked"] += 1
                log.warning(
                    "%s: system %d signs its frames but this link has no key: they are taken"
                    " unchecked, and a peer that checks drops what is sent here unsigned (give"
                    " the team's --signing-key)", self.name, msg.get_srcSystem(),
                )  # fmt: skip
            self.counts["received"] += 1
            try:
                self.on_message(msg, addr)
            except Exception:
                self.counts["handler_errors"] += 1
                log.exception("%s: error handling %s from %s", self.name, msg.get_type(), addr)

    def error_received(self, exc: Exception) -> None:
        self.counts["socket_errors"] += 1
        if self.counts["socket_errors"] == 1:
            log.warning("%s: %s (further link errors are only counted)", self.name, exc)

    # sending
    def _packer(self, sysid: int, compid: int) -> Any:
        key = (sysid, compid)
        packer = self._packers.get(key)
        if packer is None:
            packer = self._packers[key] = self.mav.MAVLink(None, sysid, compid)
        return packer

    def send(self, msg: Any, sysid: int, compid: int, addr: Address | None = None) -> bool:
        """Pack ``msg`` as (sysid, compid) and send it to ``addr`` (default: the peer; a stream
        link has one way out and ignores ``addr``)."""
        stream = self.stream
        dest = addr or self.peer
        if stream is not None:
            if not stream.is_open():
                return False
            write: Callable[[bytes], None] = stream.write
        else:
            transport = self.transport
            if dest is None or transport is None or transport.is_closing():
                return False

            def write(frame: bytes) -> None:
                if not transport.is_closing():
                    transport.sendto(frame, dest)

        packer = self._packer(sysid, compid)
        if self.signing is not None:
            self.signing.prepare(packer)
        frame = msg.pack(packer)
        if self.fault is not None:
            if self.fault.lose():
                self.counts["fault_dropped"] += 1
                return True
        if self.fault is not None and self.fault.latency_s > 0:
            asyncio.get_running_loop().call_later(self.fault.latency_s, write, frame)
        else:
            try:
                write(frame)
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

    @property
    def stream_open(self) -> bool | None:
        """Whether a byte stream (TCP connection, serial port) is up; None on UDP."""
        return None if self.stream is None else self.stream.is_open()

    def close(self) -> None:
        if self.stream is not None:
            self.stream.close()
        if self.transport is not None:
            self.transport.close()

    async def aclose(self, linger_s: float = 0.3) -> None:
        """Close after the last frames have reached the peer. A TCP socket closed with telemetry
        still unread in it is reset, and a reset makes the peer drop what it has not read yet
        (e.g. the STATUSTEXT said just before a stop): so end our side first (FIN after our data)
        and keep reading for ``linger_s`` before closing."""
        if isinstance(self.stream, _TcpLink) and self.stream.connections:
            self.stream.end_writing()
            await asyncio.sleep(linger_s)
        self.close()


_WHY = {
    "unsigned": " (the sender has no signing key?)",
    "bad_signature": " (signed with another key?)",
    "replayed": " (a replay, or the sender's clock went back)",
}


def _is_signed(msg: Any) -> bool:
    frame = bytes(msg.get_msgbuf())
    return len(frame) > 2 and frame[0] == 0xFD and bool(frame[2] & 0x01)


class _Connection(asyncio.Protocol):
    """One TCP connection of a :class:`_TcpLink`, with a parser of its own."""

    def __init__(self, link: _TcpLink) -> None:
        self.link = link
        self.parser = link.endpoint.new_parser()
        self.transport: asyncio.Transport | None = None
        self.addr: Address = STREAM_PEER

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport  # type: ignore[assignment]
        peer = transport.get_extra_info("peername")
        self.addr = (peer[0], peer[1]) if peer else STREAM_PEER
        self.link.connected(self)

    def data_received(self, data: bytes) -> None:
        self.link.endpoint.deliver(data, self.addr, self.parser)

    def connection_lost(self, exc: Exception | None) -> None:
        self.link.lost(self)


class _TcpLink:
    """``tcp://`` (a client that reconnects every :data:`RECONNECT_S` while the server is away,
    e.g. an autopilot that restarts) or ``tcpin://`` (a server; frames go to every client)."""

    def __init__(self, endpoint: Endpoint, url: LinkUrl) -> None:
        self.endpoint = endpoint
        self.url = url
        self.connections: set[_Connection] = set()
        self.server: asyncio.Server | None = None
        self.retry: asyncio.Task[None] | None = None
        self.closed = False
        self.ever_connected = False

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        name, url = self.endpoint.name, self.url
        if url.mode == "tcpin":
            try:
                self.server = await loop.create_server(
                    lambda: _Connection(self), url.host, url.port
                )
            except OSError as exc:
                raise LinkError(f"{name}: cannot open {url}: {exc.strerror or exc}") from exc
            sock = self.server.sockets[0].getsockname()
            self.endpoint.local = (sock[0], sock[1])
            return
        try:
            await loop.getaddrinfo(url.host, url.port, type=socket.SOCK_STREAM)
        except OSError as exc:
            raise LinkError(f"{name}: cannot resolve {url.host!r} ({url}): {exc}") from None
        if not await self._connect():
            log.warning("%s: %s is not answering yet; trying every %.0f s", name, url,
                        RECONNECT_S)  # fmt: skip
            self.retry = asyncio.ensure_future(self._reconnect())

    async def _connect(self) -> bool:
        try:
            await asyncio.get_running_loop().create_connection(
                lambda: _Connection(self), self.url.host, self.url.port
            )
        except OSError:
            return False
        return True

    async def _reconnect(self) -> None:
        while not self.closed and not self.connections:
            if await self._connect():
                return
            await asyncio.sleep(RECONNECT_S)

    def connected(self, conn: _Connection) -> None:
        self.connections.add(conn)
        if self.url.mode == "tcpin":
            log.info("%s: client %s:%d connected", self.endpoint.name, *conn.addr)
        else:
            again = " again" if self.ever_connected else ""
            log.info("%s: connected to %s%s", self.endpoint.name, self.url, again)
        self.ever_connected = True

    def lost(self, conn: _Connection) -> None:
        self.connections.discard(conn)
        if self.closed:
            return
        if self.url.mode == "tcpin":
            log.info("%s: client %s:%d went away", self.endpoint.name, *conn.addr)
            return
        log.warning("%s: connection to %s lost; reconnecting every %.0f s", self.endpoint.name,
                    self.url, RECONNECT_S)  # fmt: skip
        self.retry = asyncio.ensure_future(self._reconnect())

    def is_open(self) -> bool:
        return bool(self.connections)

    def end_writing(self) -> None:
        """Half-close every connection: the peer reads our last frames, then EOF. The link is
        closing from here on: nothing more is written, and no reconnection is tried."""
        self.closed = True
        for conn in list(self.connections):
            transport = conn.transport
            if transport is not None and not transport.is_closing() and transport.can_write_eof():
                transport.write_eof()

    def write(self, frame: bytes) -> None:
        if self.closed:
            return
        for conn in list(self.connections):
            if conn.transport is not None and not conn.transport.is_closing():
                conn.transport.write(frame)

    def close(self) -> None:
        self.closed = True
        if self.retry is not None:
            self.retry.cancel()
        if self.server is not None:
            self.server.close()
        for conn in list(self.connections):
            if conn.transport is not None:
                conn.transport.close()


class _SerialLink:
    """``serial://DEVICE:BAUD`` through pyserial: the port is non-blocking and read when the
    event loop sees it readable; a write that would block drops the frame (counted), as a
    radio link drops one. A port that fails (unplugged) is reopened every :data:`RECONNECT_S`."""

    def __init__(self, endpoint: Endpoint, url: LinkUrl) -> None:
        self.endpoint = endpoint
        self.url = url
        self.port: Any = None
        self.parser = endpoint.new_parser()
        self.retry: asyncio.Task[None] | None = None
        self.closed = False

    def _open(self) -> None:
        import serial  # pyserial

        self.port = serial.Serial(self.url.host, self.url.baud, timeout=0, write_timeout=0)
        asyncio.get_running_loop().add_reader(self.port.fileno(), self._readable)

    async def start(self) -> None:
        import serial

        try:
            self._open()
        except (serial.SerialException, OSError, ValueError) as exc:
            raise LinkError(f"{self.endpoint.name}: cannot open {self.url}: {exc}") from None

    def _readable(self) -> None:
        import serial

        try:
            data = self.port.read(max(1, self.port.in_waiting))
        except (serial.SerialException, OSError) as exc:
            self._failed(exc)
            return
        if data:
            self.endpoint.deliver(data, STREAM_PEER, self.parser)

    def _failed(self, exc: Exception) -> None:
        self.endpoint.error_received(exc)
        self._drop_port()
        if not self.closed and self.retry is None:
            log.warning("%s: %s failed (%s); reopening every %.0f s", self.endpoint.name,
                        self.url, exc, RECONNECT_S)  # fmt: skip
            self.retry = asyncio.ensure_future(self._reopen())

    def _drop_port(self) -> None:
        if self.port is not None:
            with contextlib.suppress(Exception):
                asyncio.get_running_loop().remove_reader(self.port.fileno())
            with contextlib.suppress(Exception):
                self.port.close()
            self.port = None

    async def _reopen(self) -> None:
        while not self.closed:
            await asyncio.sleep(RECONNECT_S)
            try:
                self._open()
            except Exception:
                continue
            log.info("%s: %s open again", self.endpoint.name, self.url)
            self.retry = None
            return

    def is_open(self) -> bool:
        return self.port is not None

    def write(self, frame: bytes) -> None:
        import serial

        try:
            self.port.write(frame)
        except serial.SerialTimeoutException:
            self.endpoint.counts["socket_errors"] += 1  # the port's buffer is full: dropped
        except (serial.SerialException, OSError) as exc:
            self._failed(exc)

    def close(self) -> None:
        self.closed = True
        if self.retry is not None:
            self.retry.cancel()
        self._drop_port()
