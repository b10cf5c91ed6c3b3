"""Nash Q-learning over the team's choices (issue "learning that earns its place", part 3).

The paper's stage game (Sect. 4, eq. 22-26) has the 13 heading changes of eq. (26) as actions,
toward a point the strategy policy (Sect. 3) has already chosen: learning can only move the last
few degrees. Here the actions of the stage game are *choices*: which point each UAV flies at.

- ``strategy``: the strategy policy's own action (Def. 6 and relay planning), unchanged;
- ``hold``: keep the heading;
- ``pursue``: the nearest target's fused estimate now;
- ``intercept``: where the nearest target is predicted to be :data:`INTERCEPT_LEAD_S` seconds
  later (its most probable predicted path of eq. 6, continued straight);
- ``meet``: where it is predicted :data:`MEET_LEAD_S` seconds later: "wait where it must pass";
- ``switch``: the second-nearest target's estimate (handover; the nearest one's with one
  target).

A chosen point other than the strategy's is flown through the first hop of its MDA route
(eq. 15) and the safe action of eq. (26) (:func:`planner.tactics.strategy_policy.steer_toward`),
and the safety layer checks it as every command.

State (one meaning on every map; distances in units of the UAV's sensing radius r): the band of
the distance to the nearest target's estimate (≤ r, ≤ 3 r, ≤ 8 r, beyond), whether the UAV is the
nearest of the team to that target, whether another UAV already senses it (within its own radius),
and whether the target is faster than the UAV. The partner (the nearest other UAV, as in
planner/learn/nashq.py) is seen as a distance band (≤ r, ≤ 3 r, beyond) and whether its nearest
target is the same one. The table is shared by all UAVs: Q[s_i, p_ij, o_i, o_j], and the stage
game is the bimatrix game of eq. (23)-(24) solved by :func:`planner.learn.nash.solve_bimatrix`.

Reward (counts sensing, not the geometry proxy of eq. 29): after each step, UAV i gets
(G + D_i) / M, where G is the number of the M targets' estimates that some UAV senses (eq. 2's
disc, with line of sight) and D_i the number that only UAV i senses: the team's coverage plus
UAV i's difference to it (G minus G without UAV i, the "difference reward" of Agogino and Tumer,
2004). M - G is the step's tracking loss of planner/sim/metrics.py, on the estimates. A learning
cycle ends on a time limit, not in a terminal state, so its last choice gets no update
(docs/paper-notes.md, "Joint choices as stage-game actions").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.learn.nash import solve_bimatrix
from planner.sim.policy import PolicyFileError
from planner.sim.snapshot import Snapshot
from planner.tactics.lookahead import mode_positions
from planner.tactics.strategy_policy import (
    StrategyInfo,
    StrategyPolicy,
    flown_info,
    steer_toward,
)
from planner.world.sensing import sensing_performance

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

OPTIONS = ("strategy", "hold", "pursue", "intercept", "meet", "switch")
N_OPTIONS = len(OPTIONS)
INTERCEPT_LEAD_S = 10.0
MEET_LEAD_S = 30.0
#: Bands of the distance to the nearest target, in sensing radii (the last band: beyond).
TARGET_BANDS_R = (1.0, 3.0, 8.0)
#: Bands of the distance to the partner, in sensing radii.
PARTNER_BANDS_R = (1.0, 3.0)
OWN_STATES = (len(TARGET_BANDS_R) + 1) * 2 * 2 * 2
PARTNER_STATES = (len(PARTNER_BANDS_R) + 1) * 2
POLICY_FORMAT = "uavtrack-joint-q-policy"
POLICY_VERSION = 1
KIND = "nashq-joint"
#: Training defaults of this game, chosen on development data (docs/paper-notes.md, "Joint
#: choices as stage-game actions"): the paper's σ and ε were chosen for its own game.
DEFAULT_SIGMA = 0.1
DEFAULT_EPSILON0 = 0.5
DEFAULT_COMMIT_STEPS = 5
DEFAULT_MIN_VISITS = 20
#: A point "ahead" for ``hold``: far enough that the heading does not change on the way.
HOLD_AHEAD_M = 1e3


def own_state(band: int, nearest_of_team: bool, sensed_by_other: bool, faster: bool) -> int:
    """Index of a UAV's own state.

    >>> own_state(0, False, False, False), own_state(3, True, True, True)
    (0, 31)
    """
    return ((band * 2 + int(nearest_of_team)) * 2 + int(sensed_by_other)) * 2 + int(faster)


def partner_state(band: int, same_target: bool) -> int:
    """Index of the partner's place: distance band x same nearest target.

    >>> partner_state(2, True)
    5
    """
    return band * 2 + int(same_target)


def band_of(distance_m: float, radius_m: float, bands_r: tuple[float, ...]) -> int:
    """The band of a distance in units of ``radius_m``: 0 up to and including the first bound.

    >>> [band_of(d, 10.0, (1.0, 3.0)) for d in (10.0, 10.01, 99.0)]
    [0, 1, 2]
    """
    return int(np.searchsorted(np.asarray(bands_r) * radius_m, distance_m, side="left"))


def coverage_rewards(sensing: FloatArray) -> FloatArray:
    """Each UAV's reward (G + D_i) / M from the sensing performance (N, M) of eq. (2).

    >>> coverage_rewards(np.array([[0.5, 0.0, 0.0], [0.2, 0.3, 0.0]])).round(4).tolist()
    [0.6667, 1.0]
    """
    s = np.asarray(sensing, dtype=float) > 0.0
    m = s.shape[1]
    if m == 0:
        return np.zeros(s.shape[0])
    per_target = s.sum(axis=0)
    team = float((per_target > 0).sum())
    only = (s & (per_target == 1)[None, :]).sum(axis=1)
    return (team + only) / m


@dataclass
class _Choice:
    state: int
    partner_state: int
    option: int
    partner_option: int


@dataclass
class JointChoicePolicy:
    """Nash-Q (``kind='nashq-joint'``) over the choices of :data:`OPTIONS` (module text)."""

    learning: bool = False
    epsilon: float = 0.0
    sigma: float = 0.6
    gamma: float = 0.9
    #: Each choice is held for this many decision steps (the aims follow the targets) before
    #: the UAVs choose again: a semi-Markov decision (module text).
    commit_steps: int = 1
    #: Fly a choice other than ``strategy`` only where the table has seen it at least this many
    #: times in the UAV's state (over all partner choices); elsewhere the strategy's choice
    #: stands (the baseline bootstrapping of SPIBB, Laroche et al. 2019). 0: no such rule.
    min_visits: int = 0
    q: FloatArray | None = None
    #: How many updates each entry of ``q`` has had.
    visits: NDArray[np.int64] | None = None
    strategy: StrategyPolicy = field(default_factory=StrategyPolicy)
    name: str = KIND
    kind: str = KIND
    taken_q: list[float] = field(default_factory=list)
    decisions: int = 0
    overrides: int = 0  # ... of which chose another option than ``strategy``
    #: Per decision: each UAV's chosen option (empty when no target is known).
    last_options: list[str] = field(default_factory=list)
    #: The strategy's record of the last decision, with the plans of the UAVs that chose
    #: another option replaced by it (:func:`flown_info`: what the companion reports).
    last_info: StrategyInfo | None = None

    def ensure_tables(self, scenario: Scenario | None = None) -> None:
        shape = (OWN_STATES, PARTNER_STATES, N_OPTIONS, N_OPTIONS)
        if self.q is None:
            self.q = np.zeros(shape)
        if self.visits is None:
            self.visits = np.zeros(shape, dtype=np.int64)

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.ensure_tables(scenario)
        strategy_rng, own = rng.spawn(2)
        self.strategy.reset(scenario, strategy_rng)
        self._rng = own
        self._last: list[_Choice] = []
        self._team: tuple[int, ...] | None = None  # the UAV ids ``_last`` belongs to
        self.last_options = []
        self.last_info = None

    # ------------------------------------------------------------------ state

    def _states(
        self, snapshot: Snapshot
    ) -> tuple[IntArray, IntArray, IntArray, IntArray, IntArray, NDArray[np.bool_]]:
        """Own states, partner indices, partner states p_ij and p_ji, nearest targets (N,), and
        which UAV senses which target (N, M) by eq. (2)."""
        pos = snapshot.uav_positions_m()
        tracks = snapshot.track_positions_m()
        radius = np.array([u.sensing_radius_m for u in snapshot.uavs])
        speeds = np.array([u.speed_mps for u in snapshot.uavs])
        n = len(pos)
        to_track = np.linalg.norm(pos[:, None] - tracks[None], axis=2)  # (N, M)
        nearest = np.argmin(to_track, axis=1)
        closest_uav = np.argmin(to_track, axis=0)  # (M,)
        senses = sensing_performance(pos, tracks, radius, snapshot.world) > 0.0  # (N, M)
        track_speed = np.array([float(np.linalg.norm(t.velocity_mps)) for t in snapshot.tracks])
        sep = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        np.fill_diagonal(sep, np.inf)
        partner = np.argmin(sep, axis=1) if n > 1 else np.zeros(n, dtype=np.int64)
        own = np.zeros(n, dtype=np.int64)
        for i in range(n):
            t = int(nearest[i])
            others = np.delete(np.arange(n), i)
            own[i] = own_state(
                band_of(float(to_track[i, t]), float(radius[i]), TARGET_BANDS_R),
                bool(closest_uav[t] == i),
                bool(senses[others, t].any()),
                bool(track_speed[t] > speeds[i]),
            )

        def place(i: int, j: int) -> int:
            """j's place as UAV i sees it."""
            band = band_of(float(sep[i, j]), float(radius[i]), PARTNER_BANDS_R)
            return partner_state(band, bool(nearest[i] == nearest[j]))

        if n > 1:
            p_ij = np.array([place(i, int(partner[i])) for i in range(n)], dtype=np.int64)
            p_ji = np.array([place(int(partner[i]), i) for i in range(n)], dtype=np.int64)
        else:
            p_ij = p_ji = np.zeros(n, dtype=np.int64)
        return own, partner, p_ij, p_ji, nearest, senses

    def _game(self, s_i: int, p_ij: int, s_j: int, p_ji: int) -> tuple[FloatArray, FloatArray]:
        assert self.q is not None
        return self.q[s_i, p_ij], self.q[s_j, p_ji].T

    # ------------------------------------------------------------------ decision

    def decide(self, snapshot: Snapshot) -> FloatArray:
        assert self.q is not None
        base = np.asarray(self.strategy.decide(snapshot), dtype=float)
        n = len(snapshot.uavs)
        self.last_info = self.strategy.last_info
        if not snapshot.tracks or n == 0:
            self._last, self.last_options = [], []
            return base
        own, partner, p_ij, p_ji, nearest, senses = self._states(snapshot)
        team = snapshot.uav_ids()
        if team != self._team:
            # A companion hears its teammates one by one, and may lose one: the held choices
            # belong to another team (the same count may be other UAVs), so they close unlearnt.
            self._last, self._team = [], team
        if self._last:
            # Semi-MDP bookkeeping (options held for ``commit_steps``): the discounted reward
            # of the step that has just ended.
            if self.learning:
                self._return += self.gamma**self._elapsed * coverage_rewards(senses)
            self._elapsed += 1
            if self._elapsed < self.commit_steps:
                return self._fly(snapshot, base, np.array([c.option for c in self._last]),
                                 nearest)  # fmt: skip
        # The held choices close (eq. 23-24) before the next are made: each update, and then
        # each choice, sees the table as the updates before it left it.
        if self.learning and self._last:
            for i, last in enumerate(self._last):
                j = int(partner[i])
                a, b = self._game(int(own[i]), int(p_ij[i]), int(own[j]), int(p_ji[i]))
                x, y = solve_bimatrix(a, b)
                target = float(self._return[i]) + self.gamma**self._elapsed * float(x @ a @ y)
                idx = (last.state, last.partner_state, last.option, last.partner_option)
                self.q[idx] += self.sigma * (target - self.q[idx])
                self.visits[idx] += 1
        chosen = np.zeros(n, dtype=np.int64)
        predicted = np.zeros(n, dtype=np.int64)
        for i in range(n):
            j = int(partner[i])
            a, b = self._game(int(own[i]), int(p_ij[i]), int(own[j]), int(p_ji[i]))
            x, y = solve_bimatrix(a, b)
            prefs = a @ y
            if self.min_visits > 0:
                seen = self.visits[int(own[i]), int(p_ij[i])].sum(axis=1) >= self.min_visits
                seen[0] = True
                prefs = np.where(seen, prefs, -np.inf)
            prefs[0] += 1e-6  # ties (every state never visited) go to the strategy's choice
            if self.learning and self._rng.random() < self.epsilon:
                chosen[i] = int(self._rng.integers(N_OPTIONS))
            else:
                chosen[i] = int(np.argmax(prefs))
            predicted[i] = int(np.argmax(y))
            self.taken_q.append(float(a[chosen[i], predicted[i]]))
        self.decisions += n
        self.overrides += int((chosen != 0).sum())
        self._last = [
            _Choice(int(own[i]), int(p_ij[i]), int(chosen[i]), int(chosen[partner[i]]))
            for i in range(n)
        ]
        self._return = np.zeros(n)
        self._elapsed = 0
        return self._fly(snapshot, base, chosen, nearest)

    def _fly(
        self, snapshot: Snapshot, base: FloatArray, chosen: NDArray[np.int64],
        nearest: NDArray[np.int64],
    ) -> FloatArray:  # fmt: skip
        """The actions of the options ``chosen`` (the strategy's own for ``strategy``)."""
        n = len(chosen)
        self.last_options = [OPTIONS[k] for k in chosen]
        moved = [i for i in range(n) if chosen[i] != 0]
        if not moved:
            return base
        targets = [self._target_of(snapshot, i, int(chosen[i]), nearest) for i in moved]
        aims = np.stack([self._aim(snapshot, i, int(chosen[i]), t)
                         for i, t in zip(moved, targets, strict=True)])  # fmt: skip
        a_ = snapshot.algorithm
        pm = self.strategy.planning_map(snapshot.world, a_.d_min_m, a_.grid_resolution_m)
        steer = steer_toward(snapshot, pm, aims, moved)
        assert self.last_info is not None  # the strategy's, set by its decision of this step
        self.last_info = flown_info(self.last_info, snapshot, moved,
                                    [OPTIONS[int(chosen[i])] for i in moved], targets, aims,
                                    steer)  # fmt: skip
        out = base.copy()
        out[moved] = steer.action_rad
        return out

    def _target_of(
        self, snapshot: Snapshot, i: int, option: int, nearest: NDArray[np.int64]
    ) -> int | None:
        """The track UAV i flies for under ``option`` (None for ``hold``): the second nearest
        for ``switch`` (the nearest with one track), else its nearest."""
        kind = OPTIONS[option]
        if kind == "hold":
            return None
        tracks = snapshot.track_positions_m()
        if kind == "switch" and len(tracks) >= 2:
            pos = snapshot.uav_positions_m()[i]
            order = np.argsort(np.linalg.norm(tracks - pos, axis=1), kind="stable")
            return int(order[1])
        return int(nearest[i])

    def _aim(self, snapshot: Snapshot, i: int, option: int, target: int | None) -> FloatArray:
        """The point UAV i flies at under ``option`` (not ``strategy``), for the track
        ``target`` that :meth:`_target_of` gives."""
        pos = snapshot.uav_positions_m()[i]
        kind = OPTIONS[option]
        if kind == "hold":
            h = snapshot.uavs[i].heading_rad
            return pos + HOLD_AHEAD_M * np.array([math.cos(h), math.sin(h)])
        tracks = snapshot.track_positions_m()
        assert target is not None  # every option but hold has one
        if kind in ("switch", "pursue"):
            return tracks[target].copy()
        lead = INTERCEPT_LEAD_S if kind == "intercept" else MEET_LEAD_S
        track = snapshot.tracks[target]
        pred = self.strategy.last_predictions.get(track.target_id)
        if pred is None or not pred.paths:
            return tracks[target] + lead * np.asarray(track.velocity_mps, dtype=float)
        best = max(pred.paths, key=lambda p: p.probability)
        speed = float(np.linalg.norm(track.velocity_mps))
        return mode_positions(best.points_m, best.times_s, speed, np.array([lead]),
                              snapshot.world)[0]  # fmt: skip

    def finish_cycle(self, sensing_total: float, final_position_m: FloatArray) -> None:
        """End of a learning cycle: a time limit, so the last choice gets no update."""
        self._last = []

    # ------------------------------------------------------------------ files

    def to_json(self, training: dict[str, object]) -> dict[str, object]:
        assert self.q is not None
        flat = self.q.ravel()
        nz = np.nonzero(np.abs(flat) > 1e-9)[0]
        return {
            "format": POLICY_FORMAT,
            "version": POLICY_VERSION,
            "kind": KIND,
            "scenario": "any",
            "options": list(OPTIONS),
            "commit_steps": self.commit_steps,
            "state_space": _space_json(),
            "training": training,
            "shape": list(self.q.shape),
            "q_index": nz.tolist(),
            "q_value": [round(float(v), 6) for v in flat[nz]],
            "min_visits": self.min_visits,
            "visit_index": np.flatnonzero(self.visits).tolist(),
            "visit_count": self.visits.ravel()[np.flatnonzero(self.visits)].tolist(),
        }

    @classmethod
    def from_json(cls, data: object, source: str) -> JointChoicePolicy:
        if not isinstance(data, dict) or data.get("format") != POLICY_FORMAT:
            raise PolicyFileError(f"{source}: not a uavtrack joint-choice policy file")
        if data.get("version") != POLICY_VERSION:
            raise PolicyFileError(
                f"{source}: policy file version {data.get('version')} is not supported"
            )
        if data.get("options") != list(OPTIONS) or data.get("state_space") != _space_json():
            raise PolicyFileError(
                f"{source}: its options or state space are not this version's; retrain it"
                " with `uavtrack train --kind nashq-joint`"
            )
        shape = (OWN_STATES, PARTNER_STATES, N_OPTIONS, N_OPTIONS)
        try:
            if tuple(int(k) for k in data["shape"]) != shape:
                raise PolicyFileError(f"{source}: table shape {data['shape']} is not {list(shape)}")
            q = np.zeros(int(np.prod(shape)))
            q[np.asarray(data["q_index"], dtype=np.int64)] = np.asarray(data["q_value"], float)
            visits = np.zeros(int(np.prod(shape)), dtype=np.int64)
            visits[np.asarray(data["visit_index"], dtype=np.int64)] = np.asarray(
                data["visit_count"], dtype=np.int64
            )
            min_visits = data["min_visits"]
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise PolicyFileError(f"{source}: damaged policy file ({exc})") from None
        if not np.isfinite(q).all():
            raise PolicyFileError(f"{source}: damaged policy file (a Q value is not a number)")
        commit = data.get("commit_steps")
        if not isinstance(commit, int) or isinstance(commit, bool) or commit < 1:
            raise PolicyFileError(f"{source}: commit_steps {commit!r} is not a whole number ≥ 1")
        if not isinstance(min_visits, int) or isinstance(min_visits, bool) or min_visits < 0:
            raise PolicyFileError(f"{source}: min_visits {min_visits!r} is not a whole number ≥ 0")
        if (visits < 0).any():
            raise PolicyFileError(f"{source}: damaged policy file (a negative visit count)")
        return cls(
            q=q.reshape(shape), visits=visits.reshape(shape), commit_steps=commit,
            min_visits=min_visits,
        )  # fmt: skip


def _space_json() -> dict[str, object]:
    return {
        "units": "sensing-radius",
        "target_bands_r": list(TARGET_BANDS_R),
        "partner_bands_r": list(PARTNER_BANDS_R),
        "intercept_lead_s": INTERCEPT_LEAD_S,
        "meet_lead_s": MEET_LEAD_S,
    }
