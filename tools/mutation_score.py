"""The mutation score of planner/ per module, from the last `mutmut run` (make mutation).

Reads mutmut's own records (mutants/**/*.py.meta: each mutant's exit code) and prints, per module
and in total, how many mutants the tests killed (a timeout counts as killed: the mutant made the
code loop; so does a run killed for its memory), how many survived, and the score = killed /
(killed + survived). A mutant whose code no fast test runs ("no tests") counts as survived. Then the survivors' names, for `mutmut show NAME`.

Usage: python tools/mutation_score.py [--survivors] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

#: Exit codes of a mutant the tests caught: they failed (1, 3), or timed out (24, -24, 152, 36:
#: the mutant made the code loop), or the run was SIGKILLed (-9), which only a memory guard or
#: the kernel's out-of-memory killer does here: the mutant made the tests grow without bound.
KILLED = {1, 3, 24, -24, 152, 255, 36, -9}
SKIPPED = {None, 2, 34}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--survivors", action="store_true", help="list every surviving mutant")
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the table as JSON")
    parser.add_argument("--mutants", type=Path, default=Path("mutants"), help="mutmut's folder")
    args = parser.parse_args(argv)
    metas = sorted(args.mutants.glob("planner/**/*.py.meta"))
    if not metas:
        print(f"no mutation results under {args.mutants}/: run `make mutation` first",
              file=sys.stderr)  # fmt: skip
        return 2
    rows: dict[str, Counter[str]] = {}
    survivors: list[str] = []
    for meta in metas:
        module = str(meta.relative_to(args.mutants))[: -len(".meta")]
        codes = json.loads(meta.read_text(encoding="utf-8"))["exit_code_by_key"]
        count: Counter[str] = Counter()
        for name, code in codes.items():
            if code in SKIPPED:
                count["not run"] += 1
            elif code in KILLED:
                count["killed"] += 1
            else:
                count["survived"] += 1
                survivors.append(name)
        if codes:
            rows[module] = count
    total: Counter[str] = Counter()
    print(f"{'module':44} {'killed':>7} {'survived':>8} {'not run':>7} {'score':>7}")
    for module, c in rows.items():
        total.update(c)
        print(_line(module, c))
    print(_line("total", total))
    if args.survivors:
        for name in sorted(survivors):
            print(name)
    if args.json:
        table = {m: dict(c) for m, c in rows.items()} | {"total": dict(total)}
        args.json.write_text(json.dumps(table, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return 0


def _line(module: str, c: Counter[str]) -> str:
    done = c["killed"] + c["survived"]
    score = f"{100.0 * c['killed'] / done:6.1f}%" if done else "     -"
    return f"{module:44} {c['killed']:7d} {c['survived']:8d} {c['not run']:7d} {score:>7}"


if __name__ == "__main__":
    sys.exit(main())
