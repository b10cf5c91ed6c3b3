"""The ``uavtrack`` command line.

Exit status: 0 on success, 2 for bad input (a bad flag, a bad config, an output path that cannot
be written) with one line on stderr and no traceback, 130 when interrupted.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from planner.config import ConfigError

EXIT_USAGE = 2


class _Parser(argparse.ArgumentParser):
    """argparse that prints one line, not the usage block, for a bad value."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message} (see --help)\n")


def _build_parser() -> argparse.ArgumentParser:
    from planner.sim.factory import POLICIES
    from planner.sim.policy_spec import SETTINGS
    from uavtrack.service import COMPANION_POLICIES, DEFAULT_COMPANION_POLICY

    parser = _Parser(
        prog="uavtrack",
        description=(
            "Collaborative tracking of fast, evasive ground targets by slow UAVs with short-range"
            " sensors (Cai & Zheng). Subcommands run the in-process simulator."
        ),
    )
    from uavtrack.usage import version

    parser.add_argument("--version", action="version", version=f"uavtrack {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    ev = sub.add_parser(
        "evaluate",
        help="run a scenario once per seed with one policy and report tracking loss",
        description=(
            "Run CONFIG once per seed with POLICY in the in-process simulator. Prints a table per"
            " target (mean, std, min, max and 95% interval of the tracking loss, escape"
            " probability) and the smallest UAV-UAV separation and UAV-obstacle clearance seen."
            " Progress goes to stderr, one line per seed."
        ),
    )
    ev.add_argument("config", metavar="CONFIG", help="scenario YAML, e.g. configs/scenario1.yaml")
    ev.add_argument(
        "--policy",
        default="passive",
        choices=POLICIES,
        help="which policy flies the UAVs (default: passive); nashq and iql use the scenario's"
        " shipped policy in configs/policies/ unless --policy-file names another; route-oracle"
        " is a reference, not a controller: the strategy policy told the targets' scripted"
        " routes (what perfect long-range prediction could give); clairvoyant is the limit"
        " beside the others: lookahead, strategy, passive and the look-ahead told the plan's"
        " future flown to the run's end on exact copies of it, the targets' reactions"
        " included, the best copy's actions flown and another base taken every 20th step only"
        " if its copy then loses less (about 25 times strategy's time); nashq-random /"
        " iql-random are the learned policies' controls (the"
        " file's trust region, a random table); nashq-free is the paper's setting, the nashq"
        " table flown with the free choice among the 13 actions (no trust region)",
    )
    ev.add_argument(
        "--policy-file",
        type=Path,
        metavar="FILE",
        help="a policy file written by `uavtrack train` (nashq, iql)",
    )
    ev.add_argument(
        "--partition",
        choices=("mda", "euclidean"),
        default="mda",
        help="ablation: the MDA-Voronoi partition (default) or plain Euclidean Voronoi",
    )
    ev.add_argument(
        "--no-intent",
        action="store_true",
        help="ablation: no intent estimation (h = h̄ samples, Δt_p = Δt̄_p)",
    )
    ev.add_argument(
        "--no-relay",
        action="store_true",
        help="ablation: no relay planning (planner/tactics/relay.py): every UAV follows Def. 6"
        " alone, "
        "as in the paper",
    )
    ev.add_argument(
        "--relay-error",
        choices=("fixed", "closed-loop"),
        default="fixed",
        help="relay planning's prediction error model (planner/tactics/relay.py): 'fixed'"
        " (default), σ = 5 m + 0.3 m/s · t with a normal edge; 'closed-loop', σ² = σ₀² +"
        " ((0.6 v - V)⁺ t)² with the exact chance of the sensing disc (docs/paper-notes.md)",
    )
    ev.add_argument(
        "--keep-held",
        action="store_true",
        help="relay planning: a UAV that alone has a target in its sensing disc plans only for"
        " the targets it so holds, instead of leaving one for another target's plan"
        " (planner/tactics/relay.py; off by default; docs/paper-notes.md, 'A target in hand')",
    )
    ev.add_argument(
        "--relay-needs-spare",
        action="store_true",
        help="relay planning only with a UAV to spare: no relay plans while the targets are as"
        " many as the UAVs or more, every UAV keeps Def. 6 on its own region (planner/tactics/"
        "relay.py; off by default; docs/paper-notes.md, 'A spare UAV')",
    )
    ev.add_argument(
        "--no-acquisition",
        action="store_true",
        help="ablation: no pursuer for a target nobody senses (planner/tactics/acquisition.py):"
        " the paper's strategies alone decide where such a target is sought",
    )
    ev.add_argument(
        "--trust-deg",
        type=float,
        metavar="DEG",
        help="nashq, iql: fly with this trust region (learned actions only within DEG of the"
        " strategy policy's own action) instead of the one the policy file names",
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

    tr = sub.add_parser(
        "train",
        help="train a Nash-Q (or independent Q) policy in the in-process simulator",
        description=(
            "Train a Q policy on CONFIG: CYCLES learning cycles of STEPS decision steps, each"
            " from the scenario's start with its own training seed (disjoint from every"
            " evaluation seed). With several scenarios (files, or folders of *.yaml), cycle c"
            " flies scenario c mod K in the order given, and the policy is learned in the"
            " state space for any map (distances in each UAV's sensing radius and step): its"
            " file flies every scenario (configs/policies/general_nashq.json is one). Writes"
            " the policy file, the average-Q curve per cycle as FILE-stem_q.csv and"
            " FILE-stem_q.png (the paper's Fig. 7c / 8c). The same arguments give the same"
            " file."
        ),
    )
    tr.add_argument(
        "config", metavar="CONFIG", nargs="+", type=Path,
        help="scenario YAML, or a folder of them; several: a policy for any map",
    )  # fmt: skip
    tr.add_argument(
        "--state",
        choices=("map", "any"),
        default=None,
        help="map: the paper's sections of width d̄ over this one map; any: distances in"
        " sensing radii, for any map (default: map for one scenario file, any for several"
        " or a folder)",
    )
    tr.add_argument("--out", type=Path, required=True, metavar="FILE", help="policy file (.json)")
    tr.add_argument(
        "--kind",
        choices=("nashq", "iql", "nashq-joint"),
        default="nashq",
        help="Nash-Q over pairwise stage games of the 13 heading changes (default),"
        " independent Q-learning, or Nash-Q over the team's choices (nashq-joint: which point"
        " each UAV flies at; its file is for any map)",
    )
    tr.add_argument(
        "--commit-steps",
        type=int,
        default=None,
        metavar="K",
        help="nashq-joint: hold each choice for K decision steps (default 5)",
    )
    tr.add_argument(
        "--min-visits",
        type=int,
        default=None,
        metavar="N",
        help="nashq-joint: fly a choice other than the strategy's only where it was learned from"
        " N times or more in the UAV's state (default 20; 0: always)",
    )
    tr.add_argument("--cycles", type=int, default=None, help="learning cycles (default: config)")
    tr.add_argument("--steps", type=int, default=None, help="steps per cycle (default: config)")
    tr.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    tr.add_argument(
        "--sigma", type=float, default=None,
        help="learning rate (default: config; nashq-joint: 0.1)",
    )  # fmt: skip
    tr.add_argument("--gamma", type=float, default=None, help="discount (default: config)")
    tr.add_argument(
        "--epsilon",
        type=float,
        default=None,
        help="initial exploration rate (default: config, the paper's 1/8; nashq-joint: 0.5)",
    )
    tr.add_argument(
        "--trust-deg",
        type=float,
        default=180.0,
        metavar="DEG",
        help="while training, explore and choose only among the actions within DEG of the"
        " strategy policy's own action (default 180: all 13 actions of eq. 26)",
    )
    tr.add_argument(
        "--fly-trust-deg",
        type=float,
        default=None,
        metavar="DEG",
        help="the trust region written into the policy file, used when it flies"
        " (default: --trust-deg)",
    )
    tr.add_argument(
        "--parallel-cycles",
        type=int,
        default=1,
        metavar="B",
        help="learn B cycles at a time, each from the tables as the batch found them, then add"
        " up what each changed (planner/learn/training.py; default 1: one after the other, as"
        " the paper learns). The file depends on B, not on --jobs",
    )
    tr.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="J",
        help="processes that fly a batch's cycles (default and at most: B, and the cores; 1: all"
        " in this process)",
    )

    rp = sub.add_parser(
        "report",
        help="re-run the paper's comparison over many seeds and write a Markdown report",
        description=(
            "Runs passive, strategy, lookahead, iql and nashq (the shipped policies, each beside"
            " its random-table control, iql-random / nashq-random, and nashq-free, the nashq"
            " table flown with the paper's free choice among the 13 actions) and the"
            " route-oracle and clairvoyant references on both paper scenarios over --seeds (the"
            " clairvoyant reference, much costlier, on the first --reference-seeds) and"
            " writes OUT (Markdown: per target mean ± 95 % interval of the tracking loss, escape"
            " probability, smallest separations, the paper's single-run figures) and"
            " OUT-stem_figures/ (PNG, first seed). The runs' records are kept in OUT-stem_runs/:"
            " a stopped report, run again, does only the runs it lacks."
        ),
    )
    rp.add_argument("--out", type=Path, required=True, metavar="FILE.md")
    # None: not given (the report's defaults, uavtrack/report.py; the regenerate line names only
    # the flags given).
    rp.add_argument("--seeds", default=None, help="evaluation seeds (default 1000-1049)")
    rp.add_argument("--reference-seeds", type=int, default=None, metavar="K",
                    help="run the clairvoyant reference on the first K seeds (default 5)")
    rp.add_argument("--families", nargs="+", type=Path, default=None, metavar="SWEEP",
                    help="sweep folders (`uavtrack sweep --out`) over scenario families: their"
                    " records' summary becomes a section of the report")
    rp.add_argument("--jobs", type=int, default=2, help="parallel processes (default 2)")
    rp.add_argument("--ray", metavar="ADDRESS", default=None,
                    help="run the report's runs on an existing Ray cluster (HOST:PORT or auto)")
    rp.add_argument(
        "--steps",
        type=int,
        metavar="N",
        help="run every scenario for N decision steps instead of its own (160 / 200): a quick"
        " look, not the paper's comparison",
    )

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
    be.add_argument(
        "--full-training",
        action="store_true",
        help="also time the whole 500 x 80 Nash-Q training on scenario 2, two cycles at a time"
        " on two processes (record train_scenario2_full; about ten minutes)",
    )
    de = sub.add_parser(
        "demo",
        help="run the whole MAVLink stack (separate processes) and compare with in-process",
        description=(
            "Start groundstation, sitl-mock (lockstep) and one companion per UAV as separate"
            " processes talking MAVLink 2 over loopback UDP, run CONFIG to the end, stop them"
            " all, and print the per-target tracking loss beside the in-process simulator's for"
            " the same seed and policy. Logs, the .tlog and result.json go to OUT/stack/, plots"
            " to OUT/."
        ),
    )
    de.add_argument(
        "config",
        metavar="CONFIG",
        nargs="?",
        default="configs/scenario1.yaml",
        help="scenario YAML (default configs/scenario1.yaml)",
    )
    de.add_argument(
        "--policy",
        default=DEFAULT_COMPANION_POLICY,
        choices=COMPANION_POLICIES,
        help="the companions' policy (default lookahead, the team planner that looks ahead;"
        " strategy: the paper's Sect. 3 with relay planning; nashq-joint: Nash-Q over the"
        " team's choices; docs/results.md)",
    )
    de.add_argument(
        "--policy-file", type=Path, metavar="FILE", help="for nashq / iql / nashq-joint"
    )
    de.add_argument("--seed", type=int, default=0, help="world seed (default 0)")
    de.add_argument("--steps", type=int, help="decision steps (default: the config's)")
    de.add_argument("--port-offset", type=int, default=0, metavar="K", help="shift all ports")
    de.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory")
    de.add_argument(
        "--signing-key",
        type=Path,
        metavar="FILE",
        help="sign every link with this key (default: a fresh key for the run in"
        " OUT/stack/signing.key)",
    )
    de.add_argument("--unsigned", action="store_true", help="run the links unsigned")
    de.add_argument("--web", metavar="PORT",
                    help="the ground station serves the live map on http://127.0.0.1:PORT/"
                    " while the stack runs")  # fmt: skip
    fd = sub.add_parser(
        "feed",
        help="replay recorded sensor observations into a ground station in real time",
        description=(
            "Replay FILE.csv (one observation per row: time_s, station, target, x_m, y_m or"
            " lat_deg, lon_deg, vx_mps, vy_mps; docs/sensor-input.md) into the ground-station"
            " service as UAVTRACK_OBSERVATION, at the recording's pace (or --speed times"
            " faster), so that a field team can rehearse with recorded data."
        ),
    )
    fd.add_argument("file", metavar="FILE.csv", type=Path)
    fd.add_argument("--config", required=True, metavar="CONFIG",
                    help="the team's scenario (stations, targets, datum, ports)")  # fmt: skip
    fd.add_argument("--port-offset", type=int, default=0, metavar="K", help="shift all ports")
    fd.add_argument("--speed", type=float, default=1.0, help="recording seconds per wall second")
    fd.add_argument("--groundstation", metavar="URL", help="the ground station's feed (default"
                    " udpout://HOST:groundstation_port from the config)")  # fmt: skip
    fd.add_argument("--signing-key", metavar="FILE", help="sign the frames (as the service's)")
    tl = sub.add_parser(
        "tlog",
        help="print a .tlog (sitl-mock.tlog) decoded with the uavtrack dialect",
        description=(
            "Print every message of FILE (a pymavlink .tlog such as out/demo/stack/sitl-mock.tlog),"
            " one line each: time, system:component, type and fields, the uavtrack dialect's"
            " messages (UAVTRACK_TRACK, UAVTRACK_TEAM_MEMBER, ...) included; or, with --count,"
            " how many of each type."
        ),
    )
    tl.add_argument("file", metavar="FILE", type=Path)
    tl.add_argument("--types", metavar="A,B", help="only these message types, e.g. HEARTBEAT")
    tl.add_argument("--count", action="store_true", help="count messages per type instead")
    rl = sub.add_parser(
        "replay",
        help="a recorded run (sitl-mock.tlog) in the live map's page, with a time slider",
        description=(
            "Read TLOG (the .tlog of a run, e.g. out/demo/stack/sitl-mock.tlog) into the"
            " operator's picture, one frame per decision step (the stations' observations fused"
            " as the ground station does, the vehicles' telemetry, the companions' STATUSTEXTs),"
            " and serve it on http://HOST:PORT/ with a slider and GET /api/state?frame=K, until"
            " Ctrl-C. The scenario is the run's (result.json beside TLOG) unless --config names"
            " it."
        ),
    )
    rl.add_argument("tlog", metavar="TLOG", type=Path)
    rl.add_argument("--web", metavar="HOST:PORT", default="8080",
                    help="where to serve the page (default 8080: 127.0.0.1:8080); any address"
                    " but loopback needs --web-token-file")  # fmt: skip
    rl.add_argument("--web-token-file", type=Path, metavar="FILE",
                    help="the token every request must carry (?token=...)")
    rl.add_argument("--config", type=Path, metavar="CONFIG",
                    help="the run's scenario (default: the config named by result.json beside"
                    " TLOG)")  # fmt: skip
    kg = sub.add_parser(
        "keygen",
        help="write a new MAVLink 2 signing key",
        description=(
            "Write a new 32-byte MAVLink 2 signing secret to FILE as 64 hex digits, readable by"
            " its owner only (mode 0600). Give the same file to every process of a stack"
            " (--signing-key FILE, or mavlink.signing_key in the config). An existing file is"
            " never overwritten."
        ),
    )
    kg.add_argument("file", metavar="FILE", type=Path)
    sw = sub.add_parser(
        "sweep",
        help="run every (scenario, policy, seed) and summarise, resumably, locally or on Ray",
        description=(
            "Run every (scenario, policy, seed) cell once in the in-process simulator. One JSON"
            " record per run goes to OUT/records.jsonl as it ends; a sweep started again with"
            " the same OUT runs only the cells without a record. Then OUT/summary.json and"
            " OUT/summary.md: per family and overall, each policy's loss, its ratio to the"
            " baseline with a paired 95 % interval, the worst scenarios, the safety minima."
        ),
    )
    sw.add_argument("scenarios", nargs="+", type=Path, metavar="SCENARIO",
                    help="scenario files, or folders of them (every *.yaml)")  # fmt: skip
    sw.add_argument("--policies", default="passive,strategy", metavar="A,B",
                    help=f"comma-separated, from {', '.join(POLICIES)}; default"
                    " passive,strategy. A policy may carry settings, NAME:key=value:...,"
                    " and is then a policy of its own in the records and the summary, e.g."
                    " lookahead:line_of_sight=true or strategy:use_relay=false. Settings:"
                    f" {', '.join(SETTINGS)} (each only where it applies; README, 'Sweeps')")
    sw.add_argument("--seeds", default="0-9", metavar="SEEDS",
                    help="e.g. 0-19, 7 or 1,4,9-12 (default 0-9; seeds from 1000 on are"
                    " evaluation seeds)")  # fmt: skip
    sw.add_argument("--out", type=Path, required=True, metavar="DIR", help="records and summary")
    sw.add_argument("--jobs", type=int, default=None, metavar="N",
                    help="local worker processes (default: the cores)")
    sw.add_argument("--ray", metavar="ADDRESS", default=None,
                    help="run the cells on an existing Ray cluster instead: its address"
                    " (HOST:PORT) or auto")  # fmt: skip
    sw.add_argument("--baseline", default="passive", metavar="POLICY",
                    help="the policy ratios are taken to (default passive)")
    sw.add_argument("--policy-file", type=Path, default=None, metavar="FILE",
                    help="the file the learned policies (nashq, iql and their controls) fly on"
                    " every scenario, e.g. a policy for any map (default: each scenario's"
                    " shipped file, else configs/policies/general_<kind>.json)")  # fmt: skip
    sm = sub.add_parser(
        "summary",
        help="summarise the records of one or more sweeps together, running nothing",
        description=(
            "Read OUT/records.jsonl of each sweep folder given (e.g. one sweep of every policy"
            " and one of the clairvoyant reference on a subset of the cells) and print the"
            " summary of all their records together, as `uavtrack sweep` writes it; the limit's"
            " gap and ratio are taken over the cells where both ran."
        ),
    )
    sm.add_argument("sweeps", nargs="+", type=Path, metavar="OUT", help="sweep output folders")
    sm.add_argument("--baseline", default="passive", metavar="POLICY",
                    help="the policy ratios are taken to (default passive)")
    sm.add_argument("--out", type=Path, default=None, metavar="FILE.md",
                    help="also write the summary there")
    sc = sub.add_parser(
        "scenarios",
        help="draw random scenario files from a scenario family",
        description=(
            "Scenario families (configs/families/, docs/scenario-families.md) give ranges for"
            " the arena, obstacles, UAVs, targets and stations; `generate` draws valid scenario"
            " files from one, `families` lists the shipped ones."
        ),
    )
    sc_sub = sc.add_subparsers(dest="scenarios_command", metavar="ACTION", parser_class=_Parser)
    sc_sub.required = True
    gen = sc_sub.add_parser(
        "generate",
        help="write COUNT scenario files drawn from a family",
        description=(
            "Write COUNT scenario files FAMILY-SEED-INDEX.yaml into DIR, each drawn from the"
            " family with numpy's generator seeded [SEED, INDEX] (the same file whatever COUNT)"
            " and checked by the scenario loader. Develop on seeds below 1000: seeds from 1000"
            " on are kept for evaluation. A file that exists with other content is refused"
            " unless --force."
        ),
    )
    gen.add_argument("--family", default="paper-like", metavar="NAME|FILE",
                     help="a shipped family (paper-like, open, cluttered, outnumbered, large) or a"
                     " family file; default paper-like")  # fmt: skip
    gen.add_argument("--seed", type=int, required=True, metavar="S", help="the draw's seed (>= 0)")
    gen.add_argument("--count", type=int, default=10, metavar="K", help="how many (default 10)")
    gen.add_argument("--out", type=Path, required=True, metavar="DIR", help="where to write")
    gen.add_argument("--force", action="store_true", help="overwrite files with other content")
    sc_sub.add_parser("families", help="list the shipped families",
                      description="List the shipped scenario families with what each draws.")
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


