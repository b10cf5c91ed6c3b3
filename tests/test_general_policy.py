"""A Q policy for any map: the state space in sensing radii and steps, training on several
scenarios in turn, policy files that fly every scenario, and where a learned policy's file is
looked for."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest

from planner.config import scenario_from_mapping
from planner.learn.nashq import (
    ANY_MAP,
    GENERAL_SECTIONS,
    PolicyFileError,
    QPolicy,
    StateSpace,
    scenario_hash,
)
from planner.learn.training import train
from planner.sim.simulator import Simulator
from uavtrack.cli import main
from uavtrack.policy_io import (
    POLICY_DIR,
    general_policy_path,
    open_policy,
    policy_path,
    shipped_policy_path,
)

HERE = np.array([10.0, 20.0])


def test_general_state_in_units_of_the_sensing_radius_by_hand():
    space = StateSpace.for_any_map()
    assert space.general and space.sections == GENERAL_SECTIONS == 6 and space.d_bar_m == 1.0
    assert space.size == 6 * 8 * 2 and space.partner_size == 12
    # r = 50 m: P̃ 120 m straight ahead is in section ceil(120 / 50) - 1 = 2, sector 0.
    assert space.own(HERE, 0.0, HERE + [120.0, 0.0], False, 50.0) == (2 * 8 + 0) * 2
    # Exactly one radius ahead: still section 0 (the sections are (0, r], (r, 2r], ...).
    assert space.own(HERE, 0.0, HERE + [50.0, 0.0], False, 50.0) == 0
    assert space.own(HERE, 0.0, HERE + [50.01, 0.0], False, 50.0) == (1 * 8) * 2
    # 1000 m behind (+180°): the last section, 5 (beyond 5 r), sector 4, near.
    assert space.own(HERE, 0.0, HERE + [-1000.0, 0.0], True, 50.0) == (5 * 8 + 4) * 2 + 1
    # The same 120 m with r = 65 m: section 1. With r = 130 m: section 0.
    assert space.own(HERE, 0.0, HERE + [120.0, 0.0], False, 65.0) == (1 * 8) * 2
    assert space.own(HERE, 0.0, HERE + [120.0, 0.0], False, 130.0) == 0


@pytest.mark.parametrize(
    ("dist", "band"), [(16.0, 0), (16.6, 0), (16.7, 1), (50.0, 1), (50.5, 2), (400.0, 2)]
)
def test_general_partner_bands_are_a_third_of_r_and_r(dist, band):
    space = StateSpace.for_any_map()
    # Ahead: quadrant 0; to the right (-90°): quadrant 3.
    assert space.partner(HERE, 0.0, HERE + [dist, 0.0], 50.0) == band * 4
    assert space.partner(HERE, 0.0, HERE + [0.0, -dist], 50.0) == band * 4 + 3


def test_general_near_margin_is_six_steps_and_the_map_space_keeps_10_m():
    assert StateSpace.for_any_map().near_margin_m(1.5) == pytest.approx(9.0)
    assert StateSpace.for_any_map().near_margin_m(4.0) == pytest.approx(24.0)
    assert StateSpace(5, 100.0).near_margin_m(4.0) == 10.0
    # The map's space ignores the radius: 120 m is section 1 of d̄ = 100 m for any r.
    assert StateSpace(5, 100.0).own(HERE, 0.0, HERE + [120.0, 0.0], False, 7.0) == 16
    assert StateSpace(5, 100.0).partner(HERE, 0.0, HERE + [30.0, 0.0], 1000.0) == 4


@pytest.mark.parametrize("scale", [0.5, 3.0])
def test_a_general_state_is_the_same_on_a_map_scaled_with_its_radius(scale):
    """Scale every distance and the sensing radius by k: the general state does not move;
    the map's state (fixed d̄ and bands in metres) does."""
    rng = np.random.default_rng(4)
    space = StateSpace.for_any_map()
    moved = 0
    for _ in range(200):
        pos, aim, other = rng.uniform(-300, 300, size=(3, 2))
        heading, r = rng.uniform(-math.pi, math.pi), rng.uniform(20, 80)
        a = (space.own(pos, heading, aim, False, r), space.partner(pos, heading, other, r))
        b = (
            space.own(pos * scale, heading, aim * scale, False, r * scale),
            space.partner(pos * scale, heading, other * scale, r * scale),
        )
        assert a == b
        m = StateSpace(8, 100.0)
        moved += (m.own(pos, heading, aim, False), m.partner(pos, heading, other)) != (
            m.own(pos * scale, heading, aim * scale, False),
            m.partner(pos * scale, heading, other * scale),
        )
    assert moved > 50


