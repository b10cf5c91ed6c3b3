"""The operator's picture (uavtrack/web/picture.py) and its web server (uavtrack/web/server.py),
in process: values by hand, the alarms at their boundaries, the token, and no commands."""

from __future__ import annotations

import asyncio
import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from aiohttp.test_utils import TestClient, TestServer

from planner.config import scenario_from_mapping
from planner.partition.planning_map import HULL_TOLERANCE_M
from uavtrack.web.picture import ELLIPSE_SCALE, Picture, ellipse
from uavtrack.web.server import WebConfigError, make_app, parse_address, read_token


@pytest.fixture
def picture(small_mapping) -> Picture:
    return Picture(scenario_from_mapping(small_mapping, "small.yaml"))


def _decision(state=1, target=0, aim=(10.0, 20.0), flags=1, step=0):
    return SimpleNamespace(state=state, target_index=target, aim_x=aim[0], aim_y=aim[1],
                           flags=flags, step=step, heading_change=0.0)  # fmt: skip


def _track(pic: Picture, time_s: float, x: float, y: float, var: float = 1.0) -> None:
    pic.track(time_s, 0, np.array([x, y, 1.0, 0.0]), np.eye(4) * var)


# ---------------------------------------------------------------------- the ellipse


def test_the_95_percent_ellipse_by_hand():
    assert ELLIPSE_SCALE == pytest.approx(2.447746830680816)  # sqrt(chi2(2).ppf(0.95))
    e = ellipse(np.diag([1.0, 4.0]))  # the major axis along y: -90° (axes lie in [-90°, 90°))
    assert e["major_m"] == pytest.approx(2 * ELLIPSE_SCALE)
    assert e["minor_m"] == pytest.approx(ELLIPSE_SCALE)
    assert e["angle_rad"] == pytest.approx(-math.pi / 2)
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    rot = np.array([[c, -s], [s, c]])
    e = ellipse(rot @ np.diag([9.0, 1.0]) @ rot.T)  # 3 x 1 standard deviations, turned 45°
    assert e["major_m"] == pytest.approx(3 * ELLIPSE_SCALE)
    assert e["minor_m"] == pytest.approx(ELLIPSE_SCALE)
    assert e["angle_rad"] == pytest.approx(math.pi / 4)
    e = ellipse(np.zeros((2, 2)))  # a perfect fix: a point, not NaN
    assert e["major_m"] == e["minor_m"] == 0.0 and -math.pi / 2 <= e["angle_rad"] < math.pi / 2


# ---------------------------------------------------------------------- what it computes


def test_the_loss_counts_steps_whose_estimate_no_disc_holds(picture):
    """UAV 1 at (20, 20) senses 40 m round it; UAV 2 is not heard yet."""
    picture.member(1, 20.0, 20.0, 0.0, 7)
    _track(picture, 0.0, 59.0, 20.0)  # 39 m away: inside
    picture.advance(0, 0.0)
    picture.advance(1, 1.0)
    _track(picture, 1.5, 60.0, 20.0)  # exactly 40 m: on the disc's edge, still inside
    picture.advance(2, 2.0)
    _track(picture, 2.5, 60.5, 20.0)  # outside
    picture.advance(3, 3.0)
    picture.advance(3, 3.0)  # the same step again (a resent tick): not counted twice
    picture.advance(4, 4.0)
    doc = picture.state(0.0)
    assert doc["targets"][0]["loss_steps"] == 2
    assert doc["targets"][0]["unseen_s"] == pytest.approx(2.0)  # in a disc at step 2 (2 s); now 4 s
    picture.member(2, 60.5, 30.0, 0.0, 7)  # UAV 2 heard, 10 m from the estimate
    picture.advance(5, 5.0)
    assert picture.state(0.0)["targets"][0]["loss_steps"] == 2


def test_an_untracked_target_is_not_counted_lost_and_its_fields_are_absent(picture):
    picture.member(1, 20.0, 20.0, 0.0, 7)
    for k in range(10):
        picture.advance(k, float(k))
    doc = picture.state(0.0)
    assert doc["targets"] == [{"id": "T1", "tracked": False, "loss_steps": 0}]
    assert doc["alarms"] == []


