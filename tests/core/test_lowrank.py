"""core.lowrank: the per-block low-rank storage of cage coordinates.

What the cage frames rely on: every point's coordinate column stays within the stated
tolerance of what is stored (so a frame moves by at most that times the pose residual), the
product comes back in the points' own order, and smooth coordinates take much less memory
than the dense array."""

import numpy as np
import pytest

from core import lowrank


def smooth_kernel(rng, m=600, sources=150, spread=0.15):
    """(sources, m) inverse distances from points in a small ball to sources on a sphere
    around it: smooth in the point, numerically low-rank, like cage coordinates."""
    x = spread * rng.uniform(-1.0, 1.0, size=(m, 3))
    s = rng.normal(size=(sources, 3))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    return 1.0 / np.linalg.norm(s[:, None, :] - x[None, :, :], axis=2)


def column_residuals(C, basis, coef):
    return np.linalg.norm(C - basis @ coef.T, axis=0) / np.linalg.norm(C, axis=0).max()


@pytest.mark.parametrize("tolerance", [1e-4, 1e-6, lowrank.TOLERANCE])
def test_every_column_within_the_tolerance(rng, tolerance):
    C = smooth_kernel(rng)
    basis, coef = lowrank.compress(C, tolerance)
    assert column_residuals(C, basis, coef).max() <= tolerance * (1 + 1e-6)
    np.testing.assert_allclose(basis.T @ basis, np.eye(basis.shape[1]), rtol=0, atol=1e-12)
    # Near the fewest directions that can do it: the singular values say how many an
    # optimal basis needs for the same bound on the whole block (a column's bound is looser,
    # so ours may use fewer, never many more).
    s = np.linalg.svd(C, compute_uv=False)
    needed = int((s > tolerance * np.linalg.norm(C, axis=0).max()).sum())
    assert basis.shape[1] <= needed + 4
    assert basis.shape[1] < C.shape[0] // 2  # and it is a compression at all


def test_an_exactly_low_rank_block_keeps_its_rank(rng):
    C = rng.normal(size=(80, 7)) @ rng.normal(size=(7, 500))
    basis, coef = lowrank.compress(C)
    assert basis.shape[1] == 7
    assert column_residuals(C, basis, coef).max() <= 1e-12


def test_full_rank_and_tiny_blocks_are_kept_whole(rng):
    """Noise has no low rank: the basis takes every direction and the block stays exact.
    A block of fewer points than rows, and an all-zero block, work too."""
    for shape in ((40, 300), (300, 25)):
        C = rng.normal(size=shape)
        basis, coef = lowrank.compress(C)
        assert basis.shape[1] == min(shape)
        assert column_residuals(C, basis, coef).max() <= 1e-12
    basis, coef = lowrank.compress(np.zeros((30, 50)))
    assert basis.shape == (30, 0) and coef.shape == (50, 0)


def test_a_block_of_high_rank_is_kept_whole(rng):
    """A block whose rank is beyond half its rows (here 300 of 400, past the first sketch)
    is stored whole: exact, with as many directions as rows, after a bounded number of
    rounds (a tolerance the residual check cannot reach ends the same way)."""
    C = rng.normal(size=(400, 300)) @ rng.normal(size=(300, 1000))
    basis, coef = lowrank.compress(C)
    assert basis.shape == (400, 400)
    assert column_residuals(C, basis, coef).max() <= 1e-14
    basis, coef = lowrank.compress(smooth_kernel(rng, sources=400), tolerance=1e-15)
    assert basis.shape == (400, 400)


def test_the_same_seed_gives_the_same_factors(rng):
    C = smooth_kernel(rng)
    a = lowrank.compress(C, seed=3)
    b = lowrank.compress(C, seed=3)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_spatial_order_cuts_compact_runs(rng):
    """A permutation whose runs of ``block`` points are small parts of the whole."""
    X = rng.uniform(0.0, 1.0, size=(5000, 3)) * [4.0, 1.0, 2.0]
    order = lowrank.spatial_order(X, 512)
    np.testing.assert_array_equal(np.sort(order), np.arange(len(X)))
    whole = np.linalg.norm(np.ptp(X, axis=0))
    for s in range(0, len(X) - 512, 512):  # the full runs
        assert np.linalg.norm(np.ptp(X[order[s:s + 512]], axis=0)) < 0.5 * whole
    assert len(lowrank.spatial_order(X[:300], 512)) == 300


def test_block_product_in_the_points_own_order(rng):
    """Blocks over a shuffled order, the last one partial: ``apply`` is ``Q^T C`` point by point
    (a point given a neighbour's row would be off by their difference), within float32
    rounding, and the stored matrix is C to the tolerance."""
    n, block = 1300, 256
    X = rng.uniform(-0.3, 0.3, size=(n, 3))
    s = rng.normal(size=(60, 3))
    s /= np.linalg.norm(s, axis=1, keepdims=True)
    C = 1.0 / np.linalg.norm(s[:, None, :] - X[None, :, :], axis=2)
    order = lowrank.spatial_order(X, block)
    stored = lowrank.BlockLowRank(order, C.shape[0], block)
    for b in range(-(-n // block)):
        stored.put(b, *lowrank.compress(C[:, order[b * block:(b + 1) * block]], seed=b))
    stored.freeze()
    Q = rng.normal(size=(C.shape[0], 3))
    expected = C.T @ Q
    got = stored.apply(Q).T
    assert got.shape == (n, 3)
    assert np.abs(got - expected).max() <= 1e-5 * np.abs(expected).max()
    np.testing.assert_allclose(stored.dense(), C, rtol=0,
                               atol=2 * lowrank.TOLERANCE * np.linalg.norm(C, axis=0).max())
    with pytest.raises(ValueError, match="rows"):
        stored.apply(Q[:-1])
    # Into a caller's work array, in the stored order: the same numbers, and the array back.
    work = np.full((3, n), np.nan, dtype=np.float32)
    assert stored.apply(Q, in_order=False, out=work) is work
    np.testing.assert_array_equal(work[:, stored.inverse], stored.apply(Q))
    with pytest.raises(ValueError, match="out: expected a C-contiguous float32"):
        stored.apply(Q, out=np.empty((3, n)))
