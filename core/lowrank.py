"""Coordinates stored as one low-rank factorisation per block of nearby points.

Cage coordinates (mean value, Green) are smooth functions of the point: over a compact block
of a few thousand points, the (rows, points) matrix of their coordinates has a small numerical
rank. Measured on the cage benchmark (100,172 points, a 242-vertex, 480-face cage), blocks of
2048 points cut by ``spatial_order``: Green's 722 rows have rank 65 at a relative tolerance of
1e-6 and 81 at 1e-7, so the factors hold 9-11M numbers against the dense 72M. A frame reads
that much less memory, which is what bounds it.

Each block ``C_b (rows, m)`` is stored as ``basis_b (rows, r)`` with orthonormal columns and
``coef_b = basis_b^T C_b (r, m)``, so ``Q^T C_b = (Q^T basis_b) coef_b``. The rank is chosen
per block from the measured residual of every point: the column of point i leaves the basis
by at most ``tolerance * max_i |c_i|``, so its frame moves by at most that times ``|Q|``.
``compress`` finds the basis with a randomized range finder (Halko, Martinsson and Tropp
2011): a few products with random vectors instead of an SVD of the whole block, and the
residual check makes the result exact to the tolerance whatever the random draw.
"""

import numpy as np

# Relative residual allowed of a point's coordinate column (against the largest column of its
# block). Frame errors against the float64 product, relative to the size: on the cage
# benchmark's Green coordinates and three bends 1.7e-8, 6.1e-8 and 8.4e-8 (dense float32:
# 1.1e-8, 3.5e-8, 6.8e-8); on the horse's 51-vertex artist cage and its 4 deformations up to
# 1.6e-7 for Green and 7.3e-8 for mean value (dense float32: 8.0e-8, 4.5e-8). The residual
# check reads |c|^2 - |P^T c|^2, whose rounding (~1e-16 of |c|^2) must stay well below a
# quarter of the squared tolerance: at 1e-7 the benchmark's Green blocks never passed it and
# ended whole (a 33 s bind against 8.6 s at 3e-7; 143 s before the whole-block fallback).
TOLERANCE = 3e-7
# Random vectors tried first (their products taken over _SKETCHED sampled points of the
# block), and added per round while some point is still too far from their span. Measured on
# 16 of the benchmark's Green blocks (rank 69): 128 over 512 points needed no second round,
# as 112 over all 2048 did (112 over 512: a second round in a fifth of the blocks); the
# sketch over 512 points costs a quarter of the product over all.
_FIRST, _MORE = 128, 32
_SKETCHED = 512


def spatial_order(points, block):
    """A permutation of ``points (n, d)`` whose consecutive runs of ``block`` are compact:
    the point set is halved along its longest axis, at a multiple of ``block``, until each
    part holds at most ``block`` points."""
    points = np.asarray(points)
    parts, done = [np.arange(len(points))], []
    while parts:
        ids = parts.pop()
        if len(ids) <= block:
            done.append(ids)
            continue
        p = points[ids]
        axis = int(np.argmax(np.ptp(p, axis=0)))
        k = max(1, int(round(len(ids) / (2 * block)))) * block
        split = np.argpartition(p[:, axis], k - 1)
        parts.append(ids[split[k:]])
        parts.append(ids[split[:k]])  # popped first: the runs come out in order
    return np.concatenate(done) if done else np.zeros(0, dtype=np.int64)


def compress(C, tolerance=TOLERANCE, seed=0):
    """``(basis (rows, r), coef (m, r))`` with ``C ~= basis @ coef.T``, float64, every column
    of ``C (rows, m)`` within ``tolerance * max column norm`` of the basis' span. ``seed``
    fixes the random draw, so a block compresses the same way on every bind.

    The range of ``C`` is sketched by its products with ``_FIRST`` random vectors, ``_MORE``
    more per round until every point is within half the tolerance of the sketch's span; the
    basis is then truncated to the fewest directions that keep every point within the
    tolerance. A block that would need more than half of ``min(rows, m)`` directions beyond
    the first sketch is kept whole (identity basis, exact)."""
    C = np.asarray(C, dtype=np.float64)
    rows, m = C.shape
    norms2 = np.einsum("ij,ij->j", C, C)
    bound2 = (tolerance * np.sqrt(norms2.max(initial=0.0))) ** 2
    if bound2 == 0.0:
        return np.zeros((rows, 0)), np.zeros((m, 0))
    most = min(rows, m)
    rng = np.random.default_rng(seed)
    sub = C[:, rng.choice(m, size=_SKETCHED, replace=False)] if m > _SKETCHED else C
    Z = sub @ rng.standard_normal((sub.shape[1], min(_FIRST, most)))
    while True:
        P = np.linalg.qr(Z)[0]  # Householder: orthonormal to rounding, however Z is conditioned
        T = P.T @ C
        # A point's squared distance from span(P); the cancellation costs ~1e-16 of |c|^2,
        # far below the bound.
        left = np.maximum(norms2 - np.einsum("ij,ij->j", T, T), 0.0)
        if left.max() <= 0.25 * bound2 or P.shape[1] >= most:
            break
        more = min(_MORE, most - Z.shape[1])
        if Z.shape[1] + more > most // 2:
            # More than half the directions: factors would save less than half the memory,
            # and each further round costs a product with the whole block. Keep it whole.
            return np.eye(rows), np.ascontiguousarray(C.T)
        Z = np.concatenate([Z, C @ rng.standard_normal((m, more))], axis=1)
    # Truncate: in the eigenbasis E of T T^T the last coordinates carry the least; tail[r] is
    # what dropping coordinates r.. adds to each point's squared distance (exact for any
    # orthonormal E, however accurate the eigenvalues are).
    E = np.linalg.eigh(T @ T.T)[1][:, ::-1]
    coef = E.T @ T
    # The running sum row by row: numpy's cumsum down the rows of a (r, m) array walks each
    # column in turn (3.9 against 0.46 ms for 128 x 2048).
    tail = coef * coef
    for i in range(len(tail) - 2, -1, -1):
        tail[i] += tail[i + 1]
    worst = np.append((left + tail).max(axis=1), left.max())
    within = worst <= bound2
    r = int(np.argmax(within)) if within.any() else len(worst) - 1
    return P @ E[:, :r], np.ascontiguousarray(coef[:r].T)


