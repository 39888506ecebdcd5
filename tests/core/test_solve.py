"""core.solve.DirichletSolver: both factorisations agree, fixed values keep their order,
unanchored parts are refused, penalised (soft) parts are accepted."""


import numpy as np
import pytest
import scipy.sparse as sp

from core import mesh, solve
from sampling import importable

SOLVE_TOL = 1e-9  # both factorisations are direct; residuals measured ~1e-13 on this grid


HAVE_CHOLESPY = importable("cholespy")
needs_cholespy = pytest.mark.skipif(not HAVE_CHOLESPY, reason="cholespy is not importable here")
# Both factorisations where cholespy imports; SuperLU only where it does not (LOGEXP_WITHOUT).
BACKENDS = [pytest.param("cholesky", marks=needs_cholespy), "superlu"]


def grid(n=12):
    x, y = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    V = np.c_[x.ravel(), y.ravel(), 0.1 * np.sin(3 * x.ravel())]
    F = []
    for j in range(n - 1):
        for i in range(n - 1):
            a = j * n + i
            F += [[a, a + 1, a + n + 1], [a, a + n + 1, a + n]]
    return V, np.array(F)


@pytest.mark.parametrize("backend", BACKENDS)
def test_reproduces_a_harmonic_field_and_keeps_fixed_order(backend):
    V, F = grid()
    L = mesh.cotangent_laplacian(V, F)
    fixed = np.array([143, 0, 11, 132])  # deliberately unsorted
    values = V[fixed] * [2.0, -1.0, 0.5]
    s = solve.DirichletSolver(L, fixed, backend=backend)
    assert s.backend == backend
    # Linear functions of the flat coordinates are harmonic on the flat part of the Laplacian;
    # instead check the defining equations: fixed rows hold, free rows satisfy L x = b.
    rhs = np.random.default_rng(0).normal(size=(len(V), 3))
    x = s.solve(rhs, values)
    np.testing.assert_allclose(x[fixed], values, atol=0)
    free = np.setdiff1d(np.arange(len(V)), fixed)
    np.testing.assert_allclose((L @ x)[free], rhs[free], atol=SOLVE_TOL)


@needs_cholespy
def test_backends_agree():
    V, F = grid()
    L = mesh.cotangent_laplacian(V, F)
    rhs = np.random.default_rng(1).normal(size=(len(V), 3))
    a = solve.DirichletSolver(L, [5, 77], backend="cholesky").solve(rhs, np.ones((2, 3)))
    b = solve.DirichletSolver(L, [5, 77], backend="superlu").solve(rhs, np.ones((2, 3)))
    np.testing.assert_allclose(a, b, atol=SOLVE_TOL)


def test_unanchored_part_is_refused_and_a_penalised_part_accepted():
    V, F = grid(5)
    two = np.vstack([V, V + [3.0, 0, 0]])
    F2 = np.vstack([F, F + len(V)])
    L = mesh.cotangent_laplacian(two, F2)
    with pytest.raises(ValueError, match="no fixed vertex"):
        solve.DirichletSolver(L, [0])
    penalised = (L + sp.diags(np.r_[np.zeros(len(V)), 1e-3 * np.ones(len(V))])).tocsc()
    s = solve.DirichletSolver(penalised, [0], grounded=np.arange(len(V), 2 * len(V)))
    assert np.isfinite(s.solve(np.zeros((2 * len(V), 3)), np.zeros((1, 3)))).all()
    with pytest.raises(ValueError, match="listed twice"):
        solve.DirichletSolver(L, [0, 0, len(V)])
    with pytest.raises(ValueError, match="backend"):
        solve.DirichletSolver(L, [0, len(V)], backend="magic")


@pytest.mark.parametrize("backend", BACKENDS)
def test_right_hand_side_is_kept_unless_overwrite_is_allowed(backend):
    """Callers' arrays are never changed by default; ``overwrite_rhs=True`` (the morph's
    per-frame path, which owns its array) gives the same solution."""
    V, F = grid()
    L = mesh.cotangent_laplacian(V, F)
    s = solve.DirichletSolver(L, [3, 140], backend=backend)
    rhs = np.random.default_rng(2).normal(size=(len(V), 3))
    kept = rhs.copy()
    values = np.arange(6.0).reshape(2, 3)
    x = s.solve(rhs, values)
    np.testing.assert_array_equal(rhs, kept)
    y = s.solve(rhs, values, overwrite_rhs=True)
    np.testing.assert_allclose(y, x, atol=SOLVE_TOL)
    # A list or float32 input is converted, so the caller's object is never the work array.
    z = s.solve(kept.astype(np.float32), values, overwrite_rhs=True)
    np.testing.assert_allclose(z, s.solve(kept.astype(np.float32).astype(np.float64), values),
                               atol=SOLVE_TOL)


@pytest.mark.parametrize("backend", BACKENDS)
def test_background_factorisation_solves_like_the_immediate_one(backend):
    V, F = grid()
    L = mesh.cotangent_laplacian(V, F)
    rhs = np.random.default_rng(4).normal(size=(len(V), 3))
    values = np.ones((2, 3))
    now = solve.DirichletSolver(L, [5, 77], backend=backend).solve(rhs, values)
    later = solve.DirichletSolver(L, [5, 77], backend=backend, factor=False)
    later.factor_in_background()
    np.testing.assert_allclose(later.solve(rhs, values), now, atol=SOLVE_TOL)
    # Never started: the first solve factors.
    lazy = solve.DirichletSolver(L, [5, 77], backend=backend, factor=False)
    np.testing.assert_allclose(lazy.solve(rhs, values), now, atol=SOLVE_TOL)


@needs_cholespy
def test_background_factorisation_reports_its_failure_at_wait():
    """A matrix that is not positive definite fails in the worker; wait() raises the same
    ValueError the immediate factorisation raises."""
    V, F = grid()
    L = -mesh.cotangent_laplacian(V, F)
    with pytest.raises(ValueError, match="not positive definite"):
        solve.DirichletSolver(L, [0], backend="cholesky")
    later = solve.DirichletSolver(L, [0], backend="cholesky", factor=False)
    later.factor_in_background()
    with pytest.raises(ValueError, match="not positive definite"):
        later.wait()


def test_auto_backend_is_cholesky_exactly_when_cholespy_imports():
    """The fallback needs no setting: "auto" (the default every tool uses) takes SuperLU when
    cholespy is missing, and a solve still works."""
    V, F = grid(6)
    s = solve.DirichletSolver(mesh.cotangent_laplacian(V, F), [0, 35])
    assert s.backend == ("cholesky" if HAVE_CHOLESPY else "superlu")
    assert np.isfinite(s.solve(np.zeros((len(V), 1)), np.ones((2, 1)))).all()


@pytest.mark.skipif(HAVE_CHOLESPY, reason="cholespy is importable (LOGEXP_WITHOUT=cholespy)")
def test_cholesky_without_cholespy_says_what_to_do():
    V, F = grid(6)
    with pytest.raises(ValueError, match="cholespy.*superlu"):
        solve.DirichletSolver(mesh.cotangent_laplacian(V, F), [0], backend="cholesky")
