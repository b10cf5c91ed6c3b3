"""Real MAVLink peers against the mock: MAVSDK (the C++ library) and MAVProxy (a real GCS).

The mock runs as its own process on a real clock; the peers talk to it over loopback UDP exactly
as they would to a PX4 SITL instance (companion link 14540 + instance, GCS link 14550).
"""

from __future__ import annotations

import asyncio
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import pytest

from uavtrack.config_io import load_scenario

#: Whole services as processes, real peers or the report: `make test` runs these,
#: `make test-fast` leaves them out.
pytestmark = [pytest.mark.integration, pytest.mark.realclock]

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scenario1.yaml"


def _metres_between(lat1, lon1, lat2, lon2) -> tuple[float, float]:
    """(east, north) metres from point 1 to point 2, flat earth."""
    north = math.radians(lat2 - lat1) * 6_378_137.0
    east = math.radians(lon2 - lon1) * 6_378_137.0 * math.cos(math.radians(lat1))
    return east, north


def test_mavsdk_connects_arms_and_flies_offboard(tmp_path, port_offset, start_mock, stop,
                                                tangent_plane_deg):
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.offboard import OffboardAsync, VelocityNedYaw
    from mavsdk.asyncio.plugins.telemetry import FlightMode, TelemetryAsync

    scenario = load_scenario(CONFIG)
    uav = scenario.uavs[0]
    port = scenario.link.companion_port_base + uav.uav_id + port_offset
    mock = start_mock(CONFIG, port_offset, 40)

    async def fly() -> dict[str, object]:
        seen: dict[str, object] = {}
        # As a companion: the vehicle's system id, component 191 (DESIGN.md section 4).
        async with Mavsdk(Configuration.create_manual(uav.uav_id, 191, True)) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=15.0)
            assert system is not None, "MAVSDK did not discover the mock autopilot"
            telemetry = TelemetryAsync(system)
            async for p in telemetry.subscribe_position():
                seen["start"] = (p.latitude_deg, p.longitude_deg, p.relative_altitude_m)
                break
            await ActionAsync(system).arm()
            offboard = OffboardAsync(system)
            # Due east (yaw 90 degrees) at the UAV's speed.
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, uav.speed_mps, 0.0, 90.0))
            await offboard.start()
            async for mode in telemetry.subscribe_flight_mode():
                if mode == FlightMode.OFFBOARD:
                    seen["mode"] = mode
                    break
            async for armed in telemetry.subscribe_armed():
                if armed:
                    seen["armed"] = True
                    break
            # Fly until it is 4 m east of where it started (or 30 s have passed).
            t0 = time.monotonic()
            start_lat, start_lon, _ = seen["start"]  # type: ignore[misc]
            async for p in telemetry.subscribe_position():
                seen["end"] = (p.latitude_deg, p.longitude_deg)
                seen["elapsed"] = time.monotonic() - t0
                east, _ = _metres_between(start_lat, start_lon, *seen["end"])
                if east > 4.0 or seen["elapsed"] > 30.0:
                    break
            await offboard.stop()
        return seen

    try:
        seen = asyncio.run(asyncio.wait_for(fly(), 60))
    finally:
        stop(mock)
    link = scenario.link
    datum = (link.home_lat_deg, link.home_lon_deg, link.home_alt_m)
    lat0, lon0 = tangent_plane_deg(*datum, *uav.position_m)
    start_lat, start_lon, rel_alt = seen["start"]  # type: ignore[misc]
    # The position MAVSDK reads is the mock's state: the UAV's start, 1e-7 degrees (~1 cm) steps.
    assert abs(start_lat - lat0) < 2e-7 and abs(start_lon - lon0) < 2e-7
    assert rel_alt == 0.0  # read before arming: on the ground (a plane is launched by arming)
    assert seen["mode"] == FlightMode.OFFBOARD and seen["armed"] is True
    east, north = _metres_between(start_lat, start_lon, *seen["end"])  # type: ignore[misc]
    # It turned from its start heading (-45 degrees) to east and flew ~speed x time that way.
    assert east > 3.0 and east > 3 * abs(north), (east, north)
    assert east <= uav.speed_mps * (float(seen["elapsed"]) + 3.0)


