"""`make demo`, cage deformation: a bumpy ellipsoid inside a box cage; the cage bent, stretched
and twisted, each deformed by mean value, Green and log-exp cage coordinates, and the log-exp
stretch strength set to 0 on the top half of the cage.

Called from scripts/demo.py (``demo_cage.run(out_dir, ...)``) once the extension is registered;
``python scripts/demo_cage.py [--output out/demo]`` runs it alone. The mesh is an ellipsoid
(semi-axes 1.3, 0.75, 0.75; an icosphere subdivided 4 times, 2,562 vertices; 5 times, 10,242,
for the regions picture) with 24 round bumps painted a darker tone and its equator z = 0 as a
dark stripe, inside a closed box cage 3.0 x 1.8 x 1.8 (a 6 x 4 x 4 grid of quads on its sides,
130 vertices, 256 triangles). The cage is animated by one shape key per edit, value 0 at frame
1 and 1 at frame 25:

- bent: its long axis bent into an arc of 120 deg (both ends up 60 deg, the middle fibre keeps
  its length);
- stretched: 1.5 x along x and 1 / 1.5 x in z (volume kept);
- twisted: 180 deg about its long axis (the ends -90 and +90 deg).

Every mesh is bound with ``logexp.cage_bind`` at frame 1 (method Mean Value, Green or Log-Exp)
and follows its cage live; the deformed cage is drawn as a wireframe (a second object sharing
the cage's mesh, with a Wireframe modifier; the cage itself is not rendered).

Writes:

- cage_bend_stretch_twist.png: the 3 x 3 grid (edits by row, methods by column) at frame 25,
  each labelled with the median per-face stretch ``|log S|`` and the volume kept;
- cage_stretch_regions.png: the stretch edit with the log-exp method, seen from above, stretch
  strength 1 beside stretch strength 0 on the cage vertex group "Top half" (weights 1 above
  the middle, 0.5 on it; its faces drawn red); the "held" faces (see below) tinted yellow;
- cage_figures.json: per cell the per-face distortion (``core.poisson.face_distortion``: the
  stretch ``|log S|`` and its traceless part, the part the stretch strength scales) and the
  volume ratio; for the stretch edit, per method, the distortion in the held region (mesh
  faces whose vertices get their log-exp weights from strength-0 cage faces only), the free
  region (strength-1 faces only) and the top and bottom half of the mesh; the gap of the live
  result to ``core.cage`` and of the bake to the live result;
- logexp_cage_demo.blend and its point caches logexp_cage_*.pc2: every mesh baked with
  ``logexp.cage_bake`` (a Mesh Cache modifier), the cages keep their shape-key animation, so
  the file plays without the extension. It is reopened in a fresh Blender without the extension
  and replayed frame by frame against what was evaluated live here.
"""

import json
import math
import os
import sys
import time

import _demo_scene as S
import bpy
import numpy as np
from mathutils import Euler, Vector

PICTURE_GRID = "cage_bend_stretch_twist.png"
PICTURE_REGIONS = "cage_stretch_regions.png"
BLEND_NAME = "logexp_cage_demo.blend"
FIGURES_NAME = "cage_figures.json"
CACHE_PREFIX = "logexp_cage_"

SEMI_AXES = (1.3, 0.75, 0.75)  # the ellipsoid
SUBDIVISIONS = {"grid": 4, "regions": 5}  # icosphere levels: 2,562 and 10,242 vertices
SPOTS, SPOT_RADIUS, BUMP = 24, 0.2, 0.07  # round bumps: how many, their radius and height
RIDGE_SPOTS_X = (-0.36, 0.36)  # two of them on the top ridge
STRIPE_HALF_WIDTH = 0.055
CAGE_HALF = (1.5, 0.9, 0.9)  # the box cage, half extents
CAGE_GRID = (6, 4, 4)  # quads per side along x, y, z
BEND_DEG, STRETCH, TWIST_DEG = 120.0, 1.5, 180.0
TOP_GROUP = "Top half"

