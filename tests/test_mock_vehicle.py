"""The mock autopilot's command handling, ACK results and failsafes (sitl_mock/vehicle.py),
message by message, without sockets: frames are packed and parsed as on the wire."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from planner.config import scenario_from_mapping
from sitl_mock.vehicle import MockVehicle
from uavtrack.link import ids
from uavtrack.link.dialect import load

MAV = load()


def wire(message, sysid=1, compid=ids.COMPANION_COMPID):
    """``message`` as a receiver sees it: packed by (sysid, compid), parsed back."""
    frame = message.pack(MAV.MAVLink(None, sysid, compid))
    (parsed,) = MAV.MAVLink(None).parse_buffer(frame)
    return parsed


def command(cmd, *params, target=1, kind="long"):
    p = [*params, *([0.0] * (7 - len(params)))]
    if kind == "long":
        return wire(MAV.MAVLink_command_long_message(target, 1, cmd, 0, *p))
    return wire(MAV.MAVLink_command_int_message(target, 1, 0, cmd, 0, 0, *p[:4], 0, 0, 0.0))


def setpoint(yaw_rad, time_ms=0, mask=ids.TYPE_MASK_VELOCITY_YAW):
    return wire(
        MAV.MAVLink_set_position_target_local_ned_message(
            time_ms, 1, 1, 1, mask, 0, 0, 0, 1.0, 0.0, 0, 0, 0, 0, yaw_rad, 0
        )
    )


def acks(replies):
    return [(r.command, r.result) for r in replies if r.get_type() == "COMMAND_ACK"]


@pytest.fixture
def scenario(small_mapping):
    return scenario_from_mapping(small_mapping, "small")


@pytest.fixture
def px4(scenario):
    return MockVehicle(scenario.uavs[0], scenario.link)


@pytest.fixture
def ardupilot(scenario):
    return MockVehicle(scenario.uavs[0], replace(scenario.link, autopilot="ardupilot"))


def test_heartbeat_shows_px4_identity_mode_and_arming(px4):
    hb = wire(px4.heartbeat(), compid=1)
    assert (hb.autopilot, hb.type) == (12, ids.MAV_TYPE_FIXED_WING)
    assert hb.custom_mode == 50593792  # AUTO.LOITER, PX4's hold
    assert hb.base_mode & ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED
    assert acks(px4.handle(command(400, 1.0), 0.0)) == [(400, ids.MAV_RESULT_ACCEPTED)]
    assert px4.heartbeat().base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED
    # Arming again (MAVSDK retries) is the same command: accepted again, nothing changes.
    assert acks(px4.handle(command(400, 1.0), 0.1)) == [(400, ids.MAV_RESULT_ACCEPTED)]
    assert acks(px4.handle(command(400, 7.0), 0.1)) == [(400, ids.MAV_RESULT_DENIED)]


def test_px4_offboard_needs_a_setpoint_stream_first(px4):
    px4.handle(command(400, 1.0), 0.0)
    offboard = command(176, 1.0, ids.PX4_MAIN_OFFBOARD)
    assert acks(px4.handle(offboard, 0.0)) == [(176, ids.MAV_RESULT_TEMPORARILY_REJECTED)]
    px4.handle(setpoint(0.0), 1.0)  # yaw 0 = north
    # A stream of at least 2 Hz: the newest setpoint at most 0.5 s old.
    assert acks(px4.handle(offboard, 1.6)) == [(176, ids.MAV_RESULT_TEMPORARILY_REJECTED)]
    assert acks(px4.handle(offboard, 1.5)) == [(176, ids.MAV_RESULT_ACCEPTED)]
    assert px4.heartbeat().custom_mode == 393216
    assert px4.commanded_heading_rad == pytest.approx(math.pi / 2)
    # An unknown mode is denied and changes nothing.
    assert acks(px4.handle(command(176, 1.0, 9.0), 0.7)) == [(176, ids.MAV_RESULT_DENIED)]
    assert px4.autonomous


def test_px4_setpoint_with_yaw_ignored_steers_by_velocity(px4):
    px4.handle(command(400, 1.0), 0.0)
    px4.handle(setpoint(0.0, mask=ids.TYPE_MASK_VELOCITY_YAW | ids.TYPE_MASK_IGNORE_YAW), 0.0)
    # velocity (north 1, east 0) -> arena heading +90 degrees
    assert px4.setpoint_heading_rad == pytest.approx(math.pi / 2)


def test_unknown_and_unsupported_commands(px4):
    assert acks(px4.handle(command(21), 0.0)) == [(21, ids.MAV_RESULT_UNSUPPORTED)]  # LAND
    # 43002 is an ArduPlane command: a PX4 vehicle fails it.
    assert acks(px4.handle(command(43002, 1, 90, 5, kind="int"), 0.0)) == [
        (43002, ids.MAV_RESULT_FAILED)
    ]
    # Not for this vehicle: no answer at all.
    assert px4.handle(command(400, 1.0, target=7), 0.0) == []


def test_ardupilot_guided_change_heading_rules(ardupilot):
    v = ardupilot
    assert wire(v.heartbeat(), compid=1).autopilot == 3
    v.handle(command(400, 1.0), 0.0)
    change = command(43002, 1.0, 90.0, 5.0, kind="int")
    assert acks(v.handle(change, 0.0)) == [(43002, ids.MAV_RESULT_FAILED)]  # not in GUIDED
    assert acks(v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 0.0)) == [
        (176, ids.MAV_RESULT_ACCEPTED)
    ]
    assert v.heartbeat().custom_mode == 15
    assert acks(v.handle(command(43002, 1.0, 360.0, 5.0, kind="int"), 0.1)) == [
        (43002, ids.MAV_RESULT_DENIED)
    ]
    assert acks(v.handle(change, 0.2)) == [(43002, ids.MAV_RESULT_ACCEPTED)]
    assert v.commanded_heading_rad == pytest.approx(0.0, abs=1e-7)  # 90 deg compass = east


def test_requests_answer_with_the_message(px4, tangent_plane_deg):
    replies = px4.handle(command(512, 148.0), 0.0)
    assert acks(replies) == [(512, ids.MAV_RESULT_ACCEPTED)]
    assert [r.get_type() for r in replies][1] == "AUTOPILOT_VERSION"
    replies = px4.handle(command(512, 242.0), 0.0)
    home = replies[1]
    assert home.get_type() == "HOME_POSITION"
    # Home is where the vehicle was switched on, its start (20, 20) from the datum; the
    # GPS_GLOBAL_ORIGIN of its local frame is the same point.
    link = px4.link
    datum = (link.home_lat_deg, link.home_lon_deg, link.home_alt_m)
    lat, lon = tangent_plane_deg(*datum, 20.0, 20.0)
    assert abs(home.latitude - lat * 1e7) <= 1 and abs(home.longitude - lon * 1e7) <= 1
    assert home.altitude == round(link.home_alt_m * 1000)
    origin = px4.handle(command(512, 49.0), 0.0)[1]
    assert (origin.latitude, origin.longitude) == (home.latitude, home.longitude)
    assert acks(px4.handle(command(512, 9999.0), 0.0)) == [(512, ids.MAV_RESULT_DENIED)]
    assert acks(px4.handle(command(511, 33.0, 500000.0), 0.0)) == [(511, ids.MAV_RESULT_ACCEPTED)]
    assert px4.intervals_s["GLOBAL_POSITION_INT"] == 0.5
    assert acks(px4.handle(command(511, 33.0, -1.0), 0.0)) == [(511, ids.MAV_RESULT_ACCEPTED)]
    assert px4.due_streams(10.0).count("GLOBAL_POSITION_INT") == 0


def test_param_list_is_short_and_real(px4):
    replies = px4.handle(wire(MAV.MAVLink_param_request_list_message(1, 1), 255, 230), 0.0)
    names = [r.param_id for r in replies]
    # As PX4 names them (ArduPilot: SYSID_THISMAV, GUID_TIMEOUT).
    assert names[:2] == ["MAV_SYS_ID", "COM_OF_LOSS_T"] and replies[0].param_value == 1.0
    assert all(r.param_count == len(replies) for r in replies)
    read = px4.handle(wire(MAV.MAVLink_param_request_read_message(1, 1, b"UAVT_SPEED", -1)), 0.0)
    assert read[0].param_value == pytest.approx(1.5)


def test_offboard_setpoint_loss_falls_back_to_hold(px4):
    px4.handle(command(400, 1.0), 0.0)
    px4.handle(setpoint(0.0), 0.0)
    px4.handle(setpoint(0.0), 0.0)
    px4.handle(command(176, 1.0, ids.PX4_MAIN_OFFBOARD), 0.0)
    assert px4.mode == "offboard"
    assert px4.check_failsafes(1.0) == []  # exactly 1 s: not yet
    texts = px4.check_failsafes(1.1)
    assert "offboard setpoints lost" in texts[0].text
    assert px4.mode == "hold" and px4.heartbeat().custom_mode == ids.PX4_HOLD


def test_silent_companion_makes_the_vehicle_loiter(ardupilot):
    v = ardupilot
    v.handle(wire(MAV.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3)), 0.0)  # the companion
    v.handle(command(400, 1.0), 0.0)
    v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 0.0)
    v.handle(command(43002, 1.0, 90.0, 5.0, kind="int"), 0.0)
    assert v.check_failsafes(2.9) == []  # ArduPlane holds the heading without setpoints
    texts = v.check_failsafes(3.1)
    assert "companion lost" in texts[0].text
    assert v.heartbeat().custom_mode == ids.ARDUPLANE_LOITER
    assert v.heartbeat().system_status == ids.MAV_STATE_CRITICAL


def test_guided_change_heading_param3_limits_the_turn(ardupilot):
    v = ardupilot
    v.handle(command(400, 1.0), 0.0)
    v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 0.0)
    speed = v.spec.speed_mps
    v.handle(command(43002, 1.0, 90.0, speed * math.radians(10.0), kind="int"), 0.0)
    assert v.turn_rate_limit_rad_s == pytest.approx(math.radians(10.0))
    # Asking for the vehicle's own rate (or more) leaves its own limit in force.
    v.handle(command(43002, 1.0, 90.0, 1000.0, kind="int"), 0.0)
    assert v.turn_rate_limit_rad_s is None


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_lockstep_answer_counts_only_with_this_steps_heading_command(scenario, autopilot):
    """A companion's answer for step k counts once the vehicle holds step k's heading command:
    PX4's setpoint carries the step's time; ArduPilot's 43002 must have been accepted while the
    world waited at step k's time (an ACK left over from step k-1 must not let it through)."""
    from sitl_mock.server import MockOptions, MockServer

    sc = replace(scenario, link=replace(scenario.link, autopilot=autopilot))
    server = MockServer(sc, MockOptions(expect_groundstation=False))
    v = server.vehicles[0]
    v.armed, v.mode = True, v.flavour.autonomous  # flying the companion's commands
    who = f"companion {v.sysid}"

    def answer(step, t_s):
        msg = MAV.MAVLink_uavtrack_lockstep_ack_message(int(round(t_s * 1e6)), step)
        server._heard(wire(msg, sysid=v.sysid))

    def command_at(t_s):  # this vehicle receives a heading command at world time t_s
        v.setpoint_time_ms, v.last_setpoint_s = round(t_s * 1000), t_s

    command_at(0.0)
    answer(0, 0.0)
    assert server.acked[who] == 0 and server.unconfirmed_acks == 0
    answer(1, 1.0)  # step 1's command has not come: the answer waits
    assert server.acked[who] == 0 and server.unconfirmed_acks == 1
    command_at(1.0)
    answer(1, 1.0)
    assert server.acked[who] == 1 and server.unconfirmed_acks == 1
    # In the pilot's mode the vehicle flies no commands: the answer alone counts.
    v.mode = v.flavour.hold
    answer(2, 2.0)
    assert server.acked[who] == 2 and server.unconfirmed_acks == 1


