"""Cage deformation: a bumpy ellipsoid in a box cage bent 120 deg, stretched (1.5 x along x,
1 / 1.5 in z) and twisted 180 deg, by mean value, Green and log-exp coordinates (a 3 x 3 grid
picture), and log-exp with stretch strength 0 on the cage's top half (the regions picture).

Each mesh is bound with ``logexp.cage_bind`` at rest and follows its cage (one shape key per
edit, frames 1-25) live; cage_figures.json has the per-face distortion and volume per cell and
per region; logexp_cage_demo.blend has every mesh baked to a point cache (logexp_cage_*.pc2).
"""

import math
import os
import time

import bpy
import numpy as np
from mathutils import Euler, Vector

from ..common import blender as B
from ..common.meshes import box_cage, icosphere
from . import replay
from . import scene as S

PICTURE_GRID, PICTURE_REGIONS = "cage_bend_stretch_twist.png", "cage_stretch_regions.png"
PICTURES = (PICTURE_GRID, PICTURE_REGIONS)
BLEND_NAME = "logexp_cage_demo.blend"
FIGURES_NAME = "cage_figures.json"

SEMI_AXES = (1.3, 0.75, 0.75)
SUBDIVISIONS = {"grid": 4, "regions": 5}  # 2,562 and 10,242 vertices
SPOTS, SPOT_RADIUS, BUMP = 24, 0.2, 0.07
RIDGE_SPOTS_X = (-0.36, 0.36)  # two bumps on the top ridge
STRIPE_HALF_WIDTH = 0.055
CAGE_HALF, CAGE_GRID = (1.5, 0.9, 0.9), (6, 4, 4)
BEND_DEG, STRETCH, TWIST_DEG = 120.0, 1.5, 180.0
TOP_GROUP = "Top half"

EDITS = (  # key, row label, shape key name
    ("bend", f"bent {BEND_DEG:.0f}°", "Bend"),
    ("stretch", "stretched", "Stretch"),
    ("twist", f"twisted {TWIST_DEG:.0f}°", "Twist"),
)
METHODS = (  # setting, key, column title, colour
    ("MVC", "mvc", "Mean value", S.PURPLE),
    ("GREEN", "green", "Green", S.SCREW),
    ("LOGEXP", "logexp", "Log-exp", S.LOGEXP),
)
WIRE, WIRE_REGION, WIRE_THICKNESS = (0.50, 0.50, 0.53), (0.90, 0.12, 0.10), 0.026
CAP_TINT, STRIPE = (0.98, 0.80, 0.42), (0.16, 0.16, 0.18)
VIEW_GRID, VIEW_REGIONS = (15.0, -20.0), (58.0, -12.0)  # elevation, azimuth (degrees)
HELD_BELOW, FREE_ABOVE = 1e-6, 1.0 - 1e-6  # on the blended log-exp stretch strength

# Layout in label units.
GRID_COLUMNS_U = (-0.225, 0.065, 0.355)
GRID_ROWS_V = {"bend": 0.118, "stretch": -0.021, "twist": -0.160}
GRID_CELL = (0.27, 0.108)  # the drawn cage's picture-plane box fits this
GRID_LABEL_DROP = 0.066
REGION_COLUMNS_U, REGION_ROW_V, REGION_CELL = (-0.245, 0.245), -0.005, (0.44, 0.27)


# ============================================================================ geometry

def spotted_ellipsoid(subdivisions):
    """The ellipsoid with round bumps (spread by farthest-point sampling from two on the top
    ridge); vertices, triangles and each triangle's material: 0 body, 1 bump, 3 stripe."""
    U, F = icosphere(subdivisions)
    X = U * SEMI_AXES
    normal = U / np.square(SEMI_AXES)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    chosen = [int(np.argmin(np.linalg.norm(X - [x, 0.0, SEMI_AXES[2]], axis=1)))
              for x in RIDGE_SPOTS_X]
    d = np.min([np.linalg.norm(X - X[i], axis=1) for i in chosen], axis=0)
    while len(chosen) < SPOTS:
        chosen.append(int(np.argmax(d)))
        d = np.minimum(d, np.linalg.norm(X - X[chosen[-1]], axis=1))
    d = np.linalg.norm(X[:, None, :] - X[chosen][None, :, :], axis=2).min(axis=1)
    t = np.clip(d / SPOT_RADIUS, 0.0, 1.0)
    X = X + (BUMP * (1.0 - t * t) ** 2)[:, None] * normal
    on_spot = (d[F] < SPOT_RADIUS).mean(axis=1) > 0.5
    stripe = np.abs(X[F].mean(axis=1)[:, 2]) < STRIPE_HALF_WIDTH
    return X, F, np.where(stripe, 3, np.where(on_spot, 1, 0))


