"""The whole stack as separate OS processes over loopback UDP (real MAVLink 2 frames).

The agreement tests are the strongest check of the MAVLink layer: for one seed the multi-process
lockstep run must give the in-process simulator's tracking loss per target and the same UAV
tracks (within 1 m; MAVLink carries float32, and planner/wire.py makes both sides see the same
float32 values, so in practice they are identical).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavtrack.config_io import load_scenario
from uavtrack.demo import run_stack
from planner.sim.metrics import run_metrics
from planner.sim.simulator import Simulator
from uavtrack.policy_io import open_policy

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]

PY = sys.executable


#: Agreement runs: long enough for the UAVs to turn, hand over and meet the obstacles' hulls.
AGREEMENT_STEPS = 40


def _in_process(config: Path, policy: str, seed: int, steps: int = AGREEMENT_STEPS):
    scenario = load_scenario(config)
    record = Simulator(scenario).run(open_policy(policy, scenario), seed, steps)
    metrics = run_metrics(record)
    return (
        [int(metrics.tracking_loss[t]) for t in record.target_ids],
        record.uav_position_m[:: scenario.time.substeps],
    )


def _children_of_offset(offset: int) -> list[int]:
    """PIDs of live stack processes started with this port offset."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().split()[2]
        except OSError:
            continue
        if state == "Z":
            continue
        text = [c.decode(errors="replace") for c in cmd]
        if "--port-offset" in text and text[text.index("--port-offset") + 1] == str(offset):
            if any(m in text for m in ("sitl_mock.cli", "groundstation.cli", "companion.cli")):
                pids.append(int(entry.name))
    return pids


def test_demo_scenario1_agrees_with_evaluate(tmp_path, port_offset):
    config = ROOT / "configs" / "scenario1.yaml"
    out = subprocess.run(
        [PY, "-m", "uavtrack.cli", "demo", str(config), "--policy", "strategy", "--seed", "3",
         "--steps", str(AGREEMENT_STEPS), "--port-offset", str(port_offset), "--out",
         str(tmp_path)],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-3000:]
    assert "agree" in out.stdout and "DISAGREE" not in out.stdout
    result = json.loads((tmp_path / "stack" / "result.json").read_text())
    loss, positions = _in_process(config, "strategy", 3)
    assert result["tracking_loss"] == loss
    stack_positions = np.array(result["decision_positions_m"])
    assert stack_positions.shape == positions.shape
    assert np.abs(stack_positions - positions).max() <= 1.0
    # The UAVs flew (not a run of parked vehicles that trivially agree): 40 steps at 1.5 m/s
    # are 60 m each; turning shortens a step's chord a little.
    flown = np.linalg.norm(np.diff(stack_positions, axis=0), axis=2).sum(axis=0)
    assert flown.min() > 50.0
    assert result["dropped_participants"] == []
    tlog = tmp_path / "stack" / "sitl-mock.tlog"
    assert tlog.stat().st_size > 10_000
    assert (tmp_path / "scenario1_strategy_seed3_trajectories.png").stat().st_size > 0
    assert _children_of_offset(port_offset) == []


def test_stack_scenario2_learned_policy_agrees(tmp_path, port_offset):
    config = ROOT / "configs" / "scenario2.yaml"
    result = run_stack(config, "nashq", 1, tmp_path, steps=AGREEMENT_STEPS,
                       port_offset=port_offset, progress=None)  # fmt: skip
    loss, positions = _in_process(config, "nashq", 1)
    assert result["tracking_loss"] == loss
    assert np.abs(np.array(result["decision_positions_m"]) - positions).max() <= 1.0
    assert result["steps"] == AGREEMENT_STEPS and len(loss) == 2
    # Each companion logged one line per decision.
    lines = (tmp_path / "companion3.log").read_text().splitlines()
    assert sum(" step " in line and "action" in line for line in lines) == AGREEMENT_STEPS


def _scenario2_agreement(policy: str, tmp_path, port_offset, steps: int = 20):
    """Scenario 2, seed 1, ``steps`` steps through the stack with ``policy``: asserts the same
    tracking loss per target as in-process, and returns how far the stack's UAV tracks are from
    the in-process ones and how far those are from the strategy policy's (m)."""
    config = ROOT / "configs" / "scenario2.yaml"
    result = run_stack(config, policy, 1, tmp_path, steps=steps, port_offset=port_offset,
                       progress=None)  # fmt: skip
    loss, positions = _in_process(config, policy, 1, steps)
    assert result["tracking_loss"] == loss
    gap = float(np.abs(np.array(result["decision_positions_m"]) - positions).max())
    _, strategy_positions = _in_process(config, "strategy", 1, steps)
    return gap, float(np.abs(strategy_positions - positions).max())


