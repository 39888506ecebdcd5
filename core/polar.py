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
    A = _checks.square(A, (2, 3, 4), "A")
    U, sigma, Vt = np.linalg.svd(A)
    # For det A < 0, U Vt is a reflection: flip the column of U belonging to the smallest
    # singular value, and that singular value with it, so R is proper and A = R S still holds.
    flip = np.linalg.det(U) * np.linalg.det(Vt) < 0
    U = U.copy()
    sigma = sigma.copy()
    U[flip, :, -1] *= -1.0
    sigma[flip, -1] *= -1.0
    R = U @ Vt
    S = (np.swapaxes(Vt, -1, -2) * sigma[..., None, :]) @ Vt
    S = 0.5 * (S + np.swapaxes(S, -1, -2))
    return R, S
