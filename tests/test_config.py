"""Scenario configs: Table 1 values; one clear line and exit status 2 for bad input."""

import copy
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from planner.config import (
    Behaviour,
    ConfigError,
    FaultSpec,
    FusionSpec,
    LinkSpec,
    TimeSpec,
    scenario_from_mapping,
)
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


# --------------------------------------------------------------------------- round trip


def _plain(value):
    """Tuples -> lists, recursively, so that yaml.safe_dump can write them."""
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _to_mapping(sc):
    """A Scenario back to a config mapping, written independently of planner/config.py: each
    obstacle as the polygon it is stored as, every other field under its documented key."""
    from dataclasses import asdict

    link = asdict(sc.link)
    link["faults"] = [
        {k: v for k, v in asdict(f).items() if not (k == "cut_for_s" and v == float("inf"))}
        for f in sc.link.faults
    ]
    return _plain(
        {
            "name": sc.name,
            "description": sc.description,
            "arena": asdict(sc.arena),
            "time": asdict(sc.time),
            "obstacles": [
                {"id": o.obstacle_id, "shape": "polygon", "vertices_m": o.vertices_m}
                for o in sc.obstacles
            ],
            "uavs": [
                {"id": u.uav_id, **{k: v for k, v in asdict(u).items() if k != "uav_id"}}
                for u in sc.uavs
            ],
            "targets": [
                {
                    "id": t.target_id,
                    "start_m": t.start_m,
                    "heading_deg": t.heading_deg,
                    "speed": asdict(t.speed),
                    "behaviour": asdict(t.behaviour),
                    "process_noise_mps2": t.process_noise_mps2,
                }
                for t in sc.targets
            ],
            "ground_stations": [
                {"id": g.station_id, **{k: v for k, v in asdict(g).items() if k != "station_id"}}
                for g in sc.ground_stations
            ],
            "fusion": asdict(sc.fusion),
            "algorithm": asdict(sc.algorithm),
            "mavlink": link,
        }
    )


def _same_scenario(a, b):
    """Dataclass equality of two scenarios, obstacles compared as the polygons they are (a shape
    given as an ellipse comes back as a polygon; its centre is then the vertices' mean)."""
    from dataclasses import replace

    assert len(a.obstacles) == len(b.obstacles)
    for oa, ob in zip(a.obstacles, b.obstacles, strict=True):
        assert (oa.obstacle_id, oa.vertices_m) == (ob.obstacle_id, ob.vertices_m)
        assert oa.center_m == pytest.approx(ob.center_m, abs=1e-9)
    assert replace(a, obstacles=()) == replace(b, obstacles=())


def test_shipped_configs_round_trip_whole_scenario_through_yaml():
    """Every field survives Scenario -> mapping -> YAML -> Scenario (dataclass equality)."""
    for name in ("scenario1.yaml", "scenario2.yaml"):
        data = yaml.safe_load((ROOT / "configs" / name).read_text())
        sc = scenario_from_mapping(data, name)
        assert sc.name == name.removesuffix(".yaml")
        again = scenario_from_mapping(yaml.safe_load(yaml.safe_dump(_to_mapping(sc))), name)
        _same_scenario(again, sc)


def test_small_scenario_with_every_section_round_trips(small_mapping):
    m = small_mapping
    m["description"] = "all sections"
    m["targets"][0]["behaviour"] = {
        "kind": "evasive",
        "points_m": [[280, 60], [250, 100]],
        "loop": True,
        "cover_range_m": 55,
        "decoy_rate_hz": 0.2,
        "decoy_turn_deg": [10, 20],
        "decoy_duration_s": 1.5,
        "max_turn_rate_deg_s": 90,
        "cover_max_s": 4,
        "cover_cooldown_s": 6,
    }
    m["uavs"][1]["turn_rate_deg_s"] = 45
    m["uavs"][1]["turn_limit_deg"] = 60
    m["fusion"] = {"method": "inverse_covariance", "process_noise_mps2": 0.7}
    m["algorithm"]["grid_resolution_m"] = 2.0
    m["mavlink"] = {
        "autopilot": "ardupilot",
        "airframe": "copter",
        "home_lat_deg": 10.5,
        "home_lon_deg": -20.25,
        "home_alt_m": 12.0,
        "flight_alt_m": 40.0,
        "host": "127.0.0.2",
        "vehicle_port_base": 20000,
        "companion_port_base": 21000,
        "gcs_port": 22000,
        "groundstation_port": 23000,
        "groundstation_companion_port": 24000,
        "lockstep_timeout_s": 2.5,
        "signing_key": "key.bin",
        "unsigned_links": ["gcs", "vehicle2"],
        "faults": [
            {"link": "vehicle1", "loss": 0.25, "latency_ms": 30, "cut_at_s": 4, "cut_for_s": 2},
            {"link": "gcs"},
        ],
    }
    sc = scenario_from_mapping(m, "all")
    again = scenario_from_mapping(yaml.safe_load(yaml.safe_dump(_to_mapping(sc))), "all")
    _same_scenario(again, sc)
    assert sc.link.faults[1] == FaultSpec("gcs", 0.0, 0.0, None, float("inf"))
    assert sc.link.unsigned_links == ("gcs", "vehicle2") and sc.link.signing_key == "key.bin"
    assert sc.uavs[1].turn_rate_deg_s == 45.0 and sc.uavs[0].turn_rate_deg_s is None


