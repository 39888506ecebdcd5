"""Operators on triangle meshes: areas, normals, frames, per-face maps, components.

Meshes are ``V (n, 3)`` float64 and ``F (m, 3)`` int64. Per-face arithmetic is vectorised
over faces. The cotangent Laplacian, gradient and Voronoi mass come from libigl when it is
installed and from the numpy/scipy assembly here otherwise (no libigl wheel exists for Windows on
ARM); tests/core/test_mesh_operators.py holds the two equal to 1e-10.
"""

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from . import _checks


def check(V, F):
    """Validate and coerce a triangle mesh; returns ``(V float64 (n, 3), F int64 (m, 3))``."""
    V = _checks.batch(V, (3,), "V")
    if V.ndim != 2:
        raise ValueError(f"V: expected shape (n, 3), got {V.shape}")
    F = np.asarray(F)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected shape (m, 3) of vertex indices, got {F.shape}")
    if F.size and not np.issubdtype(F.dtype, np.integer):
        raise ValueError("F: expected integer vertex indices")
    F = F.astype(np.int64, copy=False)
    if F.size and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(f"F: vertex index out of range 0..{len(V) - 1}")
    return V, F


# Coordinates this large are Blender's stand-in for infinity (a float property set to inf is
# stored as the largest float32, 3.4e38); no mesh a tool can deform reaches them.
FAR = 1e30


def check_positions(X, what):
    """``X`` (n, 3) as float64, or ValueError naming the first vertex at an infinite, NaN or
    astronomically far (>= ``FAR``) position, and ``what`` holds it (e.g. 'the shape key
    "Basis"')."""
    X = np.asarray(X, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        bad = ~np.all(np.isfinite(X) & (np.abs(X) < FAR), axis=-1)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        coords = ", ".join(f"{float(c):.3g}" for c in X[i])
        raise ValueError(f"Vertex {i} of {what} is at an infinite or undefined position "
                         f"({coords}): move it back to a real position, or delete it")
    return X


def _edges(V, F):
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return p0, p1 - p0, p2 - p0


def face_areas(V, F):
    """Areas of the faces, (m,)."""
    _, e1, e2 = _edges(V, F)
    return 0.5 * np.linalg.norm(np.cross(e1, e2), axis=1)


def face_normals(V, F):
    """Unit normals of the faces, (m, 3); zero for degenerate faces."""
    _, e1, e2 = _edges(V, F)
    n = np.cross(e1, e2)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def face_quality(V, F):
    """Shape quality of the faces, (m,): ``4 sqrt(3) area / sum of squared edge lengths``,
    1 for an equilateral triangle, towards 0 for slivers, 0 for degenerate faces."""
    p0, e1, e2 = _edges(V, F)
    e3 = e2 - e1
    squares = np.einsum("ij,ij->i", e1, e1) + np.einsum("ij,ij->i", e2, e2) + np.einsum(
        "ij,ij->i", e3, e3)
    doubled = np.linalg.norm(np.cross(e1, e2), axis=1)
    return 2.0 * np.sqrt(3.0) * doubled / np.where(squares > 0, squares, 1.0)


def degenerate_faces(V, F, rel_tol=1e-12):
    """Faces whose area is below ``rel_tol`` times the squared bounding-box diagonal (m,)."""
    diag2 = float(np.sum(np.ptp(V, axis=0) ** 2)) if len(V) else 0.0
    return face_areas(V, F) <= rel_tol * max(diag2, 1e-300)


def frames(V, F):
    """Fourth-vertex frames ``E = [e1, e2, n / sqrt|n|]`` (Sumner and Popovic), (m, 3, 3).

    Columns are the two edge vectors from the first corner and the scaled normal, so for two
    triangles ``E_q E_p^-1`` is the unique linear map taking one onto the other and scaling
    the normal direction by the square root of the area ratio.
    """
    _, e1, e2 = _edges(V, F)
    n = np.cross(e1, e2)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = n / np.sqrt(np.where(length > 0, length, 1.0))
    return np.stack([e1, e2, n], axis=2)


def affine_maps(V_from, V_to, F):
    """Linear parts ``A_f = E_to E_from^-1`` of the per-face maps between two poses, (m, 3, 3).

    Degenerate faces in ``V_from`` have no map: mask them out first (``degenerate_faces``).
    """
    E_from = frames(V_from, F)
    E_to = frames(V_to, F)
    return E_to @ _checks.inv(E_from)


def vertex_components(n, F):
    """Connected components over the faces: ``(count, labels (n,))``; a loose vertex is a
    component of its own."""
    if len(F) == 0:
        return n, np.arange(n)
    rows = np.concatenate([F[:, 0], F[:, 1], F[:, 2]])
    cols = np.concatenate([F[:, 1], F[:, 2], F[:, 0]])
    graph = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    return csgraph.connected_components(graph, directed=False)


def unique_edges(F):
    """Undirected edges of the faces, each once, (k, 2) sorted within rows and in row order."""
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]).astype(np.int64)
    if not len(e):
        return e.reshape(0, 2)
    e.sort(axis=1)
    # One int64 key per edge, in the rows' lexicographic order: with np.unique over rows
    # (axis=0) this took 1.5 s for the 600k edges of a 200k-face mesh here, over keys 0.19 s.
    n = int(e.max()) + 1
    key = np.unique(e[:, 0] * n + e[:, 1])
    return np.stack([key // n, key % n], axis=1)


def face_adjacency(F):
    """Pairs of faces that share an edge, (k, 2).

    On a non-manifold edge (three or more faces) the faces around it are chained in order of
    index, so every face still joins its neighbours and the graph stays connected.
    """
    m = len(F)
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    e.sort(axis=1)
    face = np.tile(np.arange(m), 3)
    order = np.lexsort((face, e[:, 1], e[:, 0]))
    e, face = e[order], face[order]
    same = np.all(e[1:] == e[:-1], axis=1)
    pairs = np.stack([face[:-1][same], face[1:][same]], axis=1)
    return pairs[pairs[:, 0] != pairs[:, 1]]


def libigl():
    """The ``igl`` module, or None when libigl is not installed (the fallbacks then serve)."""
    try:
        import igl
    except ImportError:
        return None
    return igl


def cotangent_laplacian(V, F):
    """Positive semi-definite cotangent Laplacian ``-igl.cotmatrix``, (n, n) CSC.

    Entry (i, j) of an edge is ``-(cot a + cot b) / 2`` over the angles facing it; the diagonal
    makes every row sum to zero."""
    igl = libigl()
    if igl is not None:
        return (-igl.cotmatrix(V, F)).tocsc()
    return _cotangent_laplacian(*check(V, F))


def _cotangent_laplacian(V, F):
    n = len(V)
    p = [V[F[:, k]] for k in range(3)]
    doubled = np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]), axis=1)
    rows, cols, vals = [], [], []
    for k in range(3):  # the corner k faces the edge (i, j)
        i, j = (k + 1) % 3, (k + 2) % 3
        a, b = p[i] - p[k], p[j] - p[k]
        # cot = cos / sin = (a . b) / |a x b|, and |a x b| is twice the face's area
        half_cot = 0.5 * np.einsum("ij,ij->i", a, b) / doubled
        rows += [F[:, i], F[:, j], F[:, i], F[:, j]]
        cols += [F[:, j], F[:, i], F[:, i], F[:, j]]
        vals += [-half_cot, -half_cot, half_cot, half_cot]
    return sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(n, n))


