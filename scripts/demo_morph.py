"""`make demo`, shape-key morphs: Blender's linear shape-key blend next to the LogExp morph.

Called from scripts/demo.py (``demo_morph.run(out_dir, ...)``) once the extension is
registered. Three generated meshes, each keyed as a Basis and one target shape key:

- morph_twist.png: a bar 4 long twisted 270 deg about its long axis;
- morph_arm.png: an arm (a capped tube 4 long) bent 150 deg at the elbow;
- morph_strip.png: a flat strip bent from a V into an N (the same strip and triangles).

Each picture shows t = 0.25, 0.5 and 0.75: on top Blender's own blend (the target key at
value t, the evaluated mesh), below the morph as a user gets it (``logexp.morph_bind``,
factor t, the evaluated mesh), with the source and the target small at the sides. Every copy
is a static mesh, all in-betweens at one scale.

Also written: morph_figures.json (per case, the quantity the linear blend loses, measured at
each t, and the linear/morph ratio at t = 0.5) and logexp_morph_demo.blend: per case the
keyed shape-key object and the morph object with its factor keyed 0 -> 1 over frames 1-25,
baked to in-between shape keys, so it plays without the extension. The file is reopened in
a fresh Blender without the extension and replayed frame by frame against the live morph.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
import time

import bpy
import numpy as np
from mathutils import Matrix

import _demo_scene as S

T_VALUES = (0.25, 0.5, 0.75)
INBETWEENS = 11  # baked keys at t = k / 12: every 2nd frame of 1-25, including the t above
BLEND_NAME = "logexp_morph_demo.blend"
FIGURES_NAME = "morph_figures.json"
LINEAR = S.BLENDER_EULER
MORPH = S.LOGEXP
REST = (0.62, 0.62, 0.65)


# ============================================================================ meshes

def _heading_curve(s, heading0, corners, ramp):
    """A plane curve parametrised by arc length: heading ``heading0`` (radians), turned by
    ``dphi`` uniformly over ``ramp`` around each corner ``(s_corner, dphi)``.

    Returns the points ``(len(s), 2)`` and the headings ``(len(s),)`` at ``s``."""
    fine = np.linspace(0.0, float(s.max()), 8001)

    def heading(x):
        phi = np.full_like(x, heading0, dtype=np.float64)
        for sc, dphi in corners:
            phi += dphi * np.clip((x - (sc - 0.5 * ramp)) / ramp, 0.0, 1.0)
        return phi

    phi = heading(fine)
    step = np.diff(fine)
    cx = np.concatenate([[0.0], np.cumsum(0.5 * (np.cos(phi[1:]) + np.cos(phi[:-1])) * step)])
    cz = np.concatenate([[0.0], np.cumsum(0.5 * (np.sin(phi[1:]) + np.sin(phi[:-1])) * step)])
    return np.stack([np.interp(s, fine, cx), np.interp(s, fine, cz)], axis=1), heading(s)


def _ring_tube(ring, length, segments):
    """Rings of ``ring (k, 2)`` (y, z) points at x = 0 .. length, quads between them and a
    triangle fan to a centre vertex at each end. Returns V (n, 3), polygons, ring indices
    ``(segments + 1, k)`` and the two cap centres."""
    k = len(ring)
    xs = np.linspace(0.0, length, segments + 1)
    V = np.concatenate([np.column_stack([np.full(k, x), ring]) for x in xs])
    rings = np.arange((segments + 1) * k).reshape(segments + 1, k)
    start, end = len(V), len(V) + 1
    V = np.vstack([V, [[0.0, 0.0, 0.0], [length, 0.0, 0.0]]])
    polys = []
    for i in range(segments):
        for j in range(k):
            a, b = rings[i, j], rings[i, (j + 1) % k]
            polys.append((a, b, rings[i + 1, (j + 1) % k], rings[i + 1, j]))
    for j in range(k):
        polys.append((start, rings[0, (j + 1) % k], rings[0, j]))
        polys.append((end, rings[-1, j], rings[-1, (j + 1) % k]))
    return V, polys, rings, (start, end)


BAR = {"length": 4.0, "width": 0.8, "depth": 0.32, "turn_deg": 270.0}
ARM = {"length": 4.0, "radius": 0.26, "bend_deg": 150.0}
STRIP = {"length": 7.0, "width": 0.44}


def twisted_bar(length=4.0, width=0.8, depth=0.32, turn_deg=270.0, segments=48):
    """A box bar along x (cross-section width x depth), and the bar twisted about x; also
    which polygons are on the two wide sides."""
    na, nb = 4, 2
    a, b = 0.5 * width, 0.5 * depth
    ring = ([(-a + 2 * a * i / na, -b) for i in range(na)]
            + [(a, -b + 2 * b * i / nb) for i in range(nb)]
            + [(a - 2 * a * i / na, b) for i in range(na)]
            + [(-a, b - 2 * b * i / nb) for i in range(nb)])
    V, polys, rings, caps = _ring_tube(np.array(ring), length, segments)
    k = len(ring)
    j = np.arange(len(polys)) % k
    wide = (np.arange(len(polys)) < segments * k) & ((j < na) | ((j >= na + nb) & (j < 2 * na + nb)))
    V[:, 0] -= 0.5 * length
    theta = math.radians(turn_deg) * (V[:, 0] + 0.5 * length) / length
    c, s = np.cos(theta), np.sin(theta)
    T = V.copy()
    T[:, 1] = c * V[:, 1] - s * V[:, 2]
    T[:, 2] = s * V[:, 1] + c * V[:, 2]
    return V, T, polys, rings, caps, wide


def bent_arm(length=4.0, radius=0.26, bend_deg=150.0, elbow_span=1.3, around=20, segments=56):
    """A capped tube along x, and the tube bent by ``bend_deg`` about y at its middle
    (a circular elbow ``elbow_span`` long; upper arm and forearm straight)."""
    angle = np.linspace(0.0, 2.0 * np.pi, around, endpoint=False)
    ring = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    V, polys, rings, caps = _ring_tube(ring, length, segments)
    centre, phi = _heading_curve(V[:, 0], 0.0, [(0.5 * length, math.radians(bend_deg))],
                                 elbow_span)
    T = np.empty_like(V)
    T[:, 0] = centre[:, 0] - V[:, 2] * np.sin(phi)
    T[:, 1] = V[:, 1]
    T[:, 2] = centre[:, 1] + V[:, 2] * np.cos(phi)
    return V, T, polys, rings, caps


def v_and_n_strip(length=7.0, width=0.44, ramp=1.0, segments=96, across=2):
    """One planar strip (in the xz plane) laid along a V (2 strokes) and along an N
    (3 strokes): the same vertices and the same triangles, the centre line by arc length."""
    s = np.linspace(0.0, length, segments + 1)
    v = np.linspace(-0.5 * width, 0.5 * width, across + 1)
    S_, V_ = np.meshgrid(s, v, indexing="ij")
    S_, V_ = S_.ravel(), V_.ravel()
    stroke = length / (2.0 + 1.0 / math.sin(math.radians(60.0)))  # N: up, diagonal, up
    diagonal = length - 2.0 * stroke
    shapes = []
    for heading0, corners in (
            (math.radians(-60.0), [(0.5 * length, math.radians(120.0))]),  # V
            (math.radians(90.0), [(stroke, math.radians(-150.0)),
                                  (stroke + diagonal, math.radians(150.0))])):  # N
        centre, phi = _heading_curve(S_, heading0, corners, ramp)
        P = np.zeros((len(S_), 3))
        P[:, 0] = centre[:, 0] - V_ * np.sin(phi)
        P[:, 2] = centre[:, 1] + V_ * np.cos(phi)
        shapes.append(P)

    def vid(i, j):
        return i * (across + 1) + j

    tris = []
    for i in range(segments):
        for j in range(across):
            tris.append((vid(i, j), vid(i + 1, j), vid(i + 1, j + 1)))
            tris.append((vid(i, j), vid(i + 1, j + 1), vid(i, j + 1)))
    return shapes[0], shapes[1], tris


# ============================================================================ measures

def _ring_areas(X, rings):
    """Area of every ring polygon (its vector area, so it needs no plane), (rings,)."""
    P = X[rings]  # (r, k, 3)
    P = P - P.mean(axis=1, keepdims=True)
    return 0.5 * np.linalg.norm(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1), axis=1)


def _centre_line_length(X, rings, caps):
    line = np.concatenate([X[[caps[0]]], X[rings].mean(axis=1), X[[caps[1]]]])
    return float(np.linalg.norm(np.diff(line, axis=0), axis=1).sum())


def _edges(polys):
    edges = set()
    for p in polys:
        for a, b in zip(p, p[1:] + type(p)(p[:1])):
            edges.add((min(a, b), max(a, b)))
    return np.array(sorted(edges))


def _normals_y(X, tris):
    """y components of the triangle normals (the strip lies in the xz plane)."""
    e1, e2 = X[tris[:, 1]] - X[tris[:, 0]], X[tris[:, 2]] - X[tris[:, 0]]
    return np.cross(e1, e2)[:, 1]


def _edge_lengths(X, edges):
    return np.linalg.norm(X[edges[:, 1]] - X[edges[:, 0]], axis=1)


# ============================================================================ Blender side

def _new_mesh(name, verts, polys, smooth=False):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(p) for p in polys])
    mesh.update()
    if smooth:
        mesh.shade_smooth()
    return mesh


def _keyed_object(name, coll, source, target, polys, key, color, smooth):
    """A mesh object with a Basis (source) and one relative shape key (target)."""
    obj = S.add_object(name, _new_mesh(name, source, polys, smooth), coll, color)
    obj.shape_key_add(name="Basis", from_mix=False)
    block = obj.shape_key_add(name=key, from_mix=False)
    block.points.foreach_set("co", np.ascontiguousarray(target, np.float32).ravel())
    obj.data.update()
    return obj


def _evaluated(obj):
    """Positions of the object's evaluated mesh (shape keys applied), (n, 3) float64."""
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
    return buf.reshape(-1, 3)


