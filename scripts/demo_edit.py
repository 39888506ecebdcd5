"""`make demo`, Poisson editing: one handle bends and twists a bar, beside Blender's Laplacian
Deform modifier on the same mesh and vertex groups.

Called from scripts/demo.py (``demo_edit.run(out_dir, ...)``) once the extension is registered;
``python scripts/demo_edit.py [--output out/demo]`` runs it alone. One generated bar (0.5 x 0.5 x
8 along x, 64 segments along, 4 across each side, grid caps), anchored at x = 0 (group "Anchor")
with a handle at x = 8 (group "Handle") moved by an Empty. Three setups, keyed over frames 1-25:

- bend 90 deg: the Empty turned 90 deg about z (an axis across the bar) and carried along the arc
  a bend of the bar puts its end on (as a user grabs and turns the end);
- twist 180 deg and twist 360 deg: the Empty keyed in its X Euler channel 0 -> 180 / 360 deg
  (about the bar's own axis), so the turn is a real turn and not its matrix.

Each setup is built three times, side by side: LogExp Edit (``logexp.edit_bind``, blend
Log-Exp), Blender's Laplacian Deform (a Hook modifier on "Handle" driven by the same kind of
Empty, then Laplacian Deform on "Anchor+Handle", bound with ``object.laplaciandeform_bind``,
Repeat left at its default) and LogExp Edit with the comparison blend Linear Matrices.

Writes edit_bend_twist.png (a Workbench render of frame 25 of the saved file), edit_figures.json
(per face ``|log S|`` of ``core.poisson.face_distortion``: median, 95th percentile and maximum;
the turn of the cross-sections along the bar; the smallest cross-section area) and
logexp_edit_demo.blend with its point caches (logexp_edit_*.pc2): the LogExp objects are baked
with ``logexp.edit_bake`` to a Mesh Cache modifier, the Laplacian Deform objects keep their
modifiers, so the file plays without the extension. The file is reopened in a fresh Blender
without the extension and replayed frame by frame against what was evaluated live here.
"""

import json
import math
import os
import sys
import time

import _demo_scene as S
import bpy
import numpy as np

PICTURE = "edit_bend_twist.png"
BLEND_NAME = "logexp_edit_demo.blend"
FIGURES_NAME = "edit_figures.json"

WIDTH, LENGTH = 0.5, 8.0
ACROSS, ALONG = 4, 64  # edges per side of the cross-section, segments along the bar
ANCHOR, HANDLE, BOTH = "Anchor", "Handle", "Anchor+Handle"

LAPLACIAN = S.BLENDER_EULER  # Blender's own tool: orange, as in the other pictures
LOGEXP = S.LOGEXP
LINEAR = (0.55, 0.36, 0.72)

# (key, row label, Empty keyed how)
CASES = (
    ("bend90", "bend 90°", {"bend_deg": 90.0}),
    ("twist180", "twist 180°", {"twist_deg": 180.0}),
    ("twist360", "twist 360°", {"twist_deg": 360.0}),
)
# (key, column title, subtitle, colour)
METHODS = (
    ("logexp", "LogExp Edit", "blend Log-Exp", LOGEXP),
    ("laplacian", "Laplacian Deform + Hook", "Blender's modifier, Repeat 1", LAPLACIAN),
    ("linear", "LogExp Edit", "blend Linear Matrices (comparison)", LINEAR),
)
# Layout in picture units (as _demo_scene.label takes them: u from -0.5 to 0.5 of the width, v
# from -0.281 to 0.281, both fractions of the width). The camera is orthographic, VIEW_WIDTH
# world units wide, tilted VIEW_TILT_DEG from straight down towards -y, aimed at the origin.
VIEW_WIDTH = 30.5
VIEW_TILT_DEG = 38.0
ROW_LABEL_U = -0.492
COLUMNS_U = (-0.268, 0.045, 0.358)  # centre of each method's column
ROWS_V = {"bend90": 0.012, "twist180": -0.074, "twist360": -0.161}  # bar axis at rest (bend:
# its straight foot)
LABEL_DROP = 0.030  # per-bar figures this far below the bar


