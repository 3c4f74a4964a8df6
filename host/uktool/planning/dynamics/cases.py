"""Model set-ups: parameters, initial state, time-varying inputs and wheel kinematics per model.

A `Case` couples a generated model module with one mission's numbers; the planner integrates it
and post-processes the samples with the vectorised functions it provides.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uktool.planning.dynamics.fundamental import GRAM_COND_LIMIT, constrained_acceleration_diag
from uktool.planning.dynamics.speed import SpeedLaw


@dataclass
class Case:
    """One model instance ready to integrate: y = [q, q'] and f(t, y) = [q', q'']."""

    model: str
    module: Any  # the generated module (COORDS, CONSTRAINTS, mass_diag, constraint_rows, ...)
    params: tuple[float, ...]
    y0: np.ndarray
    zeta: float
    omega: float
    rcond: float
    law: SpeedLaw | None = None
    path: Any = None
    lap_index: int | None = None  # coordinate whose advance by lap_span is one lap
    lap_span: float | None = None

    @property
    def n(self) -> int:
        """Number of generalized coordinates."""
        return self.module.N

    # Inputs u at one time and state (path derivatives at s, then v, v', v'').
    def inputs(self, t: float, q: list[float]) -> tuple[float, ...]:
        if self.path is None:
            return ()
        assert self.law is not None  # a case with a path (diff_drive) always has a speed law
        return (*self.path.derivs(q[5]), *self.law.at(t))

    # Inputs for many samples, shape (N, len(INPUTS)).
    def inputs_v(self, t: np.ndarray, q: np.ndarray) -> np.ndarray:
        if self.path is None:
            return np.zeros((len(t), 0))
        assert self.law is not None  # a case with a path (diff_drive) always has a speed law
        return np.hstack([self.path.derivs_v(q[:, 5]), self.law.at_v(t)])

    # A and b at one state.
    def constraints(
        self, t: float, q: list[float], qd: list[float]
    ) -> tuple[np.ndarray, np.ndarray, tuple[float, ...]]:
        u = self.inputs(t, q)
        flat = self.module.constraint_rows(q, qd, u, self.params, self.zeta, self.omega)
        n, p = self.module.N, self.module.P
        return np.array(flat[: n * p]).reshape(p, n), np.array(flat[n * p :]), u

    # The right-hand side the planner integrates: the diff_drive model's fused one where its
    # structure holds (diff_drive_rhs), else the general one below; the same function either way.
    def fast_rhs(self) -> Callable[[float, np.ndarray], np.ndarray]:
        if self.model == "diff_drive":
            fused = diff_drive_rhs(self)
            if fused is not None:
                return fused
        return self.rhs

    # Right-hand side of the first-order system.
    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.module.N
        vals = y.tolist()
        q, qd = vals[:n], vals[n:]
        a_mat, b_vec, u = self.constraints(t, q, qd)
        mass = np.array(self.module.mass_diag(q, qd, u, self.params))
        force = np.array(self.module.forces(q, qd, u, self.params), dtype=float)
        qdd = constrained_acceleration_diag(mass, force, a_mat, b_vec, self.rcond)
        return np.concatenate([y[n:], qdd])

    # M diagonal, Q, A and b for many samples (stacked arrays).
    def terms_v(
        self, t: np.ndarray, q: np.ndarray, qd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        mod, u = self.module, self.inputs_v(t, q)
        mass = np.stack(mod.mass_diag_v(q, qd, u, self.params), axis=-1)
        force = np.stack(mod.forces_v(q, qd, u, self.params), axis=-1)
        flat = np.stack(mod.constraint_rows_v(q, qd, u, self.params, self.zeta, self.omega), -1)
        a_mat = flat[:, : mod.N * mod.P].reshape(-1, mod.P, mod.N)
        return mass, force, a_mat, flat[:, mod.N * mod.P :], u


# The zero pattern of the diff_drive model's constraint matrix A (7 rows on x, y, φ, θR, θL, s)
# that diff_drive_rhs relies on: θR only in roll_right, θL only in roll_left, φ only there and in
# heading, and lateral, path_x, path_y and speed on x, y, s alone.
DIFF_DRIVE_NONZERO = (
    (0, 1),
    (0, 1, 2, 3),
    (0, 1, 2, 4),
    (0, 5),
    (1, 5),
    (2, 5),
    (5,),
)
# A heading pivot of diff_drive_rhs (the cosine of the heading against the path's tangent)
# smaller than this hands the state to the general solve.
PIVOT_SHARE = 1e-3


# The diff_drive model's right-hand side as one scalar function, or None when the generated
# module does not have the structure it needs (DIFF_DRIVE_NONZERO). A has full column rank (7
# rows, 6 coordinates), so the Udwadia–Kalaba acceleration is the least-squares solution of
# A q'' = b whatever M and Q are: roll_right and roll_left hold exactly through θR'' and θL''
# (theirs alone), heading through φ'' (its only other row), and x'', y'', s'' are the
# least-squares solution of lateral, path_x, path_y and speed (3×3 normal equations, solved by
# the adjugate). A state where a pivot vanishes, the heading is nearly across the path or those
# equations are ill-conditioned (1-norm condition above GRAM_COND_LIMIT, the limit of the general
# closed form; for an SPD 3×3 the 2-norm condition is at most trace³/det, the quick test) takes
# Case.rhs.
def diff_drive_rhs(case: Case) -> Callable[[float, np.ndarray], np.ndarray] | None:
    mod, path, law = case.module, case.path, case.law
    if law is None or not _has_diff_drive_structure(case):
        return None
    rows, params, zeta, omega = mod.constraint_rows, case.params, case.zeta, case.omega
    derivs, speed_at = path.derivs, law.at
    general = case.rhs
    array = np.array

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        v = y.tolist()
        q, qd = v[:6], v[6:]
        a = rows(q, qd, (*derivs(q[5]), *speed_at(t)), params, zeta, omega)
        a00, a01, a10, a11, a12, a13 = a[0], a[1], a[6], a[7], a[8], a[9]
        a20, a21, a22, a24 = a[12], a[13], a[14], a[16]
        a30, a35, a41, a45, a52, a55, a65 = a[18], a[23], a[25], a[29], a[32], a[35], a[41]
        b0, b1, b2, b3, b4, b5, b6 = a[42:49]
        if not (a13 and a24 and abs(a52) > PIVOT_SHARE):
            return general(t, y)
        # normal equations of rows lateral (a00, a01, 0), path_x (a30, 0, a35),
        # path_y (0, a41, a45) and speed (0, 0, a65) on (x'', y'', s'')
        n00 = a00 * a00 + a30 * a30
        n01 = a00 * a01
        n05 = a30 * a35
        n11 = a01 * a01 + a41 * a41
        n15 = a41 * a45
        n55 = a35 * a35 + a45 * a45 + a65 * a65
        g0 = a00 * b0 + a30 * b3
        g1 = a01 * b0 + a41 * b4
        g5 = a35 * b3 + a45 * b4 + a65 * b6
        c00 = n11 * n55 - n15 * n15
        c01 = n05 * n15 - n01 * n55
        c05 = n01 * n15 - n05 * n11
        c11 = n00 * n55 - n05 * n05
        c15 = n01 * n05 - n00 * n15
        c55 = n00 * n11 - n01 * n01
        det = n00 * c00 + n01 * c01 + n05 * c05
        trace = n00 + n11 + n55
        quick = trace * trace * trace <= GRAM_COND_LIMIT * det  # cond_2 <= trace³/det
        n = (n00, n01, n05, n11, n15, n55)
        if not quick and not _well_conditioned(n, (c00, c01, c05, c11, c15, c55), det):
            return general(t, y)
        xdd = (c00 * g0 + c01 * g1 + c05 * g5) / det
        ydd = (c01 * g0 + c11 * g1 + c15 * g5) / det
        sdd = (c05 * g0 + c15 * g1 + c55 * g5) / det
        phidd = (b5 - a55 * sdd) / a52
        thrdd = (b1 - a10 * xdd - a11 * ydd - a12 * phidd) / a13
        thldd = (b2 - a20 * xdd - a21 * ydd - a22 * phidd) / a24
        return array([*qd, xdd, ydd, phidd, thrdd, thldd, sdd])

    return rhs


# True when the symmetric 3×3 matrix N (upper triangle n) with adjugate c (upper triangle) and
# determinant det has a 1-norm condition number ||N|| ||N^-1|| within GRAM_COND_LIMIT.
def _well_conditioned(n: tuple[float, ...], c: tuple[float, ...], det: float) -> bool:
    def norm(m: tuple[float, ...]) -> float:
        m00, m01, m02, m11, m12, m22 = (abs(v) for v in m)
        return max(m00 + m01 + m02, m01 + m11 + m12, m02 + m12 + m22)

    return det != 0.0 and norm(n) * norm(c) <= GRAM_COND_LIMIT * abs(det)


# True when the generated diff_drive module's A has exactly DIFF_DRIVE_NONZERO's zero pattern
# (its structural zeros are the literal 0 at every state: checked at the case's start).
def _has_diff_drive_structure(case: Case) -> bool:
    mod = case.module
    if (mod.N, mod.P) != (6, 7) or case.path is None or case.law is None:
        return False
    y = case.y0.tolist()
    flat = mod.constraint_rows(
        y[:6], y[6:], case.inputs(0.0, y[:6]), case.params, case.zeta, case.omega
    )
    for i, nonzero in enumerate(DIFF_DRIVE_NONZERO):
        for j in range(6):
            value = flat[i * 6 + j]
            if (j in nonzero) != (not (isinstance(value, int) and value == 0)):
                return False
    return True


SPACING_FIX_SHARE = 0.05  # a calibrated track within 5 % of the one the state was written for


# The paper model: q = [r1, θ1, r2, θ2] about the circle's centre.
def paper_case(module: Any, mission: Any) -> Case:  # a generated module, a paper Mission
    rb, st, sv = mission.robot, mission.initial_state, mission.solver
    params = (*rb.masses_kg, *rb.inertias_kgm2, mission.path.radius_m, rb.track_width_m)
    q = spaced_initial_q(list(st.q), rb.track_width_m)
    return Case(
        "paper",
        module,
        params,
        np.array(q + list(st.qd)),
        sv.baumgarte_zeta,
        sv.baumgarte_omega_radps,
        sv.pinv_rcond,
        lap_index=1,
        lap_span=math.copysign(2 * math.pi, st.qd[1]),
    )


# The paper model's initial q with r2 moved onto the spacing constraint |p1 - p2| = l when it is
# off by at most SPACING_FIX_SHARE of l: a mission written for the nominal track stays valid for
# a calibrated one (the effective track of a robot file). Farther off, q is the mission's as given.
def spaced_initial_q(q: list[float], track_m: float) -> list[float]:
    r1, t1, r2, t2 = q
    dt = t1 - t2
    gap = math.sqrt(max(r1 * r1 + r2 * r2 - 2 * r1 * r2 * math.cos(dt), 0.0))
    inside = track_m * track_m - (r1 * math.sin(dt)) ** 2
    if abs(gap - track_m) > SPACING_FIX_SHARE * track_m or inside < 0:
        return q
    roots = (r1 * math.cos(dt) - math.sqrt(inside), r1 * math.cos(dt) + math.sqrt(inside))
    return [r1, t1, min(roots, key=lambda r: abs(r - r2)), t2]


# The diff_drive model on a path: starts on the path, heading along it, at the law's speed.
def diff_drive_case(module: Any, mission: Any, path: Any, law: SpeedLaw) -> Case:
    rb, sv = mission.robot, mission.solver
    params = (
        rb.mass_kg,
        rb.inertia_kgm2,
        rb.wheel_inertia_kgm2,
        rb.wheel_radius_m,
        rb.track_width_m,
        rb.mass_kg,
    )
    d = path.derivs(0.0)
    px, px1, px2, py, py1, py2 = d[0], d[1], d[2], d[5], d[6], d[7]
    v0 = law.at(0.0)[0]
    sd = v0 / math.hypot(px1, py1)
    phid = (px1 * py2 - py1 * px2) / (px1**2 + py1**2) * sd
    half = rb.track_width_m / 2
    y0 = np.array(
        [
            px,
            py,
            math.atan2(py1, px1),
            0.0,
            0.0,
            0.0,
            px1 * sd,
            py1 * sd,
            phid,
            (v0 + half * phid) / rb.wheel_radius_m,
            (v0 - half * phid) / rb.wheel_radius_m,
            sd,
        ]
    )
    return Case(
        "diff_drive",
        module,
        params,
        y0,
        sv.baumgarte_zeta,
        sv.baumgarte_omega_radps,
        sv.pinv_rcond,
        law=law,
        path=path,
        lap_index=5 if path.closed else None,
        lap_span=path.span if path.closed else None,
    )


Terms = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]  # Case.terms_v


# Accelerations q'' at every sample (batched fundamental equation); `terms` are Case.terms_v's
# at these samples when the caller has them already.
def accelerations(
    case: Case, t: np.ndarray, q: np.ndarray, qd: np.ndarray, terms: Terms | None = None
) -> np.ndarray:
    mass, force, a_mat, b_vec, _ = case.terms_v(t, q, qd) if terms is None else terms
    return constrained_acceleration_diag(mass, force, a_mat, b_vec, case.rcond)


@dataclass(frozen=True)
class WheelKinematics:
    """Per-wheel forward speed, acceleration, torque (or None) and contact path, left and right."""

    speed: dict[str, np.ndarray]
    accel: dict[str, np.ndarray]
    torque: Mapping[str, np.ndarray | None]
    paths: dict[str, np.ndarray]


# Wheel motion of the paper model; `wheel1` names the physical wheel that is wheel 1.
def paper_wheels(
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    centre: tuple[float, float],
    wheel1: str,
) -> WheelKinematics:
    pos, vel, acc = [], [], []
    for i in (0, 2):
        r, th, rd, thd, rdd, thdd = (
            q[:, i],
            q[:, i + 1],
            qd[:, i],
            qd[:, i + 1],
            qdd[:, i],
            qdd[:, i + 1],
        )
        er = np.stack([np.cos(th), np.sin(th)], -1)
        et = np.stack([-np.sin(th), np.cos(th)], -1)
        pos.append(np.asarray(centre) + r[:, None] * er)
        vel.append(rd[:, None] * er + (r * thd)[:, None] * et)
        acc.append((rdd - r * thd**2)[:, None] * er + (r * thdd + 2 * rd * thd)[:, None] * et)
    right, left = (0, 1) if wheel1 == "right" else (1, 0)
    axle = pos[left] - pos[right]
    dist = np.linalg.norm(axle, axis=1)[:, None]
    u = axle / dist
    du_raw = vel[left] - vel[right]
    du = (du_raw - u * np.sum(u * du_raw, axis=1, keepdims=True)) / dist
    fwd = np.stack([u[:, 1], -u[:, 0]], -1)
    dfwd = np.stack([du[:, 1], -du[:, 0]], -1)
    names = {right: "right", left: "left"}
    speed = {names[k]: np.sum(vel[k] * fwd, 1) for k in (0, 1)}
    accel = {names[k]: np.sum(acc[k] * fwd + vel[k] * dfwd, 1) for k in (0, 1)}
    return WheelKinematics(
        speed, accel, {"left": None, "right": None}, {names[k]: pos[k] for k in (0, 1)}
    )


# Wheel motion and drive torques of the diff_drive model (`terms` as for accelerations).
def diff_drive_wheels(
    case: Case,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    terms: Terms | None = None,
) -> WheelKinematics:
    r, ell = case.params[3], case.params[4]
    speed = {"right": r * qd[:, 3], "left": r * qd[:, 4]}
    accel = {"right": r * qdd[:, 3], "left": r * qdd[:, 4]}
    torque = drive_torques(case, t, q, qd, qdd, terms)
    side = np.stack([np.sin(q[:, 2]), -np.cos(q[:, 2])], -1) * (ell / 2)
    mid = q[:, :2]
    return WheelKinematics(speed, accel, torque, {"right": mid + side, "left": mid - side})


# Split M q'' − Q into ground reactions (no-slip rows of A) and the two wheel torques.
def drive_torques(
    case: Case,
    t: np.ndarray,
    q: np.ndarray,
    qd: np.ndarray,
    qdd: np.ndarray,
    terms: Terms | None = None,
) -> dict[str, np.ndarray]:
    mass, force, a_mat, _, _ = case.terms_v(t, q, qd) if terms is None else terms
    need = (mass * qdd - force)[:, :5]
    basis = np.zeros((len(t), 5, 5))
    basis[:, :, :3] = np.swapaxes(a_mat[:, :3, :5], 1, 2)  # lateral, roll_right, roll_left
    basis[:, 3, 3] = basis[:, 4, 4] = 1.0  # torques act on θR and θL
    sol = np.linalg.solve(basis, need[..., None])[..., 0]
    return {"right": sol[:, 3], "left": sol[:, 4]}
