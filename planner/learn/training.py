"""Training a Q policy in the in-process simulator (Sect. 4 and 5: 500 cycles of 80 steps).

Cycle c flies the scenario (of several, scenario c mod K, in the order given: a policy for any
map learns on all of them in turn) for ``steps`` decision steps from its start with world seed
``seeds[c]`` (seeds disjoint from every evaluation range: see :data:`TRAINING_SEED_BASE`),
learning as it flies, then closes the cycle: the last step's own reward of eq. (29) from where
the UAVs ended, plus the Φ-band term (eq. 29-30). The exploration
rate starts at the paper's 1/8 ("probability of the initial action selection") and falls
linearly to 0 over the cycles. Same arguments, same tables.

Cycles in parallel (``parallel_cycles`` B > 1, not the paper's: it learns one cycle after the
other, B = 1, the default). The cycles are taken B at a time. Each cycle of a batch starts from
the tables as the batch found them and learns on its own copy; the batch then merges what the
cycles changed, entry by entry: an entry that one cycle changed takes that cycle's value, an
entry that several changed moves by the mean of their changes,

    Q ← Q₀ + (Σ_b (Q_b − Q₀)) / (number of cycles b with Q_b ≠ Q₀)

and the visit counts of nashq-joint add up. The sum of the changes (what asynchronous one-step
Q-learners sharing one table add up, Mnih et al. 2016) would overshoot here: one cycle updates
an entry many times (up to 80 steps x N UAVs share the table), so each cycle's change already
moves it most of the way to its target, and B such changes added would carry it past (with
σ = 0.6, B = 3 diverges). The mean of the changes is one step toward the mean of the targets.
The tables depend on B, never on how many processes run the batch (``run_batch``) or which
cycle ends first: the same seed and B give the same file.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.learn.joint_choice import KIND as JOINT_KIND
from planner.learn.joint_choice import JointChoicePolicy
from planner.learn.nashq import QPolicy
from planner.sim.simulator import Simulator

#: Training seeds are TRAINING_SEED_BASE + seed * 100_000 + cycle: never 0-99_999, where the
#: evaluation seeds (0-19, 100-119, 1000-1049) live.
TRAINING_SEED_BASE = 1_000_000

Learner = QPolicy | JointChoicePolicy
#: A learner's tables by name: ``q``, and for nashq-joint ``visits``.
Tables = dict[str, NDArray[np.generic]]


@dataclass(frozen=True)
class TrainingResult:
    policy: Learner
    seeds: tuple[int, ...]
    average_q: tuple[float, ...]  # per cycle: mean Q of the (state, action) entries taken
    mean_reward_phi: tuple[float, ...]  # per cycle: Φ, the total sensing performance


@dataclass(frozen=True)
class LearnerSpec:
    """What makes a fresh learner and its simulators: the same in every process."""

    scenarios: tuple[Scenario, ...]
    kind: str
    sigma: float
    gamma: float
    trust_deg: float = 180.0
    general: bool = False
    commit_steps: int = 1
    min_visits: int = 0

    def learner(self) -> Learner:
        """A fresh learner with its (zero) tables in the first scenario's state space."""
        learner: Learner = (
            JointChoicePolicy(
                learning=True, sigma=self.sigma, gamma=self.gamma,
                commit_steps=self.commit_steps, min_visits=self.min_visits,
            )
            if self.kind == JOINT_KIND
            else QPolicy(
                kind=self.kind, learning=True, sigma=self.sigma, gamma=self.gamma,
                trust_deg=self.trust_deg, general=self.general,
            )
        )  # fmt: skip
        learner.ensure_tables(self.scenarios[0])
        return learner

    def simulators(self) -> list[Simulator]:
        """One simulator per scenario, in the order of the cycles' turns."""
        return [Simulator(s) for s in self.scenarios]


@dataclass(frozen=True)
class CycleTask:
    """One learning cycle: its index (which scenario, in turn), world seed, exploration rate
    and length."""

    cycle: int
    world_seed: int
    epsilon: float
    steps: int


@dataclass(frozen=True)
class CycleOutcome:
    cycle: int
    tables: Tables  # the learner's tables at the cycle's end
    average_q: float
    phi: float


def training_seeds(seed: int, cycles: int) -> list[int]:
    return [TRAINING_SEED_BASE + seed * 100_000 + c for c in range(cycles)]


def tables_of(learner: Learner) -> Tables:
    """Copies of the learner's tables."""
    assert learner.q is not None
    out: Tables = {"q": learner.q.copy()}
    visits = getattr(learner, "visits", None)
    if visits is not None:
        out["visits"] = visits.copy()
    return out


def set_tables(learner: Learner, tables: Tables) -> None:
    """Give the learner copies of ``tables`` (its own stay untouched by later merges)."""
    learner.q = np.array(tables["q"], dtype=float)
    if "visits" in tables:
        learner.visits = np.array(tables["visits"], dtype=np.int64)  # type: ignore[union-attr]


