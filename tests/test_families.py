"""Scenario families (uavtrack/families.py, uavtrack/scenarios.py): every shipped family draws
scenarios that the loader accepts and that keep to the family's ranges; draws are reproducible
per (seed, index); bad family files and impossible families are refused in one line."""

from __future__ import annotations

import itertools
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from shapely.geometry import Polygon, box

from planner.config import ConfigError, scenario_from_mapping
from planner.sim.factory import make_policy
from planner.sim.simulator import Simulator
from uavtrack.config_io import load_scenario
from uavtrack.families import TABLE1, Family, FamilyError, features, generate
from uavtrack.scenarios import load_family, scenario_text, shipped_families, write_scenarios

ROOT = Path(__file__).resolve().parents[1]
DRAWS = 12


def _family(**changes) -> Family:
    data = yaml.safe_load((ROOT / "configs/families/paper-like.yaml").read_text())
    for path, value in changes.items():
        node = data
        *head, last = path.split("__")
        for key in head:
            node = node.setdefault(key, {})
        node[last] = value
    return Family.from_mapping(data, "fam.yaml")


def test_the_five_families_of_the_issue_are_shipped():
    assert shipped_families() == ["cluttered", "large", "open", "outnumbered", "paper-like"]


@pytest.mark.parametrize("name", ["paper-like", "open", "cluttered", "outnumbered", "large"])
def test_every_draw_is_valid_and_keeps_to_its_family(name):
    family = load_family(name)
    d_min = TABLE1["d_min_m"]
    for index in range(DRAWS):
        mapping = generate(family, np.random.default_rng([7, index]), f"{name}-{index}")
        sc = scenario_from_mapping(mapping, name)  # the loader's own rules
        w, h = sc.arena.width_m, sc.arena.height_m
        assert family.width_m.lo <= w <= family.width_m.hi
        assert family.height_m.lo <= h <= family.height_m.hi
        n, m = len(sc.uavs), len(sc.targets)
        assert family.uav_count.lo <= n <= family.uav_count.hi
        assert family.target_count.lo <= m <= family.target_count.hi
        if family.targets_at_least_uavs:
            assert m >= n
        assert family.obstacle_count.lo <= len(sc.obstacles) <= family.obstacle_count.hi
        # Room to fly: a passage of passage_m between obstacles and to the arena's edge
        # (0.2 m for the outlines' rounding to 0.1 m and the ellipse's polygon).
        outlines = [Polygon(o.vertices_m) for o in sc.obstacles]
        edge = box(0, 0, w, h).exterior
        for a, b in itertools.combinations(outlines, 2):
            assert a.distance(b) >= family.passage_m - 0.2
        for a in outlines:
            assert a.distance(edge) >= family.passage_m - 0.2
        assert {o.shape for o in sc.obstacles} <= set(family.obstacle_shapes)
        for u in sc.uavs:
            assert family.uav_speed_mps.lo - 0.005 <= u.speed_mps <= family.uav_speed_mps.hi + 0.005
            assert family.sensing_radius_m.lo - 0.05 <= u.sensing_radius_m
            assert u.sensing_radius_m <= family.sensing_radius_m.hi + 0.05
        for a, b in itertools.combinations(sc.uavs, 2):
            assert math.dist(a.position_m, b.position_m) >= 2 * d_min
        fastest = max(u.speed_mps for u in sc.uavs)
        for t in sc.targets:
            ratio = t.speed.base_mps / fastest
            assert family.target_speed_ratio.lo - 0.01 <= ratio <= family.target_speed_ratio.hi + 0.01
            assert t.speed.uav_scale_m == sc.uavs[0].sensing_radius_m  # u_d = r
            assert t.speed.cover_scale_m == TABLE1["delta_m"]  # u_o = δ
            assert family.route_points.lo <= len(t.behaviour.points_m) <= family.route_points.hi
        assert family.station_count.lo <= len(sc.ground_stations) <= family.station_count.hi
        assert family.steps.lo <= sc.time.steps <= family.steps.hi
        # Table 1 in every family: the method's parameters, not the map's.
        assert sc.algorithm.d_min_m == d_min and sc.algorithm.h_bar == TABLE1["h_bar"]


def test_the_open_family_has_no_obstacles_and_the_cluttered_one_many():
    open_, cluttered = load_family("open"), load_family("cluttered")
    for k in range(5):
        assert generate(open_, np.random.default_rng([1, k]), "o")["obstacles"] == []
        assert len(generate(cluttered, np.random.default_rng([1, k]), "c")["obstacles"]) >= 5


