"""The pilot always wins: an operator on the GCS link (pymavlink, as a GCS speaks) flies two
copters with companions that were not told to engage by themselves (over UDP as PX4 SITL lays it
out, and over TCP as ArduPilot SITL serves its serial ports).

The mock runs on a real clock with only the vehicles (``--no-world``, ``--keep-running``, a
position estimate ready 2 s after boot); the target comes from a ground station fed a recording
by ``uavtrack feed``. The operator arms,
takes off and switches each vehicle to the companion's mode; both companions engage and fly.
The operator then takes vehicle 1 into the pilot's mode: companion 1 stops commanding at once and
says so, companion 2 flies on. Back in the companion's mode, companion 1 engages again. SIGTERM
to companion 1: it hands the vehicle back in LOITER / HOLD and exits with 143.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

from uavtrack.link import ids  # noqa: E402
from uavtrack.link.ids import Flavour  # noqa: E402

pytestmark = [pytest.mark.integration, pytest.mark.realclock]

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable


class Operator:
    """A GCS on the mock's GCS port: reads every vehicle's HEARTBEAT, position and STATUSTEXT,
    and sends commands as system 255 (as QGroundControl and MAVProxy do)."""

    def __init__(self, port: int, flavour: Flavour) -> None:
        self.link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                               source_component=190)  # fmt: skip
        self.flavour = flavour
        self.heartbeat: dict[int, object] = {}
        self.positions: dict[int, list[tuple[float, float, float, float]]] = {1: [], 2: []}
        self.texts: list[tuple[float, int, str]] = []
        self.acks: dict[tuple[int, int], int] = {}
        self.landed: dict[int, int] = {}

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            msg = self.link.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            src, kind = msg.get_srcSystem(), msg.get_type()
            if kind == "HEARTBEAT" and msg.get_srcComponent() == 1:
                self.heartbeat[src] = msg
            elif kind == "GLOBAL_POSITION_INT" and src in self.positions:
                self.positions[src].append((time.monotonic(), msg.lat / 1e7, msg.lon / 1e7,
                                            msg.relative_alt / 1000))  # fmt: skip
            elif kind == "EXTENDED_SYS_STATE":
                self.landed[src] = int(msg.landed_state)
            elif kind == "STATUSTEXT":
                self.texts.append((time.monotonic(), src, msg.text))
            elif kind == "COMMAND_ACK":
                self.acks[(src, int(msg.command))] = int(msg.result)

    def until(self, what, seconds: float, why: str) -> None:
        end = time.monotonic() + seconds
        while not what():
            assert time.monotonic() < end, f"gave up waiting: {why}"
            self.pump(0.1)

    def command(self, sysid: int, command: int, *params: float) -> None:
        """Send until ACCEPTED: unanswered or TEMPORARILY_REJECTED (the vehicle not ready yet)
        are tried again, for up to 10 s."""
        p = [*params, *([0.0] * (7 - len(params)))]
        end = time.monotonic() + 10.0
        while time.monotonic() < end:
            self.acks.pop((sysid, command), None)
            self.link.mav.command_long_send(sysid, 1, command, 0, *p)
            try:
                self.until(lambda: (sysid, command) in self.acks, 1.0, f"ACK of {command}")
            except AssertionError:
                continue
            if self.acks[(sysid, command)] != ids.MAV_RESULT_TEMPORARILY_REJECTED:
                break
            self.pump(0.5)
        assert self.acks.get((sysid, command)) == ids.MAV_RESULT_ACCEPTED, (sysid, command)

    def set_mode(self, sysid: int, name: str) -> None:
        self.command(sysid, ids.MAV_CMD_DO_SET_MODE, *self.flavour.set_mode_params(name))
        number = self.flavour.modes[name]
        self.until(lambda: self.mode(sysid) == number, 5.0, f"vehicle {sysid} in {name}")

    def mode(self, sysid: int) -> int | None:
        hb = self.heartbeat.get(sysid)
        return None if hb is None else int(hb.custom_mode)

    def armed(self, sysid: int) -> bool:
        hb = self.heartbeat.get(sysid)
        return hb is not None and bool(hb.base_mode & ids.MAV_MODE_FLAG_SAFETY_ARMED)

    def moved_m(self, sysid: int, since: float) -> float:
        """Ground distance flown since wall time ``since``, by the vehicle's own telemetry."""
        fixes = [p for p in self.positions[sysid] if p[0] >= since]
        assert len(fixes) >= 2, f"no positions of vehicle {sysid}"
        (_, lat0, lon0, _), (_, lat1, lon1, _) = fixes[0], fixes[-1]
        north = math.radians(lat1 - lat0) * 6_378_137.0
        east = math.radians(lon1 - lon0) * 6_378_137.0 * math.cos(math.radians(lat0))
        return math.hypot(north, east)


