"""Shared fixtures: a small valid scenario that each test can alter, loopback port blocks, log
polling, a sitl-mock process, the one-line refusal check, a stub policy, and planner snapshots
built by hand."""

from __future__ import annotations

import copy
import fcntl
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENARIO1 = ROOT / "configs" / "scenario1.yaml"

_SMALL: dict[str, Any] = {
    "name": "small",
    "arena": {"width_m": 300, "height_m": 120},
    "time": {"dt_s": 1.0, "physics_rate_hz": 10, "steps": 20},
    "obstacles": [{"id": "box", "shape": "rectangle", "center_m": [150, 60], "size_m": [20, 20]}],
    "uavs": [
        {
            "id": 1,
            "position_m": [20, 20],
            "heading_deg": 0,
            "speed_mps": 1.5,
            "turn_limit_deg": 90,
            "turn_rate_deg_s": None,
            "sensing_radius_m": 40,
        },
        {
            "id": 2,
            "position_m": [20, 100],
            "heading_deg": 0,
            "speed_mps": 1.5,
            "turn_limit_deg": 90,
            "turn_rate_deg_s": None,
            "sensing_radius_m": 40,
        },
    ],
    "targets": [
        {
            "id": "T1",
            "start_m": [60, 60],
            "heading_deg": 0,
            "speed": {
                "base_mps": 2.0,
                "boost_min_mps": 1.0,
                "boost_max_mps": 2.0,
                "uav_scale_m": 40,
                "cover_scale_m": 20,
            },
            "behaviour": {"kind": "waypoints", "points_m": [[280, 60]]},
            "process_noise_mps2": 0.0,
        },
    ],
    "ground_stations": [
        {"id": "GS1", "position_m": [0, 0], "position_noise_m": 3.0, "velocity_noise_mps": 0.5},
        {"id": "GS2", "position_m": [300, 120], "position_noise_m": 3.0, "velocity_noise_mps": 0.5},
    ],
    "fusion": {"method": "average", "process_noise_mps2": 0.5},
    "algorithm": {
        "sensing_threshold": 200,
        "xi": 10,
        "d_bar_m": 100,
        "d_min_m": 5,
        "alpha": 1,
        "beta": 3,
        "alpha_tilde": 0.6667,
        "beta_tilde": 0.3333,
        "h_bar": 12,
        "delta_m": 20,
        "sigma": 0.6,
        "gamma": 0.9,
        "initial_exploration": 0.125,
        "dt_o_s": 2.5,
        "dt_p_bar_s": 1.5,
        "learning_cycles": 500,
        "learning_steps": 80,
    },
}



def rice_disc_probability(radius: float, gap: float, sigma: float) -> float:
    """P(|X| <= r) for X ~ N(μ, σ² I₂), |μ| = gap: the Rice density of |X| integrated over
    [0, r] by scipy.integrate.quad, a reference for the planner's non-central χ²
    (planner/predict/spread.py) computed another way; σ -> 0 is the hard disc."""
    import math

    from scipy.integrate import quad
    from scipy.special import i0e

    if sigma < 1e-6:
        return 1.0 if gap < radius else 0.5 if gap == radius else 0.0

    def density(rho: float) -> float:  # ρ/σ² exp(-(ρ² + g²) / 2σ²) I₀(ρ g / σ²), I₀ scaled
        scaled = float(i0e(rho * gap / sigma**2))
        return rho / sigma**2 * math.exp(-((rho - gap) ** 2) / (2 * sigma**2)) * scaled

    return quad(density, 0.0, radius, points=[min(gap, radius)], epsabs=1e-13, limit=200)[0]


@pytest.fixture
def small_mapping() -> dict[str, Any]:
    """A fresh deep copy of a small, valid, non-square scenario (300 m x 120 m)."""
    return copy.deepcopy(_SMALL)


@pytest.fixture
def straight_recording(tmp_path: Path) -> Path:
    """A recording (`uavtrack feed` CSV) of the small scenario's T1 seen by both its stations at
    x = 60 + 2 t, y = 60, going east at 2 m/s, every 0.1 s for 2 s, noise-free."""
    rows = ["time_s,station,target,x_m,y_m,vx_mps,vy_mps"]
    for k in range(21):
        t = k / 10
        rows += [f"{t},GS1,T1,{60 + 2 * t},60,2,0", f"{t},GS2,T1,{60 + 2 * t},60,2,0"]
    path = tmp_path / "straight.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.fixture
