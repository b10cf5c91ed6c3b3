"""When the companion may command its vehicle (companion/engagement.py), and each kind of
vehicle's mode numbers and commands (uavtrack/link/ids.py Flavour), checked against the numbers
the autopilots themselves use (PX4's px4_custom_mode.h, ArduPlane's and ArduCopter's mode enums).
"""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from companion.engagement import Engagement, VehicleReport, airborne, engagement
from uavtrack.link import ids
from uavtrack.link.ids import Flavour

PX4 = Flavour("px4", "copter")
COPTER = Flavour("ardupilot", "copter")
PLANE = Flavour("ardupilot", "plane")


def test_mode_numbers_are_the_autopilots_own():
    # PX4: main mode << 16 | sub mode << 24.
    assert PX4.modes["offboard"] == 6 * 65536 == 393216
    assert PX4.modes["hold"] == 4 * 65536 + 3 * 16777216 == 50593792
    assert PX4.modes["posctl"] == 196608
    assert PX4.modes["takeoff"] == 4 * 65536 + 2 * 16777216
    assert Flavour("px4", "plane").modes == PX4.modes
    assert (COPTER.modes["guided"], COPTER.modes["loiter"], COPTER.modes["land"]) == (4, 5, 9)
    assert (PLANE.modes["guided"], PLANE.modes["loiter"], PLANE.modes["rtl"]) == (15, 12, 11)
    # The same number means different modes: 5 is LOITER on a copter and FBWA on a plane, and
    # 15, the plane's GUIDED, is no copter mode at all here (AUTOTUNE on a real one).
    assert COPTER.mode_name(5) == "loiter" and PLANE.mode_name(5) == "fbwa"
    assert COPTER.mode_name(15) == "mode 15"


def test_set_mode_params_split_px4_main_and_sub_modes():
    assert PX4.set_mode_params("offboard") == (1.0, 6.0, 0.0)
    assert PX4.set_mode_params("hold") == (1.0, 4.0, 3.0)
    assert COPTER.set_mode_params("guided") == (1.0, 4.0, 0.0)
    assert PLANE.set_mode_params("loiter") == (1.0, 12.0, 0.0)
    with pytest.raises(KeyError):
        COPTER.set_mode_params("offboard")


def test_flavour_from_the_heartbeat():
    def hb(autopilot, mav_type):
        return SimpleNamespace(autopilot=autopilot, type=mav_type)

    fallback = Flavour()
    assert Flavour.from_heartbeat(hb(3, 2), fallback) == COPTER  # ArduPilot quadrotor
    assert Flavour.from_heartbeat(hb(3, 13), fallback) == COPTER  # hexarotor
    assert Flavour.from_heartbeat(hb(3, 1), fallback) == PLANE  # fixed wing
    assert Flavour.from_heartbeat(hb(12, 2), fallback) == PX4
    assert Flavour.from_heartbeat(hb(12, 1), fallback) == Flavour("px4", "plane")
    assert Flavour.from_heartbeat(hb(8, 2), fallback) is None  # MAV_AUTOPILOT_INVALID
    assert (COPTER.autonomous, COPTER.hold, PX4.autonomous, PX4.hold) == (
        "guided", "loiter", "offboard", "hold"
    )
    assert PLANE.heading_by_command and not COPTER.heading_by_command
    assert not PX4.heading_by_command
    assert (COPTER.mav_type, PLANE.mav_type) == (2, 1)
    assert str(COPTER) == "ArduPilot copter" and str(PX4) == "PX4 copter"


def flying(mode: int, **changes) -> VehicleReport:
    base = {"armed": True, "custom_mode": mode, "landed_state": ids.MAV_LANDED_STATE_IN_AIR,
            "relative_alt_m": 30.0}  # fmt: skip
    return VehicleReport(**(base | changes))


def test_engaged_only_armed_in_the_air_and_in_the_companions_mode():
    assert engagement(flying(4), COPTER, 30.0) == Engagement(True)
    assert engagement(flying(393216), PX4, 30.0) == Engagement(True)
    assert engagement(flying(15), PLANE, 30.0) == Engagement(True)
    # The pilot's modes.
    assert engagement(flying(5), COPTER, 30.0) == Engagement(
        False, "in LOITER (it flies in GUIDED)"
    )
    assert engagement(flying(196608), PX4, 30.0).reason == "in POSCTL (it flies in OFFBOARD)"
    assert engagement(flying(4), PLANE, 30.0).reason == "in MODE 4 (it flies in GUIDED)"
    # Armed but not flying, or not armed at all, whatever the mode.
    assert engagement(flying(4, armed=False), COPTER, 30.0) == Engagement(False, "disarmed")
    on_ground = flying(4, landed_state=ids.MAV_LANDED_STATE_ON_GROUND, relative_alt_m=0.0)
    assert engagement(on_ground, COPTER, 30.0) == Engagement(False, "on the ground")
    climbing = flying(4, landed_state=ids.MAV_LANDED_STATE_TAKEOFF)
    assert engagement(climbing, COPTER, 30.0) == Engagement(False, "taking off")
    assert not engagement(VehicleReport(), COPTER, 30.0).engaged
    assert "HEARTBEAT" in engagement(VehicleReport(), COPTER, 30.0).reason
    unknown = VehicleReport(armed=True, custom_mode=4)
    assert engagement(unknown, COPTER, 30.0).reason.startswith("no landed state")
    assert str(Engagement(True)) == "engaged"
    assert str(Engagement(False, "disarmed")) == "not engaged: disarmed"


def test_without_a_landed_state_the_height_above_home_decides():
    # Half the flight altitude is the line: 15 m of 30.
    above = VehicleReport(armed=True, custom_mode=4, relative_alt_m=15.01)
    below = VehicleReport(armed=True, custom_mode=4, relative_alt_m=15.0)
    assert airborne(above, 30.0) is True and airborne(below, 30.0) is False
    assert engagement(above, COPTER, 30.0).engaged
    assert engagement(below, COPTER, 30.0) == Engagement(False, "below 15 m")
    # A landed state, where sent, wins over the height; UNDEFINED counts as not sent.
    assert airborne(flying(4, relative_alt_m=0.0), 30.0) is True
    assert airborne(flying(4, landed_state=ids.MAV_LANDED_STATE_ON_GROUND), 30.0) is False
    assert airborne(flying(4, landed_state=ids.MAV_LANDED_STATE_UNDEFINED), 30.0) is True
    assert airborne(VehicleReport(armed=True, custom_mode=4), 30.0) is None