EDITS = (  # key, row label, shape key name
    ("bend", f"bent {BEND_DEG:.0f}°", "Bend"),
    ("stretch", "stretched", "Stretch"),
    ("twist", f"twisted {TWIST_DEG:.0f}°", "Twist"),
)
MVC_COLOUR = (0.55, 0.36, 0.72)
GREEN_COLOUR = S.SCREW
LOGEXP_COLOUR = S.LOGEXP
METHODS = (  # setting, key, column title, colour
    ("MVC", "mvc", "Mean value", MVC_COLOUR),
    ("GREEN", "green", "Green", GREEN_COLOUR),
    ("LOGEXP", "logexp", "Log-exp", LOGEXP_COLOUR),
)
WIRE = (0.50, 0.50, 0.53)
CAP_TINT = (0.98, 0.80, 0.42)  # the held cap's body faces in the regions picture
STRIPE = (0.16, 0.16, 0.18)
WIRE_REGION = (0.90, 0.12, 0.10)
WIRE_THICKNESS = 0.026
# The views (elevation, azimuth in degrees): orthographic, from the front (-y), raised and
# turned a little; the regions picture looks down on the top half.
VIEW_GRID = (15.0, -20.0)
VIEW_REGIONS = (58.0, -12.0)

# Held / free thresholds on the blended log-exp stretch strength of a point.
HELD_BELOW, FREE_ABOVE = 1e-6, 1.0 - 1e-6


# ============================================================================ geometry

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

        def mid(a, b):
            key = (a, b) if a < b else (b, a)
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


def _spread_points(X, count, seeds):
    """``count`` of the points X, spread out: farthest-point sampling from ``seeds`` (indices)."""
    chosen = list(seeds)
    d = np.min([np.linalg.norm(X - X[i], axis=1) for i in chosen], axis=0)
    while len(chosen) < count:
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(X - X[chosen[-1]], axis=1))
    return X[chosen]


def spotted_ellipsoid(subdivisions):
    """The mesh: an ellipsoid with round bumps (measured on the surface, so round at rest),
    two of them on the top ridge (where the regions picture holds the stretch).

    Returns vertices (n, 3), triangles (m, 3) and the material of each triangle (m,): 0 the
    body, 1 a bump, 3 the equator stripe (2 is left for ``_tint``)."""
    U, F = icosphere(subdivisions)
    X = U * SEMI_AXES
    normal = U / np.square(SEMI_AXES)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    seeds = [int(np.argmin(np.linalg.norm(X - [x, 0.0, SEMI_AXES[2]], axis=1)))
             for x in RIDGE_SPOTS_X]
    centres = _spread_points(X, SPOTS, seeds)
    d = np.linalg.norm(X[:, None, :] - centres[None, :, :], axis=2).min(axis=1)
    t = np.clip(d / SPOT_RADIUS, 0.0, 1.0)
    height = BUMP * (1.0 - t * t) ** 2  # a smooth cap, 0 at the spot's rim
    X = X + height[:, None] * normal
    on_spot = (d[F] < SPOT_RADIUS).mean(axis=1) > 0.5
    # The equator z = 0 as a dark stripe: a bend shows as an arc, a twist as a spiral.
    stripe = np.abs(X[F].mean(axis=1)[:, 2]) < STRIPE_HALF_WIDTH
    return X, F, np.where(stripe, 3, np.where(on_spot, 1, 0))


def box_cage(half=CAGE_HALF, grid=CAGE_GRID):
    """Closed box with a grid of quads on each side (outward): vertices (n, 3), quads."""
    verts, index, quads = [], {}, []

    def vid(p):
        key = tuple(np.round(p, 9))
        if key not in index:
            index[key] = len(verts)
            verts.append(p)
        return index[key]

    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        gu = np.linspace(-1.0, 1.0, grid[u] + 1)
        gv = np.linspace(-1.0, 1.0, grid[v] + 1)
        for sign in (-1.0, 1.0):
            for i in range(grid[u]):
                for j in range(grid[v]):
                    quad = []
                    for a, b in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)):
                        p = np.zeros(3)
                        p[axis], p[u], p[v] = sign, gu[a], gv[b]
                        quad.append(vid(p))
                    quads.append(tuple(quad[::-1]) if sign < 0 else tuple(quad))
    return np.array(verts) * half, quads


def bend(V, degrees=BEND_DEG):
    """The long axis (x) bent into an arc in the xz plane, centre of curvature above: the
    middle fibre (z = 0) keeps its length, the ends turn up by half the angle each."""
    length = 2.0 * CAGE_HALF[0]
    k = math.radians(degrees) / length
    radius = 1.0 / k
    x, y, z = V.T
    a = k * x
    return np.stack([(radius - z) * np.sin(a), y, radius - (radius - z) * np.cos(a)], axis=1)


def stretch(V, factor=STRETCH):
    return V * [factor, 1.0, 1.0 / factor]


