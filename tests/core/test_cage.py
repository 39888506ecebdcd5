"""core.cage: mean value, Green and log-exp cage deformation (course section 30).

Geometry (cage_meshes.py): a box cage with a grid on each side (192 triangles) and an
icosphere-like point set inside it; for log-exp's affine precision, twists and bends also an
icosphere cage, a tall column and the column bent into a half circle (non-convex). Oracles: the defining properties (linear precision, similarity reproduction,
rigidity), brute-force Gauss-Legendre quadrature of the defining integrals, and core.so3 /
core.sym for the fast per-point exponentials."""

import numpy as np
import pytest

from cage_meshes import (arc, box_cage, column_cage, icosphere, random_affine, rel_err,
                         twist)
from core import affine, cage, cage_green, cage_mvc, mesh, polar, so3, sym
from sampling import random_orthogonal

# Linear precision and similarity reproduction: the requirement, relative to the
# size of the deformed point set. Closed forms on unit-scale data are ~1e-15.
EXACT_RTOL = 1e-9
# Rigidity, identity stretch in a stretch-0 region: the requirement.
SHAPE_TOL = 1e-6
# Agreement with quadrature (Gauss-Legendre 40 x 40 on the Duffy square per face, points at
# distance >= 0.3 from faces of size 0.5: the rule converges to ~1e-14).
QUADRATURE_RTOL = 1e-10
# Continuity across the cage: values 1e-7 (relative) on either side of a face, edge or vertex
# differ by O(1e-7) times the deformation gradient.
CONTINUITY_TOL = 1e-5

METHODS = ["mvc", "green", "logexp"]


# --------------------------------------------------------------------------------------------
# Generated geometry (generators in cage_meshes.py)

CAGE_V, CAGE_F = box_cage(4, size=(1.0, 0.9, 1.1))
SPHERE_V, SPHERE_F = icosphere(2)
POINTS = 0.6 * SPHERE_V + np.array([0.05, -0.03, 0.04])


def bend(V, amount=1.0):
    """A smooth non-affine deformation: twist about z and bend along x."""
    x, y, z = V.T
    ang = 0.5 * amount * z
    c, s = np.cos(ang), np.sin(ang)
    out = np.stack([c * x - s * y, s * x + c * y, z], axis=1)
    out[:, 0] += 0.25 * amount * z * z
    return out


def random_similarity(rng, scale=1.7):
    Q = random_orthogonal(rng, (), 3)
    return scale * Q, rng.normal(size=3)


@pytest.fixture(scope="module")
def bindings():
    return {m: cage.bind(POINTS, CAGE_V, CAGE_F, m) for m in METHODS}


# --------------------------------------------------------------------------------------------
# Oracles


def _duffy_rule(order=40):
    t, w = np.polynomial.legendre.leggauss(order)
    t, w = 0.5 * (t + 1.0), 0.5 * w
    U, W = np.meshgrid(t, t, indexing="ij")
    b1, b2 = U * (1.0 - W), U * W
    return 1.0 - b1 - b2, b1, b2, U * np.outer(w, w)


def quadrature_coordinates(V, F, x, order=40):
    """Unnormalised mean value weights sum_f h_f ∫_f b_i / r^4 and Green coordinates
    (h_f / 4 pi) ∫_f b_i / r^3, (1 / 4 pi) ∫_f 1 / r, by brute-force quadrature."""
    b0, b1, b2, jac = _duffy_rule(order)
    mvc = np.zeros(len(V))
    phi = np.zeros(len(V))
    psi = np.zeros(len(F))
    for j, face in enumerate(F):
        p = V[face]
        n = np.cross(p[1] - p[0], p[2] - p[0])
        double_area = np.linalg.norm(n)
        n /= double_area
        h = n @ (p[0] - x)
        pts = b0[..., None] * p[0] + b1[..., None] * p[1] + b2[..., None] * p[2]
        r = np.linalg.norm(pts - x, axis=-1)
        for k, b in enumerate((b0, b1, b2)):
            mvc[face[k]] += h * np.sum(b * jac / r ** 4) * double_area
            phi[face[k]] += h / (4 * np.pi) * np.sum(b * jac / r ** 3) * double_area
        psi[j] = np.sum(jac / r) * double_area / (4 * np.pi)
    return mvc, phi, psi


# --------------------------------------------------------------------------------------------
# All methods


