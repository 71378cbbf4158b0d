#!/usr/bin/env python3
"""Time per call of polesynth's generated C against the best C SymPy 1.14
produces for the same formulas, side by side in one process run.

SymPy's C: the gain formulas polesynth derives (`polesynth derive --json`),
through `cse` and `ccode` with integer powers expanded into multiplications
(`create_expand_pow_optimization`), one function per pole set with the same
signature as ours but no guards. Both sides are compiled by gcc with
`-std=c99 -O2 -ffp-contract=off`, each in its own translation unit, and
called from one harness (its own translation unit, so nothing is inlined
into the timing loop). Where the spec's envelope certifies the function, its
fast path over the envelope (`<name>_<set>_envelope`: the box test and the
formula, no guards and no running bound) is a third side of the same run.
The harness runs 5 warm-up rounds, then rotates the functions (which goes
first) in rounds and prints the median ns per call of each and the ratios;
before timing it checks that all produce the same gains to 1e-12 relative,
and the fast path exactly the general function's bits.

    python3 bench/c_side_by_side.py [--rounds 41] [--polesynth PATH] [--baseline DIR]

`--baseline` names the generated tree of an earlier version (a directory
with `c/<spec>.c` and `.h`, e.g. `git archive <commit> generated/c | tar
-x -C DIR`, then `DIR/generated`): its general functions become one more
side of the same run, for the specs it has (their object files' symbols
prefixed `before_` by objcopy; the generated C calls no library
function), checked to give our general function's bits, so that a change
of the error bound is measured before/after in one process. Each line also
gives the general function's operation counts from its header (formula,
whole function in f64; the baseline's too).

Our side is the C that `polesynth generate` writes now for the specs below
(for specs/ the same bytes as the checked-in generated/c), guards and the
accuracy contract's error bound included. `--polesynth` names a built
binary instead of building the release one (the derivation's output does
not depend on the profile).

Writes only under a temporary directory.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile

import sympy as sp
from sympy.codegen.rewriting import create_expand_pow_optimization, optimize

POLES = {"p1": 0.3, "p2": 0.4, "p3": 0.5, "p4": 0.6}
# The paper's channel in its a-parameters at the roll/yaw spec's values:
# a13 = -Omega, a24 = (Jz - Jy) Omega / Jx, a42 = -(Jz - Jx) Omega / Jy,
# a31 = Omega.
A_POINT = {"a13": -0.00113, "a24": (238845 - 274021) * 0.00113 / 77521,
           "a42": -(238845 - 77521) * 0.00113 / 274021, "a31": 0.00113, "h": 0.5}
CASES = [
    # (spec, pole set, point: arguments in order)
    ("specs/roll_yaw.toml", "deadbeat", None),
    ("specs/roll_yaw.toml", "smooth", None),
    ("specs/roll_yaw.toml", "tunable", POLES),
    ("specs/roll_yaw.toml", "charpoly", {"c0": 0.036, "c1": -0.342, "c2": 1.19, "c3": -1.8}),
    ("specs/pitch.toml", "deadbeat", None),
    ("specs/pitch.toml", "smooth", None),
    ("specs/pitch.toml", "tunable", POLES),
    ("tests/data/roll_yaw_a.toml", "deadbeat", A_POINT),
    ("tests/data/roll_yaw_a.toml", "tunable", dict(A_POINT, **POLES)),
]
SPECS = sorted({c[0] for c in CASES})
BIN = "./target/release/polesynth"


def derive(spec):
    out = subprocess.run([BIN, "derive", spec, "--json"],
                         check=True, capture_output=True, text=True).stdout
    return json.loads(out)


def spec_values(spec):
    try:
        import tomllib
    except ImportError:  # pragma: no cover
        sys.exit("needs Python 3.11 (tomllib)")
    with open(spec, "rb") as f:
        t = tomllib.load(f)
    vals = {}
    for k, v in t.get("values", {}).items():
        vals[k] = float(sp.Rational(str(v))) if isinstance(v, str) else float(v)
    return vals


def sympy_c(name, args, entries):
    syms = [sp.Symbol(a) for a in args]
    loc = dict(zip(args, syms))
    exprs = [sp.sympify(e.replace("^", "**"), locals=loc) for e in entries]
    expand_pow = create_expand_pow_optimization(8)
    reps, reduced = sp.cse(exprs)
    lines = [f"int {name}({', '.join('double ' + a for a in args)}, double *gain)", "{"]
    for s, e in reps:
        lines.append(f"    const double {s} = {sp.ccode(optimize(e, [expand_pow]))};")
    for i, e in enumerate(reduced):
        lines.append(f"    gain[{i}] = {sp.ccode(optimize(e, [expand_pow]))};")
    lines += ["    return 0;", "}"]
    return "\n".join(lines)


def header_ops(header, pset):
    """(formula ops, whole-function ops in f64) of pole set `pset`'s
    general function, from the counts its header states."""
    import re
    block = header[header.index(f" * Pole set `{pset}`:"):]
    formula = int(re.search(r"Formula: (\d+) ops", block).group(1))
    whole = int(re.search(r"Worst case \(f64[^:]*: (\d+) ops", block).group(1))
    return formula, whole


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=41)
    ap.add_argument("--polesynth", help="a built polesynth binary (default: build the release one)")
    ap.add_argument("--baseline", help="an earlier generated tree whose general functions join the run")
    opts = ap.parse_args()
    global BIN
    if opts.polesynth:
        BIN = opts.polesynth
    else:
        subprocess.run(["cargo", "build", "-q", "--release"], check=True)
    tmp = tempfile.mkdtemp(prefix="polesynth-cbench-")
    gen = os.path.join(tmp, "generated")
    subprocess.run([BIN, "generate", *SPECS, "--out", gen], check=True, capture_output=True)
    gen_before = opts.baseline
    stem = lambda spec: os.path.splitext(os.path.basename(spec))[0]
    before_specs = [sp_ for sp_ in SPECS
                    if gen_before and os.path.exists(os.path.join(gen_before, "c", stem(sp_) + ".c"))]
    sympy_units, harness_decls, harness_cases = [], [], []
    for k, (spec, pset, extra) in enumerate(CASES):
        d = derive(spec)
        g = d["gains"][pset]
        args = g["arguments"]
        entries = [x for row in g["matrix"] for x in row]
        ours = f"{d['name']}_{pset}"
        theirs = f"sympy_{ours}"
        sympy_units.append(sympy_c(theirs, args, entries))
        point = dict(spec_values(spec))
        point.update(extra or {})
        xs = [point[a] for a in args]
        n = len(entries)
        params = ", ".join("double" for _ in args)
        # The fast path over the envelope, where the spec's certificate
        # gives one (and the point lies in its box, checked by its code 0).
        header = open(os.path.join(gen, "c", d["name"] + ".h")).read()
        fast = f"{ours}_envelope" if f"int {ours}_envelope(" in header else None
        before = f"before_{ours}" if spec in before_specs else None
        sides = [ours] + ([fast] if fast else []) + ([before] if before else []) + [theirs]
        ops = header_ops(header, pset)
        if before:
            ops_before = header_ops(open(os.path.join(gen_before, "c", d["name"] + ".h")).read(), pset)
        harness_decls.append("\n".join(f"int {f}({params}, double *);" for f in sides))
        call_args = ", ".join(f"x{k}[{i}]" for i in range(len(args)))
        m = len(sides)
        calls = "".join(f"""
                if (j == {j}) {{ t0 = now(); for (long it = 0; it < ITERS; it++) {{ x{k}[0] += 0.0 * out{j}[0]; {f}({call_args}, out{j}); }} if (r >= 0) t[{j}][r] = (now() - t0) / ITERS * 1e9; }}"""
                        for j, f in enumerate(sides))
        checks = "".join(f"""
        if ({f}({call_args}, out{j}) != 0) {{ printf("{f}: call failed\\n"); return 1; }}""" for j, f in enumerate(sides))
        # The fast path must give the general function's gain bit for bit.
        fast_check = f"""
        if (memcmp(out0, out1, sizeof out0) != 0) {{ printf("{fast}: gain differs from {ours}\\n"); return 1; }}""" if fast else ""
        last = m - 1
        jb = sides.index(before) if before else None
        if before:
            fast_check += f"""
        if (memcmp(out0, out{jb}, sizeof out0) != 0) {{ printf("{before}: gain differs from {ours}\\n"); return 1; }}"""
        fmt = ['\\"gain\\":\\"' + ours + '\\"', '\\"formula_ops\\":' + str(ops[0]), '\\"ops\\":' + str(ops[1]), '\\"polesynth_ns\\":%.2f', '\\"sympy_ns\\":%.2f', '\\"ratio\\":%.2f']
        vals = ["median(t[0])", f"median(t[{last}])", f"median(t[0]) / median(t[{last}])"]
        if fast:
            fmt += ['\\"envelope_ns\\":%.2f', '\\"envelope_ratio\\":%.2f', '\\"envelope_vs_general\\":%.3f']
            vals += ["median(t[1])", f"median(t[1]) / median(t[{last}])", "median(t[1]) / median(t[0])"]
        if before:
            fmt += ['\\"before_ops\\":' + str(ops_before[1]), '\\"before_ns\\":%.2f', '\\"before_ratio\\":%.2f', '\\"after_vs_before\\":%.3f']
            vals += [f"median(t[{jb}])", f"median(t[{jb}]) / median(t[{last}])", f"median(t[0]) / median(t[{jb}])"]
        harness_cases.append(f"""
    {{
        static volatile double x{k}v[{len(args)}] = {{{", ".join(repr(x) for x in xs)}}};
        double x{k}[{len(args)}]; {" ".join(f"double out{j}[{n}];" for j in range(m))}
        static double t[{m}][ROUNDS];
        for (int i = 0; i < {len(args)}; i++) x{k}[i] = x{k}v[i];{checks}{fast_check}
        for (int i = 0; i < {n}; i++) {{
            double s = fabs(out0[i]) > 1.0 ? fabs(out0[i]) : 1.0;
            if (fabs(out0[i] - out{last}[i]) > 1e-12 * s) {{ printf("{ours}: entry %d differs: %.17g vs %.17g\\n", i, out0[i], out{last}[i]); return 1; }}
        }}
        for (int r = -5; r < ROUNDS; r++) {{ /* 5 warm-up rounds, then rotate who goes first */
            for (int q = 0; q < {m}; q++) {{
                int j = (q + r + 5) % {m};
                double t0;{calls}
            }}
        }}
        printf("{{{",".join(fmt)}}}\\n", {", ".join(vals)});
    }}""")
    with open(os.path.join(tmp, "sympy_gains.c"), "w") as f:
        f.write("/* SymPy cse + ccode, integer powers expanded; no guards. */\n")
        f.write("\n\n".join(sympy_units) + "\n")
    with open(os.path.join(tmp, "harness.c"), "w") as f:
        f.write(f"""#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#define ROUNDS {opts.rounds}
