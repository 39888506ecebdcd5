"""Sparse rows stored as small dense blocks over the columns each block uses.

The log-exp cage weights are local (a point weighs the few dozen cage faces near it) and
smooth, so a run of nearby points (``lowrank.spatial_order``) uses nearly the same faces. A
block of ``block`` consecutive rows is kept as one dense (rows, support) float64 array over
the union of the columns its rows use, and ``W @ M`` becomes one small BLAS product per
block. Measured on the cage benchmark's log-exp weights (100,172 points, 480 faces, 55.3
nonzeros a row), blocks of 256 points hold 1.45 entries per nonzero (8 bytes each, against
CSR's 12 bytes a nonzero: about the same memory); scipy's CSR product with a (480, 12)
matrix ran at ~2 GFlop/s and took two thirds of a frame at 200k points.

The products are exact float64 products: only the order of the sums differs from CSR's.
"""

import numpy as np


class SupportBlocks:
    """``W (n, cols)`` stored as dense blocks of ``block`` consecutive rows over each block's
    column support.

    Parameters
    ----------
    W : scipy sparse matrix (n, cols), its rows in the order they are stored
    block : rows per block (the last block may hold fewer)
    """

    def __init__(self, W, block):
        W = W.tocsr()
        n, cols = W.shape
        if block < 1:
            raise ValueError(f"block: expected a positive number of rows, got {block}")
        self.n, self.cols, self.block = int(n), int(cols), int(block)
        self.starts = np.append(np.arange(0, n, block), n).astype(np.int64)
        self.values = []
        supports = []
        for a, b in zip(self.starts[:-1], self.starts[1:]):
            rows = W[a:b]
            support = np.unique(rows.indices)
            supports.append(support)
            self.values.append(np.ascontiguousarray(rows[:, support].toarray()))
        # Every block's support, concatenated: a frame gathers the rows of M it needs at once.
        self.gather_offsets = np.concatenate(
            [[0], np.cumsum([len(s) for s in supports])]).astype(np.int64)
        self.gather = (np.concatenate(supports) if supports
                       else np.zeros(0, dtype=np.int64)).astype(np.intp)

    @property
    def n_blocks(self):
        return len(self.values)

    @property
    def nbytes(self):
        return sum(v.nbytes for v in self.values) + self.gather.nbytes

    def row_sums(self):
        """(n,) sums of the rows."""
        return np.concatenate([v.sum(axis=1) for v in self.values] or [np.zeros(0)])

    def products(self, gathered_t, first, last, out):
        """Rows ``starts[first]:starts[last]`` of ``W @ M``, transposed, into ``out (k,
        rows)``, given ``gathered_t = M[gather].T`` (C-contiguous, float64) for the frame's
        ``M (cols, k)``: the caller's per-point work then reads each of the k quantities as
        one contiguous row, with no transpose of the products after them (the products
        alone, 200k points, one thread: 39.1 against 42.5 ms with the transpose; a whole
        log-exp frame within the noise)."""
        a0 = self.starts[first]
        o = self.gather_offsets
        for j in range(first, last):
            a, b = self.starts[j] - a0, self.starts[j + 1] - a0
            np.matmul(gathered_t[:, o[j]:o[j + 1]], self.values[j].T, out=out[:, a:b])
        return out

    def toarray(self):
        """The dense (n, cols) float64 matrix."""
        out = np.zeros((self.n, self.cols))
        o = self.gather_offsets
        for j, v in enumerate(self.values):
            out[self.starts[j]:self.starts[j + 1], self.gather[o[j]:o[j + 1]]] = v
        return out

    def groups(self, count):
        """``count`` (at most one per block) ``(first, last)`` ranges of consecutive blocks,
        in order, as equal in size as the blocks allow."""
        count = max(1, min(int(count), self.n_blocks))
        edges = np.linspace(0, self.n_blocks, count + 1).round().astype(int)
        return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]
