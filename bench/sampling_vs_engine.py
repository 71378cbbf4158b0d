#!/usr/bin/env python3
"""The sampling/reconstruction design (FiniteFlow / FireFly) measured
against polesynth's derivation: a prototype of its first stages and a
lower bound for the rest.

    cargo build --release
    bench/.venv/bin/python bench/sampling_vs_engine.py [--repeat 3] [SPEC[:POLESET] ...]

SPEC is a path or a name under bench/specs/. For each single-output
observer spec and pole set:

* engine: median CPU time of the whole process `polesynth derive SPEC
  --json --poles NAME` (as in bench/derive_vs_flint.py);
* black box: the gain `L = -phi(A) O^-1 e_n` at one point of the
  parameters (and symbolic poles) modulo p = 2^31 - 1 — the spec's entries
  evaluated mod p (FLINT `nmod_mpoly`), O solved and phi(A) applied over
  `nmod_mat`; median time of one probe over 50 random points;
* Thiele on a line: every entry, restricted to a random line
  `x = z + t*d`, reconstructed as a univariate rational function of t by
  Thiele's continued fraction mod p from probes of the black box (until
  one more probe agrees for every entry); each reconstruction is then
  checked exactly against polesynth's printed entry on the same line:
  `N(t)*den(t) = D(t)*num(t)` at more distinct points than the
  difference's degree, which proves the identity mod p. This stage gives
  the total degrees the multivariate stage needs;
* the multivariate stage's lower bound: an entry whose cancelled form has
  T_N + T_D terms has T_N + T_D - 1 unknown coefficients (one is fixed by
  the normalization), so any reconstruction needs at least that many
  probes for one prime — the entries share the probes, so the maximum over
  the entries. Times the measured probe time, a lower bound of the sampling
  design's time on this black box (one prime; rational reconstruction
  needs more whenever a coefficient passes sqrt(p/2)).

Two more columns: the break-even probe time (engine time over the lower
bound's probes: a black box must be faster than that per probe for the
design to win with one prime), and the probe count of FireFly's scheme for
one prime, which reconstructs along a line (the Thiele count) at each of
as many points as an entry has unknowns — an estimate of its order, not a
bound.

Not implemented: the multivariate (Zippel-style) interpolation of the
degree pieces, the multi-prime rational reconstruction and the final exact
verification of a reconstructed gain; the lower bound stands for them.
"""

import argparse
import random
import statistics
import sys
import time
import tomllib
from pathlib import Path

import flint

sys.path.insert(0, str(Path(__file__).resolve().parent))
from derive_vs_flint import DEFAULT_CASES, POLESYNTH, ROOT, Reader, polesynth_run  # noqa: E402

P = 2**31 - 1


def to_nmod(nctx, f):
    """An fmpq_mpoly mod P (its denominators invertible mod P)."""
    d = {}
    for exps, c in f.to_dict().items():
        d[exps] = int(c.p) % P * pow(int(c.q), -1, P) % P
    return nctx.from_dict(d)


class Entry:
    """A rational function given as num/den of fmpq_mpoly, evaluated mod P."""

    def __init__(self, nctx, frac):
        self.n, self.d = to_nmod(nctx, frac.n), to_nmod(nctx, frac.d)

    def __call__(self, pt):
        den = int(self.d(*pt))
        if den == 0:
            raise ZeroDivisionError
        return int(self.n(*pt)) * pow(den, -1, P) % P


def system(spec, ps, names):
    ctx = flint.fmpq_mpoly_ctx.get(tuple(names), "degrevlex")
    nctx = flint.nmod_mpoly_ctx.get(tuple(names), modulus=P)
    read = lambda t: Reader(ctx, t).read()
    a = [[read(e) for e in row] for row in spec["system"]["A"]]
    n = len(a)
    sysd = spec["system"]
    if sysd.get("continuous"):
        assert sysd.get("discretization") == "euler", "only Euler discretization"
        h = read(sysd["step"])
        one = read("1")
        a = [[(one if i == j else read("0")) + h * a[i][j] for j in range(n)] for i in range(n)]
    c = [read(e) for e in sysd["C"][0]]
    if "symbols" in ps:
        poles = [read(z) for z in ps["symbols"]]
    else:
        poles = [read(v) for v in ps["values"]]
    ent = lambda f: Entry(nctx, f)
    return ctx, nctx, [[ent(e) for e in row] for row in a], [ent(e) for e in c], [ent(p) for p in poles]


def black_box(a, c, poles):
    n = len(a)

    def probe(pt):
        am = flint.nmod_mat([[e(pt) for e in row] for row in a], P)
        row = flint.nmod_mat([[e(pt) for e in c]], P)
        rows = [row]
        for _ in range(n - 1):
            rows.append(rows[-1] * am)
        o = flint.nmod_mat([[int(r[0, j]) for j in range(n)] for r in rows], P)
        e = flint.nmod_mat([[1 if i == n - 1 else 0] for i in range(n)], P)
        w = o.solve(e)
        for p in poles:
            w = am * w - w * p(pt)
        return [(-int(w[i, 0])) % P for i in range(n)]

    return probe


