"""Meshes rebuilt from per-face linear maps: the Poisson system shared by morphing and editing.

For per-face maps ``A_f`` the target gradient of the coordinate functions on face f is
``A_f P_f`` with ``P_f = I - n_f n_f^T`` (the rest gradient of x restricted to the face's
plane). Positions whose gradients best match it, area-weighted, solve
``(G^T M G) x = G^T M T``: ``G`` is libigl's gradient (rows all x, then all y, then all z),
``M`` the face areas repeated three times, and ``G^T M G`` the cotangent Laplacian. The matrix
depends on the rest mesh only; each new set of maps costs one product ``G^T M T``.
"""

import numpy as np
import scipy.sparse as sp

from . import mesh


class GradientField:
    """The rest mesh's gradient system.

    Parameters
    ----------
    V : (n, 3) rest positions
    F : (m, 3) triangles; faces flagged by ``mesh.degenerate_faces`` are left out (their
        gradient is undefined) and counted in ``excluded``
    keep : (m,) bool, optional; further faces to leave out where False (e.g. faces that are
        degenerate in another pose)
    area_weighted : weigh each face's gradient mismatch by its area (default); False weighs
        all faces alike (by the mean area, so the scale of the system is unchanged)

    Attributes
    ----------
    faces : (m', 3) the faces kept; ``keep`` (m,) bool marks them among the input faces
    areas : (m',) their areas
    laplacian : (n, n) CSC, ``G^T M G`` (positive semi-definite cotangent Laplacian)
    """

    def __init__(self, V, F, rel_tol=1e-12, keep=None, area_weighted=True):
        V, F = mesh.check(V, F)
        self.keep = ~mesh.degenerate_faces(V, F, rel_tol)
        if keep is not None:
            self.keep &= np.asarray(keep, dtype=bool)
        self.excluded = int((~self.keep).sum())
        self.faces = F[self.keep]
        self.n = len(V)
        m = len(self.faces)
        self.areas = mesh.face_areas(V, self.faces)
        face_weights = self.areas if area_weighted else np.full(m, self.areas.mean())
        # Corner form of G^T M: on face f the weighted gradient of corner k's hat function is
        # h_fk = w_f grad(phi_k) = (w_f / 2a_f) n x (opposite edge). The three sum to zero and
        # lie in the face plane, so (A_f P_f) h_fk = A_f h_fk and corner 2 follows from 0 and 1:
        # G^T M T = sum_f (e_0 - e_2) (A_f h_f0)^T + (e_1 - e_2) (A_f h_f1)^T.
        p0, p1, p2 = (V[self.faces[:, k]] for k in range(3))
        unit = mesh.face_normals(V, self.faces)
        scale = (face_weights / (2.0 * np.where(self.areas > 0, self.areas, 1.0)))[:, None]
        h0 = scale * np.cross(unit, p2 - p1)
        h1 = scale * np.cross(unit, p0 - p2)
        self.corner_gradients = np.stack([h0.T, h1.T])  # (2, 3, m) per-component layout
        self._scatter = None  # built by the first divergence: a morph's kernel has its own
        # G^T M G assembled face by face: entry (a, b) of face f is w_f grad(phi_a).grad(phi_b)
        # = h_fa . h_fb / w_f (the cotangent stiffness when w_f is the area), summed over
        # faces; no gradient matrix or sparse product. The three edges of each face are listed
        # once each way (the two halves add alike, so the matrix is exactly symmetric) and the
        # diagonal is summed per vertex beforehand: 6m + n entries instead of 9m.
        inverse = 1.0 / np.where(face_weights > 0, face_weights, 1.0)
        corners = (h0, h1, -(h0 + h1))
        pairs = ((0, 1), (1, 2), (2, 0))
        index = np.int32 if self.n < 2**31 - 1 else np.int64
        faces = self.faces.astype(index)
        edge = np.concatenate([np.einsum("md,md->m", corners[a], corners[b]) * inverse
                               for a, b in pairs])
        rows = np.concatenate([faces[:, a] for a, _ in pairs] + [faces[:, b] for _, b in pairs])
        cols = np.concatenate([faces[:, b] for _, b in pairs] + [faces[:, a] for a, _ in pairs])
        diagonal = np.zeros(self.n)
        for k, hk in enumerate(corners):
            diagonal += np.bincount(self.faces[:, k], weights=np.einsum("md,md->m", hk, hk)
                                    * inverse, minlength=self.n)
        del corners, faces
        used = np.bincount(self.faces.reshape(-1), minlength=self.n) > 0
        on = np.flatnonzero(used).astype(index)
        L = sp.csr_matrix((np.concatenate([edge, edge, diagonal[on]]),
                           (np.concatenate([rows, on]), np.concatenate([cols, on]))),
                          shape=(self.n, self.n))
        del edge, rows, cols
        L.sum_duplicates()
        # Symmetric: its CSR arrays are its CSC arrays.
        self.laplacian = _drop_negligible(sp.csc_matrix((L.data, L.indices, L.indptr),
                                                        shape=L.shape))

    def corner_scatter(self, faces, dtype=np.float64):
        """The sparse sum ``(n, 2k)`` that turns the products of ``faces`` (a slice or index
        array of the kept faces, k of them), corner 0 of every face then corner 1, into their
        part of ``G^T M T``: face f's corner-k product goes to vertex k with + and to vertex 2
        with -."""
        f0, f1, f2 = self.faces[faces].T
        k = len(f0)
        cols = np.arange(k)
        rows = np.concatenate([f0, f2, f1, f2])
        cols = np.concatenate([cols, cols, cols + k, cols + k])
        vals = np.concatenate([np.ones(k), -np.ones(k), np.ones(k), -np.ones(k)])
        return sp.csr_matrix((vals.astype(dtype), (rows, cols)), shape=(self.n, 2 * k))

    def divergence(self, A):
        """Right-hand side ``G^T M T`` (n, 3) for per-face maps.

        Parameters
        ----------
        A : (m', 3, 3) maps of the kept faces, or (3, 3, m') in per-component layout
        """
        A = np.asarray(A, dtype=np.float64)
        m = len(self.faces)
        if A.shape == (m, 3, 3):
            A = np.moveaxis(A, 0, -1)
        if A.shape != (3, 3, m):
            raise ValueError(f"A: expected shape ({m}, 3, 3) or (3, 3, {m}), got {A.shape}")
        h = self.corner_gradients
        Ah = np.empty((2, 3, m))
        for k in range(2):
            for c in range(3):
                Ah[k, c] = A[c, 0] * h[k, 0] + A[c, 1] * h[k, 1] + A[c, 2] * h[k, 2]
        return self.divergence_of_products(Ah)

    def divergence_of_products(self, Ah):
        """``G^T M T`` from the products ``A_f h_fk`` for corners k = 0, 1, (2, 3, m')."""
        m = len(self.faces)
        if self._scatter is None:
            self._scatter = self.corner_scatter(slice(0, m))
        return self._scatter @ np.ascontiguousarray(np.transpose(Ah, (0, 2, 1))).reshape(2 * m, 3)


# Entries below this fraction of sqrt(L_ii L_jj) are rounding noise: an edge opposite two
# right angles (every quad of a rectangular grid split in two) has weight cot 90 + cot 90 = 0,
# which the sums leave as ~1e-16 instead of 0. Kept, they make the factor denser for nothing:
# measured 17.9 -> 11.8 ms and 19.7 -> 9.0 ms (two runs) per three-column back-substitution,
# and 1.22 -> 0.87 s to factor, on the 100k benchmark tube.
_NEGLIGIBLE = 1e-13


def _drop_negligible(L):
    """``L`` (CSC, sorted indices) without off-diagonal entries that are zero up to rounding."""
    counts = np.diff(L.indptr)
    column = np.repeat(np.arange(L.shape[1], dtype=L.indices.dtype), counts)
    d = np.sqrt(np.abs(L.diagonal()))
    keep = (L.indices == column) | (np.abs(L.data) > _NEGLIGIBLE * d[L.indices] * d[column])
    if keep.all():
        return L
    indptr = np.zeros_like(L.indptr)
    np.cumsum(np.bincount(column[keep], minlength=L.shape[1]), out=indptr[1:])
    return sp.csc_matrix((L.data[keep], L.indices[keep], indptr), shape=L.shape)