@pytest.fixture
def copter(scenario):
    return MockVehicle(scenario.uavs[0], replace(scenario.link, autopilot="ardupilot",
                                                 airframe="copter"))  # fmt: skip


def takeoff(alt_m):
    return command(ids.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, alt_m)


def test_arducopter_takes_off_in_guided_only_and_climbs(copter):
    v = copter
    hb = v.heartbeat()
    assert (hb.type, hb.autopilot, hb.custom_mode) == (2, 3, ids.ARDUCOPTER_LOITER)
    assert v.landed_state(0.0) == ids.MAV_LANDED_STATE_ON_GROUND and v.altitude_m(0.0) == 0.0
    assert acks(v.handle(takeoff(10.0), 0.0)) == [(22, ids.MAV_RESULT_FAILED)]  # disarmed
    v.handle(command(400, 1.0), 0.0)
    assert acks(v.handle(takeoff(10.0), 0.0)) == [(22, ids.MAV_RESULT_FAILED)]  # in LOITER
    # ArduCopter's GUIDED is 4; 15 (ArduPlane's GUIDED) is no copter mode here.
    assert acks(v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 0.0)) == [
        (176, ids.MAV_RESULT_DENIED)
    ]
    v.handle(command(176, 1.0, ids.ARDUCOPTER_GUIDED), 0.0)
    assert acks(v.handle(takeoff(10.0), 1.0)) == [(22, ids.MAV_RESULT_ACCEPTED)]
    # 2.5 m/s from t = 1 s: 5 m at 3 s, the asked 10 m from 5 s on.
    assert v.altitude_m(3.0) == pytest.approx(5.0)
    assert v.landed_state(3.0) == ids.MAV_LANDED_STATE_TAKEOFF and not v.flies_commands(3.0)
    assert v.altitude_m(9.0) == pytest.approx(10.0)
    assert v.landed_state(5.0) == ids.MAV_LANDED_STATE_IN_AIR and v.flies_commands(5.0)
    assert acks(v.handle(takeoff(10.0), 6.0)) == [(22, ids.MAV_RESULT_FAILED)]  # flying
    ext = v.telemetry("EXTENDED_SYS_STATE", 9.0, (0.0, 0.0), 0.0, 0.0)
    assert ext.landed_state == ids.MAV_LANDED_STATE_IN_AIR
    glob = v.telemetry("GLOBAL_POSITION_INT", 3.0, (0.0, 0.0), 0.0, 0.0)
    assert glob.relative_alt == 5000
    v.handle(command(400, 0.0), 10.0)
    assert v.landed_state(10.0) == ids.MAV_LANDED_STATE_ON_GROUND and v.altitude_m(10.0) == 0.0


