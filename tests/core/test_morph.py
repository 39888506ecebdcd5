"""core.morph: as-rigid-as-possible shape-key morphing (docs/formulas.md, morph).

Every mesh is generated (tests/core/morph_meshes.py, imported as ``mm``) and every random draw
is seeded, so each test is deterministic. The oracles are independent of ``core`` where that is
cheap: rigid motions come from scipy's Rotation; barycenters, normals and edge lengths are
computed here with numpy. The enclosed volume uses ``core.mesh.volume`` (checked here against
the prism's closed form), and ``core.mesh.unique_edges`` / ``face_adjacency`` list the edges
and the neighbouring faces.

Some tests are regressions for bugs this suite found (fixed values kept in the caller's
order, soft-only components, whole turns along one oriented axis per component).
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import morph_meshes as mm
from core import facegraph, mesh, morph
from sampling import expect_value_error

# ----------------------------------------------------------------------------- tolerances

# Reproduction of the key shapes at t = 0 and t = 1, relative to the bounding-box diagonal:
# the requirement. At t = 0 and 1 the face maps are exactly the source's and the
# target's gradients, so the solve is exact up to rounding (measured ~1e-14): 1e-6 leaves room
# for ill-conditioned meshes and still fails any wrong map, branch or placement.
SHAPE_TOL = 1e-6
# Rigid motions keep every edge length to this relative error: the requirement
# (measured ~1e-14, every face map is then the same rotation and the solve is exact).
RIGID_TOL = 1e-6
# Positions of rigid frames against the closed-form motion c(t) + R(t) (x - c0), relative to
# the bounding-box diagonal: same budget as SHAPE_TOL.
MOTION_TOL = 1e-6
# Barycenter placement is one translation computed from the solved positions, so it is exact
# up to rounding of an average (measured ~1e-15): 1e-9 of the bounding-box diagonal.
BARYCENTER_TOL = 1e-9
# Loose vertices and hard-constrained vertices are copied from (1 - t) a + t b or from the
# curve, never solved for: only the rounding of one blend (a few ulps of the coordinates).
COPY_TOL = 1e-12
# A hard path constraint: the requirement, relative to the bounding-box diagonal.
PATH_TOL = 1e-6
# The two-key morph against the one-key N-way blend: the same system, with the stretch
# exponential evaluated by two routes (eigenbasis kept from prepare versus sym.exp per call),
# which differ by ~1e-15 relative (measured 6e-16): 1e-9 relative to the largest coordinate.
BLEND_RTOL = 1e-9
# Angles read from rigid frames (SVD fit of exact rigid motions, ~1e-14 rad).
ANGLE_TOL = 1e-9
# The rotation field of an in-plane bend is coaxial (about z): consistent branches differ
# between neighbours by exactly the geodesic angle between their rotations; allow rounding.
BRANCH_TOL = 1e-9

# Strip bent through 270 and 540 degrees: the bounds on max |l / l0 - 1| at t = 0.5
# (the lead measured 0.061 and 0.125; the target shapes themselves carry 0.118 and 0.237).
STRIP_LIMITS = {270: 0.08, 540: 0.15}
# A uniform bend's in-betweens are uniform bends of smaller curvature, so no sampled frame
# should stretch more than the target does; 0.01 absorbs the discretisation of the arc.
STRIP_OVERSHOOT = 0.01
# "Folds": a flipped triangle, or an edge stretched or shrunk by more than half its length.
FOLD_ERROR = 0.5

# Closed tube bent 150 degrees: the bounds. Volume of the morph stays within 2% of the
# rest volume (measured: within 0.8%); the linear blend loses more than 10% somewhere
# (closed form for a continuous tube: 1/2 + sin(150 deg) / (2 * 150 deg) = 0.595 at t = 0.5).
VOLUME_TOL = 0.02
LINEAR_VOLUME_LOSS = 0.10

# Samples of t: 11 in [0, 1] (the "every sampled t"), and 21 where a fold could hide
# between coarser samples.
T_SAMPLES = np.linspace(0.0, 1.0, 11)
T_FINE = np.linspace(0.0, 1.0, 21)
T_EXTRAPOLATE = (-0.5, 1.5)

INTERPOLATIONS = ("logexp", "linear_stretch")
interpolations = pytest.mark.parametrize("interpolation", INTERPOLATIONS)

# --------------------------------------------------------------------------------- helpers


def bbox_size(*poses):
    """Bounding-box diagonal of all the given poses together."""
    X = np.vstack(poses)
    return float(np.linalg.norm(np.ptp(X, axis=0)))


def edge_lengths(X, E):
    return np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)


def edge_error(X, X0, E):
    """max |l / l0 - 1| over the edges E."""
    return float(np.max(np.abs(edge_lengths(X, E) / edge_lengths(X0, E) - 1.0)))


def normal_z(X, F):
    """z-component of the (unnormalised) face normals."""
    e1 = X[F[:, 1]] - X[F[:, 0]]
    e2 = X[F[:, 2]] - X[F[:, 0]]
    return e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]


def vertex_masses(V, F):
    """Lumped vertex areas: a third of the area of every adjacent face (source pose)."""
    e1 = V[F[:, 1]] - V[F[:, 0]]
    e2 = V[F[:, 2]] - V[F[:, 0]]
    area = 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)
    m = np.zeros(len(V))
    np.add.at(m, F.reshape(-1), np.repeat(area / 3.0, 3))
    return m


def barycenter(X, idx, m):
    return (m[idx, None] * X[idx]).sum(axis=0) / m[idx].sum()


def rotation(axis, degrees):
    axis = np.asarray(axis, dtype=np.float64)
    return Rotation.from_rotvec(np.radians(degrees) * axis / np.linalg.norm(axis)).as_matrix()


def fit_rotation(X0, X):
    """The rotation R that best maps X0 onto X (centred, least squares; exact for rigid X)."""
    a = X0 - X0.mean(axis=0)
    b = X - X.mean(axis=0)
    U, _, Wt = np.linalg.svd(b.T @ a)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Wt))])
    return U @ D @ Wt


def angle_of(R):
    return float(np.linalg.norm(Rotation.from_matrix(R).as_rotvec()))


def rigid_frame(V, c0, c1, omega, t):
    """Closed-form frame of a rigid morph: the barycenter on its straight path, the shape
    turned by t omega (any angle, scipy's exp) about it."""
    R = Rotation.from_rotvec(t * np.asarray(omega)).as_matrix()
    return (1.0 - t) * c0 + t * c1 + (V - c0) @ R.T


def geodesic_angles(omega, pairs):
    """Angle of R_i^T R_j for the face pairs (their rotations rebuilt from omega by scipy)."""
    R = Rotation.from_rotvec(omega)
    rel = R[pairs[:, 0]].inv() * R[pairs[:, 1]]
    return np.linalg.norm(rel.as_rotvec(), axis=1)


def assert_consistent_branches(plan, F):
    """For a coaxial (in-plane) rotation field, neighbouring faces' rotation vectors differ by
    the geodesic angle between their rotations: no 2 pi jump anywhere on the face graph."""
    pairs = mesh.face_adjacency(F)
    jump = np.linalg.norm(plan.omega[pairs[:, 0]] - plan.omega[pairs[:, 1]], axis=1)
    geo = geodesic_angles(plan.omega, pairs)
    worst = int(np.argmax(jump - geo))
    assert jump[worst] <= geo[worst] + BRANCH_TOL, (
        f"faces {pairs[worst]} take branches {np.degrees(jump[worst]):.1f} deg apart for a "
        f"{np.degrees(geo[worst]):.1f} deg step")


def strip_case(degrees):
    V, F = mm.strip()
    return V, mm.bend(V, np.radians(degrees), 20.0), F


def tube_case(degrees=150.0):
    V, F = mm.capped_tube(radius=0.5, length=4.0, around=16, along=24)
    return V, mm.bend(V, np.radians(degrees), 4.0), F


def grid_wave_case():
    V, F = mm.grid(8, 6, 4.0, 3.0, alternate=True)
    return V, mm.wave(V), F


def island_parts():
    """Three islands (quads split in two, a prism with hexagon caps fanned, a non-manifold
    fin) and two loose vertices numbered last, with the index ranges of each part."""
    Vq, _ = mm.grid(3, 2, 1.5, 1.0)
    Fq = mm.fan_triangulate(mm.grid_quads(3, 2))
    Vp, polys = mm.prism_polygons(sides=6, radius=0.6, height=0.8, origin=(3.0, 0.0, 0.0))
    Fp = mm.fan_triangulate(polys)
    Vf, Ff = mm.fin(origin=(0.0, 3.0, 0.0))
    loose = np.array([[5.0, 5.0, 5.0], [-2.0, 1.0, 0.5]])
    V, F, parts = mm.combine((Vq, Fq), (Vp, Fp), (Vf, Ff), (loose, np.zeros((0, 3))))
    return V, F, parts


# Each island's own rigid motion: (axis, degrees, translation).
ISLAND_MOTIONS = (
    ((1.0, 1.0, 0.0), 120.0, (2.0, 0.0, 1.0)),
    ((0.3, -0.2, 1.0), 250.0, (-1.0, 3.0, 0.0)),
    ((1.0, 0.0, 0.0), 45.0, (0.0, 0.0, -2.0)),
)
LOOSE_TARGETS = np.array([[4.0, 6.0, 3.0], [-3.0, 0.0, 2.5]])


def islands_rigid_case():
    V, F, parts = island_parts()
    T = V.copy()
    for idx, (axis, degrees, shift) in zip(parts[:3], ISLAND_MOTIONS):
        c = V[idx].mean(axis=0)
        T[idx] = c + (V[idx] - c) @ rotation(axis, degrees).T + shift
    T[parts[3]] = LOOSE_TARGETS
    return V, T, F, parts


def islands_deformed_case():
    """The islands, each deformed differently (not rigidly), loose vertices moved."""
    V, F, parts = island_parts()
    T = V.copy()
    q, p, f, loose = parts
    T[q] = mm.wave(V[q], amplitude=0.2, wavelength=1.5)
    T[p] = (V[p] - V[p].mean(0)) @ (rotation((0, 1, 1), 200.0) @ np.diag([1.3, 0.8, 1.1])).T
    T[f] = V[f] @ rotation((0, 0, 1), 70.0).T + [0.0, 0.0, 0.3]
    T[f[2]] += [0.0, 0.0, 0.4]
    T[loose] = LOOSE_TARGETS
    return V, T, F


SHAPE_CASES = {
    "strip_270": lambda: strip_case(270.0),
    "tube_150": tube_case,
    "grid_wave": grid_wave_case,
    "islands": islands_deformed_case,
}


# ------------------------------------------------------------ 1. endpoints reproduce keys


@pytest.mark.parametrize("area_weighting", [True, False], ids=["area", "uniform"])
@interpolations
@pytest.mark.parametrize("case", sorted(SHAPE_CASES))
def test_endpoints_reproduce_source_and_target(case, interpolation, area_weighting):
    V, T, F = SHAPE_CASES[case]()
    plan = morph.bind(V, T, F, interpolation=interpolation,
                               area_weighting=area_weighting)
    scale = bbox_size(V, T)
    for t, expected in ((0.0, V), (1.0, T)):
        X = plan.evaluate(t)
        assert X.shape == V.shape
        err = np.abs(X - expected).max() / scale
        assert err <= SHAPE_TOL, f"t = {t}: off by {err:.3g} of the bounding box"


def test_islands_reproduce_the_keys_at_both_ends():
    V, T, F = islands_deformed_case()
    plan = morph.bind(V, T, F)
    scale = bbox_size(V, T)
    assert np.abs(plan.evaluate(0.0) - V).max() <= SHAPE_TOL * scale
    assert np.abs(plan.evaluate(1.0) - T).max() <= SHAPE_TOL * scale


def test_inputs_are_not_modified():
    V, T, F = grid_wave_case()
    copies = V.copy(), T.copy(), F.copy()
    plan = morph.bind(V, T, F)
    plan.evaluate(0.3)
    morph.bind_blend(V, [T], F).evaluate([0.3])
    for before, after in zip(copies, (V, T, F)):
        np.testing.assert_array_equal(before, after)


# ---------------------------------------------------------------- 2. rigid motions stay rigid


def rigid_tube_case(rng, degrees=200.0):
    V, F = mm.capped_tube(radius=0.5, length=3.0, around=10, along=12)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    T = V @ rotation(axis, degrees).T + rng.normal(size=3) * 2.0
    return V, T, F, axis


@interpolations
def test_rigid_target_gives_rigid_frames(rng, interpolation):
    V, T, F, _ = rigid_tube_case(rng)
    E = mesh.unique_edges(F)
    plan = morph.bind(V, T, F, interpolation=interpolation)
    for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
        X = plan.evaluate(t)
        assert np.all(np.isfinite(X))
        err = edge_error(X, V, E)
        assert err <= RIGID_TOL, f"t = {t}: edge length error {err:.3g}"


def test_rigid_200_degrees_takes_the_least_rotation_unless_turned(rng):
    """200 deg about u is 160 deg about -u in the principal log: the least-total-rotation rule
    takes the 160 deg way; one turn against it (turns = -1) gives 200 deg about u, one turn
    with it (turns = +1) 520 deg about -u. Every frame is the closed-form rigid motion."""
    V, T, F, u = rigid_tube_case(rng)
    m = vertex_masses(V, F)
    everything = np.arange(len(V))
    c0, c1 = barycenter(V, everything, m), barycenter(T, everything, m)
    scale = bbox_size(V, T)
    expected = {0: -np.radians(160.0) * u, -1: np.radians(200.0) * u,
                1: -np.radians(520.0) * u}
    half_angle = {0: 80.0, -1: 100.0, 1: 100.0}  # 520 / 2 = 260 deg reads as 100 deg
    for turns, omega in expected.items():
        plan = morph.bind(V, T, F, turns=turns)
        np.testing.assert_allclose(plan.omega, np.broadcast_to(omega, plan.omega.shape),
                                   atol=ANGLE_TOL, err_msg=f"turns = {turns}")
        for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
            X = plan.evaluate(t)
            err = np.abs(X - rigid_frame(V, c0, c1, omega, t)).max() / scale
            assert err <= MOTION_TOL, f"turns = {turns}, t = {t}: off by {err:.3g}"
        mid = angle_of(fit_rotation(V, plan.evaluate(0.5)))
        assert abs(np.degrees(mid) - half_angle[turns]) <= np.degrees(ANGLE_TOL), (
            f"turns = {turns}: {np.degrees(mid):.6f} deg at t = 0.5")
    # turns = -1 and +1 agree at t = 0.5 (100 deg = 260 deg the other way) but not at 0.25.
    a = angle_of(fit_rotation(V, morph.bind(V, T, F, turns=-1).evaluate(0.25)))
    b = angle_of(fit_rotation(V, morph.bind(V, T, F, turns=1).evaluate(0.25)))
    assert abs(a - np.radians(50.0)) <= ANGLE_TOL and abs(b - np.radians(130.0)) <= ANGLE_TOL


# ------------------------------------------------------------------- 3. strip bent in plane


@pytest.mark.parametrize("degrees", sorted(STRIP_LIMITS))
@interpolations
def test_bent_strip_never_flips_and_stretches_little(degrees, interpolation):
    V, T, F = strip_case(degrees)
    E = mesh.unique_edges(F)
    plan = morph.bind(V, T, F, interpolation=interpolation)
    assert_consistent_branches(plan, F)
    sign0 = np.sign(normal_z(V, F))
    assert np.all(sign0 > 0)
    target_error = edge_error(T, V, E)
    for t in T_FINE:
        X = plan.evaluate(t)
        flipped = int(np.sum(np.sign(normal_z(X, F)) != sign0))
        assert flipped == 0, f"t = {t}: {flipped} flipped triangle(s)"
        err = edge_error(X, V, E)
        assert err <= target_error + STRIP_OVERSHOOT, (
            f"t = {t}: edge error {err:.4f} above the target's {target_error:.4f}")
    mid = edge_error(plan.evaluate(0.5), V, E)
    assert mid <= STRIP_LIMITS[degrees], f"max |l/l0 - 1| = {mid:.4f} at t = 0.5"


@pytest.mark.parametrize("degrees", sorted(STRIP_LIMITS))
def test_bent_strip_with_principal_angles_folds(degrees):
    """The control: without rotation consistency the faces past 180 deg take the short way
    back, and the strip folds. If this ever passes, the strip test above proves nothing."""
    V, T, F = strip_case(degrees)
    E = mesh.unique_edges(F)
    plan = morph.bind(V, T, F, rotation_consistency=False)
    sign0 = np.sign(normal_z(V, F))
    flipped = max(int(np.sum(np.sign(normal_z(plan.evaluate(t), F)) != sign0)) for t in T_FINE)
    mid = edge_error(plan.evaluate(0.5), V, E)
    assert flipped > 0 or mid > FOLD_ERROR, (flipped, mid)


def test_strip_bent_through_several_turns_stays_consistent():
    V, T, F = strip_case(900.0)
    E = mesh.unique_edges(F)
    plan = morph.bind(V, T, F)
    target_error = edge_error(T, V, E)
    worst = max(edge_error(plan.evaluate(t), V, E) for t in T_SAMPLES)
    assert worst <= target_error + STRIP_OVERSHOOT, (worst, target_error)
    assert_consistent_branches(plan, F)


# ----------------------------------------------------------------------- 4. tube keeps volume


@interpolations
def test_bent_tube_keeps_its_volume_where_the_linear_blend_loses_it(interpolation):
    V, T, F = tube_case(150.0)
    rest = mesh.volume(V, F)
    # Cross-check of the oracle: a 16-gon prism of radius 0.5 and length 4.
    prism = 0.5 * 16 * 0.5 ** 2 * np.sin(2 * np.pi / 16) * 4.0
    assert abs(rest - prism) <= 1e-12 * prism  # a sum of ~800 O(1) terms: rounding only
    plan = morph.bind(V, T, F, interpolation=interpolation)
    morph_ratio = np.array([mesh.volume(plan.evaluate(t), F) for t in T_FINE]) / rest
    linear_ratio = np.array([mesh.volume((1 - t) * V + t * T, F) for t in T_FINE]) / rest
    assert np.all(np.abs(morph_ratio - 1.0) <= VOLUME_TOL), (
        f"morph volume ratio in [{morph_ratio.min():.4f}, {morph_ratio.max():.4f}]")
    assert linear_ratio.min() < 1.0 - LINEAR_VOLUME_LOSS, (
        f"linear blend only dips to {linear_ratio.min():.4f}: the test mesh proves nothing")


# ------------------------------------------- 5. islands, n-gons, non-manifold, loose vertices


def test_islands_each_follow_their_own_rigid_motion_and_barycenter():
    V, T, F, parts = islands_rigid_case()
    plan = morph.bind(V, T, F)
    assert plan.components == 3
    assert plan.excluded_faces == 0 and plan.warnings == []
    m = vertex_masses(V, F)
    scale = bbox_size(V, T)
    for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
        X = plan.evaluate(t)
        assert np.all(np.isfinite(X))
        for k, (idx, (axis, degrees, _)) in enumerate(zip(parts[:3], ISLAND_MOTIONS)):
            c0, c1 = barycenter(V, idx, m), barycenter(T, idx, m)
            c = barycenter(X, idx, m)
            assert np.abs(c - ((1 - t) * c0 + t * c1)).max() <= BARYCENTER_TOL * scale, (
                f"island {k}, t = {t}: barycenter off its straight path")
            # The least rotation of each island (principal vector: 250 deg reads as 110 deg).
            omega = Rotation.from_matrix(rotation(axis, degrees)).as_rotvec()
            err = np.abs(X[idx] - rigid_frame(V[idx], c0, c1, omega, t)).max() / scale
            assert err <= MOTION_TOL, f"island {k}, t = {t}: not its rigid motion ({err:.3g})"
        loose = parts[3]
        np.testing.assert_allclose(X[loose], (1 - t) * V[loose] + t * T[loose],
                                   rtol=0, atol=COPY_TOL * scale)


def test_islands_of_general_shape_morph_finitely():
    V, T, F = islands_deformed_case()
    for interpolation in INTERPOLATIONS:
        plan = morph.bind(V, T, F, interpolation=interpolation)
        for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
            assert np.all(np.isfinite(plan.evaluate(t))), (interpolation, t)


def test_loose_vertex_numbered_between_islands_moves_linearly():
    Va, Fa = mm.grid(2, 2)
    Vb, Fb = mm.grid(2, 2, origin=(3.0, 0.0, 0.0))
    V, F, (_, loose, _) = mm.combine((Va, Fa), ([[9.0, 9.0, 9.0]], np.zeros((0, 3))),
                                         (Vb, Fb))
    T = V + [1.0, 2.0, 3.0]
    T[loose] = [-5.0, -5.0, -5.0]
    plan = morph.bind(V, T, F)
    X = plan.evaluate(0.5)
    np.testing.assert_allclose(X[loose], 0.5 * (V[loose] + T[loose]), rtol=0,
                               atol=COPY_TOL * bbox_size(V, T))


# --------------------------------------------------------- 6. path constraints and turns


def bump_path(V, T, v, bump=(0.0, 0.0, 0.5)):
    """The straight path of vertex v plus a sine bump: the key positions at t = 0 and 1."""
    bump = np.asarray(bump)
    return lambda t: ((1 - t) * V[v] + t * T[v] + np.sin(np.pi * t) * bump)[None]


def test_hard_path_constraint_is_followed_exactly():
    V, T, F = grid_wave_case()
    v = 30  # an interior vertex
    path = bump_path(V, T, v)
    plan = morph.bind(V, T, F, path_constraints=[morph.PathConstraint([v], path)])
    scale = bbox_size(V, T)
    for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
        X = plan.evaluate(t)
        assert np.all(np.isfinite(X))
        err = np.abs(X[v] - path(t)[0]).max() / scale
        assert err <= PATH_TOL, f"t = {t}: {err:.3g} off the curve"
    # The curve passes through the keys, so the keys are still reproduced.
    assert np.abs(plan.evaluate(0.0) - V).max() <= SHAPE_TOL * scale
    assert np.abs(plan.evaluate(1.0) - T).max() <= SHAPE_TOL * scale


def test_hard_constraint_on_several_vertices_in_ascending_order():
    V, T, F = grid_wave_case()
    idx = np.array([0, 30, 62])
    bumps = np.array([[0.0, 0.0, 0.3], [0.2, 0.0, 0.0], [0.0, -0.3, 0.1]])

    def path(t):
        return (1 - t) * V[idx] + t * T[idx] + np.sin(np.pi * t) * bumps

    plan = morph.bind(V, T, F, path_constraints=[morph.PathConstraint(idx, path)])
    for t in T_SAMPLES:
        np.testing.assert_allclose(plan.evaluate(t)[idx], path(t), rtol=0,
                                   atol=PATH_TOL * bbox_size(V, T))


def test_hard_constraint_vertex_order_is_respected():
    V, T, F = grid_wave_case()
    idx = np.array([62, 30, 0])
    bumps = np.array([[0.0, -0.3, 0.1], [0.2, 0.0, 0.0], [0.0, 0.0, 0.3]])

    def path(t):
        return (1 - t) * V[idx] + t * T[idx] + np.sin(np.pi * t) * bumps

    plan = morph.bind(V, T, F, path_constraints=[morph.PathConstraint(idx, path)])
    np.testing.assert_allclose(plan.evaluate(0.5)[idx], path(0.5), rtol=0,
                               atol=PATH_TOL * bbox_size(V, T))


SOFT_WEIGHTS = (1e-2, 1.0, 1e2, 1e4)
# With the largest weight the vertex comes within this fraction of the bump of its curve: the
# penalty's residual falls like 1 / weight (measured 4e-5 of the bump at w = 1e4), so 1e-3
# passes with a margin of 25 and fails a weight that is not applied at full strength.
SOFT_CLOSE = 1e-3


def test_soft_constraint_gets_closer_as_its_weight_grows():
    """A soft constraint on a bumped curve, with a far corner pinned to its straight path
    (hard) so the component's translation is fixed: the distance to the curve falls strictly
    with the weight, from most of the bump at 1e-2 to a tiny fraction at 1e4."""
    V, T, F = grid_wave_case()
    v, far = 30, 0
    bump = 0.5
    path = bump_path(V, T, v, (0.0, 0.0, bump))
    pin = morph.PathConstraint([far], lambda t: (1 - t) * V[far] + t * T[far])
    for t in (0.25, 0.5, 0.75):
        dist = []
        for w in SOFT_WEIGHTS:
            plan = morph.bind(V, T, F, path_constraints=[
                pin, morph.PathConstraint([v], path, weight=w)])
            dist.append(np.linalg.norm(plan.evaluate(t)[v] - path(t)[0]))
        assert all(a > b for a, b in zip(dist, dist[1:])), (t, dist)
        # Measured at t = 0.5: 0.49 (w = 1e-2) and 2e-5 (w = 1e4) for a 0.5 bump.
        assert dist[0] > 0.5 * bump * np.sin(np.pi * t), (t, dist)
        assert dist[-1] < SOFT_CLOSE * bump, (t, dist)


def test_soft_constraint_alone_holds_a_component():
    V, T, F = grid_wave_case()
    v = 30
    path = bump_path(V, T, v)
    plan = morph.bind(V, T, F, path_constraints=[
        morph.PathConstraint([v], path, weight=1e4)])
    # As in the test above with a pin: w = 1e4 comes within 2e-5 of a 0.5 bump.
    assert np.linalg.norm(plan.evaluate(0.5)[v] - path(0.5)[0]) < SOFT_CLOSE * 0.5


def test_barycenter_follows_a_given_curve():
    V, T, F = grid_wave_case()
    m = vertex_masses(V, F)
    everything = np.arange(len(V))

    def curve(t):
        return np.array([np.cos(t), np.sin(t), t * t])

    plan = morph.bind(V, T, F, barycenter_paths={0: curve})
    for t in T_SAMPLES:
        c = barycenter(plan.evaluate(t), everything, m)
        assert np.abs(c - curve(t)).max() <= BARYCENTER_TOL * bbox_size(V, T), t


def test_one_extra_turn_adds_360_degrees(rng):
    """A 60 deg rigid turn: turns = 1 makes it 420 deg, so the face rotation vectors grow by
    exactly 2 pi, and the angle at t = 0.5 grows by 180 deg (30 -> 210 deg, which as a
    principal angle reads 150 deg about the other way)."""
    V, F = mm.capped_tube(radius=0.5, length=3.0, around=10, along=12)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    T = V @ rotation(u, 60.0).T + [1.0, 0.0, -1.0]
    p0 = morph.bind(V, T, F)
    p1 = morph.bind(V, T, F, turns=1)
    p2 = morph.bind(V, T, F, turns=2)
    n0, n1, n2 = (np.linalg.norm(p.omega, axis=1) for p in (p0, p1, p2))
    np.testing.assert_allclose(n0, np.radians(60.0), atol=ANGLE_TOL)
    np.testing.assert_allclose(n1 - n0, 2 * np.pi, atol=ANGLE_TOL)
    np.testing.assert_allclose(n2 - n0, 4 * np.pi, atol=ANGLE_TOL)
    R0 = fit_rotation(V, p0.evaluate(0.5))
    R1 = fit_rotation(V, p1.evaluate(0.5))
    half_turn = Rotation.from_rotvec(np.pi * u).as_matrix()
    np.testing.assert_allclose(R1, R0 @ half_turn, atol=ANGLE_TOL)
    assert abs(angle_of(R0) - np.radians(30.0)) <= ANGLE_TOL
    assert abs(angle_of(R1) - np.radians(150.0)) <= ANGLE_TOL  # 210 deg the other way
    # At t = 1 a whole turn more is the same target.
    scale = bbox_size(V, T)
    assert np.abs(p1.evaluate(1.0) - T).max() <= SHAPE_TOL * scale
    assert np.abs(p2.evaluate(1.0) - T).max() <= SHAPE_TOL * scale


def test_turns_per_component():
    Va, Fa = mm.grid(3, 3)
    Vb, Fb = mm.grid(3, 3, origin=(3.0, 0.0, 0.0))
    V, F, (a, b) = mm.combine((Va, Fa), (Vb, Fb))
    T = V.copy()
    for idx in (a, b):
        c = V[idx].mean(0)
        T[idx] = c + (V[idx] - c) @ rotation((0, 0, 1), 90.0).T
    plan = morph.bind(V, T, F, turns=[0, 1])
    theta = np.linalg.norm(plan.omega, axis=1)
    # Faces of island a come first (combine keeps the order), so they are component 0.
    np.testing.assert_allclose(theta[:len(Fa)], np.radians(90.0), atol=ANGLE_TOL)
    np.testing.assert_allclose(theta[len(Fa):], np.radians(450.0), atol=ANGLE_TOL)


def test_extra_turn_on_a_bend_whose_angle_changes_sign():
    V, F = mm.strip()
    # A 90 deg bend turned back by 45 deg: face angles run from -45 to +45 deg about z.
    T = mm.bend(V, np.radians(90.0), 20.0) @ rotation((0, 0, 1), -45.0).T
    E = mesh.unique_edges(F)
    p0 = morph.bind(V, T, F)
    p1 = morph.bind(V, T, F, turns=1)
    shift = p1.omega[:, 2] - p0.omega[:, 2]
    assert np.allclose(shift, shift[0]) and np.isclose(abs(shift[0]), 2 * np.pi), (
        f"per-face shift ranges over [{np.degrees(shift.min()):.0f}, "
        f"{np.degrees(shift.max()):.0f}] deg")
    assert edge_error(p1.evaluate(0.25), V, E) <= edge_error(T, V, E) + STRIP_OVERSHOOT


# ------------------------------------------------------------------------------ 7. N-way


def nway_case():
    V, F = mm.capped_tube(radius=0.5, length=4.0, around=12, along=16)
    keys = [mm.bend(V, np.radians(150.0), 4.0), mm.wave(V), V * [1.0, 1.5, 0.7]]
    return V, keys, F


def test_nway_one_hot_weights_reproduce_each_key_and_zeros_the_basis():
    V, keys, F = nway_case()
    plan = morph.bind_blend(V, keys, F)
    scale = bbox_size(V, *keys)
    for k, key in enumerate(keys):
        w = np.zeros(len(keys))
        w[k] = 1.0
        err = np.abs(plan.evaluate(w) - key).max() / scale
        assert err <= SHAPE_TOL, f"key {k}: off by {err:.3g}"
    assert np.abs(plan.evaluate(np.zeros(len(keys))) - V).max() <= SHAPE_TOL * scale


@pytest.mark.parametrize("key", [0, 2])
def test_nway_single_key_is_the_two_key_morph_with_linear_stretch(key):
    # Rotations blend in the Lie algebra and stretches add linearly, as the two-key morph's
    # "linear_stretch" interpolation does: one key at weight t is that morph at time t (the
    # bend has no stretch, key 2 is a pure stretch).
    V, keys, F = nway_case()
    blend = morph.bind_blend(V, [keys[key]], F)
    plan = morph.bind(V, keys[key], F, interpolation="linear_stretch")
    for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
        a, b = blend.evaluate([t]), plan.evaluate(t)
        assert np.abs(a - b).max() <= BLEND_RTOL * np.abs(b).max(), t


def test_nway_stretches_add_like_the_shapes():
    # Two keys that each stretch the tube 1.5x along y: at weights (1, 1) the linear sum of
    # the shapes stretches it 2x; adding stretch logs would give 2.25x.
    V, F = mm.capped_tube(radius=0.5, length=3.0, around=10, along=12)
    key = V * [1.0, 1.5, 1.0]
    X = morph.bind_blend(V, [key, key], F).evaluate([1.0, 1.0])
    width = np.ptp(X[:, 1]) / np.ptp(V[:, 1])
    # Measured 2.012: the faces' fourth-vertex normals scale by the root of the area ratio,
    # so the per-face stretches are not exactly diag(1, 1.5, 1); the log sum would give 2.25.
    assert abs(width - 2.0) <= 0.05, width


def test_nway_blends_commuting_rotations_in_the_lie_algebra(rng):
    """Two keys turning the shape 100 and 160 deg about one axis: weights (0.5, 0.5) give a
    rigid 130 deg turn (the rotation vectors add), where a linear mix would shrink it."""
    V, F = mm.capped_tube(radius=0.5, length=3.0, around=10, along=12)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    c = V.mean(0)
    keys = [c + (V - c) @ rotation(u, a).T for a in (100.0, 160.0)]
    plan = morph.bind_blend(V, keys, F)
    E = mesh.unique_edges(F)
    for w, degrees in (((0.5, 0.5), 130.0), ((1.0, 1.0), 260.0), ((0.25, -0.5), -55.0)):
        X = plan.evaluate(np.array(w))
        assert edge_error(X, V, E) <= RIGID_TOL, w
        R = fit_rotation(V, X)
        np.testing.assert_allclose(R, rotation(u, degrees), atol=ANGLE_TOL, err_msg=str(w))


# ------------------------------------------------------------- 8. degenerate and bad input


def collapsed_corner_case():
    """A grid whose corner vertex (nx, 0) lies in exactly one triangle; in the target that
    vertex moves onto the midpoint of the triangle's opposite edge, so the face has no area."""
    V, F = mm.grid(4, 4)
    T = mm.wave(V, amplitude=0.1)
    corner = 4 * 5  # vertex index of (i, j) = (4, 0)
    owners = np.flatnonzero(np.any(F == corner, axis=1))
    assert len(owners) == 1
    a, b = [i for i in F[owners[0]] if i != corner]
    T[corner] = 0.5 * (T[a] + T[b])
    return V, T, F, corner


def test_a_face_that_collapses_in_the_target_is_kept_and_closes_gradually():
    # A face flattened in the target still has a map (rank 2): it is kept, its collapsing
    # direction follows the linear stretch path 1 - t + t sigma, so it closes gradually
    # instead of at once (sigma^t is 0 for every t > 0).
    V, T, F, corner = collapsed_corner_case()
    plan = morph.bind(V, T, F)
    assert plan.excluded_faces == 0 and len(plan.sliver_faces) == 1  # reported, not left out
    scale = bbox_size(V, T)
    for t in list(T_SAMPLES) + list(T_EXTRAPOLATE):
        assert np.all(np.isfinite(plan.evaluate(t))), t
    assert np.abs(plan.evaluate(1.0) - T).max() <= SHAPE_TOL * scale
    assert np.abs(plan.evaluate(0.0) - V).max() <= SHAPE_TOL * scale
    owner = F[np.flatnonzero(np.any(F == corner, axis=1))[0]]
    a, b = [i for i in owner if i != corner]

    def height(X):  # distance of the corner from the opposite edge
        edge = X[b] - X[a]
        return np.linalg.norm(np.cross(X[corner] - X[a], edge)) / np.linalg.norm(edge)

    ratio = height(plan.evaluate(0.5)) / height(V)
    # Linear would give 1/2; the neighbours' pull may move it a little. Collapsing at once
    # (the geometric path) gave 0.05 here.
    assert 0.3 <= ratio <= 0.7, ratio


def test_zero_area_face_in_the_source_and_in_a_blend_key_is_excluded():
    # A source face with no area has no gradient; a blend key's has no stretch logarithm to
    # blend (the N-way blend has no linear stretch path).
    V, T, F, corner = collapsed_corner_case()
    plan = morph.bind(T, V, F)  # the collapsed pose as the source
    assert plan.excluded_faces == 1 and plan.warnings
    assert np.all(np.isfinite(plan.evaluate(0.5)))
    blend = morph.bind_blend(V, [T, mm.wave(V)], F)
    assert blend.excluded_faces == 1 and blend.warnings
    assert np.all(np.isfinite(blend.evaluate([0.5, 0.5])))


def bad_inputs():
    V, T, F = grid_wave_case()
    n = len(V)
    nan_V = V.copy()
    nan_V[3, 1] = np.nan
    inf_T = T.copy()
    inf_T[5, 2] = np.inf
    bad_F_high = F.copy()
    bad_F_high[2, 1] = n
    bad_F_low = F.copy()
    bad_F_low[0, 0] = -1
    pc = morph.PathConstraint
    straight = lambda t: V[[4]]  # noqa: E731
    # name: (source, target, faces, options, a word the message must contain)
    return {
        "target_fewer_vertices": (V, T[:-1], F, {}, "target"),
        "target_2d": (V, T[:, :2], F, {}, "target"),
        "face_index_too_high": (V, T, bad_F_high, {}, "out of range"),
        "face_index_negative": (V, T, bad_F_low, {}, "out of range"),
        "faces_not_triangles": (V, T, np.hstack([F, F[:, :1]]), {}, "(m, 3)"),
        "faces_float": (V, T, F.astype(np.float64), {}, "integer"),
        "nan_source": (nan_V, T, F, {}, "NaN"),
        "inf_target": (V, inf_T, F, {}, "infinite"),
        "bad_interpolation": (V, T, F, {"interpolation": "slerp"}, "interpolation"),
        "turns_without_consistency": (
            V, T, F, {"turns": 1, "rotation_consistency": False}, "rotation_consistency"),
        "constraint_without_vertices": (
            V, T, F, {"path_constraints": [pc([], straight)]}, "no vertices"),
        "constraint_vertex_out_of_range": (
            V, T, F, {"path_constraints": [pc([n], straight)]}, "out of range"),
        "soft_weight_zero": (
            V, T, F, {"path_constraints": [pc([4], straight, 0.0)]}, "positive"),
        "soft_weight_negative": (
            V, T, F, {"path_constraints": [pc([4], straight, -1.0)]}, "positive"),
        "vertex_in_two_hard_constraints": (
            V, T, F, {"path_constraints": [pc([4], straight), pc([4], straight)]}, "two"),
    }


BAD_INPUTS = bad_inputs()


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_input_raises_value_error(name):
    V, T, F, options, word = BAD_INPUTS[name]
    expect_value_error(lambda: morph.bind(V, T, F, **options), (), word)


def test_bad_input_at_evaluate_raises_value_error():
    V, T, F = grid_wave_case()
    pc = morph.PathConstraint
    wrong_shape = morph.bind(
        V, T, F, path_constraints=[pc([4, 5], lambda t: np.zeros((3, 3)))])
    expect_value_error(wrong_shape.evaluate, (0.5,), "shape")
    nan_curve = morph.bind(
        V, T, F, path_constraints=[pc([4], lambda t: np.full((1, 3), np.nan))])
    expect_value_error(nan_curve.evaluate, (0.5,), "NaN")
    plan = morph.bind(V, T, F)
    expect_value_error(plan.evaluate, (np.nan,), "finite")
    expect_value_error(plan.evaluate, (np.inf,), "finite")


def test_bad_blend_input_raises_value_error():
    V, T, F = grid_wave_case()
    expect_value_error(morph.bind_blend, (V, [], F), "keys")
    expect_value_error(morph.bind_blend, (V, [T[:-1]], F), "keys")
    expect_value_error(morph.bind_blend, (V, [T, T[:, :2]], F), "keys")
    nan_T = T.copy()
    nan_T[0, 0] = np.nan
    expect_value_error(morph.bind_blend, (V, [nan_T], F), "NaN")
    plan = morph.bind_blend(V, [T, mm.wave(V, amplitude=0.1)], F)
    expect_value_error(plan.evaluate, ([0.5],), "weights")
    expect_value_error(plan.evaluate, ([[0.5, 0.5]],), "weights")
    expect_value_error(plan.evaluate, ([0.5, np.nan],), "NaN")


def _twisted_box(turn_deg, n=48, a=0.4, b=0.16, length=4.0):
    """A closed 0.8 x 0.32 box bar along x (rings of 12 vertices, fan caps) and the same bar
    twisted about x by ``turn_deg``; returns V, T, F and the ring vertex indices."""
    ring = ([(-a + 2 * a * i / 4, -b) for i in range(4)] + [(a, -b + 2 * b * i / 2) for i in range(2)]
            + [(a - 2 * a * i / 4, b) for i in range(4)] + [(-a, b - 2 * b * i / 2) for i in range(2)])
    ring = np.array(ring)
    k = len(ring)
    V = np.concatenate([np.column_stack([np.full(k, length * i / n), ring]) for i in range(n + 1)])
    V = np.vstack([V, [[0, 0, 0], [length, 0, 0]]])
    s0, s1 = len(V) - 2, len(V) - 1
    F = []
    for i in range(n):
        for j in range(k):
            a0, a1 = i * k + j, i * k + (j + 1) % k
            b0, b1 = (i + 1) * k + j, (i + 1) * k + (j + 1) % k
            F += [(a0, a1, b1), (a0, b1, b0)]
    for j in range(k):
        F += [(s0, (j + 1) % k, j), (s1, n * k + j, n * k + (j + 1) % k)]
    th = np.radians(turn_deg) * V[:, 0] / length
    T = V.copy()
    T[:, 1] = np.cos(th) * V[:, 1] - np.sin(th) * V[:, 2]
    T[:, 2] = np.sin(th) * V[:, 1] + np.cos(th) * V[:, 2]
    return V, T, np.array(F), np.arange((n + 1) * k).reshape(n + 1, k)


def _ring_areas(X, rings):
    P = X[rings] - X[rings].mean(axis=1, keepdims=True)
    return 0.5 * np.linalg.norm(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1), axis=1)


