"""The symbolic models (sympy): coordinates, kinetic energy and constraints of each robot model.

Imported only by ukgen.dynamics.derive when the generated modules are (re)built (sympy is a
development dependency).
"""

from __future__ import annotations

import sympy as sp

from ukgen.dynamics.derive import Constraint, ModelSpec


# The seed paper's two-wheel polar model (Section 3), with its derivation errors corrected.
def paper_spec() -> ModelSpec:
    r1, r2 = sp.symbols("r1 r2", positive=True)
    th1, th2 = sp.symbols("th1 th2", real=True)
    r1d, th1d, r2d, th2d = sp.symbols("r1_d th1_d r2_d th2_d", real=True)
    m1, m2, i1, i2, big_r, ell = sp.symbols("m1 m2 I1 I2 R l", positive=True)
    kinetic = (
        m1 * (r1d**2 + r1**2 * th1d**2)
        + i1 * th1d**2
        + m2 * (r2d**2 + r2**2 * th2d**2)
        + i2 * th2d**2
    ) / 2
    # Eq. (3.8) and (3.9) taken as distances so that the residuals are in metres; the squares
    # (r2 cos θ2 − r1 cos θ1)² + (r2 sin θ2 − r1 sin θ1)² are expanded by the law of cosines.
    circle = r1 - big_r
    spacing = sp.sqrt(r1**2 + r2**2 - 2 * r1 * r2 * sp.cos(th1 - th2)) - ell
    return ModelSpec(
        name="paper",
        coords=(r1, th1, r2, th2),
        rates=(r1d, th1d, r2d, th2d),
        params=(m1, m2, i1, i2, big_r, ell),
        inputs=(),
        input_rates={},
        kinetic=kinetic,
        constraints=(Constraint("circle", circle, 0), Constraint("spacing", spacing, 0)),
    )


# Symbols shared by the differential-drive models: q = [x, y, φ, θR, θL] and parameters.
def _diff_drive_symbols():
    q = sp.symbols("x y phi thR thL", real=True)
    qd = sp.symbols("x_d y_d phi_d thR_d thL_d", real=True)
    params = sp.symbols("m I Iw r l", positive=True)
    return q, qd, params


# The three no-slip constraints of a rigid differential-drive robot (velocity level).
def _no_slip(q, qd, params) -> tuple[Constraint, ...]:
    _, _, phi, _, _ = q
    xd, yd, phid, thrd, thld = qd
    _, _, _, r, ell = params
    forward = xd * sp.cos(phi) + yd * sp.sin(phi)
    return (
        Constraint("lateral", -xd * sp.sin(phi) + yd * sp.cos(phi), 1),
        Constraint("roll_right", forward + ell / 2 * phid - r * thrd, 1),
        Constraint("roll_left", forward - ell / 2 * phid - r * thld, 1),
    )


# Kinetic energy of the body (mass at the axle midpoint) and of the two wheels about their axles.
def _diff_drive_kinetic(qd, params) -> sp.Expr:
    xd, yd, phid, thrd, thld = qd
    m, inertia, iw, _, _ = params
    return (m * (xd**2 + yd**2) + inertia * phid**2 + iw * (thrd**2 + thld**2)) / 2


# A differential-drive robot that coasts: only the no-slip constraints act.
def diff_drive_coast_spec() -> ModelSpec:
    q, qd, params = _diff_drive_symbols()
    return ModelSpec(
        name="diff_drive_coast",
        coords=q,
        rates=qd,
        params=params,
        inputs=(),
        input_rates={},
        kinetic=_diff_drive_kinetic(qd, params),
        constraints=_no_slip(q, qd, params),
    )


# A differential-drive robot following a parametric path p(s) with the speed law |p'(s)| s' = v(t).
def diff_drive_spec() -> ModelSpec:
    q, qd, params = _diff_drive_symbols()
    s, sd = sp.symbols("s s_d", real=True)
    ms = sp.Symbol("ms", positive=True)  # a nominal inertia for s; the motion is fully prescribed
    px = sp.symbols("px0:5", real=True)  # p_x(s) and its derivatives with respect to s
    py = sp.symbols("py0:5", real=True)
    v = sp.symbols("v0:3", real=True)  # v(t), v'(t), v''(t)
    rates = {px[k]: px[k + 1] * sd for k in range(4)} | {py[k]: py[k + 1] * sd for k in range(4)}
    rates |= {v[0]: v[1], v[1]: v[2]}
    x, y, phi = q[0], q[1], q[2]
    speed_of_s = sp.sqrt(px[1] ** 2 + py[1] ** 2)
    path = (
        Constraint("path_x", x - px[0], 0),
        Constraint("path_y", y - py[0], 0),
        Constraint("heading", (sp.cos(phi) * py[1] - sp.sin(phi) * px[1]) / speed_of_s, 0),
        Constraint("speed", speed_of_s * sd - v[0], 1),
    )
    return ModelSpec(
        name="diff_drive",
        coords=(*q, s),
        rates=(*qd, sd),
        params=(*params, ms),
        inputs=(*px, *py, *v),
        input_rates=rates,
        kinetic=_diff_drive_kinetic(qd, params) + ms * sd**2 / 2,
        constraints=_no_slip(q, qd, params) + path,
    )


# Every model that has a generated module.
def ALL_SPECS() -> list[ModelSpec]:
    return [paper_spec(), diff_drive_spec(), diff_drive_coast_spec()]
