"""Cage deformation: a closed low-poly cage moves the points it encloses.

``bind(points, cage_vertices, cage_faces, method)`` computes per-point weights once;
``plan.evaluate(cage_vertices)`` then maps the rest points for every new cage pose.

Methods
-------
``"mvc"``: mean value coordinates (Ju, Schaefer and Warren 2005; closed forms in
``cage_mvc``). Linear precision: an affine map of the cage moves every point by exactly that
map. A frame is one matrix product ``W^T V'`` with the (nv, n) weights, applied to the pose's
residual from its best affine fit (``_LinearPlan``) and stored as float32 low-rank factors of
each block of nearby points (``lowrank``; 28 MB against the dense float32 97 MB on the
benchmark): exact for affine moves, otherwise within ~1e-7 of the cage size, which is the
rounding of the float32 positions Blender stores.

``"green"``: Green coordinates (Lipman, Levin and Cohen-Or 2008; ``cage_green``),
``x' = sum phi_i v'_i + sum psi_f s_f n'_f`` with the paper's per-face stretch factors s_f.
Similarities of the cage are reproduced exactly and shapes are preserved (quasi-conformal).
Outside the cage the plain coordinates reproduce 0 instead of x, so there they are
continued through the faces as the paper suggests: face f adds ``(alpha, beta)`` with
``x = sum alpha_i v_i + beta n_f`` (the affine coordinates of x in the face's frame), and the
continuations of all faces are blended with the mean value face weights below, which tend to
1 for the face a point is about to cross. The result is continuous across the cage.

``"logexp"``: log-exp blending of the cage faces' affine maps (after Kaji's cage deformers
and Liu and Anjyo 2015). Each cage face j spans a tetrahedron with an apex r_j just behind
it, and the apex is carried by the mean value coordinates of its rest position:
``r'_j = sum_i mvc_i(r_j) v'_i``. ``A_j = E'_j E_j^-1`` with ``E = [v1 - v0, v2 - v0, r - v0]``
maps the rest tetrahedron exactly onto the deformed one. The columns are differences of
points that all move by any affine map of the cage (mean value coordinates have linear
precision), so when the whole cage moves by ``x -> M x + t`` every face's map is exactly M.
(Sumner's fourth-vertex frame is not: its normal moves by M^-T, so a stretched cage was
not reproduced; see ALGORITHMS.md section 7.) The normal column is the mean value
deformation's derivative across the face, averaged over the apex depth, so the face maps
follow the mean value deformation near the cage. ``b_j`` maps the face centroid onto the
deformed centroid, both about the rest cage's area-weighted surface centroid o; under an
affine move of the cage ``b_j = M o + t - o`` for every face, so the blend below returns
the map itself. A point moves by
``x' = o + exp(rho X) exp(kappa s I + tau Y0) (x - o) + b`` where ``(X, s I + Y0, b)`` are the
blended parameters ``sum_j w_j psi(A_j, b_j)`` (Kaji and Ochiai's parametrization, X as a
rotation vector, s = tr(Y) / 3 the scale and Y0 the traceless stretch) and rho, kappa, tau are
the rotation, scale and stretch strengths (global factors, or per cage vertex / face, blended
with the same weights w_j). At strengths 1 an affine move of the cage (det > 0) moves every
point by that map; a similarity of the cage moves the points by a similarity at any
strengths.

Log-exp weights
---------------
The weights over cage faces are the faces' shares of the mean value normalisation: the mean
value integral ``∫ dOmega / r`` over the sphere around x splits into one term per face,
``W_j(x) = h_j ∫_j |p - x|^-4 dA`` (the face's solid angle weighted by inverse distance).
Shares ``|W_j| / sum |W|`` are smooth, positive, tend to 1 on the face a point approaches and
reproduce any map common to all faces. A smooth relative cutoff then makes them local: a face
whose share is below ``cutoff[0]`` times the smooth maximum of the point's shares
(the 8-norm) gets no weight, above ``cutoff[1]`` times it keeps its share, with a C2 ramp
between. Points near a region of the cage are then governed by that region alone, which is
what lets a per-region strength of 0 hold exactly there; points deep inside still blend many
faces. ``cutoff=None`` keeps the plain shares.

Rotations are made consistent before blending: faces are visited along a breadth-first tree
of the face adjacency, and each face's rotation vector takes the branch (``so3.nearest_branch``)
nearest to its parent's plus the offset the two had in the previous evaluate call (at bind:
rest, zero), so rigid motions past 180 degrees stay rigid and a cage spun over frames keeps
turning instead of flipping back.

On the cage the log-exp weights are the limit from inside along the cage normal there.
The deformation is smooth inside and outside the cage and continuous through face interiors,
but not through cage corners: seen from outside a corner the faces' shares differ from those
seen from inside, and the blended face maps disagree away from their own faces. (Mean value
and Green deformations are continuous through the whole cage.)

A face whose deformed triangle collapses, or turns inside out (its apex is no longer behind
it: det A_j <= 0), has no usable map: points
that depend on such faces are blended to their mean value position, and
``CagePlan.last_warnings`` says how many.
"""


import threading

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse import vstack as sp_vstack

from . import (_checks, blocksparse, cage_green, cage_mvc, facegraph, kernels, lowrank, mesh,
               polar, so3, sym)
from .threads import count as thread_count, map_chunks, pool as thread_pool

