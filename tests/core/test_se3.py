"""core.se3: screw exp/log with xi = [omega, v] (rotation first) and the rigid inverse.

Oracles: hand-computed screws, the V formula and the course's conjugation identity (section 10).

The group axioms (exp/log round trips, inverse, composition, adjoint, exp = expm = Taylor
series, log = logm) are in test_group_axioms.py."""

import numpy as np
import pytest

from core import se3, so3
from sampling import (
    ANGLE_KINDS, BATCH_SHAPES, HAND_ATOL, ROUND_TRIP_ATOL, assert_close, expect_shape_error,
    expect_value_error, hat, rigid, rotation_vectors, scipy_rotvec_to_matrix, shape_id, twists,
    unit_vectors,
)

# Products and inverses of O(1) rigid matrices: a few roundings per entry.
GROUP_ATOL = 1e-13

shapes = pytest.mark.parametrize("shape", BATCH_SHAPES, ids=shape_id)
all_kinds = pytest.mark.parametrize("kind", ANGLE_KINDS)


# --- exp -------------------------------------------------------------------------------------


@all_kinds
def test_exp_structure(rng, kind):
    xi = twists(rng, kind, (5,))
    T = se3.exp(xi)
    assert_close(T[..., 3, :], np.broadcast_to([0.0, 0.0, 0.0, 1.0], (5, 4)), 0.0)
    assert_close(T[..., :3, :3], scipy_rotvec_to_matrix(xi[..., :3]), ROUND_TRIP_ATOL)


def test_exp_pure_translation_and_pure_rotation(rng):
    v = rng.normal(size=3)
    assert_close(se3.exp(np.concatenate([np.zeros(3), v])), rigid(np.eye(3), v), 0.0)
    omega = np.array([0.3, -1.1, 0.7])
    expected = rigid(scipy_rotvec_to_matrix(omega), np.zeros(3))
    assert_close(se3.exp(np.concatenate([omega, np.zeros(3)])), expected, ROUND_TRIP_ATOL)


def test_exp_half_turn_screw_by_hand():
    # A half turn about z with velocity v = (0, 0, 2) along the axis: pure screw, T moves
    # points by the rotation and a translation of 2 along z (V acts as identity on the axis).
    T = se3.exp([0.0, 0.0, np.pi, 0.0, 0.0, 2.0])
    expected = rigid(np.diag([-1.0, -1.0, 1.0]), [0.0, 0.0, 2.0])
    assert_close(T, expected, HAND_ATOL)


# --- log -------------------------------------------------------------------------------------


def test_log_of_identity_is_zero():
    assert_close(se3.log(np.eye(4)), np.zeros(6), 0.0)


@pytest.mark.parametrize(
    "bottom",
    [[0.0, 0.0, 0.0, 2.0], [1e-3, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]],
    ids=["scaled", "projective", "zero"],
)
def test_log_rejects_a_bad_bottom_row(bottom):
    T = rigid(scipy_rotvec_to_matrix([0.1, 0.2, 0.3]), [1.0, 2.0, 3.0])
    T[3] = bottom
    expect_value_error(se3.log, (T,))
    expect_value_error(se3.log, (np.stack([np.eye(4), T]),))


def test_log_rejects_a_reflection_block():
    T = rigid(np.diag([1.0, 1.0, -1.0]), [0.5, 0.0, 0.0])
    expect_value_error(se3.log, (T,))


# --- log with a reference: the turn branch --------------------------------------------------

# A branch pick is right or wrong by 2 pi: the branch offset inherits the rounding of the
# principal log (~1e-15 on O(1) twists), so 1e-12 catches any wrong branch or a translation
# that did not follow it.
BRANCH_ATOL = 1e-12


@pytest.mark.parametrize("spin, slide", [(1.5, [0.0, 0.0, 0.7]), (1.5, [0.4, -0.3, 0.2]),
                                         (-1.5, [1.0, 2.0, -0.5]), (2.5, [0.3, 0.1, -0.2])],
                         ids=["270_along_axis", "270_oblique", "minus_270", "450"])
