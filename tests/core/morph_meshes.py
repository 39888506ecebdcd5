"""Deterministic mesh generators for the morph tests (numpy only, never ``core``).

Every generator returns ``V (n, 3) float64`` and ``F (m, 3) int64`` (or a list of polygons
for ``fan_triangulate``); nothing here draws random numbers, so a mesh is the same on every
run and every machine. Orientation: planar meshes face +z, closed meshes face outward.
"""

import numpy as np


def fan_triangulate(polygons):
    """Triangles of polygons given as sequences of vertex indices (quads, n-gons), each
    polygon split into a fan from its first corner, keeping its winding; (m, 3) int64."""
    tris = []
    for poly in polygons:
        poly = [int(i) for i in poly]
        if len(poly) < 3:
            raise ValueError("a polygon needs at least three corners")
        for a, b in zip(poly[1:-1], poly[2:]):
            tris.append((poly[0], a, b))
    return np.asarray(tris, dtype=np.int64).reshape(-1, 3)


def grid_quads(nx, ny):
    """Quads of an (nx + 1) x (ny + 1) vertex lattice numbered ``i * (ny + 1) + j``
    (i along x, j along y), counter-clockwise seen from +z; a list of 4-tuples."""
    def vid(i, j):
        return i * (ny + 1) + j

    return [(vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1))
            for i in range(nx) for j in range(ny)]


def grid(nx, ny, size_x=1.0, size_y=1.0, origin=(0.0, 0.0, 0.0), alternate=False):
    """A flat rectangle in the XY plane, split into ``nx * ny`` quads of two triangles each.

    The rectangle spans ``origin + [0, size_x] x [0, size_y]``; vertex (i, j) has index
    ``i * (ny + 1) + j``. With ``alternate`` the quad diagonals alternate in a checkerboard
    (no preferred direction), otherwise every quad is cut from its first to its third corner.
    Normals point to +z.
    """
    i, j = np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij")
    V = np.stack([size_x * i.ravel() / nx, size_y * j.ravel() / ny,
                  np.zeros(i.size)], axis=1) + np.asarray(origin, dtype=np.float64)
    tris = []
    for q, (a, b, c, d) in enumerate(grid_quads(nx, ny)):
        qi, qj = divmod(q, ny)
        if alternate and (qi + qj) % 2:
            tris += [(a, b, d), (b, c, d)]
        else:
            tris += [(a, b, c), (a, c, d)]
    return V, np.asarray(tris, dtype=np.int64)


def strip(length=20.0, width=1.0, nx=40, ny=2):
    """The reference strip: ``[0, length] x [-width/2, width/2]`` in the XY plane, nx x ny
    quads (default 40 x 2 = 160 triangles), checkerboard diagonals."""
    return grid(nx, ny, length, width, origin=(0.0, -0.5 * width, 0.0), alternate=True)


def bend(V, theta, length):
    """Bend the x axis ``[0, length]`` onto a circular arc of total turn ``theta`` (radians)
    in the XY plane, keeping the length of the x axis (the centre line) and placing every
    cross-section ``x = const`` perpendicular to the arc; z passes through unchanged.

    A point (x, y, z) goes to ``((r - y) sin phi, r - (r - y) cos phi, z)`` with
    ``phi = theta x / length`` and ``r = length / theta``: the face at arc position phi is
    turned by phi, so faces at the far end turn by the whole ``theta`` (in the plane, the
    arc may overlap itself past 360 deg; the map stays orientation-preserving for |y| < r).
    """
    V = np.asarray(V, dtype=np.float64)
    if theta == 0:
        return V.copy()
    r = length / theta
    phi = theta * V[:, 0] / length
    out = np.empty_like(V)
    out[:, 0] = (r - V[:, 1]) * np.sin(phi)
    out[:, 1] = r - (r - V[:, 1]) * np.cos(phi)
    out[:, 2] = V[:, 2]
    return out


