"""The morph on the shapes that broke it on real assets, rebuilt as generated meshes.

Measure (as in ``../shared/data/README.md``): at t = 1/2, the share of edges whose length
leaves the band of their two key lengths by more than 10 %, and the count out by more than
50 %, beside Blender's linear blend ``(S + T) / 2`` of the same pair. The goal of issue 10:
the share at most the linear blend's + 0.5 points, the count at most twice the linear
blend's + 10.
"""

import numpy as np
import pytest

import morph_meshes as mm
from core import mesh, morph


def out_of_band(S, T, X, F):
    excess = mesh.edge_band_excess((S, T), X, F)
    return 100.0 * np.mean(excess > 0.1), int(np.count_nonzero(excess > 0.5))


def assert_no_worse_than_linear(S, T, F, plan=None):
    plan = plan or morph.bind(S, T, F)
    share, count = out_of_band(S, T, plan.evaluate(0.5), F)
    lin_share, lin_count = out_of_band(S, T, 0.5 * (S + T), F)
    assert share <= lin_share + 0.5 and count <= 2 * lin_count + 10, (
        f"morph {share:.2f} % / {count} edges, linear {lin_share:.2f} % / {lin_count}")
    return share, count


@pytest.mark.parametrize("amplitude", [2.0, 2.6, 3.0])
def test_parts_turning_about_swinging_axes_do_not_tear(amplitude):
    # The collapsing horse's fault: unwrapping the twist about one dominant axis tore the
    # tube (47 % of edges out of band at amplitude 2, the linear blend 37 %); the vector
    # lifting chosen for this body keeps it near its rigid path (measured 2.4-5.0 %).
    V, T, F = mm.swirl_tube(amplitude)
    share, _ = assert_no_worse_than_linear(V, T, F)
    assert share <= 6.0


def test_a_pupil_that_collapses_onto_its_centre_does_not_spike():
    # The facial rig's PupilDilate fault: the pupil's faces have no area in the target and
    # were left out, so the ring around them stretched (10 % of edges, 24 by more than half,
    # where the linear blend has none). Kept, on the linear stretch path, they close evenly.
    V, T, F = mm.pupil_disc()
    plan = morph.bind(V, T, F)
    assert plan.excluded_faces == 0
    share, count = assert_no_worse_than_linear(V, T, F, plan)
    assert count == 0
    scale = np.ptp(V, axis=0).max()
    assert np.abs(plan.evaluate(1.0) - T).max() <= 1e-6 * scale


@pytest.mark.parametrize("jaw", [0.0, 1.2, 2.0])
def test_a_slit_of_slivers_opening_into_a_lens(jaw):
    # A mouth-like slit of sliver faces (height 1e-3 of their neighbours) opening 40x while
    # its corners stay and jitter, with the jaw turning up to 2 rad: no tear, and no
    # well-shaped face takes a whole turn (nothing turns past 2 rad).
    V, T, F = mm.slit_sheet(jaw=jaw)
    plan = morph.bind(V, T, F)
    assert_no_worse_than_linear(V, T, F, plan)
    quality = np.minimum(mesh.face_quality(V, F), mesh.face_quality(T, F))
    turned = np.linalg.norm(plan.omega, axis=1)
    assert turned[quality >= 0.05].max() <= jaw + 0.3


def test_edge_band_excess_of_known_lengths():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2]])
    T = V * 2.0
    inside = mesh.edge_band_excess((V, T), 1.5 * V, F)
    np.testing.assert_allclose(inside, 0.0)
    above = mesh.edge_band_excess((V, T), 3.0 * V, F)
    np.testing.assert_allclose(above, 0.5)  # 3 / 2 - 1
    below = mesh.edge_band_excess((V, T), 0.25 * V, F)
    np.testing.assert_allclose(below, 0.75)  # 1 - 0.25 / 1