def test_arducopter_flies_velocity_setpoints_until_guid_timeout(copter):
    v = copter
    v.handle(command(176, 1.0, ids.ARDUCOPTER_GUIDED), 0.0)
    v.handle(command(400, 1.0), 0.0)
    v.handle(takeoff(5.0), 0.0)  # in the air at 2 s
    assert not v.moving(3.0)  # hovering: no setpoint yet
    # Velocity north (vx = 1, vy = 0) with the yaw ignored: heading pi/2 in the arena (east x).
    v.handle(setpoint(0.0, mask=ids.TYPE_MASK_VELOCITY_YAW | ids.TYPE_MASK_IGNORE_YAW), 3.0)
    assert v.commanded_heading_rad == pytest.approx(math.pi / 2)
    assert v.moving(3.0) and v.moving(6.0)  # exactly GUID_TIMEOUT (3 s) later: still
    assert not v.moving(6.1)  # stopped, holding; still in GUIDED
    assert v.mode == "guided"
    # MAV_CMD_GUIDED_CHANGE_HEADING is ArduPlane's: a copter does not know it.
    assert acks(v.handle(command(43002, 1.0, 90.0, 5.0, kind="int"), 7.0)) == [
        (43002, ids.MAV_RESULT_UNSUPPORTED)
    ]
    # In the pilot's LOITER the copter holds even with fresh setpoints.
    v.handle(command(176, 1.0, ids.ARDUCOPTER_LOITER), 7.0)
    v.handle(setpoint(0.0), 7.0)
    assert not v.moving(7.0) and not v.flies_commands(7.0)


