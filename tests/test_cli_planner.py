"""`uavtrack partition`, `uavtrack bench`, and the strategy policy through `evaluate`."""

import csv
import json
from pathlib import Path

import pytest

from uavtrack.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_partition_picture(tmp_path, capsys):
    out = tmp_path / "fig4b.png"
    assert (
        main(["partition", str(ROOT / "configs" / "fig4b.yaml"), "--time", "5", "--out", str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert f"picture: {out}" in text and "extreme coverage holes of Def. 4" in text
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    # Six regions that tile the free arena, and the holes within them.
    import re

    regions = {int(u): float(a) for u, a in re.findall(r"U(\d+) (\d+)", text)}
    assert sorted(regions) == [1, 2, 3, 4, 5, 6]
    assert sum(regions.values()) > 0.95 * 250 * 400
    teco = float(re.search(r"TECO\): (\d+)", text).group(1))
    assert 0 <= teco < sum(regions.values())


def test_partition_bad_time_and_suffix(tmp_path, capsys):
    cfg = str(ROOT / "configs" / "fig4b.yaml")
    assert main(["partition", cfg, "--time", "-1", "--out", str(tmp_path / "a.png")]) == 2
    assert "--time -1: must be in [0, 60)" in capsys.readouterr().err
    assert main(["partition", cfg, "--out", str(tmp_path / "a.jpg")]) == 2
    assert "must be a .png file" in capsys.readouterr().err


@pytest.mark.integration  # the bench starts the whole stack
def test_bench_json_records(capsys):
    assert main(["bench", "--json", "--quick", "--repeats", "3"]) == 0
    records = json.loads(capsys.readouterr().out)
    names = [r["name"] for r in records]
    assert names == [
        "decision_step",
        "lookahead_decision_step",
        "partition_grid",
        "live_map_picture",
        "stage_game_solve",
        "train_scenario2",
        "train_scenario2_parallel",
        "simulator_step",
        "stack_scenario1",
        "stack_scenario1_lookahead",
        "mock_50_vehicles",
    ]
    step, look = records[0], records[1]
    assert step["params"] == {"N": 5, "M": 2} and step["repeats"] == 3
    assert 0 < step["p50_ms"] <= step["p99_ms"]
    assert look["params"] == {"N": 5, "M": 2} and look["repeats"] == 3
    # The look-ahead runs the strategy's decision and then its own search.
    assert look["p50_ms"] > step["p50_ms"] * 0.5 and look["p50_ms"] <= look["p99_ms"]
    picture = records[3]
    assert picture["params"] == {"N": 5, "M": 2} and picture["repeats"] == 3
    assert 0 < picture["p50_ms"] <= picture["p99_ms"]
    train, parallel = records[5], records[6]
    assert train["total_s"] > 0 and train["projected_full_training_s"] > train["total_s"]
    assert parallel["params"] == {"cycles": 2, "steps": 10, "parallel_cycles": 2, "jobs": 2}
    # steps_per_s is rounded to 0.1 and computed from the unrounded total (total_s is to 1 ms)
    rounding = 0.05 + 20 * 0.0005 / (parallel["total_s"] - 0.0005) ** 2
    assert parallel["steps_per_s"] == pytest.approx(20 / parallel["total_s"], abs=rounding)
    assert parallel["projected_full_training_s"] == pytest.approx(
        40000 / 20 * parallel["total_s"], rel=0.01
    )
    stack, stack_look, fifty = records[8], records[9], records[10]
    for rec, policy in ((stack, "strategy"), (stack_look, "lookahead")):
        assert rec["params"] == {"steps": 10, "clock": "lockstep", "policy": policy}
        assert rec["wall_s"] > rec["world_loop_s"] > 0
    assert 0 < fifty["cpu_percent"] < 100 * 2  # at most the machine's two cores


def test_evaluate_strategy_writes_intent_log(tmp_path, small_mapping, write_config, capsys):
    small_mapping["time"]["steps"] = 15
    cfg = write_config(small_mapping)
    out = tmp_path / "r.json"
    assert (
        main(
            [
                "evaluate",
                str(cfg),
                "--policy",
                "strategy",
                "--seeds",
                "0-1",
                "--json",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    log = tmp_path / "r_intent.csv"
    assert f"intent log: {log}" in capsys.readouterr().out
    rows = list(csv.DictReader(log.open()))
    assert len(rows) == 2 * 15  # two seeds, one target, one row per step
    assert rows[0].keys() >= {
        "seed",
        "step",
        "target",
        "f",
        "motion",
        "eta",
        "h",
        "dt_p_s",
        "true_mode",
    }
    assert {r["true_mode"] for r in rows} <= {"destination", "cover", "flee", "hold-course"}
    assert {r["motion"] for r in rows} <= {"maintain", "trend", "reverse"}
    assert json.loads(out.read_text())["policy"] == "strategy"
