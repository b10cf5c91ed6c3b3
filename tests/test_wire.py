"""The arena <-> MAVLink conversions (planner/wire.py), checked by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner.wire import (
    commanded_heading_rad,
    decode_heading_command,
    encode_heading_command,
    encode_pose,
    heading_to_yaw_rad,
    telemetry_pose,
    yaw_to_heading_rad,
)


@pytest.mark.parametrize(
    ("heading_deg", "yaw_deg"),
    [(0, 90), (90, 0), (180, -90), (-90, -180), (45, 45), (-45, 135)],
)
def test_heading_and_yaw_by_hand(heading_deg, yaw_deg):
    # East (arena 0) is NED yaw 90; north (arena 90) is yaw 0; south is yaw +-180.
    yaw = heading_to_yaw_rad(math.radians(heading_deg))
    assert math.degrees(yaw) == pytest.approx(yaw_deg) or abs(math.degrees(yaw)) == 180
    assert math.degrees(yaw_to_heading_rad(yaw)) % 360 == pytest.approx(heading_deg % 360)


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
