"""One mock autopilot: arming, modes, commands and their ACKs, setpoints, failsafes, telemetry.

No sockets and no clock here: :meth:`MockVehicle.handle` takes a received message and the world
time and returns the replies; :meth:`MockVehicle.telemetry` returns the messages due at a world
time. The server (sitl_mock/server.py) moves bytes and applies :attr:`commanded_heading_rad`
to the world.

Behaviour follows the real autopilots where the stack depends on it (DESIGN.md section 4):
PX4 offboard takes SET_POSITION_TARGET_LOCAL_NED velocity + yaw and needs setpoints before the
switch; without a setpoint for 1 s it falls back to hold. ArduPlane GUIDED takes
MAV_CMD_GUIDED_CHANGE_HEADING (FAILED outside GUIDED, DENIED outside [0, 360)). Both loiter when
the companion (component 191) has not been heard for 3 s. Any other mode (the pilot's: LOITER,
POSCTL, MANUAL, ...) circles a plane or holds a copter where it is.

Airframes (LinkSpec.airframe): a plane is in the air once armed (launched), as the world model
has it. A copter starts on the ground; MAV_CMD_NAV_TAKEOFF (armed; ArduCopter in GUIDED) climbs
it to the asked altitude at ``CLIMB_RATE_MPS`` (EXTENDED_SYS_STATE says TAKEOFF, then IN_AIR);
it then flies only on fresh velocity setpoints in GUIDED / OFFBOARD (ArduCopter drops one after
``GUID_TIMEOUT_S``, as GUID_TIMEOUT does) and otherwise hovers. Disarming lands it at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from planner.config import LinkSpec, UavSpec
from planner.wire import decode_heading_command, encode_pose, heading_to_yaw_rad
from uavtrack.link import ids
from uavtrack.link.datum import Datum
from uavtrack.link.dialect import load
from uavtrack.link.ids import Flavour

SETPOINT_TIMEOUT_S = 1.0
COMPANION_TIMEOUT_S = 3.0
#: ArduCopter's GUID_TIMEOUT: a GUIDED velocity setpoint holds this long (s).
GUID_TIMEOUT_S = 3.0
#: A copter's climb rate in a takeoff (m/s).
CLIMB_RATE_MPS = 2.5
#: Loiter circle turn rate when the vehicle's own rate is unlimited.
LOITER_RATE_RAD_S = math.radians(20.0)
TIME_TOLERANCE_S = 1e-6

#: Messages the vehicle streams, with their default intervals (s).
STREAMS = {
    "GLOBAL_POSITION_INT": 0.1,
    "LOCAL_POSITION_NED": 0.1,
    "ATTITUDE": 0.1,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 0.5,
    "SYSTEM_TIME": 1.0,
}
STREAM_IDS = {
    33: "GLOBAL_POSITION_INT", 32: "LOCAL_POSITION_NED", 30: "ATTITUDE", 1: "SYS_STATUS",
    245: "EXTENDED_SYS_STATE", 2: "SYSTEM_TIME",
}  # fmt: skip
#: PX4 accepts OFFBOARD only while setpoints arrive at 2 Hz or more: the newest this fresh.
OFFBOARD_STREAM_WINDOW_S = 0.5
#: A copter's descent rate in LAND (m/s).
LAND_RATE_MPS = 1.0
#: SYS_STATUS sensor bits shown present, enabled and healthy: gyro, accel, mag, baro, GPS,
#: motor outputs, geofence (no breach), AHRS, pre-arm checks.
SENSOR_BITS = 1 | 2 | 4 | 8 | 32 | 1 << 15 | 1 << 20 | 1 << 21 | 1 << 28


@dataclass(frozen=True)
class Param:
    name: str
    value: float


@dataclass
class MockVehicle:
    """State of one mock autopilot (system id = the UAV's id)."""

    spec: UavSpec
    link: LinkSpec
    armed: bool = False
    mode: str = ""
    commanded_heading_rad: float | None = None
    last_setpoint_s: float = -math.inf
    companion_seen_s: float | None = None
    failsafe: str | None = None
    #: Stream intervals (s; 0 = off). PX4 streams by default; ArduPilot sends nothing but
    #: HEARTBEAT until asked (SET_MESSAGE_INTERVAL or REQUEST_DATA_STREAM).
    intervals_s: dict[str, float] = field(default_factory=dict)
    next_due_s: dict[str, float] = field(default_factory=dict)
    #: A turn-rate limit lower than the vehicle's own, from 43002's param3 (None: its own).
    turn_rate_limit_rad_s: float | None = None
    #: The latest offboard setpoint's heading (PX4 streams them before the mode switch) and its
    #: time_boot_ms (lockstep counts a companion's answer only once its setpoint is here).
    setpoint_heading_rad: float | None = None
    setpoint_time_ms: int = -1
    #: A copter's takeoff: (world time it began, altitude asked for, m above home).
    takeoff: tuple[float, float] | None = None
    #: A copter's landing: (world time it began, altitude then).
    landing: tuple[float, float] | None = None
    #: Vehicle time (s since boot) before which the position estimate is not ready: no arming,
    #: no GUIDED / OFFBOARD (ArduCopter SITL ~20-40 s; 0 here by default).
    ready_after_s: float = 0.0

    def __post_init__(self) -> None:
        self.mav = load()
        self.datum = Datum.of(self.link)
        #: The vehicle's own EKF origin, where it was switched on (its start): its
        #: LOCAL_POSITION_NED is relative to it, as on PX4 and ArduPilot, so only the global
        #: frame is common to the team.
        self.origin_m = (float(self.spec.position_m[0]), float(self.spec.position_m[1]))
        self.flavour = Flavour(self.link.autopilot, self.link.airframe)
        self.autopilot = self.flavour.autopilot
        if not self.intervals_s:
            on = self.autopilot == "px4"
            self.intervals_s = {name: (dt if on else 0.0) for name, dt in STREAMS.items()}
        if not self.mode:
            self.mode = self.flavour.hold
        own = (
            [Param("MAV_SYS_ID", float(self.spec.uav_id)), Param("COM_OF_LOSS_T", 1.0)]
            if self.autopilot == "px4"
            else [Param("SYSID_THISMAV", float(self.spec.uav_id)), Param("GUID_TIMEOUT", 3.0)]
        )
        self.params = [
            *own,
            Param("UAVT_SPEED", float(self.spec.speed_mps)),
            Param("UAVT_TURN_RATE", float(self.spec.turn_rate_deg_s or 0.0)),
            Param("UAVT_TURN_LIM", float(self.spec.turn_limit_deg)),
            Param("UAVT_SENS_R", float(self.spec.sensing_radius_m)),
        ]

    @property
    def sysid(self) -> int:
        return self.spec.uav_id

    @property
    def autonomous(self) -> bool:
        """In offboard (PX4) or guided (ArduPilot): follows the companion's commands."""
        return self.mode == self.flavour.autonomous

    @property
    def copter(self) -> bool:
        return self.flavour.airframe == "copter"

    def altitude_m(self, now_s: float) -> float:
        """Height above home: a plane flies at flight_alt once armed; a copter climbs in its
        takeoff and stays at the altitude it reached."""
        if not self.armed:
            return 0.0
        if not self.copter:
            return self.link.flight_alt_m
        if self.takeoff is None:
            return 0.0
        if self.landing is not None:
            start_s, from_m = self.landing
            return max(0.0, from_m - max(0.0, now_s - start_s) * LAND_RATE_MPS)
        start_s, alt_m = self.takeoff
        return min(alt_m, max(0.0, now_s - start_s) * CLIMB_RATE_MPS)

    def landed_state(self, now_s: float) -> int:
        """MAV_LANDED_STATE: ON_GROUND 1, IN_AIR 2, TAKEOFF 3."""
        if not self.armed:
            return ids.MAV_LANDED_STATE_ON_GROUND
        if not self.copter:
            return ids.MAV_LANDED_STATE_IN_AIR
        if self.takeoff is None:
            return ids.MAV_LANDED_STATE_ON_GROUND
        if self.landing is not None:
            return ids.MAV_LANDED_STATE_LANDING
        if self.altitude_m(now_s) < self.takeoff[1] - 1e-9:
            return ids.MAV_LANDED_STATE_TAKEOFF
        return ids.MAV_LANDED_STATE_IN_AIR

    def flies_commands(self, now_s: float) -> bool:
        """Armed, in the companion's mode and in the air: heading commands are flown."""
        return (
            self.armed
            and self.autonomous
            and self.landed_state(now_s) == ids.MAV_LANDED_STATE_IN_AIR
        )

    def moving(self, now_s: float) -> bool:
        """Whether the world moves the vehicle at its speed: a plane always when armed; a
        copter only on a fresh setpoint in the companion's mode (else it hovers)."""
        if not self.copter:
            return self.armed
        if not self.flies_commands(now_s) or self.commanded_heading_rad is None:
            return False
        timeout = GUID_TIMEOUT_S if self.autopilot == "ardupilot" else SETPOINT_TIMEOUT_S
        return now_s - self.last_setpoint_s <= timeout + TIME_TOLERANCE_S

    # ------------------------------------------------------------------ messages out

    def heartbeat(self) -> Any:
        base = ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= ids.MAV_MODE_FLAG_SAFETY_ARMED
        if self.autonomous:
            base |= ids.MAV_MODE_FLAG_GUIDED_ENABLED
        status = ids.MAV_STATE_ACTIVE if self.armed else ids.MAV_STATE_STANDBY
        if self.failsafe:
            status = ids.MAV_STATE_CRITICAL
        return self.mav.MAVLink_heartbeat_message(
            self.flavour.mav_type,
            ids.MAV_AUTOPILOT[self.autopilot],
            base,
            self.flavour.modes[self.mode],
            status,
            3,
        )

    def _statustext(self, severity: int, text: str) -> Any:
        return self.mav.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0)

    def autopilot_version(self) -> Any:
        caps = 8192 | 8 | 128 | 2 | 4  # MAVLINK2, COMMAND_INT, SET_POSITION_TARGET_LOCAL_NED, ...
        return self.mav.MAVLink_autopilot_version_message(
            caps, 0x01000000, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, self.sysid, [0] * 18
        )

    def home_position(self) -> Any:
        """HOME_POSITION: where the vehicle was switched on (its own start), which is also the
        origin of its local frame."""
        lat, lon, alt = self.datum.to_geodetic(*self.origin_m)
        return self.mav.MAVLink_home_position_message(
            int(round(lat * 1e7)),
            int(round(lon * 1e7)),
            int(round(alt * 1000)),
            0.0,
            0.0,
            0.0,
            [1.0, 0.0, 0.0, 0.0],
            0.0,
            0.0,
            0.0,
            0,
        )

    def gps_global_origin(self) -> Any:
        """GPS_GLOBAL_ORIGIN: the geodetic point of the vehicle's local (0, 0, 0)."""
        lat, lon, alt = self.datum.to_geodetic(*self.origin_m)
        return self.mav.MAVLink_gps_global_origin_message(
            int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), 0
        )

    def telemetry(
        self, name: str, time_s: float, position_m: Any, heading_rad: float, speed_mps: float
    ) -> Any:
        """One telemetry message of the vehicle's state at world time ``time_s``
        (``position_m`` in the arena frame; LOCAL_POSITION_NED is sent relative to the
        vehicle's own origin, GLOBAL_POSITION_INT through the datum)."""
        ms = int(round(time_s * 1000))
        x, y = float(position_m[0]), float(position_m[1])
        vx_e = speed_mps * math.cos(heading_rad)
        vy_n = speed_mps * math.sin(heading_rad)
        north, east, yaw = encode_pose(x - self.origin_m[0], y - self.origin_m[1], heading_rad)
        alt_m = self.altitude_m(time_s)
        if name == "LOCAL_POSITION_NED":
            return self.mav.MAVLink_local_position_ned_message(
                ms, north, east, -alt_m, vy_n, vx_e, 0.0
            )
        if name == "ATTITUDE":
            return self.mav.MAVLink_attitude_message(ms, 0.0, 0.0, yaw, 0.0, 0.0, 0.0)
        if name == "GLOBAL_POSITION_INT":
            lat, lon, amsl = self.datum.to_geodetic(x, y, alt_m)
            hdg = int(round(math.degrees(heading_to_yaw_rad(heading_rad)) * 100)) % 36000
            return self.mav.MAVLink_global_position_int_message(
                ms,
                int(round(lat * 1e7)),
                int(round(lon * 1e7)),
                int(round(amsl * 1000)),
                int(round(alt_m * 1000)),
                int(round(vy_n * 100)),
                int(round(vx_e * 100)),
                0,
                hdg,
            )
        if name == "EXTENDED_SYS_STATE":
            vtol = 0  # MAV_VTOL_STATE_UNDEFINED
            return self.mav.MAVLink_extended_sys_state_message(vtol, self.landed_state(time_s))
        if name == "SYS_STATUS":
            return self.mav.MAVLink_sys_status_message(
                SENSOR_BITS, SENSOR_BITS, SENSOR_BITS, 100, 16000, 500, 90, 0, 0, 0, 0, 0, 0,
                0, 0, 0,
            )  # fmt: skip
        if name == "SYSTEM_TIME":
            return self.mav.MAVLink_system_time_message(0, ms)  # no GPS time in a mock
        raise KeyError(name)

    def due_streams(self, time_s: float) -> list[str]:
        """The streams whose interval has come round at ``time_s`` (world time)."""
        due = []
        for name, interval in self.intervals_s.items():
            if interval <= 0:
                continue
            nxt = self.next_due_s.get(name, 0.0)
            if time_s + TIME_TOLERANCE_S >= nxt:
                due.append(name)
                self.next_due_s[name] = max(nxt + interval, time_s + interval - 1e-9)
        return due

    # ------------------------------------------------------------------ messages in

    def _ack(self, command: int, result: int, msg: Any) -> Any:
        return self.mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()
        )

    def _for_me(self, msg: Any) -> bool:
        target = getattr(msg, "target_system", 0)
        return target in (0, self.sysid)

    def handle(self, msg: Any, now_s: float) -> list[Any]:
        """React to one message heard at world time ``now_s``; returns the replies."""
        kind = msg.get_type()
        if msg.get_srcComponent() == ids.COMPANION_COMPID and msg.get_srcSystem() == self.sysid:
            self.companion_seen_s = now_s
            if self.failsafe == "companion lost" and kind == "HEARTBEAT":
                self.failsafe = None
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            if not self._for_me(msg):
                return []
            return self._command(msg, now_s)
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            if not self._for_me(msg):
                return []
            return self._setpoint(msg, now_s)
        if kind == "SET_MODE":
            if msg.target_system != self.sysid:
                return []
            return self._set_custom_mode(int(msg.custom_mode), now_s, None, msg)
        if kind == "REQUEST_DATA_STREAM" and self._for_me(msg):
            self._data_stream(int(msg.req_stream_id), float(msg.req_message_rate),
                              bool(msg.start_stop))  # fmt: skip
            return []
        if kind == "PARAM_REQUEST_LIST" and self._for_me(msg):
            return [self._param_value(i) for i in range(len(self.params))]
        if kind == "PARAM_REQUEST_READ" and self._for_me(msg):
            index = int(msg.param_index)
            if index < 0:
                name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else ""
                index = next((i for i, p in enumerate(self.params) if p.name == name), -1)
            return [self._param_value(index)] if 0 <= index < len(self.params) else []
        if kind == "PARAM_SET" and self._for_me(msg):
            name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else ""
            index = next((i for i, p in enumerate(self.params) if p.name == name), -1)
            # Parameters are read-only here: answer with the value kept, as an autopilot does
            # for a value it refuses.
            return [self._param_value(index)] if index >= 0 else []
        if kind == "MISSION_REQUEST_LIST" and self._for_me(msg):
            return [
                self.mav.MAVLink_mission_count_message(
                    msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type
                )
            ]
        return []

    def _data_stream(self, stream_id: int, rate_hz: float, start: bool) -> None:
        """REQUEST_DATA_STREAM (ArduPilot's stream groups): ALL 0, EXTENDED_STATUS 2,
        POSITION 6, EXTRA1 10; rate in Hz, start_stop 0 stops the group."""
        groups = {
            2: ("SYS_STATUS", "EXTENDED_SYS_STATE"),
            6: ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED"),
            10: ("ATTITUDE",),
        }
        names = [n for g in groups.values() for n in g] if stream_id == 0 else groups.get(
            stream_id, ()
        )
        for name in names:
            self.intervals_s[name] = 1.0 / rate_hz if start and rate_hz > 0 else 0.0
            self.next_due_s[name] = 0.0  # a stream asked for starts now

    def _param_value(self, index: int) -> Any:
        p = self.params[index]
        return self.mav.MAVLink_param_value_message(
            p.name.encode(), p.value, 9, len(self.params), index
        )

    def _setpoint(self, msg: Any, now_s: float) -> list[Any]:
        mask = int(msg.type_mask)
        heading = None
        if not mask & ids.TYPE_MASK_IGNORE_YAW and math.isfinite(msg.yaw):
            heading = decode_heading_command(float(msg.yaw), "px4")
        elif not mask & ids.TYPE_MASK_IGNORE_VELOCITY and math.hypot(msg.vx, msg.vy) > 1e-6:
            heading = math.atan2(float(msg.vx), float(msg.vy))  # NED: vx north, vy east
        if heading is None or msg.coordinate_frame not in (1, 7):  # LOCAL_NED, LOCAL_OFFSET_NED
            return []
        if self.flavour.heading_by_command:
            return []  # ArduPlane GUIDED steers by MAV_CMD_GUIDED_CHANGE_HEADING only
        self.last_setpoint_s = now_s
        self.setpoint_heading_rad = heading
        self.setpoint_time_ms = int(msg.time_boot_ms)
        if self.autonomous:
            self.commanded_heading_rad = heading
        return []

    def _command(self, msg: Any, now_s: float) -> list[Any]:
        cmd = int(msg.command)
        p1, p2, p3, p4 = (float(getattr(msg, f"param{i}")) for i in range(1, 5))
        if cmd == ids.MAV_CMD_COMPONENT_ARM_DISARM:
            if p1 not in (0.0, 1.0):
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            arm = p1 == 1.0
            if arm and not self.armed and now_s < self.ready_after_s:
                return [self._ack(cmd, ids.MAV_RESULT_TEMPORARILY_REJECTED, msg),
                        self._statustext(4, "PreArm: Need Position Estimate")]  # fmt: skip
            out = [self._ack(cmd, ids.MAV_RESULT_ACCEPTED, msg)]
            if arm != self.armed:
                self.armed = arm
                out.append(self._statustext(6, "Armed" if arm else "Disarmed"))
                if not arm:
                    self.mode = self.flavour.hold
                    self.commanded_heading_rad = None
                    self.takeoff = self.landing = None
            return out
        if cmd == ids.MAV_CMD_NAV_TAKEOFF:
            return [self._ack(cmd, self._take_off(msg, now_s), msg)]
        if cmd == ids.MAV_CMD_DO_SET_MODE:
            if not int(p1) & ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            if self.autopilot == "px4":
                custom = int(p2) << 16 | int(p3) << 24
            else:
                custom = int(p2)
            return self._set_custom_mode(custom, now_s, cmd, msg)
        if cmd == ids.MAV_CMD_GUIDED_CHANGE_HEADING:
            if self.copter and self.autopilot == "ardupilot":
                return [self._ack(cmd, ids.MAV_RESULT_UNSUPPORTED, msg)]
            if self.autopilot != "ardupilot" or not self.autonomous:
                return [self._ack(cmd, ids.MAV_RESULT_FAILED, msg)]
            if not (0.0 <= p2 < 360.0) or not math.isfinite(p2):
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            self.commanded_heading_rad = decode_heading_command(p2, "ardupilot")
            self.last_setpoint_s = now_s
            # param3: the largest lateral acceleration for the turn (m/s^2): rate = a / V. A
            # value at or above V x the vehicle's own rate leaves that rate in force.
            accel = p3 if math.isfinite(p3) and p3 > 0 else 0.0
            own = math.radians(self.spec.turn_rate_deg_s) if self.spec.turn_rate_deg_s else math.inf
            rate = accel / self.spec.speed_mps
            unlimited = rate >= own * (1 - 1e-6) or accel >= ids.UNLIMITED_LATERAL_ACCEL_MPS2
            self.turn_rate_limit_rad_s = None if unlimited else max(rate, 1e-3)
            return [self._ack(cmd, ids.MAV_RESULT_ACCEPTED, msg)]
        if cmd == ids.MAV_CMD_CONDITION_YAW:
            if not self.autonomous:
                return [self._ack(cmd, ids.MAV_RESULT_FAILED, msg)]
            if not math.isfinite(p1) or not 0.0 <= p1 <= 360.0:
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            yaw = math.radians(p1)
            if p4 == 1.0:  # relative: param3 -1 counter-clockwise, 1 clockwise
                current = self.commanded_heading_rad
                base = 0.0 if current is None else heading_to_yaw_rad(current)
                yaw = base + (-1.0 if p3 < 0 else 1.0) * yaw
            self.commanded_heading_rad = decode_heading_command(yaw, "px4")
            self.last_setpoint_s = now_s
            return [self._ack(cmd, ids.MAV_RESULT_ACCEPTED, msg)]
        if cmd in (ids.MAV_CMD_REQUEST_MESSAGE, ids.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
                   ids.MAV_CMD_GET_HOME_POSITION):
            wanted = int(p1) if cmd == ids.MAV_CMD_REQUEST_MESSAGE else (
                148 if cmd == ids.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES else 242
            )
            reply = self._requested(wanted)
            if reply is None:
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            return [self._ack(cmd, ids.MAV_RESULT_ACCEPTED, msg), reply]
        if cmd == ids.MAV_CMD_SET_MESSAGE_INTERVAL:
            name = STREAM_IDS.get(int(p1))
            if name is None:
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            self.next_due_s[name] = 0.0  # a stream asked for starts now (a lost first sample
            # is sent again when the request is repeated)
            if p2 == -1:
                self.intervals_s[name] = 0.0
            elif p2 == 0:
                self.intervals_s[name] = STREAMS[name]
            elif p2 > 0:
                self.intervals_s[name] = p2 / 1e6
            else:
                return [self._ack(cmd, ids.MAV_RESULT_DENIED, msg)]
            return [self._ack(cmd, ids.MAV_RESULT_ACCEPTED, msg)]
        return [self._ack(cmd, ids.MAV_RESULT_UNSUPPORTED, msg)]

    def _take_off(self, msg: Any, now_s: float) -> int:
        """MAV_CMD_NAV_TAKEOFF: a copter, armed and on the ground (ArduCopter: in GUIDED),
        climbs to param7 (COMMAND_INT: z) metres above home; PX4 flies it in its TAKEOFF mode
        and then holds."""
        if not self.copter:
            return ids.MAV_RESULT_UNSUPPORTED
        alt = float(msg.param7 if msg.get_type() == "COMMAND_LONG" else msg.z)
        if not math.isfinite(alt) or alt <= 0.0:
            alt = self.link.flight_alt_m
        if not self.armed or self.landed_state(now_s) != ids.MAV_LANDED_STATE_ON_GROUND:
            return ids.MAV_RESULT_FAILED
        if self.autopilot == "ardupilot" and not self.autonomous:
            return ids.MAV_RESULT_FAILED
        self.takeoff = (now_s, alt)
        if self.autopilot == "px4":
            self.mode = "takeoff"
        return ids.MAV_RESULT_ACCEPTED

    def _requested(self, message_id: int) -> Any | None:
        if message_id == 148:
            return self.autopilot_version()
        if message_id == 242:
            return self.home_position()
        if message_id == 49:
            return self.gps_global_origin()
        if message_id == 0:
            return self.heartbeat()
        return None

    def _set_custom_mode(self, custom: int, now_s: float, cmd: int | None, msg: Any) -> list[Any]:
        names = {v: k for k, v in self.flavour.modes.items()}
        name = names.get(custom)
        out: list[Any] = []
        # A stream of at least 2 Hz: the newest setpoint at most 0.5 s old.
        streaming = now_s - self.last_setpoint_s <= OFFBOARD_STREAM_WINDOW_S + TIME_TOLERANCE_S
        if name is None:
            result = ids.MAV_RESULT_DENIED
        elif name == self.flavour.autonomous and now_s < self.ready_after_s:
            # No GUIDED / OFFBOARD before the position estimate is ready.
            result = ids.MAV_RESULT_TEMPORARILY_REJECTED
            out.append(self._statustext(4, "Mode change failed: need position estimate"))
        elif name == self.flavour.autonomous and self.autopilot == "px4" and not streaming:
            # PX4 refuses offboard unless setpoints already arrive faster than 2 Hz.
            result = ids.MAV_RESULT_TEMPORARILY_REJECTED
        else:
            result = ids.MAV_RESULT_ACCEPTED
            if name != self.mode:
                self.mode = name
                out.append(self._statustext(6, f"Mode {name.upper()}"))
                if name == "land" and self.copter and self.armed and self.takeoff is not None:
                    self.landing = (now_s, self.altitude_m(now_s))
            if self.autonomous:
                self.failsafe = None
                if self.autopilot == "px4" and self.setpoint_heading_rad is not None:
                    self.commanded_heading_rad = self.setpoint_heading_rad
        if cmd is not None:
            out.insert(0, self._ack(cmd, result, msg))
        return out

    # ------------------------------------------------------------------ failsafes

    def check_failsafes(self, now_s: float) -> list[Any]:
        """Called every physics step: a PX4 takeoff done -> hold; offboard setpoints lost -> hold
        (PX4); companion silent for 3 s -> loiter (both). Returns STATUSTEXTs to send."""
        if self.mode == "takeoff" and self.landed_state(now_s) == ids.MAV_LANDED_STATE_IN_AIR:
            self.mode = self.flavour.hold
            return [self._statustext(6, "Takeoff done, HOLD")]
        if self.landing is not None and self.altitude_m(now_s) <= 0.0:
            self.armed, self.takeoff, self.landing = False, None, None
            self.mode = self.flavour.hold
            self.commanded_heading_rad = None
            return [self._statustext(6, "Landed, disarmed")]
        if not self.armed or not self.autonomous:
            return []
        reason = None
        if self.companion_seen_s is not None and (
            now_s - self.companion_seen_s > COMPANION_TIMEOUT_S + TIME_TOLERANCE_S
        ):
            reason = "companion lost"
        elif self.autopilot == "px4" and (
            now_s - self.last_setpoint_s > SETPOINT_TIMEOUT_S + TIME_TOLERANCE_S
        ):
            reason = "offboard setpoints lost"
        if reason is None:
            return []
        self.failsafe = reason
        self.mode = self.flavour.hold
        self.commanded_heading_rad = None
        return [self._statustext(2, f"Failsafe: {reason}, {self.mode}")]
