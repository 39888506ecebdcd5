"""core.cage_make: Make Cage builds a closed, manifold, outward cage around a mesh.

Geometry: a generated four-legged "creature" (separate ellipsoids for the body, legs, head
and tail: loose parts, concave gaps between the legs, a thin tail), a flat open sheet, and
a bare point set. Oracles: winding numbers (igl) and the mean value inside test of
core.cage for enclosure, edge counts for closedness, the signed volume for orientation."""


import numpy as np
import pytest

igl = pytest.importorskip("igl", reason="Make Cage needs libigl")

from cage_meshes import icosphere, random_affine, rel_err
from core import cage, cage_make, mesh

# Affine precision of bindings to a made cage: the requirement.
AFFINE_RTOL = 1e-9
MARGIN = cage_make.DEFAULT_MARGIN
# Vertices end at least margin / 2 inside the cage where the cage can grow that far; on
# these shapes it always can (measured minimum: 0.63 of the margin).
CLEARANCE = 0.5 * MARGIN


def creature(body_level=6, part_level=5):
    """Body, four legs, a head and a thin tail as separate closed ellipsoids:
    40,962 + 6 x 10,242 = 102,414 vertices at the default levels."""
    BV, BF = icosphere(body_level)
    PV, PF = icosphere(part_level)
    parts = [(BV * [1.0, 0.45, 0.4], BF)]
    parts += [(PV * [0.12, 0.12, 0.5] + [x, y, -0.6], PF)
              for x in (-0.7, 0.7) for y in (-0.25, 0.25)]
    parts += [(PV * [0.3, 0.2, 0.2] + [1.1, 0.0, 0.35], PF),
              (PV * [0.5, 0.06, 0.06] + [-1.2, 0.0, 0.2], PF)]
    offsets = np.cumsum([0] + [len(v) for v, _ in parts[:-1]])
    return (np.concatenate([v for v, _ in parts]),
            np.concatenate([f + o for (_, f), o in zip(parts, offsets)]))


def assert_closed_manifold_outward(CV, CF):
    edges = np.sort(np.concatenate([CF[:, [0, 1]], CF[:, [1, 2]], CF[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # closed, edge-manifold
    directed = np.concatenate([CF[:, [0, 1]], CF[:, [1, 2]], CF[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed)  # consistently oriented
    assert np.all(igl.is_vertex_manifold(CF))
    assert mesh.volume(CV, CF) > 0  # outward
    assert not np.any(mesh.degenerate_faces(CV, CF))
    assert cage_make.self_intersections(CV, CF) == 0
    _, _, notes = cage._check_cage(CV, CF)
    assert notes == []


def size_of(V):
    return float(np.linalg.norm(np.ptp(V, axis=0)))


@pytest.fixture(scope="module")
def creature_50k():
    V, F = creature(6, 4)  # 56,334 vertices
    CV, CF = cage_make.enclosing_cage(V, F)
    return V, F, CV, CF


def test_cage_encloses_every_vertex_with_clearance(creature_50k):
    V, _, CV, CF = creature_50k
    winding = igl.winding_number(CV, CF, V)
    np.testing.assert_allclose(winding, 1.0, atol=1e-6)
    assert cage_make.clearance(CV, CF, V).min() >= CLEARANCE * size_of(V)


def test_cage_is_closed_manifold_outward_and_near_the_target_count(creature_50k):
    _, _, CV, CF = creature_50k
    assert_closed_manifold_outward(CV, CF)
    assert 0.9 * cage_make.DEFAULT_FACES <= len(CF) <= cage_make.DEFAULT_FACES


def test_cage_is_low_poly_and_reasonably_tight(creature_50k):
    """No vertex farther than 4 margins from the cage: the cage hugs the shape."""
    V, _, CV, CF = creature_50k
    assert cage_make.clearance(CV, CF, V).max() <= 4 * MARGIN * size_of(V)


def test_binding_to_the_made_cage_works_at_50k_vertices(creature_50k, rng):
    V, _, CV, CF = creature_50k
    for method in ("mvc", "logexp"):
        b = cage.bind(V, CV, CF, method)
        assert not b.outside.any() and b.warnings == []
        A, t = random_affine(rng)
        assert rel_err(b.evaluate(CV @ A.T + t), V @ A.T + t) <= AFFINE_RTOL


def test_make_cage_on_100k_vertices_encloses_them():
    # Its speed (goal 5 s; measured 1.3-1.4 s) is a benchmark figure, not a test: the
    # machines are shared.
    V, F = creature()
    assert len(V) >= 100_000
    CV, CF = cage_make.enclosing_cage(V, F)
    assert cage_make.clearance(CV, CF, V).min() > 0


@pytest.mark.parametrize("faces", [60, 400])
def test_face_count_follows_the_target(faces):
    V, F = creature(4, 3)
    CV, CF = cage_make.enclosing_cage(V, F, faces=faces)
    assert 0.9 * faces <= len(CF) <= faces
    assert_closed_manifold_outward(CV, CF)
    assert cage_make.clearance(CV, CF, V).min() > 0


def test_flat_open_sheet_and_bare_points_get_a_cage():
    """A single square (two triangles, no volume) and its four corners alone."""
    V = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2], [0, 2, 3]])
    sheet = cage_make.enclosing_cage(V, F, faces=40)
    points = cage_make.enclosing_cage(V, np.zeros((0, 3), dtype=np.int64), faces=40)
    for CV, CF in (sheet, points):
        assert_closed_manifold_outward(CV, CF)
        assert cage_make.clearance(CV, CF, V).min() >= CLEARANCE * size_of(V)
    # The sheet's interior (sampled, not just its corners) is inside too.
    g = np.linspace(0.0, 1.0, 11)
    X = np.stack(np.meshgrid(g, g, [0.0]), axis=-1).reshape(-1, 3)
    assert cage_make.clearance(*sheet, X).min() > 0


def test_self_intersections_counts_edges_through_faces():
    V, F = icosphere(1)
    assert cage_make.self_intersections(V, F) == 0
    dented = V.copy()
    dented[0] = -1.5 * V[0]  # pulled through the far side: its edges cross faces there
    assert cage_make.self_intersections(dented, F) > 0
    # Two triangles that cross (an edge of each passes through the other), and two that
    # share an edge (not counted).
    X = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.2, -1], [0.2, 0.2, 1],
                  [0.9, 0.9, 0.5]])
    assert cage_make.self_intersections(X, np.array([[0, 1, 2], [3, 4, 5]])) == 2
    assert cage_make.self_intersections(X, np.array([[0, 1, 2], [1, 0, 3]])) == 0


@pytest.mark.parametrize("kwargs, match", [
    ({"faces": 8}, r"at least 12"), ({"margin": 0.0}, r"margin"), ({"margin": 0.8}, r"margin"),
])
def test_bad_options_are_refused(kwargs, match):
    V, F = icosphere(1)
    with pytest.raises(ValueError, match=match):
        cage_make.enclosing_cage(V, F, **kwargs)


@pytest.mark.parametrize("V, F, match", [
    (np.zeros((0, 3)), np.zeros((0, 3), dtype=int), r"V: expected shape"),
    (np.full((4, 3), np.nan), [[0, 1, 2]], r"finite"),
    (np.ones((4, 3)), [[0, 1, 2]], r"no extent"),
    (np.eye(3), [[0, 1, 5]], r"out of range"),
    (np.eye(3), [[0, 1]], r"F: expected shape"),
])
def test_bad_meshes_are_refused(V, F, match):
    with pytest.raises(ValueError, match=match):
        cage_make.enclosing_cage(V, F)
