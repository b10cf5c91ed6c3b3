"""The clairvoyant reference (planner/sim/clairvoyant.py): rollouts on exact copies of the run
foresee the run itself, they leave the run untouched, and, fortified, it loses at most what its
best base policy loses alone, switching only where a rollout strictly beats the plan's rest."""

from __future__ import annotations

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.baselines import PassivePolicy
from planner.sim.clairvoyant import ClairvoyantPolicy, ToldLookahead, horizon_score
from planner.sim.metrics import tracking_loss
from planner.sim.simulator import Simulator
from planner.tactics.strategy_policy import StrategyPolicy


class Spin:
    """Circle at the full turn limit: a poor base policy."""

    name = "spin"

    def reset(self, scenario, rng):
        del scenario, rng

    def decide(self, snap):
        return np.array([u.turn_limit_rad for u in snap.uavs])


class Recording(ClairvoyantPolicy):
    """Keeps every rollout's score, to compare with what then happened."""

    def _rollout(self, index, first, snapshot):
        steps = super()._rollout(index, first, snapshot)
        self.scores.append((snapshot.step, index, len(steps), sum(p.lost for p in steps)))
        return steps


def _scenario(small_mapping, steps):
    small_mapping["time"]["steps"] = steps
    return scenario_from_mapping(small_mapping, "small.yaml")


def test_horizon_score_counts_lost_target_steps():
    perf = [np.array([[0.5, 0.0], [0.0, 0.0]]),  # T2 lost
            np.array([[0.0, 0.0], [0.0, 0.0]]),  # both lost
            np.array([[0.2, 0.1], [0.3, 0.0]])]  # fmt: skip
    assert horizon_score(perf) == 3
    assert horizon_score([np.zeros((2, 0))]) == 0  # no targets: nothing to lose
    assert horizon_score([np.zeros((0, 2))]) == 2  # no UAVs: every target lost
    assert horizon_score([np.array([[1e-300]])]) == 0  # any sensing at all keeps the target


def test_equal_losses_go_to_the_earlier_base_however_close_the_later_flies(small_mapping):
    """Spin and passive, both keeping the target in view to the run's end (it starts beside
    them): the earlier base, spin, flies, though passive stays closer (more D_it)."""
    small_mapping["uavs"][0]["position_m"] = [45, 50]
    sc = _scenario(small_mapping, 3)
    ref = Recording(bases=(Spin(), PassivePolicy()))
    ref.scores = []
    Simulator(sc).run(ref, seed=1)
    first = [s for k, _, _, s in ref.scores if k == 0]
    assert first == [0, 0]
    assert ref.chosen[0] == 0


def test_one_base_flies_exactly_that_base_and_its_rollouts_foresee_the_run(small_mapping):
    """With strategy as its only base, the reference flies what strategy flies (the rollouts
    neither draw from the run's generator nor change the base's memory); its one rollout, at
    step 0, foretold the run step by step (the copies are exact), and the plan's own base is
    never rolled out again."""
    sc = _scenario(small_mapping, 10)
    foretold = []

    class Foretelling(ClairvoyantPolicy):
        def _rollout(self, index, first, snapshot):
            steps = super()._rollout(index, first, snapshot)
            foretold.append((snapshot.step, [p.lost for p in steps]))
            return steps

    ref = Foretelling(bases=(StrategyPolicy(),), replan_steps=3)
    clair = Simulator(sc).run(ref, seed=2)
    plain = Simulator(sc).run(StrategyPolicy(), seed=2)
    np.testing.assert_array_equal(clair.uav_position_m, plain.uav_position_m)
    np.testing.assert_array_equal(clair.fused_state, plain.fused_state)
    assert ref.chosen == [0] * 10
    assert foretold == [(0, [horizon_score([p]) for p in plain.sensing])]
    assert sum(foretold[0][1]) > 0  # the run does lose steps: the foretelling is not all zeros


