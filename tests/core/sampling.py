"""Seeded samples and independent reference helpers for the ``core`` tests.

Everything here is built from numpy and scipy only, never from ``core``, so that the oracles
the tests compare against cannot share a bug with the code under test.

Angle kinds (the rotation angle theta = |omega| of a rotation vector):

- ``generic``: uniform in [1e-3, pi - 1e-3], where ``scipy.linalg.logm`` is a usable oracle;
- ``zero``: exactly 0;
- ``near_zero``: within 1e-8 of 0 (log-uniform down to 1e-18, past every series threshold);
- ``near_pi``: within 1e-8 below pi (pi - delta, delta >= 1e-12 so the sign of the axis is
  still decided by the data, not by rounding);
- ``pi``: exactly ``np.pi`` (omega and -omega are then the same rotation);
- ``above_pi``: within 1e-8 above pi (the principal log is then omega - 2 pi u).
"""

import numpy as np
from scipy.spatial.transform import Rotation

# Leading batch shapes every batched function is exercised on: a single object, a batch of
# one, and a multi-axis batch with a singleton axis in the middle.
BATCH_SHAPES = [(), (1,), (3, 1, 2)]

ANGLE_KINDS = ("generic", "zero", "near_zero", "near_pi", "pi", "above_pi")
# Kinds whose angle is strictly below pi, where log(exp(omega)) == omega must hold.
PRINCIPAL_KINDS = ("generic", "zero", "near_zero", "near_pi")
# Kinds away from pi by at least 1e-3, where scipy.linalg.logm is an accurate oracle.
LOGM_KINDS = ("generic", "zero", "near_zero")

# "Near" means within this distance of 0 or pi (the requirement).
NEAR = 1e-8
# Margin that keeps "generic" angles away from 0 and pi, so logm's error (which grows like
# eps / (pi - theta)) stays near 1e-12.
GENERIC_MARGIN = 1e-3

# Absolute tolerances shared by the core tests (eps = 2.2e-16; inputs are unit-scale):
#
# - ROUND_TRIP_ATOL: exp/log round trips, the requirement. O(10) float64 operations on
#   O(1) numbers give ~1e-15, so 1e-12 still fails any formula that loses accuracy (arccos
#   near pi loses ~1e-8).
# - HAND_ATOL: hand-computed results of exact formulas (no series): a few ulps, so an exact
#   evaluation passes and any approximation fails.
# - ARITH_ATOL: a handful of additions and multiplications (cross products, recombining a
#   split, composing homogeneous matrices): tens of ulps.
# - EXPM_ATOL: agreement with scipy.linalg.expm, itself accurate to a few ulps here: the
#   round-trip budget.
# - LOGM_ATOL: agreement with scipy.linalg.logm away from pi; logm's own error grows like
#   eps / (pi - theta), measured 2e-12 at pi - theta = 1e-3, so 50x that.
ROUND_TRIP_ATOL, HAND_ATOL, ARITH_ATOL = 1e-12, 1e-15, 1e-14
EXPM_ATOL, LOGM_ATOL = 1e-12, 1e-10
# The largest imaginary part accepted from logm before taking its real part.
LOGM_IMAG_ATOL = 1e-10


def assert_close(actual, expected, atol, err_msg=""):
    """Assert equal shapes, no NaN or inf in ``actual``, and ``|actual - expected| <= atol``."""
    actual = np.asarray(actual)
    expected = np.asarray(expected)
    assert actual.shape == expected.shape, (
        f"shape {actual.shape} != expected {expected.shape}. {err_msg}"
    )
    assert np.all(np.isfinite(actual)), f"non-finite values in result. {err_msg}"
    np.testing.assert_allclose(actual, expected, rtol=0, atol=atol, err_msg=err_msg)


def assert_finite(x, err_msg=""):
    assert np.all(np.isfinite(np.asarray(x))), f"non-finite values in result. {err_msg}"


# --------------------------------------------------------------------------------------------
# Random directions, angles and rotation vectors


def unit_vectors(rng, shape, dim=3):
    v = rng.normal(size=tuple(shape) + (dim,))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angles(rng, kind, shape):
    """Rotation angles in [0, pi + 1e-8] of the given kind (see the module docstring)."""
    shape = tuple(shape)
    if kind == "generic":
        return rng.uniform(GENERIC_MARGIN, np.pi - GENERIC_MARGIN, size=shape)
    if kind == "zero":
        return np.zeros(shape)
    if kind == "near_zero":
        return 10.0 ** rng.uniform(-18.0, np.log10(NEAR), size=shape)
    if kind == "near_pi":
        return np.pi - 10.0 ** rng.uniform(-12.0, np.log10(NEAR), size=shape)
    if kind == "pi":
        return np.full(shape, np.pi)
    if kind == "above_pi":
        return np.pi + 10.0 ** rng.uniform(-12.0, np.log10(NEAR), size=shape)
    raise KeyError(kind)


