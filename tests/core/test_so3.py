"""core.so3: hat/vee, Rodrigues exp, principal log and the branch-consistent log.

Oracles: scipy.linalg.expm/logm, scipy.spatial.transform.Rotation, the Taylor series and the
course's vector form of Rodrigues (section 5); never core itself.

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest

from core import so3
from sampling import (
    ANGLE_KINDS, ARITH_ATOL, BATCH_SHAPES, HAND_ATOL, ROUND_TRIP_ATOL, angles, assert_close,
    assert_finite, expect_shape_error, expect_value_error, hat, mixed_rotation_vectors,
    rotation_matrices, rotation_vectors, scipy_rotvec_to_matrix, shape_id, unit_vectors,
)

# Orthogonality and det of a computed rotation: a handful of roundings of O(1) terms.
ORTHO_ATOL = 1e-13
# Branch recovery with a reference, from the issue: rotation vectors up to ~5 pi. The branch
# offset 2 pi k u inherits the principal axis's relative error (~1e-16 / theta_p, theta_p >=
# 1e-2 here), so 1e-9 leaves a wide margin while catching any wrong k (an error of 2 pi).
BRANCH_ATOL = 1e-9
# Below this principal angle the axis is undefined; the test uses angles far below any sensible
# threshold (0 and 1e-13) so that "along the reference" is the only right answer.
AXIS_UNDEFINED_ANGLES = (0.0, 1e-13)

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
all_kinds = pytest.mark.parametrize("kind", ANGLE_KINDS)


# --- hat / vee -------------------------------------------------------------------------------


@shapes
def test_hat_is_the_cross_product_matrix(rng, shape):
    a = rng.normal(size=shape + (3,))
    b = rng.normal(size=shape + (3,))
    K = so3.hat(a)
    assert K.shape == shape + (3, 3)
    assert_close(np.einsum("...ij,...j->...i", K, b), np.cross(a, b), ARITH_ATOL)
    assert_close(K, -np.swapaxes(K, -1, -2), 0.0)


@shapes
def test_vee_inverts_hat_and_reads_the_skew_part(rng, shape):
    omega = rng.normal(size=shape + (3,))
    assert_close(so3.vee(so3.hat(omega)), omega, 0.0)
    M = rng.normal(size=shape + (3, 3))
    symmetric = M + np.swapaxes(M, -1, -2)
    # A symmetric part must be ignored: vee acts on (K - K^T) / 2.
    assert_close(so3.vee(hat(omega) + symmetric), omega, ARITH_ATOL)


# --- exp -------------------------------------------------------------------------------------


def test_exp_quarter_turn_about_z_by_hand():
    R = so3.exp([0.0, 0.0, np.pi / 2])
    expected = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert_close(R, expected, HAND_ATOL)


def test_exp_of_zero_is_identity():
    assert_close(so3.exp(np.zeros(3)), np.eye(3), 0.0)


@all_kinds
@shapes
def test_exp_matches_scipy_rotation(rng, kind, shape):
    omega = rotation_vectors(rng, kind, shape)
    assert_close(so3.exp(omega), scipy_rotvec_to_matrix(omega), ROUND_TRIP_ATOL)


@all_kinds
def test_exp_matches_course_vector_form(rng, kind):
    # Course section 5: R x = (u.x) u + cos(theta) (x - (u.x) u) + sin(theta) (u x x).
    # (The notes print sin and cos swapped in the second and third terms; this is the form that
    # reduces to the identity at theta = 0.)
    theta = angles(rng, kind, (6,))
    u = unit_vectors(rng, (6,))
    omega = theta[:, None] * u
    x = rng.normal(size=(6, 3))
    ux = np.sum(u * x, axis=-1, keepdims=True)
    c = np.cos(theta)[:, None]
    s = np.sin(theta)[:, None]
    expected = ux * u + c * (x - ux * u) + s * np.cross(u, x)
    assert_close(np.einsum("nij,nj->ni", so3.exp(omega), x), expected, ROUND_TRIP_ATOL)


@all_kinds
@shapes
def test_exp_is_a_proper_rotation(rng, kind, shape):
    R = so3.exp(rotation_vectors(rng, kind, shape))
    eye = np.broadcast_to(np.eye(3), shape + (3, 3))
    assert_close(np.swapaxes(R, -1, -2) @ R, eye, ORTHO_ATOL)
    assert_close(np.linalg.det(R), np.ones(shape), ORTHO_ATOL)


# --- log -------------------------------------------------------------------------------------


def test_log_of_identity_is_zero():
    assert_close(so3.log(np.eye(3)), np.zeros(3), 0.0)


def test_log_quarter_turn_by_hand():
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert_close(so3.log(R), np.array([0.0, 0.0, np.pi / 2]), HAND_ATOL)


@shapes
def test_log_at_exactly_pi_returns_either_sign(rng, shape):
    omega = rotation_vectors(rng, "pi", shape)
    result = so3.log(so3.exp(omega))
    assert result.shape == omega.shape
    assert_finite(result)
    err = np.minimum(
        np.max(np.abs(result - omega), axis=-1), np.max(np.abs(result + omega), axis=-1)
    )
    assert np.all(err <= ROUND_TRIP_ATOL), np.max(err)


@shapes
def test_log_above_pi_is_principal(rng, shape):
    # theta = pi + delta about u is the rotation by pi - delta about -u.
    omega = rotation_vectors(rng, "above_pi", shape)
    theta = np.linalg.norm(omega, axis=-1, keepdims=True)
    expected = omega - 2 * np.pi * omega / theta
    assert_close(so3.log(so3.exp(omega)), expected, ROUND_TRIP_ATOL)


HALF_TURN_AXES = [
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 1, 0],
    [1, 0, -1],
    [0, 1, 1],
    [1, 1, 1],
    [1, -2, 3],
]


@pytest.mark.parametrize("axis", HALF_TURN_AXES, ids=str)
def test_log_of_exact_half_turns(axis):
    # R = 2 u u^T - I is a rotation by exactly pi: the skew part vanishes, so the sign of the
    # axis is free but the axis and the angle are not (e.g. diag(1, -1, -1) -> +-(pi, 0, 0)).
    u = np.asarray(axis, dtype=float)
    u /= np.linalg.norm(u)
    R = 2.0 * np.outer(u, u) - np.eye(3)
    omega = so3.log(R)
    assert_finite(omega)
    err = min(np.max(np.abs(omega - np.pi * u)), np.max(np.abs(omega + np.pi * u)))
    assert err <= ROUND_TRIP_ATOL, (omega, np.pi * u)


def test_log_of_diag_half_turns_batched():
    R = np.stack([np.diag(2.0 * row - 1.0) for row in np.eye(3)])  # diag(1, -1, -1) etc.
    omega = so3.log(R)
    assert_close(np.abs(omega), np.pi * np.eye(3), ROUND_TRIP_ATOL)


def test_log_mixed_batch_is_principal_and_finite(rng):
    omega = mixed_rotation_vectors(rng)
    R = scipy_rotvec_to_matrix(omega)
    result = so3.log(R)
    assert np.all(np.linalg.norm(result, axis=-1) <= np.pi + ROUND_TRIP_ATOL)
    assert_close(so3.exp(result), R, ROUND_TRIP_ATOL)


# --- group structure through the chart ---------------------------------------------------------


# --- log with a reference and nearest_branch ---------------------------------------------------


def _large_rotation_vectors(rng, shape):
    """|omega| uniform in [0, 5 pi], kept 1e-2 away from nonzero multiples of 2 pi (where the
    principal angle is near 0 and the axis is ill-conditioned)."""
    theta = rng.uniform(0.0, 5 * np.pi, size=shape)
    nearest_turn = np.round(theta / (2 * np.pi))
    too_close = (nearest_turn > 0) & (np.abs(theta - 2 * np.pi * nearest_turn) < 1e-2)
    theta = np.where(too_close, theta + 0.1, theta)
    return theta[..., None] * unit_vectors(rng, shape)


@shapes
def test_log_with_reference_recovers_large_rotation_vectors(rng, shape):
    omega = _large_rotation_vectors(rng, shape)
    reference = omega + rng.normal(scale=0.1, size=omega.shape)
    assert_close(so3.log(so3.exp(omega), reference=reference), omega, BRANCH_ATOL)


@pytest.mark.parametrize("turns", [0.5, 1.5, 2.5])
@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_log_with_reference_near_odd_multiples_of_pi(rng, turns, side):
    u = unit_vectors(rng, (5,))
    omega = (2 * np.pi * turns + side * 1e-9) * u
    reference = omega + rng.normal(scale=0.1, size=omega.shape)
    assert_close(so3.log(so3.exp(omega), reference=reference), omega, BRANCH_ATOL)


@pytest.mark.parametrize("kind", ["generic", "zero", "near_zero"])
@shapes
def test_log_with_small_reference_is_principal(rng, kind, shape):
    # With |reference| < 1e-4 and theta <= pi - 1e-3 the principal value is strictly nearest.
    R = rotation_matrices(rng, kind, shape)
    reference = rng.normal(scale=1e-5, size=shape + (3,))
    assert_close(so3.log(R, reference=reference), so3.log(R), BRANCH_ATOL)


@pytest.mark.parametrize("angle", AXIS_UNDEFINED_ANGLES)
@pytest.mark.parametrize("turns", [0, 1, 2])
def test_log_with_reference_near_identity_follows_reference_axis(rng, angle, turns):
    # Near the identity the principal axis is undefined: the answer is 2 pi k along the
    # reference direction, k chosen nearest the reference.
    w = unit_vectors(rng, (4,))
    R = scipy_rotvec_to_matrix(angle * w)
    direction = unit_vectors(rng, (4,))
    reference = (2 * np.pi * turns + rng.uniform(-0.5, 0.5, size=(4, 1))) * direction
    expected = 2 * np.pi * turns * direction
    result = so3.log(R, reference=reference)
    assert_close(result, expected, BRANCH_ATOL)
    assert_close(so3.exp(result), R, ROUND_TRIP_ATOL)


def _brute_force_nearest(omega, reference, k_range=8):
    theta = np.linalg.norm(omega, axis=-1, keepdims=True)
    u = omega / theta
    ks = np.arange(-k_range, k_range + 1)
    candidates = (theta[..., None, :] + 2 * np.pi * ks[:, None]) * u[..., None, :]
    distance = np.linalg.norm(candidates - reference[..., None, :], axis=-1)
    best = np.argmin(distance, axis=-1)
    return np.take_along_axis(candidates, best[..., None, None], axis=-2)[..., 0, :]


@pytest.mark.parametrize("kind", ["generic", "near_pi", "pi", "above_pi"])
@shapes
def test_nearest_branch_is_the_nearest_candidate(rng, kind, shape):
    theta_u = rotation_vectors(rng, kind, shape)
    u = theta_u / np.linalg.norm(theta_u, axis=-1, keepdims=True)
    # Start from an arbitrary member of the family, not necessarily the principal one.
    k0 = rng.integers(-2, 3, size=shape)[..., None]
    omega = theta_u + 2 * np.pi * k0 * u
    reference = rng.normal(scale=6.0, size=shape + (3,))
    result = so3.nearest_branch(omega, reference)
    assert_close(result, _brute_force_nearest(omega, reference), BRANCH_ATOL)
    assert_close(so3.exp(result), so3.exp(omega), ROUND_TRIP_ATOL)


@pytest.mark.parametrize("angle", AXIS_UNDEFINED_ANGLES)
def test_nearest_branch_near_zero_uses_reference_direction(rng, angle):
    omega = angle * unit_vectors(rng, (6,))
    direction = unit_vectors(rng, (6,))
    turns = rng.integers(0, 3, size=(6, 1))
    reference = (2 * np.pi * turns + rng.uniform(-0.5, 0.5, size=(6, 1))) * direction
    assert_close(so3.nearest_branch(omega, reference), 2 * np.pi * turns * direction, BRANCH_ATOL)


@shapes
def test_nearest_branch_with_small_reference_returns_principal(rng, shape):
    omega = rotation_vectors(rng, "generic", shape)
    reference = rng.normal(scale=1e-5, size=shape + (3,))
    assert_close(so3.nearest_branch(omega, reference), omega, BRANCH_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "func, args, digit, bad",
    [
        (so3.hat, (np.zeros(4),), "3", None),
        (so3.hat, (np.zeros((5, 2)),), "3", None),
        (so3.vee, (np.zeros((2, 2)),), "3", None),
        (so3.vee, (np.zeros(9),), "3", None),
        (so3.exp, (np.zeros(2),), "3", None),
        (so3.exp, (np.zeros((4, 4)),), "3", None),
        (so3.log, (np.eye(2),), "3", None),
        (so3.log, (np.zeros(9),), "3", None),
        (so3.log, (np.eye(3), np.zeros(2)), "3", (1,)),
        (so3.nearest_branch, (np.zeros(2), np.zeros(2)), "3", None),
        (so3.nearest_branch, (np.ones(3), np.zeros(4)), "3", (1,)),
    ],
    ids=lambda p: getattr(p, "__name__", None),
)
def test_wrong_shape_raises_value_error_naming_the_shape(func, args, digit, bad):
    expect_shape_error(func, args, digit, bad=bad)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
def test_non_finite_input_raises(bad_value):
    v = np.array([0.1, bad_value, 0.2])
    R = np.eye(3)
    R[1, 2] = bad_value
    expect_value_error(so3.hat, (v,))
    expect_value_error(so3.vee, (R,))
    expect_value_error(so3.exp, (v,))
    expect_value_error(so3.log, (R,))
    expect_value_error(so3.log, (np.eye(3), v))
    expect_value_error(so3.nearest_branch, (v, np.zeros(3)))
    expect_value_error(so3.nearest_branch, (np.ones(3), v))


@pytest.mark.parametrize(
    "matrix",
    [np.diag([1.0, 1.0, -1.0]), -np.eye(3), -scipy_rotvec_to_matrix([0.3, -0.2, 0.5])],
    ids=["reflect_z", "minus_identity", "minus_rotation"],
)
def test_log_of_a_reflection_raises(matrix):
    expect_value_error(so3.log, (matrix,))
    expect_value_error(so3.log, (np.stack([np.eye(3), matrix]),))
