"""Poisson editing in Blender: handles driven by control objects, live, animated, baked.

Positions cross Blender as float32: F32_TOL = 1e-5 of the bar's size covers the rounding.
"""

import numpy as np
from scipy.spatial import ConvexHull

F32_TOL = 1e-5

SETUP = """
import math, os
import addon_utils
from bpy_extras import anim_utils
from mathutils import Euler, Quaternion
poisson = __import__(ADDON_MODULE + ".core.poisson", fromlist=["poisson"])
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])
edit_live = __import__(ADDON_MODULE + ".operators.edit_live", fromlist=["edit_live"])

WIDTH, LENGTH = 0.4, 8.0  # slender (20:1) like a limb; see the twist test

def make_bar(name="Bar", across=4, along=32):
    # A closed box bar along z from -4 to 4: side rings of quads, fan caps.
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
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(verts, [], faces)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    select_only(obj)
    X = bridge.vertex_positions(obj.data)
    groups = {}
    for group, mask in (("Anchor", X[:, 2] < -LENGTH / 2 + 1e-6),
                        ("Top", X[:, 2] > LENGTH / 2 - 1e-6)):
        vg = obj.vertex_groups.new(name=group)
        vg.add([int(i) for i in np.flatnonzero(mask)], 1.0, "REPLACE")
        groups[group] = np.flatnonzero(mask)
    return obj, X, groups

def control(name="Ctrl", location=(0.0, 0.0, 4.0)):
    ctrl = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(ctrl)
    ctrl.location = location
    return ctrl

def setup_edit(obj, handles, anchor="Anchor", blend="LOGEXP"):
    s = obj.logexp_edit
    s.anchor_group = anchor
    s.blend = blend
    for group, ctrl in handles:
        item = s.handles.add(); item.vertex_group = group; item.control = ctrl
    select_only(obj)
    return run_op(bpy.ops.logexp.edit_bind)

def run_op(op, **kw):
    try:
        return sorted(op(**kw)), ""
    except RuntimeError as err:
        return ["CANCELLED"], str(err)

def evaluated(obj):
    return bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())
"""


def section_areas(X, rest):
    """Convex-hull area of every inner cross-section (rest z levels) of the bar."""
    levels = np.unique(np.round(rest[:, 2], 5))[1:-1]
    areas = []
    for z in levels:
        ring = np.abs(rest[:, 2] - z) < 1e-4
        pts = np.asarray(X)[ring]
        # Project on the plane through the section's points (least squares normal).
        centred = pts - pts.mean(axis=0)
        _, _, vt = np.linalg.svd(centred)
        areas.append(ConvexHull(centred @ vt[:2].T).volume)
    return np.array(areas)


def test_twist_keyed_to_a_full_turn_keeps_sections_and_linear_collapses(blender):
    code = SETUP + """
out = {}
for blend in ("LOGEXP", "LINEAR"):
    bpy.ops.wm.read_homefile(use_empty=True)
    obj, X, groups = make_bar()
    ctrl = control()
    ctrl.rotation_euler = (0, 0, 0); ctrl.keyframe_insert("rotation_euler", frame=1)
    ctrl.rotation_euler = (0, 0, math.radians(360)); ctrl.keyframe_insert("rotation_euler", frame=13)
    ad = ctrl.animation_data
    for fc in anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves:
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"  # frame 7 is then exactly half a turn
    ret, msg = setup_edit(obj, [("Top", ctrl)], blend=blend)
    frames = {}
    for f in (13, 7, 1, 4, 10):  # out of order, as a render farm may ask
        bpy.context.scene.frame_set(f)
        frames[f] = evaluated(obj)
    out[blend] = {"ret": ret, "msg": msg, "frames": frames, "rest": X}
result = out
"""
    out = blender.run(code)
    for blend in ("LOGEXP", "LINEAR"):
        assert out[blend]["ret"] == ["FINISHED"], out[blend]["msg"]
    rest = np.array(out["LOGEXP"]["rest"])
    rest_areas = section_areas(rest, rest)
    # Rotation-only target gradients cannot hold the shear a twist needs, so sections shrink
    # with twist rate x radius: on this 20:1 bar about 7% at the full turn (an 8:1 bar loses
    # about 30%); the bound is 10%.
    for f, X in out["LOGEXP"]["frames"].items():
        ratio = section_areas(X, rest) / rest_areas
        assert np.all(np.abs(ratio - 1.0) <= 0.10), (f, ratio.min(), ratio.max())
    # Frame 7 is 180 deg at the top: linear blending of the matrices collapses a section.
    linear = section_areas(out["LINEAR"]["frames"]["7"], rest) / rest_areas
    assert linear.min() < 0.5
    # Frame 13 is a full turn: the middle of the bar has turned half a turn (not zero).
    X13 = np.array(out["LOGEXP"]["frames"]["13"])
    mid = np.abs(rest[:, 2] - np.median(np.unique(np.round(rest[:, 2], 5)))) < 1e-4
    corner = mid & (rest[:, 0] > 0.19) & (rest[:, 1] > 0.19)
    assert np.all(X13[corner, 0] < 0) and np.all(X13[corner, 1] < 0)