@pytest.mark.parametrize("method", METHODS)
def test_unchanged_cage_leaves_points_unchanged(bindings, method):
    out = bindings[method].evaluate(CAGE_V)
    assert out.shape == POINTS.shape
    assert rel_err(out, POINTS) <= EXACT_RTOL
    assert bindings[method].warnings == []


@pytest.mark.parametrize("method", METHODS)
def test_translation_of_everything_commutes(method, rng):
    """Binding translated data and deforming with a translated cage gives the translated
    result (the unit-scale normalisation and the log-exp origin are not tied to 0)."""
    t = np.array([30.0, -12.0, 7.5])
    a = cage.bind(POINTS, CAGE_V, CAGE_F, method).evaluate(bend(CAGE_V))
    b = cage.bind(POINTS + t, CAGE_V + t, CAGE_F, method).evaluate(bend(CAGE_V) + t)
    assert rel_err(b - t, a) <= EXACT_RTOL


@pytest.mark.parametrize("method", METHODS)
def test_chunking_and_threads_do_not_change_the_result(method):
    ref = cage.bind(POINTS, CAGE_V, CAGE_F, method).evaluate(bend(CAGE_V))
    other = cage.bind(POINTS, CAGE_V, CAGE_F, method, chunk_size=7, threads=1)
    assert rel_err(other.evaluate(bend(CAGE_V)), ref) <= 1e-12


