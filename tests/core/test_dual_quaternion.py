"""core.dual_quaternion, layout (..., 2, 4) = [real q, dual 1/2 (0, t) q], quaternions w first.

Oracles: dual quaternions and matrices assembled here from scipy rotations and a
component-wise Hamilton product; scipy.linalg.expm/logm for powers and ScLERP; core.se3 for
the issue's ScLERP identity; a direct transcription of DLB (Kavan et al. 2008).

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest
import scipy.linalg

from core import dual_quaternion as dq
from core import se3, so3
from sampling import (
    ANGLE_KINDS, BATCH_SHAPES, HAND_ATOL, LOGM_ATOL, LOGM_KINDS, PRINCIPAL_KINDS, ROUND_TRIP_ATOL,
    assert_close, dq_identity, dq_of_rigid, expect_shape_error, expect_value_error, hamilton,
    map_matrices, random_rigid, real_logm, rigid, rotation_angle, scipy_quat_wxyz_to_matrix,
    shape_id, unit_vectors,
)

# Products of O(1) dual quaternions and their matrices: a few roundings per entry.
PRODUCT_ATOL = 1e-13
# A screw turning by at most 1e-9 moves points within |b| 1e-9 of the pure slide t b.
NEARLY_PURE_SLIDE_ATOL = 1e-8
# Translations here are O(1) (up to 3); matrices built from them carry errors ~|t| eps.
MATRIX_ATOL = ROUND_TRIP_ATOL

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
all_kinds = pytest.mark.parametrize("kind", ANGLE_KINDS)
CONJ = np.array([1.0, -1.0, -1.0, -1.0])


def oracle_as_matrix(d):
    """Rotation of the (normalised) real part; translation = vector part of 2 d_eps q* / |q|^2."""
    q, e = d[..., 0, :], d[..., 1, :]
    norm2 = np.sum(q * q, axis=-1)[..., None]
    t = 2 * hamilton(e, q * CONJ)[..., 1:] / norm2
    return rigid(scipy_quat_wxyz_to_matrix(q), t)


def oracle_multiply(a, b):
    ra, ea = a[..., 0, :], a[..., 1, :]
    rb, eb = b[..., 0, :], b[..., 1, :]
    return np.stack([hamilton(ra, rb), hamilton(ra, eb) + hamilton(ea, rb)], axis=-2)


def oracle_dlb(dqs, weights):
    """Kavan et al. 2008 DLB for one blend: flip to the heaviest input's hemisphere, sum,
    divide by the norm of the real part; returns the 4x4 matrix."""
    pivot = np.argmax(weights)
    signs = np.where(dqs[:, 0, :] @ dqs[pivot, 0, :] < 0, -1.0, 1.0)
    b = np.einsum("k,kij->ij", weights * signs, dqs)
    return oracle_as_matrix(b / np.linalg.norm(b[0]))


def dq_equal_up_to_sign(a, b, atol):
    a = np.asarray(a)
    b = np.asarray(b)
    assert a.shape == b.shape, (a.shape, b.shape)
    assert np.all(np.isfinite(a))
    err = np.minimum(np.max(np.abs(a - b), axis=(-2, -1)), np.max(np.abs(a + b), axis=(-2, -1)))
    assert np.all(err <= atol), f"max error up to sign {np.max(err)} > {atol}"


def general_dqs(rng, shape):
    """Arbitrary (non-unit) dual quaternions, for the algebraic laws."""
    return rng.normal(size=tuple(shape) + (2, 4))


def relative_pair(rng, kind, shape):
    """T0 arbitrary and T1 = T0 D with D's rotation angle of the kind."""
    T0 = random_rigid(rng, "generic", shape)
    D = random_rigid(rng, kind, shape)
    return T0, T0 @ D


# --- conversions -----------------------------------------------------------------------------


@all_kinds
@shapes
def test_from_rigid_matches_construction(rng, kind, shape):
    T = random_rigid(rng, kind, shape)
    d = dq.from_rigid(T)
    assert d.shape == shape + (2, 4)
    assert np.all(d[..., 0, 0] >= 0.0)
    # At exactly pi the real part has w = 0 and both signs satisfy w >= 0.
    dq_equal_up_to_sign(d, dq_of_rigid(T), ROUND_TRIP_ATOL)
    # Unit dual quaternion: |q| = 1 and q . d_eps = 0.
    assert_close(np.linalg.norm(d[..., 0, :], axis=-1), np.ones(shape), PRODUCT_ATOL)
    assert_close(np.sum(d[..., 0, :] * d[..., 1, :], axis=-1), np.zeros(shape), PRODUCT_ATOL)


