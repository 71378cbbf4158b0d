#!/usr/bin/env python3
"""polesynth `derive --json` side by side with FLINT and Symbolica.

Peers (only in the virtual environment under bench/, never a dependency of
polesynth or of a test):

    python3 -m venv bench/.venv
    bench/.venv/bin/pip install python-flint==0.9.0 'symbolica==3.*'
    cargo build --release
    bench/.venv/bin/python bench/derive_vs_flint.py [--repeat 3] [SPEC[:POLESET] ...]

For each single-output observer spec and pole set, in one run and one
process after the other:

* polesynth: wall time of the whole process `polesynth derive SPEC --json
  --poles NAME` (parsing, derivation, conditions, printed forms and
  conditioning included);
* FLINT (python-flint 0.9, `fmpq_mpoly`): Ackermann's formula
  `L = -phi(A) O^-1 e_n` with O the observability matrix, solved by a
  fraction-free Bareiss elimination with exact divisions, `phi(A)` applied
  to the solution vector one factor at a time, and one gcd per entry at the
  end — the derivation only, in-process;
* Symbolica 3 (restricted, single-core mode): the same formula over its
  rational polynomials (`Matrix.solve`, every operation canonical),
  in-process.

Medians of `--repeat` runs (default 3), CPU time (user + system; for
polesynth that of the child process) and wall time: on a shared machine
the wall time of a short process is mostly waiting for a core, so the
ratio is taken on CPU time. Every output is checked exactly
equal to FLINT's (cross-multiplied numerators and denominators in FLINT),
polesynth's printed forms read back by a small parser of the spec syntax.
A continuous spec with `discretization = "euler"` is discretized as
polesynth does, A_d = I + step·A. A parameter in a denominator of A (the flexible models' inertia J) is
cleared before FLINT's elimination: with A = Ā/D for the least common
denominator D, the rows of Ō = [c; cĀ; …] are those of O times powers of
D, φ(A) = D⁻ⁿ·Π(Ā − p·D·I), and L = −Π(Ā − p·D·I)·Ō⁻¹eₙ / D, so FLINT
still eliminates polynomials only (C must be polynomial). A case is
`SPEC:POLESET` for `bench/specs/SPEC.toml`, or `PATH.toml:POLESET` for any
spec (e.g. `tests/data/flex3.toml:tunable`).
"""

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import flint

try:
    import symbolica
except ImportError:  # the table then has no Symbolica column
    symbolica = None

ROOT = Path(__file__).resolve().parent.parent
POLESYNTH = ROOT / "target" / "release" / "polesynth"

DEFAULT_CASES = [
    "axis6_mix:deadbeat",
    "axis6_mix:tunable",
    "chain_6_4:tunable",
    "chain_8_4:deadbeat",
    "chain_8_4:tunable",
    "randrat_6_4:deadbeat",
    "randrat_6_4:tunable",
    "randrat_8_4:deadbeat",
    "randd_4_4:tunable",
    "randd_6_4:deadbeat",
    "randd_6_4:tunable",
    "chain_10_4:tunable",
    "chain_12_4:tunable",
    "randrat_10_4:tunable",
]


# ---- a reader of the spec syntax into fractions of FLINT polynomials ------


class Frac:
    """num/den over fmpq_mpoly, uncancelled (only for reading and checking)."""

    __slots__ = ("n", "d")

    def __init__(self, n, d):
        self.n, self.d = n, d

    def __add__(self, o):
        if self.d == o.d:
            return Frac(self.n + o.n, self.d)
        # Over the lcm of the denominators: the terms of a split by powers
        # share most of theirs, and the product of all of them grows with
        # every term (that made reading back a large gain take minutes).
        g = self.d.gcd(o.d)
        a, b = o.d / g, self.d / g
        return Frac(self.n * a + o.n * b, self.d * a)

    def __sub__(self, o):
        return self + Frac(-o.n, o.d)

    def __mul__(self, o):
        return Frac(self.n * o.n, self.d * o.d)

    def __truediv__(self, o):
        return Frac(self.n * o.d, self.d * o.n)

    def pow(self, k):
        if k < 0:
            return Frac(self.d**-k, self.n**-k)
        return Frac(self.n**k, self.d**k)


