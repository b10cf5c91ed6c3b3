"""Signed links against an attacker process of the test's own, and hostile input on every port.

The attacker knows the ports (PX4's layout is public) but not the key: it sends unsigned frames,
frames signed with a wrong key, and replays of genuine signed frames.
"""

from __future__ import annotations

import json
import os
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uavtrack.config_io import load_scenario
from uavtrack.link import ids
from uavtrack.link.dialect import load
from uavtrack.link.signing import Signing, read_key, write_key
from uavtrack.policy_io import open_policy
from planner.sim.simulator import Simulator

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scenario1.yaml"
MAV = load()
PY = sys.executable


def _packer(sysid, compid, key=None, link_id=0):
    packer = MAV.MAVLink(None, sysid, compid)
    if key is not None:
        Signing(key, link_id).prepare(packer)
    return packer


def _attack_frames(key_wrong: bytes) -> list[tuple[str, bytes]]:
    """Disarm, hold, setpoints, fake tracks and ticks: unsigned and signed with a wrong key."""
    frames = []
    for label, key in (("unsigned", None), ("forged", key_wrong)):
        for s in (1, 2, 3, 4):
            comp = _packer(s, ids.COMPANION_COMPID, key)
            gcs = _packer(255, 230, key)
            frames += [
                ("vehicle", MAV.MAVLink_command_long_message(s, 1, 400, 0, 0, 21196, 0, 0, 0, 0,
                                                             0).pack(gcs)),
                ("vehicle", MAV.MAVLink_command_long_message(s, 1, 176, 0, 1, 4, 3, 0, 0, 0,
                                                             0).pack(comp)),
                ("vehicle", MAV.MAVLink_set_position_target_local_ned_message(
                    0, s, 1, 1, 2503, 0, 0, 0, 0, 1.5, 0, 0, 0, 0, 3.0, 0).pack(comp)),
            ]  # fmt: skip
        gs = _packer(ids.GROUNDSTATION_SYSID, ids.GROUNDSTATION_COMPID, key)
        world = _packer(ids.WORLD_SYSID, ids.WORLD_COMPID, key)
        frames += [
            ("companion", MAV.MAVLink_uavtrack_track_message(
                10**9, 0, 1, 5.0, 5.0, 9.0, 9.0, [1.0] * 10).pack(gs)),
            ("feed", MAV.MAVLink_uavtrack_observation_message(
                10**9, 0, 0, 5.0, 5.0, 9.0, 9.0).pack(world)),
            ("feed", MAV.MAVLink_uavtrack_world_tick_message(10**9, 500, 500, 0).pack(world)),
            ("gs_companions", MAV.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(
                _packer(3, ids.COMPANION_COMPID, key))),
        ]  # fmt: skip
        del label
    return frames


def _ports(offset: int) -> dict[str, list[int]]:
    link = load_scenario(CONFIG).link
    return {
        "vehicle": [link.vehicle_port_base + s + offset for s in (1, 2, 3, 4)],
        "companion": [link.companion_port_base + s + offset for s in (1, 2, 3, 4)],
        "feed": [link.groundstation_port + offset],
        "gs_companions": [link.groundstation_companion_port + offset],
    }


def test_keygen_writes_a_private_32_byte_key(tmp_path):
    path = tmp_path / "k"
    out = subprocess.run([PY, "-m", "uavtrack.cli", "keygen", str(path)], capture_output=True,
                         text=True, cwd=ROOT)  # fmt: skip
    assert out.returncode == 0
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert len(read_key(path)) == 32
    again = subprocess.run([PY, "-m", "uavtrack.cli", "keygen", str(path)], capture_output=True,
                           text=True, cwd=ROOT)  # fmt: skip
    assert again.returncode == 2 and "not overwriting" in again.stderr