def test_progress_reports_increasing_fractions():
    seen = []
    cage.bind(POINTS, CAGE_V, CAGE_F, "mvc", chunk_size=50, progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == pytest.approx(1.0)
    assert len(seen) == -(-len(POINTS) // 50)


@pytest.mark.parametrize("method", METHODS)
def test_inward_oriented_cage_is_flipped(method):
    flipped = cage.bind(POINTS, CAGE_V, CAGE_F[:, ::-1], method)
    assert any("flipped" in w for w in flipped.warnings)
    ref = cage.bind(POINTS, CAGE_V, CAGE_F, method)
    assert rel_err(flipped.evaluate(bend(CAGE_V)), ref.evaluate(bend(CAGE_V))) <= 1e-12


# --------------------------------------------------------------------------------------------
# Mean value coordinates


def test_mvc_affine_map_moves_points_by_that_map(bindings, rng):
    A = rng.normal(size=(3, 3))
    t = rng.normal(size=3)
    out = bindings["mvc"].evaluate(CAGE_V @ A.T + t)
    assert rel_err(out, POINTS @ A.T + t) <= EXACT_RTOL


def test_mvc_coordinates_sum_to_one_and_are_positive_in_a_convex_cage(bindings):
    W = bindings["mvc"].weights
    assert W.shape == (len(POINTS), len(CAGE_V))
    np.testing.assert_allclose(W.sum(axis=1), 1.0, rtol=0, atol=1e-13)
    assert W.min() > 0  # MVC are positive inside convex polyhedra
    np.testing.assert_allclose(W @ CAGE_V, POINTS, rtol=0, atol=1e-13)


def test_mvc_matches_quadrature_of_the_defining_integral():
    V, F = box_cage(2)
    X = np.array([[0.1, 0.2, -0.3], [-0.4, 0.0, 0.35], [0.0, 0.0, 0.0]])
    W = cage.bind(X, V, F, "mvc").weights
    for x, w in zip(X, W):
        raw, _, _ = quadrature_coordinates(V, F, x)
        np.testing.assert_allclose(w, raw / raw.sum(), rtol=0, atol=QUADRATURE_RTOL)


def test_mvc_nonconvex_cage_points_on_face_planes(rng):
    """A dent makes face planes cut through the interior; points on and near those planes
    (where the textbook formula divides by ~0) keep linear precision."""
    V, F = box_cage(4)
    dent = np.argmin(np.linalg.norm(V - [0.0, 0.0, 1.0], axis=1))
    V = V.copy()
    V[dent] = [0.0, 0.0, 0.1]
    faces = np.flatnonzero(np.any(F == dent, axis=1))
    normals = mesh.face_normals(V, F)
    X = []
    for f in faces:
        q = rng.uniform(-0.9, 0.9, size=(40, 3))
        q -= np.outer((q - V[F[f, 0]]) @ normals[f], normals[f])
        q += rng.choice([0.0, 1e-12, -1e-9, 1e-6], size=(40, 1)) * normals[f]
        X.append(q[np.all(np.abs(q) < 0.95, axis=1)])
    X = np.concatenate(X)
    b = cage.bind(X, V, F, "mvc")
    A = rng.normal(size=(3, 3))
    t = rng.normal(size=3)
    assert rel_err(b.evaluate(V @ A.T + t), X @ A.T + t) <= EXACT_RTOL
    np.testing.assert_allclose(b.weights.sum(axis=1), 1.0, rtol=0, atol=1e-12)


def test_edge_integrals_match_their_textbook_forms_at_edge_lines_and_ends(rng):
    """The per-edge integrals of a bind, in their fast forms (mean value: one atan and a
    branch on the sign of its denominator; Green: one log of end terms), against the
    textbook ``atan2(a L, a^2 + s_a s_b) / a`` and ``asinh(s_b / a) - asinh(s_a / a)`` on
    points where the branches turn: on edge lines inside and beyond the segments, near the
    ends, at cage vertices, and far away. Both agree to rounding relative to their size
    (measured 4e-16); a wrong branch would be off by pi / a or by a sign."""
    geo, center, size = cage._unit_geometry(*cage._check_cage(CAGE_V, CAGE_F)[:2])
    pa = geo.V[geo.edge_ends[:, 0]]
    pb = geo.V[geo.edge_ends[:, 1]]
    edges = rng.integers(0, geo.n_edges, size=64)
    t = rng.choice([-0.5, -1e-9, 0.0, 0.3, 1.0, 1.0 + 1e-9, 2.0], size=64)
    on_lines = pa[edges] + t[:, None] * (pb[edges] - pa[edges])
    X = np.concatenate([on_lines, on_lines + 1e-6 * rng.normal(size=on_lines.shape),
                        geo.V, 5.0 * rng.normal(size=(20, 3))])
    h, d, sa, sb = geo.linear_forms(X)
    a = np.sqrt(d.reshape(3 * geo.nf, -1)[geo.edge_corner] ** 2 + h[geo.edge_face] ** 2)
    a = np.maximum(a, cage_mvc._TINY_LENGTH)
    with np.errstate(divide="ignore", invalid="ignore"):
        fast = cage_mvc.edge_integrals(geo, h, d, sa, sb)
        textbook = np.arctan2(a * geo.edge_length[:, None], a * a + sa * sb) / a
    np.testing.assert_allclose(fast, textbook, rtol=1e-12, atol=0)
    fast = cage_green.edge_integrals(sa, sb, a * a)
    textbook = np.arcsinh(sb / a) - np.arcsinh(sa / a)
    # Both are finite everywhere (the floor of a); the log of a ratio near 1 (far points)
    # rounds relative to the point's largest value, not to each small one.
    assert np.all(np.isfinite(fast))
    scale = np.abs(textbook).max(axis=0)
    assert np.all(np.abs(fast - textbook) <= 1e-12 * scale)


def test_mvc_outside_points_keep_linear_precision(rng):
    X = np.concatenate([POINTS, 1.6 * SPHERE_V[:20]])
    b = cage.bind(X, CAGE_V, CAGE_F, "mvc")
    assert int(b.outside.sum()) == 20
    A = rng.normal(size=(3, 3))
    t = rng.normal(size=3)
    assert rel_err(b.evaluate(CAGE_V @ A.T + t), X @ A.T + t) <= EXACT_RTOL


# --------------------------------------------------------------------------------------------
# Green coordinates


def test_green_similarity_moves_points_by_that_similarity(bindings, rng):
    L, t = random_similarity(rng)
    out = bindings["green"].evaluate(CAGE_V @ L.T + t)
    assert rel_err(out, POINTS @ L.T + t) <= EXACT_RTOL


def test_green_reproduces_points_and_partitions_unity(bindings):
    b = bindings["green"]
    normals = mesh.face_normals(CAGE_V, CAGE_F)
    np.testing.assert_allclose(b.phi @ CAGE_V + b.psi @ normals, POINTS, rtol=0, atol=1e-13)
    np.testing.assert_allclose(b.phi.sum(axis=1), 1.0, rtol=0, atol=1e-13)


def test_green_matches_quadrature():
    V, F = box_cage(2)
    X = np.array([[0.1, 0.2, -0.3], [-0.4, 0.0, 0.35]])
    b = cage.bind(X, V, F, "green")
    for x, phi, psi in zip(X, b.phi, b.psi):
        _, phi_q, psi_q = quadrature_coordinates(V, F, x)
        np.testing.assert_allclose(phi, phi_q, rtol=0, atol=QUADRATURE_RTOL)
        np.testing.assert_allclose(psi, psi_q, rtol=0, atol=QUADRATURE_RTOL)


def test_green_stretch_factors():
    rng = np.random.default_rng(7)
    L, t = random_similarity(rng, scale=2.5)
    s = cage.cage_green.stretch_factors(CAGE_V, CAGE_V @ L.T + t, CAGE_F)
    np.testing.assert_allclose(s, 2.5, rtol=1e-13)
    # A right triangle stretched by 2 along one leg: singular values 2 and 1 -> sqrt(5/2).
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    s = cage.cage_green.stretch_factors(V, V * [2.0, 1.0, 1.0], np.array([[0, 1, 2]]))
    np.testing.assert_allclose(s, np.sqrt(2.5), rtol=1e-14)


def test_green_outside_points_are_continued_through_the_faces(rng):
    X = np.concatenate([POINTS, 1.5 * SPHERE_V[:20]])
    b = cage.bind(X, CAGE_V, CAGE_F, "green")
    assert int(b.outside.sum()) == 20
    L, t = random_similarity(rng)
    assert rel_err(b.evaluate(CAGE_V @ L.T + t), X @ L.T + t) <= EXACT_RTOL


# --------------------------------------------------------------------------------------------
# Log-exp blending


def edge_lengths(P, F):
    e = mesh.unique_edges(F)
    return np.linalg.norm(P[e[:, 0]] - P[e[:, 1]], axis=1)


def face_stretch(P0, P1, F):
    """Norm of the traceless stretch log of every face's map P0 -> P1, and its scale log."""
    _, S = polar.decompose(mesh.affine_maps(P0, P1, F))
    scale, stretch = affine.split_stretch(sym.log(S))
    return np.linalg.norm(stretch, axis=(1, 2)), scale


@pytest.mark.parametrize("degrees", [250.0, 180.0, 540.0])
def test_logexp_rigid_motion_past_half_turn_is_rigid(degrees, rng):
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    axis = rng.normal(size=3)
    R = so3.exp(np.radians(degrees) * axis / np.linalg.norm(axis))
    t = rng.normal(size=3) * 3
    out = b.evaluate(CAGE_V @ R.T + t)
    ratio = edge_lengths(out, SPHERE_F) / edge_lengths(POINTS, SPHERE_F)
    assert np.abs(ratio - 1.0).max() <= SHAPE_TOL
    assert rel_err(out, POINTS @ R.T + t) <= SHAPE_TOL


def test_logexp_rotation_strength_follows_a_spin_over_frames():
    """Spun in 30 degree steps to a full turn, with rotation strength 1/2 the mesh has turned
    half a turn: each call picks the branch nearest the previous one."""
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for deg in range(0, 361, 30):
        out = b.evaluate(CAGE_V @ so3.exp(np.radians(deg) * axis).T, rotation=0.5)
    half = so3.exp(np.pi * axis)
    o = b._origin
    assert rel_err(out, (POINTS - o) @ half.T + o) <= SHAPE_TOL
    ratio = edge_lengths(out, SPHERE_F) / edge_lengths(POINTS, SPHERE_F)
    assert np.abs(ratio - 1.0).max() <= SHAPE_TOL


def test_logexp_similarity_is_reproduced(bindings, rng):
    L, t = random_similarity(rng, scale=0.6)
    out = bindings["logexp"].evaluate(CAGE_V @ L.T + t)
    assert rel_err(out, POINTS @ L.T + t) <= SHAPE_TOL


def generated_cages():
    """(name, cage V, cage F, points inside): a box, an icosphere, a tall column and the
    column bent into a half circle (non-convex: face planes cut through the inside)."""
    V, F, P, _ = column_cage()
    SV, SF = icosphere(1)
    return [("box", CAGE_V, CAGE_F, POINTS), ("sphere", 1.2 * SV, SF, 0.9 * POINTS),
            ("column", V, F, P), ("arc", arc(V, 180.0), F, arc(P, 180.0))]


@pytest.mark.parametrize("case", generated_cages(), ids=lambda c: c[0])
def test_logexp_affine_map_moves_points_by_that_map(case, rng):
    """The issue's requirement: strengths 1, any affine map with det > 0 (a stretch x1.5 in x
    and /1.5 in z, then random ones spread x2 both ways, some turning past 180 degrees), every
    point within 1e-9 of the cage size of where the map takes it."""
    _, V, F, P = case
    b = cage.bind(P, V, F, "logexp")
    maps = [(np.diag([1.5, 1.0, 1.0 / 1.5]), np.zeros(3))]
    maps += [random_affine(rng) for _ in range(6)]
    R = so3.exp(np.radians(200.0) * np.array([0.6, 0.0, 0.8]))
    maps.append((R @ np.diag([1.5, 1.0, 0.7]), np.array([1.0, -2.0, 0.5])))
    for A, t in maps:
        assert np.linalg.det(A) > 0
        out = b.evaluate(V @ A.T + t)
        assert rel_err(out, P @ A.T + t) <= EXACT_RTOL
        assert b.last_warnings == []


def similarity_residual(P, Q):
    """Relative residual of the best similarity taking P onto Q (Umeyama's closed form)."""
    p, q = P - P.mean(axis=0), Q - Q.mean(axis=0)
    U, sigma, Wt = np.linalg.svd(q.T @ p)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Wt))])
    R = U @ D @ Wt
    s = np.trace(np.diag(sigma) @ D) / np.sum(p * p)
    return np.abs(q - s * p @ R.T).max() / np.linalg.norm(np.ptp(Q, axis=0))