def test_px4_copter_takeoff_mode_then_hold(scenario):
    v = MockVehicle(scenario.uavs[0], replace(scenario.link, airframe="copter"))
    v.handle(command(400, 1.0), 0.0)
    assert acks(v.handle(takeoff(5.0), 0.0)) == [(22, ids.MAV_RESULT_ACCEPTED)]
    assert v.mode == "takeoff" and v.check_failsafes(1.0) == []
    texts = v.check_failsafes(2.0)  # 5 m at 2.5 m/s: done
    assert v.mode == "hold" and "Takeoff done" in texts[0].text
    # A plane is launched by arming: it takes no takeoff command.
    plane = MockVehicle(scenario.uavs[0], scenario.link)
    plane.handle(command(400, 1.0), 0.0)
    assert plane.landed_state(0.0) == ids.MAV_LANDED_STATE_IN_AIR
    assert acks(plane.handle(takeoff(5.0), 0.0)) == [(22, ids.MAV_RESULT_UNSUPPORTED)]


def test_ardupilot_streams_nothing_until_asked(ardupilot, px4):
    assert ardupilot.due_streams(0.0) == []
    assert sorted(px4.due_streams(0.0)) == sorted(
        ["GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE", "SYS_STATUS",
         "EXTENDED_SYS_STATE", "SYSTEM_TIME"]
    )  # fmt: skip
    # REQUEST_DATA_STREAM POSITION at 5 Hz: both position messages every 0.2 s.
    ardupilot.handle(wire(MAV.MAVLink_request_data_stream_message(1, 1, 6, 5, 1)), 0.0)
    assert sorted(ardupilot.due_streams(0.0)) == ["GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"]
    assert ardupilot.due_streams(0.1) == []
    assert len(ardupilot.due_streams(0.2)) == 2
    # SET_MESSAGE_INTERVAL for ATTITUDE (30) at 0.5 s; stopping POSITION (start_stop 0).
    ardupilot.handle(command(ids.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 500_000), 0.2)
    ardupilot.handle(wire(MAV.MAVLink_request_data_stream_message(1, 1, 6, 5, 0)), 0.2)
    assert ardupilot.due_streams(0.4) == ["ATTITUDE"]
    assert ardupilot.due_streams(0.8) == []
    assert ardupilot.due_streams(0.9) == ["ATTITUDE"]


