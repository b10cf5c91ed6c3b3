"""Training cycles in parallel batches (planner/learn/training.py, uavtrack/train_pool.py):
the merge by hand, a batch equal to the sum of its cycles learned alone, the same file from
one process or two, and the command line's refusals."""

import json

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.learn.training import (
    CycleTask,
    LearnerSpec,
    fly_from,
    merge_tables,
    tables_of,
    train,
    training_seeds,
)
from uavtrack.cli import main
from uavtrack.train_pool import worker_batches


def test_merge_moves_each_entry_by_the_mean_change_of_the_cycles_that_changed_it():
    start = {"q": np.array([1.0, 2.0, -1.0, 0.0, 4.0]), "visits": np.array([1, 0, 4, 0, 2])}
    a = {"q": np.array([1.5, 2.0, -1.0, 1.0, 4.0]), "visits": np.array([2, 0, 4, 1, 2])}
    b = {"q": np.array([1.0, 1.0, 0.5, 3.0, 4.0]), "visits": np.array([1, 3, 5, 2, 2])}
    merged = merge_tables(start, [a, b])
    # changed by a only; by b only; by b only; by both: 0 + (1 + 3) / 2; by neither
    assert merged["q"].tolist() == [1.5, 1.0, 0.5, 2.0, 4.0]
    # visits add up: 1 + 1 + 0; 0 + 0 + 3; 4 + 0 + 1; 0 + 1 + 2; 2
    assert merged["visits"].tolist() == [2, 3, 5, 3, 2] and merged["visits"].dtype.kind == "i"
    assert start["q"].tolist() == [1.0, 2.0, -1.0, 0.0, 4.0]  # the start is not changed
    # Three cycles on one entry: the mean of 1, 2 and 6 (their sum, 9, would overshoot).
    three = merge_tables({"q": np.zeros(1)}, [{"q": np.array([v])} for v in (1.0, 2.0, 6.0)])
    assert three["q"].tolist() == [3.0]
    # One cycle's end is taken as it is (no round trip through differences) and copied.
    one = merge_tables(start, [a])
    assert one["q"].tolist() == a["q"].tolist() and one["q"] is not a["q"]


def _one(small_mapping):
    """The small scenario with UAV 1 starting 18 m from T1: the team senses from the start, so
    every kind has rewards to learn from within a few steps."""
    small_mapping["uavs"][0]["position_m"] = [50, 45]
    return scenario_from_mapping(small_mapping, "small")


def _alone(sc, kind, seed, cycle, start, steps):
    """Cycle ``cycle`` of a training with ``seed`` flown alone from the tables ``start``."""
    spec = LearnerSpec((sc,), kind, 0.6, 0.9)
    learner, sims = spec.learner(), spec.simulators()
    world_seed = training_seeds(seed, cycle + 1)[cycle]
    return fly_from(learner, sims, CycleTask(cycle, world_seed, 0.0, steps), start).tables


@pytest.mark.parametrize("kind", ["nashq", "nashq-joint"])
def test_batches_merge_their_cycles_learned_alone_and_the_next_starts_there(small_mapping, kind):
    """Without exploration (ε0 = 0) the cycles of a batch learn as if each were alone from the
    batch's tables: B = 2 over 3 cycles is cycles 0 and 1 from the zero table, merged, then
    cycle 2 from that merge."""
    sc = _one(small_mapping)
    kw = dict(cycles=3, steps=30, seed=4, sigma=0.6, gamma=0.9, epsilon0=0.0)
    batched = train(sc, kind, parallel_cycles=2, **kw).policy
    learner = LearnerSpec((sc,), kind, 0.6, 0.9).learner()
    zero = tables_of(learner)
    first = [_alone(sc, kind, 4, c, zero, 30) for c in (0, 1)]
    assert all(np.count_nonzero(t["q"]) for t in first)
    both = (first[0]["q"] != 0) & (first[1]["q"] != 0)
    assert both.any()  # entries that both cycles changed: the mean, not the sum
    merged = first[0]["q"] + first[1]["q"]
    merged[both] /= 2.0
    assert np.array_equal(merge_tables(zero, first)["q"], merged)
    last = _alone(sc, kind, 4, 2, merge_tables(zero, first), 30)
    assert np.array_equal(batched.q, last["q"])
    if kind == "nashq-joint":  # the counts add up, and the last cycle counts on from there
        added = first[0]["visits"] + first[1]["visits"]
        assert np.array_equal(merge_tables(zero, first)["visits"], added)
        assert np.array_equal(batched.visits, last["visits"]) and (last["visits"] > added).any()
    # One after the other (B = 1, the default) cycle 1 starts from cycle 0's table.
    assert not np.array_equal(train(sc, kind, **kw).policy.q, batched.q)