def test_the_alarms_at_their_boundaries(picture):
    picture.member(1, 20.0, 20.0, 0.0, 7)
    picture.heard(1, 10, wall_s=100.0)
    kinds = lambda wall: sorted(a["kind"] for a in picture.alarms(wall))  # noqa: E731
    assert kinds(103.0) == []  # 3 s: not yet silent
    assert kinds(103.01) == ["companion-silent"]
    picture.heard(1, 11, wall_s=104.0)
    picture.decision(1, _decision(flags=3), wall_s=104.0)  # engaged, the safety layer acted
    assert kinds(107.0) == ["safety"]
    assert kinds(109.0) == ["companion-silent", "safety"]  # the safety alarm lasts 5 s
    assert kinds(109.01) == ["companion-silent"]
    picture.heard(1, 14, wall_s=110.0)  # 12 and 13 lost
    assert picture.uavs[1].frames_lost == 2
    assert kinds(110.0) == ["link"]
    assert kinds(120.01) == ["companion-silent"]  # the loss is 10 s old: no longer an alarm
    text = [a["text"] for a in picture.alarms(110.0)]
    assert text == ["link of companion 1 lost 2 frames of 5"]
    # The target: seen in a disc at step 1 (1 s); lost from then on, an alarm past 5 s.
    _track(picture, 0.5, 30.0, 20.0)
    picture.advance(1, 1.0)
    _track(picture, 1.5, 200.0, 100.0)
    picture.advance(2, 2.0)
    picture.advance(6, 6.0)
    assert "target-lost" not in kinds(110.0)  # 5 s unseen: not yet
    picture.advance(7, 6.01)
    assert "target-lost" in kinds(110.0)


def test_sequence_numbers_wrap_and_a_restart_is_not_a_loss(picture):
    for seq in (254, 255, 0, 1):
        picture.heard(2, seq, 0.0)
    assert picture.uavs[2].frames_lost == 0
    picture.heard(2, 3, 0.0)  # 2 lost
    picture.heard(2, 200, 0.0)  # a jump of 196: a restarted companion, not 196 losses
    picture.heard(2, 201, 0.0)
    assert picture.uavs[2].frames_lost == 1 and picture.uavs[2].frames == 7
    picture.heard(9, 0, 0.0)  # not a UAV of the scenario: ignored
    assert 9 not in picture.uavs


def test_a_statustext_stands_for_the_plan_until_a_decision_is_heard(picture):
    picture.member(1, 20.0, 20.0, 0.0, 7)
    picture.statustext(1, "uavtrack 1: green, target T1", 3.0)
    picture.statustext(1, "uavtrack 1: engaged in OFFBOARD", 3.0)  # not a plan
    picture.statustext(1, "uavtrack 1: magic, target T1", 3.0)  # not a state
    uav = picture.state(0.0)["uavs"][0]
    assert (uav["state"], uav["target"], uav["aim_m"]) == ("green", "T1", None)
    picture.statustext(1, "uavtrack 1: yellow, target -", 4.0)
    uav = picture.state(0.0)["uavs"][0]
    assert (uav["state"], uav["target"]) == ("yellow", None)
    picture.decision(1, _decision(state=2, target=0, aim=(10.0, 20.0)), 5.0)
    uav = picture.state(0.0)["uavs"][0]
    assert (uav["state"], uav["target"], uav["aim_m"], uav["engaged"]) == ("red", "T1",
                                                                            [10.0, 20.0], True)
    picture.decision(1, _decision(state=4, target=255, aim=(math.nan, math.nan), flags=0), 6.0)
    uav = picture.state(0.0)["uavs"][0]
    assert (uav["state"], uav["target"], uav["aim_m"], uav["engaged"]) == ("search", None, None,
                                                                            False)
    assert [e["text"] for e in picture.state(0.0)["events"]][:2] == [
        "uavtrack 1: green, target T1", "uavtrack 1: engaged in OFFBOARD"]


