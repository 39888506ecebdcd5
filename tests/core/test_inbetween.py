"""core.inbetween: transform in-betweens (split, path, to_channels, timing, unwrap_rotations).

Oracles: the SE(3) screw ``G0 exp(t xi)`` (se3.exp of the twist the keys were built from, or
se3.log of the keys with the turn as reference) for the "screw" path, which core.inbetween
computes with dual quaternions; scipy rotations and expm for the keys; hand-computed turns."""

import numpy as np
import pytest
import scipy.linalg

from core import inbetween, se3
from sampling import (
    ROUND_TRIP_ATOL, assert_close, expect_value_error, random_spd, random_symmetric, rigid,
    rotation_angle, rotation_matrices, scipy_rotvec_to_matrix, unit_vectors,
)

# Keys are O(1) in rotation, stretch and translation (up to ~5); the path composes a polar
# split, a dual quaternion ScLERP (or an SE(3) exp) and a symmetric exp: a few round trips'
# worth of rounding. A wrong turn branch, axis or timing errs by O(1).
PATH_ATOL = 10 * ROUND_TRIP_ATOL
# Endpoints: t = 0 and t = 1 must give the keys back, through the same chain of round trips.
ENDPOINT_ATOL = PATH_ATOL

TIMES = np.linspace(0.0, 1.0, 9)


def affine_key(R, b, Y):
    """The 4x4 key [R exp(Y) | b]."""
    M = rigid(R, b)
    M[:3, :3] = R @ scipy.linalg.expm(Y)
    return M


def keys_from_twist(rng, xi, stretch=True):
    """Keys M0 = [G0 S0], M1 = [G0 exp(xi) S1] and the screw oracle t -> M(t) that moves the
    rigid part along G0 exp(t xi) and the stretch log-linearly."""
    G0 = rigid(rotation_matrices(rng, "generic", ()), rng.normal(size=3))
    G1 = G0 @ se3.exp(xi)
    Y0 = random_symmetric(rng, (), 3, scale=0.3) if stretch else np.zeros((3, 3))
    Y1 = random_symmetric(rng, (), 3, scale=0.3) if stretch else np.zeros((3, 3))
    M0 = affine_key(G0[:3, :3], G0[:3, 3], Y0)
    M1 = affine_key(G1[:3, :3], G1[:3, 3], Y1)

    def oracle(t):
        out = []
        for ti in np.atleast_1d(t):
            G = G0 @ se3.exp(ti * np.asarray(xi))
            out.append(affine_key(G[:3, :3], G[:3, 3], (1 - ti) * Y0 + ti * Y1))
        return np.stack(out)

    return M0, M1, oracle


# Screws named by their turn: the rotation vector is spin * pi * u, the slide v.
SCREWS = {
    "90": (0.5, [0.3, -0.2, 0.5]),
    "179": (179 / 180, [0.0, 1.0, 0.0]),
    "270": (1.5, [0.4, 0.1, -0.3]),
    "minus_270": (-1.5, [1.0, 0.5, 0.2]),
    "450": (2.5, [0.2, 0.2, 0.2]),
    "630": (3.5, [-0.5, 0.0, 1.0]),
}


@pytest.mark.parametrize("name", SCREWS)
def test_screw_path_equals_the_se3_screw(rng, name):
    # The keys' turn (from unwrap_rotations in the add-on) is given as turn_reference; the path
    # then turns by exactly that much, the location on the same screw.
    spin, v = SCREWS[name]
    u = unit_vectors(rng, ())
    xi = np.r_[spin * np.pi * u, v]
    M0, M1, oracle = keys_from_twist(rng, xi)
    reference = xi[:3] + rng.normal(scale=0.1, size=3)
    M = inbetween.path(M0, M1, TIMES, "screw", turn_reference=reference)
    assert M.shape == (len(TIMES), 4, 4)
    assert_close(M, oracle(TIMES), PATH_ATOL)


