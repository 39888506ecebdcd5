"""Large batches are evaluated a block at a time (issue 15: the 1M-vertex bind's temporaries):
the values must be those of one call over the whole batch, to the last bit, so that no result
of a large mesh depends on where the blocks fall.

Oracle: each function's own per-item formula applied to one item at a time, through numpy
broadcasting over a batch small enough to be a single block (never the blocked path)."""

import numpy as np
import pytest

from core import _checks, morph, quaternion, so3
from core.gradient_field import GradientField

# More than two blocks, with a short last one.
COUNT = 2 * _checks.BLOCK + 1001
# The blocked and single-call values are the same operations on the same numbers.
EXACT = 0.0


def _rotation_vectors(rng, count):
    """Axes in all directions, angles up to 1.1 pi (past the near-pi branch of log)."""
    axis = rng.normal(size=(count, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return axis * rng.uniform(0.0, 1.1 * np.pi, size=(count, 1))


def _single_blocks(fn, x):
    """``fn`` over slices shorter than a block: the unblocked path every time."""
    step = _checks.BLOCK // 2
    return np.concatenate([fn(x[lo:lo + step]) for lo in range(0, len(x), step)])


def test_by_blocks_gives_the_single_call_values(rng):
    x = rng.normal(size=(COUNT, 3))
    got = _checks.by_blocks(lambda a: np.sin(a) * np.linalg.norm(a, axis=1)[:, None], x, (3,))
    assert got.shape == x.shape
    want = np.sin(x) * np.linalg.norm(x, axis=1)[:, None]
    assert np.abs(got - want).max() <= EXACT


@pytest.mark.parametrize("name", ["exp", "log_trusted", "from_matrix"])
def test_large_batches_of_rotations_match_small_ones(rng, name):
    omega = _rotation_vectors(rng, COUNT)
    R = _single_blocks(so3.exp, omega)
    fn, x = {"exp": (so3.exp, omega), "log_trusted": (so3.log_trusted, R),
             "from_matrix": (quaternion.from_matrix, R)}[name]
    got = fn(x)
    want = _single_blocks(fn, x)
    assert got.shape == want.shape
    assert np.abs(got - want).max() <= EXACT


def test_rotation_jumps_of_many_pairs_match_the_formula(rng):
    R = so3.exp(_rotation_vectors(rng, 5000))
    pairs = rng.integers(0, len(R), size=(COUNT, 2))
    got = morph._rotation_jumps(R, pairs)
    diff = R[pairs[:, 0]] - R[pairs[:, 1]]
    want = 2.0 * np.arcsin(np.minimum(
        np.sqrt(np.einsum("pab,pab->p", diff, diff)) / (2.0 * np.sqrt(2.0)), 1.0))
    assert np.abs(got - want).max() <= EXACT


def test_laplacian_assembly_leaves_loose_vertices_out_and_stays_symmetric(rng):
    """Vertices in no face have no entry (the solver fixes them), the matrix is exactly
    symmetric and each row sums to zero (to rounding of its entries)."""
    V = rng.normal(size=(7, 3))
    F = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]])  # vertices 4..6 loose
    L = GradientField(V, F).laplacian
    assert L.shape == (7, 7)
    assert L[4:].nnz == 0 and L[:, 4:].nnz == 0
    assert abs(L - L.T).max() == 0.0
    dense = L.toarray()
    assert np.abs(dense.sum(axis=1)).max() <= 1e-12 * np.abs(dense).max()
