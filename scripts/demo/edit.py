"""Poisson editing: one handle bends a 0.5 x 0.5 x 8 bar 90 deg and twists it 180 and 360
deg (an Empty keyed over frames 1-25; the twists in its X Euler channel, so a turn is a turn):
LogExp Edit beside Blender's Laplacian Deform with a Hook and LogExp Edit with the Linear
Matrices blend. edit_figures.json has per bar the per-face stretch, the turn and the area of
its cross-sections; logexp_edit_demo.blend has the LogExp bars baked (logexp_edit_*.pc2).
"""

import math
import os
import time

import bpy
import numpy as np
from mathutils import Euler, Vector

from ..common import blender as B
from ..common.meshes import arc_end, quad_bar, section_areas
from . import replay
from . import scene as S

PICTURE = "edit_bend_twist.png"
PICTURES = (PICTURE,)
BLEND_NAME = "logexp_edit_demo.blend"
FIGURES_NAME = "edit_figures.json"

WIDTH, LENGTH = 0.5, 8.0
ALONG = 64
ANCHOR, HANDLE, BOTH = "Anchor", "Handle", "Anchor+Handle"

CASES = (  # key, row label, how the Empty is keyed
    ("bend90", "bend 90°", {"bend_deg": 90.0}),
    ("twist180", "twist 180°", {"twist_deg": 180.0}),
    ("twist360", "twist 360°", {"twist_deg": 360.0}),
)
METHODS = (  # key, column title, subtitle, colour
    ("logexp", "LogExp Edit", "blend Log-Exp", S.LOGEXP),
    ("laplacian", "Laplacian Deform + Hook", "Blender's modifier, Repeat 1", S.BLENDER_EULER),
    ("linear", "LogExp Edit", "blend Linear Matrices (comparison)", S.PURPLE),
)
# Layout in label units; the orthographic camera is VIEW_WIDTH wide, tilted VIEW_TILT_DEG from
# straight down towards -y, aimed at the origin.
VIEW_WIDTH, VIEW_TILT_DEG = 30.5, 38.0
ROW_LABEL_U = -0.492
COLUMNS_U = (-0.268, 0.045, 0.358)
ROWS_V = {"bend90": 0.012, "twist180": -0.074, "twist360": -0.161}  # the bar's foot at rest
LABEL_DROP = 0.030


def _section_turns(X, rings):
    """Turn (degrees) of every ring about the bar's axis, unwrapped from the anchor end: the
    angle of its first corner about the ring's centre in the y-z plane."""
    rel = X[rings][:, 0, :] - X[rings].mean(axis=1)
    angle = np.unwrap(np.arctan2(rel[:, 2], rel[:, 1]))
    return np.degrees(angle - angle[0])


