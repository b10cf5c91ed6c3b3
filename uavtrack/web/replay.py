"""``uavtrack replay TLOG --web PORT``: a recorded run in the live map's page, with a slider.

The recording is the mock's (or a vehicle link's) .tlog: every frame the world, the vehicles and
the companions exchanged. It is read once, in order, into the same :class:`Picture` the ground
station keeps live: the stations' observations filtered and fused as the ground station does
(groundstation/fusing.py), each vehicle's telemetry for the team (its global position through
the team's datum), the companions' STATUSTEXTs for their states and targets, and their frames for link health. One frame of the picture is kept
at each of the world's ticks (decision steps), stamped with the recording's wall time.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import IO, Any

from tqdm import tqdm

from groundstation.fusing import ObservationFuser
from groundstation.service import member_status
from planner.config import Scenario
from planner.wire import decode_pose
from uavtrack.link import ids
from uavtrack.link.datum import Datum
from uavtrack.tlog_dump import messages
from uavtrack.service import COMPANION_SILENT_S
from uavtrack.usage import UsageError
from uavtrack.web.picture import Picture


def replay_frames(tlog: Path, scenario: Scenario, progress: IO[str] | None = sys.stderr
                  ) -> list[dict[str, Any]]:  # fmt: skip
    """The picture at every world tick of ``tlog`` (each with ``replay``: its frame number and
    the count)."""
    picture = Picture(scenario)
    fuser = ObservationFuser(scenario)
    uav_ids = {u.uav_id for u in scenario.uavs}
    telemetry: dict[int, dict[str, Any]] = {}
    heard_wall: dict[int, float] = {}
    datum = Datum.of(scenario.link)
    frames: list[dict[str, Any]] = []
    size = tlog.stat().st_size if tlog.is_file() else 0
    bar = tqdm(total=size, unit="B", unit_scale=True, desc="replay: reading",
               disable=progress is None, file=progress)  # fmt: skip
    read = 0
    for msg in messages(tlog):
        read += len(msg.get_msgbuf()) + 8
        if read - bar.n > 1 << 20:
            bar.update(read - bar.n)
        kind, src, comp = msg.get_type(), msg.get_srcSystem(), msg.get_srcComponent()
        wall = float(msg._timestamp)
        if kind == "UAVTRACK_OBSERVATION":
            for usec, i, state, cov in fuser.add(msg) or []:
                picture.track(usec / 1e6, i, state, cov)
        elif src in uav_ids and comp == ids.COMPANION_COMPID:
            picture.heard(src, msg.get_seq(), wall)
            heard_wall[src] = wall
            if kind == "STATUSTEXT":
                picture.statustext(src, str(msg.text), picture.time_s)
            elif kind == "UAVTRACK_DECISION":
                picture.decision(src, msg, wall)
        elif src in uav_ids and kind in ("GLOBAL_POSITION_INT", "ATTITUDE", "HEARTBEAT"):
            telemetry.setdefault(src, {})[kind] = msg
        elif kind == "UAVTRACK_WORLD_TICK":
            for sysid, tel in sorted(telemetry.items()):
                gp, att = tel.get("GLOBAL_POSITION_INT"), tel.get("ATTITUDE")
                if gp is None or att is None:
                    continue
                # The team's one map: the global position through the datum (each vehicle's
                # local frame has its own origin, as the companions read it too).
                x, y, _ = datum.to_arena(gp.lat / 1e7, gp.lon / 1e7, gp.alt / 1000.0)
                alive = wall - heard_wall.get(sysid, -1e18) <= COMPANION_SILENT_S
                picture.member(sysid, x, y, decode_pose(0.0, 0.0, att.yaw)[2],
                               member_status(tel.get("HEARTBEAT"), alive))  # fmt: skip
            if frames and frames[-1]["step"] == int(msg.step):
                continue  # the same tick again (it is resent until every participant answers)
            picture.advance(int(msg.step), int(msg.time_usec) / 1e6, int(msg.total_steps))
            frames.append(picture.state(wall))
    bar.update(size - bar.n)
    bar.close()
    if not frames:
        raise UsageError(f"{tlog}: no world ticks in this recording (is it sitl-mock.tlog of a"
                         " run?)")  # fmt: skip
    for k, frame in enumerate(frames):
        frame["replay"] = {"frame": k, "frames": len(frames)}
    return frames