@pytest.mark.parametrize("name", SCREWS)
def test_screw_path_equals_se3_log_of_the_keys(rng, name):
    # The same with the oracle read from the keys alone: G0 exp(t log(G0^-1 G1)), the log on
    # the branch nearest the turn reference.
    spin, v = SCREWS[name]
    u = unit_vectors(rng, ())
    M0, M1, _ = keys_from_twist(rng, np.r_[spin * np.pi * u, v], stretch=False)
    reference = spin * np.pi * u
    xi = se3.log(se3.inverse(M0) @ M1, reference=reference)
    expected = M0 @ se3.exp(TIMES[:, None] * xi)
    assert_close(inbetween.path(M0, M1, TIMES, "screw", reference), expected, PATH_ATOL)


def test_screw_path_without_reference_takes_the_short_turn(rng):
    u = unit_vectors(rng, ())
    M0, M1, _ = keys_from_twist(rng, np.r_[1.5 * np.pi * u, 0.2, 0.0, 0.4], stretch=False)
    M = inbetween.path(M0, M1, TIMES)
    # 270 degrees without a reference is -90 degrees: the middle is 45 degrees from each key.
    mid = np.swapaxes(M0[:3, :3], -1, -2) @ M[4, :3, :3]
    assert rotation_angle(mid) == pytest.approx(np.pi / 4, abs=PATH_ATOL)
    xi = se3.log(se3.inverse(M0) @ M1)
    assert_close(M, M0 @ se3.exp(TIMES[:, None] * xi), PATH_ATOL)


def test_270_degree_keys_stay_270_degrees(rng):
    u = unit_vectors(rng, ())
    M0, M1, _ = keys_from_twist(rng, np.r_[1.5 * np.pi * u, 0.0, 0.0, 0.0], stretch=False)
    M = inbetween.path(M0, M1, [1 / 3, 2 / 3], turn_reference=1.5 * np.pi * u)
    rel = np.swapaxes(M0[:3, :3], -1, -2) @ M[:, :3, :3]
    # A third of 270 degrees is 90 about u, two thirds 180 (not -30 and -60).
    assert_close(rel[0], scipy_rotvec_to_matrix(0.5 * np.pi * u), PATH_ATOL)
    assert_close(rotation_angle(rel[1]), np.pi, PATH_ATOL)


@pytest.mark.parametrize("turns", [1, 2])
def test_whole_turn_screw_along_its_axis_keeps_its_turns(rng, turns):
    # A 360 or 720 degree spin with a slide along the spin axis is a screw (the axis through
    # the origin of the first key): it stays `turns` turns and the location slides straight.
    u = unit_vectors(rng, ())
    xi = np.r_[2 * np.pi * turns * u, 1.5 * u]
    M0, M1, oracle = keys_from_twist(rng, xi)
    t = np.linspace(0.0, 1.0, 17)
    M = inbetween.path(M0, M1, t, "screw", turn_reference=xi[:3])
    assert_close(M, oracle(t), PATH_ATOL)
    # A quarter of the way a 720 degree spin is a half turn, not the identity.
    rel = inbetween.split(M0)[0].T @ inbetween.split(M[4])[0]
    assert_close(rotation_angle(rel), np.pi if turns == 2 else np.pi / 2, PATH_ATOL)


@pytest.mark.parametrize("turns", [1, 2])
def test_whole_turns_with_a_sideways_move_move_straight(rng, turns):
    # Documented special case: no screw axis exists, the location moves linearly while the
    # rotation keeps its turns, as in "logexp".
    u = unit_vectors(rng, ())
    R0 = rotation_matrices(rng, "generic", ())
    b0, b1 = rng.normal(size=(2, 3))
    M0, M1 = rigid(R0, b0), rigid(R0, b1)
    omega = 2 * np.pi * turns * u
    M = inbetween.path(M0, M1, TIMES, "screw", turn_reference=omega)
    assert_close(M[:, :3, 3], (1 - TIMES)[:, None] * b0 + TIMES[:, None] * b1, PATH_ATOL)
    expected_R = R0 @ scipy_rotvec_to_matrix(TIMES[:, None] * omega)
    assert_close(M[:, :3, :3], expected_R, PATH_ATOL)
    assert_close(M, inbetween.path(M0, M1, TIMES, "logexp", turn_reference=omega), PATH_ATOL)


