#!/usr/bin/env python3
"""Two polesynth binaries side by side on `generate`: a step's speed-up.

    bench/generate_ab.py BEFORE AFTER [--repeat 5] SPEC.toml[:POLESET] ...

For each case the two binaries run `generate SPEC --out DIR` alternately,
`--repeat` times each, in one run; the time is the user + system CPU time
of the child process (getrusage), whose median is printed with the ratio.
`SPEC.toml:POLESET` generates one pole set only (`generate` has no pole
selection, so the spec is copied to a temporary file without its other
`[[poles]]` tables). The two output trees must be byte-identical (a step
of the lowering may change its speed, never its output): the script exits
1 otherwise.
"""

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def one_pole_set(text, name):
    """The spec `text` without the `[[poles]]` tables not named `name`
    (and their `[poles.…]` sub-tables)."""
    out, keep, found = [], True, 0
    for line in text.splitlines(keepends=True):
        header = line.strip()
        if header == "[[poles]]":
            keep = None  # decided by the table's name
        elif header.startswith("[") and not header.startswith("[poles."):
            keep = True
        if keep is None and header.startswith("name") and "=" in header:
            keep = header.split("=", 1)[1].strip().strip('"') == name
            found += keep
            if keep:
                out.append("[[poles]]\n")
        if keep and header != "[[poles]]":
            out.append(line)
    if found != 1:
        sys.exit(f"no single pole set named {name}")
    return "".join(out)


def cpu_of(cmd):
    """The child's CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.run(cmd, capture_output=True, cwd=ROOT, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def tree(directory):
    """Every file under `directory`, by relative path, with its bytes."""
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(Path(directory).rglob("*"))
        if p.is_file()
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("cases", nargs="+", help="SPEC.toml or SPEC.toml:POLESET")
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print("| case | before | after | speed-up |")
    print("|---|---:|---:|---:|")
    differ = False
    with tempfile.TemporaryDirectory() as tmp:
        for k, case in enumerate(args.cases):
            spec, _, poles = case.partition(":")
            path = ROOT / spec
            if poles:
                path = Path(tmp) / f"case{k}" / Path(spec).name
                path.parent.mkdir()
                path.write_text(one_pole_set((ROOT / spec).read_text(), poles))
            times = {"before": [], "after": []}
            outputs = {}
            for r in range(args.repeat):
                for side in ("before", "after"):
                    out = Path(tmp) / f"out{k}_{side}_{r}"
                    binary = getattr(args, side)
                    times[side].append(cpu_of([binary, "generate", str(path), "--out", str(out)]))
                    outputs[side] = tree(out)
            b, a = statistics.median(times["before"]), statistics.median(times["after"])
            same = outputs["before"] == outputs["after"]
            differ |= not same
            note = "" if same else " OUTPUTS DIFFER"
            label = f"{Path(spec).stem} {poles or '(all sets)'}"
            print(f"| {label} | {b:.2f} s | {a:.2f} s | {b / a:.2f}×{note} |", flush=True)
    sys.exit(1 if differ else 0)


if __name__ == "__main__":
    main()
