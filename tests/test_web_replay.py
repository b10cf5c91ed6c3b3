"""``uavtrack replay``: a recorded stack run (lockstep, scenario 2) back in the operator's picture,
frame by frame, checked against the mock's own record of the run; and the command served."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from uavtrack.config_io import load_scenario
from uavtrack.demo import run_stack
from uavtrack.usage import UsageError
from uavtrack.web.replay import replay_frames

pytestmark = pytest.mark.integration

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "configs" / "scenario2.yaml"
STEPS = 20


def test_the_replay_is_the_run_frame_by_frame_and_the_command_serves_it(
    tmp_path, port_offset, refused_in_one_line
):
    out = tmp_path / "stack"
    result = run_stack(CONFIG, "strategy", 0, out, steps=STEPS, port_offset=port_offset,
                       progress=None)  # fmt: skip
    frames = replay_frames(out / "sitl-mock.tlog", load_scenario(CONFIG), progress=None)
    assert [f["step"] for f in frames] == list(range(STEPS + 1))
    assert [f["replay"] for f in frames[:2]] == [{"frame": 0, "frames": STEPS + 1},
                                                 {"frame": 1, "frames": STEPS + 1}]
    # Every UAV where the mock's own record has it at each decision instant (float32 telemetry
    # through the datum: centimetres).
    truth = np.array(result["decision_positions_m"])
    drawn = np.array([[[u["x_m"], u["y_m"]] for u in f["uavs"]] for f in frames])
    np.testing.assert_allclose(drawn, truth, atol=0.05)
    # The companions' states and targets from their STATUSTEXTs, once they have spoken.
    last = frames[-1]
    assert {u["state"] for u in last["uavs"]} <= {"green", "red", "yellow"}
    assert all(u["state"] is not None for u in last["uavs"])
    assert {u["target"] for u in last["uavs"]} - {None} <= {"T1", "T2"}
    # The fused targets, and the loss as the operator can know it, near the true loss.
    assert all(t["tracked"] for t in last["targets"])
    for t, true_loss in zip(last["targets"], result["tracking_loss"], strict=True):
        assert abs(t["loss_steps"] - true_loss) <= 3, (t["id"], t["loss_steps"], true_loss)
    json.dumps(frames, allow_nan=False)


    # The command: refusals in one line, then the frames served until it is stopped.
    cmd = [sys.executable, "-m", "uavtrack.cli", "replay"]
    missing = subprocess.run([*cmd, str(out / "nope.tlog")], capture_output=True, text=True,
                             cwd=ROOT)  # fmt: skip
    refused_in_one_line(missing.stderr, "nope.tlog: no such file", missing.returncode)
    open_web = subprocess.run([*cmd, str(out / "sitl-mock.tlog"), "--web", "0.0.0.0:0"],
                              capture_output=True, text=True, cwd=ROOT)  # fmt: skip
    refused_in_one_line(open_web.stderr, "--web-token-file", open_web.returncode)
    proc = subprocess.Popen([*cmd, str(out / "sitl-mock.tlog"), "--web", "127.0.0.1:0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            cwd=ROOT)  # fmt: skip
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # the config comes from result.json beside the .tlog
        url = re.search(r"open (http://127\.0\.0\.1:\d+/)", line).group(1)
        assert f"{STEPS + 1} frames (steps 0-{STEPS})" in line
        with urllib.request.urlopen(url + "api/state?frame=7", timeout=10) as reply:
            frame = json.loads(reply.read())
        assert frame["step"] == 7 and frame["replay"] == {"frame": 7, "frames": STEPS + 1}
        with pytest.raises(urllib.error.HTTPError) as err:
            urllib.request.urlopen(url + f"api/state?frame={STEPS + 1}", timeout=10)
        assert err.value.code == 404
    finally:
        proc.terminate()
        start = time.monotonic()
        proc.wait(20)
    assert time.monotonic() - start < 20


def test_replay_refuses_a_recording_without_ticks(tmp_path):
    empty = tmp_path / "empty.tlog"
    empty.write_bytes(b"")
    with pytest.raises(UsageError, match="no world ticks in this recording"):
        replay_frames(empty, load_scenario(CONFIG), progress=None)
