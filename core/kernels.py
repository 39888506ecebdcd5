"""The batched per-component formulas, each written once.

Every tool runs these per face or per point, per frame, so they work on component arrays
(structure of arrays): a rotation vector is the three arrays ``(x, y, z)`` of any one shape, a
rotation matrix the nine arrays ``R[a][b]`` stacked as (3, 3, ...), a quaternion (4, ...)
w-first, a symmetric 3x3 matrix its six entries ``(xx, yy, zz, xy, xz, yz)`` as (6, ...).
Written per component, the arithmetic measured several times faster here than the same work
through generic ``einsum`` or batched ``matmul`` on (..., 3, 3) stacks, keeps float32 inputs in
float32, and needs no stacking. Inputs are trusted: the user-facing modules (``so3``,
``quaternion``, ``sym``) check shapes and values, then call these.
"""

import numpy as np

# Symmetric entries (xx, yy, zz, xy, xz, yz): the row of entry (i, j) of the full matrix.
SYM_INDEX = ((0, 3, 4), (3, 1, 5), (4, 5, 2))
SYM_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))
_NEXT = np.array([2, 3, 1])  # quaternion rows y, z, x: pairs xy, yz, zx
_SQRT3 = 3.0 ** 0.5  # a Python float: float32 inputs stay float32


# ------------------------------------------------------------------------------- rotations

def sin_cos(x):
    """``(sin x, cos x, 1 - cos x)``, all three from one tangent ``u = tan(x / 2)``:
    ``2u / (1 + u^2)``, ``(1 - u^2) / (1 + u^2)``, ``2u^2 / (1 + u^2)``, within a few ulps at
    every angle, the poles of u (x = pi, 3 pi, ...) included, and ``1 - cos x`` without the
    cancellation of subtracting a cosine near 1. numpy's float64 tan took 4 against 23 us for
    each sin or cos of 2048 angles here (float32 inputs stay float32)."""
    u = np.tan(0.5 * x)
    u2 = u * u
    den = 1.0 / (1.0 + u2)
    return 2.0 * u * den, (1.0 - u2) * den, 2.0 * u2 * den


def rotation_coefficients(x, y, z):
    """``(cos t, sin(t) / t, (1 - cos t) / t^2)`` of rotation vectors with angle t.

    Rodrigues' formula is ``R = c I + a hat(w) + b w w^T``. Both quotients come from the sine
    and cosine of t / 2 (``sin t = 2 sin(t/2) cos(t/2)``, ``1 - cos t = 2 sin^2(t/2)``,
    ``sin_cos``), each exact to rounding as t -> 0 with a guarded division: no small-angle
    series is needed.
    """
    theta = np.sqrt(x * x + y * y + z * z)
    nonzero = theta > 0
    inv = 1.0 / np.where(nonzero, theta, 1.0)
    half, half_cos, _ = sin_cos(0.5 * theta)
    a = np.where(nonzero, 2.0 * half * half_cos * inv, 1.0)
    hb = half * inv
    b = np.where(nonzero, 2.0 * hb * hb, 0.5)
    c = 1.0 - 2.0 * half * half
    return c, a, b


def rodrigues(x, y, z):
    """Rotation matrices of rotation vectors by components: returns R (3, 3, ...)."""
    c, a, b = rotation_coefficients(x, y, z)
    ax, ay, az = a * x, a * y, a * z
    bx, by = b * x, b * y
    bxy, bxz, byz = bx * y, bx * z, by * z
    return np.stack([
        np.stack([c + bx * x, bxy - az, bxz + ay]),
        np.stack([bxy + az, c + by * y, byz - ax]),
        np.stack([bxz - ay, byz + ax, c + b * z * z]),
    ])


def rotate(w, v):
    """``exp(hat w) v`` without forming the matrix: w, v are (x, y, z) component tuples."""
    wx, wy, wz = w
    vx, vy, vz = v
    c, a, b = rotation_coefficients(wx, wy, wz)
    dot = wx * vx + wy * vy + wz * vz
    dot *= b
    return (
        c * vx + a * (wy * vz - wz * vy) + dot * wx,
        c * vy + a * (wz * vx - wx * vz) + dot * wy,
        c * vz + a * (wx * vy - wy * vx) + dot * wz,
    )


# ------------------------------------------------------------------------------ quaternions

