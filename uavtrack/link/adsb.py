"""Fused targets as ADSB_VEHICLE: the standard traffic message that QGroundControl and MAVProxy
draw on their maps, so the operator sees the targets in the GCS already in use.

One message per target: callsign = the target's id, position through the team's datum
(planner's arena frame, east-north-up; the target on the ground at the datum's altitude), course
over ground and speed from the fused velocity, ``tslc`` = seconds since the fused sample. The
ICAO address is synthetic (``ICAO_BASE`` + the target's index): these are not aircraft.

>>> from uavtrack.link.adsb import course_cdeg
>>> course_cdeg(1.0, 0.0), course_cdeg(0.0, 1.0), course_cdeg(-1.0, -1.0)
(9000, 0, 22500)
"""

from __future__ import annotations

import math
from typing import Any

from pymavlink.dialects.v20 import common as dialect

from uavtrack.link.datum import Datum

#: Synthetic 24-bit ICAO addresses for targets: a block no real transponder is assigned.
ICAO_BASE = 0xF00000
#: What a target's message fills in: position, altitude, course, speed, callsign.
TARGET_FLAGS = (
    dialect.ADSB_FLAGS_VALID_COORDS
    | dialect.ADSB_FLAGS_VALID_ALTITUDE
    | dialect.ADSB_FLAGS_VALID_HEADING
    | dialect.ADSB_FLAGS_VALID_VELOCITY
    | dialect.ADSB_FLAGS_VALID_CALLSIGN
)


def course_cdeg(vx_mps: float, vy_mps: float) -> int:
    """Course over ground in centidegrees, clockwise from north, in [0, 36000), of a velocity
    (east, north) in m/s; 0 when standing still."""
    if math.hypot(vx_mps, vy_mps) < 1e-9:
        return 0
    return int(round(math.degrees(math.atan2(vx_mps, vy_mps)) * 100.0)) % 36000


def target_adsb(
    mav: Any,
    index: int,
    target_id: str,
    state: tuple[float, float, float, float],
    datum: Datum,
    age_s: float,
) -> Any:
    """The ADSB_VEHICLE message of fused target ``index`` (state x, y, vx, vy in the arena
    frame), ``age_s`` seconds after its last fused sample."""
    x, y, vx, vy = (float(v) for v in state)
    lat, lon, alt = datum.to_geodetic(x, y, 0.0)
    speed_cms = min(int(round(math.hypot(vx, vy) * 100.0)), 0xFFFF)
    callsign = target_id.encode("ascii", "replace")[:8]
    return mav.MAVLink_adsb_vehicle_message(
        ICAO_BASE + index,
        int(round(lat * 1e7)),
        int(round(lon * 1e7)),
        dialect.ADSB_ALTITUDE_TYPE_GEOMETRIC,
        int(round(alt * 1000.0)),
        course_cdeg(vx, vy),
        speed_cms,
        0,
        callsign,
        dialect.ADSB_EMITTER_TYPE_SERVICE_SURFACE,  # a vehicle on the ground
        min(max(int(age_s), 0), 255),
        TARGET_FLAGS,
        0,
    )
