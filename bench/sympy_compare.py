#!/usr/bin/env python3
"""Side-by-side timing of the polesynth engine and SymPy on the same inputs.

Usage (from the repository root):
    python3 bench/sympy_compare.py            # export, time both, print ratios

It (1) runs the Rust exporter, which writes bench/inputs.txt from the
deterministic generator in codegen/src/algebra/bench_inputs.rs, (2) runs the
Rust timer on that file, (3) times SymPy on the very same file, and prints
medians and the ratio SymPy / polesynth. SymPy is timed on its fastest
public path for each kind: Poly.gcd and Poly.cancel on pre-built Poly
objects (dense multivariate representation over ZZ), and for sums both
sympy.cancel(Add(...)) and the sparse rational-function field
(sympy.polys.fields); the faster of the two is used for the ratio.
"""
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import sympy
from sympy import QQ, ZZ, Poly, sympify
from sympy.polys.fields import field

ROOT = Path(__file__).resolve().parent.parent
INPUTS = ROOT / "bench" / "inputs.txt"
EXAMPLE = ["cargo", "run", "-q", "--release", "-p", "polesynth", "--example", "engine_bench", "--"]


def read_cases(path):
    cases, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        _, name, kind, vars_ = lines[i].split()
        i += 1
        exprs = []
        while lines[i] != "end":
            exprs.append(lines[i])
            i += 1
        i += 1
        cases.append((name, kind, vars_.split(","), exprs))
    return cases


def median_time(fn, budget=2.0, min_runs=3, max_runs=200):
    t = time.perf_counter()
    fn()  # warm caches, as the Rust side does
    first = time.perf_counter() - t
    if first > budget:
        return first, 1  # one slow run is an honest enough median
    times, start = [], time.perf_counter()
    while len(times) < min_runs or (time.perf_counter() - start < budget and len(times) < max_runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), len(times)


def sympy_case(kind, names, exprs):
    syms = sympy.symbols(names)
    loc = dict(zip(names, syms))
    conv = lambda s: sympify(s.replace("^", "**"), locals=loc)
    if kind in ("gcd", "cancel"):
        a, b = (Poly(conv(e), *syms, domain=ZZ) for e in exprs)
        if kind == "gcd":
            return {"Poly.gcd": lambda: a.gcd(b)}
        return {"Poly.cancel": lambda: a.cancel(b)}
    terms = [conv(n) / conv(d) for n, d in zip(exprs[0::2], exprs[1::2])]
    K, *gens = field(",".join(names), QQ)
    felems = [K.from_expr(t) for t in terms]
    return {
        "cancel(Add)": lambda: sympy.cancel(sympy.Add(*terms)),
        "field sum": lambda: sum(felems[1:], felems[0]),
    }


def main():
    subprocess.run(EXAMPLE + ["export", str(INPUTS)], check=True, cwd=ROOT)
    rust = json.loads(subprocess.run(EXAMPLE + ["time", str(INPUTS)], check=True, cwd=ROOT,
                                     capture_output=True, text=True).stdout)
    print(f"sympy {sympy.__version__}, python {sys.version.split()[0]}, gmpy2 ground types: "
          f"{sympy.polys.domains.GROUND_TYPES if hasattr(sympy.polys.domains, 'GROUND_TYPES') else '?'}")
    print(f"{'case':24} {'polesynth':>12} {'sympy':>12} {'ratio':>9}  sympy path")
    ratios = []
    for name, kind, names, exprs in read_cases(INPUTS):
        best = None
        for label, fn in sympy_case(kind, names, exprs).items():
            t, _ = median_time(fn)
            if best is None or t < best[0]:
                best = (t, label)
        r = rust[name]["median_s"]
        ratios.append(best[0] / r)
        print(f"{name:24} {r * 1e3:10.3f}ms {best[0] * 1e3:10.3f}ms {best[0] / r:8.0f}x  {best[1]}", flush=True)
    print(f"geometric mean ratio: {statistics.geometric_mean(ratios):.0f}x, minimum: {min(ratios):.0f}x")


if __name__ == "__main__":
    main()