@pytest.mark.slow
def test_it_loses_no_more_than_its_best_base_and_never_replanned_exactly_as_much(small_mapping):
    small_mapping["uavs"][0]["position_m"] = [45, 50]  # the target starts in its disc
    sc = _scenario(small_mapping, 30)
    bases = (Spin(), PassivePolicy())
    loss = {}
    for seed in (0, 1):
        for base in bases:
            loss[(base.name, seed)] = int(tracking_loss(Simulator(sc).run(base, seed).sensing).sum())
        best = min(loss[("spin", seed)], loss[("passive", seed)])
        ref = ClairvoyantPolicy(bases=(Spin(), PassivePolicy()), replan_steps=5)
        record = Simulator(sc).run(ref, seed)
        loss[("clairvoyant", seed)] = int(tracking_loss(record.sensing).sum())
        assert loss[("clairvoyant", seed)] <= best
        assert set(ref.chosen) <= {0, 1}
        # Never replanned, it is its best base's run exactly.
        once = ClairvoyantPolicy(bases=(Spin(), PassivePolicy()), replan_steps=1000)
        assert int(tracking_loss(Simulator(sc).run(once, seed).sensing).sum()) == best
    # Not a vacuous bound: spinning loses targets that passive keeps.
    assert all(loss[("spin", s)] > loss[("passive", s)] for s in (0, 1)), loss


def test_it_refuses_to_run_without_the_run_and_bad_settings(small_mapping):
    with pytest.raises(ValueError, match="^a clairvoyant reference needs at least one base policy$"):
        ClairvoyantPolicy(bases=())
    with pytest.raises(ValueError, match="^replan_steps must be >= 1, got 0$"):
        ClairvoyantPolicy(replan_steps=0)
    assert ClairvoyantPolicy(replan_steps=1).replan_steps == 1
    ref = ClairvoyantPolicy(bases=(PassivePolicy(),))
    for _ in range(2):  # before any reset, and after one
        with pytest.raises(RuntimeError,
                           match="^the clairvoyant reference runs only in the in-process simulator$"):
            ref.decide(None)
        ref.reset(_scenario(small_mapping, 5), np.random.default_rng(0))


class Counting:
    """Flies straight on and counts its decisions and resets (its state, which rollouts must
    copy, not share)."""

    name = "counting"

    def reset(self, scenario, rng):
        self.reset_with = (scenario, rng)
        self.decisions = []

    def decide(self, snap):
        self.decisions.append(snap.step)
        return np.zeros(len(snap.uavs))


def test_each_base_is_reset_with_a_copy_of_the_runs_generator_and_rollouts_copy_its_state(
    small_mapping,
):
    """Each base gets its own copy of the generator a policy flying the run alone would get
    (so its rollout from step 0 is that run, draw for draw); the copies are not shared."""
    sc = _scenario(small_mapping, 6)
    a, b = Counting(), Counting()
    ref = ClairvoyantPolicy(bases=(a, b), replan_steps=2)
    Simulator(sc).run(ref, seed=3)
    alone = Counting()
    Simulator(sc).run(alone, seed=3)
    expected = alone.reset_with[1].random(4)
    for base in (a, b):
        assert base.reset_with[0] is sc and isinstance(base.reset_with[1], np.random.Generator)
        assert base.decisions == list(range(6))  # the real steps only: rollouts fly copies
    assert a.reset_with[1] is not b.reset_with[1]
    np.testing.assert_array_equal(a.reset_with[1].random(4), expected)
    np.testing.assert_array_equal(b.reset_with[1].random(4), expected)  # a's draws left b's alone


class Drawing:
    """Turns by a random amount each step (a base whose run depends on its generator)."""

    name = "drawing"

    def reset(self, scenario, rng):
        del scenario
        self.rng = rng

    def decide(self, snap):
        return self.rng.uniform(-0.5, 0.5, len(snap.uavs))


def test_a_base_that_draws_random_numbers_is_flown_exactly_as_alone(small_mapping):
    """Never replanned, a reference with one random base flies that base's own run, draw for
    draw: the run's generator copy, not a child of it."""
    sc = _scenario(small_mapping, 8)
    ref = ClairvoyantPolicy(bases=(Drawing(),), replan_steps=100)
    clair = Simulator(sc).run(ref, seed=5)
    alone = Simulator(sc).run(Drawing(), seed=5)
    np.testing.assert_array_equal(clair.heading_change_rad, alone.heading_change_rad)
    assert np.abs(alone.heading_change_rad).max() > 0.05  # it does turn at random