# ============================================================================ the mesh

def bar_mesh(width=WIDTH, length=LENGTH, across=ACROSS, along=ALONG):
    """Closed box bar along x from 0 to ``length``: rings of quads and a grid on each cap.

    Returns (vertices (n, 3), quads [(a, b, c, d)], ring indices (along + 1, 4 across),
    face side per quad: 0 for y sides, 1 for z sides, 2 for the caps)."""
    n = across
    t = np.linspace(-0.5 * width, 0.5 * width, n + 1)
    # Counter-clockwise (y, z) around the x axis, starting at the (-y, -z) corner.
    ring = ([(t[i], t[0]) for i in range(n)] + [(t[n], t[i]) for i in range(n)]
            + [(t[n - i], t[n]) for i in range(n)] + [(t[0], t[n - i]) for i in range(n)])
    ring = np.asarray(ring)
    k = len(ring)
    xs = np.linspace(0.0, length, along + 1)
    V = [np.column_stack([np.full(k, x), ring]) for x in xs]
    rings = np.arange((along + 1) * k).reshape(along + 1, k)
    quads, side = [], []
    edge_side = [1, 0, 1, 0]  # ring edges: bottom (z side), +y side, top (z side), -y side
    for a in range(along):
        for j in range(k):
            quads.append((rings[a, j], rings[a, (j + 1) % k], rings[a + 1, (j + 1) % k],
                          rings[a + 1, j]))
            side.append(edge_side[j // n])
    count = (along + 1) * k
    extra = []
    for ring_row, x, flip in ((0, 0.0, True), (along, length, False)):
        grid = {}
        for j, (y, z) in enumerate(ring):
            grid[(round((y - t[0]) / (t[1] - t[0])),
                  round((z - t[0]) / (t[1] - t[0])))] = rings[ring_row, j]
        for i in range(1, n):
            for j in range(1, n):
                grid[(i, j)] = count + len(extra)
                extra.append((x, t[i], t[j]))
        for i in range(n):
            for j in range(n):
                q = (grid[(i, j)], grid[(i + 1, j)], grid[(i + 1, j + 1)], grid[(i, j + 1)])
                quads.append(q[::-1] if flip else q)  # outward normals
                side.append(2)
    V = np.vstack(V + [np.asarray(extra)])
    return V, quads, rings, np.asarray(side)


def _section_turns(X, rings):
    """Turn (degrees) of every ring about the bar's axis relative to rest, unwrapped from the
    anchor end: the angle of its first corner about the ring's centre, in the y-z plane."""
    P = X[rings]  # (r, k, 3)
    rel = P[:, 0, :] - P.mean(axis=1)
    angle = np.unwrap(np.arctan2(rel[:, 2], rel[:, 1]))
    return np.degrees(angle - angle[0])


def _section_areas(X, rings):
    P = X[rings]
    P = P - P.mean(axis=1, keepdims=True)
    return 0.5 * np.linalg.norm(np.cross(P, np.roll(P, -1, axis=1)).sum(axis=1), axis=1)


# ============================================================================ Blender side

def _materials():
    """Flat viewport colours: Workbench "Material" colouring reads ``diffuse_color``."""
    cache = {}

    def get(rgb):
        key = tuple(round(c, 4) for c in rgb)
        if key not in cache:
            mat = bpy.data.materials.new(f"edit demo {key}")
            mat.diffuse_color = S._rgba(rgb)
            mat.roughness = 0.6
            cache[key] = mat
        return cache[key]

    return get


def _bar_object(name, coll, V, quads, side, color, material, location):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in V], [], [tuple(int(i) for i in q)
                                                              for q in quads])
    mesh.update()
    # The z sides (top and bottom at rest) dark, the y sides and caps light: a twist then shows
    # as bands along the bar.
    mesh.materials.append(material(S.fade(color, 0.45)))
    mesh.materials.append(material(color))
    mesh.polygons.foreach_set("material_index", (side == 1).astype(np.int32))
    obj = S.add_object(name, mesh, coll, color)
    obj.location = location
    x = np.asarray(V)[:, 0]
    for group, mask in ((ANCHOR, x < 1e-6), (HANDLE, x > LENGTH - 1e-6),
                        (BOTH, (x < 1e-6) | (x > LENGTH - 1e-6))):
        vg = obj.vertex_groups.new(name=group)
        vg.add([int(i) for i in np.flatnonzero(mask)], 1.0, "REPLACE")
    return obj


