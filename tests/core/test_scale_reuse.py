"""A bind whose matrix another live solver already factored takes that factor (issue 15:
factoring is most of a large bind): a rebind of the same rest mesh with another target, or a
blend beside a morph, shares it; the results are those of a fresh factorisation."""

import gc

import numpy as np
import pytest

from core import morph, solve
from core.gradient_field import GradientField
from morph_meshes import bend, grid
from sampling import importable

# Shared or fresh, the factor is the same computation on the same matrix.
SAME_TOL = 1e-12

BACKENDS = [pytest.param("cholesky", marks=pytest.mark.skipif(
    not importable("cholespy"), reason="cholespy is not importable here")), "superlu"]


def _pair():
    V, F = grid(24, 6, size_x=6.0, size_y=1.0)
    return V, bend(V, np.pi / 2, 6.0), F


def test_rebinding_the_same_rest_mesh_shares_the_factor():
    V, T, F = _pair()
    first = morph.bind(V, T, F)
    second = morph.bind(V, 0.5 * (V + T), F)
    blend = morph.bind_blend(V, [T], F)
    assert second._rebuild.solver._factor is first._rebuild.solver._factor
    assert blend._rebuild.solver._factor is first._rebuild.solver._factor
    other = morph.bind(V * [1.0, 1.1, 1.0], T, F)  # another rest mesh
    assert other._rebuild.solver._factor is not first._rebuild.solver._factor


def test_a_shared_factor_solves_as_a_fresh_one():
    V, T, F = _pair()
    keep = morph.bind(V, T, F)
    shared = morph.bind(V, T, F).evaluate(0.4)
    del keep
    gc.collect()  # no live solver of this matrix is left: the next bind factors anew
    fresh = morph.bind(V, T, F).evaluate(0.4)
    assert np.abs(shared - fresh).max() <= SAME_TOL * np.ptp(V, axis=0).max()


@pytest.mark.parametrize("backend", BACKENDS)
def test_the_factor_is_let_go_with_its_last_solver(backend):
    V, T, F = _pair()
    L = GradientField(V, F).laplacian
    count = len(solve._FACTORS)
    s = solve.DirichletSolver(L, [0], backend=backend)
    assert len(solve._FACTORS) == count + 1
    t = solve.DirichletSolver(L, [0], backend=backend)
    assert t._factor is s._factor
    del s, t
    gc.collect()
    assert len(solve._FACTORS) == count
