#!/usr/bin/env python3
"""The compliant 3-RPR derivation done by a general-purpose CAS (SymPy), for comparison.

The same job as `flexdyn_codegen::generate` on models/compliant_3rpr.lag at r modes per link:
the kinetic and potential energy with assumed-mode fields, the integrals over the link turned
into a table of modal integrals (expand the integrand, split each term into its x-dependent and
t-dependent factors), Lagrange's equations for the modal amplitudes (SymPy's own
`LagrangesMethod`), and Rust source for the mass matrix and the forcing (right-hand side) with
common subexpressions shared (`cse` + `rust_code`).

Not part of the build or the tests. Usage: `python3 scripts/cas/sympy_3rpr.py 1 2 3` (needs
`pip install sympy`); it prints one line per r with the time of each phase.
"""

import sys
import time

import sympy as sp
from sympy.physics.mechanics import LagrangesMethod, dynamicsymbols


def linearise(integrand, x, table):
    """Replaces the integral over x of `integrand` by sum(coefficient(t) * I_k), one symbol
    I_k per distinct product of x-dependent factors (the modal-integral table)."""
    total = sp.Integer(0)
    for term in sp.Add.make_args(sp.expand(integrand)):
        inside, outside = [], []
        for f in sp.Mul.make_args(term):
            (inside if f.has(x) else outside).append(f)
        key = sp.Mul(*inside)
        if key not in table:
            table[key] = sp.Symbol(f"I{len(table)}")
        total += sp.Mul(*outside) * table[key]
    return total


def derive(r):
    t0 = time.perf_counter()
    x = sp.Symbol("x")
    rho0, rho1, rhoI, EI, KAG, Lf, mp, Ip, kx, kth1, kth2 = sp.symbols(
        "rho0 rho1 rhoI EI KAG Lf mp Ip kx kth1 kth2", positive=True
    )
    phi = [sp.Function(f"phi{j}")(x) for j in range(r)]
    psi = [sp.Function(f"psi{j}")(x) for j in range(r)]
    xp, yp, thp = dynamicsymbols("xp yp thp")
    table = {}
    T = sp.Rational(1, 2) * mp * (xp.diff() ** 2 + yp.diff() ** 2) + sp.Rational(1, 2) * Ip * thp.diff() ** 2
    V = sp.Integer(0)
    qs = []
    for i in range(3):
        u, beta = dynamicsymbols(f"u{i} beta{i}")
        d = dynamicsymbols(" ".join(f"delta{i}_{j}" for j in range(r)))
        d = list(d) if isinstance(d, (list, tuple)) else [d]
        qs += d
        W = sum(d[j] * phi[j] for j in range(r))
        g = sum(d[j] * psi[j] for j in range(r))
        # Hinge: the integrand does not depend on x, the integral over [0, Lf] is Lf times it.
        T += sp.Rational(1, 2) * Lf * rho0 * (u.diff() ** 2 + beta.diff() ** 2 * (Lf + u) ** 2)
        link_T = sp.Rational(1, 2) * rho1 * (
            (u.diff() - W * beta.diff()) ** 2 + (beta.diff() * (u + x + Lf) + W.diff(sp.Symbol("t"))) ** 2
        ) + sp.Rational(1, 2) * rhoI * g.diff(sp.Symbol("t")) ** 2
        T += linearise(link_T, x, table)
        link_V = sp.Rational(1, 2) * (EI * g.diff(x) ** 2 + KAG * (W.diff(x) - g) ** 2)
        V += linearise(link_V, x, table) + sp.Rational(1, 2) * (kx * u**2 + kth1 * beta**2 + kth2 * thp**2)
    t1 = time.perf_counter()
    lm = LagrangesMethod(T - V, qs)
    lm.form_lagranges_equations()
    M = lm.mass_matrix
    F = lm.forcing
    t2 = time.perf_counter()
    exprs = list(M) + list(F)
    # Coordinates, prescribed motions and their derivatives become plain symbols for printing.
    ders = set().union(*(e.atoms(sp.Derivative) for e in exprs))
    funcs = set().union(*(e.atoms(sp.core.function.AppliedUndef) for e in exprs))
    names = {}
    for dv in sorted(ders, key=lambda z: -z.derivative_count):
        names[dv] = sp.Symbol(f"{dv.expr.func.__name__}_d{dv.derivative_count}")
    for fn in sorted(funcs, key=str):
        names[fn] = sp.Symbol(fn.func.__name__)
    exprs = [e.subs(names) for e in exprs]
    subs, reduced = sp.cse(exprs)
    code = "\n".join(f"let {s} = {sp.rust_code(e)};" for s, e in subs)
    code += "\n" + "\n".join(sp.rust_code(e) for e in reduced)
    t3 = time.perf_counter()
    return len(table), len(code), (t1 - t0, t2 - t1, t3 - t2, t3 - t0)


def main():
    rs = [int(a) for a in sys.argv[1:]] or [1, 2, 3]
    print(f"SymPy {sp.__version__}")
    print("| r | modal integrals | energy + integrals (s) | Lagrange (s) | cse + Rust (s) | total (s) | code (bytes) |")
    print("| --: | --: | --: | --: | --: | --: | --: |")
    for r in rs:
        n, size, (a, b, c, tot) = derive(r)
        print(f"| {r} | {n} | {a:.3f} | {b:.3f} | {c:.3f} | {tot:.3f} | {size} |", flush=True)


if __name__ == "__main__":
    main()
