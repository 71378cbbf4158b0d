#!/usr/bin/env python3
"""Operation counts: polesynth's expression IR against SymPy's `cse`.

For every pole set of a spec, takes the gain formulas polesynth derives
(`polesynth derive --json`, the same canonical rational functions the IR is
built from), gives them to SymPy 1.14's `cse` in three input forms, and
counts the operations of the result in the IR's convention:

* a sum of k terms costs k - 1 (+ or -; a negative term is a subtraction),
* a product of k factors costs k - 1 multiplications, one division when it
  has a denominator, a numeric coefficient other than +-1 is a factor,
* x**k costs the multiplications of square-and-multiply
  (floor(log2 k) + popcount(k) - 1), x**-k is a denominator factor,
* a negation is free when a sum or product absorbs it, as in the IR.

Input forms: `printed` (polesynth's chosen printed form), `cancel` (one
expanded numerator over one expanded denominator) and `factor` (SymPy's
`factor` of each entry: the hand-factored style); each through `cse` with
the default and with `optimizations='basic'`. The best SymPy count is the
minimum over the six. polesynth's counts come from the `ir_ops` example.

    python3 bench/cse_ops.py specs/roll_yaw.toml tests/data/attitude6.toml

Needs `cargo build --release --examples` (or it runs cargo itself).
"""

import json
import subprocess
import sys
import time

import sympy as sp


def pow_cost(k):
    k = int(k)
    return k.bit_length() - 1 + bin(k).count("1") - 1


def cost(e):
    """Operations to evaluate e (its subtrees counted once per occurrence)."""
    if e.is_Atom:
        return 0
    if e.is_Add:
        return len(e.args) - 1 + sum(cost(a) for a in e.args)
    if e.is_Mul:
        coeff, factors = e.as_coeff_mul()
        num, den = [], []
        for f in factors:
            if f.is_Pow and f.exp.is_Integer and f.exp < 0:
                den.append(f.base if f.exp == -1 else sp.Pow(f.base, -f.exp, evaluate=False))
            else:
                num.append(f)
        c = 0
        if coeff.is_Rational and abs(coeff) != 1:
            num.append(sp.Integer(1))  # the constant is one more factor
        elif not coeff.is_Rational:
            num.append(coeff)
        c += max(len(num) - 1, 0) + sum(cost(f) for f in num)
        if den:
            c += 1 + len(den) - 1 + sum(cost(f) for f in den)
        return c
    if e.is_Pow:
        if e.exp.is_Integer:
            k = int(e.exp)
            if k > 0:
                return pow_cost(k) + cost(e.base)
            return 1 + pow_cost(-k) + cost(e.base)
        raise ValueError(f"non-integer power {e}")
    raise ValueError(f"unexpected node {e.func}")


def cse_cost(exprs, optimizations):
    reps, reduced = sp.cse(exprs, optimizations=optimizations)
    return sum(cost(r) for _, r in reps) + sum(cost(r) for r in reduced)


def polesynth_json(spec):
    out = subprocess.run(
        ["./target/release/polesynth", "derive", spec, "--json"],
        check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)


def polesynth_ops(spec):
    out = subprocess.run(
        ["cargo", "run", "-q", "--release", "--example", "ir_ops", "--", spec],
        check=True, capture_output=True, text=True,
    ).stdout
    return {d["pole_set"]: d for d in map(json.loads, out.splitlines())}


def main():
    specs = sys.argv[1:] or ["specs/roll_yaw.toml"]
    subprocess.run(["cargo", "build", "-q", "--release"], check=True)
    print("| spec | pole set | polesynth | SymPy cse: printed | cancel | factor | best SymPy | ratio |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for spec in specs:
        derived = polesynth_json(spec)
        ours = polesynth_ops(spec)
        for name, g in derived["gains"].items():
            syms = {a: sp.Symbol(a) for a in g["arguments"]}
            entries = [sp.sympify(x.replace("^", "**"), locals=syms) for row in g["matrix"] for x in row]
            forms = {
                "printed": entries,
                "cancel": [sp.cancel(e) for e in entries],
                "factor": [sp.factor(e) for e in entries],
            }
            counts = {}
            for form, exprs in forms.items():
                counts[form] = min(cse_cost(exprs, None), cse_cost(exprs, "basic"))
            best = min(counts.values())
            mine = ours[name]["formula"]["total"]
            print(
                f"| {spec} | {name} | {mine} | {counts['printed']} | {counts['cancel']} "
                f"| {counts['factor']} | {best} | {mine / best:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    t = time.time()
    main()
    print(f"\n({time.time() - t:.1f} s, SymPy {sp.__version__})", file=sys.stderr)
