"""core.morph.consistent_twists: face rotations split into a turn about the component's main
axis and a remainder, both on branches that agree between neighbouring faces.

The scene is generated, not read from a mesh: a chain of faces whose rotations are a turn about
z (heavy faces, which fix the main axis) followed by faces that also tilt by nearly a half turn
about a horizontal axis. Their remainders are then rotations by pi - eps and pi + eps about the
same axis, whose principal logs point in opposite directions: only the branch step makes
neighbours agree. A global rotation and random tilts make every seed a different scene."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core import morph
from sampling import ROUND_TRIP_ATOL, assert_close, rotation_angle, scipy_rotvec_to_matrix

# The rotations are rebuilt from (phi, axis, psi) through two exponentials of O(pi) vectors;
# log near a half turn loses a little (the axis comes from a symmetric part), so allow 100x a
# plain round trip. A wrong split errs by O(1).
REBUILD_ATOL = 100 * ROUND_TRIP_ATOL
# Neighbouring faces differ by at most ~0.1 rad here; their parameters on consistent branches
# differ by about as much, while a branch jump is ~2 pi away. 1e-9 covers rounding only.
SLACK = 1e-9


def rot_z(angle):
    return scipy_rotvec_to_matrix(np.asarray(angle)[..., None] * np.array([0.0, 0.0, 1.0]))


def crossing_chain(rng, light=8, eps=0.02):
    """Face rotations (m, 3, 3), adjacency (m - 1, 2) of a chain, areas (m,).

    Faces 0 and 1 (area 100) turn about z by ~2.5 rad: they make z the main axis. Faces 2...
    turn a little about z and tilt about a horizontal axis by pi + eps_f, eps_f alternating in
    sign (|eps_f| in [eps/2, eps]), so the remainders straddle the half turn between every pair
    of light neighbours. Everything is conjugated by one random rotation G."""
    beta = np.r_[2.5, 2.45, 0.1 + 0.01 * rng.uniform(size=light).cumsum()]
    signs = np.where(np.arange(light) % 2 == 0, 1.0, -1.0)
    tilt = np.r_[0.0, 0.0, np.pi + signs * eps * rng.uniform(0.5, 1.0, size=light)]
    tilt_axis = np.array([np.cos(0.3), np.sin(0.3), 0.0])
    R = rot_z(beta) @ scipy_rotvec_to_matrix(tilt[:, None] * tilt_axis)
    G = scipy_rotvec_to_matrix(rng.normal(size=3))
    R = G @ R @ G.T
    m = len(R)
    adjacency = np.stack([np.arange(m - 1), np.arange(1, m)], axis=1)
    areas = np.r_[100.0, 100.0, np.ones(light)]
    return R, adjacency, areas


def face_rotations(phi, axes, psi, t):
    """The morph's face rotations at time t: R_a(t phi) exp(t psi)."""
    return scipy_rotvec_to_matrix(t * phi[:, None] * axes) @ scipy_rotvec_to_matrix(t * psi)


def principal_remainders(R, phi, axes):
    """Principal rotation vectors of R_a(phi)^T R (scipy), to check the scene's premise."""
    Q = np.swapaxes(scipy_rotvec_to_matrix(phi[:, None] * axes), -1, -2) @ R
    return Rotation.from_matrix(Q).as_rotvec()


@pytest.mark.parametrize("turns", [0, 1])
@pytest.mark.parametrize("seed", range(4))
def test_remainders_agree_across_the_half_turn(seed, turns):
    rng = np.random.default_rng(seed)
    R, adjacency, areas = crossing_chain(rng)
    phi, psi, axes, labels = morph.consistent_twists(R, adjacency, areas, turns)
    assert phi.shape == (len(R),) and psi.shape == (len(R), 3) and axes.shape == (len(R), 3)
    assert np.all(labels == labels[0]), "a chain is one component"

    # The split rebuilds every face rotation.
    assert_close(face_rotations(phi, axes, psi, 1.0), R, REBUILD_ATOL)

    i, j = adjacency[2:, 0], adjacency[2:, 1]  # the light neighbours
    gap = rotation_angle(np.swapaxes(R[i], -1, -2) @ R[j])
    assert np.all(gap < 0.1), "scene premise: light neighbours are close rotations"
    # Premise: the principal remainders of neighbours point in opposite directions, so a
    # branch-unaware split gives them parameters ~2 pi apart.
    principal = principal_remainders(R, phi, axes)
    assert np.all(np.sum(principal[i] * principal[j], axis=1) < 0), "scene does not cross pi"

    # On consistent branches, neighbours' parameters differ by about their rotation gap.
    assert np.all(np.abs(phi[i] - phi[j]) <= 2 * gap + SLACK)
    assert np.all(np.linalg.norm(psi[i] - psi[j], axis=1) <= 2 * gap + SLACK)
    # What the user sees: in-between rotations of neighbours stay as close as the parameters
    # (the exponential map of SO(3) does not increase distances), not a half turn apart.
    bound = np.abs(phi[i] - phi[j]) + np.linalg.norm(psi[i] - psi[j], axis=1) + SLACK
    for t in np.linspace(0.0, 1.0, 11):
        A = face_rotations(phi, axes, psi, t)
        apart = rotation_angle(np.swapaxes(A[i], -1, -2) @ A[j])
        assert np.all(apart <= bound), f"neighbours fold apart at t={t}: {apart.max()}"


def test_extra_turns_add_whole_turns_about_the_axis():
    # The user's turns add 2 pi per turn to every face's angle, the remainder untouched.
    rng = np.random.default_rng(7)
    R, adjacency, areas = crossing_chain(rng)
    phi0, psi0, axes0, _ = morph.consistent_twists(R, adjacency, areas, 0)
    phi1, psi1, axes1, _ = morph.consistent_twists(R, adjacency, areas, 1)
    assert_close(axes1, axes0, 0.0)
    assert_close(psi1, psi0, 0.0)
    assert_close(phi1 - phi0, np.full(len(R), 2 * np.pi), ROUND_TRIP_ATOL)