def test_live_control_move_matches_the_core_and_lands_handles(blender):
    code = SETUP + """
obj, X, groups = make_bar()
ctrl = control()
ret, msg = setup_edit(obj, [("Top", ctrl)])
ctrl.rotation_euler = (math.radians(90), 0, 0)
ctrl.location = (0.5, 0.0, 4.2)
bpy.context.view_layer.update()  # the depsgraph update the viewport would send
live = evaluated(obj)
C_now = np.array(ctrl.matrix_world)
C_bind = np.eye(4); C_bind[:3, 3] = (0, 0, 4.0)
T = C_now @ np.linalg.inv(C_bind)
faces = bridge.triangles(obj.data)
core = poisson.bind(X, faces, groups["Anchor"], [groups["Top"]]).evaluate(T[None])
result = {"ret": ret, "msg": msg, "live": live, "core": core, "T": T,
          "top": groups["Top"], "anchor": groups["Anchor"], "rest": X}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    live, core, rest = (np.array(out[k]) for k in ("live", "core", "rest"))
    scale = np.linalg.norm(np.ptp(rest, axis=0))
    np.testing.assert_allclose(live, core, atol=F32_TOL * scale)
    T = np.array(out["T"])
    top, anchor = out["top"], out["anchor"]
    np.testing.assert_allclose(live[top], rest[top] @ T[:3, :3].T + T[:3, 3],
                               atol=F32_TOL * scale)
    np.testing.assert_allclose(live[anchor], rest[anchor], atol=F32_TOL * scale)
    assert np.abs(live - rest).max() > 0.5  # it did move


def test_gimbal_lock_euler_equals_quaternion_and_two_handles(blender):
    code = SETUP + """
out = {}
for mode in ("XYZ", "QUATERNION"):
    bpy.ops.wm.read_homefile(use_empty=True)
    obj, X, groups = make_bar()
    ctrl = control()
    ctrl.rotation_mode = mode
    setup_edit(obj, [("Top", ctrl)])
    if mode == "XYZ":
        ctrl.rotation_euler = (math.radians(30), math.radians(90), math.radians(-20))
    else:
        ctrl.rotation_quaternion = Euler((math.radians(30), math.radians(90),
                                          math.radians(-20))).to_quaternion()
    bpy.context.view_layer.update()
    out[mode] = evaluated(obj)

bpy.ops.wm.read_homefile(use_empty=True)
obj, X, groups = make_bar()
mid = np.flatnonzero(np.abs(X[:, 2]) < 0.01)
vg = obj.vertex_groups.new(name="Middle"); vg.add([int(i) for i in mid], 1.0, "REPLACE")
top, middle = control("Top"), control("Middle", (0, 0, 0))
ret, msg = setup_edit(obj, [("Top", top), ("Middle", middle)])
middle.location = (1.0, 0, 0)
top.rotation_euler = (0, math.radians(60), 0)
bpy.context.view_layer.update()
two = evaluated(obj)
out["two"] = {"ret": ret, "msg": msg, "mid_shift": two[mid] - X[mid],
              "top": two[groups["Top"]], "rest_top": X[groups["Top"]], "handles": len(obj.logexp_edit.handles)}
