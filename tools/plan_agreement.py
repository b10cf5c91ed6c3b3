"""How often the companions of one run planned the same thing for the team.

Each companion logs, per decision, the plan it computed for every UAV (``team plan 1:T1,2:-``,
companion/app.py). In lockstep every companion decides on the same snapshot, so the plans agree
by construction; on real clocks each decides on its own snapshot (tracks and team poses that
came at different times, or were lost), and two companions may plan differently for the same
step. This reads the logs of a run's companions and prints, over the steps that at least two
of them decided with a plan: the share where any two plans differ, and per pair of companions.

Usage: python tools/plan_agreement.py LOG [LOG ...]   (e.g. out/run/companion*.log)
"""

from __future__ import annotations

import argparse
import itertools
import json
import re
import sys
from pathlib import Path

LINE = re.compile(r"companion\[(\d+)\] INFO step (\d+): .* team plan (\S+)$")


def plans(path: Path) -> tuple[int, dict[int, str]]:
    """The companion's id and its plan per step (the last one logged for a step)."""
    sysid, out = -1, {}
    for line in path.read_text(errors="replace").splitlines():
        m = LINE.search(line)
        if m and m.group(3) != "?":
            sysid = int(m.group(1))
            out[int(m.group(2))] = m.group(3)
    return sysid, out


def agreement(logs: list[Path]) -> dict[str, object]:
    by_companion = dict(plans(p) for p in logs)
    by_companion.pop(-1, None)
    steps = sorted({s for p in by_companion.values() for s in p})
    shared = [s for s in steps if sum(s in p for p in by_companion.values()) >= 2]
    differ = [s for s in shared if len({p[s] for p in by_companion.values() if s in p}) > 1]
    pairs = {}
    for a, b in itertools.combinations(sorted(by_companion), 2):
        both = [s for s in steps if s in by_companion[a] and s in by_companion[b]]
        diff = sum(by_companion[a][s] != by_companion[b][s] for s in both)
        pairs[f"{a}-{b}"] = {"steps": len(both), "differ": diff}
    return {
        "companions": sorted(by_companion),
        "steps_shared": len(shared),
        "steps_differ": len(differ),
        "share_differ": (len(differ) / len(shared)) if shared else None,
        "pairs": pairs,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("logs", nargs="+", type=Path, metavar="LOG")
    args = parser.parse_args(argv)
    missing = [p for p in args.logs if not p.is_file()]
    if missing:
        print(f"plan_agreement: no such file: {missing[0]}", file=sys.stderr)
        return 2
    print(json.dumps(agreement(args.logs), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
