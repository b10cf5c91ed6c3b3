"""System and component ids, mode numbers and command results the stack uses, and each kind of
vehicle's way of being flown (:class:`Flavour`).

Mode numbers are the real autopilots' (checked against PX4's px4_custom_mode.h and ArduPlane's
and ArduCopter's mode enums): PX4 custom_mode = main << 16 | sub << 24; ArduPilot custom_mode is
the mode number, which differs between Plane and Copter (GUIDED is 15 on a plane, 4 on a copter).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: The companion computer's component id (MAV_COMP_ID_ONBOARD_COMPUTER).
COMPANION_COMPID = 191
#: The autopilot's component id.
AUTOPILOT_COMPID = 1
#: The ground-station service (a GCS, MAV_COMP_ID_MISSIONPLANNER).
GROUNDSTATION_SYSID = 245
GROUNDSTATION_COMPID = 190
#: The world simulation's sensor feed (the ground stations' sensors, in sitl-mock).
WORLD_SYSID = 250
WORLD_COMPID = 1
#: UAVTRACK_DECISION's state field: a companion's tracking state by number (uavtrack.xml).
DECISION_STATES = ("passive", "green", "red", "yellow", "search", "no-track")

PX4_MAIN_AUTO = 4
PX4_MAIN_OFFBOARD = 6
PX4_SUB_AUTO_LOITER = 3
PX4_HOLD = PX4_MAIN_AUTO << 16 | PX4_SUB_AUTO_LOITER << 24  # 50593792
PX4_OFFBOARD = PX4_MAIN_OFFBOARD << 16  # 393216

ARDUPLANE_MANUAL = 0
ARDUPLANE_LOITER = 12
ARDUPLANE_GUIDED = 15
ARDUCOPTER_GUIDED = 4
ARDUCOPTER_LOITER = 5


def _px4(main: int, sub: int = 0) -> int:
    return main << 16 | sub << 24


#: custom_mode numbers per (autopilot, airframe): PX4's px4_custom_mode.h (the same on every
#: airframe), ArduPlane's and ArduCopter's mode enums.
MODES: dict[tuple[str, str], dict[str, int]] = {
    ("px4", "plane"): {
        "manual": _px4(1), "altctl": _px4(2), "posctl": _px4(3), "takeoff": _px4(4, 2),
        "hold": PX4_HOLD, "mission": _px4(4, 4), "rtl": _px4(4, 5), "land": _px4(4, 6),
        "acro": _px4(5), "offboard": PX4_OFFBOARD, "stabilized": _px4(7),
    },
    ("ardupilot", "plane"): {
        "manual": 0, "circle": 1, "stabilize": 2, "fbwa": 5, "fbwb": 6, "cruise": 7,
        "auto": 10, "rtl": 11, "loiter": ARDUPLANE_LOITER, "takeoff": 13,
        "guided": ARDUPLANE_GUIDED,
    },
    ("ardupilot", "copter"): {
        "stabilize": 0, "acro": 1, "alt_hold": 2, "auto": 3, "guided": ARDUCOPTER_GUIDED,
        "loiter": ARDUCOPTER_LOITER, "rtl": 6, "circle": 7, "land": 9, "brake": 17,
    },
}  # fmt: skip
MODES[("px4", "copter")] = MODES[("px4", "plane")]
AUTONOMOUS_MODE = {"px4": "offboard", "ardupilot": "guided"}
HOLD_MODE = {"px4": "hold", "ardupilot": "loiter"}
AIRFRAMES = ("plane", "copter")
#: HEARTBEAT.type values of a multicopter or helicopter (MAV_TYPE: quad, coax, heli, hexa,
#: octo, tri, dodeca, deca).
COPTER_TYPES = frozenset({2, 3, 4, 13, 14, 15, 29, 30})
MAV_TYPE_QUADROTOR = 2


@dataclass(frozen=True)
class Flavour:
    """What kind of autopilot a vehicle is, and what that means on the wire: its mode numbers,
    the mode the companion flies in (PX4 OFFBOARD, ArduPilot GUIDED: 15 on a plane, 4 on a
    copter), the mode it hands the vehicle back in (PX4 AUTO.LOITER, ArduPilot LOITER) and how a
    heading is commanded (ArduPlane: MAV_CMD_GUIDED_CHANGE_HEADING; PX4 and ArduCopter:
    SET_POSITION_TARGET_LOCAL_NED velocity + yaw)."""

    autopilot: str = "px4"
    airframe: str = "plane"

    @classmethod
    def from_heartbeat(cls, heartbeat: Any, fallback: Flavour) -> Flavour | None:
        """The vehicle's flavour from its HEARTBEAT; None if its autopilot is neither PX4 nor
        ArduPilot (then ``fallback`` is what the caller assumes)."""
        autopilot = {12: "px4", 3: "ardupilot"}.get(int(heartbeat.autopilot))
        if autopilot is None:
            return None
        airframe = "copter" if int(heartbeat.type) in COPTER_TYPES else "plane"
        return cls(autopilot, airframe)

    @property
    def modes(self) -> dict[str, int]:
        return MODES[(self.autopilot, self.airframe)]

    @property
    def autonomous(self) -> str:
        return AUTONOMOUS_MODE[self.autopilot]

    @property
    def hold(self) -> str:
        return HOLD_MODE[self.autopilot]

    @property
    def heading_by_command(self) -> bool:
        """True where headings go as MAV_CMD_GUIDED_CHANGE_HEADING (ArduPlane)."""
        return self.autopilot == "ardupilot" and self.airframe == "plane"

    @property
    def mav_type(self) -> int:
        return MAV_TYPE_QUADROTOR if self.airframe == "copter" else MAV_TYPE_FIXED_WING

    def mode_name(self, custom_mode: int) -> str:
        """The mode's name, e.g. ``loiter``; ``mode N`` for a number this table lacks."""
        names = {v: k for k, v in self.modes.items()}
        return names.get(int(custom_mode), f"mode {int(custom_mode)}")

    def set_mode_params(self, name: str) -> tuple[float, float, float]:
        """MAV_CMD_DO_SET_MODE param1-3 for mode ``name``: PX4 splits custom_mode into main and
        sub mode; ArduPilot takes the mode number."""
        custom = self.modes[name]
        flag = float(MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
        if self.autopilot == "px4":
            return flag, float(custom >> 16 & 0xFF), float(custom >> 24 & 0xFF)
        return flag, float(custom), 0.0

    def __str__(self) -> str:
        names = {"px4": "PX4", "ardupilot": "ArduPilot"}
        return f"{names[self.autopilot]} {self.airframe}"


MAV_AUTOPILOT = {"px4": 12, "ardupilot": 3}
MAV_TYPE_FIXED_WING = 1
MAV_TYPE_GCS = 6
MAV_TYPE_ONBOARD_CONTROLLER = 18
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
MAV_MODE_FLAG_GUIDED_ENABLED = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
MAV_STATE_STANDBY = 3
MAV_STATE_ACTIVE = 4
MAV_STATE_CRITICAL = 5

MAV_LANDED_STATE_UNDEFINED = 0
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
MAV_LANDED_STATE_TAKEOFF = 3
MAV_LANDED_STATE_LANDING = 4

MAV_SEVERITY_WARNING = 4
MAV_SEVERITY_NOTICE = 5
MAV_SEVERITY_INFO = 6

MAV_RESULT_ACCEPTED = 0
MAV_RESULT_TEMPORARILY_REJECTED = 1
MAV_RESULT_DENIED = 2
MAV_RESULT_UNSUPPORTED = 3
MAV_RESULT_FAILED = 4
_RESULT_NAMES = ("ACCEPTED", "TEMPORARILY_REJECTED", "DENIED", "UNSUPPORTED", "FAILED",
                 "IN_PROGRESS", "CANCELLED")  # fmt: skip


def result_name(result: int) -> str:
    """A COMMAND_ACK result as MAVLink names it (MAV_RESULT), with its number."""
    name = _RESULT_NAMES[result] if 0 <= result < len(_RESULT_NAMES) else "unknown"
    return f"{result}, {name}"

MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_GUIDED_CHANGE_HEADING = 43002
MAV_CMD_CONDITION_YAW = 115
MAV_CMD_REQUEST_MESSAGE = 512
MAV_CMD_SET_MESSAGE_INTERVAL = 511
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES = 520
MAV_CMD_GET_HOME_POSITION = 410

#: SET_POSITION_TARGET_LOCAL_NED type_mask: velocity + yaw (position, acceleration and yaw
#: rate ignored), as MAVSDK offboard sends it.
TYPE_MASK_VELOCITY_YAW = 2503
TYPE_MASK_IGNORE_VELOCITY = 0b111000
TYPE_MASK_IGNORE_YAW = 1024

#: MAV_CMD_GUIDED_CHANGE_HEADING param3 at or above this (m/s^2, ~10 g) sets no turn limit of
#: its own: what the companion sends for a vehicle whose turn rate is unlimited.
UNLIMITED_LATERAL_ACCEL_MPS2 = 100.0