@pytest.mark.parametrize(
    ("content", "message"), [(b"abc", "wrong length"), (b"z" * 64, "not hex digits")]
)
def test_bad_key_files_are_refused_in_one_line(tmp_path, content, message, refused_in_one_line):
    bad = tmp_path / "bad.key"
    bad.write_bytes(content)
    for argv in (["sitl_mock.cli", "--config", str(CONFIG)],
                 ["companion.cli", "--sysid", "1"],
                 ["groundstation.cli", "--config", str(CONFIG)]):  # fmt: skip
        out = subprocess.run([PY, "-m", *argv, "--signing-key", str(bad)], capture_output=True,
                             text=True, timeout=60, cwd=ROOT)  # fmt: skip
        refused_in_one_line(out.stderr, message, out.returncode)
    missing = subprocess.run([PY, "-m", "groundstation.cli", "--config", str(CONFIG),
                              "--signing-key", str(tmp_path / "nope")], capture_output=True,
                             text=True, timeout=60, cwd=ROOT)  # fmt: skip
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_attacker_changes_nothing_in_a_signed_run(tmp_path, port_offset, wait_for_text):
    key_file = tmp_path / "fleet.key"
    write_key(key_file)
    wrong = os.urandom(32)
    demo = subprocess.Popen(
        [PY, "-m", "uavtrack.cli", "demo", str(CONFIG), "--policy", "strategy", "--seed", "4",
         "--steps", "60",
         "--port-offset", str(port_offset), "--signing-key", str(key_file), "--out",
         str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    ports = _ports(port_offset)
    frames = _attack_frames(wrong)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        # Until companion 1 has decided step 1 (the stack is up and flying).
        wait_for_text(tmp_path / "run" / "stack" / "companion1.log", " step 1:", 120.0,
                      lambda: demo.poll() is None)  # fmt: skip
        for _ in range(20):  # bounded: 20 rounds of every frame to every port of its kind
            for kind, frame in frames:
                for port in ports[kind]:
                    sock.sendto(frame, ("127.0.0.1", port))
            time.sleep(0.05)
        out, err = demo.communicate(timeout=300)
    finally:
        sock.close()
        demo.kill()
    assert demo.returncode == 0, err[-2000:]
    assert "agree" in out and "DISAGREE" not in out
    result = json.loads((tmp_path / "run" / "stack" / "result.json").read_text())
    scenario = load_scenario(CONFIG)
    record = Simulator(scenario).run(open_policy("strategy", scenario), 4, 60)
    # Same as the in-process run over the 60 steps: nothing the attacker sent took effect.
    positions = record.uav_position_m[:: scenario.time.substeps]
    assert np.abs(np.array(result["decision_positions_m"]) - positions).max() == 0.0
    vehicles = result["links"]
    # Each round sends 12 unsigned and 12 wrongly signed frames to each of the 4 vehicle ports.
    assert sum(v["unsigned"] for v in vehicles.values()) == 20 * 4 * 12
    assert sum(v["bad_signature"] for v in vehicles.values()) == 20 * 4 * 12
    assert all(v["armed"] and v["mode"] == "hold" for v in result["vehicles"].values())
    gs_log = (tmp_path / "run" / "stack" / "groundstation.log").read_text()
    assert "dropped a unsigned UAVTRACK_OBSERVATION" in gs_log
    assert "dropped a bad signature" in gs_log


@pytest.mark.realclock
def test_replayed_signed_frames_are_dropped(tmp_path, port_offset):
    key_file = tmp_path / "fleet.key"
    write_key(key_file)
    key = read_key(key_file)
    link = load_scenario(CONFIG).link
    mock = subprocess.Popen(
        [PY, "-m", "sitl_mock.cli", "--config", str(CONFIG), "--clock", "realtime", "--steps",
         "30", "--port-offset", str(port_offset), "--signing-key", str(key_file), "--out",
         str(tmp_path / "out")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=ROOT,
    )  # fmt: skip
    me = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    me.bind(("127.0.0.1", link.companion_port_base + 1 + port_offset))  # as companion 1
    me.settimeout(0.2)
    vehicle = ("127.0.0.1", link.vehicle_port_base + 1 + port_offset)
    parser = MAV.MAVLink(None)
    checker = Signing(key, 0)

    def armed_after(frame: bytes | None) -> bool:
        if frame is not None:
            me.sendto(frame, vehicle)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline:
            try:
                data, _ = me.recvfrom(4096)
            except TimeoutError:
                continue
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() == "HEARTBEAT" and checker.check(msg) is None:
                    if frame is None or time.monotonic() > deadline - 1.9:
                        return bool(msg.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED)
        raise AssertionError("no signed heartbeat from the vehicle")

    packer = _packer(1, ids.COMPANION_COMPID, key)
    try:
        deadline = time.monotonic() + 60
        while True:  # the mock is up once its vehicle's heartbeat arrives
            try:
                assert armed_after(None) is False
                break
            except AssertionError:
                assert time.monotonic() < deadline and mock.poll() is None
        arm = MAV.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(packer)
        disarm = MAV.MAVLink_command_long_message(1, 1, 400, 0, 0, 0, 0, 0, 0, 0, 0).pack(packer)
        rearm = MAV.MAVLink_command_long_message(1, 1, 400, 1, 1, 0, 0, 0, 0, 0, 0).pack(packer)
        assert armed_after(arm) is True
        assert armed_after(disarm) is False
        assert armed_after(rearm) is True
        assert armed_after(disarm) is True  # the captured disarm, played back: dropped
    finally:
        me.close()
        mock.terminate()
        mock.wait(20)
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["links"]["vehicle 1"]["replayed"] == 1
    assert "dropped a replayed COMMAND_LONG" in mock.stderr.read().decode()


# ---------------------------------------------------------------- hostile input


def _frame_strategy():
    """Random bytes; truncated or CRC-broken real frames; valid-CRC frames with random payloads
    (as PX4's fuzz test makes them) for known and unknown message ids; NaN / inf fields."""
    ids_known = sorted(MAV.mavlink_map)

    @st.composite
    def valid_crc(draw):
        msg_id = draw(st.sampled_from(ids_known) | st.integers(0, 2**24 - 1))
        payload = draw(st.binary(min_size=0, max_size=255))
        seq, sysid, compid = draw(st.integers(0, 255)), draw(st.integers(0, 255)), draw(
            st.integers(0, 255))  # fmt: skip
        header = bytes([0xFD, len(payload), 0, 0, seq, sysid, compid])
        header += msg_id.to_bytes(3, "little")
        crc_extra = MAV.mavlink_map[msg_id].crc_extra if msg_id in MAV.mavlink_map else 0
        crc = MAV.x25crc(header[1:] + payload + bytes([crc_extra])).crc
        return header + payload + crc.to_bytes(2, "little")

    @st.composite
    def broken(draw):
        frame = bytearray(draw(valid_crc()))
        how = draw(st.sampled_from(["truncate", "crc", "length"]))
        if how == "truncate":
            return bytes(frame[: draw(st.integers(0, max(0, len(frame) - 1)))])
        if how == "crc":
            frame[-1] ^= 0xFF
            return bytes(frame)
        frame[1] = draw(st.integers(0, 255))
        return bytes(frame)

    @st.composite
    def out_of_range(draw):
        nan = draw(st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e30]))
        packer = MAV.MAVLink(None, draw(st.sampled_from([1, 9, 200, 245, 250])), draw(
            st.sampled_from([1, 191, 190])))  # fmt: skip
        msg = draw(st.sampled_from([
            MAV.MAVLink_uavtrack_track_message(1, draw(st.integers(0, 255)), 9, nan, 1, 1, 1,
                                               [nan] * 10),
            MAV.MAVLink_uavtrack_observation_message(1, draw(st.integers(0, 255)),
                                                     draw(st.integers(0, 255)), nan, 0, 0, 0),
            MAV.MAVLink_uavtrack_team_member_message(1, 77, 200, nan, nan, nan, 7),
            MAV.MAVLink_command_int_message(1, 1, 0, 43002, 0, 0, 1, nan, 0, 0, 0, 0, 0),
            MAV.MAVLink_command_long_message(1, 1, 115, 0, 720, nan, 0, 0, 0, 0, 0),
            MAV.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 2503, 0, 0, 0, nan,
                                                              nan, 0, 0, 0, 0, nan, 0),
            MAV.MAVLink_uavtrack_world_tick_message(2**63, 2**31, 2**31, 7),
        ]))  # fmt: skip
        return msg.pack(packer)

    return st.binary(max_size=300) | valid_crc() | broken() | out_of_range()