def test_mavproxy_lists_the_vehicles_mode_and_arming(
    tmp_path, port_offset, start_mock, stop, wait_for_text
):
    scenario = load_scenario(CONFIG)
    gcs_port = scenario.link.gcs_port + port_offset
    mock = start_mock(CONFIG, port_offset, 40)
    mavproxy = Path(sys.executable).with_name("mavproxy.py")
    console = tmp_path / "mavproxy.out"
    proc = subprocess.Popen(
        [sys.executable, str(mavproxy), f"--master=udpin:127.0.0.1:{gcs_port}", "--nowait",
         "--target-system=1", f"--state-basedir={tmp_path}"],
        stdin=subprocess.PIPE, stdout=console.open("wb"), stderr=subprocess.STDOUT, cwd=tmp_path,
    )  # fmt: skip
    assert proc.stdin is not None
    running = lambda: proc.poll() is None  # noqa: E731
    try:
        for sysid in (1, 2, 3, 4):
            wait_for_text(console, f"Detected vehicle {sysid}:1", 30.0, running)
        proc.stdin.write(b"arm throttle\n")
        proc.stdin.flush()
        wait_for_text(console, "COMPONENT_ARM_DISARM: ACCEPTED", 30.0, running)
        wait_for_text(console, "ARMED", 30.0, running)
        proc.stdin.write(b"exit\n")
        proc.stdin.flush()
    finally:
        stop(proc)
        stop(mock)
    text = console.read_text(errors="replace")
    for sysid in (1, 2, 3, 4):
        assert f"Detected vehicle {sysid}:1" in text, text[-2000:]
    assert "Mode LOITER" in text  # PX4 AUTO.LOITER (hold), as MAVProxy names it
    assert "COMPONENT_ARM_DISARM: ACCEPTED" in text and "ARMED" in text
    # The arm command reached the vehicle (the mock writes its state when stopped).
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["complete"] is False
    assert result["vehicles"]["1"]["armed"] is True and result["vehicles"]["2"]["armed"] is False


@pytest.mark.parametrize("opened", [True, False])
def test_mavsdk_on_a_signed_mock_only_where_the_config_opens_a_link(
    tmp_path, port_offset, opened, scenario_with_link, start_mock, stop
):
    # MAVSDK cannot sign. With a key, the mock drops its frames unless the config names the link
    # in mavlink.unsigned_links.
    from mavsdk.asyncio import Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync

    from uavtrack.link.signing import write_key

    key = tmp_path / "fleet.key"
    write_key(key)
    config = scenario_with_link(
        {"signing_key": str(key), "unsigned_links": ["vehicle1"] if opened else []}
    )
    scenario = load_scenario(config)
    port = scenario.link.companion_port_base + 1 + port_offset
    mock = start_mock(config, port_offset, 30)

    async def arm() -> bool:
        async with Mavsdk(Configuration.create_manual(1, 191, True)) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            system = await mavsdk.first_autopilot(timeout_s=20.0)
            assert system is not None  # it hears the signed vehicle either way
            try:
                await asyncio.wait_for(ActionAsync(system).arm(), 10.0)
                return True
            except Exception:  # MAVSDK's arm times out: nothing answered
                return False

    try:
        armed = asyncio.run(asyncio.wait_for(arm(), 60))
    finally:
        stop(mock)
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    link = result["links"]["vehicle 1"]
    assert armed is opened
    assert result["vehicles"]["1"]["armed"] is opened
    if opened:
        assert link["unsigned"] == 0
        assert "takes unsigned frames" in (tmp_path / "mock.log").read_text()
    else:
        assert link["unsigned"] > 0