METHODS = ("mvc", "green", "logexp")
DEFAULT_CHUNK = 128
DEFAULT_CUTOFF = (0.05, 0.15)
# Depth of each face's apex behind it, relative to the square root of the face's doubled
# area: deep enough that the normal column is well conditioned, shallow enough to stay
# inside thin parts of a cage.
_APEX_DEPTH = 0.05
# Unit-scale distance inside the cage at which log-exp face shares of points on the cage are
# taken (their limit along the inward normal).
_ON_CAGE_OFFSET = 1e-9
# Inverted-face weight share at which a point has fully switched to its mean value position.
_FALLBACK_SHARE = 0.05
# A deformed face whose area shrank below this fraction of its rest area has collapsed.
_COLLAPSE = 1e-10
# Log-exp weights: blocks of this many nearby points, each dense over the faces it uses
# (``blocksparse``; 1.45 entries a nonzero on the benchmark at 256, 1.94 at 1024). They stay
# float64: float32 weights put ~6e-8 relative noise on the blended parameters from point to
# point, which shows as ~1e-6 spurious stretch on a fine mesh.
_WEIGHT_BLOCK = 256
# Points per group of a log-exp frame: blended and exponentiated together, the groups shared
# out among the threads. Larger groups make fewer, longer numpy calls for two threads'
# exponentials to contend over (the GIL between calls), smaller ones stay nearer the cache:
# at 200k points, two threads, interleaved in one process, a frame took 53.2-54.1 ms at 16384
# and 48.3-49.3 ms at 32768; one thread, 61.7-62.2 / 60.9 / 63.3-63.7 ms at 16384 / 32768 /
# 65536.
_FRAME_GROUP = 32768

# What each method does with points outside the cage (the bind warning says it).
_OUTSIDE = {
    "mvc": "mean value coordinates extrapolate them (affine moves of the cage still move "
           "them exactly, other edits less smoothly the farther out they are)",
    "green": "Green coordinates continue through the nearest faces to them (continuous "
             "across the cage; similarities are still reproduced)",
    "logexp": "log-exp blends the face maps seen from outside for them (continuous across "
              "faces but not across cage corners; affine moves are still reproduced)",
}

_BIND_OPTIONS = {
    "mvc": (),
    "green": (),
    "logexp": ("cutoff", "rotation", "scale", "stretch"),
}


# --------------------------------------------------------------------------------------------
# Input checks


def _check_points(points):
    X = _checks.batch(points, (3,), "points")
    if X.ndim != 2 or len(X) == 0:
        raise ValueError(f"points: expected shape (n, 3) with n >= 1, got {X.shape}")
    return np.ascontiguousarray(X)


def _check_cage(V, F):
    """Validate a cage; returns (V, F outward-oriented, warnings)."""
    V, F = mesh.check(V, F)
    if len(F) < 4:
        raise ValueError(
            f"cage: {len(F)} face(s) cannot enclose a volume; a cage needs a closed surface "
            "of at least 4 triangles"
        )
    notes = []
    degenerate = mesh.degenerate_faces(V, F)
    if np.any(degenerate):
        idx = np.flatnonzero(degenerate)
        raise ValueError(
            f"cage: {len(idx)} face(s) have zero area (first: face {idx[0]}); merge or dissolve "
            "them (e.g. Merge by Distance, Dissolve Degenerate) and bind again"
        )
    directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    undirected = np.sort(directed, axis=1)
    _, counts = np.unique(undirected, axis=0, return_counts=True)
    boundary = int(np.count_nonzero(counts == 1))
    nonmanifold = int(np.count_nonzero(counts > 2))
    if boundary and not nonmanifold and _welding_closes(V, F, boundary):
        raise ValueError(
            f"cage: {boundary} open edge(s) lie on top of other open edges: the cage looks "
            "closed but its vertices are not welded; merge them (Edit Mode, select all, "
            "Mesh > Clean Up > Merge by Distance) and bind again"
        )
    if boundary or nonmanifold:
        parts = []
        if boundary:
            parts.append(f"{boundary} boundary edge(s) (holes)")
        if nonmanifold:
            parts.append(f"{nonmanifold} non-manifold edge(s) shared by more than two faces")
        raise ValueError(
            "cage: not a closed manifold surface: " + " and ".join(parts)
            + "; fill the holes and separate the extra faces so every edge joins exactly two "
            "faces"
        )
    _, dir_counts = np.unique(directed, axis=0, return_counts=True)
    flipped = int(np.count_nonzero(dir_counts > 1))
    if flipped:
        raise ValueError(
            f"cage: face orientations disagree across {flipped} edge(s); recalculate the "
            "cage's normals (Mesh > Normals > Recalculate Outside) and bind again"
        )
    volume = mesh.volume(V, F)
    if volume == 0.0:
        raise ValueError("cage: encloses no volume; a cage must be a closed solid shell")
    if volume < 0:
        F = F[:, [0, 2, 1]]
        notes.append("cage normals point inward; they were flipped for the binding")
    return V, F, notes


def _boundary_edge_count(F):
    edges = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    return int(np.count_nonzero(counts == 1))


def _welding_closes(V, F, boundary):
    """True when welding the cage's coincident vertices (within 1e-6 of its size) leaves
    fewer open edges than ``boundary``: an unwelded closed surface, not a real hole."""
    size = float(np.linalg.norm(np.ptp(V, axis=0))) or 1.0
    _, weld = np.unique(np.round(V / (1e-6 * size)), axis=0, return_inverse=True)
    W = weld.reshape(-1)[F]
    W = W[(W[:, 0] != W[:, 1]) & (W[:, 1] != W[:, 2]) & (W[:, 2] != W[:, 0])]
    return len(W) > 0 and _boundary_edge_count(W) < boundary


def winding_numbers(V, F, X, chunk=256):
    """How many times the closed triangle surface ``(V, F)`` winds around each point of
    ``X`` (k, 3): 1 inside an outward surface, 0 outside, -1 where it is inside out (the sum
    of the faces' signed solid angles over 4 pi; Van Oosterom and Strackee's formula)."""
    out = np.empty(len(X))
    for s in range(0, len(X), chunk):
        a, b, c = (V[F[:, i]][None] - X[s:s + chunk, None] for i in range(3))
        la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
        triple = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
        den = (la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc
               + np.einsum("pfi,pfi->pf", a, c) * lb + np.einsum("pfi,pfi->pf", b, c) * la)
        out[s:s + chunk] = np.arctan2(triple, den).sum(axis=1) / (2.0 * np.pi)
    return out


