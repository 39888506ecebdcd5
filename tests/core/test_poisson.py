"""Poisson mesh editing with handles (core/poisson.py): the properties issue 4 asks for.

These are the properties of the log-exp field itself, so every plan here is bound in
``mode="harmonic"`` (the ARAP mode that refines it is tested in test_arap.py).

Every mesh is generated here (a subdivided box bar along x, built with numpy only) and every
random draw is seeded. Oracles come from scipy (expm, Rotation) and libigl (harmonic), never from
the code under test; the reference solve uses the shared GradientField and DirichletSolver.
"""

import functools

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from core import gradient_field, mesh, poisson, solve
from edit_meshes import (affine, apply, bend_transform, ends, make_bar, make_cube, ring_areas,
                         ring_turns, rotvec)
from sampling import hat

bind = functools.partial(poisson.bind, mode="harmonic")

# Handle and anchor vertices are Dirichlet values: exact up to rounding (the 1e-9).
EXACT_RTOL = 1e-9
# Face maps built from closed forms against scipy's expm of the blended parameters.
MAP_ATOL = 1e-11


def assert_exact(actual, expected, err_msg=""):
    scale = max(1.0, np.abs(expected).max())
    np.testing.assert_allclose(actual, expected, rtol=0, atol=EXACT_RTOL * scale, err_msg=err_msg)


def cross_section_means(values, centroid_x, length, bins=12):
    k = np.clip((centroid_x / length * bins).astype(int), 0, bins - 1)
    return np.array([values[k == b].mean() for b in range(bins)])


@pytest.fixture(scope="module")
def bar():
    return make_bar()


@pytest.fixture(scope="module")
def bar_plan(bar):
    anchor, handle = ends(bar)
    return bind(bar.V, bar.F, anchor, [handle])


# --------------------------------------------------------------------------------------------
# Dirichlet conditions


def _backends():
    try:
        import cholespy  # noqa: F401
    except ImportError:
        return ["superlu"]
    return ["superlu", "cholesky"]


@pytest.mark.parametrize("backend", _backends())
@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("blend", ["logexp", "linear"])
def test_handles_land_exactly_and_anchor_stays(bar, rng, order, blend, backend):
    anchor, handle = ends(bar)
    middle = np.flatnonzero(np.abs(bar.V[:, 0] - 6.0) < 1e-9)
    plan = bind(bar.V, bar.F, anchor, [handle, middle], order=order, blend=blend,
                        backend=backend)
    assert plan.backend == backend
    stretch = np.diag([1.5, 0.8, 1.2]) @ rotvec(rng.normal(size=3))
    transforms = np.stack([
        affine(rotvec(rng.normal(size=3) * 2.0), rng.normal(size=3), bar.V[handle].mean(0)),
        affine(rotvec(rng.normal(size=3)) @ stretch, rng.normal(size=3)),
    ])
    P = plan.evaluate(transforms)
    assert P.shape == bar.V.shape and np.all(np.isfinite(P))
    assert_exact(P[anchor], bar.V[anchor], "anchor moved")
    assert_exact(P[handle], apply(transforms[0], bar.V[handle]), "handle 0 off its transform")
    assert_exact(P[middle], apply(transforms[1], bar.V[middle]), "handle 1 off its transform")


@pytest.mark.parametrize("backend", _backends())
def test_identity_transforms_give_the_rest_mesh(bar, backend):
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle], backend=backend)
    P = plan.evaluate(np.eye(4)[None])
    np.testing.assert_allclose(P, bar.V, rtol=0, atol=1e-10)


def test_solve_matches_the_shared_poisson_system(bar, rng):
    """The plan's right-hand side skips the tangent projector P_f (exact, as every gradient lies
    in its face's plane): the positions equal GradientField.divergence + DirichletSolver."""
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle])
    M = affine(rotvec([0.4, -1.1, 0.7]) @ np.diag([1.3, 0.9, 1.1]), [0.5, 1.0, -0.3])
    P = plan.evaluate(M[None])
    field = gradient_field.GradientField(bar.V, bar.F)
    fixed = np.concatenate([anchor, handle])
    values = np.concatenate([bar.V[anchor], apply(M, bar.V[handle])])
    reference = solve.DirichletSolver(field.laplacian, fixed).solve(
        field.divergence(plan.face_maps(M[None])), values)
    np.testing.assert_allclose(P, reference, rtol=0, atol=1e-10)