def bend_segments(V, segments, start_angle=0.0):
    """Bend the x axis onto a chain of circular arcs and straight pieces in the XY plane.

    ``segments`` is a sequence of ``(length, turn)`` pairs laid end to end from x = 0 (turn
    in radians, 0 for a straight piece); the centre line starts at the origin heading at
    ``start_angle``. Like ``bend``, every cross-section ``x = const`` is placed perpendicular
    to the curve and the centre line keeps its length, so the face at x turns by the
    heading there, ``phi(x)``, which is continuous and piecewise linear in x.
    """
    V = np.asarray(V, dtype=np.float64)
    x = V[:, 0]
    phi = np.full(len(V), float(start_angle))
    cx = np.zeros(len(V))
    cy = np.zeros(len(V))
    s0, heading, p = 0.0, float(start_angle), np.zeros(2)
    for k, (length, turn) in enumerate(segments):
        last = k == len(segments) - 1
        inside = (x >= s0) & ((x <= s0 + length) if last else (x < s0 + length))
        d = x[inside] - s0
        if turn == 0:
            phi[inside] = heading
            cx[inside] = p[0] + d * np.cos(heading)
            cy[inside] = p[1] + d * np.sin(heading)
            end = p + length * np.array([np.cos(heading), np.sin(heading)])
        else:
            kappa = turn / length
            a = heading + kappa * d
            phi[inside] = a
            cx[inside] = p[0] + (np.sin(a) - np.sin(heading)) / kappa
            cy[inside] = p[1] - (np.cos(a) - np.cos(heading)) / kappa
            b = heading + turn
            end = p + np.array([np.sin(b) - np.sin(heading),
                                np.cos(heading) - np.cos(b)]) / kappa
        s0, heading, p = s0 + length, heading + turn, end
    out = np.empty_like(V)
    out[:, 0] = cx - V[:, 1] * np.sin(phi)
    out[:, 1] = cy + V[:, 1] * np.cos(phi)
    out[:, 2] = V[:, 2]
    return out


def capped_tube(radius=0.5, length=4.0, around=16, along=24):
    """A closed cylinder along the x axis from 0 to ``length``: ``along + 1`` rings of
    ``around`` vertices, each end closed by a fan around a centre vertex; outward normals.

    Vertices: the rings first (ring k at x = k length / along), then the centres of the
    caps at x = 0 and x = length.
    """
    k, a = np.meshgrid(np.arange(along + 1), np.arange(around), indexing="ij")
    angle = 2.0 * np.pi * a.ravel() / around
    V = np.stack([length * k.ravel() / along, radius * np.cos(angle),
                  radius * np.sin(angle)], axis=1)
    start, end = len(V), len(V) + 1
    V = np.vstack([V, [[0.0, 0.0, 0.0], [length, 0.0, 0.0]]])

    def vid(ring, j):
        return ring * around + j % around

    tris = []
    for ring in range(along):
        for j in range(around):
            # The ring angle runs counter-clockwise about +x, so (j, j+1, next ring) has
            # its normal pointing away from the axis (the tests check volume > 0).
            a0, a1 = vid(ring, j), vid(ring, j + 1)
            b0, b1 = vid(ring + 1, j), vid(ring + 1, j + 1)
            tris += [(a0, a1, b1), (a0, b1, b0)]
    for j in range(around):
        tris.append((start, vid(0, j + 1), vid(0, j)))
        tris.append((end, vid(along, j), vid(along, j + 1)))
    return V, np.asarray(tris, dtype=np.int64)


def prism_polygons(sides=6, radius=1.0, height=1.0, origin=(0.0, 0.0, 0.0)):
    """A closed prism with two n-gon caps and quad sides, as polygons (outward winding):
    returns ``V (2 sides, 3)`` and a list of polygons (two n-gons, ``sides`` quads)."""
    angle = 2.0 * np.pi * np.arange(sides) / sides
    ring = np.stack([radius * np.cos(angle), radius * np.sin(angle), np.zeros(sides)], 1)
    V = np.vstack([ring, ring + [0.0, 0.0, height]]) + np.asarray(origin, dtype=np.float64)
    bottom = list(range(sides - 1, -1, -1))  # clockwise seen from above: faces down
    top = list(range(sides, 2 * sides))
    side_quads = [(j, (j + 1) % sides, sides + (j + 1) % sides, sides + j)
                  for j in range(sides)]
    return V, [bottom, top] + side_quads


