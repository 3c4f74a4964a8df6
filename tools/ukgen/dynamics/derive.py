"""Symbolic derivation of the models (sympy): Lagrangian → M, Q; constraints → A q'' = b.

Used only to generate the plain-numpy modules in host/uktool/planning/dynamics/generated/
(`python tools/gen.py ROOT` regenerates them); nothing here runs at plan time.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import sympy as sp


@dataclass(frozen=True)
class Constraint:
    """One constraint: position-level φ(q, u) (level 0) or velocity-level ψ(q, q', u) (level 1)."""

    name: str
    expr: sp.Expr
    level: int  # 0: position-level φ = 0, 1: velocity-level ψ = 0


@dataclass(frozen=True)
class ModelSpec:
    """A model as symbols: coordinates, parameters, inputs, kinetic energy, constraints."""

    name: str
    coords: tuple[sp.Symbol, ...]
    rates: tuple[sp.Symbol, ...]
    params: tuple[sp.Symbol, ...]
    inputs: tuple[sp.Symbol, ...]
    input_rates: dict  # input symbol -> its time derivative, as an expression
    kinetic: sp.Expr
    constraints: tuple[Constraint, ...]


# Total time derivative of expr along the motion; qdd are the acceleration symbols.
def time_derivative(spec: ModelSpec, expr: sp.Expr, qdd: tuple[sp.Symbol, ...]) -> sp.Expr:
    out = sp.Integer(0)
    for q, qd, a in zip(spec.coords, spec.rates, qdd, strict=True):
        out += sp.diff(expr, q) * qd + sp.diff(expr, qd) * a
    for u, du in spec.input_rates.items():
        out += sp.diff(expr, u) * du
    return out


# Mass matrix and force vector from the kinetic energy via Lagrange's equation.
def lagrange(spec: ModelSpec) -> tuple[sp.Matrix, sp.Matrix]:
    q, qd = sp.Matrix(spec.coords), sp.Matrix(spec.rates)
    dT = sp.Matrix([sp.diff(spec.kinetic, v) for v in qd])
    mass = dT.jacobian(qd)
    dTdq = sp.Matrix([sp.diff(spec.kinetic, v) for v in q])
    forces = dTdq - dT.jacobian(q) * qd  # Q = ∂T/∂q − (∂²T/∂q'∂q) q'
    return sp.simplify(mass), sp.simplify(forces)


# Rows of A and entries of b (with Baumgarte terms ζ, ω), plus the residuals φ and φ'.
def constraint_matrices(spec: ModelSpec):
    qdd = tuple(sp.Symbol(f"{q.name}_dd") for q in spec.coords)
    zeta, omega = sp.symbols("zeta omega")
    rows, rhs, pos, vel = [], [], [], []
    for c in spec.constraints:
        if c.level == 0:
            first = time_derivative(spec, c.expr, qdd)
            second = sp.expand(time_derivative(spec, first, qdd))
            baum = 2 * zeta * omega * first + omega**2 * c.expr
            pos.append(c.expr)
            vel.append(first)
        else:
            second = sp.expand(time_derivative(spec, c.expr, qdd))
            baum = omega * c.expr
            pos.append(sp.nan)
            vel.append(c.expr)
        row = [sp.diff(second, a) for a in qdd]
        rest = second.subs({a: 0 for a in qdd})
        rows.append(row)
        rhs.append(-rest - baum)
    return sp.Matrix(rows), sp.Matrix(rhs), pos, vel, (zeta, omega)


# Python source for one function computing the given expressions (math or numpy flavour).
def _function(name: str, args: str, unpack: list[str], exprs: list, vector: bool) -> list[str]:
    from sympy.printing.numpy import NumPyPrinter
    from sympy.printing.pycode import PythonCodePrinter

    printer = (
        NumPyPrinter({"fully_qualified_modules": True})
        if vector
        else PythonCodePrinter({"fully_qualified_modules": True})
    )
    subs, reduced = sp.cse([sp.sympify(e) for e in exprs], symbols=sp.numbered_symbols("x"))
    lines = [f"def {name}({args}):"]
    lines += [f"    {u}" for u in unpack]
    for sym, val in subs:
        lines.append(f"    {sym} = {printer.doprint(val)}")
    outs = []
    for e in reduced:
        if e is sp.nan:
            outs.append("_nan(_n)" if vector else "math.nan")
        elif vector:
            outs.append(f"_bc(_n, {printer.doprint(e)})")
        else:
            outs.append(printer.doprint(e))
    lines.append("    return (" + ", ".join(outs) + ("," if len(outs) == 1 else "") + ")")
    src = "\n".join(lines).replace("numpy.", "np.")
    return src.split("\n")


# The complete generated module text for one model.
def generate_source(spec: ModelSpec) -> str:
    mass, forces = lagrange(spec)
    n = len(spec.coords)
    if any(mass[i, j] != 0 for i in range(n) for j in range(n) if i != j):
        raise ValueError(f"{spec.name}: only diagonal mass matrices are generated")
    a_mat, b_vec, pos, vel, (zeta, omega) = constraint_matrices(spec)
    p = len(spec.constraints)
    qn = ", ".join(s.name for s in spec.coords) + ","
    qdn = ", ".join(s.name for s in spec.rates) + ","
    pn = ", ".join(s.name for s in spec.params) + ("," if spec.params else "")
    un = ", ".join(s.name for s in spec.inputs) + ("," if spec.inputs else "")
    unpack_s = [f"{qn} = q", f"{qdn} = qd", f"{pn} = p"] + ([f"{un} = u"] if spec.inputs else [])
    unpack_v = [f"{qn} = q.T", f"{qdn} = qd.T", f"{pn} = p", "_n = q.shape[0]"]
    unpack_v += [f"{un} = u.T"] if spec.inputs else []
    diag = [mass[i, i] for i in range(n)]
    kin = [spec.kinetic]
    flat_a = [a_mat[i, j] for i in range(p) for j in range(n)]
    body = [
        f'"""Generated by tools/ukgen/dynamics/derive.py from the `{spec.name}` model: '
        'do not edit."""',
        "# ruff: noqa",
        "",
        "import math",
        "",
        "import numpy as np",
        "",
        f"SPEC_HASH = {spec_hash(spec)!r}",
        f"COORDS = {tuple(s.name for s in spec.coords)!r}",
        f"PARAMS = {tuple(s.name for s in spec.params)!r}",
        f"INPUTS = {tuple(s.name for s in spec.inputs)!r}",
        f"CONSTRAINTS = {tuple(c.name for c in spec.constraints)!r}",
        f"LEVELS = {tuple(c.level for c in spec.constraints)!r}",
        f"N, P = {n}, {p}",
        "",
        "",
        "def _bc(n, v):",
        "    return np.broadcast_to(np.asarray(v, dtype=float), (n,))",
        "",
        "",
        "def _nan(n):",
        "    return np.full(n, np.nan)",
        "",
        "",
        "# Scalar flavour (math module) for the integrator's right-hand side.",
    ]
    args_s = "q, qd, u, p, zeta, omega"
    body += [*_function("mass_diag", "q, qd, u, p", unpack_s, diag, False), "", ""]
    body += [*_function("forces", "q, qd, u, p", unpack_s, list(forces), False), "", ""]
    body += _function("constraint_rows", args_s, unpack_s, flat_a + list(b_vec), False)
    body += ["", "", "# Vector flavour (numpy, one row per sample) for post-processing."]
    body += [*_function("mass_diag_v", "q, qd, u, p", unpack_v, diag, True), "", ""]
    body += [*_function("forces_v", "q, qd, u, p", unpack_v, list(forces), True), "", ""]
    body += _function("constraint_rows_v", args_s, unpack_v, flat_a + list(b_vec), True)
    body += ["", ""]
    body += [*_function("residuals_v", "q, qd, u, p", unpack_v, pos + vel, True), "", ""]
    body += _function("kinetic_energy_v", "q, qd, u, p", unpack_v, kin, True)
    return "\n".join(body).replace(str(zeta), "zeta").replace(str(omega), "omega") + "\n"


# A hash of the symbolic model, recorded in the generated module.
def spec_hash(spec: ModelSpec) -> str:
    text = repr(
        (
            spec.name,
            spec.coords,
            spec.params,
            spec.inputs,
            spec.kinetic,
            [(c.name, c.level, c.expr) for c in spec.constraints],
            sorted((str(k), str(v)) for k, v in spec.input_rates.items()),
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()[:16]


# Where the generated modules live in the source tree rooted at `root`.
def generated_dir(root: Path) -> Path:
    """host/uktool/planning/dynamics/generated/ under `root`."""
    return root / "host" / "uktool" / "planning" / "dynamics" / "generated"


# Every model's generated module: path under `root` -> source text.
def outputs(root: Path) -> dict[Path, str]:
    """One module per model of ukgen.dynamics.models."""
    from ukgen.dynamics.models import ALL_SPECS

    return {generated_dir(root) / f"{spec.name}.py": generate_source(spec) for spec in ALL_SPECS()}
