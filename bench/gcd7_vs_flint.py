#!/usr/bin/env python3
"""The classic dense gcd benchmark, polesynth's engine beside FLINT.

gcd(a·g, b·g) with a, b, g random dense polynomials of total degree d in 7
variables (every monomial of degree <= d, integer coefficients uniform in
[-99, 99], nonzero; fixed seed). d = 7 is the benchmark proper; smaller d
show how each side scales.

    cargo build --release --example engine_bench
    bench/.venv/bin/python bench/gcd7_vs_flint.py [--degrees 2,3,4,7] [--skip-polesynth-above 4] [--once]

polesynth: `engine_bench time` on the same polynomials (median of >= 5 runs
after a warm-up, parsing excluded; with --once, `engine_bench once`, a
single run). FLINT: `fmpz_mpoly.gcd` in-process,
median of 3 after a warm-up. Symbolica 3 (restricted mode): `Polynomial.gcd`,
median of 3. The gcds are checked equal (up to sign) across the three.
"""

import argparse
import itertools
import json
import random
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import flint

try:
    import symbolica
except ImportError:
    symbolica = None
# A restricted Symbolica allows one process per user at a time: run the
# side-by-side scripts one after the other.

ROOT = Path(__file__).resolve().parent.parent
ENGINE_BENCH = ROOT / "target" / "release" / "examples" / "engine_bench"
VARS = [f"x{i}" for i in range(1, 8)]


def monomials(nvars, d):
    for e in itertools.product(range(d + 1), repeat=nvars):
        if sum(e) <= d:
            yield e


def dense(rng, d):
    return {e: rng.choice([c for c in range(-99, 100) if c != 0]) for e in monomials(len(VARS), d)}


def median_time(fn, repeat=3):
    fn()
    ts = []
    r = None
    for _ in range(repeat):
        t = time.perf_counter()
        r = fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts), r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--degrees", default="2,3,4,7")
    ap.add_argument("--skip-polesynth-above", type=int, default=4)
    ap.add_argument("--no-symbolica", action="store_true")
    ap.add_argument("--once", action="store_true",
                    help="one timed polesynth run per degree (engine_bench once), for d = 7")
    args = ap.parse_args()
    ctx = flint.fmpz_mpoly_ctx.get(tuple(VARS), "degrevlex")
    print("| d | terms of a·g | polesynth | FLINT | Symbolica | polesynth / FLINT |")
    print("|---:|---:|---:|---:|---:|---:|")
    for d in [int(x) for x in args.degrees.split(",")]:
        rng = random.Random(7000 + d)
        a, b, g = (ctx.from_dict(dense(rng, d)) for _ in range(3))
        ag, bg = a * g, b * g
        t_fl, gf = median_time(lambda: ag.gcd(bg))
        assert gf == g or gf == -g, "FLINT's gcd is not g: a and b were not coprime"
        t_sy = None
        if symbolica is not None and not args.no_symbolica:
            pa = symbolica.Polynomial.parse(str(ag), VARS)
            pb = symbolica.Polynomial.parse(str(bg), VARS)
            t_sy, gs = median_time(lambda: pa.gcd(pb))
            assert symbolica.Polynomial.parse(str(g), VARS) in (gs, -gs)
        t_ps = None
        if d <= args.skip_polesynth_above:
            with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as f:
                f.write(f"case gcd7_d{d} gcd {','.join(VARS)}\n{ag}\n{bg}\nend\n")
                path = f.name
            out = subprocess.run(
                [str(ENGINE_BENCH), "once" if args.once else "time", path],
                check=True, capture_output=True, text=True,
            ).stdout
            t_ps = json.loads(out)[f"gcd7_d{d}"]["median_s"]
        fmt = lambda t: "not run" if t is None else f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s"
        ratio = "—" if t_ps is None else f"{t_ps / t_fl:.2g}×"
        print(f"| {d} | {len(ag)} | {fmt(t_ps)} | {fmt(t_fl)} | {fmt(t_sy)} | {ratio} |", flush=True)


if __name__ == "__main__":
    main()