def gradient(V, F):
    """Per-face gradient operator ``igl.grad``, (3m, n): rows all x, then all y, then all z.

    On a face the gradient of corner k's hat function is ``n x e_k / (2 area)`` with ``n`` the
    unit normal and ``e_k`` the opposite edge, taken counter-clockwise."""
    igl = libigl()
    if igl is not None:
        return igl.grad(V, F).tocsr()
    return _gradient(*check(V, F))


def _gradient(V, F):
    n, m = len(V), len(F)
    p = [V[F[:, k]] for k in range(3)]
    normal = np.cross(p[1] - p[0], p[2] - p[0])  # length: twice the area
    squared = np.einsum("ij,ij->i", normal, normal)[:, None]
    rows, cols, vals = [], [], []
    face = np.arange(m)
    for k in range(3):
        # (N x e) / |N|^2 = (n x e) / (2 area) with N = 2 area n
        g = np.cross(normal, p[(k + 2) % 3] - p[(k + 1) % 3]) / squared
        for axis in range(3):
            rows.append(axis * m + face)
            cols.append(F[:, k])
            vals.append(g[:, axis])
    return sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(3 * m, n))


def voronoi_mass(V, F):
    """Diagonal mixed-Voronoi mass matrix ``igl.massmatrix(V, F, MASSMATRIX_TYPE_VORONOI)``,
    (n, n) CSC: each vertex gets the part of its faces closer to it than to their other
    corners (Meyer et al. 2003); in a face with an obtuse angle, half the face's area goes to
    the obtuse corner and a quarter to each other one."""
    igl = libigl()
    if igl is not None:
        return sp.csc_matrix(igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI))
    return _voronoi_mass(*check(V, F))