@pytest.mark.parametrize(
    ("autopilot", "links"),
    # PX4 SITL's UDP layout; ArduPilot SITL's TCP serial ports (the companion on tcp://).
    [("ardupilot", "udp"), ("px4", "udp"), ("ardupilot", "tcp")],
)
def test_the_operator_engages_takes_over_and_gets_the_vehicle_back(
    tmp_path, port_offset, small_mapping, write_config, start_mock, stop, wait_for_text,
    autopilot, links,
):  # fmt: skip
    flavour = Flavour(autopilot, "copter")
    small_mapping["mavlink"] = {"autopilot": autopilot, "airframe": "copter", "flight_alt_m": 5}
    small_mapping["time"]["steps"] = 400
    config = write_config(small_mapping)
    gcs_port = 14550 + port_offset
    operator = Operator(gcs_port, flavour)
    mock = start_mock(config, port_offset, 400, "--no-groundstation", "--vehicle-links", links,
                      "--no-world", "--keep-running", "--ready-after", "2")  # fmt: skip
    logs = {s: tmp_path / f"companion{s}.log" for s in (1, 2)}
    # The target from recorded observations: T1 east along y = 60 from x = 60 at 2 m/s, seen by
    # both stations at 10 Hz, into a ground station that runs until stopped.
    rows = ["time_s,station,target,x_m,y_m,vx_mps,vy_mps"]
    rows += [f"{k / 10},{g},T1,{60 + k / 5:.1f},60,2,0" for k in range(900) for g in ("GS1", "GS2")]
    recording = tmp_path / "recording.csv"
    recording.write_text("\n".join(rows) + "\n")
    gs_log, feed_log = tmp_path / "gs.log", tmp_path / "feed.log"
    common = ["--config", str(config), "--port-offset", str(port_offset)]
    gs = subprocess.Popen([PY, "-m", "groundstation.cli", *common, "--keep-running"],
                          stdout=gs_log.open("wb"), stderr=subprocess.STDOUT, cwd=ROOT)  # fmt: skip
    wait_for_text(gs_log, "listening", 30, lambda: gs.poll() is None)
    feed = subprocess.Popen(
        [PY, "-m", "uavtrack.cli", "feed", str(recording), *common],
        stdout=feed_log.open("wb"), stderr=subprocess.STDOUT, cwd=ROOT,
    )  # fmt: skip

    def connect(s: int) -> list[str]:
        if links == "udp":
            return []  # the config's layout: udpin on companion_port_base + s
        return ["--connect", f"tcp://127.0.0.1:{14579 + s + port_offset}"]

    companions = {
        s: subprocess.Popen(
            [PY, "-m", "companion.cli", "--sysid", str(s), "--config", str(config),
             "--port-offset", str(port_offset), *connect(s)],
            stdout=logs[s].open("wb"), stderr=subprocess.STDOUT, cwd=ROOT,
            env=dict(os.environ, PYTHONUNBUFFERED="1"),
        )  # fmt: skip
        for s in (1, 2)
    }
    alive = {s: (lambda p=p: p.poll() is None) for s, p in companions.items()}
    try:
        for s in (1, 2):
            wait_for_text(logs[s], "waiting for the pilot", 60, alive[s])
        # Left alone, the companions arm nothing and change no mode.
        operator.pump(2.0)
        assert not operator.armed(1) and not operator.armed(2)
        assert operator.mode(1) == operator.mode(2) == flavour.modes[flavour.hold]
        # The operator: (ArduCopter) GUIDED, arm, take off; (PX4) arm, take off, OFFBOARD.
        for s in (1, 2):
            operator.link.mav.request_data_stream_send(s, 1, 0, 4, 1)
            if autopilot == "ardupilot":
                operator.set_mode(s, "guided")
            operator.command(s, ids.MAV_CMD_COMPONENT_ARM_DISARM, 1.0)
            operator.command(s, ids.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan,
                             math.nan, 5.0)  # fmt: skip
        for s in (1, 2):
            operator.until(lambda s=s: operator.landed.get(s) == ids.MAV_LANDED_STATE_IN_AIR,
                           15, f"vehicle {s} in the air")  # fmt: skip
            if autopilot == "px4":  # PX4 holds after its takeoff; the companion streams
                operator.until(lambda s=s: operator.mode(s) == flavour.modes["hold"], 5,
                               "takeoff done")  # fmt: skip
                operator.set_mode(s, "offboard")
            wait_for_text(logs[s], "engaged (armed, in the air", 30, alive[s])
        mode = flavour.autonomous.upper()
        operator.until(lambda: any(f"1: engaged in {mode}" in t for _, _, t in operator.texts),
                       5, "companion 1's STATUSTEXT")  # fmt: skip
        flying_since = time.monotonic()
        operator.pump(3.0)
        assert operator.moved_m(1, flying_since) > 2.0 and operator.moved_m(2, flying_since) > 2.0

        # The pilot takes vehicle 1: LOITER (ArduCopter) / POSCTL (PX4).
        pilot_mode = "loiter" if autopilot == "ardupilot" else "posctl"
        operator.set_mode(1, pilot_mode)
        taken = time.monotonic()
        wait_for_text(logs[1], "not commanding any more", 3, alive[1])
        operator.until(lambda: any("1: paused" in t for _, _, t in operator.texts), 3,
                       "companion 1 says it paused")  # fmt: skip
        operator.pump(3.0)
        # Companion 1 never switched back; vehicle 1 holds where the pilot left it (the mock's
        # pilot does not fly); vehicle 2 flies on.
        assert operator.mode(1) == flavour.modes[pilot_mode]
        assert operator.moved_m(1, taken + 1.0) < 0.3
        assert operator.moved_m(2, taken + 1.0) > 2.0

        # Back in the companion's mode: companion 1 engages again.
        operator.set_mode(1, flavour.autonomous)
        back = time.monotonic()
        wait_for_text(logs[1], "engaged (armed, in the air", 5, alive[1])
        assert logs[1].read_text().count("engaged (armed, in the air") == 2
        operator.pump(3.0)
        assert operator.moved_m(1, back + 1.0) > 1.5

        # SIGTERM: handed back in LOITER / HOLD, exit 143.
        companions[1].terminate()
        assert companions[1].wait(15) == 143
        operator.until(lambda: operator.mode(1) == flavour.modes[flavour.hold], 5,
                       "vehicle 1 handed back")  # fmt: skip
        operator.until(lambda: any("1: handed back" in t for _, _, t in operator.texts), 5,
                       "companion 1 says it handed the vehicle back")  # fmt: skip
        assert operator.mode(2) == flavour.modes[flavour.autonomous]
    finally:
        for p in [*companions.values(), feed, gs]:
            stop(p)
        stop(mock)
    log1 = logs[1].read_text()
    assert f"handed back in {flavour.hold.upper()} (accepted)" in log1
    if links == "tcp":
        assert f"connected to tcp://127.0.0.1:{14580 + port_offset}" in log1
    for s in (1, 2):
        text = logs[s].read_text()
        assert "Traceback" not in text, text[-3000:]
        # They planned on the recorded target (their plan's states), not on nothing.
        assert any(": state " in line and "no-track" not in line for line in text.splitlines())
    # The companions' STATUSTEXTs reached the GCS through the autopilot.
    said = [t for _, src, t in operator.texts if t.startswith("uavtrack")]
    assert any(f"1: handed back in {flavour.hold.upper()}" in t for t in said), said


