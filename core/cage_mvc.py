"""Mean value coordinates of closed triangle cages (Ju, Schaefer and Warren 2005).

The mean value weight of cage vertex i at a point x is the integral, over the unit sphere
around x, of the hat function of i (projected radially onto the cage) divided by the distance
to the cage. Split by cage faces and pulled back to each face's plane, the contribution of
face f to its corner i is

    w_fi(x) = h ∫_f b_i(p) / |p - x|^4 dA,        h = n_f . (p_0 - x),

with b_i the barycentric hat function of the face and n_f its outward unit normal. Writing
x' for the foot of x on the plane and d_k for the signed in-plane distance of x' to the edge
opposite corner k (positive inside the face), this becomes

    w_fi = (h J) d_i / H_i + (h / 2) sum_k (nu_i . nu_k) F_k / H_i,

where H_i is the face height at corner i, nu_k the inward unit normal of edge k in the face
plane, F_k = ∫_edge ds / (a_k^2 + s^2) with a_k the distance of x to the line of edge k, and

    h J = h ∫_f |p - x|^-4 dA = Phi / (2 h) - (h / 2) sum_k d_k G_k,
    G_k = ∫_edge ds / ((d_k^2 + s^2)(a_k^2 + s^2)).

Phi is the planar angle the face subtends at x' (2 pi inside, 0 outside, pi on an edge line
segment, the corner angle at a corner), known exactly from the signs of the d_k. Every other
term is evaluated in a form whose powers of h are explicit, so nothing is divided by a
vanishing quantity when x approaches the plane of a face outside the face (the usual failure
of the textbook formula, which solves a 3x3 system whose determinant is proportional to h).
G_k is computed as [atan(z_b) - atan(z_a)] / h^2 + F_k / (a_k + |d_k|) with
z = h^2 s / ((a + |d|)(|d| a + s^2)), whose first part is one atan2 of quantities that carry
the factor h^2 explicitly.

This "split" form is needed only close to the face plane. The same total also equals the
"direct" form ``h J = sum_k d_k F_k / (2 h)`` (the two Phi terms cancel edge by edge), which
errs by ~eps / |h| and is used for all pairs with |h| >= SPLIT_HEIGHT; nearer the plane the
split form is used unless the foot x' is so close to a face corner (in-plane distance delta
with h^2 > delta^3) that the corner's planar angles are ill-conditioned, where the direct form
is again the better one. Measured on random and adversarial points (near vertices, edges,
face planes and edge-line extensions, inside and outside a non-convex cage, down to 1e-11 of
the cage size), linear precision holds to ~1e-14.

The face total ``h J`` (the share of face f in the mean value normalisation) is positive on
the inner side of an outward face; its sum over all faces is positive for points inside the
cage and negative outside (along every ray from x the signed crossings alternate and 1/r
decreases), so its sign is the inside test.

All arrays are laid out with points last, ``(rows, P)``, so that a chunk of points costs a
few dozen whole-array operations over (faces x 3, P).
"""

import numpy as np
import scipy.sparse as sp

# Floors that keep divisions finite at exact degeneracies (unit-scale coordinates: the
# caller normalises the cage to a unit bounding-box diagonal). They only act where the
# quantity they guard is multiplied by an exact zero or the point is on the cage.
_TINY_LENGTH = 1e-150
_TINY_H2 = 1e-200
_TINY_DEN = 1e-300
# A point closer than this to a cage face (unit-scale) is treated as lying on it.
ON_CAGE_TOL = 1e-12
# Pairs closer than this to the plane of a face use the split form of h J; farther away the
# direct form errs by at most ~eps / SPLIT_HEIGHT relative to an O(1) total weight.
SPLIT_HEIGHT = 1e-3


