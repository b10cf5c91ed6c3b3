"""A reference, not a controller: the planner told the true future, how the targets will react to
the UAVs included.

At every decision step the simulator hands this policy the run itself (``sees_the_run``:
planner/sim/simulator.py ``LiveRun``). At step 0, for each of its base policies (as the catalogue
builds it: lookahead, strategy, passive) it clones the run, the world's generator included, and
flies the copy with that policy to the run's end: the targets move, dodge, run for cover and draw
their speeds (eq. 3-5) exactly as they would if the team flew that policy. The best of these
whole runs (ties: the earlier base) is the plan: its actions are flown step by step, and since
the copies are exact the run then is that rollout, loss for loss. Every ``replan_steps`` steps
it rolls each other base out again, from where the run now is to its end, and takes one as the
new plan only if it loses strictly fewer target-steps from here than the rest of the plan does.

This is fortified rollout (Bertsekas, Tsitsiklis & Wu 1997, "Rollout algorithms for
combinatorial optimization", J. Heuristics 3; parallel rollout with several bases: Chang, Givan
& Chong 2004, Discrete Event Dyn. Syst. 14). Its guarantee is exact, not approximate: the plan's
loss to the end never grows at a replan, so the reference loses at most what its best base loses
alone on that run (lookahead, strategy and passive, seed by seed), and less wherever switching
to another base part-way pays. It bounds from above what the best team could do; it is not the
best possible team: no search over joint manoeuvres beyond the base policies is made.

An earlier version scored the bases over a 20-step horizon only and switched to the best at
each replan. Its loss on the paper's scenario 2 was above strategy's alone (seed 1000: 90
target-steps against 81; with a 60-step horizon, 114), though every rollout was exact: a choice
that was best over the horizon (passive, in the first steps) left the team where no base
recovered. Ties were once broken by the summed sensing performance D_it of eq. (2), and passive,
the closest policy, then won every tie to lose the targets later; ties now keep the plan.

Each base policy decides at every real step (so its memory of the run is the run's, whichever
plan is flown) and is copied with its state into each rollout; the plan's own base is not rolled
out again (its rollout from here would be the plan's rest). A replan costs up to
``len(bases) - 1`` rollouts to the run's end, so a run costs about
``(len(bases) - 1) * steps**2 / (2 * replan_steps)`` base decisions; only the in-process
simulator can run it.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config import Scenario
from planner.sim.baselines import PassivePolicy
from planner.sim.policy import Policy
from planner.sim.snapshot import Snapshot
from planner.tactics.strategy_policy import StrategyPolicy

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlannedStep:
    """One step of a rollout: the heading changes flown and the target-steps then lost."""

    heading_change_rad: FloatArray
    lost: int


def horizon_score(perf_by_step: Sequence[FloatArray]) -> int:
    """How a rollout went: the target-steps it lost, smaller is better. A target is lost at a
    step's end when no UAV senses it (D_it = 0 for every i: the tracking loss of
    planner/sim/metrics.py)."""
    return sum(int((np.asarray(p).max(axis=0, initial=0.0) <= 0.0).sum()) for p in perf_by_step)


@dataclass
class ClairvoyantPolicy:
    """Fortified parallel rollout of ``bases`` on exact copies of the run (see the module
    docstring)."""

    name: str = "clairvoyant"
    bases: tuple[Policy, ...] = field(default_factory=lambda: (StrategyPolicy(), PassivePolicy()))
    #: Roll the bases out every this many steps (1: every step); in between, fly the plan.
    replan_steps: int = 1
    #: Which base's rollout the action flown at each step came from (for reports and tests).
    chosen: list[int] = field(default_factory=list)
    sees_the_run: bool = True

    def __post_init__(self) -> None:
        if not self.bases:
            raise ValueError("a clairvoyant reference needs at least one base policy")
        if self.replan_steps < 1:
            raise ValueError(f"replan_steps must be >= 1, got {self.replan_steps}")
        self._run: Any = None
        self._plan: list[PlannedStep] = []
        self._plan_base = -1

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        # Each base draws from a copy of the generator the run gives this policy, as it would
        # if it flew the run alone: its rollout from step 0 is then its own run, draw for draw.
        for base in self.bases:
            base.reset(scenario, copy.deepcopy(rng))
        self.chosen = []
        self._run = None
        self._plan = []
        self._plan_base = -1

    def see_run(self, run: Any) -> None:
        """The run as it stands before this step's decision (planner/sim/simulator.py LiveRun)."""
        self._run = run

    @property
    def planned_loss(self) -> int:
        """The target-steps the plan still loses, from this step to the run's end."""
        return sum(p.lost for p in self._plan)

    def decide(self, snapshot: Snapshot) -> FloatArray:
        if self._run is None:
            raise RuntimeError("the clairvoyant reference runs only in the in-process simulator")
        firsts = []
        for base in self.bases:  # every base sees every real step: its memory is the run's
            if getattr(base, "sees_the_run", False):  # a base that sees the run sees this one
                base.see_run(self._run)
            firsts.append(np.asarray(base.decide(snapshot), dtype=float).reshape(-1))
        if not self._plan or snapshot.step % self.replan_steps == 0:
            for i, first in enumerate(firsts):
                if i == self._plan_base:
                    continue  # its rollout from here is the plan itself (the copies are exact)
                rollout = self._rollout(i, first, snapshot)
                if not self._plan or sum(p.lost for p in rollout) < self.planned_loss:
                    self._plan, self._plan_base = rollout, i
        self.chosen.append(self._plan_base)
        return self._plan.pop(0).heading_change_rad

    def _rollout(self, index: int, first: FloatArray, snapshot: Snapshot) -> list[PlannedStep]:
        """Fly a copy of the run to its end: ``first`` now, then base ``index`` (a copy of it,
        with its memory) deciding on the copy's own snapshots; each step's action and loss."""
        run = self._run.clone()
        base = copy.deepcopy(self.bases[index])
        run.apply(snapshot, first)
        steps = [PlannedStep(first, horizon_score([run.perf]))]
        while run.step < run.total_steps:
            snap = run.snapshot()
            if getattr(base, "sees_the_run", False):
                base.see_run(run)
            action = np.asarray(base.decide(snap), dtype=float).reshape(-1)
            run.apply(snap, action)
            steps.append(PlannedStep(action, horizon_score([run.perf])))
        return steps