def test_a_companion_that_can_no_longer_plan_hands_the_vehicle_back(
    tmp_path, port_offset, small_mapping, write_config, start_mock, stop, wait_for_text
):
    """Engaged (here by --auto-engage) with no track at all: after --give-up-after it hands the
    vehicle back in HOLD and exits with status 1."""
    config = write_config(small_mapping)
    operator = Operator(14550 + port_offset, Flavour("px4", "plane"))
    mock = start_mock(config, port_offset, 400, "--no-groundstation", "--keep-running")
    log = tmp_path / "companion1.log"
    proc = subprocess.Popen(
        [PY, "-m", "companion.cli", "--sysid", "1", "--config", str(config), "--port-offset",
         str(port_offset), "--auto-engage", "--give-up-after", "3"],
        stdout=log.open("wb"), stderr=subprocess.STDOUT, cwd=ROOT,
    )  # fmt: skip
    try:
        wait_for_text(log, "engaged (armed, in the air, in OFFBOARD)", 60,
                      lambda: proc.poll() is None)  # fmt: skip
        engaged = time.monotonic()
        assert proc.wait(30) == 1
        waited = time.monotonic() - engaged
        operator.until(lambda: operator.mode(1) == ids.PX4_HOLD, 5, "vehicle 1 in HOLD")
    finally:
        stop(proc)
        stop(mock)
    text = log.read_text()
    assert re.search(r"no new track from the ground station for [34] s", text), text[-2000:]
    assert "no new track for 3 s; handed back in HOLD (accepted)" in text
    assert 2.5 < waited < 10.0


