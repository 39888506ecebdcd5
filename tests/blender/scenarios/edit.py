"""Poisson editing: handles driven by control objects, live, animated, baked (test_edit.py)."""

import math
import os

import addon_utils
import bmesh
import bpy
import numpy as np
from mathutils import Euler, Matrix

from scenarios import addon, scene
from scenarios.scene import add_empty, evaluated, run_op

WIDTH, LENGTH = 0.4, 8.0  # slender (20:1) like a limb; see the twist test


def make_bar(name="Bar", across=4, along=32):
    """A closed box bar along z from -4 to 4 (side rings of quads, fan caps) with vertex
    groups "Anchor" (the bottom ring and centre) and "Top" (the top ring and centre)."""
    xs = np.linspace(-WIDTH / 2, WIDTH / 2, across + 1)[:-1]
    ring = ([(x, -WIDTH / 2) for x in xs] + [(WIDTH / 2, y) for y in xs]
            + [(-x, WIDTH / 2) for x in xs] + [(-WIDTH / 2, -y) for y in xs])
    zs = np.linspace(-LENGTH / 2, LENGTH / 2, along + 1)
    R = len(ring)
    verts = [(x, y, z) for z in zs for (x, y) in ring] + [(0, 0, zs[0]), (0, 0, zs[-1])]
    faces = [(k * R + i, k * R + (i + 1) % R, (k + 1) * R + (i + 1) % R, (k + 1) * R + i)
             for k in range(along) for i in range(R)]
    bottom, top = len(verts) - 2, len(verts) - 1
    faces += [(bottom, (i + 1) % R, i) for i in range(R)]
    faces += [(top, along * R + i, along * R + (i + 1) % R) for i in range(R)]
    obj = scene.link_mesh_object(name, verts, faces)
    X = addon.bridge.vertex_positions(obj.data)
    groups = {}
    for group, mask in (("Anchor", X[:, 2] < -LENGTH / 2 + 1e-6),
                        ("Top", X[:, 2] > LENGTH / 2 - 1e-6)):
        groups[group] = np.flatnonzero(mask)
        scene.add_group(obj, group, groups[group])
    return obj, X, groups


def control(name="Ctrl", location=(0.0, 0.0, 4.0)):
    return add_empty(name, location)


def setup_edit(obj, handles, anchor="Anchor", blend="LOGEXP", mode="ARAP"):
    s = obj.logexp_edit
    s.anchor_group = anchor
    s.blend = blend
    s.mode = mode
    for group, ctrl in handles:
        item = s.handles.add()
        item.vertex_group, item.control = group, ctrl
    scene.select_only(obj)
    return run_op(bpy.ops.logexp.edit_bind)


def bar_with_control(**kw):
    """A fresh bar whose "Top" group is a handle driven by the empty "Ctrl" at its top."""
    obj, X, groups = make_bar()
    ctrl = control()
    ret, msg = setup_edit(obj, [("Top", ctrl)], **kw)
    return obj, X, groups, ctrl, ret, msg


def twist_to_a_full_turn():
    out = {}
    for blend in ("LOGEXP", "LINEAR"):
        scene.reset()
        obj, X, groups = make_bar()
        ctrl = control()
        scene.key_rotation_z(ctrl, ((1, 0.0), (13, 360.0)))
        scene.make_linear(ctrl)  # frame 7 is then exactly half a turn
        # The blend matters in the harmonic mode (ARAP mode starts from the log-exp field).
        ret, msg = setup_edit(obj, [("Top", ctrl)], blend=blend,
                              mode="ARAP" if blend == "LOGEXP" else "HARMONIC")
        # Out of order, as a render farm may ask.
        out[blend] = {"ret": ret, "msg": msg, "frames": scene.positions_at(obj, (13, 7, 1, 4, 10)),
                      "rest": X}
    return out


def live_control_move_matches_core():
    obj, X, groups, ctrl, ret, msg = bar_with_control()
    ctrl.rotation_euler = (math.radians(90), 0, 0)
    ctrl.location = (0.5, 0.0, 4.2)
    scene.refresh()  # the depsgraph update the viewport would send
    live = evaluated(obj)
    C_bind = np.eye(4)
    C_bind[:3, 3] = (0, 0, 4.0)
    T = np.array(ctrl.matrix_world) @ np.linalg.inv(C_bind)
    faces = addon.bridge.triangles(obj.data)
    plan = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]])
    # A viewport update is live quality: the bound number of ARAP iterations.
    core = plan.evaluate(T[None], iterations=obj.logexp_edit.live_iterations)
    final = plan.evaluate(T[None])
    return {"ret": ret, "msg": msg, "live": live, "core": core, "final": final, "T": T,
            "top": groups["Top"], "anchor": groups["Anchor"], "rest": X,
            "quality": addon.edit_live.runtime.quality(obj)}


