"""Green coordinates of closed triangle cages (Lipman, Levin and Cohen-Or 2008).

Green's third identity for a harmonic function u inside the cage,

    u(x) = ∫ u dG/dn - G du/dn dA,      G(p, x) = -1 / (4 pi |p - x|),

applied to the coordinate functions with u linear on each face gives
``x = sum_i phi_i(x) v_i + sum_f psi_f(x) n_f`` with

    phi_i = sum_{f ∋ i} (h / 4 pi) ∫_f b_i / r^3 dA,     psi_f = (1 / 4 pi) ∫_f 1 / r dA,

h = n_f . (p_0 - x) the signed height of x under the face plane. The deformation
``x' = sum phi_i v'_i + sum psi_f s_f n'_f`` uses the deformed vertices, the deformed unit
normals and the per-face stretch factors s_f of the paper (``stretch_factors``), which make
it reproduce similarities exactly.

Per face, in the notation of ``cage_mvc`` (x' the foot of x, d_k its signed distance to
edge k in the plane, nu_k the inward edge normals, H_k the heights, Lg_k = ∫_edge ds / r):

    phi_fi = (Omega_f / 4 pi) d_i / H_i + (h / 4 pi) sum_k (nu_i . nu_k) Lg_k / H_i,
    ∫_f 1 / r dA = sum_k d_k Lg_k - h Omega_f,

with Omega_f the signed solid angle of the face seen from x (Van Oosterom and Strackee:
tan(Omega / 2) = 2 A h / (r_0 r_1 r_2 + sum_k r_k (a_k+1 . a_k+2)), a_j = p_j - x). Unlike
the paper's pseudo-code this never divides by the distance to the face plane, so points on or
near the planes of faces are as accurate as any others.
"""

import numpy as np

from . import cage_mvc

_INV_4PI = 1.0 / (4.0 * np.pi)


def chunk(geo, X):
    """Green quantities of a chunk of unit-scale points X (P, 3).

    Returns
    -------
    phi : (nv, P) vertex coordinates
    psi : (nf, P) face coordinates, in unit-scale lengths
    winding : (P,) winding number of the cage around each point (sum of solid angles)
    h : (nf, P) heights under the face planes; d : (nf, 3, P) edge distances
    on : (nf, P) bool, point within ON_CAGE_TOL of the face; such points get the limit of
        the coordinates from inside the cage
    """
    h, d, sa, sb = geo.linear_forms(X)
    P = X.shape[0]
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        # Distance of x to each cage vertex, from components (no cancellation near a vertex).
        diff = geo.V[:, :, None] - X.T[None]
        r = np.sqrt(np.einsum("vcp,vcp->vp", diff, diff))
        # a2: the squared distance of x to each edge's line.
        dr = d.reshape(3 * geo.nf, P)[geo.edge_corner]
        hr = h[geo.edge_face]
        a2 = dr * dr
        a2 += hr * hr
        np.maximum(a2, cage_mvc._TINY_LENGTH ** 2, out=a2)
        Lg = edge_integrals(sa, sb, a2)
        ce = geo.corner_edge
        Lgc = Lg[ce]

        # Solid angles: a_{k+1} . a_{k+2} = s_a s_b + a_k^2 along edge k, the same for both
        # faces of the edge: formed once per edge.
        hb = h[:, None, :]
        a2 += sa * sb
        dots = a2[ce]
        rc = r[geo.F]  # (nf, 3, P)
        den = rc[:, 0] * rc[:, 1] * rc[:, 2] + np.einsum("fkp,fkp->fp", rc, dots)
        omega = 2.0 * np.arctan2(geo.double_area[:, None] * h, den)

        on = geo.on_cage(h, d)
        if np.any(on):
            # Interior-side limit on the cage: the faces touching x lie in their own planes
            # (h = 0) and together subtend what the other faces leave of the sphere (the
            # winding number is 1); their hat functions agree at x, so only that total
            # matters. Edge terms d Lg vanish on the edge itself.
            free = np.where(on, 0.0, omega).sum(axis=0)
            share = (4.0 * np.pi - free) / np.maximum(np.count_nonzero(on, axis=0), 1)
            omega = np.where(on, share[None, :], omega)
            h = np.where(on, 0.0, h)
            hb = h[:, None, :]
            d = np.where(on[:, None, :] & (np.abs(d) <= cage_mvc.ON_CAGE_TOL), 0.0, d)

        psi = np.einsum("fkp,fkp->fp", d, Lgc)
        psi -= h * omega
        psi *= _INV_4PI
        w = np.matmul(geo.mix, Lgc)
        w *= hb
        w += (d * geo.inv_height[:, :, None]) * omega[:, None, :]
        w *= _INV_4PI
        phi = geo.scatter @ w.reshape(3 * geo.nf, P)
    winding = omega.sum(axis=0) * _INV_4PI
    return phi, psi, winding, h, d, on


def edge_integrals(sa, sb, a2):
    """``Lg = ∫_edge ds / r`` (E, P) for the signed coordinates s_a, s_b of each edge's
    ends from the foot of x on its line and a2 the squared distance of x to the line
    (floored above 0): ``asinh(s_b / a) - asinh(s_a / a)``. With asinh(s / a) =
    log((s + r) / a), r = sqrt(s^2 + a^2), it is log((s_b + r_b) / (s_a + r_a)), each end
    free of cancellation (``_end_term``): one log instead of two asinh per edge and point
    (a 128-point chunk of a 480-face cage: 5.1 -> 2 ms)."""
    out = _end_term(sb, a2)
    out /= _end_term(sa, a2)
    return np.log(out, out=out)


def _end_term(s, a2):
    """``s + sqrt(s^2 + a2)`` (E, P) for the signed coordinates s of an edge's end along
    the edge from the foot of x, a2 the squared distance of x to the edge's line (floored
    above 0): as ``a2 / (sqrt(s^2 + a2) - s)`` where s < 0, so without cancellation."""
    r = s * s
    r += a2
    np.sqrt(r, out=r)
    out = s + r
    np.subtract(r, s, out=r)
    np.divide(a2, r, out=out, where=s < 0.0)
    return out


def stretch_factors(V_rest, V_new, F):
    """Per-face stretch factors s_f of Lipman et al. (nf,).

    With u, v two edge vectors of a face at rest and u', v' deformed,
    ``s = sqrt(|u'|^2 |v|^2 - 2 (u' . v')(u . v) + |v'|^2 |u|^2) / (sqrt(8) area)``:
    the root mean square of the singular values of the in-plane map from the rest to the
    deformed triangle, so s is the scale factor of a similarity.
    """
    u = V_rest[F[:, 1]] - V_rest[F[:, 0]]
    v = V_rest[F[:, 2]] - V_rest[F[:, 0]]
    up = V_new[F[:, 1]] - V_new[F[:, 0]]
    vp = V_new[F[:, 2]] - V_new[F[:, 0]]
    area = 0.5 * np.linalg.norm(np.cross(u, v), axis=1)
    dot = np.einsum
    num = (
        dot("ij,ij->i", up, up) * dot("ij,ij->i", v, v)
        - 2.0 * dot("ij,ij->i", up, vp) * dot("ij,ij->i", u, v)
        + dot("ij,ij->i", vp, vp) * dot("ij,ij->i", u, u)
    )
    return np.sqrt(np.maximum(num, 0.0)) / (np.sqrt(8.0) * area)
