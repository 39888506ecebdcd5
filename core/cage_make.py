"""Make Cage: a closed, manifold, outward-facing low-poly cage around a mesh.

``enclosing_cage(V, F, faces=200, margin=0.04)`` returns cage vertices and triangles that
enclose every vertex of the mesh with a clearance, ready for ``cage.bind``.

Steps (in the spirit of the "decimate, then grow until it encloses" approach of lazy cages,
with an offset volume in front so that the decimated surface starts outside):

1. **Solid.** The mesh surface is sampled (its vertices, plus points on triangles larger than
   the voxel) into a voxel grid; the marked voxels, dilated by one voxel so that small gaps
   and open borders close, are filled (``scipy.ndimage.binary_fill_holes``). Open or
   non-manifold meshes and loose parts are fine: only the points count.
2. **Offset surface.** The Euclidean distance to the solid, minus ``margin``, is contoured by
   marching cubes (``igl.marching_cubes``): a closed manifold surface about ``margin`` away
   from the mesh, one component per separate part.
3. **Decimate** with quadric edge collapses (``igl.qslim``) to the target face count; collapses
   keep the surface closed and manifold.
4. **Grow.** Decimation cuts into the clearance where the surface bends. Every mesh vertex
   should lie inside (the sign of ``igl.signed_distance`` by pseudonormals, exact for a
   closed manifold) at least ``margin / 2`` from the cage: the faces nearest to the vertices
   that do not are pushed outward along their normals by the shortfall, a step at a time,
   each step halved until no face turns over and the cage does not cut itself
   (``self_intersections``). Where parts of the mesh lie so close together that the
   clearance cannot be had without the cage cutting itself, a smaller one is kept; a vertex
   left outside is an error.

The margin is relative to the mesh's bounding-box diagonal. The grid has ``_CELLS`` cells
along the longest side of the mesh, more (up to ``_MAX_CELLS``) when the margin is under two
voxels.
"""

import numpy as np
from scipy import ndimage

from . import mesh

DEFAULT_FACES = 200
DEFAULT_MARGIN = 0.04
# Cells along the longest side of the mesh: enough detail for a few hundred cage faces
# (the marching-cubes surface has ~15k triangles, and the decimation's time grows with it);
# up to _MAX_CELLS for small margins.
_CELLS = 48
_MAX_CELLS = 128
# Required clearance of every mesh vertex from the cage, as a fraction of the margin.
_CLEARANCE = 0.5
# Grow steps push by the shortfall times this factor (overshoot: the pushed face tilts).
_PUSH = 1.1
_MAX_GROW_STEPS = 20
_MAX_HALVINGS = 6


def enclosing_cage(V, F, faces=DEFAULT_FACES, margin=DEFAULT_MARGIN):
    """A closed low-poly cage around a mesh.

    Parameters
    ----------
    V : (n, 3) float array, the mesh vertices
    F : (m, 3) int array, its triangles (may be empty: then the vertices alone are enclosed)
    faces : int >= 12, the target number of cage triangles (the result has at most that)
    margin : float in (0, 0.5], the distance of the offset surface from the mesh, relative
        to the mesh's bounding-box diagonal; vertices end at least ``margin / 2`` inside
        where the cage can grow that far without cutting itself (``clearance`` measures it)

    Returns
    -------
    cage_vertices : (k, 3) float64; cage_faces : (f, 3) int64, closed, edge-manifold and
    oriented with outward normals

    Raises ValueError for bad shapes, too few faces, a margin out of range, a mesh without
    extent, and when the grown cage still leaves vertices outside (raise the face count or
    the margin).
    """
    V, F = _check_mesh(V, F)
    faces = int(faces)
    if faces < 12:
        raise ValueError(f"faces: a cage needs at least 12 triangles, got {faces}")
    margin = float(margin)
    if not 0.0 < margin <= 0.5:
        raise ValueError(f"margin: expected a fraction of the mesh size in (0, 0.5], got "
                         f"{margin}")
    lo, hi = V.min(axis=0), V.max(axis=0)
    size = float(np.linalg.norm(hi - lo))
    if not size > 0.0:
        raise ValueError("the mesh has no extent (all its vertices coincide); a cage needs a "
                         "mesh with some size")
    distance = margin * size
    MV, MF = _offset_surface(V, F, lo, hi, distance)
    CV, CF = _decimate(MV, MF, faces)
    CV = _grow(CV, CF, V, _CLEARANCE * distance)
    return CV, CF


def _igl():
    """libigl, which Make Cage needs (marching cubes, quadric decimation, signed distance);
    ValueError saying so where its wheel is missing (windows-arm64)."""
    try:
        import igl
    except ImportError:
        raise ValueError("Make Cage needs libigl, which is not installed for this platform; "
                         "model a cage by hand (a closed low-poly mesh around this one)") from None
    return igl


