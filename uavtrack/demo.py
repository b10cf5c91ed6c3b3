"""``uavtrack demo``: the whole stack as separate OS processes, then the in-process cross-check.

Starts ``groundstation``, ``sitl-mock --clock lockstep`` and one ``companion`` per UAV, each its
own Python process talking MAVLink 2 over loopback UDP; waits for the run to end; stops every
process (also on Ctrl-C, or when one dies: it says which); then runs the in-process simulator
with the same config, seed and policy and prints both tracking-loss tables side by side.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from uavtrack.usage import UsageError

STOP_GRACE_S = 5.0


class StackFailure(Exception):
    """A component died or the run did not finish; the message says which."""


@dataclass
class Component:
    name: str
    argv: list[str]
    log_path: Path
    process: subprocess.Popen[bytes] | None = None
    log_file: IO[bytes] | None = None

    def start(self, env: dict[str, str]) -> None:
        self.log_file = self.log_path.open("wb")
        self.process = subprocess.Popen(
            self.argv, stdout=self.log_file, stderr=subprocess.STDOUT, env=env
        )

    def returncode(self) -> int | None:
        return None if self.process is None else self.process.poll()

    def log_tail(self, lines: int = 5) -> str:
        try:
            text = self.log_path.read_text(errors="replace").strip().splitlines()
        except OSError:
            return ""
        return "\n".join(f"    {line}" for line in text[-lines:])


def stop_all(components: list[Component]) -> None:
    """SIGTERM every live process, SIGKILL what is left after a grace period; no orphans."""
    live = [c for c in components if c.process is not None and c.process.poll() is None]
    for c in live:
        assert c.process is not None
        c.process.send_signal(signal.SIGTERM)
    deadline = time.monotonic() + STOP_GRACE_S
    for c in live:
        assert c.process is not None
        try:
            c.process.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            c.process.kill()
            c.process.wait()
    for c in components:
        if c.log_file is not None:
            c.log_file.close()


def _wait_for_line(component: Component, needle: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if component.returncode() is not None:
            raise StackFailure(
                f"{component.name} exited with status {component.returncode()} while starting:\n"
                + component.log_tail()
            )
        try:
            if needle in component.log_path.read_text(errors="replace"):
                return
        except OSError:
            pass
        time.sleep(0.05)
    raise StackFailure(f"{component.name} did not start within {timeout_s:.0f} s")


def ports_in_use(scenario: Any) -> list[tuple[int, str]]:
    """The UDP ports the stack's own processes must bind that another program already holds,
    each with what the stack needs it for. (The GCS port is not among them: the mock only sends
    there, and a ground-control station listening on it is welcome.)"""
    link = scenario.link
    wanted = [(link.groundstation_port, "the ground station's feed"),
              (link.groundstation_companion_port, "the ground station's companion link")]
    for u in scenario.uavs:
        wanted.append((link.vehicle_port_base + u.uav_id, f"vehicle {u.uav_id}"))
        wanted.append((link.companion_port_base + u.uav_id, f"companion {u.uav_id}"))
    taken = []
    for port, what in wanted:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind((link.host, port))
            except OSError:
                taken.append((port, what))
    return taken


def refuse_taken_ports(scenario: Any, port_offset: int) -> None:
    """Raise :class:`UsageError` naming the first port of the stack that another program holds,
    and how to move the stack away from it."""
    taken = ports_in_use(scenario)
    if taken:
        port, what = taken[0]
        more = f" (and {len(taken) - 1} more of the stack's ports)" if len(taken) > 1 else ""
        raise UsageError(
            f"UDP port {port} ({what}) is in use by another program{more}; move the whole"
            f" stack with --port-offset K (now {port_offset})"
        )


def run_stack(
    config: Path,
    policy: str,
    seed: int,
    out_dir: Path,
    steps: int | None = None,
    port_offset: int = 0,
    policy_file: Path | None = None,
    progress: IO[str] | None = sys.stderr,
    timeout_s: float = 900.0,
    signing_key: Path | None = None,
    web: str | None = None,
) -> dict[str, Any]:
    """Run the multi-process stack once; returns the mock's result.json (plus ``stack_wall_s``).
    ``web`` (HOST:PORT): the ground station serves the live map there.

    Raises :class:`StackFailure` naming the component that died.
    """
    from uavtrack.service import load

    scenario = load(str(config), port_offset)
    refuse_taken_ports(scenario, port_offset)
    out_dir.mkdir(parents=True, exist_ok=True)
    py = sys.executable
    common = ["--config", str(config), "--port-offset", str(port_offset)]
    if signing_key is not None:
        common += ["--signing-key", str(signing_key)]
    components = [
        Component("groundstation", [py, "-m", "groundstation.cli", *common,
                                    *(["--web", web] if web is not None else [])],
                  out_dir / "groundstation.log"),
    ]
    for u in scenario.uavs:
        argv = [py, "-m", "companion.cli", "--sysid", str(u.uav_id), "--policy", policy,
                "--auto-engage", *common]  # a simulation: the companions arm and engage
        if policy_file is not None:
            argv += ["--policy-file", str(policy_file)]
        components.append(Component(f"companion {u.uav_id}", argv,
                                    out_dir / f"companion{u.uav_id}.log"))
    mock_argv = [py, "-m", "sitl_mock.cli", *common, "--seed", str(seed), "--clock", "lockstep",
                 "--out", str(out_dir)]
    if steps is not None:
        mock_argv += ["--steps", str(steps)]
    mock = Component("sitl-mock", mock_argv, out_dir / "sitl-mock.log")
    components.append(mock)
    result_path = out_dir / "result.json"
    result_path.unlink(missing_ok=True)

    env = dict(os.environ, PYTHONUNBUFFERED="1", MAVLINK20="1")
    started = time.monotonic()
    try:
        components[0].start(env)
        _wait_for_line(components[0], "listening", 60.0)
        for c in components[1:]:
            c.start(env)
        _wait_for_line(mock, "GCS link", 60.0)
        shown = 0
        deadline = started + timeout_s
        while mock.returncode() is None:
            for c in components:
                code = c.returncode()
                if c is not mock and code not in (None, 0):
                    raise StackFailure(
                        f"{c.name} died (exit status {code}); stopping the others. Its last"
                        f" lines:\n{c.log_tail()}"
                    )
            if time.monotonic() > deadline:
                raise StackFailure(f"the run did not finish within {timeout_s:.0f} s")
            if progress is not None:
                lines = mock.log_path.read_text(errors="replace").splitlines()
                for line in lines[shown:]:
                    if " step " in line or "waiting" in line or "WARNING" in line:
                        print(f"  sitl-mock: {line.split(' INFO ')[-1]}", file=progress)
                shown = len(lines)
            time.sleep(0.2)
        if mock.returncode() != 0:
            raise StackFailure(
                f"sitl-mock exited with status {mock.returncode()}:\n{mock.log_tail()}"
            )
        # The others finish by themselves once the world has announced the end.
        end = time.monotonic() + 15.0
        while time.monotonic() < end and any(c.returncode() is None for c in components):
            time.sleep(0.1)
        for c in components:
            code = c.returncode()
            if code not in (None, 0):
                raise StackFailure(f"{c.name} exited with status {code}:\n{c.log_tail()}")
    finally:
        stop_all(components)
    result = json.loads(result_path.read_text())
    result["stack_wall_s"] = time.monotonic() - started
    return result


def compare(config: Path, policy: str, seed: int, result: dict[str, Any],
            policy_file: Path | None = None) -> dict[str, Any]:
    """The in-process run of the same config, seed, policy and length, beside the stack's."""
    from planner.sim.metrics import tracking_loss
    from planner.sim.simulator import Simulator
    from uavtrack.config_io import load_scenario
    from planner.sim.factory import PolicyOptions
    from uavtrack.policy_io import open_policy

    scenario = load_scenario(config)
    t0 = time.perf_counter()
    record = Simulator(scenario).run(
        open_policy(policy, scenario, PolicyOptions(policy_file=policy_file)),
        seed,
        result["steps"],
    )
    wall = time.perf_counter() - t0
    sim_pos = record.uav_position_m[:: scenario.time.substeps]
    stack_pos = np.array(result["decision_positions_m"])
    return {
        "record": record,
        "in_process_loss": [int(x) for x in tracking_loss(record.sensing)],
        "stack_loss": result["tracking_loss"],
        "max_position_diff_m": float(np.abs(sim_pos - stack_pos).max()),
        "in_process_wall_s": wall,
    }