def rotation_vectors(rng, kind, shape):
    """Rotation vectors theta * u of shape ``shape + (3,)`` with theta of the given kind."""
    return angles(rng, kind, shape)[..., None] * unit_vectors(rng, shape)


def mixed_rotation_vectors(rng, count_per_kind=8, kinds=ANGLE_KINDS):
    """A flat batch ``(k * count_per_kind, 3)`` mixing every kind, plus the axis-aligned cases
    (where exact zeros in the matrix exercise sign handling)."""
    parts = [rotation_vectors(rng, kind, (count_per_kind,)) for kind in kinds]
    eye = np.eye(3)
    for theta in (0.0, 0.5, np.pi / 2):
        parts.append(theta * np.concatenate([eye, -eye]))
    if "pi" in kinds:
        parts.append(np.pi * np.concatenate([eye, -eye]))
    return np.concatenate(parts)


def rotation_matrices(rng, kind, shape):
    """Rotation matrices (..., 3, 3) built by scipy (independent of ``core``)."""
    return scipy_rotvec_to_matrix(rotation_vectors(rng, kind, shape))


# --------------------------------------------------------------------------------------------
# Independent reference implementations (numpy/scipy only)


def hat(omega):
    """Skew matrix of omega, written out here so the tests do not trust ``core.so3.hat``."""
    omega = np.asarray(omega, dtype=float)
    K = np.zeros(omega.shape[:-1] + (3, 3))
    K[..., 0, 1] = -omega[..., 2]
    K[..., 0, 2] = omega[..., 1]
    K[..., 1, 0] = omega[..., 2]
    K[..., 1, 2] = -omega[..., 0]
    K[..., 2, 0] = -omega[..., 1]
    K[..., 2, 1] = omega[..., 0]
    return K


def skew2(theta):
    """The so(2) matrix [[0, -theta], [theta, 0]]."""
    theta = np.asarray(theta, dtype=float)
    X = np.zeros(theta.shape + (2, 2))
    X[..., 0, 1] = -theta
    X[..., 1, 0] = theta
    return X


def map_matrices(func, A, obj_ndim=2):
    """Apply ``func`` to every object of ``A`` (trailing ``obj_ndim`` axes) and restack."""
    A = np.asarray(A)
    batch = A.shape[: A.ndim - obj_ndim]
    flat = A.reshape((-1,) + A.shape[A.ndim - obj_ndim:])
    out = [np.asarray(func(a)) for a in flat]
    return np.stack(out).reshape(batch + out[0].shape)


def map_pairs(func, A, B, a_ndim=2, b_ndim=2):
    """Apply ``func(a, b)`` pairwise over the shared batch shape of A and B."""
    A = np.asarray(A)
    B = np.asarray(B)
    batch = A.shape[: A.ndim - a_ndim]
    assert batch == B.shape[: B.ndim - b_ndim]
    fa = A.reshape((-1,) + A.shape[A.ndim - a_ndim:])
    fb = B.reshape((-1,) + B.shape[B.ndim - b_ndim:])
    out = [np.asarray(func(a, b)) for a, b in zip(fa, fb)]
    return np.stack(out).reshape(batch + out[0].shape)


def real_logm(A):
    """scipy.linalg.logm, checked to be real up to LOGM_IMAG_ATOL."""
    import scipy.linalg

    L = scipy.linalg.logm(A)
    L = np.asarray(L)
    if np.iscomplexobj(L):
        assert np.max(np.abs(L.imag)) <= LOGM_IMAG_ATOL, "logm returned a complex logarithm"
        L = L.real
    return L


def scipy_rotvec_to_matrix(omega):
    omega = np.asarray(omega, dtype=float)
    flat = omega.reshape(-1, 3)
    return Rotation.from_rotvec(flat).as_matrix().reshape(omega.shape[:-1] + (3, 3))


def scipy_matrix_to_quat_wxyz(R):
    R = np.asarray(R, dtype=float)
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    return xyzw[:, [3, 0, 1, 2]].reshape(R.shape[:-2] + (4,))


def scipy_quat_wxyz_to_matrix(q):
    q = np.asarray(q, dtype=float)
    xyzw = q.reshape(-1, 4)[:, [1, 2, 3, 0]]
    return Rotation.from_quat(xyzw).as_matrix().reshape(q.shape[:-1] + (3, 3))


def quat_from_axis_angle(theta, u):
    """(cos theta/2, sin theta/2 u), w first."""
    theta = np.asarray(theta, dtype=float)
    return np.concatenate(
        [np.cos(theta / 2)[..., None], np.sin(theta / 2)[..., None] * np.asarray(u)], axis=-1
    )


