"""The ``strategy`` policy: Sect. 3.1-3.4 without learning.

Every decision step, for each fused track: intent (eq. 8-13) -> the window of h(η) samples ->
the LCE line (eq. 7) -> predicted paths over the planning horizon, branching round obstacles
(eq. 6). Every point of every predicted path gets its MDA-Voronoi owner (eq. 15-16). Each UAV
then collects the curves it owns inside its maximum reachable region (eq. 18), picks what to
track by Def. 6 / Fig. 6, moves its virtual tracking point P̃ at its speed V along that curve,
and takes the action of eq. (26) that closes best on the first hop of its MDA route to P̃ while
keeping d_min from obstacles and other UAVs (:mod:`planner.tactics.actions`).

Relay planning (:mod:`planner.tactics.relay`, Fig. 1b and Theorem 1; on by default): over a longer
horizon, the team picks which UAV meets which target where on its extended trunk line and then
flies along it. A UAV whose relay plan adds coverage follows that plan (case ``relay``: aim at
the meeting point, then ahead along the target's direction); the others keep Def. 6.

Acquisition (:mod:`planner.tactics.acquisition`, beyond the paper; on by default): a target that
no UAV senses gets one pursuer, the nearest UAV that senses nothing, which flies at the target's
estimate (case ``acquire``) whatever its relay plan or Def. 6 choice was.

Planning horizon (docs/paper-notes.md, "prediction horizon"): with the paper's Δt_p = η Δt̄_p
(1.5-3 s) a predicted trajectory is only a few metres long, far shorter than r, so Fig. 6 could not
arise; the eq. (13) window sets the reachable region S̃ (eq. 18) as the paper says, while the
trunk line is extended over ``planning_horizon_s`` (20 s by default) for Def. 6.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.tactics.acquisition import acquisition_pairs
from planner.tactics.actions import ACTIONS_RAD, action_margins_m, safe_action_among
from planner.config import Scenario
from planner.world.geometry import WorldMap
from planner.predict.intent import IntentEstimate, estimate_intent
from planner.predict.spread import (
    PREDICTION_GROWTH,
    closed_loop_spread_m,
    disc_probability,
    position_sigma_m,
)
from planner.partition.mda import mda_each_to_point, nearest_uav_by_mda
from planner.partition.planning_map import PlanningMap
from planner.partition.regions import reachable_radius_m
from planner.tactics.relay import (
    DEFAULT_DISCOUNT_S,
    DEFAULT_ERROR_GROWTH_MPS,
    DEFAULT_ERROR_M,
    DEFAULT_STEP_S,
    RelayPlan,
    plan_aim_m,
    plan_relay,
    predicted_positions,
)
from planner.world.sensing import sensed
from planner.sim.snapshot import TREND_WINDOW_S, Snapshot, TrackView, UavPose
from planner.tactics.strategy import (
    NOT_INVOLVED,
    Choice,
    Curve,
    advance_along,
    choose_curve,
    curves_in_reach,
)
from planner.predict.trunk import BranchMemory, PredictedPath, lce_line, predict_paths, resample_window

FloatArray = NDArray[np.float64]

GREEN, RED, YELLOW = "green", "red", "yellow"
#: The case of a UAV that follows its relay plan (planner/tactics/relay.py) rather than Def. 6.
RELAY = "relay"
#: The case of a UAV flying at the estimate of a target nobody senses (acquisition.py).
ACQUIRE = "acquire"
#: How far ahead along the target's direction a UAV on the target's line steers (m).
RELAY_LEAD_M = 10.0
#: The relay plans' error models (planner/tactics/relay.py, docs/paper-notes.md "Relay planning").
FIXED_ERROR = "fixed"
CLOSED_LOOP_ERROR = "closed-loop"
RELAY_ERRORS = (FIXED_ERROR, CLOSED_LOOP_ERROR)
#: The strategy's switches: its ablations of the paper's parts and its relay-planning options.
#: Every policy built on it carries the same fields and hands them on (planner/sim/factory.py,
#: planner/learn/nashq.py).
STRATEGY_SWITCHES = (
    "use_mda", "use_intent", "use_relay", "use_acquisition", "relay_error", "keep_held",
    "relay_needs_spare",
)  # fmt: skip


def check_relay_error(name: str) -> None:
    """A ValueError naming the choices unless ``name`` is one of :data:`RELAY_ERRORS`."""
    if name not in RELAY_ERRORS:
        raise ValueError(f"relay_error must be one of {RELAY_ERRORS}, not {name!r}")
DEFAULT_PLANNING_HORIZON_S = 20.0
#: How far ahead a not-involved UAV looks for a place to meet a target.
DEFAULT_INTERCEPT_HORIZON_S = 120.0


@dataclass(frozen=True)
class UavPlan:
    """One UAV's decision: its tracking state (green: senses a target; red: involved but not
    sensing; yellow: not involved, patrolling), the Fig. 6 case, the target, P̃, the aim point,
    the action and whether it was safe."""

    uav_id: int
    state: str
    case: str
    target_id: str | None
    virtual_point_m: FloatArray
    aim_m: FloatArray
    action_rad: float
    safe: bool


@dataclass(frozen=True)
class StrategyInfo:
    """What the strategy computed at one decision step (for logs and pictures)."""

    step: int
    time_s: float
    intents: tuple[IntentEstimate, ...]
    paths: dict[str, tuple[PredictedPath, ...]]
    plans: tuple[UavPlan, ...]


@dataclass
class _Pending:
    obstacle: int
    origin_m: FloatArray
    direction: FloatArray


@dataclass
class TargetPrediction:
    """Per-target output of the prediction stage: the intent, the predicted paths of Def. 6, and
    the trunk line's straight extension over the intercept horizon (clipped to the arena)."""

    intent: IntentEstimate
    paths: tuple[PredictedPath, ...]
    long_points_m: FloatArray
    long_times_s: FloatArray
    direction: FloatArray


