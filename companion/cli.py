"""``companion --sysid N``: the companion-computer app of one UAV."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from uavtrack import service


def build_parser() -> service.Parser:
    p = service.Parser(
        prog="companion",
        description=(
            "The companion app of UAV N: receives fused tracks from the ground-station service,"
            " runs intent estimation, the MDA-Voronoi assignment and the policy every decision"
            " step, and flies its vehicle by heading setpoints (PX4 offboard velocity + yaw, or"
            " ArduPlane guided MAV_CMD_GUIDED_CHANGE_HEADING, ArduCopter guided velocity + yaw)."
            " It commands only while the vehicle is armed, in the air and in OFFBOARD / GUIDED:"
            " the pilot arms, takes off and switches it in, and takes it back at any moment."
            " Logs one line per decision."
        ),
    )
    p.add_argument("--sysid", type=int, required=True, help="this UAV's id (its MAVLink sysid)")
    service.add_common(p, config_required=False)
    p.add_argument(
        "--policy",
        default=service.DEFAULT_COMPANION_POLICY,
        choices=service.COMPANION_POLICIES,
        help="lookahead (default: the team planner that looks ahead, built on the strategy),"
        " strategy (the paper's Sect. 3 with relay planning), nashq / iql (the scenario's"
        " shipped policy file unless --policy-file), nashq-joint (Nash-Q over the team's"
        " choices: configs/policies/general_nashq-joint.json unless --policy-file), or passive"
        " (fly at the target)",
    )
    p.add_argument("--policy-file", type=Path, metavar="FILE", help="a `uavtrack train` file")
    p.add_argument(
        "--auto-engage",
        action="store_true",
        help="simulation only: arm the vehicle, take a copter off to mavlink.flight_alt_m,"
        " switch to OFFBOARD / GUIDED, and do it again after a failsafe. Without it (the"
        " default) the companion never arms, takes off or changes mode",
    )
    p.add_argument(
        "--give-up-after",
        type=float,
        default=120.0,
        metavar="S",
        help="on a real clock: engaged with no new track for S seconds, hand the vehicle back"
        " (LOITER / HOLD) and exit with status 1; with --auto-engage, also stop trying to"
        " engage a vehicle that refuses for S seconds (exit 1, the vehicle's reason logged, a"
        " vehicle armed on the ground disarmed again);"
        " default 120",
    )
    p.add_argument(
        "--connect",
        metavar="URL",
        help="the vehicle's link (default udpin://HOST:companion_port_base+N from the config)",
    )
    p.add_argument(
        "--groundstation",
        metavar="URL",
        help="the ground-station service (default udpout://HOST:groundstation_companion_port)",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    async def go() -> int:
        from uavtrack.link.endpoint import LinkUrl

        if not args.give_up_after > 0:
            raise service.UsageError(f"--give-up-after must be > 0, got {args.give_up_after:g}")
        args.config = service.config_path(args.config)
        scenario = service.load(args.config, args.port_offset)
        ids = [u.uav_id for u in scenario.uavs]
        if args.sysid not in ids:
            raise service.UsageError(
                f"--sysid {args.sysid}: no such UAV in {args.config} (its UAVs: "
                f"{', '.join(map(str, ids))})"
            )
        link = scenario.link
        vehicle = LinkUrl.parse(
            args.connect or f"udpin://{link.host}:{link.companion_port_base + args.sysid}"
        )
        gs = LinkUrl.parse(
            args.groundstation or f"udpout://{link.host}:{link.groundstation_companion_port}"
        )
        key = service.signing_key(scenario, args.config, args.signing_key)
        # The planner is imported only once every cheap input has been checked: a bad flag is
        # refused at once, not after seconds of imports.
        from companion.app import CompanionApp
        from planner.sim.factory import PolicyOptions
        from uavtrack.policy_io import open_policy

        policy = open_policy(args.policy, scenario, PolicyOptions(policy_file=args.policy_file))
        app = CompanionApp(
            scenario, args.sysid, policy, vehicle, gs, key, auto_engage=args.auto_engage,
            give_up_after_s=args.give_up_after,
        )  # fmt: skip
        await app.run()
        return app.exit_code

    return service.run(f"companion[{args.sysid}]", args.log_level, go, args.log_file)


if __name__ == "__main__":
    sys.exit(main())