def measure(core_mesh, rest, tris, rings, X):
    """Stretch, face rotations and cross-sections of positions ``X`` (local space)."""
    d = core_mesh.face_distortion(rest, X, tris)
    finite = np.isfinite(d.stretch)
    stretch = d.stretch[finite]
    turns = _section_turns(X, rings)
    areas = section_areas(X, rings) / section_areas(rest, rings)
    middle = np.abs(rest[tris].mean(axis=1)[:, 0] - 0.5 * LENGTH) < 0.5 * LENGTH / ALONG + 1e-9
    return {
        "stretch_median": float(np.median(stretch)),
        "stretch_p95": float(np.percentile(stretch, 95)),
        "stretch_max": float(stretch.max()),
        "flipped_or_flat_faces": int(np.count_nonzero(~finite)),
        "face_rotation_mid_deg": float(np.degrees(np.median(d.angle[middle]))),
        "section_turn_mid_deg": float(turns[len(rings) // 2]),  # about x: for the twists
        "section_turn_profile_deg": [round(float(a), 2) for a in turns[::8]],
        "section_area_min_ratio": float(areas.min()),
        "section_area_max_ratio": float(areas.max()),
        "section_area_mid_ratio": float(areas[len(rings) // 2]),
    }


# ============================================================================ Blender side

def _bar(name, coll, bar, color, material, location):
    """The bar with its vertex groups; the z sides dark, the rest light (a twist shows as
    bands along the bar)."""
    V, quads, _, side = bar
    x = V[:, 0]
    ends = {ANCHOR: x < 1e-6, HANDLE: x > LENGTH - 1e-6}
    ends[BOTH] = ends[ANCHOR] | ends[HANDLE]
    obj = B.mesh_object(name, V, quads, coll,
                        groups={g: np.flatnonzero(m) for g, m in ends.items()})
    obj.color = S.rgba(color)
    obj.location = location
    obj.data.materials.append(material(S.fade(color, 0.45)))
    obj.data.materials.append(material(color))
    obj.data.polygons.foreach_set("material_index", (side == 1).astype(np.int32))
    return obj


def _control(name, coll, location, spec):
    """An Empty at the handle, keyed over frames 1-25: along a bend's arc, or a twist in
    its X Euler channel."""
    ctrl = bpy.data.objects.new(name, None)
    coll.objects.link(ctrl)
    ctrl.empty_display_type = "ARROWS"
    ctrl.empty_display_size = 0.6
    ctrl.location = location
    ctrl.rotation_mode = "XYZ"
    base = np.array(location)
    if "twist_deg" in spec:
        for f, deg in ((S.FRAME_START, 0.0), (S.FRAME_END, spec["twist_deg"])):
            S.key_transform(ctrl, f, euler=(deg, 0.0, 0.0))
    else:
        for f in S.FRAMES:
            turn = math.radians(spec["bend_deg"]) * (f - S.FRAME_START) / (len(S.FRAMES) - 1)
            S.key_transform(ctrl, f, location=tuple(base + arc_end(LENGTH, turn)
                                                    - [LENGTH, 0.0, 0.0]),
                            euler=(0.0, 0.0, math.degrees(turn)))
    B.set_interpolation(ctrl)
    return ctrl


def _bind_laplacian(scene, obj, ctrl, repeat=1):
    """Hook on the handle group (driven by ``ctrl``), then Laplacian Deform with ``repeat``
    iterations on anchors and handles, bound at rest. Repeat is set before the bind: a bound
    modifier rebuilds its system when it changes, from wherever the handle is then."""
    bpy.context.view_layer.update()
    hook = obj.modifiers.new("Hook", "HOOK")
    hook.object = ctrl
    hook.vertex_group = HANDLE
    hook.matrix_inverse = ctrl.matrix_world.inverted() @ obj.matrix_world  # no jump at rest
    lap = obj.modifiers.new("LaplacianDeform", "LAPLACIANDEFORM")
    lap.vertex_group = BOTH
    lap.iterations = repeat
    S.select_only(scene, [obj])
    with bpy.context.temp_override(object=obj, active_object=obj):
        B.op(bpy.ops.object.laplaciandeform_bind, modifier=lap.name)
    bpy.context.view_layer.update()  # the bind happens at the next evaluation
    if not lap.is_bind:
        raise RuntimeError(f"{obj.name}: Laplacian Deform did not bind")


def _bind_logexp(scene, obj, ctrl, blend):
    s = obj.logexp_edit
    s.anchor_group = ANCHOR
    s.blend = blend
    item = s.handles.add()
    item.vertex_group = HANDLE
    item.control = ctrl
    s.frame_start, s.frame_end = S.FRAME_START, S.FRAME_END
    S.select_only(scene, [obj])
    B.op(bpy.ops.logexp.edit_bind)


def _bind(scene, obj, ctrl, method, repeat=1):
    scene.frame_set(S.FRAME_START)
    t0 = time.perf_counter()
    if method == "laplacian":
        _bind_laplacian(scene, obj, ctrl, repeat)
    else:
        _bind_logexp(scene, obj, ctrl, "LOGEXP" if method == "logexp" else "LINEAR")
    return time.perf_counter() - t0


# ============================================================================ the picture

VIEW = Euler((math.radians(VIEW_TILT_DEG), 0.0, 0.0), "XYZ")
VIEW_AXES = np.array(VIEW.to_matrix())  # columns: right, up, back


def _origin(case, column):
    """Where a bar's anchor end sits: the point of z = 0 the camera shows at its column and
    row, less half the bar's span (a bend spans length / (pi / 2) from the anchor)."""
    u, v = COLUMNS_U[column], ROWS_V[case]
    span = LENGTH / (0.5 * math.pi) if case.startswith("bend") else LENGTH
    return (u * VIEW_WIDTH - 0.5 * span, v * VIEW_WIDTH / VIEW_AXES[1, 1], 0.0)


def _bar_text(case, f):
    if case.startswith("bend"):
        first = f"stretch p95 {f['stretch_p95']:.2f}, median {f['stretch_median']:.2f}"
    elif f["section_area_mid_ratio"] < 0.05:  # a collapsed section has no turn to tell
        first = f"middle collapsed, stretch p95 {f['stretch_p95']:.2f}"
    else:
        first = (f"middle turned {abs(f['section_turn_mid_deg']):.0f}°, stretch p95 "
                 f"{f['stretch_p95']:.2f}")
    return first, f"thinnest cross-section {100 * f['section_area_min_ratio']:.0f} %"


def _picture(scene, deco, cases_fig):
    cam = S.camera(scene, deco, Vector(tuple(60.0 * VIEW_AXES[:, 2])), VIEW,
                   ortho_scale=VIEW_WIDTH)
    top = S.TOP
    S.label(cam, deco, "One handle bends and twists a bar: LogExp Edit vs Blender's Laplacian "
            "Deform", -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"a bar {WIDTH:g} × {WIDTH:g} × {LENGTH:g} anchored at its left end, an "
            "Empty moving its right end (through a Hook for Laplacian Deform); frame 25",
            -0.49, top - 0.060, 0.0165)
    for u, (_, title, sub, color) in zip(COLUMNS_U, METHODS):
        S.label(cam, deco, title, u, top - 0.097, 0.022, color, align="CENTER")
        S.label(cam, deco, sub, u, top - 0.122, 0.0165, color, align="CENTER")
    for case, row_label, _ in CASES:
        v = ROWS_V[case]
        for k, text in enumerate(row_label.split(" ")):
            S.label(cam, deco, text, ROW_LABEL_U, v + 0.006 - 0.024 * k, 0.019, S.INK)
        for u, (method, _, _, color) in zip(COLUMNS_U, METHODS):
            for k, text in enumerate(_bar_text(case, cases_fig[case][method])):
                S.label(cam, deco, text, u, v - LABEL_DROP - 0.021 * k, 0.0155, color,
                        align="CENTER")
    for k, text in enumerate((
            ("stretch: per-face |log S| of the map from rest, 0 = rigid; a true bend needs "
             "±0.05 here, a true 360° twist 0.14 (shear)"),
            ("Laplacian Deform and the linear blend see only the Empty's matrix, at 360° the "
             "same as at rest; LogExp Edit counts the turns"))):
        S.label(cam, deco, text, -0.49, -top + 0.048 - 0.025 * k, 0.0155)


# ============================================================================ entry point

def run(out_dir, core, pictures, check=True):
    """Build, measure, bake, render and save the edit demo; returns the paths written."""
    if PICTURE not in pictures:
        return []
    started = time.perf_counter()
    poisson = core.poisson
    placeholder = S.fresh_file()
    scene = S.new_scene("Poisson edit", materials=True)
    S.activate(scene)
    bpy.data.scenes.remove(placeholder)
    anim = S.collection(scene, "Bars (LogExp baked, Laplacian Deform live)")
    controls = S.collection(scene, "Control Empties")
    deco = S.collection(scene, "Labels")
    material = S.Materials("edit demo", 0.6)

    bar = quad_bar(WIDTH, LENGTH, 4, ALONG)
    objects, t_bind = {}, {}
    for case, row_label, spec in CASES:
        for i, (method, title, sub, color) in enumerate(METHODS):
            origin = _origin(case, i)
            obj = _bar(f"Bar {row_label} ({title}, {sub.split(',')[0]})", anim, bar, color,
                       material, origin)
            ctrl = _control(f"Empty {row_label} ({method})", controls,
                            (origin[0] + LENGTH, origin[1], origin[2]), spec)
            t_bind[(case, method)] = _bind(scene, obj, ctrl, method)
            objects[(case, method)] = obj
    S.select_only(scene, [])

    first = next(iter(objects.values())).data
    rest, tris, rings = B.rest(first), B.loop_triangles(first), bar[2]
    live = dict(zip(objects, S.sample_positions(scene, list(objects.values()))))
    cases_fig = {}
    for case, row_label, spec in CASES:
        cases_fig[case] = {"control": spec, "label": row_label}
        for method, *_ in METHODS:
            fig = measure(core.mesh, rest, tris, rings, live[(case, method)][-1])
            fig["bind_s"] = round(t_bind[(case, method)], 3)
            cases_fig[case][method] = fig
    repeat_fig = _laplacian_repeats(scene, anim, controls, material, bar, core.mesh, rest, tris)

    # Bake the LogExp bars to point caches beside the saved .blend (relative paths).
    blend = os.path.join(out_dir, BLEND_NAME)
    S.viewport_shading("MATERIAL")
    S.save_blend(blend)
    caches = []
    for (case, method), obj in objects.items():
        if method != "laplacian":
            obj.logexp_edit.cache_path = f"//logexp_edit_{case}_{method}.pc2"
            S.select_only(scene, [obj])
            B.op(bpy.ops.logexp.edit_bake)
            caches.append(bpy.path.abspath(obj.logexp_edit.cache_path))
    S.select_only(scene, [])
    baked = dict(zip(objects, S.sample_positions(scene, list(objects.values()))))

    _picture(scene, deco, cases_fig)
    material.colour_the_rest(scene)
    path = S.render(scene, os.path.join(out_dir, PICTURE), frame=S.FRAME_END)
    scene.frame_set(S.FRAME_START)
    S.save_blend(blend)

    out = {
        "mesh": {"vertices": len(bar[0]), "quads": len(bar[1]), "triangles": len(tris),
                 "size": [LENGTH, WIDTH, WIDTH], "anchor": "x = 0", "handle": f"x = {LENGTH:g}"},
        "stretch": "per-face |log S| of core.mesh.face_distortion(rest, "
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
                 "max_gap_baked_vs_live": max(float(np.abs(baked[k] - live[k]).max())
                                              for k in objects)},
        "picture": PICTURE,
    }
    for case, row_label, _ in CASES:
        parts = []
        for method, *_ in METHODS:
            f = cases_fig[case][method]
            turn = (f"mid faces turned {f['face_rotation_mid_deg']:.0f}°" if case == "bend90"
                    else f"mid section turned {f['section_turn_mid_deg']:.0f}°")
            parts.append(f"{method} stretch p95 {f['stretch_p95']:.3f} (median "
                         f"{f['stretch_median']:.3f}), {turn}")
        print(f"[demo] edit {row_label}: " + "; ".join(parts))
    if check:
        expected = {f"{scene.name}/{obj.name}": {"frames": S.FRAMES, "positions": baked[key],
                                                 "live": live[key], "samples": S.FRAMES}
                    for key, obj in objects.items()}
        c = out["_blend_check"] = replay.summary(replay.check(blend, expected),
                                                 "max_gap_to_live_edit")
        print(f"[demo] {BLEND_NAME} reopened without the extension: {c['objects']} bars over "
              f"{c['frames']} frames play as built (max difference "
              f"{c['max_gap_to_this_session']:.1e}; to the live edit "
              f"{c['max_gap_to_live_edit']:.1e})")
    fig_path = S.write_json(out_dir, FIGURES_NAME, out, started)
    print(f"[demo] edit -> {PICTURE} ({out['_seconds']:.1f} s)")
    return [path, blend] + caches + [fig_path]


def _laplacian_repeats(scene, anim, controls, material, bar, core_mesh, rest, tris,
                       repeats=(1, 2, 5, 10)):
    """Laplacian Deform on the bend and the 180 deg twist with more Repeat iterations
    (objects made, measured at frame 25 and removed; not in the picture)."""
    out = {}
    for repeat in repeats:
        out[str(repeat)] = {}
        for case, _, spec in CASES[:2]:
            obj = _bar("repeat probe", anim, bar, S.BLENDER_EULER, material, (0.0, 40.0, 0.0))
            ctrl = _control("repeat probe empty", controls, (LENGTH, 40.0, 0.0), spec)
            _bind(scene, obj, ctrl, "laplacian", repeat)
            scene.frame_set(S.FRAME_END)
            fig = measure(core_mesh, rest, tris, bar[2], B.evaluated(obj))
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
