"""core.sym: exp of symmetric matrices, log of SPD matrices and real powers S**t.

Oracles: scipy.linalg.expm/logm/fractional_matrix_power and the diagonal case of course
section 13. Includes repeated and nearly repeated eigenvalues, where closed-form 3x3 eigen
solvers lose accuracy.

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest
import scipy.linalg

from core import sym
from sampling import (
    BATCH_SHAPES, EXPM_ATOL, HAND_ATOL, ROUND_TRIP_ATOL, assert_close, expect_square_error,
    expect_value_error, eye, map_matrices, random_orthogonal, random_spd, random_symmetric,
    shape_id, spd_from_eigen,
)

# scipy.linalg.fractional_matrix_power agrees with an eigendecomposition to ~1e-14 on these
# matrices (condition <= e^2, |t| <= 2, so |S**t| <= e^4); 1e-11 leaves room without hiding a
# wrong exponent (which errs at O(1)).
POWER_ATOL = 1e-11
# Symmetry of a computed result: built as Q f(L) Q^T, so the two triangles can differ only by
# rounding of the O(1) entries.
SYMMETRY_ATOL = 1e-13

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
sizes = pytest.mark.parametrize("n", [2, 3])


def special_symmetric(rng, n):
    """Symmetric matrices with repeated, nearly repeated and zero eigenvalues (count, n, n)."""
    Q = random_orthogonal(rng, (), n)
    spectra = [
        np.zeros(n),
        np.full(n, 0.7),
        np.full(n, -1.2),
        np.r_[0.4, 0.4, -0.9][:n],
        np.r_[0.4, 0.4 + 1e-9, -0.9][:n],
        np.r_[-0.3, 0.8, 0.8][:n],
        np.r_[-0.3, 0.8 - 1e-12, 0.8][:n],
        np.r_[1e-9, -1e-9, 0.0][:n],
    ]
    out = [spd_from_eigen(Q, lam) for lam in spectra]
    # Exactly diagonal inputs (eigenvectors are the axes; off-diagonals exactly zero).
    out += [np.diag(lam) for lam in spectra[3:6]]
    return np.stack(out)


# --- exp -------------------------------------------------------------------------------------


def test_exp_of_diagonal_is_elementwise():
    # Course section 13.
    a, b, c = 0.3, -1.1, 0.8
    assert_close(sym.exp(np.diag([a, b, c])), np.diag(np.exp([a, b, c])), HAND_ATOL)
    assert_close(sym.exp(np.diag([a, b])), np.diag(np.exp([a, b])), HAND_ATOL)


@sizes
def test_exp_matches_expm_on_repeated_eigenvalues(rng, n):
    Y = special_symmetric(rng, n)
    assert_close(sym.exp(Y), map_matrices(scipy.linalg.expm, Y), EXPM_ATOL)


@sizes
@shapes
def test_exp_is_symmetric_positive_definite(rng, n, shape):
    E = sym.exp(random_symmetric(rng, shape, n))
    assert_close(E, np.swapaxes(E, -1, -2), SYMMETRY_ATOL)
    assert np.all(np.linalg.eigvalsh(E) > 0)


# --- log -------------------------------------------------------------------------------------


@sizes
def test_round_trips_on_repeated_eigenvalues(rng, n):
    Y = special_symmetric(rng, n)
    assert_close(sym.log(sym.exp(Y)), Y, ROUND_TRIP_ATOL)
    S = map_matrices(scipy.linalg.expm, Y)
    assert_close(sym.log(S), Y, ROUND_TRIP_ATOL)


def test_log_of_identity_is_zero():
    assert_close(sym.log(np.eye(3)), np.zeros((3, 3)), HAND_ATOL)


@pytest.mark.parametrize(
    "S",
    [np.diag([1.0, -1.0, 2.0]), np.diag([1.0, 0.0, 2.0]), -np.eye(3), np.diag([-2.0, 0.5])],
    ids=["indefinite", "singular", "negative_definite", "indefinite_2x2"],
)
def test_log_rejects_matrices_that_are_not_positive_definite(S):
    expect_value_error(sym.log, (S,))
    expect_value_error(sym.log, (np.stack([np.eye(S.shape[0]), S]),))


# --- power -----------------------------------------------------------------------------------


@sizes
@shapes
def test_power_matches_fractional_matrix_power(rng, n, shape):
    S = random_spd(rng, shape, n)
    t = float(rng.uniform(-2, 2))
    expected = map_matrices(lambda s: np.real(scipy.linalg.fractional_matrix_power(s, t)), S)
    assert_close(sym.power(S, t), expected, POWER_ATOL)


@sizes
@shapes
def test_power_with_per_element_exponents(rng, n, shape):
    S = random_spd(rng, shape, n)
    t = rng.uniform(-2, 2, size=shape)
    flat_S = S.reshape(-1, n, n)
    flat_t = np.broadcast_to(t, shape).reshape(-1)
    expected = np.stack(
        [np.real(scipy.linalg.fractional_matrix_power(s, ti)) for s, ti in zip(flat_S, flat_t)]
    ).reshape(S.shape)
    assert_close(sym.power(S, t), expected, POWER_ATOL)


def test_power_broadcasts_exponents_against_the_batch(rng):
    S = random_spd(rng, (3, 1, 2), 3)
    t = np.array([0.25, -1.0])  # broadcasts against the batch (3, 1, 2) along its last axis
    result = sym.power(S, t)
    assert result.shape == (3, 1, 2, 3, 3)
    for j in range(2):
        assert_close(result[..., j, :, :], sym.power(S[..., j, :, :], t[j]), ROUND_TRIP_ATOL)


@sizes
@shapes
def test_square_root_squares_back(rng, n, shape):
    S = random_spd(rng, shape, n)
    root = sym.power(S, 0.5)
    assert_close(root @ root, S, ROUND_TRIP_ATOL)
    assert np.all(np.linalg.eigvalsh(root) > 0)


@sizes
def test_power_special_exponents(rng, n):
    S = random_spd(rng, (4,), n)
    assert_close(sym.power(S, 0.0), eye((4,), n), ROUND_TRIP_ATOL)
    assert_close(sym.power(S, 1.0), S, ROUND_TRIP_ATOL)
    assert_close(sym.power(S, -1.0), np.linalg.inv(S), ROUND_TRIP_ATOL)
    assert_close(sym.power(S, 2.0), S @ S, ROUND_TRIP_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize("func", [sym.exp, sym.log, lambda S: sym.power(S, 0.5)],
                         ids=["exp", "log", "power"])
@pytest.mark.parametrize("bad", [np.zeros((4, 5)), np.zeros(4), np.float64(1.0)],
                         ids=["4x5", "vector", "scalar"])
def test_non_square_input_raises(func, bad):
    expect_square_error(func, bad)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    S = np.eye(3)
    S[0, 0] = bad_value
    expect_value_error(sym.exp, (S,))
    expect_value_error(sym.log, (S,))
    expect_value_error(sym.power, (S, 0.5))
    expect_value_error(sym.power, (np.eye(3), bad_value))