def fin(origin=(0.0, 0.0, 0.0)):
    """A non-manifold fan: three triangles sharing the edge (0, 1) along z, their third
    corners spread at 0, 120 and 240 deg around it; ``V (5, 3)``, ``F (3, 3)``."""
    V = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    for angle in (0.0, 2.0 * np.pi / 3.0, 4.0 * np.pi / 3.0):
        V.append([np.cos(angle), np.sin(angle), 0.5])
    F = [(0, 1, 2), (0, 1, 3), (0, 1, 4)]
    return (np.asarray(V, dtype=np.float64) + np.asarray(origin, dtype=np.float64),
            np.asarray(F, dtype=np.int64))


def combine(*parts):
    """Concatenate meshes ``(V, F)`` into one vertex array, offsetting the face indices;
    returns ``V``, ``F`` and the vertex index ranges of the parts (a list of arrays)."""
    Vs, Fs, ranges, offset = [], [], [], 0
    for V, F in parts:
        V = np.asarray(V, dtype=np.float64).reshape(-1, 3)
        F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
        Vs.append(V)
        Fs.append(F + offset)
        ranges.append(np.arange(offset, offset + len(V)))
        offset += len(V)
    return np.vstack(Vs), np.vstack(Fs), ranges


def wave(V, amplitude=0.3, wavelength=2.0):
    """A smooth non-rigid deformation: z lifted by a sine of x, y scaled along x; the same
    vertices, different shape (stretch, bend and shear together)."""
    V = np.asarray(V, dtype=np.float64)
    out = V.copy()
    k = 2.0 * np.pi / wavelength
    out[:, 2] += amplitude * np.sin(k * V[:, 0]) * (1.0 + 0.5 * V[:, 1])
    out[:, 1] *= 1.0 + 0.2 * np.cos(0.5 * k * V[:, 0])
    return out