# --------------------------------------------------------------------------- defaults


def test_defaults_by_value(small_mapping):
    """docs/scenario-format.md: every optional field's default, by value."""
    m = small_mapping
    del m["time"]["physics_rate_hz"]
    m["obstacles"][0].pop("id")
    m["obstacles"].append({"shape": "rectangle", "center_m": [250, 60], "size_m": [4, 6]})
    for u in m["uavs"]:
        del u["turn_limit_deg"], u["turn_rate_deg_s"]
    t = m["targets"][0]
    del t["id"], t["heading_deg"], t["process_noise_mps2"]
    m["targets"].append({**copy.deepcopy(t), "start_m": [70, 70]})
    m["targets"][1]["behaviour"] = {"kind": "evasive", "points_m": [[280, 60]]}
    for g in m["ground_stations"]:
        del g["id"]
    m["fusion"] = {}
    sc = scenario_from_mapping(m, "defaults")
    assert sc.description == "" and sc.source == "defaults"
    assert sc.time.physics_rate_hz == 10.0 and sc.time.substeps == 10
    assert [o.obstacle_id for o in sc.obstacles] == ["O1", "O2"]
    # A rectangle of 4 x 6 about (250, 60), rotation 0: its corners counter-clockwise.
    assert sc.obstacles[1].vertices_m == ((248, 57), (252, 57), (252, 63), (248, 63))
    assert sc.obstacles[1].shape == "rectangle" and sc.obstacles[1].center_m == (250, 60)
    assert [(u.turn_limit_deg, u.turn_rate_deg_s) for u in sc.uavs] == [(90.0, None)] * 2
    assert [x.target_id for x in sc.targets] == ["T1", "T2"]
    assert [x.heading_deg for x in sc.targets] == [0.0, 0.0]
    assert [x.process_noise_mps2 for x in sc.targets] == [0.05, 0.05]
    wp, ev = sc.targets[0].behaviour, sc.targets[1].behaviour
    assert wp == Behaviour("waypoints", ((280, 60),), False, 80.0, 0.0, (30, 70), 3.0, 120, 8, 12)
    assert ev == Behaviour("evasive", ((280, 60),), False, 80.0, 0.05, (30, 70), 3.0, 120, 8, 12)
    assert [g.station_id for g in sc.ground_stations] == ["GS1", "GS2"]
    assert sc.fusion == FusionSpec("average", 0.5)
    assert sc.algorithm.grid_resolution_m == 1.0
    assert sc.link == LinkSpec()
    assert LinkSpec() == LinkSpec(
        "px4", "plane", 47.397742, 8.545594, 488.0, 30.0, "127.0.0.1",
        14579, 14539, 14550, 14560, 14570, 5.0, None, (), (),
    )  # fmt: skip
    assert FaultSpec() == FaultSpec("all", 0.0, 0.0, None, float("inf"))
    m["mavlink"] = {"faults": [{"loss": 0.5}]}
    assert scenario_from_mapping(m, "d").link.faults == (FaultSpec("all", 0.5),)


def test_timespec_substeps_round_and_at_least_one():
    """round(dt_s x rate) physics sub-steps, at least 1; the physics step is dt_s / substeps."""
    assert TimeSpec(1.0, 10.0, 1).substeps == 10
    assert TimeSpec(1.0, 10.0, 1).physics_dt_s == pytest.approx(0.1)
    assert TimeSpec(0.01, 10.0, 1).substeps == 1  # round(0.1) = 0 -> 1
    assert TimeSpec(0.01, 10.0, 1).physics_dt_s == 0.01
    assert TimeSpec(0.2, 10.0, 1).substeps == 2
    assert TimeSpec(0.5, 7.0, 1).substeps == 4  # round(3.5) = 4
    assert TimeSpec(2.0, 1.5, 1).physics_dt_s == pytest.approx(2.0 / 3.0)


def test_ellipse_is_64_vertices_inscribed_and_rotation_turns_shapes(small_mapping):
    m = small_mapping
    m["obstacles"] = [
        {"id": "e", "shape": "ellipse", "center_m": [150, 60], "semi_axes_m": [20, 10]},
        {"id": "r", "shape": "rectangle", "center_m": [250, 60], "size_m": [10, 4],
         "rotation_deg": 90},
        {"id": "f", "shape": "ellipse", "center_m": [100, 60], "semi_axes_m": [8, 4],
         "rotation_deg": 90},
    ]  # fmt: skip
    sc = scenario_from_mapping(m, "e")
    e, r, f = sc.obstacles
    assert e.shape == "ellipse" and e.center_m == (150, 60) and len(e.vertices_m) == 64
    assert e.vertices_m[0] == pytest.approx((170, 60))  # angle 0: (cx + a, cy)
    assert e.vertices_m[16] == pytest.approx((150, 70))  # angle 90 deg: (cx, cy + b)
    k = 5
    ang = 2 * math.pi * k / 64
    assert e.vertices_m[k] == pytest.approx((150 + 20 * math.cos(ang), 60 + 10 * math.sin(ang)))
    # Rotated by 90 deg: the 10 m side runs north; corner (-5, -2) -> (2, -5).
    assert r.vertices_m[0] == pytest.approx((252, 55))
    assert r.vertices_m[2] == pytest.approx((248, 65))
    assert f.vertices_m[0] == pytest.approx((100, 68))  # (8, 0) turned to (0, 8)


