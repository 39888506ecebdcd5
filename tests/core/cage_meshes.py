"""Generated cages and point sets for the cage tests (numpy only, never ``core``), and the
error measure they share.

Cages are closed and outward-oriented: ``V (n, 3) float64``, ``F (m, 3) int64``. Random maps
draw from the generator they are given.
"""

import numpy as np

from sampling import random_orthogonal


def box_cage(n=4, size=(1.0, 1.0, 1.0)):
    """Closed box [-1, 1]^3 (scaled by ``size``) with an n x n grid on each side, split into
    outward-oriented triangles: 12 n^2 faces."""
    verts, index, faces = [], {}, []

    def vid(p):
        key = tuple(np.round(p, 12))
        if key not in index:
            index[key] = len(verts)
            verts.append(p)
        return index[key]

    grid = np.linspace(-1.0, 1.0, n + 1)
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for sign in (-1.0, 1.0):
            for i in range(n):
                for j in range(n):
                    quad = []
                    for a, b in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)):
                        p = np.zeros(3)
                        p[axis], p[u], p[v] = sign, grid[a], grid[b]
                        quad.append(vid(p))
                    if sign < 0:
                        quad = quad[::-1]
                    faces += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    return np.array(verts) * np.asarray(size), np.array(faces, dtype=np.int64)


def icosphere(levels=2):
    """Unit icosphere: (vertices, faces), 10 * 4^levels + 2 vertices."""
    t = (1.0 + 5.0 ** 0.5) / 2.0
    V = [[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t], [0, -1, -t],
         [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]]
    F = [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4],
         [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8],
         [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]]
    V = [np.array(v, dtype=float) / np.linalg.norm(v) for v in V]

    def midpoint(mid, a, b):
        key = (min(a, b), max(a, b))
        if key not in mid:
            p = V[a] + V[b]
            mid[key] = len(V)
            V.append(p / np.linalg.norm(p))
        return mid[key]

    for _ in range(levels):
        mid, out = {}, []
        for a, b, c in F:
            ab, bc, ca = midpoint(mid, a, b), midpoint(mid, b, c), midpoint(mid, c, a)
            out += [[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]
        F = out
    return np.array(V), np.array(F, dtype=np.int64)


def rel_err(actual, expected):
    assert np.all(np.isfinite(actual))
    size = np.linalg.norm(np.ptp(expected, axis=0))
    return float(np.abs(actual - expected).max() / size)


def random_affine(rng, stretch=2.0):
    """A random affine map with det > 0 that is far from a similarity: singular values
    spread by the factor ``stretch`` on each side of 1, rotations on either side."""
    sigma = np.array([stretch, 1.0, 1.0 / stretch]) * rng.uniform(0.7, 1.4)
    A = random_orthogonal(rng, (), 3) @ np.diag(sigma) @ random_orthogonal(rng, (), 3).T
    return A, rng.normal(size=3) * 2.0


def column_cage():
    """A tall box cage 1 x 1 x 3 (192 faces) around a squashed icosphere of 642 points."""
    V, F = box_cage(4, (0.5, 0.5, 1.5))
    P, PF = icosphere(3)
    return V, F, P * [0.4, 0.4, 1.3], PF


def twist(V, degrees, height=1.5):
    """Twist about z, 0 at z = -height and ``degrees`` at z = +height."""
    a = np.radians(degrees) * (V[:, 2] + height) / (2.0 * height)
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * V[:, 0] - s * V[:, 1], s * V[:, 0] + c * V[:, 1], V[:, 2]], axis=1)


def arc(V, degrees, height=1.5):
    """Bend a column along z into a circular arc of total turn ``degrees`` (axis lengths
    are kept along the centre line)."""
    theta = np.radians(degrees) * (V[:, 2] + height) / (2.0 * height)
    R = 2.0 * height / np.radians(degrees)
    r = R - V[:, 0]
    return np.stack([R - r * np.cos(theta), V[:, 1], r * np.sin(theta) - height], axis=1)
