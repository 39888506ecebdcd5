"""Quaternions, w-first ``(w, x, y, z)`` as in Blender, shape (..., 4).

A unit quaternion ``(cos(theta/2), sin(theta/2) u)`` is the rotation by theta about u; q and
-q are the same rotation, so every blend here chooses hemispheres explicitly.
"""

import numpy as np

from . import _checks, kernels


def _q(q, name="q"):
    return _checks.batch(q, (4,), name)


def multiply(p, q):
    """Hamilton products ``p q``: (..., 4) x (..., 4) -> (..., 4), broadcasting."""
    p, q = np.broadcast_arrays(_q(p, "p"), _q(q, "q"))
    return np.moveaxis(kernels.quaternion_product(np.moveaxis(p, -1, 0), np.moveaxis(q, -1, 0)),
                       0, -1)


def conjugate(q):
    """``(w, -x, -y, -z)``; the inverse of a unit quaternion."""
    q = _q(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q):
    """Unit quaternions; raises ValueError for a zero quaternion."""
    q = _q(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise ValueError("q: zero quaternion has no rotation")
    return q / n


def as_matrix(q):
    """Rotation matrices of quaternions (normalised first): (..., 4) -> (..., 3, 3)."""
    R = kernels.quaternion_matrix(np.moveaxis(normalize(q), -1, 0))
    return np.moveaxis(R, (0, 1), (-2, -1))


def from_matrix(R):
    """Unit quaternions (w >= 0) of rotation matrices: (..., 3, 3) -> (..., 4).

    Each rotation is read from the largest of the four candidate pivots (trace, or one
    diagonal entry), the well-conditioned choice (Shepperd's method).
    """
    R = _checks.batch(R, (3, 3), "R")
    if R.ndim == 3:  # the candidates take 16 numbers a rotation: a block at a time
        return _checks.by_blocks(_from_matrix, R, (4,))
    return _from_matrix(R)


def _from_matrix(R):
    r00, r11, r22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    tr = r00 + r11 + r22
    pivots = np.stack([tr, r00, r11, r22], -1)
    choice = np.argmax(pivots, axis=-1)
    d10, d01 = R[..., 1, 0], R[..., 0, 1]
    d20, d02 = R[..., 2, 0], R[..., 0, 2]
    d21, d12 = R[..., 2, 1], R[..., 1, 2]
    # Unnormalised candidates, each proportional to q; the pivot entry is largest.
    cands = np.stack(
        [
            np.stack([1 + tr, d21 - d12, d02 - d20, d10 - d01], -1),
            np.stack([d21 - d12, 1 + r00 - r11 - r22, d01 + d10, d02 + d20], -1),
            np.stack([d02 - d20, d01 + d10, 1 - r00 + r11 - r22, d12 + d21], -1),
            np.stack([d10 - d01, d02 + d20, d12 + d21, 1 - r00 - r11 + r22], -1),
        ],
        -2,
    )
    q = np.take_along_axis(cands, choice[..., None, None], axis=-2)[..., 0, :]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def exp(q):
    """Quaternion exponential ``e^w (cos|v|, sin|v| v/|v|)``: (..., 4) -> (..., 4)."""
    q = _q(q)
    v = q[..., 1:]
    a = np.linalg.norm(v, axis=-1)
    ew = np.exp(q[..., 0])
    return ew[..., None] * np.concatenate(
        [np.cos(a)[..., None], _checks.sinc(a)[..., None] * v], -1
    )


def log(q):
    """Quaternion logarithm ``(ln|q|, atan2(|v|, w) v/|v|)``: (..., 4) -> (..., 4).

    The vector part has length in [0, pi]; for q = -|q| (a whole turn) the axis is
    undefined and x is chosen.
    """
    q = _q(q)
    n = np.linalg.norm(q, axis=-1)
    if np.any(n == 0):
        raise ValueError("q: zero quaternion has no logarithm")
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = np.arctan2(s, q[..., 0])
    factor = np.where(s > 0, angle / np.where(s > 0, s, 1.0), 1.0 / n)
    vec = factor[..., None] * v
    whole_turn = (s == 0) & (q[..., 0] < 0)
    vec = np.where(whole_turn[..., None], np.array([np.pi, 0.0, 0.0]), vec)
    return np.concatenate([np.log(n)[..., None], vec], -1)


def apply(q, v):
    """Rotate vectors (..., 3) by quaternions (..., 4), broadcasting."""
    v = _checks.batch(v, (3,), "v")
    return np.einsum("...ij,...j->...i", as_matrix(q), v)


def slerp(q0, q1, t):
    """Spherical interpolation on the short path: ``q0 (q0^-1 q1)^t``.

    ``t`` is a scalar or an array broadcasting against the batch; t outside [0, 1]
    extrapolates along the same great circle.
    """
    q0, q1 = normalize(q0), normalize(q1)
    q1 = np.where((np.sum(q0 * q1, axis=-1) < 0)[..., None], -q1, q1)
    t = _checks.scalar_batch(t, "t")
    rel = log(multiply(conjugate(q0), q1))
    return multiply(q0, exp(t[..., None] * rel))
