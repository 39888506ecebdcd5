"""Unit dual quaternions for rigid motions, shape (..., 2, 4): ``[real, dual]``, w-first.

The motion ``x -> R x + t`` is ``real = q(R)``, ``dual = 1/2 (0, t) real``. Powers follow the
screw: a turn by theta about an axis line with a slide d along it, both scaled by t, which is
what makes ScLERP move at constant speed along a helix. ``power_on_branch`` and
``sclerp_on_branch`` take the turn from a given rotation vector instead of the hemisphere, so
screws of more than a full turn keep their turns.
"""

import numpy as np

from . import _checks, quaternion

# The axis reported where the rotation vanishes (any axis gives the same pure translation).
_FALLBACK_AXIS = np.array([1.0, 0.0, 0.0])
# |sin h| below this (h away from 0) is a whole number of turns: the screw axis is at infinity.
# The same threshold as se3.log's and the in-betweens'.
_WHOLE_TURN_SIN = 1e-6


def _dq(dq, name="dq"):
    return _checks.batch(dq, (2, 4), name)


def _join(real, dual):
    return np.stack([real, dual], axis=-2)


def from_rigid(T):
    """Unit dual quaternions (real w >= 0) of 4x4 rigid transforms: (..., 4, 4) -> (..., 2, 4)."""
    T = _checks.batch(T, (4, 4), "T")
    real = quaternion.from_matrix(T[..., :3, :3])
    t = np.concatenate([np.zeros(T.shape[:-2] + (1,)), T[..., :3, 3]], -1)
    return _join(real, 0.5 * quaternion.multiply(t, real))


def normalize(dq):
    """Unit dual quaternions: scale by the real norm and make the dual part orthogonal to it."""
    dq = _dq(dq)
    n = np.linalg.norm(dq[..., 0, :], axis=-1)
    if np.any(n == 0):
        raise ValueError("dq: zero real part has no rigid motion")
    real = dq[..., 0, :] / n[..., None]
    dual = dq[..., 1, :] / n[..., None]
    dual = dual - np.sum(real * dual, axis=-1, keepdims=True) * real
    return _join(real, dual)


def translation(dq):
    """Translations ``2 dual real*`` (..., 3) of unit dual quaternions."""
    dq = _dq(dq)
    return 2.0 * quaternion.multiply(dq[..., 1, :], quaternion.conjugate(dq[..., 0, :]))[..., 1:]


def as_matrix(dq):
    """4x4 rigid transforms of dual quaternions (normalised first): (..., 2, 4) -> (..., 4, 4)."""
    dq = normalize(dq)
    T = np.zeros(dq.shape[:-2] + (4, 4))
    T[..., :3, :3] = quaternion.as_matrix(dq[..., 0, :])
    T[..., :3, 3] = translation(dq)
    T[..., 3, 3] = 1.0
    return T


def multiply(a, b):
    """Products ``a b`` (apply b first, then a), broadcasting: (..., 2, 4)."""
    a, b = _dq(a, "a"), _dq(b, "b")
    ar, ad, br, bd = a[..., 0, :], a[..., 1, :], b[..., 0, :], b[..., 1, :]
    return _join(
        quaternion.multiply(ar, br),
        quaternion.multiply(ar, bd) + quaternion.multiply(ad, br),
    )


def conjugate(dq):
    """Quaternion conjugate of both parts; the inverse of a unit dual quaternion."""
    dq = _dq(dq)
    return dq * np.array([1.0, -1.0, -1.0, -1.0])


