"""Why a vehicle is not heard: what a link saw while its vehicle was silent, turned into the
likeliest cause a field engineer can act on (pure: counts in, one sentence out).

A companion that stops hearing its autopilot (or never heard it) cannot tell a dead vehicle from
a wrong cable, so it looks at what did arrive on the link in the same time:

- a byte stream that is down: the TCP connection closed, the serial port gone;
- frames dropped by MAVLink 2 signing: the vehicle signs with another key, or not at all;
- bytes that never parse as a frame: on a serial port most often the wrong baud rate;
- frames from other vehicles' autopilots only: the wrong ``--sysid``; from other components of
  the vehicle's own system only: its autopilot is silent; from other senders only (a GCS behind
  the same router): the vehicle is not on this link;
- errors from the socket (e.g. ICMP "port unreachable" on ``udpout://``): nothing listens there;
- nothing at all: the vehicle (or mavlink-router) is not sending to this address.

The first of these that fits is the answer, in that order: each later cause would also be seen
under an earlier one (a closed port receives nothing; frames dropped by signing are not heard).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from uavtrack.link.endpoint import RECONNECT_S, LinkUrl

#: The endpoint's counters that grow while a link receives (see ``Endpoint.deliver``).
COUNTED = ("bytes_in", "received", "bad_frames", "unsigned", "bad_signature", "replayed",
           "socket_errors")  # fmt: skip


@dataclass(frozen=True)
class SilentWindow:
    """What one link saw over a stretch of time in which its vehicle was not heard.

    ``counts`` are the growth of the endpoint's counters (:data:`COUNTED`) over the window;
    ``others`` the (system, component) pairs heard instead of the vehicle's autopilot;
    ``stream_open`` whether a byte stream (TCP, serial) is up now (None for UDP)."""

    counts: Mapping[str, int]
    others: frozenset[tuple[int, int]] = frozenset()
    stream_open: bool | None = None


def counts_since(now: Mapping[str, int], then: Mapping[str, int]) -> dict[str, int]:
    """The growth of each counted value between two readings of an endpoint's counters."""
    return {k: int(now.get(k, 0)) - int(then.get(k, 0)) for k in COUNTED}


def why_silent(url: LinkUrl, sysid: int, autopilot_compid: int, window: SilentWindow) -> str:
    """The likeliest reason vehicle ``sysid`` was not heard on ``url`` during ``window``."""
    c = window.counts
    if window.stream_open is False:
        if url.mode == "serial":
            return (f"the serial port {url.host} is closed (unplugged?); reopening it every"
                    f" {RECONNECT_S:.0f} s")  # fmt: skip
        if url.mode == "tcpin":
            return f"no TCP client is connected to {url}: the vehicle side must connect here"
        return (f"the TCP connection to {url} is down (nothing listens there, or the autopilot"
                f" restarted); reconnecting every {RECONNECT_S:.0f} s")  # fmt: skip
    signing = {k: c.get(k, 0) for k in ("unsigned", "bad_signature", "replayed") if c.get(k, 0)}
    if signing:
        kinds = ", ".join(f"{n} {k.replace('_', ' ')}" for k, n in signing.items())
        return (f"frames arrive but signing drops them ({kinds}): the vehicle must sign with"
                " the team's key (--signing-key), or the link must run without one")
    if c.get("bad_frames", 0) and not c.get("received", 0):
        hint = (f"wrong baud rate? this port runs at {url.baud}"
                if url.mode == "serial" else "not MAVLink, or another dialect?")  # fmt: skip
        return (f"{c.get('bytes_in', 0)} bytes arrived but no MAVLink frame could be read from"
                f" them ({hint})")  # fmt: skip
    own = sorted(o for o in window.others if o[0] == sysid)
    autopilots = sorted(o for o in window.others if o[0] != sysid and o[1] == autopilot_compid)
    rest = sorted(window.others - set(own) - set(autopilots))

    def named(senders: list[tuple[int, int]]) -> str:
        return ", ".join(f"system {s} component {k}" for s, k in senders)

    if own:
        return (f"frames arrive from {named(own)}, but none from system {sysid}'s autopilot"
                f" (component {autopilot_compid})")  # fmt: skip
    if autopilots:
        return (f"frames arrive only from {named(autopilots)}: is --sysid {sysid} right (the"
                " vehicle's SYSID_THISMAV / MAV_SYS_ID)?")  # fmt: skip
    if rest:
        return (f"only other senders' frames arrive ({named(rest)}, e.g. a GCS behind the same"
                f" router), none from vehicle {sysid}: is it connected to this link?")  # fmt: skip
    if c.get("socket_errors", 0):
        return (f"the link reports errors ({c['socket_errors']}, e.g. port unreachable):"
                f" nothing listens at {url}")  # fmt: skip
    if url.mode == "udpout":
        return f"nothing comes back from {url}: is the vehicle listening on that address?"
    if url.mode == "serial":
        return (f"no bytes at all on {url.host}: check the cable (TX and RX crossed) and that the"
                " autopilot's port speaks MAVLink (ArduPilot SERIALn_PROTOCOL 2, PX4"
                " MAV_n_CONFIG)")  # fmt: skip
    if url.mode == "tcp":
        return f"connected to {url}, but nothing arrives: the vehicle stopped sending"
    return (f"nothing at all arrives on {url}: is the vehicle (or mavlink-router) sending to"
            " this address and port?")  # fmt: skip