def _op(op, **kw):
    result = op(**kw)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{op.idname_py()}({kw}) returned {result}")


def _fcurves(id_data):
    from bpy_extras import anim_utils

    ad = id_data.animation_data
    if ad is None or ad.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return list(bag.fcurves) if bag is not None else []


def _linear_keys(id_data):
    for fc in _fcurves(id_data):
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"


# ============================================================================ the cases

CASES = (
    {
        "picture": "morph_twist.png", "name": "Twist", "key": "Twist",
        "title": f"Twist {BAR['turn_deg']:g}°: Blender's shape-key blend vs the LogExp morph",
        "subtitle": f"a bar {BAR['length']:g} long (cross-section {BAR['width']:g} × "
                    f"{BAR['depth']:g}) and the same bar twisted {BAR['turn_deg']:g}° about its "
                    "long axis",
        "light": "STUDIO", "smooth": False,
        # Turned towards the camera a little so the faces of the box show the twist.
        "view": ((0, 0, 1, -32.0), (1, 0, 0, 24.0)),
        "note": "the morph narrows towards the far end, where the faces turn most: their "
                "rotations carry a tilt (the wide sides become helicoids), and the log of a "
                "turn near 360 deg with a tilt leaves the long axis",
    },
    {
        "picture": "morph_arm.png", "name": "Arm", "key": "Bend",
        "title": f"Arm bent {ARM['bend_deg']:g}°: Blender's shape-key blend vs the LogExp "
                 "morph",
        "subtitle": f"a capped tube {ARM['length']:g} long, straight and bent "
                    f"{ARM['bend_deg']:g}° at the elbow (upper arm and forearm straight)",
        "light": "STUDIO", "smooth": True, "view": ((1, 0, 0, 12.0),),
    },
    {
        "picture": "morph_strip.png", "name": "Strip", "key": "N",
        "title": "V into N: Blender's shape-key blend vs the LogExp morph",
        "subtitle": f"one flat strip {STRIP['length']:g} long, {STRIP['width']:g} wide, "
                    "{triangles} triangles, laid out as a V (Basis) and as an N (key)",
        "light": "FLAT", "smooth": False, "view": (),
    },
)


