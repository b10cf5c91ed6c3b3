"""Scenario configs: Table 1 values; one clear line and exit status 2 for bad input."""

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from planner.config import ConfigError, scenario_from_mapping
from uavtrack.cli import main
from uavtrack.config_io import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_scenario1_table1_values():
    sc = load_scenario(ROOT / "configs" / "scenario1.yaml")
    assert (sc.arena.width_m, sc.arena.height_m) == (250, 400)
    assert [u.position_m for u in sc.uavs] == [(52, 333), (206, 125), (156, 358), (212, 225)]
    assert [u.heading_deg for u in sc.uavs] == [-45, 180, 180, 180]
    assert {u.speed_mps for u in sc.uavs} == {1.5} and {u.sensing_radius_m for u in sc.uavs} == {65}
    assert [t.start_m for t in sc.targets] == [(65, 325)]
    assert sc.obstacles[0].center_m == (125, 200)
    assert [g.position_m for g in sc.ground_stations] == [
        (80, 60),
        (80, 380),
        (150, 60),
        (150, 380),
    ]
    a = sc.algorithm
    assert (a.sensing_threshold, a.xi, a.d_bar_m, a.d_min_m, a.alpha, a.beta) == (
        200,
        10,
        100,
        5,
        1,
        3,
    )
    assert (a.h_bar, a.delta_m, a.sigma, a.gamma, a.dt_o_s, a.dt_p_bar_s) == (
        12,
        20,
        0.6,
        0.9,
        2.5,
        1.5,
    )
    assert a.alpha_tilde == pytest.approx(2 / 3) and a.beta_tilde == pytest.approx(1 / 3)
    assert sc.time.dt_s == 1.0 and sc.time.substeps == 10


def test_scenario2_table1_values():
    sc = load_scenario(ROOT / "configs" / "scenario2.yaml")
    assert [u.position_m for u in sc.uavs] == [
        (36, 135),
        (86, 30),
        (135, 27),
        (192, 83),
        (115, 303),
    ]
    assert [u.heading_deg for u in sc.uavs] == [45, 60, -45, 90, 135]
    assert {u.speed_mps for u in sc.uavs} == {1.3} and {u.sensing_radius_m for u in sc.uavs} == {50}
    assert [t.start_m for t in sc.targets] == [(60, 75), (185, 50)]
    assert [o.center_m for o in sc.obstacles] == [(90, 80), (165, 120)]
    assert sc.algorithm.sensing_threshold == 360
    assert all(t.speed.boost_min_mps == 1 and t.speed.boost_max_mps == 2 for t in sc.targets)


def _run_cli(path, capsys):
    code = main(["evaluate", str(path), "--seeds", "0", "--quiet"])
    err = capsys.readouterr().err
    return code, err


def _bad_cases():
    def missing(m):
        del m["uavs"][1]["sensing_radius_m"]

    def misspelt(m):
        m["uavs"][0]["sensing_radius"] = m["uavs"][0].pop("sensing_radius_m")

    def wrong_type(m):
        m["uavs"][0]["heading_deg"] = "north"

    def inside(m):
        m["uavs"][0]["position_m"] = [150, 60]

    def negative(m):
        m["uavs"][1]["sensing_radius_m"] = -3

    def slow_target(m):
        m["targets"][0]["speed"]["base_mps"] = 1.0

    def bad_point(m):
        m["targets"][0]["start_m"] = [1, 2, 3]

    def self_intersecting(m):
        bowtie = [[20, 20], [50, 40], [50, 20], [20, 45]]
        m["obstacles"] = [{"shape": "polygon", "vertices_m": bowtie}]
        m["uavs"][0]["position_m"] = [100, 20]

    def same_start(m):
        m["uavs"][1]["position_m"] = list(m["uavs"][0]["position_m"])

    def near_start(m):
        m["uavs"][1]["position_m"] = [20, 24.9]  # 4.9 m from UAV 1, d_min = 5

    def near_obstacle(m):
        m["uavs"][0]["position_m"] = [136, 60]  # the box spans x 140-160: 4 m

    def overlapping(m):
        m["obstacles"].append({"shape": "ellipse", "center_m": [165, 60], "semi_axes_m": [6, 6]})

    def touching(m):
        m["obstacles"].append({"shape": "rectangle", "center_m": [170, 60], "size_m": [20, 20]})

    def waypoint_inside(m):
        m["targets"][0]["behaviour"]["points_m"] = [[200, 60], [150, 60]]

    def waypoint_on_edge(m):
        m["targets"][0]["behaviour"]["points_m"] = [[140, 60]]

    def target_on_edge(m):
        m["targets"][0]["start_m"] = [160, 55]

    return [
        (missing, "uavs[1].sensing_radius_m: missing required field"),
        (
            self_intersecting,
            "obstacles[0].vertices_m: not a simple polygon (Self-intersection[36.666",
        ),
        (same_start, "uavs[1].position_m: [20.0, 20.0] is 0.00 m from uavs[0] (UAV 1), closer"),
        (near_start, "uavs[1].position_m: [20.0, 24.9] is 4.90 m from uavs[0] (UAV 1), closer"),
        (near_obstacle, "uavs[0].position_m: [136.0, 60.0] is 4.00 m from an obstacle, closer"),
        (overlapping, "obstacles[1]: overlaps or touches obstacles[0] (box)"),
        (touching, "obstacles[1]: overlaps or touches obstacles[0] (box)"),
        (waypoint_inside, "targets[0].behaviour.points_m[1]: [150.0, 60.0] is inside or on an"),
        (waypoint_on_edge, "targets[0].behaviour.points_m[0]: [140.0, 60.0] is inside or on an"),
        (target_on_edge, "targets[0].start_m: [160.0, 55.0] is inside an obstacle"),
        (
            misspelt,
            "uavs[0].sensing_radius_m: missing required field (is 'sensing_radius' a misspelling?)",
        ),
        (wrong_type, "uavs[0].heading_deg: expected a number, got 'north'"),
        (inside, "uavs[0].position_m: [150.0, 60.0] is inside an obstacle"),
        (negative, "uavs[1].sensing_radius_m: must be > 0, got -3"),
        (slow_target, "targets[0].speed.base_mps: 1 is slower than the fastest UAV"),
        (bad_point, "targets[0].start_m: expected a pair [x, y], got [1, 2, 3]"),
    ]


