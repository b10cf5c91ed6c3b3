"""Links as field engineers write them (uavtrack/link/endpoint.py): the URL forms, TCP both ways
with a client that reconnects when the server restarts, and a serial port, here one end of a
pseudo-terminal pair made by the test (no hardware). Loopback only, free ports, bounded waits."""

from __future__ import annotations

import asyncio
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavtrack.link import ids
from uavtrack.link.dialect import load
from uavtrack.link.endpoint import DEFAULT_BAUD, Endpoint, LinkError, LinkUrl

MAV = load()
ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("udpin://0.0.0.0:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udp://:14540", LinkUrl("udpin", "0.0.0.0", 14540)),
        ("udpout://10.0.0.2:14550", LinkUrl("udpout", "10.0.0.2", 14550)),
        ("tcp://127.0.0.1:5760", LinkUrl("tcp", "127.0.0.1", 5760)),
        ("tcpin://0.0.0.0:5760", LinkUrl("tcpin", "0.0.0.0", 5760)),
        ("tcpin://:5762", LinkUrl("tcpin", "0.0.0.0", 5762)),
        ("serial:///dev/ttyACM0:921600", LinkUrl("serial", "/dev/ttyACM0", 0, 921600)),
        ("serial:///dev/serial/by-id/usb-Holybro_Pixhawk6C-if00",
         LinkUrl("serial", "/dev/serial/by-id/usb-Holybro_Pixhawk6C-if00", 0, DEFAULT_BAUD)),
    ],
)  # fmt: skip
def test_link_urls(text, expected):
    url = LinkUrl.parse(text)
    assert url == expected
    assert LinkUrl.parse(str(url)) == url  # printed as it is read
    assert url.stream == (url.mode in ("tcp", "tcpin", "serial"))
    assert DEFAULT_BAUD == 57600


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("tcp://1.2.3.4", "expected udpin://HOST:PORT, udpout://HOST:PORT, tcp://HOST:PORT,"
                          " tcpin://HOST:PORT or serial:///dev/DEVICE[:BAUD]"),
        ("serial:/dev/ttyUSB0", "expected udpin://"),
        ("http://127.0.0.1:80", "expected udpin://"),
        ("tcp://:5760", "tcp:// needs a host"),
        ("udpout://:14550", "udpout:// needs a host"),
        ("tcpin://0.0.0.0:70000", "port must be in 1..65535"),
        ("serial:///dev/ttyS0:9", "baud rate 9 is too low"),
    ],
)  # fmt: skip
def test_bad_link_urls_name_the_accepted_forms(text, message):
    with pytest.raises(LinkError, match="bad link address") as err:
        LinkUrl.parse(text)
    assert message in str(err.value)


def _heartbeat(mav_type: int = ids.MAV_TYPE_GCS) -> object:
    return MAV.MAVLink_heartbeat_message(mav_type, 8, 0, 0, 4, 3)