def arap_bake_and_apply_use_final_quality(path):
    """A keyed control baked to a point cache and an edit applied as a shape key: both at
    final quality, like the core's converged solve; the live frame before was live quality."""
    obj, X, groups, ctrl, ret, msg = bar_with_control()
    ctrl.keyframe_insert("location", frame=1)
    ctrl.location = (1.5, 0.0, 3.5)
    ctrl.keyframe_insert("location", frame=3)
    scene.save(path)
    bpy.context.scene.frame_set(3)
    live = evaluated(obj)
    live_quality = addon.edit_live.runtime.quality(obj)
    T = np.array(ctrl.matrix_world) @ np.linalg.inv(np.array(Matrix.Translation((0, 0, 4.0))))
    faces = addon.bridge.triangles(obj.data)
    plan = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]])
    final = plan.evaluate(T[None])
    live_core = plan.evaluate(T[None], iterations=obj.logexp_edit.live_iterations)
    s = obj.logexp_edit
    s.frame_start, s.frame_end = 1, 3
    ret_bake, msg_bake = run_op(bpy.ops.logexp.edit_bake)
    bpy.context.scene.frame_set(3)
    baked = evaluated(obj)

    # The file saved while bound: Apply at frame 3 there.
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Bar"]
    scene.select_only(obj)
    bpy.context.scene.frame_set(3)
    ret_apply, msg_apply = run_op(bpy.ops.logexp.edit_apply)
    applied = addon.bridge.shape_key_positions(obj.data.shape_keys.key_blocks[-1])
    return {"ret": ret, "msg": msg, "live": live, "live_core": live_core, "final": final,
            "baked": baked, "applied": applied, "bake": (ret_bake, msg_bake),
            "apply": (ret_apply, msg_apply), "live_quality": live_quality, "rest": X}


def gimbal_lock_and_two_handles():
    out = {}
    euler = Euler((math.radians(30), math.radians(90), math.radians(-20)))
    for mode in ("XYZ", "QUATERNION"):
        scene.reset()
        obj, X, groups = make_bar()
        ctrl = control()
        ctrl.rotation_mode = mode
        setup_edit(obj, [("Top", ctrl)])
        if mode == "XYZ":
            ctrl.rotation_euler = euler
        else:
            ctrl.rotation_quaternion = euler.to_quaternion()
        scene.refresh()
        out[mode] = evaluated(obj)
    out["rest"] = X

    scene.reset()
    obj, X, groups = make_bar()
    mid = np.flatnonzero(np.abs(X[:, 2]) < 0.01)
    scene.add_group(obj, "Middle", mid)
    top, middle = control("Top"), control("Middle", (0, 0, 0))
    ret, msg = setup_edit(obj, [("Top", top), ("Middle", middle)])
    middle.location = (1.0, 0, 0)
    top.rotation_euler = (0, math.radians(60), 0)
    scene.refresh()
    two = evaluated(obj)
    out["two"] = {"ret": ret, "msg": msg, "mid_shift": two[mid] - X[mid],
                  "top": two[groups["Top"]], "rest_top": X[groups["Top"]],
                  "handles": len(obj.logexp_edit.handles)}
    return out


def bake_and_cli_play_without_the_extension(src, out):
    obj, X, groups = make_bar()
    ctrl = control()
    ctrl.keyframe_insert("rotation_euler", frame=1)
    ctrl.rotation_euler = (0, 0, math.radians(270))
    ctrl.keyframe_insert("rotation_euler", frame=9)
    scene.save(src)
    args = ["edit", "--input", src, "--object", "Bar", "--frames", "1:9", "--output", out]
    rc = addon.cli.main(args + ["--anchor", "Anchor", "--handle", "Top:Ctrl"])
    obj = bpy.data.objects["Bar"]
    mods = [m.type for m in obj.modifiers]
    addon_utils.disable(addon.NAME)
    played = scene.positions_at(obj, (1, 5, 9))
    addon_utils.enable(addon.NAME)
    bpy.ops.wm.open_mainfile(filepath=src)
    obj = bpy.data.objects["Bar"]
    bpy.context.scene.frame_set(1)
    setup_edit(obj, [("Top", bpy.data.objects["Ctrl"])])
    # A bake is final quality: what Apply would keep at each frame.
    final = {}
    for f in (1, 5, 9):
        bpy.context.scene.frame_set(f)
        final[str(f)] = addon.edit_live.runtime.evaluate(obj)
    bad = addon.cli.main(args + ["--handle", "Top:Nope"])
    return {"rc": rc, "bad": bad, "mods": mods, "played": played, "final": final, "rest": X}