@pytest.mark.parametrize("strengths", [
    {}, {"rotation": 0.0}, {"scale": 0.0}, {"stretch": 0.0}, {"rotation": 0.5, "scale": 2.0},
    {"rotation": 0.0, "scale": 0.0, "stretch": 0.0}, {"rotation": 1.5, "stretch": 0.3}])
def test_logexp_similarity_moves_points_by_a_similarity_at_any_strengths(strengths, rng):
    """A similarity of the cage (scale 1.6, a turn, a shift) with global strengths: the points
    move by a similarity, the one the strengths describe (rotation^rho, scale^kappa)."""
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    axis = rng.normal(size=3)
    omega = np.radians(130.0) * axis / np.linalg.norm(axis)
    t = rng.normal(size=3)
    out = b.evaluate(1.6 * CAGE_V @ so3.exp(omega).T + t, **strengths)
    assert similarity_residual(POINTS, out) <= EXACT_RTOL
    rho, kappa = strengths.get("rotation", 1.0), strengths.get("scale", 1.0)
    L = 1.6 ** kappa * so3.exp(rho * omega)
    expected = (POINTS - POINTS.mean(axis=0)) @ L.T
    assert rel_err(out - out.mean(axis=0), expected) <= EXACT_RTOL


@pytest.mark.parametrize("degrees", [90.0, 180.0])
def test_logexp_twisted_column_keeps_its_volume(degrees):
    """Twisting a column cage: log-exp blends the faces' rotations, so the mesh inside keeps
    its volume within 6 % (measured: 0.98 at 90 degrees, 0.95 at 180), where mean value
    coordinates, which blend positions, lose 13 % and 43 %; no triangle turns over."""
    V, F, P, PF = column_cage()
    rest = mesh.volume(P, PF)
    Vd = twist(V, degrees)
    out = cage.bind(P, V, F, "logexp").evaluate(Vd)
    mvc = cage.bind(P, V, F, "mvc").evaluate(Vd)
    ratio = mesh.volume(out, PF) / rest
    assert abs(ratio - 1.0) <= 0.06
    assert abs(ratio - 1.0) < abs(mesh.volume(mvc, PF) / rest - 1.0)
    turned = np.einsum("ij,ij->i", mesh.face_normals(out, PF), mesh.face_normals(mvc, PF))
    assert turned.min() > 0


