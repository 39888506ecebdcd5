"""As-rigid-as-possible refinement (Sorkine and Alexa 2007) on the Poisson system of an edit.

ALGORITHMS.md section 7: spreading a handle's rotation harmonically bends a body smoothly from
anchor to handle, while an elastic body bends where it must and stays rigid elsewhere. The
local/global iteration fixes that, starting from the log-exp solution:

- **local step**: every vertex v gets the rotation ``R_v`` that best carries its one-ring of
  faces from rest to now: it maximises ``tr(R_v^T M_v)``, ``M_v = sum_{f ni v} a_f J_f`` with
  ``J_f`` the gradient of the current positions on face f (the 3x3 map from the rest face);
- **global step**: face f's target gradient is the mean of its corners' rotations,
  ``T_f = (R_a + R_b + R_c) / 3``, and the positions are the Poisson solve with targets
  ``T_f P_f``: the system ``(G^T M G) x = G^T M T`` whose matrix, the cotangent Laplacian with
  the handles and anchor fixed, was factored at Bind. Nothing is refactored per frame.

With these targets the energy is libigl's "spokes and rims" ARAP (Chao et al. 2010; every
edge of a face measured against each corner's rotation), up to a constant: the shared vertex
rotations give the surface the bending stiffness a per-face rotation lacks (per-face rotations
let a closed surface crumple and lose volume as the iteration converges).

Both steps are sparse products with matrices built once (``C = 3 K^T``, rows of ``M_v`` from
the positions; ``K``, the right-hand side from the rotations). The rotation fit is not an SVD
per vertex (a batched ``np.linalg.svd`` of 200k 3x3 matrices took 2.6 s here): each local step
improves the previous rotations by one step of Mueller et al.'s rotation extraction (2016),
``R <- exp(hat(w)) R``, ``w = sum_i r_i x m_i / |sum_i r_i . m_i|`` over the columns, which
converges to the polar rotation of ``M_v`` as the iteration goes on. The first rotations are
the log-exp field's own, so they start on the field's branch, and ``rotation_vectors`` reads
them back on the branch nearest to it: a 720 deg twist stays two turns.
"""

import numpy as np
import scipy.sparse as sp

from . import kernels, so3


class LocalGlobal:
    """The sparse operators of the local/global iteration for one bound mesh.

    Parameters
    ----------
    field : gradient_field.GradientField of the rest mesh (its kept faces and area-weighted
        corner gradients); the global step's matrix is its ``laplacian``

    Attributes
    ----------
    n : number of vertices
    """

    def __init__(self, field):
        n = field.n
        F = field.faces
        m = len(F)
        h = field.corner_gradients  # (2 corners, 3 directions, m): a_f grad(phi_k)
        # K_d[v, u]: face f's corner-k product (T_f h_fk)[c] goes to f_k with + and to f_2 with
        # - (GradientField.divergence_of_products), and T_f = sum_j R_{f_j} / 3; so
        # rhs[:, c] = sum_d K_d @ R[c, d, :]. Stacked K = [K_0 K_1 K_2] (n, 3n).
        rows, cols, vals = [], [], []
        for k in range(2):
            for sign, target in ((1.0, F[:, k]), (-1.0, F[:, 2])):
                for j in range(3):
                    for d in range(3):
                        rows.append(target)
                        cols.append(d * n + F[:, j])
                        vals.append(sign * h[k, d] / 3.0)
        if m:
            rows, cols, vals = (np.concatenate(a) for a in (rows, cols, vals))
        else:
            rows = cols = np.zeros(0, dtype=np.int64)
            vals = np.zeros(0)
        K = sp.csr_matrix((vals, (rows, cols)), shape=(n, 3 * n))
        # M_v[c, d] = sum_{f ni v} a_f J_f[c, d] with J_f = sum_k (x_{f_k} - x_{f_2}) grad(phi_k)^T
        # is the transpose of the same sums: C = 3 K^T, (3n, n), rows d * n + v.
        self._K = K
        self._C = (3.0 * K.T).tocsr()
        self._single = None  # float32 copies of K's and C's values, for live steps
        self.n = n

    def _matrices(self, dtype):
        """(K, C) with values in ``dtype``: float32 ones share the float64 ones' indices."""
        if dtype != np.float32:
            return self._K, self._C
        if self._single is None:
            self._single = tuple(
                sp.csr_matrix((A.data.astype(np.float32), A.indices, A.indptr), shape=A.shape)
                for A in (self._K, self._C))
        return self._single

    def covariances(self, X, dtype=np.float64):
        """``M_v = sum_{f ni v} a_f J_f`` for positions X (n, 3): (3, 3, n), entry [c, d],
        summed in ``dtype`` (float32 for a live step's rotations: ~1e-7 of the entries)."""
        # One product per coordinate c, straight into its rows: a product with one vector
        # runs at the speed of memory; with the three columns and the transpose after it this
        # took 10.9 ms against 9.3 at 100k vertices here. The parts of the vertices on two
        # threads were slower still (a live update 57.8 against 50.1 ms on one).
        C = self._matrices(dtype)[1]
        out = np.empty((3, 3, self.n), dtype=dtype)
        for c in range(3):
            out[c] = (C @ np.ascontiguousarray(X[:, c], dtype=dtype)).reshape(3, self.n)
        return out

    def right_hand_side(self, R, dtype=np.float64):
        """``G^T M T`` (n, 3) for vertex rotations R (3, 3, n), ``T_f`` the mean over corners,
        summed in ``dtype``: float32 for a live step (measured 1.4e-7 of the largest entry,
        1e-8 of the mesh's size in the positions solved from it, at 100k vertices; the
        product 5.5 against 7.6 ms with the conversion of float32 rotations)."""
        # R[c] flattened is row c of every vertex's rotation, in K's column order d * n + u:
        # no transpose (11.3 ms against 9.2 at 100k vertices, as for ``covariances``).
        K = self._matrices(dtype)[0]
        flat = np.ascontiguousarray(R, dtype=dtype).reshape(3, 3 * self.n)
        out = np.empty((self.n, 3), dtype=dtype)
        for c in range(3):
            out[:, c] = K @ flat[c]
        return out

    def energy(self, laplacian, X, M, R):
        """The ARAP energy ``sum_f a_f / 3 sum_{v in f} |J_f - R_v P_f|^2`` less its constant
        ``2 sum_f a_f``: ``tr(X^T L X) - 2/3 sum_v tr(R_v^T M_v)`` (``|J_f|^2`` sums to the
        Laplacian's quadratic form, ``J_f P_f = J_f``, ``|P_f|^2 = 2``), for M =
        ``covariances(X)``; no per-face work."""
        quadratic = float(np.einsum("nc,nc->", X, laplacian @ X))
        return quadratic - (2.0 / 3.0) * float(np.einsum("cdn,cdn->", R, M))