class CageGeometry:
    """Per-face, per-corner and per-edge constants of a cage, in unit-scale coordinates.

    Parameters
    ----------
    V : (nv, 3) float array, already centred and scaled to a unit bounding-box diagonal
    F : (nf, 3) int array, closed, consistently and outwardly oriented, no zero-area faces

    Corner k of face f is row ``3 f + k`` of the per-corner arrays; "edge k" of a face is
    the edge opposite its corner k (from corner k+1 to corner k+2).
    """

    def __init__(self, V, F):
        V = np.ascontiguousarray(V, dtype=np.float64)
        F = np.ascontiguousarray(F, dtype=np.int64)
        nv, nf = len(V), len(F)
        self.V, self.F, self.nv, self.nf = V, F, nv, nf

        p = V[F]  # (nf, corner, xyz)
        cross = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        double_area = np.linalg.norm(cross, axis=1)
        normal = cross / double_area[:, None]
        after = p[:, [1, 2, 0]]  # corner k+1
        after2 = p[:, [2, 0, 1]]  # corner k+2
        edge_vec = after2 - after
        edge_len = np.linalg.norm(edge_vec, axis=2)
        # Inward in-plane normal of edge k: n x (edge direction) for a counter-clockwise face.
        nu = np.cross(normal[:, None, :], edge_vec) / edge_len[..., None]
        height = np.einsum("fki,fki->fk", nu, p - after)
        self.normal = normal
        self.double_area = double_area
        self.inv_height = 1.0 / height
        # Mixing matrix of the tangential part: G[f, i, k] = (nu_i . nu_k) / H_i.
        self.mix = np.einsum("fid,fkd->fik", nu, nu) / height[:, :, None]
        u = after - p
        w = after2 - p
        self.corner_angle = np.arctan2(
            np.linalg.norm(np.cross(u, w), axis=2), np.einsum("fki,fki->fk", u, w)
        )

        # Undirected edges, each computed once per chunk and gathered by both faces.
        ends_a = F[:, [1, 2, 0]].reshape(-1)
        ends_b = F[:, [2, 0, 1]].reshape(-1)
        lo = np.minimum(ends_a, ends_b)
        hi = np.maximum(ends_a, ends_b)
        keys, first, corner_edge = np.unique(lo * nv + hi, return_index=True,
                                             return_inverse=True)
        self.n_edges = len(keys)
        self.edge_ends = np.stack([lo[first], hi[first]], axis=1)
        self.corner_edge = corner_edge.reshape(nf, 3)
        # One corner per edge supplies the distance of x to the edge line for F_k.
        self.edge_corner = first
        self.edge_face = first // 3
        pa = V[self.edge_ends[:, 0]]
        pb = V[self.edge_ends[:, 1]]
        length = np.linalg.norm(pb - pa, axis=1)
        tau = (pb - pa) / length[:, None]
        self.edge_length = length

        # All linear functions of x, h_f, d_fk and s_a(edge), as one (K, 4) matrix acting on
        # homogeneous points (x, 1).
        self.lin_matrix = np.concatenate([
            np.concatenate([-normal, nu.reshape(-1, 3), -tau]),
            np.concatenate([
                np.einsum("fi,fi->f", normal, p[:, 0]),
                -np.einsum("fki,fki->fk", nu, after).reshape(-1),
                np.einsum("ei,ei->e", tau, pa),
            ])[:, None],
        ], axis=1)
        # Corner -> vertex accumulation.
        self.scatter = sp.csr_matrix(
            (np.ones(3 * nf), (F.reshape(-1), np.arange(3 * nf))), shape=(nv, 3 * nf)
        )

    def linear_forms(self, X):
        """``h (nf, P)``, ``d (nf, 3, P)``, ``s_a (E, P)``, ``s_b (E, P)`` of points X (P, 3)."""
        P = X.shape[0]
        homogeneous = np.ones((4, P))
        homogeneous[:3] = X.T
        # BLAS: a bind's workers hold it to one thread (``threads.map_chunks``), and there
        # this product took 0.16 against einsum's 0.69 ms for a chunk of 128 points in a
        # 480-face cage. (Two workers each calling BLAS with threads of its own
        # oversubscribed the cores: then einsum was the faster.)
        lin = np.dot(self.lin_matrix, homogeneous)
        nf = self.nf
        h = lin[:nf]
        d = lin[nf:4 * nf].reshape(nf, 3, P)
        sa = lin[4 * nf:]
        sb = sa + self.edge_length[:, None]
        return h, d, sa, sb

    def on_cage(self, h, d, tol=ON_CAGE_TOL):
        """(nf, P) mask of (face, point) pairs with the point within ``tol`` of the face."""
        return (np.abs(h) <= tol) & np.all(d >= -tol, axis=1)

    def subtended_angle(self, d, faces=None):
        """Planar angle Phi each face subtends at the foot of each point, from the signs of
        the edge distances alone, so it is exact: 2 pi inside, 0 outside, pi on an edge,
        the corner angle at a corner.

        ``d`` is (3, ...) (edge distances first); ``faces`` (...) names the face of each
        entry (default: the leading axis of ``d[0]`` is the face axis, as in (3, nf, P)).
        """
        negative = np.any(d < 0, axis=0)
        positive = np.count_nonzero(d > 0, axis=0)
        phi = np.where(negative, 0.0, 2.0 * np.pi)
        boundary = ~negative & (positive < 3)
        if np.any(boundary):
            if faces is None:
                faces = np.broadcast_to(np.arange(self.nf)[:, None], boundary.shape)
            faces = np.broadcast_to(faces, boundary.shape)
            corner = np.argmax(d > 0, axis=0)
            angle = self.corner_angle[faces[boundary], corner[boundary]]
            phi[boundary] = np.where(positive[boundary] == 2, np.pi, angle)
        return phi


