"""The companion app of one UAV: tracks in, planner and policy, heading setpoints out.

Tasks (one asyncio.TaskGroup): a 1 Hz HEARTBEAT as component 191 to the autopilot and to the
ground-station service; a setpoint streamer that resends the latest setpoint at 5 Hz; and the
control loop: wait for the vehicle, arm it, switch it to offboard (PX4) or guided (ArduPilot),
then decide at every UAVTRACK_WORLD_TICK the ground station forwards. A decision builds the same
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
from planner.wire import decode_pose, encode_heading_command, heading_to_yaw_rad
from uavtrack.link import ids
from uavtrack.link.signing import Signing
from uavtrack.link.udp import Endpoint, LinkUrl
from uavtrack.service import UNSIGNED_WARNING, log_link_stats, repeat_until

log = logging.getLogger("companion")

ACK_TIMEOUT_S = 0.5
ACK_RETRIES = 3
STREAM_PERIOD_S = 0.2
#: How long a tick from the vehicle waits for the ground station's tick of the same step.
GS_WAIT_S = 2.0
VEHICLE_SILENT_S = 3.0
WAIT_REPORT_S = 5.0


@dataclass
class VehicleView:
    """What the companion knows of its own autopilot."""

    heartbeat: Any = None
    heard_wall_s: float = -math.inf
    heartbeat_wall_s: float = -math.inf
    pose_time_s: float = 0.0
    pose: tuple[float, float, float] | None = None
    acks: dict[int, int] = field(default_factory=dict)
    ack_event: asyncio.Event = field(default_factory=asyncio.Event)

    @property
    def armed(self) -> bool:
        return bool(self.heartbeat and self.heartbeat.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED)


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
        #: The newest step the ground station has ticked, and an event for its next tick.
        self.gs_step = -1
        self.gs_event = asyncio.Event()
        self.member_status: dict[int, int] = {}
        #: World time of each UAV's last known pose (the team picture, or our own telemetry).
        self.pose_time_s: dict[int, float] = {}
        self.in_plan: dict[int, bool] = {}
        self.stale = False
        self.vehicle_silent = False
        self.engaged_wall_s = -math.inf
        #: ArduPilot: the tick to answer once the vehicle acknowledges this step's heading.
        self.pending_ack: Any = None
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
            v.heartbeat_wall_s = v.heard_wall_s
        elif kind == "COMMAND_ACK" and msg.target_system in (0, self.sysid):
            v.acks[int(msg.command)] = int(msg.result)
            v.ack_event.set()
            if (
                int(msg.command) == ids.MAV_CMD_GUIDED_CHANGE_HEADING
                and int(msg.result) == ids.MAV_RESULT_ACCEPTED
                and self.pending_ack is not None
            ):
                # The vehicle has this step's heading: now the step may be answered.
                tick, self.pending_ack = self.pending_ack, None
                self._send_vehicle(self._lockstep_ack(tick))
        elif kind == "LOCAL_POSITION_NED":
            yaw = v.pose[2] if v.pose else math.radians(self.spec.heading_deg)
            v.pose = (float(msg.y), float(msg.x), yaw)
            v.pose_time_s = msg.time_boot_ms / 1000.0
        elif kind == "ATTITUDE" and v.pose is not None:
            v.pose = (v.pose[0], v.pose[1], decode_pose(0.0, 0.0, msg.yaw)[2])
        elif kind == "STATUSTEXT":
            log.info("vehicle %d says: %s", self.sysid, msg.text)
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
        elif kind == "UAVTRACK_TEAM_MEMBER":
            values = (msg.north, msg.east, msg.yaw)
            if all(math.isfinite(x) for x in values):
                self.team.setdefault(int(msg.time_usec), {})[int(msg.member_sysid)] = msg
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
        """Resend the latest setpoint at 5 Hz (PX4 drops offboard without a stream)."""

        def resend() -> None:
            if self.setpoint is not None:
                self._send_vehicle(self.setpoint)

        await repeat_until(self.done, STREAM_PERIOD_S, resend)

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
        self.engaged_wall_s = time.monotonic()
        log.info("vehicle %d armed, in %s", self.sysid, ids.AUTONOMOUS_MODE[self.autopilot])

    async def control(self) -> None:
        await self._wait_for_vehicle()
        await self.engage()
        reported = time.monotonic()
        decided = -1
        while True:
            try:
                tick = await asyncio.wait_for(self.ticks.get(), WAIT_REPORT_S)
            except TimeoutError:
                log.info("waiting for the world's next step (no tick for %.0f s; ground station"
                         " %s, vehicle %s)", time.monotonic() - reported, self.gs_url,
                         self.vehicle_url)  # fmt: skip
                continue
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
            if not self._engaged():
                log.warning("vehicle %d is not armed in %s (failsafe?); engaging it again",
                            self.sysid, ids.AUTONOMOUS_MODE[self.autopilot])  # fmt: skip
                await self.engage()
            await self.decide(tick, fresh=self.gs_step >= step)
            decided = step

    def _engaged(self) -> bool:
        hb = self.vehicle.heartbeat
        if hb is None:
            return False
        if self.vehicle.heartbeat_wall_s <= self.engaged_wall_s:
            return True  # no heartbeat since the vehicle accepted arm and mode
        autonomous = ids.MODES[self.autopilot][ids.AUTONOMOUS_MODE[self.autopilot]]
        return self.vehicle.armed and int(hb.custom_mode) == autonomous

    def _watch_vehicle_link(self) -> None:
        silent = time.monotonic() - self.vehicle.heard_wall_s > VEHICLE_SILENT_S
        if silent and not self.vehicle_silent:
            log.warning("vehicle %d silent for %.0f s; still sending, waiting for it",
                        self.sysid, VEHICLE_SILENT_S)  # fmt: skip
        elif not silent and self.vehicle_silent:
            log.info("vehicle %d heard again", self.sysid)
        self.vehicle_silent = silent

    def _lockstep_ack(self, tick: Any) -> Any:
        assert self.vehicle_link is not None
        return self.vehicle_link.mav.MAVLink_uavtrack_lockstep_ack_message(
            tick.time_usec, tick.step
        )

    def _answer(self, tick: Any) -> None:
        """This step's setpoint, then the lockstep answer (again, when a tick is repeated).

        PX4: the mock counts the answer only once the setpoint stamped with this step's time has
        arrived. ArduPilot: 43002 is acknowledged, so the answer waits for its COMMAND_ACK."""
        if self.setpoint is not None:
            self._send_vehicle(self.setpoint)
        if self.autopilot == "ardupilot":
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
            if alive != self.in_plan.get(u.uav_id, True):
                if alive:
                    log.info("teammate %d is back in the plan", u.uav_id)
                else:
                    log.warning("teammate %d left the plan (its companion is silent);"
                                " partitioning without it", u.uav_id)  # fmt: skip
            self.in_plan[u.uav_id] = alive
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

    async def decide(self, tick: Any, fresh: bool) -> None:
        assert self.vehicle_link is not None
        sc = self.scenario
        if self.policy_seed is None:
            self.policy_seed = int(tick.seed)
            _, policy_seq = np.random.SeedSequence(self.policy_seed).spawn(2)
            self.policy.reset(sc, np.random.default_rng(policy_seq))
        usec = int(tick.time_usec)
        step = int(tick.step)
        time_s = step * sc.time.dt_s
        in_plan, poses = self._team(usec, fresh)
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
        self._answer(tick)
        self.decisions += 1
        log.info(
            "step %d: state %s, action %+.0f deg, target %s, course %.1f deg",
            step, state, math.degrees(dpsi), target or "-",
            math.degrees(heading_to_yaw_rad(heading)) % 360.0,
        )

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
        if self.signing_key is None:
            log.warning(UNSIGNED_WARNING)
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self.heartbeats())
                tg.create_task(self.streamer())
                await self.control()
                self.done.set()
        finally:
            self.close()
            log_link_stats(log, [self.vehicle_link, self.gs_link])