class Reader:
    """Recursive descent over the grammar of the spec syntax; sums and
    products are loops, so only parentheses nest."""

    def __init__(self, ctx, text):
        self.ctx, self.s, self.i = ctx, text.replace(" ", ""), 0
        self.one = ctx.from_dict({(0,) * ctx.nvars(): 1})
        self.gens = dict(zip(ctx.names(), ctx.gens()))

    def peek(self):
        return self.s[self.i] if self.i < len(self.s) else ""

    def read(self):
        v = self.expr()
        if self.i != len(self.s):
            raise ValueError(f"unexpected {self.s[self.i:self.i + 10]!r}")
        return v

    def expr(self):
        v = self.term()
        while self.peek() in ("+", "-"):
            op = self.s[self.i]
            self.i += 1
            t = self.term()
            v = v + t if op == "+" else v - t
        return v

    def term(self):
        v = self.unary()
        while self.peek() in ("*", "/"):
            op = self.s[self.i]
            self.i += 1
            t = self.unary()
            v = v * t if op == "*" else v / t
        return v

    def unary(self):
        if self.peek() == "-":
            self.i += 1
            u = self.unary()
            return Frac(-u.n, u.d)
        if self.peek() == "+":
            self.i += 1
            return self.unary()
        return self.power()

    def power(self):
        base = self.atom()
        if self.peek() == "^":
            self.i += 1
            paren = self.peek() == "("
            if paren:
                self.i += 1
            j = self.i
            if self.peek() in ("-", "+"):
                self.i += 1
            while self.peek().isdigit():
                self.i += 1
            k = int(self.s[j:self.i])
            if paren:
                self.i += 1
            return base.pow(k)
        return base

    def atom(self):
        c = self.peek()
        if c == "(":
            self.i += 1
            v = self.expr()
            self.i += 1
            return v
        j = self.i
        if c.isdigit():
            while self.peek().isdigit():
                self.i += 1
            return Frac(self.one * int(self.s[j:self.i]), self.one)
        while self.peek().isalnum() or self.peek() == "_":
            self.i += 1
        return Frac(self.gens[self.s[j:self.i]], self.one)


# ---- the peers --------------------------------------------------------------


def load(path):
    spec = tomllib.loads(Path(path).read_text())
    assert spec["synthesis"] == "observer" and len(spec["system"]["C"]) == 1
    return spec


def pole_set(spec, name):
    for s in spec["poles"]:
        if s["name"] == name:
            return s
    raise KeyError(name)


def flint_derive(spec, ps):
    """L as (numerators, denominators) over FLINT, each entry cancelled."""
    names = list(spec["parameters"]) + list(ps.get("symbols", []))
    ctx = flint.fmpq_mpoly_ctx.get(tuple(names), "degrevlex")
    one = ctx.from_dict({(0,) * len(names): 1})
    zero = one - one

    def poly(text):
        f = Reader(ctx, text).read()
        q = f.n / f.d  # raises unless the denominator is a constant
        return q

    # A = Ā/D over the least common denominator D of A's entries.
    fa = [[Reader(ctx, e).read() for e in row] for row in spec["system"]["A"]]
    system = spec["system"]
    if system.get("continuous"):
        # Only forward Euler has a polynomial closed form: A_d = I + step·A.
        assert system.get("discretization") == "euler", "continuous specs: euler only"
        step = Reader(ctx, system["step"]).read()
        unit = Frac(one, one)
        fa = [
            [(unit if i == j else Frac(zero, one)) + step * f for j, f in enumerate(row)]
            for i, row in enumerate(fa)
        ]
    den = one
    for row in fa:
        for f in row:
            g = f.n.gcd(f.d)
            fd = f.d / g
            den = den * (fd / den.gcd(fd))
    a = []
    for row in fa:
        out_row = []
        for f in row:
            g = f.n.gcd(f.d)
            out_row.append((f.n / g) * (den / (f.d / g)))
        a.append(out_row)
    c = [poly(e) for e in spec["system"]["C"][0]]
    n = len(a)
    # O = [c; cA; ...; cA^(n-1)].
    rows = [c]
    for _ in range(n - 1):
        r = rows[-1]
        rows.append([sum((r[i] * a[i][j] for i in range(n)), zero) for j in range(n)])
    # Bareiss on [O | e_n] (a nonzero pivot from below by row swap).
    m = [row[:] + [one if i == n - 1 else zero] for i, row in enumerate(rows)]
    prev = one
    for k in range(n - 1):
        if m[k][k] == 0:
            p = next(i for i in range(k + 1, n) if m[i][k] != 0)
            m[k], m[p] = m[p], m[k]
        for i in range(k + 1, n):
            for j in range(k + 1, n + 1):
                m[i][j] = (m[k][k] * m[i][j] - m[i][k] * m[k][j]) / prev
            m[i][k] = zero
        prev = m[k][k]
    det = m[n - 1][n - 1]
    # y = det * x by fraction-free back substitution (exact divisions).
    y = [zero] * n
    for i in reversed(range(n)):
        s = det * m[i][n]
        for j in range(i + 1, n):
            s -= m[i][j] * y[j]
        y[i] = s / m[i][i]
    # w = phi(A) y, one factor (A - p I) at a time.
    if "symbols" in ps:
        poles = [ctx.gens()[names.index(z)] for z in ps["symbols"]]
    else:
        poles = [poly(v) for v in ps["values"]]
    w = y
    for p in poles:
        pd = p * den
        w = [sum((a[i][j] * w[j] for j in range(n)), zero) - pd * w[i] for i in range(n)]
    out = []
    for wi in w:
        num = -wi
        full = det * den
        g = num.gcd(full)
        out.append((num / g, full / g))
    return ctx, out