def _empty(name, coll, location):
    ctrl = bpy.data.objects.new(name, None)
    coll.objects.link(ctrl)
    ctrl.empty_display_type = "ARROWS"
    ctrl.empty_display_size = 0.6
    ctrl.location = location
    ctrl.rotation_mode = "XYZ"
    return ctrl


def _key_control(ctrl, spec):
    """Key the Empty over frames 1-25: a bend along the arc, or a twist in one Euler channel."""
    base = np.array(ctrl.location)
    if "twist_deg" in spec:
        for f, deg in ((S.FRAME_START, 0.0), (S.FRAME_END, spec["twist_deg"])):
            S.key_transform(ctrl, f, euler=(deg, 0.0, 0.0))
        S.set_interpolation(ctrl, "LINEAR")
        return
    frames = range(S.FRAME_START, S.FRAME_END + 1)
    for f in frames:
        t = (f - S.FRAME_START) / (S.FRAME_END - S.FRAME_START)
        turn = math.radians(spec["bend_deg"]) * t
        if turn == 0.0:
            end = np.array([LENGTH, 0.0, 0.0])
        else:
            radius = LENGTH / turn
            end = np.array([radius * math.sin(turn), radius * (1.0 - math.cos(turn)), 0.0])
        S.key_transform(ctrl, f, location=tuple(base + end - [LENGTH, 0.0, 0.0]),
                        euler=(0.0, 0.0, math.degrees(turn)))
    S.set_interpolation(ctrl, "LINEAR")


def _op(op, **kw):
    result = op(**kw)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{op.idname_py()}({kw}) returned {result}")


def _bind_laplacian(scene, obj, ctrl, repeat=1):
    """Hook on the handle group (driven by ``ctrl``), then Laplacian Deform (``repeat``
    iterations) on anchors and handles, bound at rest.

    Repeat is set before the bind: changing it on a bound modifier rebuilds its system at the
    next evaluation, and a system rebuilt with the handle already moved gives another shape
    (the 90 deg bend here: median stretch 0.097 instead of 0.093)."""
    bpy.context.view_layer.update()
    hook = obj.modifiers.new("Hook", "HOOK")
    hook.object = ctrl
    hook.vertex_group = HANDLE
    # The hook's offset at rest: ctrl^-1 obj, so the handle does not jump at frame 1.
    hook.matrix_inverse = ctrl.matrix_world.inverted() @ obj.matrix_world
    lap = obj.modifiers.new("LaplacianDeform", "LAPLACIANDEFORM")
    lap.vertex_group = BOTH
    lap.iterations = repeat
    S.select_only(scene, [obj])
    with bpy.context.temp_override(object=obj, active_object=obj):
        _op(bpy.ops.object.laplaciandeform_bind, modifier=lap.name)
    bpy.context.view_layer.update()  # the bind happens at the next evaluation
    if not lap.is_bind:
        raise RuntimeError(f"{obj.name}: Laplacian Deform did not bind")
    return lap