def twist(V, degrees=TWIST_DEG):
    x, y, z = V.T
    a = math.radians(degrees) * x / (2.0 * CAGE_HALF[0])
    c, s = np.cos(a), np.sin(a)
    return np.stack([x, c * y - s * z, s * y + c * z], axis=1)


EDIT_MAPS = {"bend": bend, "stretch": stretch, "twist": twist}


def top_half_weights(V):
    """Weights of the cage vertex group "Top half": 1 above the middle, 0.5 on it."""
    z = V[:, 2]
    return np.where(z > 1e-9, 1.0, np.where(z > -1e-9, 0.5, 0.0))


# ============================================================================ measures

def traceless(d):
    """Norm of the traceless part of log S (what the stretch strength scales) per face."""
    return np.sqrt(np.maximum(d.stretch ** 2 - 3.0 * d.log_scale ** 2, 0.0))


def _summary(values):
    v = values[np.isfinite(values)]
    if not len(v):
        return {"faces": 0}
    return {"faces": int(len(v)), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def measure(poisson, mesh_core, rest, F, X):
    d = poisson.face_distortion(rest, F, X)
    return {
        "stretch_logS": _summary(d.stretch),
        "stretch_traceless": _summary(traceless(d)),
        "rotation_deg_median": float(np.degrees(np.nanmedian(d.angle))),
        "volume_ratio": float(mesh_core.volume(X, F) / mesh_core.volume(rest, F)),
        "flipped_faces": int(np.count_nonzero(~np.isfinite(d.stretch))),
    }


def region_measure(poisson, rest, F, X, masks):
    d = poisson.face_distortion(rest, F, X)
    t = traceless(d)
    return {name: {"stretch_logS": _summary(d.stretch[m]),
                   "stretch_traceless": _summary(t[m])} for name, m in masks.items()}


# ============================================================================ Blender side

class _Materials:
    """One material per colour: Workbench's "Material" colouring reads ``diffuse_color``."""

    def __init__(self):
        self.cache = {}

    def __call__(self, rgb):
        key = tuple(round(c, 4) for c in rgb)
        if key not in self.cache:
            mat = bpy.data.materials.new(f"cage demo {key}")
            mat.diffuse_color = S._rgba(rgb)
            mat.roughness = 0.55
            self.cache[key] = mat
        return self.cache[key]


def _mesh(name, V, polys, materials=(), material_index=None):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in V], [], [tuple(int(i) for i in p)
                                                              for p in polys])
    mesh.update()
    for mat in materials:
        mesh.materials.append(mat)
    if material_index is not None:
        mesh.polygons.foreach_set("material_index", np.asarray(material_index, np.int32))
    return mesh


def _spotted_object(name, coll, V, F, kind, colour, material, location):
    """The mesh; materials 0 body, 1 bumps, 2 the body tinted (see ``_tint``), 3 stripe."""
    mesh = _mesh(name, V, F, (material(S.fade(colour, 0.42)), material(colour),
                              material(CAP_TINT), material(STRIPE)), kind.astype(np.int32))
    mesh.shade_smooth()
    obj = S.add_object(name, mesh, coll, colour)
    obj.location = location
    return obj


def _tint(obj, faces, kind):
    """Body faces among ``faces`` (mask) drawn in the tint (bumps, stripe keep theirs)."""
    index = np.where((kind == 0) & faces, 2, kind).astype(np.int32)
    obj.data.polygons.foreach_set("material_index", index)
    obj.data.update()


def _cage_objects(name, coll, wire_coll, Vc, quads, key, edited, material, location,
                  region=None):
    """The cage (animated by shape key ``key``, hidden in renders) and its drawn wireframe:
    a second object on the same mesh with a Wireframe modifier. With ``region`` (per-vertex
    weights), that vertex group is added and its faces are drawn red."""
    index = None
    mats = [material(WIRE)]
    if region is not None:
        mats.append(material(WIRE_REGION))
        index = (region[np.asarray(quads)].min(axis=1) > 0.75).astype(np.int32)
    cage = S.add_object(name, _mesh(name, Vc, quads, mats, index), coll, WIRE)
    cage.location = location
    cage.display_type = "WIRE"
    cage.hide_render = True
    if region is not None:
        group = cage.vertex_groups.new(name=TOP_GROUP)
        for w in np.unique(region[region > 0]):
            group.add([int(i) for i in np.flatnonzero(region == w)], float(w), "REPLACE")
    cage.shape_key_add(name="Basis", from_mix=False)
    block = cage.shape_key_add(name=key, from_mix=False)
    block.points.foreach_set("co", np.ascontiguousarray(edited, np.float32).ravel())
    keys = cage.data.shape_keys
    for f, value in ((S.FRAME_START, 0.0), (S.FRAME_END, 1.0)):
        block.value = value
        block.keyframe_insert("value", frame=f)
    S.set_interpolation(keys, "LINEAR")
    wire = S.add_object(f"{name} (wireframe)", cage.data, wire_coll, WIRE)
    wire.location = location
    mod = wire.modifiers.new("Wireframe", "WIREFRAME")
    mod.thickness = WIRE_THICKNESS
    mod.use_even_offset = True
    mod.use_boundary = True
    return cage, wire


