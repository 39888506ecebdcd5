"""core.affine: the Kaji-Ochiai parametrization map psi/phi (course section 28) and blending in
parameter space (course section 19), for n = 2 and 3.

Oracles: scipy.linalg.expm/logm applied to the defining formulas
Y = 1/2 log(A^T A), X = log(A e^{-Y}), A = e^X e^Y. The round trips psi o phi and phi o psi
are in test_group_axioms.py."""

import numpy as np
import pytest
import scipy.linalg

from core import affine
from sampling import (
    ARITH_ATOL, BATCH_SHAPES, EXPM_ATOL, HAND_ATOL, LOGM_ATOL, ROUND_TRIP_ATOL, assert_close,
    expect_shape_error, expect_value_error, eye, map_matrices, random_gl, random_orthogonal,
    random_symmetric, real_logm, shape_id, skew2, skew_params,
)

# Skewness of X and symmetry of Y from psi: both come out of eigen/log computations on O(1)
# matrices, so the two triangles agree to rounding.
STRUCTURE_ATOL = 1e-13
# Blending k maps sums k parameter sets before one phi; for k <= 4 unit-scale maps the error
# budget of a round trip applies.
BLEND_ATOL = ROUND_TRIP_ATOL

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
sizes = pytest.mark.parametrize("n", [2, 3])
# Rotation angles of X for which psi(phi(X, Y, b)) == (X, Y, b) must hold (strictly below pi).
X_KINDS = pytest.mark.parametrize("kind", ["generic", "zero", "near_zero", "near_pi"])


def scipy_psi(A):
    """Y = 1/2 logm(A^T A), X = logm(A expm(-Y)) for one matrix."""
    Y = 0.5 * real_logm(A.T @ A)
    X = real_logm(A @ scipy.linalg.expm(-Y))
    return X, Y


def affine_maps(rng, shape, n):
    """Maps (A, b) with det A > 0 (condition <= 4) and unit-scale translations."""
    return random_gl(rng, shape, n), rng.normal(size=tuple(shape) + (n,))


def transpose(M):
    return np.swapaxes(M, -1, -2)


# --- psi / phi -------------------------------------------------------------------------------


@sizes
@shapes
def test_psi_matches_the_defining_formulas(rng, n, shape):
    A = random_gl(rng, shape, n)
    X, Y, _ = affine.psi(A, np.zeros(shape + (n,)))
    flat = A.reshape(-1, n, n)
    expected = [scipy_psi(a) for a in flat]
    expected_X = np.stack([x for x, _ in expected]).reshape(A.shape)
    expected_Y = np.stack([y for _, y in expected]).reshape(A.shape)
    assert_close(X, expected_X, LOGM_ATOL)
    assert_close(Y, expected_Y, LOGM_ATOL)
    assert_close(X, -transpose(X), STRUCTURE_ATOL, "X not skew")
    assert_close(Y, transpose(Y), STRUCTURE_ATOL, "Y not symmetric")


@pytest.mark.parametrize("kind", ["generic", "zero", "near_zero", "near_pi", "pi"])
@sizes
@shapes
def test_phi_matches_expm_product(rng, kind, n, shape):
    X = skew_params(rng, kind, shape, n)
    Y = random_symmetric(rng, shape, n)
    b = rng.normal(size=shape + (n,))
    A, b2 = affine.phi(X, Y, b)
    expected = map_matrices(scipy.linalg.expm, X) @ map_matrices(scipy.linalg.expm, Y)
    assert_close(A, expected, EXPM_ATOL)
    assert_close(b2, b, 0.0)


@sizes
def test_rotation_only_map_has_zero_stretch(rng, n):
    R = random_orthogonal(rng, (6,), n)
    X, Y, _ = affine.psi(R, np.zeros((6, n)))
    assert_close(Y, np.zeros((6, n, n)), ROUND_TRIP_ATOL)
    assert_close(X, map_matrices(real_logm, R), LOGM_ATOL)


def test_rotation_only_2d_map_reads_its_angle(rng):
    # Course section 22: log of R(theta) is [[0, -theta], [theta, 0]].
    theta = rng.uniform(-3.0, 3.0, size=5)
    c, s = np.cos(theta), np.sin(theta)
    R = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
    X, Y, _ = affine.psi(R, np.zeros((5, 2)))
    assert_close(X, skew2(theta), ROUND_TRIP_ATOL)
    assert_close(Y, np.zeros((5, 2, 2)), ROUND_TRIP_ATOL)


@sizes
def test_stretch_only_map_has_zero_rotation(rng, n):
    Y0 = random_symmetric(rng, (6,), n)
    S = map_matrices(scipy.linalg.expm, Y0)
    X, Y, _ = affine.psi(S, np.zeros((6, n)))
    assert_close(X, np.zeros((6, n, n)), ROUND_TRIP_ATOL)
    assert_close(Y, Y0, ROUND_TRIP_ATOL)


