"""core.gradient_field.GradientField: the Poisson system shared by morphing and editing.

The Laplacian is assembled face by face from the weighted corner gradients; the oracle here
is the textbook product ``G^T diag(w) G`` with libigl's gradient matrix (``mesh.gradient``)
and, for area weights, libigl's cotangent matrix. Entries that are zero up to rounding (edges
opposite two right angles) are left out of the pattern, which must not change any solve.
"""

import numpy as np
import pytest
import scipy.sparse as sp

import morph_meshes as mm
from core import mesh
from core.gradient_field import GradientField
from core.solve import DirichletSolver

# The assembly and the oracle sum the same face terms in another order: measured 2.7e-15 of
# the largest entry (the 100k benchmark tube) and 4e-16 .. 8e-16 on these meshes; 1e-12 leaves
# room, while a wrong weight, sign or corner is of order 1.
ASSEMBLY_RTOL = 1e-12
# Solves with and without the dropped ~1e-16 entries differ by rounding amplified by the
# conditioning of a 10 x 6 grid (measured 8e-14 on solutions of size ~10).
SOLVE_TOL = 1e-10


def jittered_wave(rng):
    V, F = mm.grid(10, 6, 2.0, 1.0, alternate=True)
    V = mm.wave(V)
    V[:, :2] += 0.02 * rng.normal(size=(len(V), 2))
    return V, F


def oracle(V, F, weights):
    G = mesh.gradient(V, F)
    return (G.T @ sp.diags(np.tile(weights, 3)) @ G).tocsc()


@pytest.mark.parametrize("area_weighted", [True, False], ids=["area", "uniform"])
def test_laplacian_equals_the_gradient_product(rng, area_weighted):
    for V, F in (jittered_wave(rng), mm.capped_tube()):
        field = GradientField(V, F, area_weighted=area_weighted)
        weights = field.areas if area_weighted else np.full(len(F), field.areas.mean())
        expected = oracle(V, F, weights)
        scale = abs(expected).max()
        assert abs(field.laplacian - expected).max() <= ASSEMBLY_RTOL * scale
        assert abs(field.laplacian - field.laplacian.T).max() == 0.0
        if area_weighted:
            cot = mesh.cotangent_laplacian(V, F)
            assert abs(field.laplacian - cot).max() <= ASSEMBLY_RTOL * scale


def test_edges_opposite_two_right_angles_leave_the_pattern():
    """Every quad of a rectangular grid is cut by a diagonal opposite two right angles: its
    weight is 0, so the pattern holds the grid's horizontal and vertical edges only."""
    nx, ny = 10, 6
    V, F = mm.grid(nx, ny, 2.0, 1.0)
    field = GradientField(V, F)
    n = len(V)
    lattice_edges = nx * (ny + 1) + ny * (nx + 1)
    assert field.laplacian.nnz == n + 2 * lattice_edges
    # The pruned system solves like the full product, which stores ~1e-16 entries on the
    # diagonals with libigl's gradient (the numpy fallback's come out exactly 0 here and scipy
    # drops them, hence >=).
    full = oracle(V, F, field.areas)
    assert full.nnz >= field.laplacian.nnz
    if mesh.libigl() is not None:
        assert full.nnz > field.laplacian.nnz
    fixed = [0, n - 1]
    rhs = np.random.default_rng(3).normal(size=(n, 3))
    values = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    a = DirichletSolver(field.laplacian, fixed).solve(rhs, values)
    b = DirichletSolver(full, fixed).solve(rhs, values)
    assert np.abs(a - b).max() <= SOLVE_TOL


def test_divergence_of_the_rest_gradients_is_the_laplacian_of_the_positions(rng):
    """Identity maps reproduce the rest mesh: G^T M (grad x) = L x."""
    V, F = jittered_wave(rng)
    field = GradientField(V, F)
    identity = np.broadcast_to(np.eye(3), (len(F), 3, 3))
    expected = field.laplacian @ V
    assert np.abs(field.divergence(identity) - expected).max() <= (
        ASSEMBLY_RTOL * np.abs(expected).max() + 1e-12)