def thiele(points, values):
    """Continued-fraction coefficients a_i with f(t) = a_0 + (t - t_0)/(a_1 + ...)."""
    coef = []
    for t, y in zip(points, values):
        r = y
        for tj, aj in zip(points, coef):
            diff = (r - aj) % P
            if diff == 0:
                return None  # an unlucky point: the caller draws new ones
            r = (t - tj) * pow(diff, -1, P) % P
        coef.append(r)
    return coef


def cf_eval(points, coef, t):
    v = coef[-1]
    for tj, aj in zip(reversed(points[: len(coef) - 1]), reversed(coef[:-1])):
        if v == 0:
            return None
        v = (aj + (t - tj) * pow(v, -1, P)) % P
    return v


def cf_to_rational(points, coef):
    """(N, D) as nmod_poly from the continued fraction."""
    tpoly = flint.nmod_poly([0, 1], P)
    num, den = flint.nmod_poly([coef[-1]], P), flint.nmod_poly([1], P)
    for tj, aj in zip(reversed(points[: len(coef) - 1]), reversed(coef[:-1])):
        num, den = num * aj + (tpoly - tj) * den, num
    g = num.gcd(den)
    return num // g, den // g


def line_reconstruction(probe, nvars, nout, rng, limit=400):
    """Thiele along a random line for every output; (N, D) per output, probes used."""
    z = [rng.randrange(1, P) for _ in range(nvars)]
    d = [rng.randrange(1, P) for _ in range(nvars)]
    pts, vals = [], [[] for _ in range(nout)]
    done = [None] * nout
    used = 0
    while any(x is None for x in done) and used < limit:
        t = rng.randrange(1, P)
        y = probe([(zi + t * di) % P for zi, di in zip(z, d)])
        used += 1
        for k in range(nout):
            if done[k] is not None:
                continue
            coef = thiele(pts, vals[k]) if pts else None
            if coef and cf_eval(pts, coef, t) == y[k]:
                done[k] = cf_to_rational(pts, coef)
        pts.append(t)
        for k in range(nout):
            vals[k].append(y[k])
    return z, d, done, used


def check_on_line(ctx, nctx, printed, z, d, rec, rng):
    """N*den = D*num on the line at more distinct points than the
    difference's degree: the identity mod P, exactly."""
    f = Reader(ctx, printed).read()
    e = Entry(nctx, f)
    bound = rec[0].degree() + rec[1].degree() + f.n.total_degree() + f.d.total_degree() + 1
    ts = set()
    while len(ts) <= bound:
        ts.add(rng.randrange(1, P))
    for t in ts:
        pt = [(zi + t * di) % P for zi, di in zip(z, d)]
        if int(rec[0](t)) * int(e.d(*pt)) % P != int(rec[1](t)) * int(e.n(*pt)) % P:
            return False
    return True


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("cases", nargs="*", default=DEFAULT_CASES)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--polesynth", default=str(POLESYNTH))
    args = ap.parse_args()
    print(
        "| case | engine CPU ms | probe µs | Thiele probes on a line (max N/D degree) "
        "| lower bound: probes per prime | lower bound ms | lower bound / engine "
        "| break-even µs per probe | FireFly-style probes per prime |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    rng = random.Random(2026)
    for case in args.cases:
        spec_name, set_name = case.split(":")
        path = Path(spec_name) if spec_name.endswith(".toml") else ROOT / "bench" / "specs" / f"{spec_name}.toml"
        spec = tomllib.loads(path.read_text())
        assert spec["synthesis"] == "observer" and len(spec["system"]["C"]) == 1
        ps = next(s for s in spec["poles"] if s["name"] == set_name)
        cpus = []
        for _ in range(args.repeat):
            _, c, doc = polesynth_run(args.polesynth, path, set_name)
            cpus.append(c)
        engine = statistics.median(cpus)
        gain = doc["gains"][set_name]
        names = list(spec["parameters"]) + list(ps.get("symbols", []))
        printed = [row[0] for row in gain["matrix"]]
        ctx, nctx, a, c, poles = system(spec, ps, names)
        probe = black_box(a, c, poles)
        times = []
        for _ in range(50):
            pt = [rng.randrange(1, P) for _ in names]
            t0 = time.perf_counter()
            probe(pt)
            times.append(time.perf_counter() - t0)
        t_probe = statistics.median(times)
        z, d, rec, used = line_reconstruction(probe, len(names), len(printed), rng)
        if any(r is None for r in rec):
            print(f"{case}: Thiele did not terminate", file=sys.stderr)
            sys.exit(1)
        if not all(check_on_line(ctx, nctx, s, z, d, r, rng) for s, r in zip(printed, rec)):
            print(f"{case}: RECONSTRUCTION DIFFERS FROM THE ENGINE", file=sys.stderr)
            sys.exit(1)
        degree = max(max(r[0].degree(), r[1].degree()) for r in rec)
        terms = 0
        for s in printed:
            f = Reader(ctx, s).read()
            g = f.n.gcd(f.d)
            terms = max(terms, len(f.n / g) + len(f.d / g) - 1)
        bound = terms * t_probe
        print(
            f"| {spec_name.split('/')[-1].removesuffix('.toml')} {set_name} | {engine * 1e3:.3g} "
            f"| {t_probe * 1e6:.3g} | {used} ({degree}) | {terms} | {bound * 1e3:.3g} "
            f"| {bound / engine:.2g}× | {engine / terms * 1e6:.3g} | {terms * used} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