def _op(op, **kw):
    result = op(**kw)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{op.idname_py()}({kw}) returned {result}")


def _evaluated(obj):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.attributes["position"].data.foreach_get("vector", buf)
    finally:
        obj_eval.to_mesh_clear()
    return buf.reshape(-1, 3).astype(np.float64)


def _triangles(mesh):
    mesh.calc_loop_triangles()
    buf = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", buf)
    return buf.reshape(-1, 3).astype(np.int64)


def _bind(scene, obj, cage, method, region=False):
    s = obj.logexp_cage
    s.cage = cage
    s.method = method
    if region:
        s.stretch_group = TOP_GROUP
        s.stretch_strength = 0.0
    S.select_only(scene, [obj])
    t0 = time.perf_counter()
    _op(bpy.ops.logexp.cage_bind)
    return time.perf_counter() - t0


# ============================================================================ layout

def _view(view):
    """Camera rotation and its right, up and back axes (world) for (elevation, azimuth)."""
    elevation, azimuth = view
    rot = Euler((math.radians(90.0 - elevation), 0.0, math.radians(azimuth)), "XYZ")
    R = np.array(rot.to_matrix())
    return rot, R[:, 0], R[:, 1], R[:, 2]


def _camera(scene, coll, width, view):
    rot, _, _, back = _view(view)
    data = bpy.data.cameras.new(f"{scene.name} camera")
    data.type = "ORTHO"
    data.ortho_scale = width
    data.clip_start, data.clip_end = 0.1, 300.0
    cam = S.add_object(f"{scene.name} camera", data, coll)
    cam.rotation_euler = rot
    cam.location = Vector(tuple(100.0 * back))
    scene.camera = cam
    return cam


def _projected_box(P, view):
    """Centre and size of the picture-plane bounding box of points P (k, 3)."""
    _, right, up, _ = _view(view)
    q = np.stack([P @ right, P @ up], axis=1)
    lo, hi = q.min(axis=0), q.max(axis=0)
    return 0.5 * (lo + hi), hi - lo


def _fit_width(shapes, cell_w, cell_h, view):
    """Ortho width (world units) at which every shape fits a cell of cell_w x cell_h
    (fractions of the picture width)."""
    width = 0.0
    for P in shapes:
        _, size = _projected_box(P, view)
        width = max(width, size[0] / cell_w, size[1] / cell_h)
    return width


def _place(P, u, v, width, view):
    """Object location that shows points P (local, identity rotation) centred at picture
    position (u, v)."""
    _, right, up, _ = _view(view)
    centre, _ = _projected_box(P, view)
    target = u * width * right + v * width * up
    return tuple(target - centre[0] * right - centre[1] * up)


# Grid picture, in picture units (u from -0.5 to 0.5 of the width, v from -0.281 to 0.281).
GRID_COLUMNS_U = (-0.225, 0.065, 0.355)
GRID_ROWS_V = {"bend": 0.118, "stretch": -0.021, "twist": -0.160}
GRID_CELL = (0.27, 0.108)  # the drawn cage's picture-plane box must fit this
GRID_LABEL_DROP = 0.066
# Regions picture.
REGION_COLUMNS_U = (-0.245, 0.245)
REGION_ROW_V = -0.005
REGION_CELL = (0.44, 0.27)


