"""The Udwadia–Kalaba fundamental equation, independent of any robot.

q'' = a + M^-1/2 (A M^-1/2)^+ (b − A a),  a = M^-1 Q.  The pseudo-inverse takes an explicit
relative tolerance: singular values below rcond·σ_max are treated as zero, so dependent but
consistent constraint rows are harmless and a nearly dependent row cannot blow up the result.
"""

from __future__ import annotations

import numpy as np

DEFAULT_RCOND = 1e-9


# Moore–Penrose inverse by SVD with an explicit relative cutoff (works on stacks of matrices).
def pinv(matrix: np.ndarray, rcond: float = DEFAULT_RCOND) -> np.ndarray:
    u, s, vt = np.linalg.svd(matrix, full_matrices=False)
    cutoff = rcond * s.max(axis=-1, keepdims=True)
    s_inv = np.where(s > cutoff, 1.0 / np.where(s > cutoff, s, 1.0), 0.0)
    return np.swapaxes(vt, -1, -2) @ (s_inv[..., :, None] * np.swapaxes(u, -1, -2))


# Inverse square root of a symmetric positive-definite mass matrix (stacks allowed).
def inv_sqrt_spd(mass: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(mass)
    return (v * (1.0 / np.sqrt(w))[..., None, :]) @ np.swapaxes(v, -1, -2)


# Constrained acceleration for a general mass matrix M (n×n), force Q, constraints A q'' = b.
def constrained_acceleration(mass, force, a_mat, b_vec, rcond: float = DEFAULT_RCOND):
    m_is = inv_sqrt_spd(np.asarray(mass, dtype=float))
    force = np.asarray(force, dtype=float)
    a_free = np.linalg.solve(mass, force[..., None])[..., 0]
    gap = b_vec - (a_mat @ a_free[..., None])[..., 0]
    correction = m_is @ (pinv(a_mat @ m_is, rcond) @ gap[..., None])
    return a_free + correction[..., 0]


# The same for a diagonal mass matrix given by its diagonal (the fast path of the planner).
def constrained_acceleration_diag(mass_diag, force, a_mat, b_vec, rcond: float = DEFAULT_RCOND):
    if a_mat.ndim == 2:
        return _one_state_diag(mass_diag, force, a_mat, b_vec, rcond)
    m_is = 1.0 / np.sqrt(mass_diag)
    a_free = force / mass_diag
    gap = b_vec - (a_mat @ a_free[..., None])[..., 0]
    scaled = a_mat * m_is[..., None, :]
    return a_free + m_is * (pinv(scaled, rcond) @ gap[..., None])[..., 0]


# One state, diagonal M: the same formula with the pseudo-inverse applied without forming it.
def _one_state_diag(mass_diag, force, a_mat, b_vec, rcond):
    m_is = mass_diag**-0.5
    a_free = force / mass_diag
    u, s, vt = np.linalg.svd(a_mat * m_is, full_matrices=False)
    s_inv = np.reciprocal(s, where=s > rcond * s[0], out=np.zeros_like(s))
    return a_free + m_is * (((b_vec - a_mat @ a_free) @ u * s_inv) @ vt)
