"""Generated meshes and poses, numpy only: every scene of the demo and the benchmarks."""

import math

import numpy as np

# ----------------------------------------------------------------------------- boxes and cages

def box_cage(half, grid):
    """Closed box of half extents ``half`` with a ``grid`` (nx, ny, nz) of quads on its sides,
    outward: vertices (n, 3) in order of first use, and quads (m, 4)."""
    points, flip = [], []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        i, j = np.meshgrid(np.arange(grid[u]), np.arange(grid[v]), indexing="ij")
        for sign in (-1.0, 1.0):
            p = np.zeros(i.shape + (4, 3))
            p[..., axis] = sign
            for k, (a, b) in enumerate(((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1))):
                p[..., k, u], p[..., k, v] = -1.0 + 2.0 * a / grid[u], -1.0 + 2.0 * b / grid[v]
            points.append(p.reshape(-1, 3))
            flip += [sign < 0] * i.size
    P = np.concatenate(points)
    _, first, inverse = np.unique(np.round(P, 9), axis=0, return_index=True,
                                  return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    quads = rank[inverse.reshape(-1)].reshape(-1, 4)
    quads[flip] = quads[flip][:, ::-1]
    return P[first[order]] * half, quads


def triangles(quads, interleave=True):
    """The quads (a, b, c, d) as triangles (a, b, c), (a, c, d): per quad, or (interleave
    False) all first triangles, then all second ones."""
    q = np.asarray(quads)
    tris = np.stack([q[:, [0, 1, 2]], q[:, [0, 2, 3]]], axis=int(interleave))
    return tris.reshape(-1, 3).astype(np.int64)


def grid_quads(rows, cols, closed=True):
    """Quads of a (rows, cols) vertex grid, rows along, columns around (wrapped when closed)."""
    i = np.arange(rows - 1)[:, None]
    j = np.arange(cols if closed else cols - 1)[None, :]
    a, b = i * cols + j, i * cols + (j + 1) % cols
    return np.stack([a, b, b + cols, a + cols], axis=-1).reshape(-1, 4)


def cage_pose(V, amount):
    """The benchmark cage twisted about its long axis (z) and bent along x."""
    x, y, z = V.T
    c, s = np.cos(0.5 * amount * z), np.sin(0.5 * amount * z)
    return np.stack([c * x - s * y + 0.2 * amount * z * z, s * x + c * y, z], axis=1)


def wavy_ellipsoid(rings=317, segments=316):
    """The benchmark's points inside its cage: a wavy ellipsoid surface, (rings * segments, 3);
    ``grid_quads(rings, segments)`` are its faces."""
    theta = np.linspace(0.02, np.pi - 0.02, rings)[:, None]
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)[None, :]
    r = 1.0 + 0.05 * np.sin(5 * phi) * np.sin(3 * theta)
    return np.stack([r * np.sin(theta) * np.cos(phi), 0.8 * r * np.sin(theta) * np.sin(phi),
                     1.35 * r * np.cos(theta)], axis=-1).reshape(-1, 3)


def box_bar(length=8.0, width=1.0, cells=54):
    """Closed triangulated box bar along x from 0 to ``length``, ``cells`` edges per width:
    six grid sides welded at their borders (cells=54: 99,146 vertices)."""
    h = width / cells
    nx = round(length / h)
    half = 0.5 * width
    X, Y, Z = np.eye(3) * h
    sides = []
    for origin, du, dv, nu, nv in (
            ((0, -half, -half), X, Y, nx, cells), ((0, -half, half), Y, X, cells, nx),
            ((0, -half, -half), Z, X, cells, nx), ((0, half, -half), X, Z, nx, cells),
            ((0, -half, -half), Y, Z, cells, cells),
            ((length, -half, -half), Z, Y, cells, cells)):
        u, v = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
        sides.append(np.asarray(origin, float) + u[..., None] * du + v[..., None] * dv)
    V, F, offset = [], [], 0
    for P in sides:
        quads = grid_quads(P.shape[0], P.shape[1], closed=False)
        V.append(P.reshape(-1, 3))
        F.append(triangles(quads[:, [0, 3, 2, 1]], interleave=False) + offset)
        offset += len(V[-1])
    V, F = np.concatenate(V), np.concatenate(F)
    key = np.round((V - V.min(axis=0)) / h).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return V[first], inverse.reshape(-1)[F].astype(np.int64)


def bend_map(length, degrees):
    """4x4 map turning the far end of a bar along x by ``degrees`` about z and carrying it to
    where a circular arc of the bar puts it."""
    turn = math.radians(degrees)
    c, s = math.cos(turn), math.sin(turn)
    M = np.eye(4)
    M[:2, :2] = [[c, -s], [s, c]]
    end = arc_end(length, turn)
    M[:3, 3] = end - M[:3, :3] @ (length, 0.0, 0.0)
    return M