# --------------------------------------------------------------------------------------------
# Bend, twist, scale


def test_bend_rotation_grows_from_anchor_to_handle_without_stretch(bar, bar_plan):
    P = bar_plan.evaluate(bend_transform(bar)[None])
    d = bar_plan.distortion(P)
    centroid_x = bar.V[bar.F].mean(axis=1)[:, 0]
    angle = np.degrees(d.angle)
    means = cross_section_means(angle, centroid_x, bar.x[-1])
    assert np.all(np.diff(means) > 1.0), f"rotation does not grow along the bar: {means}"
    assert means[0] < 10.0 and means[-1] > 80.0, means
    anchor_faces = np.all(bar.V[bar.F][:, :, 0] <= 1e-9, axis=1)
    handle_faces = np.all(bar.V[bar.F][:, :, 0] >= bar.x[-1] - 1e-9, axis=1)
    assert np.abs(angle[anchor_faces]).max() < 1e-6
    np.testing.assert_allclose(angle[handle_faces], 90.0, atol=1e-6)
    assert d.stretch.max() <= 0.05, f"faces are sheared: max |log S| = {d.stretch.max():.3f}"


def test_twist_full_turn_keeps_every_cross_section(bar, bar_plan):
    """0 -> 360 deg about the bar's axis in 30 deg steps, each frame's logs fed back as the
    next frame's reference: no cross-section loses or gains more than 10% of its area."""
    rest = ring_areas(bar.V, bar.rings)
    bar_plan.handle_logs = np.zeros((1, 3))
    worst = 0.0
    for degrees in range(30, 361, 30):
        M = affine(rotvec([np.radians(degrees), 0.0, 0.0]))
        P = bar_plan.evaluate(M[None], rotation_reference=bar_plan.handle_logs)
        ratio = ring_areas(P, bar.rings) / rest
        worst = max(worst, np.abs(ratio - 1.0).max())
        assert np.abs(ratio - 1.0).max() <= 0.10, (degrees, ratio.min(), ratio.max())
        np.testing.assert_allclose(bar_plan.handle_logs, [[np.radians(degrees), 0.0, 0.0]],
                                   atol=1e-9)
    assert worst > 0.0


def test_linear_blend_collapses_a_half_turn(bar):
    """The comparison mode: (I + R_pi) / 2 is singular, so the middle cross-section collapses
    and the twist test above fails for it."""
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle], blend="linear")
    P = plan.evaluate(affine(rotvec([np.pi, 0.0, 0.0]))[None])
    ratio = ring_areas(P, bar.rings) / ring_areas(bar.V, bar.rings)
    assert ratio.min() < 0.1, ratio.min()
    plan.blend = "logexp"
    P = plan.evaluate(affine(rotvec([np.pi, 0.0, 0.0]))[None])
    assert (ring_areas(P, bar.rings) / ring_areas(bar.V, bar.rings)).min() > 0.9


def test_keyframed_two_turns_twist_two_full_turns(bar):
    """A control keyed 0 -> 720 deg, tracked frame by frame: the part twists twice around."""
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle])
    for degrees in range(20, 721, 20):
        P = plan.evaluate(affine(rotvec([np.radians(degrees), 0.0, 0.0]))[None],
                       rotation_reference=plan.handle_logs)
    np.testing.assert_allclose(plan.handle_logs, [[4.0 * np.pi, 0.0, 0.0]], atol=1e-9)
    turns = ring_turns(P, bar)
    assert turns[-1] == pytest.approx(4.0 * np.pi, abs=1e-6)
    assert np.all(np.diff(turns) > 0.0), "the twist does not progress along the bar"
    area = ring_areas(P, bar.rings) / ring_areas(bar.V, bar.rings)
    assert np.abs(area - 1.0).max() <= 0.25