def slit_sheet(cells=24, rows=12, gap=1e-3, opening=40.0, jaw=0.0, jitter=3.0):
    """A sheet with a mouth-like slit of sliver faces, and its target with the slit open.

    A (cells x 2 rows) grid over [-1, 1] x [-1, 1] whose middle row of quads is squeezed to
    ``gap`` times the cell height: a band of sliver triangles like the mouth slit of a
    scanned face. In the target the middle third of the band opens into a lens (the lips move
    apart until the slit is ``opening`` times as tall at its centre, the rows around follow),
    the corners stay, and near the corners the lips sit a little lower or higher from one
    vertex to the next (by a few gaps, as a scan's would), which turns some corner slivers
    over: their maps read as half turns about axes in the sheet.

    Returns ``(V, T, F)`` with the sheet in the XY plane; deterministic.
    """
    cell = 2.0 / rows
    ys = np.concatenate([np.linspace(-1.0, -0.5 * gap * cell, rows // 2),
                         np.linspace(0.5 * gap * cell, 1.0, rows // 2)])
    xs = np.linspace(-1.0, 1.0, cells + 1)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    V = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], axis=1)
    ny = len(ys) - 1
    F = fan_triangulate([(i * (ny + 1) + j, (i + 1) * (ny + 1) + j,
                          (i + 1) * (ny + 1) + j + 1, i * (ny + 1) + j + 1)
                         for i in range(cells) for j in range(ny)])
    x, y = V[:, 0], V[:, 1]
    lens = np.clip(1.0 - (x / 0.35) ** 2, 0.0, None)  # the open part of the mouth
    half_gap = 0.5 * gap * cell
    lift = (opening - 1.0) * half_gap * lens * np.exp(-np.abs(y) / (0.2 * cell))
    T = V.copy()
    T[:, 1] += np.sign(y) * lift
    lip = np.abs(np.abs(y) - half_gap) < 1e-12
    corner = lip & (np.abs(x) > 0.6)
    column = np.round((x + 1.0) / 2.0 * cells).astype(np.int64)
    T[corner, 1] -= (np.sign(y[corner]) * np.where(column[corner] % 2 == 0, jitter, -1.0)
                     * half_gap)
    # The jaw: the lower half turns about the slit's line by ``jaw`` radians, fading out
    # towards the corners.
    below = y < 0
    turn = jaw * np.clip(1.0 - (x / 0.6) ** 2, 0.0, None)[below]
    yy, zz = T[below, 1], T[below, 2]
    T[below, 1], T[below, 2] = yy * np.cos(turn) - zz * np.sin(turn), yy * np.sin(turn) + zz * np.cos(turn)
    T[:, 2] += 0.05 * np.cos(2.0 * x) * np.cos(1.5 * y)  # a gentle bulge, as a face has
    return V, T, F


def pupil_disc(around=24, dilation=1.5):
    """An eye's iris and pupil as a flat disc of rings, and its target with the pupil
    collapsed.

    Rings at radii 1.0 (the iris's rim), 0.8, 0.6, 0.4 (the pupil's edge), 0.3, 0.2, 0.1 and
    the centre. In the target the iris rings widen by ``dilation`` towards the rim and every
    ring inside the pupil shrinks onto the centre (as a production rig's PupilDilate shape
    does): the pupil's faces lose all area and its edges all length. Returns ``(V, T, F)``;
    deterministic.
    """
    radii = np.array([1.0, 0.8, 0.6, 0.4, 0.3, 0.2, 0.1])
    target_radii = np.array([1.0, 1.0 - 0.2 / dilation, 1.0 - 0.4 / dilation,
                             1.0 - 0.6 / dilation, 0.0, 0.0, 0.0])
    angle = np.arange(around) * (2.0 * np.pi / around)
    ring = np.stack([np.cos(angle), np.sin(angle), np.zeros(around)], axis=1)
    V = np.concatenate([(r * ring) for r in radii] + [np.zeros((1, 3))])
    T = np.concatenate([(r * ring) for r in target_radii] + [np.zeros((1, 3))])
    quads = [(k * around + j, k * around + (j + 1) % around,
              (k + 1) * around + (j + 1) % around, (k + 1) * around + j)
             for k in range(len(radii) - 1) for j in range(around)]
    centre = len(radii) * around
    inner = (len(radii) - 1) * around
    fans = [(inner + j, inner + (j + 1) % around, centre) for j in range(around)]
    F = fan_triangulate(quads + fans)
    F = F[:, ::-1].copy()  # rings run inwards: flip so the disc faces +z
    return V, T, F


def swirl_tube(amplitude=2.6):
    """A closed tube (capped, along z) and its target turned by a rotation field whose axis
    swings from x to y and back along the tube, up to ``amplitude`` radians: parts of one
    body turning about very different axes, as a collapsing or tumbling character's do. The
    twist about any one axis is ill-conditioned for faces turning about a perpendicular one.
    Returns ``(V, T, F)``; deterministic."""
    V, F = capped_tube(radius=0.5, length=4.0, around=24, along=48)
    z = V[:, 2] / 2.0
    omega = np.zeros_like(V)
    omega[:, 1] = amplitude * np.sin(1.5 * z)
    omega[:, 0] = 0.8 * amplitude * np.cos(1.5 * z)
    theta = np.linalg.norm(omega, axis=1, keepdims=True)
    u = omega / np.where(theta > 0, theta, 1.0)
    c, s = np.cos(theta), np.sin(theta)
    T = V * c + np.cross(u, V) * s + u * np.sum(u * V, axis=1, keepdims=True) * (1.0 - c)
    return V, T, F
