#!/usr/bin/env python3
"""kappa(V) and ||gain||_2 of polesynth's gains against SciPy's
place_poles(method="YT") on the same multi-output problems.

kappa(V) is the 2-norm condition number of the closed loop's eigenvector
matrix with unit columns, computed here the same way for every gain: by
numpy.linalg.eig of A + L C (A + B K), whose eigenvectors have unit length.
For distinct poles it does not depend on who computed the gain.

Usage (from the repository root; NumPy and SciPy in the venv under bench/,
which .ci/run creates):
    python3 -m venv bench/.venv && bench/.venv/bin/pip install numpy scipy
    cargo build --release
    bench/.venv/bin/python bench/robust_vs_scipy.py [--markdown] [SPEC[:POLESET] ...]

Without SPEC arguments it reads every spec of tests/data/robust*.toml and
bench/specs/robust*.toml. For each multi-output pole set given by explicit
`values` it prints polesynth's kappa and gain norm (from `place --json`: the
pole set as it stands, and with robust = true) beside SciPy YT's.

    bench/.venv/bin/python bench/robust_vs_scipy.py --oracle < problems.json

reads problems {"problems": [{"a": [[...]], "b": [[...]], "poles": [[re, im], ...],
"gain": [[...]] (optional)}]} (controller form: the closed loop A + B K; the
entries as decimal strings or numbers) and writes, per problem, SciPy YT's
kappa and gain norm, and the kappa of the given gain measured the same way
(tests/tests/robust.rs uses it as the oracle).
"""

import ast
import glob
import json
import operator
import os
import subprocess
import sys
import tomllib
from fractions import Fraction

import numpy as np
from scipy.signal import place_poles

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BINARY = os.path.join(ROOT, "target", "release", "polesynth")

_OPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


def evaluate(text, values):
    """An arithmetic expression of the spec (+ - * / ^, parentheses,
    parameters) over the rationals."""

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant):
            return Fraction(str(node.value))
        if isinstance(node, ast.Name):
            return values[node.id]
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(f"unsupported expression {text!r}")

    return ev(ast.parse(text.replace("^", "**"), mode="eval"))


def kappa_of_closed_loop(acl):
    """kappa(V) of the eigenvectors numpy returns (unit columns)."""
    _, v = np.linalg.eig(acl)
    return float(np.linalg.cond(v, 2))


def scipy_yt(a, b, poles):
    """SciPy YT for the closed loop A + B K (SciPy places A - B K)."""
    res = place_poles(a, b, poles, method="YT", maxiter=100, rtol=1e-6)
    k = -res.gain_matrix
    return k, kappa_of_closed_loop(a + b @ k), float(np.linalg.norm(k, 2))


def spec_problems(path, only=None):
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    values = {k: evaluate(str(v), {}) for k, v in spec.get("values", {}).items()}
    system = spec["system"]
    a = np.array([[float(evaluate(e, values)) for e in row] for row in system["A"]])
    observer = spec["synthesis"] == "observer"
    io = np.array(
        [[float(evaluate(e, values)) for e in row] for row in system["C" if observer else "B"]]
    )
    m = io.shape[0] if observer else io.shape[1]
    out = []
    if m < 2:
        return out
    for ps in spec["poles"]:
        if "values" not in ps or (only and ps["name"] != only):
            continue
        poles = []
        for v in ps["values"]:
            if isinstance(v, list):
                re, im = float(evaluate(v[0], values)), abs(float(evaluate(v[1], values)))
                poles += [complex(re, im), complex(re, -im)]
            else:
                poles.append(float(evaluate(v, values)))
        out.append((spec["name"], ps["name"], observer, a, io, poles, bool(ps.get("robust"))))
    return out


def with_robust(text, poleset, robust):
    """The spec text with `robust = true` present (or absent) in the pole
    set `poleset`."""
    out, current = [], None
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            current = None
        if stripped.startswith("robust") and current == poleset:
            continue
        out.append(line)
        if current is None and stripped.replace(" ", "") == f'name="{poleset}"':
            current = poleset
            if robust:
                out.append("robust = true")
    return "\n".join(out) + "\n"