def _other_map(small_mapping):
    """The small scenario on another map: wider, other obstacle, other radii, three UAVs."""
    m = copy.deepcopy(small_mapping)
    m["name"] = "elsewhere"
    m["arena"] = {"width_m": 420, "height_m": 260}
    m["obstacles"] = [{"id": "disc", "shape": "ellipse", "center_m": [250, 140], "semi_axes_m": [30, 30]}]
    third = dict(m["uavs"][0], id=3, position_m=[60, 230], sensing_radius_m=55)
    m["uavs"] = [dict(u, sensing_radius_m=55) for u in m["uavs"]] + [third]
    return m


def test_training_on_several_scenarios_visits_them_in_turn(small_mapping, monkeypatch):
    a = scenario_from_mapping(small_mapping, "a.yaml")
    b = scenario_from_mapping(_other_map(small_mapping), "b.yaml")
    flown = []
    real = Simulator.run

    def spy(self, policy, seed, steps=None):
        flown.append((self.scenario.name, seed))
        return real(self, policy, seed, steps)

    monkeypatch.setattr(Simulator, "run", spy)
    result = train([a, b], "nashq", cycles=5, steps=4, seed=2, sigma=0.6, gamma=0.9,
                   epsilon0=0.125, general=True)  # fmt: skip
    names = [n for n, _ in flown]
    assert names == ["small", "elsewhere", "small", "elsewhere", "small"]
    assert [s for _, s in flown] == list(result.seeds)
    assert result.policy.space == StateSpace.for_any_map()
    assert result.policy.q.shape == (96, 12, 13, 13) and np.count_nonzero(result.policy.q) > 0
    with pytest.raises(ValueError) as err:
        train([a, b], "nashq", cycles=1, steps=2, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1)
    assert str(err.value) == "training on several scenarios needs the state space for any map"
    with pytest.raises(ValueError) as err:
        train([], "nashq", cycles=1, steps=2, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1)
    assert str(err.value) == "training needs at least one scenario"


def test_training_for_any_map_is_reproducible_and_depends_on_the_order(small_mapping):
    a = scenario_from_mapping(small_mapping, "a.yaml")
    b = scenario_from_mapping(_other_map(small_mapping), "b.yaml")

    def table(scenarios, seed=1):
        r = train(scenarios, "nashq", cycles=4, steps=6, seed=seed, sigma=0.6, gamma=0.9,
                  epsilon0=0.125, general=True)  # fmt: skip
        return json.dumps(r.policy.to_json(None, {}), sort_keys=True)

    first = table([a, b])
    assert table([a, b]) == first
    assert table([b, a]) != first
    assert table([a, b], seed=2) != first


