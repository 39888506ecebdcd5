"""Symmetric matrices: exp, log and powers of symmetric positive-definite (SPD) matrices.

``log`` and ``power`` go through the eigendecomposition ``S = Q diag(lambda) Q^T`` (numpy's ``eigh``),
which for symmetric input is stable and gives orthonormal ``Q``.
"""

import numpy as np

from . import _checks, kernels


def _symmetric(M, name):
    M = _checks.square(M, (1, 2, 3, 4), name)
    asym = np.abs(M - np.swapaxes(M, -1, -2)).max(initial=0.0)
    scale = max(1.0, np.abs(M).max(initial=0.0))
    if asym > 1e-8 * scale:
        raise ValueError(f"{name}: not symmetric (|M - M^T| = {asym:.3g})")
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def _apply(Q, values):
    return (Q * values[..., None, :]) @ np.swapaxes(Q, -1, -2)


def exp(Y):
    """Exponential of symmetric matrices: (..., n, n) -> SPD (..., n, n).

    3 x 3 matrices take the closed form of ``kernels.sym_exp`` (no eigendecomposition);
    other sizes the eigendecomposition.
    """
    Y = _symmetric(Y, "Y")
    if Y.shape[-1] == 3:
        entries = np.stack([Y[..., i, j] for i, j in kernels.SYM_PAIRS])
        return np.moveaxis(kernels.sym_full(kernels.sym_exp(entries)), (0, 1), (-2, -1))
    lam, Q = np.linalg.eigh(Y)
    return _apply(Q, np.exp(lam))


def _spd_eig(S):
    lam, Q = np.linalg.eigh(_symmetric(S, "S"))
    if np.any(lam <= 0):
        raise ValueError(
            "S: not positive definite (an eigenvalue is <= 0), so it has no real logarithm; "
            "a zero or mirrored scale axis cannot be interpolated"
        )
    return lam, Q


def log(S):
    """Logarithm of SPD matrices: (..., n, n) -> symmetric (..., n, n)."""
    lam, Q = _spd_eig(S)
    return _apply(Q, np.log(lam))


def power(S, t):
    """``S**t = exp(t log S)`` of SPD matrices; ``t`` scalar or broadcasting to the batch."""
    lam, Q = _spd_eig(S)
    t = _checks.scalar_batch(t, "t")
    return _apply(Q, np.exp(t[..., None] * np.log(lam)))
