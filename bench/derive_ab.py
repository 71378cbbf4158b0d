#!/usr/bin/env python3
"""Two polesynth binaries side by side on `derive --json`: a step's speed-up.

    bench/derive_ab.py BEFORE AFTER [--repeat 5] SPEC:POLESET ...

For each case (bench/specs/SPEC.toml), the two binaries run alternately,
`--repeat` times each, in one run; the time is the user + system CPU time
of the child process (getrusage), whose median is printed with the ratio.
The two outputs must be byte-identical (a step of the engine may change
its speed, never its output): the script exits 1 otherwise.
"""

import argparse
import resource
import statistics
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cpu_of(cmd):
    """The child's CPU seconds and its standard output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run(cmd, capture_output=True, cwd=ROOT, check=True).stdout
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return cpu, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("cases", nargs="+", help="SPEC:POLESET")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print("| case | before | after | speed-up |")
    print("|---|---:|---:|---:|")
    differ = False
    for case in args.cases:
        spec, poles = case.split(":")
        path = ROOT / "bench" / "specs" / f"{spec}.toml"
        times = {"before": [], "after": []}
        outputs = {}
        for _ in range(args.repeat):
            for side in ("before", "after"):
                binary = getattr(args, side)
                cpu, out = cpu_of([binary, "derive", str(path), "--json", "--poles", poles])
                times[side].append(cpu)
                outputs[side] = out
        b, a = statistics.median(times["before"]), statistics.median(times["after"])
        same = outputs["before"] == outputs["after"]
        differ |= not same
        note = "" if same else " OUTPUTS DIFFER"
        print(f"| {spec} {poles} | {b * 1e3:.0f} ms | {a * 1e3:.0f} ms | {b / a:.2f}×{note} |", flush=True)
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
