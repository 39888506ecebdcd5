"""Polar decomposition ``A = R S``: a proper rotation times a symmetric matrix."""

import numpy as np

from . import _checks


def decompose(A):
    """Split linear maps into rotation and stretch.

    Parameters
    ----------
    A : (..., n, n) float array, n in 2..4

    Returns
    -------
    R : (..., n, n) proper rotations (det +1)
    S : (..., n, n) symmetric; positive definite when det A > 0. When det A < 0 no proper
        R gives a positive-definite S: the smallest singular direction is then negated in S.
    """
    R, sigma, V = decompose_spectral(A)
    S = (V * sigma[..., None, :]) @ np.swapaxes(V, -1, -2)
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    return R, S


def decompose_spectral(A):
    """``decompose`` with the stretch as its eigendecomposition ``S = V diag(sigma) V^T``.

    The SVD behind the polar decomposition already holds it, so callers that need
    ``log S`` or ``S^t`` need no second eigendecomposition.

    Returns ``R (..., n, n)``, ``sigma (..., n)`` (negative last entry when det A < 0) and
    ``V (..., n, n)`` orthonormal.
    """
    A = _checks.square(A, (2, 3, 4), "A")
    U, sigma, Vt = np.linalg.svd(A)
    # For det A < 0, U Vt is a reflection: flip the column of U belonging to the smallest
    # singular value, and that singular value with it, so R is proper and A = R S still holds.
    flip = _checks.det(U) * _checks.det(Vt) < 0
    U[flip, :, -1] *= -1.0  # the SVD's own arrays: no copies needed
    sigma[flip, -1] *= -1.0
    return U @ Vt, sigma, np.swapaxes(Vt, -1, -2)


def stretch(A):
    """The symmetric positive-definite factor ``sqrt(A^T A)`` of linear maps ``A = Q S``
    (``Q`` orthogonal, a mirror or not): what ``A`` does to lengths and angles.

    A (..., n, n), n in 2..4 -> (..., n, n). Singular ``A`` gives a singular factor.
    """
    _, sigma, V = decompose_spectral(A)
    S = (V * np.abs(sigma)[..., None, :]) @ np.swapaxes(V, -1, -2)
    return 0.5 * (S + np.swapaxes(S, -1, -2))
