#!/usr/bin/env python3
"""Printed gain formulas against SymPy 1.14: operation counts per entry.

Usage (from the repository root; SymPy in a venv under bench/):
    python3 -m venv bench/.venv && bench/.venv/bin/pip install sympy==1.14.0
    bench/.venv/bin/python bench/formulas_vs_sympy.py            # table, exit 1 if an entry loses
    bench/.venv/bin/python bench/formulas_vs_sympy.py --markdown # the table for docs/

For every entry of every pole set of every spec in specs/ and tests/data/
(`polesynth derive --json`, which prints each entry in the form `derive`
shows), the same rational function is handed to SymPy as its canonical
expanded fraction (`cancel` of the printed form), and SymPy's `factor`,
`cancel` and `together` of it are printed with `str`. Every string — ours
and SymPy's three — is parsed back with `sympify` and measured with
`count_ops`, so both sides are counted by the same rule. The goal: ours
has no more operations than the best of SymPy's three, on every entry.
"""
import json
import os
import subprocess
import sys
from pathlib import Path

import sympy
from sympy import cancel, count_ops, factor, simplify, sympify, together

ROOT = Path(__file__).resolve().parent.parent
# POLESYNTH_BIN=target/release/polesynth skips the cargo invocation.
BIN = ([os.environ["POLESYNTH_BIN"]] if "POLESYNTH_BIN" in os.environ
       else ["cargo", "run", "-q", "--release", "-p", "polesynth", "--"])


def specs():
    return sorted((ROOT / "specs").glob("*.toml")) + sorted((ROOT / "tests" / "data").glob("*.toml"))


def ops(text):
    return int(count_ops(sympify(text)))


def main():
    markdown = "--markdown" in sys.argv
    rows, worse = [], 0
    for spec in specs():
        out = subprocess.run(BIN + ["derive", str(spec.relative_to(ROOT)), "--json"],
                             cwd=ROOT, capture_output=True, text=True)
        if out.returncode != 0:
            print(f"{spec}: derive failed: {out.stderr.strip()}", file=sys.stderr)
            sys.exit(1)
        doc = json.loads(out.stdout)
        for pole_set, gain in sorted(doc["gains"].items()):
            for i, row in enumerate(gain["matrix"]):
                for j, ours in enumerate(row):
                    canonical = cancel(sympify(ours))
                    # The printed form is the same rational function.
                    assert simplify(sympify(ours) - canonical) == 0, ours
                    theirs = {
                        "factor": ops(str(factor(canonical))),
                        "cancel": ops(str(cancel(canonical))),
                        "together": ops(str(together(canonical))),
                    }
                    best = min(theirs.values())
                    mine = ops(ours)
                    worse += mine > best
                    entry = f"[{i + 1}]" if len(row) == 1 else f"[{i + 1},{j + 1}]"
                    rows.append((doc["name"], pole_set, entry, mine, theirs["factor"],
                                 theirs["cancel"], theirs["together"], best))
    head = ("spec", "pole set", "entry", "polesynth", "factor", "cancel", "together", "SymPy best")
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for r in rows:
            print("| " + " | ".join(str(x) for x in r) + " |")
    else:
        print("{:<18} {:<10} {:<7} {:>9} {:>7} {:>7} {:>9} {:>10}".format(*head))
        for r in rows:
            print("{:<18} {:<10} {:<7} {:>9} {:>7} {:>7} {:>9} {:>10}".format(*r))
    total_ours = sum(r[3] for r in rows)
    total_best = sum(r[7] for r in rows)
    print(f"\n{len(rows)} entries (SymPy {sympy.__version__}); total ops: polesynth {total_ours}, "
          f"SymPy best per entry {total_best}; entries where polesynth has more: {worse}")
    sys.exit(1 if worse else 0)


if __name__ == "__main__":
    main()
