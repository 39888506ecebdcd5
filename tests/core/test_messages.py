"""Messages of core's refusals say what to do, in the user's words (issue 13, row 16), and
results too large for floats are refused rather than returned as NaN or inf (row 4).

Each test reproduces the case the issue names and asserts the words a user acts on: plain
vertex numbers (never numpy's ``np.int64(5)``), Merge by Distance for an unwelded cage, a
self-intersecting or inside-out cage named as such, infinite coordinates refused with the
vertex and where it lives.
"""

import numpy as np
import pytest

from cage_meshes import box_cage
from core import cage, mesh, morph, poisson, polar, so3
from morph_meshes import capped_tube

# The hard limit of Factor and of the blend weights in ui/settings.py (FACTOR_LIMIT).
FACTOR_LIMIT = 10.0


def _refusal(call, *args, **kw):
    with pytest.raises(ValueError) as err:
        call(*args, **kw)
    text = str(err.value)
    assert "np." not in text and "int64" not in text and "float64" not in text, text
    return text


def _stretched_twisted():
    """A tube and a strongly stretched (5x along it, 3x and 0.3x across) and twisted (300
    degrees) target."""
    V, F = capped_tube()
    a = V[:, 2] / 4.0 * np.radians(300.0)
    x, y = 3.0 * V[:, 0], 0.3 * V[:, 1]
    B = np.c_[np.cos(a) * x - np.sin(a) * y, np.sin(a) * x + np.cos(a) * y, 5.0 * V[:, 2]]
    return V, F, B


# ------------------------------------------------------------------ plain numbers

def test_non_finite_input_names_the_vertex_as_a_plain_number():
    V, F = capped_tube()
    bad = V.copy()
    bad[5, 0] = np.inf
    text = _refusal(morph.bind, V, bad, F)
    assert "vertex 5" in text and "target" in text, text
    text = _refusal(poisson.bind, bad, F, np.array([0]), [np.array([len(V) - 1])])
    assert "vertex 5" in text, text


def test_a_mirror_where_a_rotation_is_expected_is_named_by_plain_index():
    R = np.stack([np.eye(3)] * 4)
    R[2] = np.diag([1.0, 1.0, -1.0])
    text = _refusal(so3.log, R)
    assert "entry 2" in text and "mirror" in text, text


def test_a_negative_cage_strength_is_quoted_as_a_plain_number():
    V, F = box_cage(2)
    plan = cage.bind(np.zeros((1, 3)), V, F, method="logexp")
    text = _refusal(plan.evaluate, V, rotation=np.float64(-1.0))
    assert "got -1" in text, text


def test_infinite_or_blender_clamped_coordinates_are_refused_with_vertex_and_key():
    V, _ = capped_tube()
    for value in (np.inf, np.nan, 3.4028234663852886e38):  # Blender stores inf as FLT_MAX
        X = V.copy()
        X[5, 1] = value
        text = _refusal(mesh.check_positions, X, 'the shape key "Basis"')
        assert text.startswith('Vertex 5 of the shape key "Basis"'), text
        assert "infinite or undefined" in text, text
    assert mesh.check_positions(V, "the mesh").shape == V.shape


# ----------------------------------------------------------------------- cages

def test_an_unwelded_closed_cage_is_told_to_merge_by_distance():
    V, F = box_cage(2)
    # One side split off: its corners are duplicated on top of the originals.
    side = np.flatnonzero(np.all(V[F][:, :, 0] > 0.99, axis=1))
    corners = np.unique(F[side])
    V2 = np.vstack([V, V[corners]])
    remap = np.arange(len(V))
    remap[corners] = len(V) + np.arange(len(corners))
    F2 = F.copy()
    F2[side] = remap[F[side]]
    X = np.zeros((5, 3))
    text = _refusal(cage.bind, X, V2, F2)
    assert "Merge by Distance" in text and "not welded" in text, text
    # A real hole still says to fill it.
    text = _refusal(cage.bind, X, V, np.delete(F, side, axis=0))
    assert "fill the holes" in text, text