def terminal_sigint():
    """A ``preexec_fn`` for a child that must see Ctrl-C as a terminal delivers it: a test run
    started in the background (`make test &`) inherits SIGINT ignored, and Python then never
    raises KeyboardInterrupt."""
    return _default_sigint


@pytest.fixture
def write_config(tmp_path: Path):
    def write(data: Any, name: str = "scenario.yaml") -> Path:
        path = tmp_path / name
        path.write_text(data if isinstance(data, str) else yaml.safe_dump(data), encoding="utf-8")
        return path

    return write


# Port offsets for tests that open a whole stack on loopback: each test gets a block of 100 ports
# that no other test, in this run or in another run on the machine, holds. A block is taken by an
# exclusive lock on a file named after it (released when the process ends, even if it is killed),
# and only if none of its ports is bound by anyone else at the moment.
_PORT_LOCK_DIR = Path(tempfile.gettempdir()) / "uavtrack-test-ports"
_BLOCK_SIZE = 100
_held_blocks: list[Any] = []


def _ports_free(offset: int) -> bool:
    """The block's ports of the default layout (14539-14639 moved by ``offset``) are all free."""
    for port in range(14539 + offset, 14539 + offset + _BLOCK_SIZE):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


@pytest.fixture
def port_offset() -> int:
    """A --port-offset whose 100 ports are this test's alone."""
    _PORT_LOCK_DIR.mkdir(exist_ok=True)
    for offset in range(2000, 50000, _BLOCK_SIZE):
        handle = (_PORT_LOCK_DIR / f"{offset}.lock").open("w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        if _ports_free(offset):
            _held_blocks.append(handle)  # held until this test process ends
            return offset
        handle.close()
    raise RuntimeError("no free block of 100 loopback ports between 16539 and 64539")


@pytest.fixture
def wait_for_text():
    """``wait(path, text, timeout_s, alive=None)``: poll a log file until ``text`` is in it.

    Fails when the deadline passes, or as soon as ``alive()`` (if given) returns False.
    """

    def wait(path: Path, text: str, timeout_s: float = 60.0, alive=None) -> str:
        deadline = time.monotonic() + timeout_s
        while True:
            content = path.read_text(errors="replace") if path.exists() else ""
            if text in content:
                return content
            assert alive is None or alive(), f"gave up waiting for {text!r} in {path.name}"
            assert time.monotonic() < deadline, f"{text!r} never appeared in {path.name}"
            time.sleep(0.05)

    return wait


@pytest.fixture
def scenario_with_link(tmp_path: Path):
    """``write(mavlink, base=scenario 1, name=...)``: a copy of a scenario file whose
    ``mavlink`` section is ``mavlink``; returns its path."""

    def write(mavlink: dict[str, Any], base: Path = SCENARIO1, name: str = "linked.yaml") -> Path:
        data = yaml.safe_load(base.read_text(encoding="utf-8"))
        data["mavlink"] = mavlink
        path = tmp_path / name
        path.write_text(yaml.safe_dump(data), encoding="utf-8")
        return path

    return write


@pytest.fixture
def start_mock(tmp_path: Path, wait_for_text):
    """``start(config, port_offset, steps, *extra)``: sitl-mock on a real clock as its own
    process, once it serves its GCS link; its log is ``tmp_path/mock.log`` and its result goes to
    ``tmp_path/out``. Every mock started is stopped when the test ends."""
    started: list[subprocess.Popen[bytes]] = []

    def start(config: Path, port_offset: int, steps: int, *extra: str) -> subprocess.Popen[bytes]:
        log_path = tmp_path / "mock.log"
        log = log_path.open("wb")
        proc = subprocess.Popen(
            [sys.executable, "-m", "sitl_mock.cli", "--config", str(config), "--clock",
             "realtime", "--steps", str(steps), "--port-offset", str(port_offset), "--out",
             str(tmp_path / "out"), *extra],
            stdout=log, stderr=subprocess.STDOUT, cwd=ROOT,
        )  # fmt: skip
        started.append(proc)
        wait_for_text(log_path, "GCS link", 30.0, alive=lambda: proc.poll() is None)
        return proc

    yield start
    for proc in started:
        stop_process(proc)


def stop_process(proc: subprocess.Popen[Any]) -> None:
    """SIGTERM, then SIGKILL after 10 s."""
    if proc.poll() is None:
        proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(10)


@pytest.fixture
def stop():
    """:func:`stop_process` for tests that start processes of their own."""
    return stop_process


@pytest.fixture
def refused_in_one_line():
    """``check(stderr, message, code)``: a refusal is exit status 2, one line holding
    ``message``, and no traceback."""

    def check(stderr: str, message: str, code: int) -> None:
        assert code == 2, (code, stderr)
        assert message in stderr, stderr
        assert "Traceback" not in stderr, stderr
        assert len(stderr.strip().splitlines()) == 1, stderr

    return check


class _ConstantPolicy:
    """Asks every UAV for the same heading change each step (``dpsi_rad``: scalar or (N,))."""

    name = "constant"

    def __init__(self, dpsi_rad: Any) -> None:
        self.dpsi_rad = np.asarray(dpsi_rad, dtype=float)

    def reset(self, scenario: Any, rng: np.random.Generator) -> None:
        pass

    def decide(self, snapshot: Any) -> np.ndarray:
        return np.broadcast_to(self.dpsi_rad, (len(snapshot.uavs),)).astype(float)


@pytest.fixture
def constant_policy():
    """``make(dpsi_rad)``: a stub policy that asks for the same heading change every step
    (0: every UAV flies straight on)."""
    return _ConstantPolicy


def _tangent_plane_deg(
    lat0_deg: float, lon0_deg: float, alt0_m: float, east_m: float, north_m: float
) -> tuple[float, float]:
    """Latitude, longitude of a point ``east_m``, ``north_m`` from (lat0, lon0), ``alt0_m``
    above the WGS 84 ellipsoid, by the radii of curvature there (meridian M + h, prime vertical
    N + h): to ~1e-8 degrees over a few hundred metres (the plane's curvature is left out). An
    independent check of the datum's pymap3d conversion."""
    a, f = 6_378_137.0, 1 / 298.257223563
    e2 = f * (2 - f)
    s = np.sin(np.radians(lat0_deg))
    m = a * (1 - e2) / (1 - e2 * s * s) ** 1.5 + alt0_m
    n = a / np.sqrt(1 - e2 * s * s) + alt0_m
    lat = lat0_deg + np.degrees(north_m / m)
    lon = lon0_deg + np.degrees(east_m / (n * np.cos(np.radians(lat0_deg))))
    return float(lat), float(lon)


@pytest.fixture
def tangent_plane_deg():
    """``(lat0, lon0, alt0_m, east_m, north_m) -> (lat, lon)``, independent of pymap3d."""
    return _tangent_plane_deg


@pytest.fixture
def planner_snapshot():
    """A factory of planner snapshots at step 30, t = 6 s (Δt = 1 s). UAVs are given as
    ``(id, (x, y))``: heading east at 1.5 m/s, a 40 m sensor, a 90° turn limit. Targets are
    given as ``(id, position now, velocity)``: each a fused track that has flown straight at that
    velocity for the last 6 s, sampled at 10 Hz."""
    import math

    from planner.sim.snapshot import Snapshot, TrackView, UavPose, frozen_array

    def track(tid: str, now_m, vel_m_s) -> TrackView:
        t = np.arange(0.0, 6.01, 0.1)
        vel = np.asarray(vel_m_s, dtype=float)
        pts = np.asarray(now_m, dtype=float) + (t[:, None] - 6.0) * vel
        return TrackView.from_history(tid, t, pts, np.repeat([vel], len(t), 0))

    def make(uavs, tracks, world, algorithm) -> Snapshot:
        turn_rad = math.radians(90)
        poses = tuple(UavPose(i, frozen_array(p), 0.0, 1.5, 40.0, turn_rad) for i, p in uavs)
        views = tuple(track(*tr) for tr in tracks)
        return Snapshot(30, 6.0, 1.0, views, poses, world, algorithm)

    return make


@pytest.fixture
def flown_to():
    """A factory: ``flown_to(config, policy, steps)`` resets ``policy`` (strategy seed 1) and
    flies it ``steps`` decision steps of the scenario ``config`` (world seed 0), and returns the
    snapshot of the next step, not yet decided on."""
    from planner.sim.simulator import LiveRun
    from planner.world.geometry import WorldMap
    from uavtrack.config_io import load_scenario

    def fly(config: str, policy: Any, steps: int) -> Any:
        sc = load_scenario(config)
        live = LiveRun(sc, WorldMap.from_scenario(sc), np.random.default_rng(0))
        policy.reset(sc, np.random.default_rng(1))
        for _ in range(steps):
            snap = live.snapshot()
            live.apply(snap, policy.decide(snap))
        return live.snapshot()

    return fly