def test_identity_maps_to_zero_parameters():
    X, Y, b = affine.psi(np.eye(3), np.zeros(3))
    assert_close(X, np.zeros((3, 3)), HAND_ATOL)
    assert_close(Y, np.zeros((3, 3)), HAND_ATOL)


@pytest.mark.parametrize(
    "A",
    [np.diag([1.0, 1.0, -1.0]), np.diag([2.0, -0.5, 1.0]), np.diag([1.0, 0.0, 1.0]),
     np.zeros((3, 3)), np.diag([-1.0, 1.0]), np.diag([0.0, 3.0])],
    ids=["reflection", "negative_det", "singular", "zero", "reflection_2d", "singular_2d"],
)
def test_psi_rejects_nonpositive_det(A):
    n = A.shape[0]
    expect_value_error(affine.psi, (A, np.zeros(n)), must_contain="det")
    batch = np.stack([np.eye(n), A])
    expect_value_error(affine.psi, (batch, np.zeros((2, n))), must_contain="det")


# --- blend and interpolate -------------------------------------------------------------------


@sizes
@shapes
def test_blend_with_one_hot_weights_reproduces_the_map(rng, n, shape):
    k = 4
    A = random_gl(rng, shape + (k,), n)
    b = rng.normal(size=shape + (k, n))
    for j in range(k):
        weights = np.zeros(shape + (k,))
        weights[..., j] = 1.0
        A_out, b_out = affine.blend(A, b, weights)
        assert A_out.shape == shape + (n, n) and b_out.shape == shape + (n,)
        assert_close(A_out, A[..., j, :, :], BLEND_ATOL)
        assert_close(b_out, b[..., j, :], BLEND_ATOL)


@sizes
@shapes
def test_blend_matches_parameter_space_sum(rng, n, shape):
    k = 3
    A = random_gl(rng, shape + (k,), n)
    b = rng.normal(size=shape + (k, n))
    weights = rng.uniform(-0.5, 1.5, size=shape + (k,))
    params = [scipy_psi(a) for a in A.reshape(-1, n, n)]
    X = np.stack([x for x, _ in params]).reshape(A.shape)
    Y = np.stack([y for _, y in params]).reshape(A.shape)
    X_sum = np.einsum("...k,...kij->...ij", weights, X)
    Y_sum = np.einsum("...k,...kij->...ij", weights, Y)
    expected_A = map_matrices(scipy.linalg.expm, X_sum) @ map_matrices(scipy.linalg.expm, Y_sum)
    expected_b = np.einsum("...k,...ki->...i", weights, b)
    A_out, b_out = affine.blend(A, b, weights)
    assert_close(A_out, expected_A, LOGM_ATOL)
    assert_close(b_out, expected_b, BLEND_ATOL)


@sizes
@shapes
def test_blend_of_identity_and_a_map_is_interpolation(rng, n, shape):
    A, b = affine_maps(rng, shape, n)
    for t in (0.0, 0.3, 1.0, 1.7, -0.4):
        maps = np.stack([eye(shape, n), A], axis=-3)
        translations = np.stack([np.zeros(shape + (n,)), b], axis=-2)
        weights = np.broadcast_to([1.0 - t, t], shape + (2,))
        A_blend, b_blend = affine.blend(maps, translations, weights)
        A_int, b_int = affine.interpolate(A, b, t)
        assert_close(A_blend, A_int, BLEND_ATOL, f"t={t}")
        assert_close(b_blend, b_int, BLEND_ATOL, f"t={t}")


@sizes
@shapes
def test_interpolate_endpoints(rng, n, shape):
    A, b = affine_maps(rng, shape, n)
    A0, b0 = affine.interpolate(A, b, 0.0)
    assert_close(A0, eye(shape, n), ROUND_TRIP_ATOL)
    assert_close(b0, np.zeros(shape + (n,)), 0.0)
    A1, b1 = affine.interpolate(A, b, 1.0)
    assert_close(A1, A, ROUND_TRIP_ATOL)
    assert_close(b1, b, ROUND_TRIP_ATOL)


@sizes
@shapes
def test_interpolate_matches_expm_of_scaled_parameters(rng, n, shape):
    A, b = affine_maps(rng, shape, n)
    t = float(rng.uniform(-1, 2))
    params = [scipy_psi(a) for a in A.reshape(-1, n, n)]
    expected = np.stack(
        [scipy.linalg.expm(t * x) @ scipy.linalg.expm(t * y) for x, y in params]
    ).reshape(A.shape)
    A_t, b_t = affine.interpolate(A, b, t)
    assert_close(A_t, expected, LOGM_ATOL)
    assert_close(b_t, t * b, ROUND_TRIP_ATOL)