def bend(V):
    """The long axis bent into an arc (centre above): the middle fibre keeps its length."""
    k = math.radians(BEND_DEG) / (2.0 * CAGE_HALF[0])
    x, y, z = V.T
    return np.stack([(1.0 / k - z) * np.sin(k * x), y, 1.0 / k - (1.0 / k - z) * np.cos(k * x)],
                    axis=1)


def stretch(V):
    return V * [STRETCH, 1.0, 1.0 / STRETCH]


def twist(V):
    x, y, z = V.T
    a = math.radians(TWIST_DEG) * x / (2.0 * CAGE_HALF[0])
    return np.stack([x, np.cos(a) * y - np.sin(a) * z, np.sin(a) * y + np.cos(a) * z], axis=1)


EDIT_MAPS = {"bend": bend, "stretch": stretch, "twist": twist}


# ============================================================================ measures

def traceless(d):
    """Norm of the traceless part of log S (what the stretch strength scales) per face."""
    return np.sqrt(np.maximum(d.stretch ** 2 - 3.0 * d.log_scale ** 2, 0.0))


def _summary(values):
    v = values[np.isfinite(values)]
    if not len(v):
        return {"faces": 0}
    return {"faces": len(v), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def measure(core, rest, F, X):
    d = core.mesh.face_distortion(rest, X, F)
    return {
        "stretch_logS": _summary(d.stretch),
        "stretch_traceless": _summary(traceless(d)),
        "rotation_deg_median": float(np.degrees(np.nanmedian(d.angle))),
        "volume_ratio": float(core.mesh.volume(X, F) / core.mesh.volume(rest, F)),
        "flipped_faces": int(np.count_nonzero(~np.isfinite(d.stretch))),
    }


def region_measure(core, rest, F, X, masks):
    d = core.mesh.face_distortion(rest, X, F)
    t = traceless(d)
    return {name: {"stretch_logS": _summary(d.stretch[m]),
                   "stretch_traceless": _summary(t[m])} for name, m in masks.items()}


def region_masks(binding, X, F, cage_tris, region):
    """Faces held (every vertex's log-exp weights on strength-0 cage faces only), free (on
    strength-1 faces only), and the top and bottom half of the mesh at rest."""
    strength = binding.face_weights @ (1.0 - region)[cage_tris].mean(axis=1)
    upper = X[F].mean(axis=1)[:, 2] > 0.0
    return {"held": np.all(strength[F] <= HELD_BELOW, axis=1),
            "free": np.all(strength[F] >= FREE_ABOVE, axis=1),
            "top_half": upper, "bottom_half": ~upper}


# ============================================================================ Blender side

def _ellipsoid(name, coll, body, colour, material, location):
    """Materials: 0 body, 1 bumps, 2 the body tinted (held faces), 3 stripe."""
    X, F, kind = body
    obj = B.mesh_object(name, X, F, coll, smooth=True)
    for rgb in (S.fade(colour, 0.42), colour, CAP_TINT, STRIPE):
        obj.data.materials.append(material(rgb))
    obj.data.polygons.foreach_set("material_index", kind.astype(np.int32))
    obj.color = S.rgba(colour)
    obj.location = location
    return obj


def _cage(name, coll, wire_coll, Vc, quads, key, edited, material, location, region=None):
    """The cage (animated by shape key ``key``, not rendered) and its drawn wireframe, a
    second object on its mesh; with ``region`` weights, that vertex group and its faces red."""
    cage = B.mesh_object(name, Vc, quads, coll)
    cage.data.materials.append(material(WIRE))
    if region is not None:
        cage.data.materials.append(material(WIRE_REGION))
        index = (region[quads].min(axis=1) > 0.75).astype(np.int32)
        cage.data.polygons.foreach_set("material_index", index)
        group = cage.vertex_groups.new(name=TOP_GROUP)
        for w in np.unique(region[region > 0]):
            group.add([int(i) for i in np.flatnonzero(region == w)], float(w), "REPLACE")
    cage.color = S.rgba(WIRE)
    cage.location = location
    cage.display_type = "WIRE"
    cage.hide_render = True
    block = B.add_shape_key(cage, key, edited)
    for f, value in ((S.FRAME_START, 0.0), (S.FRAME_END, 1.0)):
        block.value = value
        block.keyframe_insert("value", frame=f)
    B.set_interpolation(cage.data.shape_keys)
    wire = S.add_object(f"{name} (wireframe)", cage.data, wire_coll, WIRE)
    wire.location = location
    mod = wire.modifiers.new("Wireframe", "WIREFRAME")
    mod.thickness = WIRE_THICKNESS
    mod.use_even_offset = True
    mod.use_boundary = True
    return cage


def _bind(scene, obj, cage, method, held):
    s = obj.logexp_cage
    s.cage, s.method = cage, method
    if held:
        s.stretch_group, s.stretch_strength = TOP_GROUP, 0.0
    S.select_only(scene, [obj])
    t0 = time.perf_counter()
    B.op(bpy.ops.logexp.cage_bind)
    return time.perf_counter() - t0


def _view(view):
    """Camera rotation and its right, up and back axes for (elevation, azimuth)."""
    rot = Euler((math.radians(90.0 - view[0]), 0.0, math.radians(view[1])), "XYZ")
    return rot, np.array(rot.to_matrix()).T


def _projected_box(P, view):
    """Centre and size of the picture-plane bounding box of points P (k, 3)."""
    _, (right, up, _) = _view(view)
    q = np.stack([P @ right, P @ up], axis=1)
    return 0.5 * (q.min(axis=0) + q.max(axis=0)), np.ptp(q, axis=0)


def _fit_width(shapes, cell_w, cell_h, view):
    """Ortho width at which every shape fits a cell of cell_w x cell_h (label units)."""
    return max(max(size[0] / cell_w, size[1] / cell_h)
               for size in (_projected_box(P, view)[1] for P in shapes))


def _place(P, u, v, width, view):
    """The location that shows points P centred at picture position (u, v)."""
    _, (right, up, _) = _view(view)
    centre, _ = _projected_box(P, view)
    return tuple((u * width - centre[0]) * right + (v * width - centre[1]) * up)


def _grid_labels(cam, deco, figures):
    top = S.TOP
    S.label(cam, deco, "Cage deformation: a box cage bent, stretched and twisted, three "
            "methods", -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"a bumpy ellipsoid ({figures['mesh']['vertices']:,} vertices) in a "
            f"closed cage of {figures['cage']['triangles']} triangles, bound at rest with "
            "logexp.cage_bind; frame 25, the cage as wireframe", -0.49, top - 0.058, 0.0165)
    for u, (_, _, title, colour) in zip(GRID_COLUMNS_U, METHODS):
        S.label(cam, deco, title, u, top - 0.093, 0.023, colour, align="CENTER")
    for edit, row_label, _ in EDITS:
        v = GRID_ROWS_V[edit]
        words = row_label.split(" ")
        for k, text in enumerate(words):
            S.label(cam, deco, text, -0.492, v + 0.010 * (len(words) - 1) - 0.022 * k, 0.019)
        for u, (_, key, _, colour) in zip(GRID_COLUMNS_U, METHODS):
            f = figures["cells"][edit][key]
            S.label(cam, deco, f"|log S| median {f['stretch_logS']['median']:.2f}, volume "
                    f"{100 * f['volume_ratio']:.0f} %", u, v - GRID_LABEL_DROP, 0.0155, colour,
                    align="CENTER")
    S.label(cam, deco, "|log S|: per-face stretch of the mesh from rest (0 = rigid); the "
            f"stretch edit is {STRETCH:g} x along x and 1/{STRETCH:g} x in z (volume kept)",
            -0.49, -top + 0.018, 0.0155)


def _region_labels(cam, deco, figures):
    top, reg = S.TOP, figures["regions"]
    S.label(cam, deco, "Log-exp cage: stretch strength 0 on the top half of the cage",
            -0.49, top - 0.028, 0.027)
    S.label(cam, deco, f"the cage stretched {STRETCH:g} x along x and 1/{STRETCH:g} x in z, "
            "seen from above; right: stretch strength 0 on the cage vertex group "
            f"\"{TOP_GROUP}\" (red)", -0.49, top - 0.058, 0.0165)
    for u, title, key in zip(REGION_COLUMNS_U, ("stretch strength 1",
                                                f"stretch strength 0 on \"{TOP_GROUP}\""),
                             ("logexp", "logexp_top_held")):
        S.label(cam, deco, title, u, top - 0.095, 0.022, S.LOGEXP, align="CENTER")
        med = {p: reg["by_method"][key][p]["stretch_traceless"]["median"]
               for p in ("held", "top_half", "bottom_half")}
        S.label(cam, deco, f"stretch, median: yellow cap {med['held']:.2g}, top half "
                f"{med['top_half']:.2f}, bottom half {med['bottom_half']:.2f}", u,
                -top + 0.075, 0.0165, S.LOGEXP, align="CENTER")
    S.label(cam, deco, "stretch: traceless part of each mesh face's log S (0: none); held cap "
            f"(yellow): the {reg['held_faces']} faces whose log-exp weights come only from "
            "strength-0 cage faces", -0.49, -top + 0.042, 0.0145)
    S.label(cam, deco, "outside the cap the blended face translations carry the cage's stretch"
            " into the mesh at either strength", -0.49, -top + 0.018, 0.0145)


# ============================================================================ entry point

def _setup(name, tag, picture, labels, view, shapes, cell, layout):
    scene = S.new_scene(name, materials=True)
    return scene, {"tag": tag, "picture": picture, "labels": labels, "view": view,
                   "width": _fit_width(shapes, *cell, view), "layout": layout}


def run(out_dir, core, pictures, check=True):
    """Build, bind, bake, render and save the cage demo; returns the paths written."""
    if not set(PICTURES) & set(pictures):
        return []
    started = time.perf_counter()
    placeholder = S.fresh_file()
    material = S.Materials("cage demo", 0.55)
    Vc, quads = box_cage(CAGE_HALF, CAGE_GRID)
    edited = {edit: EDIT_MAPS[edit](Vc) for edit, _, _ in EDITS}
    z = Vc[:, 2]
    region = np.where(z > 1e-9, 1.0, np.where(z > -1e-9, 0.5, 0.0))  # "Top half" weights

    grid, g = _setup("Cage methods", "grid", PICTURE_GRID, _grid_labels, VIEW_GRID,
                     list(edited.values()), GRID_CELL,
                     [(edit, setting, key, colour, u, GRID_ROWS_V[edit], False)
                      for edit, _, _ in EDITS
                      for (setting, key, _, colour), u in zip(METHODS, GRID_COLUMNS_U)])
    S.activate(grid)
    bpy.data.scenes.remove(placeholder)
    regions, r = _setup("Cage regions", "regions", PICTURE_REGIONS, _region_labels,
                        VIEW_REGIONS, [edited["stretch"]], REGION_CELL,
                        [("stretch", "LOGEXP", key, S.LOGEXP, u, REGION_ROW_V, held)
                         for key, u, held in zip(("logexp", "logexp_top_held"),
                                                 REGION_COLUMNS_U, (False, True))])
    setup = {grid: g, regions: r}
    cells = {}  # (tag, edit, key) -> {mesh, cage, method, held, scene}
    for scene, info in setup.items():
        info["body"] = spotted_ellipsoid(SUBDIVISIONS[info["tag"]])
        meshes = S.collection(scene, "Meshes (baked: Mesh Cache)")
        cages = S.collection(scene, "Cages (shape-key animation)")
        wires = S.collection(scene, "Cage wireframes (drawn)")
        for edit, setting, key, colour, u, v, held in info["layout"]:
            shape = next(e[2] for e in EDITS if e[0] == edit)
            where = _place(edited[edit], u, v, info["width"], info["view"])
            cage = _cage(f"Cage {shape} ({key})", cages, wires, Vc, quads, shape,
                         edited[edit], material, where, region if scene is regions else None)
            obj = _ellipsoid(f"Ellipsoid {shape} ({key})", meshes, info["body"], colour,
                             material, where)
            cells[(info["tag"], edit, key)] = {"mesh": obj, "cage": cage, "method": setting,
                                               "held": held, "scene": scene}

    # The core's bindings of the same inputs (the cage's own triangles, at rest).
    cage_tris = B.loop_triangles(next(iter(cells.values()))["cage"].data)
    for scene, info in setup.items():
        X, F, kind = info["body"]
        tris = B.loop_triangles(next(c for c in cells.values() if c["scene"] is scene)
                                ["mesh"].data)
        if not np.array_equal(np.sort(tris, axis=1), np.sort(F, axis=1)):
            raise RuntimeError("the mesh's triangles are not the generated ones")
        info["core"] = {m: core.cage.bind(X, Vc, cage_tris, m) for m in ("mvc", "green",
                                                                          "logexp")}
        info["masks"] = region_masks(info["core"]["logexp"], X, F, cage_tris, region)
        if scene is regions:  # the held cap's body faces tinted
            index = np.where((kind == 0) & info["masks"]["held"], 2, kind).astype(np.int32)
            for c in cells.values():
                if c["scene"] is scene:
                    c["mesh"].data.polygons.foreach_set("material_index", index)
                    c["mesh"].data.update()

    # Bind with the operator at rest, every mesh to its own cage; play.
    bind_s = {}
    for scene in setup:
        S.activate(scene)
        scene.frame_set(S.FRAME_START)
        for name, cell in cells.items():
            if cell["scene"] is scene:
                bind_s[name] = _bind(scene, cell["mesh"], cell["cage"], cell["method"],
                                     cell["held"])
        S.select_only(scene, [])

    def sample(which):
        out = {}
        for scene in setup:
            names = [n for n, c in cells.items() if c["scene"] is scene]
            out.update(zip(names, S.sample_positions(scene, [cells[n][which] for n in names])))
        return out

    live, cage_pos = sample("mesh"), sample("cage")

    # The live result at frame 25 against the core's evaluation of the evaluated cage.
    core_gap = 0.0
    for name, cell in cells.items():
        info = setup[cell["scene"]]
        extra = {"stretch": 1.0 - region} if cell["held"] else {}
        want = info["core"][cell["method"].lower()].evaluate(cage_pos[name][-1], **extra)
        size = float(np.linalg.norm(np.ptp(info["body"][0], axis=0)))
        core_gap = max(core_gap, float(np.abs(live[name][-1] - want).max()) / size)
    if core_gap > 1e-5:
        raise RuntimeError(f"the live cage deformation is off the core's by {core_gap:.1e} "
                           "of the mesh size")

    (gX, gF, _), (rX, rF, _) = g["body"], r["body"]
    cell_fig = {edit: {} for edit, _, _ in EDITS}
    for (tag, edit, key), cell in cells.items():
        if tag == "grid":
            fig = measure(core, gX, gF, live[(tag, edit, key)][-1])
            fig["bind_s"] = round(bind_s[(tag, edit, key)], 3)
            cell_fig[edit][key] = fig
    figures = {
        "mesh": {"vertices": len(gX), "triangles": len(gF), "vertices_regions_picture": len(rX),
                 "semi_axes": list(SEMI_AXES), "bumps": SPOTS, "bump_radius": SPOT_RADIUS,
                 "bump_height": BUMP},
        "cage": {"vertices": len(Vc), "quads": len(quads), "triangles": len(cage_tris),
                 "half_extents": list(CAGE_HALF), "grid": list(CAGE_GRID)},
        "edits": {"bend": f"{BEND_DEG:g} deg arc of the long axis (ends up {BEND_DEG / 2:g} "
                          "deg each)",
                  "stretch": f"x * {STRETCH:g}, z / {STRETCH:g}",
                  "twist": f"{TWIST_DEG:g} deg about x (ends -/+ {TWIST_DEG / 2:g} deg)"},
        "measure": "core.mesh.face_distortion(rest, positions at frame 25): "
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
            "free_faces": int(r["masks"]["free"].sum()), "faces": len(rF),
            "by_method": {key: region_measure(core, rX, rF, live[("regions", "stretch", key)][-1],
                                              r["masks"])
                          for key in ("logexp", "logexp_top_held")},
            "grid_mesh": {"held_faces": int(g["masks"]["held"].sum()),
                          "free_faces": int(g["masks"]["free"].sum()), "faces": len(gF),
                          "by_method": {key: region_measure(
                              core, gX, gF, live[("grid", "stretch", key)][-1], g["masks"])
                              for _, key, _, _ in METHODS}}},
        "checks": {"max_gap_live_vs_core_rel": core_gap},
    }

    # Save (relative cache paths need a saved file), bake every mesh, sample again.
    blend = os.path.join(out_dir, BLEND_NAME)
    S.viewport_shading("MATERIAL")
    S.save_blend(blend)
    caches = []
    for (tag, edit, key), cell in cells.items():
        S.activate(cell["scene"])
        s = cell["mesh"].logexp_cage
        s.frame_start, s.frame_end = S.FRAME_START, S.FRAME_END
        s.cache_path = f"//logexp_cage_{tag}_{edit}_{key}.pc2"
        S.select_only(cell["scene"], [cell["mesh"]])
        B.op(bpy.ops.logexp.cage_bake)
        caches.append(bpy.path.abspath(s.cache_path))
        S.select_only(cell["scene"], [])
    baked = sample("mesh")
    figures["checks"]["max_gap_baked_vs_live"] = max(
        float(np.abs(baked[k] - live[k]).max()) for k in cells)
    figures["checks"]["still_bound_after_bake"] = sum(
        int(c["mesh"].logexp_cage.bound) for c in cells.values())

    written = []
    for scene, info in setup.items():  # renders of frame 25 of the saved scenes
        deco = S.collection(scene, "Labels")
        rot, axes = _view(info["view"])
        cam = S.camera(scene, deco, Vector(tuple(100.0 * axes[2])), rot,
                       ortho_scale=info["width"], clip_end=300.0)
        info["labels"](cam, deco, figures)
        material.colour_the_rest(scene)
        written.append(S.render(scene, os.path.join(out_dir, info["picture"])))
        scene.frame_set(S.FRAME_START)
    S.activate(grid)
    S.save_blend(blend)
    written += [blend] + caches

    for edit, row_label, _ in EDITS:
        print(f"[demo] cage {row_label}: " + "; ".join(
            f"{key} |log S| median {cell_fig[edit][key]['stretch_logS']['median']:.3f}, "
            f"volume {100 * cell_fig[edit][key]['volume_ratio']:.0f} %"
            for _, key, _, _ in METHODS))
    reg = figures["regions"]
    print("[demo] cage stretch edit, per-face |log S| median (its traceless part) in the held "
          "region (log-exp weights only from strength-0 cage faces), the free region, the top "
          "and the bottom half of the mesh:")
    for mesh_label, block in (("grid mesh", reg["grid_mesh"]), ("regions mesh", reg)):
        print(f"    {mesh_label}: {block['held_faces']} held, {block['free_faces']} free of "
              f"{block['faces']} faces")
        for key, m in block["by_method"].items():
            print(f"      {key:16s} " + "; ".join(
                f"{p} {m[p]['stretch_logS']['median']:.3f} "
                f"({m[p]['stretch_traceless']['median']:.1e})"
                for p in ("held", "free", "top_half", "bottom_half")))

    if check:
        expected = {}
        for name, cell in cells.items():
            scene_name = cell["scene"].name
            expected[f"{scene_name}/{cell['mesh'].name}"] = {
                "frames": S.FRAMES, "positions": baked[name], "live": live[name],
                "samples": S.FRAMES}
            expected[f"{scene_name}/{cell['cage'].name}"] = {
                "frames": S.FRAMES, "positions": cage_pos[name]}
        c = figures["_blend_check"] = replay.summary(replay.check(blend, expected),
                                                     "max_gap_to_live_cage_deformation")
        print(f"[demo] {BLEND_NAME} reopened without the extension: {c['objects']} objects "
              f"(meshes and cages) over {c['frames']} frames play as built (max difference "
              f"{c['max_gap_to_this_session']:.1e}; baked meshes to the live deformation "
              f"{c['max_gap_to_live_cage_deformation']:.1e})")
    path = S.write_json(out_dir, FIGURES_NAME, figures, started)
    print(f"[demo] cage -> {PICTURE_GRID}, {PICTURE_REGIONS} ({figures['_seconds']:.1f} s)")
    return written + [path]