def test_the_regions_are_each_uavs_mda_voronoi_cells_and_the_document_is_strict_json(picture):
    """UAV 1 low on the left, UAV 2 high on the right, both heading away from each other: the
    cells near each are its own, the obstacle's cells are -1."""
    picture.member(1, 30.0, 30.0, math.pi, 7)
    picture.member(2, 270.0, 90.0, 0.0, 7)
    for k in range(30):  # a track with history: intents and paths are drawn
        _track(picture, k * 0.1, 60.0 + 0.1 * k, 60.0)
    picture.advance(1, 3.0)
    doc = picture.state(0.0)
    text = json.dumps(doc, allow_nan=False)
    assert json.loads(text) == doc
    r = doc["regions"]
    labels = np.array(r["labels"]).reshape(r["ny"], r["nx"])
    cw, ch = r["cell_m"]
    at = lambda x, y: labels[int(y // ch), int(x // cw)]  # noqa: E731
    assert r["uav_ids"] == [1, 2]
    assert at(30, 30) == 0 and at(270, 90) == 1 and at(150, 60) == -1  # the box at the centre
    assert r["nx"] * cw == pytest.approx(300) and r["ny"] * ch == pytest.approx(120)
    target = doc["targets"][0]
    assert target["intent"] in ("maintain", "trend", "reverse") and target["paths"]
    assert sum(p["probability"] for p in target["paths"]) == pytest.approx(1.0, abs=0.01)
    assert [len(h) for h in doc["hulls"]] == [4]  # the box inflated by d_min: still a box
    xs = [x for x, _ in doc["hulls"][0]]
    grown = 5 + HULL_TOLERANCE_M  # d_min, and the hulls' simplification margin
    assert min(xs) == pytest.approx(140 - grown) and max(xs) == pytest.approx(160 + grown)


# ---------------------------------------------------------------------- the server


def test_parse_address_and_read_token(tmp_path: Path):
    assert parse_address("8080") == ("127.0.0.1", 8080)
    assert parse_address("[::1]:81") == ("::1", 81)
    for bad in ("x", "1.2.3.4:70000", ""):
        with pytest.raises(WebConfigError, match="^--web"):
            parse_address(bad)
    assert read_token("127.0.0.1", None) is None
    assert read_token("localhost", None) is None
    with pytest.raises(WebConfigError, match="not a loopback address.*--web-token-file"):
        read_token("0.0.0.0", None)
    token = tmp_path / "token"
    token.write_text("s3cret-token\nignored\n")
    assert read_token("0.0.0.0", token) == "s3cret-token"
    token.write_text("short\n")
    with pytest.raises(WebConfigError, match="at least 8 characters"):
        read_token("0.0.0.0", token)
    with pytest.raises(WebConfigError, match="No such file"):
        read_token("0.0.0.0", tmp_path / "missing")


def _with_client(app, body):
    async def go():
        async with TestClient(TestServer(app, host="127.0.0.1")) as client:
            return await body(client)

    return asyncio.run(go())


def test_the_server_serves_the_page_and_the_state_and_takes_no_commands():
    calls = []

    def source(frame):
        calls.append(frame)
        return {"step": 3}

    async def body(client):
        page = await client.get("/")
        assert page.status == 200 and "<svg" in await page.text()
        state = await client.get("/api/state")
        assert state.status == 200 and await state.json() == {"step": 3}
        assert state.headers["Cache-Control"] == "no-store"
        assert (await client.get("/api/state?frame=2")).status == 404  # live: no frames
        for method in ("POST", "PUT", "DELETE", "PATCH"):
            assert (await client.request(method, "/api/state")).status == 405
        assert (await client.get("/api/command")).status == 404
        async with client.ws_connect("/ws") as ws:
            await ws.send_str('{"command": "land"}')  # read and dropped
            first = await ws.receive_json(timeout=5)
            second = await ws.receive_json(timeout=5)
        assert first == second == {"step": 3}

    _with_client(make_app(source), body)
    assert calls[:1] == [None] and set(calls) == {None}


def test_a_token_guards_every_route_and_a_replay_serves_its_frames():
    frames = [{"step": 0}, {"step": 1}]

    def source(frame):
        return frames[0 if frame is None else frame]

    async def body(client):
        for path in ("/", "/api/state", "/api/state?token=wrong-token"):
            assert (await client.get(path)).status == 401
        assert (await client.get("/api/state?token=right-token")).status == 200
        ok = await client.get("/api/state?frame=1",
                              headers={"Authorization": "Bearer right-token"})  # fmt: skip
        assert ok.status == 200 and await ok.json() == {"step": 1}
        missing = await client.get("/api/state?frame=2&token=right-token")
        assert missing.status == 404
        assert (await client.get("/api/state?frame=x&token=right-token")).status == 404
        assert (await client.get("/ws?token=right-token")).status == 404  # a replay: no socket

    _with_client(make_app(source, token="right-token", live=False), body)


# ---------------------------------------------------------------------- what is refused


def test_a_statustext_cannot_name_an_unknown_target_or_sender(picture):
    picture.statustext(1, "uavtrack 1: green, target <svg/onload=alert(1)>", 1.0)
    picture.statustext(9, "uavtrack 9: green, target T1", 1.0)  # not a UAV of the scenario
    doc = picture.state(0.0)
    assert doc["uavs"][0]["target"] is None and doc["uavs"][0]["state"] is None
    assert [e["from"] for e in doc["events"]] == [1]  # kept as text, only from a known UAV


def test_non_finite_poses_and_tracks_are_ignored_and_the_document_stays_strict(picture):
    picture.member(1, math.nan, 20.0, 0.0, 7)
    picture.member(2, 20.0, 100.0, math.inf, 7)
    picture.track(0.0, 0, np.array([math.nan, 1.0, 0.0, 0.0]), np.eye(4))
    picture.track(0.1, 0, np.array([1.0, 1.0, 0.0, 0.0]), np.full((4, 4), math.inf))
    doc = picture.state(0.0)
    assert [u["heard"] for u in doc["uavs"]] == [False, False]
    assert doc["targets"][0]["tracked"] is False
    json.dumps(doc, allow_nan=False)


def test_skipped_steps_each_count_and_an_obstacle_blocks_the_view(picture):
    """Steps 0, 1, then 5 (a real clock's step jumps): four steps lost while out of view. Then
    the estimate 30 m behind the 20 m box at (150, 60), seen from 45 m away: in the disc, but
    the box is in the way (eq. 2's line of sight), so still lost."""
    picture.member(1, 20.0, 20.0, 0.0, 7)
    _track(picture, 0.0, 200.0, 20.0)
    for step in (0, 1, 5):
        picture.advance(step, float(step))
    assert picture.targets[0].lost_steps == 5 - 0  # steps 1-5, judged by what is known now
    picture.member(1, 125.0, 60.0, 0.0, 7)
    _track(picture, 5.5, 170.0, 60.0)  # 45 m east of the UAV, past the box (140-160)
    picture.advance(6, 6.0)
    assert picture.targets[0].lost_steps == 6
    picture.member(1, 170.0, 25.0, 0.0, 7)  # 35 m south of it, in clear view
    picture.advance(7, 7.0)
    assert picture.targets[0].lost_steps == 6


def test_the_regions_leave_out_a_uav_whose_companion_is_silent(picture):
    picture.member(1, 30.0, 30.0, 0.0, 7)
    picture.member(2, 270.0, 90.0, 0.0, 3)  # armed and guided, its companion not heard
    picture.advance(1, 1.0)
    r = picture.state(0.0)["regions"]
    assert r["uav_ids"] == [1]
    assert set(r["labels"]) == {-1, 0}
    picture.member(2, 270.0, 90.0, 0.0, 7)  # heard again: the same step is partitioned anew
    assert picture.state(0.0)["regions"]["uav_ids"] == [1, 2]


def test_a_failing_picture_never_keeps_the_ground_station_from_answering_the_world(
    small_mapping, caplog
):
    from groundstation.service import GroundStationService
    from uavtrack.link.dialect import load

    mav = load()

    class Link:
        def __init__(self):
            self.mav, self.sent = mav, []

        def send(self, msg, *args):
            self.sent.append(msg.get_type())

    class Broken(Picture):
        def advance(self, *args, **kwargs):
            raise RuntimeError("a bug in the picture")

    scenario = scenario_from_mapping(small_mapping, "small.yaml")
    gs = GroundStationService(scenario, picture=Broken(scenario))
    gs.team, gs.feed = Link(), Link()
    for step in (1, 2):
        tick = mav.MAVLink_uavtrack_world_tick_message(step * 1_000_000, step, 10, 0)
        gs._tick(tick, ("127.0.0.1", 9))
    assert gs.feed.sent == ["UAVTRACK_LOCKSTEP_ACK"] * 2
    assert gs.counts["picture_errors"] == 2
    assert caplog.text.count("the operator's picture failed") == 1  # said once, in full


def test_a_picture_that_cannot_be_written_is_a_500_and_the_socket_goes_on():
    """The first two pictures hold a NaN (a bug): the API answers 500, the socket skips that
    push and sends the next."""
    calls = {"n": 0}

    def source(frame):
        calls["n"] += 1
        return {"x": math.nan} if calls["n"] in (1, 2) else {"n": calls["n"]}

    async def check(client):
        assert (await client.get("/api/state")).status == 500
        async with client.ws_connect("/ws") as ws:
            first = await ws.receive_json(timeout=5)  # the NaN push was skipped, not fatal
        assert first == {"n": 3}

    _with_client(make_app(source), check)


def test_a_page_of_another_site_is_refused():
    async def body(client):
        assert (await client.get("/api/state", headers={"Origin": "http://evil.example"})).status == 403
        host = f"{client.server.host}:{client.server.port}"
        assert (await client.get("/api/state", headers={"Origin": f"http://{host}"})).status == 200
        assert (await client.get("/api/state")).status == 200  # no Origin: a script, not a page

    _with_client(make_app(lambda frame: {"step": 0}), body)
