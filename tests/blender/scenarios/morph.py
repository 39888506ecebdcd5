"""The shape-key morph: live frames, reload, both bakes, N-way, CLI, refusals (test_morph.py)."""

import math
import os

import addon_utils
import bpy
import numpy as np

from scenarios import addon, scene
from scenarios.scene import evaluated, run_op, select_only, shape_key_names


def make_bar(name="Bar", bend_deg=150.0, cuts=10):
    """A 4-unit cylinder along z with shape keys Basis and Bend (bent by bend_deg in xz)."""
    obj = scene.subdivided_primitive(bpy.ops.mesh.primitive_cylinder_add, name, cuts,
                                     vertices=12, depth=4.0, radius=0.3)
    X = addon.bridge.vertex_positions(obj.data)
    obj.shape_key_add(name="Basis")
    bent = obj.shape_key_add(name="Bend", from_mix=False)
    R = 4.0 / math.radians(bend_deg)
    th = (X[:, 2] + 2.0) / R
    B = np.c_[R - (R - X[:, 0]) * np.cos(th), X[:, 1], (R - X[:, 0]) * np.sin(th) - 2.0]
    addon.bridge.set_shape_key_positions(bent, B)
    return obj, X, B


def bind(obj, source="Basis", target="Bend"):
    s = obj.logexp_morph
    s.source_key, s.target_key = source, target
    return run_op(bpy.ops.logexp.morph_bind)


def key_factor(obj, frames=(1, 24), values=(0.0, 1.0)):
    for f, v in zip(frames, values):
        obj.logexp_morph.factor = v
        obj.keyframe_insert("logexp_morph.factor", frame=f)


def core_plan(obj, X, B):
    return addon.core_morph.bind(X, B, addon.bridge.triangles(obj.data))


def live_frames_match_core(path):
    obj, X, B = make_bar()
    ret, msg = bind(obj)
    key_factor(obj)
    bpy.context.scene.frame_set(12)
    factor = obj.logexp_morph.factor
    live = evaluated(obj)
    core = core_plan(obj, X, B).evaluate(factor)
    scene.save(path)
    return {"ret": ret, "msg": msg, "factor": factor, "live": live, "core": core,
            "linear": (1 - factor) * X + factor * B,
            "lock": bpy.context.scene.render.use_lock_interface}


def live_frame_after_reload(path):
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Bar"]
    bpy.context.scene.frame_set(1)
    bpy.context.scene.frame_set(12)
    return {"live": evaluated(obj), "factor": obj.logexp_morph.factor}


def inbetween_bake_plays_through_drivers():
    obj, X, B = make_bar()
    bind(obj)
    obj.logexp_morph.inbetweens = 3
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
    plan = core_plan(obj, X, B)
    keys = obj.data.shape_keys
    simple = [fc.driver.is_simple_expression for fc in keys.animation_data.drivers]
    addon_utils.disable(addon.NAME)
    checks = []
    for t in (0.0, 0.25, 0.5, 0.75, 1.0):
        obj["LogExp Bend"] = t
        scene.refresh(obj)  # as the UI does when the slider is dragged
        checks.append({"t": t, "blender": evaluated(obj), "core": plan.evaluate(t)})
    return {"ret": ret, "msg": msg, "simple": simple, "checks": checks,
            "names": [k.name for k in keys.key_blocks],
            "enabled": addon_utils.check(addon.NAME)[1]}


def point_cache_bake_plays_every_frame(path):
    obj, X, B = make_bar()
    bind(obj)
    key_factor(obj, frames=(1, 10), values=(0.0, 1.0))
    scene.save(path)
    s = obj.logexp_morph
    s.frame_start, s.frame_end, s.cache_path = 1, 10, "//bar.pc2"
    factors = {}
    for f in range(1, 11):
        bpy.context.scene.frame_set(f)
        factors[f] = obj.logexp_morph.factor
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
    plan = core_plan(obj, X, B)
    cache, start = scene.mesh_cache_frames(obj)
    addon_utils.disable(addon.NAME)
    played = scene.positions_at(obj, range(1, 11))
    frames = [{"frame": f, "blender": played[f], "core": plan.evaluate(factors[f])}
              for f in range(1, 11)]
    return {"ret": ret, "msg": msg, "frames": frames, "cache": cache, "cache_start": start,
            "rest": X, "modifiers": [m.type for m in obj.modifiers],
            "file": os.path.isfile(os.path.join(os.path.dirname(path), "bar.pc2"))}


