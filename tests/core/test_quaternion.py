"""core.quaternion (w, x, y, z): Hamilton product, conversions, exp/log and slerp.

Oracles: a component-wise Hamilton product, scipy.spatial.transform (Rotation, Slerp) with the
x, y, z, w order reordered, and the sine form of slerp (course section 23).

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from core import quaternion
from sampling import (
    ANGLE_KINDS, ARITH_ATOL, BATCH_SHAPES, HAND_ATOL, ROUND_TRIP_ATOL, angles, assert_close,
    assert_finite, expect_shape_error, expect_value_error, general_quaternions, hamilton,
    quat_from_axis_angle, quats_equal_up_to_sign, rotation_angle, rotation_matrices,
    rotation_quaternions, scipy_matrix_to_quat_wxyz, scipy_quat_wxyz_to_matrix, shape_id,
    unit_quaternions, unit_vectors,
)

# Products of O(1) quaternions: a few roundings.
PRODUCT_ATOL = 1e-14
# Orthogonality/det of as_matrix: quadratic in q, a few roundings.
ORTHO_ATOL = 1e-13
# Sine-form slerp is evaluated here with arccos of the dot product; for the angles used
# (theta on S^3 >= 1e-3) its own error is ~eps / sin(theta) <= 1e-13.
SINE_FORM_ATOL = 1e-11
# Slerp of nearly equal quaternions (theta <= 1e-8): the result is within theta of q0 and must
# be unit length to rounding.
NEAR_EQUAL_ATOL = 1e-8

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
all_kinds = pytest.mark.parametrize("kind", ANGLE_KINDS)


# --- product, conjugate, group axioms --------------------------------------------------------


def test_basis_products_by_hand():
    one, i, j, k = np.eye(4)
    assert_close(quaternion.multiply(i, j), k, 0.0)
    assert_close(quaternion.multiply(j, k), i, 0.0)
    assert_close(quaternion.multiply(k, i), j, 0.0)
    assert_close(quaternion.multiply(j, i), -k, 0.0)
    assert_close(quaternion.multiply(i, i), -one, 0.0)


@shapes
def test_multiply_matches_component_formula(rng, shape):
    p = general_quaternions(rng, shape)
    q = general_quaternions(rng, shape)
    result = quaternion.multiply(p, q)
    assert result.shape == shape + (4,)
    assert_close(result, hamilton(p, q), PRODUCT_ATOL)


def test_multiply_broadcasts_leading_axes(rng):
    p = general_quaternions(rng, (3, 1))
    q = general_quaternions(rng, (1, 5))
    result = quaternion.multiply(p, q)
    assert result.shape == (3, 5, 4)
    assert_close(result, hamilton(np.broadcast_to(p, (3, 5, 4)), np.broadcast_to(q, (3, 5, 4))),
                 PRODUCT_ATOL)


@shapes
def test_conjugate(rng, shape):
    q = general_quaternions(rng, shape)
    expected = q * np.array([1.0, -1.0, -1.0, -1.0])
    assert_close(quaternion.conjugate(q), expected, 0.0)
    # (p q)* = q* p*
    p = general_quaternions(rng, shape)
    assert_close(
        quaternion.conjugate(quaternion.multiply(p, q)),
        quaternion.multiply(quaternion.conjugate(q), quaternion.conjugate(p)),
        PRODUCT_ATOL,
    )


# --- conversions -----------------------------------------------------------------------------


@all_kinds
@shapes
def test_as_matrix_matches_scipy(rng, kind, shape):
    q = rotation_quaternions(rng, kind, shape)
    # assert_close also checks the shape (..., 3, 3).
    assert_close(quaternion.as_matrix(q), scipy_quat_wxyz_to_matrix(q), ROUND_TRIP_ATOL)


@shapes
def test_as_matrix_is_a_proper_rotation_and_normalises(rng, shape):
    q = general_quaternions(rng, shape)
    R = quaternion.as_matrix(q)
    assert_close(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(3), R.shape), ORTHO_ATOL)
    assert_close(np.linalg.det(R), np.ones(shape), ORTHO_ATOL)
    unit = q / np.linalg.norm(q, axis=-1, keepdims=True)
    assert_close(R, quaternion.as_matrix(unit), ORTHO_ATOL)


@all_kinds
@shapes
def test_from_matrix_matches_scipy_up_to_sign(rng, kind, shape):
    R = rotation_matrices(rng, kind, shape)
    q = quaternion.from_matrix(R)
    assert q.shape == shape + (4,)
    assert np.all(q[..., 0] >= 0.0)
    assert_close(np.linalg.norm(q, axis=-1), np.ones(shape), ORTHO_ATOL)
    quats_equal_up_to_sign(q, scipy_matrix_to_quat_wxyz(R), ROUND_TRIP_ATOL)
    assert_close(quaternion.as_matrix(q), R, ROUND_TRIP_ATOL)


@pytest.mark.parametrize(
    "R, axis",
    [
        (np.diag([1.0, -1.0, -1.0]), [1.0, 0.0, 0.0]),
        (np.diag([-1.0, 1.0, -1.0]), [0.0, 1.0, 0.0]),
        (np.diag([-1.0, -1.0, 1.0]), [0.0, 0.0, 1.0]),
    ],
    ids=["x", "y", "z"],
)
def test_from_matrix_of_half_turns(R, axis):
    q = quaternion.from_matrix(R)
    quats_equal_up_to_sign(q, np.r_[0.0, axis], ROUND_TRIP_ATOL)


def test_from_matrix_of_identity():
    assert_close(quaternion.from_matrix(np.eye(3)), np.array([1.0, 0.0, 0.0, 0.0]), HAND_ATOL)


@all_kinds
@shapes
def test_apply_rotates_vectors(rng, kind, shape):
    q = rotation_quaternions(rng, kind, shape)
    v = rng.normal(size=shape + (3,))
    rotated = quaternion.apply(q, v)
    assert rotated.shape == shape + (3,)
    expected = np.einsum("...ij,...j->...i", scipy_quat_wxyz_to_matrix(q), v)
    assert_close(rotated, expected, ROUND_TRIP_ATOL)
    # q v q* on the pure quaternion (0, v).
    pure = np.concatenate([np.zeros(shape + (1,)), v], axis=-1)
    sandwich = hamilton(hamilton(q, pure), q * np.array([1.0, -1.0, -1.0, -1.0]))
    assert_close(rotated, sandwich[..., 1:], ROUND_TRIP_ATOL)


def test_apply_matches_scipy_rotation_apply(rng):
    q = unit_quaternions(rng, (7,))
    v = rng.normal(size=(7, 3))
    expected = Rotation.from_quat(q[:, [1, 2, 3, 0]]).apply(v)
    assert_close(quaternion.apply(q, v), expected, ROUND_TRIP_ATOL)


# --- exp / log -------------------------------------------------------------------------------


@all_kinds
@shapes
def test_exp_of_half_angle_vector_is_the_rotation(rng, kind, shape):
    # exp((0, theta/2 u)) = (cos theta/2, sin theta/2 u): a rotation by theta about u.
    theta = angles(rng, kind, shape)
    u = unit_vectors(rng, shape)
    pure = np.concatenate([np.zeros(shape + (1,)), 0.5 * theta[..., None] * u], axis=-1)
    q = quaternion.exp(pure)
    assert_close(q, quat_from_axis_angle(theta, u), ROUND_TRIP_ATOL)
    rotvec = theta[..., None] * u
    expected_R = Rotation.from_rotvec(rotvec.reshape(-1, 3)).as_matrix().reshape(shape + (3, 3))
    assert_close(quaternion.as_matrix(q), expected_R, ROUND_TRIP_ATOL)


@shapes
def test_exp_of_real_part_scales(rng, shape):
    q = general_quaternions(rng, shape)
    w = rng.uniform(-1, 1, size=shape)
    shifted = q.copy()
    shifted[..., 0] += w
    assert_close(quaternion.exp(shifted), np.exp(w)[..., None] * quaternion.exp(q), ROUND_TRIP_ATOL)


def test_log_of_real_quaternions_is_finite():
    # 1 -> 0; -1 has a whole sphere of logarithms pi u: any is fine, but not NaN.
    for q in ([1.0, 0.0, 0.0, 0.0], [2.0, 0.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0]):
        L = quaternion.log(np.array(q))
        assert_finite(L)
        assert_close(quaternion.exp(L), np.array(q), ROUND_TRIP_ATOL)
    assert_close(quaternion.log(np.array([1.0, 0.0, 0.0, 0.0])), np.zeros(4), 0.0)


# --- slerp -----------------------------------------------------------------------------------


def sine_form(q0, q1, t):
    """Course section 23: sin((1-t) th)/sin th q0 + sin(t th)/sin th q1, th = arccos(q0.q1),
    for q0.q1 >= 0 (the short path)."""
    theta = np.arccos(np.clip(np.sum(q0 * q1, axis=-1), -1.0, 1.0))[..., None]
    return (np.sin((1 - t) * theta) * q0 + np.sin(t * theta) * q1) / np.sin(theta)


def slerp_pairs(rng, shape, min_angle=1e-3):
    """q0, q1 with q0.q1 > 0 and an S^3 angle in [min_angle, pi/2 - 1e-3]."""
    q0 = unit_quaternions(rng, shape)
    theta = rng.uniform(min_angle, np.pi / 2 - 1e-3, size=shape)
    # A unit direction orthogonal to q0 in R^4.
    d = rng.normal(size=tuple(shape) + (4,))
    d -= np.sum(d * q0, axis=-1, keepdims=True) * q0
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    q1 = np.cos(theta)[..., None] * q0 + np.sin(theta)[..., None] * d
    return q0, q1


@shapes
@pytest.mark.parametrize("t", [0.0, 0.25, 0.5, 0.9, 1.0])
def test_slerp_equals_sine_form(rng, shape, t):
    q0, q1 = slerp_pairs(rng, shape)
    result = quaternion.slerp(q0, q1, t)
    assert result.shape == shape + (4,)
    assert_close(result, sine_form(q0, q1, t), SINE_FORM_ATOL)


@shapes
@pytest.mark.parametrize("t", [0.0, 0.3, 0.5, 1.0, 1.5, -0.5])
def test_slerp_equals_exp_lerp_log(rng, shape, t):
    # ALGORITHMS.md: slerp(q0, q1, t) = q0 exp(t log(q0^-1 q1)) (course section 23).
    q0, q1 = slerp_pairs(rng, shape)
    relative = quaternion.multiply(quaternion.conjugate(q0), q1)
    expected = quaternion.multiply(q0, quaternion.exp(t * quaternion.log(relative)))
    assert_close(quaternion.slerp(q0, q1, t), expected, ROUND_TRIP_ATOL)


def test_slerp_matches_scipy_slerp(rng):
    q0, q1 = slerp_pairs(rng, (6,))
    times = np.array([0.0, 0.2, 0.5, 0.77, 1.0])
    for i in range(6):
        key_rotations = Rotation.from_quat(np.stack([q0[i], q1[i]])[:, [1, 2, 3, 0]])
        expected = Slerp([0.0, 1.0], key_rotations)(times).as_quat()[:, [3, 0, 1, 2]]
        for t, e in zip(times, expected):
            quats_equal_up_to_sign(quaternion.slerp(q0[i], q1[i], t), e, SINE_FORM_ATOL)


@shapes
def test_slerp_takes_the_short_path(rng, shape):
    q0, q1 = slerp_pairs(rng, shape)
    t = 0.35
    # -q1 is the same rotation: the result is the same quaternion (q1 is flipped back).
    assert_close(quaternion.slerp(q0, -q1, t), quaternion.slerp(q0, q1, t), ROUND_TRIP_ATOL)
    # The rotation angle of the result relative to q0 is t times the short angle.
    conj_q0 = q0 * np.array([1.0, -1.0, -1.0, -1.0])

    def rotation_angle(q):
        return 2 * np.arctan2(np.linalg.norm(q[..., 1:], axis=-1), np.abs(q[..., 0]))

    angle = rotation_angle(hamilton(conj_q0, quaternion.slerp(q0, -q1, t)))
    full = rotation_angle(hamilton(conj_q0, q1))
    assert_close(angle, t * full, ROUND_TRIP_ATOL)


@shapes
def test_slerp_endpoints(rng, shape):
    q0, q1 = slerp_pairs(rng, shape)
    assert_close(quaternion.slerp(q0, q1, 0.0), q0, ROUND_TRIP_ATOL)
    assert_close(quaternion.slerp(q0, q1, 1.0), q1, ROUND_TRIP_ATOL)
    # With q0.q1 < 0 the far endpoint is -q1 (q1 flipped onto q0's hemisphere).
    assert_close(quaternion.slerp(q0, -q1, 1.0), q1, ROUND_TRIP_ATOL)


@pytest.mark.parametrize("kind", ["zero", "near_zero"])
@pytest.mark.parametrize("antipodal", [False, True])
def test_slerp_of_nearly_equal_rotations_is_finite(rng, kind, antipodal):
    # The sine form is 0/0 here; the result must stay between q0 and q1 and be unit length.
    q0 = unit_quaternions(rng, (5,))
    delta = quat_from_axis_angle(angles(rng, kind, (5,)), unit_vectors(rng, (5,)))
    q1 = hamilton(q0, delta)
    if antipodal:
        q1 = -q1
    for t in (0.0, 0.5, 1.0, 2.0):
        result = quaternion.slerp(q0, q1, t)
        assert_finite(result)
        assert_close(result, q0, NEAR_EQUAL_ATOL)
        assert_close(np.linalg.norm(result, axis=-1), np.ones(5), ARITH_ATOL)


def test_slerp_with_per_element_times(rng):
    q0, q1 = slerp_pairs(rng, (5,))
    t = rng.uniform(0, 1, size=5)
    result = quaternion.slerp(q0, q1, t)
    for i in range(5):
        assert_close(result[i], quaternion.slerp(q0[i], q1[i], float(t[i])), ROUND_TRIP_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "func, args, digit, bad",
    [
        (quaternion.multiply, (np.zeros(3), np.zeros(3)), "4", None),
        (quaternion.multiply, (np.ones(4), np.zeros(3)), "4", (1,)),
        (quaternion.conjugate, (np.zeros(3),), "4", None),
        (quaternion.from_matrix, (np.eye(2),), "3", None),
        (quaternion.from_matrix, (np.zeros(4),), "3", None),
        (quaternion.as_matrix, (np.zeros(3),), "4", None),
        (quaternion.exp, (np.zeros(3),), "4", None),
        (quaternion.log, (np.zeros((2, 3)),), "4", None),
        (quaternion.slerp, (np.ones(3), np.ones(3), 0.5), "4", (0, 1)),
        (quaternion.apply, (np.ones(3), np.zeros(3)), "4", (0,)),
        (quaternion.apply, (np.array([1.0, 0, 0, 0]), np.zeros(2)), "3", (1,)),
    ],
    ids=lambda p: getattr(p, "__name__", None),
)
def test_wrong_shape_raises_value_error_naming_the_shape(func, args, digit, bad):
    expect_shape_error(func, args, digit, bad=bad)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    q = np.array([1.0, 0.0, bad_value, 0.0])
    one = np.array([1.0, 0.0, 0.0, 0.0])
    R = np.eye(3)
    R[0, 2] = bad_value
    expect_value_error(quaternion.multiply, (q, one))
    expect_value_error(quaternion.conjugate, (q,))
    expect_value_error(quaternion.from_matrix, (R,))
    expect_value_error(quaternion.as_matrix, (q,))
    expect_value_error(quaternion.exp, (q,))
    expect_value_error(quaternion.log, (q,))
    expect_value_error(quaternion.slerp, (one, q, 0.5))
    expect_value_error(quaternion.slerp, (one, one, bad_value))
    expect_value_error(quaternion.apply, (one, np.array([0.0, bad_value, 1.0])))