@pytest.mark.parametrize("method", inbetween.METHODS)
@pytest.mark.parametrize("spin", [0.0, 0.7, 1.5, 2.0, 4.0])
def test_endpoints_are_the_keys(rng, method, spin):
    u = unit_vectors(rng, ())
    M0, M1, _ = keys_from_twist(rng, np.r_[spin * np.pi * u, rng.normal(size=3)])
    M = inbetween.path(M0, M1, [0.0, 1.0], method, turn_reference=spin * np.pi * u)
    assert_close(M[0], M0, ENDPOINT_ATOL)
    assert_close(M[1], M1, ENDPOINT_ATOL)


def test_logexp_moves_the_location_linearly_and_turns_like_the_screw(rng):
    u = unit_vectors(rng, ())
    M0, M1, _ = keys_from_twist(rng, np.r_[1.5 * np.pi * u, 1.0, -2.0, 0.5])
    reference = 1.5 * np.pi * u
    M = inbetween.path(M0, M1, TIMES, "logexp", turn_reference=reference)
    screw = inbetween.path(M0, M1, TIMES, "screw", turn_reference=reference)
    assert_close(M[:, :3, 3], (1 - TIMES)[:, None] * M0[:3, 3] + TIMES[:, None] * M1[:3, 3],
                 PATH_ATOL)
    assert_close(M[:, :3, :3], screw[:, :3, :3], PATH_ATOL)


def test_stretch_moves_log_linearly():
    # A scale of 1 -> 4 passes 2 at the middle (log-linear), not 2.5.
    M1 = np.diag([4.0, 4.0, 1.0, 1.0])
    M = inbetween.path(np.eye(4), M1, [0.5])
    assert_close(M[0], np.diag([2.0, 2.0, 1.0, 1.0]), PATH_ATOL)


def test_path_rejects_an_unknown_method():
    expect_value_error(inbetween.path, (np.eye(4), np.eye(4), [0.5], "linear"),
                       must_contain="screw")


# --- split and to_channels ------------------------------------------------------------------


def test_split_recovers_rotation_stretch_and_translation(rng):
    R = rotation_matrices(rng, "generic", ())
    S = random_spd(rng, (), 3)
    b = rng.normal(size=3)
    M = rigid(R, b)
    M[:3, :3] = R @ S
    R_out, Y, b_out = inbetween.split(M)
    assert_close(R_out, R, PATH_ATOL)
    assert_close(scipy.linalg.expm(Y), S, PATH_ATOL)
    assert_close(Y, Y.T, 1e-15)  # symmetric to rounding of an eigen-recombination
    assert_close(b_out, b, 0.0)


@pytest.mark.parametrize("diag", [[1.0, 1.0, -1.0], [1.0, 0.0, 1.0]], ids=["mirror", "zero"])
def test_split_rejects_a_mirror_or_a_zero_scale(diag):
    M = np.diag(diag + [1.0])
    expect_value_error(inbetween.split, (M,), must_contain="scale")
    expect_value_error(inbetween.path, (np.eye(4), M, [0.5]), must_contain="scale")


def test_to_channels_reads_location_rotation_scale(rng):
    R = rotation_matrices(rng, "generic", (4,))
    s = rng.uniform(0.5, 2.0, size=(4, 3))
    b = rng.normal(size=(4, 3))
    M = rigid(R, b)
    M[:, :3, :3] = R * s[:, None, :]  # T R diag(s)
    loc, rot, scale, shear = inbetween.to_channels(M)
    assert_close(loc, b, 0.0)
    assert_close(rot, R, PATH_ATOL)
    assert_close(scale, s, PATH_ATOL)
    assert_close(shear, np.zeros(4), PATH_ATOL)


