"""The Udwadia–Kalaba fundamental equation, independent of any robot.

q'' = a + M^-1/2 (A M^-1/2)^+ (b − A a),  a = M^-1 Q.  The pseudo-inverse takes an explicit
relative tolerance: singular values below rcond·σ_max are treated as zero, so dependent but
consistent constraint rows are harmless and a nearly dependent row cannot blow up the result.
"""

from __future__ import annotations

import numpy as np

DEFAULT_RCOND = 1e-9
# The closed form (Gram matrix solve) is used while the Gram matrix's 1-norm condition number is
# at most this: the scaled constraint matrix then has σ_min/σ_max ≳ 3e-3, far above any rcond, so
# the pseudo-inverse keeps every singular value and equals the closed form to ~1e-12.
GRAM_COND_LIMIT = 1e5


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
    step, good = _gram_steps(scaled, gap)
    if not good.all():
        bad = ~good
        step[bad] = (pinv(scaled[bad], rcond) @ gap[bad][..., None])[..., 0]
    return a_free + m_is * step


# B^+ gap for a stack by the closed form, and which states it holds for (the rest need the SVD).
def _gram_steps(scaled: np.ndarray, gap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    wide = scaled.shape[-2] <= scaled.shape[-1]
    b_t = np.swapaxes(scaled, -1, -2)
    gram = scaled @ b_t if wide else b_t @ scaled
    with np.errstate(all="ignore"):
        det_ok = np.isfinite(gram).all(axis=(-1, -2)) & (np.abs(np.linalg.det(gram)) > 0)
        gram_inv = np.zeros_like(gram)
        gram_inv[det_ok] = np.linalg.inv(gram[det_ok])
        cond = np.abs(gram).sum(-2).max(-1) * np.abs(gram_inv).sum(-2).max(-1)
        good = det_ok & (cond <= GRAM_COND_LIMIT)
        if wide:
            step = (b_t @ (gram_inv @ gap[..., None]))[..., 0]
        else:
            step = (gram_inv @ (b_t @ gap[..., None]))[..., 0]
    return step, good


# One state, diagonal M: the closed form for a well-conditioned B = A M^-1/2 of full rank, else
# the SVD. Full row rank (p <= n): B^+ = B^T (B B^T)^-1; full column rank (p >= n, consistent
# dependent rows such as the diff_drive model's 7 rows on 6 coordinates): B^+ = (B^T B)^-1 B^T.
def _one_state_diag(mass_diag, force, a_mat, b_vec, rcond):
    m_is = mass_diag**-0.5
    a_free = force / mass_diag
    scaled = a_mat * m_is
    gap = b_vec - a_mat @ a_free
    wide = scaled.shape[0] <= scaled.shape[1]
    gram = scaled @ scaled.T if wide else scaled.T @ scaled
    try:
        gram_inv = np.linalg.inv(gram)
    except np.linalg.LinAlgError:
        return _one_state_svd(m_is, a_free, scaled, gap, rcond)
    if not np.abs(gram).sum(0).max() * np.abs(gram_inv).sum(0).max() <= GRAM_COND_LIMIT:
        return _one_state_svd(m_is, a_free, scaled, gap, rcond)
    step = (gram_inv @ gap) @ scaled if wide else gram_inv @ (gap @ scaled)
    return a_free + m_is * step


# One state, diagonal M, by SVD (the general form; rank-deficient or ill-conditioned rows).
def _one_state_svd(m_is, a_free, scaled, gap, rcond):
    u, s, vt = np.linalg.svd(scaled, full_matrices=False)
    s_inv = np.reciprocal(s, where=s > rcond * s[0], out=np.zeros_like(s))
    return a_free + m_is * ((gap @ u * s_inv) @ vt)