class Anderson:
    """Anderson acceleration (type II, Walker and Ni 2011) of a fixed-point iteration
    ``x <- G(x)``, as Peng et al. (2018) use it for local/global solvers: the next point is
    the combination of the last ``depth`` images whose residuals ``G(x) - x`` best cancel.
    The caller guards it with the energy and calls ``reset`` when a step is rejected.

    The differences of the last ``depth`` residuals and images are kept in two preallocated
    (depth, size) rings, and the mixing weights come from their small Gram matrix (normal
    equations, a ``depth x depth`` least squares) rather than a least squares over all the
    coordinates: the ordering of the differences in the ring does not change the mix."""

    def __init__(self, depth=5):
        self.depth = depth
        self._df = self._dg = None
        self.reset()

    def reset(self):
        """Forget the differences (the rings are kept for the next ones)."""
        self._g = self._f = None
        self._count = 0

    def step(self, x, g):
        """The accelerated point from the current point x and its image g = G(x)."""
        f = (g - x).reshape(-1)
        gv = g.reshape(-1)
        if self._f is None:
            self._f, self._g = f, gv.copy()
            if self._df is None or self._df.shape[1] != f.size:
                self._df = np.empty((self.depth, f.size))
                self._dg = np.empty((self.depth, f.size))
            return g
        slot = self._count % self.depth
        np.subtract(f, self._f, out=self._df[slot])
        np.subtract(gv, self._g, out=self._dg[slot])
        self._count += 1
        self._f = f
        self._g[:] = gv
        used = min(self._count, self.depth)
        dF, dG = self._df[:used], self._dg[:used]
        # einsum and ufuncs, not BLAS: products this thin gain nothing from BLAS threads,
        # which on a loaded machine stall for tens of milliseconds per call.
        gram = np.einsum("ik,jk->ij", dF, dF)
        gamma = np.linalg.lstsq(gram, np.einsum("ik,k->i", dF, f), rcond=1e-12)[0]
        out = gv.copy()
        for i in range(used):
            out -= gamma[i] * dG[i]
        return out.reshape(g.shape)


def improve_rotations(M, R, steps=1):
    """Rotations nearer to the polar rotations of M: ``steps`` of Mueller et al.'s update.

    M : (3, 3, n) matrices; R : (3, 3, n) rotations to start from (per component), float64 or
    float32 (kept). Returns new (3, 3, n) rotations; each step turns R by the rotation of
    ``rotation_step(M, R)``, a Gauss-Newton step on ``tr(R^T M)``. The turn is ``_turn(w)``,
    ``exp(hat(w))`` to fifth order in the angle from a scaled Cayley map, with the same fixed
    point (w = 0) and no sine or cosine per vertex. Where M is zero (a vertex with no face)
    the rotation is kept.
    """
    for _ in range(steps):
        R = _compose(_turn(*rotation_step(M, R)), R)
    return R