def _bind_logexp(scene, obj, ctrl, blend):
    s = obj.logexp_edit
    s.anchor_group = ANCHOR
    s.blend = blend
    item = s.handles.add()
    item.vertex_group = HANDLE
    item.control = ctrl
    s.frame_start, s.frame_end = S.FRAME_START, S.FRAME_END
    S.select_only(scene, [obj])
    _op(bpy.ops.logexp.edit_bind)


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


def _rest(mesh):
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", buf)
    return buf.reshape(-1, 3).astype(np.float64)


# ============================================================================ measures

def measure(poisson, rest, tris, rings, X):
    """Stretch statistics, face rotations and cross-sections of positions ``X`` (the object's
    local space)."""
    d = poisson.face_distortion(rest, tris, X)
    finite = np.isfinite(d.stretch)
    stretch = d.stretch[finite]
    turns = _section_turns(X, rings)
    areas = _section_areas(X, rings) / _section_areas(rest, rings)
    centroid_x = rest[tris].mean(axis=1)[:, 0]
    middle = np.abs(centroid_x - 0.5 * LENGTH) < 0.5 * LENGTH / ALONG + 1e-9
    return {
        "stretch_median": float(np.median(stretch)),
        "stretch_p95": float(np.percentile(stretch, 95)),
        "stretch_max": float(stretch.max()),
        "flipped_or_flat_faces": int(np.count_nonzero(~finite)),
        "face_rotation_mid_deg": float(np.degrees(np.median(d.angle[middle]))),
        # About the bar's rest axis (x), unwrapped from the anchor: meaningful for the twists.
        "section_turn_mid_deg": float(turns[len(rings) // 2]),
        "section_turn_profile_deg": [round(float(a), 2) for a in turns[::8]],
        "section_area_min_ratio": float(areas.min()),
        "section_area_max_ratio": float(areas.max()),
        "section_area_mid_ratio": float(areas[len(rings) // 2]),
    }


# ============================================================================ the picture

def _view():
    """Camera rotation and its right and up axes in world space."""
    from mathutils import Euler

    rot = Euler((math.radians(VIEW_TILT_DEG), 0.0, 0.0), "XYZ")
    R = np.array(rot.to_matrix())
    return rot, R[:, 0], R[:, 1], R[:, 2]


def _world(u, v):
    """The point on the plane z = 0 that the camera shows at picture position (u, v)."""
    up = _view()[2]
    # u = x / W; v = y cos(tilt) / W for points with z = 0 (the camera aims at the origin).
    return np.array([u * VIEW_WIDTH, v * VIEW_WIDTH / up[1], 0.0])


def _origin(case, column):
    """Where a bar's anchor end sits: its column and row; the bend is centred on its column
    (its arc spans x 0 .. length / (pi / 2) from the anchor)."""
    p = _world(COLUMNS_U[column], ROWS_V[case])
    span = LENGTH / (0.5 * math.pi) if case.startswith("bend") else LENGTH
    return (float(p[0] - 0.5 * span), float(p[1]), 0.0)


def _camera(scene, coll):
    from mathutils import Vector

    rot, _, _, back = _view()
    data = bpy.data.cameras.new(f"{scene.name} camera")
    data.type = "ORTHO"
    data.ortho_scale = VIEW_WIDTH
    data.clip_start, data.clip_end = 0.1, 200.0
    cam = S.add_object(f"{scene.name} camera", data, coll)
    cam.rotation_euler = rot
    cam.location = Vector(tuple(60.0 * back))
    scene.camera = cam
    return cam


def _bar_text(case, f):
    """Two lines under each bar."""
    if case.startswith("bend"):
        first = f"stretch p95 {f['stretch_p95']:.2f}, median {f['stretch_median']:.2f}"
    elif f["section_area_mid_ratio"] < 0.05:  # a collapsed section has no turn to tell
        first = f"middle collapsed, stretch p95 {f['stretch_p95']:.2f}"
    else:
        first = (f"middle turned {abs(f['section_turn_mid_deg']):.0f}°, stretch p95 "
                 f"{f['stretch_p95']:.2f}")
    return first, f"thinnest cross-section {100 * f['section_area_min_ratio']:.0f} %"


def _picture(scene, deco, figures):
    cam = _camera(scene, deco)
    top = S.top_edge()
    S.label(cam, deco, "One handle bends and twists a bar: LogExp Edit vs Blender's Laplacian "
            "Deform", -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"a bar {WIDTH:g} × {WIDTH:g} × {LENGTH:g} anchored at its left end, an "
            "Empty moving its right end (through a Hook for Laplacian Deform); frame 25",
            -0.49, top - 0.060, 0.0165)
    for u, (method, title, sub, color) in zip(COLUMNS_U, METHODS):
        S.label(cam, deco, title, u, top - 0.097, 0.022, color, align="CENTER")
        S.label(cam, deco, sub, u, top - 0.122, 0.0165, color, align="CENTER")
    for case, row_label, spec in CASES:
        v = ROWS_V[case]
        head, tail = row_label.split(" ")
        for k, text in enumerate((head, tail)):
            S.label(cam, deco, text, ROW_LABEL_U, v + 0.006 - 0.024 * k, 0.019, S.INK)
        for u, (method, title, sub, color) in zip(COLUMNS_U, METHODS):
            for k, text in enumerate(_bar_text(case, figures["cases"][case][method])):
                S.label(cam, deco, text, u, v - LABEL_DROP - 0.021 * k, 0.0155, color,
                        align="CENTER")
    notes = (
        ("stretch: per-face |log S| of the map from rest, 0 = rigid; a true bend needs ±0.05 "
         "here, a true 360° twist 0.14 (shear)"),
        ("Laplacian Deform and the linear blend see only the Empty's matrix, at 360° the same "
         "as at rest; LogExp Edit counts the turns"),
    )
    for k, text in enumerate(notes):
        S.label(cam, deco, text, -0.49, -top + 0.048 - 0.025 * k, 0.0155)
    return cam


def _material_colours(scene, material):
    """Objects without materials (labels) get one of their object colour."""
    for obj in scene.objects:
        data = obj.data
        if data is None or not hasattr(data, "materials") or len(data.materials):
            continue
        c = obj.color
        rgb = tuple(((x * 12.92) if x <= 0.0031308 else 1.055 * x ** (1 / 2.4) - 0.055)
                    for x in c[:3])
        data.materials.append(material(rgb))


# ============================================================================ entry point

def run(out_dir, only=(), check=True, core=None):
    """Build, measure, bake, render and save the edit demo; returns the paths written.

    ``only``: build it only when one of these strings is in the picture's name (as demo.py's
    --only); ``check``: reopen the saved .blend without the extension; ``core``: the
    extension's core package (its ``poisson`` module measures the stretch)."""
    if only and not any(o in PICTURE for o in only):
        return []
    import importlib

    started = time.perf_counter()
    package = core.__name__ if core is not None else "logexp_deform.core"
    poisson = importlib.import_module(package + ".poisson")
    os.makedirs(out_dir, exist_ok=True)

    bpy.ops.wm.read_homefile(use_empty=True)
    placeholder = bpy.context.window.scene
    scene = S.new_scene("Poisson edit")
    scene.display.shading.color_type = "MATERIAL"
    scene.render.dither_intensity = 0.0  # no noise in the flat areas: a smaller PNG
    S.activate(scene)
    bpy.data.scenes.remove(placeholder)
    anim = S.collection(scene, "Bars (LogExp baked, Laplacian Deform live)")
    controls = S.collection(scene, "Control Empties")
    deco = S.collection(scene, "Labels")
    material = _materials()

    V, quads, rings, side = bar_mesh()
    objects = {}
    t_bind = {}
    for case, row_label, spec in CASES:
        for i, (method, title, sub, color) in enumerate(METHODS):
            origin = _origin(case, i)
            name = f"Bar {row_label} ({title}, {sub.split(',')[0]})"
            obj = _bar_object(name, anim, V, quads, side, color, material, origin)
            ctrl = _empty(f"Empty {row_label} ({method})", controls,
                          (origin[0] + LENGTH, origin[1], origin[2]))
            _key_control(ctrl, spec)
            scene.frame_set(S.FRAME_START)
            t0 = time.perf_counter()
            if method == "laplacian":
                _bind_laplacian(scene, obj, ctrl)
            else:
                _bind_logexp(scene, obj, ctrl, "LOGEXP" if method == "logexp" else "LINEAR")
            t_bind[(case, method)] = time.perf_counter() - t0
            objects[(case, method)] = obj
    S.select_only(scene, [])

    rest = _rest(next(iter(objects.values())).data)
    tris = _triangles(next(iter(objects.values())).data)
    frames = list(range(S.FRAME_START, S.FRAME_END + 1))
    live = {key: [] for key in objects}
    for f in frames:
        scene.frame_set(f)
        for key, obj in objects.items():
            live[key].append(_evaluated(obj))
    live = {key: np.stack(v) for key, v in live.items()}

    cases_fig = {}
    for case, row_label, spec in CASES:
        cases_fig[case] = {"control": spec, "label": row_label}
        for method, *_ in METHODS:
            fig = measure(poisson, rest, tris, rings, live[(case, method)][-1])
            fig["bind_s"] = round(t_bind[(case, method)], 3)
            cases_fig[case][method] = fig
    # Laplacian Deform with more Repeat iterations, measured aside (not in the picture).
    repeat_fig = _laplacian_repeats(scene, anim, controls, material, V, quads, side, rings,
                                    poisson, rest, tris)

    # Bake the LogExp objects to point caches next to the .blend (relative paths).
    blend = os.path.join(out_dir, BLEND_NAME)
    S.viewport_object_colours()
    for screen in bpy.data.screens:
        for area in screen.areas:
            for space in area.spaces:
                if space.type == "VIEW_3D":
                    space.shading.color_type = "MATERIAL"
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
    caches = []
    for (case, method), obj in objects.items():
        if method == "laplacian":
            continue
        obj.logexp_edit.cache_path = f"//logexp_edit_{case}_{method}.pc2"
        S.select_only(scene, [obj])
        _op(bpy.ops.logexp.edit_bake)
        caches.append(bpy.path.abspath(obj.logexp_edit.cache_path))
    S.select_only(scene, [])
    baked = {key: [] for key in objects}
    for f in frames:
        scene.frame_set(f)
        for key, obj in objects.items():
            baked[key].append(_evaluated(obj))
    baked = {key: np.stack(v) for key, v in baked.items()}
    bake_gap = max(float(np.abs(baked[k] - live[k]).max()) for k in objects)

    figures = {"live_end": {k: v[-1] for k, v in live.items()}, "cases": cases_fig}
    _picture(scene, deco, figures)
    _material_colours(scene, material)
    scene.frame_set(S.FRAME_END)
    path = S.render(scene, os.path.join(out_dir, PICTURE), frame=S.FRAME_END)
    scene.frame_set(S.FRAME_START)
    bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
    written = [path, blend] + caches

    out = {
        "mesh": {"vertices": len(V), "quads": len(quads), "triangles": len(tris),
                 "size": [LENGTH, WIDTH, WIDTH], "anchor": "x = 0", "handle": f"x = {LENGTH:g}"},
        "stretch": "per-face |log S| of core.poisson.face_distortion(rest, triangles, "
                   "positions) at frame 25, local space",
        "physical_floor": {
            "bend90": "a bent bar's sides stretch by about +-(width / 2) / radius = "
                      f"{0.5 * WIDTH / (LENGTH / (0.5 * math.pi)):.3f}",
            "twist360": "a twist shears the sides by (turn / length) * (width / 2) = "
                        f"{2 * math.pi / LENGTH * 0.5 * WIDTH:.3f}, |log S| about that / sqrt 2"
                        f" = {2 * math.pi / LENGTH * 0.5 * WIDTH / math.sqrt(2):.3f}",
        },
        "cases": cases_fig,
        "laplacian_repeat": repeat_fig,
        "bake": {"operator": "logexp.edit_bake (Mesh Cache modifier, PC2)",
                 "max_gap_baked_vs_live": bake_gap},
        "picture": PICTURE,
    }
    lines = []
    for case, row_label, _ in CASES:
        parts = []
        for method, title, sub, _c in METHODS:
            f = cases_fig[case][method]
            turn = (f"mid faces turned {f['face_rotation_mid_deg']:.0f}°" if case == "bend90"
                    else f"mid section turned {f['section_turn_mid_deg']:.0f}°")
            parts.append(f"{method} stretch p95 {f['stretch_p95']:.3f} (median "
                         f"{f['stretch_median']:.3f}), {turn}")
        lines.append(f"[demo] edit {row_label}: " + "; ".join(parts))
    print("\n".join(lines))
    if check:
        import demo_morph

        expected = {f"{scene.name}/{obj.name}": {"frames": frames, "positions": baked[key],
                                                 "live": live[key], "samples": frames}
                    for key, obj in objects.items()}
        replay = demo_morph.check_blend_without_extension(blend, expected)
        worst = max(r["max_gap_to_this_session"] for r in replay.values())
        worst_live = max(r["max_gap_to_live_morph_at_baked_frames"] for r in replay.values())
        out["_blend_check"] = {"objects": len(replay), "frames": len(frames),
                               "max_gap_to_this_session": worst,
                               "max_gap_to_live_edit": worst_live}
        print(f"[demo] {BLEND_NAME} reopened without the extension: {len(replay)} bars over "
              f"{len(frames)} frames play as built (max difference {worst:.1e}; to the live "
              f"edit {worst_live:.1e})")
    out["_seconds"] = round(time.perf_counter() - started, 2)
    print(f"[demo] edit -> {PICTURE} ({out['_seconds']:.1f} s)")
    fig_path = os.path.join(out_dir, FIGURES_NAME)
    with open(fig_path, "w") as fh:
        json.dump(out, fh, indent=2)
        fh.write("\n")
    written.append(fig_path)
    return written


def _laplacian_repeats(scene, anim, controls, material, V, quads, side, rings, poisson, rest,
                       tris, repeats=(1, 2, 5, 10)):
    """Laplacian Deform's stretch on the bend and the 180 deg twist with more Repeat
    iterations (objects made, measured, removed)."""
    out = {}
    for repeat in repeats:
        out[str(repeat)] = {}
        for case, row_label, spec in CASES[:2]:
            obj = _bar_object("repeat probe", anim, V, quads, side, LAPLACIAN, material,
                              (0.0, 40.0, 0.0))
            ctrl = _empty("repeat probe empty", controls, (LENGTH, 40.0, 0.0))
            _key_control(ctrl, spec)
            scene.frame_set(S.FRAME_START)
            _bind_laplacian(scene, obj, ctrl, repeat)
            scene.frame_set(S.FRAME_END)
            fig = measure(poisson, rest, tris, rings, _evaluated(obj))
            keys = ("stretch_median", "stretch_p95", "section_area_min_ratio",
                    "face_rotation_mid_deg" if case == "bend90" else "section_turn_mid_deg")
            out[str(repeat)][case] = {k: fig[k] for k in keys}
            mesh, action = obj.data, ctrl.animation_data.action
            bpy.data.objects.remove(obj)
            bpy.data.objects.remove(ctrl)
            bpy.data.meshes.remove(mesh)
            bpy.data.actions.remove(action)
    scene.frame_set(S.FRAME_START)
    return out


def main(argv=None):
    import demo

    return demo.run_standalone(run, __doc__, argv)


if __name__ == "__main__":
    sys.exit(main())
