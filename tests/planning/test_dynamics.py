"""The fundamental equation and the generated models: invariants at random states, Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uktool.planning.dynamics import fundamental, paths
from uktool.planning.dynamics.generated import diff_drive, diff_drive_coast, paper

RNG = np.random.default_rng(20261213)
ZETA, OMEGA = 1.0, 2.0
PAPER_P = (1.25, 1.25, 0.3125, 0.3125, 0.5, 0.2)
DIFF_P = (1.2, 0.008, 2e-5, 0.0325, 0.16, 1.2)
PATHS = {
    "circle": paths.Conic(0.5, 0.5, 0.1, -0.2, 0.0, 0.3, 1.0),
    "ellipse": paths.Conic(0.8, 0.5, 0.0, 0.0, 0.3, 0.0, -1.0),
    "figure_eight": paths.Gerono(0.8, 0.4, 0.0, 0.0, 0.2, 0.0, 1.0),
    "waypoints": paths.Spline.through(
        [(0, 0), (1, -0.2), (1.6, 0.4), (1.2, 1.2), (-0.3, 0.6)], True
    ),
    "line": paths.Line(0.0, 0.0, 0.4, 2.0),
}


# Stack one state as the (1, n) arrays the vector functions take.
def _rows(*arrays):
    return [np.atleast_2d(np.asarray(a, dtype=float)) for a in arrays]


# M, Q, A, b of a generated module at one state.
def _terms(mod, q, qd, u, p):
    qv, qdv, uv = _rows(q, qd, u)
    mass = np.stack(mod.mass_diag_v(qv, qdv, uv, p), -1)[0]
    force = np.stack(mod.forces_v(qv, qdv, uv, p), -1)[0]
    flat = np.stack(mod.constraint_rows_v(qv, qdv, uv, p, ZETA, OMEGA), -1)[0]
    a_mat = flat[: mod.N * mod.P].reshape(mod.P, mod.N)
    return mass, force, a_mat, flat[mod.N * mod.P :]


# A random paper-model state (anywhere: both constraints are holonomic and independent).
def _paper_state():
    q = np.array(
        [
            0.5 + 0.05 * RNG.standard_normal(),
            RNG.uniform(-3, 3),
            0.3 + 0.05 * RNG.standard_normal(),
            RNG.uniform(-3, 3),
        ]
    )
    return q, RNG.standard_normal(4) * 0.3, np.zeros(0), PAPER_P


# A random diff_drive state on its path with rates consistent with every constraint.
def _diff_state(path):
    s = RNG.uniform(0, path.span)
    v, dv = RNG.uniform(0.05, 0.3), RNG.uniform(-0.2, 0.2)
    d = path.derivs(s)
    px1, px2, py1, py2 = d[1], d[2], d[6], d[7]
    sd = v / math.hypot(px1, py1)
    phid = (px1 * py2 - py1 * px2) / (px1**2 + py1**2) * sd
    r, half = DIFF_P[3], DIFF_P[4] / 2
    q = np.array([d[0], d[5], math.atan2(py1, px1), *RNG.uniform(-5, 5, 2), s])
    qd = np.array([px1 * sd, py1 * sd, phid, (v + half * phid) / r, (v - half * phid) / r, sd])
    return q, qd, np.array([*d, v, dv, 0.0]), DIFF_P


# A random coasting diff_drive state satisfying the three no-slip constraints.
def _coast_state():
    q = RNG.uniform(-1, 1, 5)
    v, w = RNG.uniform(-0.3, 0.3), RNG.uniform(-1, 1)
    r, half = DIFF_P[3], DIFF_P[4] / 2
    qd = np.array(
        [v * math.cos(q[2]), v * math.sin(q[2]), w, (v + half * w) / r, (v - half * w) / r]
    )
    return q, qd, np.zeros(0), DIFF_P[:5]


STATES = {"paper": (paper, _paper_state), "coast": (diff_drive_coast, _coast_state)}
STATES |= {f"diff_drive-{k}": (diff_drive, lambda p=p: _diff_state(p)) for k, p in PATHS.items()}


@pytest.mark.parametrize("case", sorted(STATES))
def test_acceleration_satisfies_constraints_and_gauss(case):
    mod, draw = STATES[case]
    for _ in range(20):
        q, qd, u, p = draw()
        mass, force, a_mat, b_vec = _terms(mod, q, qd, u, p)
        qdd = fundamental.constrained_acceleration_diag(mass, force, a_mat, b_vec)
        scale = max(1.0, float(np.abs(b_vec).max()))
        assert np.abs(a_mat @ qdd - b_vec).max() <= 1e-12 * scale * 100
        # Gauss: among all q'' with A q'' = b the UK one minimises (q''−a)ᵀ M (q''−a).
        a_free = force / mass
        null = np.linalg.svd(a_mat)[2][np.linalg.matrix_rank(a_mat, tol=1e-9) :]
        cost = (qdd - a_free) @ (mass * (qdd - a_free))
        for _ in range(10):
            z = qdd + null.T @ RNG.standard_normal(len(null)) * 0.1
            assert np.abs(a_mat @ z - b_vec).max() <= 1e-10 * scale
            if len(null):
                assert (z - a_free) @ (mass * (z - a_free)) > cost
        # The constraint force M q'' − Q lies in range(Aᵀ).
        qc = mass * qdd - force
        coef = np.linalg.lstsq(a_mat.T, qc, rcond=None)[0]
        assert np.abs(a_mat.T @ coef - qc).max() <= 1e-10 * max(1.0, np.abs(qc).max())


def test_path_following_fully_prescribes_the_motion():
    for path in PATHS.values():
        q, qd, u, p = _diff_state(path)
        _, _, a_mat, _ = _terms(diff_drive, q, qd, u, p)
        assert np.linalg.matrix_rank(a_mat, tol=1e-9) == diff_drive.N


def test_general_mass_matrix_matches_gauss_and_diagonal_path():
    for _ in range(20):
        n, p = 5, 3
        root = RNG.standard_normal((n, n))
        mass = root @ root.T + n * np.eye(n)
        force, b_vec = RNG.standard_normal(n), RNG.standard_normal(p)
        a_mat = RNG.standard_normal((p, n))
        qdd = fundamental.constrained_acceleration(mass, force, a_mat, b_vec)
        assert np.abs(a_mat @ qdd - b_vec).max() < 1e-10
        a_free = np.linalg.solve(mass, force)
        null = np.linalg.svd(a_mat)[2][p:]
        cost = (qdd - a_free) @ mass @ (qdd - a_free)
        for _ in range(10):
            z = qdd + null.T @ RNG.standard_normal(n - p)
            assert (z - a_free) @ mass @ (z - a_free) > cost
        diag = np.diag(mass).copy()
        assert np.allclose(
            fundamental.constrained_acceleration(np.diag(diag), force, a_mat, b_vec),
            fundamental.constrained_acceleration_diag(diag, force, a_mat, b_vec),
            atol=1e-12,
        )


def test_pseudo_inverse_tolerance_handles_dependent_rows():
    # A repeated, consistent row is harmless; a nearly repeated inconsistent one is cut off.
    mass, force = np.ones(3), np.zeros(3)
    a_mat = np.array([[1.0, 0, 0], [1.0, 1e-13, 0]])
    qdd = fundamental.constrained_acceleration_diag(mass, force, a_mat, np.array([1.0, 1.0 + 1e-9]))
    assert np.abs(qdd).max() < 2.0
    naive = np.linalg.pinv(a_mat, rcond=1e-20) @ np.array([1.0, 1.0 + 1e-9])
    assert np.abs(naive).max() > 1e3  # what an untuned pseudo-inverse would do


@pytest.mark.parametrize("case", sorted(STATES))
def test_constraint_jacobian_equals_finite_differences(case):
    # For φ = 0 the row of A is ∂φ/∂q = ∂φ'/∂q'; for ψ = 0 it is ∂ψ/∂q'.
    mod, draw = STATES[case]
    q, qd, u, p = draw()
    _, _, a_mat, _ = _terms(mod, q, qd, u, p)
    h = 1e-6
    for j in range(mod.N):
        step = np.zeros(mod.N)
        step[j] = h
        plus = np.stack(mod.residuals_v(*_rows(q, qd + step, u), p), -1)[0, mod.P :]
        minus = np.stack(mod.residuals_v(*_rows(q, qd - step, u), p), -1)[0, mod.P :]
        assert np.allclose((plus - minus) / (2 * h), a_mat[:, j], atol=1e-7)


def test_position_residual_rate_equals_finite_difference_in_time():
    q, qd, u, p = _paper_state()
    h = 1e-6
    phi = [
        np.stack(paper.residuals_v(*_rows(q + k * h * qd, qd, u), p), -1)[0, :2] for k in (1, -1)
    ]
    rate = np.stack(paper.residuals_v(*_rows(q, qd, u), p), -1)[0, 2:]
    assert np.allclose((phi[0] - phi[1]) / (2 * h), rate, atol=1e-8)


def test_paper_rows_match_the_corrected_section_3():
    # Row 2 of A is the paper's (Δ21, Δ22, Δ23, Δ24)/d with Δ24 = −r1 r2 sin(θ1−θ2) (the paper
    # prints +); with no Baumgarte term, b2 = (α21 + d'²)/d with α21 as printed.
    for _ in range(20):
        q, qd, u, p = _paper_state()
        r1, t1, r2, t2 = q
        r1d, t1d, r2d, t2d = qd
        c, s = math.cos(t1 - t2), math.sin(t1 - t2)
        delta = np.array([r1 - r2 * c, r1 * r2 * s, r2 - r1 * c, -r1 * r2 * s])
        dist = math.sqrt(r1**2 + r2**2 - 2 * r1 * r2 * c)
        w = t1d - t2d
        alpha = (
            -(r1d**2)
            - r2d**2
            + 2 * r1d * r2d * c
            - 2 * r1d * r2 * w * s
            - 2 * r1 * r2d * w * s
            - r1 * r2 * w**2 * c
        )
        qv, qdv, uv = _rows(q, qd, u)
        flat = np.stack(paper.constraint_rows_v(qv, qdv, uv, p, 0.0, 0.0), -1)[0]
        a_mat, b_vec = flat[:8].reshape(2, 4), flat[8:]
        assert np.allclose(a_mat[1] * dist, delta, atol=1e-12)
        assert np.allclose(a_mat[0], [1, 0, 0, 0])
        ddist = delta @ qd / dist
        assert b_vec[1] == pytest.approx((alpha + ddist**2) / dist, abs=1e-12)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_path_derivatives_equal_finite_differences(name):
    path = PATHS[name]
    h = 1e-5
    for s in RNG.uniform(0.01, path.span - 0.01, 10):
        d0, dp, dm = (np.array(path.derivs(x)) for x in (s, s + h, s - h))
        for k in range(4):
            for off in (0, 5):
                fd = (dp[off + k] - dm[off + k]) / (2 * h)
                assert fd == pytest.approx(d0[off + k + 1], abs=2e-5 * max(1, abs(d0[off + k + 1])))
        assert np.allclose(path.derivs_v(np.array([s]))[0], d0, atol=1e-14)


def test_closed_spline_is_smooth_across_the_seam():
    path = PATHS["waypoints"]
    a, b = np.array(path.derivs(0.0)), np.array(path.derivs(path.span - 1e-12))
    for k in (0, 1, 2, 5, 6, 7):
        assert a[k] == pytest.approx(b[k], abs=1e-8)


def test_generated_modules_are_up_to_date():
    from ukgen.dynamics.derive import outputs
    from ukgen.run import stale
    from uktool.source_tree import SOURCE_ROOT

    assert stale(outputs(SOURCE_ROOT)) == [], "run: python tools/gen.py"


# The general form: a + M^-1/2 (A M^-1/2)^+ (b − A a) with the pseudo-inverse by SVD.
def _general_form(mass, force, a_mat, b_vec, rcond=fundamental.DEFAULT_RCOND):
    m_is, a_free = mass**-0.5, force / mass
    pinv = fundamental.pinv(a_mat * m_is[..., None, :], rcond)
    return a_free + m_is * (pinv @ (b_vec - (a_mat @ a_free[..., None])[..., 0])[..., None])[..., 0]


@pytest.mark.parametrize("case", sorted(STATES))
def test_closed_form_equals_the_general_form_on_random_states(case):
    # The planner's Gram-matrix closed form (one state and batched) against the SVD form.
    mod, draw = STATES[case]
    terms = [_terms(mod, *draw()) for _ in range(40)]
    stacked = [np.stack(parts) for parts in zip(*terms, strict=True)]
    general = _general_form(*stacked)
    scale = max(1.0, float(np.abs(general).max()))
    one = np.array([fundamental.constrained_acceleration_diag(*t) for t in terms])
    assert np.abs(one - general).max() <= 1e-12 * scale
    batched = fundamental.constrained_acceleration_diag(*stacked)
    assert np.abs(batched - general).max() <= 1e-12 * scale


def test_closed_form_leaves_ill_conditioned_rows_to_the_svd():
    # Rows dependent to 1e-6: cond(B Bᵀ) ~ 1e12, where the closed form would be off by ~7e-5;
    # the SVD's answer agrees with the general form's to the 1e-10 this conditioning allows.
    mass, force = np.array([1.0, 2.0, 3.0]), np.array([0.5, 0.0, -1.0])
    a_mat = np.array([[1.0, 0.3, 0], [1.0, 0.3 + 1e-6, 0]])
    b_vec = np.array([1.0, 1.0 + 1e-9])
    general = _general_form(mass, force, a_mat, b_vec)
    stacked = (mass[None], force[None], a_mat[None], b_vec[None])
    for got in (
        fundamental.constrained_acceleration_diag(mass, force, a_mat, b_vec),
        fundamental.constrained_acceleration_diag(*stacked)[0],
    ):
        assert np.abs(got - general).max() <= 1e-8