def test_an_auto_engage_the_vehicle_keeps_refusing_gives_up_and_says_why(
    tmp_path, port_offset, small_mapping, write_config, start_mock, stop
):
    """--auto-engage on a vehicle whose position estimate never becomes ready: each refusal is
    logged with the vehicle's own reason (its STATUSTEXT), and after --give-up-after of them
    the companion stops trying and exits with status 1, the vehicle still disarmed."""
    config = write_config(small_mapping)
    operator = Operator(14550 + port_offset, Flavour("px4", "plane"))
    mock = start_mock(config, port_offset, 400, "--no-groundstation", "--keep-running",
                      "--ready-after", "600")  # fmt: skip
    log = tmp_path / "companion1.log"
    proc = subprocess.Popen(
        [PY, "-m", "companion.cli", "--sysid", "1", "--config", str(config), "--port-offset",
         str(port_offset), "--auto-engage", "--give-up-after", "2"],
        stdout=log.open("wb"), stderr=subprocess.STDOUT, cwd=ROOT,
    )  # fmt: skip
    try:
        assert proc.wait(60) == 1
        operator.pump(1.5)
    finally:
        stop(proc)
        stop(mock)
    text = log.read_text()
    refusal = ("arm refused (1, TEMPORARILY_REJECTED); the vehicle says: PreArm: Need Position"
               " Estimate")  # fmt: skip
    assert f"vehicle 1: {refusal}; retrying every 0.5 s" in text, text[-2000:]
    assert text.count("retrying every") == 1  # said once, not at every try
    assert re.search(rf"not engaged after [23] s of trying \({re.escape(refusal)}\); giving up",
                     text), text[-2000:]  # fmt: skip
    assert not operator.armed(1)