def test_hostile_frames_on_every_port_crash_nothing(tmp_path, port_offset, wait_for_text):
    demo = subprocess.Popen(
        [PY, "-m", "uavtrack.cli", "demo", str(CONFIG), "--policy", "strategy", "--seed", "5",
         "--steps", "40", "--unsigned", "--port-offset", str(port_offset), "--out",
         str(tmp_path / "run")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    ports = [p for group in _ports(port_offset).values() for p in group]
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        # Until companion 1 has decided step 1 (the stack is up and flying).
        wait_for_text(tmp_path / "run" / "stack" / "companion1.log", " step 1:", 120.0,
                      lambda: demo.poll() is None)  # fmt: skip

        @settings(max_examples=400, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))  # fmt: skip
        @given(_frame_strategy(), st.sampled_from(ports))
        def send(frame: bytes, port: int) -> None:
            sock.sendto(frame, ("127.0.0.1", port))
            time.sleep(0.002)

        send()
        out, err = demo.communicate(timeout=300)
    finally:
        sock.close()
        demo.kill()
    # Unsigned on purpose: the random payloads reach the handlers. The run still ends (no crash,
    # no hang); what it flew may differ (a random valid disarm is a valid disarm).
    assert demo.returncode == 0 or (demo.returncode == 1 and "DISAGREE" in out), err[-3000:]
    assert "died" not in err and "did not finish" not in err
    result = json.loads((tmp_path / "run" / "stack" / "result.json").read_text())
    assert result["complete"] is True and result["steps_done"] == 40
    bad = sum(v["bad_frames"] for v in result["links"].values())
    assert bad > 0
    assert sum(v["handler_errors"] for v in result["links"].values()) == 0
    for name in ("sitl-mock", "groundstation", "companion1", "companion2", "companion3",
                 "companion4"):  # fmt: skip
        text = (tmp_path / "run" / "stack" / f"{name}.log").read_text()
        assert "Traceback" not in text, text[-2000:]