def _geometry(case):
    """Source, target, polygons, the polygons drawn in a second tone (or None) and the
    measures {name: fn(X, t)} (the first is the one the ratio and the headline use)."""
    if case["name"] == "Twist":
        V, T, polys, rings, caps, wide = twisted_bar(**BAR)
        return V, T, polys, wide, {
            "smallest cross-section area": lambda X, t: float(_ring_areas(X, rings).min()),
            "mean cross-section area": lambda X, t: float(_ring_areas(X, rings).mean()),
        }
    if case["name"] == "Arm":
        V, T, polys, rings, caps = bent_arm(**ARM)
        return V, T, polys, None, {
            "centre-line length (ring centroids, cap to cap)":
                lambda X, t: _centre_line_length(X, rings, caps),
        }
    V, T, polys = v_and_n_strip(**STRIP)
    edges = _edges([tuple(p) for p in polys])
    l0, l1 = _edge_lengths(V, edges), _edge_lengths(T, edges)

    def strip_error(X, t):
        want = (1.0 - t) * l0 + t * l1
        return float(np.abs(_edge_lengths(X, edges) / want - 1.0).max())

    tris = np.asarray(polys)
    side = np.sign(_normals_y(V, tris))

    def flipped(X, t):
        return int(np.count_nonzero(np.sign(_normals_y(X, tris)) != side))

    return V, T, polys, None, {
        "max edge-length error |l / l* - 1|, l* = (1 - t) l_V + t l_N": strip_error,
        "flipped triangles": flipped,
    }