@all_kinds
@shapes
def test_as_matrix_matches_construction(rng, kind, shape):
    T = random_rigid(rng, kind, shape)
    M = dq.as_matrix(dq_of_rigid(T))
    assert M.shape == shape + (4, 4)
    assert_close(M, T, MATRIX_ATOL)


@all_kinds
@shapes
def test_rigid_round_trip(rng, kind, shape):
    T = random_rigid(rng, kind, shape, translation_scale=3.0)
    assert_close(dq.as_matrix(dq.from_rigid(T)), T, MATRIX_ATOL)


def test_as_matrix_of_both_signs_agree(rng):
    d = dq_of_rigid(random_rigid(rng, "generic", (5,)))
    assert_close(dq.as_matrix(-d), dq.as_matrix(d), MATRIX_ATOL)


def test_pure_translation_by_hand():
    T = rigid(np.eye(3), [1.0, -2.0, 3.0])
    expected = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.5, -1.0, 1.5]])
    assert_close(dq.from_rigid(T), expected, HAND_ATOL)


# --- product, conjugate, group axioms --------------------------------------------------------


@shapes
def test_multiply_matches_dual_number_product(rng, shape):
    a, b = general_dqs(rng, shape), general_dqs(rng, shape)
    result = dq.multiply(a, b)
    assert result.shape == shape + (2, 4)
    assert_close(result, oracle_multiply(a, b), PRODUCT_ATOL)


# --- power and ScLERP ------------------------------------------------------------------------


@pytest.mark.parametrize("kind", LOGM_KINDS)
@shapes
@pytest.mark.parametrize("t", [0.0, 0.3, 1.0, 1.8, -0.6])
def test_power_matches_expm_of_scaled_logm(rng, kind, shape, t):
    T = random_rigid(rng, kind, shape)
    expected = map_matrices(lambda m: scipy.linalg.expm(t * real_logm(m)), T)
    assert_close(dq.as_matrix(dq.power(dq.from_rigid(T), t)), expected, LOGM_ATOL)


@pytest.mark.parametrize("kind", PRINCIPAL_KINDS)
@shapes
def test_power_matches_se3_screw(rng, kind, shape):
    T = random_rigid(rng, kind, shape)
    t = 0.4
    expected = se3.exp(t * se3.log(T))
    assert_close(dq.as_matrix(dq.power(dq.from_rigid(T), t)), expected, ROUND_TRIP_ATOL)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-9])
def test_power_of_a_nearly_pure_translation(rng, angle):
    # The screw pitch formula divides by sin(theta/2): the zero-angle limit must be handled.
    axis = unit_vectors(rng, ())
    R = scipy_quat_wxyz_to_matrix(np.r_[np.cos(angle / 2), np.sin(angle / 2) * axis])
    b = np.array([0.5, -1.5, 2.0])
    T = rigid(R, b)
    t = 0.3
    result = dq.as_matrix(dq.power(dq.from_rigid(T), t))
    expected = map_matrices(lambda m: scipy.linalg.expm(t * real_logm(m)), T)
    assert_close(result, expected, ROUND_TRIP_ATOL)
    assert_close(result[:3, 3], t * b, NEARLY_PURE_SLIDE_ATOL)


@pytest.mark.parametrize("kind", LOGM_KINDS)
@shapes
@pytest.mark.parametrize("t", [0.0, 0.25, 0.5, 1.0, 1.4])
def test_sclerp_matches_scipy(rng, kind, shape, t):
    T0, T1 = relative_pair(rng, kind, shape)
    expected = T0 @ map_matrices(lambda m: scipy.linalg.expm(t * real_logm(m)),
                                 np.linalg.inv(T0) @ T1)
    result = dq.sclerp(dq.from_rigid(T0), dq.from_rigid(T1), t)
    assert result.shape == shape + (2, 4)
    assert_close(dq.as_matrix(result), expected, LOGM_ATOL)


@pytest.mark.parametrize("kind", PRINCIPAL_KINDS)
@shapes
@pytest.mark.parametrize("t", [0.3, 0.75])
def test_sclerp_equals_exp_of_scaled_log_in_se3(rng, kind, shape, t):
    # The identity: ScLERP(T0, T1, t) = T0 exp(t log(T0^-1 T1)), relative angle < pi.
    T0, T1 = relative_pair(rng, kind, shape)
    expected = T0 @ se3.exp(t * se3.log(se3.inverse(T0) @ T1))
    result = dq.as_matrix(dq.sclerp(dq.from_rigid(T0), dq.from_rigid(T1), t))
    assert_close(result, expected, ROUND_TRIP_ATOL)