def straight_extension(
    origin_m: FloatArray,
    direction: FloatArray,
    speed_mps: float,
    horizon_s: float,
    world: WorldMap,
    step_s: float = 1.0,
) -> tuple[FloatArray, FloatArray]:
    """Points of the trunk line ahead of the target every ``step_s`` up to ``horizon_s``, stopping
    where the line leaves the arena (targets stay inside it)."""
    t = np.arange(0.0, horizon_s + 1e-9, step_s)
    pts = origin_m[None, :] + t[:, None] * speed_mps * direction[None, :]
    inside = world.inside_arena(pts)
    stop = max(1, int(np.argmin(inside)) if not inside.all() else len(pts))
    return pts[:stop], t[:stop]


def predict_target(
    track: TrackView,
    world: WorldMap,
    snapshot: Snapshot,
    sensing_radius_m: float,
    horizon_s: float,
    memory: BranchMemory | None,
    use_intent: bool = True,
    intercept_horizon_s: float = 120.0,
    trend_window_s: float = TREND_WINDOW_S,
) -> TargetPrediction:
    """Intent (eq. 8-13), the LCE line over h(η) samples (eq. 7, 12) and the predicted paths."""
    a = snapshot.algorithm
    intent = estimate_intent(
        track.target_id,
        track.history_time_s,
        track.history_position_m,
        track.history_velocity_mps,
        world,
        alpha=a.alpha,
        beta=a.beta,
        delta_m=a.delta_m,
        dt_o_s=a.dt_o_s,
        h_bar=a.h_bar,
        dt_p_bar_s=a.dt_p_bar_s,
    )
    count = intent.samples if use_intent else a.h_bar
    samples = resample_window(
        track.history_time_s, track.history_position_m, track.time_s, a.dt_o_s, count
    )
    line = lce_line(samples, sensing_radius_m)
    speed = float(np.linalg.norm(track.velocity_mps))
    paths = predict_paths(track.target_id, line, speed, horizon_s, world, memory)
    direction = trend_direction(track, line.direction, trend_window_s, sensing_radius_m)
    long_pts, long_t = straight_extension(line.end_m, direction, speed, intercept_horizon_s, world)
    return TargetPrediction(intent, paths, long_pts, long_t, direction)


#: A track counts as straight over the trend window when its net displacement is at least this
#: share of the path flown.
STRAIGHTNESS = 0.9