# --------------------------------------------------------------------------- bounds


def _set(m, path, value):
    """Set (or, with value DEL, remove) the field at a dotted path such as 'uavs.0.id'."""
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    node = m
    for k in keys[:-1]:
        if isinstance(k, str) and k not in node:
            node[k] = {}
        node = node[k]
    if value is DEL:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value


DEL = object()


def _refused(m, message):
    with pytest.raises(ConfigError) as exc:
        scenario_from_mapping(m, "b")
    assert str(exc.value) == f"b: {message}"


# (field path, value just valid, how to read it back, value just invalid, message)
_BOUNDS = [
    ("time.dt_s", 0.01, lambda s: s.time.dt_s, 0, "must be > 0, got 0"),
    ("time.physics_rate_hz", 0.01, lambda s: s.time.physics_rate_hz, 0, "must be > 0, got 0"),
    ("time.steps", 1, lambda s: s.time.steps, 0, "must be >= 1, got 0"),
    ("uavs.0.id", 255, lambda s: s.uavs[0].uav_id, 256,
     "must be a MAVLink system id in 1..255, got 256"),
    ("uavs.0.id", 3, lambda s: s.uavs[0].uav_id, 0, "must be >= 1, got 0"),
    ("uavs.1.speed_mps", 0.01, lambda s: s.uavs[1].speed_mps, 0, "must be > 0, got 0"),
    ("uavs.0.turn_limit_deg", 180, lambda s: s.uavs[0].turn_limit_deg, 180.01,
     "must be <= 180, got 180.01"),
    ("uavs.0.turn_limit_deg", 0.01, lambda s: s.uavs[0].turn_limit_deg, 0, "must be > 0, got 0"),
    ("uavs.0.turn_rate_deg_s", 0.01, lambda s: s.uavs[0].turn_rate_deg_s, 0,
     "must be > 0, got 0"),
    ("uavs.0.sensing_radius_m", 0.01, lambda s: s.uavs[0].sensing_radius_m, 0,
     "must be > 0, got 0"),
    ("targets.0.speed.boost_min_mps", 0.01, lambda s: s.targets[0].speed.boost_min_mps, 0,
     "must be > 0, got 0"),
    ("targets.0.speed.boost_max_mps", 1.0, lambda s: s.targets[0].speed.boost_max_mps, 0.99,
     "must be >= 1, got 0.99"),
    ("targets.0.speed.uav_scale_m", 0.01, lambda s: s.targets[0].speed.uav_scale_m, 0,
     "must be > 0, got 0"),
    ("targets.0.speed.cover_scale_m", 0.01, lambda s: s.targets[0].speed.cover_scale_m, 0,
     "must be > 0, got 0"),
    ("targets.0.process_noise_mps2", 0, lambda s: s.targets[0].process_noise_mps2, -0.01,
     "must be >= 0, got -0.01"),
    ("targets.0.behaviour.cover_range_m", 0, lambda s: s.targets[0].behaviour.cover_range_m,
     -0.01, "must be >= 0, got -0.01"),
    ("targets.0.behaviour.decoy_rate_hz", 0, lambda s: s.targets[0].behaviour.decoy_rate_hz,
     -0.01, "must be >= 0, got -0.01"),
    ("targets.0.behaviour.decoy_duration_s", 0,
     lambda s: s.targets[0].behaviour.decoy_duration_s, -0.01, "must be >= 0, got -0.01"),
    ("targets.0.behaviour.max_turn_rate_deg_s", 0.01,
     lambda s: s.targets[0].behaviour.max_turn_rate_deg_s, 0, "must be > 0, got 0"),
    ("targets.0.behaviour.cover_max_s", 0, lambda s: s.targets[0].behaviour.cover_max_s, -0.01,
     "must be >= 0, got -0.01"),
    ("targets.0.behaviour.cover_cooldown_s", 0,
     lambda s: s.targets[0].behaviour.cover_cooldown_s, -0.01, "must be >= 0, got -0.01"),
    ("ground_stations.0.position_noise_m", 0.01,
     lambda s: s.ground_stations[0].position_noise_m, 0, "must be > 0, got 0"),
    ("ground_stations.0.velocity_noise_mps", 0.01,
     lambda s: s.ground_stations[0].velocity_noise_mps, 0, "must be > 0, got 0"),
    ("fusion.process_noise_mps2", 0.01, lambda s: s.fusion.process_noise_mps2, 0,
     "must be > 0, got 0"),
    ("algorithm.sensing_threshold", 0.01, lambda s: s.algorithm.sensing_threshold, 0,
     "must be > 0, got 0"),
    ("algorithm.xi", 0, lambda s: s.algorithm.xi, -0.01, "must be >= 0, got -0.01"),
    ("algorithm.d_bar_m", 0.01, lambda s: s.algorithm.d_bar_m, 0, "must be > 0, got 0"),
    ("algorithm.d_min_m", 0, lambda s: s.algorithm.d_min_m, -0.01, "must be >= 0, got -0.01"),
    ("algorithm.alpha_tilde", 0, lambda s: s.algorithm.alpha_tilde, -0.01,
     "must be >= 0, got -0.01"),
    ("algorithm.beta_tilde", 0, lambda s: s.algorithm.beta_tilde, -0.01,
     "must be >= 0, got -0.01"),
    ("algorithm.h_bar", 2, lambda s: s.algorithm.h_bar, 1, "must be >= 2, got 1"),
    ("algorithm.delta_m", 0.01, lambda s: s.algorithm.delta_m, 0, "must be > 0, got 0"),
    ("algorithm.sigma", 0, lambda s: s.algorithm.sigma, -0.01, "must be >= 0, got -0.01"),
    ("algorithm.sigma", 1, lambda s: s.algorithm.sigma, 1.01, "must be <= 1, got 1.01"),
    ("algorithm.gamma", 0, lambda s: s.algorithm.gamma, -0.01, "must be >= 0, got -0.01"),
    ("algorithm.gamma", 1, lambda s: s.algorithm.gamma, 1.01, "must be <= 1, got 1.01"),
    ("algorithm.initial_exploration", 0, lambda s: s.algorithm.initial_exploration, -0.01,
     "must be >= 0, got -0.01"),
    ("algorithm.initial_exploration", 1, lambda s: s.algorithm.initial_exploration, 1.01,
     "must be <= 1, got 1.01"),
    ("algorithm.dt_o_s", 0.01, lambda s: s.algorithm.dt_o_s, 0, "must be > 0, got 0"),
    ("algorithm.dt_p_bar_s", 0.01, lambda s: s.algorithm.dt_p_bar_s, 0, "must be > 0, got 0"),
    ("algorithm.learning_cycles", 1, lambda s: s.algorithm.learning_cycles, 0,
     "must be >= 1, got 0"),
    ("algorithm.learning_steps", 1, lambda s: s.algorithm.learning_steps, 0,
     "must be >= 1, got 0"),
    ("algorithm.grid_resolution_m", 0.01, lambda s: s.algorithm.grid_resolution_m, 0,
     "must be > 0, got 0"),
    ("mavlink.home_lat_deg", 89, lambda s: s.link.home_lat_deg, 89.01,
     "must be <= 89, got 89.01"),
    ("mavlink.home_lat_deg", -89, lambda s: s.link.home_lat_deg, -89.01,
     "must be >= -89, got -89.01"),
    ("mavlink.home_lon_deg", 180, lambda s: s.link.home_lon_deg, 180.01,
     "must be <= 180, got 180.01"),
    ("mavlink.home_lon_deg", -180, lambda s: s.link.home_lon_deg, -180.01,
     "must be >= -180, got -180.01"),
    ("mavlink.flight_alt_m", 0.01, lambda s: s.link.flight_alt_m, 0, "must be > 0, got 0"),
    ("mavlink.lockstep_timeout_s", 0.01, lambda s: s.link.lockstep_timeout_s, 0,
     "must be > 0, got 0"),
    ("mavlink.gcs_port", 65535, lambda s: s.link.gcs_port, 65536,
     "must be a UDP port in 1..65535, got 65536"),
    ("mavlink.gcs_port", 1, lambda s: s.link.gcs_port, 0, "must be >= 1, got 0"),
    ("mavlink.groundstation_port", 65535, lambda s: s.link.groundstation_port, 65536,
     "must be a UDP port in 1..65535, got 65536"),
    ("mavlink.groundstation_companion_port", 1,
     lambda s: s.link.groundstation_companion_port, 0, "must be >= 1, got 0"),
    ("mavlink.vehicle_port_base", 65533, lambda s: s.link.vehicle_port_base, 65536,
     "must be a UDP port in 1..65535, got 65536"),
    ("mavlink.companion_port_base", 1, lambda s: s.link.companion_port_base, 0,
     "must be >= 1, got 0"),
    ("mavlink.faults.0.loss", 0, lambda s: s.link.faults[0].loss, -0.01,
     "must be >= 0, got -0.01"),
    ("mavlink.faults.0.loss", 0.99, lambda s: s.link.faults[0].loss, 1, "must be < 1, got 1"),
    ("mavlink.faults.0.latency_ms", 10000, lambda s: s.link.faults[0].latency_ms, 10000.01,
     "must be <= 10000, got 10000.01"),
    ("mavlink.faults.0.latency_ms", 0, lambda s: s.link.faults[0].latency_ms, -0.01,
     "must be >= 0, got -0.01"),
    ("mavlink.faults.0.cut_for_s", 0.01, lambda s: s.link.faults[0].cut_for_s, 0,
     "must be > 0, got 0"),
]  # fmt: skip


