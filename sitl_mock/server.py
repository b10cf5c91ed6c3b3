"""The mock's event loop: the world (planner/world/world.py), one MAVLink vehicle per UAV, the clock.

Links (MAVLink 2, the generated uavtrack dialect; see planner.config.LinkSpec): vehicle s binds
UDP ``vehicle_port_base + s`` and streams to its companion at ``companion_port_base + s``,
answering on whatever address it hears from (or, with ``vehicle_links="tcp"``, serves TCP on
that port); one GCS link streams every vehicle to ``gcs_port`` (QGroundControl, MAVProxy); one
ground-station link feeds the ground-station service the stations' observations.

Clock: ``realtime`` and ``fast`` advance one physics step every ``physics_dt / speed`` seconds of
wall time, and the mock is then what real vehicles are: the companions decide on their own
clocks and the team agrees through the global frame (each vehicle's LOCAL_POSITION_NED is
relative to its own start). ``lockstep`` (hardware-in-the-loop runs, ``uavtrack demo``) announces
every decision step with a UAVTRACK_WORLD_TICK and advances only when every live companion and
the ground station have sent UAVTRACK_LOCKSTEP_ACK for it (a participant silent for
``lockstep_timeout_s`` is left out until it is heard again); the world feed then also gives the
ground station every vehicle's pose in the arena frame at every physics step (LOCAL_POSITION_NED
and ATTITUDE from the vehicle's system id), so that a run is bit-identical to the in-process
simulator's. Times in messages are world time.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.config import Scenario
from planner.world.geometry import WorldMap
from planner.sim.metrics import tracking_loss
from planner.world.separation import min_pairwise_separation_m, obstacle_clearance_m
from planner.wire import encode_pose
from planner.world.world import World
from sitl_mock.vehicle import LOITER_RATE_RAD_S, MockVehicle
from uavtrack.link import ids
from uavtrack.link.signing import Signing
from uavtrack.link.endpoint import Endpoint, FaultModel, LinkUrl, TlogWriter
from uavtrack.service import UNSIGNED_WARNING, log_link_stats

log = logging.getLogger("sitl-mock")

#: HEARTBEAT period, in world seconds while the world runs and in wall seconds always (s).
HEARTBEAT_PERIOD_S = 1.0
#: Lockstep: while waiting for answers, the current tick is sent again this often (wall s).
TICK_RESEND_S = 0.25
#: At the end of a run, how long to wait for the companions to hand their vehicles back (wall s).
HAND_BACK_WAIT_S = 3.0


@dataclass(frozen=True)
class MockOptions:
    seed: int = 0
    clock: str = "lockstep"
    speed: float = 1.0
    steps: int | None = None
    out_dir: Path = Path("out/stack")
    start_timeout_s: float = 120.0
    #: Wait for a ground-station service in lockstep (tests of the mock alone turn it off).
    expect_groundstation: bool = True
    #: Companions to wait for in lockstep (default: one per UAV).
    expect_companions: tuple[int, ...] | None = None
    #: MAVLink 2 signing key (None: unsigned links).
    signing_key: bytes | None = None
    #: ``udp`` (each vehicle binds UDP vehicle_port_base + s and streams to its companion) or
    #: ``tcp`` (each vehicle is a TCP server on that port, as ArduPilot SITL's serial ports).
    vehicle_links: str = "udp"
    #: Simulate the targets and feed the stations' observations to the ground station (False:
    #: only the vehicles, for a ground station fed by real sensors or `uavtrack feed`).
    world: bool = True
    #: Run until stopped (real clock only): no fixed number of steps.
    keep_running: bool = False
    #: Vehicle time before the position estimate is ready (no arming, no GUIDED / OFFBOARD).
    ready_after_s: float = 0.0


class MockServer:
    def __init__(self, scenario: Scenario, options: MockOptions) -> None:
        self.scenario = scenario
        self.options = options
        self.link = scenario.link
        self.map = WorldMap.from_scenario(scenario)
        world_seq, _ = np.random.SeedSequence(options.seed).spawn(2)
        self.world = World(scenario, self.map, np.random.default_rng(world_seq))
        self.world.moving[:] = False
        self.vehicles = [
            MockVehicle(u, self.link, ready_after_s=options.ready_after_s) for u in scenario.uavs
        ]
        self.by_sysid = {v.sysid: v for v in self.vehicles}
        #: Each vehicle's row in the world's arrays.
        self.slot = {v.sysid: j for j, v in enumerate(self.vehicles)}
        self.steps = scenario.time.steps if options.steps is None else options.steps
        self.vehicle_links: dict[int, Endpoint] = {}
        self.gcs: Endpoint | None = None
        self.gs: Endpoint | None = None
        self.tlog: TlogWriter | None = None
        self.acked: dict[str, int] = {}
        self.live: set[str] = set()
        self.ack_event = asyncio.Event()
        self.done = asyncio.Event()
        n, m = len(scenario.uavs), len(scenario.targets)
        #: Per decision step: what each UAV sensed, and every UAV's position at its start
        #: (one more at the end).
        self.sensing: list[np.ndarray] = []
        self.decision_positions: list[np.ndarray] = []
        self.shape = (n, m)
        self.min_sep = math.inf
        self.min_clear = math.inf
        self.dropped: list[dict[str, Any]] = []
        self.wall_start = 0.0
        self.beat_wall_s = -math.inf
        self.beat_world_s = -math.inf
        self.cpu_start = 0.0
        self.unconfirmed_acks = 0
        self.fault_rng = np.random.default_rng(np.random.SeedSequence(options.seed).spawn(3)[2])

    # ------------------------------------------------------------------ sockets

    def _signing(self, link_id: int, name: str) -> Signing | None:
        key = self.options.signing_key
        if key is None:
            return None
        unsigned = name in self.link.unsigned_links
        if unsigned:
            log.warning("link %s takes unsigned frames (mavlink.unsigned_links)", name)
        return Signing(key, link_id, allow_unsigned=unsigned)

    async def open(self) -> None:
        link = self.link
        out = self.options.out_dir
        self.tlog = TlogWriter(out / "sitl-mock.tlog")
        for v in self.vehicles:
            mode = "tcpin" if self.options.vehicle_links == "tcp" else "udpin"
            url = LinkUrl(mode, link.host, link.vehicle_port_base + v.sysid)
            ep = await Endpoint.open(
                f"vehicle {v.sysid}", url, self._vehicle_handler(v), self.tlog,
                self._signing(1, f"vehicle{v.sysid}"),
            )  # fmt: skip
            if not url.stream:
                ep.peer = (link.host, link.companion_port_base + v.sysid)
            self.vehicle_links[v.sysid] = ep
            if url.stream:
                log.info("vehicle %d: MAVLink on %s (a TCP server, as ArduPilot SITL's serial"
                         " ports are)", v.sysid, url)  # fmt: skip
            else:
                log.info(
                    "vehicle %d: MAVLink on udp %s:%d, streaming to %s:%d",
                    v.sysid, link.host, url.port, link.host, ep.peer[1],
                )
        self.gcs = await Endpoint.open(
            "gcs", LinkUrl("udpin", link.host, 0), self._on_gcs, self.tlog, self._signing(2, "gcs")
        )
        self.gcs.peer = (link.host, link.gcs_port)
        self.gs = await Endpoint.open(
            "groundstation", LinkUrl("udpin", link.host, 0), self._on_gs, self.tlog,
            self._signing(3, "groundstation"),
        )  # fmt: skip
        self.gs.peer = (link.host, link.groundstation_port)
        self._apply_faults()
        log.info(
            "GCS link to %s:%d; ground-station feed to %s:%d; clock %s",
            link.host, link.gcs_port, link.host, link.groundstation_port, self.options.clock,
        )

    def _apply_faults(self) -> None:
        faults = self.link.faults
        if not faults:
            return
        named = [(f"vehicle{s}", ep) for s, ep in self.vehicle_links.items()]
        named += [("gcs", self.gcs), ("groundstation", self.gs)]
        for name, ep in named:
            specs = [f for f in faults if f.link in ("all", name)]
            if specs and ep is not None:
                ep.fault = FaultModel(specs, lambda: self.world.time_s, self.fault_rng)
                log.warning(
                    "fault injection on %s: %s", name,
                    "; ".join(
                        f"loss {f.loss:.0%}, latency {f.latency_ms:g} ms"
                        + (f", cut at {f.cut_at_s:g} s for {f.cut_for_s:g} s"
                           if f.cut_at_s is not None else "")
                        for f in specs
                    ),
                )  # fmt: skip

    def close(self) -> None:
        for ep in [*self.vehicle_links.values(), self.gcs, self.gs]:
            if ep is not None:
                ep.close()
        if self.tlog is not None:
            self.tlog.close()

    def _send_vehicle(self, v: MockVehicle, msg: Any, addr: Any = None) -> None:
        self.vehicle_links[v.sysid].send(msg, v.sysid, ids.AUTOPILOT_COMPID, addr)

    def _vehicle_handler(self, v: MockVehicle):  # noqa: ANN202
        def on_message(msg: Any, addr: Any) -> None:
            ep = self.vehicle_links[v.sysid]
            if ep.stream is None:
                ep.peer = addr  # answer on the address heard from
            self._heard(msg)
            if msg.get_type() == "STATUSTEXT" and msg.get_srcComponent() == ids.COMPANION_COMPID:
                # An autopilot routes what its companion says to its GCS link.
                assert self.gcs is not None
                self.gcs.send(msg, msg.get_srcSystem(), ids.COMPANION_COMPID)
                log.info("companion %d says: %s", msg.get_srcSystem(), msg.text)
            for reply in v.handle(msg, self.world.time_s):
                ep.send(reply, v.sysid, ids.AUTOPILOT_COMPID, addr)
                if reply.get_type() == "STATUSTEXT" and self.gcs is not None:
                    self.gcs.send(reply, v.sysid, ids.AUTOPILOT_COMPID)
            if msg.get_type() in ("REQUEST_DATA_STREAM", "COMMAND_LONG", "COMMAND_INT"):
                self._stream_due(v)  # a stream just asked for starts at once
            if msg.get_type() in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE"):
                self._state_now(v)

        return on_message

    def _on_gcs(self, msg: Any, addr: Any) -> None:
        assert self.gcs is not None
        self.gcs.peer = addr
        target = getattr(msg, "target_system", None)
        if msg.get_type() in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE"):
            what = msg.command if msg.get_type() != "SET_MODE" else f"custom mode {msg.custom_mode}"
            params = [getattr(msg, f"param{i}", None) for i in (1, 2, 3)]
            log.info("GCS (system %d) sends %s %s to vehicle %s, params %s", msg.get_srcSystem(),
                     msg.get_type(), what, target, params)  # fmt: skip
        for v in self.vehicles:
            if target in (None, 0, v.sysid):
                for reply in v.handle(msg, self.world.time_s):
                    self.gcs.send(reply, v.sysid, ids.AUTOPILOT_COMPID, addr)
                if msg.get_type() in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE"):
                    self._state_now(v)

    def _on_gs(self, msg: Any, addr: Any) -> None:
        self._heard(msg)

    def _heard(self, msg: Any) -> None:
        """Lockstep bookkeeping: who answered which step; a silent participant heard again is
        live again."""
        who = self._participant(msg)
        if who is None:
            return
        if who not in self.live and any(d["participant"] == who for d in self.dropped):
            log.info("%s is heard again; waiting for it again", who)
        self.live.add(who)
        if msg.get_type() == "UAVTRACK_LOCKSTEP_ACK":
            v = self.by_sysid.get(msg.get_srcSystem()) if who.startswith("companion") else None
            tick_s = int(msg.time_usec) / 1e6
            # Only a vehicle that flies the companion's commands must have this step's one: a
            # companion whose pilot has the vehicle (or that waits for takeoff) sends none.
            if v is not None and v.flies_commands(tick_s) and (
                (not v.flavour.heading_by_command
                 and v.setpoint_time_ms != round(tick_s * 1000))
                # ArduPlane's 43002 carries no time: it must have been accepted during this
                # step (the world waits at the tick's time), not left over from the last one.
                or (v.flavour.heading_by_command and v.last_setpoint_s < tick_s - 1e-3)
            ):  # fmt: skip
                # The answer came but this step's setpoint did not (lost): wait for both.
                self.unconfirmed_acks += 1
                self.ack_event.set()
                return
            self.acked[who] = max(self.acked.get(who, -1), int(msg.step))
        self.ack_event.set()

    @staticmethod
    def _participant(msg: Any) -> str | None:
        if msg.get_srcComponent() == ids.COMPANION_COMPID:
            return f"companion {msg.get_srcSystem()}"
        if msg.get_srcSystem() == ids.GROUNDSTATION_SYSID:
            return "groundstation"
        return None

    # ------------------------------------------------------------------ publishing

    def _publish_sample(self) -> None:
        """Observations, telemetry and the separation record at the world's current instant."""
        assert self.gs is not None and self.gcs is not None
        w = self.world
        t = w.time_s
        usec = int(round(t * 1e6))
        mav = self.gs.mav
        for i, obs in enumerate(w.observe() if self.options.world else []):
            for j, z in enumerate(obs):
                self.gs.send(
                    mav.MAVLink_uavtrack_observation_message(usec, j, i, *map(float, z)),
                    ids.WORLD_SYSID,
                    ids.WORLD_COMPID,
                )
        lockstep = self.options.clock == "lockstep"
        for j, v in enumerate(self.vehicles):
            pos, heading = w.position_m[j], float(w.heading_rad[j])
            speed = float(w.speed_mps[j]) if w.moving[j] else 0.0
            if lockstep:  # the world's own record of the team, in the arena frame
                north, east, yaw = encode_pose(float(pos[0]), float(pos[1]), heading)
                ms = int(round(t * 1000))
                self.gs.send(mav.MAVLink_local_position_ned_message(ms, north, east, 0, 0, 0, 0),
                             v.sysid, 1)  # fmt: skip
                self.gs.send(mav.MAVLink_attitude_message(ms, 0, 0, yaw, 0, 0, 0), v.sysid, 1)
            self._stream_due(v)
        pos = w.position_m
        self.min_sep = min(self.min_sep, min_pairwise_separation_m(pos))
        if self.map.polygons:
            self.min_clear = min(self.min_clear, float(obstacle_clearance_m(pos, self.map).min()))

    def _state_now(self, v: MockVehicle) -> None:
        """After a command: the vehicle's HEARTBEAT and landed state at once, on its links, so
        that arming, a mode change or a takeoff shows while a lockstep world waits (a paused
        world publishes nothing)."""
        assert self.gcs is not None
        w = self.world
        msgs = [v.heartbeat()]
        if v.intervals_s.get("EXTENDED_SYS_STATE", 0.0) > 0:
            j = self.slot[v.sysid]
            msgs.append(v.telemetry("EXTENDED_SYS_STATE", w.time_s, w.position_m[j], 0.0, 0.0))
        for msg in msgs:
            self._send_vehicle(v, msg)
            self.gcs.send(msg, v.sysid, ids.AUTOPILOT_COMPID)

    def _stream_due(self, v: MockVehicle) -> None:
        """The vehicle's telemetry streams due now, to its companion and to the GCS."""
        assert self.gcs is not None
        w = self.world
        j = self.slot[v.sysid]
        pos, heading = w.position_m[j], float(w.heading_rad[j])
        speed = float(w.speed_mps[j]) if w.moving[j] else 0.0
        for name in v.due_streams(w.time_s):
            msg = v.telemetry(name, w.time_s, pos, heading, speed)
            self._send_vehicle(v, msg)
            self.gcs.send(msg, v.sysid, ids.AUTOPILOT_COMPID)

    def _tick(self, step: int) -> None:
        """The decision step's tick: to the ground station (which forwards it with the team
        picture) and to every companion directly, so that a companion cut off from the ground
        station still knows the world moved on. Lockstep only: on a real clock nothing ticks."""
        assert self.gs is not None
        if self.options.clock != "lockstep":
            return
        usec = int(round(self.world.time_s * 1e6))
        msg = self.gs.mav.MAVLink_uavtrack_world_tick_message(
            usec, step, self.steps, self.options.seed
        )
        self.gs.send(msg, ids.WORLD_SYSID, ids.WORLD_COMPID)
        for v in self.vehicles:
            self._send_vehicle(v, msg)

    def _beat(self) -> None:
        """Every vehicle's HEARTBEAT, on every link."""
        gcs, gs = self.gcs, self.gs
        assert gs is not None and gcs is not None
        for v in self.vehicles:
            hb = v.heartbeat()
            self._send_vehicle(v, hb)
            gcs.send(hb, v.sysid, ids.AUTOPILOT_COMPID)
            gs.send(hb, v.sysid, ids.AUTOPILOT_COMPID)
        self.beat_wall_s = time.monotonic()
        self.beat_world_s = self.world.time_s

    def _beat_if_world_due(self) -> None:
        """1 Hz of world time while the world runs: a lockstep world can run many times faster
        than wall time, and a mode change (a failsafe) must reach the companion within a world
        second, as it would on a real vehicle, not after many steps."""
        if self.world.time_s - self.beat_world_s >= HEARTBEAT_PERIOD_S - 1e-9:
            self._beat()

    async def heartbeats(self) -> None:
        """HEARTBEAT at 1 Hz of wall time as well, so that links stay alive while the world
        waits (lockstep) or before it starts."""
        while not self.done.is_set():
            if time.monotonic() - self.beat_wall_s >= HEARTBEAT_PERIOD_S:
                self._beat()
            wait_s = max(0.01, self.beat_wall_s + HEARTBEAT_PERIOD_S - time.monotonic())
            try:
                await asyncio.wait_for(self.done.wait(), wait_s)
            except TimeoutError:
                pass

    # ------------------------------------------------------------------ the clock

    def _apply_vehicle_states(self) -> None:
        """Per physics step: failsafes, then each vehicle's mode decides how it flies."""
        w = self.world
        for j, v in enumerate(self.vehicles):
            for text in v.check_failsafes(w.time_s):
                self._send_vehicle(v, text)
                assert self.gcs is not None
                self.gcs.send(text, v.sysid, ids.AUTOPILOT_COMPID)
                log.warning("vehicle %d: %s", v.sysid, text.text)
            w.moving[j] = v.moving(w.time_s)
            if v.flies_commands(w.time_s) and v.commanded_heading_rad is not None:
                target = v.commanded_heading_rad
                if v.turn_rate_limit_rad_s is not None:  # 43002 param3 asked for a slower turn
                    step = v.turn_rate_limit_rad_s * w.physics_dt_s
                    error = math.remainder(target - float(w.heading_rad[j]), 2 * math.pi)
                    target = float(w.heading_rad[j]) + max(-step, min(step, error))
                w.commanded_rad[j] = target
            elif v.armed and not v.copter:  # any other mode: a plane circles at its turn rate
                rate = min(float(w.turn_rate_rad_s[j]), LOITER_RATE_RAD_S)
                w.commanded_rad[j] = w.heading_rad[j] + rate * w.physics_dt_s

    def _physics_step(self) -> None:
        self._apply_vehicle_states()
        self.world.advance()
        self._publish_sample()
        self._beat_if_world_due()

    def _end_step(self, k: int) -> None:
        self.sensing.append(np.array(self.world.sensing(), dtype=float))
        self.decision_positions.append(np.array(self.world.position_m, dtype=float))

    async def _await_step(self, k: int) -> None:
        """Lockstep: wait until every live participant has answered step ``k``."""
        loop = asyncio.get_running_loop()
        timeout = self.options.start_timeout_s if k == 0 else self.link.lockstep_timeout_s
        deadline = loop.time() + timeout
        resend = loop.time() + TICK_RESEND_S
        while True:
            waiting = sorted(p for p in self.live if self.acked.get(p, -1) < k)
            if not waiting:
                return
            now = loop.time()
            remaining = deadline - now
            if remaining <= 0:
                for p in waiting:
                    self.live.discard(p)
                    self.dropped.append({"participant": p, "step": k})
                    log.warning("no answer from %s for step %d; going on without it", p, k)
                return
            if now >= resend:
                self._tick(k)  # lost on the way? (links with loss): say it again
                resend = now + TICK_RESEND_S
            self.ack_event.clear()
            try:
                await asyncio.wait_for(self.ack_event.wait(), min(remaining, resend - now))
            except TimeoutError:
                pass

    def expected_participants(self) -> set[str]:
        expected = self.options.expect_companions
        if expected is None:
            expected = tuple(v.sysid for v in self.vehicles)
        out = {f"companion {s}" for s in expected}
        if self.options.expect_groundstation:
            out.add("groundstation")
        return out

    async def _await_start(self) -> None:
        """Lockstep: the world starts when every expected participant has been heard."""
        loop = asyncio.get_running_loop()
        expected = self.expected_participants()
        deadline = loop.time() + self.options.start_timeout_s
        announced = 0.0
        while not expected <= self.live:
            now = loop.time()
            if now >= deadline:
                for p in sorted(expected - self.live):
                    self.dropped.append({"participant": p, "step": 0})
                    log.warning("%s never came; starting without it", p)
                break
            if now - announced >= 5.0:
                log.info("waiting for %s", ", ".join(sorted(expected - self.live)))
                announced = now
            self.ack_event.clear()
            try:
                await asyncio.wait_for(self.ack_event.wait(), min(1.0, deadline - now))
            except TimeoutError:
                pass
        self.live &= expected
        log.info("all here; world starts (%d steps)", self.steps)

    async def clock(self) -> None:
        opts = self.options
        if opts.clock == "lockstep":
            await self._await_start()
        self.wall_start = time.perf_counter()
        self.cpu_start = time.process_time()
        self.decision_positions.append(np.array(self.world.position_m, dtype=float))
        self._publish_sample()
        self._tick(0)
        period = self.world.physics_dt_s / max(opts.speed, 1e-9)
        next_wall = time.perf_counter()
        steps = itertools.count() if opts.keep_running else range(self.steps)
        for k in steps:
            if opts.clock == "lockstep":
                await self._await_step(k)
            for _ in range(self.world.substeps):
                if opts.clock != "lockstep":
                    next_wall += period
                    await asyncio.sleep(max(0.0, next_wall - time.perf_counter()))
                self._physics_step()
            self._end_step(k)
            await asyncio.sleep(0)
            self._tick(k + 1)
            if (k + 1) % 20 == 0 or k + 1 == self.steps:
                total = "no end" if opts.keep_running else self.steps
                log.info("step %d/%s (world time %.1f s)", k + 1, total, self.world.time_s)
        await asyncio.sleep(0.2)  # let the last frames go out
        # The companions hand their vehicles back at the end (LOITER / HOLD): wait a little for
        # it, so that the result says how the run left them.
        deadline = time.monotonic() + HAND_BACK_WAIT_S
        while any(v.autonomous for v in self.vehicles) and time.monotonic() < deadline:
            await asyncio.sleep(0.05)
        self.done.set()

    def result(self) -> dict[str, Any]:
        n, m = self.shape
        sensing = np.array(self.sensing).reshape(-1, n, m)
        loss = tracking_loss(sensing) if len(sensing) else np.zeros(m, dtype=int)
        wall = time.perf_counter() - self.wall_start
        return {
            "scenario": self.scenario.name,
            "config": self.scenario.source,
            "seed": self.options.seed,
            "clock": self.options.clock,
            "steps": len(self.sensing) if self.options.keep_running else self.steps,
            "uav_ids": [v.sysid for v in self.vehicles],
            "target_ids": [t.target_id for t in self.scenario.targets],
            "tracking_loss": [int(x) for x in loss],
            "min_uav_separation_m": self.min_sep,
            "min_obstacle_clearance_m": None if math.isinf(self.min_clear) else self.min_clear,
            "decision_positions_m": [p.tolist() for p in self.decision_positions],
            "wall_s": wall,
            "wall_per_step_ms": 1000.0 * wall / max(1, len(self.sensing)),
            "cpu_s": time.process_time() - self.cpu_start,
            "dropped_participants": self.dropped,
            "complete": self.done.is_set(),
            "acks_without_setpoint": self.unconfirmed_acks,
            "steps_done": self.world.step,
            "vehicles": {
                str(v.sysid): {"armed": v.armed, "mode": v.mode, "failsafe": v.failsafe}
                for v in self.vehicles
            },
            "links": {
                ep.name: ep.stats()
                for ep in [*self.vehicle_links.values(), self.gcs, self.gs]
                if ep is not None
            },
        }

    async def run(self) -> dict[str, Any]:
        """Run to the end; on a stop (SIGINT/SIGTERM) the result so far is still written."""
        await self.open()
        if self.options.signing_key is None:
            log.warning(UNSIGNED_WARNING)
        try:
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self.heartbeats())
                tg.create_task(self.clock())
        finally:
            self.close()
            log_link_stats(log, [*self.vehicle_links.values(), self.gcs, self.gs])
            result = self.result()
            path = self.options.out_dir / "result.json"
            path.write_text(json.dumps(result, indent=1))
        log.info(
            "run complete: tracking loss %s; wrote %s and %s",
            dict(zip(result["target_ids"], result["tracking_loss"], strict=True)),
            path,
            self.options.out_dir / "sitl-mock.tlog",
        )
        return result