@pytest.mark.parametrize("turn_deg, keep", [(270, 0.95), (360, 0.93), (720, 0.85)])
def test_a_3d_bar_twisted_past_full_turns_keeps_its_sections(turn_deg, keep):
    """A twisted bar's side faces also tilt, so no branch of a face's rotation log is "a
    whole turn about the axis plus a tilt": per-face exp(t log R) collapses the bar from 360
    deg. The turn-about-the-axis split keeps every section (measured min area at t = 0.5:
    0.98, 0.97, 0.88 of rest for 270, 360, 720 deg); the bounds leave a margin."""
    V, T, F, rings = _twisted_box(turn_deg)
    rest = _ring_areas(V, rings)
    plan = morph.bind(V, T, F)
    for t in (0.25, 0.5, 0.75):
        assert (_ring_areas(plan.evaluate(t), rings) / rest).min() >= keep, t
    if turn_deg >= 360:
        # The test can fail: principal angles lose the turn and crush the middle.
        principal = morph.bind(V, T, F, rotation_consistency=False).evaluate(0.5)
        assert (_ring_areas(principal, rings) / rest).min() < 0.5


# ------------------------------------------------------------------ the per-frame products

# A frame's right-hand side is computed by composing each face's turn and remainder as
# quaternions (with the stretch eigenbasis folded in) rather than from the maps. Against the
# maps straight from their definition (``face_maps``: Rodrigues matrices and the eigen-product,
# float64) summed by ``GradientField.divergence``, small meshes run in float64 and agree to
# rounding (measured 6e-16 .. 3.4e-15 of the largest entry); 1e-11 leaves room, and a wrong
# sign, branch or factor order is of order 1.
PRODUCTS_RTOL = 1e-11
# From morph._FLOAT32_FACES faces the products run in float32 on two threads. Each product
# rounds to 6e-8 relative and a vertex sums a dozen of them, which partly cancel: measured
# up to 1.4e-6 of the largest entry; 1e-5 leaves room. Positions against the float64 path:
# measured 3.5e-8 of the bounding-box diagonal (4e-8 on the 200k-face benchmark tube), well
# within SHAPE_TOL.
LARGE_RHS_RTOL = 1e-5


