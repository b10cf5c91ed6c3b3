"""The operator's picture of a run: what the ground-station service hears, as one JSON document.

The ground-station service (live) and ``uavtrack replay`` (a recording) feed a :class:`Picture`
with what they hear: fused tracks, team members' poses, the companions' decisions
(UAVTRACK_DECISION) and STATUSTEXTs, and which companions are heard. :meth:`Picture.state` is
then the document that ``GET /api/state`` returns and the live page draws (docs/web.md lists
its fields). Wall-clock times are passed in, never read here.

What it computes itself, with the planner's own code:
- each target's intent class and predicted paths (eq. 6-13: ``predict_target`` of
  planner/tactics/strategy_policy.py, on the fused history);
- the MDA-Voronoi regions of the UAVs heard (eq. 15-16: ``mda_partition``) on the planning grid,
  and the obstacles inflated by d_min (the hulls the planner plans around);
- each target's tracking loss so far, *as the operator can know it*: the decision steps at whose
  end no UAV's sensing disc held the target's fused estimate (the true loss of eq. 2 needs the
  truth, which only the simulator has);
- the alarms: a companion silent, a target lost for more than ``LOST_ALARM_S``, a safety-layer
  intervention in the last ``SAFETY_ALARM_S``, frames lost on a companion's link.
"""

from __future__ import annotations

import math
import re
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from planner.config import Scenario
from planner.partition.mda import mda_partition
from planner.partition.planning_map import PlanningMap
from planner.sim.simulator import build_snapshot
from planner.sim.snapshot import TrackHistory
from planner.tactics.strategy_policy import predict_target
from planner.world.geometry import WorldMap
from planner.world.sensing import sensed
from uavtrack.link.ids import DECISION_STATES
from uavtrack.service import COMPANION_SILENT_S

#: A target outside every sensing disc this long raises an alarm (s of run time).
LOST_ALARM_S = 5.0
#: A safety-layer intervention stays an alarm this long (wall s).
SAFETY_ALARM_S = 5.0
#: Frames lost on a companion's link within this long are an alarm (wall s).
LINK_ALARM_S = 10.0
#: How far ahead the predicted paths are drawn (s).
PREDICTION_HORIZON_S = 30.0
#: The 95 % ellipse of a 2-D Gaussian: the square root of chi-square(2) at 0.95.
ELLIPSE_SCALE = math.sqrt(5.991464547107979)
#: The regions are sent on a grid of at most this many cells along the arena's longer side
#: (every k-th cell of the planning grid).
REGION_CELLS = 100
#: A companion's STATUSTEXT on a change of plan (companion/app.py).
PLAN_TEXT = re.compile(r"uavtrack (\d+): ([a-z-]+), target (\S+)")
#: How many STATUSTEXTs the picture keeps.
EVENTS_KEPT = 30


def ellipse(cov_xy: np.ndarray) -> dict[str, float]:
    """The 95 % ellipse of a position covariance (2, 2): semi-axes (m) and the major axis'
    angle from +x (rad).

    >>> e = ellipse(np.diag([4.0, 1.0]))
    >>> round(e["major_m"] / ELLIPSE_SCALE, 6), round(e["minor_m"] / ELLIPSE_SCALE, 6), e["angle_rad"]
    (2.0, 1.0, 0.0)
    """
    c = 0.5 * (np.asarray(cov_xy, dtype=float) + np.asarray(cov_xy, dtype=float).T)
    values, vectors = np.linalg.eigh(c)
    values = np.clip(values, 0.0, None)
    major = vectors[:, 1]
    angle = math.atan2(float(major[1]), float(major[0]))
    if angle < -math.pi / 2 or angle >= math.pi / 2:  # an axis, not a direction: in [-90°, 90°)
        angle = angle - math.pi if angle >= math.pi / 2 else angle + math.pi
    return {
        "major_m": ELLIPSE_SCALE * math.sqrt(float(values[1])),
        "minor_m": ELLIPSE_SCALE * math.sqrt(float(values[0])),
        "angle_rad": angle + 0.0,
    }


@dataclass
class _Uav:
    pose: tuple[float, float, float] | None = None
    status: int = 0
    heard_wall_s: float | None = None
    decision: Any = None
    safety_count: int = 0
    safety_wall_s: float = -math.inf
    seq: int | None = None
    frames: int = 0
    frames_lost: int = 0
    lost_wall_s: float = -math.inf
    said: tuple[str, str | None] | None = None  # (state, target) of its last STATUSTEXT