def _check_trust(flag: str, value: float) -> None:
    if not 0.0 <= value <= 180.0:  # also refuses nan
        raise ConfigError(f"{flag} {value:g}: must be in [0, 180] degrees")


def _cmd_evaluate(args: argparse.Namespace) -> int:
    from uavtrack.config_io import load_scenario
    from planner.sim.factory import PolicyOptions, learned_kind
    from uavtrack.evaluate import evaluate, format_table, parse_seeds

    seeds = parse_seeds(args.seeds)
    scenario = load_scenario(args.config)
    # Check the outputs before hours of simulation, not after.
    if args.json is not None:
        _writable_file(args.json, "--json")
    if args.plots is not None:
        _writable_dir(args.plots, "--plots")
    options = PolicyOptions(
        use_mda=args.partition == "mda",
        use_intent=not args.no_intent,
        use_relay=not args.no_relay,
        use_acquisition=not args.no_acquisition,
        relay_error=args.relay_error,
        keep_held=args.keep_held,
        relay_needs_spare=args.relay_needs_spare,
        policy_file=args.policy_file,
        trust_deg=args.trust_deg,
    )
    if args.policy_file is not None and learned_kind(args.policy) is None:
        raise ConfigError("--policy-file: only for --policy nashq, iql or their -random controls")
    if args.trust_deg is not None:
        if learned_kind(args.policy) is None:
            raise ConfigError("--trust-deg: only for --policy nashq, iql or their -random controls")
        if args.policy == "nashq-free":
            raise ConfigError("--trust-deg: nashq-free flies the free choice (180°); use nashq")
        _check_trust("--trust-deg", args.trust_deg)
    result = evaluate(
        scenario, args.policy, seeds, progress=None if args.quiet else sys.stderr, options=options
    )
    # Files first: the table goes to stdout, which may be a closed pipe.
    written: list[str] = []
    if args.json is not None:
        args.json.write_text(json.dumps(result.to_json(), indent=2) + "\n", encoding="utf-8")
        written.append(f"results: {args.json}")
        if result.intent_log:
            log = args.json.with_name(args.json.stem + "_intent.csv")
            _write_csv(log, result.intent_log)
            written.append(f"intent log: {log}")
    if args.plots is not None:
        from uavtrack.plots import write_run_plots

        written += [f"plot: {path}" for path in write_run_plots(result.first_record, args.plots)]
    print(format_table(result))
    for line in written:
        print(line)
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
    regions = ", ".join(f"{k[len('region_'):-len('_m2')]} {v:.0f}"
                        for k, v in areas.items() if k.startswith("region_"))  # fmt: skip
    print(f"areas at t = {args.time:g} s, m²: the MDA-Voronoi region of each UAV (eq. 16):"
          f" {regions}; the parts of the regions beyond their UAV's maximum reachable radius"
          f" (eq. 18: the extreme coverage holes of Def. 4, in all, TECO):"
          f" {areas['teco_area_m2']:.0f}")  # fmt: skip
    return 0


