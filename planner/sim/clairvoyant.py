"""A reference, not a controller: the planner told the true future, how the targets will react to
the UAVs included.

At every decision step the simulator hands this policy the run itself (``sees_the_run``:
planner/sim/simulator.py ``LiveRun``). For each of its base policies (as the catalogue builds
it: lookahead, strategy, passive) it clones the run, the world's generator included, and flies
the copy on for ``horizon_steps`` with that policy: the targets move, dodge, run for cover and
draw their speeds (eq. 3-5) exactly as they would if the team flew that policy. It then flies,
for one step, the first action of the policy whose copy lost the fewest target-steps over the
horizon (ties: the earlier policy in the list), and does it all again at the next step.

Ties are not broken by the summed sensing performance D_it of eq. (2): over a 20-step horizon
the policies often all keep every target, and the one closest to them (passive) then won the
tie every time, to lose the targets later that the others would have kept. On development
scenarios and seeds this tie-break cost the reference about a quarter more loss (225 against
176 target-steps on four paper-like and open scenarios, seed 0).

This is parallel rollout (Chang, Givan & Chong 2004, "Parallel rollout for online solution of
partially observable Markov decision processes", Discrete Event Dyn. Syst. 14): with the exact
model and a horizon to the end of the run, its loss is at most the smallest of its base
policies' losses; with a shorter horizon that holds approximately. So its loss bounds from above
what the best team could do, and it must not lose more than the strategy policy: if it does on a
scenario family, either the horizon is too short there or the planner has a bug (issue
"tracking that holds on any map", section 4). It is the limit beside every sweep result, not the
best possible team: no search over joint manoeuvres beyond the base policies is made.

Known failure: on the paper's scenario 2 it loses more than strategy alone (seed 1000: 90
target-steps against 81; with a 60-step horizon, 114). The copies are exact there: each of the 44
rollouts whose base then flew the whole horizon scored exactly what happened. So the fault is the
switching itself. Between bases whose plans assume they keep flying, a short-horizon choice
(passive, in the first steps) leaves the team where no base recovers, and the 20-step guarantee
says nothing about that.

Each base policy sees the real snapshot at every step (so its memory of the run is the run's,
whichever policy's action was flown) and is copied with its state into each rollout. Costs
``len(bases) * horizon_steps`` base decisions per rollout step; only the in-process simulator can
run it. With ``replan_steps`` k > 1 it rolls out at every k-th step only and flies the chosen
base in between (the switching policy of parallel rollout, at a coarser grain: k times cheaper).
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


def horizon_score(perf_by_step: Sequence[FloatArray]) -> int:
    """How a rollout went: the target-steps it lost, smaller is better. A target is lost at a
    step's end when no UAV senses it (D_it = 0 for every i: the tracking loss of
    planner/sim/metrics.py)."""
    return sum(int((np.asarray(p).max(axis=0, initial=0.0) <= 0.0).sum()) for p in perf_by_step)


@dataclass
class ClairvoyantPolicy:
    """Parallel rollout of ``bases`` on exact copies of the run (see the module docstring)."""

    name: str = "clairvoyant"
    horizon_steps: int = 20
    bases: tuple[Policy, ...] = field(default_factory=lambda: (StrategyPolicy(), PassivePolicy()))
    #: Roll out every this many steps; in between, fly the base chosen last (1: every step).
    replan_steps: int = 1
    #: Which base policy's action was flown at each step (for reports and tests).
    chosen: list[int] = field(default_factory=list)
    sees_the_run: bool = True

    def __post_init__(self) -> None:
        if self.horizon_steps < 1:
            raise ValueError(f"horizon_steps must be >= 1, got {self.horizon_steps}")
        if not self.bases:
            raise ValueError("a clairvoyant reference needs at least one base policy")
        if self.replan_steps < 1:
            raise ValueError(f"replan_steps must be >= 1, got {self.replan_steps}")
        self._run: Any = None

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        for base, child in zip(self.bases, rng.spawn(len(self.bases)), strict=True):
            base.reset(scenario, child)
        self.chosen = []
        self._run = None

    def see_run(self, run: Any) -> None:
        """The run as it stands before this step's decision (planner/sim/simulator.py LiveRun)."""
        self._run = run

    def decide(self, snapshot: Snapshot) -> FloatArray:
        if self._run is None:
            raise RuntimeError("the clairvoyant reference runs only in the in-process simulator")
        horizon = max(1, min(self.horizon_steps, self._run.total_steps - snapshot.step))
        firsts = []
        for base in self.bases:
            if getattr(base, "sees_the_run", False):  # a base that sees the run sees this one
                base.see_run(self._run)
            firsts.append(np.asarray(base.decide(snapshot), dtype=float).reshape(-1))
        if self.chosen and snapshot.step % self.replan_steps:
            best = self.chosen[-1]
        else:
            scores = [self._rollout(i, f, snapshot, horizon) for i, f in enumerate(firsts)]
            best = min(range(len(scores)), key=lambda i: (scores[i], i))
        self.chosen.append(best)
        return firsts[best]

    def _rollout(self, index: int, first: FloatArray, snapshot: Snapshot, horizon: int) -> int:
        """Fly a copy of the run ``horizon`` steps: ``first`` now, then base ``index`` (a copy
        of it, with its memory) deciding on the copy's own snapshots."""
        run = self._run.clone()
        base = copy.deepcopy(self.bases[index])
        run.apply(snapshot, first)
        perf = [run.perf.copy()]
        for _ in range(horizon - 1):
            snap = run.snapshot()
            if getattr(base, "sees_the_run", False):
                base.see_run(run)
            run.apply(snap, np.asarray(base.decide(snap), dtype=float).reshape(-1))
            perf.append(run.perf.copy())
        return horizon_score(perf)
