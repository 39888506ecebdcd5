"""k-harmonic interpolation of values fixed on some vertices: ``igl.harmonic`` with a fallback.

Minimises ``w^T Q w`` with ``Q = K (M^-1 K)^(k-1)`` (``K`` the positive semi-definite cotangent
Laplacian, ``M`` the Voronoi mass), ``w`` held at the given values on the fixed vertices: k = 1
is harmonic, k = 2 biharmonic. libigl serves when it is installed; otherwise the same system is
assembled from ``mesh`` and solved by ``solve.DirichletSolver`` (Cholesky or SuperLU), equal to
libigl's to 1e-10 (tests/core/test_mesh_operators.py).
"""

import numpy as np

from . import mesh, solve


def harmonic(V, F, fixed, values, order):
    """(n, h) weights, ``values (k, h)`` on the vertices ``fixed (k,)``, ``order``-harmonic
    elsewhere.

    Every connected part of the mesh needs a fixed vertex and every face an area (the system
    is singular otherwise); ``solve.DirichletSolver`` raises ValueError saying so."""
    V, F = mesh.check(V, F)
    fixed = np.asarray(fixed, dtype=np.int64).reshape(-1)
    values = np.asarray(values, dtype=np.float64)
    squeeze = values.ndim == 1
    values = values.reshape(len(fixed), -1)
    if int(order) != order or order < 1:
        raise ValueError(f"order: expected 1 (harmonic), 2 (biharmonic) or more, got {order!r}")
    igl = mesh.libigl()
    if igl is not None:
        weights = igl.harmonic(V, F, fixed, values, int(order))
    else:
        weights = _harmonic(V, F, fixed, values, int(order))
    weights = np.asarray(weights, dtype=np.float64).reshape(len(V), -1)
    return weights[:, 0] if squeeze else weights


def _harmonic(V, F, fixed, values, order):
    K = mesh.cotangent_laplacian(V, F)
    Q = K
    if order > 1:
        inverse_mass = mesh.voronoi_mass(V, F)
        inverse_mass.data = 1.0 / inverse_mass.data
        for _ in range(order - 1):
            Q = Q @ inverse_mass @ K
    solver = solve.DirichletSolver(Q, fixed)
    return solver.solve(np.zeros((len(V), values.shape[1])), values)
