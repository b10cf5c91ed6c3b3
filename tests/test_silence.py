"""Why a vehicle is not heard (uavtrack/link/silence.py): each cause a field engineer meets,
from what the link counted meanwhile, and the order in which causes hide one another."""

from __future__ import annotations

import pytest

from uavtrack.link.endpoint import LinkUrl
from uavtrack.link.silence import COUNTED, SilentWindow, counts_since, why_silent

UDPIN = LinkUrl.parse("udpin://0.0.0.0:14541")
SERIAL = LinkUrl.parse("serial:///dev/ttyAMA0:921600")
TCP = LinkUrl.parse("tcp://127.0.0.1:5762")


def _why(url: LinkUrl, stream_open: bool | None = None, others=(), **counts: int) -> str:
    return why_silent(url, 2, 1, SilentWindow(counts, frozenset(others), stream_open))


def test_counts_since_is_the_growth_of_every_counted_value():
    then = {"received": 10, "bytes_in": 500, "bad_frames": 1, "sent": 99}
    now = {"received": 12, "bytes_in": 900, "bad_frames": 1, "unsigned": 3, "sent": 150}
    grown = counts_since(now, then)
    assert grown == {"bytes_in": 400, "received": 2, "bad_frames": 0, "unsigned": 3,
                     "bad_signature": 0, "replayed": 0, "socket_errors": 0}  # fmt: skip
    assert set(grown) == set(COUNTED)  # "sent" is not a sign of the vehicle


def test_a_closed_stream_comes_first_and_names_the_port_or_connection():
    # Even with old garbage counted, a port that is gone is the reason.
    assert "serial port /dev/ttyAMA0 is closed" in _why(SERIAL, False, bad_frames=5)
    assert "TCP connection to tcp://127.0.0.1:5762 is down" in _why(TCP, False)
    assert "no TCP client is connected" in _why(LinkUrl.parse("tcpin://0.0.0.0:5760"), False)


def test_frames_dropped_by_signing_are_named_by_kind_before_garbage_or_others():
    why = _why(UDPIN, None, [(2, 1)], received=0, unsigned=4, bad_signature=1, bad_frames=2)
    assert "signing drops them (4 unsigned, 1 bad signature)" in why
    assert "--signing-key" in why


def test_bytes_that_never_parse_on_serial_suggest_the_baud_rate():
    why = _why(SERIAL, True, bytes_in=1234, bad_frames=17)
    assert why.startswith("1234 bytes arrived but no MAVLink frame")
    assert "wrong baud rate? this port runs at 921600" in why
    assert "baud" not in _why(UDPIN, bytes_in=80, bad_frames=1)


def test_garbage_among_good_frames_is_not_blamed():
    # Frames parsed (from others): the sender list is the answer, not the odd bad frame.
    why = _why(UDPIN, None, [(1, 1)], received=40, bad_frames=3)
    assert "frames arrive only from system 1 component 1" in why
    assert "--sysid 2" in why and "SYSID_THISMAV" in why


def test_other_components_of_the_right_system_are_told_apart_from_other_systems():
    why = _why(UDPIN, None, [(2, 154), (2, 191)], received=5)
    assert "frames arrive from system 2 component 154, system 2 component 191" in why
    assert "none from system 2's autopilot (component 1)" in why
    assert "--sysid" not in why


def test_socket_errors_mean_nothing_listens_there():
    url = LinkUrl.parse("udpout://127.0.0.1:14550")
    assert "errors (2, e.g. port unreachable): nothing listens at udpout://127.0.0.1:14550" in (
        _why(url, socket_errors=2)
    )


@pytest.mark.parametrize(
    ("url", "stream_open", "expected"),
    [
        (UDPIN, None, "nothing at all arrives on udpin://0.0.0.0:14541"),
        (LinkUrl.parse("udpout://10.0.0.5:14540"), None, "nothing comes back from udpout://"),
        (SERIAL, True, "no bytes at all on /dev/ttyAMA0: check the cable"),
        (TCP, True, "connected to tcp://127.0.0.1:5762, but nothing arrives"),
    ],
)
def test_nothing_at_all_is_said_the_way_each_link_kind_fails(url, stream_open, expected):
    assert expected in _why(url, stream_open)


def test_a_gcs_heard_through_a_router_is_not_taken_for_the_wrong_vehicle():
    why = _why(UDPIN, None, [(255, 190)], received=12)
    assert why.startswith("only other senders' frames arrive (system 255 component 190")
    assert "none from vehicle 2" in why and "--sysid" not in why
    # Another vehicle's autopilot beside the GCS: that is the likelier mistake.
    assert "is --sysid 2 right" in _why(UDPIN, None, [(255, 190), (3, 1)], received=12)
