"""Nash Q-learning (Sect. 4, eq. 22-30), factored into pairwise stage games, and independent Q.

State (eq. 25, extended; docs/paper-notes.md, "Nash-Q state"): the paper's state is only the
section of the distance from the UAV to its virtual tracking point P̃ (width d̄). A policy that
does not know where P̃ lies cannot steer toward it, so each UAV's state is (distance section,
bearing sector of P̃ relative to the heading (8 x 45°), near flag (margin to d_min below
``NEAR_MARGIN_M`` from an obstacle or a UAV)). Actions: the 13 of eq. (26).

Factoring (eq. 23-24): a joint table over 13^N actions cannot be learned at N = 5, so every UAV
plays a two-player stage game with its *partner*, the nearest other UAV. The game's payoffs are a
Q table shared by all UAVs (roles are symmetric): Q[s_i, p_ij, a_i, a_j], where p_ij is the
partner's place relative to the UAV (distance band x bearing quadrant). The row player's matrix
is A = Q[s_i, p_ij], the column player's B = Q[s_j, p_ji]^T, with p_ji UAV i's place as seen
from j (not j's place relative to j's own nearest UAV, which may be a third one);
:func:`planner.learn.nash.solve_bimatrix` gives the equilibrium (x, y), NashQ^i(s') = x^T A y
(eq. 24) of the game UAV i plays in the new state, with its partner there, enters the update of
eq. (23), and the
UAV plays its best response to y among the safe actions: the largest entry of A·y. It is not
the most probable action of x: under a mixed equilibrium every action in x's support ties in
A·y, and the tie goes to the strategy policy's own action if it is among them, else to whichever
tied entry rounding makes largest (not necessarily argmax x). Independent Q-learning (``iql``)
uses Q[s_i, a_i] and eq. (22).

Both take P̃ from the strategy policy (Sect. 3) and keep the safety filter of
:mod:`planner.tactics.actions`: an unsafe action is never flown, learned or not. Where the learned values
tie (as in every state never visited, all zero) the strategy policy's own action wins, so
``overrides / decisions`` measures how often learning changed what the UAVs do.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import NDArray

from planner.tactics.actions import ACTIONS_RAD, SAFETY_MARGIN_M
from planner.config import Scenario
from planner.learn.nash import solve_bimatrix
from planner.learn.reward import cycle_rewards, distance_section, step_reward, tracking_contribution
from planner.world.sensing import sensing_performance
from planner.sim.policy import PolicyFileError
from planner.sim.snapshot import Snapshot
from planner.tactics.strategy_policy import (
    FIXED_ERROR,
    STRATEGY_SWITCHES,
    StrategyInfo,
    StrategyPolicy,
)
from planner.world.geometry import WorldMap

FloatArray = NDArray[np.float64]

POLICY_FORMAT = "uavtrack-q-policy"
POLICY_VERSION = 1
BEARING_SECTORS = 8
NEAR_MARGIN_M = 10.0
PARTNER_BANDS_M = (20.0, 60.0)  # partner distance bands: < 20, < 60, beyond
PARTNER_QUADRANTS = 4
N_ACTIONS = len(ACTIONS_RAD)
#: The scenario name and hash of a policy file for any map.
ANY_MAP = "any"


def scenario_hash(scenario: Scenario) -> str:
    """A hash of everything in the scenario but the file name it was read from and the MAVLink
    layout (ports and addresses do not change what a policy learns)."""
    plain = replace(scenario, source="")
    # The dataclass repr without the ``link`` field (policy files written before it existed
    # keep their hash).
    text = (
        "Scenario("
        + ", ".join(
            f"{f.name}={getattr(plain, f.name)!r}" for f in fields(plain) if f.name != "link"
        )
        + ")"
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def sections_for(scenario: Scenario) -> int:
    """H of eq. (25): enough sections of width d̄ to span the arena's diagonal."""
    diag = math.hypot(scenario.arena.width_m, scenario.arena.height_m)
    return max(1, int(math.ceil(diag / scenario.algorithm.d_bar_m)))