def test_stack_scenario2_joint_learned_policy_agrees(tmp_path, port_offset):
    """The companions fly the shipped Nash-Q over the team's choices (scenario 2 has no file of
    its own: the general one) and agree with the in-process run. On this seed the learned table
    leaves the strategy's choice at one step only (the general table mostly keeps it on the
    paper's maps: docs/results.md), so the check against the strategy's run is tight."""
    gap, apart = _scenario2_agreement("nashq-joint", tmp_path, port_offset)
    assert gap <= 0.05 < 0.5 < apart
    log = (tmp_path / "companion1.log").read_text()
    assert "policy nashq-joint" in log
    import re

    states = set(re.findall(r"step \d+: state (\S+),", log))
    assert states and states <= {"green", "red", "yellow"}, states


def test_stack_scenario2_lookahead_agrees(tmp_path, port_offset):
    """Each companion plans the whole team's look-ahead from what it hears and flies its own
    part: the same joint plan as in-process, where it already differs from the strategy's."""
    gap, apart = _scenario2_agreement("lookahead", tmp_path, port_offset)
    assert gap <= 1.0 and apart > 5.0
    # Each companion tells the GCS (a STATUSTEXT its autopilot routes there) when its state or
    # target changes, not every step: the changes in its own log, in order, once each.
    import re

    mock_log = (tmp_path / "sitl-mock.log").read_text()
    for sysid in (1, 2, 3, 4):
        steps_seen = re.findall(r"step \d+: state (\S+), action \S+ deg, target (\S+),",
                                (tmp_path / f"companion{sysid}.log").read_text())  # fmt: skip
        # The look-ahead's own plan (not "passive": the companion reads the policy's record).
        assert {state for state, _ in steps_seen} <= {"green", "red", "yellow"}, steps_seen
        changes = [p for k, p in enumerate(steps_seen) if k == 0 or p != steps_seen[k - 1]]
        said = re.findall(rf"companion {sysid} says: uavtrack {sysid}: (\S+), target (\S+)",
                          mock_log)  # fmt: skip
        assert said == changes and len(said) < len(steps_seen), (sysid, said, changes)


def test_tlog_reads_back_with_pymavlink(tmp_path, port_offset):
    config = ROOT / "configs" / "scenario1.yaml"
    run_stack(config, "passive", 0, tmp_path, steps=5, port_offset=port_offset, progress=None)
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tmp_path / "sitl-mock.tlog"))
    kinds: dict[str, int] = {}
    last_t = 0.0
    while (msg := log.recv_match()) is not None:
        kinds[msg.get_type()] = kinds.get(msg.get_type(), 0) + 1
        assert msg._timestamp >= last_t - 1.0  # wall-clock stamps, in order
        last_t = msg._timestamp
    for kind in ("HEARTBEAT", "GLOBAL_POSITION_INT", "SET_POSITION_TARGET_LOCAL_NED",
                 "COMMAND_ACK"):
        assert kinds.get(kind, 0) > 0, kinds