def hamilton(p, q):
    """Hamilton products p q (w first) as the matrix-vector product L(p) q: an oracle written
    apart from the component formula of ``core.quaternion.multiply``."""
    return np.einsum("...ij,...j->...i", quat_left_matrix(p), np.asarray(q, dtype=float))


def quat_left_matrix(q):
    """The 4x4 real matrix L(q) with L(q) p = q p (Hamilton product, w first): an algebra
    isomorphism, so expm(L(q)) = L(exp q) gives an exponential oracle."""
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    rows = [
        [w, -x, -y, -z],
        [x, w, -z, y],
        [y, z, w, -x],
        [z, -y, x, w],
    ]
    return np.stack([np.stack(r, axis=-1) for r in rows], axis=-2)


def quats_equal_up_to_sign(q, p, atol):
    """Assert q == p or q == -p per element of the batch."""
    q = np.asarray(q)
    p = np.asarray(p)
    assert q.shape == p.shape, f"shape {q.shape} != {p.shape}"
    assert_finite(q)
    err = np.minimum(np.max(np.abs(q - p), axis=-1), np.max(np.abs(q + p), axis=-1))
    assert np.all(err <= atol), f"max error up to sign {np.max(err)} > {atol}"


def unit_quaternions(rng, shape):
    return unit_vectors(rng, shape, dim=4)


def random_orthogonal(rng, shape, n, det=1.0):
    """Haar-random orthogonal matrices with the requested determinant sign."""
    shape = tuple(shape)
    Z = rng.normal(size=shape + (n, n))
    Q, Rq = np.linalg.qr(Z)
    d = np.sign(np.diagonal(Rq, axis1=-2, axis2=-1))
    Q = Q * d[..., None, :]
    flip = np.sign(np.linalg.det(Q)) != np.sign(det)
    Q[..., :, 0] = np.where(flip[..., None], -Q[..., :, 0], Q[..., :, 0])
    return Q


def random_symmetric(rng, shape, n, scale=0.5):
    """Symmetric matrices with O(scale) entries (unit-scale logarithms of SPD matrices)."""
    M = rng.normal(scale=scale, size=tuple(shape) + (n, n))
    return 0.5 * (M + np.swapaxes(M, -1, -2))


def spd_from_eigen(Q, lam):
    return (Q * lam[..., None, :]) @ np.swapaxes(Q, -1, -2)


def random_spd(rng, shape, n, log_spread=1.0):
    """SPD matrices with eigenvalues exp(U[-log_spread, log_spread]) (condition <= e^2)."""
    Q = random_orthogonal(rng, shape, n)
    lam = np.exp(rng.uniform(-log_spread, log_spread, size=tuple(shape) + (n,)))
    return spd_from_eigen(Q, lam)


def random_gl(rng, shape, n, det_sign=1.0, log_spread=0.7):
    """A = U diag(sigma) V^T with sigma = exp(U[-log_spread, log_spread]): condition number at
    most e^(2 log_spread) (about 4), and det A of the requested sign."""
    U = random_orthogonal(rng, shape, n, det=det_sign)
    V = random_orthogonal(rng, shape, n)
    sigma = np.exp(rng.uniform(-log_spread, log_spread, size=tuple(shape) + (n,)))
    return (U * sigma[..., None, :]) @ np.swapaxes(V, -1, -2)