def _figures(measures, V, T, linear, morph):
    out = {}
    for name, fn in measures.items():
        entry = {
            "source": fn(V, 0.0), "target": fn(T, 1.0),
            "linear_blend": {f"{t:g}": fn(linear[t], t) for t in T_VALUES},
            "logexp_morph": {f"{t:g}": fn(morph[t], t) for t in T_VALUES},
        }
        lin, mor = entry["linear_blend"]["0.5"], entry["logexp_morph"]["0.5"]
        entry["ratio_linear_over_morph_at_0.5"] = lin / mor if mor else None
        out[name] = entry
    return out


def _view_matrix(case):
    M = np.eye(3)
    for x, y, z, deg in case["view"]:
        M = np.array(Matrix.Rotation(math.radians(deg), 3, (x, y, z))) @ M
    return M


def build_case(case, core=None):
    t0 = time.perf_counter()
    scene = S.new_scene(case["name"], light=case["light"])
    anim = S.collection(scene, "Animated (shape key, baked morph)")
    still = S.collection(scene, "Picture (static copies)")
    deco = S.collection(scene, "Labels")
    V, T, polys, tone, measures = _geometry(case)
    key = case["key"]
    linear_obj = _keyed_object(f"{case['name']} (Blender shape key)", anim, V, T, polys, key,
                               LINEAR, case["smooth"])
    morph_obj = _keyed_object(f"{case['name']} (LogExp morph, baked)", anim, V, T, polys, key,
                              MORPH, case["smooth"])
    S.activate(scene)

    # Blender's own blend: the key at value t, read from the evaluated mesh.
    block = linear_obj.data.shape_keys.key_blocks[key]
    linear = {}
    for t in T_VALUES:
        block.value = t
        linear[t] = _evaluated(linear_obj)
    block.value = 0.0

    # The morph as a user gets it: Bind, set the factor, read the evaluated mesh.
    S.select_only(scene, [morph_obj])
    settings = morph_obj.logexp_morph
    settings.source_key, settings.target_key = "Basis", key
    _op(bpy.ops.logexp.morph_bind)
    morph = {}
    for t in T_VALUES:
        settings.factor = t
        morph[t] = _evaluated(morph_obj)
    core_gap = None
    if core is not None:  # the evaluated mesh is the core's morph (to float32)
        plan = core.morph.bind(V, T, _triangles(morph_obj.data))
        core_gap = max(float(np.abs(plan.evaluate(t) - morph[t]).max()) for t in T_VALUES)

    figures = {"measures": _figures(measures, V, T, linear, morph)}
    if case.get("note"):
        figures["note"] = case["note"]
    first = next(iter(figures["measures"].values()))
    figures["ratio_linear_over_morph_at_0.5"] = first["ratio_linear_over_morph_at_0.5"]

    # Animation: the key's value and the factor both 0 -> 1 over frames 1-25, then the
    # morph baked to in-between keys (drivers on one slider) so the file plays without us.
    for f, value in ((S.FRAME_START, 0.0), (S.FRAME_END, 1.0)):
        block.value = value
        block.keyframe_insert("value", frame=f)
        settings.factor = value
        morph_obj.keyframe_insert("logexp_morph.factor", frame=f)
    _linear_keys(linear_obj.data.shape_keys)
    _linear_keys(morph_obj)
    frames = list(range(S.FRAME_START, S.FRAME_END + 1))
    live, plain = [], []
    for f in frames:
        scene.frame_set(f)
        live.append(_evaluated(morph_obj))
        plain.append(_evaluated(linear_obj))
    scale = float(np.linalg.norm(np.ptp(V, axis=0)))
    for name, got in (("key", plain), ("live morph", live)):
        gap = max(np.abs(got[0] - V).max(), np.abs(got[-1] - T).max()) / scale
        if gap > 1e-5:
            raise RuntimeError(f"{case['name']}: the {name} does not run from the source at "
                               f"frame {frames[0]} to the target at {frames[-1]} ({gap:.1e})")
    settings.inbetweens = INBETWEENS
    _op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
    baked = []
    for f in frames:
        scene.frame_set(f)
        baked.append(_evaluated(morph_obj))
    scene.frame_set(S.FRAME_START)
    S.select_only(scene, [])

    _picture(scene, case, still, deco, V, T, polys, tone, linear, morph, figures)
    # The animated pair sits below the picture (visible in the viewport, not rendered).
    cam = scene.camera
    below = cam.location.z - 0.5 * cam.data.ortho_scale * S.RESOLUTION[1] / S.RESOLUTION[0]
    size = np.ptp(np.concatenate([V, T]), axis=0)
    for i, obj in enumerate((linear_obj, morph_obj)):
        obj.location = (cam.location.x + (i - 0.5) * 1.4 * (size[0] + 1.0), 0.0,
                        below - 1.0 - size[2])
        obj.hide_render = True

    # The baked keys sit at t = k / (INBETWEENS + 1); the factor is t = (f - 1) / 24.
    steps = (np.asarray(frames) - frames[0]) / (frames[-1] - frames[0]) * (INBETWEENS + 1)
    on_key = np.abs(steps - np.round(steps)) < 1e-9
    gaps = np.array([np.abs(b - x).max() for b, x in zip(baked, live)])
    figures["bake"] = {
        "operator": f"logexp.morph_bake(target='INBETWEENS'), inbetweens={INBETWEENS}",
        "frames_on_baked_keys": [f for f, k in zip(frames, on_key) if k],
        "max_gap_to_live_on_baked_keys": float(gaps[on_key].max()),
        "max_gap_to_live_between_keys": float(gaps[~on_key].max()) if (~on_key).any() else 0.0,
        "bounding_box_diagonal": scale,
    }
    if core_gap is not None:
        figures["max_gap_operator_vs_core"] = core_gap
    expected = {
        morph_obj.name: {"frames": frames, "positions": np.stack(baked),
                         "live": np.stack(live),
                         "samples": figures["bake"]["frames_on_baked_keys"]},
        linear_obj.name: {"frames": frames, "positions": np.stack(plain)},
    }
    figures["seconds"] = round(time.perf_counter() - t0, 2)
    return scene, figures, expected