@all_kinds
@shapes
def test_sclerp_endpoints(rng, kind, shape):
    T0, T1 = relative_pair(rng, kind, shape)
    d0, d1 = dq.from_rigid(T0), dq.from_rigid(T1)
    assert_close(dq.as_matrix(dq.sclerp(d0, d1, 0.0)), T0, MATRIX_ATOL)
    assert_close(dq.as_matrix(dq.sclerp(d0, d1, 1.0)), T1, MATRIX_ATOL)
    dq_equal_up_to_sign(dq.sclerp(d0, d1, 0.0), d0, ROUND_TRIP_ATOL)
    dq_equal_up_to_sign(dq.sclerp(d0, d1, 1.0), d1, ROUND_TRIP_ATOL)


@pytest.mark.parametrize("kind", ["generic", "near_zero", "near_pi"])
@shapes
def test_sclerp_takes_the_short_path(rng, kind, shape):
    T0, T1 = relative_pair(rng, kind, shape)
    d0, d1 = dq.from_rigid(T0), dq.from_rigid(T1)
    t = 0.4
    short = dq.sclerp(d0, d1, t)
    dq_equal_up_to_sign(dq.sclerp(d0, -d1, t), short, ROUND_TRIP_ATOL)
    dq_equal_up_to_sign(dq.sclerp(-d0, d1, t), short, ROUND_TRIP_ATOL)
    # The relative rotation of the result is t times the short relative angle.
    angle = rotation_angle((np.linalg.inv(T0) @ dq.as_matrix(short))[..., :3, :3])
    full_angle = rotation_angle((np.linalg.inv(T0) @ T1)[..., :3, :3])
    assert_close(angle, t * full_angle, ROUND_TRIP_ATOL)


# --- powers and ScLERP on a chosen turn branch ----------------------------------------------

# Screws by their turn in units of pi (the rotation vector is spin * pi * u); 2 and 4 are
# whole turns, allowed when the slide is along the axis.
BRANCH_SPINS = [0.0, 0.6, -1.0, 1.5, -1.5, 2.5, 3.5]


@pytest.mark.parametrize("spin", BRANCH_SPINS)
@pytest.mark.parametrize("t", [0.0, 0.3, 1.0, 1.6])
def test_power_on_branch_follows_the_se3_screw(rng, spin, t):
    # The twist xi = [spin pi u, v] on its own branch: dq^t on that branch is exp(t xi).
    u = unit_vectors(rng, ())
    xi = np.r_[spin * np.pi * u, rng.normal(size=3)]
    d = dq.from_rigid(se3.exp(xi))
    result = dq.power_on_branch(d, t, xi[:3])
    assert result.shape == (2, 4)
    assert_close(dq.as_matrix(result), se3.exp(t * xi), ROUND_TRIP_ATOL)
    # Either sign of the input is the same motion and gives the same power.
    dq_equal_up_to_sign(dq.power_on_branch(-d, t, xi[:3]), result, ROUND_TRIP_ATOL)


@pytest.mark.parametrize("turns", [1, 2])
def test_power_on_branch_of_whole_turns_along_the_axis(rng, turns):
    u = unit_vectors(rng, ())
    xi = np.r_[2 * np.pi * turns * u, 0.8 * u]
    d = dq.from_rigid(se3.exp(xi))
    t = np.linspace(0.0, 1.0, 9)
    assert_close(dq.as_matrix(dq.power_on_branch(d, t, xi[:3])), se3.exp(t[:, None] * xi),
                 ROUND_TRIP_ATOL)


def test_power_on_branch_of_the_principal_branch_is_power(rng):
    T = random_rigid(rng, "generic", (3, 1, 2))
    d = dq.from_rigid(T)
    omega = so3.log(T[..., :3, :3])
    assert_close(dq.power_on_branch(d, 0.45, omega), dq.power(d, 0.45), ROUND_TRIP_ATOL)


@pytest.mark.parametrize("kind", ["generic", "near_pi"])
@shapes
def test_sclerp_on_branch_matches_se3_with_a_reference(rng, kind, shape):
    # Relative rotations pushed one turn further (theta + 2 pi): the long way round.
    T0, T1 = relative_pair(rng, kind, shape)
    principal = so3.log((np.linalg.inv(T0) @ T1)[..., :3, :3])
    u = principal / np.linalg.norm(principal, axis=-1, keepdims=True)
    omega = principal + 2 * np.pi * u
    t = 0.35
    expected = T0 @ se3.exp(t * se3.log(se3.inverse(T0) @ T1, reference=omega))
    result = dq.sclerp_on_branch(dq.from_rigid(T0), dq.from_rigid(T1), t, omega)
    assert_close(dq.as_matrix(result), expected, ROUND_TRIP_ATOL)
    # On the principal branch it is sclerp.
    dq_equal_up_to_sign(dq.sclerp_on_branch(dq.from_rigid(T0), dq.from_rigid(T1), t, principal),
                        dq.sclerp(dq.from_rigid(T0), dq.from_rigid(T1), t), ROUND_TRIP_ATOL)