def arc_end(length, turn):
    """Where a bar of ``length`` along x ends when bent into an arc turning ``turn`` radians."""
    if turn == 0.0:
        return np.array([length, 0.0, 0.0])
    r = length / turn
    return np.array([r * math.sin(turn), r * (1.0 - math.cos(turn)), 0.0])


def quad_bar(width=0.5, length=8.0, across=4, along=64):
    """Closed box bar along x from 0 to ``length`` made of quads: rings, and a grid on each
    cap. Returns vertices (n, 3), quads, ring indices (along + 1, 4 across) and the side of
    each quad: 0 the y sides, 1 the z sides, 2 the caps."""
    n = across
    t = np.linspace(-0.5 * width, 0.5 * width, n + 1)
    # Counter-clockwise (y, z) around the x axis from the (-y, -z) corner, as grid indices.
    s, o = np.arange(n), np.zeros(n, dtype=int)
    ij = np.concatenate([np.column_stack(c) for c in ((s, o), (o + n, s), (n - s, o + n),
                                                       (o, n - s))])
    k = len(ij)
    V = [np.column_stack([np.full(k, x), t[ij]]) for x in np.linspace(0.0, length, along + 1)]
    rings = np.arange((along + 1) * k).reshape(along + 1, k)
    quads = [tuple(q) for q in grid_quads(along + 1, k)]
    side = list(np.tile(np.repeat([1, 0, 1, 0], n), along))  # bottom, +y, top, -y edges
    count = (along + 1) * k
    for ring_row, x, flip in ((0, 0.0, True), (along, length, False)):
        grid = {tuple(g): rings[ring_row, j] for j, g in enumerate(ij)}
        for i in range(1, n):
            for j in range(1, n):
                grid[(i, j)] = count
                count += 1
                V.append(np.array([[x, t[i], t[j]]]))
        for i in range(n):
            for j in range(n):
                q = (grid[(i, j)], grid[(i + 1, j)], grid[(i + 1, j + 1)], grid[(i, j + 1)])
                quads.append(q[::-1] if flip else q)  # outward normals
                side.append(2)
    return np.vstack(V), quads, rings, np.asarray(side)


# ----------------------------------------------------------------------------- tubes and strips

def tube_pair(ring=256, rows=391, radius=0.3, length=4.0, bend_deg=150.0, twist_deg=180.0):
    """An open tube along z (100,096 vertices) and the tube bent ``bend_deg`` about y and
    twisted ``twist_deg``: (source, target, triangles)."""
    th, z = np.meshgrid(np.arange(ring) * (2.0 * np.pi / ring),
                        np.linspace(-0.5 * length, 0.5 * length, rows))
    source = np.stack([radius * np.cos(th), radius * np.sin(th), z], axis=-1).reshape(-1, 3)
    faces = triangles(grid_quads(rows, ring), interleave=False)
    s = (source[:, 2] + 0.5 * length) / length
    twist = math.radians(twist_deg) * s
    x = source[:, 0] * np.cos(twist) - source[:, 1] * np.sin(twist)
    y = source[:, 0] * np.sin(twist) + source[:, 1] * np.cos(twist)
    R, phi = length / math.radians(bend_deg), s * math.radians(bend_deg)
    target = np.stack([R - (R - x) * np.cos(phi), y, (R - x) * np.sin(phi) - 0.5 * length], 1)
    return source, target, faces


def heading_curve(s, heading0, corners, ramp):
    """A plane curve by arc length ``s``: heading ``heading0`` turned by ``dphi`` uniformly over
    ``ramp`` around each corner ``(s_corner, dphi)``; its points (len(s), 2) and headings."""
    def heading(x):
        phi = np.full_like(x, heading0, dtype=np.float64)
        for sc, dphi in corners:
            phi += dphi * np.clip((x - (sc - 0.5 * ramp)) / ramp, 0.0, 1.0)
        return phi

    fine = np.linspace(0.0, float(s.max()), 8001)
    phi, step = heading(fine), np.diff(fine)
    cx = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(phi[1:]) + np.cos(phi[:-1])) * step)])
    cz = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(phi[1:]) + np.sin(phi[:-1])) * step)])
    return np.stack([np.interp(s, fine, cx), np.interp(s, fine, cz)], axis=1), heading(s)


def ring_tube(ring, length, segments):
    """Rings of the (y, z) points ``ring`` at x = 0 .. length, quads between them and a fan to
    a centre vertex at each end: vertices, polygons, ring indices (segments + 1, k), caps."""
    k = len(ring)
    xs = np.linspace(0.0, length, segments + 1)
    V = np.concatenate([np.column_stack([np.full(k, x), ring]) for x in xs])
    rings = np.arange((segments + 1) * k).reshape(segments + 1, k)
    start, end = len(V), len(V) + 1
    V = np.vstack([V, [[0.0, 0.0, 0.0], [length, 0.0, 0.0]]])
    polys = [tuple(q) for q in grid_quads(segments + 1, k)]
    for j in range(k):
        polys.append((start, rings[0, (j + 1) % k], rings[0, j]))
        polys.append((end, rings[-1, j], rings[-1, (j + 1) % k]))
    return V, polys, rings, (start, end)


