#!/usr/bin/env python3
"""Side-by-side timing of polesynth's `Poly::factor` and SymPy's `factor_list`.

Usage (from the repository root; SymPy in a venv under bench/):
    bench/.venv/bin/python bench/factor_vs_sympy.py

Writes bench/factor_inputs.txt (deterministic: fixed seed), runs the Rust
timer (codegen/examples/factor_bench.rs) on it, times SymPy's factor_list on
the very same polynomials (after a warm-up call, median of repeated runs),
checks that both find the same irreducible factors with the same
multiplicities, and prints medians and the ratio SymPy / polesynth.
"""
import json
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

import sympy
from sympy import Poly, factor_list, sympify

ROOT = Path(__file__).resolve().parent.parent
INPUTS = ROOT / "bench" / "factor_inputs.txt"
EXAMPLE = ["cargo", "run", "-q", "--release", "-p", "polesynth", "--example", "factor_bench", "--"]


def random_factor(rng, vars_, terms, degree):
    out = []
    for _ in range(terms):
        mono = "*".join(f"{v}^{rng.randint(0, degree)}" for v in vars_)
        out.append(f"({rng.randint(-9, 9)})*{mono}")
    return " + ".join(out)


def cases():
    rng = random.Random(20260415)
    out = [
        ("roll_yaw_L2_num", "Jx,Jy,Jz,Omega,h",
         "Jx*Jy^2*h - 2*Jx*Jy*Jz*h + Jx*Jz^2*h - Jy^2*Jz*h + 2*Jy*Jz^2*h - Jz^3*h"),
        ("roll_yaw_L4_num", "Jx,Jy,Jz,Omega,h", "-4*Jx*Jy + 4*Jx*Jz + 4*Jy*Jz - 4*Jz^2"),
        ("vieta_4", "p1,p2,p3,p4", "(p1 - 1)*(p2 - 1)*(p3 - 1)*(p4 - 1)"),
        ("swinnerton_dyer_8", "x",
         "x^8 - 40*x^6 + 352*x^4 - 960*x^2 + 576"),
        ("x4_plus_1_times_linear", "x,y", "(x^4 + 1)*(x + 2*y)^2"),
    ]
    for n, (nv, nf, terms, deg) in enumerate([(2, 2, 3, 2), (3, 2, 3, 2), (3, 3, 3, 2),
                                               (4, 3, 3, 2), (5, 3, 4, 2), (3, 2, 5, 3)]):
        vars_ = ["x", "y", "z", "u", "v"][:nv]
        for rep in range(2):
            factors = [random_factor(rng, vars_, terms, deg) for _ in range(nf)]
            poly = sympy.expand(sympify("*".join(f"({f})" for f in factors)).subs({}))
            if poly == 0:
                continue
            text = str(poly).replace("**", "^")
            out.append((f"random_v{nv}_f{nf}_t{terms}_d{deg}_{rep}", ",".join(vars_), text))
    return out


def normalized(factors):
    """Factors as expanded text with a sign that makes the text not start with '-'."""
    out = []
    for f, e in factors:
        g = sympy.expand(sympify(f))
        if str(g).startswith("-"):
            g = -g
        out.append((str(g), e))
    return sorted(out)


def median_time(fn, budget=1.0, min_runs=5, max_runs=1000):
    fn()
    times, start = [], time.perf_counter()
    while len(times) < min_runs or (time.perf_counter() - start < budget and len(times) < max_runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), len(times)


def main():
    cs = cases()
    INPUTS.write_text("".join(f"{n}\t{v}\t{p}\n" for n, v, p in cs))
    out = subprocess.run(EXAMPLE + [str(INPUTS)], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        print(out.stderr, file=sys.stderr)
        sys.exit(1)
    ours = json.loads(out.stdout)
    print(f"{'case':<28} {'polesynth':>11} {'SymPy':>11} {'SymPy/ps':>9}  factors")
    ratios, mismatches = [], 0
    for name, vars_, text in cs:
        syms = sympy.symbols(vars_.split(","))
        expr = sympify(text.replace("^", "**"))
        p = Poly(expr, *syms)
        t_s, _ = median_time(lambda: factor_list(p))
        _, theirs = factor_list(p)
        theirs = sorted((str(f.as_expr()), e) for f, e in theirs)
        mine = ours[name]
        mine_set = [(f.replace("^", "**"), e) for f, e in mine["factors"]]
        same = normalized(theirs) == normalized(mine_set)
        mismatches += not same
        ratio = t_s / mine["median_s"]
        ratios.append(ratio)
        print(f"{name:<28} {mine['median_s']*1e6:9.1f}us {t_s*1e6:9.1f}us {ratio:9.2f}  "
              f"{len(mine['factors'])} {'same as SymPy' if same else 'DIFFERENT'}")
    print(f"\nSymPy {sympy.__version__}; median ratio SymPy/polesynth {statistics.median(ratios):.2f} "
          f"over {len(cs)} cases; factor mismatches: {mismatches}")
    sys.exit(1 if mismatches else 0)


if __name__ == "__main__":
    main()