def twisted_bent_tube(around, along, twist_deg=200.0, bend_deg=150.0):
    """A capped tube twisted about its axis and then bent: faces both turn and tilt, so
    every face has a turn about its component's axis and a remainder."""
    V, F = mm.capped_tube(radius=0.5, length=4.0, around=around, along=along)
    th = np.radians(twist_deg) * V[:, 0] / 4.0
    T = V.copy()
    T[:, 1] = np.cos(th) * V[:, 1] - np.sin(th) * V[:, 2]
    T[:, 2] = np.sin(th) * V[:, 1] + np.cos(th) * V[:, 2]
    return V, mm.bend(T, np.radians(bend_deg), 4.0), F


PRODUCT_CASES = {
    "twisted bent tube": lambda: twisted_bent_tube(16, 24),
    "bar twisted 720": lambda: _twisted_box(720)[:3],
}


@pytest.mark.parametrize("turns", [0, 1])
@pytest.mark.parametrize("interpolation", morph.INTERPOLATIONS)
@pytest.mark.parametrize("case", sorted(PRODUCT_CASES))
def test_frame_products_equal_the_maps_from_their_definition(case, interpolation, turns):
    from core.gradient_field import GradientField

    V, T, F = PRODUCT_CASES[case]()
    plan = morph.bind(V, T, F, interpolation=interpolation, turns=turns)
    assert np.abs(plan.remainders).max() > 0.01  # the remainder part is exercised
    field = GradientField(V, F)
    for t in (-0.5, 0.3, 1.0, 1.7):
        expected = field.divergence(plan.face_maps(t))
        err = np.abs(plan.rhs(t) - expected).max() / np.abs(expected).max()
        assert err <= PRODUCTS_RTOL, (t, err)