def _bounds_mapping(m, path):
    if path.startswith("mavlink.faults"):
        m["mavlink"] = {"faults": [{}]}  # link "all" by default
    if path == "targets.0.speed.boost_max_mps":
        m["targets"][0]["speed"]["boost_min_mps"] = 1.0
    if path == "mavlink.vehicle_port_base":
        m["mavlink"] = {"companion_port_base": 1000}  # vehicles at base + 1, base + 2
    return m


@pytest.mark.parametrize(
    ("path", "good", "read", "bad", "message"), _BOUNDS, ids=[f"{b[0]}={b[3]}" for b in _BOUNDS]
)
def test_bound_just_valid_and_just_invalid(small_mapping, path, good, read, bad, message):
    m = _bounds_mapping(small_mapping, path)
    if path == "uavs.1.speed_mps":
        m["uavs"][0]["speed_mps"] = 0.01
    _set(m, path, good)
    assert read(scenario_from_mapping(m, "b")) == good
    _set(m, path, bad)
    where = re.sub(r"\.(\d+)", r"[\1]", path).replace("mavlink.faults[0]", "mavlink.faults[0]")
    _refused(m, f"{where}: {message}")


def test_tiny_arena_is_valid_and_zero_is_refused(small_mapping):
    """arena.width_m / height_m > 0: a 0.5 m arena holding everything is valid."""
    m = {
        **small_mapping,
        "arena": {"width_m": 0.5, "height_m": 0.5},
        "obstacles": [],
        "uavs": [dict(small_mapping["uavs"][0], position_m=[0.1, 0.1])],
        "ground_stations": [dict(small_mapping["ground_stations"][0], position_m=[0.5, 0.5])],
    }
    m["targets"] = [dict(small_mapping["targets"][0], start_m=[0.3, 0.3])]
    m["targets"][0]["behaviour"] = {"kind": "waypoints", "points_m": [[0.4, 0.4]]}
    sc = scenario_from_mapping(m, "b")
    assert (sc.arena.width_m, sc.arena.height_m) == (0.5, 0.5) and sc.obstacles == ()
    m["arena"] = {"width_m": 0, "height_m": 0.5}
    _refused(m, "arena.width_m: must be > 0, got 0")
    m["arena"] = {"width_m": 0.5, "height_m": 0}
    _refused(m, "arena.height_m: must be > 0, got 0")


