"""What a field engineer sees of every entry point: --version, --log-file with ISO 8601 stamps,
and a companion wired to the wrong vehicle saying so."""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavtrack.link import ids
from uavtrack.link.dialect import load
from uavtrack.usage import version

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
MAV = load()
#: 2026-12-16T15:04:05.123+00:00 (any zone)
ISO = r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}[+-]\d\d:\d\d"


@pytest.mark.parametrize(
    ("module", "prog"),
    [("uavtrack.cli", "uavtrack"), ("companion.cli", "companion"),
     ("groundstation.cli", "groundstation"), ("sitl_mock.cli", "sitl-mock")],
)  # fmt: skip
def test_every_entry_point_tells_its_version(module, prog):
    out = subprocess.run([PY, "-m", module, "--version"], capture_output=True, text=True,
                         timeout=60, cwd=ROOT)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == f"{prog} {version()}"
    assert re.fullmatch(r"\d+\.\d+\.\d+.*", version())


def test_wrong_vehicle_is_named_in_an_iso_stamped_log_file(tmp_path, port_offset):
    """A companion started as UAV 2 on a link where system 1 speaks: it says so, once, in a log
    file whose lines carry the date, milliseconds and the zone."""
    log_file = tmp_path / "logs" / "companion2.log"
    port = 14539 + 2 + port_offset
    proc = subprocess.Popen(
        [PY, "-m", "companion.cli", "--sysid", "2", "--port-offset", str(port_offset),
         "--log-file", str(log_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    packer = MAV.MAVLink(None, 1, 1)  # system 1, the autopilot
    hb = MAV.MAVLink_heartbeat_message(ids.MAV_TYPE_FIXED_WING, 12, 0, 0, 3, 3)
    try:
        deadline = time.monotonic() + 60
        text = ""
        while "expected 2" not in text:
            assert time.monotonic() < deadline, text
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            vehicle.sendto(hb.pack(packer), ("127.0.0.1", port))
            time.sleep(0.2)
            text = log_file.read_text() if log_file.exists() else ""
        for _ in range(5):  # more heartbeats of the same system: said only once
            vehicle.sendto(hb.pack(packer), ("127.0.0.1", port))
        time.sleep(0.5)
    finally:
        vehicle.close()
        proc.terminate()
        proc.wait(20)
    text = log_file.read_text()
    assert "heard system 1 on this link (udpin://127.0.0.1:" in text
    assert "expected 2" in text and "SYSID_THISMAV / MAV_SYS_ID" in text
    assert text.count("heard system 1") == 1
    assert "waiting for vehicle 2" in text  # and it goes on waiting for its own
    for line in text.splitlines():
        assert re.match(rf"{ISO} companion\[2\] (INFO|WARNING|ERROR) ", line), line
    assert proc.returncode == 143  # SIGTERM


def test_an_unwritable_log_file_is_refused_in_one_line(tmp_path, refused_in_one_line):
    blocker = tmp_path / "file"
    blocker.write_text("")
    out = subprocess.run(
        [PY, "-m", "groundstation.cli", "--config", "configs/scenario1.yaml", "--log-file",
         str(blocker / "gs.log")],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )  # fmt: skip
    refused_in_one_line(out.stderr, "--log-file", out.returncode)


def test_tlog_decodes_the_uavtrack_dialect(tmp_path):
    """A .tlog with a common and a dialect message, written as the stack writes them, read back
    by `uavtrack tlog` (pymavlink's reader with this dialect)."""
    from uavtrack.link.endpoint import TlogWriter

    path = tmp_path / "run.tlog"
    tlog = TlogWriter(path)
    hb = MAV.MAVLink_heartbeat_message(ids.MAV_TYPE_FIXED_WING, 12, 129, 393216, 4, 3)
    track = MAV.MAVLink_uavtrack_track_message(2_500_000, 0, 1, 61.5, 60.25, 2.0, -0.5,
                                                [0.0] * 10)  # fmt: skip
    tlog.write(hb.pack(MAV.MAVLink(None, 1, 1)), 1_800_000_000.0)
    tlog.write(track.pack(MAV.MAVLink(None, 245, 190)), 1_800_000_000.25)
    tlog.close()
    out = subprocess.run([PY, "-m", "uavtrack.cli", "tlog", str(path)], capture_output=True,
                         text=True, timeout=60, cwd=ROOT)  # fmt: skip
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.strip().splitlines()
    assert first.startswith("2027-01-15T08:00:00.000+00:00 1:1 HEARTBEAT ")
    assert "custom_mode=393216" in first and "base_mode=129" in first
    assert second.startswith("2027-01-15T08:00:00.250+00:00 245:190 UAVTRACK_TRACK ")
    assert "x=61.5" in second and "y=60.25" in second and "time_usec=2500000" in second
    counted = subprocess.run([PY, "-m", "uavtrack.cli", "tlog", str(path), "--count",
                              "--types", "uavtrack_track"], capture_output=True, text=True,
                             timeout=60, cwd=ROOT)  # fmt: skip
    assert counted.stdout.split() == ["UAVTRACK_TRACK", "1"]
    missing = subprocess.run([PY, "-m", "uavtrack.cli", "tlog", str(tmp_path / "none.tlog")],
                             capture_output=True, text=True, timeout=60, cwd=ROOT)  # fmt: skip
    assert missing.returncode == 2 and "none.tlog: no such file" in missing.stderr


def test_the_default_config_is_found_or_asked_for(tmp_path, monkeypatch):
    from uavtrack import service

    assert service.config_path("team.yaml") == "team.yaml"
    monkeypatch.chdir(tmp_path)  # no configs/ here: the one beside the package
    found = Path(service.config_path(None))
    assert found == ROOT / "configs" / "scenario1.yaml" and found.is_file()
    (tmp_path / "configs").mkdir()
    (tmp_path / "configs" / "scenario1.yaml").write_text("name: here\n")
    assert service.config_path(None) == "configs/scenario1.yaml"  # the current directory's
    (tmp_path / "configs" / "scenario1.yaml").unlink()
    monkeypatch.setattr(service, "__file__", str(tmp_path / "site" / "uavtrack" / "service.py"))
    with pytest.raises(service.UsageError, match="no --config given"):
        service.config_path(None)


@pytest.mark.integration
@pytest.mark.realclock
def test_a_serial_link_at_the_wrong_baud_rate_is_named_while_waiting(tmp_path):
    """On a serial port that delivers bytes but no frame (what a baud-rate mismatch looks like:
    here seeded random bytes), the companion's wait for its vehicle names the likely cause."""
    import os

    import numpy as np

    master, slave = os.openpty()
    log_file = tmp_path / "companion1.log"
    proc = subprocess.Popen(
        [PY, "-m", "companion.cli", "--sysid", "1", "--connect",
         f"serial://{os.ttyname(slave)}:115200", "--log-file", str(log_file)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=ROOT,
    )  # fmt: skip
    rng = np.random.default_rng(7)
    try:
        deadline = time.monotonic() + 40
        text = ""
        while "no MAVLink frame" not in text:
            assert time.monotonic() < deadline, text
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            # 0xFD is the MAVLink 2 start byte: left out, no frame can start.
            noise = rng.integers(0, 0xFD, 200, dtype=np.uint8).tobytes()
            os.write(master, noise)
            time.sleep(0.2)
            text = log_file.read_text() if log_file.exists() else ""
    finally:
        proc.terminate()
        proc.wait(20)
        os.close(master)
        os.close(slave)
    line = next(x for x in text.splitlines() if "no MAVLink frame" in x)
    assert re.search(r"waiting for vehicle 1 on serial://.*: no HEARTBEAT in \d+ s; \d+ bytes"
                     r" arrived", line), line  # fmt: skip
    assert "wrong baud rate? this port runs at 115200" in line


def test_the_companions_policies_are_controllers_the_factory_builds():
    """`companion --policy` and `uavtrack demo --policy` offer one list: policies the factory
    builds, none of its references (they need the run's future or the targets' routes)."""
    from planner.sim.factory import POLICIES
    from uavtrack.service import COMPANION_POLICIES

    assert set(COMPANION_POLICIES) <= set(POLICIES)
    assert not {"route-oracle", "clairvoyant"} & set(COMPANION_POLICIES)


def test_companion_and_demo_fly_the_look_ahead_unless_told():
    """Both entry points default to one policy, the look-ahead (docs/results-families.md), and
    an explicit --policy still wins."""
    from companion.cli import build_parser
    from uavtrack.cli import _build_parser
    from uavtrack.service import DEFAULT_COMPANION_POLICY

    assert DEFAULT_COMPANION_POLICY == "lookahead"
    assert build_parser().parse_args(["--sysid", "1"]).policy == "lookahead"
    assert build_parser().parse_args(["--sysid", "1", "--policy", "strategy"]).policy == "strategy"
    demo = _build_parser().parse_args(["demo", "configs/scenario1.yaml"])
    assert demo.policy == "lookahead"


def test_freeze_leaves_what_lives_now_out_of_later_collections():
    """The companion freezes what lives after its first decision (uavtrack.service): those
    objects are no longer collected or walked, and garbage made afterwards still is."""
    import gc

    from uavtrack.service import freeze_long_lived

    class Node:
        pass

    kept = Node()
    kept.me = kept  # a cycle alive at the freeze
    try:
        freeze_long_lived()
        frozen = gc.get_freeze_count()
        assert frozen > 0 and gc.get_count()[2] == 0
        later = Node()
        later.me = later
        del later
        assert gc.collect() >= 1  # the cycle made afterwards is collected
        assert gc.get_freeze_count() == frozen and kept.me is kept
    finally:
        gc.unfreeze()
    assert gc.get_freeze_count() == 0
