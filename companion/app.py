"""The companion app of one UAV: tracks in, planner and policy, heading setpoints out.

Tasks (one asyncio.TaskGroup): a 1 Hz HEARTBEAT as component 191 to the autopilot and to the
ground-station service; a setpoint streamer that resends the latest setpoint at 5 Hz; and the
control loop: wait for the vehicle, ask for the telemetry it needs, then decide at every
UAVTRACK_WORLD_TICK the ground station forwards.

The pilot always wins (companion/engagement.py): the companion commands its vehicle only while
it is armed, in the air and in the companion's mode (PX4 OFFBOARD, ArduPilot GUIDED), and it
never arms, takes off or changes mode by itself, unless it was started with ``--auto-engage``
(simulation): then it arms, takes a copter off to the flight altitude, switches the mode and
does so again after a failsafe. Every change of engagement is logged and said to the GCS in a
STATUSTEXT (through the autopilot, which routes it). On a stop (SIGINT / SIGTERM), at the end of
a simulated run or on a fatal error, a vehicle the companion is flying is handed back in PX4
AUTO.LOITER / ArduPilot LOITER, the ACK checked. A decision builds the same
snapshot as the in-process simulator (planner/sim/simulator.py ``build_snapshot``: the team from the
telemetry fields, the fused track history) and runs the same policy code in a worker thread, so
the event loop never blocks. Every policy computes the whole team's joint action from the shared
snapshot; this companion flies its own part.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from planner.tactics import search
from planner.tactics.actions import safe_action_toward
from planner.config import Scenario
from planner.world.geometry import WorldMap
from planner.world.kinematics import wrap_angle_rad
from planner.sim.policy import Policy
from planner.tactics.safety import enforce_safety
from planner.sim.simulator import build_snapshot
from planner.sim.snapshot import TrackHistory
from planner.wire import decode_pose, encode_heading_command, encode_pose, heading_to_yaw_rad
from companion.engagement import Engagement, VehicleReport, airborne, engagement
from uavtrack.link import ids
from uavtrack.link.datum import Datum
from uavtrack.link.ids import Flavour
from uavtrack.link.signing import Signing
from uavtrack.link.endpoint import Endpoint, LinkUrl
from uavtrack.link.silence import SilentWindow, counts_since, why_silent
from uavtrack.service import UNSIGNED_WARNING, freeze_long_lived, log_link_stats, repeat_until

log = logging.getLogger("companion")

ACK_TIMEOUT_S = 0.5
ACK_RETRIES = 3
STREAM_PERIOD_S = 0.2
#: How long a tick from the vehicle waits for the ground station's tick of the same step.
GS_WAIT_S = 2.0
VEHICLE_SILENT_S = 3.0
WAIT_REPORT_S = 5.0
#: Telemetry the companion asks its vehicle for (message id: interval in microseconds).
STREAMS_US = {33: 100_000, 30: 100_000, 245: 500_000}
#: How often the companion reports its own pose to the ground station (wall s).
REPORT_PERIOD_S = 0.2
#: Free-running: a teammate's pose older than this (wall s) leaves it out of the plan.
TEAMMATE_SILENT_S = 3.0
#: How often the stream requests are repeated until position and attitude arrive (wall s).
STREAM_REQUEST_PERIOD_S = 2.0
#: A refused engagement step: how long to wait for the vehicle's STATUSTEXT saying why, and the
#: whole pause before trying again (wall s).
REFUSAL_TEXT_WAIT_S = 0.2
REFUSAL_PAUSE_S = 0.5
#: ArduPilot's REQUEST_DATA_STREAM ids and rates (Hz): POSITION, EXTRA1 (attitude), EXTENDED_STATUS.
ARDUPILOT_DATA_STREAMS = {6: 10, 10: 10, 2: 2}


@dataclass
class VehicleView:
    """What the companion knows of its own autopilot."""

    heartbeat: Any = None
    heard_wall_s: float = -math.inf
    pose_time_s: float = 0.0
    pose: tuple[float, float, float] | None = None
    acks: dict[int, int] = field(default_factory=dict)
    ack_event: asyncio.Event = field(default_factory=asyncio.Event)
    report: VehicleReport = field(default_factory=VehicleReport)
    attitude_heard: bool = False
    #: The vehicle's recent STATUSTEXT warnings (wall s, text), newest last: why it refused.
    warnings: deque[tuple[float, str]] = field(default_factory=lambda: deque(maxlen=8))
    #: Wall time the last command was sent.
    commanded_wall_s: float = -math.inf
    #: Senders other than the vehicle's autopilot heard on its link since :attr:`heard_wall_s`
    #: was last checked (the silence diagnosis).
    others: set[tuple[int, int]] = field(default_factory=set)

    @property
    def armed(self) -> bool:
        return bool(self.report.armed)


class CompanionApp:
    def __init__(
        self,
        scenario: Scenario,
        sysid: int,
        policy: Policy,
        vehicle_url: LinkUrl,
        groundstation_url: LinkUrl,
        signing_key: bytes | None = None,
        auto_engage: bool = False,
        give_up_after_s: float = 120.0,
    ) -> None:
        self.scenario = scenario
        self.signing_key = signing_key
        self.sysid = sysid
        self.index = [u.uav_id for u in scenario.uavs].index(sysid)
        self.spec = scenario.uavs[self.index]
        self.policy = policy
        self.vehicle_url = vehicle_url
        self.gs_url = groundstation_url
        self.flavour = Flavour(scenario.link.autopilot, scenario.link.airframe)
        self.auto_engage = auto_engage
        #: Free-running: engaged with no new track for this long (wall s), the companion can no
        #: longer plan: it hands the vehicle back and exits (status 1).
        self.give_up_after_s = give_up_after_s
        self.exit_code = 0
        self.state = Engagement(False, "no HEARTBEAT from the vehicle yet")
        self.map = WorldMap.from_scenario(scenario)
        self.datum = Datum.of(scenario.link)
        #: Decisions on the world's lockstep ticks (HIL, ``uavtrack demo``) once one is heard;
        #: until then, every dt_s on this computer's own clock.
        self.lockstep = False
        #: Free-running: each teammate's latest pose from the ground station's team picture,
        #: with the wall time it came; and the track clock (newest track time, wall time).
        self.team_latest: dict[int, tuple[Any, float]] = {}
        self.track_clock: tuple[float, float] | None = None
        self.reported_wall_s = -math.inf
        self.no_track_said_wall_s = -math.inf
        self.target_ids = tuple(t.target_id for t in scenario.targets)
        self.history = TrackHistory(
            self.target_ids, scenario.algorithm.dt_o_s, scenario.time.physics_dt_s
        )
        self.vehicle = VehicleView()
        self.vehicle_link: Endpoint | None = None
        self.gs_link: Endpoint | None = None
        #: time_usec -> {sysid: member message}
        self.team: dict[int, dict[int, Any]] = {}
        self.last_pose: dict[int, tuple[float, float, float]] = {
            u.uav_id: (u.position_m[0], u.position_m[1], math.radians(u.heading_deg))
            for u in scenario.uavs
        }
        self.ticks: asyncio.Queue[Any] = asyncio.Queue()
        #: The newest step the ground station has ticked, and an event for its next tick.
        self.gs_step = -1
        self.gs_event = asyncio.Event()
        self.member_status: dict[int, int] = {}
        #: World time of each UAV's last known pose (the team picture, or our own telemetry).
        self.pose_time_s: dict[int, float] = {}
        self.in_plan: dict[int, bool] = {}
        self.stale = False
        self.vehicle_silent = False
        #: The vehicle link's counters when the vehicle was last seen heard, and the reason
        #: last given for its silence (said again only when it changes).
        self.heard_counts: dict[str, int] = {}
        self.silence_said: str | None = None
        #: Why the last engagement step failed (--auto-engage), for the give-up message.
        self.last_refusal = ""
        self.handing_back = False
        self.foreign_systems: set[int] = set()
        self.engaged_since_wall_s: float | None = None
        #: ArduPilot: the tick to answer once the vehicle acknowledges this step's heading.
        self.pending_ack: Any = None
        self.setpoint: Any = None
        self.policy_seed: int | None = None
        self.decisions = 0
        #: Long-lived objects left out of the garbage collector's passes (after the first plan).
        self.frozen = False
        #: The (state, target) last told to the GCS in a STATUSTEXT.
        self.said_plan: tuple[str, str | None] | None = None
        self.safety_replacements = 0
        self.done = asyncio.Event()

    # ------------------------------------------------------------------ links

    async def open(self) -> None:
        key = self.signing_key
        self.vehicle_link = await Endpoint.open(
            f"vehicle {self.sysid}", self.vehicle_url, self._on_vehicle,
            signing=Signing.optional(key, 6),
        )  # fmt: skip
        self.gs_link = await Endpoint.open(
            "groundstation", self.gs_url, self._on_groundstation,
            signing=Signing.optional(key, 7),
        )  # fmt: skip
        log.info(
            "UAV %d: vehicle link %s, ground station %s, policy %s",
            self.sysid, self.vehicle_url, self.gs_url, self.policy.name,
        )

    async def close(self) -> None:
        """Close both links, the last frames delivered first (Endpoint.aclose)."""
        for ep in (self.vehicle_link, self.gs_link):
            if ep is not None:
                await ep.aclose()

    def _send_vehicle(self, msg: Any) -> bool:
        assert self.vehicle_link is not None
        return self.vehicle_link.send(msg, self.sysid, ids.COMPANION_COMPID)

    def _on_vehicle(self, msg: Any, addr: Any) -> None:
        sender = (msg.get_srcSystem(), msg.get_srcComponent())
        if sender != (self.sysid, ids.AUTOPILOT_COMPID):
            self.vehicle.others.add(sender)
        if msg.get_srcComponent() != ids.AUTOPILOT_COMPID:
            return
        if msg.get_srcSystem() != self.sysid:
            other = msg.get_srcSystem()
            if msg.get_type() == "HEARTBEAT" and other not in self.foreign_systems:
                self.foreign_systems.add(other)
                log.warning(
                    "heard system %d on this link (%s), expected %d: is this the right vehicle?"
                    " (--sysid must be its SYSID_THISMAV / MAV_SYS_ID); ignoring system %d",
                    other, self.vehicle_url, self.sysid, other,
                )  # fmt: skip
            return
        assert self.vehicle_link is not None
        if self.vehicle_url.mode == "udpin":
            self.vehicle_link.peer = addr
        kind = msg.get_type()
        v = self.vehicle
        v.heard_wall_s = time.monotonic()
        if kind == "HEARTBEAT":
            v.heartbeat = msg
            v.report = replace(
                v.report,
                armed=bool(msg.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED),
                custom_mode=int(msg.custom_mode),
            )
            self._update_engagement()
        elif kind == "EXTENDED_SYS_STATE":
            v.report = replace(v.report, landed_state=int(msg.landed_state))
            self._update_engagement()
        elif kind == "GLOBAL_POSITION_INT":
            v.report = replace(v.report, relative_alt_m=msg.relative_alt / 1000.0)
            self._update_engagement()
            # The team's one map: the global position through the datum (each vehicle's local
            # frame has its own origin).
            x, y, _ = self.datum.to_arena(msg.lat / 1e7, msg.lon / 1e7, msg.alt / 1000.0)
            yaw = v.pose[2] if v.pose else math.radians(self.spec.heading_deg)
            v.pose = (x, y, yaw)
            v.pose_time_s = msg.time_boot_ms / 1000.0
            self._report_pose()
        elif kind == "COMMAND_ACK" and msg.target_system in (0, self.sysid):
            v.acks[int(msg.command)] = int(msg.result)
            v.ack_event.set()
            if (
                int(msg.command) == ids.MAV_CMD_GUIDED_CHANGE_HEADING
                and self.pending_ack is not None
            ):
                # The vehicle has this step's heading (or refused it: out of GUIDED, the
                # pilot's): now the step may be answered.
                tick, self.pending_ack = self.pending_ack, None
                self._send_vehicle(self._lockstep_ack(tick))
        elif kind == "ATTITUDE":
            v.attitude_heard = True
            if v.pose is not None:
                v.pose = (v.pose[0], v.pose[1], decode_pose(0.0, 0.0, msg.yaw)[2])
        elif kind == "STATUSTEXT":
            log.info("vehicle %d says: %s", self.sysid, msg.text)
            if msg.severity <= ids.MAV_SEVERITY_WARNING:
                v.warnings.append((v.heard_wall_s, str(msg.text)))
        elif kind == "UAVTRACK_WORLD_TICK":
            self.ticks.put_nowait(msg)

    def _on_groundstation(self, msg: Any, addr: Any) -> None:
        if msg.get_srcSystem() != ids.GROUNDSTATION_SYSID:
            return
        kind = msg.get_type()
        if kind == "UAVTRACK_TRACK":
            i = int(msg.target_index)
            values = [msg.x, msg.y, msg.vx, msg.vy, *msg.covariance]
            if i >= len(self.target_ids) or not all(math.isfinite(x) for x in values):
                return
            cov = np.zeros((4, 4))
            cov[np.triu_indices(4)] = msg.covariance
            cov = cov + np.triu(cov, 1).T
            self.history.append(
                self.target_ids[i],
                msg.time_usec / 1e6,
                np.array([msg.x, msg.y, msg.vx, msg.vy]),
                cov,
            )
            newest = self.track_clock[0] if self.track_clock else -math.inf
            if msg.time_usec / 1e6 >= newest:
                self.track_clock = (msg.time_usec / 1e6, time.monotonic())
        elif kind == "UAVTRACK_TEAM_MEMBER":
            values = (msg.north, msg.east, msg.yaw)
            if all(math.isfinite(x) for x in values):
                self.team.setdefault(int(msg.time_usec), {})[int(msg.member_sysid)] = msg
                self.team_latest[int(msg.member_sysid)] = (msg, time.monotonic())
        elif kind == "UAVTRACK_WORLD_TICK":
            self.gs_step = max(self.gs_step, int(msg.step))
            self.gs_event.set()
            self.ticks.put_nowait(msg)

    # ------------------------------------------------------------------ periodic senders

    async def heartbeats(self) -> None:
        gs = self.gs_link
        assert self.vehicle_link is not None and gs is not None
        hb = self.vehicle_link.mav.MAVLink_heartbeat_message(
            ids.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 0, ids.MAV_STATE_ACTIVE, 3
        )

        def beat() -> None:
            self._send_vehicle(hb)
            gs.send(hb, self.sysid, ids.COMPANION_COMPID)

        await repeat_until(self.done, 1.0, beat)

    async def streamer(self) -> None:
        """Resend the latest setpoint at 5 Hz while it may go out (PX4 drops offboard without
        a stream, and refuses the switch into it unless setpoints already arrive)."""

        def resend() -> None:
            if self.setpoint is not None and self._may_send_setpoint():
                self._send_vehicle(self.setpoint)

        await repeat_until(self.done, STREAM_PERIOD_S, resend)

    def _may_send_setpoint(self) -> bool:
        """Engaged; or, on PX4, armed and in the air but not in OFFBOARD: PX4 ignores offboard
        setpoints outside OFFBOARD, and accepts the pilot's switch into it only while they
        stream. ArduPilot gets nothing outside GUIDED."""
        if self.state.engaged:
            return True
        report = self.vehicle.report
        return (
            self.flavour.autopilot == "px4"
            and bool(report.armed)
            and airborne(report, self.scenario.link.flight_alt_m) is True
        )

    # ------------------------------------------------------------------ engagement

    def _update_engagement(self) -> None:
        """Re-judge engagement from what the vehicle last said; log and say every change."""
        new = engagement(self.vehicle.report, self.flavour, self.scenario.link.flight_alt_m)
        old, self.state = self.state, new
        if new.engaged and not old.engaged:
            log.info("vehicle %d: engaged (armed, in the air, in %s): commanding", self.sysid,
                     self.flavour.autonomous.upper())  # fmt: skip
            self._say(ids.MAV_SEVERITY_NOTICE, f"engaged in {self.flavour.autonomous.upper()}")
        elif old.engaged and not new.engaged and self.handing_back:
            pass  # hand_back says it
        elif old.engaged and not new.engaged:
            log.warning("vehicle %d: not commanding any more: %s (the pilot or a failsafe has"
                        " it); still planning", self.sysid, new.reason)  # fmt: skip
            self._say(ids.MAV_SEVERITY_WARNING, f"paused: {new.reason}")
        elif new.reason != old.reason and not new.engaged:
            log.info("vehicle %d: waiting to be engaged: %s", self.sysid, new.reason)

    def _say(self, severity: int, text: str) -> None:
        """A STATUSTEXT to the GCS: through the autopilot (which routes it to its GCS link) and
        to the ground-station service."""
        assert self.vehicle_link is not None and self.gs_link is not None
        body = f"uavtrack {self.sysid}: {text}".encode()[:50]
        msg = self.vehicle_link.mav.MAVLink_statustext_message(severity, body, 0, 0)
        self._send_vehicle(msg)
        self.gs_link.send(msg, self.sysid, ids.COMPANION_COMPID)

    def _report_pose(self) -> None:
        """This UAV's pose in the team's frame, to the ground station (at most every
        REPORT_PERIOD_S): on a real clock the team picture is made of these reports. Status bits
        as in the picture: 1 armed, 2 commanded by its companion."""
        now = time.monotonic()
        v = self.vehicle
        if v.pose is None or self.gs_link is None or now - self.reported_wall_s < REPORT_PERIOD_S:
            return
        self.reported_wall_s = now
        north, east, yaw = encode_pose(*v.pose)
        status = (1 if v.armed else 0) | (2 if self.state.engaged else 0)
        msg = self.gs_link.mav.MAVLink_uavtrack_team_member_message(
            int(round(v.pose_time_s * 1e6)), self.sysid, 1, north, east, yaw, status
        )
        self.gs_link.send(msg, self.sysid, ids.COMPANION_COMPID)

    # ------------------------------------------------------------------ commands

    def _setpoint_message(self, heading_rad: float, time_s: float) -> Any:
        assert self.vehicle_link is not None
        mav = self.vehicle_link.mav
        if not self.flavour.heading_by_command:
            # PX4 (any airframe) and ArduCopter: velocity at the fixed speed V + yaw, in NED,
            # which means the same on every vehicle whatever its local origin.
            v = self.spec.speed_mps
            return mav.MAVLink_set_position_target_local_ned_message(
                int(round(time_s * 1000)),
                self.sysid,
                ids.AUTOPILOT_COMPID,
                1,  # MAV_FRAME_LOCAL_NED
                ids.TYPE_MASK_VELOCITY_YAW,
                0.0, 0.0, 0.0,
                v * math.sin(heading_rad), v * math.cos(heading_rad), 0.0,
                0.0, 0.0, 0.0,
                encode_heading_command(heading_rad, "px4"),
                0.0,
            )  # fmt: skip
        # param3: the lateral acceleration of the vehicle's own turn rate (never 0: ArduPlane
        # would barely turn).
        rate = self.spec.turn_rate_deg_s
        accel = (
            self.spec.speed_mps * math.radians(rate) * 1.001
            if rate
            else ids.UNLIMITED_LATERAL_ACCEL_MPS2
        )
        return mav.MAVLink_command_int_message(
            self.sysid, ids.AUTOPILOT_COMPID, 0, ids.MAV_CMD_GUIDED_CHANGE_HEADING, 0, 0,
            1.0, encode_heading_command(heading_rad, "ardupilot"), accel, 0.0, 0, 0, 0.0,
        )  # fmt: skip

    async def command(self, command: int, *params: float) -> int | None:
        """COMMAND_LONG with retries (confirmation counts up); the ACK's result, or None."""
        assert self.vehicle_link is not None
        p = [*params, *([0.0] * (7 - len(params)))]
        self.vehicle.commanded_wall_s = time.monotonic()
        for attempt in range(ACK_RETRIES):
            self.vehicle.acks.pop(command, None)
            self.vehicle.ack_event.clear()
            self._send_vehicle(
                self.vehicle_link.mav.MAVLink_command_long_message(
                    self.sysid, ids.AUTOPILOT_COMPID, command, attempt, *p
                )
            )
            deadline = time.monotonic() + ACK_TIMEOUT_S
            while command not in self.vehicle.acks and time.monotonic() < deadline:
                try:
                    await asyncio.wait_for(
                        self.vehicle.ack_event.wait(), deadline - time.monotonic()
                    )
                except TimeoutError:
                    break
                self.vehicle.ack_event.clear()
            if command in self.vehicle.acks:
                return self.vehicle.acks[command]
        return None

    async def set_mode(self, name: str) -> int | None:
        """MAV_CMD_DO_SET_MODE to the flavour's mode ``name``; on ACCEPTED the mode counts at
        once (the vehicle's own ACK), before its next HEARTBEAT shows it."""
        result = await self.command(ids.MAV_CMD_DO_SET_MODE, *self.flavour.set_mode_params(name))
        if result == ids.MAV_RESULT_ACCEPTED:
            self.vehicle.report = replace(self.vehicle.report, custom_mode=self.flavour.modes[name])
            self._update_engagement()
        return result

    def request_streams(self) -> None:
        """Ask for position, attitude and landed state: ArduPilot streams nothing until asked.
        SET_MESSAGE_INTERVAL per message (both autopilots), and REQUEST_DATA_STREAM, which
        ArduPilot also honours. Sent without waiting: repeated until the telemetry comes."""
        assert self.vehicle_link is not None
        mav = self.vehicle_link.mav
        for message_id, interval_us in STREAMS_US.items():
            self._send_vehicle(mav.MAVLink_command_long_message(
                self.sysid, ids.AUTOPILOT_COMPID, ids.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                float(message_id), float(interval_us), 0, 0, 0, 0, 0,
            ))  # fmt: skip
        if self.flavour.autopilot == "ardupilot":
            for stream_id, rate_hz in ARDUPILOT_DATA_STREAMS.items():
                self._send_vehicle(mav.MAVLink_request_data_stream_message(
                    self.sysid, ids.AUTOPILOT_COMPID, stream_id, rate_hz, 1
                ))  # fmt: skip

    def _telemetry_complete(self) -> bool:
        return self.vehicle.pose is not None and self.vehicle.attitude_heard

    async def streams(self) -> None:
        """Ask for the telemetry again while position or attitude is missing (a vehicle that
        rebooted has forgotten what it was asked)."""

        def ask() -> None:
            if self.vehicle.heartbeat is not None and not self._telemetry_complete():
                self.request_streams()

        await repeat_until(self.done, STREAM_REQUEST_PERIOD_S, ask)

    # ------------------------------------------------------------------ the control loop

    async def _wait_for_vehicle(self) -> None:
        assert self.vehicle_link is not None
        since = dict(self.vehicle_link.counts)
        started = reported = time.monotonic()
        log.info("waiting for vehicle %d on %s (no HEARTBEAT yet)", self.sysid, self.vehicle_url)
        while self.vehicle.heartbeat is None:
            now = time.monotonic()
            if now - reported >= WAIT_REPORT_S:
                log.warning("waiting for vehicle %d on %s: no HEARTBEAT in %.0f s; %s",
                            self.sysid, self.vehicle_url, now - started,
                            self._why_silent(since))  # fmt: skip
                reported = now
            await asyncio.sleep(0.05)
        hb = self.vehicle.heartbeat
        flavour = Flavour.from_heartbeat(hb, self.flavour)
        if flavour is None:
            log.warning("vehicle %d: unknown autopilot %d; assuming %s", self.sysid,
                        hb.autopilot, self.flavour)
        elif flavour != self.flavour:
            log.info("vehicle %d is %s (the config says %s); flying it as %s", self.sysid,
                     flavour, self.flavour, flavour)
            self.flavour = flavour
        # Nothing can be judged or planned without position, attitude and altitude: ask for
        # them (ArduPilot sends nothing until asked) and wait.
        asked = -math.inf
        reported = time.monotonic()
        while not self._telemetry_complete():
            now = time.monotonic()
            if now - asked >= 1.0:
                self.request_streams()
                asked = now
            if now - reported >= WAIT_REPORT_S:
                log.info("vehicle %d: waiting for its telemetry (GLOBAL_POSITION_INT, ATTITUDE);"
                         " asked for it", self.sysid)  # fmt: skip
                reported = now
            await asyncio.sleep(0.02)
        self._update_engagement()
        # The silence watch counts from here, not from the start (an early bad frame or signing
        # drop must not colour a later diagnosis).
        self.heard_counts = dict(self.vehicle_link.counts)
        self.vehicle.others.clear()
        log.info(
            "vehicle %d heard (%s); it is %s, in %s; %s",
            self.sysid, self.flavour, "armed" if self.vehicle.armed else "disarmed",
            self.flavour.mode_name(int(hb.custom_mode)).upper(),
            "engaging it (--auto-engage)" if self.auto_engage else
            f"waiting for the pilot to arm, take off and switch to "
            f"{self.flavour.autonomous.upper()}",
        )  # fmt: skip

    async def engage(self) -> str:
        """--auto-engage: one pass of what a pilot would do. ArduCopter: GUIDED, arm, take off;
        PX4 copter: arm, take off (PX4 then holds), OFFBOARD once in the air; plane: arm, then
        OFFBOARD / GUIDED (PX4: with setpoints already streaming). Returns ``engaged``,
        ``climbing`` (come back once in the air) or ``refused`` (try again)."""
        fl, report = self.flavour, self.vehicle.report
        copter = fl.airframe == "copter"
        if copter and fl.autopilot == "ardupilot" and not report.armed:
            if fl.mode_name(report.custom_mode or 0) != fl.autonomous:
                if await self._refused(await self.set_mode(fl.autonomous), "mode change"):
                    return "refused"
        if not self.vehicle.report.armed:
            result = await self.command(ids.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            if await self._refused(result, "arm"):
                return "refused"
            self.vehicle.report = replace(self.vehicle.report, armed=True)
            self._update_engagement()
        if copter:
            landed = self.vehicle.report.landed_state
            if landed in (None, ids.MAV_LANDED_STATE_ON_GROUND):
                alt = self.scenario.link.flight_alt_m
                result = await self.command(ids.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan,
                                            math.nan, alt)  # fmt: skip
                if await self._refused(result, "takeoff"):
                    return "refused"
                log.info("vehicle %d: taking off to %.0f m", self.sysid, alt)
                self.vehicle.report = replace(
                    self.vehicle.report, landed_state=ids.MAV_LANDED_STATE_TAKEOFF
                )
                self._update_engagement()
                return "climbing"
            if landed == ids.MAV_LANDED_STATE_TAKEOFF:
                return "climbing"
        if self.state.engaged:
            return "engaged"
        pose = self.vehicle.pose or self.last_pose[self.sysid]
        if self.setpoint is None:
            self.setpoint = self._setpoint_message(pose[2], 0.0)
        if fl.autopilot == "px4":  # PX4 takes OFFBOARD only once setpoints stream (> 2 Hz)
            for _ in range(3):
                self._send_vehicle(self.setpoint)
                await asyncio.sleep(STREAM_PERIOD_S)
        if await self._refused(await self.set_mode(fl.autonomous), "mode change"):
            return "refused"
        return "engaged"

    async def _refused(self, result: int | None, what: str) -> bool:
        """Log a refused (or unanswered) engagement step with the vehicle's own reason, the
        STATUSTEXT it sent with its refusal (e.g. ArduPilot's "PreArm: ..."), and pause."""
        if result == ids.MAV_RESULT_ACCEPTED:
            return False
        await asyncio.sleep(REFUSAL_TEXT_WAIT_S)  # its STATUSTEXT follows the ACK
        said = [t for wall, t in self.vehicle.warnings if wall >= self.vehicle.commanded_wall_s]
        refusal = f"{what} {_outcome(result)}" + (
            f"; the vehicle says: {' / '.join(dict.fromkeys(said))}" if said else ""
        )
        if refusal != self.last_refusal:  # said once, not every half second
            log.warning("vehicle %d: %s; retrying every %.1f s", self.sysid, refusal,
                        REFUSAL_PAUSE_S)  # fmt: skip
        self.last_refusal = refusal
        await asyncio.sleep(REFUSAL_PAUSE_S - REFUSAL_TEXT_WAIT_S)
        return True

    async def _leave_unengaged(self) -> None:
        """Giving up on --auto-engage: a vehicle it armed on the ground is disarmed again (the
        ACK checked); one that is in the air is left to the pilot, and said so."""
        report = self.vehicle.report
        if not report.armed:
            return
        up = airborne(report, self.scenario.link.flight_alt_m)
        if up is False:
            result = await self.command(ids.MAV_CMD_COMPONENT_ARM_DISARM, 0.0)
            if result == ids.MAV_RESULT_ACCEPTED:
                log.warning("vehicle %d: disarmed again (it was armed on the ground)", self.sysid)
                return
            log.error("vehicle %d: left ARMED on the ground: the disarm was %s", self.sysid,
                      _outcome(result))  # fmt: skip
        else:
            log.error("vehicle %d: left ARMED %s in %s: the pilot must take it", self.sysid,
                      "in the air" if up else "(in the air or not: it does not say)",
                      self.flavour.mode_name(report.custom_mode or 0).upper())  # fmt: skip
        self._say(ids.MAV_SEVERITY_WARNING, "gave up engaging; vehicle left armed")

    async def hand_back(self, why: str) -> None:
        """A vehicle the companion is flying goes to PX4 AUTO.LOITER / ArduPilot LOITER, the ACK
        checked; one the pilot has is left alone."""
        if not self.state.engaged:
            log.info("vehicle %d: %s; not commanding it (%s), nothing to hand back", self.sysid,
                     why, self.state.reason)  # fmt: skip
            return
        self.setpoint = None
        self.handing_back = True
        hold = self.flavour.hold
        result = await self.set_mode(hold)
        if result == ids.MAV_RESULT_ACCEPTED:
            log.info("vehicle %d: %s; handed back in %s (accepted)", self.sysid, why,
                     hold.upper())  # fmt: skip
            self._say(ids.MAV_SEVERITY_NOTICE, f"handed back in {hold.upper()}")
        else:
            log.error("vehicle %d: %s; the switch to %s was %s: the pilot must take it", self.sysid,
                      why, hold.upper(), _outcome(result))
            self._say(ids.MAV_SEVERITY_WARNING, f"could not hand back in {hold.upper()}")

    async def control(self) -> None:
        """Decide every dt_s on this computer's clock (free-running: a real vehicle); once the
        world announces its steps with a tick (HIL, ``uavtrack demo``), decide on the ticks
        instead, one decision per step."""
        await self._wait_for_vehicle()
        if self.auto_engage:
            started = time.monotonic()
            while await self.engage() == "refused":
                if time.monotonic() - started > self.give_up_after_s:
                    log.error(
                        "vehicle %d: not engaged after %.0f s of trying (%s); giving up: fix"
                        " what the vehicle reports, or engage it by hand without --auto-engage",
                        self.sysid, time.monotonic() - started, self.last_refusal,
                    )  # fmt: skip
                    await self._leave_unengaged()
                    self.exit_code = 1
                    return
            self.last_refusal = ""
        dt_s = self.scenario.time.dt_s
        reported = time.monotonic()
        next_free = time.monotonic() + dt_s
        decided = -1
        while True:
            wait_s = WAIT_REPORT_S if self.lockstep else max(0.0, next_free - time.monotonic())
            try:
                tick = await asyncio.wait_for(self.ticks.get(), wait_s)
            except TimeoutError:
                if self.lockstep:
                    log.info("waiting for the world's next step (no tick for %.0f s; ground"
                             " station %s, vehicle %s)", time.monotonic() - reported,
                             self.gs_url, self.vehicle_url)  # fmt: skip
                    self._watch_vehicle_link()
                    continue
                next_free = max(next_free + dt_s, time.monotonic())  # behind: no catching up
                self._watch_vehicle_link()
                if self._no_longer_planning():
                    await self.hand_back(f"no new track for {self.give_up_after_s:g} s")
                    self.exit_code = 1
                    return
                await self._re_engage()
                await self.decide_free()
                continue
            if not self.lockstep:
                self.lockstep = True
                self.policy_seed = None  # the world's seed, from its tick
                log.info("the world announces its steps (lockstep): deciding on its ticks")
            while not self.ticks.empty():  # behind (realtime): decide on the newest only
                nxt = self.ticks.get_nowait()
                if nxt.step >= tick.step:
                    tick = nxt
            reported = time.monotonic()
            step = int(tick.step)
            if step >= tick.total_steps:
                log.info(
                    "run complete after %d decisions (%d replaced by the safety layer)",
                    self.decisions, self.safety_replacements,
                )
                await self.hand_back("the simulated run is complete")
                return
            if step <= decided:  # a tick said again (lossy links): answer again
                self._answer(tick)
                continue
            if self.gs_step < step:
                # Only the vehicle's tick has come (the ground station's would have raised
                # gs_step first): the ground station's carries the fresh team picture and
                # follows the tracks, so wait a little for it before deciding without it.
                deadline = time.monotonic() + GS_WAIT_S
                while self.gs_step < step and time.monotonic() < deadline:
                    self.gs_event.clear()
                    try:
                        await asyncio.wait_for(self.gs_event.wait(), deadline - time.monotonic())
                    except TimeoutError:
                        break
            self._watch_vehicle_link()
            await self._re_engage()
            await self.decide(tick, fresh=self.gs_step >= step)
            decided = step

    def _no_longer_planning(self) -> bool:
        """Free-running and engaged, with no new track for give_up_after_s (none since it was
        engaged, or the newest one that old)."""
        if not self.state.engaged:
            self.engaged_since_wall_s = None
            return False
        now = time.monotonic()
        if self.engaged_since_wall_s is None:
            self.engaged_since_wall_s = now
        newest = self.track_clock[1] if self.track_clock else self.engaged_since_wall_s
        quiet = now - max(newest, self.engaged_since_wall_s)
        if quiet > self.give_up_after_s:
            log.error("vehicle %d: no new track from the ground station for %.0f s: the companion"
                      " can no longer plan", self.sysid, quiet)  # fmt: skip
            return True
        return False

    async def _re_engage(self) -> None:
        if self.auto_engage and not self.state.engaged:
            if self.state.reason != "taking off":
                log.warning("vehicle %d: %s (failsafe?); engaging it again (--auto-engage)",
                            self.sysid, self.state.reason)  # fmt: skip
            if await self.engage() != "refused":
                self.last_refusal = ""

    def _watch_vehicle_link(self) -> None:
        """Say when the vehicle falls silent, and why (:func:`why_silent`: what its link saw
        meanwhile); say it again only when the reason changes, and when it is heard again."""
        assert self.vehicle_link is not None
        silent = time.monotonic() - self.vehicle.heard_wall_s > VEHICLE_SILENT_S
        if not silent:
            if self.vehicle_silent:
                log.info("vehicle %d heard again", self.sysid)
            self.heard_counts = dict(self.vehicle_link.counts)
            self.vehicle.others.clear()
            self.silence_said = None
        else:
            why = self._why_silent(self.heard_counts)
            if why != self.silence_said:
                log.warning("vehicle %d silent for %.0f s; %s; still sending, waiting for it",
                            self.sysid, time.monotonic() - self.vehicle.heard_wall_s,
                            why)  # fmt: skip
                self.silence_said = why
        self.vehicle_silent = silent

    def _why_silent(self, since: dict[str, int]) -> str:
        assert self.vehicle_link is not None
        link = self.vehicle_link
        window = SilentWindow(
            counts_since(link.counts, since), frozenset(self.vehicle.others), link.stream_open
        )
        return why_silent(self.vehicle_url, self.sysid, ids.AUTOPILOT_COMPID, window)

    def _lockstep_ack(self, tick: Any) -> Any:
        assert self.vehicle_link is not None
        return self.vehicle_link.mav.MAVLink_uavtrack_lockstep_ack_message(
            tick.time_usec, tick.step
        )

    def _answer(self, tick: Any) -> None:
        """This step's setpoint (only while it may go out), then the lockstep answer (again,
        when a tick is repeated).

        PX4 and ArduCopter: the mock counts the answer only once the setpoint stamped with this
        step's time has arrived. ArduPlane: 43002 is acknowledged, so the answer waits for its
        COMMAND_ACK. A vehicle the companion does not fly needs no setpoint to go on."""
        if self.setpoint is not None and self._may_send_setpoint():
            self._send_vehicle(self.setpoint)
            if self.flavour.heading_by_command and self.state.engaged:
                self.pending_ack = tick
                return
        self._send_vehicle(self._lockstep_ack(tick))

    def _team(self, usec: int, fresh: bool) -> tuple[list[int], list[tuple[float, float, float]]]:
        """Who is in the plan (this UAV, and every teammate whose companion the ground station
        hears) and everybody's pose."""
        sc = self.scenario
        time_s = usec / 1e6
        if fresh:
            # Every picture up to now, oldest first: with lossy links a member may come late.
            for t in sorted(t for t in self.team if t <= usec):
                for sysid, m in self.team.pop(t).items():
                    self.last_pose[sysid] = decode_pose(m.north, m.east, m.yaw)
                    self.pose_time_s[sysid] = t / 1e6
                    self.member_status[sysid] = int(m.status)
        own_time = self.pose_time_s.get(self.sysid, 0.0)
        if self.vehicle.pose is not None and own_time < time_s - 1e-9:
            # Not in this picture (lost, or no ground station): our own telemetry.
            self.last_pose[self.sysid] = self.vehicle.pose
            self.pose_time_s[self.sysid] = self.vehicle.pose_time_s
        in_plan = []
        for u in sc.uavs:
            alive = u.uav_id == self.sysid or bool(self.member_status.get(u.uav_id, 4) & 4)
            self._mark_in_plan(u.uav_id, alive)
            if alive:
                in_plan.append(u.uav_id)
        return in_plan, [self._pose_now(u, time_s) for u in sc.uavs]

    def _pose_now(self, uav: Any, time_s: float) -> tuple[float, float, float]:
        """A UAV's pose at ``time_s``: as heard, flown on straight at its speed if older."""
        x, y, h = self.last_pose[uav.uav_id]
        age = time_s - self.pose_time_s.get(uav.uav_id, time_s)
        if age <= 1e-9:
            return x, y, h
        d = uav.speed_mps * min(age, 5.0)
        return x + d * math.cos(h), y + d * math.sin(h), h

    def _reset_policy(self, seed: int) -> None:
        if self.policy_seed != seed:
            self.policy_seed = seed
            _, policy_seq = np.random.SeedSequence(seed).spawn(2)
            self.policy.reset(self.scenario, np.random.default_rng(policy_seq))

    async def decide(self, tick: Any, fresh: bool) -> None:
        """Lockstep: decide step ``tick.step`` and answer the tick."""
        self._reset_policy(int(tick.seed))
        usec = int(tick.time_usec)
        step = int(tick.step)
        time_s = step * self.scenario.time.dt_s
        in_plan, poses = self._team(usec, fresh)
        await self._decide(step, time_s, in_plan, poses)
        self._answer(tick)

    async def decide_free(self) -> None:
        """Free-running: decide now, on the ground station's track clock (the newest track's
        time plus the wall time since it came), with the newest team picture. No track yet:
        nothing to plan, the vehicle keeps its course."""
        self.team.clear()  # lockstep's pictures by step; here only the newest counts
        if self.track_clock is None:
            now = time.monotonic()
            if now - self.no_track_said_wall_s >= WAIT_REPORT_S:
                log.info("no track from the ground station %s yet; nothing to plan, holding"
                         " course", self.gs_url)  # fmt: skip
                self.no_track_said_wall_s = now
            pose = self.vehicle.pose
            if pose is not None:
                self.setpoint = self._setpoint_message(pose[2], self.vehicle.pose_time_s)
                if self._may_send_setpoint():
                    self._send_vehicle(self.setpoint)
            return
        self._reset_policy(self.policy_seed if self.policy_seed is not None else 0)
        track_s, heard_wall = self.track_clock
        time_s = track_s + (time.monotonic() - heard_wall)
        step = int(time_s // self.scenario.time.dt_s)
        in_plan, poses = self._team_free()
        await self._decide(step, time_s, in_plan, poses)
        if self.setpoint is not None and self._may_send_setpoint():
            self._send_vehicle(self.setpoint)

    def _team_free(self) -> tuple[list[int], list[tuple[float, float, float]]]:
        """Free-running: this UAV from its own telemetry (now), each teammate from its newest
        picture, flown on straight by the wall time since; a teammate silent for
        TEAMMATE_SILENT_S, or whose companion the ground station does not hear, is out."""
        now = time.monotonic()
        in_plan, poses = [], []
        for u in self.scenario.uavs:
            if u.uav_id == self.sysid:
                pose = self.vehicle.pose or self.last_pose[u.uav_id]
                alive = True
            else:
                heard = self.team_latest.get(u.uav_id)
                pose, alive = self.last_pose[u.uav_id], False
                if heard is not None:
                    msg, wall = heard
                    x, y, h = decode_pose(msg.north, msg.east, msg.yaw)
                    d = u.speed_mps * min(now - wall, 5.0)
                    pose = (x + d * math.cos(h), y + d * math.sin(h), h)
                    alive = now - wall <= TEAMMATE_SILENT_S and bool(int(msg.status) & 4)
            self._mark_in_plan(u.uav_id, alive)
            self.last_pose[u.uav_id] = pose
            poses.append(pose)
            if alive:
                in_plan.append(u.uav_id)
        return in_plan, poses

    def _mark_in_plan(self, uav_id: int, alive: bool) -> None:
        if alive != self.in_plan.get(uav_id, True):
            if alive:
                log.info("teammate %d is back in the plan", uav_id)
            else:
                log.warning("teammate %d left the plan (its companion is silent);"
                            " partitioning without it", uav_id)  # fmt: skip
        self.in_plan[uav_id] = alive

    async def _decide(
        self, step: int, time_s: float, in_plan: list[int], poses: list[tuple[float, float, float]]
    ) -> None:
        """The decision of one step, as the in-process simulator makes it; sets the setpoint."""
        assert self.vehicle_link is not None
        sc = self.scenario
        plan_idx = [j for j, u in enumerate(sc.uavs) if u.uav_id in in_plan]
        sub = replace(sc, uavs=tuple(sc.uavs[j] for j in plan_idx))
        me = [sc.uavs[j].uav_id for j in plan_idx].index(self.sysid)
        snap = build_snapshot(sub, self.map, step, time_s, [poses[j] for j in plan_idx],
                              self.history.views())  # fmt: skip
        bystanders = np.array(
            [poses[j][:2] for j in range(len(sc.uavs)) if j not in plan_idx]
        ).reshape(-1, 2)
        ages = [search.track_age_s(t, time_s) for t in snap.tracks]
        stale = len(snap.tracks) < len(self.target_ids) or min(ages) > search.STALE_AFTER_S
        if stale and snap.tracks:
            joint, state, target = self._search(snap, me, time_s), "search", None
        elif stale:
            log.warning("step %d: no track yet; holding course", step)
            joint, state, target = np.zeros(len(snap.uavs)), "no-track", None
        else:
            if self.stale:
                log.info("step %d: tracks are back; planning again", step)
            actions = await asyncio.to_thread(self.policy.decide, snap)
            if not self.frozen:  # the maps and kernels of the first decision are built now
                freeze_long_lived()
                self.frozen = True
            joint = np.asarray(actions, dtype=float).reshape(-1)
            if joint.shape != (len(snap.uavs),) or not np.all(np.isfinite(joint)):
                log.error("step %d: the policy returned %r; holding course", step, joint)
                joint = np.zeros(len(snap.uavs))
            state, target = self._plan()
        self.stale = stale and bool(snap.tracks)
        # The turn limit and the safety layer, exactly as the in-process simulator applies them.
        safe = enforce_safety(snap, joint, sc.time.substeps, bystanders)
        dpsi = float(safe.heading_change_rad[me])
        if safe.replaced[me]:
            self.safety_replacements += 1
            log.warning(
                "step %d: safety layer replaced action %+.0f deg by %+.0f deg (margin %.1f m)",
                step, math.degrees(safe.proposed_rad[me]), math.degrees(dpsi), safe.margin_m[me],
            )  # fmt: skip
        own = poses[self.index]
        heading = float(wrap_angle_rad(own[2] + dpsi))
        self.setpoint = self._setpoint_message(heading, time_s)
        self.decisions += 1
        log.info(
            "step %d: state %s, action %+.0f deg, target %s, course %.1f deg, team plan %s",
            step, state, math.degrees(dpsi), target or "-",
            math.degrees(heading_to_yaw_rad(heading)) % 360.0, self._team_plan(state),
        )
        self._send_decision(step, time_s, state, target, dpsi, bool(safe.replaced[me]))
        if (state, target) != self.said_plan:  # the operator hears of changes, not every step
            self._say(ids.MAV_SEVERITY_INFO, f"{state}, target {target or '-'}")
            self.said_plan = (state, target)

    def _send_decision(self, step: int, time_s: float, state: str, target: str | None,
                       dpsi: float, replaced: bool) -> None:
        """This step's decision to the ground-station service, for the operator's picture
        (UAVTRACK_DECISION; nothing acts on it)."""
        if self.gs_link is None:
            return
        aim = (math.nan, math.nan)
        plan = self._own_plan()
        if plan is not None and state not in ("search", "no-track"):
            aim = (float(plan.aim_m[0]), float(plan.aim_m[1]))
        index = self.target_ids.index(target) if target in self.target_ids else 255
        flags = (1 if self.state.engaged else 0) | (2 if replaced else 0)
        code = ids.DECISION_STATES.index(state) if state in ids.DECISION_STATES else 0
        msg = self.gs_link.mav.MAVLink_uavtrack_decision_message(
            int(round(time_s * 1e6)), step, code, index, *aim, dpsi, flags
        )
        self.gs_link.send(msg, self.sysid, ids.COMPANION_COMPID)

    def _last_info(self) -> Any:
        """The policy's record of its last decision, each UAV's plan as it flies it (the
        strategy's, or the strategy's with a look-ahead's or learned choice in it); None for a
        policy without one (passive)."""
        return getattr(self.policy, "last_info", None)

    def _team_plan(self, state: str) -> str:
        """What this companion planned for every UAV, ``1:T1,2:-,...`` (``?`` where the policy
        says nothing): comparing companions' lines shows whether the team agreed."""
        info = self._last_info()
        if info is None or state in ("search", "no-track"):
            return "?"
        return ",".join(f"{p.uav_id}:{p.target_id or '-'}" for p in info.plans)

    def _search(self, snap: Any, me: int, time_s: float) -> np.ndarray:
        """Stale tracks: fly to the nearest target's dead-reckoned position and circle it."""
        u = snap.uavs[me]
        centres = [search.predicted_position_m(t, time_s, snap.world) for t in snap.tracks]
        centre = min(centres, key=lambda c: float(np.hypot(*(c - u.position_m))))
        if not self.stale:
            log.warning("tracks stale (newest fused sample %.1f s old): searching around the"
                        " predicted position (%.0f, %.0f)",
                        min(search.track_age_s(t, time_s) for t in snap.tracks), *centre)
        aim = search.search_aim_m(u.position_m, centre, u.sensing_radius_m / 2)
        others = [v for j, v in enumerate(snap.uavs) if j != me]
        dpsi, _ = safe_action_toward(
            u.position_m, u.heading_rad, u.speed_mps, u.turn_limit_rad, snap.dt_s, aim,
            snap.world, np.array([v.position_m for v in others]).reshape(-1, 2),
            np.array([v.heading_rad for v in others]), np.array([v.speed_mps for v in others]),
            snap.algorithm.d_min_m,
        )  # fmt: skip
        joint = np.zeros(len(snap.uavs))
        joint[me] = dpsi
        return joint

    def _own_plan(self) -> Any:
        """This UAV's entry in the strategy planner's last decision, or None."""
        info = self._last_info()
        if info is None:
            return None
        return next((plan for plan in info.plans if plan.uav_id == self.sysid), None)

    def _plan(self) -> tuple[str, str | None]:
        if self._last_info() is None:
            return "passive", None
        plan = self._own_plan()
        return ("?", None) if plan is None else (plan.state, plan.target_id)

    async def run(self) -> None:
        """Until the simulated run ends or the process is stopped; the vehicle is handed back
        (:meth:`hand_back`) on a stop, at the end and on a fatal error."""
        await self.open()
        if self.signing_key is None:
            log.warning(UNSIGNED_WARNING)
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self.heartbeats())
                tg.create_task(self.streamer())
                tg.create_task(self.streams())
                await self.control()
                self.done.set()
        except asyncio.CancelledError:
            await self._hand_back_quietly("stopped")
            raise
        except Exception:
            log.exception("vehicle %d: fatal error; handing the vehicle back", self.sysid)
            await self._hand_back_quietly("a fatal error")
            raise
        finally:
            await self.close()
            log_link_stats(log, [self.vehicle_link, self.gs_link])

    async def _hand_back_quietly(self, why: str) -> None:
        """:meth:`hand_back` after the tasks stopped; never raises, so the original stop or
        error is what ends the process."""
        self.done.set()
        try:
            await self.hand_back(why)
        except Exception:
            log.exception("vehicle %d: handing back failed", self.sysid)


def _outcome(result: int | None) -> str:
    """A COMMAND_ACK result as words: unanswered, or refused with MAVLink's result name."""
    if result is None:
        return "unanswered"
    return f"refused ({ids.result_name(result)})"