def test_rollouts_end_with_the_run_asked_for_not_the_scenario(small_mapping):
    """A run of 7 steps of a 20-step scenario: the rollouts stop at step 7; one of 24 goes past
    the scenario's 20."""
    sc = _scenario(small_mapping, 20)
    ref = Recording(bases=(Spin(), PassivePolicy()), replan_steps=3)
    ref.scores = []
    Simulator(sc).run(ref, seed=0, steps=7)
    assert {(k, n) for k, _, n, _ in ref.scores} == {(0, 7), (3, 4), (6, 1)}
    longer = Recording(bases=(Spin(), PassivePolicy()), replan_steps=3)
    longer.scores = []
    Simulator(sc).run(longer, seed=0, steps=24)
    assert {(k, n) for k, _, n, _ in longer.scores if k >= 18} == {(18, 6), (21, 3)}


class Peek:
    """Flies straight on, and notes every run it is handed (shared by its copies)."""

    name = "peek"
    sees_the_run = True
    seen: list = []

    def reset(self, scenario, rng):
        del scenario, rng

    def see_run(self, run):
        Peek.seen.append((run, run.step))

    def decide(self, snap):
        return np.zeros(len(snap.uavs))


def test_two_bases_each_rollout_is_that_base_flown_from_here_and_the_better_one_flies(
    small_mapping,
):
    """At step 0 the run is at its start, so each base's rollout must score what a run of that
    base alone loses; the reference flies the base with the lower score (spin loses the target
    sooner than passive), and a base that sees the run is handed the copies, never the run
    itself."""
    small_mapping["uavs"][0]["position_m"] = [25, 50]  # the target starts just inside its disc
    sc = _scenario(small_mapping, 10)
    ref = Recording(bases=(Spin(), PassivePolicy(), Peek()))
    ref.scores = []
    Peek.seen = []
    record = Simulator(sc).run(ref, seed=1)
    # The real run for its own first action at each step (at that step); copies, flown on
    # past it, in its rollouts: one fresh copy per rollout of Peek that has more than one step.
    real = [step for run, step in Peek.seen if run is ref._run]
    copies = [(run, step) for run, step in Peek.seen if run is not ref._run]
    assert real == list(range(10))
    peek_rollouts = [(k, n) for k, i, n, _ in ref.scores if i == 2]
    assert len({id(run) for run, _ in copies}) == sum(1 for _, n in peek_rollouts if n > 1)
    assert {step for _, step in copies} <= set(range(1, 10)) and copies
    at_start = {i: score for step, i, _, score in ref.scores if step == 0}
    for i, base in enumerate((Spin(), PassivePolicy(), Peek())):
        alone = Simulator(sc).run(base, seed=1)
        assert at_start[i] == int(tracking_loss(alone.sensing).sum()), base.name
    assert at_start[0] > at_start[1]  # spinning is worse from the start
    assert ref.chosen[0] == 1
    # At every step the plan's base is not rolled out again; the others are.
    for step in range(1, 10):
        assert {i for k, i, _, _ in ref.scores if k == step} == {0, 1, 2} - {ref.chosen[step - 1]}
    # What was flown is the chosen base's action: at step 0, passive's.
    np.testing.assert_allclose(
        record.heading_change_rad[0],
        Simulator(sc).run(PassivePolicy(), seed=1, steps=1).heading_change_rad[0],
    )


class Line:
    """A stand-in run on a line of steps: one target, seen at a step's end exactly when the
    action flown was positive. Cloned, applied, snapshot as LiveRun is."""

    def __init__(self, total_steps):
        self.step, self.total_steps, self.perf = 0, total_steps, np.zeros((1, 1))

    def clone(self):
        return copy.deepcopy(self)

    def snapshot(self):
        return SimpleNamespace(step=self.step)

    def apply(self, snap, dpsi):
        assert snap.step == self.step
        self.perf = np.array([[1.0 if dpsi[0] > 0 else 0.0]])
        self.step += 1


class Scripted:
    """Keeps the target (+1) on the steps in ``keeps``, loses it (-1) on the others."""

    def __init__(self, name, keeps):
        self.name, self.keeps = name, set(keeps)

    def reset(self, scenario, rng):
        del scenario, rng

    def decide(self, snap):
        return np.array([1.0 if snap.step in self.keeps else -1.0])


def _fly(ref, run):
    lost = 0
    while run.step < run.total_steps:
        ref.see_run(run)
        run.apply(run.snapshot(), ref.decide(run.snapshot()))
        lost += int(run.perf[0, 0] <= 0)
    return lost