def edge_integrals(geo, h, d, sa, sb):
    """``F_k = ∫ ds / (a^2 + s^2)`` over every edge (E, P); a from one adjacent face."""
    dr = d.reshape(3 * geo.nf, -1)[geo.edge_corner]
    hr = h[geo.edge_face]
    a = np.sqrt(dr * dr + hr * hr)
    np.maximum(a, _TINY_LENGTH, out=a)
    # atan2(a L, a^2 + s_a s_b) / a keeps full relative accuracy as a -> 0. With a L > 0 the
    # angle is atan(a L / den), plus pi where den is negative (or -0: atan(-inf) + pi is
    # pi / 2 as atan2 gives); one atan costs about half an atan2 here (3.1 against 5.6 ms
    # for a chunk of 256 points in a 480-face cage), the most expensive step of a bind.
    num = a * geo.edge_length[:, None]
    den = a * a
    den += sa * sb
    out = np.divide(num, den, out=num)
    np.arctan(out, out=out)
    np.add(out, np.pi, out=out, where=np.signbit(den))
    out /= a
    return out


def face_integrals(geo, h, d, sa, sb, F_edge):
    """Mean value face totals ``h J`` (nf, P) and the gathered edge integrals (nf, 3, P).

    The direct form ``sum_k d_k F_k / (2 h)`` is accurate to ~eps / |h| and is used for
    every pair; pairs closer than SPLIT_HEIGHT to the face plane are recomputed with the
    split form, which stays accurate as h -> 0 (see the module docstring).
    """
    Fc = F_edge[geo.corner_edge]
    total = np.einsum("fkp,fkp->fp", d, Fc)
    with np.errstate(divide="ignore", invalid="ignore"):
        total /= 2.0 * h
    # flatnonzero, then the two indices only where some pair is near: np.nonzero of the
    # 2-d mask took 0.29 against 0.04 ms for a chunk of 128 points in a 480-face cage.
    near = np.flatnonzero(np.abs(h) < SPLIT_HEIGHT)
    if len(near):
        f, p = np.divmod(near, h.shape[1])
        ce = geo.corner_edge[f]
        pc = p[:, None]
        total[f, p] = _split_total(
            geo, f, h[f, p], d[f, :, p], sa[ce, pc], sb[ce, pc], Fc[f, :, p], total[f, p]
        )
    return total, Fc


def _split_total(geo, f, h, d, sa, sb, Fc, direct):
    """``h J`` of m (face, point) pairs near the face plane: h (m,), the rest (m, 3)."""
    h2 = (h * h)[:, None]
    ad = np.abs(d)
    a = np.sqrt(d * d + h2)
    q = a + ad  # a + |d|
    t = ad * a  # |d| a
    # zeta(s) = s / ((a + |d|)(|d| a + s^2)); z = h^2 zeta.
    za = sa / np.maximum(q * (t + sa * sa), _TINY_DEN)
    zb = sb / np.maximum(q * (t + sb * sb), _TINY_DEN)
    h2s = np.maximum(h2, _TINY_H2)
    # [atan(z_b) - atan(z_a)] / h^2 as one atan2 with the h^2 factor explicit.
    G = np.arctan2(h2s * (zb - za), 1.0 + h2s * h2s * za * zb) / h2s
    G += Fc / np.maximum(q, _TINY_LENGTH)
    G *= np.sign(d)
    phi = geo.subtended_angle(d.T, f)
    with np.errstate(divide="ignore", invalid="ignore"):
        split = np.where(phi == 0.0, 0.0, phi / (2.0 * h)) - 0.5 * h * G.sum(axis=1)
    # Near a face corner the planar angles behind the split form are ill-conditioned
    # (error ~ eps / (h delta) for an in-plane corner distance delta) while the direct form
    # errs by ~eps / h: the split form wins only where h^2 < delta^3.
    corner2 = (np.minimum(sa * sa, sb * sb) + d * d).min(axis=1)
    keep_direct = h2[:, 0] > corner2 * np.sqrt(corner2)
    return np.where(keep_direct, direct, split)


def corner_weights(geo, h, d, hJ, Fc):
    """Mean value corner weights ``w_fi`` (nf, 3, P)."""
    tangential = np.matmul(geo.mix, Fc)
    tangential *= 0.5 * h[:, None, :]
    w = d * geo.inv_height[:, :, None]
    w *= hJ[:, None, :]
    w += tangential
    return w


def chunk(geo, X, vertices=True):
    """Unnormalised mean value quantities of a chunk of unit-scale points X (P, 3).

    Returns
    -------
    vertex : (nv, P) vertex weights (None unless ``vertices``)
    face : (nf, P) face totals ``h J``; their column sums equal those of ``vertex``
    on : (nf, P) bool, point within ON_CAGE_TOL of the face (there the values are not finite)
    d : (nf, 3, P) signed edge distances (for barycentric coordinates on the cage)
    """
    h, d, sa, sb = geo.linear_forms(X)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        F_edge = edge_integrals(geo, h, d, sa, sb)
        face, Fc = face_integrals(geo, h, d, sa, sb, F_edge)
        vertex = None
        if vertices:
            w = corner_weights(geo, h, d, face, Fc)
            vertex = geo.scatter @ w.reshape(3 * geo.nf, -1)
    on = geo.on_cage(h, d)
    return vertex, face, on, d