async def _until(what, timeout_s: float, why: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not what():
        assert time.monotonic() < deadline, f"gave up waiting: {why}"
        await asyncio.sleep(0.02)


def _free_tcp_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_tcp_both_ways_and_the_client_reconnects_when_the_server_restarts():
    async def go() -> None:
        at_server: list[tuple[int, int, str]] = []
        at_client: list[tuple[int, str]] = []

        def server_got(msg, addr):
            at_server.append((msg.get_srcSystem(), msg.get_srcComponent(), msg.get_type()))

        def client_got(msg, addr):
            at_client.append((msg.get_srcSystem(), msg.get_type()))

        port = _free_tcp_port()
        # The client starts first: the "autopilot" is not up yet, and it keeps trying.
        client = await Endpoint.open("companion", LinkUrl.parse(f"tcp://127.0.0.1:{port}"),
                                     client_got)  # fmt: skip
        assert not client.send(_heartbeat(), 7, 191)  # nowhere to send yet
        server = await Endpoint.open("vehicle", LinkUrl.parse(f"tcpin://127.0.0.1:{port}"),
                                     server_got)  # fmt: skip
        await _until(lambda: client.send(_heartbeat(), 7, 191), 5.0, "the client connects")
        await _until(lambda: at_server, 5.0, "the server hears the client")
        assert at_server[0] == (7, 191, "HEARTBEAT")
        assert server.send(_heartbeat(ids.MAV_TYPE_QUADROTOR), 1, 1)
        await _until(lambda: at_client, 5.0, "the client hears the server")
        assert at_client[0] == (1, "HEARTBEAT")
        # The autopilot restarts: the server goes away and comes back on the same port.
        server.close()
        await _until(lambda: not client.stream.is_open(), 5.0, "the client sees it go")
        assert not client.send(_heartbeat(), 7, 191)
        at_server.clear()
        server = await Endpoint.open("vehicle", LinkUrl.parse(f"tcpin://127.0.0.1:{port}"),
                                     server_got)  # fmt: skip
        await _until(lambda: client.send(_heartbeat(), 7, 191), 5.0, "the client reconnects")
        await _until(lambda: at_server, 5.0, "the server hears the client again")
        assert at_server[0] == (7, 191, "HEARTBEAT")
        # A byte stream cut mid-frame is parsed on as the rest arrives.
        frame = _heartbeat().pack(MAV.MAVLink(None, 9, 191))
        conn = next(iter(server.stream.connections))
        conn.data_received(frame[:5])
        assert len(at_server) == 1
        conn.data_received(frame[5:])
        assert at_server[-1] == (9, 191, "HEARTBEAT")
        client.close()
        server.close()

    asyncio.run(asyncio.wait_for(go(), 30))


def test_tcp_errors_say_which_link_and_why():
    async def go() -> None:
        port = _free_tcp_port()
        holder = await Endpoint.open("first", LinkUrl.parse(f"tcpin://127.0.0.1:{port}"), print)
        assert holder.local == ("127.0.0.1", port)
        with pytest.raises(LinkError, match=rf"second: cannot open tcpin://127.0.0.1:{port}"):
            await Endpoint.open("second", LinkUrl.parse(f"tcpin://127.0.0.1:{port}"), print)
        with pytest.raises(LinkError, match="cannot resolve 'no.such.host.invalid'"):
            await Endpoint.open("v", LinkUrl.parse("tcp://no.such.host.invalid:5760"), print)
        holder.close()

    asyncio.run(asyncio.wait_for(go(), 30))


def test_serial_port_through_a_pseudo_terminal():
    master, slave = os.openpty()
    path = os.ttyname(slave)

    async def go() -> None:
        got: list[tuple[int, str]] = []
        ep = await Endpoint.open("vehicle 1", LinkUrl.parse(f"serial://{path}:115200"),
                                 lambda msg, addr: got.append((msg.get_srcSystem(),
                                                               msg.get_type())))  # fmt: skip
        assert ep.stream is not None and ep.stream.port.baudrate == 115200
        # The autopilot's side writes two frames in one go, and a third in two pieces.
        packer = MAV.MAVLink(None, 1, 1)
        frames = [_heartbeat(ids.MAV_TYPE_QUADROTOR).pack(packer) for _ in range(3)]
        os.write(master, frames[0] + frames[1] + frames[2][:4])
        await _until(lambda: len(got) == 2, 5.0, "two frames over serial")
        os.write(master, frames[2][4:])
        await _until(lambda: len(got) == 3, 5.0, "the split frame")
        assert got == [(1, "HEARTBEAT")] * 3
        # And the companion's frames come out on the autopilot's side.
        assert ep.send(MAV.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
                       1, 191)  # fmt: skip
        parser = MAV.MAVLink(None)
        seen: list[object] = []
        deadline = time.monotonic() + 5.0
        os.set_blocking(master, False)
        while not seen and time.monotonic() < deadline:
            try:
                seen += parser.parse_buffer(os.read(master, 1024)) or []
            except BlockingIOError:
                await asyncio.sleep(0.02)
        assert [(m.get_type(), m.command, m.get_srcComponent()) for m in seen] == [
            ("COMMAND_LONG", 400, 191)
        ]
        assert ep.stats()["received"] == 3 and ep.stats()["sent"] == 1
        ep.close()
        assert not ep.stream.is_open()

    try:
        asyncio.run(asyncio.wait_for(go(), 30))
    finally:
        os.close(master)
        os.close(slave)


def test_a_missing_serial_device_is_refused_in_one_line(refused_in_one_line):
    with pytest.raises(LinkError, match="cannot open serial:///dev/no-such-tty:57600"):
        asyncio.run(Endpoint.open("vehicle 1", LinkUrl.parse("serial:///dev/no-such-tty"), print))
    out = subprocess.run(
        [sys.executable, "-m", "companion.cli", "--sysid", "1", "--connect",
         "serial:///dev/no-such-tty:57600"],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )  # fmt: skip
    refused_in_one_line(out.stderr, "cannot open serial:///dev/no-such-tty:57600", out.returncode)


def test_signing_mismatches_are_named_on_the_side_that_can_tell(caplog):
    """A link without a key that hears signed frames says so once; a keyed link that drops a
    frame says why it may have been (no key at the sender, another key)."""
    from uavtrack.link.signing import Signing

    key, other = bytes(range(32)), bytes(range(1, 33))
    signed = MAV.MAVLink(None, 1, 1)
    signed.signing.secret_key = other
    signed.signing.link_id = 0
    signed.signing.timestamp = 1
    signed.signing.sign_outgoing = True
    frame = _heartbeat().pack(signed)
    unsigned = _heartbeat().pack(MAV.MAVLink(None, 1, 1))
    got: list[str] = []
    plain = Endpoint("plain", lambda m, a: got.append(m.get_type()))
    with caplog.at_level("WARNING"):
        plain.deliver(frame + frame, ("127.0.0.1", 1), plain.parser)
    assert got == ["HEARTBEAT", "HEARTBEAT"]  # taken unchecked
    said = [r.getMessage() for r in caplog.records]
    assert len(said) == 1 and "system 1 signs its frames but this link has no key" in said[0]
    caplog.clear()
    keyed = Endpoint("keyed", lambda m, a: got.append("keyed"), signing=Signing(key, 0))
    with caplog.at_level("WARNING"):
        keyed.deliver(frame, ("127.0.0.1", 1), keyed.parser)
        keyed.deliver(unsigned, ("127.0.0.1", 1), keyed.parser)
    assert "keyed" not in got
    said = " | ".join(r.getMessage() for r in caplog.records)
    assert "dropped a bad signature HEARTBEAT" in said and "(signed with another key?)" in said
    assert "dropped a unsigned HEARTBEAT" in said and "(the sender has no signing key?)" in said
    assert keyed.stats()["bad_signature"] == 1 and keyed.stats()["unsigned"] == 1