def format_comparison(config: Path, policy: str, seed: int, result: dict[str, Any],
                      cmp: dict[str, Any]) -> str:
    steps = result["steps"]
    lines = [
        f"{result['scenario']} (seed {seed}, policy {policy}, {steps} steps):"
        " full MAVLink stack in lockstep vs the in-process simulator",
        f"{'target':<8} {'stack loss':>11} {'in-process':>11}   (steps without any UAV sensing"
        " it)",
    ]
    for tid, a, b in zip(result["target_ids"], cmp["stack_loss"], cmp["in_process_loss"],
                         strict=True):
        lines.append(f"{tid:<8} {a:>11d} {b:>11d}")
    agree = cmp["stack_loss"] == cmp["in_process_loss"] and cmp["max_position_diff_m"] <= 1.0
    lines += [
        f"UAV tracks: largest difference {cmp['max_position_diff_m']:.3g} m over {steps + 1}"
        f" decision instants -> {'agree' if agree else 'DISAGREE'}",
        f"min UAV separation {result['min_uav_separation_m']:.2f} m; wall time: stack"
        f" {result['stack_wall_s']:.1f} s ({result['wall_per_step_ms']:.0f} ms per step in"
        f" lockstep), in-process {cmp['in_process_wall_s']:.1f} s",
    ]
    return "\n".join(lines)
