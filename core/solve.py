"""Factor-once sparse solves with fixed (Dirichlet) values.

The matrices of this product (cotangent Laplacians, with penalties) do not change while a
deformer is bound, so they are factored once at bind time and every frame costs one
back-substitution for all right-hand-side columns together.

Measured here on a 100k-vertex grid, three columns: cholespy's supernodal Cholesky (CHOLMOD)
8 ms; SuperLU with the ``MMD_AT_PLUS_A`` ordering in symmetric mode 28 ms; libigl's
``min_quad_with_fixed`` 43 ms; qdldl 90 ms. Cholesky is used when cholespy is installed (the
extension bundles it where PyPI has a wheel), SuperLU otherwise (linux-arm64, windows-arm64:
same results, slower frames); ``backend`` tells which, and Bind reports it.
"""

import hashlib
import threading
import weakref

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse import csgraph


class DirichletSolver:
    """Solve ``L x = b`` with ``x[fixed]`` prescribed, for any number of columns.

    Parameters
    ----------
    L : (n, n) sparse symmetric matrix, positive definite once the fixed rows are removed
    fixed : (k,) int vertex indices whose values are given at solve time, in the order
        ``solve`` takes their values
    grounded : (j,) int, optional; vertices whose row carries a penalty on the diagonal
        (soft constraints), which makes their part definite without a fixed vertex
    backend : "auto" (Cholesky when cholespy is available), "cholesky" or "superlu"
    factor : False to leave the factorisation for ``factor_in_background`` (or the first
        ``solve``)
    """

    def __init__(self, L, fixed, grounded=None, backend="auto", factor=True):
        L = sp.csc_matrix(L, dtype=np.float64)
        n = L.shape[0]
        if L.shape != (n, n):
            raise ValueError(f"L: expected a square matrix, got {L.shape}")
        fixed = np.asarray(fixed, dtype=np.int64).reshape(-1)
        if fixed.size and (fixed.min() < 0 or fixed.max() >= n):
            raise ValueError(f"fixed: index out of range 0..{n - 1}")
        if len(np.unique(fixed)) != len(fixed):
            raise ValueError("fixed: a vertex is listed twice; give each fixed vertex once")
        # A part of the matrix graph with no fixed vertex leaves L singular there (translation
        # is free); SuperLU does not reliably notice, so check before factoring.
        count, labels = csgraph.connected_components(L, directed=False)
        anchored = np.zeros(count, dtype=bool)
        anchored[labels[fixed]] = True
        if grounded is not None:
            anchored[labels[np.asarray(grounded, dtype=np.int64)]] = True
        if not anchored.all():
            raise ValueError(
                f"{int((~anchored).sum())} connected part(s) have no fixed vertex, so their "
                "position is undetermined: fix at least one vertex in every part")
        is_free = np.ones(n, dtype=bool)
        is_free[fixed] = False
        self.n = n
        self.fixed = fixed
        self.free = np.flatnonzero(is_free)
        # The fixed rows and columns are replaced by identity rows: the full matrix stays
        # symmetric positive definite, and a solve needs no gather or scatter of the free
        # rows (which cost about a third of a 100k-vertex solve). The coupling to the fixed
        # values moves to the right-hand side.
        # Built by masking L's entries rather than by products with diagonal matrices: one
        # copy of L instead of three (the 1M-vertex tube's has 7M entries).
        K = L.copy()
        column = np.repeat(np.arange(n, dtype=K.indices.dtype), np.diff(K.indptr))
        K.data[~(is_free[K.indices] & is_free[column])] = 0.0
        del column
        K.eliminate_zeros()
        self._K = (K + sp.diags((~is_free).astype(np.float64), format="csc")).tocsc()
        del K
        # Only the free neighbours of fixed vertices couple to them: keep just those rows.
        coupling = sp.csr_matrix(L[:, fixed])
        coupling = (sp.diags(is_free.astype(np.float64)) @ coupling).tocsr()
        self._coupled = np.flatnonzero(np.diff(coupling.indptr))
        self._coupling = coupling[self._coupled]
        if backend not in BACKENDS:
            raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
        if backend == "auto":
            backend = "cholesky" if _cholespy() is not None else "superlu"
        self.backend = backend
        self._factor = None
        self._pending = None
        if factor:
            self.wait()

    def factor_in_background(self):
        """Start the factorisation on a worker thread; ``wait()`` (or the first ``solve``)
        joins it and raises its errors. The factorisation holds the GIL, so this only pays
        when the caller goes straight into numpy work that releases it: a bind's batched SVD
        of the face maps (``bind`` of the 100k benchmark tube: median 2.21 -> 1.88 s,
        five binds each way, interleaved)."""
        if self._factor is None and self._pending is None and self.free.size:
            from .threads import pool

            self._pending = pool().submit(self._make_factor)

    def wait(self):
        """Make sure the factorisation exists; raises ValueError if it failed."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._factor = pending.result()
        elif self._factor is None and self.free.size:
            self._factor = self._make_factor()
        self._K = None  # the factor holds what solves need

    def _make_factor(self):
        """The factor of ``_K``: the one another live solver already made of the same matrix
        (a rebind of the same rest mesh with other keys or settings, a blend beside a morph),
        else a new one."""
        key = _digest(self._K, self.backend)
        with _FACTORS_LOCK:
            factor = _FACTORS.get(key)
        if factor is None:
            factor = _Cholesky(self._K) if self.backend == "cholesky" else _SuperLU(self._K)
            with _FACTORS_LOCK:
                _FACTORS[key] = factor
        self._K = None  # the factor holds what solves need (84 MB at 1M vertices)
        return factor

    def solve(self, rhs, fixed_values, overwrite_rhs=False):
        """Solution ``x (n, d)`` for right-hand side ``rhs (n, d)`` and ``fixed_values (k, d)``.

        ``overwrite_rhs=True`` lets the solve use a float64 ``rhs`` as its work array (saves a
        copy per frame; the caller's array then holds the system's right-hand side)."""
        as_array = np.asarray(rhs, dtype=np.float64)
        owned = overwrite_rhs or as_array is not rhs  # else the caller's array: copy it
        rhs = as_array
        squeeze = rhs.ndim == 1
        rhs = rhs.reshape(self.n, -1)
        known = np.asarray(fixed_values, dtype=np.float64).reshape(len(self.fixed),
                                                                    rhs.shape[1])
        self.wait()
        if self._factor is None:
            x = np.empty((self.n, rhs.shape[1]))
            x[self.fixed] = known
        else:
            b = rhs if owned else rhs.copy()
            if len(self.fixed):
                b[self._coupled] -= self._coupling @ known
                b[self.fixed] = known
            x = self._factor.solve(b)
            x[self.fixed] = known  # exactly, not to the factorisation's rounding
        return x[:, 0] if squeeze else x


BACKENDS = ("auto", "cholesky", "superlu")

# Factors in use, by the digest of their matrix: a solver of the same matrix shares one while
# any solver holds it (factoring the 1M-vertex tube's Laplacian is most of its bind).
_FACTORS = weakref.WeakValueDictionary()
_FACTORS_LOCK = threading.Lock()


def _digest(K, backend):
    """A digest of a CSC matrix's exact entries and the backend that factors it."""
    h = hashlib.blake2b(digest_size=20)
    h.update(f"{backend} {K.shape} {K.indptr.dtype} {K.indices.dtype} {K.data.dtype}".encode())
    for a in (K.indptr, K.indices, K.data):
        h.update(memoryview(np.ascontiguousarray(a)).cast("B"))
    return h.digest()