def crossing_edges(V, F, chunk=64):
    """Edges ``(k, 2)`` of the triangle surface ``(V, F)`` that pass through one of its
    faces they do not touch (a surface pushed through itself); coplanar overlaps are not
    counted."""
    edges = np.unique(np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]),
                              axis=1), axis=0)
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    found = []
    for s in range(0, len(edges), chunk):
        e = edges[s:s + chunk]
        p, q = V[e[:, 0]][:, None], V[e[:, 1]][:, None]  # (k, 1, 3) against (m, 3) faces

        def vol(x, y, z, w):
            return (np.cross(y - x, z - x) * (w - x)).sum(axis=-1)

        sp, sq = vol(a, b, c, p), vol(a, b, c, q)  # sides of the face's plane
        s1, s2, s3 = vol(p, a, b, q), vol(p, b, c, q), vol(p, c, a, q)  # sides of the edges
        through = (sp * sq < 0) & (((s1 > 0) & (s2 > 0) & (s3 > 0))
                                   | ((s1 < 0) & (s2 < 0) & (s3 < 0)))
        touching = (e[:, None, :, None] == F[None, :, None, :]).any(axis=(2, 3))
        hit = np.any(through & ~touching, axis=1)
        found.append(e[hit])
    return np.concatenate(found) if found else np.zeros((0, 2), dtype=np.int64)


def _none_enclosed(V, F, X):
    """The words for a bind in which no point is inside the cage: the cage may be away from
    the mesh, inside out around it, or pushed through itself."""
    n = len(X)
    sample = X[:: max(1, n // 1000)]
    if np.any(winding_numbers(V, F, sample) < -0.5):
        return (f"the cage encloses none of the {n} points: it is inside out around them "
                "(part of it was pushed through the rest); move those faces back so the cage "
                "does not cross itself, and bind again")
    crossing = crossing_edges(V, F)
    if len(crossing):
        i, j = (int(v) for v in crossing[0])
        return (f"the cage encloses none of the {n} points: it intersects itself "
                f"({len(crossing)} of its edges pass through its faces, e.g. the edge between "
                f"cage vertices {i} and {j}); move the crossing faces back so the cage does "
                "not cross itself and wraps the mesh, and bind again")
    return (f"the cage encloses none of the {n} points; move or enlarge the cage around the "
            "mesh and bind again")


def _unit_frame(V):
    """Centre and scale that map the cage to a unit bounding-box diagonal."""
    lo, hi = V.min(axis=0), V.max(axis=0)
    return 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))


def _unit_geometry(V, F):
    """The cage's ``CageGeometry`` in unit-scale coordinates, with the centre and scale."""
    center, size = _unit_frame(V)
    return cage_mvc.CageGeometry((V - center) / size, F), center, size