@pytest.mark.parametrize(
    ("lo_hi", "ok"),
    [([0, 0], True), ([180, 180], True), ([10, 10], True), ([-0.01, 10], False),
     ([10, 9.99], False), ([0, 180.01], False)],
)  # fmt: skip
def test_decoy_turn_needs_ordered_degrees_in_0_180(small_mapping, lo_hi, ok):
    small_mapping["targets"][0]["behaviour"]["decoy_turn_deg"] = lo_hi
    if ok:
        sc = scenario_from_mapping(small_mapping, "b")
        assert sc.targets[0].behaviour.decoy_turn_deg == tuple(lo_hi)
    else:
        lo, hi = lo_hi
        _refused(
            small_mapping,
            f"targets[0].behaviour.decoy_turn_deg: needs 0 <= min <= max <= 180, got [{lo:g}, {hi:g}]",
        )


@pytest.mark.parametrize(
    ("shape", "field", "value", "message"),
    [("ellipse", "semi_axes_m", [0, 5], "semi-axes must be > 0, got [0, 5]"),
     ("ellipse", "semi_axes_m", [5, 0], "semi-axes must be > 0, got [5, 0]"),
     ("rectangle", "size_m", [0, 5], "sizes must be > 0, got [0, 5]"),
     ("rectangle", "size_m", [5, -1], "sizes must be > 0, got [5, -1]")],
)  # fmt: skip
def test_shape_sizes_must_be_positive(small_mapping, shape, field, value, message):
    small_mapping["obstacles"] = [{"shape": shape, "center_m": [150, 60], field: value}]
    _refused(small_mapping, f"obstacles[0].{field}: {message}")
    value = [0.01 if v <= 0 else v for v in value]
    small_mapping["obstacles"] = [{"shape": shape, "center_m": [150, 60], field: value}]
    assert len(scenario_from_mapping(small_mapping, "b").obstacles) == 1