# ============================================================================ the picture

# Layout in picture units: u from -0.5 (left) to 0.5 (right) of the width, v from -0.281 to
# 0.281 (bottom to top), both as fractions of the width (as _demo_scene.label uses them).
COLUMNS_U = (-0.205, 0.0, 0.205)
CELL_W, CELL_H = 0.19, 0.148
ROWS_V = (0.082, -0.112)  # linear blend on top, the morph below
SIDE_U, SIDE_W, SIDE_H = 0.405, 0.15, 0.13
WIDTH = 20.0  # ortho scale in world units; copies are scaled to the cells


def _copy(name, X, polys, tone, smooth, coll, color, matrix):
    """A static copy of the positions X; with ``tone`` (a mask over the polygons) those
    polygons are a second object in a paler shade (e.g. the sides of a bar that twists)."""
    if tone is None:
        return [S.add_object(name, _new_mesh(name, X, polys, smooth), coll, color, matrix)]
    made = []
    for mask, shade, suffix in ((~tone, S.fade(color, 0.5), " (narrow sides)"),
                                (tone, color, "")):
        part = [p for p, m in zip(polys, mask) if m]
        made.append(S.add_object(name + suffix, _new_mesh(name + suffix, X, part, smooth),
                                 coll, shade, matrix))
    return made


