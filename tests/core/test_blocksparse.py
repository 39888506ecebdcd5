"""core.blocksparse: sparse rows kept as dense blocks over each block's columns; the frame's
``W @ M`` against scipy's CSR product."""

import numpy as np
import pytest
import scipy.sparse as sp

from core import blocksparse


def local_rows(rng, n=1000, cols=90):
    """Rows that each use a window of nearby columns, as nearby points use nearby faces."""
    centre = np.sort(rng.uniform(0, cols, n))
    offsets = np.arange(-6, 7)
    ids = np.clip(np.round(centre)[:, None] + offsets, 0, cols - 1).astype(int)
    W = sp.lil_matrix((n, cols))
    W[np.repeat(np.arange(n), len(offsets)), ids.ravel()] = rng.uniform(0.1, 1.0, ids.size)
    W[5] = 0.0  # an empty row
    return W.tocsr()


@pytest.mark.parametrize("block", [1, 64, 300, 5000])
def test_products_equal_the_sparse_product(rng, block):
    W = local_rows(rng)
    stored = blocksparse.SupportBlocks(W, block)
    M = rng.normal(size=(W.shape[1], 7))
    gathered_t = np.ascontiguousarray(M[stored.gather].T)
    out = np.full((7, W.shape[0]), np.nan)
    for first, last in stored.groups(4):
        a, b = stored.starts[first], stored.starts[last]
        stored.products(gathered_t, first, last, out[:, a:b])
    # Exact products of the same numbers, summed in another order: a few ulps of the sums.
    np.testing.assert_allclose(out, (W @ M).T, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(stored.toarray(), W.toarray())
    np.testing.assert_allclose(stored.row_sums(), np.asarray(W.sum(axis=1)).ravel(),
                               rtol=0, atol=1e-13)


@pytest.mark.parametrize("count", [1, 4, 7, 1000])
def test_groups_cover_every_block_once_in_order(rng, count):
    stored = blocksparse.SupportBlocks(local_rows(rng), 64)  # 16 blocks
    groups = stored.groups(count)
    assert len(groups) == min(count, 16)
    assert groups[0][0] == 0 and groups[-1][1] == stored.n_blocks
    assert all(a[1] == b[0] for a, b in zip(groups, groups[1:]))
    sizes = [last - first for first, last in groups]
    assert min(sizes) >= 1 and max(sizes) - min(sizes) <= 1


def test_local_rows_store_about_their_nonzeros(rng):
    W = local_rows(rng)
    stored = blocksparse.SupportBlocks(W, 64)
    entries = sum(v.size for v in stored.values)
    # 64 rows spread over ~6 columns of centres: ~19 columns a block against 13 a row.
    assert entries < 2.0 * W.nnz
    assert max(v.shape[1] for v in stored.values) < W.shape[1]


def test_a_bad_block_size_is_refused(rng):
    with pytest.raises(ValueError, match="block"):
        blocksparse.SupportBlocks(local_rows(rng), 0)