def quaternion_product(p, q):
    """Hamilton products ``p q`` of quaternions (4, ...) each, broadcasting."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return np.stack([pw * qw - px * qx - py * qy - pz * qz,
                     pw * qx + px * qw + py * qz - pz * qy,
                     pw * qy - px * qz + py * qw + pz * qx,
                     pw * qz + px * qy - py * qx + pz * qw])


def quaternion_matrix(q, out=None):
    """Rotation matrices (3, 3, ...) of unit quaternions (4, ...), into ``out`` when given
    (an array of that shape and q's dtype, reused by per-frame callers).

    The matrix is quadratic in q, so q and -q give the same rotation and a quaternion that is
    unit only up to rounding gives a rotation to the same rounding.
    """
    sq = q * q
    twice = q + q
    wv = q[0] * twice[1:]  # 2 w (x, y, z)
    cyc = q[1:] * twice[_NEXT]  # 2 (xy, yz, zx)
    ww, xx, yy, zz = sq
    R = np.empty((3, 3) + q.shape[1:], dtype=q.dtype) if out is None else out
    a, b = ww - zz, xx - yy
    np.add(a, b, out=R[0, 0, ...])
    np.subtract(a, b, out=R[1, 1, ...])
    np.subtract(ww + zz, xx + yy, out=R[2, 2, ...])
    np.subtract(cyc[0], wv[2], out=R[0, 1, ...])
    np.add(cyc[0], wv[2], out=R[1, 0, ...])
    np.subtract(cyc[1], wv[0], out=R[1, 2, ...])
    np.add(cyc[1], wv[0], out=R[2, 1, ...])
    np.subtract(cyc[2], wv[1], out=R[2, 0, ...])
    np.add(cyc[2], wv[1], out=R[0, 2, ...])
    return R


# ------------------------------------------------------------------- symmetric exponential

def _expm1_ratio(x):
    """expm1(x) / x, 1 at 0."""
    safe = np.where(x == 0.0, 1.0, x)
    return np.where(x == 0.0, 1.0, np.expm1(safe) / safe)


def _traceless_exp_coefficients(Z):
    """``(l1, e1, c1, c2)`` with ``exp Z = e1 I + c1 B + c2 B^2``, ``B = Z - l1 I``, for
    traceless symmetric Z given by its six entries.

    The eigenvalues come in closed form (the trigonometric solution of the characteristic
    cubic ``l^3 - j2 l - j3``), then the Newton form of the polynomial interpolating exp at
    them. Its divided differences are written through expm1, so equal or close eigenvalues lose
    nothing: an eigenvalue error e only perturbs the result by O(e^2), and no
    eigendecomposition is needed (numpy's batched ``eigh`` made a 200k-face frame 350 ms).
    """
    a00, a11, a22, m01, m02, m12 = Z
    j2 = 0.5 * (a00 * a00 + a11 * a11 + a22 * a22) + m01 * m01 + m02 * m02 + m12 * m12
    j3 = (a00 * (a11 * a22 - m12 * m12) - m01 * (m01 * a22 - m12 * m02)
          + m02 * (m01 * m12 - a11 * m02))
    r = np.sqrt(j2 / 3.0)
    r3 = r * r * r
    positive = r3 > 0.0
    q = np.where(positive, j3 / (2.0 * np.where(positive, r3, 1.0)), 0.0)
    # l1 = 2 r cos(g), l3 = 2 r cos(g + 2 pi / 3) for g = arccos(q) / 3 in [0, pi / 3],
    # both from one tangent (``sin_cos``); the two terms of l3 have one sign, so nothing
    # cancels.
    sin_g, cos_g, _ = sin_cos(np.arccos(np.clip(q, -1.0, 1.0)) / 3.0)
    l1 = 2.0 * r * cos_g
    l3 = -r * (cos_g + _SQRT3 * sin_g)
    l2 = -l1 - l3
    e2 = np.exp(l2)
    g12 = l1 - l2
    d12 = e2 * _expm1_ratio(g12)
    d23 = np.exp(l3) * _expm1_ratio(l2 - l3)
    spread = l1 - l3
    tight = spread < 1e-5
    c2 = np.where(tight, 0.5 * e2, (d12 - d23) / np.where(tight, 1.0, spread))
    e1 = e2 + g12 * d12
    c1 = d12 + c2 * g12
    return l1, e1, c1, c2


def _split_trace(Y):
    """Symmetric entries (6, ...) -> (mean eigenvalue s, traceless entries of Y - s I)."""
    s = (Y[0] + Y[1] + Y[2]) / 3.0
    return s, (Y[0] - s, Y[1] - s, Y[2] - s, Y[3], Y[4], Y[5])


def sym_apply(Y, v):
    """``Y v`` for symmetric Y (six entries) and vectors v (x, y, z)."""
    a00, a11, a22, m01, m02, m12 = Y
    vx, vy, vz = v
    return (a00 * vx + m01 * vy + m02 * vz,
            m01 * vx + a11 * vy + m12 * vz,
            m02 * vx + m12 * vy + a22 * vz)


def traceless_exp_apply(Z, v):
    """``exp(Z) v`` for traceless symmetric Z (six entries) and vectors v (x, y, z): the
    exponential is never formed, two products ``B v`` and ``B (B v)`` apply it."""
    l1, e1, c1, c2 = _traceless_exp_coefficients(Z)
    B = (Z[0] - l1, Z[1] - l1, Z[2] - l1, Z[3], Z[4], Z[5])
    u = sym_apply(B, v)
    w = sym_apply(B, u)
    return tuple(e1 * vi + c1 * ui + c2 * wi for vi, ui, wi in zip(v, u, w))


def sym_exp(Y):
    """``exp(Y)`` of symmetric matrices given and returned as six entries (6, ...)."""
    s, Z = _split_trace(Y)
    l1, e1, c1, c2 = _traceless_exp_coefficients(Z)
    B = (Z[0] - l1, Z[1] - l1, Z[2] - l1, Z[3], Z[4], Z[5])
    full = [[B[SYM_INDEX[i][j]] for j in range(3)] for i in range(3)]
    scale = np.exp(s)
    out = np.empty(np.shape(Y), dtype=np.result_type(Y[0], l1))
    for r, (i, j) in enumerate(SYM_PAIRS):
        square = full[i][0] * full[0][j] + full[i][1] * full[1][j] + full[i][2] * full[2][j]
        entry = c1 * full[i][j] + c2 * square
        if i == j:
            entry = entry + e1
        out[r] = scale * entry
    return out


def sym_full(Y):
    """Full matrices (3, 3, ...) of six symmetric entries (6, ...)."""
    return np.stack([np.stack([Y[SYM_INDEX[i][j]] for j in range(3)]) for i in range(3)])
