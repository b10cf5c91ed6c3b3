"""Real vehicles tick for nobody: on a real clock the companions decide on their own clocks and
the team agrees only through the global frame.

sitl-mock on its real clock behaves as real vehicles do: no lockstep ticks, and each vehicle's
LOCAL_POSITION_NED is relative to its own start. The ground station builds the team picture
from what each companion reports of itself (its vehicle's GLOBAL_POSITION_INT through the
datum). The test listens as a third team member and checks the picture against the mock's own
record of where the vehicles were.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from uavtrack.link import ids
from uavtrack.link.dialect import load

pytestmark = [pytest.mark.integration, pytest.mark.realclock]

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
MAV = load()
STEPS = 15


def test_free_running_companions_fly_on_the_teams_global_frame(
    tmp_path, port_offset, small_mapping, write_config, stop, wait_for_text
):
    third = dict(small_mapping["uavs"][0], id=3, position_m=[20, 60])
    small_mapping["uavs"].append(third)  # flown by nobody: the test listens as its companion
    config = write_config(small_mapping)
    common = ["--config", str(config), "--port-offset", str(port_offset)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    out = tmp_path / "out"
    procs: dict[str, subprocess.Popen[bytes]] = {}
    logs = {name: tmp_path / f"{name}.log" for name in ("gs", "c1", "c2", "mock")}

    def start(name: str, argv: list[str]) -> None:
        procs[name] = subprocess.Popen([PY, "-m", *argv], stdout=logs[name].open("wb"),
                                       stderr=subprocess.STDOUT, cwd=ROOT, env=env)  # fmt: skip

    listener = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    listener.bind(("127.0.0.1", 0))
    listener.settimeout(0.1)
    gs_addr = ("127.0.0.1", 14570 + port_offset)
    packer = MAV.MAVLink(None, 3, ids.COMPANION_COMPID)
    parser = MAV.MAVLink(None)
    pictures: list[tuple[int, int, float, float, int]] = []
    try:
        start("gs", ["groundstation.cli", *common, "--keep-running"])
        wait_for_text(logs["gs"], "listening", 30, lambda: procs["gs"].poll() is None)
        for s in (1, 2):
            start(f"c{s}", ["companion.cli", "--sysid", str(s), "--auto-engage", *common])
        start("mock", ["sitl_mock.cli", *common, "--clock", "realtime", "--steps", str(STEPS),
                       "--out", str(out)])  # fmt: skip
        hb = MAV.MAVLink_heartbeat_message(ids.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 0, 4, 3)
        deadline = time.monotonic() + STEPS + 60
        beat = 0.0
        while procs["mock"].poll() is None:
            assert time.monotonic() < deadline, "the mock's run did not end"
            if time.monotonic() - beat > 0.5:
                listener.sendto(hb.pack(packer), gs_addr)
                beat = time.monotonic()
            try:
                data, _ = listener.recvfrom(65536)
            except TimeoutError:
                continue
            for m in parser.parse_buffer(data) or []:
                if m.get_type() == "UAVTRACK_TEAM_MEMBER":
                    pictures.append((int(m.time_usec), int(m.member_sysid), m.north, m.east,
                                     int(m.status)))  # fmt: skip
        assert procs["mock"].returncode == 0
    finally:
        listener.close()
        for p in procs.values():
            stop(p)
    result = json.loads((out / "result.json").read_text())
    positions = np.array(result["decision_positions_m"])  # (steps + 1, N, 2), at whole seconds
    c1 = logs["c1"].read_text()
    assert "the world announces its steps" not in c1  # nothing ticked: free-running
    # The ground station's progress on a real clock, every 10 s: the team as it is (UAVs 1 and
    # 2 report poses; the test, as companion 3, only listens).
    assert re.search(r"team picture of 2 reported members; 3 companions heard; \d+ tracks sent",
                     logs["gs"].read_text())  # fmt: skip
    assert "engaged (armed, in the air, in OFFBOARD)" in c1
    planned = [line for line in c1.splitlines() if ": state " in line and "no-track" not in line]
    assert len(planned) >= STEPS // 2, c1[-3000:]  # it planned on the tracks, about once a second
    # Where each vehicle was, by an independent path: its own LOCAL_POSITION_NED (relative to
    # its start, as the mock logged it) plus that start, no datum and no pymap3d.
    from pymavlink import mavutil

    starts = {u["id"]: u["position_m"] for u in small_mapping["uavs"]}
    local: dict[tuple[int, int], tuple[float, float]] = {}
    raw_north: dict[int, list[float]] = {}
    tlog = mavutil.mavlink_connection(str(out / "sitl-mock.tlog"))
    while (m := tlog.recv_match(type="LOCAL_POSITION_NED")) is not None:
        s = m.get_srcSystem()
        local[(s, int(m.time_boot_ms))] = (starts[s][0] + m.y, starts[s][1] + m.x)
        raw_north.setdefault(s, []).append(m.x)
    # The team picture, from the companions' own reports: each vehicle is where its local frame
    # and start put it, to the centimetre GLOBAL_POSITION_INT keeps (1e-7 degrees).
    checked = 0
    for usec, sysid, north, east, status in pictures:
        assert sysid in (1, 2), sysid  # nobody reports for UAV 3
        truth = local.get((sysid, usec // 1000))
        if truth is None:
            continue
        assert abs(east - truth[0]) < 0.03 and abs(north - truth[1]) < 0.03, (usec, sysid)
        assert status & 4  # its companion is heard
        checked += 1
    assert checked >= STEPS, checked  # about one picture a second of each vehicle
    # Their local frames differ (each from its own start), so they could agree only through the
    # global frame: UAV 2 starts 100 m north of the datum and 80 m north of UAV 1, yet both
    # begin near local north 0.
    assert abs(raw_north[1][0]) < 1.0 and abs(raw_north[2][0]) < 1.0
    # They flew: the picture is not of parked vehicles.
    moved = np.hypot(*(positions[-1] - positions[0]).T)
    assert (moved[:2] > 10.0).all(), moved