def test_to_channels_reports_shear():
    M = np.eye(4)
    M[0, 1] = 0.5  # a shear: the polar stretch has an off-diagonal entry
    *_, shear = inbetween.to_channels(M)
    assert shear > 0.1


def test_channel_keys_give_a_path_the_channels_hold(rng):
    # Keys set from Blender channels (T R diag(s)) with a turn and a non-uniform scale change:
    # the stretch moves log-linearly between diagonal matrices, so every in-between is again
    # T R diag(s) and the channels rebuild it exactly (no shear is dropped).
    def channel_key(rotvec, scale, location):
        M = rigid(scipy_rotvec_to_matrix(rotvec), location)
        M[:3, :3] = M[:3, :3] * np.asarray(scale)
        return M

    M0 = channel_key([0.2, -0.1, 0.3], [1.0, 3.0, 0.5], [0.0, 1.0, 2.0])
    M1 = channel_key([0.0, 0.0, 2.6], [3.0, 1.0, 2.0], [1.0, -1.0, 0.0])
    M = inbetween.path(M0, M1, TIMES)
    loc, rot, scale, shear = inbetween.to_channels(M)
    assert_close(shear, np.zeros(len(TIMES)), PATH_ATOL)
    rebuilt = rigid(rot, loc)
    rebuilt[:, :3, :3] = rot * scale[:, None, :]
    assert_close(rebuilt, M, PATH_ATOL)
    # Log-linear scale: the middle of 1 -> 3 is sqrt(3).
    assert_close(scale[4], np.sqrt([3.0, 3.0, 1.0]), PATH_ATOL)


# --- timing ---------------------------------------------------------------------------------


def test_timing_linear_and_ease():
    t = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    assert_close(inbetween.timing(t), t, 0.0)
    # smoothstep 3t^2 - 2t^3, exact in binary at these t.
    assert_close(inbetween.timing(t, "ease"), np.array([0.0, 0.15625, 0.5, 0.84375, 1.0]), 0.0)
    # Slow in, slow out: the slope at the ends is zero (finite difference of size h ~ h^2).
    h = 1e-6
    assert inbetween.timing(h, "ease") < 1e-11
    assert 1.0 - inbetween.timing(1.0 - h, "ease") < 1e-11


def test_timing_rejects_an_unknown_mode():
    expect_value_error(inbetween.timing, (0.5, "bezier"), must_contain="ease")


# --- unwrap_rotations -----------------------------------------------------------------------


@pytest.mark.parametrize("turn_deg", [270.0, -270.0, 720.0, 1000.0])
def test_unwrap_rotations_counts_the_whole_track(rng, turn_deg):
    # A densely sampled spin (steps of at most 30 degrees) about u from a tilted start R0.
    u = unit_vectors(rng, ())
    R0 = rotation_matrices(rng, "generic", ())
    angles = np.deg2rad(np.linspace(0.0, turn_deg, int(abs(turn_deg) / 30) + 2))
    track = R0 @ scipy_rotvec_to_matrix(angles[:, None] * u)
    omega = inbetween.unwrap_rotations(track)
    assert omega.shape == (len(angles), 3)
    # Branch offsets are 2 pi k u: the principal axis's rounding (~1e-15) times k <= 3.
    assert_close(omega, angles[:, None] * u, 1e-12)


def test_unwrap_rotations_of_one_sample_is_zero(rng):
    R = rotation_matrices(rng, "generic", (1,))
    assert_close(inbetween.unwrap_rotations(R), np.zeros((1, 3)), ROUND_TRIP_ATOL)


@pytest.mark.parametrize("shape", [(3, 3), (2, 2, 3, 3), (0, 3, 3)], ids=["single", "2d", "empty"])
def test_unwrap_rotations_rejects_other_shapes(shape):
    expect_value_error(inbetween.unwrap_rotations, (np.broadcast_to(np.eye(3), shape),),
                       must_contain="(k, 3, 3)")