def test_power_of_the_far_hemisphere_of_a_translation_raises():
    # -d of a pure translation is a whole turn with a sideways move: no screw, no power (it
    # used to return entries of 1e14).
    d = dq.from_rigid(rigid(np.eye(3), [0.0, 1.0, 0.0]))
    expect_value_error(dq.power, (-d, 0.5), must_contain="screw axis")
    near = dq.from_rigid(rigid(scipy_quat_wxyz_to_matrix([1.0, 1e-9, 0.0, 0.0]), [0.0, 1.0, 0.0]))
    expect_value_error(dq.power, (-near, 0.5), must_contain="screw axis")


def test_power_on_branch_rejects_a_foreign_rotation_vector(rng):
    d = dq.from_rigid(random_rigid(rng, "generic", ()))
    expect_value_error(dq.power_on_branch, (d, 0.5, [0.1, 0.2, 0.3]), must_contain="omega")


def test_power_on_branch_rejects_whole_turns_with_a_sideways_move():
    d = dq.from_rigid(rigid(np.eye(3), [1.0, 0.0, 0.0]))
    expect_value_error(dq.power_on_branch, (d, 0.5, [0.0, 0.0, 2 * np.pi]),
                       must_contain="screw axis")


# --- DLB -------------------------------------------------------------------------------------


@shapes
def test_blend_with_one_hot_weights_reproduces(rng, shape):
    k = 4
    T = random_rigid(rng, "generic", shape + (k,))
    d = dq.from_rigid(T)
    for j in range(k):
        weights = np.zeros(shape + (k,))
        weights[..., j] = 1.0
        result = dq.blend(d, weights)
        assert result.shape == shape + (2, 4)
        assert_close(result, d[..., j, :, :], ROUND_TRIP_ATOL)
        assert_close(dq.as_matrix(result), T[..., j, :, :], MATRIX_ATOL)


@shapes
def test_blend_matches_kavan_dlb(rng, shape):
    k = 3
    d = dq.from_rigid(random_rigid(rng, "generic", shape + (k,)))
    weights = rng.dirichlet(np.ones(k), size=shape) if shape else rng.dirichlet(np.ones(k))
    result = dq.as_matrix(dq.blend(d, weights))
    flat_d = d.reshape(-1, k, 2, 4)
    flat_w = np.reshape(weights, (-1, k))
    expected = np.stack([oracle_dlb(a, w) for a, w in zip(flat_d, flat_w)]).reshape(
        shape + (4, 4)
    )
    assert_close(result, expected, MATRIX_ATOL)


@shapes
def test_blend_ignores_the_sign_of_its_inputs(rng, shape):
    k = 4
    d = dq.from_rigid(random_rigid(rng, "generic", shape + (k,)))
    weights = rng.dirichlet(np.ones(k), size=shape) if shape else rng.dirichlet(np.ones(k))
    signs = rng.choice([-1.0, 1.0], size=shape + (k, 1, 1))
    signs.reshape(-1)[0] = -1.0  # at least one flip
    plain = dq.blend(d, weights)
    flipped = dq.blend(signs * d, weights)
    assert_close(dq.as_matrix(flipped), dq.as_matrix(plain), MATRIX_ATOL)
    dq_equal_up_to_sign(flipped, plain, ROUND_TRIP_ATOL)


def test_blend_of_a_motion_with_its_negative_is_that_motion(rng):
    # d and -d are the same motion: without hemisphere flips 0.6 d + 0.4 (-d) = 0.2 d would
    # still normalise fine, but 0.5 d + 0.5 (-d) = 0 would not.
    T = random_rigid(rng, "generic", ())
    d = dq.from_rigid(T)
    for w in (0.6, 0.5, 0.3):
        result = dq.blend(np.stack([d, -d]), np.array([w, 1 - w]))
        assert_close(dq.as_matrix(result), T, MATRIX_ATOL)