def rotation_step(M, R):
    """The turn ``w = sum_i r_i x m_i / |sum_i r_i . m_i|`` (3, n) that carries rotations R
    (3, 3, n) toward the polar rotations of M (3, 3, n), over the columns r_i of R and m_i
    of M (Mueller et al. 2016); zero where M is zero."""
    w = np.empty((3,) + R.shape[2:], dtype=R.dtype)
    wx, wy, wz = w
    np.subtract(R[1, 0] * M[2, 0], R[2, 0] * M[1, 0], out=wx)
    np.subtract(R[2, 0] * M[0, 0], R[0, 0] * M[2, 0], out=wy)
    np.subtract(R[0, 0] * M[1, 0], R[1, 0] * M[0, 0], out=wz)
    trace = R[0, 0] * M[0, 0] + R[1, 0] * M[1, 0] + R[2, 0] * M[2, 0]
    for i in (1, 2):
        wx += R[1, i] * M[2, i] - R[2, i] * M[1, i]
        wy += R[2, i] * M[0, i] - R[0, i] * M[2, i]
        wz += R[0, i] * M[1, i] - R[1, i] * M[0, i]
        trace += R[0, i] * M[0, i] + R[1, i] * M[1, i] + R[2, i] * M[2, i]
    np.abs(trace, out=trace)
    scale = np.divide(1.0, trace, out=np.zeros_like(trace), where=trace > 0.0)
    w *= scale
    return w


def after(a, b):
    """The rotation vector of ``exp(hat(a)) exp(hat(b))`` for small rotation vectors a, b
    (3, n), to second order (Baker-Campbell-Hausdorff): ``a + b + (a x b) / 2``. The next
    term is ``(a x (a x b) + b x (b x a)) / 12``."""
    out = a + b
    out[0] += 0.5 * (a[1] * b[2] - a[2] * b[1])
    out[1] += 0.5 * (a[2] * b[0] - a[0] * b[2])
    out[2] += 0.5 * (a[0] * b[1] - a[1] * b[0])
    return out


def turned(w, R):
    """Rotations R (3, 3, n) turned on by small rotation vectors w (3, n) (``_turn``)."""
    return _compose(_turn(*w), R)


def _turn(x, y, z):
    """Rotations about vectors w by about their length, by components: (3, 3, ...) in their
    dtype, without a sine or cosine. The Cayley map of ``k w``,
    ``I + c (k W + k^2 W^2 / 2)`` with ``W = hat(w)``, ``W^2 = w w^T - |w|^2 I`` and
    ``c = 1 / (1 + k^2 |w|^2 / 4)``, turns by ``2 atan(k |w| / 2)``; ``k = 1 + |w|^2 / 12``
    makes that ``|w|`` to fifth order (entries within 2e-5 of ``exp(hat(w))`` up to 0.3 rad,
    6e-3 at 1 rad)."""
    square = x * x
    square += y * y
    square += z * z
    k = square / 12.0
    k += 1.0
    kk = k * k
    c = kk * square
    c *= 0.25
    c += 1.0
    np.divide(1.0, c, out=c)
    skew_c = c * k
    sym_c = c * kk
    sym_c *= 0.5
    out = np.empty((3, 3) + x.shape, dtype=x.dtype)
    w = (x, y, z)
    for i in range(3):
        np.multiply(w[i], w[i], out=out[i, i])
        out[i, i] -= square
        out[i, i] *= sym_c
        out[i, i] += 1.0
    for i, j, m, sign in ((0, 1, 2, -1.0), (0, 2, 1, 1.0), (1, 2, 0, -1.0)):
        # W[i, j] = sign * w_m and W[j, i] = -W[i, j]; the w w^T part is symmetric.
        sym = w[i] * w[j]
        sym *= sym_c
        skew = sign * w[m]
        skew *= skew_c
        np.add(sym, skew, out=out[i, j])
        np.subtract(sym, skew, out=out[j, i])
    return out


def _compose(A, B):
    """Per-component products ``A_v B_v`` of (3, 3, n) stacks."""
    # Into the output and one work array: no temporaries (2.3 -> 1.9 ms at 100k float32).
    out = np.empty_like(B)
    work = np.empty_like(B[0, 0])
    for i in range(3):
        for j in range(3):
            entry = out[i, j]
            np.multiply(A[i, 0], B[0, j], out=entry)
            np.multiply(A[i, 1], B[1, j], out=work)
            entry += work
            np.multiply(A[i, 2], B[2, j], out=work)
            entry += work
    return out


def rotation_vectors(R, reference):
    """Rotation vectors (n, 3) of vertex rotations R (3, 3, n) on the branch nearest to
    ``reference`` (n, 3), the log-exp field's rotation vectors: whole turns are kept."""
    return so3.log_trusted(np.moveaxis(R.astype(np.float64, copy=False), -1, 0),
                           reference=reference)
