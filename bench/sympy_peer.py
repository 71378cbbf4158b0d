"""The SymPy peer of the derivation benchmarks: Ackermann's formula.

Reads a polesynth spec (single output or single input; the peer has no
multi-output method) and derives the gain that places eig(A + L C) (observer)
or eig(A + B K) (controller) at the pole set's poles, with full cancellation,
by two routes:

* ``inv`` — what a SymPy user writes: the observability (controllability)
  matrix inverted by ``Matrix.inv`` and every entry ``cancel``-ed;
* ``dm`` — SymPy's fastest exact linear algebra: ``DomainMatrix`` over the
  fraction field QQ(parameters, pole symbols).

With one output the gain of a spectrum is unique, so both routes compute the
same rational functions as polesynth.
"""
import tomllib

import sympy as sp
from sympy.polys.matrices import DomainMatrix


def _symbols(spec, pole_set):
    names = list(spec.get("parameters", [])) + list(pole_set.get("symbols", [])) + list(pole_set.get("arguments", []))
    return {n: sp.Symbol(n) for n in names}


def _expr(text, table):
    # The spec syntax: + - * / ^, integers, exact decimals, p/q.
    return sp.nsimplify(sp.sympify(text.replace("^", "**"), locals=table, rational=True), rational=True)


def load(path):
    """(spec dict, A, C or B, is_controller) with SymPy matrices (symbols of all pole sets)."""
    with open(path, "rb") as f:
        spec = tomllib.load(f)
    table = {}
    for ps in spec["poles"]:
        table.update(_symbols(spec, ps))
    system = spec["system"]
    a = sp.Matrix([[_expr(e, table) for e in row] for row in system["A"]])
    controller = spec.get("synthesis") == "controller"
    io = sp.Matrix([[_expr(e, table) for e in row] for row in system["B" if controller else "C"]])
    if system.get("continuous"):
        step = _expr(system["step"], table)
        a = sp.eye(a.shape[0]) + step * a
        if controller:
            io = step * io
    return spec, a, io, controller, table


def desired_polynomial(pole_set, table, n):
    """Coefficients c_0 … c_{n-1} of the monic characteristic polynomial."""
    z = sp.Symbol("_z")
    if "coefficients" in pole_set:
        return [_expr(c, table) for c in pole_set["coefficients"]]
    if "symbols" in pole_set:
        poles = [table[s] for s in pole_set["symbols"]]
    else:
        poles = []
        for v in pole_set["values"]:
            if isinstance(v, list):
                re, im = _expr(v[0], table), _expr(v[1], table)
                poles += [re + sp.I * im, re - sp.I * im]
            else:
                poles.append(_expr(v, table))
    p = sp.Poly(sp.expand(sp.prod([z - q for q in poles])), z)
    coeffs = list(reversed(p.all_coeffs()))  # c_0 first, c_n = 1
    return [sp.expand(c) for c in coeffs[:n]]


def _poly_of_matrix(a, coeffs):
    n = a.shape[0]
    acc = sp.eye(n)  # Horner: A^n + c_{n-1} A^{n-1} + … + c_0 I
    for c in reversed(coeffs):
        acc = acc * a + c * sp.eye(n)
    return acc


def _dual(a, io, controller):
    """(base, row): the observer problem whose gain is ours (transposed for a controller).

    Observer: eig(A + L C) with L = −p(A) O⁻¹ eₙ, O = [C; C A; …; C Aⁿ⁻¹].
    Controller: eig(A + B K) is the observer problem of (Aᵀ, Bᵀ), K = Lᵀ.
    """
    return (a.T, io.T) if controller else (a, io)


def inv_route(a, io, controller, coeffs):
    n = a.shape[0]
    base, row = _dual(a, io, controller)
    rows = [row]
    for _ in range(n - 1):
        rows.append(rows[-1] * base)
    obs = sp.Matrix.vstack(*rows)
    e_n = sp.zeros(n, 1)
    e_n[n - 1] = 1
    gain = (-_poly_of_matrix(base, coeffs) * obs.inv() * e_n).applyfunc(sp.cancel)
    return gain.T if controller else gain


def dm_route(a, io, controller, coeffs, table):
    n = a.shape[0]
    base, row = _dual(a, io, controller)
    gens = sorted(table.values(), key=lambda s: s.name)
    dom = sp.QQ.frac_field(*gens) if gens else sp.QQ

    def dm(matrix):
        return DomainMatrix.from_Matrix(matrix).convert_to(dom)

    b, r = dm(base), dm(row)
    rows = [r]
    for _ in range(n - 1):
        rows.append(rows[-1] * b)
    obs = rows[0].vstack(*rows[1:])
    ident = DomainMatrix.eye(n, dom)
    acc = ident
    for c in reversed(coeffs):
        acc = acc * b + dm(sp.diag(*([c] * n)))
    e_n = dm(sp.Matrix([0] * (n - 1) + [1]))
    gain = (-(acc * obs.inv() * e_n)).to_Matrix()
    return gain.T if controller else gain
