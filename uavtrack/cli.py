"""The ``uavtrack`` command line.

Exit status: 0 on success, 2 for bad input (a bad flag, a bad config, an output path that cannot
be written) with one line on stderr and no traceback, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from planner.config import ConfigError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that prints one line, not the usage block, for a bad value."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def _build_parser() -> argparse.ArgumentParser:
    from uavtrack.evaluate import POLICIES

    parser = _Parser(
        prog="uavtrack",
        description=(
            "Collaborative tracking of fast, evasive ground targets by slow UAVs with short-range"
            " sensors (Cai & Zheng). Subcommands run the in-process simulator."
        ),
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    ev = sub.add_parser(
        "evaluate",
        help="run a scenario once per seed with one policy and report tracking loss",
        description=(
            "Run CONFIG once per seed with POLICY in the in-process simulator. Prints a table per"
            " target (mean, std, min, max and 95%% interval of the tracking loss, escape"
            " probability) and the smallest UAV-UAV separation and UAV-obstacle clearance seen."
            " Progress goes to stderr, one line per seed."
        ),
    )
    ev.add_argument("config", metavar="CONFIG", help="scenario YAML, e.g. configs/scenario1.yaml")
    ev.add_argument(
        "--policy",
        default="passive",
        choices=sorted(POLICIES),
        help="which policy flies the UAVs (default: passive)",
    )
    ev.add_argument(
        "--seeds",
        default="0-19",
        help="seeds to run: a range 0-19, a list 1,4,9 or both (default: 0-19)",
    )
    ev.add_argument("--json", metavar="FILE", type=Path, help="write per-seed results and summary")
    ev.add_argument(
        "--plots",
        metavar="DIR",
        type=Path,
        help="write the Fig. 7-style PNG figures of the first seed into DIR",
    )
    ev.add_argument("--quiet", action="store_true", help="no per-seed progress lines")

    pa = sub.add_parser(
        "partition",
        help="draw the MDA-Voronoi diagram of a scenario at a time",
        description=(
            "Fly CONFIG with the strategy policy up to --time, then draw the MDA-Voronoi"
            " partition (eq. 15-16) with obstacles and their d_min-inflated hulls, UAVs and"
            " headings (marker colour: green senses a target, red is tracking, yellow is not"
            " involved), sensing and maximum reachable circles (eq. 17-18), extreme coverage"
            " holes (shaded, Def. 4), predicted target paths (line width: probability) and"
            " virtual tracking points (x)."
        ),
    )
    pa.add_argument("config", metavar="CONFIG", help="scenario YAML, e.g. configs/fig4b.yaml")
    pa.add_argument(
        "--time",
        type=float,
        default=0.0,
        metavar="T",
        help="world time in seconds at which to draw (default: 0)",
    )
    pa.add_argument("--seed", type=int, default=0, help="seed of the run (default: 0)")
    pa.add_argument("--out", type=Path, required=True, metavar="FILE.png", help="PNG to write")

    be = sub.add_parser(
        "bench",
        help="time the planner's decision step and the grid partition",
        description=(
            "Times one full decision step of the strategy policy (prediction, intent, MDA"
            " ownership of predicted points, reachable regions, strategy, safe action) and the"
            " 1 m grid MDA-Voronoi partition with coverage holes, for N = 5, 20, 50 UAVs and"
            " M = 2, 10 targets on the paper's 250 m x 400 m arena."
        ),
    )
    be.add_argument("--json", action="store_true", help="print a JSON list of records")
    be.add_argument("--repeats", type=int, default=30, help="timed repeats per case (default 30)")
    be.add_argument("--quick", action="store_true", help="only N = 5, M = 2 (for tests)")
    return parser


def _writable_file(path: Path, flag: str) -> None:
    if path.exists() and path.is_dir():
        raise ConfigError(f"{flag} {path}: is a directory")
    parent = path.parent if str(path.parent) else Path(".")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{flag} {path}: cannot create {parent}: {exc.strerror}") from None
    if not parent.is_dir():
        raise ConfigError(f"{flag} {path}: {parent} is not a directory")


def _writable_dir(path: Path, flag: str) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, FileExistsError) as exc:
        raise ConfigError(f"{flag} {path}: cannot create directory: {exc.strerror}") from None


def _write_csv(path: Path, rows: list[dict[str, object]]) -> None:
    import csv

    with path.open("w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from uavtrack.config_io import load_scenario
    from uavtrack.evaluate import evaluate, format_table, parse_seeds

    seeds = parse_seeds(args.seeds)
    scenario = load_scenario(args.config)
    # Check the outputs before hours of simulation, not after.
    if args.json is not None:
        _writable_file(args.json, "--json")
    if args.plots is not None:
        _writable_dir(args.plots, "--plots")
    result = evaluate(scenario, args.policy, seeds, progress=None if args.quiet else sys.stderr)
    print(format_table(result))
    if args.json is not None:
        args.json.write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
        print(f"results: {args.json}")
        if result.intent_log:
            log = args.json.with_name(args.json.stem + "_intent.csv")
            _write_csv(log, result.intent_log)
            print(f"intent log: {log}")
    if args.plots is not None:
        from uavtrack.plots import write_run_plots

        for path in write_run_plots(result.first_record, args.plots):
            print(f"plot: {path}")
    return 0


def _cmd_partition(args: argparse.Namespace) -> int:
    from uavtrack.config_io import load_scenario
    from uavtrack.partition import draw_partition

    scenario = load_scenario(args.config)
    horizon = scenario.time.steps * scenario.time.dt_s
    if not 0 <= args.time < horizon:
        raise ConfigError(f"--time {args.time:g}: must be in [0, {horizon:g}) s for this scenario")
    if args.out.suffix.lower() != ".png":
        raise ConfigError(f"--out {args.out}: must be a .png file")
    _writable_file(args.out, "--out")
    areas = draw_partition(scenario, args.time, args.seed, args.out)
    print(f"picture: {args.out}")
    print("  ".join(f"{k} {v:.0f}" for k, v in areas.items()))
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from uavtrack.bench import format_records, run_bench

    if args.repeats < 1:
        raise ConfigError("--repeats: must be >= 1")
    records = run_bench(args.repeats, quick=args.quick)
    print(json.dumps(records, indent=2) if args.json else format_records(records))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    from uavtrack.evaluate import UsageError

    parser = _build_parser()
    args = parser.parse_args(argv)
    try:
        if args.command == "evaluate":
            return _cmd_evaluate(args)
        if args.command == "partition":
            return _cmd_partition(args)
        if args.command == "bench":
            return _cmd_bench(args)
        parser.error(f"unknown command {args.command!r}")
    except (ConfigError, UsageError) as exc:
        print(f"uavtrack: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("uavtrack: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
