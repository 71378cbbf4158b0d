#!/usr/bin/env python3
"""Writes the n = 10 and n = 12 specs of the scale tier into bench/specs/.

Same shapes as the n = 4-8 scaling suite, Euler-discretized (I + h*A):
`chain_N_4` is the integrator chain with the four parameters k1..k4 at the
same places as in chain_6_4/chain_8_4; `randrat_N_4` is a chain with a few
random rational couplings (seeded, so the files are reproducible). All are
single-output observers with a deadbeat and a symbolic pole set.

    python3 bench/scale_specs.py
"""
import random
from fractions import Fraction
from pathlib import Path

OUT = Path(__file__).resolve().parent / "specs"


def write(name, title, a):
    n = len(a)
    rows = ", ".join("[" + ", ".join(f'"{e}"' for e in row) + "]" for row in a)
    c = "[" + ", ".join('"1"' if j == 0 else '"0"' for j in range(n)) + "]"
    text = (
        f'# Scale-tier system "{title}" (Euler-discretized: entries are I + h*A),\n'
        f"# written by bench/scale_specs.py.\n"
        f'name = "{name}"\nsynthesis = "observer"\n'
        f'parameters = ["k1", "k2", "k3", "k4", "h"]\n[system]\n'
        f"A = [{rows}]\nC = [{c}]\n"
        f'[[poles]]\nname = "deadbeat"\nvalues = [{", ".join(chr(34) + "0" + chr(34) for _ in range(n))}]\n'
        f'[[poles]]\nname = "tunable"\nsymbols = [{", ".join(chr(34) + f"p{i + 1}" + chr(34) for i in range(n))}]\n'
    )
    (OUT / f"{name}.toml").write_text(text)


def chain(n):
    a = [["0"] * n for _ in range(n)]
    for i in range(n):
        a[i][i] = "1"
        if i + 1 < n:
            a[i][i + 1] = "h"
    a[0][n - 1] = "h*k4"
    a[n // 2][0] = "h*k3"
    a[n - 1][0] = "h*k1"
    a[n - 1][n - 1] = "h*k2 + 1"
    return a


def randrat(n, seed):
    rng = random.Random(seed)
    a = chain(n)
    a[0][n - 1] = "0"
    a[n // 2][0] = "0"
    a[n - 1][0] = "0"
    a[n - 1][n - 1] = "1"
    free = [(i, j) for i in range(n) for j in range(n) if a[i][j] == "0"]
    rng.shuffle(free)
    for k, (i, j) in enumerate(free[:4]):
        a[i][j] = f"h*k{k + 1}"
    for i, j in free[4 : 4 + n // 2]:
        q = Fraction(rng.choice([-5, -3, -2, -1, 1, 2, 3, 5]), rng.choice([1, 2, 3, 4]))
        coef = {1: "", -1: "-"}.get(q.numerator, f"{q.numerator}*")
        a[i][j] = f"{coef}h" if q.denominator == 1 else f"{coef}h/{q.denominator}"
    return a


for n in (10, 12):
    write(f"chain_{n}_4", f"chain n={n} q=4", chain(n))
    write(f"randrat_{n}_4", f"randrat n={n} q=4 seed=0", randrat(n, 0))
