"""The fault sweep behind docs/reliability.md: the whole stack in lockstep under packet loss and
latency injected by sitl-mock, against the same seed with clean links.

    python -m uavtrack.faults [--config configs/scenario1.yaml] [--seeds 0,1,2] [--out FILE]

Each run is the full multi-process stack (uavtrack.demo.run_stack); one JSON line per run.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import yaml

from uavtrack.demo import run_stack

#: (loss, latency_ms) cases.
CASES = [(0.0, 0.0), (0.1, 0.0), (0.2, 0.0), (0.3, 0.0), (0.0, 200.0), (0.0, 500.0),
         (0.3, 500.0)]  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m uavtrack.faults", description=__doc__)
    p.add_argument("--config", default="configs/scenario1.yaml")
    p.add_argument("--policy", default="strategy")
    p.add_argument("--seeds", default="0,1,2")
    p.add_argument("--steps", type=int, default=None)
    p.add_argument("--port-offset", type=int, default=5000)
    p.add_argument("--out", type=Path, default=Path("out/fault_sweep.jsonl"))
    args = p.parse_args(argv)
    seeds = [int(s) for s in args.seeds.split(",")]
    data = yaml.safe_load(Path(args.config).read_text())
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, args.out.open("w") as out:
        for loss, latency in CASES:
            for seed in seeds:
                d = dict(data)
                d["mavlink"] = dict(d.get("mavlink") or {})
                if loss or latency:
                    d["mavlink"]["faults"] = [{"link": "all", "loss": loss,
                                               "latency_ms": latency}]  # fmt: skip
                cfg = Path(tmp) / "cfg.yaml"
                cfg.write_text(yaml.safe_dump(d))
                t0 = time.monotonic()
                r = run_stack(cfg, args.policy, seed, Path(tmp) / "stack", steps=args.steps,
                              port_offset=args.port_offset, progress=None)  # fmt: skip
                row = {
                    "loss": loss, "latency_ms": latency, "seed": seed,
                    "tracking_loss": r["tracking_loss"], "complete": r["complete"],
                    "steps": r["steps"], "wall_s": round(time.monotonic() - t0, 1),
                    "min_uav_separation_m": round(r["min_uav_separation_m"], 2),
                    "min_obstacle_clearance_m": r["min_obstacle_clearance_m"],
                    "dropped_participants": len(r["dropped_participants"]),
                    "frames_lost": sum(v["fault_dropped"] for v in r["links"].values()),
                    "failsafes": sum(1 for v in r["vehicles"].values() if v["failsafe"]),
                }  # fmt: skip
                out.write(json.dumps(row) + "\n")
                out.flush()
                print(json.dumps(row), file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
