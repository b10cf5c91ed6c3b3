"""`uavtrack feed`: recorded observations read, checked and replayed into a real ground-station
service over loopback, whose tracks a listening companion receives."""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import pytest

from groundstation.service import GroundStationService
from planner.config import scenario_from_mapping
from uavtrack import service
from uavtrack.feed import Observation, read_feed, replay
from uavtrack.link import ids
from uavtrack.link.endpoint import Endpoint, LinkUrl
from uavtrack.usage import UsageError

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def scenario(small_mapping):
    return scenario_from_mapping(small_mapping, "small")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "rec.csv"
    path.write_text(text, encoding="utf-8")
    return path


def test_rows_by_id_or_index_in_the_arena_or_geodetic(tmp_path, scenario, tangent_plane_deg):
    arena = write(tmp_path, "time_s,station,target,x_m,y_m,vx_mps,vy_mps\n"
                            "0.0,GS1,T1,60.5,59.5,2.0,0.1\n1,1,0,61,60,2,0\n")  # fmt: skip
    assert read_feed(arena, scenario) == [
        Observation(0.0, 0, 0, 60.5, 59.5, 2.0, 0.1), Observation(1.0, 1, 0, 61.0, 60.0, 2.0, 0.0)
    ]
    link = scenario.link
    datum = (link.home_lat_deg, link.home_lon_deg, link.home_alt_m)
    lat, lon = tangent_plane_deg(*datum, 60.0, 40.0)
    geo = write(tmp_path, " time_s , station,target,lat_deg,lon_deg,vx_mps,vy_mps\n"
                          f"2.5,GS2,T1,{lat:.9f},{lon:.9f},0,-1\n")  # fmt: skip
    (ob,) = read_feed(geo, scenario)
    assert (ob.time_s, ob.station_index, ob.target_index, ob.vy_mps) == (2.5, 1, 0, -1.0)
    assert ob.x_m == pytest.approx(60.0, abs=0.01) and ob.y_m == pytest.approx(40.0, abs=0.01)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("time_s,station,target,x_m,y_m,vx_mps\n", "the header lacks vy_mps"),
        ("time_s,station,target,vx_mps,vy_mps\n", "the header lacks x_m, y_m (or lat_deg"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n", "no observations"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n0,GS9,T1,1,2,3,4\n",
         "rec.csv:2: unknown station 'GS9' (the scenario's: GS1, GS2)"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n0,GS1,7,1,2,3,4\n",
         "rec.csv:2: unknown target '7'"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n0,GS1,T1,1,north,3,4\n",
         "rec.csv:2: y_m must be a number, got 'north'"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n0,GS1,T1,1,2,nan,4\n",
         "rec.csv:2: vx_mps must be finite"),
        ("time_s,station,target,x_m,y_m,vx_mps,vy_mps\n1,GS1,T1,1,2,3,4\n0.5,GS1,T1,1,2,3,4\n",
         "rec.csv:3: time_s 0.5 is before the row above (1)"),
        ("time_s,station,target,lat_deg,lon_deg,vx_mps,vy_mps\n0,GS1,T1,91,8,0,0\n",
         "rec.csv:2: lat_deg / lon_deg out of range"),
    ],
)  # fmt: skip
def test_bad_recordings_are_refused_with_the_line(tmp_path, scenario, text, message):
    with pytest.raises(UsageError) as err:
        read_feed(write(tmp_path, text), scenario)
    assert message in str(err.value)


def test_replay_feeds_a_ground_station_whose_tracks_a_companion_gets(
    port_offset, small_mapping, write_config, straight_recording
):
    config = write_config(small_mapping)
    scenario = service.load(str(config), port_offset)
    link = scenario.link
    # Both stations see T1 at x = 60 + 2 t, y = 60, 10 Hz for 2 s (noise-free).
    observations = read_feed(straight_recording, scenario)

    async def go() -> list[tuple[float, float, float]]:
        gs = GroundStationService(scenario)
        task = asyncio.ensure_future(gs.run(exit_at_end=False))
        tracks: list[tuple[float, float, float]] = []

        def got(msg, addr):
            if msg.get_type() == "UAVTRACK_TRACK":
                tracks.append((msg.time_usec / 1e6, msg.x, msg.y))

        me = await Endpoint.open(
            "companion 1", LinkUrl("udpout", "127.0.0.1", link.groundstation_companion_port), got
        )
        hb = me.mav.MAVLink_heartbeat_message(ids.MAV_TYPE_ONBOARD_CONTROLLER, 8, 0, 0, 4, 3)
        for _ in range(100):  # until the service is up and knows this companion
            me.send(hb, 1, ids.COMPANION_COMPID)
            await asyncio.sleep(0.05)
            if gs.companions:
                break
        url = LinkUrl("udpout", "127.0.0.1", link.groundstation_port)
        lines: list[str] = []
        sent = await replay(observations, url, speed=4.0, say=lines.append)
        await asyncio.sleep(0.3)
        task.cancel()
        me.close()
        assert sent == 42
        return tracks

    tracks = asyncio.run(asyncio.wait_for(go(), 60))
    # One fused sample per recorded instant (the last may wait for a newer one), on the
    # recording's clock, where the stations saw the target.
    assert len(tracks) >= 20
    assert [t for t, _, _ in tracks] == pytest.approx([k / 10 for k in range(len(tracks))])
    t_end, x_end, y_end = tracks[-1]
    assert x_end == pytest.approx(60 + 2 * t_end, abs=0.5) and y_end == pytest.approx(60, abs=0.5)


def test_feed_command_refuses_bad_input_in_one_line(tmp_path, refused_in_one_line):
    rec = write(tmp_path, "time_s,station,target,x_m,y_m,vx_mps,vy_mps\n0,GS1,T9,1,2,3,4\n")
    for argv, message in [
        ([str(rec)], "unknown target 'T9'"),
        ([str(tmp_path / "none.csv")], "none.csv: No such file"),
        ([str(rec), "--speed", "0"], "--speed must be > 0"),
    ]:
        out = subprocess.run(
            [sys.executable, "-m", "uavtrack.cli", "feed", *argv, "--config",
             str(ROOT / "configs" / "scenario1.yaml")],
            capture_output=True, text=True, timeout=60, cwd=ROOT,
        )  # fmt: skip
        refused_in_one_line(out.stderr, message, out.returncode)
