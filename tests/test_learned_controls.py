"""The learned policies' controls (nashq-random, iql-random): the same file's state space and
trust region, a uniform-random table in place of the learned one."""

import json

import numpy as np
import pytest
import yaml

from planner.config import scenario_from_mapping
from planner.learn.nashq import QPolicy, random_table_control
from planner.sim.factory import CONTROLS, POLICIES, PolicyOptions, learned_kind, make_policy
from planner.sim.policy import PolicyFileError
from planner.sim.simulator import Simulator


def _learned(sc, kind, trust_deg=30.0):
    q = QPolicy(kind=kind, trust_deg=trust_deg)
    q.ensure_tables(sc)
    q.q[...] = -7.0  # a learned table, recognisably not random
    return q


@pytest.mark.parametrize("kind", ["nashq", "iql"])
def test_the_control_keeps_shape_space_and_region_and_draws_the_table(small_mapping, kind):
    sc = scenario_from_mapping(small_mapping, "small")
    learned = _learned(sc, kind)
    ctl = random_table_control(learned, np.random.default_rng(0), f"{kind}-random")
    assert ctl.kind == kind and ctl.name == f"{kind}-random"
    assert ctl.q.shape == learned.q.shape and ctl.space == learned.space
    assert ctl.trust_deg == 30.0 and ctl.learning is False and ctl.epsilon == 0.0
    assert ((ctl.q >= 0.0) & (ctl.q < 1.0)).all()
    # The draw is the generator's, element for element, and the learned table is untouched.
    np.testing.assert_array_equal(ctl.q, np.random.default_rng(0).random(learned.q.shape))
    assert (learned.q == -7.0).all()
    # Spread over [0, 1): not a constant table in disguise.
    assert 0.45 < ctl.q.mean() < 0.55 and ctl.q.std() > 0.25


@pytest.mark.parametrize("name", sorted(CONTROLS))
def test_the_factory_builds_a_control_from_the_learned_file(small_mapping, name):
    sc = scenario_from_mapping(small_mapping, "small")
    kind = CONTROLS[name]
    assert learned_kind(name) == kind and name in POLICIES
    with pytest.raises(PolicyFileError, match="needs its Q table"):
        make_policy(name, sc)
    learned = _learned(sc, kind, trust_deg=45.0)
    p = make_policy(name, sc, PolicyOptions(use_relay=False, trust_deg=15.0), learned=learned)
    assert p is not learned and p.name == name and p.kind == kind
    assert p.use_relay is False and p.trust_deg == 15.0  # the options reach the control
    # Two controls of one file are the same table (seed 0): runs are reproducible.
    again = make_policy(name, sc, learned=_learned(sc, kind))
    np.testing.assert_array_equal(p.q, again.q)
    assert not (p.q == -7.0).any()


def test_a_control_flies_and_differs_from_the_learned_table(small_mapping):
    small_mapping["time"]["steps"] = 15
    sc = scenario_from_mapping(small_mapping, "small")
    sim = Simulator(sc)
    # An untrained table is the strategy policy (ties go to its action); the random table
    # overrides it within the 180° region, so the flown headings differ.
    untrained = QPolicy(kind="iql", trust_deg=180.0)
    untrained.ensure_tables(sc)
    ctl = make_policy("iql-random", sc, learned=untrained)
    a = sim.run(untrained, 3)
    b = sim.run(ctl, 3)
    assert not np.allclose(a.heading_change_rad, b.heading_change_rad)
    assert b.min_uav_separation_m >= sc.algorithm.d_min_m


def test_open_policy_reads_the_controlled_kinds_file(small_mapping, tmp_path):
    from uavtrack.policy_io import open_policy, save_policy

    sc = scenario_from_mapping(small_mapping, "small")
    learned = _learned(sc, "nashq", trust_deg=20.0)
    path = tmp_path / "p.json"
    save_policy(path, learned.to_json(sc, {"cycles": 0}))
    p = open_policy("nashq-random", sc, PolicyOptions(policy_file=path))
    assert p.name == "nashq-random" and p.trust_deg == 20.0 and p.q.shape == learned.q.shape
    # A file of the other kind is refused as for the learned policy itself.
    iql = _learned(sc, "iql")
    save_policy(path, iql.to_json(sc, {}))
    with pytest.raises(PolicyFileError, match="holds a iql policy, not nashq"):
        open_policy("nashq-random", sc, PolicyOptions(policy_file=path))
    assert json.loads(path.read_text())["kind"] == "iql"


def test_nashq_free_is_the_nashq_table_flown_without_a_trust_region(
    small_mapping, tmp_path, capsys
):
    """The paper's setting as an ablation: the file's own table (not a copy, not random), its
    trust region of 15° replaced by the free choice among the 13 actions."""
    from planner.sim.factory import FREE_CHOICE, FREE_CHOICE_DEG

    sc = scenario_from_mapping(small_mapping, "small")
    assert FREE_CHOICE == {"nashq-free": "nashq"} and FREE_CHOICE_DEG == 180.0
    assert learned_kind("nashq-free") == "nashq" and "nashq-free" in POLICIES
    with pytest.raises(PolicyFileError, match="needs its Q table"):
        make_policy("nashq-free", sc)
    learned = _learned(sc, "nashq", trust_deg=15.0)
    p = make_policy("nashq-free", sc, PolicyOptions(use_relay=False), learned=learned)
    assert p.name == "nashq-free" and p.kind == "nashq" and p.trust_deg == 180.0
    assert (p.q == -7.0).all() and p.use_relay is False
    # A trust region other than the free choice contradicts the name.
    with pytest.raises(ValueError, match="takes no trust_deg"):
        make_policy("nashq-free", sc, PolicyOptions(trust_deg=15.0), learned=_learned(sc, "nashq"))
    # The CLI says so in one line.
    from uavtrack.cli import main
    from uavtrack.policy_io import save_policy

    path = tmp_path / "p.json"
    save_policy(path, learned.to_json(sc, {"cycles": 0}))
    cfg = tmp_path / "small.yaml"
    cfg.write_text(yaml.safe_dump(small_mapping))
    args = ["evaluate", str(cfg), "--policy", "nashq-free", "--policy-file", str(path)]
    assert main([*args, "--trust-deg", "30", "--seeds", "0"]) == 2
    assert "nashq-free flies the free choice (180°); use nashq" in capsys.readouterr().err