def rigid(R, t):
    """4x4 homogeneous matrices from rotations (..., 3, 3) and translations (..., 3)."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def random_rigid(rng, kind, shape, translation_scale=1.0):
    """Rigid motions whose rotation angle is of the given kind (built by scipy)."""
    R = rotation_matrices(rng, kind, shape)
    t = rng.normal(scale=translation_scale, size=tuple(shape) + (3,))
    return rigid(R, t)


def rotation_angle(R):
    """Rotation angle in [0, pi] of rotation matrices, by atan2(|skew|, (tr - 1) / 2): accurate
    to rounding at every angle (arccos of the trace alone loses half the digits near 0 and pi)."""
    R = np.asarray(R, dtype=float)
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]],
        axis=-1,
    )
    cos = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    return np.arctan2(0.5 * np.linalg.norm(skew, axis=-1), cos)


def twist_matrix(xi):
    """The 4x4 se(3) matrix [[hat(omega), v], [0, 0]] of xi = [omega, v]."""
    xi = np.asarray(xi, dtype=float)
    M = np.zeros(xi.shape[:-1] + (4, 4))
    M[..., :3, :3] = hat(xi[..., :3])
    M[..., :3, 3] = xi[..., 3:]
    return M


def exp_series(M, terms=40):
    """Truncated Taylor series sum_{k < terms} M^k / k! (course section 12).

    For |M| <= pi the term pi^40 / 40! is about 1e-28, far below the tolerances used."""
    M = np.asarray(M, dtype=float)
    n = M.shape[-1]
    term = np.broadcast_to(np.eye(n), M.shape).copy()
    total = term.copy()
    for k in range(1, terms):
        term = term @ M / k
        total = total + term
    return total


# --------------------------------------------------------------------------------------------
# Samples of every group, shared by the per-group files and test_group_axioms.py


def eye(shape, n):
    """Identity matrices broadcast to a batch."""
    return np.broadcast_to(np.eye(n), tuple(shape) + (n, n))


def signed_angles(rng, kind, shape):
    """Angles of the kind with a random sign: 2D angles are signed, the kinds give |theta|."""
    return angles(rng, kind, shape) * rng.choice([-1.0, 1.0], size=shape)


def rotations_2d(theta):
    """[[cos, -sin], [sin, cos]] written out here, independent of ``core.so2``."""
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def twists(rng, kind, shape):
    """xi = [omega, v] with omega of the kind and a unit-scale translation part."""
    v = rng.normal(size=tuple(shape) + (3,))
    return np.concatenate([rotation_vectors(rng, kind, shape), v], axis=-1)


def rotation_quaternions(rng, kind, shape):
    """Unit quaternions of rotations whose angle is of the kind, with a random overall sign."""
    q = quat_from_axis_angle(angles(rng, kind, shape), unit_vectors(rng, shape))
    return q * rng.choice([-1.0, 1.0], size=shape)[..., None]


def general_quaternions(rng, shape):
    """Non-unit quaternions with |q| in [0.5, 2]."""
    return unit_quaternions(rng, shape) * rng.uniform(0.5, 2.0, size=tuple(shape) + (1,))


def dq_of_rigid(T):
    """[q, 1/2 (0, t) q] with q from scipy (w >= 0), the layout of ``core.dual_quaternion``."""
    q = scipy_matrix_to_quat_wxyz(T[..., :3, :3])
    q = np.where(q[..., :1] < 0, -q, q)
    t = np.concatenate([np.zeros(T.shape[:-2] + (1,)), T[..., :3, 3]], axis=-1)
    return np.stack([q, 0.5 * hamilton(t, q)], axis=-2)


def dq_identity(shape=()):
    out = np.zeros(tuple(shape) + (2, 4))
    out[..., 0, 0] = 1.0
    return out


def skew_params(rng, kind, shape, n):
    """so(n) matrices (n = 2, 3) whose rotation angle is of the given kind."""
    if n == 3:
        return hat(rotation_vectors(rng, kind, shape))
    return skew2(signed_angles(rng, kind, shape))


# --------------------------------------------------------------------------------------------
# Error checks


def shape_id(shape):
    """Readable pytest ids for batch shapes."""
    return "batch" + "x".join(str(d) for d in shape) if shape else "single"


def expect_shape_error(func, args, expected_digit, bad=None):
    """Call ``func(*args)`` and require a ValueError whose message says "expected" and names
    the expected trailing size ``expected_digit``.

    The bad inputs (``args[i]`` for i in ``bad``, default all) must not themselves contain that
    digit in their shape, so the message can only contain it by naming the expected shape (a
    real check, if a loose one)."""
    import pytest

    bad = range(len(args)) if bad is None else bad
    shapes = " ".join(str(np.shape(args[i])) for i in bad)
    assert str(expected_digit) not in shapes, "test bug: bad shape contains the expected digit"
    with pytest.raises(ValueError) as info:
        func(*args)
    message = str(info.value)
    assert "expected" in message.lower(), f"message does not say what was expected: {message!r}"
    assert str(expected_digit) in message, f"message does not name the shape: {message!r}"
    return message


def expect_square_error(func, bad):
    """Call ``func(bad)`` on a non-square input and require a ValueError that says it expected
    square matrices (naming a shape such as (..., n, n) or (..., 3, 3))."""
    message = expect_value_error(func, (bad,), must_contain="expected")
    assert any(s in message for s in ("n, n", "2, 2", "3, 3", "square")), message
    return message


def expect_value_error(func, args, must_contain=None):
    """Call ``func(*args)`` and require a ValueError (never an AssertionError or a silent NaN)."""
    import pytest

    with pytest.raises(ValueError) as info:
        func(*args)
    if must_contain is not None:
        assert must_contain.lower() in str(info.value).lower(), (
            f"message {str(info.value)!r} does not mention {must_contain!r}"
        )
    return str(info.value)


def importable(name):
    """True when ``import name`` works (LOGEXP_WITHOUT makes it fail as a missing wheel
    would)."""
    import importlib

    try:
        importlib.import_module(name)
    except ImportError:
        return False
    return True