def refusals_and_warnings():
    out = {}
    obj, X, groups = make_bar()
    ctrl = control()
    out["single_no_anchor"] = setup_edit(obj, [("Top", ctrl)], anchor="")
    obj.logexp_edit.handles.clear()
    scene.add_group(obj, "Overlap", list(groups["Top"][:4]) + list(groups["Anchor"][:3]))
    out["overlap"] = setup_edit(obj, [("Overlap", ctrl)])
    obj.logexp_edit.handles.clear()
    obj.vertex_groups.new(name="Empty")
    out["empty"] = setup_edit(obj, [("Empty", ctrl)])
    obj.logexp_edit.handles.clear()
    out["missing_group"] = setup_edit(obj, [("Nope", ctrl)])
    obj.logexp_edit.handles.clear()
    out["no_control"] = setup_edit(obj, [("Top", None)])
    out["unchanged"] = obj.data.shape_keys is None and not obj.logexp_edit.bound

    obj.logexp_edit.handles.clear()
    out["bound"] = setup_edit(obj, [("Top", ctrl)])
    bpy.data.objects.remove(ctrl)
    bpy.context.scene.frame_set(3)
    out["deleted_status"] = addon.edit_live.status(obj)

    scene.reset()
    obj, X, groups = make_bar()
    ctrl = control()
    # An island with no anchored or handle vertex: a separate small cube in the same mesh.
    bm = bmesh.new()
    bm.from_mesh(obj.data)
    bmesh.ops.create_cube(bm, size=0.3, matrix=Matrix.Translation((2, 0, 0)))
    bm.to_mesh(obj.data)
    bm.free()
    obj.data.update()
    ret, msg = setup_edit(obj, [("Top", ctrl)])
    out["island"] = {"ret": ret, "notes": addon.edit_live.notes(obj)}
    scene.change_topology(obj.data)
    ctrl.location.x += 0.1
    scene.refresh()
    out["topology_status"] = addon.edit_live.status(obj)
    return out


def render_live_edit(out):
    obj, X, groups, ctrl, ret, msg = bar_with_control()
    ctrl.keyframe_insert("rotation_euler", frame=1)
    ctrl.rotation_euler = (math.radians(90), 0, 0)
    ctrl.keyframe_insert("rotation_euler", frame=3)
    files = scene.render_animation(out, (12, 0, 0), (90, 0, 90))
    bpy.context.scene.frame_set(3)
    return {"files": files, "lock": bpy.context.scene.render.use_lock_interface,
            "spread": np.ptp(evaluated(obj)[groups["Top"]], axis=0)}


def default_cache_files_per_object(path):
    bars, rest = [], {}
    for i, turn in enumerate((90, -90)):
        obj, X, groups = make_bar(f"Bar{i}")
        obj.location.x = 3.0 * i
        ctrl = control(f"Ctrl{i}", location=(3.0 * i, 0.0, 4.0))
        setup_edit(obj, [("Top", ctrl)])
        ctrl.keyframe_insert("rotation_euler", frame=1)
        ctrl.rotation_euler = (math.radians(turn), 0, 0)
        ctrl.keyframe_insert("rotation_euler", frame=3)
        bars.append(obj)
        rest[obj.name] = X
    scene.save(path)
    bpy.context.scene.frame_set(3)
    live = {obj.name: addon.edit_live.runtime.evaluate(obj) for obj in bars}  # final quality
    for obj in bars:
        s = obj.logexp_edit
        s.frame_start, s.frame_end = 1, 3
        scene.select_only(obj)
        ret, msg = run_op(bpy.ops.logexp.edit_bake)
        assert ret == ["FINISHED"], msg
    addon_utils.disable(addon.NAME)
    bpy.context.scene.frame_set(3)
    baked = {obj.name: evaluated(obj) for obj in bars}
    return {"files": sorted(f for f in os.listdir(os.path.dirname(path)) if f.endswith(".pc2")),
            "live": live, "baked": baked, "rest": rest,
            "keys": [obj.data.shape_keys is None for obj in bars]}