def test_a_general_file_flies_a_scenario_it_never_saw_and_a_map_file_does_not(small_mapping):
    a = scenario_from_mapping(small_mapping, "a.yaml")
    unseen = scenario_from_mapping(_other_map(small_mapping), "b.yaml")
    r = train([a], "nashq", cycles=2, steps=6, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1,
              general=True)  # fmt: skip
    data = json.loads(json.dumps(r.policy.to_json(None, {"cycles": 2})))
    assert data["scenario"] == data["scenario_hash"] == ANY_MAP
    assert data["state_space"]["units"] == "sensing-radius"
    loaded = QPolicy.from_json(data, unseen, "g.json", "nashq")
    assert loaded.general and loaded.space == StateSpace.for_any_map()
    np.testing.assert_allclose(loaded.q, np.round(r.policy.q, 4))
    record = Simulator(unseen).run(loaded, 3, steps=8)
    assert record.uav_position_m.shape[1] == 3  # it flew all three UAVs of the other map
    # A map's file stays tied to its scenario.
    m = train(a, "nashq", cycles=1, steps=4, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1)
    with pytest.raises(PolicyFileError, match="trained for scenario 'small'"):
        QPolicy.from_json(m.policy.to_json(a, {}), unseen, "m.json", "nashq")
    # Files whose units and scenario disagree, or in units nobody knows, are refused.
    bad = dict(data, scenario_hash=scenario_hash(unseen))
    with pytest.raises(PolicyFileError) as err:
        QPolicy.from_json(bad, unseen, "g.json", "nashq")
    assert str(err.value) == (
        f"g.json: damaged policy file (units 'sensing-radius' with scenario hash"
        f" '{scenario_hash(unseen)}')"
    )
    bad = dict(data, state_space=dict(data["state_space"], units="furlongs"))
    with pytest.raises(PolicyFileError, match="unknown units 'furlongs'"):
        QPolicy.from_json(bad, unseen, "g.json", "nashq")
    bad = dict(data, shape=[5, 12, 13, 13])
    with pytest.raises(PolicyFileError):
        QPolicy.from_json(bad, unseen, "g.json", "nashq")
    message = "a policy for any map has no scenario; a map's policy needs one"
    for policy, scenario in ((r.policy, a), (m.policy, None)):
        with pytest.raises(ValueError) as err:
            policy.to_json(scenario, {})
        assert str(err.value) == message


def test_where_a_learned_policy_file_is_looked_for(small_mapping, tmp_path):
    from uavtrack.config_io import load_scenario

    paper = load_scenario(POLICY_DIR.parents[0] / "scenario1.yaml")
    assert policy_path(paper, "nashq") == shipped_policy_path(paper, "nashq")
    assert shipped_policy_path(paper, "nashq").name == "scenario1_nashq.json"
    unseen = scenario_from_mapping(_other_map(small_mapping), "b.yaml")
    assert policy_path(unseen, "nashq") == general_policy_path("nashq")
    assert general_policy_path("iql") == POLICY_DIR / "general_iql.json"
    given = tmp_path / "mine.json"
    assert policy_path(paper, "nashq", given) == given


def test_train_cli_on_a_folder_and_a_file_writes_a_policy_for_any_map(
    tmp_path, small_mapping, write_config, capsys
):
    folder = tmp_path / "maps"
    folder.mkdir()
    write_config(small_mapping, "maps/a.yaml")
    b = write_config(_other_map(small_mapping), "b.yaml")
    out = tmp_path / "any.json"
    argv = ["train", str(folder), str(b), "--out", str(out), "--cycles", "3", "--steps", "5"]
    assert main(argv) == 0
    data = json.loads(out.read_text())
    assert data["scenario"] == ANY_MAP and data["state_space"]["units"] == "sensing-radius"
    assert [s["name"] for s in data["training"]["scenarios"]] == ["small", "elsewhere"]
    assert (tmp_path / "any_q.png").read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()
    # A folder of one scenario is a policy for any map too; --state map refuses several.
    one = tmp_path / "one.json"
    assert main(["train", str(folder), "--out", str(one), "--cycles", "1", "--steps", "3"]) == 0
    assert json.loads(one.read_text())["scenario"] == ANY_MAP
    assert main([*argv[:-4], "--state", "map", "--cycles", "1", "--steps", "3"]) == 2
    assert "--state map: 2 scenarios have as many maps" in capsys.readouterr().err
    # Scenarios that disagree on a training parameter need the flag given.
    other = _other_map(small_mapping)
    other.setdefault("algorithm", {})["sigma"] = 0.3
    c = write_config(other, "c.yaml")
    assert main(["train", str(folder), str(c), "--out", str(tmp_path / "x.json")]) == 2
    assert "algorithm.sigma 0.3 differs" in capsys.readouterr().err
    # Evaluating the general file on a scenario it did not see.
    d = write_config(dict(_other_map(small_mapping), name="third"), "d.yaml")
    argv = ["evaluate", str(d), "--policy", "nashq", "--policy-file", str(out), "--seeds", "0"]
    assert main([*argv, "--quiet"]) == 0


