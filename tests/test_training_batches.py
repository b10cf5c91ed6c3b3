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
    fly_cycle,
    merge_tables,
    train,
    training_seeds,
)
from planner.sim.simulator import Simulator
from uavtrack.cli import main
from uavtrack.train_pool import worker_batches


def test_merge_adds_each_cycles_change_to_the_start():
    start = {"q": np.array([1.0, 2.0, -1.0]), "visits": np.array([1, 0, 4])}
    a = {"q": np.array([1.5, 2.0, -1.0]), "visits": np.array([2, 0, 4])}
    b = {"q": np.array([1.0, 1.0, 0.5]), "visits": np.array([1, 3, 5])}
    merged = merge_tables(start, [a, b])
    # 1 + 0.5 + 0; 2 + 0 - 1; -1 + 0 + 1.5 / visits 1 + 1 + 0; 0 + 0 + 3; 4 + 0 + 1
    assert merged["q"].tolist() == [1.5, 1.0, 0.5]
    assert merged["visits"].tolist() == [2, 3, 5] and merged["visits"].dtype.kind == "i"
    assert start["q"].tolist() == [1.0, 2.0, -1.0]  # the start is not changed
    # One cycle's end is taken as it is (no round trip through differences) and copied.
    one = merge_tables(start, [a])
    assert one["q"].tolist() == a["q"].tolist() and one["q"] is not a["q"]


def _one(small_mapping):
    """The small scenario with UAV 1 starting 18 m from T1: the team senses from the start, so
    every kind has rewards to learn from within a few steps."""
    small_mapping["uavs"][0]["position_m"] = [50, 45]
    return scenario_from_mapping(small_mapping, "small")


@pytest.mark.parametrize("kind", ["nashq", "nashq-joint"])
def test_a_batch_is_the_sum_of_its_cycles_learned_alone(small_mapping, kind):
    """Without exploration (ε0 = 0) cycle c of a batch of two learns from the zero table as if
    it were alone: B = 2 over 2 cycles gives Q_0 + Q_1 (and the visit counts add up)."""
    sc = _one(small_mapping)
    kw = dict(cycles=2, steps=30, seed=4, sigma=0.6, gamma=0.9, epsilon0=0.0)
    batched = train(sc, kind, parallel_cycles=2, **kw).policy
    alone = []
    for c, world_seed in enumerate(training_seeds(4, 2)):
        learner = LearnerSpec((sc,), kind, 0.6, 0.9).learner()
        learner.ensure_tables(sc)
        alone.append(fly_cycle(learner, [Simulator(sc)], CycleTask(c, world_seed, 0.0, 30)))
    assert np.count_nonzero(alone[0].tables["q"]) and np.count_nonzero(alone[1].tables["q"])
    assert np.array_equal(batched.q, alone[0].tables["q"] + alone[1].tables["q"])
    if kind == "nashq-joint":
        assert np.array_equal(batched.visits, alone[0].tables["visits"] + alone[1].tables["visits"])
    # One after the other (B = 1) the second cycle starts from the first's table: not the sum.
    sequential = train(sc, kind, parallel_cycles=1, **kw).policy
    assert np.array_equal(sequential.q, train(sc, kind, **kw).policy.q)  # B = 1 is the default
    assert not np.array_equal(sequential.q, batched.q)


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
    out = tmp_path / "b.json"
    assert main([*base, "--parallel-cycles", "2", "--jobs", "1", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["training"]["parallel_cycles"] == 2
    plain = tmp_path / "p.json"
    assert main([*base, "--out", str(plain)]) == 0
    assert json.loads(plain.read_text())["training"]["parallel_cycles"] == 1
    assert data["q_value"] != json.loads(plain.read_text())["q_value"]


def test_bench_parallel_record_projects_only_a_part_of_the_run(small_mapping, monkeypatch):
    """The parallel training record: steps per second from its own total; the projection to
    the configured cycles x steps only when the run was shorter (the full run is timed);
    ``uavtrack bench --full-training`` asks for the full one."""
    import uavtrack.bench as bench

    small_mapping["algorithm"]["learning_cycles"] = 2
    small_mapping["algorithm"]["learning_steps"] = 3
    sc = _one(small_mapping)
    part = bench._parallel_training_record(sc, 1, 3)
    assert part["name"] == "train_scenario2_parallel" and part["params"]["cycles"] == 1
    assert part["steps_per_s"] == pytest.approx(3 / part["total_s"], abs=0.051)  # to 0.1
    assert part["projected_full_training_s"] == pytest.approx(2 * part["total_s"], rel=0.01)
    full = bench._parallel_training_record(sc, 2, 3, "train_scenario2_full")
    assert full["name"] == "train_scenario2_full" and "projected_full_training_s" not in full
    assert full["params"] == {"cycles": 2, "steps": 3, "parallel_cycles": 2, "jobs": 2}
    asked = []
    monkeypatch.setattr(bench, "run_bench", lambda *a, **k: asked.append(k) or [])
    assert main(["bench", "--quick", "--full-training"]) == 0
    assert main(["bench", "--quick"]) == 0
    assert asked == [{"quick": True, "full_training": True}, {"quick": True, "full_training": False}]
