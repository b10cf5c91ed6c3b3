"""The clairvoyant reference (planner/sim/clairvoyant.py): rollouts on exact copies of the run
foresee the run itself, they leave the run untouched, and with the horizon to the run's end its
loss is at most its best base policy's (parallel rollout, Chang, Givan & Chong 2004)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.sim.baselines import PassivePolicy
from planner.sim.clairvoyant import ClairvoyantPolicy, horizon_score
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

    def _rollout(self, index, first, snapshot, horizon):
        score = super()._rollout(index, first, snapshot, horizon)
        self.scores.append((snapshot.step, index, horizon, score))
        return score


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
    """Spin and passive, both keeping the target in view over the horizon (it starts beside
    them): the earlier base, spin, flies, though passive stays closer (more D_it)."""
    small_mapping["uavs"][0]["position_m"] = [45, 50]
    sc = _scenario(small_mapping, 3)
    ref = Recording(horizon_steps=2, bases=(Spin(), PassivePolicy()))
    ref.scores = []
    Simulator(sc).run(ref, seed=1)
    first = [s for k, _, _, s in ref.scores if k == 0]
    assert first == [0, 0]
    assert ref.chosen[0] == 0


def test_one_base_flies_exactly_that_base_and_its_rollouts_foresee_the_run(small_mapping):
    """With strategy as its only base, the reference flies what strategy flies (the rollouts
    neither draw from the run's generator nor change the base's memory), and each rollout's
    score is what the run then did over those steps: the copies are exact."""
    sc = _scenario(small_mapping, 10)
    ref = Recording(horizon_steps=4, bases=(StrategyPolicy(),))
    ref.scores = []
    clair = Simulator(sc).run(ref, seed=2)
    plain = Simulator(sc).run(StrategyPolicy(), seed=2)
    np.testing.assert_array_equal(clair.uav_position_m, plain.uav_position_m)
    np.testing.assert_array_equal(clair.fused_state, plain.fused_state)
    assert ref.chosen == [0] * 10
    for step, index, horizon, score in ref.scores:
        assert index == 0 and horizon == min(4, 10 - step)
        assert score == horizon_score(list(plain.sensing[step : step + horizon]))


@pytest.mark.slow
def test_with_the_horizon_to_the_end_it_loses_no_more_than_its_best_base(small_mapping):
    small_mapping["uavs"][0]["position_m"] = [45, 50]  # the target starts in its disc
    sc = _scenario(small_mapping, 30)
    bases = (Spin(), PassivePolicy())
    loss = {}
    for seed in (0, 1):
        for base in bases:
            loss[(base.name, seed)] = int(tracking_loss(Simulator(sc).run(base, seed).sensing).sum())
        ref = ClairvoyantPolicy(horizon_steps=30, bases=(Spin(), PassivePolicy()))
        record = Simulator(sc).run(ref, seed)
        loss[("clairvoyant", seed)] = int(tracking_loss(record.sensing).sum())
        assert loss[("clairvoyant", seed)] <= min(loss[("spin", seed)], loss[("passive", seed)])
        assert set(ref.chosen) <= {0, 1}
    # Not a vacuous bound: spinning loses targets that passive keeps.
    assert all(loss[("spin", s)] > loss[("passive", s)] for s in (0, 1)), loss


def test_it_refuses_to_run_without_the_run_and_bad_settings(small_mapping):
    with pytest.raises(ValueError, match="^horizon_steps must be >= 1, got 0$"):
        ClairvoyantPolicy(horizon_steps=0)
    assert ClairvoyantPolicy(horizon_steps=1).horizon_steps == 1  # one step ahead is allowed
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


def test_each_base_is_reset_with_the_scenario_and_its_own_generator_and_rollouts_copy_its_state(
    small_mapping,
):
    sc = _scenario(small_mapping, 6)
    a, b = Counting(), Counting()
    ref = ClairvoyantPolicy(horizon_steps=3, bases=(a, b))
    Simulator(sc).run(ref, seed=0)
    for base in (a, b):
        assert base.reset_with[0] is sc and isinstance(base.reset_with[1], np.random.Generator)
        assert base.decisions == list(range(6))  # the real steps only: rollouts fly copies
    assert a.reset_with[1] is not b.reset_with[1]


def test_the_horizon_ends_with_the_run_asked_for_not_the_scenario(small_mapping):
    """A run of 7 steps of a 20-step scenario: the rollouts stop at step 7."""
    sc = _scenario(small_mapping, 20)
    ref = Recording(horizon_steps=4, bases=(PassivePolicy(),))
    ref.scores = []
    Simulator(sc).run(ref, seed=0, steps=7)
    assert [h for _, _, h, _ in ref.scores] == [4, 4, 4, 4, 3, 2, 1]
    longer = Recording(horizon_steps=4, bases=(PassivePolicy(),))
    longer.scores = []
    Simulator(sc).run(longer, seed=0, steps=24)
    assert [h for _, _, h, _ in longer.scores][18:] == [4, 4, 4, 3, 2, 1]  # past the 20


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
    base alone does over the horizon; the reference flies the base with the better score (spin
    loses the target sooner than passive), and a base that sees the run is handed the copies,
    never the run itself."""
    small_mapping["uavs"][0]["position_m"] = [25, 50]  # the target starts just inside its disc
    sc = _scenario(small_mapping, 10)
    horizon = 6
    ref = Recording(horizon_steps=horizon, bases=(Spin(), PassivePolicy(), Peek()))
    ref.scores = []
    Peek.seen = []
    record = Simulator(sc).run(ref, seed=1)
    # The real run for its own first action at each step (at that step); copies, flown on
    # past it, in its rollouts: one fresh copy per step that has a horizon > 1 (steps 0-8).
    real = [step for run, step in Peek.seen if run is ref._run]
    copies = [(run, step) for run, step in Peek.seen if run is not ref._run]
    assert real == list(range(10))
    assert {step for _, step in copies} == set(range(1, 10))
    assert len({id(run) for run, _ in copies}) == 9
    at_start = {i: score for step, i, _, score in ref.scores if step == 0}
    for i, base in enumerate((Spin(), PassivePolicy(), Peek())):
        alone = Simulator(sc).run(base, seed=1, steps=horizon)
        assert at_start[i] == horizon_score(list(alone.sensing)), base.name
    assert at_start[0] > at_start[1]  # spinning is worse from the start
    for step in range(10):
        scores = [s for k, _, _, s in ref.scores if k == step]
        assert ref.chosen[step] == min(range(3), key=lambda i: (scores[i], i))
    assert ref.chosen[0] == 1
    # What was flown is the chosen base's action: at step 0, passive's.
    np.testing.assert_allclose(
        record.heading_change_rad[0],
        Simulator(sc).run(PassivePolicy(), seed=1, steps=1).heading_change_rad[0],
    )


