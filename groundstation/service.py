"""The ground-station service: filter each station's observations, fuse, broadcast tracks.

It listens for the world's feed (sitl-mock, or real sensors speaking the same dialect) on
``groundstation_port``: UAVTRACK_OBSERVATION per station and target, every vehicle's
LOCAL_POSITION_NED / ATTITUDE / HEARTBEAT, and UAVTRACK_WORLD_TICK at each decision step. It
runs the planner's FusionCenter (one Kalman filter per station and target, then fusion) and sends
every fused sample as UAVTRACK_TRACK (>= 10 Hz with the default physics rate) to every companion
that has sent it a HEARTBEAT on ``groundstation_companion_port``.

The team picture (UAVTRACK_TEAM_MEMBER per UAV, in the arena frame about the team's datum):
in lockstep, at each of the world's ticks, from the world's own record of every vehicle; it
forwards the tick and answers the world with UAVTRACK_LOCKSTEP_ACK. On a real clock (real
vehicles: nothing ticks) every dt_s, from the poses the companions report of themselves (each
from its vehicle's GLOBAL_POSITION_INT through the datum).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections import deque
from typing import Any

import numpy as np

from planner.config import Scenario
from groundstation.fusing import ObservationFuser
from planner.sim.snapshot import TrackHistory
from uavtrack.link import ids
from uavtrack.link.adsb import target_adsb
from uavtrack.link.datum import Datum
from uavtrack.link.signing import Signing
from uavtrack.link.endpoint import Address, Endpoint, LinkUrl
from uavtrack.service import COMPANION_SILENT_S, UNSIGNED_WARNING, log_link_stats, repeat_until
from uavtrack.web.picture import Picture
from planner.wire import decode_pose

log = logging.getLogger("groundstation")

#: How often every fused target goes to the GCS link as ADSB_VEHICLE (Hz).
GCS_TARGETS_HZ = 2.0
#: On a real clock (no world ticks), a progress line this often (wall s).
PROGRESS_PERIOD_S = 10.0
_UPPER = np.triu_indices(4)


def member_status(heartbeat: Any, companion_heard: bool) -> int:
    """UAVTRACK_TEAM_MEMBER's status bits: 1 armed and 2 guided (from the vehicle's HEARTBEAT,
    if any), 4 its companion is heard."""
    status = 4 if companion_heard else 0
    if heartbeat is not None:
        status |= 1 if heartbeat.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED else 0
        status |= 2 if heartbeat.base_mode & ids.MAV_MODE_FLAG_GUIDED_ENABLED else 0
    return status


class GroundStationService:
    def __init__(
        self,
        scenario: Scenario,
        signing_key: bytes | None = None,
        picture: Picture | None = None,
    ) -> None:
        self.scenario = scenario
        #: The operator's picture (``--web``: uavtrack/web/picture.py), fed with what is heard.
        self.picture = picture
        self.signing_key = signing_key
        self.link = scenario.link
        self.target_ids = tuple(t.target_id for t in scenario.targets)
        self.uav_ids = frozenset(u.uav_id for u in scenario.uavs)
        self.fuser = ObservationFuser(scenario)
        #: sysid -> (address, wall time last heard)
        self.companions: dict[int, tuple[Address, float]] = {}
        #: sysid -> {"LOCAL_POSITION_NED": (ms, north, east), "ATTITUDE": (ms, yaw), ...}
        self.telemetry: dict[int, dict[str, Any]] = {}
        self.feed: Endpoint | None = None
        self.team: Endpoint | None = None
        #: The GCS link (gcs_port): each fused target as ADSB_VEHICLE, for the operator's map.
        self.gcs: Endpoint | None = None
        self.datum = Datum.of(scenario.link)
        #: target index -> (fused state, wall time fused)
        self.latest: dict[int, tuple[np.ndarray, float]] = {}
        self.world_addr: Address | None = None
        self.counts = {"tracks_sent": 0, "ticks": 0, "rejected": 0, "gcs_targets_sent": 0,
                       "picture_errors": 0}  # fmt: skip
        # What a companion that joins late is sent first: the recent tracks (enough history for
        # the planner's observation windows) and the last team picture and tick.
        history = TrackHistory(
            self.target_ids, scenario.algorithm.dt_o_s, scenario.time.physics_dt_s
        )
        self.recent_tracks: deque[Any] = deque(maxlen=history.length * len(self.target_ids))
        self.last_picture: list[Any] = []
        #: sysid -> (the companion's report of its own pose, wall time heard)
        self.reports: dict[int, tuple[Any, float]] = {}
        self.world_tick_wall_s = -float("inf")
        self.gone: set[int] = set()
        self.done = asyncio.Event()

    async def open(self) -> None:
        link = self.link
        key = self.signing_key
        self.feed = await Endpoint.open(
            "feed", LinkUrl("udpin", link.host, link.groundstation_port), self._on_feed,
            signing=Signing.optional(key, 4),
        )  # fmt: skip
        self.team = await Endpoint.open(
            "companions",
            LinkUrl("udpin", link.host, link.groundstation_companion_port),
            self._on_companion,
            signing=Signing.optional(key, 5),
        )
        self.gcs = await Endpoint.open(
            "gcs", LinkUrl("udpout", link.host, link.gcs_port), self._ignore,
            signing=Signing.optional(key, 6),
        )  # fmt: skip
        log.info(
            "listening for the world's feed on udp %s:%d and for companions on udp %s:%d;"
            " targets to the GCS on udp %s:%d (ADSB_VEHICLE)",
            link.host, link.groundstation_port, link.host, link.groundstation_companion_port,
            link.host, link.gcs_port,
        )

    def close(self) -> None:
        for ep in (self.feed, self.team, self.gcs):
            if ep is not None:
                ep.close()

    def _ignore(self, msg: Any, addr: Address) -> None:
        del msg, addr  # the GCS link only carries targets out

    # ------------------------------------------------------------------ companions

    def _on_companion(self, msg: Any, addr: Address) -> None:
        if self.picture is not None and msg.get_srcComponent() == ids.COMPANION_COMPID:
            self._guarded(self._to_picture, msg)
        if (
            msg.get_type() == "UAVTRACK_TEAM_MEMBER"
            and msg.get_srcComponent() == ids.COMPANION_COMPID
            and msg.get_srcSystem() == int(msg.member_sysid)
            and msg.get_srcSystem() in self.uav_ids
        ):
            if all(np.isfinite([msg.north, msg.east, msg.yaw])):
                self.reports[msg.get_srcSystem()] = (msg, time.monotonic())
            else:
                self.counts["rejected"] += 1
            return
        if msg.get_type() == "HEARTBEAT" and msg.get_srcComponent() == ids.COMPANION_COMPID:
            sysid = msg.get_srcSystem()
            if sysid not in self.uav_ids:
                self.counts["rejected"] += 1
                return
            known = self.companions.get(sysid)
            if known is None or known[0] != addr:
                log.info("companion %d joined from %s:%d", sysid, *addr)
                assert self.team is not None
                for m in [*self.recent_tracks, *self.last_picture]:
                    self.team.send(m, ids.GROUNDSTATION_SYSID, ids.GROUNDSTATION_COMPID, addr)
            self.companions[sysid] = (addr, time.monotonic())

    def _guarded(self, feed: Any, *args: Any) -> None:
        """Feed the operator's picture; a failure there is logged (the first in full) and
        never stops the service's own work (tracks, the team picture, the world's ACKs)."""
        try:
            feed(*args)
        except Exception:
            self.counts["picture_errors"] += 1
            if self.counts["picture_errors"] == 1:
                log.exception("the operator's picture failed; the service goes on without it")

    def _to_picture(self, msg: Any) -> None:
        """What a companion sent, into the operator's picture."""
        assert self.picture is not None
        sysid, kind, now = msg.get_srcSystem(), msg.get_type(), time.monotonic()
        self.picture.heard(sysid, msg.get_seq(), now)
        if kind == "UAVTRACK_DECISION":
            self.picture.decision(sysid, msg, now)
        elif kind == "STATUSTEXT":
            self.picture.statustext(sysid, str(msg.text), self.picture.time_s)

    def _picture_members(self, picture: list[Any]) -> None:
        """A team picture (UAVTRACK_TEAM_MEMBER frames) into the operator's picture."""
        assert self.picture is not None
        for m in picture:
            if m.get_type() == "UAVTRACK_TEAM_MEMBER":
                x, y, h = decode_pose(m.north, m.east, m.yaw)
                self.picture.member(int(m.member_sysid), x, y, h, int(m.status))

    def live_companions(self) -> list[int]:
        """The companions heard within COMPANION_SILENT_S: the team as it is now."""
        now = time.monotonic()
        return sorted(s for s, (_, t) in self.companions.items() if now - t <= COMPANION_SILENT_S)

    def _watch_companions(self) -> None:
        """Say once when a companion goes silent (counted gone) and when it is back."""
        live = set(self.live_companions())
        for sysid in sorted(set(self.companions) - live - self.gone):
            log.warning("companion %d silent for %.0f s: counted gone", sysid, COMPANION_SILENT_S)
            self.gone.add(sysid)
        for sysid in sorted(self.gone & live):
            log.info("companion %d is back", sysid)
            self.gone.discard(sysid)

    def _to_companions(self, msg: Any) -> None:
        assert self.team is not None
        for addr, _ in self.companions.values():
            self.team.send(msg, ids.GROUNDSTATION_SYSID, ids.GROUNDSTATION_COMPID, addr)

    # ------------------------------------------------------------------ the world's feed

    def _on_feed(self, msg: Any, addr: Address) -> None:
        kind = msg.get_type()
        self.world_addr = addr
        if kind == "UAVTRACK_OBSERVATION":
            self._observation(msg)
            return
        if kind in ("LOCAL_POSITION_NED", "ATTITUDE", "HEARTBEAT"):
            src = msg.get_srcSystem()
            if src in self.uav_ids:
                self.telemetry.setdefault(src, {})[kind] = msg
        elif kind == "UAVTRACK_WORLD_TICK":
            self._tick(msg, addr)

    def _observation(self, msg: Any) -> None:
        fused = self.fuser.add(msg)
        if fused is None:
            self.counts["rejected"] += 1
            return
        for usec, i, state, cov in fused:
            self._send_track(usec, i, state, cov)

    def _send_track(self, usec: int, i: int, state: np.ndarray, cov: np.ndarray) -> None:
        assert self.team is not None
        msg = self.team.mav.MAVLink_uavtrack_track_message(
            usec, i, len(self.target_ids), *map(float, state), [float(c) for c in cov[_UPPER]]
        )
        self._to_companions(msg)
        self.recent_tracks.append(msg)
        self.counts["tracks_sent"] += 1
        self.latest[i] = (np.asarray(state, dtype=float), time.monotonic())
        if self.picture is not None:
            self._guarded(self.picture.track, usec / 1e6, i, state, cov)

    async def targets_to_gcs(self) -> None:
        """Every fused target to the GCS link as ADSB_VEHICLE, GCS_TARGETS_HZ times a second
        (QGroundControl and MAVProxy draw them as traffic, callsign = the target's id)."""

        def send() -> None:
            if self.gcs is None:
                return
            now = time.monotonic()
            for i, (state, wall) in sorted(self.latest.items()):
                msg = target_adsb(self.gcs.mav, i, self.target_ids[i], tuple(state[:4]),
                                  self.datum, now - wall)  # fmt: skip
                self.gcs.send(msg, ids.GROUNDSTATION_SYSID, ids.GROUNDSTATION_COMPID)
                self.counts["gcs_targets_sent"] += 1

        await repeat_until(self.done, 1.0 / GCS_TARGETS_HZ, send)

    def _reported_picture(self) -> list[Any]:
        """The team picture from the companions' own reports (a real clock: no world ticks)."""
        assert self.team is not None
        now = time.monotonic()
        heard = [(s, m) for s, (m, wall) in sorted(self.reports.items())
                 if now - wall <= COMPANION_SILENT_S]  # fmt: skip
        out = []
        for sysid, m in heard:
            seen = self.companions.get(sysid)
            alive = seen is not None and now - seen[1] <= COMPANION_SILENT_S
            status = (int(m.status) & 3) | (4 if alive else 0)
            out.append(self.team.mav.MAVLink_uavtrack_team_member_message(
                m.time_usec, sysid, len(heard), m.north, m.east, m.yaw, status
            ))  # fmt: skip
        return out

    async def pictures(self) -> None:
        """Every dt_s: the team picture from the companions' reports, while the world does not
        tick (with ticks, :meth:`_tick` sends the world's)."""
        period = self.scenario.time.dt_s

        said = time.monotonic()

        def send() -> None:
            nonlocal said
            if time.monotonic() - self.world_tick_wall_s > 2 * period + 1.0:
                picture = self._reported_picture()
                for m in picture:
                    self._to_companions(m)
                if picture:
                    self.last_picture = picture
                if self.picture is not None:
                    self._guarded(self._picture_members, picture)
                    now_s = self.picture.time_s
                    self._guarded(self.picture.advance, int(now_s // period), now_s)
                if time.monotonic() - said >= PROGRESS_PERIOD_S:
                    said = time.monotonic()
                    log.info("team picture of %d reported members; %d companions heard; %d"
                             " tracks sent", len(picture), len(self.live_companions()),
                             self.counts["tracks_sent"])  # fmt: skip

        await repeat_until(self.done, period, send)

    def _tick(self, msg: Any, addr: Address) -> None:
        assert self.team is not None and self.feed is not None
        self.counts["ticks"] += 1
        self.world_tick_wall_s = time.monotonic()
        now = time.monotonic()
        members = []
        for u in self.scenario.uavs:
            tel = self.telemetry.get(u.uav_id, {})
            lp, att, hb = tel.get("LOCAL_POSITION_NED"), tel.get("ATTITUDE"), tel.get("HEARTBEAT")
            if lp is None or att is None:
                continue
            seen = self.companions.get(u.uav_id)
            status = member_status(hb, seen is not None and now - seen[1] <= COMPANION_SILENT_S)
            members.append((u.uav_id, lp, att, status))
        mav = self.team.mav
        picture = [
            mav.MAVLink_uavtrack_team_member_message(
                int(lp.time_boot_ms) * 1000, sysid, len(members), lp.x, lp.y, att.yaw, status
            )
            for sysid, lp, att, status in members
        ]
        picture.append(
            mav.MAVLink_uavtrack_world_tick_message(
                msg.time_usec, msg.step, msg.total_steps, msg.seed
            )
        )
        for m in picture:
            self._to_companions(m)
        self.last_picture = picture
        self.feed.send(
            mav.MAVLink_uavtrack_lockstep_ack_message(msg.time_usec, msg.step),
            ids.GROUNDSTATION_SYSID,
            ids.GROUNDSTATION_COMPID,
            addr,
        )
        if self.picture is not None:  # after the ACK: the world never waits for the picture
            self._guarded(self._picture_members, picture)
            self._guarded(self.picture.advance, int(msg.step), int(msg.time_usec) / 1e6,
                          int(msg.total_steps))  # fmt: skip
        if int(msg.step) % 20 == 0 or msg.step == msg.total_steps:
            log.info(
                "step %d/%d: %d tracks sent, %d companions heard, %d team members",
                msg.step, msg.total_steps, self.counts["tracks_sent"],
                len(self.live_companions()), len(members),
            )
        if msg.step >= msg.total_steps:
            self.done.set()

    async def heartbeats(self) -> None:
        feed = self.feed
        assert self.team is not None and feed is not None
        hb = self.team.mav.MAVLink_heartbeat_message(ids.MAV_TYPE_GCS, 8, 0, 0, 4, 3)

        def beat() -> None:
            self._watch_companions()
            self._to_companions(hb)
            if self.world_addr is not None:
                feed.send(hb, ids.GROUNDSTATION_SYSID, ids.GROUNDSTATION_COMPID, self.world_addr)

        await repeat_until(self.done, 1.0, beat)

    async def run(
        self, exit_at_end: bool = True, web: tuple[str, int, str | None] | None = None
    ) -> None:
        """Until the world announces the end of the run (or for ever). ``web`` (host, port,
        token): serve the operator's live map there (uavtrack/web/server.py)."""
        await self.open()
        if self.signing_key is None:
            log.warning(UNSIGNED_WARNING)
        runner = None
        try:
            if web is not None:
                from uavtrack.web.server import make_app, serve

                if self.picture is None:
                    self.picture = Picture(self.scenario)
                picture = self.picture
                app = make_app(lambda frame: picture.state(time.monotonic()), token=web[2])
                runner, _ = await serve(app, web[0], web[1])
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self.heartbeats())
                tg.create_task(self.pictures())
                tg.create_task(self.targets_to_gcs())
                if exit_at_end:
                    await self.done.wait()
                    await asyncio.sleep(0.3)  # the last frames
                    self.done.set()
                else:
                    await asyncio.Event().wait()
        finally:
            if runner is not None:
                await runner.cleanup()
            self.close()
            log_link_stats(log, [self.feed, self.team, self.gcs])
        log.info(
            "done: %d tracks sent over %d ticks; %d frames rejected",
            self.counts["tracks_sent"], self.counts["ticks"], self.counts["rejected"],
        )

