"""core.polar: A = R S with R a proper rotation and S symmetric (SPD when det A > 0).

Oracle: scipy.linalg.polar (A = U P) for det A > 0; for det A < 0 the defining properties."""

import itertools

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from scipy.spatial.transform import Rotation

from core import polar
from sampling import (
    BATCH_SHAPES, HAND_ATOL, ROUND_TRIP_ATOL, assert_close, expect_square_error,
    expect_value_error, map_matrices, random_gl, random_orthogonal, random_spd, shape_id,
    spd_from_eigen,
)

# Orthogonality, det and symmetry of SVD-built factors of matrices with condition <= 4:
# a few roundings of O(1) numbers.
FACTOR_ATOL = 1e-13
# scipy.linalg.polar is itself SVD-based; both sides err by ~cond * eps.
SCIPY_POLAR_ATOL = 1e-12

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
sizes = pytest.mark.parametrize("n", [2, 3])
signs = pytest.mark.parametrize("det_sign", [1.0, -1.0], ids=["det_pos", "det_neg"])


def check_factors(A, R, S, n):
    shape = A.shape[:-2]
    assert R.shape == A.shape and S.shape == A.shape
    eye = np.broadcast_to(np.eye(n), A.shape)
    assert_close(R @ S, A, ROUND_TRIP_ATOL, "A != R S")
    assert_close(np.swapaxes(R, -1, -2) @ R, eye, FACTOR_ATOL, "R not orthogonal")
    assert_close(np.linalg.det(R), np.ones(shape), FACTOR_ATOL, "R not proper")
    assert_close(S, np.swapaxes(S, -1, -2), FACTOR_ATOL, "S not symmetric")


@signs
@sizes
@shapes
def test_factors_have_the_defining_properties(rng, det_sign, n, shape):
    A = random_gl(rng, shape, n, det_sign=det_sign)
    R, S = polar.decompose(A)
    check_factors(A, R, S, n)
    if det_sign > 0:
        assert np.all(np.linalg.eigvalsh(S) > 0)


@sizes
@shapes
def test_matches_scipy_polar_for_positive_det(rng, n, shape):
    A = random_gl(rng, shape, n)
    R, S = polar.decompose(A)
    expected_R = map_matrices(lambda a: scipy.linalg.polar(a, side="right")[0], A)
    expected_S = map_matrices(lambda a: scipy.linalg.polar(a, side="right")[1], A)
    assert_close(R, expected_R, SCIPY_POLAR_ATOL)
    assert_close(S, expected_S, SCIPY_POLAR_ATOL)


@sizes
def test_known_factors_are_recovered(rng, n):
    # Build A from a chosen rotation and SPD stretch, including repeated singular values.
    R0 = random_orthogonal(rng, (5,), n)
    Q = random_orthogonal(rng, (5,), n)
    lam = np.array([[0.5, 2.0, 1.3], [1.0, 1.0, 1.0], [2.0, 2.0, 0.5], [0.7, 0.7, 0.7],
                    [3.0, 0.4, 3.0]])[:, :n]
    S0 = spd_from_eigen(Q, lam)
    R, S = polar.decompose(R0 @ S0)
    assert_close(R, R0, ROUND_TRIP_ATOL)
    assert_close(S, S0, ROUND_TRIP_ATOL)


@sizes
def test_rotation_and_spd_inputs_are_fixed_points(rng, n):
    R0 = random_orthogonal(rng, (4,), n)
    R, S = polar.decompose(R0)
    assert_close(R, R0, ROUND_TRIP_ATOL)
    assert_close(S, np.broadcast_to(np.eye(n), S.shape), ROUND_TRIP_ATOL)
    S0 = random_spd(rng, (4,), n)
    R, S = polar.decompose(S0)
    assert_close(R, np.broadcast_to(np.eye(n), R.shape), ROUND_TRIP_ATOL)
    assert_close(S, S0, ROUND_TRIP_ATOL)


@sizes
def test_identity(n):
    R, S = polar.decompose(np.eye(n))
    assert_close(R, np.eye(n), HAND_ATOL)
    assert_close(S, np.eye(n), HAND_ATOL)


def test_half_turn_rotation_stays_proper():
    # A half turn has two eigenvalues -1: a sign-fixing bug would "correct" it to a reflection.
    R0 = np.diag([1.0, -1.0, -1.0])
    R, S = polar.decompose(R0 @ np.diag([2.0, 0.5, 1.5]))
    assert_close(R, R0, ROUND_TRIP_ATOL)
    assert_close(S, np.diag([2.0, 0.5, 1.5]), ROUND_TRIP_ATOL)


@sizes
def test_reflections_give_proper_rotations(n):
    A = np.diag([1.0] * (n - 1) + [-1.0])
    R, S = polar.decompose(A)
    check_factors(A, R, S, n)


