"""What the MAVLink links carry, as numbers: frames, units and float32 precision.

The planner works in the arena frame (x east, y north, metres; heading counter-clockwise from
east, radians). Autopilots speak NED (x north, y east; yaw clockwise from north) with float32
fields. The companion sees the team through that telemetry and commands its vehicle through it,
so the in-process simulator runs the same values through these functions: for one seed both
harnesses then decide on bit-identical inputs (the agreement test, tests/test_stack.py).

Pure functions only; the MAVLink code in ``sitl_mock``, ``groundstation`` and ``companion``
fills message fields from them.
"""

from __future__ import annotations

import math

import numpy as np

from planner.world.kinematics import wrap_angle_rad


def f32(value: float) -> float:
    """The float a MAVLink float32 field gives back (round to nearest, as struct.pack does)."""
    return float(np.float32(value))


def heading_to_yaw_rad(heading_rad: float) -> float:
    """Arena heading (CCW from east) to NED yaw (CW from north), wrapped to [-pi, pi)."""
    return float(wrap_angle_rad(math.pi / 2.0 - heading_rad))


def yaw_to_heading_rad(yaw_rad: float) -> float:
    """NED yaw (CW from north) to arena heading (CCW from east), wrapped to [-pi, pi)."""
    return float(wrap_angle_rad(math.pi / 2.0 - yaw_rad))


def encode_pose(x_m: float, y_m: float, heading_rad: float) -> tuple[float, float, float]:
    """(north, east, yaw) as LOCAL_POSITION_NED.x/.y and ATTITUDE.yaw carry them."""
    return f32(y_m), f32(x_m), f32(heading_to_yaw_rad(heading_rad))


def decode_pose(north_m: float, east_m: float, yaw_rad: float) -> tuple[float, float, float]:
    """(x, y, heading) in the arena frame from the telemetry fields."""
    return float(east_m), float(north_m), yaw_to_heading_rad(float(yaw_rad))


def telemetry_pose(x_m: float, y_m: float, heading_rad: float) -> tuple[float, float, float]:
    """A pose as a listener of the vehicle's telemetry knows it."""
    return decode_pose(*encode_pose(x_m, y_m, heading_rad))


def encode_heading_command(heading_rad: float, autopilot: str) -> float:
    """The heading field of the command the companion sends.

    PX4 offboard: SET_POSITION_TARGET_LOCAL_NED yaw (radians, NED). ArduPilot guided:
    MAV_CMD_GUIDED_CHANGE_HEADING param2 (degrees in [0, 360), NED).
    """
    yaw = heading_to_yaw_rad(heading_rad)
    if autopilot == "px4":
        return f32(yaw)
    deg = f32(math.degrees(yaw) % 360.0)
    return 0.0 if deg >= 360.0 else deg


def decode_heading_command(value: float, autopilot: str) -> float:
    """The arena heading a vehicle takes from that field."""
    yaw = float(value) if autopilot == "px4" else math.radians(float(value))
    return yaw_to_heading_rad(yaw)


def commanded_heading_rad(heading_rad: float, autopilot: str) -> float:
    """A commanded heading as the vehicle receives it."""
    return decode_heading_command(encode_heading_command(heading_rad, autopilot), autopilot)
