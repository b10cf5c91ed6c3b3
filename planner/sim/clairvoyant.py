"""A reference, not a controller: the planner told the true future, how the targets will react to
the UAVs included.

At every decision step the simulator hands this policy the run itself (``sees_the_run``:
planner/sim/simulator.py ``LiveRun``). At step 0, for each of its base policies (as the catalogue
builds it: lookahead, strategy, passive, and the look-ahead told the plan's future,
:class:`ToldLookahead`) it clones the run, the world's generator included, and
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

The told base is how "the same planner told the true future" enters: at each step it is told
where the current plan's rollout puts the targets from here to the run's end, their reactions
to the plan included, and plans its joint manoeuvres on that one future instead of predicted
samples. Its rollouts are exact like every other, so it takes over only where flying it beats
the plan's rest; and it is rolled out at every replan even when the plan is its own, since
told the newer plan it may do better again (policy iteration on the plan's future). Without it
the reference was no better than the look-ahead where the look-ahead's predictions were the
limit (docs/results-families.md, "The limit").

An earlier version scored the bases over a 20-step horizon only and switched to the best at
each replan. Its loss on the paper's scenario 2 was above strategy's alone (seed 1000: 90
target-steps against 81; with a 60-step horizon, 114), though every rollout was exact: a choice
that was best over the horizon (passive, in the first steps) left the team where no base
recovered. Ties were once broken by the summed sensing performance D_it of eq. (2), and passive,
the closest policy, then won every tie to lose the targets later; ties now keep the plan.

Each base policy decides at every real step (so its memory of the run is the run's, whichever
plan is flown) and is copied with its state into each rollout; the plan's own base is not rolled
out again (its rollout from here would be the plan's rest), unless it is the told base, whose
rollout is told a newer plan. A replan costs up to ``len(bases)`` rollouts to the run's end, so
a run costs about ``len(bases) * steps**2 / (2 * replan_steps)`` base decisions; only the
in-process simulator can run it.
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
from planner.tactics.lookahead import Futures, LookaheadPolicy
from planner.tactics.strategy_policy import StrategyPolicy, TargetPrediction

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlannedStep:
    """One step of a rollout: the heading changes flown, the target-steps then lost, and where
    the targets then were (M, 2), in the run's order of targets (None unless a base is told)."""

    heading_change_rad: FloatArray
    lost: int
    target_position_m: FloatArray | None = None


@dataclass
class ToldLookahead(LookaheadPolicy):
    """The look-ahead told where the targets will be: a base of the clairvoyant reference.

    Told nothing, it is the look-ahead. Told the targets' true positions at the ends of the
    coming steps (:meth:`tell`: the reference's current plan, flown on an exact copy of the
    run, so with the targets' reactions to that plan), it scores its candidates on that one
    future instead of the predicted samples, and aims its candidates at it. Where it then flies
    otherwise than the plan, the targets react otherwise; the reference's rollout of it is
    exact all the same, so its score is the true one.
    """

    name: str = "lookahead-told"
    told_m: FloatArray | None = None
    told_from_step: int = 0
    told_ids: tuple[str, ...] = ()

    def tell(self, positions_m: FloatArray | None, from_step: int, ids: Sequence[str]) -> None:
        """``positions_m`` (T, M, 2): the targets ``ids`` at the ends of steps ``from_step``,
        ``from_step`` + 1, ...; None: told nothing."""
        self.told_m = None if positions_m is None else np.asarray(positions_m, dtype=float)
        self.told_from_step = int(from_step)
        self.told_ids = tuple(ids)

    def _futures(
        self,
        snapshot: Snapshot,
        preds: dict[str, TargetPrediction],
        grid: FloatArray,
        lead_grid: FloatArray,
    ) -> Futures:
        told = self.told_m
        if told is None or not len(told):
            return super()._futures(snapshot, preds, grid, lead_grid)
        order = [self.told_ids.index(t.target_id) for t in snapshot.tracks]
        dt = snapshot.dt_s

        def at(times_s: FloatArray) -> FloatArray:  # (M, len, 2): the end of the step t ends
            ahead = np.rint(np.asarray(times_s) / dt).astype(np.int64) - 1
            rows = np.clip(snapshot.step - self.told_from_step + ahead, 0, len(told) - 1)
            return told[rows][:, order].transpose(1, 0, 2)

        on_grid, on_lead = at(grid), at(lead_grid)
        m = len(order)
        futures = np.repeat(on_grid[:, None], self.samples, axis=1)
        modes = [(on_lead[j][None], np.ones(1)) for j in range(m)]
        return futures, modes, on_grid[:, None], np.zeros((m, self.samples), dtype=np.int64)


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
        self._tells = any(isinstance(b, ToldLookahead) for b in self.bases)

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
        told = (
            np.stack([p.target_position_m for p in self._plan])
            if self._plan and self._tells
            else None
        )
        firsts = []
        for base in self.bases:  # every base sees every real step: its memory is the run's
            if isinstance(base, ToldLookahead):  # told the plan's future, as it now stands
                base.tell(told, snapshot.step, self._run.target_ids)
            if getattr(base, "sees_the_run", False):  # a base that sees the run sees this one
                base.see_run(self._run)
            firsts.append(np.asarray(base.decide(snapshot), dtype=float).reshape(-1))
        if not self._plan or snapshot.step % self.replan_steps == 0:
            for i, first in enumerate(firsts):
                if i == self._plan_base and not isinstance(self.bases[i], ToldLookahead):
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
        steps = [PlannedStep(first, horizon_score([run.perf]), self._targets(run))]
        while run.step < run.total_steps:
            snap = run.snapshot()
            if getattr(base, "sees_the_run", False):
                base.see_run(run)
            action = np.asarray(base.decide(snap), dtype=float).reshape(-1)
            run.apply(snap, action)
            steps.append(PlannedStep(action, horizon_score([run.perf]), self._targets(run)))
        return steps

    def _targets(self, run: Any) -> FloatArray | None:
        """(M, 2) where the run's targets are now, when a base is told them."""
        if not self._tells:
            return None
        return np.asarray(run.world.target_states(), dtype=float)[:, :2].copy()