@sizes
@shapes
def test_interpolate_with_per_element_times(rng, n, shape):
    A, b = affine_maps(rng, shape, n)
    t = rng.uniform(-1, 2, size=shape)
    A_t, b_t = affine.interpolate(A, b, t)
    assert A_t.shape == shape + (n, n)
    flat_A, flat_b, flat_t = A.reshape(-1, n, n), b.reshape(-1, n), np.reshape(t, -1)
    for i in range(flat_A.shape[0]):
        A_i, b_i = affine.interpolate(flat_A[i], flat_b[i], float(flat_t[i]))
        assert_close(A_t.reshape(-1, n, n)[i], A_i, ROUND_TRIP_ATOL)
        assert_close(b_t.reshape(-1, n)[i], b_i, ROUND_TRIP_ATOL)


def test_interpolate_rotation_turns_uniformly():
    # A quarter turn about z interpolated at t turns by t * 90 degrees: no shear, no shrink.
    A = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    t = 0.5
    A_t, _ = affine.interpolate(A, np.zeros(3), t)
    c, s = np.cos(t * np.pi / 2), np.sin(t * np.pi / 2)
    assert_close(A_t, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), ROUND_TRIP_ATOL)


# --- split_stretch ---------------------------------------------------------------------------


@sizes
@shapes
def test_split_stretch_recomposes_and_is_traceless(rng, n, shape):
    Y = random_symmetric(rng, shape, n)
    scale, stretch = affine.split_stretch(Y)
    assert np.shape(scale) == shape
    assert stretch.shape == shape + (n, n)
    recomposed = np.asarray(scale)[..., None, None] * np.eye(n) + stretch
    assert_close(recomposed, Y, ARITH_ATOL)
    assert_close(np.trace(stretch, axis1=-2, axis2=-1), np.zeros(shape), ARITH_ATOL)
    assert_close(stretch, transpose(stretch), HAND_ATOL)


@sizes
def test_split_stretch_of_pure_scale(n):
    scale, stretch = affine.split_stretch(0.7 * np.eye(n))
    assert float(scale) == pytest.approx(0.7, abs=HAND_ATOL)
    assert_close(stretch, np.zeros((n, n)), HAND_ATOL)


# --- homogeneous matrices --------------------------------------------------------------------


@sizes
@shapes
def test_to_matrix_layout_and_round_trip(rng, n, shape):
    A, b = affine_maps(rng, shape, n)
    M = affine.to_matrix(A, b)
    assert M.shape == shape + (n + 1, n + 1)
    assert_close(M[..., :n, :n], A, 0.0)
    assert_close(M[..., :n, n], b, 0.0)
    bottom = np.zeros(shape + (n + 1,))
    bottom[..., n] = 1.0
    assert_close(M[..., n, :], bottom, 0.0)
    A2, b2 = affine.from_matrix(M)
    assert_close(A2, A, 0.0)
    assert_close(b2, b, 0.0)


@sizes
def test_to_matrix_composes_affine_maps(rng, n):
    A1, A2 = random_gl(rng, (2,), n)
    b1, b2 = rng.normal(size=(2, n))
    product = affine.to_matrix(A1, b1) @ affine.to_matrix(A2, b2)
    assert_close(product, affine.to_matrix(A1 @ A2, A1 @ b2 + b1), ARITH_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "func, args, digit, bad",
    [
        (affine.psi, (np.eye(3), np.zeros(2)), "3", (1,)),
        (affine.psi, (np.eye(2), np.zeros(4)), "2", (1,)),
        (affine.psi, (np.eye(4), np.zeros(4)), "3", None),
        (affine.phi, (np.zeros((3, 3)), np.zeros((2, 2)), np.zeros(3)), "3", (1,)),
        (affine.phi, (np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(2)), "3", (2,)),
        (affine.interpolate, (np.eye(3), np.zeros(4), 0.5), "3", (1,)),
        (affine.split_stretch, (np.zeros((4, 5)),), "3", None),
        (affine.to_matrix, (np.eye(3), np.zeros(2)), "3", (1,)),
        (affine.from_matrix, (np.zeros((2, 5)),), "4", None),
    ],
    ids=lambda p: getattr(p, "__name__", None),
)
def test_wrong_shape_raises_value_error_naming_the_shape(func, args, digit, bad):
    expect_shape_error(func, args, digit, bad=bad)


def test_blend_rejects_mismatched_weights(rng):
    A = random_gl(rng, (3,), 3)
    b = np.zeros((3, 3))
    expect_value_error(affine.blend, (A, b, np.ones(2) / 2))
    expect_value_error(affine.blend, (A, np.zeros((2, 3)), np.ones(3) / 3))


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    A = np.eye(3)
    A[0, 1] = bad_value
    v = np.array([0.0, bad_value, 0.0])
    expect_value_error(affine.psi, (A, np.zeros(3)))
    expect_value_error(affine.psi, (np.eye(3), v))
    expect_value_error(affine.phi, (np.zeros((3, 3)), A, np.zeros(3)))
    expect_value_error(affine.blend, (A[None], np.zeros((1, 3)), np.ones(1)))
    expect_value_error(affine.blend, (np.eye(3)[None], np.zeros((1, 3)), np.array([bad_value])))
    expect_value_error(affine.interpolate, (np.eye(3), np.zeros(3), bad_value))
    expect_value_error(affine.split_stretch, (A,))