def _grid_labels(scene, cam, deco, figures):
    top = S.top_edge()
    S.label(cam, deco, "Cage deformation: a box cage bent, stretched and twisted, three "
            "methods", -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"a bumpy ellipsoid ({figures['mesh']['vertices']:,} vertices) in a "
            f"closed cage of {figures['cage']['triangles']} triangles, bound at rest with "
            "logexp.cage_bind; frame 25, the cage as wireframe", -0.49, top - 0.058, 0.0165)
    for u, (setting, key, title, colour) in zip(GRID_COLUMNS_U, METHODS):
        S.label(cam, deco, title, u, top - 0.093, 0.023, colour, align="CENTER")
    for edit, row_label, _ in EDITS:
        v = GRID_ROWS_V[edit]
        words = row_label.split(" ")
        for k, text in enumerate(words):
            S.label(cam, deco, text, -0.492, v + 0.010 * (len(words) - 1) - 0.022 * k, 0.019)
        for u, (setting, key, title, colour) in zip(GRID_COLUMNS_U, METHODS):
            f = figures["cells"][edit][key]
            text = (f"|log S| median {f['stretch_logS']['median']:.2f}, volume "
                    f"{100 * f['volume_ratio']:.0f} %")
            S.label(cam, deco, text, u, v - GRID_LABEL_DROP, 0.0155, colour, align="CENTER")
    S.label(cam, deco, "|log S|: per-face stretch of the mesh from rest (0 = rigid); the "
            f"stretch edit is {STRETCH:g} x along x and 1/{STRETCH:g} x in z (volume kept)",
            -0.49, -top + 0.018, 0.0155)


def _region_labels(scene, cam, deco, figures):
    top = S.top_edge()
    reg = figures["regions"]
    S.label(cam, deco, "Log-exp cage: stretch strength 0 on the top half of the cage",
            -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"the cage stretched {STRETCH:g} x along x and 1/{STRETCH:g} x in z, "
            "seen from above; right: stretch strength 0 on the cage vertex group "
            f"\"{TOP_GROUP}\" (red)", -0.49, top - 0.058, 0.0165)
    titles = ("stretch strength 1", f"stretch strength 0 on \"{TOP_GROUP}\"")
    for u, title in zip(REGION_COLUMNS_U, titles):
        S.label(cam, deco, title, u, top - 0.095, 0.022, LOGEXP_COLOUR, align="CENTER")
    for u, key in zip(REGION_COLUMNS_U, ("logexp", "logexp_top_held")):
        r = reg["by_method"][key]

        def med(part):
            return r[part]["stretch_traceless"]["median"]

        S.label(cam, deco, f"stretch, median: yellow cap {med('held'):.2g}, top half "
                f"{med('top_half'):.2f}, bottom half {med('bottom_half'):.2f}", u,
                -top + 0.075, 0.0165, LOGEXP_COLOUR, align="CENTER")
    S.label(cam, deco, "stretch: traceless part of each mesh face's log S (0: none); held cap "
            f"(yellow): the {reg['held_faces']} faces whose log-exp weights come only from "
            "strength-0 cage faces", -0.49, -top + 0.042, 0.0145)
    S.label(cam, deco, "outside the cap the blended face translations carry the cage's stretch"
            " into the mesh at either strength", -0.49, -top + 0.018, 0.0145)


def _material_colours(scene, material):
    """Objects without materials (labels) get one of their object colour."""
    for obj in scene.objects:
        data = obj.data
        if data is None or not hasattr(data, "materials") or len(data.materials):
            continue
        rgb = tuple((x * 12.92) if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055
                    for x in obj.color[:3])
        data.materials.append(material(rgb))


def _new_scene(name):
    scene = S.new_scene(name)
    scene.display.shading.color_type = "MATERIAL"
    scene.render.dither_intensity = 0.0  # flat areas without noise: a smaller PNG
    return scene


# ============================================================================ entry point

def _region_masks(binding, X, F, cage_tris, region):
    """Faces held (every vertex's log-exp weights on strength-0 cage faces only), free (on
    strength-1 faces only), and the top and bottom half of the mesh at rest."""
    point_strength = binding.face_weights @ (1.0 - region)[cage_tris].mean(axis=1)
    upper = X[F].mean(axis=1)[:, 2] > 0.0
    return {"held": np.all(point_strength[F] <= HELD_BELOW, axis=1),
            "free": np.all(point_strength[F] >= FREE_ABOVE, axis=1),
            "top_half": upper, "bottom_half": ~upper}


def _sample(scene, cells, frames, which):
    """Evaluated positions of ``cells[...][which]`` at every frame: {cell: (frames, n, 3)}."""
    S.activate(scene)
    out = {name: [] for name, c in cells.items() if c["scene"] is scene}
    for f in frames:
        scene.frame_set(f)
        for name in out:
            out[name].append(_evaluated(cells[name][which]))
    scene.frame_set(S.FRAME_START)
    return {k: np.stack(v) for k, v in out.items()}