def nway_weights_are_keyframable():
    obj, X, B = make_bar()
    twist = obj.shape_key_add(name="Twist", from_mix=False)
    a = (X[:, 2] + 2.0) / 4.0 * math.radians(200)
    T = np.c_[np.cos(a) * X[:, 0] - np.sin(a) * X[:, 1],
              np.sin(a) * X[:, 0] + np.cos(a) * X[:, 1], X[:, 2]]
    addon.bridge.set_shape_key_positions(twist, T)
    s = obj.logexp_morph
    s.mode = "BLEND"
    for name in ("Bend", "Twist"):
        s.blend_keys.add().key = name
    ret, msg = run_op(bpy.ops.logexp.morph_bind)
    for frame, weights in ((1, (0.0, 0.0)), (21, (1.0, 1.0))):
        for item, w in zip(s.blend_keys, weights):
            item.weight = w
            obj.keyframe_insert(item.path_from_id("weight"), frame=frame)
    bpy.context.scene.frame_set(11)
    w = [item.weight for item in s.blend_keys]
    plan = addon.core_morph.bind_blend(X, [B, T], addon.bridge.triangles(obj.data))
    live = evaluated(obj)
    bpy.context.scene.frame_set(21)
    return {"ret": ret, "msg": msg, "w": w, "live": live, "core": plan.evaluate(np.array(w)),
            "full": evaluated(obj), "core_full": plan.evaluate(np.array([1.0, 1.0]))}


def render_live_morph(out):
    obj, X, B = make_bar()
    bind(obj)
    key_factor(obj, frames=(1, 3), values=(0.0, 1.0))
    files = scene.render_animation(out, (0, -12, 0), (90, 0, 0))
    bpy.context.scene.frame_set(3)
    return {"files": files, "end": evaluated(obj), "target": B}


def viewport_frames_read_the_path_table():
    """A viewport frame reads the path table (from the command line made by the first one,
    Bind's own); a render of that frame solves it."""
    obj, X, B = make_bar()
    ret, msg = bind(obj)
    key_factor(obj)
    plan = addon.morph_live.runtime.get_plan(obj)
    tabulated_at_bind = plan.tabulated
    calls = {"preview": 0, "evaluate": 0}

    def counted(name):
        method = getattr(plan, name)

        def call(*args, **kwargs):
            calls[name] += 1
            return method(*args, **kwargs)
        return call

    plan.preview = counted("preview")
    bpy.context.scene.frame_set(12)
    factor = obj.logexp_morph.factor
    key = addon.bridge.key_positions(obj, obj.logexp_morph.result_key)
    read = plan.table.read(factor) if plan.table is not None else None
    plan.evaluate = counted("evaluate")
    playback = addon.morph_live.runtime.playback(obj)
    scene.workbench_camera((0, -12, 0), (90, 0, 0), 32)
    bpy.ops.render.render(write_still=False)
    return {"ret": ret, "msg": msg, "factor": factor, "calls": calls,
            "tabulated_at_bind": tabulated_at_bind, "playback": playback,
            "intervals": plan.table.count if plan.table is not None else None,
            "usable": plan.table is not None and bool(plan.table.usable.all()), "key": key,
            "read": None if read is None else read.tolist(),
            "core": core_plan(obj, X, B).evaluate(factor)}


def show_distortion_paints_stretched_faces():
    obj, X, B = make_bar()
    stretch = obj.shape_key_add(name="Stretch", from_mix=False)
    S = X.copy()
    S[:, 2] = np.where(S[:, 2] > 0, S[:, 2] * 1.8, S[:, 2])
    addon.bridge.set_shape_key_positions(stretch, S)
    bind(obj, target="Stretch")
    obj.logexp_morph.factor = 1.0
    ret, msg = run_op(bpy.ops.logexp.morph_show_distortion)
    mesh = obj.data
    attr = mesh.color_attributes["LogExp Distortion"]
    buf = np.empty(len(mesh.loops) * 4, dtype=np.float32)
    attr.data.foreach_get("color", buf)
    corner_vert = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corner_vert)
    return {"ret": ret, "msg": msg, "domain": attr.domain, "red": buf.reshape(-1, 4)[:, 0],
            "z": X[corner_vert, 2], "active": mesh.color_attributes.active_color.name}


