"""The parametrization map of affine transformations (Kaji and Ochiai 2016), n = 2 and 3.

An affine map ``x -> A x + b`` with det A > 0 is sent to ``psi(A, b) = (X, Y, b)`` with
``Y = 1/2 log(A^T A)`` symmetric and ``X = log(A e^-Y)`` skew, and back by
``phi(X, Y, b) = (e^X e^Y, b)``. Since (X, Y, b) live in a vector space, weighted sums of them
are safe: that is how maps are blended and interpolated here (the "field of blending").
"""

import numpy as np

from . import _checks, polar, so2, so3, sym


def _linear(A, name="A"):
    return _checks.square(A, (2, 3), name)


def _rotation_log(R):
    """Skew log of 2x2 or 3x3 rotations."""
    n = R.shape[-1]
    if n == 2:
        theta = so2.log(R)
        z = np.zeros_like(theta)
        return np.stack([np.stack([z, -theta], -1), np.stack([theta, z], -1)], -2)
    return so3.hat(so3.log(R))


def _rotation_exp(X):
    n = X.shape[-1]
    if n == 2:
        return so2.exp(0.5 * (X[..., 1, 0] - X[..., 0, 1]))
    return so3.exp(so3.vee(X))


def _check_skew(X, name="X"):
    asym = np.abs(X + np.swapaxes(X, -1, -2)).max(initial=0.0)
    if asym > 1e-8 * max(1.0, np.abs(X).max(initial=0.0)):
        raise ValueError(f"{name}: not skew-symmetric (|X + X^T| = {asym:.3g})")


def psi(A, b):
    """Parameters ``(X, Y, b)`` of affine maps.

    Parameters
    ----------
    A : (..., n, n) float array with det A > 0, n = 2 or 3
    b : (..., n) float array

    Returns
    -------
    X : (..., n, n) skew, the log of the rotation; angle in [0, pi]
    Y : (..., n, n) symmetric, the log of the stretch
    b : (..., n) the translation, unchanged
    """
    A = _linear(A)
    n = A.shape[-1]
    b = _checks.batch(b, (n,), "b")
    det = _checks.det(A)
    if np.any(det <= 0):
        bad = int(np.count_nonzero(det <= 0))
        raise ValueError(
            f"A: {bad} map(s) with det <= 0 (flattened or mirrored) have no real logarithm; "
            "remove the reflection or the degenerate element first"
        )
    R, S = polar.decompose(A)
    X, Y = _rotation_log(R), sym.log(S)
    batch = np.broadcast_shapes(X.shape[:-2], b.shape[:-1])
    return (np.broadcast_to(X, batch + (n, n)).copy(), np.broadcast_to(Y, batch + (n, n)).copy(),
            np.broadcast_to(b, batch + (n,)).copy())


def phi(X, Y, b):
    """Affine maps ``(e^X e^Y, b)`` of parameters; the inverse of ``psi``."""
    X = _linear(X, "X")
    n = X.shape[-1]
    Y = _checks.batch(Y, (n, n), "Y")
    b = _checks.batch(b, (n,), "b")
    _check_skew(X)
    return _rotation_exp(X) @ sym.exp(Y), b


def blend(A, b, weights):
    """Weighted blend of N affine maps in parameter space.

    Parameters
    ----------
    A : (..., k, n, n) maps with det > 0
    b : (..., k, n) translations
    weights : (..., k) weights (not normalised here: they usually sum to 1)

    Returns
    -------
    (A, b) : (..., n, n), (..., n) = phi(sum w X, sum w Y, sum w b)
    """
    X, Y, b = psi(A, b)
    w = _checks.batch(weights, (X.shape[-3],), "weights")
    Xb = np.sum(w[..., None, None] * X, axis=-3)
    Yb = np.sum(w[..., None, None] * Y, axis=-3)
    bb = np.sum(w[..., None] * b, axis=-2)
    return phi(Xb, Yb, bb)


def interpolate(A, b, t):
    """Maps ``phi(t X, t Y, t b)`` on the log-exp path from the identity (t = 0) to (A, b)."""
    X, Y, b = psi(A, b)
    t = _checks.scalar_batch(t, "t")
    return phi(t[..., None, None] * X, t[..., None, None] * Y, t[..., None] * b)


def split_stretch(Y):
    """Split a stretch log into isotropic scale and traceless stretch.

    ``Y = scale * I + stretch``; ``scale`` (...) is ``tr Y / n`` (log of the uniform scale
    factor), ``stretch`` (..., n, n) has zero trace.
    """
    Y = _linear(Y, "Y")
    n = Y.shape[-1]
    scale = np.trace(Y, axis1=-2, axis2=-1) / n
    return scale, Y - scale[..., None, None] * np.eye(n)


def to_matrix(A, b):
    """Homogeneous (..., n+1, n+1) matrices of ``(A, b)``."""
    A = _linear(A)
    n = A.shape[-1]
    b = _checks.batch(b, (n,), "b")
    A, b = np.broadcast_arrays(A, b[..., None])
    M = np.zeros(A.shape[:-2] + (n + 1, n + 1))
    M[..., :n, :n] = A
    M[..., :n, n] = b[..., 0]
    M[..., n, n] = 1.0
    return M


def from_matrix(M):
    """``(A, b)`` of homogeneous (..., n+1, n+1) matrices, n = 2 or 3."""
    M = _checks.square(M, (3, 4), "M")
    n = M.shape[-1] - 1
    bottom = np.zeros(n + 1)
    bottom[n] = 1.0
    if np.abs(M[..., n, :] - bottom).max(initial=0.0) > 1e-12:
        raise ValueError("M: bottom row must be [0, ..., 0, 1] for an affine matrix")
    return M[..., :n, :n].copy(), M[..., :n, n].copy()