def _placed(X, R, scale, u, v, cam_xz):
    """matrix_world putting the positions X, turned by R, centred at (u, v) at ``scale``."""
    Q = X @ R.T
    centre = 0.5 * (Q.min(axis=0) + Q.max(axis=0))
    M = np.eye(4)
    M[:3, :3] = scale * R
    M[:3, 3] = np.array([cam_xz[0] + u * WIDTH, 0.0, cam_xz[1] + v * WIDTH]) - scale * centre
    return Matrix(M.tolist())


def _extent(X, R):
    Q = X @ R.T
    return np.ptp(Q[:, 0]), np.ptp(Q[:, 2])


def _picture(scene, case, still, deco, V, T, polys, tone, linear, morph, figures):
    R = _view_matrix(case)
    cam_xz = (0.0, 0.0)
    data = bpy.data.cameras.new(f"{scene.name} camera")
    data.type = "ORTHO"
    data.ortho_scale = WIDTH
    data.clip_start, data.clip_end = 0.1, 200.0
    cam = S.add_object(f"{scene.name} camera", data, deco)
    cam.location = (cam_xz[0], -50.0, cam_xz[1])
    cam.rotation_euler = (0.5 * math.pi, 0.0, 0.0)
    scene.camera = cam

    shapes = list(linear.values()) + list(morph.values())
    w, h = np.max([_extent(X, R) for X in shapes], axis=0)
    scale = min(CELL_W * WIDTH / w, CELL_H * WIDTH / h)
    ends = [_extent(X, R) for X in (V, T)]
    side = min(min(SIDE_W * WIDTH / ew, SIDE_H * WIDTH / eh) for ew, eh in ends)
    side = min(side, scale)
    smooth = case["smooth"]
    for row, (values, color, v) in enumerate(((linear, LINEAR, ROWS_V[0]),
                                              (morph, MORPH, ROWS_V[1]))):
        for t, u in zip(T_VALUES, COLUMNS_U):
            kind = "linear" if row == 0 else "morph"
            name = f"{case['name']} {kind} t={t:g}"
            _copy(name, values[t], polys, tone, smooth, still, color,
                  _placed(values[t], R, scale, u, v, cam_xz))
    mid_v = 0.5 * (ROWS_V[0] + ROWS_V[1])
    for X, u, name in ((V, -SIDE_U, "source"), (T, SIDE_U, "target")):
        _copy(f"{case['name']} {name}", X, polys, tone, smooth, still, REST,
              _placed(X, R, side, u, mid_v, cam_xz))

    top = S.top_edge()
    S.label(cam, deco, case["title"], -0.48, top - 0.032, 0.030)
    S.label(cam, deco, case["subtitle"].format(triangles=len(polys)), -0.48, top - 0.068,
            0.018)
    S.label(cam, deco, "Blender linear blend (shape key value t)", 0.0,
            ROWS_V[0] + 0.5 * CELL_H + 0.017, 0.022, LINEAR, align="CENTER")
    S.label(cam, deco, "LogExp morph (factor t)", 0.0, ROWS_V[1] + 0.5 * CELL_H + 0.017,
            0.022, MORPH, align="CENTER")
    for t, u in zip(T_VALUES, COLUMNS_U):
        S.label(cam, deco, f"t = {t:g}", u, ROWS_V[1] - 0.5 * CELL_H - 0.012, 0.02,
                align="CENTER")
    for u, text in ((-SIDE_U, "source (t = 0)"), (SIDE_U, "target (t = 1)")):
        S.label(cam, deco, text, u, mid_v + 0.5 * SIDE_H + 0.02, 0.017, S.GREY, align="CENTER")
    S.label(cam, deco, _figure_line(case, figures), -0.48, -top + 0.022, 0.018)
    return cam