def _check_mesh(V, F):
    V = np.asarray(V, dtype=np.float64)
    if V.ndim != 2 or V.shape[1] != 3 or len(V) == 0:
        raise ValueError(f"V: expected shape (n, 3) with n >= 1, got {V.shape}")
    if not np.all(np.isfinite(V)):
        raise ValueError("V: vertex positions must be finite (no NaN or inf)")
    F = np.asarray(F)
    if F.size == 0:
        return V, np.zeros((0, 3), dtype=np.int64)
    if F.ndim != 2 or F.shape[1] != 3:
        raise ValueError(f"F: expected shape (m, 3), got {F.shape}")
    F = F.astype(np.int64)
    if F.min() < 0 or F.max() >= len(V):
        raise ValueError(f"F: vertex indices out of range 0..{len(V) - 1}")
    return V, F


def _surface_samples(V, F, spacing):
    """The vertices plus points on every triangle longer than ``spacing``, no two
    neighbours farther apart than ``spacing``."""
    if len(F) == 0:
        return V
    p = V[F]
    longest = np.max(np.linalg.norm(p - p[:, [1, 2, 0]], axis=2), axis=1)
    steps = np.ceil(longest / spacing).astype(np.int64)
    parts = [V]
    for k in np.unique(steps[steps > 1]):
        i, j = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
        keep = i + j <= k
        a, b = i[keep] / k, j[keep] / k
        tri = p[steps == k]
        parts.append((tri[:, None, 0] * (1.0 - a - b)[:, None] + tri[:, None, 1] * a[:, None]
                      + tri[:, None, 2] * b[:, None]).reshape(-1, 3))
    return np.concatenate(parts)


def _offset_surface(V, F, lo, hi, distance):
    """Marching-cubes surface at ``distance`` outside the voxelised solid of the mesh."""
    longest = float(np.max(hi - lo))
    h = min(longest / _CELLS, distance / 2.0)
    h = max(h, longest / _MAX_CELLS)
    pad = int(np.ceil(distance / h)) + 3
    origin = lo - pad * h
    shape = np.ceil((hi - lo) / h).astype(np.int64) + 2 * pad + 1
    marked = np.zeros(shape, dtype=bool)
    cells = np.floor((_surface_samples(V, F, h) - origin) / h + 0.5).astype(np.int64)
    marked[tuple(cells.T)] = True
    solid = ndimage.binary_fill_holes(ndimage.binary_dilation(marked))
    # Signed distance to the solid's voxel centres; the level is kept off the grid values
    # (distances are square roots of integers times h) so no contour vertex sits on a grid
    # point and no contour triangle degenerates.
    field = np.where(solid, -ndimage.distance_transform_edt(solid),
                     ndimage.distance_transform_edt(~solid)) * h
    level = distance + 0.1234567 * h
    nx, ny, nz = (int(s) for s in shape)
    axes = [origin[i] + h * np.arange(shape[i]) for i in range(3)]
    gz, gy, gx = np.meshgrid(axes[2], axes[1], axes[0], indexing="ij")
    grid = np.stack([gx.reshape(-1), gy.reshape(-1), gz.reshape(-1)], axis=1)
    # igl's grid order runs x fastest, then y, then z.
    values = np.ascontiguousarray(np.transpose(field, (2, 1, 0)).reshape(-1) - level)
    MV, MF, _ = _igl().marching_cubes(values, grid, nx, ny, nz, 0.0)
    return MV, np.asarray(MF, dtype=np.int64)


def _decimate(V, F, faces):
    """Quadric decimation to at most ``faces`` triangles, outward oriented, unused vertices
    dropped."""
    if len(F) > faces:
        # block_intersections: no collapse may make the surface cut itself.
        U, G, _, _ = _igl().qslim(V, F.astype(np.int32), faces, True)
        V, F = np.asarray(U, dtype=np.float64), np.asarray(G, dtype=np.int64)
    used, F = np.unique(F, return_inverse=True)
    V, F = np.ascontiguousarray(V[used]), F.reshape(-1, 3)
    if mesh.volume(V, F) < 0:
        F = F[:, [0, 2, 1]]
    return V, np.ascontiguousarray(F)


def clearance(cage_vertices, cage_faces, points):
    """Signed distance (n,) of each point from a closed manifold cage: positive inside,
    negative outside."""
    return _signed_distance(np.asarray(cage_vertices, dtype=np.float64),
                            np.asarray(cage_faces, dtype=np.int64),
                            np.asarray(points, dtype=np.float64))[0]