def test_blend_of_a_common_rotation_averages_translations(rng):
    R = scipy_quat_wxyz_to_matrix(np.r_[np.cos(0.7), np.sin(0.7) * unit_vectors(rng, ())])
    t = rng.normal(size=(3, 3))
    d = dq.from_rigid(rigid(np.broadcast_to(R, (3, 3, 3)), t))
    weights = np.array([0.2, 0.5, 0.3])
    assert_close(dq.as_matrix(dq.blend(d, weights)), rigid(R, weights @ t), MATRIX_ATOL)


# --- transform_points ------------------------------------------------------------------------


@all_kinds
@shapes
def test_transform_points_matches_the_matrix(rng, kind, shape):
    T = random_rigid(rng, kind, shape)
    p = rng.normal(size=shape + (3,))
    result = dq.transform_points(dq.from_rigid(T), p)
    assert result.shape == shape + (3,)
    expected = np.einsum("...ij,...j->...i", T[..., :3, :3], p) + T[..., :3, 3]
    assert_close(result, expected, MATRIX_ATOL)


def test_transform_points_broadcasts_one_motion_over_many_points(rng):
    T = random_rigid(rng, "generic", ())
    points = rng.normal(size=(11, 3))
    result = dq.transform_points(dq.from_rigid(T), points)
    assert result.shape == (11, 3)
    assert_close(result, points @ T[:3, :3].T + T[:3, 3], MATRIX_ATOL)


def test_transform_points_broadcasts_leading_axes(rng):
    T = random_rigid(rng, "generic", (2, 1))
    points = rng.normal(size=(1, 5, 3))
    result = dq.transform_points(dq.from_rigid(T), points)
    assert result.shape == (2, 5, 3)
    expected = np.einsum("abij,abj->abi", np.broadcast_to(T[..., :3, :3], (2, 5, 3, 3)),
                         np.broadcast_to(points, (2, 5, 3))) + T[..., :3, 3]
    assert_close(result, expected, MATRIX_ATOL)


def test_transform_points_of_the_negated_dual_quaternion(rng):
    T = random_rigid(rng, "generic", (4,))
    p = rng.normal(size=(4, 3))
    d = dq.from_rigid(T)
    assert_close(dq.transform_points(-d, p), dq.transform_points(d, p), MATRIX_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "func, args, digit, bad",
    [
        (dq.from_rigid, (np.eye(3),), "4", None),
        (dq.as_matrix, (np.zeros(4),), "2", None),
        (dq.as_matrix, (np.zeros((3, 3)),), "4", None),
        (dq.multiply, (np.zeros((2, 3)), np.zeros((2, 3))), "4", None),
        (dq.conjugate, (np.zeros(8),), "4", None),
        (dq.power, (np.zeros((3, 3)), 0.5), "4", (0,)),
        (dq.sclerp, (np.zeros((2, 3)), np.zeros((2, 3)), 0.5), "4", (0, 1)),
        (dq.power_on_branch, (dq_identity(), 0.5, np.zeros(2)), "3", (2,)),
        (dq.sclerp_on_branch, (np.zeros((2, 3)), dq_identity(), 0.5, np.zeros(3)), "4", (0,)),
        (dq.blend, (np.zeros((3, 2, 3)), np.ones(3) / 3), "4", (0,)),
        (dq.transform_points, (np.zeros((3, 3)), np.zeros(3)), "4", (0,)),
        (dq.transform_points, (dq_identity(), np.zeros(2)), "3", (1,)),
    ],
    ids=lambda p: getattr(p, "__name__", None),
)
def test_wrong_shape_raises_value_error_naming_the_shape(func, args, digit, bad):
    expect_shape_error(func, args, digit, bad=bad)


def test_blend_rejects_mismatched_weights():
    expect_value_error(dq.blend, (np.stack([dq_identity()] * 3), np.ones(2) / 2))


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    d = dq_identity()
    d[1, 2] = bad_value
    T = np.eye(4)
    T[1, 3] = bad_value
    one = dq_identity()
    expect_value_error(dq.from_rigid, (T,))
    expect_value_error(dq.as_matrix, (d,))
    expect_value_error(dq.multiply, (one, d))
    expect_value_error(dq.conjugate, (d,))
    expect_value_error(dq.power, (d, 0.5))
    expect_value_error(dq.power, (one, bad_value))
    expect_value_error(dq.sclerp, (one, d, 0.5))
    expect_value_error(dq.blend, (np.stack([one, d]), np.array([0.5, 0.5])))
    expect_value_error(dq.blend, (np.stack([one, one]), np.array([0.5, bad_value])))
    expect_value_error(dq.transform_points, (d, np.zeros(3)))
    expect_value_error(dq.transform_points, (one, np.array([0.0, bad_value, 0.0])))