def _figure_line(case, fig):
    m = list(fig["measures"].values())
    if case["name"] == "Twist":
        rest = m[0]["source"]
        lo = {k: 100 * m[0][k]["0.5"] / rest for k in ("linear_blend", "logexp_morph")}
        mean = {k: 100 * m[1][k]["0.5"] / rest for k in ("linear_blend", "logexp_morph")}
        return (f"t = 0.5, cross-section area (of rest): linear blend mean "
                f"{mean['linear_blend']:.0f} %, smallest {lo['linear_blend']:.0f} %; LogExp "
                f"morph mean {mean['logexp_morph']:.0f} %, smallest {lo['logexp_morph']:.0f} %"
                " (far end)")
    lin, mor = m[0]["linear_blend"]["0.5"], m[0]["logexp_morph"]["0.5"]
    if case["name"] == "Strip":
        return (f"t = 0.5, largest edge-length error (vs lengths interpolated V → N): "
                f"linear blend {100 * lin:.0f} %, LogExp morph {100 * mor:.1f} %")
    rest = m[0]["source"]
    return (f"t = 0.5, arm length (centre line): linear blend {lin:.2f} "
            f"({100 * lin / rest:.0f} % of rest), LogExp morph {mor:.2f} "
            f"({100 * mor / rest:.0f} %)")


def headline(case, fig):
    return _figure_line(case, fig) + (
        f"; ratio linear / morph {fig['ratio_linear_over_morph_at_0.5']:.3g}")


# ============================================================================ replay check

_CHECK_SCRIPT = """
import sys
import bpy
import numpy as np
assert not hasattr(bpy.types, "LOGEXP_OT_morph_bind"), "the extension is loaded"
assert "logexp_deform" not in sys.modules
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
data = np.load(sys.argv[2], allow_pickle=True)
out = {}
for key in data.files:
    if not key.endswith("|positions"):
        continue
    scene_name, obj_name = key[:-len("|positions")].split("/", 1)
    scene, obj = bpy.data.scenes[scene_name], bpy.data.objects[obj_name]
    bpy.context.window.scene = scene
    bpy.context.evaluated_depsgraph_get()
    frames = data[key[:-len("|positions")] + "|frames"]
    got = []
    for f in frames:
        scene.frame_set(int(f))
        dg = bpy.context.evaluated_depsgraph_get()
        ev = obj.evaluated_get(dg)
        me = ev.to_mesh()
        buf = np.empty(len(me.vertices) * 3, dtype=np.float32)
        me.attributes["position"].data.foreach_get("vector", buf)
        ev.to_mesh_clear()
        got.append(buf.reshape(-1, 3))
    out[key[:-len("|positions")]] = np.stack(got)
np.savez(sys.argv[3], **out)
print("@@DONE@@")
"""