def trend_direction(
    track: TrackView, short_direction: FloatArray, window_s: float, sensing_radius_m: float
) -> FloatArray:
    """The direction the long-horizon prediction extends along: the LCE line (eq. 7) of the
    last ``window_s`` seconds when the track has been nearly straight over them (decoy turns
    average out), else the short window's LCE direction (the target is turning)."""
    count = max(2, int(round(window_s)) + 1)
    samples = resample_window(
        track.history_time_s, track.history_position_m, track.time_s, window_s, count
    )
    flown = float(np.linalg.norm(np.diff(samples, axis=0), axis=1).sum())
    net = float(np.linalg.norm(samples[-1] - samples[0]))
    if flown <= 1e-9 or net < STRAIGHTNESS * flown:
        return np.asarray(short_direction, dtype=float)
    return np.asarray(lce_line(samples, sensing_radius_m).direction, dtype=float)


@dataclass(frozen=True)
class Steering:
    """Per UAV: the point steered at (the first hop of its MDA route to its aim, or the aim when
    no route exists), the action of eq. (26), whether a safe action existed, and every action's
    margin to the collision constraint (:func:`~planner.tactics.actions.action_margins_m`, (N, A),
    the turn limit not applied)."""

    aim_m: FloatArray
    action_rad: FloatArray
    safe: NDArray[np.bool_]
    margins_m: FloatArray


def steer_toward(
    snapshot: Snapshot,
    pm: PlanningMap,
    aims_m: FloatArray,
    which: Sequence[int] | None = None,
) -> Steering:
    """The safe action of eq. (26) of each UAV in ``which`` (default: all, in snapshot order)
    toward the first hop of its MDA route (eq. 15) to its aim point (``aims_m``, one row per UAV
    in ``which``), keeping d_min from obstacles and every other UAV. One UAV's action does not
    depend on the others' aims, so steering a few of them gives what steering all would."""
    a = snapshot.algorithm
    pos = snapshot.uav_positions_m()
    head = snapshot.uav_headings_rad()
    speeds = np.array([u.speed_mps for u in snapshot.uavs])
    n = len(pos)
    idx = np.arange(n) if which is None else np.asarray(which, dtype=np.int64)
    aims_m = np.asarray(aims_m, dtype=float).reshape(len(idx), 2)
    routes = mda_each_to_point(pm, pos[idx], head[idx], aims_m)
    steered = np.where(np.isfinite(routes.length_m)[:, None], routes.first_hop_m, aims_m)
    actions = np.zeros(len(idx))
    safe = np.zeros(len(idx), dtype=bool)
    margins = np.zeros((len(idx), len(ACTIONS_RAD)))
    for k, i in enumerate(idx):
        uav = snapshot.uavs[i]
        others = np.delete(np.arange(n), i)
        margins[k] = action_margins_m(
            pos[i],
            float(head[i]),
            uav.speed_mps,
            snapshot.dt_s,
            snapshot.world,
            pos[others],
            head[others],
            speeds[others],
            a.d_min_m,
        )
        actions[k], safe[k] = safe_action_among(
            margins[k], pos[i], float(head[i]), uav.speed_mps, uav.turn_limit_rad,
            snapshot.dt_s, steered[k],
        )  # fmt: skip
    return Steering(steered, actions, safe, margins)


#: At most this many planning maps are kept over resets, the oldest dropped first (each holds its
#: world alive, so a key, the world's id with the map's d_min and resolution, cannot be reused
#: while its map is kept). Training on a family of scenarios visits each in turn.
MAPS_KEPT = 16