def power(dq, t):
    """Screw powers ``dq^t`` of unit dual quaternions, following the hemisphere given.

    Written with the screw parameters (half angle h, axis l, slide d) so that no quantity is
    divided by sin(h): as the rotation vanishes the result tends to the pure translation t p.
    On the far hemisphere of a rotation near the identity (real part near -1) the power is a
    whole turn: with a sideways move there is no screw and ValueError is raised (negate the
    dual quaternion, as ``sclerp`` does).
    """
    dq = normalize(dq)
    t = _checks.scalar_batch(t, "t")
    real = dq[..., 0, :]
    v = real[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    half = np.arctan2(s, real[..., 0])
    axis = np.where((s > 0)[..., None], v / np.where(s > 0, s, 1.0)[..., None], _FALLBACK_AXIS)
    return _power_about(dq, half, axis, t, "dq")


def _screw_power(half, axis, p, t, whole_turn=None):
    """``dq^t`` of the screw that turns by ``2 half`` about ``axis`` and moves the origin to
    ``p``: the real part turns by ``t half``, the slide along the axis scales by t, and the
    axis line (its moment from ``p`` and ``cot(half)``) stays put. Where ``whole_turn`` the
    caller has checked that ``p`` is along the axis, so the sideways term (0/0) is dropped."""
    slide = np.sum(p * axis, axis=-1)
    th = t * half
    # sin(t h) / sin(h), finite as h -> 0 (where it tends to t).
    sinc_half = _checks.sinc(half)
    if whole_turn is not None:
        sinc_half = np.where(whole_turn, np.inf, sinc_half)
    ratio = t * _checks.sinc(th) / sinc_half
    ts = t * slide
    real_t = np.concatenate([np.cos(th)[..., None], np.sin(th)[..., None] * axis], -1)
    dual_w = -0.5 * ts * np.sin(th)
    dual_v = (
        (0.5 * ts * np.cos(th))[..., None] * axis
        + 0.5 * np.sin(th)[..., None] * np.cross(p, axis)
        + (0.5 * np.cos(half) * ratio)[..., None] * (p - slide[..., None] * axis)
    )
    return _join(real_t, np.concatenate([dual_w[..., None], dual_v], -1))


def power_on_branch(dq, t, omega):
    """Screw powers ``dq^t`` that turn along the rotation vector ``omega``.

    ``power`` turns by at most a full turn (the hemisphere of ``dq``); here the turn is
    ``t omega``, so a 270 degree key stays 270 degrees and a 720 degree spin with a slide along
    its axis stays two turns.

    Parameters
    ----------
    dq : (..., 2, 4) unit dual quaternions (either sign)
    t : scalar or array broadcasting against the batch
    omega : (..., 3) a rotation vector of ``dq``'s rotation on any branch ``theta u + 2 pi k u``,
        e.g. ``so3.log(R, reference=...)``

    Returns
    -------
    (..., 2, 4) dual quaternions; at t = 1, ``dq`` up to sign.

    Raises ValueError when ``omega`` is not a rotation vector of ``dq``'s rotation, and when
    ``|omega|`` is a whole number of turns while ``dq`` also moves sideways to the axis: such
    a motion has no screw axis (pick another branch, or move the translation linearly).
    """
    dq = normalize(dq)
    t = _checks.scalar_batch(t, "t")
    omega = _checks.batch(omega, (3,), "omega")
    angle = np.linalg.norm(omega, axis=-1)
    half = 0.5 * angle
    axis = np.where((angle > 0)[..., None],
                    omega / np.where(angle > 0, angle, 1.0)[..., None], _FALLBACK_AXIS)
    q = np.concatenate([np.cos(half)[..., None], np.sin(half)[..., None] * axis], -1)
    real = dq[..., 0, :]
    mismatch = np.minimum(np.abs(q - real).max(axis=-1), np.abs(q + real).max(axis=-1))
    if np.any(mismatch > 1e-6):
        raise ValueError(
            f"omega: not a rotation vector of dq's rotation (quaternions differ by "
            f"{mismatch.max():.3g}); pass so3.log of that rotation, with reference= for the branch"
        )
    return _power_about(dq, half, axis, t, "omega")


def _power_about(dq, half, axis, t, name):
    """``_screw_power`` of unit ``dq`` turning by ``2 half`` about ``axis``, refused where that
    is a whole number of turns with a sideways move (the screw axis is at infinity)."""
    p = translation(dq)
    sideways = p - np.sum(p * axis, axis=-1, keepdims=True) * axis
    whole = (half > 1.0) & (np.abs(np.sin(half)) < _WHOLE_TURN_SIN)
    off_axis = np.linalg.norm(sideways, axis=-1) > 1e-9 * (1.0 + np.linalg.norm(p, axis=-1))
    if np.any(whole & off_axis):
        raise ValueError(
            f"{name}: a whole number of turns with a sideways move has no screw axis; pick a "
            "branch that is not a multiple of 2 pi (or the other sign of the dual quaternion), "
            "or move the translation linearly"
        )
    return _screw_power(half, axis, p, t, whole_turn=whole)


def sclerp_on_branch(d0, d1, t, omega):
    """Screw interpolation ``d0 (d0* d1)^t`` whose relative turn is ``t omega``.

    ``omega`` (..., 3) is a rotation vector of the relative rotation ``R0^T R1`` on the branch
    the keys imply (see ``power_on_branch``); ``sclerp`` is the case of the principal branch.
    """
    d0, d1 = normalize(d0), normalize(d1)
    return multiply(d0, power_on_branch(multiply(conjugate(d0), d1), t, omega))


def sclerp(d0, d1, t):
    """Screw interpolation ``d0 (d0* d1)^t`` on the short path; t may extrapolate."""
    d0, d1 = normalize(d0), normalize(d1)
    flip = np.sum(d0[..., 0, :] * d1[..., 0, :], axis=-1) < 0
    d1 = np.where(flip[..., None, None], -d1, d1)
    return multiply(d0, power(multiply(conjugate(d0), d1), t))


def blend(dqs, weights):
    """Dual quaternion linear blending (DLB, Kavan et al. 2008).

    Parameters
    ----------
    dqs : (..., k, 2, 4) unit dual quaternions
    weights : (..., k) weights

    Each input is first moved to the hemisphere of the heaviest-weighted one (q and -q are the
    same motion), then the weighted sum is normalised.
    """
    arr = np.asarray(dqs, dtype=np.float64)
    if arr.ndim < 3 or arr.shape[-2:] != (2, 4):
        raise ValueError(f"dqs: expected shape (..., k, 2, 4), got {arr.shape}")
    dqs = _checks.batch(arr, arr.shape[-3:], "dqs")
    k = dqs.shape[-3]
    w = _checks.batch(weights, (k,), "weights")
    pivot_index = np.argmax(np.abs(w), axis=-1)
    dqs, w = np.broadcast_arrays(dqs, w[..., None, None])
    w = w[..., 0, 0]
    pivot = np.take_along_axis(dqs[..., 0, :], pivot_index[..., None, None], axis=-2)
    sign = np.where(np.sum(dqs[..., 0, :] * pivot, axis=-1) < 0, -1.0, 1.0)
    total = np.sum((w * sign)[..., None, None] * dqs, axis=-3)
    return normalize(total)


def transform_points(dq, points):
    """Apply dual quaternions (..., 2, 4) to points (..., 3), broadcasting leading axes."""
    T = as_matrix(dq)
    x = _checks.batch(points, (3,), "points")
    return np.einsum("...ij,...j->...i", T[..., :3, :3], x) + T[..., :3, 3]
