"""The arena <-> MAVLink conversions (planner/wire.py), checked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.wire import (
    commanded_heading_rad,
    decode_heading_command,
    decode_pose,
    encode_heading_command,
    encode_pose,
    f32,
    heading_to_yaw_rad,
    telemetry_pose,
    yaw_to_heading_rad,
)


@pytest.mark.parametrize(
    ("heading_deg", "yaw_deg", "back_deg"),
    [
        (0, 90, 0),
        (90, 0, 90),
        (180, -90, -180),  # west; the heading comes back wrapped to [-180, 180)
        (-90, -180, -90),  # south: yaw 90 - (-90) = 180 wraps to -180, never +180
        (45, 45, 45),
        (-45, 135, -45),
        (135, -45, 135),
        (-135, -135, -135),
    ],
)
def test_heading_and_yaw_by_hand(heading_deg, yaw_deg, back_deg):
    # East (arena 0) is NED yaw 90; north (arena 90) is yaw 0; yaw = 90 - heading, wrapped to
    # [-180, 180), and heading = 90 - yaw the same way.
    yaw = heading_to_yaw_rad(math.radians(heading_deg))
    assert math.degrees(yaw) == pytest.approx(yaw_deg, abs=1e-12)
    assert math.degrees(yaw_to_heading_rad(yaw)) == pytest.approx(back_deg, abs=1e-12)
    # The inverse read on its own: yaw -> heading by hand.
    assert math.degrees(yaw_to_heading_rad(math.radians(yaw_deg))) == pytest.approx(
        back_deg, abs=1e-12
    )


def test_pose_goes_north_east_and_float32():
    north, east, yaw = encode_pose(52.123456789, 333.987654321, 0.0)
    assert east == float(np.float32(52.123456789))
    assert north == float(np.float32(333.987654321))
    assert yaw == pytest.approx(math.pi / 2)
    x, y, h = telemetry_pose(52.123456789, 333.987654321, 0.3)
    assert abs(x - 52.123456789) < 1e-5 and abs(y - 333.987654321) < 5e-5
    assert abs(h - 0.3) < 1e-6


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
@pytest.mark.parametrize("heading", np.linspace(-math.pi, math.pi, 37))
def test_heading_command_roundtrip(autopilot, heading):
    value = encode_heading_command(float(heading), autopilot)
    if autopilot == "ardupilot":
        assert 0.0 <= value < 360.0  # ArduPlane denies anything else
    back = commanded_heading_rad(float(heading), autopilot)
    err = (back - heading + math.pi) % (2 * math.pi) - math.pi
    assert abs(err) < 1e-6
    assert back == decode_heading_command(value, autopilot)


def test_ardupilot_command_never_reads_360():
    # A heading a hair west of north rounds to 360.0 in float32; it must be sent as 0.
    heading = math.pi / 2 + 1e-9
    assert encode_heading_command(heading, "ardupilot") == 0.0


def test_f32_rounds_to_the_nearest_float32():
    # 0.1 is 0.100000001490116... in float32; 2^24 + 1 rounds to 2^24 (ties to even).
    assert f32(0.1) == 0.10000000149011612
    assert f32(16777217.0) == 16777216.0
    assert f32(-2.5) == -2.5
    assert isinstance(f32(1), float)


def test_pose_fields_by_hand():
    # Arena (x east, y north, heading CCW from east) -> NED (north, east, yaw CW from north).
    assert encode_pose(10.0, 20.0, math.pi) == (20.0, 10.0, f32(-math.pi / 2))  # facing west
    assert encode_pose(-3.0, 7.5, -math.pi / 2) == (7.5, -3.0, f32(-math.pi))  # facing south
    # And back: (north, east, yaw) -> (x = east, y = north, heading = 90 deg - yaw).
    x, y, h = decode_pose(20.0, 10.0, -math.pi / 2)
    assert (x, y) == (10.0, 20.0)
    assert h == pytest.approx(-math.pi, abs=1e-12)  # west, wrapped to [-pi, pi)
    x, y, h = decode_pose(5.0, -1.0, math.radians(30))
    assert (x, y) == (-1.0, 5.0)
    assert h == pytest.approx(math.radians(60), abs=1e-12)


def test_telemetry_pose_is_the_float32_pose():
    x, y, h = telemetry_pose(52.123456789, 333.987654321, 0.3)
    assert x == f32(52.123456789)
    assert y == f32(333.987654321)
    assert h == pytest.approx(math.pi / 2 - f32(math.pi / 2 - 0.3), abs=1e-15)


@pytest.mark.parametrize(
    ("heading_deg", "px4_yaw_deg", "ardupilot_deg"),
    [(0, 90, 90.0), (90, 0, 0.0), (180, -90, 270.0), (-45, 135, 135.0), (-90, -180, 180.0)],
)
def test_heading_command_fields_by_hand(heading_deg, px4_yaw_deg, ardupilot_deg):
    # PX4: NED yaw in radians, float32; ArduPilot: NED degrees in [0, 360), float32.
    heading = math.radians(heading_deg)
    assert encode_heading_command(heading, "px4") == f32(math.radians(px4_yaw_deg))
    assert encode_heading_command(heading, "ardupilot") == pytest.approx(ardupilot_deg, abs=1e-4)
    value = encode_heading_command(heading, "ardupilot")
    assert value == f32(value)  # already a float32 value


def test_decode_heading_command_by_hand():
    # PX4 reads radians, ArduPilot degrees; both NED yaw -> arena heading = 90 deg - yaw.
    assert decode_heading_command(0.0, "px4") == pytest.approx(math.pi / 2, abs=1e-15)
    assert decode_heading_command(0.0, "ardupilot") == pytest.approx(math.pi / 2, abs=1e-15)
    assert decode_heading_command(270.0, "ardupilot") == pytest.approx(-math.pi, abs=1e-12)
    assert decode_heading_command(45.0, "ardupilot") == pytest.approx(math.pi / 4, abs=1e-12)
    assert decode_heading_command(math.pi / 4, "px4") == pytest.approx(math.pi / 4, abs=1e-12)
    # 1.0 read as degrees is not 1.0 read as radians.
    assert decode_heading_command(1.0, "px4") == pytest.approx(math.pi / 2 - 1.0, abs=1e-12)
    assert decode_heading_command(1.0, "ardupilot") == pytest.approx(
        math.pi / 2 - math.radians(1.0), abs=1e-12
    )


def test_ardupilot_command_just_below_360_is_kept():
    # A heading a little east of north: yaw = -0.001 rad -> 359.9427 deg, well below 360.
    heading = math.pi / 2 + 0.001
    assert encode_heading_command(heading, "ardupilot") == pytest.approx(
        360.0 - math.degrees(0.001), abs=1e-4
    )