def _grow(CV, CF, points, required):
    """Push cage vertices outward until every point is at least ``required`` inside.

    Each face is pushed along its normal by the largest shortfall of the points nearest to
    it; a vertex moves along the need-weighted mean of its pushed faces' normals, far enough
    that the face that needs most gets its push. A step that would turn a face over or make
    the cage cut itself is halved until it does not."""
    CV = CV.copy()
    for _ in range(_MAX_GROW_STEPS):
        signed, nearest = _signed_distance(CV, CF, points)
        short = signed < required
        if not np.any(short):
            return CV
        step = _push(CV, CF, nearest[short], _PUSH * (required - signed[short]))
        normal = mesh.face_normals(CV, CF)
        for _ in range(_MAX_HALVINGS):
            moved = CV + step
            if (np.einsum("ij,ij->i", mesh.face_normals(moved, CF), normal).min() > 0
                    and self_intersections(moved, CF) == 0):
                break
            step *= 0.5
        else:
            break
        CV = moved
    # The clearance is a goal; enclosing is not: where growing further would make the cage
    # cut itself (parts of the mesh close together), a smaller clearance is kept.
    n_out = int(np.count_nonzero(clearance(CV, CF, points) <= 0.0))
    if n_out:
        raise ValueError(
            f"the cage could not be grown around {n_out} vertex(es) without cutting itself; "
            "raise the face count or lower the margin"
        )
    return CV


def _push(CV, CF, faces, shortfall):
    """Vertex displacements (k, 3) that move each face of ``faces`` outward by (at least)
    the largest ``shortfall`` given for it."""
    need_face = np.zeros(len(CF))
    np.maximum.at(need_face, faces, shortfall)
    normal = mesh.face_normals(CV, CF)
    direction = np.zeros_like(CV)
    need = np.zeros(len(CV))
    for k in range(3):
        np.add.at(direction, CF[:, k], need_face[:, None] * normal)
        np.maximum.at(need, CF[:, k], need_face)
    length = np.linalg.norm(direction, axis=1)
    moving = length > 0
    direction[moving] /= length[moving, None]
    # The vertex's share along the neediest face's normal must reach that face's need:
    # divide by the cosine between them (at least 1/2: a sharp corner moves at most twice
    # its need).
    cos = np.ones(len(CV))
    for k in range(3):
        v = CF[:, k]
        hit = (need_face > 0) & (need_face >= need[v])
        cos[v[hit]] = np.einsum("ij,ij->i", direction[v[hit]], normal[hit])
    return (need / np.clip(cos, 0.5, 1.0))[:, None] * direction


def self_intersections(V, F, block=256):
    """Number of (edge, face) pairs of a triangle mesh where the edge crosses the face's
    interior, for edges and faces that share no vertex (0 for a surface that does not cut
    itself)."""
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    E = mesh.unique_edges(F)
    a, b, c = (V[F[:, k]][None] for k in range(3))
    f_lo, f_hi = V[F].min(axis=1), V[F].max(axis=1)

    def volume6(w, x, y, z):
        return np.einsum("...i,...i->...", np.cross(x - w, y - w), z - w)

    count = 0
    for s in range(0, len(E), block):
        e = E[s:s + block]
        p, q = V[e[:, 0]][:, None], V[e[:, 1]][:, None]
        e_lo, e_hi = np.minimum(p, q), np.maximum(p, q)
        near = np.all((e_lo <= f_hi[None]) & (e_hi >= f_lo[None]), axis=2)
        near &= ~(e[:, None, :, None] == F[None, :, None, :]).any(axis=(2, 3))
        i, j = np.nonzero(near)
        if not len(i):
            continue
        p, q = p[i, 0], q[i, 0]
        A, B, C = a[0, j], b[0, j], c[0, j]
        crosses = volume6(A, B, C, p) * volume6(A, B, C, q) < 0
        t1, t2, t3 = volume6(p, q, A, B), volume6(p, q, B, C), volume6(p, q, C, A)
        inside = ((t1 > 0) & (t2 > 0) & (t3 > 0)) | ((t1 < 0) & (t2 < 0) & (t3 < 0))
        count += int(np.count_nonzero(crosses & inside))
    return count


def _signed_distance(CV, CF, points):
    """Distance of each point from the cage, positive inside, and its nearest cage face. The
    sign comes from the angle-weighted pseudonormal at the nearest point, which is exact for
    a closed manifold cage (and costs an AABB query, not a sum over all faces)."""
    igl = _igl()
    S, nearest, _, _ = igl.signed_distance(
        points, CV, CF, igl.SignedDistanceType.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)
    return -S, nearest