def twisted_bar(length=4.0, width=0.8, depth=0.32, turn_deg=270.0, segments=48):
    """A box bar along x (centred) and the bar twisted about x; also the rings, the caps and
    which polygons lie on its two wide sides."""
    na, nb, a, b = 4, 2, 0.5 * width, 0.5 * depth
    ring = ([(-a + 2 * a * i / na, -b) for i in range(na)]
            + [(a, -b + 2 * b * i / nb) for i in range(nb)]
            + [(a - 2 * a * i / na, b) for i in range(na)]
            + [(-a, b - 2 * b * i / nb) for i in range(nb)])
    V, polys, rings, caps = ring_tube(np.array(ring), length, segments)
    k = len(ring)
    j = np.arange(len(polys)) % k
    wide = (np.arange(len(polys)) < segments * k) & ((j < na) | ((j >= na + nb)
                                                                 & (j < 2 * na + nb)))
    V[:, 0] -= 0.5 * length
    theta = math.radians(turn_deg) * (V[:, 0] + 0.5 * length) / length
    T = V.copy()
    T[:, 1] = np.cos(theta) * V[:, 1] - np.sin(theta) * V[:, 2]
    T[:, 2] = np.sin(theta) * V[:, 1] + np.cos(theta) * V[:, 2]
    return V, T, polys, rings, caps, wide


def bent_arm(length=4.0, radius=0.26, bend_deg=150.0, elbow_span=1.3, around=20, segments=56):
    """A capped tube along x and the tube bent ``bend_deg`` about y at a circular elbow
    ``elbow_span`` long in its middle."""
    angle = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    V, polys, rings, caps = ring_tube(np.column_stack([radius * np.cos(angle),
                                                       radius * np.sin(angle)]),
                                      length, segments)
    centre, phi = heading_curve(V[:, 0], 0.0, [(0.5 * length, math.radians(bend_deg))],
                                elbow_span)
    T = np.column_stack([centre[:, 0] - V[:, 2] * np.sin(phi), V[:, 1],
                         centre[:, 1] + V[:, 2] * np.cos(phi)])
    return V, T, polys, rings, caps


def v_and_n_strip(length=7.0, width=0.44, ramp=1.0, segments=96, across=2):
    """One planar strip (xz plane) laid along a V and along an N: the same vertices and
    triangles, the centre line by arc length."""
    S, W = (a.ravel() for a in np.meshgrid(np.linspace(0.0, length, segments + 1),
                                           np.linspace(-0.5 * width, 0.5 * width, across + 1),
                                           indexing="ij"))
    stroke = length / (2.0 + 1.0 / math.sin(math.radians(60.0)))  # N: up, diagonal, up
    shapes = []
    for heading0, corners in ((-60.0, [(0.5 * length, 120.0)]),
                              (90.0, [(stroke, -150.0), (length - stroke, 150.0)])):
        centre, phi = heading_curve(S, math.radians(heading0),
                                    [(s, math.radians(d)) for s, d in corners], ramp)
        shapes.append(np.column_stack([centre[:, 0] - W * np.sin(phi), np.zeros_like(S),
                                       centre[:, 1] + W * np.cos(phi)]))
    tris = triangles(grid_quads(segments + 1, across + 1, closed=False)[:, [0, 3, 2, 1]])
    return shapes[0], shapes[1], [tuple(t) for t in tris]


def section_areas(X, rings):
    """Vector area of every ring polygon (no plane needed), (rings,)."""
    P = X[rings]
    P = P - P.mean(axis=1, keepdims=True)
    return 0.5 * np.linalg.norm(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1), axis=1)


# ----------------------------------------------------------------------------- balls

def icosphere(subdivisions):
    """Unit icosphere: vertices (n, 3) and outward triangles (m, 3)."""
    g = 0.5 * (1.0 + math.sqrt(5.0))
    verts = [(-1, g, 0), (1, g, 0), (-1, -g, 0), (1, -g, 0), (0, -1, g), (0, 1, g), (0, -1, -g),
             (0, 1, -g), (g, 0, -1), (g, 0, 1), (-g, 0, -1), (-g, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    pts = [np.asarray(v, float) / np.linalg.norm(v) for v in verts]
    for _ in range(subdivisions):
        middle = {}

        def mid(a, b, middle=middle):
            key = (min(a, b), max(a, b))
            if key not in middle:
                p = pts[a] + pts[b]
                pts.append(p / np.linalg.norm(p))
                middle[key] = len(pts) - 1
            return middle[key]

        finer = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            finer += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = finer
    return np.array(pts), np.array(faces, dtype=np.int64)