def _smoothstep(t):
    """C2 ramp 0 -> 1 on [0, 1], clamped outside."""
    t = np.clip(t, 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def _mvc_chunk(geo, Xu, vertices, shares=True):
    """Mean value vertex weights (normalised, (nv, P); None unless ``vertices``) and face
    shares (|W_f| / sum, (nf, P); None unless ``shares``) with the on-cage limits filled in;
    plus the inside mask (P,) and on-cage mask (P,)."""
    vertex, face, on, d = cage_mvc.chunk(geo, Xu, vertices=vertices)
    total = face.sum(axis=0)
    on_any = on.any(axis=0)
    inside = total > 0
    absface = np.abs(face) if shares else None
    if np.any(on_any):
        cols = np.flatnonzero(on_any)
        sub_on = on[:, cols]
        dc = d[:, :, cols]
        dc = np.where(np.abs(dc) <= cage_mvc.ON_CAGE_TOL, 0.0, dc)
        # Face shares on the cage: their limit from inside along the normal of the cage
        # there (touching faces' normals weighted by the angle they subtend at the point).
        phi = np.where(sub_on, geo.subtended_angle(np.moveaxis(dc, 1, 0)), 0.0)
        inward = -(phi.T @ geo.normal)
        inward /= np.linalg.norm(inward, axis=1, keepdims=True)
        if shares:
            _, near, _, _ = cage_mvc.chunk(geo, Xu[cols] + _ON_CAGE_OFFSET * inward,
                                           vertices=False)
            absface[:, cols] = np.abs(near)
        inside[cols] = True
        if vertices:
            # The cage's own barycentric coordinates (linear on an edge, 1 at a vertex).
            f = np.argmax(sub_on, axis=0)
            bary = np.clip(dc[f, :, np.arange(len(cols))] * geo.inv_height[f], 0.0, None)
            bary /= bary.sum(axis=1, keepdims=True)
            block = np.zeros((geo.nv, len(cols)))
            np.add.at(block, (geo.F[f], np.arange(len(cols))[:, None]), bary)
            vertex[:, cols] = block
            total[cols] = 1.0
    if vertices:
        vertex /= total
    if shares:
        absface /= absface.sum(axis=0)
    return vertex, absface, inside, on_any


def _localise(shares, cutoff):
    """Smooth relative cutoff of face shares (nf, P) -> normalised local weights."""
    if cutoff is None:
        return shares
    lo, hi = cutoff
    top = shares.max(axis=0)
    r = shares / top
    smooth_max = np.sum(r ** 8, axis=0) ** 0.125
    keep = _smoothstep((r / smooth_max - lo) / (hi - lo))
    w = shares * keep
    w /= w.sum(axis=0)
    return w


def _logexp_points(blended, inv_total, center, x, origin, strengths, out):
    """Deformed points from blended parameters: one block of points.

    blended : (k, m) rows [omega (3), Y (xx yy zz xy xz yz), b (3), fields...], normalised
        by inv_total and centred in place
    inv_total : (m,) one over each point's total weight (the weights' row sums)
    center : (12,) float64 parameter centre; x : (3, m) rest points about the origin
    strengths : (rotation, scale, stretch), each a float or the index of its row
    """

    # In place, two calls for all the rows rather than two per row, each making a new array
    # (within the noise of a whole frame; the caller's share row is normalised with them).
    blended *= inv_total
    p = blended[:12]
    p += center[:12, None]
    rho, kap, tau = (blended[s] if isinstance(s, int) else s for s in strengths)
    mean = (p[3] + p[4] + p[5]) / 3.0
    stretch = (tau * (p[3] - mean), tau * (p[4] - mean), tau * (p[5] - mean),
               tau * p[6], tau * p[7], tau * p[8])
    v = kernels.traceless_exp_apply(stretch, (x[0], x[1], x[2]))
    v = kernels.rotate((rho * p[0], rho * p[1], rho * p[2]), v)
    scale = np.exp(kap * mean)
    for i in range(3):
        out[:, i] = v[i] * scale + (p[9 + i] + origin[i])


# --------------------------------------------------------------------------------------------
# Binding


class CagePlan:
    """Points bound to a cage; ``evaluate(cage_vertices)`` maps them for a new cage pose.

    The base of one plan class per method (``MeanValuePlan``, ``GreenPlan``, ``LogExpPlan``),
    made by ``bind``.

    Attributes
    ----------
    method : "mvc", "green" or "logexp"
    rest_points : (n, 3) the bound points; rest_cage : (nv, 3); faces : (nf, 3) outward
    outside : (n,) bool, points outside the cage at bind time
    on_cage : (n,) bool, points on the cage surface (within 1e-12 of the cage size)
    warnings : list of str from bind; last_warnings : list of str from the last evaluate
    """

    method = None
    strengths = ()  # names of the per-frame strengths the method takes

    def __init__(self, points, cage_vertices, cage_faces, inside, on_cage, warnings):
        self.rest_points = points
        self.rest_cage = cage_vertices
        self.faces = cage_faces
        self.outside = ~inside
        self.on_cage = on_cage
        self.warnings = list(warnings)
        self.last_warnings = []

    @property
    def n_points(self):
        return len(self.rest_points)

    @property
    def n_cage_vertices(self):
        return len(self.rest_cage)

    @property
    def n_cage_faces(self):
        return len(self.faces)

    def _check_cage_pose(self, cage_vertices):
        V = np.asarray(cage_vertices, dtype=np.float64)
        if V.ndim != 2 or V.shape[1] != 3:
            raise ValueError(f"cage_vertices: expected shape (nv, 3), got {V.shape}")
        if len(V) != self.n_cage_vertices:
            raise ValueError(
                f"cage_vertices: the cage was bound with {self.n_cage_vertices} vertices but "
                f"now has {len(V)}; its topology changed, so bind again"
            )
        return _checks.batch(V, (3,), "cage_vertices")

    def evaluate(self, cage_vertices, **strengths):
        """Deformed points (n, 3) for a new pose of the cage (nv, 3).

        Strengths (method "logexp" only): ``rotation``, ``scale``, ``stretch``, each a scalar
        >= 0 or an array of per-cage-vertex (nv,) or per-cage-face (nf,) factors (a vertex
        array is averaged onto the faces; for nv == nf it is read as per vertex). Defaults
        are the values given to ``bind`` (1: follow the cage).
        """
        V = self._check_cage_pose(cage_vertices)
        self.last_warnings = []
        if strengths and not self.strengths:
            raise ValueError(
                f"strengths {sorted(strengths)} apply to method 'logexp' only; this binding "
                f"uses '{self.method}'"
            )
        with np.errstate(over="ignore", invalid="ignore"):
            X = self._evaluate(V, strengths)
        what = ("strengths " + ", ".join(f"{k} {float(np.max(v)):g}"
                                         for k, v in sorted(strengths.items()))
                if strengths else "this cage pose")
        return _checks.finite_result(X, what, "use smaller strengths, or move the cage "
                                     "nearer its rest shape")

    def reset_tracking(self):
        """Forget what earlier ``evaluate`` calls tracked (the log-exp rotation branches): the
        next call starts from the rest cage, as after Bind. Call it before replaying a frame
        range from its start, so the result does not depend on what was deformed before."""


class _LinearPlan(CagePlan):
    """Coordinates ``C`` (rows, n) over rows ``Q(V)`` of the cage pose: ``x' = C^T Q(V)``.

    Both methods reproduce every map ``Q(V0 A^T + t) = Q(V0) A^T + [t on the vertex rows]``
    exactly (mean value: any affine map; Green: by linearity, since ``C^T Q(V0) = x`` and
    the vertex coordinates sum to 1). A frame therefore splits the pose into its
    least-squares affine fit ``(A, t)`` over the cage vertices and a residual,
    ``x' = x A^T + t + C^T (Q(V) - Q(V0) A^T - t)``, and only the residual product uses the
    stored coordinates: float32 low-rank factors of each block of nearby points
    (``lowrank``), exact for affine moves of the cage and within the rounding of float32
    coordinates otherwise (~1e-7 of the residual's size). The frame is bound by the memory
    it reads: the factors of the benchmark's Green coordinates are an eighth of the dense
    float32 ones. The float64 coordinates are recomputed on request (``weights``, ``phi``,
    ``psi``)."""

    def __init__(self, points, cage_vertices, cage_faces, inside, on_cage, warnings,
                 coordinates):
        super().__init__(points, cage_vertices, cage_faces, inside, on_cage, warnings)
        self._coordinates = coordinates  # lowrank.BlockLowRank
        self._fit_origin = cage_vertices.mean(axis=0)
        rest = np.ones((len(cage_vertices), 4))
        rest[:, :3] = cage_vertices - self._fit_origin
        self._fit = np.linalg.pinv(rest)  # (4, nv): pose -> [A^T; t] about the origin
        # The rest points about the fit origin, (3, n) in the coordinates' stored order.
        self._rest_about = np.ascontiguousarray((points - self._fit_origin)[coordinates.order].T)
        self._rest_rows = self._rows(cage_vertices) - np.where(
            np.arange(coordinates.rows)[:, None] < len(cage_vertices), self._fit_origin, 0.0)
        # The frame's two (3, n) products, kept between frames (one frame at a time). Made
        # afresh each frame they cost page faults: at 200k points, in one process after the
        # bind, alternating, 13.5 against 9.3 ms a frame, 1627 against 183 faults.
        self._work, self._work_lock = None, threading.Lock()

    def _rows(self, V):
        return V

    def _float64_coordinates(self):
        geo, center, size = _unit_geometry(self.rest_cage, self.faces)
        return _linear_coordinates(self.method, geo, size, (self.rest_points - center) / size)

    def _evaluate(self, V, strengths):
        fit = self._fit @ V  # rows 0-2: A^T; row 3: the image of the fit origin
        linear, moved = fit[:3], fit[3]
        residual = self._rows(V) - self._rest_rows @ linear
        residual[: self.n_cage_vertices] -= moved
        stored = self._coordinates
        # The affine part over (3, n) rows, then the residual's product, both in the stored
        # order; each coordinate goes back to the points' order in the one last pass (at 200k
        # points: 7.7 ms for these steps against 16 ms as row updates of the reordered product).
        result = np.empty((self.n_points, 3))
        with self._work_lock:
            if self._work is None:
                self._work = (np.empty((3, self.n_points)),
                              np.empty((3, self.n_points), dtype=np.float32))
            out, ordered = self._work
            np.dot(linear.T, self._rest_about, out=out)
            out += moved[:, None]
            out += stored.apply(residual, in_order=False, out=ordered)
            for k in range(3):
                np.take(out[k], stored.inverse, out=result[:, k])
        return result


class MeanValuePlan(_LinearPlan):
    """Mean value coordinates: a frame is one product ``W^T V'`` (split as in
    ``_LinearPlan``)."""

    method = "mvc"

    @property
    def weights(self):
        """Mean value coordinates (n, nv), float64 (recomputed on each request)."""
        return self._float64_coordinates().T


class GreenPlan(_LinearPlan):
    """Green coordinates: vertex and face coordinates over the cage and its scaled normals."""

    method = "green"

    def _rows(self, V):
        normals = mesh.face_normals(V, self.faces)
        s = cage_green.stretch_factors(self.rest_cage, V, self.faces)
        return np.concatenate([V, normals * s[:, None]])

    @property
    def phi(self):
        """Green vertex coordinates (n, nv), float64 (recomputed on each request)."""
        return self._float64_coordinates()[: self.n_cage_vertices].T

    @property
    def psi(self):
        """Green face coordinates (n, nf) in world lengths, float64 (recomputed on each
        request)."""
        return self._float64_coordinates()[self.n_cage_vertices:].T


class LogExpPlan(CagePlan):
    """Log-exp blending of the cage faces' maps (see the module docstring)."""

    method = "logexp"
    strengths = ("rotation", "scale", "stretch")

    def __init__(self, points, cage_vertices, cage_faces, inside, on_cage, warnings,
                 face_weights, fallback_weights, apex_weights, defaults):
        """face_weights: ``(blocksparse.SupportBlocks, order)``, the weights of point
        ``order[j]`` in row j;
        fallback_weights: (n, nv) mean value weights for points near unusable faces;
        apex_weights: (nf, nv) mean value weights of each face's apex (a point just behind
        it);
        defaults: strengths given to ``bind``."""
        super().__init__(points, cage_vertices, cage_faces, inside, on_cage, warnings)
        V, F = cage_vertices, cage_faces
        self._face_weights, self._order = face_weights
        # The frame's groups of weight blocks, (first block, last block, first row, last row):
        # about _FRAME_GROUP points each, as many for every thread.
        workers = max(1, thread_count())
        count = workers * max(1, -(-len(points) // (workers * _FRAME_GROUP)))
        starts = self._face_weights.starts
        self._groups = [(j, k, starts[j], starts[k])
                        for j, k in self._face_weights.groups(count)]
        # The weights' row sums (1 up to rounding where they were normalised), once: the
        # frame's product then has one column fewer.
        self._inv_total = 1.0 / self._face_weights.row_sums()
        self._fallback_weights = fallback_weights
        self._apex_weights = apex_weights
        self._defaults = dict(defaults)
        # The rest apexes as their own mean value images, so the rest pose maps to I exactly.
        self._rest_frames_inv = _checks.inv(_tetrahedron_frames(V, F, apex_weights @ V))
        self._rest_areas = mesh.face_areas(V, F)
        self._rest_centroids = V[F].mean(axis=1)
        self._origin = self._rest_areas @ self._rest_centroids / self._rest_areas.sum()
        # In the weights' order, as the frame computes the points.
        self._rest_local = np.ascontiguousarray((points[self._order] - self._origin).T)
        self._previous_logs = np.zeros((len(F), 3))
        # Breadth-first trees rooted at each component's largest face.
        self._forest = facegraph.spanning_forest(len(F), mesh.face_adjacency(F),
                                                 root_key=-self._rest_areas)
        for name in self.strengths:
            self._strength(name, None)  # refuse bad defaults now, not at the first frame

    @property
    def face_weights(self):
        """Log-exp weights over cage faces as a dense (n, nf) array, rows summing to 1
        (stored as dense blocks of nearby points over the faces each block uses)."""
        W = np.empty((self.n_points, self.n_cage_faces))
        W[self._order] = self._face_weights.toarray()
        return W

    def reset_tracking(self):
        self._previous_logs = np.zeros_like(self._previous_logs)

    def _strength(self, name, value):
        if value is None:
            value = self._defaults.get(name, 1.0)
        arr = np.asarray(value, dtype=np.float64)
        if arr.ndim == 0:
            if not np.isfinite(arr) or arr < 0:
                raise ValueError(f"{name}: expected a strength >= 0, got {float(arr):g}")
            return float(arr), None
        if arr.ndim != 1 or len(arr) not in (self.n_cage_vertices, self.n_cage_faces):
            raise ValueError(
                f"{name}: expected a scalar, {self.n_cage_vertices} per-vertex or "
                f"{self.n_cage_faces} per-face strengths, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)) or np.any(arr < 0):
            raise ValueError(f"{name}: strengths must be finite and >= 0")
        if len(arr) == self.n_cage_vertices:
            arr = arr[self.faces].mean(axis=1)
        return 1.0, arr

    def _face_maps(self, V):
        """Linear parts (nf, 3, 3), translations about o (nf, 3) and the usable-face mask.

        A face is unusable when its triangle collapsed or its apex is no longer behind it
        (det A <= 0: the face turned inside out)."""
        F = self.faces
        A = _tetrahedron_frames(V, F, self._apex_weights @ V) @ self._rest_frames_inv
        area = mesh.face_areas(V, F)
        centroid = V[F].mean(axis=1)
        collapsed = area <= _COLLAPSE * self._rest_areas
        usable = ~collapsed & (_checks.det(A) > 0)
        b = (centroid - self._origin) - np.einsum("fij,fj->fi", A, self._rest_centroids
                                                   - self._origin)
        return A, b, usable

    def _consistent_logs(self, R, usable):
        """Rotation vectors on branches consistent along the face tree and with the previous
        call; faces without a usable map inherit their predicted value."""
        principal = np.zeros((self.n_cage_faces, 3))
        principal[usable] = so3.log(R[usable])
        prev = self._previous_logs
        # Fast path, two calls instead of one per tree level: guess every face's branch from
        # its own previous value, then check each face against its parent's guess as the
        # walk below would. Where every face agrees, the walk gives the guess (by induction
        # from the roots, which use their previous values too); else walk.
        guess = np.where(usable[:, None], so3.nearest_branch(principal, prev), prev)
        parent = self._forest.parent
        child = parent >= 0
        ref = prev.copy()
        ref[child] = guess[parent[child]] + prev[child] - prev[parent[child]]
        if np.array_equal(np.where(usable[:, None], so3.nearest_branch(principal, ref), ref),
                          guess):
            return guess
        omega = np.empty_like(principal)
        for level, idx in enumerate(self._forest.levels):
            parent = self._forest.parent[idx]
            ref = prev[idx] if level == 0 else omega[parent] + prev[idx] - prev[parent]
            chosen = so3.nearest_branch(principal[idx], ref)
            omega[idx] = np.where(usable[idx, None], chosen, ref)
        return omega

    def _evaluate(self, V, strengths):
        unknown = set(strengths) - {"rotation", "scale", "stretch"}
        if unknown:
            raise ValueError(
                f"unknown strength(s) {sorted(unknown)}; use rotation, scale or stretch"
            )
        rot, rot_f = self._strength("rotation", strengths.get("rotation"))
        sca, sca_f = self._strength("scale", strengths.get("scale"))
        stre, stre_f = self._strength("stretch", strengths.get("stretch"))

        A, b, usable = self._face_maps(V)
        nf = self.n_cage_faces
        omega = np.zeros((nf, 3))
        Y = np.zeros((nf, 3, 3))
        if np.any(usable):
            R, S = polar.decompose(A[usable])
            Rfull = np.tile(np.eye(3), (nf, 1, 1))
            Rfull[usable] = R
            omega = self._consistent_logs(Rfull, usable)
            Y[usable] = sym.log(S)
        params = np.concatenate(
            [omega, Y[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]], b], axis=1)
        if np.any(usable):
            weights = self._rest_areas * usable
            center = weights @ params / weights.sum()
        else:
            center = np.zeros(params.shape[1])
        centred = params - center
        centred[~usable] = 0.0
        # One product blends everything: the centred parameters (centring keeps rounding
        # relative to their spread), per-face strengths, the inverted share (the weight
        # totals are the rows' sums, kept from the bind).
        extra = []
        strength_rows = []
        for value, field in ((rot, rot_f), (sca, sca_f), (stre, stre_f)):
            if field is None:
                strength_rows.append(value)
            else:
                strength_rows.append(12 + len(extra))
                extra.append(value * field)
        bad_row = None
        if not np.all(usable):
            bad_row = 12 + len(extra)
            extra.append((~usable).astype(np.float64))
        M = np.concatenate([centred] + [f[:, None] for f in extra], axis=1)

        n = self.n_points
        result = np.empty((n, 3))
        share = np.empty(n) if bad_row is not None else None

        errors = np.geterr()  # floating-point error handling is per thread: the caller's

        weights = self._face_weights
        gathered_t = np.ascontiguousarray(M[weights.gather].T)  # each block's rows of M

        def blend(group):
            # The group's parameters ``W @ M`` as (k, points) rows: BLAS products, one per
            # weight block.
            first, last, start, stop = group
            return weights.products(gathered_t, first, last,
                                    np.empty((M.shape[1], stop - start)))

        def exponentiate(group, blended):
            start, stop = group[2:]
            inv_total = self._inv_total[start:stop]
            points = np.empty((stop - start, 3))
            _logexp_points(blended, inv_total, center, self._rest_local[:, start:stop],
                           self._origin, strength_rows, points)
            ids = self._order[start:stop]
            result[ids] = points
            if share is not None:
                share[ids] = blended[bad_row]  # normalised by _logexp_points

        def work(groups):
            # Each group of points blends its parameters and exponentiates them while they
            # are in cache: 68.5 against 79.5 ms a frame at 100k points (with the CSR product
            # before ``blocksparse``), with the product on two threads and then the points on
            # one. The exponentials scale poorly over threads (many small numpy calls
            # contending for the GIL: 34.5 ms on two threads against 20.7 on one at 200k
            # points), the block products well (15.4 against 24.1 ms).
            with np.errstate(**errors):
                for group in groups:
                    exponentiate(group, blend(group))

        workers = max(1, min(thread_count(), len(self._groups)))
        if workers == 1:
            work(self._groups)
        else:  # BLAS and numpy's loops release the GIL
            list(thread_pool().map(work, [self._groups[i::workers] for i in range(workers)]))

        if bad_row is not None:
            blend = _smoothstep(share / _FALLBACK_SHARE)
            hit = np.flatnonzero(blend > 0)
            bad_faces = int(np.count_nonzero(~usable))
            if len(hit):
                delta = (V - self.rest_cage).astype(self._fallback_weights.dtype)
                fallback = self.rest_points[hit] + self._fallback_weights[hit] @ delta
                t = blend[hit, None]
                result[hit] = (1.0 - t) * result[hit] + t * fallback
            self.last_warnings.append(
                f"{bad_faces} cage face(s) collapsed or turned inside out; {len(hit)} point(s) "
                "near them follow the mean value position instead"
            )
        self._previous_logs = omega
        return result


# --------------------------------------------------------------------------------------------
# bind


def bind(points, cage_vertices, cage_faces, method="mvc", *, chunk_size=DEFAULT_CHUNK,
         threads=None, progress=None, **options):
    """Bind points to a closed triangle cage.

    Parameters
    ----------
    points : (n, 3) float array, the points to deform (normally inside the cage)
    cage_vertices : (nv, 3) float array; cage_faces : (nf, 3) int array, a closed manifold
        with consistent orientation (inward normals are flipped automatically)
    method : "mvc", "green" or "logexp" (see the module docstring)
    chunk_size : points evaluated together; memory grows with chunk_size * nf
    threads : worker threads for the bind (default: up to 2)
    progress : callable(fraction in [0, 1]) called after each chunk, or None
    options : method "logexp": ``cutoff=(lo, hi)`` or None, default strengths ``rotation``,
        ``scale``, ``stretch`` for ``evaluate``

    Returns
    -------
    CagePlan: a MeanValuePlan, GreenPlan or LogExpPlan

    Raises ValueError for bad shapes, an open, non-manifold or inconsistently oriented cage,
    zero-area cage faces, unknown options, and a cage that encloses none of the points.
    """
    if method not in METHODS:
        raise ValueError(f"method: expected one of {', '.join(METHODS)}, got {method!r}")
    unknown = set(options) - set(_BIND_OPTIONS[method])
    if unknown:
        valid = ", ".join(_BIND_OPTIONS[method]) or "none"
        raise ValueError(
            f"unknown option(s) {sorted(unknown)} for method '{method}' (valid: {valid})"
        )
    chunk_size = int(chunk_size)
    if chunk_size < 1:
        raise ValueError(f"chunk_size: expected a positive integer, got {chunk_size}")
    X = _check_points(points)
    V, F, notes = _check_cage(cage_vertices, cage_faces)
    cutoff = options.get("cutoff", DEFAULT_CUTOFF)
    if cutoff is not None:
        lo, hi = (float(c) for c in cutoff)
        if not 0.0 <= lo < hi <= 1.0:
            raise ValueError(f"cutoff: expected 0 <= lo < hi <= 1, got {cutoff!r}")
        cutoff = (lo, hi)

    geo, center, size = _unit_geometry(V, F)
    lo_box, hi_box = V.min(axis=0), V.max(axis=0)
    in_box = np.all((X >= lo_box) & (X <= hi_box), axis=1)
    if not np.any(in_box):
        raise ValueError(
            "the cage encloses none of the points (all lie outside its bounding box); "
            "move or enlarge the cage around the mesh and bind again"
        )
    Xu = (X - center) / size
    n, nv, nf = len(X), len(V), len(F)

    if method in ("mvc", "green"):
        coordinates, inside, on_cage = _stored_coordinates(
            method, geo, size, Xu, chunk_size, threads, progress)
        weights = {"coordinates": coordinates}

    else:
        inside = np.zeros(n, dtype=bool)
        on_cage = np.zeros(n, dtype=bool)
        blocks = {}
        WF = np.empty((n, nv), dtype=np.float32)
        # Chunks of nearby points, so that the weight blocks are local.
        order = lowrank.spatial_order(Xu, _WEIGHT_BLOCK)

        def work(s, e):
            ids = order[s:e]
            vertex, shares, ins, on = _mvc_chunk(geo, Xu[ids], vertices=True)
            blocks[s] = csr_matrix(_localise(shares, cutoff).T)
            WF[ids] = vertex.T
            inside[ids] = ins
            on_cage[ids] = on

        map_chunks(work, n, chunk_size, threads, progress)
        stacked = sp_vstack([blocks.pop(s) for s in sorted(blocks)], format="csr")
        weights = {
            "face_weights": (blocksparse.SupportBlocks(stacked, _WEIGHT_BLOCK), order),
            "fallback_weights": WF,
            "apex_weights": _apex_weights(geo, V, F, center, size),
            "defaults": {k: v for k, v in options.items() if k in LogExpPlan.strengths}}

    n_out = int(np.count_nonzero(~inside))
    if n_out == n:
        raise ValueError(_none_enclosed(V, F, X))
    if n_out:
        notes.append(outside_warning(method, n_out, n))
    return _PLANS[method](X.copy(), V.copy(), F, inside, on_cage, notes, **weights)


def _coordinate_chunk(method, geo, size, Xu):
    """Mean value (nv, P) or Green (nv + nf, P: vertex rows, then face rows at unit scale)
    coordinates of the unit-scale points ``Xu (P, 3)``, float64; plus their inside and
    on-cage masks (P,)."""
    if method == "mvc":
        vertex, _, ins, on = _mvc_chunk(geo, Xu, vertices=True, shares=False)
        return vertex, ins, on
    phi, psi, winding, h, d, on = cage_green.chunk(geo, Xu)
    ins = winding > 0.5
    out = np.flatnonzero(~ins)
    if len(out):
        # Continuation through the faces, blended by the mean value face shares.
        _, shares, _, _ = _mvc_chunk(geo, Xu[out], vertices=False)
        alpha = d[:, :, out] * geo.inv_height[:, :, None] * shares[:, None, :]
        phi[:, out] += geo.scatter @ alpha.reshape(3 * geo.nf, -1)
        psi[:, out] -= shares * h[:, out]
    return np.concatenate([phi, psi]), ins, on.any(axis=0)


def _coordinate_rows(method, geo):
    return geo.nv if method == "mvc" else geo.nv + geo.nf


def _world_rows(method, geo, size, C):
    """Coordinate rows (or a basis of them) in world lengths: Green's face rows scale by the
    cage size (they multiply unit normals); vertex rows are scale-free."""
    if method == "green":
        C[geo.nv:] *= size
    return C


def _linear_coordinates(method, geo, size, Xu, chunk_size=DEFAULT_CHUNK):
    """The float64 (rows, n) coordinates of ``_coordinate_chunk`` for all points, Green's face
    rows in world lengths."""
    C = np.empty((_coordinate_rows(method, geo), len(Xu)))

    def work(s, e):
        C[:, s:e] = _coordinate_chunk(method, geo, size, Xu[s:e])[0]

    map_chunks(work, len(Xu), chunk_size)
    return _world_rows(method, geo, size, C)


def _stored_coordinates(method, geo, size, Xu, chunk_size=DEFAULT_CHUNK, threads=None,
                        progress=None):
    """The coordinates of ``_linear_coordinates`` as a ``lowrank.BlockLowRank`` over blocks
    of ``COLUMN_BLOCK`` nearby points, each compressed by the thread that completes it (only
    the blocks being filled are held dense); plus the inside and on-cage masks."""
    n = len(Xu)
    inside = np.zeros(n, dtype=bool)
    on_cage = np.zeros(n, dtype=bool)
    rows = _coordinate_rows(method, geo)
    order = lowrank.spatial_order(Xu, COLUMN_BLOCK)
    stored = lowrank.BlockLowRank(order, rows, COLUMN_BLOCK)
    filling, filled, lock = {}, {}, threading.Lock()

    def work(s, e):
        ids = order[s:e]
        values, inside[ids], on_cage[ids] = _coordinate_chunk(method, geo, size, Xu[ids])
        start = s
        while start < e:  # the chunk's part in each block it touches
            b = start // COLUMN_BLOCK
            first = b * COLUMN_BLOCK
            stop = min(first + COLUMN_BLOCK, e)
            with lock:
                if b not in filling:
                    filling[b] = np.empty((rows, min(COLUMN_BLOCK, n - first)))
                block = filling[b]
            block[:, start - first:stop - first] = values[:, start - s:stop - s]
            with lock:
                filled[b] = filled.get(b, 0) + stop - start
                complete = filled[b] == block.shape[1]
                if complete:
                    del filling[b]
            if complete:
                # Compressed at unit scale (every row weighs alike in the tolerance), then
                # the basis rows take their world lengths.
                basis, coef = lowrank.compress(block, seed=b)
                stored.put(b, _world_rows(method, geo, size, basis), coef)
            start = stop

    # The workers are the parallelism (map_chunks holds BLAS to one thread): BLAS's own
    # threads beside them, in the compressions, measured twice the CPU time of the bind's
    # mean value blocks.
    map_chunks(work, n, chunk_size, threads, progress)
    return stored.freeze(), inside, on_cage


# Points per block of stored mean value and Green coordinates (``lowrank``): small enough that
# a block's coordinates have a low rank, large enough that its basis is shared by many points.
# Measured on the cage benchmark's Green coordinates (100k points, 722 rows), numbers stored
# at a tolerance of 1e-6: blocks of 2048 points 8.9M; k-means parts of ~4000 points 8.6M.
COLUMN_BLOCK = 2048


def outside_warning(method, n_outside, n):
    """The bind warning for ``n_outside`` of ``n`` points outside the cage: how many, what
    ``method`` does with them, what to change."""
    return (f"{n_outside} of {n} point(s) lie outside the cage; {_OUTSIDE[method]}; enlarge "
            "the cage (or make one with Make Cage) to enclose them")


def _apex_weights(geo, V, F, center, size):
    """Mean value weights (nf, nv) of each face's apex: a point behind the face centroid at
    ``_APEX_DEPTH`` times the square root of its doubled area, brought nearer to the face
    where it would leave the cage (a thin part of it)."""
    depth = _APEX_DEPTH * np.sqrt(2.0 * mesh.face_areas(V, F))
    centroid = V[F].mean(axis=1)
    inward = -mesh.face_normals(V, F)
    weights = np.empty((len(F), len(V)))
    todo = np.arange(len(F))
    for _ in range(8):
        apex = centroid[todo] + depth[todo, None] * inward[todo]
        w, _, inside, _ = _mvc_chunk(geo, (apex - center) / size, vertices=True, shares=False)
        weights[todo] = w.T
        todo = todo[~inside]
        if not len(todo):
            break
        depth[todo] *= 0.25
    return weights


def _tetrahedron_frames(V, F, apex):
    """Frames ``[v1 - v0, v2 - v0, apex - v0]`` (nf, 3, 3) of each face with its apex."""
    v0 = V[F[:, 0]]
    return np.stack([V[F[:, 1]] - v0, V[F[:, 2]] - v0, apex - v0], axis=2)


_PLANS = {"mvc": MeanValuePlan, "green": GreenPlan, "logexp": LogExpPlan}
