"""``groundstation``: the ground-station operator service (filtering, fusion, track broadcast)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from uavtrack import service


def build_parser() -> service.Parser:
    p = service.Parser(
        prog="groundstation",
        description=(
            "Receives the ground stations' observations (UAVTRACK_OBSERVATION) and the team's"
            " telemetry on UDP groundstation_port, runs one Kalman filter per station and target,"
            " fuses them, and broadcasts fused tracks, the team picture and the world's ticks to"
            " every companion that sends it a HEARTBEAT on groundstation_companion_port (ports"
            " from the config's mavlink section)."
        ),
    )
    service.add_common(p)
    p.add_argument(
        "--keep-running",
        action="store_true",
        help="do not exit when the world announces the end of the run",
    )
    p.add_argument(
        "--web",
        metavar="HOST:PORT",
        help="serve the operator's live map there (a page, GET /api/state as JSON, no commands);"
        " PORT alone binds 127.0.0.1; any other address needs --web-token-file",
    )
    p.add_argument(
        "--web-token-file",
        type=Path,
        metavar="FILE",
        help="the token (first line) every request to the live map must carry, as ?token=... or"
        " Authorization: Bearer ...; required when --web is not a loopback address",
    )
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    async def go() -> int:
        web = None
        if args.web is not None or args.web_token_file is not None:
            from uavtrack.web.server import parse_address, read_token

            host, port = parse_address(args.web or "8080")
            web = (host, port, read_token(host, args.web_token_file))
        scenario = service.load(args.config, args.port_offset)
        key = service.signing_key(scenario, args.config, args.signing_key)
        # Imported once the inputs are checked: a bad flag is refused at once.
        from groundstation.service import GroundStationService

        await GroundStationService(scenario, key).run(exit_at_end=not args.keep_running, web=web)
        return 0

    return service.run("groundstation", args.log_level, go, args.log_file)


if __name__ == "__main__":
    sys.exit(main())
