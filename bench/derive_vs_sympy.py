#!/usr/bin/env python3
"""Side-by-side: `polesynth derive` against SymPy 1.14 on the same specs.

    python3 bench/derive_vs_sympy.py [SPEC ...] [--timeout SECONDS] [--repeat N]

polesynth is timed in-process by its `derive_timing` example (median over
repeated derivations, parsing excluded). SymPy is timed in-process too, with
the two routes of bench/sympy_peer.py (Ackermann's formula): `inv`
(Matrix.inv + cancel, what users write) and `dm` (DomainMatrix over the
fraction field of the symbols). Each SymPy case runs in a child process
with a timeout; the median of up to --repeat runs is reported. Output: a
Markdown table with both times and the ratios, and peak RSS of polesynth.
"""
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCALING = os.path.join(HERE, "specs")
DEFAULT_SPECS = [
    "specs/roll_yaw.toml",
    "tests/data/roll_yaw_a.toml",
    "specs/pitch.toml",
    "tests/data/chain3.toml",
] + ([os.path.join(SCALING, f) for f in sorted(os.listdir(SCALING)) if f.endswith(".toml")]
     if os.path.isdir(SCALING) else [])

SYMPY_CHILD = r"""
import json, sys, time, statistics
sys.path.insert(0, sys.argv[1])
import sympy_peer as peer
spec, A, IO, controller, table = peer.load(sys.argv[2])
method, poleset, repeat = sys.argv[3], sys.argv[4], int(sys.argv[5])
for ps in spec["poles"]:
    if ps["name"] != poleset:
        continue
    if min(IO.shape) != 1:
        sys.exit(3)  # Ackermann's formula needs one output (input)
    coeffs = peer.desired_polynomial(ps, table, A.shape[0])
    times = []
    t_total = time.perf_counter()
    while len(times) < repeat:
        t0 = time.perf_counter()
        if method == "inv":
            peer.inv_route(A, IO, controller, coeffs)
        else:
            peer.dm_route(A, IO, controller, coeffs, table)
        times.append(time.perf_counter() - t0)
        if time.perf_counter() - t_total > 20:
            break
    print(json.dumps({"median": statistics.median(times), "runs": len(times)}))
"""


def polesynth_times(spec):
    exe = os.path.join(ROOT, "target", "release", "examples", "derive_timing")
    out = subprocess.run(["/usr/bin/time", "-f", "%M", exe, spec, "--budget", "1"],
                         capture_output=True, text=True, check=False)
    if out.returncode != 0:
        return {}, None
    rss_kib = int(out.stderr.strip().splitlines()[-1])
    return {d["poleset"]: d for d in map(json.loads, out.stdout.splitlines())}, rss_kib


def sympy_time(spec, method, poleset, timeout, repeat):
    try:
        out = subprocess.run([sys.executable, "-c", SYMPY_CHILD, HERE, spec, method, poleset, str(repeat)],
                             capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return None
    if out.returncode != 0 or not out.stdout.strip():
        return "error"
    return json.loads(out.stdout.strip().splitlines()[-1])["median"]


def fmt_t(t):
    if t is None:
        return "timeout"
    if t == "error":
        return "n/a"
    return f"{t * 1e3:.3g} ms" if t < 1 else f"{t:.3g} s"


def ratio(a, b, timeout):
    if b is None:
        return f"> {timeout / a:.0f}×"
    if b == "error":
        return "—"
    return f"{b / a:.0f}×"


def main():
    args = sys.argv[1:]
    timeout = float(args[args.index("--timeout") + 1]) if "--timeout" in args else 60.0
    repeat = int(args[args.index("--repeat") + 1]) if "--repeat" in args else 5
    specs = [a for i, a in enumerate(args) if not a.startswith("--") and (i == 0 or args[i - 1] not in ("--timeout", "--repeat"))]
    specs = specs or DEFAULT_SPECS
    import sympy
    print(f"SymPy {sympy.__version__}, timeout {timeout:.0f} s per case; polesynth median over repeated runs\n")
    print("| spec | pole set | polesynth | SymPy inv | ratio | SymPy dm | ratio | polesynth peak RSS |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in specs:
        ours, rss = polesynth_times(spec)
        for name, d in ours.items():
            t = d["median"]
            inv = sympy_time(spec, "inv", name, timeout, repeat)
            dm = sympy_time(spec, "dm", name, timeout, repeat)
            print(f"| {os.path.basename(spec)} | {name} | {fmt_t(t)} | {fmt_t(inv)} | {ratio(t, inv, timeout)} "
                  f"| {fmt_t(dm)} | {ratio(t, dm, timeout)} | {rss / 1024:.1f} MiB |", flush=True)


if __name__ == "__main__":
    main()