def run(out_dir, only=(), check=True, core=None):
    """Build, bind, bake, render and save the cage demo; returns the paths written.

    ``only``: build it only when one of these strings is in a picture's name (as demo.py's
    --only); ``check``: reopen the saved .blend without the extension; ``core``: the
    extension's core package (``cage``, ``mesh`` and ``poisson`` are used to check and
    measure)."""
    if only and not any(o in p for o in only for p in (PICTURE_GRID, PICTURE_REGIONS)):
        return []
    import importlib

    started = time.perf_counter()
    package = core.__name__ if core is not None else "logexp_deform.core"
    cage_core = importlib.import_module(package + ".cage")
    mesh_core = importlib.import_module(package + ".mesh")
    poisson = importlib.import_module(package + ".poisson")
    os.makedirs(out_dir, exist_ok=True)

    bpy.ops.wm.read_homefile(use_empty=True)
    placeholder = bpy.context.window.scene
    material = _Materials()

    Vc, quads = box_cage()
    edited = {edit: EDIT_MAPS[edit](Vc) for edit, _, _ in EDITS}
    region = top_half_weights(Vc)

    # ---- the scenes and objects: a 3 x 3 grid, and the stretch with and without regions
    grid = _new_scene("Cage methods")
    S.activate(grid)
    bpy.data.scenes.remove(placeholder)
    regions = _new_scene("Cage regions")
    setup = {
        grid: {"tag": "grid", "view": VIEW_GRID, "picture": PICTURE_GRID,
               "labels": _grid_labels,
               "width": _fit_width(list(edited.values()), *GRID_CELL, VIEW_GRID),
               "layout": [(edit, setting, key, colour, u, GRID_ROWS_V[edit], False)
                          for edit, _, _ in EDITS
                          for (setting, key, _, colour), u in zip(METHODS, GRID_COLUMNS_U)]},
        regions: {"tag": "regions", "view": VIEW_REGIONS, "picture": PICTURE_REGIONS,
                  "labels": _region_labels,
                  "width": _fit_width([edited["stretch"]], *REGION_CELL, VIEW_REGIONS),
                  "layout": [("stretch", "LOGEXP", "logexp", LOGEXP_COLOUR,
                              REGION_COLUMNS_U[0], REGION_ROW_V, False),
                             ("stretch", "LOGEXP", "logexp_top_held", LOGEXP_COLOUR,
                              REGION_COLUMNS_U[1], REGION_ROW_V, True)]},
    }
    cells = {}  # (scene tag, edit, key) -> {mesh, cage, wire, method, held, scene}
    for scene, info in setup.items():
        info["X"], info["F"], info["kind"] = spotted_ellipsoid(SUBDIVISIONS[info["tag"]])
        meshes = S.collection(scene, "Meshes (baked: Mesh Cache)")
        cages = S.collection(scene, "Cages (shape-key animation)")
        wires = S.collection(scene, "Cage wireframes (drawn)")
        for edit, setting, key, colour, u, v, held in info["layout"]:
            shape = next(e for e in EDITS if e[0] == edit)[2]
            where = _place(edited[edit], u, v, info["width"], info["view"])
            label = f"{shape} ({key})"
            cage, wire = _cage_objects(f"Cage {label}", cages, wires, Vc, quads, shape,
                                       edited[edit], material, where,
                                       region if scene is regions else None)
            obj = _spotted_object(f"Ellipsoid {label}", meshes, info["X"], info["F"],
                                  info["kind"], colour, material, where)
            cells[(info["tag"], edit, key)] = {"mesh": obj, "cage": cage, "wire": wire,
                                               "method": setting, "held": held,
                                               "scene": scene}

    # ---- the core's bindings of the same inputs (the cage's own triangles, at rest)
    cage_tris = _triangles(next(iter(cells.values()))["cage"].data)
    for scene, info in setup.items():
        tris = _triangles(next(c for c in cells.values() if c["scene"] is scene)["mesh"].data)
        if not np.array_equal(np.sort(tris, axis=1), np.sort(info["F"], axis=1)):
            raise RuntimeError("the mesh's triangles are not the generated ones")
        info["core"] = {m: cage_core.bind(info["X"], Vc, cage_tris, m)
                        for m in ("mvc", "green", "logexp")}
        info["masks"] = _region_masks(info["core"]["logexp"], info["X"], info["F"], cage_tris,
                                      region)
        if scene is regions:
            for c in cells.values():
                if c["scene"] is scene:
                    _tint(c["mesh"], info["masks"]["held"], info["kind"])

    # ---- bind with the operator at rest (frame 1), every mesh to its own cage; play
    bind_s = {}
    for scene in setup:
        S.activate(scene)
        scene.frame_set(S.FRAME_START)
        for name, cell in cells.items():
            if cell["scene"] is scene:
                bind_s[name] = _bind(scene, cell["mesh"], cell["cage"], cell["method"],
                                     cell["held"])
        S.select_only(scene, [])
    frames = list(range(S.FRAME_START, S.FRAME_END + 1))
    live, cage_pos = {}, {}
    for scene in setup:
        live.update(_sample(scene, cells, frames, "mesh"))
        cage_pos.update(_sample(scene, cells, frames, "cage"))

    # ---- the live result at frame 25 against the core's deform of the evaluated cage
    core_gap = 0.0
    for name, cell in cells.items():
        info = setup[cell["scene"]]
        extra = {"stretch": 1.0 - region} if cell["held"] else {}
        want = info["core"][cell["method"].lower()].evaluate(cage_pos[name][-1], **extra)
        size = float(np.linalg.norm(np.ptp(info["X"], axis=0)))
        core_gap = max(core_gap, float(np.abs(live[name][-1] - want).max()) / size)
    if core_gap > 1e-5:
        raise RuntimeError(f"the live cage deformation is off the core's by {core_gap:.1e} "
                           "of the mesh size")

    # ---- figures at frame 25
    g, r = setup[grid], setup[regions]
    cell_fig = {edit: {} for edit, _, _ in EDITS}
    for (tag, edit, key), cell in cells.items():
        if tag == "grid":
            fig = measure(poisson, mesh_core, g["X"], g["F"], live[(tag, edit, key)][-1])
            fig["bind_s"] = round(bind_s[(tag, edit, key)], 3)
            cell_fig[edit][key] = fig
    by_method = {key: region_measure(poisson, g["X"], g["F"],
                                     live[("grid", "stretch", key)][-1], g["masks"])
                 for _, key, _, _ in METHODS}
    regions_fig = {key: region_measure(poisson, r["X"], r["F"],
                                       live[("regions", "stretch", key)][-1], r["masks"])
                   for key in ("logexp", "logexp_top_held")}
    figures = {
        "mesh": {"vertices": len(g["X"]), "triangles": len(g["F"]),
                 "vertices_regions_picture": len(r["X"]), "semi_axes": list(SEMI_AXES),
                 "bumps": SPOTS, "bump_radius": SPOT_RADIUS, "bump_height": BUMP},
        "cage": {"vertices": len(Vc), "quads": len(quads), "triangles": len(cage_tris),
                 "half_extents": list(CAGE_HALF), "grid": list(CAGE_GRID)},
        "edits": {"bend": f"{BEND_DEG:g} deg arc of the long axis (ends up {BEND_DEG / 2:g} "
                          "deg each)",
                  "stretch": f"x * {STRETCH:g}, z / {STRETCH:g}",
                  "twist": f"{TWIST_DEG:g} deg about x (ends -/+ {TWIST_DEG / 2:g} deg)"},
        "measure": "core.poisson.face_distortion(rest, triangles, positions at frame 25): "
                   "stretch_logS = |log S|_F per face; stretch_traceless = |log S - tr(log S) "
                   "/ 3 I|_F (the part the log-exp stretch strength scales)",
        "cells": cell_fig,
        "regions": {
            "group": TOP_GROUP, "group_weights": "1 above z = 0, 0.5 on z = 0, 0 below",
            "setting": "stretch_group = 'Top half', stretch_strength = 0 (1 elsewhere)",
            "held_definition": "faces whose three vertices have log-exp weights only on "
                               "cage faces of stretch strength 0 (blended strength <= 1e-6)",
            "free_definition": "blended strength >= 1 - 1e-6",
            "held_faces": int(r["masks"]["held"].sum()),
            "free_faces": int(r["masks"]["free"].sum()), "faces": len(r["F"]),
            "by_method": regions_fig,
            "grid_mesh": {"held_faces": int(g["masks"]["held"].sum()),
                          "free_faces": int(g["masks"]["free"].sum()), "faces": len(g["F"]),
                          "by_method": by_method}},
        "checks": {"max_gap_live_vs_core_rel": core_gap},
    }

    # ---- save (relative cache paths need a saved file), bake every mesh, re-read
    blend = os.path.join(out_dir, BLEND_NAME)
    S.viewport_object_colours()
    for screen in bpy.data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.shading.color_type = "MATERIAL"
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
    caches = []
    for (tag, edit, key), cell in cells.items():
        scene = cell["scene"]
        S.activate(scene)
        obj = cell["mesh"]
        s = obj.logexp_cage
        s.frame_start, s.frame_end = S.FRAME_START, S.FRAME_END
        s.cache_path = f"//{CACHE_PREFIX}{tag}_{edit}_{key}.pc2"
        S.select_only(scene, [obj])
        _op(bpy.ops.logexp.cage_bake)
        caches.append(bpy.path.abspath(s.cache_path))
        S.select_only(scene, [])
    baked = {}
    for scene in setup:
        baked.update(_sample(scene, cells, frames, "mesh"))
    figures["checks"]["max_gap_baked_vs_live"] = max(
        float(np.abs(baked[k] - live[k]).max()) for k in cells)
    figures["checks"]["still_bound_after_bake"] = sum(
        int(c["mesh"].logexp_cage.bound) for c in cells.values())

    # ---- the pictures: renders of frame 25 of the saved scenes
    written = []
    for scene, info in setup.items():
        deco = S.collection(scene, "Labels")
        cam = _camera(scene, deco, info["width"], info["view"])
        info["labels"](scene, cam, deco, figures)
        _material_colours(scene, material)
        written.append(S.render(scene, os.path.join(out_dir, info["picture"]),
                                frame=S.FRAME_END))
        scene.frame_set(S.FRAME_START)
    S.activate(grid)
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
    written += [blend] + caches

    lines = []
    for edit, row_label, _ in EDITS:
        parts = [f"{key} |log S| median {cell_fig[edit][key]['stretch_logS']['median']:.3f}, "
                 f"volume {100 * cell_fig[edit][key]['volume_ratio']:.0f} %"
                 for _, key, _, _ in METHODS]
        lines.append(f"[demo] cage {row_label}: " + "; ".join(parts))
    reg = figures["regions"]
    lines.append("[demo] cage stretch edit, per-face |log S| median (its traceless part) in "
                 "the held region (log-exp weights only from strength-0 cage faces), the free "
                 "region, the top and the bottom half of the mesh:")
    parts = ("held", "free", "top_half", "bottom_half")
    for mesh_label, block in (("grid mesh", reg["grid_mesh"]), ("regions mesh", reg)):
        lines.append(f"    {mesh_label}: {block['held_faces']} held, {block['free_faces']} "
                     f"free of {block['faces']} faces")
        for key, m in block["by_method"].items():
            lines.append(f"      {key:16s} " + "; ".join(
                f"{p} {m[p]['stretch_logS']['median']:.3f} "
                f"({m[p]['stretch_traceless']['median']:.1e})" for p in parts))
    print("\n".join(lines))

    if check:
        import demo_morph

        expected = {}
        for name, cell in cells.items():
            scene_name = cell["scene"].name
            expected[f"{scene_name}/{cell['mesh'].name}"] = {
                "frames": frames, "positions": baked[name], "live": live[name],
                "samples": frames}
            expected[f"{scene_name}/{cell['cage'].name}"] = {
                "frames": frames, "positions": cage_pos[name]}
        replay = demo_morph.check_blend_without_extension(blend, expected)
        worst = max(r["max_gap_to_this_session"] for r in replay.values())
        worst_live = max(r.get("max_gap_to_live_morph_at_baked_frames", 0.0)
                         for r in replay.values())
        figures["_blend_check"] = {"objects": len(replay), "frames": len(frames),
                                   "max_gap_to_this_session": worst,
                                   "max_gap_to_live_cage_deformation": worst_live}
        print(f"[demo] {BLEND_NAME} reopened without the extension: {len(replay)} objects "
              f"(meshes and cages) over {len(frames)} frames play as built (max difference "
              f"{worst:.1e}; baked meshes to the live deformation {worst_live:.1e})")
    figures["_seconds"] = round(time.perf_counter() - started, 2)
    print(f"[demo] cage -> {PICTURE_GRID}, {PICTURE_REGIONS} ({figures['_seconds']:.1f} s)")
    path = os.path.join(out_dir, FIGURES_NAME)
    with open(path, "w") as fh:
        json.dump(figures, fh, indent=2)
        fh.write("\n")
    written.append(path)
    return written


def main(argv=None):
    import demo

    return demo.run_standalone(run, __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())