def test_polygon_needs_three_points_and_area(small_mapping):
    m = small_mapping
    m["obstacles"] = [{"shape": "polygon", "vertices_m": [[100, 10], [110, 10]]}]
    _refused(m, "obstacles[0].vertices_m: needs at least 3 points, got 2")
    m["obstacles"] = [{"shape": "polygon", "vertices_m": [[100, 10], [110, 10], [120, 10]]}]
    _refused(m, "obstacles[0].vertices_m: polygon has zero area")
    m["obstacles"] = [{"shape": "polygon", "vertices_m": [[100, 10], [110, 10], [100, 30]]}]
    sc = scenario_from_mapping(m, "b")
    o = sc.obstacles[0]
    assert o.vertices_m == ((100, 10), (110, 10), (100, 30))  # counter-clockwise: kept
    assert o.center_m == pytest.approx((310 / 3, 50 / 3)) and o.shape == "polygon"
    m["obstacles"] = [{"shape": "polygon", "vertices_m": "square"}]
    _refused(m, "obstacles[0].vertices_m: expected a list of [x, y] points, got 'square'")
    m["obstacles"] = [{"shape": "hexagon"}]
    _refused(m, "obstacles[0].shape: must be one of ellipse, rectangle, polygon, got 'hexagon'")
    m["obstacles"] = [{"shape": "ellipse", "center_m": [150, 60], "semi_axes_m": [5, 5],
                       "vertices_m": [[1, 1]]}]  # fmt: skip
    _refused(m, "obstacles[0].vertices_m: unknown field")


def test_choices_and_types(small_mapping):
    m = copy.deepcopy(small_mapping)
    m["targets"][0]["behaviour"]["kind"] = "random"
    _refused(m, "targets[0].behaviour.kind: must be one of waypoints, evasive, got 'random'")
    m = copy.deepcopy(small_mapping)
    m["fusion"]["method"] = "median"
    _refused(m, "fusion.method: must be one of average, inverse_covariance, got 'median'")
    m = copy.deepcopy(small_mapping)
    m["mavlink"] = {"autopilot": "betaflight"}
    _refused(m, "mavlink.autopilot: must be one of px4, ardupilot, got 'betaflight'")
    m["mavlink"] = {"airframe": "rover"}
    _refused(m, "mavlink.airframe: must be one of plane, copter, got 'rover'")
    m = copy.deepcopy(small_mapping)
    m["time"]["steps"] = True
    _refused(m, "time.steps: expected an integer, got True")
    m["time"]["steps"] = 2.0
    _refused(m, "time.steps: expected an integer, got 2.0")
    m = copy.deepcopy(small_mapping)
    m["uavs"][0]["heading_deg"] = True
    _refused(m, "uavs[0].heading_deg: expected a number, got True")
    m["uavs"][0]["heading_deg"] = float("nan")
    _refused(m, "uavs[0].heading_deg: must be finite, got nan")
    m["uavs"][0]["heading_deg"] = float("-inf")
    _refused(m, "uavs[0].heading_deg: must be finite, got -inf")
    m["uavs"][0]["heading_deg"] = "x" * 50  # repr longer than 40: cut to 37 + "..."
    _refused(m, "uavs[0].heading_deg: expected a number, got '" + "x" * 36 + "...")
    m["uavs"][0]["heading_deg"] = "x" * 38  # repr of exactly 40 characters: whole
    _refused(m, "uavs[0].heading_deg: expected a number, got '" + "x" * 38 + "'")
    m["uavs"][0]["heading_deg"] = "x" * 39  # repr of 41 characters: cut
    _refused(m, "uavs[0].heading_deg: expected a number, got '" + "x" * 36 + "...")
    m = copy.deepcopy(small_mapping)
    m["targets"][0]["behaviour"]["loop"] = "yes"
    _refused(m, "targets[0].behaviour.loop: expected true or false, got 'yes'")
    m = copy.deepcopy(small_mapping)
    m["name"] = ""
    _refused(m, "name: expected a non-empty string, got ''")
    m["name"] = False
    _refused(m, "name: expected a non-empty string, got False")
    m["name"] = 42  # a number is read as its text
    assert scenario_from_mapping(m, "b").name == "42"
    m["name"] = 1.5
    assert scenario_from_mapping(m, "b").name == "1.5"
    m["description"] = 7
    assert scenario_from_mapping(m, "b").description == "7"
    m = copy.deepcopy(small_mapping)
    m["uavs"][0]["position_m"] = [1, "a"]
    _refused(m, "uavs[0].position_m[1]: expected a number, got 'a'")
    m["uavs"][0]["position_m"] = ["a", 1]
    _refused(m, "uavs[0].position_m[0]: expected a number, got 'a'")
    m["uavs"][0]["position_m"] = (1, 2)
    _refused(m, "uavs[0].position_m: expected a pair [x, y], got (1, 2)")


