"""Fused targets to the GCS as ADSB_VEHICLE (uavtrack/link/adsb.py, the ground-station service):
the fields against hand-computed values, and a real ground station's frames read back with
pymavlink on loopback."""

from __future__ import annotations

import asyncio
import math
import socket

import pytest
from pymavlink.dialects.v20 import common as mavlink

from groundstation.service import GroundStationService
from uavtrack import service
from uavtrack.feed import read_feed, replay
from uavtrack.link.adsb import ICAO_BASE, TARGET_FLAGS, course_cdeg, target_adsb
from uavtrack.link.datum import Datum
from uavtrack.link.endpoint import LinkUrl

WGS84_A = 6_378_137.0
WGS84_E2 = 6.69437999014e-3


@pytest.mark.parametrize("v, want", [
    ((1.0, 0.0), 9000), ((0.0, 1.0), 0), ((0.0, -1.0), 18000), ((-1.0, 0.0), 27000),
    ((-1.0, -1.0), 22500), ((3.0, 4.0), 3687), ((-1e-3, 1.0), 35994), ((0.0, 0.0), 0),
])  # fmt: skip
def test_course_is_clockwise_from_north_in_centidegrees(v, want):
    assert course_cdeg(*v) == want


def _roundtrip(msg):
    mav = mavlink.MAVLink(None, srcSystem=245, srcComponent=190)
    frame = msg.pack(mav)
    return mavlink.MAVLink(None).parse_char(frame)


def test_a_target_as_adsb_vehicle_by_hand():
    datum = Datum(47.0, 8.0, 400.0)
    got = _roundtrip(target_adsb(mavlink, 2, "T3", (100.0, -50.0, 3.0, 4.0), datum, 1.7))
    assert got.get_type() == "ADSB_VEHICLE"
    assert got.ICAO_address == ICAO_BASE + 2 and got.callsign == "T3"
    # 100 m east and 50 m south of 47° N 8° E on the WGS 84 ellipsoid: the meridian radius M
    # for latitude, the prime-vertical radius N for longitude (small offsets: a plane there).
    phi = math.radians(47.0)
    w = 1.0 - WGS84_E2 * math.sin(phi) ** 2
    m_radius = WGS84_A * (1.0 - WGS84_E2) / w**1.5
    n_radius = WGS84_A / math.sqrt(w)
    lat = 47.0 - math.degrees(50.0 / m_radius)
    lon = 8.0 + math.degrees(100.0 / (n_radius * math.cos(phi)))
    assert got.lat == pytest.approx(lat * 1e7, abs=2)  # 1e-7° ~ 1 cm
    assert got.lon == pytest.approx(lon * 1e7, abs=2)
    assert got.altitude == pytest.approx(400_000, abs=5)  # on the ground, at the datum's altitude
    assert got.altitude_type == mavlink.ADSB_ALTITUDE_TYPE_GEOMETRIC
    assert got.heading == 3687 and got.hor_velocity == 500 and got.ver_velocity == 0
    assert got.emitter_type == mavlink.ADSB_EMITTER_TYPE_SERVICE_SURFACE
    assert got.tslc == 1 and got.flags == TARGET_FLAGS
    assert got.flags & mavlink.ADSB_FLAGS_VALID_CALLSIGN and not got.flags & (
        mavlink.ADSB_FLAGS_VALID_SQUAWK | mavlink.ADSB_FLAGS_BARO_VALID
    )


def test_long_ids_high_speeds_and_old_samples_are_bounded():
    got = _roundtrip(target_adsb(mavlink, 0, "TARGET-LONG-NAME", (0.0, 0.0, 700.0, 0.0),
                                 Datum(0.0, 0.0, 0.0), 1e6))  # fmt: skip
    assert got.callsign == "TARGET-L" and got.hor_velocity == 0xFFFF and got.tslc == 255


def test_the_ground_station_sends_every_fused_target_to_the_gcs(
    port_offset, small_mapping, write_config, straight_recording
):
    config = write_config(small_mapping)
    scenario = service.load(str(config), port_offset)
    link = scenario.link
    observations = read_feed(straight_recording, scenario)
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", link.gcs_port))
    gcs.setblocking(False)

    async def go() -> list:
        gs = GroundStationService(scenario)
        task = asyncio.ensure_future(gs.run(exit_at_end=False))
        await asyncio.sleep(0.3)
        await replay(observations, LinkUrl("udpout", "127.0.0.1", link.groundstation_port),
                     speed=4.0, say=lambda _: None)  # fmt: skip
        await asyncio.sleep(1.2)  # two or three more rounds of the 2 Hz targets
        task.cancel()
        parser = mavlink.MAVLink(None)
        got = []
        while True:
            try:
                data = gcs.recv(4096)
            except BlockingIOError:
                break
            for msg in parser.parse_buffer(data) or []:
                got.append(msg)
        return got

    try:
        frames = asyncio.run(asyncio.wait_for(go(), 60))
    finally:
        gcs.close()
    adsb = [m for m in frames if m.get_type() == "ADSB_VEHICLE"]
    assert len(adsb) >= 3 and all(m.get_srcSystem() == 245 for m in adsb)
    last = adsb[-1]
    assert last.callsign == "T1" and last.ICAO_address == ICAO_BASE
    datum = Datum.of(link)
    x, y, _ = datum.to_arena(last.lat / 1e7, last.lon / 1e7, last.altitude / 1000.0)
    # The recording ends with the target at x = 64, y = 60, going east at 2 m/s.
    assert x == pytest.approx(64.0, abs=0.5) and y == pytest.approx(60.0, abs=0.5)
    assert last.heading == 9000 and last.hor_velocity == pytest.approx(200, abs=5)
