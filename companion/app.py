"""The companion app of one UAV: tracks in, planner and policy, heading setpoints out.

Tasks (one asyncio.TaskGroup): a 1 Hz HEARTBEAT as component 191 to the autopilot and to the
ground-station service; a setpoint streamer that resends the latest setpoint at 5 Hz; and the
control loop: wait for the vehicle, arm it, switch it to offboard (PX4) or guided (ArduPilot),
then decide at every UAVTRACK_WORLD_TICK the ground station forwards. A decision builds the same
snapshot as the in-process simulator (planner/simulator.py ``build_snapshot``: the team from the
telemetry fields, the fused track history) and runs the same policy code in a worker thread, so
the event loop never blocks. Every policy computes the whole team's joint action from the shared
snapshot; this companion flies its own part.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner.config import Scenario
from planner.geometry import WorldMap
from planner.kinematics import clamp_heading_change, wrap_angle_rad
from planner.policy import Policy
from planner.safety import enforce_safety
from planner.simulator import build_snapshot
from planner.snapshot import TrackHistory
from planner.wire import decode_pose, encode_heading_command, heading_to_yaw_rad
from uavtrack.link import ids
from uavtrack.link.signing import Signing
from uavtrack.link.udp import Endpoint, LinkUrl
from uavtrack.service import log_link_stats

log = logging.getLogger("companion")

ACK_TIMEOUT_S = 0.5
ACK_RETRIES = 3
STREAM_PERIOD_S = 0.2
WAIT_REPORT_S = 5.0


@dataclass
class VehicleView:
    """What the companion knows of its own autopilot."""

    heartbeat: Any = None
    heard_wall_s: float = -math.inf
    pose: tuple[float, float, float] | None = None
    acks: dict[int, int] = field(default_factory=dict)
    ack_event: asyncio.Event = field(default_factory=asyncio.Event)

    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED)

    @property
    def custom_mode(self) -> int | None:
        return None if self.heartbeat is None else int(self.heartbeat.custom_mode)


class CompanionApp:
    def __init__(
        self,
        scenario: Scenario,
        sysid: int,
        policy: Policy,
        vehicle_url: LinkUrl,
        groundstation_url: LinkUrl,
        signing_key: bytes | None = None,
    ) -> None:
        self.scenario = scenario
        self.signing_key = signing_key
        self.sysid = sysid
        self.index = [u.uav_id for u in scenario.uavs].index(sysid)
        self.spec = scenario.uavs[self.index]
        self.policy = policy
        self.vehicle_url = vehicle_url
        self.gs_url = groundstation_url
        self.autopilot = scenario.link.autopilot
        self.map = WorldMap.from_scenario(scenario)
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
        self.setpoint: Any = None
        self.policy_seed: int | None = None
        self.decisions = 0
        self.safety_replacements = 0
        self.done = asyncio.Event()

    # ------------------------------------------------------------------ links

    async def open(self) -> None:
        key = self.signing_key
        self.vehicle_link = await Endpoint.open(
            f"vehicle {self.sysid}", self.vehicle_url, self._on_vehicle,
            signing=None if key is None else Signing(key, 6),
        )  # fmt: skip
        self.gs_link = await Endpoint.open(
            "groundstation", self.gs_url, self._on_groundstation,
            signing=None if key is None else Signing(key, 7),
        )  # fmt: skip
        log.info(
            "UAV %d: vehicle link %s, ground station %s, policy %s",
            self.sysid, self.vehicle_url, self.gs_url, self.policy.name,
        )

    def close(self) -> None:
        for ep in (self.vehicle_link, self.gs_link):
            if ep is not None:
                ep.close()

    def _send_vehicle(self, msg: Any) -> bool:
        assert self.vehicle_link is not None
        return self.vehicle_link.send(msg, self.sysid, ids.COMPANION_COMPID)

    def _on_vehicle(self, msg: Any, addr: Any) -> None:
        if msg.get_srcSystem() != self.sysid or msg.get_srcComponent() != ids.AUTOPILOT_COMPID:
            return
        assert self.vehicle_link is not None
        if self.vehicle_url.mode == "udpin":
            self.vehicle_link.peer = addr
        kind = msg.get_type()
        v = self.vehicle
        v.heard_wall_s = time.monotonic()
        if kind == "HEARTBEAT":
            v.heartbeat = msg
        elif kind == "COMMAND_ACK" and msg.target_system in (0, self.sysid):
            v.acks[int(msg.command)] = int(msg.result)
            v.ack_event.set()
        elif kind == "LOCAL_POSITION_NED":
            yaw = v.pose[2] if v.pose else math.radians(self.spec.heading_deg)
            v.pose = (float(msg.y), float(msg.x), yaw)
        elif kind == "ATTITUDE" and v.pose is not None:
            v.pose = (v.pose[0], v.pose[1], decode_pose(0.0, 0.0, msg.yaw)[2])
        elif kind == "STATUSTEXT":
            log.info("vehicle %d says: %s", self.sysid, msg.text)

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
        elif kind == "UAVTRACK_TEAM_MEMBER":
            values = (msg.north, msg.east, msg.yaw)
            if all(math.isfinite(x) for x in values):
                self.team.setdefault(int(msg.time_usec), {})[int(msg.member_sysid)] = msg
        elif kind == "UAVTRACK_WORLD_TICK":
            self.ticks.put_nowait(msg)

    # ------------------------------------------------------------------ periodic senders

    async def heartbeats(self) -> None:
        assert self.vehicle_link is not None and self.gs_link is not None
        hb = self.vehicle_link.mav.MAVLink_heartbeat_message(
            ids.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 0, ids.MAV_STATE_ACTIVE, 3
        )
        while not self.done.is_set():
            self._send_vehicle(hb)
            self.gs_link.send(hb, self.sysid, ids.COMPANION_COMPID)
            try:
                await asyncio.wait_for(self.done.wait(), 1.0)
            except TimeoutError:
                pass

    async def streamer(self) -> None:
        """Resend the latest setpoint at 5 Hz (PX4 drops offboard without a stream)."""
        while not self.done.is_set():
            if self.setpoint is not None:
                self._send_vehicle(self.setpoint)
            try:
                await asyncio.wait_for(self.done.wait(), STREAM_PERIOD_S)
            except TimeoutError:
                pass

    # ------------------------------------------------------------------ commands

    def _setpoint_message(self, heading_rad: float, time_s: float) -> Any:
        assert self.vehicle_link is not None
        mav = self.vehicle_link.mav
        value = encode_heading_command(heading_rad, self.autopilot)
        if self.autopilot == "px4":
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
                value,
                0.0,
            )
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
            1.0, value, accel, 0.0, 0, 0, 0.0,
        )  # fmt: skip

    async def command(self, command: int, *params: float) -> int | None:
        """COMMAND_LONG with retries (confirmation counts up); the ACK's result, or None."""
        assert self.vehicle_link is not None
        p = [*params, *([0.0] * (7 - len(params)))]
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

    # ------------------------------------------------------------------ the control loop

    async def _wait_for_vehicle(self) -> None:
        reported = 0.0
        while self.vehicle.heartbeat is None:
            now = time.monotonic()
            if now - reported >= WAIT_REPORT_S:
                log.info("waiting for vehicle %d on %s (no HEARTBEAT yet)", self.sysid,
                         self.vehicle_url)
                reported = now
            await asyncio.sleep(0.05)
        hb = self.vehicle.heartbeat
        autopilot = {12: "px4", 3: "ardupilot"}.get(int(hb.autopilot))
        if autopilot is None:
            log.warning("vehicle %d: unknown autopilot %d; assuming %s", self.sysid,
                        hb.autopilot, self.autopilot)
        elif autopilot != self.autopilot:
            log.info("vehicle %d is %s (the config says %s); speaking %s", self.sysid,
                     autopilot, self.autopilot, autopilot)
            self.autopilot = autopilot
        log.info("vehicle %d heard (%s)", self.sysid, self.autopilot)

    async def engage(self) -> None:
        """Arm and switch to offboard / guided, retrying until the vehicle says yes."""
        while True:
            result = await self.command(ids.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            if result == ids.MAV_RESULT_ACCEPTED:
                break
            log.warning("vehicle %d: arm %s; retrying", self.sysid,
                        "unanswered" if result is None else f"refused ({result})")
            await asyncio.sleep(1.0)
        pose = self.vehicle.pose or self.last_pose[self.sysid]
        if self.setpoint is None:
            self.setpoint = self._setpoint_message(pose[2], 0.0)
        if self.autopilot == "px4":
            self._send_vehicle(self.setpoint)
            params = (float(ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(ids.PX4_MAIN_OFFBOARD))
        else:
            params = (float(ids.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(ids.ARDUPLANE_GUIDED))
        while True:
            result = await self.command(ids.MAV_CMD_DO_SET_MODE, *params)
            if result == ids.MAV_RESULT_ACCEPTED:
                break
            log.warning("vehicle %d: mode change %s; retrying", self.sysid,
                        "unanswered" if result is None else f"refused ({result})")
            if self.autopilot == "px4":
                self._send_vehicle(self.setpoint)
            await asyncio.sleep(0.5)
        log.info("vehicle %d armed, in %s", self.sysid, ids.AUTONOMOUS_MODE[self.autopilot])

    async def control(self) -> None:
        await self._wait_for_vehicle()
        await self.engage()
        reported = time.monotonic()
        while True:
            try:
                tick = await asyncio.wait_for(self.ticks.get(), WAIT_REPORT_S)
            except TimeoutError:
                log.info("waiting for the ground station at %s (no tick for %.0f s)",
                         self.gs_url, time.monotonic() - reported)
                continue
            while not self.ticks.empty():  # behind (realtime): decide on the newest only
                tick = self.ticks.get_nowait()
            reported = time.monotonic()
            if tick.step >= tick.total_steps:
                log.info(
                    "run complete after %d decisions (%d replaced by the safety layer)",
                    self.decisions, self.safety_replacements,
                )
                return
            await self.decide(tick)

    async def decide(self, tick: Any) -> None:
        assert self.vehicle_link is not None
        sc = self.scenario
        if self.policy_seed is None:
            self.policy_seed = int(tick.seed)
            _, policy_seq = np.random.SeedSequence(self.policy_seed).spawn(2)
            self.policy.reset(sc, np.random.default_rng(policy_seq))
        usec = int(tick.time_usec)
        members = self.team.pop(usec, {})
        for old in [t for t in self.team if t < usec]:
            del self.team[old]
        for sysid, m in members.items():
            self.last_pose[sysid] = decode_pose(m.north, m.east, m.yaw)
        poses = [self.last_pose[u.uav_id] for u in sc.uavs]
        step = int(tick.step)
        snap = build_snapshot(sc, self.map, step, step * sc.time.dt_s, poses, self.history.views())
        if len(snap.tracks) < len(self.target_ids):
            log.warning("step %d: no track yet for %d target(s); holding course", step,
                        len(self.target_ids) - len(snap.tracks))
            joint = np.zeros(len(sc.uavs))
        else:
            actions = await asyncio.to_thread(self.policy.decide, snap)
            joint = np.asarray(actions, dtype=float).reshape(-1)
            if joint.shape != (len(sc.uavs),) or not np.all(np.isfinite(joint)):
                log.error("step %d: the policy returned %r; holding course", step, joint)
                joint = np.zeros(len(sc.uavs))
        limits = np.radians([u.turn_limit_deg for u in sc.uavs])
        joint = clamp_heading_change(joint, limits)
        # The safety layer, exactly as the in-process simulator applies it.
        safe = enforce_safety(snap, joint, sc.time.substeps)
        dpsi = float(safe.heading_change_rad[self.index])
        if safe.replaced[self.index]:
            self.safety_replacements += 1
            log.warning(
                "step %d: safety layer replaced action %+.0f deg by %+.0f deg (margin %.1f m)",
                step, math.degrees(joint[self.index]), math.degrees(dpsi),
                safe.margin_m[self.index],
            )
        own = poses[self.index]
        heading = float(wrap_angle_rad(own[2] + dpsi))
        self.setpoint = self._setpoint_message(heading, step * sc.time.dt_s)
        self._send_vehicle(self.setpoint)
        self._send_vehicle(
            self.vehicle_link.mav.MAVLink_uavtrack_lockstep_ack_message(usec, step)
        )
        self.decisions += 1
        state, target = self._plan()
        log.info(
            "step %d: state %s, action %+.0f deg, target %s, course %.1f deg",
            step, state, math.degrees(dpsi), target or "-",
            math.degrees(heading_to_yaw_rad(heading)) % 360.0,
        )

    def _plan(self) -> tuple[str, str | None]:
        info = getattr(self.policy, "last_info", None)
        if info is None:
            inner = getattr(self.policy, "_strategy", None)
            info = getattr(inner, "last_info", None)
        if info is None:
            return "passive", None
        for plan in info.plans:
            if plan.uav_id == self.sysid:
                return plan.state, plan.target_id
        return "?", None

    async def run(self) -> None:
        await self.open()
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self.heartbeats())
                tg.create_task(self.streamer())
                await self.control()
                self.done.set()
        finally:
            self.close()
            log_link_stats(log, [ep for ep in (self.vehicle_link, self.gs_link) if ep is not None])