@pytest.mark.parametrize(("mutate", "message"), _bad_cases())
def test_bad_field_gives_one_line_and_status_2(
    small_mapping, write_config, capsys, mutate, message
):
    mutate(small_mapping)
    path = write_config(small_mapping)
    code, err = _run_cli(path, capsys)
    assert code == 2
    assert err.count("\n") == 1, err
    assert err.startswith(f"uavtrack: error: {path}: ")
    assert message in err
    assert "Traceback" not in err


def test_geometry_boundaries_that_are_accepted(small_mapping):
    m = small_mapping
    m["uavs"][1]["position_m"] = [20, 25]  # exactly d_min = 5 from UAV 1
    m["uavs"][0]["position_m"] = [135, 60]  # exactly d_min from the box (x 140-160)
    m["obstacles"].append({"shape": "rectangle", "center_m": [170.5, 60], "size_m": [20, 20]})
    m["targets"][0]["behaviour"]["points_m"] = [[139.5, 60]]  # 0.5 m off the box
    m["ground_stations"][0]["position_m"] = [150, 60]  # on the box's roof: allowed
    sc = scenario_from_mapping(m, "edge")
    assert len(sc.obstacles) == 2
    # A polygon given clockwise is valid and stored counter-clockwise.
    m["obstacles"] = [{"shape": "polygon", "vertices_m": [[100, 10], [100, 30], [120, 30]]}]
    sc = scenario_from_mapping(m, "cw")
    assert sc.obstacles[0].vertices_m == ((120, 30), (100, 30), (100, 10))


def test_malformed_yaml(write_config, capsys):
    path = write_config("name: x\narena: {width_m: 250, height_m: [\n")
    code, err = _run_cli(path, capsys)
    assert code == 2 and err.count("\n") == 1
    assert f"{path}: malformed YAML at line 3" in err


def test_missing_file(tmp_path, capsys):
    code, err = _run_cli(tmp_path / "nope.yaml", capsys)
    assert code == 2
    assert err == f"uavtrack: error: {tmp_path / 'nope.yaml'}: no such file\n"


def test_misspelt_optional_field_is_refused(small_mapping, write_config, capsys):
    small_mapping["uavs"][0]["turn_rate_deg"] = 30
    code, err = _run_cli(write_config(small_mapping), capsys)
    assert code == 2
    assert "uavs[0].turn_rate_deg: unknown field (did you mean 'turn_rate_deg_s'?)" in err


def test_empty_and_non_mapping_files(write_config, capsys):
    code, err = _run_cli(write_config(""), capsys)
    assert code == 2 and "the file is empty" in err
    code, err = _run_cli(write_config("- 1\n- 2\n"), capsys)
    assert code == 2 and "(top level): expected a mapping, got list" in err


def test_non_square_arena_checks_both_sides(small_mapping):
    small_mapping["uavs"][0]["position_m"] = [250, 110]  # inside 300 x 120
    sc = scenario_from_mapping(small_mapping, "s")
    assert (sc.arena.width_m, sc.arena.height_m) == (300, 120)
    small_mapping["uavs"][0]["position_m"] = [110, 250]  # x fits, y does not
    with pytest.raises(
        ConfigError, match=r"uavs\[0\]\.position_m: \[110.0, 250.0\] is outside the arena"
    ):
        scenario_from_mapping(small_mapping, "s")


def test_bad_seeds_and_policy_flags(capsys):
    cfg = str(ROOT / "configs" / "scenario1.yaml")
    assert main(["evaluate", cfg, "--seeds", "5-2"]) == 2
    assert "ends before it starts" in capsys.readouterr().err
    assert main(["evaluate", cfg, "--seeds", "a-b"]) == 2
    assert "'a-b' is not a seed" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["evaluate", cfg, "--policy", "magic"])
    assert exc.value.code == 2
    assert "invalid choice: 'magic'" in capsys.readouterr().err


def test_console_script_exit_status_without_traceback(small_mapping, write_config):
    small_mapping["time"]["steps"] = "many"
    path = write_config(small_mapping)
    proc = subprocess.run(
        [sys.executable, "-m", "uavtrack.cli", "evaluate", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    assert (
        proc.stderr.strip()
        == f"uavtrack: error: {path}: time.steps: expected an integer, got 'many'"
    )


def test_shipped_configs_round_trip_through_yaml():
    for name in ("scenario1.yaml", "scenario2.yaml"):
        data = yaml.safe_load((ROOT / "configs" / name).read_text())
        assert scenario_from_mapping(data, name).name == name.removesuffix(".yaml")