def flown_info(
    info: StrategyInfo,
    snapshot: Snapshot,
    moved: Sequence[int],
    kinds: Sequence[str],
    targets: Sequence[int | None],
    points_m: FloatArray,
    steer: Steering,
) -> StrategyInfo:
    """The strategy's record of a step, with the plans of the UAVs ``moved`` replaced by what a
    policy built on it flies instead (a look-ahead candidate, a joint choice): the case is the
    choice's kind, the target its track index in ``targets`` (None: none), the virtual point
    ``points_m`` (one row per moved UAV) and the aim, action and safety of ``steer`` (as
    :func:`steer_toward` returned it for ``moved``). The state is the strategy's rule: green
    when the UAV senses its target now (eq. 2), red when it does not, yellow without a target.
    It is what the companion tells the operator of each UAV's plan."""
    if not len(moved):
        return info
    rows = np.asarray(moved, dtype=np.int64)
    radii = np.array([snapshot.uavs[i].sensing_radius_m for i in rows])
    tracks = snapshot.track_positions_m()
    # Only the moved UAVs' rows of eq. (2): the others keep the strategy's plans.
    now = sensed(snapshot.uav_positions_m()[rows], tracks, radii, snapshot.world)
    plans = list(info.plans)
    for k, i in enumerate(moved):
        t = targets[k]
        if t is None:
            state, tid = YELLOW, None
        else:
            state = GREEN if bool(now[k, t]) else RED
            tid = snapshot.tracks[t].target_id
        plans[i] = UavPlan(
            plans[i].uav_id, state, kinds[k], tid, np.asarray(points_m[k], dtype=float),
            np.asarray(steer.aim_m[k], dtype=float), float(steer.action_rad[k]),
            bool(steer.safe[k]),
        )  # fmt: skip
    return StrategyInfo(info.step, info.time_s, info.intents, info.paths, tuple(plans))


