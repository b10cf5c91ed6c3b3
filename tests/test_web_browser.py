"""The live map in a real browser: headless Chromium (Debian's chromium and chromium-driver, which
`make test` installs when missing) driven by Selenium, against the ground station of a running
stack (scenario 1 on a real clock). The page's UAV and target markers move, are drawn where
``GET /api/state`` says they are, and an alarm appears when a companion is killed."""

from __future__ import annotations

import json
import os
import re
import signal
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from uavtrack.demo import Component, stop_all
from uavtrack.link.signing import write_key

pytestmark = [pytest.mark.integration, pytest.mark.realclock]

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scenario1.yaml"
PY = sys.executable
CHROMIUM, CHROMEDRIVER = Path("/usr/bin/chromium"), Path("/usr/bin/chromedriver")


@pytest.fixture
def browser():
    if not (CHROMIUM.exists() and CHROMEDRIVER.exists()):
        pytest.fail("Debian's chromium and chromium-driver are missing: `make test` installs them")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = str(CHROMIUM)
    for flag in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                 "--disable-quic", "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--window-size=1400,900"):
        options.add_argument(flag)  # the machine's network is closed: no background fetches
    driver = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    driver.set_page_load_timeout(30)
    yield driver
    driver.quit()


def _markers(driver, kind: str) -> dict[str, dict[str, float]]:
    """Each drawn marker of ``kind`` (uav / target): its arena position (data-x-m, data-y-m) and
    where it is drawn (the SVG translate, in pixels), read in one go (the page redraws its
    markers several times a second)."""
    raw = driver.execute_script(
        "return [...document.querySelectorAll('g.' + arguments[0])].map((g) =>"
        " [g.id, g.dataset.xM, g.dataset.yM, g.getAttribute('transform')]);", kind)
    out = {}
    for name, x, y, transform in raw:
        a, b = map(float, re.match(r"translate\(([-\d.e]+) ([-\d.e]+)\)", transform).groups())
        out[name] = {"x": float(x), "y": float(y), "px": a, "py": b}
    return out


def _alarms(driver, kind: str) -> list[str]:
    return driver.execute_script(
        "return [...document.querySelectorAll('#alarms li.' + arguments[0])].map((e) =>"
        " e.textContent);", kind)


def _api(url: str) -> dict:
    with urllib.request.urlopen(url + "api/state", timeout=10) as reply:
        return json.loads(reply.read())


def _until(predicate, timeout_s: float, what: str, alive):
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        assert alive(), f"a process died while waiting for {what}"
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.2)