def test_local_frame_is_the_vehicles_own_and_the_global_frame_the_teams(
    scenario, tangent_plane_deg
):
    """Two vehicles at the same arena point report different LOCAL_POSITION_NED (each from its
    own start) and the same GLOBAL_POSITION_INT (through the datum)."""
    one = MockVehicle(scenario.uavs[0], scenario.link)  # starts at (20, 20)
    two = MockVehicle(scenario.uavs[1], scenario.link)  # starts at (20, 100)
    for v in (one, two):
        v.handle(command(400, 1.0, target=v.sysid), 0.0)
    here = (50.0, 60.0)
    l1 = one.telemetry("LOCAL_POSITION_NED", 1.0, here, 0.0, 1.5)
    l2 = two.telemetry("LOCAL_POSITION_NED", 1.0, here, 0.0, 1.5)
    assert (l1.x, l1.y, l1.z) == pytest.approx((40.0, 30.0, -30.0))  # north, east, down
    assert (l2.x, l2.y) == pytest.approx((-40.0, 30.0))
    g1 = one.telemetry("GLOBAL_POSITION_INT", 1.0, here, 0.0, 1.5)
    g2 = two.telemetry("GLOBAL_POSITION_INT", 1.0, here, 0.0, 1.5)
    assert (g1.lat, g1.lon, g1.alt, g1.relative_alt) == (g2.lat, g2.lon, g2.alt, g2.relative_alt)
    link = scenario.link
    lat, lon = tangent_plane_deg(*(link.home_lat_deg, link.home_lon_deg, link.home_alt_m), *here)
    assert abs(g1.lat - lat * 1e7) <= 1 and abs(g1.lon - lon * 1e7) <= 1
    assert g1.relative_alt == 30000 and g1.alt == round((link.home_alt_m + 30.0) * 1000)
    assert (g1.vx, g1.vy, g1.hdg) == (0, 150, 9000)  # east at 1.5 m/s: course 90 degrees