def test_rotation_reference_reads_270_as_270(bar_plan):
    """Principal: 270 deg about z is -90 deg; with a reference near 270 deg the middle of the
    bar turns by 135 deg, not -45 deg."""
    M = affine(rotvec([0.0, 0.0, np.radians(270.0)]))[None]
    w = bar_plan.face_weights[:, 0]
    mid = np.argmin(np.abs(w - 0.5))

    def mid_angle(reference):
        L = bar_plan.face_maps(M, rotation_reference=reference)[mid]
        return np.degrees(Rotation.from_matrix(L).as_rotvec()[2]) / w[mid] * 0.5

    assert mid_angle(None) == pytest.approx(-45.0, abs=1e-6)
    assert mid_angle([[0.0, 0.0, np.radians(240.0)]]) == pytest.approx(135.0, abs=1e-6)
    bar_plan.evaluate(M, rotation_reference=[[0.0, 0.0, np.radians(240.0)]])
    np.testing.assert_allclose(bar_plan.handle_logs, [[0.0, 0.0, np.radians(270.0)]], atol=1e-9)


def test_scale_grows_log_linearly_along_the_field(bar, bar_plan):
    """Handle scaled by 2 (and carried to where the grown bar ends): each face's log scale is
    w_f log 2, so the scale grows smoothly, geometrically, from anchor to handle."""
    L = bar.x[-1]
    grown = L / np.log(2.0)  # integral of 2^(x/L) over [0, L]
    M = np.eye(4)
    M[:3, :3] *= 2.0
    M[0, 3] = grown - 2.0 * L
    P = bar_plan.evaluate(M[None])
    d = bar_plan.distortion(P)
    w = bar_plan.face_weights[:, 0]
    log_scale = d.log_scale[bar_plan.keep]
    np.testing.assert_allclose(log_scale, w * np.log(2.0), atol=0.01)
    centroid_x = bar.V[bar.F].mean(axis=1)[:, 0]
    means = cross_section_means(np.exp(d.log_scale), centroid_x, L)
    assert np.all(np.diff(means) > 0.0)
    assert np.all(np.diff(np.log(means), 2) == pytest.approx(0.0, abs=0.01)), "not log-linear"
    assert d.stretch.max() <= np.sqrt(3.0) * np.log(2.0) + 0.02
    assert_exact(P[ends(bar)[1]], apply(M, bar.V[ends(bar)[1]]))


# --------------------------------------------------------------------------------------------
# Several handles


def test_still_handle_acts_as_anchor(bar, rng):
    """A second handle left at the identity is the same as adding its vertices to the anchor."""
    anchor, handle = ends(bar)
    middle = np.flatnonzero(np.abs(bar.V[:, 0] - 4.0) < 1e-9)
    M = affine(rotvec([0.3, 1.2, -0.4]) * 1.0, [0.0, 2.0, 1.0], bar.V[handle].mean(0))
    two = bind(bar.V, bar.F, anchor, [handle, middle]).evaluate(np.stack([M, np.eye(4)]))
    one = bind(bar.V, bar.F, np.concatenate([anchor, middle]), [handle]).evaluate(M[None])
    np.testing.assert_allclose(two, one, rtol=0, atol=1e-10)


def test_two_handles_mirror_symmetric_bend(bar):
    """Anchor in the middle, a handle at each end, turned by mirror-image transforms: the result
    is mirror-symmetric, and each end follows its own handle exactly."""
    L = bar.x[-1]
    x = bar.V[:, 0]
    anchor = np.flatnonzero(np.abs(x - L / 2) < 1e-9)
    left, right = np.flatnonzero(x <= 1e-9), np.flatnonzero(x >= L - 1e-9)
    plan = bind(bar.V, bar.F, anchor, [left, right])
    turn = np.radians(40.0)
    Mr = affine(rotvec([0.0, 0.0, turn]), [0.0, 1.5, 0.0], [L, 0.0, 0.0])
    Ml = affine(rotvec([0.0, 0.0, -turn]), [0.0, 1.5, 0.0], [0.0, 0.0, 0.0])
    P = plan.evaluate(np.stack([Ml, Mr]))
    mirror = np.diag([-1.0, 1.0, 1.0])
    image = bar.V @ mirror + [L, 0.0, 0.0]
    # Vertex matching its mirror image (the bar is symmetric about x = L/2).
    key = np.round(bar.V, 9)
    lookup = {tuple(p): i for i, p in enumerate(key)}
    partner = np.array([lookup[tuple(p)] for p in np.round(image, 9)])
    np.testing.assert_allclose(P[partner] @ mirror + [L, 0.0, 0.0], P, rtol=0, atol=1e-8)
    assert_exact(P[right], apply(Mr, bar.V[right]))
    assert_exact(P[left], apply(Ml, bar.V[left]))
    w = plan.weights
    assert np.all(w.sum(axis=1) <= 1.0 + 1e-12) and np.all(w >= -1e-12)