def test_fortified_it_switches_only_to_a_strictly_better_rest_and_the_plan_comes_true():
    """Ten steps, replanning every 4. A keeps the target on steps 0-4 (loses 5), B on 3-7
    (loses 5: 0-2 and 8-9). Step 0: a tie, so A (the earlier). Step 4: A's rest loses 5-9 (5),
    B from here loses 8-9 (2): B. Step 8: A from here loses 8-9, as B's rest does: a tie keeps
    B. The run loses 5 and 6 nothing, so 2 target-steps in all, the plan's at step 4."""
    ref = ClairvoyantPolicy(bases=(Scripted("A", range(5)), Scripted("B", range(3, 8))),
                            replan_steps=4)  # fmt: skip
    ref.reset(None, np.random.default_rng(0))
    run = Line(10)
    plans = []
    while run.step < run.total_steps:
        ref.see_run(run)
        action = ref.decide(run.snapshot())
        plans.append(ref.planned_loss)
        run.apply(run.snapshot(), action)
    assert ref.chosen == [0] * 4 + [1] * 6
    # After step k's action the plan still loses, from step k+1 on: at step 3 A's 5-9; from 4, B's.
    assert plans == [5, 5, 5, 5, 2, 2, 2, 2, 1, 0]
    ref.reset(None, np.random.default_rng(0))
    assert _fly(ref, Line(10)) == 2 and ref.chosen[4] == 1


def test_without_replanning_it_is_the_best_base_and_with_a_worse_base_only_it_stays():
    once = ClairvoyantPolicy(bases=(Scripted("A", range(5)), Scripted("B", range(3, 8))),
                             replan_steps=100)  # fmt: skip
    once.reset(None, np.random.default_rng(0))
    assert _fly(once, Line(10)) == 5 and once.chosen == [0] * 10
    # B alone beats A (it keeps 0-8): chosen at step 0 and never left for A, whose rest ties or
    # loses at every replan.
    ref = ClairvoyantPolicy(bases=(Scripted("A", range(5)), Scripted("B", range(9))),
                            replan_steps=1)  # fmt: skip
    ref.reset(None, np.random.default_rng(0))
    assert _fly(ref, Line(10)) == 1 and ref.chosen == [1] * 10


def test_replanning_every_k_steps_rolls_out_there_only_and_flies_the_plan_in_between(
    small_mapping,
):
    """With replan_steps 3 on a 10-step run, rollouts happen at steps 0, 3, 6 and 9 only (at 0
    every base, later all but the plan's), and every base still sees every real step."""
    small_mapping["uavs"][0]["position_m"] = [25, 50]  # the target starts just inside its disc
    sc = _scenario(small_mapping, 10)
    a = Counting()
    ref = Recording(bases=(Spin(), PassivePolicy(), a), replan_steps=3)
    ref.scores = []
    record = Simulator(sc).run(ref, seed=1)
    assert sorted({step for step, *_ in ref.scores}) == [0, 3, 6, 9]
    assert len(ref.scores) == 3 + 3 * 2
    assert a.decisions == list(range(10))
    assert ref.chosen[:3] == [1, 1, 1]  # spinning loses the target, passive keeps it longer
    passive = Simulator(sc).run(PassivePolicy(), seed=1, steps=3)
    np.testing.assert_array_equal(record.heading_change_rad[:3], passive.heading_change_rad)