def risky_pair_is_reported_and_shown():
    """A bar twisted 270 degrees about its axis: Bind says faces turn past 180 degrees, and
    Show Distortion paints them in the risky colour."""
    obj, X, _ = make_bar()
    twist = obj.shape_key_add(name="Twist", from_mix=False)
    angle = math.radians(270.0) * (X[:, 2] + 2.0) / 4.0
    T = np.c_[X[:, 0] * np.cos(angle) - X[:, 1] * np.sin(angle),
              X[:, 0] * np.sin(angle) + X[:, 1] * np.cos(angle), X[:, 2]]
    addon.bridge.set_shape_key_positions(twist, T)
    bind_ret, _ = bind(obj, target="Twist")
    bind_msg = "; ".join(addon.morph_live.notes(obj))  # what Bind reported beside "Bound"
    obj.logexp_morph.factor = 0.5
    ret, msg = run_op(bpy.ops.logexp.morph_show_distortion)
    buf = np.empty(len(obj.data.loops) * 4, dtype=np.float32)
    obj.data.color_attributes["LogExp Distortion"].data.foreach_get("color", buf)
    rgba = buf.reshape(-1, 4)
    corner_vert = np.empty(len(obj.data.loops), dtype=np.int32)
    obj.data.loops.foreach_get("vertex_index", corner_vert)
    return {"bind": [bind_ret, bind_msg], "ret": ret, "msg": msg,
            "yellow": (np.abs(rgba[:, :3] - [1.0, 0.85, 0.1]).max(axis=1) < 1e-3).tolist(),
            "z": X[corner_vert, 2]}


def bind_reports_solver():
    """What Bind says about the per-frame solver, and what the bound plan uses."""
    obj, _, _ = make_bar(cuts=4)
    obj.logexp_morph.source_key, obj.logexp_morph.target_key = "Basis", "Bend"
    ret, msg, printed = scene.run_op_reporting(bpy.ops.logexp.morph_bind)
    plan = addon.morph_live.get_plan(obj)
    return {"ret": ret, "msg": msg, "printed": printed,
            "backend": getattr(plan, "solver_backend", None)}


def cli_morph_bakes(src, out_cache, out_inb, out_nway, out_bad):
    cli = addon.cli
    obj, X, B = make_bar()
    scene.save(src)
    faces = addon.bridge.triangles(obj.data)
    plan = addon.core_morph.bind(X, B, faces)
    two_key = ["morph", "--input", src, "--object", "Bar", "--source", "Basis"]
    tabulate, tables = addon.core_morph.MorphPlan.tabulate, []

    def counted(plan, *args, **kwargs):
        tables.append(1)
        return tabulate(plan, *args, **kwargs)

    addon.core_morph.MorphPlan.tabulate = counted  # a command-line bake makes no path table
    try:
        rc_cache = cli.main(two_key + ["--target", "Bend", "--frames", "1:5", "--bake",
                                       "pointcache", "--output", out_cache])
    finally:
        addon.core_morph.MorphPlan.tabulate = tabulate
    bpy.context.scene.frame_set(3)
    obj = bpy.data.objects["Bar"]
    f3 = obj.logexp_morph.factor
    cache_mid = evaluated(obj)
    rc_inb = cli.main(two_key + ["--target", "Bend", "--bake", "inbetweens", "--inbetweens", "1",
                                 "--output", out_inb])
    obj = bpy.data.objects["Bar"]
    obj["LogExp Bend"] = 0.5
    scene.refresh(obj)
    inb_mid = evaluated(obj)
    rc_nway = cli.main(["morph", "--input", src, "--object", "Bar", "--blend", "Bend=0.5",
                        "--frames", "1:2", "--bake", "pointcache", "--output", out_nway])
    nway_cache, nway_start = scene.mesh_cache_frames(bpy.data.objects["Bar"])
    nway_core = addon.core_morph.bind_blend(X, [B], faces).evaluate(np.array([0.5]))
    rc_bad = cli.main(two_key + ["--target", "Nope", "--output", out_bad])
    return {"rc": [rc_cache, rc_inb, rc_nway, rc_bad], "f3": f3, "tables": len(tables),
            "cache_mid": cache_mid, "core_f3": plan.evaluate(f3),
            "inb_mid": inb_mid, "core_half": plan.evaluate(0.5),
            "nway_cache": nway_cache, "nway_start": nway_start, "nway_core": nway_core,
            "rest": X, "outputs": [os.path.isfile(p) for p in (out_cache, out_inb, out_nway)]}