def _cmd_train(args: argparse.Namespace) -> int:
    from planner.learn.training import train
    from uavtrack.config_io import load_scenario
    from uavtrack.plots import plot_q_curve
    from uavtrack.policy_io import save_policy

    from uavtrack.sweep import scenario_files, shown_path

    files = scenario_files(args.config)
    scenarios = [load_scenario(f.path) for f in files]
    several = len(scenarios) > 1 or any(p.is_dir() for p in args.config)
    state = args.state or ("any" if several else "map")
    if state == "map" and len(scenarios) > 1:
        raise ConfigError(
            f"--state map: {len(scenarios)} scenarios have as many maps; train them with"
            " --state any (the state space for any map), or one at a time"
        )
    joint = args.kind == "nashq-joint"
    if not joint and (args.commit_steps is not None or args.min_visits is not None):
        raise ConfigError("--commit-steps and --min-visits are for --kind nashq-joint")
    if joint:
        from planner.learn import joint_choice as jc

        # This game's own defaults (the paper's σ and ε were chosen for its game of headings).
        for name, default in (
            ("commit_steps", jc.DEFAULT_COMMIT_STEPS),
            ("min_visits", jc.DEFAULT_MIN_VISITS),
            ("sigma", jc.DEFAULT_SIGMA),
            ("epsilon", jc.DEFAULT_EPSILON0),
        ):
            if getattr(args, name) is None:
                setattr(args, name, default)
    if joint and (args.trust_deg != 180.0 or args.fly_trust_deg is not None):
        raise ConfigError(
            "--trust-deg and --fly-trust-deg restrict the 13 headings of nashq and iql;"
            " nashq-joint chooses among points"
        )
    if joint and args.state == "map":
        raise ConfigError("--kind nashq-joint: its states are for any map; leave out --state map")
    if joint and (args.commit_steps < 1 or args.min_visits < 0):
        raise ConfigError("--commit-steps must be >= 1 and --min-visits >= 0")
    if joint:
        state = "any"
    scenario = scenarios[0]
    a = scenario.algorithm
    for other in scenarios[1:]:
        b = other.algorithm
        for field, mine, theirs in (
            ("learning_cycles", a.learning_cycles, b.learning_cycles),
            ("learning_steps", a.learning_steps, b.learning_steps),
            ("sigma", a.sigma, b.sigma),
            ("gamma", a.gamma, b.gamma),
            ("initial_exploration", a.initial_exploration, b.initial_exploration),
        ):
            if mine != theirs:
                raise ConfigError(
                    f"{other.source}: algorithm.{field} {theirs:g} differs from"
                    f" {scenario.source}'s {mine:g}; give the training flags explicitly"
                )
    cycles = a.learning_cycles if args.cycles is None else args.cycles
    steps = a.learning_steps if args.steps is None else args.steps
    sigma = a.sigma if args.sigma is None else args.sigma
    gamma = a.gamma if args.gamma is None else args.gamma
    epsilon = a.initial_exploration if args.epsilon is None else args.epsilon
    if cycles < 1 or steps < 1:
        raise ConfigError("--cycles and --steps must be >= 1")
    if args.seed < 0:
        raise ConfigError("--seed must be >= 0")
    for flag, value in (("--sigma", sigma), ("--gamma", gamma), ("--epsilon", epsilon)):
        if not 0.0 <= value <= 1.0:
            raise ConfigError(f"{flag} {value:g}: must be in [0, 1]")
    _check_trust("--trust-deg", args.trust_deg)
    fly_trust = args.trust_deg if args.fly_trust_deg is None else args.fly_trust_deg
    _check_trust("--fly-trust-deg", fly_trust)
    if args.out.suffix.lower() != ".json":
        raise ConfigError(f"--out {args.out}: policy files are .json")
    if args.parallel_cycles < 1:
        raise ConfigError("--parallel-cycles must be >= 1")
    jobs = min(args.parallel_cycles, os.cpu_count() or 1) if args.jobs is None else args.jobs
    if jobs < 1:
        raise ConfigError("--jobs must be >= 1")
    # The file does not depend on the processes: never more than a batch, the run or the cores.
    jobs = min(jobs, args.parallel_cycles, cycles, os.cpu_count() or 1)
    _writable_file(args.out, "--out")
    interactive = sys.stderr.isatty()
    every = max(1, cycles // 20)

    def progress(done: int, total: int, avg_q: float) -> None:
        if interactive:
            bar = "#" * int(30 * done / total)
            print(
                f"\rtraining {args.kind} [{bar:<30}] {done}/{total} avg Q {avg_q:9.2f}",
                end="" if done < total else "\n",
                file=sys.stderr,
                flush=True,
            )
        elif done % every == 0 or done == total:
            print(
                f"training {args.kind}: cycle {done}/{total}, average Q {avg_q:.2f}",
                file=sys.stderr,
                flush=True,
            )

    with ExitStack() as stack:
        run_batch = None
        if jobs > 1:
            from uavtrack.train_pool import worker_batches

            _stop_on_sigterm()  # a SIGTERM to this process stops its workers too
            run_batch = stack.enter_context(worker_batches(jobs))
        result = train(
            scenarios, args.kind, cycles, steps, args.seed, sigma, gamma, epsilon,
            progress=progress, trust_deg=args.trust_deg, general=state == "any",
            commit_steps=args.commit_steps, min_visits=args.min_visits,
            parallel_cycles=args.parallel_cycles, run_batch=run_batch,
        )  # fmt: skip
    training: dict[str, object] = {
        "cycles": cycles,
        "steps": steps,
        "seed": args.seed,
        "sigma": sigma,
        "gamma": gamma,
        "initial_exploration": epsilon,
        "world_seeds": [result.seeds[0], result.seeds[-1]],
        "trust_deg": args.trust_deg,  # while training; the top-level trust_deg is for flying
    }
    if args.parallel_cycles > 1:  # one after the other: the file as before this option
        training["parallel_cycles"] = args.parallel_cycles
    if state == "any":
        from planner.learn.nashq import scenario_hash

        training["scenarios"] = [
            {"name": s.name, "hash": scenario_hash(s), "file": shown_path(f.path)}
            for s, f in zip(scenarios, files, strict=True)
        ]
    if joint:
        del training["trust_deg"]
        training.update(commit_steps=args.commit_steps, min_visits=args.min_visits)
        save_policy(args.out, result.policy.to_json(training))
    else:
        result.policy.trust_deg = fly_trust
        save_policy(args.out, result.policy.to_json(scenario if state == "map" else None, training))
    stem = args.out.with_suffix("")
    csv_path = stem.with_name(stem.name + "_q.csv")
    _write_csv(
        csv_path,
        [
            {"cycle": c + 1, "average_q": round(q, 6), "phi": round(p, 6)}
            for c, (q, p) in enumerate(zip(result.average_q, result.mean_reward_phi, strict=True))
        ],
    )
    png_path = stem.with_name(stem.name + "_q.png")
    title = scenario.name if state == "map" else f"any map ({len(scenarios)} scenarios)"
    plot_q_curve(result.average_q, f"{title}: {args.kind} average Q", png_path)
    print(f"policy: {args.out} ({args.out.stat().st_size} bytes)")
    print(f"average-Q curve: {csv_path}, {png_path}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from uavtrack.config_io import load_scenario
    from uavtrack.evaluate import parse_seeds
    from uavtrack.policy_io import load_policy, shipped_policy_path
    from uavtrack.report import (
        DEFAULT_REFERENCE_SEEDS, DEFAULT_SEEDS, ROOT, SCENARIOS, build_report,
    )  # fmt: skip

    given = [
        *([f"--seeds {args.seeds}"] if args.seeds is not None else []),
        *([f"--reference-seeds {args.reference_seeds}"] if args.reference_seeds is not None else []),
        *([f"--steps {args.steps}"] if args.steps is not None else []),
        *(["--families", *map(str, args.families)] if args.families else []),
    ]  # fmt: skip
    seeds = parse_seeds(DEFAULT_SEEDS if args.seeds is None else args.seeds)
    reference_seeds = (
        DEFAULT_REFERENCE_SEEDS if args.reference_seeds is None else args.reference_seeds
    )
    if args.jobs < 1:
        raise ConfigError("--jobs: must be >= 1")
    if args.steps is not None and args.steps < 1:
        raise ConfigError("--steps: must be >= 1")
    if reference_seeds < 1:
        raise ConfigError("--reference-seeds: must be >= 1")
    if args.out.suffix.lower() != ".md":
        raise ConfigError(f"--out {args.out}: the report is Markdown (.md)")
    _writable_file(args.out, "--out")
    for name in SCENARIOS:  # refuse early, not after an hour of runs
        scenario = load_scenario(ROOT / "configs" / f"{name}.yaml")
        for kind in ("nashq", "iql"):
            load_policy(shipped_policy_path(scenario, kind), scenario, kind)
    families = _sweep_records(args.families, "--families") if args.families else None
    _stop_on_sigterm()
    build_report(args.out, seeds, args.jobs, steps=args.steps, ray_address=args.ray,
                 reference_seeds=reference_seeds, families=families,
                 command=" ".join(["uavtrack report --out", str(args.out), *given]))  # fmt: skip
    print(f"report: {args.out}")
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from uavtrack.bench import format_records, run_bench

    if args.repeats < 1:
        raise ConfigError("--repeats: must be >= 1")
    records = run_bench(args.repeats, quick=args.quick, full_training=args.full_training)
    print(json.dumps(records, indent=2) if args.json else format_records(records))
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from uavtrack.config_io import load_scenario
    from uavtrack.demo import (
        StackFailure,
        compare,
        format_comparison,
        refuse_taken_ports,
        run_stack,
    )
    from uavtrack.service import load
    from planner.sim.factory import PolicyOptions
    from uavtrack.policy_io import open_policy
    from uavtrack.plots import write_run_plots

    config = Path(args.config)
    scenario = load_scenario(config)
    open_policy(args.policy, scenario, PolicyOptions(policy_file=args.policy_file))  # refuse early
    if args.steps is not None and args.steps < 1:
        raise ConfigError("--steps: must be >= 1")
    if args.seed < 0:
        raise ConfigError("--seed: must be >= 0")
    _writable_dir(args.out, "--out")
    refuse_taken_ports(load(str(config), args.port_offset), args.port_offset)
    web = None
    if args.web is not None:
        from uavtrack.web.server import parse_address

        host, port = parse_address(str(args.web))
        if host != "127.0.0.1":
            raise ConfigError("--web: the demo's map is served on 127.0.0.1 only; give a PORT")
        web = f"{host}:{port}"
        print(f"live map: http://127.0.0.1:{port}/ while the stack runs; afterwards"
              f" `uavtrack replay {args.out / 'stack' / 'sitl-mock.tlog'} --web {port}`",
              file=sys.stderr)  # fmt: skip
    stack_dir = args.out / "stack"
    if args.unsigned and args.signing_key:
        raise ConfigError("--unsigned and --signing-key: choose one")
    key_file = args.signing_key
    if key_file is None and not args.unsigned:
        from uavtrack.link.signing import write_key

        stack_dir.mkdir(parents=True, exist_ok=True)
        key_file = stack_dir / "signing.key"
        key_file.unlink(missing_ok=True)
        write_key(key_file)
    elif key_file is not None:
        from uavtrack.link.signing import read_key

        read_key(key_file)  # refuse a bad key before starting anything
    print(
        f"starting the stack for {scenario.name}: groundstation, sitl-mock, "
        f"{len(scenario.uavs)} companions (logs in {stack_dir})",
        file=sys.stderr,
    )
    try:
        result = run_stack(
            config,
            args.policy,
            args.seed,
            stack_dir,
            args.steps,
            args.port_offset,
            args.policy_file,
            signing_key=key_file,
            web=web,
        )
    except StackFailure as exc:
        print(f"uavtrack demo: {exc}", file=sys.stderr)
        return 1
    print("stack finished; running the same seed in-process", file=sys.stderr)
    cmp = compare(config, args.policy, args.seed, result, args.policy_file)
    plots = write_run_plots(cmp["record"], args.out)
    print(format_comparison(config, args.policy, args.seed, result, cmp))
    tlog, res = stack_dir / "sitl-mock.tlog", stack_dir / "result.json"
    print(f"files: {tlog}, {res}, logs in {stack_dir}")
    for path in plots:
        print(f"plot: {path}")
    agree = cmp["stack_loss"] == cmp["in_process_loss"] and cmp["max_position_diff_m"] <= 1.0
    return 0 if agree else 1


def _cmd_keygen(args: argparse.Namespace) -> int:
    from uavtrack.link.signing import write_key

    write_key(args.file)
    print(f"signing key: {args.file} (mode 0600)")
    return 0


def _cmd_feed(args: argparse.Namespace) -> int:
    import asyncio

    from uavtrack import service
    from uavtrack.feed import read_feed, replay
    from uavtrack.link.endpoint import LinkUrl
    from uavtrack.link.signing import Signing
    from uavtrack.usage import UsageError

    if not (args.speed > 0 and math.isfinite(args.speed)):
        raise UsageError(f"--speed must be > 0, got {args.speed:g}")
    scenario = service.load(args.config, args.port_offset)
    link = scenario.link
    url = LinkUrl.parse(args.groundstation or f"udpout://{link.host}:{link.groundstation_port}")
    observations = read_feed(args.file, scenario)
    key = service.signing_key(scenario, args.config, args.signing_key)
    span = observations[-1].time_s - observations[0].time_s
    print(f"feed: {len(observations)} observations over {span:.1f} s of recording to {url}"
          f" (x{args.speed:g})", flush=True)  # fmt: skip
    sent = asyncio.run(replay(observations, url, args.speed, Signing.optional(key, 4),
                              say=lambda text: print(f"feed: {text}", flush=True)))  # fmt: skip
    print(f"feed: sent {sent} observations")
    return 0


def _cmd_replay(args: argparse.Namespace) -> int:
    import asyncio
    import json

    from uavtrack.config_io import load_scenario
    from uavtrack.web.replay import replay_frames
    from uavtrack.web.server import make_app, parse_address, read_token, serve

    host, port = parse_address(args.web)
    token = read_token(host, args.web_token_file)
    if not args.tlog.is_file():
        raise ConfigError(f"{args.tlog}: no such file")
    config = args.config
    if config is None:
        result = args.tlog.parent / "result.json"
        try:
            config = Path(json.loads(result.read_text())["config"])
        except (OSError, ValueError, KeyError, TypeError):
            raise ConfigError(f"{args.tlog}: no result.json naming the run's config beside it;"
                              " give --config CONFIG") from None  # fmt: skip
    frames = replay_frames(args.tlog, load_scenario(config))

    def frame(k: int | None) -> dict:
        if k is None:
            return frames[0]
        if not 0 <= k < len(frames):
            raise KeyError(k)
        return frames[k]

    async def go() -> None:
        runner, bound = await serve(make_app(frame, token, live=False), host, port)
        shown = f"[{host}]" if ":" in host else host
        print(f"replay: {len(frames)} frames (steps {frames[0]['step']}-{frames[-1]['step']})"
              f" of {args.tlog}; open http://{shown}:{bound}/ (Ctrl-C to stop)", flush=True)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    asyncio.run(go())
    return 0


def _cmd_tlog(args: argparse.Namespace) -> int:
    from collections import Counter

    from uavtrack.tlog_dump import line, messages

    types = {t.strip().upper() for t in args.types.split(",")} if args.types else None
    counts: Counter[str] = Counter()
    for msg in messages(args.file, types):
        if args.count:
            counts[msg.get_type()] += 1
        else:
            print(line(msg))
    for kind, n in sorted(counts.items()):
        print(f"{kind:<28} {n:>8}")
    return 0


class Stopped(KeyboardInterrupt):
    """SIGTERM, handled as Ctrl-C is (what has been recorded stays recorded), exit 143."""

    exit_code = 128 + 15


def _stop_on_sigterm() -> None:
    """Long runs (sweep, report) stop on SIGTERM as on Ctrl-C, their workers with them."""
    import signal

    def stop(signum: int, frame: object) -> None:
        del signum, frame
        raise Stopped

    signal.signal(signal.SIGTERM, stop)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from planner.sim.factory import POLICIES
    from uavtrack import sweep
    from uavtrack.evaluate import parse_seeds
    from uavtrack.sweep_summary import format_summary, summarise

    from planner.sim.policy_spec import PolicySpecError, parse_policy_spec

    given = [p.strip() for p in args.policies.split(",") if p.strip()]
    unknown = [p for p in given if p.split(":")[0].strip() not in POLICIES]
    if not given or unknown:
        raise ConfigError(f"--policies: {', '.join(unknown) or 'none given'}: expected some of"
                          f" {', '.join(POLICIES)}")  # fmt: skip
    try:
        specs = [parse_policy_spec(p, POLICIES) for p in given]
    except PolicySpecError as exc:
        raise ConfigError(f"--policies: {exc}") from None
    try:
        baseline = parse_policy_spec(args.baseline, POLICIES).text
    except PolicySpecError as exc:
        raise ConfigError(f"--baseline: {exc}") from None
    # Each policy by its canonical spec: settings in key order, values written one way.
    policies = [spec.text for spec in specs]
    if len(set(policies)) != len(policies):
        raise ConfigError("--policies: a policy is listed twice")
    if baseline not in policies:
        raise ConfigError(f"--baseline {args.baseline}: not among --policies")
    seeds = parse_seeds(args.seeds)
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError("--jobs: must be >= 1")
    files = sweep.scenario_files(args.scenarios)
    if args.policy_file is not None:
        from planner.sim.factory import learned_kind

        kinds = {learned_kind(spec.name) for spec in specs} - {None}
        if not kinds:
            raise ConfigError("--policy-file: no learned policy (nashq, iql, ...) among --policies")
        if len(kinds) > 1:
            raise ConfigError(f"--policy-file: one file cannot fly {' and '.join(sorted(kinds))}")
    cells = sweep.plan_cells(files, policies, seeds, policy_file=args.policy_file)
    _stop_on_sigterm()
    records = sweep.run_sweep(cells, args.out, jobs=args.jobs, ray_address=args.ray)
    summary = summarise(records, baseline=baseline)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", encoding="utf-8")
    text = format_summary(summary)
    (args.out / "summary.md").write_text(text + "\n", encoding="utf-8")
    print(text)
    print(f"sweep: {len(records)} runs; records {args.out / sweep.RECORDS}, summary"
          f" {args.out / 'summary.md'}", file=sys.stderr)  # fmt: skip
    return 0


def _sweep_records(folders: list[Path], flag: str = "") -> list[dict[str, Any]]:
    """Every record of the sweeps' output folders, in order."""
    from uavtrack import sweep

    records: list[dict[str, Any]] = []
    for folder in folders:
        path = folder / sweep.RECORDS
        if not path.is_file():
            where = f"{flag} {folder}" if flag else str(folder)
            raise ConfigError(f"{where}: no {sweep.RECORDS} (not a sweep's --out folder)")
        records += sweep.read_records(path)
    return records


def _cmd_summary(args: argparse.Namespace) -> int:
    from uavtrack import sweep
    from uavtrack.sweep_summary import format_summary, summarise

    from planner.sim.policy_spec import PolicySpecError, parse_policy_spec

    records = _sweep_records(args.sweeps)
    try:
        baseline = parse_policy_spec(args.baseline).text  # as the records name it
    except PolicySpecError as exc:
        raise ConfigError(f"--baseline: {exc}") from None
    if not any(r["policy"] == baseline for r in records):
        raise ConfigError(f"--baseline {args.baseline}: no run of it in the records")
    text = format_summary(summarise(records, baseline=baseline))
    if args.out is not None:
        _writable_file(args.out, "--out")
        args.out.write_text(text + "\n", encoding="utf-8")
    print(text)
    return 0


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from uavtrack import scenarios

    if args.scenarios_command == "families":
        for name in scenarios.shipped_families():
            family = scenarios.load_family(name)
            print(f"{name:12} {family.description}")
        return 0
    if args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    if args.count < 1:
        raise ConfigError(f"--count must be >= 1, got {args.count}")
    family = scenarios.load_family(args.family)
    paths = scenarios.write_scenarios(family, args.seed, args.count, args.out, args.force)
    print(f"wrote {len(paths)} scenarios of family {family.name} (seed {args.seed}) to"
          f" {args.out}/: {paths[0].name} ... {paths[-1].name}")  # fmt: skip
    if args.seed >= 1000:
        print("note: seeds from 1000 on are evaluation seeds; develop on seeds below 1000",
              file=sys.stderr)  # fmt: skip
    return 0


#: Each subcommand and the function that runs it; ``_build_parser`` defines their flags.
COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {
    "scenarios": _cmd_scenarios,
    "sweep": _cmd_sweep,
    "summary": _cmd_summary,
    "evaluate": _cmd_evaluate,
    "partition": _cmd_partition,
    "bench": _cmd_bench,
    "train": _cmd_train,
    "report": _cmd_report,
    "demo": _cmd_demo,
    "keygen": _cmd_keygen,
    "feed": _cmd_feed,
    "tlog": _cmd_tlog,
    "replay": _cmd_replay,
}


def main(argv: Sequence[str] | None = None) -> int:
    from planner.learn.nashq import PolicyFileError
    from planner.sim.factory import UnknownPolicyError
    from uavtrack.usage import UsageError
    from uavtrack.link.endpoint import LinkError
    from uavtrack.sweep import RunFailed
    from uavtrack.train_pool import TrainingWorkerFailed

    parser = _build_parser()
    args = parser.parse_args(argv)
    command = COMMANDS.get(args.command)
    if command is None:
        parser.error(f"unknown command {args.command!r}")
    try:
        return command(args)
    except (ConfigError, UsageError, UnknownPolicyError, PolicyFileError, LinkError) as exc:
        print(f"uavtrack: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except RunFailed as exc:  # a bug in a run: named, the other runs' records kept
        print(f"uavtrack: error: {exc}; the other runs' records are kept", file=sys.stderr)
        return 1
    except TrainingWorkerFailed as exc:
        print(f"uavtrack: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print("uavtrack: interrupted", file=sys.stderr)
        return getattr(exc, "exit_code", 130)
    except BrokenPipeError:
        # The reader went away (e.g. `| head`); files are already written. Point stdout at
        # /dev/null so that the interpreter's final flush does not fail again.
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