@pytest.mark.parametrize("degrees", [90.0, 180.0])
def test_logexp_bent_column_follows_the_cage_like_mean_value(degrees):
    """Bending a column cage into an arc: log-exp stays within 5 % of the size of the mean
    value result (measured 1.3 % and 4.8 %) and its volume within 0.05 of mean value's."""
    V, F, P, PF = column_cage()
    Vd = arc(V, degrees)
    out = cage.bind(P, V, F, "logexp").evaluate(Vd)
    mvc = cage.bind(P, V, F, "mvc").evaluate(Vd)
    assert rel_err(out, mvc) <= 0.05
    rest = mesh.volume(P, PF)
    assert abs(mesh.volume(out, PF) - mesh.volume(mvc, PF)) / rest <= 0.05


def test_logexp_weights_are_a_local_partition_of_unity(bindings):
    W = bindings["logexp"].face_weights
    assert W.shape == (len(POINTS), len(CAGE_F))
    assert W.min() >= 0
    np.testing.assert_allclose(W.sum(axis=1), 1.0, rtol=0, atol=1e-6)
    plain = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp", cutoff=None).face_weights
    assert plain.min() > 0
    assert np.count_nonzero(W) < 0.8 * W.size  # the cutoff drops the far faces


def test_logexp_stretch_strength_zero_on_a_region():
    """Stretch strength 0 on the top faces of the cage: a ball near the top keeps every
    triangle's stretch at the identity while the cage is stretched; a ball near the bottom
    is stretched exactly as with full strength."""
    V, F = box_cage(4)
    top = np.all(V[F][:, :, 2] > 0.999, axis=1)
    ball_v, ball_f = icosphere(2)
    upper = 0.06 * ball_v + [0.1, -0.2, 0.88]
    lower = 0.06 * ball_v + [-0.1, 0.2, -0.88]
    P = np.concatenate([upper, lower])
    PF = np.concatenate([ball_f, ball_f + len(ball_v)])
    b = cage.bind(P, V, F, "logexp")
    rng = np.random.default_rng(11)
    Q = random_orthogonal(rng, (), 3)
    L = 1.2 * Q @ np.diag([1.6, 1.0, 1.0 / 1.6]) @ random_orthogonal(rng, (), 3).T
    Vd = V @ L.T + [0.3, -1.0, 2.0]

    out = b.evaluate(Vd, stretch=np.where(top, 0.0, 1.0))
    full = b.evaluate(Vd)
    stretch, scale = face_stretch(P, out, PF)
    full_stretch, _ = face_stretch(P, full, PF)
    m = len(ball_f)
    assert stretch[:m].max() <= SHAPE_TOL  # region: identity stretch
    assert full_stretch[:m].mean() > 0.1  # ... which full strength would not give
    np.testing.assert_allclose(stretch[m:], full_stretch[m:], rtol=0, atol=SHAPE_TOL)
    assert stretch[m:].mean() > 0.1  # elsewhere the cage's stretch reaches the mesh
    assert np.ptp(scale[:m]) <= SHAPE_TOL  # the region only scales, uniformly

    # The same as per-vertex strengths (1 everywhere but the top side's vertices).
    per_vertex = np.where(V[:, 2] > 0.999, 0.0, 1.0)
    out_v = b.evaluate(Vd, stretch=per_vertex)
    assert face_stretch(P, out_v, PF)[0][:m].max() <= SHAPE_TOL