@pytest.mark.parametrize("interpolation", morph.INTERPOLATIONS)
def test_large_meshes_take_the_float32_two_thread_path_to_the_same_result(
        interpolation, monkeypatch):
    from core.gradient_field import GradientField

    V, T, F = twisted_bent_tube(64, 160)
    assert len(F) >= max(morph._FLOAT32_FACES, morph._PARALLEL_FACES)
    fast = morph.bind(V, T, F, interpolation=interpolation)
    monkeypatch.setattr(morph, "_FLOAT32_FACES", 10 ** 9)
    monkeypatch.setattr(morph, "_PARALLEL_FACES", 10 ** 9)
    exact = morph.bind(V, T, F, interpolation=interpolation)
    field = GradientField(V, F)
    size = bbox_size(V, T)
    for t in (0.0, 0.35, 1.0, 1.4):
        expected = field.divergence(exact.face_maps(t))
        err = np.abs(fast.rhs(t) - expected).max() / np.abs(expected).max()
        assert err <= LARGE_RHS_RTOL, (t, err)
        assert np.abs(fast.evaluate(t) - exact.evaluate(t)).max() <= SHAPE_TOL * size, t
    assert np.abs(fast.evaluate(1.0) - T).max() <= SHAPE_TOL * size


def test_tree_depth_matches_walking_up_to_the_root(rng):
    """The pointer-jumping depth of a random forest equals the hop count found by walking
    each node's parents (scipy marks roots with a negative predecessor)."""
    n = 500
    parent = np.full(n, -9999)
    for v in range(1, n):
        if rng.random() > 0.05:  # a few extra roots: a forest
            parent[v] = rng.integers(0, v)
    order = rng.permutation(n)  # relabel so parents are not always smaller
    relabel = np.empty(n, dtype=np.int64)
    relabel[order] = np.arange(n)
    shuffled = np.full(n, -9999)
    has = parent >= 0
    shuffled[relabel[has]] = relabel[parent[has]]
    walked = np.zeros(n, dtype=np.int64)
    for v in range(n):
        u = v
        while shuffled[u] >= 0:
            u = shuffled[u]
            walked[v] += 1
    np.testing.assert_array_equal(facegraph.tree_depth(shuffled), walked)