def symbolica_derive(spec, ps):
    names = list(spec["parameters"]) + list(ps.get("symbols", []))
    rp = lambda t: symbolica.RationalPolynomial.parse(t, names)
    system = spec["system"]
    entries = system["A"]
    if system.get("continuous"):
        # A_d = I + step·A, as in `flint_derive`.
        step = system["step"]
        entries = [
            [("1+" if i == j else "") + f"({step})*({e})" for j, e in enumerate(row)]
            for i, row in enumerate(entries)
        ]
    a = symbolica.Matrix.from_nested([[rp(e) for e in row] for row in entries])
    c = symbolica.Matrix.from_nested([[rp(e) for e in spec["system"]["C"][0]]])
    n = a.nrows()
    rows = [c]
    for _ in range(n - 1):
        rows.append(rows[-1] * a)
    o = symbolica.Matrix.from_nested([[r[0, j] for j in range(n)] for r in rows])
    e = symbolica.Matrix.from_nested([[rp("1" if i == n - 1 else "0")] for i in range(n)])
    w = o.solve(e)
    poles = ps.get("symbols") or ps["values"]
    for p in poles:
        w = a * w - w * rp(p)
    return [str(-w[i, 0]) for i in range(n)]


def child_cpu():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def polesynth_run(binary, path, name):
    """(wall, CPU) seconds of one whole `derive --json` process, and its output."""
    c, t = child_cpu(), time.perf_counter()
    out = subprocess.run(
        [binary, "derive", str(path), "--json", "--poles", name],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return time.perf_counter() - t, child_cpu() - c, json.loads(out)


def same(ctx, printed, num, den):
    f = Reader(ctx, printed).read()
    return f.n * den == num * f.d


def timed(fn, repeat):
    """Median wall and CPU seconds of `fn` in this process, and its result."""
    walls, cpus, result = [], [], None
    for _ in range(repeat):
        c, t = time.process_time(), time.perf_counter()
        result = fn()
        walls.append(time.perf_counter() - t)
        cpus.append(time.process_time() - c)
    return statistics.median(walls), statistics.median(cpus), result


def ms(t):
    return "—" if t is None else (f"{t * 1e3:.3g}" if t < 1 else f"{t * 1e3:.0f}")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", nargs="*", default=DEFAULT_CASES, help="SPEC:POLESET (bench/specs/SPEC.toml) or PATH.toml:POLESET")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--no-symbolica", action="store_true")
    ap.add_argument("--polesynth", default=str(POLESYNTH), help="the binary to time")
    args = ap.parse_args()
    print(
        "| case | polesynth `derive --json` CPU (wall) ms | FLINT CPU (wall) ms "
        "| Symbolica CPU (wall) ms | polesynth / FLINT (CPU) |"
    )
    print("|---|---:|---:|---:|---:|")
    for case in args.cases:
        spec_name, set_name = case.split(":")
        path = ROOT / spec_name if spec_name.endswith(".toml") else ROOT / "bench" / "specs" / f"{spec_name}.toml"
        spec_name = Path(spec_name).stem
        spec = load(path)
        ps = pole_set(spec, set_name)
        walls, cpus = [], []
        for _ in range(args.repeat):
            w, c, doc = polesynth_run(args.polesynth, path, set_name)
            walls.append(w)
            cpus.append(c)
        w_ps, c_ps = statistics.median(walls), statistics.median(cpus)
        printed = [row[0] for row in doc["gains"][set_name]["matrix"]]
        w_fl, c_fl, (ctx, ref) = timed(lambda: flint_derive(spec, ps), args.repeat)
        ok = all(same(ctx, s, n, d) for s, (n, d) in zip(printed, ref))
        sy_cell = "—"
        if symbolica is not None and not args.no_symbolica:
            w_sy, c_sy, sy = timed(lambda: symbolica_derive(spec, ps), args.repeat)
            ok = ok and all(same(ctx, s, n, d) for s, (n, d) in zip(sy, ref))
            sy_cell = f"{ms(c_sy)} ({ms(w_sy)})"
        if not ok:
            print(f"{case}: OUTPUTS DIFFER", file=sys.stderr)
            sys.exit(1)
        print(
            f"| {spec_name} {set_name} | {ms(c_ps)} ({ms(w_ps)}) | {ms(c_fl)} ({ms(w_fl)}) "
            f"| {sy_cell} | {c_ps / c_fl:.2g}× |",
            flush=True,
        )


if __name__ == "__main__":
    main()