def test_two_handles_without_anchor_translate_the_mesh(bar):
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, None, [anchor, handle])
    t = np.array([0.3, -2.0, 5.0])
    P = plan.evaluate(np.stack([affine(translation=t)] * 2))
    np.testing.assert_allclose(P, bar.V + t, rtol=0, atol=1e-9)
    np.testing.assert_allclose(plan.weights.sum(axis=1), 1.0, atol=1e-9)


def blended_maps_oracle(plan, transforms):
    """exp(sum w hat(omega)) exp(sum w Y) per kept face, with scipy's expm and polar."""
    W = plan.face_weights
    omegas, logs = [], []
    for M in transforms:
        U, s, Vt = np.linalg.svd(M[:3, :3])
        R = U @ Vt
        omegas.append(Rotation.from_matrix(R).as_rotvec())
        logs.append((Vt.T * np.log(s)) @ Vt)
    omega = W @ np.array(omegas)
    Y = np.einsum("fh,hij->fij", W, np.array(logs))
    return np.array([scipy.linalg.expm(hat(o)) @ scipy.linalg.expm(y) for o, y in zip(omega, Y)])


def symmetric(a):
    return a + a.T


@pytest.mark.parametrize("rotation", ["none", "coaxial", "general"])
@pytest.mark.parametrize("stretch", ["none", "uniform", "shared_axes", "general"])
def test_face_maps_of_several_handles(rng, rotation, stretch):
    """Every closed-form path of the blend (shared axis, uniform scale, shared eigenvectors) and
    the general per-face path agree with expm of the blended parameters."""
    bar = make_bar(length=6.0, width=0.5, cells=2, slices=13)
    x = bar.V[:, 0]
    groups = [np.flatnonzero(np.abs(x - v) < 1e-9) for v in (0.0, 3.0, 6.0)]
    plan = bind(bar.V, bar.F, None, groups)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    Q = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    transforms = []
    for h in range(3):
        R = {"none": np.eye(3), "coaxial": rotvec(axis * rng.uniform(-5.0, 5.0)),
             "general": rotvec(rng.normal(size=3) * 1.5)}[rotation]
        log_s = {"none": np.zeros((3, 3)), "uniform": np.eye(3) * rng.uniform(-1.0, 1.0),
                 "shared_axes": Q @ np.diag(rng.uniform(-1.5, 1.5, 3)) @ Q.T,
                 "general": symmetric(rng.normal(size=(3, 3)))}[stretch]
        transforms.append(affine(R @ scipy.linalg.expm(log_s), rng.normal(size=3)))
    transforms = np.array(transforms)
    maps = plan.face_maps(transforms)
    expected = blended_maps_oracle(plan, transforms)
    scale = np.abs(expected).max(axis=(1, 2), keepdims=True)
    np.testing.assert_allclose(maps / scale, expected / scale, rtol=0, atol=MAP_ATOL)
    assert_exact(plan.evaluate(transforms)[groups[1]], apply(transforms[1], bar.V[groups[1]]))


# --------------------------------------------------------------------------------------------
# Gimbal lock


