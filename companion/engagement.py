"""May the companion command its vehicle now? The pilot always wins.

The companion commands only a vehicle that is armed, in the air and in the companion's own mode
(PX4 OFFBOARD, ArduPilot GUIDED). Whether it is in the air comes from EXTENDED_SYS_STATE's
landed_state where the vehicle sends it, else from GLOBAL_POSITION_INT's height above home. The
moment any of the three stops holding (the pilot switched modes on the RC or in the GCS, a
failsafe did, the vehicle landed or was disarmed), the companion stops commanding; it does not
switch back by itself unless told to (``--auto-engage``).

Pure: no sockets, no clock. The companion app feeds it what its vehicle last said.
"""

from __future__ import annotations

from dataclasses import dataclass

from uavtrack.link import ids
from uavtrack.link.ids import Flavour

#: Without EXTENDED_SYS_STATE a vehicle counts as in the air above this share of the flight
#: altitude.
AIRBORNE_SHARE_OF_FLIGHT_ALT = 0.5


@dataclass(frozen=True)
class VehicleReport:
    """What the vehicle last said of itself (None: not heard yet)."""

    armed: bool | None = None
    custom_mode: int | None = None
    landed_state: int | None = None
    relative_alt_m: float | None = None


@dataclass(frozen=True)
class Engagement:
    """``engaged``: the companion may command. ``reason``: why not (empty when engaged)."""

    engaged: bool
    reason: str = ""

    def __str__(self) -> str:
        return "engaged" if self.engaged else f"not engaged: {self.reason}"


def airborne(report: VehicleReport, flight_alt_m: float) -> bool | None:
    """In the air (landed_state IN_AIR, or without one, above half the flight altitude);
    None when the vehicle has said neither."""
    if report.landed_state not in (None, ids.MAV_LANDED_STATE_UNDEFINED):
        return report.landed_state == ids.MAV_LANDED_STATE_IN_AIR
    if report.relative_alt_m is None:
        return None
    return report.relative_alt_m > AIRBORNE_SHARE_OF_FLIGHT_ALT * flight_alt_m


def engagement(report: VehicleReport, flavour: Flavour, flight_alt_m: float) -> Engagement:
    """Whether the companion may command the vehicle, and if not, the first reason why."""
    if report.armed is None or report.custom_mode is None:
        return Engagement(False, "no HEARTBEAT from the vehicle yet")
    if not report.armed:
        return Engagement(False, "disarmed")
    flying = airborne(report, flight_alt_m)
    if flying is None:
        return Engagement(False, "no landed state or altitude from the vehicle yet")
    if not flying:
        landed = {
            ids.MAV_LANDED_STATE_ON_GROUND: "on the ground",
            ids.MAV_LANDED_STATE_TAKEOFF: "taking off",
        }.get(report.landed_state or 0, f"below {AIRBORNE_SHARE_OF_FLIGHT_ALT * flight_alt_m:g} m")
        return Engagement(False, landed)
    mode = flavour.mode_name(report.custom_mode)
    if mode != flavour.autonomous:
        return Engagement(False, f"in {mode.upper()} (it flies in {flavour.autonomous.upper()})")
    return Engagement(True)