result = out
"""
    out = blender.run(code)
    np.testing.assert_allclose(out["XYZ"], out["QUATERNION"], atol=1e-5)
    two = out["two"]
    assert two["ret"] == ["FINISHED"], two["msg"]
    np.testing.assert_allclose(two["mid_shift"], np.tile([1.0, 0, 0], (len(two["mid_shift"]), 1)),
                               atol=1e-5)
    # The top turned 60 deg about its control: its corners (0.28 from the axis) moved.
    assert np.abs(np.array(two["top"]) - two["rest_top"]).max() > 0.1


def test_bake_point_cache_and_cli_play_without_the_extension(blender, tmp_path):
    code = SETUP + """
cli = __import__(ADDON_MODULE + ".operators.cli", fromlist=["cli"])
obj, X, groups = make_bar()
ctrl = control()
ctrl.keyframe_insert("rotation_euler", frame=1)
ctrl.rotation_euler = (0, 0, math.radians(270)); ctrl.keyframe_insert("rotation_euler", frame=9)
bpy.ops.wm.save_as_mainfile(filepath=params["src"])
rc = cli.main(["edit", "--input", params["src"], "--object", "Bar", "--anchor", "Anchor",
               "--handle", "Top:Ctrl", "--frames", "1:9", "--output", params["out"]])
obj = bpy.data.objects["Bar"]
mods = [m.type for m in obj.modifiers]
addon_utils.disable(ADDON_MODULE)
played = {}
for f in (1, 5, 9):
    bpy.context.scene.frame_set(f)
    played[f] = evaluated(obj)
addon_utils.enable(ADDON_MODULE)
bpy.ops.wm.open_mainfile(filepath=params["src"])
obj = bpy.data.objects["Bar"]; ctrl = bpy.data.objects["Ctrl"]
bpy.context.scene.frame_set(1)
setup_edit(obj, [("Top", ctrl)])
live = {}
for f in (1, 5, 9):
    bpy.context.scene.frame_set(f)
    live[f] = evaluated(obj)
bad = cli.main(["edit", "--input", params["src"], "--object", "Bar", "--handle", "Top:Nope",
                "--frames", "1:9", "--output", params["out"]])
result = {"rc": rc, "bad": bad, "mods": mods, "played": played, "live": live}
"""
    out = blender.run(code, src=str(tmp_path / "edit_src.blend"), out=str(tmp_path / "edit.blend"))
    assert out["rc"] == 0 and out["bad"] == 1
    assert out["mods"] == ["MESH_CACHE"]
    for f in ("1", "5", "9"):
        np.testing.assert_allclose(out["played"][f], out["live"][f], atol=1e-5)


def test_refusals_and_warnings(blender):
    code = SETUP + """
import bmesh
out = {}
obj, X, groups = make_bar()
ctrl = control()
keys_before = obj.data.shape_keys
out["single_no_anchor"] = setup_edit(obj, [("Top", ctrl)], anchor="")
obj.logexp_edit.handles.clear()
over = obj.vertex_groups.new(name="Overlap")
over.add([int(i) for i in groups["Top"][:4]] + [int(i) for i in groups["Anchor"][:3]], 1.0, "REPLACE")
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
out["deleted_status"] = edit_live.status(obj)