@dataclass
class StrategyPolicy:
    """Def. 6 strategies on the MDA-Voronoi partition, steering by the safe action of eq. (26)."""

    planning_horizon_s: float = DEFAULT_PLANNING_HORIZON_S
    intercept_horizon_s: float = DEFAULT_INTERCEPT_HORIZON_S
    use_mda: bool = True  # False: Euclidean partition (α̃ = 1, β̃ = 0, no obstacles) for ablations
    use_intent: bool = True  # False: h = h̄ always, Δt_p = Δt̄_p
    use_relay: bool = True  # False: Def. 6 only (the paper's strategies without relay planning)
    #: False: no pursuer for a target nobody senses (planner/tactics/acquisition.py), the paper's
    #: strategies alone.
    use_acquisition: bool = True
    relay_discount_s: float = DEFAULT_DISCOUNT_S
    #: The relay plans' error model (planner/tactics/relay.py): ``fixed`` or ``closed-loop``.
    relay_error: str = FIXED_ERROR
    #: κ of the ``closed-loop`` model's σ_ij(t)² = σ₀² + (max(κ v_j - V_i, 0) t)².
    prediction_growth: float = PREDICTION_GROWTH
    #: A UAV that alone has a target in its disc plans for that target only (relay.py).
    keep_held: bool = False
    #: No relay plans unless a UAV is spare: none with as many targets as UAVs (relay.py).
    relay_needs_spare: bool = False
    trend_window_s: float = TREND_WINDOW_S
    name: str = "strategy"
    intent_log: list[dict[str, object]] = field(default_factory=list)
    last_info: StrategyInfo | None = None
    #: The per-target predictions of the last decision (what a look-ahead planner builds on).
    last_predictions: dict[str, TargetPrediction] = field(default_factory=dict)
    #: The last decision's steering (its actions' margins serve the learned policies built on it).
    last_steering: Steering | None = None
    #: Per UAV of the last decision, what its aim came from: its relay plan, or its Def. 6
    #: choice (the curve its virtual point moves along), or neither (a pursuer, or not
    #: involved). How the look-ahead rolls the strategy's own plan out.
    last_aim_sources: list[tuple[RelayPlan | None, Choice | None]] = field(default_factory=list)

    def __post_init__(self) -> None:
        check_relay_error(self.relay_error)

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        del rng  # deterministic
        # A planning map depends on the world, d_min and the resolution alone, so the maps are
        # kept over runs (training resets the policy every cycle, on one scenario or on several
        # in turn; one map of scenario 2 costs ~0.4 s).
        maps: dict[tuple[int, float, float], PlanningMap] | None = getattr(self, "_maps", None)
        if maps is None:
            maps = {}
        while len(maps) > MAPS_KEPT:
            del maps[next(iter(maps))]
        self._maps = maps
        self._scenario = scenario
        self._memory = BranchMemory()
        self._pending: dict[str, _Pending] = {}
        # Def. 6 virtual tracking points by UAV id (a companion's team can change order).
        self._virtual: dict[int, tuple[str | None, str, FloatArray]] = {}
        self.intent_log = []
        self.last_info = None
        self.last_predictions = {}
        self.last_steering = None
        self.last_aim_sources = []

    def planning_map(self, world: WorldMap, d_min_m: float, resolution_m: float) -> PlanningMap:
        key = (id(world), float(d_min_m), float(resolution_m))
        if key not in self._maps:
            self._maps[key] = PlanningMap(world, d_min_m, resolution_m)
        else:  # the least recently used map goes first
            self._maps[key] = self._maps.pop(key)
        return self._maps[key]

    # ------------------------------------------------------------------ eq. (6) memory

    def _update_branch_memory(self, track: TrackView, world: WorldMap) -> None:
        pend = self._pending.get(track.target_id)
        if pend is None:
            return
        centre = world.centroids_m[pend.obstacle]
        along = float((track.position_m - pend.origin_m) @ pend.direction)
        if along >= float((centre - pend.origin_m) @ pend.direction):
            rel = track.position_m - pend.origin_m
            side_pos = pend.direction[0] * rel[1] - pend.direction[1] * rel[0]
            crel = centre - pend.origin_m
            side_c = pend.direction[0] * crel[1] - pend.direction[1] * crel[0]
            self._memory.record((track.target_id, pend.obstacle), 0 if side_pos > side_c else 1)
            del self._pending[track.target_id]

    # ------------------------------------------------------------------ decision

    def decide(self, snapshot: Snapshot) -> NDArray[np.float64]:
        a = snapshot.algorithm
        world = snapshot.world
        pm = self.planning_map(world, a.d_min_m, a.grid_resolution_m)
        pos = snapshot.uav_positions_m()
        head = snapshot.uav_headings_rad()
        n = len(pos)
        radius = float(np.mean([u.sensing_radius_m for u in snapshot.uavs]))

        predictions: dict[str, TargetPrediction] = {}
        for track in snapshot.tracks:
            self._update_branch_memory(track, world)
            pred = predict_target(
                track,
                world,
                snapshot,
                radius,
                self.planning_horizon_s,
                self._memory,
                self.use_intent,
                self.intercept_horizon_s,
                self.trend_window_s,
            )
            predictions[track.target_id] = pred
            for p in pred.paths:
                if p.branch and track.target_id not in self._pending:
                    k = int(p.branch.split(":")[0])
                    d = p.points_m[-1] - p.points_m[0]
                    norm = float(np.linalg.norm(d)) or 1.0
                    self._pending[track.target_id] = _Pending(k, p.points_m[0].copy(), d / norm)
            it = pred.intent
            self.intent_log.append(
                {
                    "step": snapshot.step,
                    "time_s": round(snapshot.time_s, 3),
                    "target": track.target_id,
                    "f": round(it.probability, 6),
                    "motion": it.motion,
                    "eta": round(it.eta, 6),
                    "h": it.samples,
                    "dt_p_s": round(it.prediction_window_s, 6),
                }
            )

        # Eq. (15)-(16): the MDA-Voronoi owner of every predicted point.
        keys: list[tuple[str, int]] = []
        chunks = []
        for tid, pred in predictions.items():
            for b, path in enumerate(pred.paths):
                keys.append((tid, b))
                chunks.append(path.points_m)
        if chunks:
            allpts = np.concatenate(chunks)
            if self.use_mda:
                owner, _ = nearest_uav_by_mda(pm, pos, head, allpts, a.alpha_tilde, a.beta_tilde)
            else:
                d = np.linalg.norm(allpts[None, :, :] - pos[:, None, :], axis=2)
                owner = np.argmin(d, axis=0)
        else:
            owner = np.zeros(0, dtype=np.int64)
        owners: dict[tuple[str, int], NDArray[np.int64]] = {}
        start = 0
        for key, chunk in zip(keys, chunks, strict=True):
            owners[key] = owner[start : start + len(chunk)]
            start += len(chunk)

        track_pos = snapshot.track_positions_m()
        sensing_now = (
            sensed(pos, track_pos, np.array([u.sensing_radius_m for u in snapshot.uavs]), world)
            if len(track_pos)
            else np.zeros((n, 0), dtype=bool)
        )
        speeds = np.array([u.speed_mps for u in snapshot.uavs])
        relay = self._relay_plans(snapshot, predictions, pos, speeds)
        # Each UAV's aim: its relay plan's or its Def. 6 virtual tracking point.
        # A target nobody senses: its pursuer flies at the estimate instead (acquisition).
        pursuing: dict[int, int] = {}
        if self.use_acquisition and len(track_pos):
            pursuing = dict(acquisition_pairs(sensing_now, pos, track_pos))
        aims: list[tuple[RelayPlan | None, Choice | None, FloatArray]] = []
        for i, uav in enumerate(snapshot.uavs):
            plan = relay[i] if relay is not None and relay[i].target >= 0 else None
            choice: Choice | None = None
            if i in pursuing:
                self._virtual.pop(uav.uav_id, None)
                plan, vp = None, track_pos[pursuing[i]].copy()
            elif plan is not None:
                self._virtual.pop(uav.uav_id, None)
                vp = plan_aim_m(plan, pos[i], RELAY_LEAD_M)
            else:
                choice = self._def6_choice(i, uav, predictions, owners, pos[i], a.dt_p_bar_s)
                vp = self._virtual_point(uav, choice, predictions, snapshot.dt_s)
            aims.append((plan, choice, vp))
        steer = steer_toward(snapshot, pm, np.array([vp for _, _, vp in aims]))
        self.last_steering = steer
        self.last_aim_sources = [(plan, choice) for plan, choice, _ in aims]
        plans = []
        actions = steer.action_rad
        for i, uav in enumerate(snapshot.uavs):
            plan, choice, vp = aims[i]
            aim, action, safe = steer.aim_m[i], float(actions[i]), bool(steer.safe[i])
            if i in pursuing:
                case, tid, state = ACQUIRE, snapshot.tracks[pursuing[i]].target_id, RED
            elif plan is not None:
                case, tid = RELAY, snapshot.tracks[plan.target].target_id
                state = GREEN if sensing_now[i, plan.target] else RED
            elif choice is None:
                state, case, tid = YELLOW, NOT_INVOLVED, None
            else:
                case, tid = choice.case, choice.target_id
                j = [t.target_id for t in snapshot.tracks].index(tid) if tid is not None else -1
                state = GREEN if j >= 0 and sensing_now[i, j] else RED
            plans.append(UavPlan(uav.uav_id, state, case, tid, vp, aim, action, safe))
        # Fig. 6e: several UAVs on one target's trajectory (by Def. 6; relay plans and
        # pursuers are not counted).
        chosen = [p.target_id for p in plans if p.case not in (NOT_INVOLVED, RELAY, ACQUIRE)]
        plans = [
            UavPlan(
                p.uav_id,
                p.state,
                "e" if p.target_id is not None and chosen.count(p.target_id) > 1 else p.case,
                p.target_id,
                p.virtual_point_m,
                p.aim_m,
                p.action_rad,
                p.safe,
            )
            if p.case not in (NOT_INVOLVED, RELAY, ACQUIRE)
            else p
            for p in plans
        ]
        self.last_predictions = predictions
        self.last_info = StrategyInfo(
            snapshot.step,
            snapshot.time_s,
            tuple(p.intent for p in predictions.values()),
            {t: p.paths for t, p in predictions.items()},
            tuple(plans),
        )
        return actions

    def _def6_choice(
        self,
        i: int,
        uav: UavPose,
        predictions: dict[str, TargetPrediction],
        owners: dict[tuple[str, int], NDArray[np.int64]],
        position_m: FloatArray,
        dt_p_bar_s: float,
    ) -> Choice | None:
        """Def. 6 / Fig. 6: what UAV i tracks among the predicted curves it owns (eq. 15-16)
        inside its maximum reachable region (eq. 18); None: not involved."""
        curves: list[Curve] = []
        for tid, pred in predictions.items():
            dt_p = pred.intent.prediction_window_s if self.use_intent else dt_p_bar_s
            reach = reachable_radius_m(uav.sensing_radius_m, dt_p, uav.speed_mps)
            for b, path in enumerate(pred.paths):
                curves += curves_in_reach(
                    tid,
                    path.branch,
                    path.points_m,
                    path.times_s,
                    path.probability,
                    owners[(tid, b)],
                    i,
                    position_m,
                    reach,
                )
        return choose_curve(curves, position_m, uav.sensing_radius_m, uav.speed_mps)

    def _relay_plans(
        self,
        snapshot: Snapshot,
        predictions: dict[str, TargetPrediction],
        pos: FloatArray,
        speeds: FloatArray,
    ) -> list[RelayPlan] | None:
        """The team's relay plans (planner/tactics/relay.py) over the intercept horizon, in UAV order;
        None when relay planning is off or there is no track."""
        if not self.use_relay or not snapshot.tracks:
            return None
        check_relay_error(self.relay_error)  # again: a field may be set after construction
        horizon = self.intercept_horizon_s
        grid = np.arange(0.0, horizon + 1e-9, DEFAULT_STEP_S)  # plan_relay's own time grid
        futures, directions = [], []
        for track in snapshot.tracks:
            future, direction = self.long_future(track, predictions[track.target_id], horizon)
            futures.append(future)
            directions.append(direction)
        radii = np.array([u.sensing_radius_m for u in snapshot.uavs])
        if self.relay_error == CLOSED_LOOP_ERROR:
            spreads = [
                closed_loop_spread_m(
                    position_sigma_m(t.covariance), float(np.linalg.norm(t.velocity_mps)),
                    speeds, self.prediction_growth, grid,
                )
                for t in snapshot.tracks
            ]  # fmt: skip
            error = {"spreads_m": np.array(spreads), "cover_probability": disc_probability}
        else:
            error = {"spreads_m": DEFAULT_ERROR_M + DEFAULT_ERROR_GROWTH_MPS * grid}
        return plan_relay(
            pos,
            speeds,
            radii,
            futures,
            directions,
            horizon_s=horizon,
            discount_s=self.relay_discount_s,
            keep_held=self.keep_held,
            needs_spare=self.relay_needs_spare,
            **error,
        )

    def long_future(
        self, track: TrackView, prediction: TargetPrediction, horizon_s: float
    ) -> tuple[FloatArray, FloatArray]:
        """The target's predicted positions every second up to ``horizon_s`` (T, 2) and its
        direction of travel, for relay planning: the extended trunk line."""
        del track
        future = predicted_positions(
            prediction.long_points_m, prediction.long_times_s, horizon_s, 1.0
        )
        return future, prediction.direction

    def _virtual_point(
        self,
        uav: UavPose,
        choice: Choice | None,
        predictions: dict[str, TargetPrediction],
        dt_s: float,
    ) -> FloatArray:
        """Def. 6's P̃ for ``uav`` (its record, P̃ of the step before, kept by its id)."""
        position_m = uav.position_m
        sensing_radius_m, speed_mps = uav.sensing_radius_m, uav.speed_mps
        if choice is None:
            # Fig. 6a: not involved. Move "along the direction of the target": head for the
            # earliest place on a target's trunk line, up to the intercept horizon ahead, where
            # the UAV can have it in range in time (the target met soonest); if there is none,
            # the place where the UAV comes closest to that.
            self._virtual.pop(uav.uav_id, None)
            if not predictions:
                h = uav.heading_rad
                return position_m + 10.0 * np.array([math.cos(h), math.sin(h)])
            best_key: tuple[float, float] | None = None
            aim = position_m
            for pred in predictions.values():
                pts, times = pred.long_points_m, pred.long_times_s
                gap = np.linalg.norm(pts - position_m, axis=1) - sensing_radius_m
                slack = gap - speed_mps * times
                ok = np.nonzero(slack <= 0)[0]
                k = int(ok[0]) if len(ok) else int(np.argmin(slack))
                key = (0.0, float(times[k])) if len(ok) else (1.0, float(slack[k]))
                if best_key is None or key < best_key:
                    best_key, aim = key, pts[k]
            return np.asarray(aim, dtype=float).copy()
        key = (choice.target_id, choice.branch)
        prev = self._virtual.get(uav.uav_id)
        if prev is not None and (prev[0], prev[1]) == key:
            vp = advance_along(choice.path_m, prev[2], speed_mps * dt_s)
        else:
            vp = choice.path_m[0].copy()
        self._virtual[uav.uav_id] = (choice.target_id, choice.branch, vp)
        return vp