def test_a_cage_pushed_through_itself_says_it_intersects_itself():
    V, F = box_cage(2)
    top = int(np.argmax(V[:, 2] - np.abs(V[:, 0]) - np.abs(V[:, 1])))  # the top centre
    V2 = V.copy()
    V2[top] = (0.0, 0.0, -3.0)  # pulled down through the bottom face: a spike inside out
    t = np.linspace(-0.5, 0.5, 144)
    X = np.c_[0.03 * np.cos(40 * t), 0.03 * np.sin(40 * t), t]  # inside the spike
    for method in ("mvc", "green", "logexp"):
        text = _refusal(cage.bind, X, V2, F, method=method)
        assert "encloses none of the 144 points" in text and "intersects itself" in text, text
    assert len(cage.crossing_edges(V, F)) == 0


def test_a_cage_inside_out_around_the_mesh_says_so():
    V, F = box_cage(2)
    top = int(np.argmax(V[:, 2] - np.abs(V[:, 0]) - np.abs(V[:, 1])))
    V2 = V.copy()
    V2[top] = (0.0, 0.0, -30.0)  # the inverted spike outweighs the box: the whole is flipped
    X = np.random.default_rng(1).uniform(0.975, 0.99, (144, 3)) * [1.0, 1.0, 0.2]
    text = _refusal(cage.bind, X, V2, F)
    assert "inside out" in text, text


def test_a_cage_away_from_the_mesh_still_says_move_or_enlarge():
    V, F = box_cage(2)
    # A ring-shaped cage (a box with a box-shaped hole would do): here, a box beside the
    # points, and points inside the bounding box of an L of two boxes.
    text = _refusal(cage.bind, np.zeros((3, 3)), V - [0.0, 0.0, 3.5], F)
    assert "move or enlarge the cage" in text, text


def test_winding_numbers_inside_outside_and_flipped():
    V, F = box_cage(2)
    X = np.array([[0.0, 0.0, 0.0], [0.5, -0.2, 0.3], [3.0, 0.0, 0.0]])
    np.testing.assert_allclose(cage.winding_numbers(V, F, X), [1.0, 1.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(cage.winding_numbers(V, F[:, [0, 2, 1]], X), [-1.0, -1.0, 0.0],
                               atol=1e-9)


# --------------------------------------------------------------- limits (row 4)

def test_factor_and_weights_at_the_hard_limits_give_finite_positions():
    V, F, B = _stretched_twisted()
    plan = morph.bind(V, B, F)
    for t in (-FACTOR_LIMIT, FACTOR_LIMIT):
        assert np.all(np.isfinite(plan.evaluate(t))), t
    blend = morph.bind_blend(V, [B, V * [1.0, 1.0, 0.2]], F)
    for w in ((FACTOR_LIMIT, FACTOR_LIMIT), (-FACTOR_LIMIT, FACTOR_LIMIT),
              (-FACTOR_LIMIT, -FACTOR_LIMIT)):
        assert np.all(np.isfinite(blend.evaluate(np.array(w)))), w


def test_a_factor_beyond_what_floats_hold_is_refused_in_words():
    V, F, B = _stretched_twisted()
    plan = morph.bind(V, B, F)
    text = _refusal(plan.evaluate, 1000.0)
    assert "factor 1000" in text and "closer to the 0..1 range" in text, text
    blend = morph.bind_blend(V, [B, V * [1.0, 1.0, 0.2]], F)
    text = _refusal(blend.evaluate, np.array([1e300, 1e300]))
    assert "weights 1e+300, 1e+300" in text, text


def test_cage_strengths_beyond_what_floats_hold_are_refused_in_words():
    V, F = box_cage(2)
    X = np.random.default_rng(2).uniform(-0.5, 0.5, (50, 3))
    plan = cage.bind(X, V, F, method="logexp")
    pose = V * [4.0, 1.0, 0.25]
    assert np.all(np.isfinite(plan.evaluate(pose, stretch=10.0, scale=10.0)))
    text = _refusal(plan.evaluate, pose, stretch=1e6)
    assert "strengths" in text and "smaller strengths" in text, text


# ------------------------------------------------------------ world stretch

def test_stretch_is_the_shape_a_matrix_gives_whatever_its_rotation_or_mirror():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(3, 3))
    S = polar.stretch(A)
    np.testing.assert_allclose(S, S.T, atol=1e-14)
    np.testing.assert_allclose(S @ S, A.T @ A, atol=1e-12)
    assert np.all(np.linalg.eigvalsh(S) > 0)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    np.testing.assert_allclose(polar.stretch(Q @ A), S, atol=1e-12)
    np.testing.assert_allclose(polar.stretch(np.diag([-1.0, 1, 1]) @ A), S, atol=1e-12)
