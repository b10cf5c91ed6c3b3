"""Faults in flight, injected by sitl-mock (loss, latency, cuts) or by killing a process, on the
whole multi-process stack in lockstep."""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import time
from pathlib import Path

import pytest

from uavtrack.demo import Component, run_stack, stop_all
from uavtrack.link.signing import write_key

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = [pytest.mark.integration, pytest.mark.realclock]

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scenario1.yaml"
PY = sys.executable


@pytest.fixture
def run_with(tmp_path: Path, port_offset: int, scenario_with_link):
    """``run(faults, steps)``: the whole stack on scenario 1 (strategy, seed 0) with ``faults``
    on the mock's links."""

    def run(faults: list[dict], steps: int) -> dict:
        config = scenario_with_link({"faults": faults}, name="faulty.yaml")
        return run_stack(config, "strategy", 0, tmp_path / "stack", steps=steps,
                         port_offset=port_offset, progress=None)  # fmt: skip

    return run


def _lines(path: Path) -> str:
    return path.read_text(errors="replace") if path.exists() else ""


def test_run_completes_under_loss_and_latency(run_with):
    result = run_with([{"link": "all", "loss": 0.3, "latency_ms": 300}], 15)
    assert result["complete"] and result["steps_done"] == 15
    assert sum(v["fault_dropped"] for v in result["links"].values()) > 100
    # A lost setpoint does not let a UAV fly a step on a stale heading: the step waits for it.
    assert result["acks_without_setpoint"] > 0
    assert result["min_uav_separation_m"] >= 5.0
    assert result["min_obstacle_clearance_m"] >= 5.0


def test_groundstation_link_lost_companions_search_then_resume(tmp_path, run_with):
    cut = {"link": "groundstation", "cut_at_s": 6, "cut_for_s": 8}
    result = run_with([cut], 22)
    assert result["complete"]
    log = _lines(tmp_path / "stack" / "companion1.log")
    assert "tracks stale" in log and "searching around the predicted position" in log
    assert "tracks are back" in log
    stale_steps = [int(line.split("step ")[1].split(":")[0]) for line in log.splitlines()
                   if "state search" in line]  # fmt: skip
    # Stale 3 s after the cut at 6 s; fresh again once the link is back at 14 s.
    assert stale_steps and min(stale_steps) >= 9 and max(stale_steps) <= 15


def test_autopilot_link_lost_failsafe_then_companion_reengages(tmp_path, run_with):
    cut = {"link": "vehicle2", "cut_at_s": 5, "cut_for_s": 6}
    result = run_with([cut], 30)
    assert result["complete"]
    mock_log = _lines(tmp_path / "stack" / "sitl-mock.log")
    assert "vehicle 2: Failsafe:" in mock_log
    comp = _lines(tmp_path / "stack" / "companion2.log")
    assert "engaging it again" in comp
    # The silence is noticed, with what the link saw meanwhile (the cut drops everything).
    silent = re.search(r"vehicle 2 silent for \d+ s; (.*); still sending", comp)
    assert silent, comp[-3000:]
    assert silent.group(1).startswith("nothing at all arrives on udpin://127.0.0.1:")
    assert comp.index("vehicle 2 silent for") < comp.index("vehicle 2 heard again")
    # The vehicle's HEARTBEAT goes out every world second, so the companion sees the hold mode
    # as soon as the link is back (world time 11 s), not after many fast lockstep steps.
    assert comp.index("engaging it again") < comp.index(" step 12:")
    # Back in offboard after the fault, then handed back in HOLD at the end of the run.
    assert result["vehicles"]["2"]["armed"] and result["vehicles"]["2"]["mode"] == "hold"
    assert result["vehicles"]["2"]["failsafe"] is None