def check_blend_without_extension(blend, expected):
    """Replay every animated object of ``blend`` in a fresh Blender without the extension.

    Returns {"scene/object": {"max_gap": ..., ...}}: the gap to the positions recorded here
    after the bake, and for baked morphs the gap to the live morph at the baked frames."""
    with tempfile.TemporaryDirectory(prefix="logexp_morph_check_") as tmp:
        want = os.path.join(tmp, "expected.npz")
        got_path = os.path.join(tmp, "got.npz")
        payload = {}
        for name, item in expected.items():
            payload[name + "|positions"] = item["positions"]
            payload[name + "|frames"] = np.asarray(item["frames"])
        np.savez(want, **payload)
        env = dict(os.environ, BLENDER_USER_RESOURCES=tmp, PYTHONPATH="")
        proc = subprocess.run([sys.executable, "-c", _CHECK_SCRIPT, blend, want, got_path],
                              env=env, capture_output=True, text=True, timeout=300, cwd=tmp)
        if "@@DONE@@" not in proc.stdout:
            raise RuntimeError("reopening the .blend without the extension failed:\n"
                               + proc.stdout[-3000:] + proc.stderr[-3000:])
        got = dict(np.load(got_path))
    report = {}
    for name, item in expected.items():
        entry = {"frames": len(item["frames"]),
                 "max_gap_to_this_session": float(np.abs(got[name] - item["positions"]).max())}
        if "live" in item:
            idx = [item["frames"].index(f) for f in item["samples"]]
            entry["max_gap_to_live_morph_at_baked_frames"] = float(
                np.abs(got[name][idx] - item["live"][idx]).max())
        report[name] = entry
    return report


# ============================================================================ entry point

def run(out_dir, only=(), check=True, core=None):
    """Build, render and save the morph cases; returns the paths written.

    ``only``: build only the cases whose picture name contains one of these strings (as
    demo.py's --only); ``check``: reopen the saved .blend without the extension;
    ``core``: the extension's core package, to compare the operator's result with
    ``core.morph.bind`` directly."""
    cases = [c for c in CASES if not only or any(o in c["picture"] for o in only)]
    if not cases:
        return []
    started = time.perf_counter()
    bpy.ops.wm.read_homefile(use_empty=True)
    placeholder = bpy.context.window.scene
    written, scenes, figures, expected = [], [], {}, {}
    for case in cases:
        scene, fig, exp = build_case(case, core)
        t_render = time.perf_counter()
        path = S.render(scene, os.path.join(out_dir, case["picture"]), frame=S.FRAME_START)
        fig["seconds"] = round(fig["seconds"] + time.perf_counter() - t_render, 2)
        written.append(path)
        scenes.append(scene)
        fig["picture"] = case["picture"]
        fig["headline"] = headline(case, fig)
        figures[case["name"]] = fig
        for name, item in exp.items():
            expected[f"{scene.name}/{name}"] = item
        print(f"[demo] {case['name']} morph -> {case['picture']} ({fig['seconds']:.1f} s): "
              f"{fig['headline']}")

    S.activate(scenes[0])
    bpy.data.scenes.remove(placeholder)
    for scene in scenes:
        scene.frame_set(S.FRAME_START)
    S.viewport_object_colours()
    blend = os.path.join(out_dir, BLEND_NAME)
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
    written.append(blend)
    if check:
        replay = check_blend_without_extension(blend, expected)
        figures["_blend_check"] = replay
        worst = max(r["max_gap_to_this_session"] for r in replay.values())
        worst_live = max(r.get("max_gap_to_live_morph_at_baked_frames", 0.0)
                         for r in replay.values())
        print(f"[demo] {BLEND_NAME} reopened without the extension: {len(replay)} objects "
              f"over {S.FRAME_END - S.FRAME_START + 1} frames play as built (max difference "
              f"{worst:.1e}); the baked morphs match the live morph at the baked frames to "
              f"{worst_live:.1e}")
    figures["_seconds"] = round(time.perf_counter() - started, 2)
    path = os.path.join(out_dir, FIGURES_NAME)
    with open(path, "w") as fh:
        json.dump(figures, fh, indent=2)
        fh.write("\n")
    written.append(path)
    return written
