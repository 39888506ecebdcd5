"""core.so2: the 2D rotation exp(theta) and its angle log in (-pi, pi] (course sections 2, 14).

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest

from core import so2
from sampling import (
    BATCH_SHAPES, HAND_ATOL, ROUND_TRIP_ATOL, assert_close, assert_finite, expect_shape_error,
    expect_value_error, random_gl, shape_id,
)

# Orthogonality and det of exp(theta): a couple of roundings of O(1) numbers.
ORTHO_ATOL = 1e-14

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
ANGLE_KINDS_2D = ("generic", "zero", "near_zero", "near_pi")


def test_exp_by_hand():
    assert_close(so2.exp(np.pi / 2), np.array([[0.0, -1.0], [1.0, 0.0]]), HAND_ATOL)
    assert_close(so2.exp(0.0), np.eye(2), 0.0)


@shapes
def test_exp_is_a_proper_rotation(rng, shape):
    R = so2.exp(rng.uniform(-10, 10, size=shape))
    assert_close(np.swapaxes(R, -1, -2) @ R, np.broadcast_to(np.eye(2), R.shape), ORTHO_ATOL)
    assert_close(np.linalg.det(R), np.ones(shape), ORTHO_ATOL)


@shapes
def test_log_wraps_into_principal_interval(rng, shape):
    theta = rng.uniform(-20, 20, size=shape)
    result = so2.log(so2.exp(theta))
    assert np.all(result > -np.pi) and np.all(result <= np.pi)
    wrapped = np.angle(np.exp(1j * theta))
    # Away from the cut at +-pi the principal value is unique.
    assert_close(result, wrapped, ROUND_TRIP_ATOL)


@pytest.mark.parametrize("negative_zero", [False, True])
def test_log_of_half_turn_is_plus_pi(negative_zero):
    # (-pi, pi] is half-open: an exact half turn reads +pi, also when a zero carries a minus
    # sign (atan2(-0.0, -2) is -pi).
    z = -0.0 if negative_zero else 0.0
    R = np.array([[-1.0, z], [-z, -1.0]])
    assert so2.log(R) == pytest.approx(np.pi, abs=ROUND_TRIP_ATOL)
    assert so2.log(np.array([[-1.0, -z], [z, -1.0]])) == pytest.approx(np.pi, abs=ROUND_TRIP_ATOL)


def test_log_at_pi_from_exp():
    for theta in (np.pi, -np.pi):
        result = so2.log(so2.exp(theta))
        assert_finite(result)
        assert abs(abs(result) - np.pi) <= ROUND_TRIP_ATOL


@shapes
def test_log_of_a_general_map_reads_its_polar_rotation(rng, shape):
    # atan2(r10 - r01, r00 + r11) is the angle of the rotation part of
    # any 2x2 map with det > 0 (A = R S, S symmetric positive definite).
    A = random_gl(rng, shape, 2)
    U, _, Vt = np.linalg.svd(A)
    R = U @ Vt
    expected = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    assert_close(so2.log(A), expected, ROUND_TRIP_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args",
    [(np.eye(3),), (np.zeros(4),), (np.zeros((3, 1)),)],
    ids=["3x3", "vector", "3x1"],
)
def test_log_wrong_shape(args):
    expect_shape_error(so2.log, args, "2")


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    expect_value_error(so2.exp, (np.array([0.0, bad_value]),))
    R = np.eye(2)
    R[0, 1] = bad_value
    expect_value_error(so2.log, (R,))