def test_lists_sections_and_unknown_keys(small_mapping):
    m = copy.deepcopy(small_mapping)
    m["uavs"] = []
    _refused(m, "uavs: needs at least 1 entries, got 0")
    m["uavs"] = {"id": 1}
    _refused(m, "uavs: expected a list, got {'id': 1}")
    m = copy.deepcopy(small_mapping)
    m["targets"] = []
    _refused(m, "targets: needs at least 1 entries, got 0")
    m = copy.deepcopy(small_mapping)
    m["ground_stations"] = []
    _refused(m, "ground_stations: needs at least 1 entries, got 0")
    m = copy.deepcopy(small_mapping)
    m["targets"][0]["behaviour"]["points_m"] = []
    _refused(m, "targets[0].behaviour.points_m: needs at least 1 points, got 0")
    m = copy.deepcopy(small_mapping)
    m["arena"] = [300, 120]
    _refused(m, "arena: expected a mapping, got list [300, 120]")
    m = copy.deepcopy(small_mapping)
    del m["fusion"]
    _refused(m, "fusion: missing required field")
    m = copy.deepcopy(small_mapping)
    m["algorithm"]["gama"] = m["algorithm"].pop("gamma")
    _refused(m, "algorithm.gamma: missing required field (is 'gama' a misspelling?)")
    m = copy.deepcopy(small_mapping)
    m["colour"] = "red"
    _refused(m, "colour: unknown field")
    m = copy.deepcopy(small_mapping)
    m["arena"]["widht"] = 3
    _refused(m, "arena.widht: unknown field (did you mean 'width_m'?)")
    m = copy.deepcopy(small_mapping)
    m["x-anchor"] = {"anything": 1}
    m["uavs"][0]["x-note"] = "ignored at any level"
    m["mavlink"] = {"x-doc": 1}
    assert scenario_from_mapping(m, "b").link == LinkSpec()
    with pytest.raises(ConfigError) as exc:
        scenario_from_mapping("text", "b")
    assert str(exc.value) == "b: (top level): expected a mapping, got str 'text'"
    with pytest.raises(ConfigError) as exc:
        scenario_from_mapping(None, "b")
    assert str(exc.value) == "b: (top level): the file is empty"


def test_duplicate_ids(small_mapping):
    m = copy.deepcopy(small_mapping)
    m["uavs"][1]["id"] = 1
    _refused(m, "uavs[1].id: duplicate id 1")
    m = copy.deepcopy(small_mapping)
    m["ground_stations"][1]["id"] = "GS1"
    _refused(m, "ground_stations[1].id: duplicate id 'GS1'")
    m = copy.deepcopy(small_mapping)
    m["targets"].append(dict(m["targets"][0], start_m=[70, 70]))
    _refused(m, "targets[1].id: duplicate id 'T1'")
    m = copy.deepcopy(small_mapping)
    m["obstacles"].append({"id": "box", "shape": "rectangle", "center_m": [250, 60],
                           "size_m": [4, 4]})  # fmt: skip
    _refused(m, "obstacles[1].id: duplicate id 'box'")


def test_mavlink_links_and_ports(small_mapping):
    m = copy.deepcopy(small_mapping)
    m["mavlink"] = {"unsigned_links": ["gcs", "groundstation"]}
    _refused(m, "mavlink.unsigned_links: unknown link 'groundstation': use gcs or vehicleN")
    m["mavlink"] = {"unsigned_links": "gcs"}
    _refused(m, "mavlink.unsigned_links: expected a list of link names, got 'gcs'")
    m["mavlink"] = {"unsigned_links": [1]}
    _refused(m, "mavlink.unsigned_links: expected a list of link names, got [1]")
    m["mavlink"] = {"unsigned_links": ["vehicle12"]}
    assert scenario_from_mapping(m, "b").link.unsigned_links == ("vehicle12",)
    m["mavlink"] = {"faults": [{"link": "vehicle"}]}
    _refused(
        m, "mavlink.faults[0].link: unknown link 'vehicle': use all, gcs, groundstation or vehicleN"
    )
    for link in ("all", "gcs", "groundstation", "vehicle3"):
        m["mavlink"] = {"faults": [{"link": link, "cut_at_s": 0}]}
        assert scenario_from_mapping(m, "b").link.faults == (FaultSpec(link, cut_at_s=0.0),)
    m["mavlink"] = {"signing_key": None}
    assert scenario_from_mapping(m, "b").link.signing_key is None
    m["mavlink"] = {"signing_key": ""}
    _refused(m, "mavlink.signing_key: expected a non-empty string, got ''")
    # Ports: vehicle s binds base + s; the default layout is free of clashes.
    m["mavlink"] = {"vehicle_port_base": 65534}
    _refused(m, "mavlink: vehicle 2's port would be 65536 (> 65535)")
    m["mavlink"] = {"companion_port_base": 65534}
    _refused(m, "mavlink: companion 2's port would be 65536 (> 65535)")
    m["mavlink"] = {"gcs_port": 14560}
    _refused(
        m,
        "mavlink: port 14560 is both gcs_port and groundstation_port; move vehicle_port_base or"
        " companion_port_base",
    )
    m["mavlink"] = {"vehicle_port_base": 14538}  # vehicle 2 at 14540 = companion 1's port
    _refused(
        m,
        "mavlink: port 14540 is both companion 1's port and vehicle 2's port; move"
        " vehicle_port_base or companion_port_base",
    )
    m["mavlink"] = {"groundstation_companion_port": 14580}  # vehicle 1's port
    _refused(
        m,
        "mavlink: port 14580 is both groundstation_companion_port and vehicle 1's port; move"
        " vehicle_port_base or companion_port_base",
    )