def test_large_teams_get_ports_that_do_not_collide():
    """Beyond 10 UAVs the default ports collide (companion 14539 + 11 is the GCS's 14550): a
    large draw moves the port bases, and the loader's port check passes."""
    mapping = generate(load_family("large"), np.random.default_rng([0, 0]), "big")
    assert len(mapping["uavs"]) >= 20 and "mavlink" in mapping
    scenario_from_mapping(mapping, "big")
    small = generate(load_family("paper-like"), np.random.default_rng([0, 0]), "small")
    assert "mavlink" not in small


def test_a_draw_depends_on_seed_and_index_only():
    family = load_family("outnumbered")
    a = scenario_text(family, 5, 3)
    assert a == scenario_text(family, 5, 3)
    assert a != scenario_text(family, 5, 4) and a != scenario_text(family, 6, 3)
    assert a[0] == "outnumbered-5-003"


def test_written_files_load_as_the_drawn_scenario_and_are_not_overwritten(tmp_path):
    family = load_family("paper-like")
    paths = write_scenarios(family, 2, 3, tmp_path / "s", progress=False)
    assert [p.name for p in paths] == [f"paper-like-2-00{k}.yaml" for k in range(3)]
    text = paths[1].read_text()
    loaded = load_scenario(paths[1])
    drawn = scenario_from_mapping(generate(family, np.random.default_rng([2, 1]), "x"), "x")
    assert loaded.uavs == drawn.uavs and loaded.targets == drawn.targets
    assert loaded.obstacles == drawn.obstacles and loaded.name == "paper-like-2-001"
    recorded = yaml.safe_load(text)["x-generated"]
    assert recorded["family"] == "paper-like" and (recorded["seed"], recorded["index"]) == (2, 1)
    assert recorded["features"] == features(loaded)
    # The same draw again: unchanged files are fine; an edited one is refused, none written.
    write_scenarios(family, 2, 3, tmp_path / "s", progress=False)
    paths[2].write_text(paths[2].read_text() + "# edited\n")
    paths[0].unlink()
    with pytest.raises(ConfigError, match="paper-like-2-002.yaml: exists with other content"):
        write_scenarios(family, 2, 3, tmp_path / "s", progress=False)
    assert not paths[0].exists()
    write_scenarios(family, 2, 3, tmp_path / "s", force=True, progress=False)
    assert paths[2].read_text() == scenario_text(family, 2, 2)[1]


def test_features_by_hand_on_scenario1():
    sc = load_scenario(ROOT / "configs/scenario1.yaml")
    f = features(sc)
    # The oval is the 64-gon inscribed in the 30 m x 50 m ellipse: (64 / 2) a b sin(2π / 64).
    oval_m2 = 32 * 30 * 50 * math.sin(2 * math.pi / 64)
    assert f == {
        "uavs": 4, "targets": 1, "obstacles": 1, "arena_m2": 100000.0,
        "sensing_cover": round(4 * math.pi * 65**2 / 100000, 4),
        "obstacle_cover": round(oval_m2 / 100000, 4),
        "speed_ratio": 1.0, "evasive_targets": 1,
    }  # fmt: skip


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"uavs__count": [5, 4]}, r"uavs.count: \[min, max\] with max < min"),
        ({"uavs__count": 2.5}, "uavs.count: expected a whole number"),
        ({"uavs__speed_mps": "fast"}, "uavs.speed_mps: expected a number"),
        ({"uavs__sensing_radius_m": 0}, "uavs.sensing_radius_m: must be > 0"),
        ({"obstacles__shapes": ["circle"]}, "obstacles.shapes: expected a non-empty list"),
        ({"targets__evasive_share": 1.5}, "targets.evasive_share: must be <= 1"),
        ({"targets__speed_ratio": 0.9}, "targets.speed_ratio: must be >= 1"),
        ({"targets__colour": "red"}, "targets.colour: unknown field"),
        ({"targets__at_least_uavs": True, "targets__count": [1, 2]},
         "targets.count: at most 2 targets, but at_least_uavs asks for at least uavs.count = 4"),
        ({"name": ""}, "name: expected text"),
        ({"name": "../up"}, "name: '../up' must be letters, digits"),
        ({"name": "all"}, "name: 'all' must be .* and not all or given"),
        ({"targets__count": [1, 1e30]}, "targets.count: must be <= 1000"),
        ({"arena__width_m": 1e308}, "arena.width_m: must be <= 100000"),
        ({"time__steps": [1, 10**9]}, "time.steps: must be <= 1e\\+06"),
    ],
)
def test_bad_family_fields_are_named(changes, message):
    with pytest.raises(FamilyError, match=rf"^fam\.yaml: {message}"):
        _family(**changes)


