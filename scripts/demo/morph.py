"""Shape-key morphs: Blender's linear shape-key blend beside the LogExp morph on three
generated meshes (a bar twisted 270 deg, an arm bent 150 deg, a strip from a V into an N).

Each picture shows t = 0.25, 0.5, 0.75: on top Blender's blend (the key at value t), below the
morph as a user gets it (``logexp.morph_bind``, factor t), source and target at the sides.
morph_figures.json holds per case what the linear blend loses at each t; logexp_morph_demo.blend
has the keyed objects with the morph baked to in-between shape keys, replayed without the
extension against the live morph.
"""

import math
import os
import time

import bpy
import numpy as np
from mathutils import Matrix

from ..common import blender as B
from ..common.meshes import bent_arm, section_areas, twisted_bar, v_and_n_strip
from . import replay
from . import scene as S

BAR = {"length": 4.0, "width": 0.8, "depth": 0.32, "turn_deg": 270.0}
ARM = {"length": 4.0, "radius": 0.26, "bend_deg": 150.0}
STRIP = {"length": 7.0, "width": 0.44}

T_VALUES = (0.25, 0.5, 0.75)
INBETWEENS = 11  # baked keys at t = k / 12: every 2nd frame of 1-25, including the t above
BLEND_NAME = "logexp_morph_demo.blend"
FIGURES_NAME = "morph_figures.json"
LINEAR = S.BLENDER_EULER
MORPH = S.LOGEXP
REST = (0.62, 0.62, 0.65)


# ============================================================================ measures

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
PICTURES = tuple(case["picture"] for case in CASES)


def _geometry(case):
    """Source, target, polygons, the polygons drawn in a second tone (or None) and the
    measures {name: fn(X, t)} (the first is the one the ratio and the headline use)."""
    if case["name"] == "Twist":
        V, T, polys, rings, caps, wide = twisted_bar(**BAR)
        return V, T, polys, wide, {
            "smallest cross-section area": lambda X, t: float(section_areas(X, rings).min()),
            "mean cross-section area": lambda X, t: float(section_areas(X, rings).mean()),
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


def build_case(case, core):
    t0 = time.perf_counter()
    scene = S.new_scene(case["name"], light=case["light"])
    anim = S.collection(scene, "Animated (shape key, baked morph)")
    still = S.collection(scene, "Picture (static copies)")
    deco = S.collection(scene, "Labels")
    V, T, polys, tone, measures = _geometry(case)
    key = case["key"]
    linear_obj, morph_obj = (
        S.add_object(name, B.mesh(name, V, polys, case["smooth"]), anim, color)
        for name, color in ((f"{case['name']} (Blender shape key)", LINEAR),
                            (f"{case['name']} (LogExp morph, baked)", MORPH)))
    for obj in (linear_obj, morph_obj):
        B.add_shape_key(obj, key, T)
    S.activate(scene)

    # Blender's own blend: the key at value t, read from the evaluated mesh.
    block = linear_obj.data.shape_keys.key_blocks[key]
    linear = {}
    for t in T_VALUES:
        block.value = t
        linear[t] = B.evaluated(linear_obj)
    block.value = 0.0

    # The morph as a user gets it: Bind, set the factor, read the evaluated mesh.
    S.select_only(scene, [morph_obj])
    settings = morph_obj.logexp_morph
    settings.source_key, settings.target_key = "Basis", key
    B.op(bpy.ops.logexp.morph_bind)
    morph = {}
    for t in T_VALUES:
        settings.factor = t
        morph[t] = B.evaluated(morph_obj)
    plan = core.morph.bind(V, T, B.loop_triangles(morph_obj.data))  # the same, to float32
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
    B.set_interpolation(linear_obj.data.shape_keys)
    B.set_interpolation(morph_obj)
    frames = S.FRAMES
    live, plain = S.sample_positions(scene, [morph_obj, linear_obj])
    scale = float(np.linalg.norm(np.ptp(V, axis=0)))
    for name, got in (("key", plain), ("live morph", live)):
        gap = max(np.abs(got[0] - V).max(), np.abs(got[-1] - T).max()) / scale
        if gap > 1e-5:
            raise RuntimeError(f"{case['name']}: the {name} does not run from the source at "
                               f"frame {frames[0]} to the target at {frames[-1]} ({gap:.1e})")
    settings.inbetweens = INBETWEENS
    B.op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
    (baked,) = S.sample_positions(scene, [morph_obj])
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
    figures["max_gap_operator_vs_core"] = core_gap
    expected = {
        morph_obj.name: {"frames": frames, "positions": baked, "live": live,
                         "samples": figures["bake"]["frames_on_baked_keys"]},
        linear_obj.name: {"frames": frames, "positions": plain},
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
        return [S.add_object(name, B.mesh(name, X, polys, smooth), coll, color, matrix)]
    made = []
    for mask, shade, suffix in ((~tone, S.fade(color, 0.5), " (narrow sides)"),
                                (tone, color, "")):
        part = [p for p, m in zip(polys, mask) if m]
        made.append(S.add_object(name + suffix, B.mesh(name + suffix, X, part, smooth),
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
    cam = S.camera(scene, deco, (cam_xz[0], -50.0, cam_xz[1]), (0.5 * math.pi, 0.0, 0.0),
                   ortho_scale=WIDTH)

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

    top = S.TOP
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


# ============================================================================ entry point

def run(out_dir, core, pictures, check=True):
    """Build, render and save the morph cases named in ``pictures``; returns the paths."""
    started = time.perf_counter()
    placeholder = S.fresh_file()
    written, scenes, figures, expected = [], [], {}, {}
    for case in (c for c in CASES if c["picture"] in pictures):
        scene, fig, exp = build_case(case, core)
        t_render = time.perf_counter()
        written.append(S.render(scene, os.path.join(out_dir, case["picture"]),
                                frame=S.FRAME_START))
        fig["seconds"] = round(fig["seconds"] + time.perf_counter() - t_render, 2)
        scenes.append(scene)
        fig["picture"] = case["picture"]
        fig["headline"] = headline(case, fig)
        figures[case["name"]] = fig
        expected.update({f"{scene.name}/{name}": item for name, item in exp.items()})
        print(f"[demo] {case['name']} morph -> {case['picture']} ({fig['seconds']:.1f} s): "
              f"{fig['headline']}")
    if not scenes:
        return written
    blend = S.file_of_scenes(placeholder, scenes, os.path.join(out_dir, BLEND_NAME))
    written.append(blend)
    if check:
        live_key = "max_gap_to_live_morph_at_baked_frames"
        report = figures["_blend_check"] = replay.check(blend, expected, live_key)
        print(f"[demo] {BLEND_NAME} reopened without the extension: {len(report)} objects "
              f"over {len(S.FRAMES)} frames play as built (max difference "
              f"{replay.worst(report, 'max_gap_to_this_session'):.1e}); the baked morphs "
              f"match the live morph at the baked frames to "
              f"{replay.worst(report, live_key):.1e}")
    return written + [S.write_json(out_dir, FIGURES_NAME, figures, started)]