@dataclass
class _Target:
    state: np.ndarray | None = None
    cov: np.ndarray | None = None
    time_s: float = 0.0
    lost_steps: int = 0
    seen_time_s: float | None = None  # run time a sensing disc last held the estimate


@dataclass
class Picture:
    scenario: Scenario
    world: WorldMap | None = None
    step: int = 0
    total_steps: int = 0
    time_s: float = 0.0
    events: deque[dict[str, Any]] = field(default_factory=lambda: deque(maxlen=EVENTS_KEPT))

    def __post_init__(self) -> None:
        sc = self.scenario
        if self.world is None:
            self.world = WorldMap.from_scenario(sc)
        self.total_steps = self.total_steps or sc.time.steps
        self.target_ids = tuple(t.target_id for t in sc.targets)
        self.uav_index = {u.uav_id: j for j, u in enumerate(sc.uavs)}
        self.uavs = {u.uav_id: _Uav() for u in sc.uavs}
        self.targets = [_Target() for _ in sc.targets]
        self.history = TrackHistory(self.target_ids, sc.algorithm.dt_o_s, sc.time.physics_dt_s)
        a = sc.algorithm
        self.planning_map = PlanningMap(self.world, a.d_min_m, a.grid_resolution_m)
        self._analysis: tuple[tuple[int, tuple[int, ...]], dict[str, Any]] | None = None
        self._analysed_wall_s = -math.inf
        self._counted_step = -1

    # ------------------------------------------------------------------ what is heard

    def track(self, time_s: float, index: int, state: np.ndarray, cov: np.ndarray) -> None:
        """A fused estimate of target ``index`` (state x, y, vx, vy; covariance 4 x 4); one with
        a non-finite value is ignored."""
        if not (np.all(np.isfinite(state)) and np.all(np.isfinite(cov))):
            return
        t = self.targets[index]
        t.state, t.cov = np.asarray(state, dtype=float), np.asarray(cov, dtype=float)
        t.time_s = float(time_s)
        self.history.append(self.target_ids[index], float(time_s), t.state, t.cov)
        self.time_s = max(self.time_s, float(time_s))

    def member(self, sysid: int, x_m: float, y_m: float, heading_rad: float, status: int) -> None:
        """A team member's pose in the arena frame; status bits as UAVTRACK_TEAM_MEMBER's (bit
        2: its companion is heard). A pose with a non-finite value is ignored."""
        if sysid in self.uavs and all(map(math.isfinite, (x_m, y_m, heading_rad))):
            self.uavs[sysid].pose = (float(x_m), float(y_m), float(heading_rad))
            self.uavs[sysid].status = int(status)

    def heard(self, sysid: int, seq: int, wall_s: float) -> None:
        """A frame from ``sysid``'s companion, with its MAVLink sequence number: a gap in the
        sequence is frames lost on that link."""
        u = self.uavs.get(sysid)
        if u is None:
            return
        if u.seq is not None:
            gap = (int(seq) - u.seq - 1) % 256
            if 0 < gap < 128:  # a larger jump is a restart or a reordering, not a loss
                u.frames_lost += gap
                u.lost_wall_s = wall_s
        u.seq = int(seq)
        u.frames += 1
        u.heard_wall_s = wall_s

    def decision(self, sysid: int, msg: Any, wall_s: float) -> None:
        """A companion's UAVTRACK_DECISION."""
        u = self.uavs.get(sysid)
        if u is None:
            return
        u.decision = msg
        if int(msg.flags) & 2:
            u.safety_count += 1
            u.safety_wall_s = wall_s

    def statustext(self, sysid: int, text: str, time_s: float) -> None:
        """A companion's STATUSTEXT: kept as an event; one that tells its state and target
        (``uavtrack N: green, target T1``) stands for its decision where none is heard (a
        recording of the vehicles' links has no UAVTRACK_DECISION)."""
        if sysid not in self.uavs:
            return
        self.events.append({"time_s": round(float(time_s), 2), "from": sysid, "text": text})
        said = PLAN_TEXT.fullmatch(text)
        if said is None or said.group(2) not in DECISION_STATES:
            return
        target = said.group(3)
        if target == "-" or target in self.target_ids:
            self.uavs[sysid].said = (said.group(2), None if target == "-" else target)

    def advance(self, step: int, time_s: float, total_steps: int | None = None) -> None:
        """Decision step ``step`` begins: the step before it is counted in the loss."""
        self.step, self.time_s = int(step), max(self.time_s, float(time_s))
        if total_steps:
            self.total_steps = int(total_steps)
        if step <= self._counted_step:
            return
        # Steps skipped (a real clock's step comes from the newest track's time) are each judged
        # by what is known now.
        steps = int(step) - max(self._counted_step, 0)
        self._counted_step = int(step)
        for t in self.targets:
            if t.state is None:
                continue
            if self._sensed(t.state[:2]):
                t.seen_time_s = float(time_s)
            elif step > 0:
                t.lost_steps += steps

    def _sensed(self, position_m: np.ndarray) -> bool:
        """Whether some UAV senses a point: in its disc, with line of sight (eq. 2)."""
        heard = [(u.pose, self.scenario.uavs[self.uav_index[uid]].sensing_radius_m)
                 for uid, u in self.uavs.items() if u.pose is not None]  # fmt: skip
        if not heard:
            return False
        positions = np.array([p[:2] for p, _ in heard])
        radius = np.array([r for _, r in heard])
        return bool(sensed(positions, np.asarray(position_m)[None], radius, self.world).any())

    # ------------------------------------------------------------------ the document

    def _analyse(self, wall_s: float) -> dict[str, Any]:
        """Intents, predicted paths and the MDA-Voronoi regions of the UAVs whose companions
        are heard (a silent one's teammates partition without it): once per decision step and
        set of UAVs, and at most once per dt_s of wall time while neither changes (a real clock
        with no tracks yet has no steps)."""
        sc, a = self.scenario, self.scenario.algorithm
        heard = [u for u in sc.uavs
                 if self.uavs[u.uav_id].pose is not None and self.uavs[u.uav_id].status & 4]
        key = (self.step, tuple(u.uav_id for u in heard))
        if self._analysis is not None and self._analysis[0] == key and (
            wall_s - self._analysed_wall_s < sc.time.dt_s or self.step > 0
        ):
            return self._analysis[1]
        self._analysed_wall_s = wall_s
        out: dict[str, Any] = {"targets": {}, "regions": None}
        if heard:
            poses = [self.uavs[u.uav_id].pose for u in heard]
            snap = build_snapshot(replace(sc, uavs=tuple(heard)), self.world, self.step,
                                  self.time_s, poses, self.history.views())  # fmt: skip
            radius = min(u.sensing_radius_m for u in heard)
            for track in snap.tracks:
                if len(track.history_time_s) < 2:
                    continue
                p = predict_target(track, self.world, snap, radius, PREDICTION_HORIZON_S, None)
                out["targets"][track.target_id] = {
                    "intent": p.intent.motion,
                    "intent_probability": round(float(p.intent.probability), 3),
                    "paths": [
                        {"points_m": np.round(path.points_m, 1).tolist(),
                         "probability": round(float(path.probability), 3)}
                        for path in p.paths
                    ],
                }  # fmt: skip
            pm = self.planning_map
            labels, _ = mda_partition(pm, snap.uav_positions_m(), snap.uav_headings_rad(),
                                      a.alpha_tilde, a.beta_tilde)  # fmt: skip
            stride = max(1, math.ceil(max(pm.nx, pm.ny) / REGION_CELLS))
            grid = labels.reshape(pm.ny, pm.nx)[stride // 2 :: stride, stride // 2 :: stride]
            out["regions"] = {
                "nx": int(grid.shape[1]),
                "ny": int(grid.shape[0]),
                "cell_m": [self.world.width_m / pm.nx * stride, self.world.height_m / pm.ny * stride],
                "uav_ids": [u.uav_id for u in heard],
                # Row-major from the arena's bottom row (y = 0): the UAV's index in uav_ids,
                # -1 inside obstacles.
                "labels": grid.astype(int).ravel().tolist(),
            }
        self._analysis = (key, out)
        return out

    def alarms(self, wall_s: float) -> list[dict[str, Any]]:
        out = []
        for uid, u in sorted(self.uavs.items()):
            if u.heard_wall_s is not None and wall_s - u.heard_wall_s > COMPANION_SILENT_S:
                out.append({"kind": "companion-silent", "uav": uid,
                            "text": f"companion {uid} silent for {wall_s - u.heard_wall_s:.0f} s"})
            if wall_s - u.safety_wall_s <= SAFETY_ALARM_S:
                out.append({"kind": "safety", "uav": uid,
                            "text": f"safety layer changed UAV {uid}'s action"
                                    f" ({u.safety_count} times so far)"})
            if wall_s - u.lost_wall_s <= LINK_ALARM_S:
                out.append({"kind": "link", "uav": uid,
                            "text": f"link of companion {uid} lost {u.frames_lost} frames"
                                    f" of {u.frames + u.frames_lost}"})
        for tid, t in zip(self.target_ids, self.targets, strict=True):
            if t.state is None:
                continue
            since = t.seen_time_s if t.seen_time_s is not None else 0.0
            if self.time_s - since > LOST_ALARM_S:
                out.append({"kind": "target-lost", "target": tid,
                            "text": f"target {tid} in no sensing disc for"
                                    f" {self.time_s - since:.0f} s"})
        return out  # fmt: skip

    def state(self, wall_s: float) -> dict[str, Any]:
        """The whole picture now (``GET /api/state``; fields in docs/web.md)."""
        sc, pm = self.scenario, self.planning_map
        analysis = self._analyse(wall_s)
        uavs = []
        for spec in sc.uavs:
            u = self.uavs[spec.uav_id]
            d = u.decision
            entry: dict[str, Any] = {
                "id": spec.uav_id,
                "heard": u.pose is not None,
                "x_m": None, "y_m": None, "heading_rad": None,
                "sensing_radius_m": spec.sensing_radius_m,
                "armed": bool(u.status & 1),
                "engaged": bool(d.flags & 1) if d is not None else bool(u.status & 2),
                "companion_age_s": None if u.heard_wall_s is None
                else round(wall_s - u.heard_wall_s, 2),
                "frames_lost": u.frames_lost,
                "safety_interventions": u.safety_count,
                "state": (DECISION_STATES[d.state] if d.state < len(DECISION_STATES)
                          else None) if d is not None else (u.said[0] if u.said else None),
                "target": (self.target_ids[d.target_index]
                           if d.target_index < len(self.target_ids) else None) if d is not None
                else (u.said[1] if u.said else None),
                "aim_m": (None if d is None or not (math.isfinite(d.aim_x) and math.isfinite(d.aim_y))
                          else [round(float(d.aim_x), 1), round(float(d.aim_y), 1)]),
            }  # fmt: skip
            if u.pose is not None:
                entry["x_m"], entry["y_m"] = round(u.pose[0], 2), round(u.pose[1], 2)
                entry["heading_rad"] = round(u.pose[2], 4)
            uavs.append(entry)
        targets = []
        for tid, t in zip(self.target_ids, self.targets, strict=True):
            entry = {"id": tid, "tracked": t.state is not None, "loss_steps": t.lost_steps}
            if t.state is not None and t.cov is not None:
                entry.update({
                    "x_m": round(float(t.state[0]), 2), "y_m": round(float(t.state[1]), 2),
                    "vx_mps": round(float(t.state[2]), 2), "vy_mps": round(float(t.state[3]), 2),
                    "ellipse": {k: round(v, 3) for k, v in ellipse(t.cov[:2, :2]).items()},
                    "age_s": round(max(0.0, self.time_s - t.time_s), 2),
                    "unseen_s": round(self.time_s - (t.seen_time_s or 0.0), 2),
                    **analysis["targets"].get(tid, {"intent": None, "paths": []}),
                })  # fmt: skip
            targets.append(entry)
        return {
            "scenario": sc.name,
            "step": self.step,
            "total_steps": self.total_steps,
            "time_s": round(self.time_s, 2),
            "arena": {"width_m": self.world.width_m, "height_m": self.world.height_m},
            "d_min_m": sc.algorithm.d_min_m,
            "obstacles": [np.round(np.asarray(o.vertices_m), 2).tolist() for o in sc.obstacles],
            "hulls": [np.round(h.vertices_m, 2).tolist() for h in pm.hulls],
            "uavs": uavs,
            "targets": targets,
            "regions": analysis["regions"],
            "alarms": self.alarms(wall_s),
            "events": list(self.events),
        }