def test_killed_companion_loiters_others_replan_and_it_rejoins(tmp_path, port_offset, wait_for_text):
    key = tmp_path / "k"
    write_key(key)
    common = ["--config", str(CONFIG), "--port-offset", str(port_offset), "--signing-key",
              str(key)]  # fmt: skip
    out = tmp_path / "stack"
    out.mkdir()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    gs = Component("groundstation", [PY, "-m", "groundstation.cli", *common], out / "gs.log")
    comps = {
        s: Component(f"companion {s}",
                     [PY, "-m", "companion.cli", "--sysid", str(s), "--policy", "strategy",
                      "--auto-engage", *common],
                     out / f"c{s}.log")
        for s in (1, 2, 3, 4)
    }  # fmt: skip
    # 80 of the scenario's 160 steps: the companion is back by step ~30 even on a loaded machine.
    mock = Component("sitl-mock", [PY, "-m", "sitl_mock.cli", *common, "--steps", "80", "--out",
                                   str(out)], out / "mock.log")  # fmt: skip
    procs = [gs, *comps.values(), mock]

    def alive() -> bool:  # everything but the companion this test kills runs on
        return all(c.returncode() in (None, 0) or c.name == "companion 2" for c in procs)

    try:
        gs.start(env)
        wait_for_text(gs.log_path, "listening", 60, alive)
        for c in [*comps.values(), mock]:
            c.start(env)
        wait_for_text(comps[2].log_path, " step 5:", 120, alive)
        assert comps[2].process is not None
        os.kill(comps[2].process.pid, signal.SIGKILL)
        t_kill = time.monotonic()
        wait_for_text(comps[1].log_path, "teammate 2 left the plan", 30, alive)
        assert time.monotonic() - t_kill < 10.0
        wait_for_text(mock.log_path, "vehicle 2: Failsafe:", 30, alive)
        restarted = Component("companion 2", comps[2].argv, out / "c2_restarted.log")
        procs.append(restarted)
        restarted.start(env)
        wait_for_text(comps[1].log_path, "teammate 2 is back in the plan", 60, alive)
        assert mock.process is not None
        mock.process.wait(300)
    finally:
        stop_all(procs)
    assert mock.returncode() == 0
    result = json.loads((out / "result.json").read_text())
    assert result["complete"]
    assert any(d["participant"] == "companion 2" for d in result["dropped_participants"])
    # Back in offboard after the fault, then handed back in HOLD at the end of the run.
    assert result["vehicles"]["2"]["armed"] and result["vehicles"]["2"]["mode"] == "hold"
    assert result["min_uav_separation_m"] >= 5.0
    assert "engaged (armed, in the air, in OFFBOARD)" in _lines(out / "c2_restarted.log")


def test_cut_and_loss_flags_parse_or_are_refused():
    """sitl-mock's --cut / --loss / --latency-ms flags: good ones become fault specs, bad ones a
    one-line usage error (no flight starts)."""
    from sitl_mock.cli import _faults_from_flags, build_parser
    from uavtrack.service import UsageError

    def faults(*argv: str):
        return _faults_from_flags(build_parser().parse_args(["--config", str(CONFIG), *argv]))

    (cut,) = faults("--cut", "groundstation@30+10")
    assert (cut.link, cut.cut_at_s, cut.cut_for_s) == ("groundstation", 30.0, 10.0)
    (cut,) = faults("--cut", "vehicle2@5")
    assert (cut.cut_at_s, cut.cut_for_s) == (5.0, float("inf"))
    (noisy,) = faults("--loss", "0.2", "--latency-ms", "200")
    assert (noisy.link, noisy.loss, noisy.latency_ms) == ("all", 0.2, 200.0)
    for bad, message in (
        (["--cut", "groundstation@30+0"], "more than 0 s"),
        (["--cut", "groundstation@1.2.3"], "bad number"),
        (["--cut", "nowhere@30"], "expected LINK@T"),
        (["--loss", "1"], "must be in [0, 1)"),
    ):
        with pytest.raises(UsageError, match=re.escape(message)):
            faults(*bad)