bpy.ops.wm.read_homefile(use_empty=True)
obj, X, groups = make_bar()
ctrl = control()
# An island with no anchored or handle vertex: a separate small cube in the same mesh.
bm = bmesh.new(); bm.from_mesh(obj.data)
bmesh.ops.create_cube(bm, size=0.3, matrix=__import__("mathutils").Matrix.Translation((2, 0, 0)))
bm.to_mesh(obj.data); bm.free(); obj.data.update()
ret, msg = setup_edit(obj, [("Top", ctrl)])
out["island"] = {"ret": ret, "notes": edit_live.notes(obj)}
bm = bmesh.new(); bm.from_mesh(obj.data)
bmesh.ops.subdivide_edges(bm, edges=bm.edges[:2], cuts=1)
bm.to_mesh(obj.data); bm.free(); obj.data.update()
ctrl.location.x += 0.1
bpy.context.view_layer.update()
out["topology_status"] = edit_live.status(obj)
result = out
"""
    out = blender.run(code)
    for name, phrase in (("single_no_anchor", "anchor"), ("overlap", "overlap"),
                         ("empty", "empty"), ("missing_group", 'no vertex group "Nope"'),
                         ("no_control", "no control object")):
        ret, msg = out[name]
        assert ret == ["CANCELLED"], name
        assert phrase in msg.lower() or phrase in msg, (name, msg)
    assert "share 3 vert" in out["overlap"][1]  # says how many vertices overlap
    assert out["unchanged"]
    assert out["bound"][0] == ["FINISHED"]
    assert "was deleted" in out["deleted_status"]
    assert out["island"]["ret"] == ["FINISHED"]
    assert any("island" in note.lower() for note in out["island"]["notes"])
    assert "press Bind again" in out["topology_status"]


def test_rendering_an_animation_with_a_live_edit(blender, tmp_path):
    code = SETUP + """
obj, X, groups = make_bar()
ctrl = control()
setup_edit(obj, [("Top", ctrl)])
ctrl.keyframe_insert("rotation_euler", frame=1)
ctrl.rotation_euler = (math.radians(90), 0, 0); ctrl.keyframe_insert("rotation_euler", frame=3)
scene = bpy.context.scene
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
scene.collection.objects.link(cam); scene.camera = cam
cam.location = (12, 0, 0); cam.rotation_euler = (math.radians(90), 0, math.radians(90))
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x = scene.render.resolution_y = 32
scene.frame_start, scene.frame_end = 1, 3
scene.render.filepath = os.path.join(params["out"], "frame_")
bpy.ops.render.render(animation=True)
scene.frame_set(3)
top = evaluated(obj)[groups["Top"]]
result = {"files": sorted(os.listdir(params["out"])), "lock": scene.render.use_lock_interface,
          "spread": np.ptp(top, axis=0)}
"""
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run(code, out=str(out_dir))
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert out["lock"] is True
    # The top cap (flat in xy at rest) turned 90 deg about x with its control: now flat in xz.
    spread = np.array(out["spread"])
    assert spread[2] > 0.35 and spread[1] < 0.05


def test_default_cache_files_are_per_object(blender, tmp_path):
    """Two bars baked with the default cache path get a file each and play their own motion."""
    code = SETUP + """
bars = []
for i, turn in enumerate((90, -90)):
    obj, X, groups = make_bar(f"Bar{i}")
    obj.location.x = 3.0 * i
    ctrl = control(f"Ctrl{i}", location=(3.0 * i, 0.0, 4.0))
    setup_edit(obj, [("Top", ctrl)])
    ctrl.keyframe_insert("rotation_euler", frame=1)
    ctrl.rotation_euler = (math.radians(turn), 0, 0); ctrl.keyframe_insert("rotation_euler", frame=3)
    bars.append(obj)
bpy.ops.wm.save_as_mainfile(filepath=params["path"])
live = {}
for obj in bars:
    bpy.context.scene.frame_set(3)
    live[obj.name] = evaluated(obj)
for obj in bars:
    s = obj.logexp_edit
    s.frame_start, s.frame_end = 1, 3
    select_only(obj)
    ret, msg = run_op(bpy.ops.logexp.edit_bake)
    assert ret == ["FINISHED"], msg
addon_utils.disable(ADDON_MODULE)
bpy.context.scene.frame_set(3)
baked = {obj.name: evaluated(obj) for obj in bars}
result = {"files": sorted(f for f in os.listdir(os.path.dirname(params["path"]))
                          if f.endswith(".pc2")),
          "live": live, "baked": baked,
          "keys": [obj.data.shape_keys is None for obj in bars]}
"""
    out = blender.run(code, path=str(tmp_path / "two.blend"))
    assert out["files"] == ["Bar0_edit.pc2", "Bar1_edit.pc2"]
    for name in ("Bar0", "Bar1"):
        np.testing.assert_allclose(out["baked"][name], out["live"][name], atol=1e-5)
    assert out["keys"] == [True, True]  # the Basis the edit had to add is gone again