def _sector(angle_rad: float, sectors: int) -> int:
    a = (angle_rad + math.pi / sectors) % (2 * math.pi)
    return int(a // (2 * math.pi / sectors)) % sectors


#: The state space of a policy for any map (docs/paper-notes.md, "One policy for any map"):
#: distances in units of each UAV's own sensing radius r and of its step V·Δt, so that a state
#: means the same on every map. The distance to P̃ falls in sections of width r (the last one
#: "beyond 5 r"); the partner bands are r/3 (close: the UAVs' sensing disks overlap most) and r;
#: the near flag is a margin to d_min below 6 steps of flight (10 m is 6.7 steps in scenario 1).
GENERAL_SECTIONS = 6
GENERAL_PARTNER_BANDS_R = (1.0 / 3.0, 1.0)
GENERAL_NEAR_STEPS = 6.0
#: The ``units`` of a policy file's state space: metres (the paper's eq. 25, sections of width
#: d̄ that span one map) or each UAV's sensing radius (any map).
UNITS_MAP = "m"
UNITS_GENERAL = "sensing-radius"


@dataclass(frozen=True)
class StateSpace:
    """Eq. (25), extended. With ``general`` off, distances are in metres: sections of width
    ``d_bar_m``, partner bands :data:`PARTNER_BANDS_M`, the near margin :data:`NEAR_MARGIN_M`.
    With it on, the unit of every distance is the deciding UAV's sensing radius r (sections of
    width ``d_bar_m`` r, partner bands :data:`GENERAL_PARTNER_BANDS_R` r) and the near margin
    is :data:`GENERAL_NEAR_STEPS` steps V·Δt: the same table then flies any map."""

    sections: int
    d_bar_m: float
    general: bool = False

    @classmethod
    def for_any_map(cls) -> StateSpace:
        return cls(GENERAL_SECTIONS, 1.0, general=True)

    @property
    def size(self) -> int:
        return self.sections * BEARING_SECTORS * 2

    @property
    def partner_size(self) -> int:
        return (len(self.partner_bands_m(1.0)) + 1) * PARTNER_QUADRANTS

    def section_width_m(self, radius_m: float) -> float:
        return self.d_bar_m * radius_m if self.general else self.d_bar_m

    def partner_bands_m(self, radius_m: float) -> tuple[float, ...]:
        if self.general:
            return tuple(b * radius_m for b in GENERAL_PARTNER_BANDS_R)
        return PARTNER_BANDS_M

    def near_margin_m(self, step_m: float) -> float:
        """The margin to d_min under which a UAV is "near" (``step_m``: its V·Δt)."""
        return GENERAL_NEAR_STEPS * step_m if self.general else NEAR_MARGIN_M

    def own(
        self,
        position_m: FloatArray,
        heading_rad: float,
        target_m: FloatArray,
        near: bool,
        radius_m: float = 1.0,
    ) -> int:
        """The UAV's own state: section of its distance to P̃ (``target_m``), bearing sector of
        P̃ from its heading, near flag. ``radius_m``: its sensing radius (general space only)."""
        d = target_m - position_m
        dist = float(np.hypot(d[0], d[1]))
        sec = distance_section(dist, self.section_width_m(radius_m), self.sections)
        bearing = math.atan2(d[1], d[0]) - heading_rad if dist > 1e-9 else 0.0
        return (sec * BEARING_SECTORS + _sector(bearing, BEARING_SECTORS)) * 2 + int(near)

    def partner(
        self,
        position_m: FloatArray,
        heading_rad: float,
        other_m: FloatArray,
        radius_m: float = 1.0,
    ) -> int:
        """The partner's place as the UAV sees it: distance band x bearing quadrant."""
        d = other_m - position_m
        dist = float(np.hypot(d[0], d[1]))
        band = int(np.searchsorted(self.partner_bands_m(radius_m), dist))
        quad = _sector(math.atan2(d[1], d[0]) - heading_rad, PARTNER_QUADRANTS)
        return band * PARTNER_QUADRANTS + quad


@dataclass
class _Step:
    """What a UAV did at step k, kept to compute its reward at k+1."""

    state: int
    partner_state: int
    partner: int
    action: int
    partner_action: int
    d_uo: float
    d_ut: float
    d_s: float
    aim_m: FloatArray


@dataclass
class QPolicy:
    """Nash-Q (``kind='nashq'``) or independent Q (``kind='iql'``) action selection on top of the
    strategy policy's virtual tracking points. With ``learning`` on it updates its tables from
    the rewards of eq. (29) as it flies (ε-greedy with ``epsilon``)."""

    kind: str = "nashq"
    learning: bool = False
    epsilon: float = 0.0
    sigma: float = 0.6
    gamma: float = 0.9
    use_mda: bool = True
    use_intent: bool = True
    use_relay: bool = True
    use_acquisition: bool = True
    #: The strategy's relay error model (planner/tactics/strategy_policy.py ``relay_error``).
    relay_error: str = FIXED_ERROR
    #: The strategy's ``keep_held`` (planner/tactics/relay.py).
    keep_held: bool = False
    #: The strategy's ``relay_needs_spare`` (planner/tactics/relay.py).
    relay_needs_spare: bool = False
    #: The learned choice is restricted to actions within this angle of the strategy policy's
    #: own action (180: all 13 actions, the paper's setting); see docs/paper-notes.md.
    trust_deg: float = 180.0
    #: A fresh table in the state space for any map (:meth:`StateSpace.for_any_map`), not
    #: the sections of one map's d̄ (ignored when ``space`` is given).
    general: bool = False
    q: FloatArray | None = None
    space: StateSpace | None = None
    name: str = ""
    taken_q: list[float] = field(default_factory=list)
    decisions: int = 0  # UAV decisions taken
    overrides: int = 0  # ... of which differ from the strategy policy's action

    def __post_init__(self) -> None:
        if self.kind not in ("nashq", "iql"):
            raise ValueError(f"unknown Q policy kind {self.kind!r}")
        self.name = self.name or self.kind

    # ------------------------------------------------------------------ tables

    def ensure_tables(self, scenario: Scenario) -> None:
        if self.space is None:
            self.space = (
                StateSpace.for_any_map()
                if self.general
                else StateSpace(sections_for(scenario), scenario.algorithm.d_bar_m)
            )
        if self.q is None:
            s = self.space
            shape = (
                (s.size, s.partner_size, N_ACTIONS, N_ACTIONS)
                if self.kind == "nashq"
                else (s.size, N_ACTIONS)
            )
            self.q = np.zeros(shape)

    @property
    def last_info(self) -> StrategyInfo | None:
        """The strategy's record of the last decision (this policy turns toward the strategy's
        aim, so its plans are the UAVs'); None before the first."""
        kept = getattr(self, "_strategy", None)
        return None if kept is None else kept.last_info

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.ensure_tables(scenario)
        self._rng = rng
        switches = {k: getattr(self, k) for k in STRATEGY_SWITCHES}
        # The same strategy policy over the cycles of a training (its reset clears every run's
        # state but keeps the planning maps of the scenario's world); a new one if a switch moved.
        kept = getattr(self, "_strategy", None)
        if kept is None or any(getattr(kept, k) != v for k, v in switches.items()):
            self._strategy = StrategyPolicy(**switches)
        self._strategy.reset(scenario, rng)
        self._last: list[_Step | None] = []
        self._scenario = scenario
        self._sensing: list[FloatArray] = []
        self._flight: list[FloatArray] = []
        self._prev_pos: FloatArray | None = None
        self._team: tuple[int, ...] | None = None
        self.intent_log = self._strategy.intent_log

    # ------------------------------------------------------------------ stage games

    def _stage(self, s_i: int, p_ij: int, s_j: int, p_ji: int) -> tuple[FloatArray, FloatArray]:
        assert self.q is not None
        return self.q[s_i, p_ij], self.q[s_j, p_ji].T

    def _value(self, s_i: int, p_ij: int, s_j: int, p_ji: int) -> float:
        assert self.q is not None
        if self.kind == "iql":
            return float(self.q[s_i].max())
        a, b = self._stage(s_i, p_ij, s_j, p_ji)
        x, y = solve_bimatrix(a, b)
        return float(x @ a @ y)

    # ------------------------------------------------------------------ decision

    @staticmethod
    def _distances(
        pos: FloatArray, world: WorldMap
    ) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """Per UAV: d_uo (to the nearest obstacle surface or other UAV), d_s (eq. 28, the sum
        of distances to the others), the distance matrix, and the nearest other UAV."""
        n = len(pos)
        sep = np.linalg.norm(pos[:, None] - pos[None], axis=2)
        np.fill_diagonal(sep, np.inf)
        d_uo = np.minimum(world.obstacle_distance_m(pos), sep.min(axis=1))
        d_s = np.where(np.isfinite(sep), sep, 0.0).sum(axis=1)
        partner = np.argmin(sep, axis=1) if n > 1 else np.zeros(n, dtype=np.int64)
        return d_uo, d_s, sep, partner

    def decide(self, snapshot: Snapshot) -> NDArray[np.float64]:
        assert self.q is not None and self.space is not None
        prior = self._strategy.decide(snapshot)
        info = self._strategy.last_info
        assert info is not None
        a = snapshot.algorithm
        world = snapshot.world
        pos = snapshot.uav_positions_m()
        head = snapshot.uav_headings_rad()
        speeds = np.array([u.speed_mps for u in snapshot.uavs])
        radius = np.array([u.sensing_radius_m for u in snapshot.uavs])
        n = len(pos)
        team = snapshot.uav_ids()
        if team != self._team:
            # A companion hears its teammates one by one, and may lose one: the per-UAV records
            # of the steps before (eq. 23's last step, eq. 30's sensing and flight) belong to
            # another team, so they start again rather than pair the wrong UAVs.
            self._last, self._sensing, self._flight, self._prev_pos = [], [], [], None
            self._team = team
        aims = np.array([p.virtual_point_m for p in info.plans])
        self._world = world
        d_uo, d_s, _, partner = self._distances(pos, world)
        steering = self._strategy.last_steering
        assert steering is not None
        margins = []
        states = np.zeros(n, dtype=np.int64)
        pstates = np.zeros(n, dtype=np.int64)
        for i in range(n):
            m = steering.margins_m[i]  # action_margins_m of UAV i, as the strategy steered
            limit = snapshot.uavs[i].turn_limit_rad
            m = np.where(np.abs(ACTIONS_RAD) <= limit + 1e-9, m, -np.inf)
            margins.append(m)
            near_m = self.space.near_margin_m(float(speeds[i]) * snapshot.dt_s)
            near = bool(d_uo[i] - a.d_min_m < near_m)
            r_i = float(radius[i])
            states[i] = self.space.own(pos[i], float(head[i]), aims[i], near, r_i)
            pstates[i] = (
                self.space.partner(pos[i], float(head[i]), pos[partner[i]], r_i) if n > 1 else 0
            )
        # p_ji: each UAV's place as its partner sees it (the partner's own nearest UAV may be
        # another one, so this is not pstates[partner]).
        seen = np.array(
            [
                self.space.partner(
                    pos[partner[i]], float(head[partner[i]]), pos[i], float(radius[partner[i]])
                )
                if n > 1
                else 0
                for i in range(n)
            ],
            dtype=np.int64,
        )

        def game(i: int) -> tuple[int, int, int, int]:
            """(s_i, p_ij, s_j, p_ji) of UAV i's stage game with its partner j now."""
            j = int(partner[i])
            return int(states[i]), int(pstates[i]), int(states[j]), int(seen[i])

        # Eq. (22)/(23): learn from the step that has just ended.
        if self.learning and self._last:
            for i, last in enumerate(self._last):
                if last is None:
                    continue
                d_ut_now = float(np.linalg.norm(last.aim_m - pos[i]))
                r = step_reward(
                    last.d_uo, float(d_uo[i]), last.d_ut, d_ut_now, last.d_s, float(d_s[i])
                )
                # NashQ^i(s') (eq. 23-24): the value of the game UAV i plays in the new state,
                # with its partner there.
                self._update(last, r + self.gamma * self._value(*game(i)))

        chosen = np.zeros(n, dtype=np.int64)
        predicted_partner = np.zeros(n, dtype=np.int64)
        # Each action's angle from each UAV's strategy action (N, 13): the trust region is the
        # actions within trust_deg of it, and the nearest one is the strategy's own.
        off_rad = np.abs(ACTIONS_RAD[None, :] - prior[:, None])
        trusted = off_rad <= math.radians(self.trust_deg) + 1e-9
        prior_ks = np.argmin(off_rad, axis=1)
        for i in range(n):
            safe = margins[i] >= SAFETY_MARGIN_M
            if (safe & trusted[i]).any():
                safe = safe & trusted[i]
            # Ties (and untrained states, all zero) go to the strategy policy's own action.
            prior_k = int(prior_ks[i])
            if self.kind == "iql":
                prefs = self.q[states[i]].copy()
                y = None
            else:
                am, bm = self._stage(*game(i))
                x, y = solve_bimatrix(am, bm)
                prefs = am @ y  # the row player's payoff against the partner's equilibrium mix
                predicted_partner[i] = int(np.argmax(y))
            prefs[prior_k] += 1e-6
            if self.learning and self._rng.random() < self.epsilon:
                pool = np.nonzero(safe)[0] if safe.any() else np.nonzero(np.isfinite(margins[i]))[0]
                k = int(self._rng.choice(pool))
            elif safe.any():
                k = int(np.argmax(np.where(safe, prefs, -np.inf)))
            else:
                k = int(np.argmax(margins[i]))
            chosen[i] = k
            self.decisions += 1
            self.overrides += int(k != prior_k)
            if self.kind == "iql":
                self.taken_q.append(float(self.q[states[i], k]))
            else:
                self.taken_q.append(float(self.q[states[i], pstates[i], k, predicted_partner[i]]))

        self._last = [
            _Step(
                int(states[i]),
                int(pstates[i]),
                int(partner[i]),
                int(chosen[i]),
                int(chosen[partner[i]]),
                float(d_uo[i]),
                float(np.linalg.norm(aims[i] - pos[i])),
                float(d_s[i]),
                aims[i].copy(),
            )
            for i in range(n)
        ]
        # Bookkeeping for eq. (30).
        tracks = snapshot.track_positions_m()
        if len(tracks):
            self._sensing.append(sensing_performance(pos, tracks, radius, world).sum(axis=1))
        if self._prev_pos is not None:
            self._flight.append(np.linalg.norm(pos - self._prev_pos, axis=1))
        self._prev_pos = pos.copy()
        return ACTIONS_RAD[chosen].astype(float)

    def _update(self, last: _Step, target: float) -> None:
        assert self.q is not None
        if self.kind == "iql":
            idx: tuple[int, ...] = (last.state, last.action)
        else:
            idx = (last.state, last.partner_state, last.action, last.partner_action)
        self.q[idx] += self.sigma * (target - self.q[idx])

    def finish_cycle(self, sensing_total: float, final_position_m: FloatArray) -> None:
        """End of a learning cycle. The last step's action gets its own reward of eq. (29),
        from where the UAVs are at the cycle's end (``final_position_m`` (N, 2)), plus each
        UAV's share of the Φ-band term split by tracking contribution (eq. 30,
        :func:`planner.learn.reward.cycle_rewards`); no bootstrap after the end."""
        if not (self.learning and self._last):
            return
        a = self._scenario.algorithm
        n = len(self._last)
        sens = np.array(self._sensing) if self._sensing else np.zeros((1, n))
        flight = np.array(self._flight) if self._flight else np.ones((1, n))
        shares = cycle_rewards(
            sensing_total, a.sensing_threshold, a.xi, tracking_contribution(sens, flight)
        )
        pos = np.asarray(final_position_m, dtype=float).reshape(n, 2)
        d_uo, d_s, _, _ = self._distances(pos, self._world)
        for i, last in enumerate(self._last):
            if last is None:
                continue
            d_ut = float(np.linalg.norm(last.aim_m - pos[i]))
            r = step_reward(last.d_uo, float(d_uo[i]), last.d_ut, d_ut, last.d_s, float(d_s[i]))
            self._update(last, r + float(shares[i]))
        self._last = []

    # ------------------------------------------------------------------ files

    def to_json(
        self, scenario: Scenario | None, training: dict[str, object]
    ) -> dict[str, object]:
        """The policy file's content. ``scenario``: the one it was trained for (None for a
        policy in the state space for any map, which flies every scenario)."""
        assert self.q is not None and self.space is not None
        if (scenario is None) != self.space.general:
            raise ValueError("a policy for any map has no scenario; a map's policy needs one")
        flat = self.q.ravel()
        nz = np.nonzero(np.abs(flat) > 1e-9)[0]
        # A map's file has no "units" (metres: the format of every file before the state
        # space for any map existed, so that retraining one gives the same bytes).
        space: dict[str, object] = (
            _general_space_json()
            if self.space.general
            else {
                "sections": self.space.sections,
                "d_bar_m": self.space.d_bar_m,
                "bearing_sectors": BEARING_SECTORS,
                "near_margin_m": NEAR_MARGIN_M,
                "partner_bands_m": list(PARTNER_BANDS_M),
                "partner_quadrants": PARTNER_QUADRANTS,
            }
        )
        return {
            "format": POLICY_FORMAT,
            "version": POLICY_VERSION,
            "kind": self.kind,
            "scenario": scenario.name if scenario is not None else ANY_MAP,
            "scenario_hash": scenario_hash(scenario) if scenario is not None else ANY_MAP,
            "training": training,
            "trust_deg": self.trust_deg,
            "state_space": space,
            "shape": list(self.q.shape),
            "q_index": nz.tolist(),
            "q_value": [round(float(v), 4) for v in flat[nz]],
        }

    @classmethod
    def from_json(
        cls, data: object, scenario: Scenario, source: str, kind: str | None = None
    ) -> QPolicy:
        """Rebuild a trained policy; refuses files of another format, version, kind or scenario."""
        if not isinstance(data, dict) or data.get("format") != POLICY_FORMAT:
            raise PolicyFileError(f"{source}: not a uavtrack policy file")
        if data.get("version") != POLICY_VERSION:
            raise PolicyFileError(
                f"{source}: policy file version {data.get('version')} is not supported"
            )
        if kind is not None and data.get("kind") != kind:
            raise PolicyFileError(f"{source}: holds a {data.get('kind')} policy, not {kind}")
        try:
            units = data["state_space"].get("units", UNITS_MAP)
        except (KeyError, AttributeError):
            raise PolicyFileError(f"{source}: damaged policy file (no state_space)") from None
        if units not in (UNITS_MAP, UNITS_GENERAL):
            raise PolicyFileError(f"{source}: state space in unknown units {units!r}")
        general = units == UNITS_GENERAL
        if general != (data.get("scenario_hash") == ANY_MAP):
            raise PolicyFileError(
                f"{source}: damaged policy file (units {units!r} with scenario hash"
                f" {data.get('scenario_hash')!r})"
            )
        if not general and data.get("scenario_hash") != scenario_hash(scenario):
            raise PolicyFileError(
                f"{source}: trained for scenario {data.get('scenario')!r} (hash"
                f" {data.get('scenario_hash')}), not for {scenario.source} (hash"
                f" {scenario_hash(scenario)}); retrain it with `uavtrack train`"
            )
        try:
            shape = [int(k) for k in data["shape"]]
            q = np.zeros(int(np.prod(shape)))
            q[np.asarray(data["q_index"], dtype=np.int64)] = np.asarray(data["q_value"], float)
            q = q.reshape(shape)
            space = (
                StateSpace.for_any_map()
                if general
                else StateSpace(
                    int(data["state_space"]["sections"]), float(data["state_space"]["d_bar_m"])
                )
            )
            trust = float(data.get("trust_deg", 180.0))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise PolicyFileError(f"{source}: damaged policy file ({exc})") from None
        if general:
            _check_general_space(data["state_space"], source)
        if not np.isfinite(q).all():  # JSON null (or NaN) would load as NaN, and win no argmax
            raise PolicyFileError(f"{source}: damaged policy file (a Q value is not a number)")
        if not 0.0 <= trust <= 180.0:
            raise PolicyFileError(f"{source}: trust_deg {trust:g} is not in [0, 180]")
        policy = cls(kind=str(data["kind"]), q=q, space=space, trust_deg=trust, general=general)
        expected = cls(kind=policy.kind, general=general)
        expected.ensure_tables(scenario)
        assert expected.q is not None
        if expected.q.shape != q.shape:
            raise PolicyFileError(f"{source}: table shape {shape} does not fit this version")
        return policy


def _general_space_json() -> dict[str, object]:
    """The ``state_space`` of a policy file for any map: what its states mean."""
    space = StateSpace.for_any_map()
    return {
        "units": UNITS_GENERAL,
        "sections": space.sections,
        "d_bar_r": space.d_bar_m,
        "bearing_sectors": BEARING_SECTORS,
        "near_steps": GENERAL_NEAR_STEPS,
        "partner_bands_r": [round(b, 6) for b in GENERAL_PARTNER_BANDS_R],
        "partner_quadrants": PARTNER_QUADRANTS,
    }


def _check_general_space(written: dict[str, object], source: str) -> None:
    """A file for any map holds the meaning of its states: refused if it is not this code's."""
    for key, value in _general_space_json().items():
        if written.get(key) != value:
            raise PolicyFileError(
                f"{source}: state space {key} {written.get(key)!r} is not this version's"
                f" {value!r}; retrain it with `uavtrack train`"
            )


def random_table_control(policy: QPolicy, rng: np.random.Generator, name: str) -> QPolicy:
    """The control of a learned policy: a fresh, non-learning policy of the same kind, state
    space and trust region whose table is uniform-random in [0, 1) (drawn from ``rng``) in
    place of the learned one. Flown beside the learned policy, it shows what the trust region
    round the strategy's action does by itself."""
    assert policy.q is not None
    return QPolicy(
        kind=policy.kind,
        q=rng.random(policy.q.shape),
        space=policy.space,
        trust_deg=policy.trust_deg,
        general=policy.general,
        name=name,
    )