def test_no_arming_and_no_guided_before_the_position_estimate(scenario):
    v = MockVehicle(scenario.uavs[0], replace(scenario.link, autopilot="ardupilot"),
                    ready_after_s=20.0)  # fmt: skip
    replies = v.handle(command(400, 1.0), 19.9)
    assert acks(replies) == [(400, ids.MAV_RESULT_TEMPORARILY_REJECTED)] and not v.armed
    assert "Need Position Estimate" in replies[1].text
    assert acks(v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 19.9)) == [
        (176, ids.MAV_RESULT_TEMPORARILY_REJECTED)
    ]
    assert v.mode == "loiter"
    assert acks(v.handle(command(400, 1.0), 20.0)) == [(400, ids.MAV_RESULT_ACCEPTED)]
    assert acks(v.handle(command(176, 1.0, ids.ARDUPLANE_GUIDED), 20.0)) == [
        (176, ids.MAV_RESULT_ACCEPTED)
    ]


def test_a_copter_lands_and_disarms_in_land(copter):
    v = copter
    v.handle(command(176, 1.0, ids.ARDUCOPTER_GUIDED), 0.0)
    v.handle(command(400, 1.0), 0.0)
    v.handle(takeoff(5.0), 0.0)  # 5 m at 2 s
    v.handle(command(176, 1.0, 9.0), 4.0)  # LAND: 1 m/s down from 5 m
    assert v.mode == "land" and v.landed_state(4.0) == ids.MAV_LANDED_STATE_LANDING
    assert v.altitude_m(6.5) == pytest.approx(2.5) and not v.moving(6.5)
    assert v.check_failsafes(8.9) == [] and v.armed
    texts = v.check_failsafes(9.0)
    assert "Landed, disarmed" in texts[0].text
    assert not v.armed and v.landed_state(9.0) == ids.MAV_LANDED_STATE_ON_GROUND


def test_health_and_time_telemetry(px4):
    status = px4.telemetry("SYS_STATUS", 1.0, (0.0, 0.0), 0.0, 0.0)
    geofence, gps = 1 << 20, 32
    for bits in (status.onboard_control_sensors_present, status.onboard_control_sensors_enabled,
                 status.onboard_control_sensors_health):  # fmt: skip
        assert bits & geofence and bits & gps  # a fence that is there and not breached
    clock = px4.telemetry("SYSTEM_TIME", 12.345, (0.0, 0.0), 0.0, 0.0)
    assert (clock.time_boot_ms, clock.time_unix_usec) == (12345, 0)


def test_a_repeated_stream_request_sends_the_stream_again_at_once(ardupilot):
    """A companion that lost the first sample asks again: the stream restarts at once, even
    while the world stands still (lockstep before its first step)."""
    ardupilot.handle(command(ids.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 100_000), 0.0)
    assert ardupilot.due_streams(0.0) == ["GLOBAL_POSITION_INT"]
    assert ardupilot.due_streams(0.0) == []  # sent (and lost on the way)
    ardupilot.handle(command(ids.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 100_000), 0.0)
    assert ardupilot.due_streams(0.0) == ["GLOBAL_POSITION_INT"]
    ardupilot.handle(wire(MAV.MAVLink_request_data_stream_message(1, 1, 10, 10, 1)), 0.0)
    assert ardupilot.due_streams(0.0) == ["ATTITUDE"]
    assert ardupilot.due_streams(0.0) == []
    ardupilot.handle(wire(MAV.MAVLink_request_data_stream_message(1, 1, 10, 10, 1)), 0.0)
    assert ardupilot.due_streams(0.0) == ["ATTITUDE"]
