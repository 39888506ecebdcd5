"""SO(3): rotations of space and their rotation vectors.

Rotation vectors ``omega`` have shape (..., 3): the axis times the angle in radians.
``exp`` is Rodrigues' formula, written with sinc so it needs no small-angle branch; ``log``
reads the angle with atan2 and takes the axis from the symmetric part near pi, where the skew
part vanishes and carries no direction.
"""

import numpy as np

from . import _checks, kernels

TWO_PI = 2.0 * np.pi


def hat(omega):
    """Skew matrices ``K`` with ``K @ x == cross(omega, x)``: (..., 3) -> (..., 3, 3)."""
    w = _checks.batch(omega, (3,), "omega")
    z = np.zeros(w.shape[:-1])
    x, y, zc = w[..., 0], w[..., 1], w[..., 2]
    return np.stack(
        [np.stack([z, -zc, y], -1), np.stack([zc, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def vee(K):
    """Inverse of ``hat`` applied to the skew part of ``K``: (..., 3, 3) -> (..., 3)."""
    K = _checks.batch(K, (3, 3), "K")
    return 0.5 * np.stack(
        [K[..., 2, 1] - K[..., 1, 2], K[..., 0, 2] - K[..., 2, 0], K[..., 1, 0] - K[..., 0, 1]],
        -1,
    )


def exp(omega):
    """Rotation matrices of rotation vectors (Rodrigues): (..., 3) -> (..., 3, 3).

    ``R = cos(theta) I + sin(theta)/theta K + (1 - cos(theta))/theta^2 omega omega^T``, with
    both quotients exact to rounding as theta -> 0 (``kernels.rodrigues``).
    """
    w = _checks.batch(omega, (3,), "omega")
    if w.ndim == 2:  # a dozen temporaries a rotation: a block at a time
        return _checks.by_blocks(_exp, w, (3, 3))
    return _exp(w)


def _exp(w):
    R = kernels.rodrigues(w[..., 0], w[..., 1], w[..., 2])
    return np.moveaxis(R, (0, 1), (-2, -1))


def _check_rotation(R, name="R", tol=1e-6):
    R = _checks.batch(R, (3, 3), name)
    det = _checks.det(R)
    if np.any(det <= 0):
        idx = np.argwhere(np.atleast_1d(det <= 0))[0]
        raise ValueError(
            f"{name}: not a rotation (det <= 0 at {_checks.place(idx, len(idx), ())}); a "
            "reflection has no "
            "rotation vector: remove the mirror (negative scale) first"
        )
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(initial=0.0)
    if err > tol:
        raise ValueError(
            f"{name}: not orthonormal (|R^T R - I| = {err:.3g}); pass a pure rotation, "
            "e.g. the R of polar.decompose"
        )
    return R


def log(R, reference=None):
    """Rotation vectors of rotation matrices: (..., 3, 3) -> (..., 3).

    Without ``reference`` the principal vector, angle in [0, pi]. With ``reference``
    (..., 3), the branch ``omega + 2 pi k u`` nearest to it (see ``nearest_branch``).
    Raises ValueError for matrices that are not rotations (det <= 0 or not orthonormal).
    """
    return log_trusted(_check_rotation(R), reference)


def log_trusted(R, reference=None):
    """``log`` without the rotation check, for float64 arrays already known to be rotations
    (polar factors and their products inside the core): the check is a third of the cost."""
    if reference is None and R.ndim == 3:  # several (3, 3) temporaries a rotation
        return _checks.by_blocks(_log_trusted, R, (3,))
    return _log_trusted(R, reference)


def _log_trusted(R, reference=None):
    skew = vee(R)  # sin(theta) * u
    s = np.linalg.norm(skew, axis=-1)
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    theta = np.arctan2(s, c)

    # Generic branch: omega = theta / sin(theta) * skew, exact as theta -> 0.
    generic = (1.0 / _checks.sinc(theta))[..., None] * skew

    # Near pi: (R + R^T)/2 = cos I + (1 - cos) u u^T gives u up to sign; the sign comes from
    # the skew part, which is small but still reliable in sign.
    B = 0.5 * (R + np.swapaxes(R, -1, -2)) - c[..., None, None] * np.eye(3)
    use_pi = c < -0.5
    B = B / np.where(use_pi, 1.0 - c, 1.0)[..., None, None]
    col = np.argmax(np.diagonal(B, axis1=-2, axis2=-1), axis=-1)
    u = np.take_along_axis(B, col[..., None, None], axis=-1)[..., 0]
    u_norm = np.linalg.norm(u, axis=-1, keepdims=True)
    u = u / np.where(u_norm > 0, u_norm, 1.0)
    sign = np.where(np.sum(u * skew, axis=-1) < 0, -1.0, 1.0)
    near_pi = (sign * theta)[..., None] * u

    omega = np.where(use_pi[..., None], near_pi, generic)
    if reference is not None:
        omega = nearest_branch(omega, reference)
    return omega


def nearest_branch(omega, reference):
    """The rotation vector ``omega + 2 pi k u`` (same rotation) nearest to ``reference``.

    ``u`` is the axis of ``omega``; where ``omega`` is (near) zero its axis is undefined and
    the reference's direction is used, so a reference of 6.2 rad about z picks 2 pi about z.
    Both inputs (..., 3), broadcasting.
    """
    w = _checks.batch(omega, (3,), "omega")
    ref = _checks.batch(reference, (3,), "reference")
    w, ref = np.broadcast_arrays(w, ref)
    theta = np.linalg.norm(w, axis=-1)
    ref_norm = np.linalg.norm(ref, axis=-1)
    tiny = theta < 1e-12
    safe_theta = np.where(tiny, 1.0, theta)
    u_omega = w / safe_theta[..., None]
    u_ref = ref / np.where(ref_norm > 0, ref_norm, 1.0)[..., None]
    u = np.where(tiny[..., None], u_ref, u_omega)
    # Position of the reference along u, measured in the same units as theta.
    along = np.sum(u * ref, axis=-1)
    k = np.round((along - np.where(tiny, 0.0, theta)) / TWO_PI)
    return w + (TWO_PI * k)[..., None] * u
