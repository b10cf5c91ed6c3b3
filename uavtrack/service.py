"""What the three MAVLink services share at their edges: argument parsing that prints one line
for a bad value, logging to stderr, and an asyncio run that stops cleanly on SIGINT / SIGTERM.

Exit status: 0 done, 2 bad input (flag, config, address, port in use), 130 stopped by SIGINT,
143 stopped by SIGTERM (128 + the signal's number, as a shell reports it).
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import logging
import signal
import sys
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from planner.config import ConfigError, Scenario
from planner.sim.policy import PolicyFileError
from uavtrack.link.endpoint import Endpoint, LinkError
from uavtrack.usage import UsageError

#: A companion unheard this long is silent: the ground station counts it gone, and the
#: operator's picture raises an alarm.
COMPANION_SILENT_S = 3.0

KNOWN_ERRORS = (ConfigError, LinkError, UsageError, PolicyFileError)

#: The policies a companion flies (`companion --policy`, `uavtrack demo --policy`): the
#: controllers of planner/sim/factory.py's POLICIES, not its references and controls.
COMPANION_POLICIES = ("strategy", "lookahead", "nashq", "iql", "nashq-joint", "passive")
#: What a companion flies unless told otherwise: the look-ahead, which lost less than the
#: strategy held out over the generated families pooled and about as much on the paper's two
#: (the numbers: README, "Why the look-ahead is the default").
DEFAULT_COMPANION_POLICY = "lookahead"

EXIT_USAGE = 2


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def freeze_long_lived() -> None:
    """Collect once, then leave every object alive now out of the garbage collector's later
    passes (:func:`gc.freeze`): the imported libraries, the scenario, the policy and the maps
    it built on its first decision live as long as the process. Without this a full collection
    walks all of them, and one that falls in a decision step adds 100-170 ms to it (measured on
    the bench's look-ahead decisions at N = 5, M = 2; README, "The look-ahead")."""
    gc.collect()
    gc.freeze()


def add_common(parser: argparse.ArgumentParser, config_required: bool = True) -> None:
    from uavtrack.usage import version

    parser.add_argument("--version", action="version", version=f"%(prog)s {version()}")
    parser.add_argument(
        "--config",
        required=config_required,
        default=None,
        metavar="CONFIG",
        help="scenario YAML (the same file for every process of a run)"
        + ("" if config_required else f"; default {DEFAULT_CONFIG} in the current directory, else"
           " the one shipped beside the package (simulation only)"),
    )
    parser.add_argument(
        "--port-offset",
        type=int,
        default=0,
        metavar="K",
        help="add K to every UDP port of the config's mavlink section (several stacks on one"
        " machine); default 0",
    )
    parser.add_argument(
        "--signing-key",
        metavar="FILE",
        help="MAVLink 2 signing key (uavtrack keygen FILE): sign every frame sent, drop every"
        " unsigned, wrongly signed or replayed one; default: the config's mavlink.signing_key,"
        " else unsigned",
    )
    parser.add_argument(
        "--log-level",
        default="INFO",
        choices=("DEBUG", "INFO", "WARNING", "ERROR"),
        help="log verbosity on stderr (default INFO)",
    )
    parser.add_argument(
        "--log-file",
        type=Path,
        metavar="FILE",
        help="also append the log to FILE (for a companion computer without a terminal)",
    )


DEFAULT_CONFIG = "configs/scenario1.yaml"


def config_path(flag: str | None) -> str:
    """``--config`` as given; without one, configs/scenario1.yaml here or beside the installed
    package; neither: a one-line refusal that asks for it."""
    if flag:
        return flag
    for candidate in (Path(DEFAULT_CONFIG), Path(__file__).resolve().parents[1] / DEFAULT_CONFIG):
        if candidate.is_file():
            return str(candidate)
    raise UsageError(
        f"no --config given, and no {DEFAULT_CONFIG} here or beside the package: pass"
        " --config TEAM.yaml (the scenario every process of the team shares)"
    )


PORT_FIELDS = (
    "vehicle_port_base",
    "companion_port_base",
    "gcs_port",
    "groundstation_port",
    "groundstation_companion_port",
)


def load(path: str, port_offset: int = 0) -> Scenario:
    """The scenario, with every link port moved by ``port_offset``."""
    from uavtrack.config_io import load_scenario

    scenario = load_scenario(Path(path))
    if port_offset:
        link = scenario.link
        moved = {name: getattr(link, name) + port_offset for name in PORT_FIELDS}
        highest = max(moved.values()) + max(u.uav_id for u in scenario.uavs)
        if min(moved.values()) < 1 or highest > 65535:
            raise UsageError(f"--port-offset {port_offset} puts a port outside 1..65535")
        scenario = replace(scenario, link=replace(link, **moved))
    return scenario


class IsoFormatter(logging.Formatter):
    """Log lines stamped in ISO 8601 with milliseconds and the zone, e.g.
    ``2026-12-16T15:04:05.123+00:00``, so that logs of several computers line up."""

    def formatTime(self, record: logging.LogRecord, datefmt: str | None = None) -> str:  # noqa: N802
        stamp = datetime.fromtimestamp(record.created, tz=timezone.utc).astimezone()
        return stamp.isoformat(timespec="milliseconds")


def setup_logging(prog: str, level: str, log_file: Path | None = None) -> None:
    """stderr (and ``log_file``, appended) at ``level``, one ISO-stamped line per record."""
    formatter = IsoFormatter(f"%(asctime)s {prog} %(levelname)s %(message)s")
    handlers: list[logging.Handler] = [logging.StreamHandler(sys.stderr)]
    if log_file is not None:
        try:
            log_file.parent.mkdir(parents=True, exist_ok=True)
            handlers.append(logging.FileHandler(log_file, encoding="utf-8"))
        except OSError as exc:
            raise UsageError(f"--log-file {log_file}: {exc.strerror or exc}") from None
    for handler in handlers:
        handler.setFormatter(formatter)
    logging.basicConfig(level=getattr(logging, level), handlers=handlers, force=True)


def run(
    prog: str,
    level: str,
    main: Callable[[], Awaitable[int | None]],
    log_file: Path | None = None,
) -> int:
    """Run ``main`` on a fresh event loop; turn known failures into one line and an exit code."""
    try:
        setup_logging(prog, level, log_file)
    except UsageError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE

    stopped_by: list[int] = []

    async def guarded() -> int | None:
        loop = asyncio.get_running_loop()
        task = asyncio.current_task()
        assert task is not None

        def stop(sig: int) -> None:
            stopped_by.append(sig)
            task.cancel()

        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.add_signal_handler(sig, stop, sig)
        return await main()

    try:
        code = asyncio.run(guarded())
    except KNOWN_ERRORS as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BaseException as exc:  # sorted below; unknown ones are re-raised
        leaves = _leaves(exc)
        known = [e for e in leaves if isinstance(e, KNOWN_ERRORS)]
        if known:
            print(f"{prog}: error: {known[0]}", file=sys.stderr)
            return EXIT_USAGE
        if all(isinstance(e, (KeyboardInterrupt, asyncio.CancelledError)) for e in leaves):
            sig = stopped_by[0] if stopped_by else signal.SIGINT
            print(f"{prog}: stopped ({signal.Signals(sig).name})", file=sys.stderr)
            return 128 + int(sig)
        raise
    return int(code or 0)


async def repeat_until(done: asyncio.Event, period_s: float, action: Callable[[], None]) -> None:
    """Call ``action`` now and then every ``period_s`` seconds of wall time until ``done``."""
    while not done.is_set():
        action()
        try:
            await asyncio.wait_for(done.wait(), period_s)
        except TimeoutError:
            pass


def _leaves(exc: BaseException) -> list[BaseException]:
    if isinstance(exc, BaseExceptionGroup):
        return [leaf for inner in exc.exceptions for leaf in _leaves(inner)]
    return [exc]


def signing_key(scenario: Scenario, config_path: str, flag: str | None) -> bytes | None:
    """The key from ``--signing-key``, else the config's ``mavlink.signing_key`` (relative to
    the config file), else None (each service says so once its links are open)."""
    from uavtrack.link.signing import read_key

    if flag:
        return read_key(Path(flag))
    if scenario.link.signing_key:
        path = Path(scenario.link.signing_key)
        if not path.is_absolute():
            path = Path(config_path).parent / path
        return read_key(path)
    return None


UNSIGNED_WARNING = "no signing key: MAVLink links are unsigned and accept frames from anyone"


def log_link_stats(logger: logging.Logger, endpoints: Sequence[Endpoint | None]) -> None:
    """One line per open link: what it received, sent and dropped, by kind."""
    for ep in endpoints:
        if ep is not None:
            stats = ", ".join(f"{k} {v}" for k, v in ep.stats().items())
            logger.info("link %s: %s", ep.name, stats)