def test_log_with_reference_picks_the_screw_branch(rng, spin, slide):
    # A screw of `spin` pi (270 degrees = 1.5 pi) about a random axis: the principal log reads
    # the short way round (-90 degrees); a reference near the long turn gives the long twist
    # back, its translation part on the same branch, and exp of it is still T.
    u = unit_vectors(rng, ())
    xi = np.concatenate([spin * np.pi * u, slide])
    T = se3.exp(xi)
    principal = se3.log(T)
    assert np.linalg.norm(principal[:3]) <= np.pi + ROUND_TRIP_ATOL
    reference = spin * np.pi * u + rng.normal(scale=0.2, size=3)
    result = se3.log(T, reference=reference)
    assert_close(result, xi, BRANCH_ATOL)
    assert_close(se3.exp(result), T, ROUND_TRIP_ATOL)


def test_log_with_reference_is_batched(rng):
    u = unit_vectors(rng, (3, 1, 2))
    xi = np.concatenate([1.5 * np.pi * u, rng.normal(size=(3, 1, 2, 3))], axis=-1)
    result = se3.log(se3.exp(xi), reference=1.4 * np.pi * u)
    assert_close(result, xi, BRANCH_ATOL)


def test_log_with_a_whole_turn_reference_raises():
    # A whole turn with a sideways move has no screw axis: say so instead of returning inf.
    T = rigid(np.eye(3), [1.0, 0.0, 0.0])
    expect_value_error(se3.log, (T, [0.0, 0.0, 2 * np.pi]), must_contain="turn")


# --- inverse and the group axioms ------------------------------------------------------------


# --- course identities ----------------------------------------------------------------------


@all_kinds
@shapes
def test_conjugating_a_translation_by_a_rotation(rng, kind, shape):
    # Course section 10: R_theta T_b R_-theta = T_{R_theta b}.
    omega = rotation_vectors(rng, kind, shape)
    b = rng.normal(size=shape + (3,))
    zero = np.zeros(shape + (3,))
    R_plus = se3.exp(np.concatenate([omega, zero], axis=-1))
    R_minus = se3.exp(np.concatenate([-omega, zero], axis=-1))
    T_b = se3.exp(np.concatenate([zero, b], axis=-1))
    rotated_b = np.einsum("...ij,...j->...i", so3.exp(omega), b)
    expected = se3.exp(np.concatenate([zero, rotated_b], axis=-1))
    assert_close(R_plus @ T_b @ R_minus, expected, ROUND_TRIP_ATOL)


def test_translation_part_uses_V(rng):
    # V v from the formula in the brief, with theta well away from 0 and pi.
    omega = np.array([0.4, -0.9, 1.3])
    v = rng.normal(size=3)
    th = np.linalg.norm(omega)
    K = hat(omega)
    V = np.eye(3) + (1 - np.cos(th)) / th**2 * K + (th - np.sin(th)) / th**3 * K @ K
    assert_close(se3.exp(np.concatenate([omega, v]))[:3, 3], V @ v, ROUND_TRIP_ATOL)


# --- bad input -------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "func, args, digit",
    [
        (se3.exp, (np.zeros(5),), "6"),
        (se3.exp, (np.zeros((2, 3)),), "6"),
        (se3.log, (np.eye(3),), "4"),
        (se3.log, (np.zeros(16),), "4"),
        (se3.inverse, (np.eye(3),), "4"),
        (se3.inverse, (np.zeros((5, 5)),), "4"),
    ],
    ids=lambda p: getattr(p, "__name__", None),
)
def test_wrong_shape_raises_value_error_naming_the_shape(func, args, digit):
    expect_shape_error(func, args, digit)


@pytest.mark.parametrize("bad_value", [np.nan, np.inf], ids=["nan", "inf"])
def test_non_finite_input_raises(bad_value):
    xi = np.zeros(6)
    xi[4] = bad_value
    T = np.eye(4)
    T[0, 3] = bad_value
    expect_value_error(se3.exp, (xi,))
    expect_value_error(se3.log, (T,))
    expect_value_error(se3.inverse, (T,))