def blend_case():
    """Three keys of a capped tube: twisted and bent, stretched fivefold along its axis
    (the side faces' traceless log-stretch exceeds 1, so they take the eigendecomposition
    while the caps take the series), and waved."""
    V, T, F = twisted_bent_tube(16, 24)
    stretched = V * [5.0, 1.0, 1.0]
    waved = V + 0.2 * np.sin(2.0 * V[:, [2, 0, 1]])
    pinched = V.copy()
    ring = np.abs(V[:, 0] - 2.0) < 1e-9  # the middle ring, drawn to 2% of its radius
    pinched[ring, 1:] *= 0.02
    return V, [T, stretched, waved, pinched], F


@pytest.mark.parametrize("weights", [(0.5, 0.5, 0.0, 0.0), (0.3, 0.8, -0.4, 0.0),
                                     (1.4, 0.0, 0.6, 0.0), (0.0, 1.0, 0.0, 0.0),
                                     (0.2, 0.0, 0.3, 0.7), (0.0, 0.0, 0.0, 0.0)])
def test_blend_products_equal_the_maps_from_their_definition(weights):
    """The N-way right-hand side (quaternion turns, series for the stretch exponential)
    against ``face_maps`` (Rodrigues and ``sym.exp`` by eigendecomposition, float64):
    measured 4e-16 .. 1.2e-15 of the largest entry; PRODUCTS_RTOL as for the two-key
    morph. Weights on the stretched key send its side faces through the eigendecomposition
    and the rest through the series; so do the faces around the pinched ring."""
    from core.gradient_field import GradientField

    V, keys, F = blend_case()
    plan = morph.bind_blend(V, keys, F)
    expected = GradientField(V, F).divergence(plan.face_maps(weights))
    err = np.abs(plan.rhs(weights) - expected).max() / np.abs(expected).max()
    assert err <= PRODUCTS_RTOL, err


def test_large_blends_take_the_float32_two_thread_path_to_the_same_result(monkeypatch):
    """Positions measured within 2.3e-8 of the size of the float64 path."""
    V, T, F = twisted_bent_tube(64, 160)
    keys = [T, V * [2.5, 1.0, 1.0]]
    assert len(F) >= max(morph._FLOAT32_FACES, morph._PARALLEL_FACES)
    fast = morph.bind_blend(V, keys, F)
    monkeypatch.setattr(morph, "_FLOAT32_FACES", 10 ** 9)
    monkeypatch.setattr(morph, "_PARALLEL_FACES", 10 ** 9)
    exact = morph.bind_blend(V, keys, F)
    size = bbox_size(V, *keys)
    for weights in ((0.5, 0.5), (1.0, 0.0), (0.2, 1.3)):
        assert np.abs(fast.evaluate(weights) - exact.evaluate(weights)).max() <= (
            SHAPE_TOL * size), weights
    assert np.abs(fast.evaluate((0.0, 1.0)) - keys[1]).max() <= SHAPE_TOL * size
