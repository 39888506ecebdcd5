"""Generated meshes and transforms for the edit tests (test_poisson.py, test_arap.py).

numpy and scipy's Rotation only, never ``core``; nothing here draws random numbers.
"""

from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation


class Bar(NamedTuple):
    """A closed bar along x from 0 to ``length`` with cross-section ``[-w/2, w/2]^2``.

    rings : (slices, 4 * cells) lateral vertex indices; row i is the cross-section at x[i],
        counter-clockwise about +x
    """

    V: np.ndarray
    F: np.ndarray
    rings: np.ndarray
    x: np.ndarray


def make_bar(length=12.0, width=0.4, cells=4, slices=97):
    """Subdivided box bar: ``cells`` edges per side of the cross-section, ``slices`` rings, grid
    end caps. Lateral quads alternate their diagonals so a twist has no preferred handedness."""
    k = cells
    step = width / k
    half = 0.5 * width
    r = np.arange(4 * k)
    side, t = r // k, r % k
    y = np.choose(side, [-half + t * step, np.full(4 * k, half), half - t * step,
                         np.full(4 * k, -half)])
    z = np.choose(side, [np.full(4 * k, -half), -half + t * step, np.full(4 * k, half),
                         half - t * step])
    x = np.linspace(0.0, length, slices)
    lateral = np.empty((slices, 4 * k, 3))
    lateral[..., 0] = x[:, None]
    lateral[..., 1] = y[None]
    lateral[..., 2] = z[None]
    rings = np.arange(slices * 4 * k).reshape(slices, 4 * k)

    i, j = np.meshgrid(np.arange(slices - 1), np.arange(4 * k), indexing="ij")
    a, b = rings[i, j].ravel(), rings[i + 1, j].ravel()
    c, d = rings[i + 1, (j + 1) % (4 * k)].ravel(), rings[i, (j + 1) % (4 * k)].ravel()
    even = ((i + j) % 2 == 0).ravel()[:, None]
    faces = [np.where(even, np.stack([a, d, c], 1), np.stack([a, d, b], 1)),
             np.where(even, np.stack([a, c, b], 1), np.stack([d, c, b], 1))]

    V = [lateral.reshape(-1, 3)]
    count = slices * 4 * k
    iy, iz = np.meshgrid(np.arange(k + 1), np.arange(k + 1), indexing="ij")
    on_ring = np.full((k + 1, k + 1), -1)
    for mask, value in ((iz == 0) & (iy < k), iy), ((iy == k) & (iz < k), k + iz), \
            ((iz == k) & (iy > 0), 3 * k - iy), ((iy == 0) & (iz > 0), 4 * k - iz):
        on_ring[mask] = value[mask]
    inner = on_ring < 0
    for end, x_end, flip in ((0, 0.0, True), (slices - 1, length, False)):
        grid = np.empty((k + 1, k + 1), dtype=np.int64)
        grid[~inner] = rings[end, on_ring[~inner]]
        grid[inner] = count + np.arange(inner.sum())
        count += int(inner.sum())
        V.append(np.stack([np.full(inner.sum(), x_end), -half + iy[inner] * step,
                           -half + iz[inner] * step], axis=1))
        p, q = grid[:-1, :-1].ravel(), grid[1:, :-1].ravel()
        s, u = grid[1:, 1:].ravel(), grid[:-1, 1:].ravel()
        tri = np.concatenate([np.stack([p, q, s], 1), np.stack([p, s, u], 1)])
        faces.append(tri[:, ::-1] if flip else tri)
    return Bar(np.concatenate(V), np.concatenate(faces).astype(np.int64), rings, x)


def make_cube(center, size=1.0):
    V = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], dtype=float)
    V = (V - 0.5) * size + np.asarray(center, dtype=float)
    F = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return V, F


def ring_areas(positions, rings):
    """Area of each cross-section polygon (norm of its vector area), (slices,)."""
    P = positions[rings]
    return 0.5 * np.linalg.norm(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1), axis=1)


def ends(bar, length_fraction=0.0):
    """Anchor = the x = 0 end (cap and first ring), handle = the far end."""
    x = bar.V[:, 0]
    L = bar.x[-1]
    tol = 1e-9 + length_fraction * L
    return np.flatnonzero(x <= tol), np.flatnonzero(x >= L - tol)


def affine(R=None, translation=(0.0, 0.0, 0.0), center=(0.0, 0.0, 0.0)):
    """4x4 map ``x -> R (x - center) + center + translation`` (R = I when None)."""
    R = np.eye(3) if R is None else np.asarray(R, dtype=float)
    center = np.asarray(center, dtype=float)
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = center - R @ center + np.asarray(translation, dtype=float)
    return M


def rotvec(v):
    return Rotation.from_rotvec(v).as_matrix()


def apply(M, P):
    return P @ M[:3, :3].T + M[:3, 3]


def bend_transform(bar, degrees=90.0):
    """The far end turned about z and carried to where an arc of the bar's length puts it."""
    L = bar.x[-1]
    turn = np.radians(degrees)
    radius = L / turn
    end = np.array([L, 0.0, 0.0])
    target = np.array([radius * np.sin(turn), radius * (1.0 - np.cos(turn)), 0.0])
    return affine(rotvec([0.0, 0.0, turn]), target - end, end)


def ring_turns(P, bar):
    """Twist angle of every cross-section about x (radians), unwrapped along the bar."""
    rel = P[bar.rings[:, 0]] - P[bar.rings].mean(axis=1)
    rest = bar.V[bar.rings[:, 0]] - bar.V[bar.rings].mean(axis=1)
    angle = np.arctan2(rel[:, 2], rel[:, 1]) - np.arctan2(rest[:, 2], rest[:, 1])
    return np.unwrap(angle)


def assert_twisted(P, bar, end_turn, min_area):
    """The bar P twists by ``end_turn`` radians at its far end (to 1e-6), the twist growing
    along the bar, and every cross-section keeps at least ``min_area`` of its rest area;
    returns the ring turns."""
    turns = ring_turns(P, bar)
    assert abs(turns[-1] - end_turn) <= 1e-6, (turns[-1], end_turn)
    assert np.all(np.diff(turns) > 0.0), "the twist does not progress along the bar"
    area = ring_areas(P, bar.rings) / ring_areas(bar.V, bar.rings)
    assert area.min() >= min_area, area.min()
    return turns


def make_cylinder(radius=0.5, height=4.0, sides=24, slices=41):
    """Closed cylinder along z from 0 to ``height``: ``slices`` rings of ``sides`` vertices, fan
    caps about a centre vertex each, faces outward. Returns ``(V, F)``."""
    angle = 2.0 * np.pi * np.arange(sides) / sides
    z = np.linspace(0.0, height, slices)
    ring = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
    V = np.concatenate([np.column_stack([np.tile(ring, (slices, 1)), np.repeat(z, sides)]),
                        [[0.0, 0.0, 0.0], [0.0, 0.0, height]]])
    idx = np.arange(slices * sides).reshape(slices, sides)
    a, b = idx[:-1].ravel(), idx[:-1, np.r_[1:sides, 0]].ravel()
    c, d = idx[1:, np.r_[1:sides, 0]].ravel(), idx[1:].ravel()
    bottom, top = slices * sides, slices * sides + 1
    j = np.arange(sides)
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1),
                        np.stack([np.full(sides, bottom), idx[0, (j + 1) % sides], idx[0, j]], 1),
                        np.stack([np.full(sides, top), idx[-1, j], idx[-1, (j + 1) % sides]], 1)])
    return V, F.astype(np.int64)