def test_euler_at_gimbal_lock_equals_rotation_vector_and_quaternion(bar, bar_plan):
    """At 90 deg about Y the X and Z Euler channels turn about the same axis: (a, 90, c) and
    (a + d, 90, c + d) are one rotation. The core receives matrices, and every path to that
    matrix (either Euler triple, the rotation vector, the quaternion) edits the mesh the same."""
    center = bar.V[ends(bar)[1]].mean(axis=0)
    euler = Rotation.from_euler("xyz", [0.3, np.pi / 2, 0.7])  # Blender XYZ: Rz Ry Rx
    shifted = Rotation.from_euler("xyz", [0.3 + 0.4, np.pi / 2, 0.7 + 0.4])
    paths = {
        "euler": euler.as_matrix(),
        "euler_shifted": shifted.as_matrix(),
        "rotvec": Rotation.from_rotvec(euler.as_rotvec()).as_matrix(),
        "quaternion": Rotation.from_quat(euler.as_quat()).as_matrix(),
    }
    results = {name: bar_plan.evaluate(affine(R, [0.0, 1.0, 0.5], center)[None])
               for name, R in paths.items()}
    for name, P in results.items():
        np.testing.assert_allclose(P, results["euler"], rtol=0, atol=1e-9, err_msg=name)
    # Every face turns about the handle's own axis, by its weight times the handle's angle:
    # no wobble through the Euler channels.
    maps = bar_plan.face_maps(affine(paths["euler"], center=center)[None])
    rv = Rotation.from_matrix(maps).as_rotvec()
    w = bar_plan.face_weights[:, 0]
    np.testing.assert_allclose(rv, w[:, None] * euler.as_rotvec()[None], atol=1e-12)


# --------------------------------------------------------------------------------------------
# Weights and order


@pytest.mark.parametrize("order", [1, 2])
def test_weights_match_igl_harmonic(order):
    igl = pytest.importorskip("igl")  # absent under LOGEXP_WITHOUT=libigl
    bar = make_bar(length=6.0, width=0.5, cells=3, slices=25)
    x = bar.V[:, 0]
    anchor = np.flatnonzero(x <= 1e-9)
    h0 = np.flatnonzero(np.abs(x - 3.0) < 1e-9)
    h1 = np.flatnonzero(x >= 6.0 - 1e-9)
    plan = bind(bar.V, bar.F, anchor, [h0, h1], order=order)
    b = np.concatenate([anchor, h0, h1])
    bc = np.zeros((len(b), 2))
    bc[len(anchor):len(anchor) + len(h0), 0] = 1.0
    bc[len(anchor) + len(h0):, 1] = 1.0
    expected = igl.harmonic(bar.V, bar.F, b, bc, order)
    np.testing.assert_allclose(plan.weights, expected, rtol=0, atol=1e-8)
    face = (expected[bar.F[:, 0]] + expected[bar.F[:, 1]] + expected[bar.F[:, 2]]) / 3.0
    np.testing.assert_allclose(plan.face_weights, face, rtol=0, atol=1e-8)


def test_biharmonic_order_bends_smoothly(bar):
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle], order=2)
    assert plan.order == 2
    M = bend_transform(bar)
    P = plan.evaluate(M[None])
    assert_exact(P[handle], apply(M, bar.V[handle]))
    assert_exact(P[anchor], bar.V[anchor])
    d = plan.distortion(P)
    centroid_x = bar.V[bar.F].mean(axis=1)[:, 0]
    means = cross_section_means(np.degrees(d.angle), centroid_x, bar.x[-1])
    assert np.all(np.diff(means) > 0.0) and means[-1] > 80.0
    # Biharmonic weights leave the constraints with zero slope: the first bin turns less than
    # with harmonic weights.
    harmonic = bind(bar.V, bar.F, anchor, [handle]).distortion(
        bind(bar.V, bar.F, anchor, [handle]).evaluate(M[None]))
    first = cross_section_means(np.degrees(harmonic.angle), centroid_x, bar.x[-1])[0]
    assert means[0] < first


# --------------------------------------------------------------------------------------------
# Bad input: clear reports, nothing changed


def test_bad_groups_are_reported_in_words(bar):
    V, F = bar.V, bar.F
    anchor, handle = ends(bar)
    n = len(V)
    cases = [
        ((V, F, [], [handle]), "add an anchor group or a second handle"),
        ((V, F, None, [handle]), "add an anchor group or a second handle"),
        ((V, F, np.concatenate([anchor, handle[:5]]), [handle]), "share 5 vertex"),
        ((V, F, anchor, [handle, handle[:7]]), "share 7 vertex"),
        ((V, F, anchor, [handle, []]), "handles[1] is empty"),
        ((V, F, anchor, []), "at least one"),
        ((V, F, [0, n], [handle]), f"vertex index {n} is out of range"),
        ((V, F, [-1, 0], [handle]), "out of range"),
        ((V, F, anchor, [np.array([0.5, 1.5])]), "integer vertex indices"),
        ((V, F, V[:, 0] < 0.1, [handle]), "boolean mask"),
        ((V, F, anchor, handle), "wrap a single handle in a list"),
    ]
    for args, words in cases:
        with pytest.raises(ValueError) as info:
            bind(*args)
        assert words in str(info.value), (words, str(info.value))
    with pytest.raises(ValueError, match="order"):
        bind(V, F, anchor, [handle], order=3)
    with pytest.raises(ValueError, match="blend"):
        bind(V, F, anchor, [handle], blend="slerp")


