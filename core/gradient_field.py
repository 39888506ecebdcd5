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
        normals = mesh.face_normals(V, self.faces)
        # P_f stored per component, (3, 3, m): the layout the per-face products below use.
        self._P = np.eye(3)[:, :, None] - normals.T[:, None, :] * normals.T[None, :, :]
        if m:
            G = mesh.gradient(V, self.faces)
            face_weights = self.areas if area_weighted else np.full(m, self.areas.mean())
            weights = np.tile(face_weights, 3)
            self._GtM = (G.T @ sp.diags(weights)).tocsr()
            self.laplacian = (self._GtM @ G).tocsc()
        else:
            self._GtM = sp.csr_matrix((self.n, 0))
            self.laplacian = sp.csc_matrix((self.n, self.n))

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
        P = self._P
        # T[d*m + f, c] = (A_f P_f)[c, d], summed over the inner index per component.
        AP = A[:, 0, None, :] * P[None, 0] + A[:, 1, None, :] * P[None, 1] \
            + A[:, 2, None, :] * P[None, 2]
        T = np.transpose(AP, (1, 2, 0)).reshape(3 * m, 3)
        return self._GtM @ T
