"""The ``lookahead`` policy: the team's next tens of seconds planned jointly, scored by expected
coverage of the predicted targets (issue "tracking that holds on any map", section 3).

The paper decides per UAV with a short look-ahead: Def. 6 (Fig. 6) on the MDA-Voronoi partition
(eq. 15-18), then the safe action of eq. (26) toward one point. Here the strategy policy
(planner/tactics/strategy_policy.py: intent eq. 8-13, the trunk line and its branches eq. 6-7,
Def. 6 and relay planning) runs first, and its plan is one candidate among many. For every UAV a
set of candidate manoeuvres is rolled out over ``horizon_steps`` decision steps in eq. (1)'s
kinematics (:func:`planner.world.kinematics.uav_step`, the simulator's own), all UAVs' candidates
in one batch:

- ``strategy``: the strategy policy's own plan, rolled out as the strategy flies it
  (:func:`strategy_aims_m`: a relay plan's meeting point, then along the target; a Def. 6
  virtual point moving along its curve at V; otherwise the point it aims at). If this
  candidate is kept, the strategy's action is flown unchanged;
- ``hold``: keep the heading;
- ``meet`` target i: fly to where target i is predicted to be in τ seconds (5-45 s) and wait
  there: "wait where the target must pass";
- ``pursue`` target i (off unless ``pursue_leads_s`` asks for it): aim at where target i is
  predicted to be ``lead`` seconds later, at each step of the rollout.

Each target's future is a set of sample trajectories (:func:`future_samples`): the predicted paths
of eq. (6) (the trunk line and its branches round an obstacle, with their probabilities) continued
straight beyond the planning horizon, plus an offset that grows with lead time, σ(t)² = σ₀² +
(κ v t)² (σ₀ from the fused covariance, v the target's speed). A sample counts as covered at a
step when some UAV's rolled-out position is within its sensing radius r of it (eq. 2's disc).
The score of a joint choice is the expected number of target-steps that no UAV covers over the
horizon, the tracking loss of planner/sim/metrics.py in expectation. It is minimised by
coordinate descent (each UAV in turn takes its best candidate given the others', a few rounds,
starting from the strategy's plan); a UAV leaves the strategy's plan only for a gain of at least
``switch_margin`` target-steps. Handover, relay, waiting where a target must pass, and leaving a
target that no one can keep are not special cases: they are the candidates that score best.

A rolled-out position within d_min of an obstacle ends that candidate's coverage from there on
(the flown path will detour); line of sight is not modelled in the score. ``route_rollouts``
rolls the candidates with one fixed aim out along their MDA route (eq. 15) instead; it was
worse on development maps (docs/lookahead.md, fourth round) and is off. The chosen candidate's
first aim is flown through the MDA route's first hop and the safe action of eq. (26), and the
safety layer (planner/tactics/safety.py) checks it as every command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.partition.mda import route_polylines
from planner.predict.spread import PREDICTION_GROWTH, position_sigma_m, spread_m
from planner.sim.snapshot import Snapshot
from planner.tactics.relay import RelayPlan, plan_positions
from planner.tactics.strategy import Choice, advance_along
from planner.tactics.strategy_policy import (
    StrategyInfo,
    StrategyPolicy,
    TargetPrediction,
    flown_info,
    steer_toward,
)
from planner.world.geometry import WorldMap
from planner.world.kinematics import uav_step, wrap_angle_rad

FloatArray = NDArray[np.float64]

#: Seconds ahead a ``pursue`` candidate aims (0: the target's predicted position now), when
#: :attr:`LookaheadPolicy.pursue_leads_s` asks for them (off by default: docs/lookahead.md,
#: eleventh round).
PURSUE_LEADS_S = (0.0, 10.0)
#: Seconds ahead of the place a ``meet`` candidate flies to and waits at.
MEET_LEADS_S = (5.0, 10.0, 20.0, 30.0, 45.0)
#: The candidates that fly to one fixed point (rolled out along their MDA route).
FIXED_AIM = ("strategy", "meet")
#: Branches of a prediction below this probability get no candidates of their own (they are
#: still in the samples that score every candidate).
MIN_BRANCH_PROBABILITY = 0.25


@dataclass(frozen=True)
class Candidate:
    """One manoeuvre of one UAV: its kind, the target it is for (None: strategy or hold), the
    branch index and lead (s), and its aim at each step of the rollout (H, 2)."""

    kind: str
    target: int | None
    branch: int
    lead_s: float
    aims_m: FloatArray


#: What :meth:`LookaheadPolicy._futures` gives: the samples (M, S, H, 2); per target its branch
#: means on the lead grid with their probabilities; the branch means on the step grid; each
#: sample's branch (M, S).
Futures = tuple[FloatArray, list[tuple[FloatArray, FloatArray]], FloatArray, NDArray[np.int64]]


def mode_positions(
    points_m: FloatArray,
    times_s: FloatArray,
    speed_mps: float,
    grid_s: FloatArray,
    world: WorldMap,
) -> FloatArray:
    """A predicted path (P, 2) at times (P,) on the time grid ``grid_s`` (G,): interpolated along
    the path, continued straight beyond its end at ``speed_mps`` in the direction of its last
    segment, and kept inside the arena (G, 2)."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    ts = np.asarray(times_s, dtype=float).reshape(-1)
    grid = np.asarray(grid_s, dtype=float)
    if len(ts) == 1:
        out = np.repeat(pts, len(grid), axis=0)
    else:
        out = np.stack([np.interp(grid, ts, pts[:, 0]), np.interp(grid, ts, pts[:, 1])], axis=1)
        last = pts[-1] - pts[-2]
        norm = float(np.linalg.norm(last))
        beyond = grid > ts[-1]
        if norm > 1e-9 and beyond.any():
            out[beyond] = pts[-1] + (grid[beyond] - ts[-1])[:, None] * speed_mps * last / norm
    out[:, 0] = np.clip(out[:, 0], 0.0, world.width_m)
    out[:, 1] = np.clip(out[:, 1], 0.0, world.height_m)
    return out