def test_geometry_rules_at_the_arena_edge(small_mapping):
    """Everything on the arena's edge is inside; just beyond it is refused."""
    m = copy.deepcopy(small_mapping)
    m["uavs"][0]["position_m"] = [0, 0]
    m["targets"][0]["start_m"] = [300, 120]
    m["targets"][0]["behaviour"]["points_m"] = [[0, 120], [300, 0]]
    m["ground_stations"][0]["position_m"] = [300, 0]
    m["obstacles"] = [{"shape": "rectangle", "center_m": [290, 60], "size_m": [20, 20]}]
    assert len(scenario_from_mapping(m, "b").obstacles) == 1
    bad = copy.deepcopy(m)
    bad["obstacles"] = [{"shape": "rectangle", "center_m": [290.01, 60], "size_m": [20, 20]}]
    _refused(bad, "obstacles[0]: extends outside the arena")
    bad = copy.deepcopy(m)
    bad["obstacles"] = [{"shape": "rectangle", "center_m": [150, 9.99], "size_m": [20, 20]}]
    _refused(bad, "obstacles[0]: extends outside the arena")
    for where, value, message in [
        ("uavs.0.position_m", [-0.01, 0], "[-0.01, 0.0] is outside the arena"),
        ("uavs.0.position_m", [0, -0.01], "[0.0, -0.01] is outside the arena"),
        ("targets.0.start_m", [300.01, 120], "[300.01, 120.0] is outside the arena"),
        ("targets.0.start_m", [300, 120.01], "[300.0, 120.01] is outside the arena"),
        ("targets.0.behaviour.points_m.1", [300, -0.01], "[300.0, -0.01] is outside the arena"),
        ("targets.0.behaviour.points_m.0", [-0.01, 120], "[-0.01, 120.0] is outside the arena"),
        ("ground_stations.0.position_m", [300.01, 0], "[300.01, 0.0] is outside the arena"),
        ("ground_stations.1.position_m", [0, 120.01], "[0.0, 120.01] is outside the arena"),
    ]:
        bad = copy.deepcopy(m)
        _set(bad, where, value)
        _refused(bad, re.sub(r"\.(\d+)", r"[\1]", where) + ": " + message)


def test_target_speed_at_the_fastest_uav_is_accepted(small_mapping):
    m = small_mapping
    m["uavs"][1]["speed_mps"] = 1.8
    m["targets"][0]["speed"]["base_mps"] = 1.8  # exactly the fastest UAV: accepted
    assert scenario_from_mapping(m, "b").targets[0].speed.base_mps == 1.8
    m["targets"][0]["speed"]["base_mps"] = 1.79
    _refused(
        m,
        "targets[0].speed.base_mps: 1.79 is slower than the fastest UAV (1.8 m/s); the paper's"
        " targets are always faster",
    )
    m["targets"][0]["speed"]["base_mps"] = 0
    _refused(m, "targets[0].speed.base_mps: must be > 0, got 0")


def test_uav_inside_an_obstacle_and_d_min_zero(small_mapping):
    m = small_mapping
    m["algorithm"]["d_min_m"] = 0
    m["uavs"][1]["position_m"] = list(m["uavs"][0]["position_m"])  # d_min 0: the same start is ok
    m["uavs"][0]["position_m"] = [140.01, 60]
    _refused(m, "uavs[0].position_m: [140.01, 60.0] is inside an obstacle")
    m["uavs"][0]["position_m"] = [140, 60]  # on the edge: clearance 0 counts as inside
    _refused(m, "uavs[0].position_m: [140.0, 60.0] is inside an obstacle")
    m["uavs"][0]["position_m"] = [139.99, 60]  # 0.01 m off the box, d_min 0
    sc = scenario_from_mapping(m, "b")
    assert sc.uavs[0].position_m == (139.99, 60)


def test_field_reader_helpers():
    """planner.config._Fields.where(): the path of a section or of one of its keys."""
    from planner.config import _Fields

    f = _Fields({"a": 1}, "sec", "s")
    assert f.where() == "sec" and f.where("a") == "sec.a"
    top = _Fields({}, "", "s")
    assert top.where() == "(top level)" and top.where("k") == "k"


def test_separation_and_start_boundaries(small_mapping):
    """Two UAVs exactly d_min apart are accepted (Sect. 2.4); a target may start 0.5 m off an
    obstacle; a rectangle of height 0 is refused."""
    m = copy.deepcopy(small_mapping)
    m["uavs"][1]["position_m"] = [20, 25]  # exactly d_min = 5 from UAV 1 at [20, 20]
    m["targets"][0]["start_m"] = [139.5, 60]  # 0.5 m west of the box (x 140-160)
    sc = scenario_from_mapping(m, "b")
    assert sc.uavs[1].position_m == (20, 25) and sc.targets[0].start_m == (139.5, 60)
    m["obstacles"] = [{"shape": "rectangle", "center_m": [150, 60], "size_m": [5, 0]}]
    _refused(m, "obstacles[0].size_m: sizes must be > 0, got [5, 0]")