def _cholespy():
    try:
        import cholespy
    except ImportError:
        return None
    return cholespy


class _Cholesky:
    """Supernodal Cholesky of an SPD matrix (cholespy, CHOLMOD inside)."""

    def __init__(self, A):
        cholespy = _cholespy()
        if cholespy is None:
            raise ValueError("backend 'cholesky' needs the cholespy package, which is not "
                             "installed here: use backend 'auto' or 'superlu'")
        # CHOLMOD reads the lower triangle of a symmetric matrix only: half the entries to
        # copy in.
        coo = sp.tril(A, format="coo")
        self._lock = threading.Lock()
        try:
            self._solver = cholespy.CholeskySolverD(
                A.shape[0], coo.row.astype(np.int32), coo.col.astype(np.int32),
                coo.data.astype(np.float64), cholespy.MatrixType.COO)
        except (RuntimeError, ValueError) as err:
            raise ValueError(f"the system is not positive definite ({err}): check for "
                             "degenerate faces or vertices without faces") from None

    def solve(self, b):
        b = np.ascontiguousarray(b, dtype=np.float64)
        x = np.empty_like(b)
        with self._lock:  # the solver reuses a work array: one solve at a time
            self._solver.solve(b, x)
        return x


class _SuperLU:
    def __init__(self, A):
        try:
            self._lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A",
                                 options={"SymmetricMode": True})
        except RuntimeError as err:  # exactly singular, e.g. a zero row
            raise ValueError(f"the system is singular ({err}): check for degenerate "
                             "faces or vertices without faces") from None

    def solve(self, b):
        return self._lu.solve(np.asfortranarray(b))