def test_the_told_lookahead_reads_each_targets_told_place_at_the_end_of_each_coming_step():
    """Told from step 3 on, asked at step 4 with 1 s steps: the grid 1, 2, 3 s ahead is the
    ends of steps 4, 5, 6 (rows 1, 2, 3), 10 s ahead is past the last row (the last is held);
    the targets are matched by id, whatever the order of the tracks."""
    told = np.array([[[t, 0.0], [0.0, 10.0 * t]] for t in range(5)])  # rows: T2, T1
    look = ToldLookahead(samples=3)
    look.tell(told, 3, ("T2", "T1"))
    snap = SimpleNamespace(step=4, dt_s=1.0, tracks=(SimpleNamespace(target_id="T1"),
                                                     SimpleNamespace(target_id="T2")))  # fmt: skip
    futures, modes, means, branch = look._futures(snap, {}, np.array([1.0, 2, 3]),
                                                  np.array([1.0, 2, 3, 10]))  # fmt: skip
    assert futures.shape == (2, 3, 3, 2)  # targets, samples, steps, xy
    for s in range(3):  # every sample is the one told future
        assert futures[0, s].tolist() == [[0, 10], [0, 20], [0, 30]]
        assert futures[1, s].tolist() == [[1, 0], [2, 0], [3, 0]]
    assert modes[0][0].tolist() == [[[0, 10], [0, 20], [0, 30], [0, 40]]]
    assert modes[1][0].tolist() == [[[1, 0], [2, 0], [3, 0], [4, 0]]]
    assert [m[1].tolist() for m in modes] == [[1.0], [1.0]]
    assert means[:, 0].tolist() == futures[:, 0].tolist() and not branch.any()
    look.tell(told, 4, ("T2", "T1"))  # told from this very step: row 0 is its end
    assert look._futures(snap, {}, np.array([1.0]), np.array([1.0]))[0][1, 0].tolist() == [[0, 0]]
    # now itself (0 s ahead) is before the first told end: held at row 0, not the last row
    assert look._futures(snap, {}, np.array([0.0]), np.array([0.0]))[0][1, 0].tolist() == [[0, 0]]
    # 2 s steps: 2, 4 and 6 s ahead are the ends of this step and the next two (rows 0, 1, 2)
    slow = SimpleNamespace(step=4, dt_s=2.0, tracks=snap.tracks)
    ahead = look._futures(slow, {}, np.array([2.0, 4, 6]), np.array([2.0]))[0]
    assert ahead[1, 0].tolist() == [[0, 0], [1, 0], [2, 0]]


def test_the_told_lookahead_told_nothing_flies_as_the_lookahead(small_mapping):
    from planner.tactics.lookahead import LookaheadPolicy

    sc = _scenario(small_mapping, 8)
    told = Simulator(sc).run(ToldLookahead(), seed=3)
    plain = Simulator(sc).run(LookaheadPolicy(), seed=3)
    np.testing.assert_array_equal(told.uav_position_m, plain.uav_position_m)


def test_the_reference_tells_its_told_base_the_plans_targets_and_rolls_it_out_again(
    small_mapping,
):
    """The told look-ahead first, then passive, replanning every 4 steps: at step 0 nothing is
    told (no plan yet), its rollout ties passive's and, the earlier base, is the plan. From
    then on, at each real step, it is told where the plan puts the targets from that step on,
    and those are the run's own targets wherever the plan was not just changed (the copies are
    exact). At step 4 it is rolled out again though the plan is its own, told the plan."""
    small_mapping["uavs"][0]["position_m"] = [25, 50]
    sc = _scenario(small_mapping, 8)
    seen = {}

    class Watching(ToldLookahead):
        def decide(self, snapshot):
            if self.told_from_step == snapshot.step:  # a real step, not a rollout's copy
                seen[snapshot.step] = None if self.told_m is None else self.told_m.copy()
            return super().decide(snapshot)

    class Recording(ClairvoyantPolicy):
        def decide(self, snapshot):
            plan = [p.target_position_m for p in self._plan]
            self.planned[snapshot.step] = np.stack(plan) if plan else None
            return super().decide(snapshot)

        def _rollout(self, index, first, snapshot):
            self.rolled.append((snapshot.step, index))
            return super()._rollout(index, first, snapshot)

    ref = Recording(bases=(Watching(), PassivePolicy()), replan_steps=4)
    ref.planned, ref.rolled = {}, []
    record = Simulator(sc).run(ref, seed=1)
    assert sorted(seen) == list(range(8)) and seen[0] is None and ref.planned[0] is None
    ends = sc.time.substeps * np.arange(1, 9)
    for k in range(1, 8):
        np.testing.assert_array_equal(seen[k], ref.planned[k])
        assert seen[k].shape == (8 - k, 1, 2)
        if k % 4:  # no replan: the plan's next row is where the target is at this step's end
            np.testing.assert_array_equal(seen[k][0], record.target_position_m[ends[k]])
    assert ref.chosen == [0] * 8  # the told base's plan throughout
    assert [i for k, i in ref.rolled if k == 0] == [0, 1]
    assert [i for k, i in ref.rolled if k == 4] == [0, 1]  # its own plan's base rolled again