def test_bad_transforms_are_reported_and_leave_the_plan_unchanged(bar_plan):
    bar_plan.evaluate(affine(rotvec([0.0, 0.0, 1.0]))[None])
    logs = bar_plan.handle_logs.copy()
    mirror = np.diag([-1.0, 1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"handles\[0\].*mirrors"):
        bar_plan.evaluate(mirror[None])
    with pytest.raises(ValueError, match=r"expected shape \(1, 4, 4\)"):
        bar_plan.evaluate(np.stack([np.eye(4)] * 2))
    with pytest.raises(ValueError, match="rotation_reference"):
        bar_plan.evaluate(np.eye(4)[None], rotation_reference=np.zeros((2, 3)))
    bad_row = np.eye(4)
    bad_row[3, 0] = 1.0
    with pytest.raises(ValueError, match="bottom row"):
        bar_plan.evaluate(bad_row[None])
    np.testing.assert_array_equal(bar_plan.handle_logs, logs)
    with pytest.raises(ValueError, match="blend"):
        bar_plan.blend = "quadratic"
    assert bar_plan.blend == "logexp"


@pytest.mark.parametrize("order", [1, 2])
def test_zero_area_faces_are_left_out_and_reported(bar, order):
    V, F = bar.V, bar.F
    anchor, handle = ends(bar)
    # A sliver with two corners on the same vertex and one with three collinear corners.
    r = bar.rings
    extra = np.array([[r[10, 0], r[10, 0], r[11, 1]], [r[10, 0], r[20, 0], r[30, 0]]])
    plan = bind(V, np.concatenate([F, extra]), anchor, [handle], order=order)
    assert any("2 zero-area face" in w for w in plan.warnings), plan.warnings
    assert plan.keep.sum() == len(F)
    M = bend_transform(bar)
    P = plan.evaluate(M[None])
    assert np.all(np.isfinite(P))
    assert_exact(P[handle], apply(M, V[handle]))
    reference = bind(V, F, anchor, [handle], order=order).evaluate(M[None])
    np.testing.assert_allclose(P, reference, rtol=0, atol=1e-9)
    d = plan.distortion(P)
    assert np.all(np.isnan(d.angle[-2:])) and np.all(np.isfinite(d.angle[:-2]))


@pytest.mark.parametrize("order", [1, 2])
def test_unconstrained_island_and_loose_vertex_stay_at_rest(bar, order):
    anchor, handle = ends(bar)
    Vc, Fc = make_cube(center=(5.0, 4.0, 0.0))
    V = np.concatenate([bar.V, Vc, [[9.0, 9.0, 9.0]]])
    F = np.concatenate([bar.F, Fc + len(bar.V)])
    plan = bind(V, F, anchor, [handle], order=order)
    assert any("1 island" in w and "8 vertices" in w for w in plan.warnings), plan.warnings
    assert any("1 vertex" in w and "no face" in w for w in plan.warnings), plan.warnings
    M = bend_transform(bar)
    P = plan.evaluate(M[None])
    np.testing.assert_array_equal(P[len(bar.V):], V[len(bar.V):])
    alone = bind(bar.V, bar.F, anchor, [handle], order=order).evaluate(M[None])
    np.testing.assert_allclose(P[:len(bar.V)], alone, rtol=0, atol=1e-9)
    assert np.all(plan.weights[len(bar.V):] == 0.0)


def test_island_with_its_own_handle_moves_with_it(bar):
    anchor, handle = ends(bar)
    Vc, Fc = make_cube(center=(5.0, 4.0, 0.0))
    V = np.concatenate([bar.V, Vc])
    F = np.concatenate([bar.F, Fc + len(bar.V)])
    cube_handle = np.arange(len(bar.V), len(bar.V) + 2)
    plan = bind(V, F, anchor, [handle, cube_handle])
    assert not plan.warnings
    M = affine(rotvec([0.0, 0.5, 0.0]), [1.0, 0.0, 0.0], Vc.mean(0))
    P = plan.evaluate(np.stack([np.eye(4), M]))
    # One handle and no anchor on the island: the island follows it rigidly.
    np.testing.assert_allclose(P[len(bar.V):], apply(M, Vc), rtol=0, atol=1e-9)


# --------------------------------------------------------------------------------------------
# Helpers for the tests and the Blender side


def test_face_distortion_of_known_maps(rng):
    bar = make_bar(length=4.0, width=0.5, cells=2, slices=9)
    R = rotvec([0.2, -2.5, 0.9])
    d = mesh.face_distortion(bar.V, bar.V @ R.T + [1.0, 2.0, 3.0], bar.F)
    np.testing.assert_allclose(d.angle, np.linalg.norm([0.2, -2.5, 0.9]), atol=1e-9)
    np.testing.assert_allclose(d.stretch, 0.0, atol=1e-9)
    np.testing.assert_allclose(d.log_scale, 0.0, atol=1e-12)
    d = mesh.face_distortion(bar.V, 2.0 * bar.V, bar.F)
    np.testing.assert_allclose(d.stretch, np.sqrt(3.0) * np.log(2.0), atol=1e-12)
    np.testing.assert_allclose(d.log_scale, np.log(2.0), atol=1e-12)
    np.testing.assert_allclose(d.angle, 0.0, atol=1e-7)
    flat = bar.V.copy()
    flat[:, 2] = 0.0
    d = mesh.face_distortion(bar.V, flat, bar.F)
    # Faces spanning z collapse onto lines: no logarithm, infinite stretch; faces at constant
    # z only translate.
    spans_z = np.ptp(bar.V[bar.F][:, :, 2], axis=1) > 0.0
    assert np.all(np.isinf(d.stretch[spans_z])) and np.all(d.log_scale[spans_z] == -np.inf)
    np.testing.assert_allclose(d.stretch[~spans_z], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="expected shape"):
        mesh.face_distortion(bar.V, bar.V[:-1], bar.F)


def test_same_topology(bar_plan, bar):
    assert bar_plan.same_topology(len(bar.V), bar.F)
    assert not bar_plan.same_topology(len(bar.V) + 1, bar.F)
    assert not bar_plan.same_topology(len(bar.V), bar.F[:-1])
    assert not bar_plan.same_topology(len(bar.V), bar.F[:, ::-1])


def test_evaluate_depends_only_on_its_transforms(bar):
    # A plan is bound once and evaluated per frame: a frame must not depend on the frames
    # evaluated before it (no state but the explicit rotation reference).
    anchor, handle = ends(bar)
    plan = bind(bar.V, bar.F, anchor, [handle])
    M = bend_transform(bar, 60.0)
    first = plan.evaluate(M[None])
    plan.evaluate(bend_transform(bar, 20.0)[None])
    np.testing.assert_array_equal(plan.evaluate(M[None]), first)
    assert np.abs(first - bar.V).max() > 0.1  # the bend moved the bar


def test_face_distortion_rule_for_degenerate_faces():
    # One rule for every tool: no map at rest -> NaN in all three; a face flattened onto a
    # line -> infinite stretch and a log scale of -inf (a fourth-vertex map of a face with
    # area is always proper, so flattening is how a face degenerates under a deformation).
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0]])
    F = np.array([[0, 1, 2], [0, 1, 3]])  # the second face has zero area at rest
    flat = V * [1.0, 0.0, 1.0]
    d = mesh.face_distortion(V, flat, F)
    assert np.isinf(d.stretch[0]) and d.log_scale[0] == -np.inf
    assert np.isnan(d.stretch[1]) and np.isnan(d.angle[1]) and np.isnan(d.log_scale[1])
    rigid = mesh.face_distortion(V, V + 1.0, F)
    assert rigid.stretch[0] < 1e-12 and np.isnan(rigid.stretch[1])