def test_the_live_map_follows_the_team_and_raises_an_alarm_when_a_companion_dies(
    tmp_path, port_offset, wait_for_text, browser
):
    key = tmp_path / "k"
    write_key(key)
    common = ["--config", str(CONFIG), "--port-offset", str(port_offset), "--signing-key",
              str(key)]  # fmt: skip
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    gs = Component("groundstation",
                   [PY, "-m", "groundstation.cli", *common, "--web", "127.0.0.1:0"],
                   tmp_path / "gs.log")  # fmt: skip
    comps = {s: Component(f"companion {s}", [PY, "-m", "companion.cli", "--sysid", str(s),
                                             "--auto-engage", *common], tmp_path / f"c{s}.log")
             for s in (1, 2, 3, 4)}  # fmt: skip
    mock = Component("sitl-mock", [PY, "-m", "sitl_mock.cli", *common, "--clock", "realtime",
                                   "--steps", "60", "--out", str(tmp_path / "out")],
                     tmp_path / "mock.log")  # fmt: skip
    procs = [gs, *comps.values(), mock]

    def alive() -> bool:  # all but the companion this test kills
        return all(c.returncode() is None or c.name == "companion 2" for c in procs)

    try:
        gs.start(env)
        log = wait_for_text(gs.log_path, "live map on http://", 60, alive)
        url = re.search(r"live map on (http://127\.0\.0\.1:\d+/)", log).group(1)
        for c in [*comps.values(), mock]:
            c.start(env)
        browser.get(url)
        _until(lambda: len(_markers(browser, "uav")) == 4 and _markers(browser, "target"), 60,
               "4 UAV markers and a target marker", alive)  # fmt: skip
        _until(lambda: int(browser.execute_script("return document.body.dataset.step || 0"))
               >= 3, 30, "step 3", alive)  # fmt: skip
        # Each companion's decision reaches the picture once it is engaged and deciding (on a
        # real clock each at its own pace).
        _until(lambda: all(u["state"] for u in _api(url)["uavs"]), 60,
               "every companion's decision", alive)  # fmt: skip
        first = _markers(browser, "uav")
        state = _api(url)
        # Drawn where the API says: one scale for every marker, the arena's y pointing up.
        height = state["arena"]["height_m"]
        scales = [m["px"] / m["x"] for m in first.values()]
        scale = scales[0]
        for m in first.values():
            assert m["px"] == pytest.approx(scale * m["x"], abs=0.5)
            assert m["py"] == pytest.approx(scale * (height - m["y"]), abs=0.5)
        # The page shows the picture of (nearly) this moment: within 2 steps of flight.
        by_id = {f"uav-{u['id']}": u for u in state["uavs"]}
        for name, m in first.items():
            u = by_id[name]
            assert abs(m["x"] - u["x_m"]) + abs(m["y"] - u["y_m"]) <= 2 * 2 * 2.0 + 0.5, name
        # Each companion's decision reached the picture: engaged, a tracking state, and the
        # page's table says the same.
        assert all(u["engaged"] and u["state"] in ("green", "red", "yellow")
                   for u in state["uavs"]), [(u["state"], u["engaged"]) for u in state["uavs"]]
        def rows():
            return browser.execute_script(
                "return [...document.querySelectorAll('#uav-rows tr')].map((r) =>"
                " [...r.cells].map((c) => c.textContent));")

        # The page is redrawn a quarter of a second at most after the API.
        shown = _until(lambda: (lambda r: r if all(c[1] in ("green", "red", "yellow")
                                                   for c in r) else None)(rows()),
                       5, "the states in the page's table", alive)  # fmt: skip
        assert [r[0] for r in shown] == ["U1", "U2", "U3", "U4"]
        assert all(r[3] == "yes" for r in shown), shown
        target = state["targets"][0]
        drawn = _markers(browser, "target")[f"target-{target['id']}"]
        assert abs(drawn["x"] - target["x_m"]) + abs(drawn["y"] - target["y_m"]) <= 2 * 2 * 4.0
        # The markers move: 3 s later every UAV is elsewhere (they fly at a fixed speed).
        time.sleep(3.0)
        later = _markers(browser, "uav")
        for name in first:
            moved = (abs(later[name]["x"] - first[name]["x"])
                     + abs(later[name]["y"] - first[name]["y"]))
            assert moved > 1.0, name
        assert _alarms(browser, "companion-silent") == []
        # A companion killed: the page raises the alarm within the silence limit and a margin.
        os.kill(comps[2].process.pid, signal.SIGKILL)
        killed = time.monotonic()
        alarm = _until(lambda: _alarms(browser, "companion-silent"), 15,
                       "the companion-silent alarm", alive)  # fmt: skip
        assert alarm == [alarm[0]] and re.fullmatch(r"companion 2 silent for \d+ s", alarm[0])
        # Not before the silence limit: 3 s after the last frame heard from it (which came at
        # most a second or so before the kill).
        after = _api(url)
        assert [a["uav"] for a in after["alarms"] if a["kind"] == "companion-silent"] == [2]
        assert after["uavs"][1]["companion_age_s"] > 3.0
        assert time.monotonic() - killed > 1.5
        assert all(u["companion_age_s"] < 3.0 for u in after["uavs"] if u["id"] != 2)
        shot = tmp_path / "live-map.png"
        assert browser.save_screenshot(str(shot)) and shot.stat().st_size > 20_000
    finally:
        stop_all(procs)