def test_mixed_sign_batch(rng):
    A = np.concatenate([random_gl(rng, (4,), 3), random_gl(rng, (4,), 3, det_sign=-1.0)])
    R, S = polar.decompose(A)
    check_factors(A, R, S, 3)
    assert np.all(np.linalg.eigvalsh(S[:4]) > 0)


# --- nearest rotation when det A < 0 -----------------------------------------------------------
#
# With det A < 0 no proper rotation gives an SPD stretch, and A = R S, R proper, S symmetric has
# several solutions (negate any one singular direction). The one users rely on is the rotation
# nearest to A in the Frobenius norm: it negates the direction of the smallest singular value.


def nearest_rotation_by_enumeration(A):
    """argmin over proper rotations of |A - R|_F, found by trying every sign pattern D in
    U D V^T with det +1 (the minimiser is among them) and keeping the closest one."""
    U, _, Vt = np.linalg.svd(A)
    n = A.shape[-1]
    best, best_dist = None, np.inf
    for signs in itertools.product([1.0, -1.0], repeat=n):
        R = (U * np.array(signs)) @ Vt
        if np.linalg.det(R) < 0:
            continue
        dist = np.linalg.norm(A - R)
        if dist < best_dist:
            best, best_dist = R, dist
    return best


def nearest_rotation_by_optimisation(A, rng, starts=6):
    """The same minimiser found by scipy.optimize over rotation vectors, from random starts:
    shares nothing with an SVD."""
    def distance(omega):
        return np.sum((A - Rotation.from_rotvec(omega).as_matrix()) ** 2)

    results = [scipy.optimize.minimize(distance, rng.normal(size=3), method="BFGS",
                                       options={"gtol": 1e-12})
               for _ in range(starts)]
    best = min(results, key=lambda r: r.fun)
    return Rotation.from_rotvec(best.x).as_matrix()


def test_nearest_rotation_of_a_mirrored_diagonal_by_hand():
    # diag(2, 1, -0.5): the rotation nearest to it is the identity (|A - I|_F^2 = 3.25; negating
    # the largest direction instead, diag(-1, 1, -1), is at 11.25); the stretch keeps the sign.
    A = np.diag([2.0, 1.0, -0.5])
    R, S = polar.decompose(A)
    assert_close(R, np.eye(3), HAND_ATOL)
    assert_close(S, A, HAND_ATOL)
    R, sigma, V = polar.decompose_spectral(A)
    assert_close(R, np.eye(3), HAND_ATOL)
    # Documented: singular values in decreasing order, the smallest negated when det A < 0.
    assert_close(sigma, np.array([2.0, 1.0, -0.5]), HAND_ATOL)
    assert_close((V * sigma) @ V.T, A, HAND_ATOL)


def test_nearest_rotation_of_a_mirrored_diagonal_2d():
    A = np.diag([2.0, -0.5])
    R, S = polar.decompose(A)
    assert_close(R, np.eye(2), HAND_ATOL)
    assert_close(S, A, HAND_ATOL)


@pytest.mark.parametrize("n", [2, 3, 4])
@shapes
def test_rotation_is_the_nearest_one_when_det_is_negative(rng, n, shape):
    A = random_gl(rng, shape, n, det_sign=-1.0)
    expected = map_matrices(nearest_rotation_by_enumeration, A)
    R, S = polar.decompose(A)
    assert_close(R, expected, FACTOR_ATOL)
    R2, sigma, V = polar.decompose_spectral(A)
    assert_close(R2, expected, FACTOR_ATOL)
    # The negated singular value is the smallest one, last, and the others stay positive.
    magnitudes = np.abs(sigma)
    assert np.all(np.diff(magnitudes, axis=-1) <= 0), "singular values not in decreasing order"
    assert np.all(sigma[..., -1] < 0) and np.all(sigma[..., :-1] > 0)
    assert_close(R2 @ (V * sigma[..., None, :]) @ np.swapaxes(V, -1, -2), A, ROUND_TRIP_ATOL)


def test_rotation_is_the_nearest_one_by_optimisation(rng):
    # BFGS on |A - exp(omega)|_F^2 converges to ~1e-8 in omega; the minimiser is isolated
    # (condition of A <= 4, distinct singular values), so 1e-6 still tells the right rotation
    # from any other sign choice, which is O(1) away.
    A = random_gl(rng, (4,), 3, det_sign=-1.0)
    R, _ = polar.decompose(A)
    for a, r in zip(A, R):
        assert_close(r, nearest_rotation_by_optimisation(a, rng), 1e-6)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("bad", [np.zeros((4, 5)), np.zeros(3), np.zeros((2, 3))],
                         ids=["4x5", "vector", "2x3"])
def test_non_square_input_raises(bad):
    expect_square_error(polar.decompose, bad)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    A = np.eye(3)
    A[2, 1] = bad_value
    expect_value_error(polar.decompose, (A,))
