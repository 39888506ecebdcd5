"""The numpy/scipy fallbacks for libigl's routines (core/mesh.py, core/harmonic.py) against
libigl itself, and the fallback taking over when libigl is missing.

Windows on ARM has no stable libigl wheel, so its zip ships without it and every tool runs on
the fallbacks: they must give libigl's numbers. Tolerance 1e-10 relative to the largest entry
(measured ~1e-15 for the operators, ~1e-12 for the triharmonic solve). The comparisons need
libigl and are skipped under LOGEXP_WITHOUT=libigl, where every other test runs on the
fallbacks instead.
"""


import numpy as np
import pytest
import scipy.sparse as sp
from scipy.spatial import ConvexHull

from core import harmonic, mesh
from sampling import importable

TOL = 1e-10


HAVE_IGL = importable("igl")
needs_igl = pytest.mark.skipif(not HAVE_IGL, reason="libigl is not importable here")


def blob(rng, n=80):
    """A closed, star-shaped triangle mesh with uneven, partly obtuse faces."""
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    F = ConvexHull(d).simplices
    V = d * rng.uniform(0.6, 1.4, size=(n, 1)) + [3.0, -1.0, 2.0]
    return V, F.astype(np.int64)


def strip(nx=14, ny=7, jitter=0.02, seed=3):
    """An open, wavy grid strip with its two short ends as the fixed boundary."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0.0, 3.0, nx), np.linspace(0.0, 1.0, ny))
    V = np.c_[x.ravel(), y.ravel(), 0.2 * np.sin(2.0 * x.ravel())]
    V += rng.normal(scale=jitter, size=V.shape)
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b, c, d = (idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(),
                  idx[1:, 1:].ravel())
    F = np.concatenate([np.c_[a, b, d], np.c_[a, d, c]])
    return V, F, idx[:, 0], idx[:, -1]


def close(a, b):
    a, b = sp.csr_matrix(a), sp.csr_matrix(b)
    assert a.shape == b.shape
    scale = abs(b).max()
    assert abs(a - b).max() <= TOL * scale, abs(a - b).max() / scale


@needs_igl
@pytest.mark.parametrize("scale", [1.0, 1e-4, 1e4])
def test_cotangent_laplacian_equals_libigl(rng, scale):
    import igl

    V, F = blob(rng)
    close(mesh._cotangent_laplacian(V * scale, F), -igl.cotmatrix(V * scale, F))


@needs_igl
def test_gradient_equals_libigl(rng):
    import igl

    V, F = blob(rng)
    close(mesh._gradient(V, F), igl.grad(V, F))
    Vs, Fs, _, _ = strip()
    close(mesh._gradient(Vs, Fs), igl.grad(Vs, Fs))


@needs_igl
def test_voronoi_mass_equals_libigl_with_obtuse_faces(rng):
    import igl

    V, F = blob(rng)
    p = [V[F[:, k]] for k in range(3)]
    cos = [np.einsum("ij,ij->i", p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]) for k in range(3)]
    assert (np.min(cos, axis=0) < 0).sum() > 5, "the sample must hold obtuse faces"
    close(mesh._voronoi_mass(V, F), igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI))


@needs_igl
@pytest.mark.parametrize("order", [1, 2, 3])
def test_harmonic_equals_libigl(order):
    import igl

    V, F, left, right = strip()
    fixed = np.concatenate([left, right])
    values = np.zeros((len(fixed), 2))
    values[len(left):, 0] = 1.0
    values[:len(left), 1] = 1.0
    ours = harmonic._harmonic(V, F, fixed, values, order)
    theirs = igl.harmonic(V, F, fixed, values, order)
    assert np.abs(ours - theirs).max() <= TOL


def test_fallback_operators_hold_their_defining_properties(rng):
    """Checks that need no libigl, so they also run under LOGEXP_WITHOUT=libigl."""
    V, F = blob(rng)
    L = mesh._cotangent_laplacian(V, F)
    assert abs(L - L.T).max() == 0.0
    np.testing.assert_allclose(L @ np.ones(len(V)), 0.0, atol=1e-12)
    G = mesh._gradient(V, F)
    # The gradient of a linear function is its constant slope on every face.
    slope = np.array([0.3, -1.2, 2.0])
    g = (G @ (V @ slope)).reshape(3, -1).T
    normals = mesh.face_normals(V, F)
    in_plane = slope - (normals @ slope)[:, None] * normals
    np.testing.assert_allclose(g, in_plane, atol=1e-10)
    # Voronoi areas partition the surface.
    M = mesh._voronoi_mass(V, F)
    assert np.isclose(M.diagonal().sum(), mesh.face_areas(V, F).sum(), rtol=1e-12)
    assert (M.diagonal() > 0).all()
    # The Laplacian is G^T A G with A the face areas: one formula, two assemblies.
    A = sp.diags(np.tile(mesh.face_areas(V, F), 3))
    close(L, G.T @ A @ G)


def test_harmonic_reproduces_boundary_values_and_stays_in_range():
    V, F, left, right = strip()
    fixed = np.concatenate([left, right])
    values = np.r_[np.zeros(len(left)), np.ones(len(right))]
    for order in (1, 2):
        w = harmonic.harmonic(V, F, fixed, values, order)
        assert w.shape == (len(V),)
        np.testing.assert_allclose(w[fixed], values, atol=1e-12)
    w1 = harmonic.harmonic(V, F, fixed, values, 1)
    assert w1.min() >= -1e-12 and w1.max() <= 1 + 1e-12  # maximum principle
    with pytest.raises(ValueError, match="order"):
        harmonic.harmonic(V, F, fixed, values, 0)


def test_public_functions_use_libigl_exactly_when_it_imports(rng):
    V, F = blob(rng)
    assert (mesh.libigl() is not None) == HAVE_IGL
    # Whichever serves, the public function gives the fallback's numbers.
    close(mesh.cotangent_laplacian(V, F), mesh._cotangent_laplacian(V, F))
    close(mesh.gradient(V, F), mesh._gradient(V, F))
    close(mesh.voronoi_mass(V, F), mesh._voronoi_mass(V, F))


@pytest.mark.parametrize("dtype", [np.int32, np.int64])
def test_unique_edges_lists_each_edge_once_in_row_order(rng, dtype):
    """``unique_edges`` keys each edge by one integer (row-wise ``np.unique`` was 8 times
    slower at 200k faces); the list must stay the rows' lexicographic order that callers
    index by (``edge_band_excess``), for faces of either integer type."""
    F = rng.integers(0, 5000, size=(20000, 3)).astype(dtype)
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    expected = np.unique(e.astype(np.int64), axis=0)
    got = mesh.unique_edges(F)
    assert got.dtype == np.int64
    np.testing.assert_array_equal(got, expected)
    assert mesh.unique_edges(np.zeros((0, 3), dtype=dtype)).shape == (0, 2)