def merge_tables(start: Tables, ends: Sequence[Tables]) -> Tables:
    """Merge the batch's cycles (module text): each ``q`` entry moves by the mean change of the
    cycles that changed it, ``visits`` add up; one cycle's end is taken as it is (exactly the
    sequential learner's tables).

    >>> import numpy as np
    >>> q0 = {"q": np.array([1.0, 2.0, 0.0])}
    >>> ends = [{"q": np.array([1.5, 2.0, 1.0])}, {"q": np.array([1.0, 1.0, 3.0])}]
    >>> merge_tables(q0, ends)["q"].tolist()  # changed by the first, the second, both
    [1.5, 1.0, 2.0]
    """
    if len(ends) == 1:
        return {k: v.copy() for k, v in ends[0].items()}
    q0 = start["q"]
    change = np.zeros_like(q0)
    changed = np.zeros(q0.shape, dtype=np.int64)
    for end in ends:
        change += end["q"] - q0
        changed += end["q"] != q0
    out = {"q": q0 + change / np.maximum(changed, 1)}
    if "visits" in start:
        out["visits"] = start["visits"] + sum(end["visits"] - start["visits"] for end in ends)
    return out


def fly_from(
    learner: Learner, sims: Sequence[Simulator], task: CycleTask, start: Tables
) -> CycleOutcome:
    """Fly one cycle from the tables ``start`` (learning as it flies), then close it
    (eq. 29-30)."""
    set_tables(learner, start)
    learner.epsilon = task.epsilon
    learner.taken_q = []
    record = sims[task.cycle % len(sims)].run(learner, task.world_seed, steps=task.steps)
    phi = float(record.sensing.sum())
    learner.finish_cycle(phi, record.uav_position_m[-1])
    avg_q = float(np.mean(learner.taken_q)) if learner.taken_q else 0.0
    return CycleOutcome(task.cycle, tables_of(learner), avg_q, phi)


#: Runs one batch's cycles, each from the batch's starting tables; their outcomes in any order.
BatchRunner = Callable[[Sequence[CycleTask], Tables], Sequence[CycleOutcome]]


def train(
    scenario: Scenario | Sequence[Scenario],
    kind: str,
    cycles: int,
    steps: int,
    seed: int,
    sigma: float,
    gamma: float,
    epsilon0: float,
    progress: Callable[[int, int, float], None] | None = None,
    trust_deg: float = 180.0,
    general: bool = False,
    commit_steps: int = 1,
    min_visits: int = 0,
    parallel_cycles: int = 1,
    run_batch: Callable[[LearnerSpec], BatchRunner] | None = None,
) -> TrainingResult:
    """``general``: learn in the state space for any map (planner.learn.nashq.StateSpace);
    required when there is more than one scenario (their maps' sections differ). ``kind``
    ``nashq-joint`` learns the choices of planner/learn/joint_choice.py (its state space is
    for any map; ``trust_deg`` does not apply; ``commit_steps`` and ``min_visits`` are its
    own). ``parallel_cycles``: B of the module text. ``run_batch``, given the learner's spec,
    returns what runs each batch (e.g. in several processes); by default its cycles run here,
    one after the other."""
    scenarios = [scenario] if isinstance(scenario, Scenario) else list(scenario)
    if not scenarios:
        raise ValueError("training needs at least one scenario")
    if parallel_cycles < 1:
        raise ValueError("parallel_cycles must be >= 1")
    joint = kind == JOINT_KIND
    if len(scenarios) > 1 and not (general or joint):
        raise ValueError("training on several scenarios needs the state space for any map")
    spec = LearnerSpec(
        tuple(scenarios), kind, sigma, gamma, trust_deg, general, commit_steps, min_visits
    )
    policy = spec.learner()
    sims = spec.simulators() if run_batch is None else []

    def here(tasks: Sequence[CycleTask], start: Tables) -> list[CycleOutcome]:
        """The batch's cycles in this process, one after the other."""
        return [fly_from(policy, sims, task, start) for task in tasks]

    batch: BatchRunner = here if run_batch is None else run_batch(spec)
    seeds = training_seeds(seed, cycles)
    avg_q: list[float] = []
    phis: list[float] = []
    tables = tables_of(policy)
    for first in range(0, cycles, parallel_cycles):
        tasks = [
            CycleTask(c, seeds[c], epsilon0 * (1.0 - c / max(cycles, 1)), steps)
            for c in range(first, min(first + parallel_cycles, cycles))
        ]
        outcomes = sorted(batch(tasks, tables), key=lambda o: o.cycle)
        if [o.cycle for o in outcomes] != [t.cycle for t in tasks]:
            raise RuntimeError("a batch of training cycles came back incomplete")
        tables = merge_tables(tables, [o.tables for o in outcomes])
        for o in outcomes:
            avg_q.append(o.average_q)
            phis.append(o.phi)
            if progress is not None:
                progress(o.cycle + 1, cycles, o.average_q)
    set_tables(policy, tables)
    policy.learning = False
    policy.epsilon = 0.0
    return TrainingResult(policy, tuple(seeds), tuple(avg_q), tuple(phis))