def test_bind_says_when_a_pair_is_risky():
    # The operator reports plan.warnings after Bind: slivers and faces past half a turn are
    # counted there, and listed for Show Distortion.
    V, T, F = mm.slit_sheet(jaw=1.2)
    plan = morph.bind(V, T, F)
    quality = np.minimum(mesh.face_quality(V, F), mesh.face_quality(T, F))
    assert set(np.flatnonzero(quality < 0.05)) <= set(plan.sliver_faces)
    assert any("sliver" in w for w in plan.warnings)
    S, R, G = mm.swirl_tube(3.0)
    clean = morph.bind(S, S + 0.01 * np.sin(S), G)
    assert len(clean.sliver_faces) == 0 and len(clean.turned_faces) == 0 and not clean.warnings
    turned = morph.bind(S, R, G)
    assert len(turned.turned_faces) and any("180" in w for w in turned.warnings)


@pytest.mark.parametrize("budget", [morph._TREE_DEPTH_BUDGET, 0.0])
def test_both_trees_keep_a_twist_and_a_swirl(monkeypatch, budget):
    # A minimum spanning tree deeper than the budget (regular meshes, where it snakes) gives
    # way to shortest paths of the jumps' eighth powers; a budget of 0 forces that tree here,
    # so both walks are checked on a body that needs the vector lifting and on a strip bent
    # 270 degrees in its plane (no fold: edges stay within 10 % of their lengths).
    monkeypatch.setattr(morph, "_TREE_DEPTH_BUDGET", budget)
    V, T, F = mm.swirl_tube(2.0)
    share, _ = assert_no_worse_than_linear(V, T, F)
    assert share <= 6.0
    S, G = mm.strip(nx=60, ny=2)
    B = mm.bend(S, np.radians(270.0), 20.0)
    X = morph.bind(S, B, G).evaluate(0.5)
    E = mesh.unique_edges(G)
    lengths = lambda P: np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)  # noqa: E731
    assert np.abs(lengths(X) / lengths(S) - 1.0).max() <= 0.1


def jaw_and_correction(degrees, squash):
    """A sheet whose lower half turns ``degrees`` about the line y = 1/2 (a jaw key) and a
    second key sculpted as a correction on top of it, the way ARKit-style rigs build
    mouthClose on jawOpen: basis + key + correction is the designed shape, in which the lip
    rows (y < 1/4) are also pressed to ``squash`` of their height. Returns (basis, keys,
    faces, designed shape)."""
    V, F = mm.grid(24, 12, size_x=2.0, size_y=1.0)
    V = np.asarray(V, dtype=np.float64)
    turn = np.radians(degrees)
    R = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(turn), -np.sin(turn)],
                  [0.0, np.sin(turn), np.cos(turn)]])
    lower = V[:, 1] < 0.5

    def jaw(P):
        Q = P.copy()
        Q[lower] = (P[lower] - [0.0, 0.5, 0.0]) @ R.T + [0.0, 0.5, 0.0]
        return Q

    pressed = V.copy()
    lip = pressed[:, 1] < 0.25
    pressed[lip, 1] = 0.25 - squash * (0.25 - pressed[lip, 1])
    opened, designed = jaw(V), jaw(pressed)
    return V, [opened, V + designed - opened], F, designed


@pytest.mark.parametrize("degrees, squash", [(30.0, 0.85), (45.0, 0.93), (60.0, 0.97)])
def test_shapes_built_to_add_give_their_sum_on_together(degrees, squash):
    # The facial rig's N-way fault: with a correction key and the key it corrects both at 1,
    # blending each key's own map (rotations added in the Lie algebra) departed from the
    # rig's designed sum (here by 0.012, 0.011 and 0.0066 at the sheet's width 2, measured);
    # on the ICT rig that left 61 of its 351 mouth and jaw pairs with more than 10 edges far
    # out of band. Where the sum keeps every face within its inputs' stretches, the blend is
    # the sum (3e-14 off); one key alone is still the rotation-aware morph.
    V, keys, F, designed = jaw_and_correction(degrees, squash)
    plan = morph.bind_blend(V, keys, F)
    assert np.abs(plan.evaluate([1.0, 1.0]) - designed).max() <= 1e-9 * 2.0
    half = morph.bind(V, keys[0], F, interpolation="linear_stretch").evaluate(0.5)
    assert np.abs(plan.evaluate([0.5, 0.0]) - half).max() <= 1e-9 * 2.0