def test_replanning_every_k_steps_rolls_out_there_and_flies_the_chosen_base_in_between(
    small_mapping,
):
    """With replan_steps 3 on a 10-step run, rollouts happen at steps 0, 3, 6 and 9 only; in
    between the base chosen at the last rollout flies, and every base still sees every step."""
    small_mapping["uavs"][0]["position_m"] = [25, 50]  # the target starts just inside its disc
    sc = _scenario(small_mapping, 10)
    a = Counting()
    ref = Recording(horizon_steps=4, bases=(Spin(), PassivePolicy(), a), replan_steps=3)
    ref.scores = []
    record = Simulator(sc).run(ref, seed=1)
    assert sorted({step for step, *_ in ref.scores}) == [0, 3, 6, 9]
    assert len(ref.scores) == 4 * 3
    assert a.decisions == list(range(10))
    for step in range(10):
        at = 3 * (step // 3)
        scores = [s for k, _, _, s in ref.scores if k == at]
        assert ref.chosen[step] == min(range(3), key=lambda i: (scores[i], i))
    # At step 0 spinning loses the target within the horizon and passive keeps it: passive
    # flies steps 0-2, whatever the bases would say at steps 1 and 2.
    assert ref.chosen[:3] == [1, 1, 1]
    passive = Simulator(sc).run(PassivePolicy(), seed=1, steps=3)
    np.testing.assert_array_equal(record.heading_change_rad[:3], passive.heading_change_rad)
