"""SE(3): rigid motions as 4x4 matrices and their twists (screw motions).

A twist ``xi`` has shape (..., 6): the rotation vector ``omega`` first, then ``v``. Its
exponential is the rigid motion ``[[exp(omega), V v], [0, 1]]`` with
``V = I + (1 - cos)/theta^2 K + (theta - sin)/theta^3 K^2``: moving along ``t -> exp(t xi)``
is a screw motion, a constant turn about one axis with a constant slide along it.
"""

import numpy as np

from . import _checks, so3

_SERIES_BELOW = 0.1  # below this angle the series of the V coefficients are exact to 1e-16


def _v_coefficients(theta):
    """(1 - cos)/theta^2 and (theta - sin)/theta^3, accurate for all theta."""
    th2 = theta * theta
    b = 0.5 * _checks.sinc(0.5 * theta) ** 2
    small = theta < _SERIES_BELOW
    safe = np.where(small, 1.0, theta)
    c_direct = (safe - np.sin(safe)) / safe**3
    c_series = 1.0 / 6.0 - th2 / 120.0 + th2 * th2 / 5040.0 - th2**3 / 362880.0
    return b, np.where(small, c_series, c_direct)


def _v_inverse_coefficient(theta):
    """(1 - (theta/2) cot(theta/2)) / theta^2, the K^2 coefficient of V^-1 (theta < 2 pi)."""
    th2 = theta * theta
    small = theta < _SERIES_BELOW
    safe = np.where(small, 1.0, theta)
    half = 0.5 * safe
    direct = (1.0 - half * np.cos(half) / np.sin(half)) / (safe * safe)
    series = 1.0 / 12.0 + th2 / 720.0 + th2 * th2 / 30240.0 + th2**3 / 1209600.0
    return np.where(small, series, direct)


def _check_rigid(T, name="T"):
    T = _checks.batch(T, (4, 4), name)
    bottom = T[..., 3, :]
    if np.abs(bottom - np.array([0.0, 0.0, 0.0, 1.0])).max(initial=0.0) > 1e-12:
        raise ValueError(f"{name}: bottom row must be [0, 0, 0, 1] for a 4x4 rigid transform")
    return T


def exp(xi):
    """Rigid motions of twists: (..., 6) -> (..., 4, 4)."""
    xi = _checks.batch(xi, (6,), "xi")
    omega, v = xi[..., :3], xi[..., 3:]
    theta = np.linalg.norm(omega, axis=-1)
    b, c = _v_coefficients(theta)
    K = so3.hat(omega)
    V = np.eye(3) + b[..., None, None] * K + c[..., None, None] * (K @ K)
    T = np.zeros(xi.shape[:-1] + (4, 4))
    T[..., :3, :3] = so3.exp(omega)
    T[..., :3, 3] = np.einsum("...ij,...j->...i", V, v)
    T[..., 3, 3] = 1.0
    return T


def log(T, reference=None):
    """Twists of rigid motions: (..., 4, 4) -> (..., 6), rotation angle in [0, pi].

    ``reference`` (..., 3), if given, picks the rotation branch nearest to that rotation
    vector (see ``so3.nearest_branch``); the translation part follows the chosen branch.
    """
    T = _check_rigid(T)
    omega = so3.log(T[..., :3, :3], reference=reference)
    theta = np.linalg.norm(omega, axis=-1)
    # On a branch of a whole number of turns (theta = 2 pi k, k >= 1) V is singular: the
    # screw axis lies at infinity and no twist reaches a sideways translation.
    if np.any((theta > np.pi) & (np.abs(np.sin(0.5 * theta)) < 1e-6)):
        raise ValueError("reference: the chosen branch is a whole number of turns, where a "
                         "screw has no finite axis; pick a reference away from 2 pi k")
    K = so3.hat(omega)
    c = _v_inverse_coefficient(theta)
    V_inv = np.eye(3) - 0.5 * K + c[..., None, None] * (K @ K)
    v = np.einsum("...ij,...j->...i", V_inv, T[..., :3, 3])
    return np.concatenate([omega, v], axis=-1)


def inverse(T):
    """Inverse rigid motions: ``[[R^T, -R^T t], [0, 1]]``."""
    T = _check_rigid(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out