def test_an_impossible_family_is_refused_not_looped_on():
    family = _family(arena__width_m=120, arena__height_m=120, obstacles__count=6,
                     obstacles__radius_m=40)  # fmt: skip
    with pytest.raises(FamilyError, match="family paper-like: no valid scenario in 40 draws"):
        generate(family, np.random.default_rng(0), "x")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-like", "open", "cluttered", "outnumbered"])
def test_strategy_flies_a_draw_of_every_family_within_d_min(name, tmp_path):
    """No crash on a generated scenario, and the safety layer's distances hold (30 steps)."""
    sc = load_scenario(write_scenarios(load_family(name), 11, 1, tmp_path,
                                       force=True, progress=False)[0])  # fmt: skip
    record = Simulator(sc).run(make_policy("strategy", sc), seed=0, steps=30)
    pos = record.uav_position_m
    d = np.linalg.norm(pos[:, :, None, :] - pos[:, None, :, :], axis=-1)
    d[:, np.arange(len(sc.uavs)), np.arange(len(sc.uavs))] = np.inf
    assert d.min() >= sc.algorithm.d_min_m - 1e-6


STRESS = sorted((ROOT / "configs/families/stress").glob("*.yaml"))


def test_the_stress_families_are_files_apart_from_the_shipped_families():
    """The stress families (configs/families/stress/) are given by path; they are not among the
    families a sweep or the results are about."""
    assert [p.stem for p in STRESS] == ["stress-dense", "stress-swarm", "stress-tiny"]
    assert not set(shipped_families()) & {p.stem for p in STRESS}
    for path in STRESS:
        assert load_family(str(path)).name == path.stem


@pytest.mark.slow
@pytest.mark.parametrize("path", STRESS, ids=lambda p: p.stem)
def test_every_policy_flies_the_stress_families_without_a_crash_or_a_breach(path, tmp_path):
    """Two draws of each stress family (tiny arenas, dense obstacles, UAVs that turn at once,
    one UAV against many targets, steps of 2 s), 12 steps of each policy that flies: no crash,
    finite actions, d_min kept from every obstacle and every other UAV."""
    from uavtrack.policy_io import open_policy

    files = write_scenarios(load_family(str(path)), 11, 2, tmp_path, force=True, progress=False)
    for f in files:
        sc = load_scenario(f)
        for name in ("passive", "strategy", "lookahead", "nashq", "nashq-joint"):
            record = Simulator(sc).run(open_policy(name, sc), seed=0, steps=12)
            assert np.isfinite(record.heading_change_rad).all(), (f.name, name)
            assert record.min_uav_separation_m >= sc.algorithm.d_min_m - 1e-6, (f.name, name)
            assert record.min_obstacle_clearance_m >= sc.algorithm.d_min_m - 1e-6, (f.name, name)


@pytest.mark.slow
def test_the_command_line(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "uavtrack.cli", "scenarios", *a],
                                    capture_output=True, text=True, cwd=ROOT, timeout=120)  # noqa: E731
    ok = run("generate", "--family", "open", "--seed", "4", "--count", "2", "--out", str(tmp_path))
    assert ok.returncode == 0, ok.stderr
    assert "wrote 2 scenarios of family open (seed 4)" in ok.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["open-4-000.yaml", "open-4-001.yaml"]
    listed = run("families")
    assert listed.returncode == 0 and listed.stdout.splitlines()[0].startswith("cluttered ")
    for args, message in [
        (["generate", "--family", "nope", "--seed", "1", "--out", str(tmp_path)],
         "--family nope: no such family (shipped: cluttered, large, open, outnumbered,"),
        (["generate", "--seed", "-1", "--out", str(tmp_path)], "--seed must be >= 0"),
        (["generate", "--seed", "1", "--count", "0", "--out", str(tmp_path)], "--count must be"),
        (["generate", "--family", str(tmp_path / "none.yaml"), "--seed", "1", "--out",
          str(tmp_path)], "none.yaml: no such file"),
    ]:  # fmt: skip
        bad = run(*args)
        assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1, bad.stderr
        assert message in bad.stderr


def test_an_output_path_that_is_a_folder_or_not_text_is_handled(tmp_path):
    family = load_family("open")
    (tmp_path / "open-1-000.yaml").mkdir()
    with pytest.raises(ConfigError, match="open-1-000.yaml: is a folder"):
        write_scenarios(family, 1, 1, tmp_path, progress=False)
    other = tmp_path / "b"
    other.mkdir()
    (other / "open-1-000.yaml").write_bytes(b"\xff\xfe binary")
    with pytest.raises(ConfigError, match="exists with other content"):
        write_scenarios(family, 1, 1, other, progress=False)