def test_open_policy_flies_the_given_general_file_on_any_scenario(small_mapping, tmp_path):
    from planner.sim.factory import PolicyOptions

    a = scenario_from_mapping(small_mapping, "a.yaml")
    r = train([a], "iql", cycles=1, steps=4, seed=0, sigma=0.6, gamma=0.9, epsilon0=0.1,
              general=True)  # fmt: skip
    path = tmp_path / "g_iql.json"
    path.write_text(json.dumps(r.policy.to_json(None, {})), encoding="utf-8")
    unseen = scenario_from_mapping(_other_map(small_mapping), "b.yaml")
    control = open_policy("iql-random", unseen, PolicyOptions(policy_file=path))
    assert control.general and control.space == StateSpace.for_any_map()
    assert not np.array_equal(control.q, r.policy.q)  # the control's random table


def test_no_policy_file_for_a_scenario_names_both_places(small_mapping, monkeypatch, tmp_path):
    from uavtrack import policy_io

    monkeypatch.setattr(policy_io, "POLICY_DIR", policy_io.ROOT / "configs" / "nowhere")
    unseen = scenario_from_mapping(_other_map(small_mapping), "b.yaml")
    with pytest.raises(PolicyFileError) as err:
        open_policy("iql", unseen)
    assert str(err.value) == (
        "no policy file for elsewhere: neither configs/nowhere/elsewhere_iql.json nor"
        " configs/nowhere/general_iql.json (train one with `uavtrack train`, or `make policies`)"
    )


@pytest.mark.parametrize(
    ("key", "value"),
    [("near_steps", 5.0), ("partner_bands_r", [0.25, 1.0]), ("d_bar_r", 2.0),
     ("bearing_sectors", 4), ("partner_quadrants", 8), ("sections", 7)],
)  # fmt: skip
def test_a_general_file_whose_states_mean_something_else_is_refused(small_mapping, key, value):
    a = scenario_from_mapping(small_mapping, "a.yaml")
    policy = QPolicy(kind="nashq", general=True)
    policy.ensure_tables(a)
    data = json.loads(json.dumps(policy.to_json(None, {})))
    assert QPolicy.from_json(data, a, "g.json", "nashq").general
    ours = data["state_space"][key]
    data["state_space"][key] = value
    with pytest.raises(PolicyFileError) as err:
        QPolicy.from_json(data, a, "g.json", "nashq")
    assert str(err.value) == (
        f"g.json: state space {key} {value!r} is not this version's {ours!r}; retrain it with"
        " `uavtrack train`"
    )


@pytest.mark.parametrize("kind", ["nashq", "iql"])
def test_the_shipped_policy_for_any_map_flies_a_generated_scenario_it_never_saw(tmp_path, kind):
    """configs/policies/general_<kind>.json, found by itself for a scenario without a file of its
    own, flies a freshly drawn scenario of a family (a development seed no training used): its
    table is the shipped one, learning changes some actions, no run breaks d_min."""
    from planner.sim.metrics import run_metrics
    from uavtrack.config_io import load_scenario

    assert main(["scenarios", "generate", "--family", "cluttered", "--seed", "11", "--count", "1",
                 "--out", str(tmp_path)]) == 0  # fmt: skip
    (path,) = tmp_path.glob("*.yaml")
    scenario = load_scenario(path)
    shipped = json.loads(general_policy_path(kind).read_text())
    trained_on = {s["hash"] for s in shipped["training"]["scenarios"]}
    assert scenario_hash(scenario) not in trained_on and len(trained_on) == 10
    assert shipped["trust_deg"] == 15.0 and shipped["training"]["cycles"] == 500
    policy = open_policy(kind, scenario)
    assert policy.general and policy.trust_deg == 15.0
    assert np.count_nonzero(policy.q) == len(shipped["q_index"]) > 1000
    record = Simulator(scenario).run(policy, 5, steps=40)
    assert 0 < policy.overrides < policy.decisions == 40 * len(scenario.uavs)
    metrics = run_metrics(record)
    assert metrics.min_uav_separation_m >= scenario.algorithm.d_min_m