#define ITERS 200000L
{chr(10).join(harness_decls)}
static double now(void) {{ struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }}
static int cmp(const void *a, const void *b) {{ double x = *(const double *)a, y = *(const double *)b; return (x > y) - (x < y); }}
static double median(double *v) {{ qsort(v, ROUNDS, sizeof v[0], cmp); return v[ROUNDS / 2]; }}
int main(void)
{{{"".join(harness_cases)}
    return 0;
}}
""")
    flags = ["-std=c99", "-O2", "-ffp-contract=off"]
    objs = []
    ours = [os.path.join(gen, "c", os.path.splitext(os.path.basename(s))[0] + ".c") for s in SPECS]
    for src in ours + [os.path.join(tmp, "sympy_gains.c"), os.path.join(tmp, "harness.c")]:
        obj = os.path.join(tmp, os.path.basename(src) + ".o")
        subprocess.run(["gcc", *flags, "-I", os.path.join(gen, "c"), "-c", src, "-o", obj], check=True)
        objs.append(obj)
    for spec in before_specs:
        src = os.path.join(gen_before, "c", stem(spec) + ".c")
        obj = os.path.join(tmp, "before_" + os.path.basename(src) + ".o")
        subprocess.run(["gcc", *flags, "-I", os.path.join(gen_before, "c"), "-c", src, "-o", obj], check=True)
        subprocess.run(["objcopy", "--prefix-symbols=before_", obj], check=True)
        objs.append(obj)
    exe = os.path.join(tmp, "bench")
    subprocess.run(["gcc", *objs, "-lm", "-o", exe], check=True)
    subprocess.run([exe], check=True)
    print(f"(sources in {tmp})", file=sys.stderr)


if __name__ == "__main__":
    main()