def test_logexp_scale_strength_zero_keeps_the_size(bindings):
    b = bindings["logexp"]
    grown = b.evaluate(2.0 * CAGE_V, scale=0.0)
    ratio = edge_lengths(grown, SPHERE_F) / edge_lengths(POINTS, SPHERE_F)
    np.testing.assert_allclose(ratio, 1.0, rtol=0, atol=1e-9)
    ratio = edge_lengths(b.evaluate(2.0 * CAGE_V), SPHERE_F) / edge_lengths(POINTS, SPHERE_F)
    np.testing.assert_allclose(ratio, 2.0, rtol=0, atol=1e-6)


def test_logexp_strengths_given_to_bind_are_the_defaults():
    V = 2.0 * CAGE_V
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp", scale=0.0)
    plain = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    np.testing.assert_allclose(b.evaluate(V), plain.evaluate(V, scale=0.0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.evaluate(V, scale=1.0), plain.evaluate(V), rtol=0, atol=1e-12)
    _raises(r"rotation", cage.bind, POINTS, CAGE_V, CAGE_F, "logexp", rotation=-2.0)


# --------------------------------------------------------------------------------------------
# On and near the cage; outside; inverted faces


def _cage_probes():
    """A face centroid, a point on an edge shared by two sides, a box corner; each with the
    cage's inward normal there (touching faces' normals weighted by their angle at the point:
    the direction along which log-exp takes its limit on the cage)."""
    V, F = CAGE_V, CAGE_F
    normals = mesh.face_normals(V, F)
    face = 5
    on_face = V[F[face]].mean(axis=0)
    corner = np.argmin(np.linalg.norm(V / np.abs(V).max(axis=0) - [1, 1, 1], axis=1))
    # A point 0.3 of the way along a cage edge of the box's x = +1, y = +1 rim.
    rim = np.flatnonzero((np.abs(V[:, 0] - V[:, 0].max()) < 1e-12)
                         & (np.abs(V[:, 1] - V[:, 1].max()) < 1e-12))
    rim = rim[np.argsort(V[rim, 2])]
    on_edge = 0.7 * V[rim[1]] + 0.3 * V[rim[2]]
    edge_dir = -np.array([1.0, 1.0, 0.0]) / np.sqrt(2.0)
    corner_dir = -np.sign(V[corner]) / np.sqrt(3.0)  # three sides, a right angle each
    return [("face", on_face, -normals[face]), ("edge", on_edge, edge_dir),
            ("vertex", V[corner], corner_dir)]


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("where", ["face", "edge", "vertex"])
def test_points_on_and_just_off_the_cage_are_finite_and_continuous(method, where):
    """Mean value and Green deformations are continuous through the cage everywhere. Log-exp
    blends face maps, which disagree off their own face, and its face shares seen from outside
    a corner differ from those seen from inside: there it is continuous up to the cage (the
    value on the cage is the limit from inside) but not through it."""
    _, p, inward = next(probe for probe in _cage_probes() if probe[0] == where)
    size = np.linalg.norm(np.ptp(CAGE_V, axis=0))
    eps = 1e-7 * size
    X = np.stack([p, p + eps * inward, p - eps * inward])
    b = cage.bind(np.concatenate([POINTS, X]), CAGE_V, CAGE_F, method)
    assert bool(b.on_cage[-3]) and not b.on_cage[-2] and not b.on_cage[-1]
    assert int(b.outside.sum()) == 1  # the point just outside
    for pose in (CAGE_V, bend(CAGE_V), 1.3 * CAGE_V):
        out = b.evaluate(pose)[-3:]
        assert np.all(np.isfinite(out))
        scale = np.linalg.norm(np.ptp(pose, axis=0))
        assert np.abs(out[1] - out[0]).max() <= CONTINUITY_TOL * scale
        if method != "logexp" or where != "vertex":
            assert np.abs(out[2] - out[0]).max() <= CONTINUITY_TOL * scale


def test_mvc_on_the_cage_are_the_cage_coordinates():
    probes = _cage_probes()
    X = np.stack([p for _, p, _ in probes])
    W = cage.bind(X, CAGE_V, CAGE_F, "mvc").weights
    np.testing.assert_allclose(W @ CAGE_V, X, rtol=0, atol=1e-14)
    assert np.count_nonzero(W[0]) == 3 and np.count_nonzero(W[1]) == 2
    assert np.count_nonzero(W[2]) == 1 and W[2].max() == 1.0


@pytest.mark.parametrize("method, words", [("mvc", "mean value coordinates extrapolate"),
                                           ("green", "Green coordinates continue"),
                                           ("logexp", "log-exp blends the face maps")])
def test_outside_points_are_counted_in_a_warning(method, words):
    """The warning says how many, what the method does with them and what to change."""
    X = np.concatenate([POINTS, [[3.0, 0, 0], [0, 2.5, 0.3]]])
    b = cage.bind(X, CAGE_V, CAGE_F, method)
    assert b.outside.tolist() == [False] * len(POINTS) + [True, True]
    assert b.warnings == [cage.outside_warning(method, 2, len(X))]
    assert f"2 of {len(X)} point(s) lie outside" in b.warnings[0]
    assert words in b.warnings[0] and "enlarge the cage" in b.warnings[0]
    assert np.all(np.isfinite(b.evaluate(bend(CAGE_V))))


def test_logexp_outside_points_keep_affine_precision(rng):
    """What the log-exp outside warning promises: the faces' maps are all the affine map."""
    X = np.concatenate([POINTS, 1.6 * SPHERE_V[:20]])
    b = cage.bind(X, CAGE_V, CAGE_F, "logexp")
    assert int(b.outside.sum()) == 20
    A, t = random_affine(rng)
    assert rel_err(b.evaluate(CAGE_V @ A.T + t), X @ A.T + t) <= EXACT_RTOL


def test_inverted_cage_face_gives_finite_result_and_count():
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    V = CAGE_V.copy()
    k = np.argmin(np.linalg.norm(V - [0.5, 0.45, 1.1], axis=1))
    V[k] = [0.5, 0.45, -1.5]  # pushed through the cage: its faces turn inside out
    out = b.evaluate(V)
    assert np.all(np.isfinite(out))
    assert len(b.last_warnings) == 1 and "face(s)" in b.last_warnings[0]
    turned = int(b.last_warnings[0].split()[0])
    assert turned == np.count_nonzero(np.any(CAGE_F == k, axis=1))
    for method in ("mvc", "green"):
        assert np.all(np.isfinite(cage.bind(POINTS, CAGE_V, CAGE_F, method).evaluate(V)))
    b.evaluate(CAGE_V)
    assert b.last_warnings == []


def test_collapsed_and_mirrored_cages_fall_back_to_mean_value():
    b = cage.bind(POINTS, CAGE_V, CAGE_F, "logexp")
    mvc = cage.bind(POINTS, CAGE_V, CAGE_F, "mvc")
    mirrored = CAGE_V * [-1.0, 1.0, 1.0]
    out = b.evaluate(mirrored)  # every face turned inside out
    assert b.last_warnings and str(len(CAGE_F)) in b.last_warnings[0]
    # float32 fallback weights: ~1e-7 of the displacement
    assert rel_err(out, mvc.evaluate(mirrored)) <= 1e-6
    V = CAGE_V.copy()
    a, c = CAGE_F[0, :2]
    V[a] = V[c]  # two faces collapse to segments
    assert np.all(np.isfinite(b.evaluate(V))) and b.last_warnings


# --------------------------------------------------------------------------------------------
# Bad input


def _raises(match, func, *args, **kwargs):
    with pytest.raises(ValueError, match=match):
        func(*args, **kwargs)


def test_open_cage_is_refused_with_the_number_of_boundary_edges():
    _raises(r"3 boundary edge", cage.bind, POINTS, CAGE_V, CAGE_F[1:])


def test_non_manifold_cage_is_refused():
    F = np.concatenate([CAGE_F, CAGE_F[:2]])
    _raises(r"non-manifold edge", cage.bind, POINTS, CAGE_V, F)


def test_inconsistently_oriented_cage_is_refused():
    F = CAGE_F.copy()
    F[0] = F[0, ::-1]
    _raises(r"orientations disagree across 3 edge", cage.bind, POINTS, CAGE_V, F)


def test_zero_area_cage_face_is_refused():
    V = CAGE_V.copy()
    a, b, c = CAGE_F[0]
    V[c] = 0.5 * (V[a] + V[b])  # flattens face 0 (and distorts its neighbours)
    _raises(r"zero area", cage.bind, POINTS, V, CAGE_F)


def test_cage_enclosing_no_point_is_refused():
    _raises(r"encloses none", cage.bind, POINTS + 10.0, CAGE_V, CAGE_F)
    # inside the bounding box but outside the (dented) cage
    V, F = box_cage(2)
    top = np.argmin(np.linalg.norm(V - [0, 0, 1], axis=1))
    V[top] = [0, 0, -0.8]
    _raises(r"encloses none", cage.bind, [[0.0, 0.0, 0.5]], V, F)


@pytest.mark.parametrize("points, match", [
    (POINTS[:, :2], r"points"), (np.zeros((0, 3)), r"points"),
    (np.full((2, 3), np.nan), r"NaN"),
])
def test_bad_points_are_refused(points, match):
    _raises(match, cage.bind, points, CAGE_V, CAGE_F)


def test_bad_cage_arrays_and_options_are_refused():
    _raises(r"V: expected shape", cage.bind, POINTS, CAGE_V[:, :2], CAGE_F)
    _raises(r"F: expected shape", cage.bind, POINTS, CAGE_V, CAGE_F[:, :2])
    _raises(r"out of range", cage.bind, POINTS, CAGE_V, CAGE_F + 1000)
    _raises(r"method", cage.bind, POINTS, CAGE_V, CAGE_F, "harmonic")
    _raises(r"unknown option", cage.bind, POINTS, CAGE_V, CAGE_F, "mvc", cutoff=(0.1, 0.2))
    _raises(r"cutoff", cage.bind, POINTS, CAGE_V, CAGE_F, "logexp", cutoff=(0.3, 0.2))
    _raises(r"chunk_size", cage.bind, POINTS, CAGE_V, CAGE_F, "mvc", chunk_size=0)
    _raises(r"at least 4", cage.bind, POINTS, CAGE_V, CAGE_F[:2])


def test_deform_refuses_a_changed_cage_topology_and_bad_strengths(bindings):
    for method in METHODS:
        _raises(r"topology changed", bindings[method].evaluate, CAGE_V[:-1])
        _raises(r"expected shape", bindings[method].evaluate, CAGE_V[:, :2])
    _raises(r"logexp", bindings["mvc"].evaluate, CAGE_V, stretch=0.5)
    b = bindings["logexp"]
    _raises(r">= 0", b.evaluate, CAGE_V, stretch=-1.0)
    _raises(r"per-vertex", b.evaluate, CAGE_V, scale=np.ones(7))
    _raises(r"unknown strength", b.evaluate, CAGE_V, twist=1.0)
