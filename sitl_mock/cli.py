"""``sitl-mock``: the mock autopilots and the world, speaking MAVLink 2 over UDP."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from sitl_mock import CLOCKS
from uavtrack import service


def build_parser() -> service.Parser:
    p = service.Parser(
        prog="sitl-mock",
        description=(
            "Mock autopilots (one MAVLink 2 system per UAV of CONFIG) and the simulated world:"
            " targets, obstacles and the ground stations' sensors. Vehicle s listens on UDP"
            " vehicle_port_base+s and streams to its companion at companion_port_base+s and to a"
            " GCS at gcs_port (the config's mavlink section; PX4's multi-vehicle layout by"
            " default). Writes sitl-mock.tlog and result.json under --out."
        ),
    )
    service.add_common(p)
    p.add_argument("--seed", type=int, default=0, help="world seed (default 0)")
    p.add_argument(
        "--clock",
        choices=CLOCKS,
        default="lockstep",
        help="realtime: world time = wall time x --speed; fast: the same with --speed 10 by"
        " default; lockstep (default): a decision step advances only when every live companion"
        " and the ground station have answered it",
    )
    p.add_argument("--speed", type=float, help="world seconds per wall second (realtime/fast)")
    p.add_argument("--steps", type=int, help="decision steps to run (default: the config's)")
    p.add_argument(
        "--autopilot",
        choices=("px4", "ardupilot"),
        help="override the config's mavlink.autopilot",
    )
    p.add_argument(
        "--airframe",
        choices=("plane", "copter"),
        help="override the config's mavlink.airframe",
    )
    p.add_argument(
        "--ready-after",
        type=float,
        default=0.0,
        metavar="S",
        help="seconds after start before the vehicles' position estimate is ready: arming and"
        " GUIDED / OFFBOARD are refused until then, as on a real autopilot after boot (ArduCopter"
        " SITL takes 20-40 s); default 0; real clocks only",
    )
    p.add_argument(
        "--no-world",
        action="store_true",
        help="only the vehicles: no targets and no observations for the ground station (feed it"
        " real sensors or `uavtrack feed`)",
    )
    p.add_argument(
        "--keep-running",
        action="store_true",
        help="real clocks: run until stopped (SIGINT / SIGTERM), not for --steps",
    )
    p.add_argument(
        "--start-timeout",
        type=float,
        default=120.0,
        metavar="S",
        help="lockstep: seconds to wait for the companions' first answer (default 120)",
    )
    p.add_argument(
        "--no-groundstation",
        action="store_true",
        help="lockstep: do not wait for a ground-station service",
    )
    p.add_argument(
        "--companions",
        metavar="IDS",
        help="lockstep: comma-separated system ids whose companions to wait for (default all;"
        " 'none' for none)",
    )
    p.add_argument(
        "--loss", type=float, metavar="P", help="fault injection: lose each frame on every link"
        " with probability P (0 <= P < 1), both ways"
    )  # fmt: skip
    p.add_argument("--latency-ms", type=float, metavar="MS", help="fault injection: delay every"
                   " frame sent by MS milliseconds")  # fmt: skip
    p.add_argument(
        "--cut",
        action="append",
        default=[],
        metavar="LINK@T[+D]",
        help="fault injection: cut LINK (all, gcs, groundstation, vehicleN) at world time T s"
        " for D s (default: for good); repeatable. Faults may also be given in the config's"
        " mavlink.faults",
    )
    p.add_argument(
        "--vehicle-links",
        choices=("udp", "tcp"),
        default="udp",
        help="udp (default): vehicle s binds UDP vehicle_port_base+s and streams to its"
        " companion at companion_port_base+s (PX4 SITL's layout); tcp: vehicle s is a TCP server"
        " on vehicle_port_base+s (ArduPilot SITL's serial ports), reached by tcp://HOST:PORT",
    )
    p.add_argument("--out", type=Path, default=Path("out/stack"), help="output directory")
    return p


def _faults_from_flags(args: argparse.Namespace) -> list[object]:
    import re

    from planner.config import FAULT_LINKS, MAX_LATENCY_MS, FaultSpec

    out: list[object] = []
    loss, latency = args.loss, args.latency_ms
    if loss is not None and not 0.0 <= loss < 1.0:
        raise service.UsageError(f"--loss {loss:g}: must be in [0, 1)")
    if latency is not None and not 0.0 <= latency <= MAX_LATENCY_MS:
        raise service.UsageError(f"--latency-ms {latency:g}: must be in [0, {MAX_LATENCY_MS:g}]")
    if loss or latency:
        out.append(FaultSpec("all", loss or 0.0, latency or 0.0))
    for text in args.cut:
        m = re.fullmatch(rf"({FAULT_LINKS})@([0-9.]+)(?:\+([0-9.]+))?", text)
        if not m:
            raise service.UsageError(
                f"--cut {text!r}: expected LINK@T or LINK@T+D, e.g. groundstation@30+10"
            )
        try:
            at, dur = float(m.group(2)), float(m.group(3)) if m.group(3) else float("inf")
        except ValueError:
            raise service.UsageError(f"--cut {text!r}: bad number") from None
        if dur <= 0.0:
            raise service.UsageError(f"--cut {text!r}: the duration D must be more than 0 s")
        out.append(FaultSpec(m.group(1), 0.0, 0.0, at, dur))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    async def go() -> int:
        from dataclasses import replace

        scenario = service.load(args.config, args.port_offset)
        if args.autopilot:
            scenario = replace(scenario, link=replace(scenario.link, autopilot=args.autopilot))
        if args.airframe:
            scenario = replace(scenario, link=replace(scenario.link, airframe=args.airframe))
        if args.clock == "lockstep" and (args.keep_running or args.ready_after):
            raise service.UsageError(
                "--keep-running and --ready-after need a real clock (--clock realtime or fast):"
                " a lockstep world does not run until every companion answers"
            )
        if not args.ready_after >= 0.0:
            raise service.UsageError(f"--ready-after must be >= 0, got {args.ready_after:g}")
        faults = list(scenario.link.faults) + _faults_from_flags(args)
        scenario = replace(scenario, link=replace(scenario.link, faults=tuple(faults)))
        if args.steps is not None and args.steps < 1:
            raise service.UsageError(f"--steps must be >= 1, got {args.steps}")
        speed = args.speed if args.speed is not None else (10.0 if args.clock == "fast" else 1.0)
        if speed <= 0:
            raise service.UsageError(f"--speed must be > 0, got {speed}")
        expect = None
        if args.companions:
            try:
                expect = () if args.companions == "none" else tuple(
                    int(x) for x in args.companions.split(",")
                )
            except ValueError:
                raise service.UsageError(f"--companions: bad list {args.companions!r}") from None
            known = {u.uav_id for u in scenario.uavs}
            if not set(expect) <= known:
                raise service.UsageError(
                    f"--companions: {sorted(set(expect) - known)} not in {args.config}"
                )
        try:
            args.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise service.UsageError(f"--out {args.out}: {exc.strerror}") from None
        key = service.signing_key(scenario, args.config, args.signing_key)
        # The world model is imported only once every input has been checked: a bad flag is
        # refused at once, not after seconds of imports.
        from sitl_mock.server import MockOptions, MockServer

        options = MockOptions(
            signing_key=key,
            seed=args.seed,
            clock=args.clock,
            speed=speed,
            steps=args.steps,
            out_dir=args.out,
            start_timeout_s=args.start_timeout,
            expect_groundstation=not args.no_groundstation,
            expect_companions=expect,
            vehicle_links=args.vehicle_links,
            world=not args.no_world,
            keep_running=args.keep_running,
            ready_after_s=args.ready_after,
        )
        await MockServer(scenario, options).run()
        return 0

    return service.run("sitl-mock", args.log_level, go, args.log_file)


if __name__ == "__main__":
    sys.exit(main())