def sample_branches(probabilities: FloatArray, count: int) -> NDArray[np.int64]:
    """Which branch each of ``count`` samples follows: stratified, sample s takes the branch whose
    cumulative probability first reaches (s + 1/2) / count.

    >>> sample_branches(np.array([0.75, 0.25]), 4).tolist()
    [0, 0, 0, 1]
    """
    p = np.asarray(probabilities, dtype=float)
    cum = np.cumsum(p / p.sum())
    u = (np.arange(count) + 0.5) / count
    return np.minimum(np.searchsorted(cum, u), len(p) - 1).astype(np.int64)


def balanced_offsets(rng: np.random.Generator, count: int) -> FloatArray:
    """``count`` standard-normal offsets (count, 2) whose sample mean is exactly 0 and, from
    ``count`` = 4 on, whose sample covariance (1/count) is exactly the identity (fewer span one
    direction at most and are left as drawn): antithetic pairs z, −z next to each
    other (so a run of whole pairs given to one branch, :func:`sample_branches`, has mean 0
    too), a zero offset last when ``count`` is odd, then whitened. Monte-Carlo moment matching:
    24 plain draws put the cloud's centre about a fifth of σ off the branch (1/√count per
    axis) and stretch or shrink it by about a seventh (1/√(2 count)), the same way for every
    target and step of the run."""
    half = rng.standard_normal((count // 2, 2))
    z = np.empty((count, 2))
    z[0 : 2 * len(half) : 2] = half
    z[1::2] = -half
    if count % 2:
        z[-1] = 0.0
    if count >= 4:
        cov = z.T @ z / count
        eig = np.linalg.eigvalsh(cov)  # ascending
        if eig[0] > 1e-9 * eig[1]:  # two directions (a degenerate draw is left as drawn)
            z = z @ np.linalg.inv(np.linalg.cholesky(cov)).T
    return z


def future_samples(
    modes_m: FloatArray,
    probabilities: FloatArray,
    sigma_m: FloatArray,
    offsets: FloatArray,
    world: WorldMap,
) -> FloatArray:
    """Sample trajectories of one target (S, G, 2): sample s follows branch ``b_s`` of
    ``modes_m`` (B, G, 2) (stratified by ``probabilities``), offset by σ(t) times its fixed
    standard-normal offset ``offsets[s]`` (S, 2) at every t (one hypothesis per sample, not
    independent draws per step), kept inside the arena."""
    modes = np.asarray(modes_m, dtype=float)
    z = np.asarray(offsets, dtype=float).reshape(-1, 2)
    branch = sample_branches(probabilities, len(z))
    out = modes[branch] + np.asarray(sigma_m)[None, :, None] * z[:, None, :]
    out[..., 0] = np.clip(out[..., 0], 0.0, world.width_m)
    out[..., 1] = np.clip(out[..., 1], 0.0, world.height_m)
    return out


def strategy_aims_m(
    position_m: FloatArray,
    speed_mps: float,
    dt_s: float,
    virtual_point_m: FloatArray,
    plan: RelayPlan | None,
    choice: Choice | None,
    steps: int,
) -> FloatArray:
    """The aims (steps, 2) that roll the strategy's own plan out as the strategy flies it, one
    per step of the horizon:

    - a relay plan (planner/tactics/relay.py): the plan's own positions at the end of each step,
      straight to its meeting point at V, then along the target's direction (Theorem 1);
    - a Def. 6 choice: the virtual point P̃ moving along its curve at V, as the strategy moves
      it from one step to the next (:func:`planner.tactics.strategy.advance_along`): P̃ now,
      then V·Δt further each step, clamped at the curve's end;
    - neither (a pursuer at the estimate, a UAV not involved): P̃, held.

    >>> path = np.array([[0.0, 0.0], [20.0, 0.0]])
    >>> choice = Choice("b", "T1", "trunk", path)
    >>> strategy_aims_m(np.zeros(2), 2.0, 1.0, np.array([10.0, 0.0]), None, choice, 3).tolist()
    [[10.0, 0.0], [12.0, 0.0], [14.0, 0.0]]
    """
    vp = np.asarray(virtual_point_m, dtype=float)
    if plan is not None:
        grid = dt_s * np.arange(1, steps + 1)
        pos, _ = plan_positions(position_m, speed_mps, plan.meeting_point_m[None],
                                plan.along[None], grid)  # fmt: skip
        return pos[0]
    if choice is not None:
        step_m = speed_mps * dt_s
        return advance_along(choice.path_m, vp, step_m * np.arange(steps))
    return np.repeat(vp[None], steps, axis=0)


def fly_toward(
    position_m: FloatArray,
    heading_rad: FloatArray,
    speed_mps: FloatArray,
    turn_limit_rad: FloatArray,
    aims_m: FloatArray,
    dt_s: float,
) -> FloatArray:
    """Roll out C candidates (C UAV states) over H steps of eq. (1): at each step turn toward that
    step's aim (C, H, 2) under the turn limit and fly one step; a UAV within one step of its aim
    holds there (it circles tighter than any sensing radius). Positions at each step's end
    (C, H, 2)."""
    pos = np.array(position_m, dtype=float).reshape(-1, 2)
    head = np.array(heading_rad, dtype=float).reshape(-1)
    speed = np.asarray(speed_mps, dtype=float).reshape(-1)
    limit = np.asarray(turn_limit_rad, dtype=float).reshape(-1)
    aims = np.asarray(aims_m, dtype=float)
    out = np.empty_like(aims)
    for k in range(aims.shape[1]):
        gap = aims[:, k] - pos
        bearing = np.arctan2(gap[:, 1], gap[:, 0])
        new_pos, new_head = uav_step(pos, head, speed, wrap_angle_rad(bearing - head), dt_s, limit)
        arrived = np.linalg.norm(gap, axis=1) <= speed * dt_s
        pos = np.where(arrived[:, None], aims[:, k], new_pos)
        head = np.where(arrived, head, new_head)
        out[:, k] = pos
    return out


def follow_routes(
    position_m: FloatArray,
    heading_rad: FloatArray,
    speed_mps: FloatArray,
    turn_limit_rad: FloatArray,
    waypoints_m: FloatArray,
    last: NDArray[np.int64],
    dt_s: float,
    steps: int,
) -> FloatArray:
    """Roll out C candidates over ``steps`` steps of eq. (1), each following its route's
    waypoints (C, W, 2), ``waypoints_m[c, 1 : last[c] + 1]`` (index 0 is the UAV itself): turn
    toward the current waypoint under the turn limit and fly one step; a UAV within one step of
    its waypoint is put on it, aiming at the next from then on, and on its last one it holds
    (as :func:`fly_toward`). This is how the flown controller goes round obstacles: it steers
    at the first hop of its MDA route (eq. 15), the next hull vertex. Positions at each step's
    end (C, steps, 2)."""
    pos = np.array(position_m, dtype=float).reshape(-1, 2)
    head = np.array(heading_rad, dtype=float).reshape(-1)
    speed = np.asarray(speed_mps, dtype=float).reshape(-1)
    limit = np.asarray(turn_limit_rad, dtype=float).reshape(-1)
    wps = np.asarray(waypoints_m, dtype=float)
    last = np.asarray(last, dtype=np.int64).reshape(-1)
    rows = np.arange(len(pos))
    idx = np.minimum(1, last)
    out = np.empty((len(pos), steps, 2))
    for k in range(steps):
        aim = wps[rows, idx]
        gap = aim - pos
        bearing = np.arctan2(gap[:, 1], gap[:, 0])
        new_pos, new_head = uav_step(pos, head, speed, wrap_angle_rad(bearing - head), dt_s, limit)
        arrived = np.linalg.norm(gap, axis=1) <= speed * dt_s
        pos = np.where(arrived[:, None], aim, new_pos)
        # A UAV held on its last waypoint stays there whatever its heading (the aim is fixed).
        head = new_head
        idx = np.where(arrived & (idx < last), idx + 1, idx)
        out[:, k] = pos
    return out


def padded_routes(routes: list[FloatArray]) -> tuple[FloatArray, NDArray[np.int64]]:
    """Polylines of different lengths as one array (C, W, 2), each repeating its last point,
    and the index of each one's last point (C,).

    >>> w, last = padded_routes([np.zeros((2, 2)), np.ones((3, 2))])
    >>> w.shape, last.tolist(), w[0, 2].tolist()
    ((2, 3, 2), [1, 2], [0.0, 0.0])
    """
    most = max(len(r) for r in routes)
    wps = np.stack([np.concatenate([r, np.repeat(r[-1:], most - len(r), 0)]) for r in routes])
    return wps, np.array([len(r) - 1 for r in routes], dtype=np.int64)


def blocked_from(path_m: FloatArray, world: WorldMap, d_min_m: float) -> NDArray[np.bool_]:
    """(C, H) True from the first step at which a rolled-out path (C, H, 2) comes within d_min
    of an obstacle on: the straight rollout is not what will be flown there."""
    c, h, _ = path_m.shape
    if not world.polygons:
        return np.zeros((c, h), dtype=bool)
    near = world.within_obstacle_distance(path_m.reshape(-1, 2), d_min_m).reshape(c, h)
    return np.logical_or.accumulate(near, axis=1)


def coverage(
    path_m: FloatArray,
    blocked: NDArray[np.bool_],
    radius_m: float,
    samples_m: FloatArray,
) -> NDArray[np.bool_]:
    """(C, M, S, H) True where candidate c's rolled-out position at step t is within
    ``radius_m`` of sample s of target m (``samples_m``: (M, S, H, 2)) and not blocked.

    Only the targets whose samples' bounding box comes within ``radius_m`` (and a micrometre)
    of the candidates' are compared point by point: no other sample can be within reach, and
    on a large map most targets are far from one UAV's paths."""
    c, h = path_m.shape[:2]
    m, s = samples_m.shape[:2]
    out = np.zeros((c, m, s, h), dtype=bool)
    if out.size == 0:
        return out
    reach = radius_m + 1e-6
    flat = path_m.reshape(-1, 2)
    lo, hi = flat.min(axis=0) - reach, flat.max(axis=0) + reach
    near = np.flatnonzero(
        ((samples_m.max(axis=(1, 2)) >= lo) & (samples_m.min(axis=(1, 2)) <= hi)).all(axis=1)
    )
    if len(near):
        pts = samples_m[near]
        dx = path_m[:, None, None, :, 0] - pts[None, :, :, :, 0]
        dy = path_m[:, None, None, :, 1] - pts[None, :, :, :, 1]
        inside = dx * dx + dy * dy <= radius_m * radius_m
        out[:, near] = inside & ~blocked[:, None, None, :]
    return out


def in_sight(
    covered: NDArray[np.bool_],
    path_m: FloatArray,
    means_m: FloatArray,
    branch_of: NDArray[np.int64],
    world: WorldMap,
) -> NDArray[np.bool_]:
    """``covered`` (C, M, S, H) kept only where the line of sight is clear (eq. 2: no sensing
    behind an obstacle), checked from the candidate's rolled-out position (C, H, 2) to the mean
    of the sample's branch, ``means_m`` (M, B, H, 2) with ``branch_of`` (M, S): one segment per
    (candidate, target, branch, step) that some sample of that branch needs, not one per
    sample."""
    if not world.polygons or not covered.any():
        return covered
    c, m, _, h = covered.shape
    b = means_m.shape[1]
    need = np.zeros((c, m, b, h), dtype=bool)
    for branch in range(b):
        of = branch_of == branch  # (M, S)
        need[:, :, branch] = (covered & of[None, :, :, None]).any(axis=2)
    ci, mi, bi, ti = np.nonzero(need)
    clear = np.ones((c, m, b, h), dtype=bool)
    clear[ci, mi, bi, ti] = world.line_of_sight(path_m[ci, ti], means_m[mi, bi, ti])
    rows = np.arange(m)[:, None]
    return covered & clear[:, rows, branch_of, :]


def best_responses(
    covers: list[NDArray[np.bool_]],
    start: list[int],
    switch_margin: float,
    rounds: int = 3,
) -> tuple[list[int], float]:
    """Coordinate descent on the joint choice: ``covers[j]`` (C_j, M, S, H) is UAV j's candidates'
    coverage; each UAV in turn takes the candidate that covers the most samples that no other UAV
    covers, leaving its ``start`` candidate only for at least ``switch_margin`` more target-steps
    (covered samples / S); a tie keeps the current choice. Each change lowers the expected loss
    plus the margins paid, so it ends. Returns the choice and its expected lost target-steps."""
    choice = list(start)
    if not covers:
        return choice, 0.0
    shape = covers[0].shape[1:]
    samples = shape[1]
    count = np.zeros(shape, dtype=np.int32)
    for j, c in enumerate(choice):
        count += covers[j][c]
    for _ in range(rounds):
        changed = False
        for j, cov in enumerate(covers):
            count -= cov[choice[j]]
            free = count == 0
            gain = (cov & free[None]).sum(axis=(1, 2, 3)) / samples
            gain[np.arange(len(gain)) != start[j]] -= switch_margin
            best = int(np.argmax(gain))
            if gain[best] > gain[choice[j]] + 1e-12:
                choice[j], changed = best, True
            count += cov[choice[j]]
        if not changed:
            break
    lost = float((count == 0).sum()) / samples
    return choice, lost


@dataclass
class LookaheadPolicy:
    """Joint receding-horizon choice among candidate manoeuvres (see the module docstring)."""

    horizon_steps: int = 30
    samples: int = 24
    growth: float = PREDICTION_GROWTH
    switch_margin: float = 0.5
    #: At most this many nearest targets get candidates of their own per UAV.
    targets_per_uav: int = 4
    #: The leads of the ``pursue`` candidates (:data:`PURSUE_LEADS_S` to fly them); none by
    #: default: with the strategy's plan rolled out as it flies, they lost more than they
    #: gained on development maps (docs/lookahead.md, eleventh round).
    pursue_leads_s: tuple[float, ...] = ()
    #: Count a sample as covered only with a clear line of sight to its branch's mean.
    line_of_sight: bool = False
    #: Roll a candidate with one fixed aim out along its MDA route round the obstacles (False:
    #: straight at the aim, its coverage ended where it meets an obstacle).
    route_rollouts: bool = False
    #: Draw the samples' offsets balanced (:func:`balanced_offsets`) instead of plainly.
    balanced_samples: bool = False
    #: Which draw of the samples' offsets a run takes: 0 is the run's own; k > 0 the k-th
    #: independent stream spawned from it. The same planner with another draw: what a
    #: change must beat to be told from chance (docs/lookahead.md, eighteenth round).
    draw: int = 0
    strategy: StrategyPolicy = field(default_factory=StrategyPolicy)
    name: str = "lookahead"
    #: Per decision: each UAV's chosen candidate (empty when there was nothing to plan for and
    #: every UAV flew the strategy's action).
    last_choice: list[Candidate] = field(default_factory=list)
    last_expected_loss: float = 0.0
    #: Per decision and UAV: its candidates (kind, target) and the target-steps each would cover
    #: on its own over the horizon (the expected number of covered samples / S).
    last_candidates: list[list[tuple[str, int | None, float]]] = field(default_factory=list)
    #: The strategy's record of the last decision, with the plans of the UAVs that left it
    #: replaced by their candidates (:func:`flown_info`: what the companion reports).
    last_info: StrategyInfo | None = None

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        strategy_rng, own = rng.spawn(2)
        self.strategy.reset(scenario, strategy_rng)
        if self.draw:  # the draw-th child of ``own``'s seed, as own.spawn(draw)[-1] gives it
            seq = own.bit_generator.seed_seq
            own = np.random.default_rng(
                np.random.SeedSequence(seq.entropy, spawn_key=(*seq.spawn_key, self.draw - 1))
            )
        if self.balanced_samples:
            self._offsets = balanced_offsets(own, self.samples)
        else:
            self._offsets = own.standard_normal((self.samples, 2))
        self.last_info = None
        self.last_choice = []
        self.last_expected_loss = 0.0
        self.last_candidates = []

    def decide(self, snapshot: Snapshot) -> FloatArray:
        base = np.asarray(self.strategy.decide(snapshot), dtype=float)
        info = self.strategy.last_info
        preds = self.strategy.last_predictions
        n = len(snapshot.uavs)
        self.last_info = info
        if not snapshot.tracks or info is None or n == 0:
            self.last_choice, self.last_candidates, self.last_expected_loss = [], [], 0.0
            return base
        world = snapshot.world
        a = snapshot.algorithm
        dt = snapshot.dt_s
        h = self.horizon_steps
        grid = dt * np.arange(1, h + 1)
        lead_grid = np.unique(
            np.concatenate([grid, *(grid + lead for lead in self.pursue_leads_s),
                            np.asarray(MEET_LEADS_S)])  # fmt: skip
        )
        futures, modes_on_lead, means, branch_of = self._futures(snapshot, preds, grid, lead_grid)
        pos = snapshot.uav_positions_m()
        head = snapshot.uav_headings_rad()
        cands = self._candidates(snapshot, info, modes_on_lead, lead_grid, grid, pos, head)
        owners = np.concatenate([np.full(len(c), j) for j, c in enumerate(cands)])
        flat = [c for cs in cands for c in cs]
        speeds = np.array([u.speed_mps for u in snapshot.uavs])
        limits = np.array(
            [min(u.turn_limit_rad, u.turn_rate_rad_s * dt) for u in snapshot.uavs]
        )
        paths = self._rollouts(snapshot, flat, owners, pos, head, speeds, limits)
        blocked = blocked_from(paths, world, a.d_min_m)
        covers = []
        start = 0
        for j, cs in enumerate(cands):
            r = snapshot.uavs[j].sensing_radius_m
            sl = slice(start, start + len(cs))
            cov = coverage(paths[sl], blocked[sl], r, futures)
            if self.line_of_sight:
                cov = in_sight(cov, paths[sl], means, branch_of, world)
            covers.append(cov)
            start += len(cs)
        alone = [cov.sum(axis=(1, 2, 3)) / self.samples for cov in covers]
        self.last_candidates = [
            [(c.kind, c.target, float(v)) for c, v in zip(cs, vs, strict=True)]
            for cs, vs in zip(cands, alone, strict=True)
        ]
        choice, lost = best_responses(covers, [0] * n, self.switch_margin)
        self.last_choice = [cands[j][c] for j, c in enumerate(choice)]
        self.last_expected_loss = lost
        moved = [j for j, c in enumerate(choice) if c != 0]
        if not moved:
            return base
        pm = self.strategy.planning_map(world, a.d_min_m, a.grid_resolution_m)
        flown = [cands[j][choice[j]] for j in moved]
        points = np.stack([c.aims_m[0] for c in flown])
        steer = steer_toward(snapshot, pm, points, moved)
        self.last_info = flown_info(info, snapshot, moved, [c.kind for c in flown],
                                    [c.target for c in flown], points, steer)  # fmt: skip
        out = base.copy()
        out[moved] = steer.action_rad
        return out

    def _rollouts(
        self,
        snapshot: Snapshot,
        flat: list[Candidate],
        owners: NDArray[np.int64],
        pos: FloatArray,
        head: FloatArray,
        speeds: FloatArray,
        limits: FloatArray,
    ) -> FloatArray:
        """Every candidate's rolled-out positions (C, H, 2): a candidate with one fixed aim
        (``strategy``, ``meet``) follows its MDA route there (:func:`follow_routes`, when
        ``route_rollouts`` and the map has obstacles), the others fly at their aims."""
        dt = snapshot.dt_s
        paths = np.empty((len(flat), self.horizon_steps, 2))
        routed = np.zeros(len(flat), dtype=bool)
        if self.route_rollouts and snapshot.world.polygons:
            routed[:] = [c.kind in FIXED_AIM and bool((c.aims_m == c.aims_m[0]).all())
                         for c in flat]  # fmt: skip
        rest = np.flatnonzero(~routed)
        if len(rest):
            paths[rest] = fly_toward(
                pos[owners[rest]],
                head[owners[rest]],
                speeds[owners[rest]],
                limits[owners[rest]],
                np.stack([flat[k].aims_m for k in rest]),
                dt,
            )
        fixed = np.flatnonzero(routed)
        if len(fixed):
            a = snapshot.algorithm
            pm = self.strategy.planning_map(snapshot.world, a.d_min_m, a.grid_resolution_m)
            routes: list[FloatArray] = [np.zeros((0, 2))] * len(fixed)
            for j in np.unique(owners[fixed]):
                mine = np.flatnonzero(owners[fixed] == j)  # where in ``fixed``
                aims = np.stack([flat[fixed[q]].aims_m[0] for q in mine])
                for q, route in zip(mine, route_polylines(pm, pos[j], float(head[j]), aims),
                                    strict=True):  # fmt: skip
                    routes[q] = route
            wps, last = padded_routes(routes)
            o = owners[fixed]
            paths[fixed] = follow_routes(
                pos[o], head[o], speeds[o], limits[o], wps, last, dt, self.horizon_steps
            )
        return paths

    def _futures(
        self,
        snapshot: Snapshot,
        preds: dict[str, TargetPrediction],
        grid: FloatArray,
        lead_grid: FloatArray,
    ) -> Futures:
        """Every target's sample trajectories on the step grid (M, S, H, 2); per target its
        branch means on the lead grid with their probabilities; the branch means on the step
        grid (M, B, H, 2, a target with fewer branches repeating its last) and each sample's
        branch (M, S)."""
        world = snapshot.world
        on_step = np.searchsorted(lead_grid, grid - 1e-9)  # the step grid within the lead grid
        samples, modes, means, branches = [], [], [], []
        for track in snapshot.tracks:
            pred = preds[track.target_id]
            speed = float(np.linalg.norm(track.velocity_mps))
            sigma0 = position_sigma_m(track.covariance)
            probs = np.array([p.probability for p in pred.paths], dtype=float)
            on_lead = np.stack(
                [mode_positions(p.points_m, p.times_s, speed, lead_grid, world) for p in pred.paths]
            )
            on_grid = on_lead[:, on_step]
            sigma = spread_m(sigma0, max(speed, 1e-3), self.growth, grid)
            samples.append(future_samples(on_grid, probs, sigma, self._offsets, world))
            modes.append((on_lead, probs))
            means.append(on_grid)
            branches.append(sample_branches(probs, self.samples))
        most = max(len(g) for g in means)
        padded = np.stack([np.concatenate([g, np.repeat(g[-1:], most - len(g), 0)]) for g in means])
        return np.stack(samples), modes, padded, np.stack(branches)

    def _candidates(
        self,
        snapshot: Snapshot,
        info: StrategyInfo,
        modes: list[tuple[FloatArray, FloatArray]],
        lead_grid: FloatArray,
        grid: FloatArray,
        pos: FloatArray,
        head: FloatArray,
    ) -> list[list[Candidate]]:
        """Per UAV: its candidates, the strategy's first."""
        h = len(grid)
        track_pos = snapshot.track_positions_m()
        sources = self.strategy.last_aim_sources
        out = []
        for j, uav in enumerate(snapshot.uavs):
            vp = np.asarray(info.plans[j].virtual_point_m, dtype=float)
            plan, choice = sources[j]
            aims = strategy_aims_m(pos[j], uav.speed_mps, snapshot.dt_s, vp, plan, choice, h)
            cs = [Candidate("strategy", None, 0, 0.0, aims)]
            ahead = pos[j] + 1e3 * np.array([math.cos(head[j]), math.sin(head[j])])
            cs.append(Candidate("hold", None, 0, 0.0, np.repeat(ahead[None], h, axis=0)))
            near = np.argsort(np.linalg.norm(track_pos - pos[j], axis=1), kind="stable")
            for i in near[: self.targets_per_uav]:
                on_lead, probs = modes[int(i)]
                for b in range(len(probs)):
                    if probs[b] < MIN_BRANCH_PROBABILITY and b != int(np.argmax(probs)):
                        continue
                    for lead in self.pursue_leads_s:
                        idx = np.searchsorted(lead_grid, grid + lead - 1e-9)
                        cs.append(Candidate("pursue", int(i), b, lead, on_lead[b][idx]))
                    for lead in MEET_LEADS_S:
                        k = int(np.searchsorted(lead_grid, lead - 1e-9))
                        wait = np.repeat(on_lead[b][k][None], h, axis=0)
                        cs.append(Candidate("meet", int(i), b, lead, wait))
            out.append(cs)
        return out