def polesynth_gain(path, poleset, robust):
    """The gain and conditioning of `place --json` for the pole set, with
    robust = true written into (or removed from) a copy of the spec."""
    tmp = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"robust_bench_{os.getpid()}.toml")
    with open(path) as f, open(tmp, "w") as g:
        g.write(with_robust(f.read(), poleset, robust))
    res = subprocess.run(
        [BINARY, "place", "--json", "--poles", poleset, tmp], capture_output=True, text=True
    )
    os.unlink(tmp)
    if res.returncode != 0:
        return None, res.stderr.strip()
    g = json.loads(res.stdout)["gains"][poleset]
    return np.array(g["matrix"]), g.get("conditioning")


def table(args, markdown):
    specs = []
    if args:
        for a in args:
            path, _, ps = a.partition(":")
            specs.append((path, ps or None))
    else:
        for pat in ("tests/data/robust*.toml", "bench/specs/robust*.toml"):
            specs += [(p, None) for p in sorted(glob.glob(os.path.join(ROOT, pat)))]
    rows = []
    for path, only in specs:
        for name, ps, observer, a, io, poles, _ in spec_problems(path, only):
            a0, b0 = (a.T, io.T) if observer else (a, io)
            _, k_yt, n_yt = scipy_yt(a0, b0, poles)
            before, _ = polesynth_gain(path, ps, robust=False)
            after, cond = polesynth_gain(path, ps, robust=True)

            def measure(g):
                if g is None:
                    return float("nan"), float("nan")
                x = g.T if observer else g
                return kappa_of_closed_loop(a0 + b0 @ x), float(np.linalg.norm(g, 2))

            kb, nb = measure(before)
            ka, na = measure(after)
            n, m = a.shape[0], b0.shape[1]
            kind = "observer" if observer else "controller"
            rows.append((f"{name}:{ps}", f"{kind} {n}x{m}", kb, ka, k_yt, nb, na, n_yt))
    if markdown:
        print("| pole set | system | κ(V) before | κ(V) robust | κ(V) SciPy YT | robust / YT "
              "| ‖L‖ before | ‖L‖ robust | ‖L‖ SciPy YT |")
        print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
        for r in rows:
            print(f"| {r[0]} | {r[1]} | {r[2]:.4g} | {r[3]:.4g} | {r[4]:.4g} | {r[3] / r[4]:.3f} "
                  f"| {r[5]:.4g} | {r[6]:.4g} | {r[7]:.4g} |")
    else:
        for r in rows:
            print(f"{r[0]:40} {r[1]:16} kappa before {r[2]:10.4g} robust {r[3]:10.4g} "
                  f"YT {r[4]:10.4g} ratio {r[3] / r[4]:6.3f}  |L| {r[5]:9.4g} {r[6]:9.4g} {r[7]:9.4g}")
    worst = max((r[3] / r[4] for r in rows), default=0.0)
    return 0 if worst <= 1.1 else 1


def oracle():
    doc = json.load(sys.stdin)
    out = []
    for p in doc["problems"]:
        a = np.array([[float(Fraction(str(x))) for x in row] for row in p["a"]])
        b = np.array([[float(Fraction(str(x))) for x in row] for row in p["b"]])
        poles = []
        for re, im in p["poles"]:
            poles.append(complex(float(re), float(im)) if float(im) != 0 else float(re))
        _, k_yt, n_yt = scipy_yt(a, b, np.array(poles))
        entry = {"scipy_kappa": k_yt, "scipy_gain_norm": n_yt}
        if "gain" in p:
            g = np.array([[float(Fraction(str(x))) for x in row] for row in p["gain"]])
            entry["kappa"] = kappa_of_closed_loop(a + b @ g)
            entry["gain_norm"] = float(np.linalg.norm(g, 2))
        out.append(entry)
    json.dump({"results": out}, sys.stdout)
    print()


if __name__ == "__main__":
    argv = sys.argv[1:]
    if argv and argv[0] == "--oracle":
        oracle()
    else:
        md = "--markdown" in argv
        sys.exit(table([a for a in argv if a != "--markdown"], md))