class BlockLowRank:
    """``C^T Q`` for a (rows, n) coordinate matrix stored block by block (``compress``), the
    points in ``order`` (``spatial_order``) cut into runs of ``block``. Fill it with ``put``
    (from any thread), then ``freeze`` once."""

    def __init__(self, order, rows, block):
        self.order = np.asarray(order, dtype=np.int64)
        self.rows = int(rows)
        self.block = int(block)
        count = max(1, -(-len(self.order) // self.block))
        self._bases = [None] * count
        self._coefs = [None] * count
        self.bases = None  # (sum of ranks, rows) float32 after ``freeze``

    @property
    def n(self):
        return len(self.order)

    def put(self, index, basis, coef):
        """Block ``index``'s factors (float64 in, float32 kept; the coefficients as (r, m)
        rows, which a frame reads once per block with the block in the cache)."""
        self._bases[index] = np.ascontiguousarray(basis.T, dtype=np.float32)
        self._coefs[index] = np.ascontiguousarray(coef.T, dtype=np.float32)

    def freeze(self):
        if any(b is None for b in self._bases):
            raise RuntimeError("BlockLowRank.freeze: a block was never put")
        self.ranks = np.array([b.shape[0] for b in self._bases], dtype=np.int64)
        self.offsets = np.concatenate([[0], np.cumsum(self.ranks)])
        self.bases = np.ascontiguousarray(np.concatenate(self._bases), dtype=np.float32)
        self._bases = None
        self.inverse = np.empty_like(self.order)
        self.inverse[self.order] = np.arange(self.n)
        return self

    @property
    def nbytes(self):
        return self.bases.nbytes + sum(c.nbytes for c in self._coefs) + 2 * self.order.nbytes

    def apply(self, Q, in_order=True, out=None):
        """``(C^T Q)^T``, (d, n) float32 in the points' own order, for ``Q (rows, d)``;
        ``in_order=False``: in the stored order (point ``order[j]`` in column j), for callers
        that put the points back in their order once, in their own last pass. ``out``: a
        C-contiguous (d, n) float32 array for the stored-order product (a caller's work
        array, kept between frames).

        Per block, one vector-matrix product per column of Q: the block's coefficients are
        read from memory once and from the cache for the other columns (an (m, r) x (r, 3)
        product measured 5.2 against 3.5 ms over the benchmark's 49 mean value blocks)."""
        Q = np.asarray(Q)
        if Q.ndim != 2 or Q.shape[0] != self.rows:
            raise ValueError(f"Q: expected {self.rows} rows, got shape {Q.shape}")
        Y = np.ascontiguousarray((self.bases @ Q.astype(np.float32)).T)  # (d, sum of ranks)
        d = len(Y)
        if out is None:
            ordered = np.empty((d, self.n), dtype=np.float32)
        elif out.shape != (d, self.n) or out.dtype != np.float32 or not out.flags.c_contiguous:
            raise ValueError(f"out: expected a C-contiguous float32 array of shape "
                             f"({d}, {self.n}), got {out.dtype} {out.shape}")
        else:
            ordered = out
        o = self.offsets
        for b, coef in enumerate(self._coefs):
            s = b * self.block
            for k in range(d):
                np.dot(Y[k, o[b]:o[b + 1]], coef, out=ordered[k, s:s + coef.shape[1]])
        return ordered[:, self.inverse] if in_order else ordered

    def dense(self):
        """The stored (rows, n) matrix, float64 (for checks)."""
        out = np.empty((self.rows, self.n))
        o = self.offsets
        for b, coef in enumerate(self._coefs):
            s = b * self.block
            cols = self.order[s:s + coef.shape[1]]
            out[:, cols] = self.bases[o[b]:o[b + 1]].T.astype(np.float64) @ coef
        return out
