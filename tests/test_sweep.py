"""uavtrack sweep (uavtrack/sweep.py, uavtrack/sweep_summary.py): records, resume after a stop
with no run lost or repeated, the summary's ratios and intervals by hand, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from planner.config import ConfigError
from uavtrack import sweep
from uavtrack.sweep_summary import format_summary, ratio_interval, summarise

ROOT = Path(__file__).resolve().parents[1]


def _short(tmp_path: Path, name: str, steps: int = 8, source: str = "scenario1") -> Path:
    data = yaml.safe_load((ROOT / "configs" / f"{source}.yaml").read_text())
    data["name"], data["time"]["steps"] = name, steps
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def _cells(tmp_path: Path, seeds=(0, 1)) -> list[sweep.Cell]:
    files = sweep.scenario_files([_short(tmp_path, "a"), _short(tmp_path, "b", source="scenario2")])
    return sweep.plan_cells(files, ["passive", "strategy"], list(seeds))


def test_ratio_interval_by_hand():
    rng = np.random.default_rng(0)
    # Every pair has the same ratio: the interval is that ratio, whatever is resampled.
    r, lo, hi = ratio_interval([2.0, 4.0, 6.0], [4.0, 8.0, 12.0], rng)
    assert (r, lo, hi) == pytest.approx((0.5, 0.5, 0.5))
    # The ratio of the sums, 2 / 20, not the mean of the ratios (2/2 + 0/18) / 2 = 0.5. The
    # resamples of two pairs give 1 (the first twice), 0 (the second twice) or 0.1: the
    # interval runs from 0 to 1.
    r, lo, hi = ratio_interval([2.0, 0.0], [2.0, 18.0], rng)
    assert r == pytest.approx(0.1) and lo == pytest.approx(0.0) and hi == pytest.approx(1.0)
    assert ratio_interval([3.0], [0.0], rng) == (None, None, None)  # no baseline loss
    assert ratio_interval([], [], rng) == (None, None, None)


def _rec(scenario, policy, seed, loss, family="f", sep=10.0, clear=10.0, d_min=5.0):
    return {"scenario": scenario, "scenario_sha256": scenario, "policy": policy, "seed": seed,
            "steps": 10, "total_loss": loss, "family": family, "min_uav_separation_m": sep,
            "min_obstacle_clearance_m": clear, "d_min_m": d_min}  # fmt: skip


def test_summary_pairs_by_seed_and_ranks_the_worst_scenarios():
    records = [
        _rec("s1", "passive", 0, 10), _rec("s1", "strategy", 0, 5),
        _rec("s1", "passive", 1, 10), _rec("s1", "strategy", 1, 5),
        _rec("s2", "passive", 0, 4, family="g"), _rec("s2", "strategy", 0, 6, family="g"),
        _rec("s2", "passive", 1, 4, family="g"), _rec("s2", "strategy", 1, 6, family="g",
                                                       sep=4.0),
        _rec("s3", "passive", 0, 0, family="g"), _rec("s3", "strategy", 0, 2, family="g"),
        # A strategy run without its passive pair: counted in its mean, not in the ratio.
        _rec("s1", "strategy", 2, 100),
    ]  # fmt: skip
    s = summarise(records)
    assert s["policies"] == ["passive", "strategy"]
    f = s["families"]["f"]["policies"]["strategy"]
    assert f["runs"] == 3 and f["paired_runs"] == 2 and f["ratio"] == 0.5
    assert f["mean_loss"] == pytest.approx(110 / 3)
    g = s["families"]["g"]["policies"]["strategy"]
    assert g["ratio"] == pytest.approx(14 / 8) and g["runs_below_d_min"] == 1
    assert g["min_uav_separation_m"] == 4.0
    every = s["families"]["all"]["policies"]["strategy"]
    assert every["ratio"] == pytest.approx((5 + 5 + 6 + 6 + 2) / (10 + 10 + 4 + 4 + 0))
    worst = s["families"]["all"]["worst"]["strategy"]
    # s3: lost where passive lost nothing (no ratio: worst; its one seed lost 2 more, so worse
    # beyond the interval of the excess); s2: 1.5 in every seed (beyond the interval); s1: 0.5.
    assert [w["scenario"] for w in worst] == ["s3", "s2", "s1"]
    assert worst[0]["ratio"] is None and worst[0]["worse_beyond_interval"]
    assert (worst[0]["excess"], worst[0]["excess_lo"], worst[0]["excess_hi"]) == (2.0, 2.0, 2.0)
    assert "excess" not in worst[1] and "excess" not in worst[2]
    assert worst[1]["ratio"] == 1.5 and worst[1]["worse_beyond_interval"]
    assert not worst[2]["worse_beyond_interval"]
    text = format_summary(s)
    assert "| strategy | 3 | 1 | 36.7 | 0.50 [0.50, 0.50] |" in text
    assert "- s2: 6.0 against 4.0 over 2 seeds, 1.50 [1.50, 1.50] **worse than passive" in text
    assert "- s3: 2.0 against 0.0 over 1 seeds, passive lost nothing; +2.0 per run [+2.0, +2.0]" \
        " **worse than passive beyond the interval**" in text


def test_a_scenario_where_passive_lost_nothing_is_judged_by_the_excess_loss():
    # Three seeds each; passive loses nothing anywhere.
    records = [_rec(s, "passive", k, 0) for s in ("all", "most", "none") for k in range(3)]
    records += [_rec("all", "strategy", k, x) for k, x in enumerate((30, 40, 38))]
    records += [_rec("most", "strategy", k, x) for k, x in enumerate((0, 30, 30))]
    records += [_rec("none", "strategy", k, 0) for k in range(3)]
    worst = {w["scenario"]: w for w in summarise(records)["families"]["f"]["worst"]["strategy"]}
    every = worst["all"]
    # Every seed lost more: the excess 36 per run; the bootstrap's extremes, all three draws
    # the 30 or the 40 run, each have probability 1/27 > 2.5 %, so they are the bounds.
    assert every["excess"] == pytest.approx(36.0)
    assert (every["excess_lo"], every["excess_hi"]) == (30.0, 40.0)
    assert every["worse_beyond_interval"]
    # One seed lost nothing: drawing it three times (1/27 > 2.5 %) gives an excess of 0.
    most = worst["most"]
    assert most["excess"] == pytest.approx(20.0) and most["excess_lo"] == 0.0
    assert not most["worse_beyond_interval"]
    # No loss at all: no ratio, no excess, not worse.
    assert worst["none"]["ratio"] is None and "excess" not in worst["none"]
    assert not worst["none"]["worse_beyond_interval"]
    text = format_summary(summarise(records))
    assert "- all: 36.0 against 0.0 over 3 seeds, passive lost nothing; +36.0 per run" \
        " [+30.0, +40.0] **worse than passive beyond the interval**" in text
    assert "- most: 20.0 against 0.0 over 3 seeds, passive lost nothing; +20.0 per run" \
        " [+0.0, +30.0]\n" in text


def test_records_are_written_and_a_stopped_sweep_resumes_without_repeats(tmp_path, monkeypatch):
    cells = _cells(tmp_path)
    out = tmp_path / "out"
    real = sweep.run_cell
    ran: list[tuple] = []

    def stop_after_three(cell):
        if len(ran) == 3:
            raise KeyboardInterrupt
        ran.append(cell.key)
        return real(cell)

    monkeypatch.setattr(sweep, "run_cell", stop_after_three)
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(cells, out, jobs=1, progress=False)
    lines = (out / sweep.RECORDS).read_text().splitlines()
    assert len(lines) == 3
    ran.clear()
    monkeypatch.setattr(sweep, "run_cell", lambda c: (ran.append(c.key), real(c))[1])
    records = sweep.run_sweep(cells, out, jobs=1, progress=False)
    assert len(ran) == len(cells) - 3  # only the missing ones
    keys = [sweep.record_key(json.loads(x)) for x in (out / sweep.RECORDS).read_text().splitlines()]
    assert sorted(keys) == sorted(c.key for c in cells)  # each cell once
    assert [sweep.record_key(r) for r in records] == [c.key for c in cells]
    r = records[1]
    assert (r["scenario"], r["policy"], r["seed"]) == ("a", "passive", 1)
    assert r["steps"] == 8 and r["total_loss"] == sum(r["tracking_loss"].values())
    assert r["features"]["uavs"] == 4 and r["family"] == "given"
    # Nothing to do a third time.
    ran.clear()
    sweep.run_sweep(cells, out, jobs=1, progress=False)
    assert ran == []


def test_a_stop_just_after_a_record_is_written_counts_that_record(tmp_path, monkeypatch):
    """A signal between a record's line and the sweep's own bookkeeping: the message counts
    what the file holds (the count a user resumes from), not one less."""
    import io

    cells = _cells(tmp_path)[:3]
    out = tmp_path / "out"
    real_append = sweep.RecordFile.append
    written: list[int] = []

    def append_then_stop(self, record):
        real_append(self, record)
        written.append(1)
        if len(written) == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(sweep.RecordFile, "append", append_then_stop)
    log = io.StringIO()
    with pytest.raises(KeyboardInterrupt):
        sweep.run_sweep(cells, out, jobs=1, progress=False, log=log)
    assert len((out / sweep.RECORDS).read_text().splitlines()) == 2
    assert "stopped; 2 of 3 runs recorded" in log.getvalue(), log.getvalue()


def test_a_changed_scenario_file_is_a_new_cell(tmp_path):
    path = _short(tmp_path, "a")
    first = sweep.plan_cells(sweep.scenario_files([path]), ["passive"], [0])
    path.write_text(path.read_text() + "# edited: another scenario to the sweep\n")
    second = sweep.plan_cells(sweep.scenario_files([path]), ["passive"], [0])
    assert first[0].key != second[0].key and first[0].key[1:] == second[0].key[1:]
    # Fewer steps asked: another cell too.
    short = sweep.plan_cells(sweep.scenario_files([path]), ["passive"], [0], steps=5)
    assert short[0].key[:4] == second[0].key[:4] and (second[0].key[4], short[0].key[4]) == (8, 5)


def test_a_cut_short_last_record_is_dropped_and_a_damaged_one_refused(tmp_path):
    path = tmp_path / sweep.RECORDS
    good = json.dumps(_rec("s", "passive", 0, 3))
    path.write_text(good + "\n" + good[:20])
    warned = []

    class Log:
        def write(self, text):
            warned.append(text)

    records = sweep.read_records(path, Log())
    assert len(records) == 1 and path.read_text() == good + "\n"
    assert "cut short" in "".join(warned)
    path.write_text("garbage\n" + good + "\n")
    with pytest.raises(ConfigError, match="records.jsonl: line 1 is not a sweep record"):
        sweep.read_records(path)


@pytest.mark.slow
def test_the_local_workers_give_the_records_of_one_process(tmp_path):
    cells = _cells(tmp_path, seeds=(3,))
    one = sweep.run_sweep(cells, tmp_path / "one", jobs=1, progress=False)
    two = sweep.run_sweep(cells, tmp_path / "two", jobs=2, progress=False)
    assert sweep.comparable(one) == sweep.comparable(two)
    assert len({r["worker"] for r in two}) >= 1


@pytest.mark.slow
def test_bad_sweep_input_is_refused_in_one_line(tmp_path):
    a = _short(tmp_path, "a")
    twin = tmp_path / "twin"
    twin.mkdir()
    (twin / "a.yaml").write_text(a.read_text())
    (tmp_path / "empty").mkdir()
    for args, message in [
        ([str(a), "--policies", "passive,fly"], "--policies: fly: expected some of"),
        ([str(a), "--policies", "passive,passive"], "--policies: a policy is listed twice"),
        ([str(a), "--policies", "strategy"], "--baseline passive: not among --policies"),
        ([str(a), "--seeds", "5-2"], "--seeds: range '5-2' ends before it starts"),
        ([str(tmp_path / "none.yaml")], "none.yaml: no such file or folder"),
        ([str(tmp_path / "empty")], "empty: no scenario files"),
        ([str(a), str(twin)], "scenario name 'a' is also"),
        ([str(a), "--jobs", "0"], "--jobs: must be >= 1"),
    ]:
        out = subprocess.run(
            [sys.executable, "-m", "uavtrack.cli", "sweep", *args, "--out", str(tmp_path / "o")],
            capture_output=True, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
        assert out.returncode == 2, (args, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr, out.stderr


def _children(pid: int) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


@pytest.mark.integration
@pytest.mark.parametrize("signame, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_stops_the_sweep_and_the_same_command_runs_the_rest(
    tmp_path, signame, code, terminal_sigint
):
    """Ctrl-C (SIGINT) or SIGTERM, to the sweep's process alone, in the middle of a sweep with
    two workers: it exits (130 / 143) and its workers with it, the records of the runs that
    ended are kept; the same command again runs only the others, and every cell is recorded
    once."""
    import signal
    import time

    a, b = _short(tmp_path, "a", steps=30), _short(tmp_path, "b", steps=30, source="scenario2")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "uavtrack.cli", "sweep", str(a), str(b), "--seeds", "0-3",
           "--jobs", "2", "--out", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=terminal_sigint)  # fmt: skip
    records = out / sweep.RECORDS
    deadline = time.monotonic() + 120
    while not (records.exists() and records.read_text().count("\n") >= 2):
        assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
        time.sleep(0.1)
    workers = _children(proc.pid)
    assert workers  # the two workers (and the pool's resource tracker)
    proc.send_signal(getattr(signal, signame))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    deadline = time.monotonic() + 10
    while any(Path(f"/proc/{w}").exists() for w in workers):
        assert time.monotonic() < deadline, "a worker outlived the stopped sweep"
        time.sleep(0.1)
    kept = records.read_text().count("\n")
    assert 2 <= kept < 16
    assert f"{kept} of 16 runs recorded" in err and "the same command runs the rest" in err
    if signame == "SIGTERM":
        return  # resuming is the same whichever signal stopped it (SIGINT's case goes on)
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{kept} of 16 runs already recorded" in again.stderr
    keys = [sweep.record_key(json.loads(x)) for x in records.read_text().splitlines()]
    assert len(keys) == 16 and len(set(keys)) == 16
    assert "## Family given" in (out / "summary.md").read_text()
    assert json.loads((out / "summary.json").read_text())["families"]["all"]["policies"][
        "strategy"]["paired_runs"] == 8


@pytest.mark.integration
def test_a_sweep_on_a_ray_cluster_gives_the_records_of_a_local_one(tmp_path, port_offset):
    """A real Ray head on loopback (token authentication on, as a cluster should run), and the
    same cells swept on it and locally: the same records, apart from timing."""
    import os
    import secrets
    import shutil
    import tempfile

    ray = Path(sys.executable).with_name("ray")
    env = {**os.environ, "RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(16)}
    # Every port Ray opens inside this test's block of 100 (head 14540 + offset, workers after).
    port = 14540 + port_offset
    ports = [f"--node-manager-port={port + 1}", f"--object-manager-port={port + 2}",
             f"--dashboard-agent-listen-port={port + 3}", f"--dashboard-agent-grpc-port={port + 4}",
             f"--metrics-export-port={port + 5}", f"--runtime-env-agent-port={port + 6}",
             f"--min-worker-port={port + 20}",
             f"--max-worker-port={port + 90}"]  # fmt: skip
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths live in it
    a, b = _short(tmp_path, "a", steps=10), _short(tmp_path, "b", steps=10, source="scenario2")
    start = subprocess.run(
        [str(ray), "start", "--head", "--node-ip-address=127.0.0.1", f"--port={port}",
         "--num-cpus=2", "--include-dashboard=false", f"--temp-dir={temp}",
         "--disable-usage-stats", *ports],
        env=env, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    try:
        assert start.returncode == 0, start.stderr[-2000:]
        base = [sys.executable, "-m", "uavtrack.cli", "sweep", str(a), str(b), "--seeds", "0-1"]
        on_ray = subprocess.run([*base, "--out", str(tmp_path / "ray"), "--ray",
                                 f"127.0.0.1:{port}"], env=env, cwd=ROOT, capture_output=True,
                                text=True, timeout=600)  # fmt: skip
        assert on_ray.returncode == 0, on_ray.stderr[-3000:]
    finally:
        subprocess.run([str(ray), "stop"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)
    local = subprocess.run([*base, "--out", str(tmp_path / "local"), "--jobs", "1"], cwd=ROOT,
                           capture_output=True, text=True, timeout=600)  # fmt: skip
    assert local.returncode == 0, local.stderr[-3000:]
    got = {k: sweep.read_records(tmp_path / k / sweep.RECORDS) for k in ("ray", "local")}
    assert len(got["ray"]) == 8
    assert sweep.comparable(got["ray"]) == sweep.comparable(got["local"])
    assert (tmp_path / "ray" / "summary.md").read_text() == (
        tmp_path / "local" / "summary.md").read_text()


def test_an_unreachable_ray_cluster_is_named_in_one_line(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "uavtrack.cli", "sweep", str(_short(tmp_path, "a")), "--seeds",
         "0", "--out", str(tmp_path / "o"), "--ray", "127.0.0.1:1"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert out.returncode == 2, out.stderr[-2000:]
    assert out.stderr.strip().splitlines()[-1].startswith(
        "uavtrack: error: --ray 127.0.0.1:1: cannot join the Ray cluster")


def test_the_summary_measures_every_policy_against_the_clairvoyant_limit():
    records = [
        _rec("s1", "passive", 0, 12), _rec("s1", "strategy", 0, 6), _rec("s1", "clairvoyant", 0, 4),
        _rec("s1", "passive", 1, 8), _rec("s1", "strategy", 1, 4), _rec("s1", "clairvoyant", 1, 2),
    ]  # fmt: skip
    s = summarise(records)
    e = s["families"]["all"]["policies"]
    assert e["strategy"]["limit_gap"] == pytest.approx(2.0)  # (6 - 4 + 4 - 2) / 2
    assert e["strategy"]["limit_ratio"] == pytest.approx(10 / 6)
    assert e["passive"]["limit_gap"] == pytest.approx(7.0) and "limit_gap" not in e["clairvoyant"]
    text = format_summary(s)
    assert "| strategy | 2 | 1 | 5.0 | 0.50 [0.50, 0.50] | +2.0 | 1.67 [" in text
    assert "| clairvoyant | 2 | 1 | 3.0 |" in text and "| — | — |" in text
    plain = format_summary(summarise([r for r in records if r["policy"] != "clairvoyant"]))
    assert "gap to clairvoyant" not in plain


def test_the_summary_sets_each_policy_above_the_reach_bound():
    def rec(policy, seed, loss, unreachable):
        return {**_rec("s1", policy, seed, loss), "total_unreachable": unreachable}

    records = [rec("passive", 0, 20, 4), rec("strategy", 0, 10, 4),
               rec("passive", 1, 12, 8), rec("strategy", 1, 9, 7)]  # fmt: skip
    e = summarise(records)["families"]["all"]["policies"]["strategy"]
    # Above the bound: (10 - 4) + (9 - 7) = 8 against (20 - 4) + (12 - 8) = 20, while the plain
    # ratio is 19 / 32.
    assert e["above_ratio"] == pytest.approx(8 / 20)
    assert e["ratio"] == pytest.approx(19 / 32)
    assert e["mean_unreachable"] == pytest.approx(5.5)
    text = format_summary(summarise(records))
    assert "| strategy | 2 | 1 | 9.5 | 0.59 [" in text and "| 5.5 | 0.40 [" in text
    assert "| passive | 2 | 1 | 16.0 | — | 6.0 | — |" in text
    # One record without the field (written before it existed): that policy's mean is n/a and
    # its ratio is over the one pair that has the bound on both sides, 6 / 16.
    old = records[:3] + [_rec("s1", "strategy", 1, 9)]
    e = summarise(old)["families"]["all"]["policies"]["strategy"]
    assert e["mean_unreachable"] is None and e["above_ratio"] == pytest.approx(6 / 16)
    assert "| strategy | 2 | 1 | 9.5 | 0.59 [0.50, 0.75] | n/a | 0.38 [" in format_summary(summarise(old))
    # No record with it: no bound columns at all.
    plain = summarise([{k: v for k, v in r.items() if k != "total_unreachable"} for r in records])
    assert "above_ratio" not in plain["families"]["all"]["policies"]["strategy"]
    assert "unreachable per run" not in format_summary(plain)


def test_a_file_named_twice_is_one_cell_and_is_run_once(tmp_path, monkeypatch):
    a = _short(tmp_path, "a")
    files = sweep.scenario_files([tmp_path, a, Path(str(a.resolve()))])  # the folder holds a.yaml
    assert [f.name for f in files] == ["a"]
    cells = sweep.plan_cells(files, ["passive"], [0, 0, 1])
    assert [c.seed for c in cells] == [0, 1]


def test_a_record_whose_newline_was_not_written_is_kept_and_its_line_ended(tmp_path):
    path = tmp_path / sweep.RECORDS
    good = json.dumps(_rec("s", "passive", 0, 3))
    path.write_text(good + "\n" + json.dumps(_rec("s", "passive", 1, 4)))
    records = sweep.read_records(path)
    assert [r["seed"] for r in records] == [0, 1] and path.read_text().endswith("}\n")
    sweep.RecordFile(path).append(_rec("s", "passive", 2, 5))
    assert [r["seed"] for r in sweep.read_records(path)] == [0, 1, 2]


def test_a_retrained_policy_file_is_a_new_cell(tmp_path, monkeypatch):
    """The key holds a learned policy's file by its SHA-256: records of an older file are not
    reused for a new one."""
    import shutil

    from uavtrack import policy_io

    shipped = ROOT / "configs" / "policies" / "scenario1_iql.json"
    mine = tmp_path / "policies"
    mine.mkdir()
    shutil.copy(shipped, mine / shipped.name)
    monkeypatch.setattr(policy_io, "POLICY_DIR", mine)
    files = sweep.scenario_files([ROOT / "configs" / "scenario1.yaml"])
    before = sweep.plan_cells(files, ["iql", "passive"], [0])
    data = json.loads((mine / shipped.name).read_text())
    data["training"]["note"] = "retrained"
    (mine / shipped.name).write_text(json.dumps(data))
    after = sweep.plan_cells(files, ["iql", "passive"], [0])
    assert before[0].key != after[0].key and before[1].key == after[1].key
    assert before[1].policy_sha256 == ""  # passive has no file


def test_a_run_that_fails_is_named_and_the_finished_ones_kept(tmp_path, monkeypatch):
    cells = _cells(tmp_path, seeds=(0,))
    real = sweep.run_cell

    def fail_on_b(cell):
        if cell.scenario.name == "b" and cell.policy == "strategy":
            raise ValueError("a bug")
        return real(cell)

    monkeypatch.setattr(sweep, "run_cell", fail_on_b)
    with pytest.raises(sweep.RunFailed, match=r"the run of b \(.*b\.yaml\) with strategy, seed 0,"
                                              r" failed: ValueError: a bug"):  # fmt: skip
        sweep.run_sweep(cells, tmp_path / "out", jobs=1, progress=False)
    kept = sweep.read_records(tmp_path / "out" / sweep.RECORDS)
    assert [(r["scenario"], r["policy"]) for r in kept] == [
        ("a", "passive"), ("a", "strategy"), ("b", "passive")]


def test_over_several_scenarios_the_interval_resamples_scenarios_first():
    """Two scenarios, five seeds each, every seed alike within its scenario (ratios 0.1 and 1):
    resampling scenarios gives 0.1, 0.55 or 1, so the interval is [0.1, 1]. Resampling the ten
    runs as if independent would give about [0.28, 0.82], too narrow for two scenarios."""
    rng = np.random.default_rng(5)
    p, b = [1.0] * 5 + [10.0] * 5, [10.0] * 10
    r, lo, hi = ratio_interval(p, b, rng, ["s1"] * 5 + ["s2"] * 5)
    assert r == pytest.approx(0.55) and lo == pytest.approx(0.1) and hi == pytest.approx(1.0)
    _, naive_lo, naive_hi = ratio_interval(p, b, np.random.default_rng(5))
    assert 0.2 < naive_lo < 0.4 and 0.7 < naive_hi < 0.9


def test_a_policy_interval_does_not_depend_on_the_other_policies_swept():
    base = [_rec(s, pol, seed, loss) for s, pol, seed, loss in [
        ("s1", "passive", 0, 10), ("s1", "strategy", 0, 3), ("s1", "passive", 1, 10),
        ("s1", "strategy", 1, 9), ("s2", "passive", 0, 8), ("s2", "strategy", 0, 8)]]  # fmt: skip
    more = base + [_rec("s1", "iql", 0, 4), _rec("s1", "iql", 1, 4)]
    one, two = summarise(base), summarise(more)
    for fam in ("f", "all"):
        assert one["families"][fam]["policies"]["strategy"] == (
            two["families"][fam]["policies"]["strategy"])


def test_summary_command_summarises_several_sweeps_together(tmp_path, capsys):
    """A sweep of passive and strategy, and one of the clairvoyant reference on one of the two
    seeds: `uavtrack summary` pairs the reference with the others where it ran."""
    from uavtrack.cli import main

    a, b = tmp_path / "all", tmp_path / "limit"
    a.mkdir()
    b.mkdir()
    rows = [_rec("s1", "passive", 0, 10), _rec("s1", "strategy", 0, 6),
            _rec("s1", "passive", 1, 12), _rec("s1", "strategy", 1, 8)]  # fmt: skip
    (a / "records.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (b / "records.jsonl").write_text(json.dumps(_rec("s1", "clairvoyant", 1, 4)) + "\n")
    out = tmp_path / "sum.md"
    assert main(["summary", str(a), str(b), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert out.read_text() == text
    row = next(line for line in text.splitlines() if line.startswith("| strategy |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # Strategy against passive over both seeds: 14 / 22; against the limit on seed 1 only:
    # gap 8 - 4 = +4.0, ratio 8 / 4 = 2.00.
    assert cells[:4] == ["strategy", "2", "1", "7.0"]
    assert cells[4].startswith("0.64 ")
    assert cells[5] == "+4.0" and cells[6].startswith("2.00")
    assert main(["summary", str(a), "--baseline", "route-oracle"]) == 2
    assert "--baseline route-oracle: no run of it in the records" in capsys.readouterr().err
    assert main(["summary", str(tmp_path)]) == 2
    assert "no records.jsonl (not a sweep's --out folder)" in capsys.readouterr().err


def test_a_record_names_its_file_relative_to_the_working_folder_when_it_lies_there(
    tmp_path, monkeypatch,
):
    from uavtrack.sweep import shown_path

    monkeypatch.chdir(tmp_path)
    assert shown_path(str(tmp_path / "scen" / "a.yaml")) == "scen/a.yaml"
    assert shown_path("scen/a.yaml") == "scen/a.yaml"  # as given
    outside = str(tmp_path.parent / "elsewhere.yaml")
    assert shown_path(outside) == outside  # no relative path can name it: kept whole


def test_a_given_policy_file_flies_every_scenario_and_is_named_in_each_record(tmp_path):
    """``--policy-file``: the learned policies and their controls fly it on every scenario (a
    policy for any map); the cell keys it by its SHA-256 and each record names it."""
    import hashlib

    from planner.config import scenario_from_mapping
    from planner.learn.training import train

    data = yaml.safe_load((ROOT / "configs" / "scenario1.yaml").read_text())
    trained = train(scenario_from_mapping(data, "s1"), "nashq", cycles=1, steps=3, seed=0,
                    sigma=0.6, gamma=0.9, epsilon0=0.1, general=True)  # fmt: skip
    given = tmp_path / "any.json"
    given.write_text(json.dumps(trained.policy.to_json(None, {})), encoding="utf-8")
    sha = hashlib.sha256(given.read_bytes()).hexdigest()
    files = sweep.scenario_files([_short(tmp_path, "a", steps=3), _short(tmp_path, "b", steps=3,
                                  source="scenario2")])  # fmt: skip
    cells = sweep.plan_cells(files, ["nashq", "nashq-random", "passive"], [0], policy_file=given)
    by = {(c.scenario.name, c.policy): c for c in cells}
    for name in ("a", "b"):
        for policy in ("nashq", "nashq-random"):
            assert by[name, policy].policy_file == str(given)
            assert by[name, policy].policy_sha256 == sha
        assert by[name, "passive"].policy_file == "" == by[name, "passive"].policy_sha256
    record = sweep.run_cell(by["b", "nashq"])
    assert record["policy_file"] == str(given) and record["policy_sha256"] == sha
    assert "policy_file" not in sweep.run_cell(by["b", "passive"])
    # Without the flag a shipped scenario flies its own file, named in the record.
    own = sweep.plan_cells(sweep.scenario_files([ROOT / "configs" / "scenario1.yaml"]),
                           ["iql"], [0], steps=2)  # fmt: skip
    assert sweep.run_cell(own[0])["policy_file"] == "configs/policies/scenario1_iql.json"
    # A map's file on another scenario is refused before anything runs.
    with pytest.raises(Exception, match="trained for scenario 'scenario1'"):
        sweep.plan_cells(files[1:], ["iql"], [0],
                         policy_file=ROOT / "configs" / "policies" / "scenario1_iql.json")


def test_a_policy_file_for_no_or_two_kinds_of_learned_policy_is_refused(tmp_path):
    a = _short(tmp_path, "a")
    pf = str(ROOT / "configs" / "policies" / "scenario1_nashq.json")
    for policies, message in [
        ("passive,strategy", "--policy-file: no learned policy"),
        ("passive,nashq,iql", "--policy-file: one file cannot fly iql and nashq"),
    ]:
        out = subprocess.run(
            [sys.executable, "-m", "uavtrack.cli", "sweep", str(a), "--policies", policies,
             "--policy-file", pf, "--out", str(tmp_path / "o")],
            capture_output=True, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
        assert out.returncode == 2, out.stderr
        assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr, out.stderr


def test_a_policy_file_changed_after_planning_is_not_flown_under_the_old_hash(tmp_path):
    import shutil

    given = tmp_path / "mine.json"
    shutil.copy(ROOT / "configs" / "policies" / "scenario1_iql.json", given)
    files = sweep.scenario_files([ROOT / "configs" / "scenario1.yaml"])
    (cell,) = sweep.plan_cells(files, ["iql"], [0], steps=2, policy_file=given)
    assert cell.policy_file == str(given.resolve())
    data = json.loads(given.read_text())
    data["training"]["note"] = "retrained"
    given.write_text(json.dumps(data))
    with pytest.raises(ConfigError, match="changed since the sweep was planned"):
        sweep.run_cell(cell)


def test_a_policy_with_settings_is_a_policy_of_its_own_and_flies_those_settings(tmp_path):
    from planner.sim.metrics import run_metrics
    from planner.sim.simulator import Simulator
    from planner.tactics.lookahead import LookaheadPolicy
    from planner.tactics.strategy_policy import StrategyPolicy

    a = _short(tmp_path, "a")
    out = tmp_path / "out"
    args = [sys.executable, "-m", "uavtrack.cli", "sweep", str(a), "--seeds", "0", "--jobs", "1",
            "--out", str(out)]  # fmt: skip
    first = subprocess.run(
        [*args, "--policies", "passive,lookahead,lookahead:horizon_steps=5:samples=04",
         "--baseline", "lookahead:samples=4:horizon_steps=5"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert first.returncode == 0, first.stderr
    records = {r["policy"]: r for r in sweep.read_records(out / sweep.RECORDS)}
    assert set(records) == {"passive", "lookahead", "lookahead:horizon_steps=5:samples=4"}
    # The variant's record is the run of a look-ahead built with those settings by hand.
    scenario = sweep._scenario(sweep.scenario_files([a])[0])
    by_hand = LookaheadPolicy(horizon_steps=5, samples=4, strategy=StrategyPolicy())
    expected = run_metrics(Simulator(scenario).run(by_hand, 0)).to_json()
    variant = records["lookahead:horizon_steps=5:samples=4"]
    assert variant["min_uav_separation_m"] == expected["min_uav_separation_m"]
    assert variant["min_uav_separation_m"] != records["lookahead"]["min_uav_separation_m"]
    # The baseline, written in another order, is the variant: its ratio column.
    summary = (out / "summary.md").read_text()
    assert "ratio to lookahead:horizon_steps=5:samples=4 [95 %]" in summary
    # The same settings written another way are the same cells: nothing runs again.
    again = subprocess.run(
        [*args, "--policies", "lookahead:samples=4:horizon_steps=05,passive"],
        capture_output=True, text=True, cwd=ROOT, timeout=300,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert "2 of 2 runs already recorded" in again.stderr
    assert len(sweep.read_records(out / sweep.RECORDS)) == 3


def test_a_bad_policy_setting_is_refused_in_one_line_before_any_run(tmp_path):
    a = _short(tmp_path, "a")
    for policies, baseline, message in [
        ("passive,lookahead:horizon=3", "passive", "lookahead:horizon=3: unknown setting"),
        ("passive,strategy:samples=3", "passive", "samples is not a setting of strategy"),
        ("passive,lookahead:samples=0", "passive", "samples: expected a whole number >= 1"),
        ("lookahead:samples=3,lookahead:samples=03", "lookahead:samples=3", "listed twice"),
        ("passive,lookahead:samples=3", "lookahead:samples=4", "not among --policies"),
        ("passive,lookahead,lookahead:line_of_sight=false:samples=24", "passive", None),
    ]:
        out = subprocess.run(
            [sys.executable, "-m", "uavtrack.cli", "sweep", str(a), "--policies", policies,
             "--baseline", baseline, "--seeds", "0", "--out", str(tmp_path / "o")],
            capture_output=True, text=True, cwd=ROOT, timeout=120,
        )  # fmt: skip
        if message is None:  # settings equal to the defaults are still a variant: it runs
            assert out.returncode == 0, out.stderr
            continue
        assert out.returncode == 2, (policies, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1 and message in out.stderr, out.stderr
        assert not (tmp_path / "o" / sweep.RECORDS).exists()
    records = sweep.read_records(tmp_path / "o" / sweep.RECORDS)
    by = {r["policy"]: r for r in records}
    # A look-ahead whose settings are its defaults flies the look-ahead: the same record.
    same = by["lookahead:line_of_sight=false:samples=24"]
    assert same["min_uav_separation_m"] == by["lookahead"]["min_uav_separation_m"]
    assert same["tracking_loss"] == by["lookahead"]["tracking_loss"]


def test_planned_cells_name_each_variant_by_its_canonical_spec(tmp_path):
    files = sweep.scenario_files([_short(tmp_path, "a")])
    cells = sweep.plan_cells(
        files, ["passive", "lookahead:samples=08:line_of_sight=on", "lookahead:samples=8"], [0]
    )
    assert [c.policy for c in cells] == [
        "passive", "lookahead:line_of_sight=true:samples=8", "lookahead:samples=8"
    ]  # fmt: skip
    # The same variant written twice is one cell.
    twice = sweep.plan_cells(files, ["lookahead:samples=8", "lookahead:samples=008"], [0, 1])
    assert [(c.policy, c.seed) for c in twice] == [("lookahead:samples=8", 0),
                                                   ("lookahead:samples=8", 1)]  # fmt: skip