def _start_demo(tmp_path: Path, port_offset: int, preexec) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [PY, "-m", "uavtrack.cli", "demo", str(ROOT / "configs" / "scenario1.yaml"),
         "--port-offset", str(port_offset), "--out", str(tmp_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        preexec_fn=preexec,
    )  # fmt: skip


def test_demo_reports_a_dead_companion_and_stops_the_rest(
    tmp_path, port_offset, wait_for_text, terminal_sigint
):
    demo = _start_demo(tmp_path, port_offset, terminal_sigint)
    try:
        wait_for_text(tmp_path / "stack" / "companion2.log", " step 3:", 120.0)
        victim = next(
            pid for pid in _children_of_offset(port_offset)
            if "--sysid\x002\x00" in Path(f"/proc/{pid}/cmdline").read_text()
        )  # fmt: skip
        os.kill(victim, signal.SIGKILL)
        _, err = demo.communicate(timeout=60)
    finally:
        demo.kill()
    assert demo.returncode == 1
    assert "companion 2 died" in err
    assert _children_of_offset(port_offset) == []


def test_demo_ctrl_c_stops_every_process(tmp_path, port_offset, wait_for_text, terminal_sigint):
    demo = _start_demo(tmp_path, port_offset, terminal_sigint)
    try:
        wait_for_text(tmp_path / "stack" / "companion2.log", " step 3:", 120.0)
        assert len(_children_of_offset(port_offset)) == 6  # mock, ground station, 4 companions
        demo.send_signal(signal.SIGINT)
        demo.communicate(timeout=60)
    finally:
        demo.kill()
    assert demo.returncode == 130
    assert _children_of_offset(port_offset) == []


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["companion", "--sysid", "9"], "--sysid 9: no such UAV"),
        (["companion", "--sysid", "1", "--policy", "nashq", "--policy-file", "nope.json"],
         "nope.json"),
        (["companion", "--sysid", "1", "--connect", "tcp://1.2.3.4"], "bad link address"),
        (["companion", "--sysid", "1", "--groundstation", "udpout://no.such.host.invalid:1"],
         "cannot resolve"),
        (["companion", "--sysid", "1", "--connect", "udpin://192.0.2.1:14540"],
         "cannot open udpin://192.0.2.1:14540"),
        (["sitl-mock", "--config", "configs/missing.yaml"], "no such file"),
        (["sitl-mock", "--config", "configs/scenario1.yaml", "--speed", "-1", "--clock", "fast"],
         "--speed must be > 0"),
        (["groundstation", "--config", "configs/scenario1.yaml", "--port-offset", "60000"],
         "outside 1..65535"),
    ],
)
def test_services_refuse_bad_input_in_one_line(argv, message, refused_in_one_line):
    module = {"companion": "companion.cli", "sitl-mock": "sitl_mock.cli",
              "groundstation": "groundstation.cli"}[argv[0]]  # fmt: skip
    out = subprocess.run(
        [PY, "-m", module, *argv[1:]], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    refused_in_one_line(out.stderr, message, out.returncode)


def test_port_in_use_is_reported(port_offset):
    import socket

    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 14560 + port_offset))  # the ground station's feed port
    try:
        out = subprocess.run(
            [PY, "-m", "groundstation.cli", "--config", "configs/scenario1.yaml",
             "--port-offset", str(port_offset)],
            capture_output=True, text=True, timeout=60, cwd=ROOT,
        )  # fmt: skip
    finally:
        sock.close()
    assert out.returncode == 2
    assert "cannot open udpin://127.0.0.1:" in out.stderr and "in use" in out.stderr


def test_ardupilot_vehicles_fly_the_stack_by_guided_change_heading(
    tmp_path, port_offset, scenario_with_link
):
    config = scenario_with_link({"autopilot": "ardupilot"}, name="ardu.yaml")
    result = run_stack(config, "strategy", 2, tmp_path / "stack", steps=40,
                       port_offset=port_offset, progress=None)  # fmt: skip
    scenario = load_scenario(config)
    record = Simulator(scenario).run(open_policy("strategy", scenario), 2, 40)
    positions = record.uav_position_m[:: scenario.time.substeps]
    assert np.abs(np.array(result["decision_positions_m"]) - positions).max() <= 1.0
    # Flown in GUIDED to the end, then handed back in LOITER by each companion.
    assert all(v["mode"] == "loiter" and v["armed"] for v in result["vehicles"].values())
    for s in (1, 2, 3, 4):
        log = (tmp_path / "stack" / f"companion{s}.log").read_text()
        assert "engaged (armed, in the air, in GUIDED)" in log
        assert "handed back in LOITER (accepted)" in log
    log = (tmp_path / "stack" / "companion1.log").read_text()
    assert "vehicle 1 heard (ArduPilot plane)" in log


def test_demo_names_a_taken_port_and_how_to_move(tmp_path, port_offset, refused_in_one_line):
    import socket

    link = load_scenario(ROOT / "configs" / "scenario1.yaml").link
    port = link.vehicle_port_base + 3 + port_offset
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))  # another program holds vehicle 3's port
    try:
        out = subprocess.run(
            [PY, "-m", "uavtrack.cli", "demo", "configs/scenario1.yaml", "--port-offset",
             str(port_offset), "--out", str(tmp_path)],
            capture_output=True, text=True, timeout=60, cwd=ROOT,
        )  # fmt: skip
    finally:
        sock.close()
    message = f"UDP port {port} (vehicle 3) is in use by another program; move the whole stack"
    refused_in_one_line(out.stderr, message, out.returncode)
    assert f"--port-offset K (now {port_offset})" in out.stderr
    assert not (tmp_path / "stack" / "result.json").exists()  # nothing was started