def refusals_change_nothing(library):
    out = {}
    obj, X, B = make_bar()
    before = shape_key_names(obj)
    for name, (src, tgt) in {"missing": ("Basis", "Nope"), "same": ("Bend", "Bend"),
                             "unset": ("Basis", "")}.items():
        ret, msg = bind(obj, src, tgt)
        out[name] = {"ret": ret, "msg": msg, "keys": shape_key_names(obj),
                     "bound": obj.logexp_morph.bound}
    out["before"] = before

    scene.make_cube_object("Plain")
    ret, msg = run_op(bpy.ops.logexp.morph_bind)
    out["no_keys"] = {"ret": ret, "msg": msg}

    select_only(scene.add_empty("Empty"))
    out["non_mesh_poll"] = bpy.ops.logexp.morph_bind.poll()

    select_only(obj)
    bpy.ops.object.mode_set(mode="EDIT")
    out["edit_poll"] = bpy.ops.logexp.morph_bind.poll()
    bpy.ops.object.mode_set(mode="OBJECT")

    # Zero-area faces: collapse one face in the target; the bind warns with a count.
    flat, Xf, Bf = make_bar("Flat")
    poly = flat.data.polygons[5]
    Bf[list(poly.vertices)] = Bf[poly.vertices[0]]
    addon.bridge.set_shape_key_positions(flat.data.shape_keys.key_blocks["Bend"], Bf)
    ret, msg = bind(flat)
    first_notes = addon.morph_live.notes(flat)
    flat.logexp_morph.factor = 0.5
    bpy.ops.logexp.morph_bind()  # rebinding replaces the old binding
    out["zero_area"] = {"ret": ret, "notes": first_notes, "again": addon.morph_live.notes(flat),
                        "keys": shape_key_names(flat),
                        "finite": bool(np.isfinite(evaluated(flat)).all())}

    # Topology changed after Bind: detected, the mesh is left alone, Bake refuses.
    select_only(obj)
    bind(obj)
    scene.change_topology(obj.data)
    bpy.context.scene.frame_set(5)
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
    out["topology"] = {"ret": ret, "msg": msg, "status": addon.morph_live.status(obj)}

    # Linked data cannot be bound.
    scene.link_from_library(library, "Flat")
    ret, msg = run_op(bpy.ops.logexp.morph_bind)
    out["linked"] = {"ret": ret, "msg": msg}
    return out


def path_constraint_follows_a_curve():
    obj, X, B = make_bar()
    tip = int(np.argmax(X[:, 2]))
    scene.add_group(obj, "Tip", [tip])
    start, end = X[tip], B[tip]
    mid = 0.5 * (start + end) + np.array([0.0, 1.5, 0.0])  # a detour off the chord
    curve_data = bpy.data.curves.new("Path", "CURVE")
    curve_data.dimensions = "3D"
    spline = curve_data.splines.new("POLY")
    spline.points.add(2)
    for p, co in zip(spline.points, (start, mid, end)):
        p.co = (*co, 1.0)
    path = bpy.data.objects.new("Path", curve_data)
    bpy.context.scene.collection.objects.link(path)
    c = obj.logexp_morph.constraints.add()
    c.vertex_group, c.curve, c.hard = "Tip", path, True
    select_only(obj)
    ret, msg = bind(obj)
    got = {}
    for t in (0.25, 0.5, 0.75):
        obj.logexp_morph.factor = t
        got[t] = evaluated(obj)[tip]
    return {"ret": ret, "msg": msg, "got": got, "polyline": [start, mid, end]}


def render_farm_chunks(src, folder):
    """A keyed morph baked from the command line in one run and in two frame chunks, as a
    render farm splits a shot; returns the three caches as read back."""
    obj, _, _ = make_bar(cuts=6)
    obj.logexp_morph.source_key, obj.logexp_morph.target_key = "Basis", "Bend"
    key_factor(obj, frames=(1, 24), values=(0.0, 1.0))
    scene.save(src)
    caches = {}
    codes = []
    for label, frames in (("whole", "1:24"), ("first", "1:12"), ("second", "13:24")):
        cache = os.path.join(folder, label + ".pc2")
        codes.append(addon.cli.main(
            ["morph", "--input", src, "--object", "Bar", "--source", "Basis", "--target",
             "Bend", "--frames", frames, "--bake", "pointcache", "--cache", cache,
             "--output", os.path.join(folder, label + ".blend")]))
        data, start, _ = addon.pointcache.read_pc2(cache)
        caches[label] = {"frames": data, "start": start}
    return {"rc": codes, "caches": caches}