def test_the_spec_makes_the_learner_it_names(small_mapping):
    """Every worker builds its learner from the spec: each of its settings reaches the learner
    (a setting dropped would leave the learner's default, which these values are not)."""
    sc = _one(small_mapping)
    joint = LearnerSpec((sc,), "nashq-joint", 0.25, 0.7, commit_steps=3, min_visits=7).learner()
    assert (joint.sigma, joint.gamma, joint.commit_steps, joint.min_visits) == (0.25, 0.7, 3, 7)
    assert joint.learning and joint.q is not None
    q = LearnerSpec((sc,), "nashq", 0.3, 0.8, trust_deg=30.0, general=True).learner()
    assert (q.kind, q.sigma, q.gamma, q.trust_deg) == ("nashq", 0.3, 0.8, 30.0)
    assert q.learning and q.space is not None and q.space.general is True
    iql = LearnerSpec((sc,), "iql", 0.6, 0.9).learner()
    assert iql.kind == "iql" and iql.space.general is False  # not QPolicy's default kind


def test_two_processes_learn_the_same_table_as_one(small_mapping):
    """B = 2 over 3 cycles (a batch of two, then one that starts from their sum): the worker
    processes give exactly the table and curves of the same batches run here."""
    sc = _one(small_mapping)
    kw = dict(cycles=3, steps=6, seed=1, sigma=0.6, gamma=0.9, epsilon0=0.5, parallel_cycles=2)
    here = train(sc, "nashq", **kw)
    with worker_batches(2) as batches:
        there = train(sc, "nashq", run_batch=batches, **kw)
    assert np.array_equal(here.policy.q, there.policy.q) and np.count_nonzero(here.policy.q)
    assert here.average_q == there.average_q and here.mean_reward_phi == there.mean_reward_phi
    assert there.policy.learning is False and there.policy.epsilon == 0.0


def test_parallel_cycles_must_be_positive(small_mapping):
    sc = _one(small_mapping)
    with pytest.raises(ValueError, match="parallel_cycles must be >= 1"):
        train(sc, "nashq", cycles=1, steps=2, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1,
              parallel_cycles=0)  # fmt: skip


def test_train_command_batches_records_them_and_refuses_bad_counts(tmp_path, capsys):
    from pathlib import Path

    cfg = str(Path(__file__).resolve().parents[1] / "configs" / "scenario1.yaml")
    base = ["train", cfg, "--cycles", "2", "--steps", "3"]
    for flag in ("--parallel-cycles", "--jobs"):
        assert main([*base, flag, "0", "--out", str(tmp_path / "x.json")]) == 2
        assert f"{flag} must be >= 1" in capsys.readouterr().err
    assert not (tmp_path / "x.json").exists()
    files = {}
    for jobs in ("1", "2"):
        out = tmp_path / f"b{jobs}.json"
        assert main([*base, "--parallel-cycles", "2", "--jobs", jobs, "--out", str(out)]) == 0
        files[jobs] = out.read_bytes()
    assert files["1"] == files["2"]  # the worker processes write the same bytes
    assert json.loads(files["2"])["training"]["parallel_cycles"] == 2
    plain = tmp_path / "p.json"
    assert main([*base, "--out", str(plain)]) == 0
    # One after the other: no such key, the file as it was before the option existed.
    assert "parallel_cycles" not in json.loads(plain.read_text())["training"]
    assert json.loads(files["2"])["q_value"] != json.loads(plain.read_text())["q_value"]


def test_bench_parallel_record_projects_only_a_part_of_the_run(small_mapping, monkeypatch):
    """The parallel training record: steps per second from its own total; the projection to
    the configured cycles x steps only when the run was shorter (the full run is timed);
    ``uavtrack bench --full-training`` asks for the full one."""
    import uavtrack.bench as bench

    small_mapping["algorithm"]["learning_cycles"] = 2
    small_mapping["algorithm"]["learning_steps"] = 3
    sc = _one(small_mapping)
    part = bench._training_record(sc, 1, 3, "train_scenario2_parallel", 2)
    assert part["name"] == "train_scenario2_parallel" and part["params"]["cycles"] == 1
    # steps_per_s is rounded to 0.1 and computed from the unrounded total (total_s is to 1 ms)
    rounding = 0.05 + 3 * 0.0005 / (part["total_s"] - 0.0005) ** 2
    assert part["steps_per_s"] == pytest.approx(3 / part["total_s"], abs=rounding)
    # the projection is rounded to 0.1 s, total_s to 1 ms (doubled here)
    assert part["projected_full_training_s"] == pytest.approx(2 * part["total_s"], abs=0.052)
    assert part["projected_full_training_s"] != pytest.approx(part["total_s"], abs=0.052)
    full = bench._training_record(sc, 2, 3, "train_scenario2_full", 2)
    assert full["name"] == "train_scenario2_full" and "projected_full_training_s" not in full
    assert full["params"] == {"cycles": 2, "steps": 3, "parallel_cycles": 2, "jobs": 2}
    asked = []
    monkeypatch.setattr(bench, "run_bench", lambda *a, **k: asked.append(k) or [])
    assert main(["bench", "--quick", "--full-training"]) == 0
    assert main(["bench", "--quick"]) == 0
    assert asked == [
        {"quick": True, "full_training": True},
        {"quick": True, "full_training": False},
    ]