def _voronoi_mass(V, F):
    n = len(V)
    p = [V[F[:, k]] for k in range(3)]
    area = 0.5 * np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]), axis=1)
    dots, squares = [], []
    for k in range(3):
        a, b = p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]
        dots.append(np.einsum("ij,ij->i", a, b))  # > 0 where corner k is acute
        opposite = p[(k + 2) % 3] - p[(k + 1) % 3]
        squares.append(np.einsum("ij,ij->i", opposite, opposite))
    # Circumcentric share of corner k: (|e_ki|^2 cot(j) + |e_kj|^2 cot(i)) / 8, where the edge
    # from k to i faces corner j; cot(c) = dot_c / (2 area).
    cot = [d / (2.0 * np.where(area > 0, area, 1.0)) for d in dots]
    share = []
    for k in range(3):
        i, j = (k + 1) % 3, (k + 2) % 3
        share.append((squares[j] * cot[j] + squares[i] * cot[i]) / 8.0)
    share = np.stack(share, axis=1)
    obtuse = np.stack(dots, axis=1) < 0
    has_obtuse = obtuse.any(axis=1)
    share[has_obtuse] = np.where(obtuse[has_obtuse], 0.5, 0.25) * area[has_obtuse, None]
    mass = np.bincount(F.ravel(), weights=share.ravel(), minlength=n)
    return sp.diags(mass).tocsc()


def edge_band_excess(poses, V, F):
    """How far each edge's length in ``V`` leaves the band of its lengths in ``poses``.

    For every edge (``unique_edges``), the band is ``[min, max]`` of its lengths over the
    sequence of (n, 3) ``poses``; the excess is ``l / max - 1`` above it, ``1 - l / min``
    below it (inf for an edge that collapsed in every pose but not in ``V``), 0 inside.
    Linear, geometric and rigid-aware interpolations of lengths stay in the band of their
    keys; folds, spikes and tears do not. Returns (k,) with the edges of ``unique_edges(F)``.
    """
    V, F = check(V, F)
    E = unique_edges(F)

    def lengths(P):
        P = np.asarray(P, dtype=np.float64)
        return np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)

    band = np.stack([lengths(P) for P in poses])
    lo, hi, now = band.min(axis=0), band.max(axis=0), lengths(V)
    with np.errstate(divide="ignore", invalid="ignore"):
        above = np.where(now > hi, now / hi - 1.0, 0.0)
        below = np.where(now < lo, 1.0 - now / lo, 0.0)
    return np.nan_to_num(np.maximum(above, below), nan=np.inf)


def volume(V, F):
    """Signed volume enclosed by a closed, outward-oriented triangle mesh."""
    p0, p1, p2 = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.sum(np.einsum("ij,ij->i", p0, np.cross(p1, p2))) / 6.0)


class FaceDistortion(NamedTuple):
    """Per-face measures of the map from the rest face to the deformed face (``face_distortion``).

    angle : (m,) rotation angle in radians, in [0, pi] (the principal angle of the polar rotation)
    stretch : (m,) Frobenius norm of ``log S``, S the polar stretch: 0 for a rigid motion,
        ``sqrt(3) log 2`` for a uniform scale by 2; infinite for a face that is flipped or
        flattened (no real logarithm)
    log_scale : (m,) ``log(det A) / 3``, the log of the face's uniform scale factor
    """

    angle: np.ndarray
    stretch: np.ndarray
    log_scale: np.ndarray


def face_distortion(V_rest, V, F):
    """Rotation and stretch of every face's map from the rest mesh to a deformed one.

    Parameters
    ----------
    V_rest : (n, 3) rest positions; V : (n, 3) deformed positions; F : (m, 3) triangles

    Returns
    -------
    FaceDistortion of (m,) arrays ``angle``, ``stretch`` and ``log_scale``, from the polar
    decomposition of the fourth-vertex map ``A_f = E_deformed E_rest^-1`` (``affine_maps``).
    One rule for degenerate faces: a face with zero area at rest has no map (NaN in all
    three); a face flattened or turned inside out in ``V`` has a map but no stretch logarithm
    (infinite stretch; log_scale ``-inf`` when flattened).
    """
    from . import polar, so3

    V0, F = check(V_rest, F)
    V = _checks.batch(V, (3,), "V")
    if V.shape != V0.shape:
        raise ValueError(f"V: expected shape {V0.shape} like the rest positions, got {V.shape}")
    m = len(F)
    angle = np.full(m, np.nan)
    stretch = np.full(m, np.nan)
    log_scale = np.full(m, np.nan)
    keep = ~degenerate_faces(V0, F)
    if keep.any():
        A = affine_maps(V0, V, F[keep])
        R, _ = polar.decompose(A)
        angle[keep] = np.linalg.norm(so3.log(R), axis=-1)
        sigma = np.linalg.svd(A, compute_uv=False)
        det = _checks.det(A)
        with np.errstate(divide="ignore"):
            log_sigma = np.log(sigma)
            log_scale[keep] = np.log(np.abs(det)) / 3.0
        norm = np.sqrt(np.sum(log_sigma ** 2, axis=-1))
        stretch[keep] = np.where(det > 0, norm, np.inf)
    return FaceDistortion(angle, stretch, log_scale)
