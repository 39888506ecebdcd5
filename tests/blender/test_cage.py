"""Cage deformation in Blender: bind, live cage edits (object, Edit Mode, animation), bakes.

Positions cross Blender as float32; F32_TOL = 1e-5 of the mesh size covers the rounding.
"""

import numpy as np
import pytest

F32_TOL = 1e-5

SETUP = """
import math, os
import addon_utils, bmesh
cage_core = __import__(ADDON_MODULE + ".core.cage", fromlist=["cage"])
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])
cage_live = __import__(ADDON_MODULE + ".operators.cage_live", fromlist=["cage_live"])

def make_scene(method="MVC"):
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=16, ring_count=8)
    ball = bpy.context.active_object
    ball.name = "Ball"
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    cage = bpy.context.active_object
    cage.name = "Cage"
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=1)
    bpy.ops.object.mode_set(mode="OBJECT")
    s = ball.logexp_cage
    s.cage = cage
    s.method = method
    select_only(ball)
    return ball, cage

def run_op(op, **kw):
    try:
        return sorted(op(**kw)), ""
    except RuntimeError as err:
        return ["CANCELLED"], str(err)

def evaluated(obj):
    return bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())

def cage_now(ball):
    return cage_live.current_cage(ball)
"""


@pytest.mark.parametrize("method", ["MVC", "GREEN", "LOGEXP"])
def test_unchanged_cage_keeps_the_mesh_and_a_moved_vertex_matches_the_core(blender, method):
    code = SETUP + """
ball, cage = make_scene(params["method"])
rest = bridge.vertex_positions(ball.data)
ret, msg = run_op(bpy.ops.logexp.cage_bind)
unchanged = evaluated(ball)
V0, F0 = cage_now(ball)
binding = cage_core.bind(rest, V0, F0, method=params["method"].lower())
# Move one cage vertex in Object Mode data (what a script or a shape key does).
corner = int(np.argmax(V0 @ np.array([1.0, 1.0, 1.0])))
cage.data.vertices[corner].co.x += 0.4
cage.data.update()
bpy.context.view_layer.update()
moved = evaluated(ball)
V1, _ = cage_now(ball)
core = binding.evaluate(V1)
result = {"ret": ret, "msg": msg, "rest": rest, "unchanged": unchanged, "moved": moved,
          "core": core}
"""
    out = blender.run(code, method=method)
    assert out["ret"] == ["FINISHED"], out["msg"]
    rest = np.array(out["rest"])
    size = np.linalg.norm(np.ptp(rest, axis=0))
    np.testing.assert_allclose(out["unchanged"], rest, atol=F32_TOL * size)
    np.testing.assert_allclose(out["moved"], out["core"], atol=F32_TOL * size)
    assert np.abs(np.array(out["moved"]) - rest).max() > 1e-3


def test_edit_mode_object_motion_and_animation_drive_the_mesh(blender, tmp_path):
    code = SETUP + """
ball, cage = make_scene("MVC")
rest = bridge.vertex_positions(ball.data)
run_op(bpy.ops.logexp.cage_bind)
# Edit Mode on the cage: move all vertices with x > 0 further out.
select_only(cage)
bpy.ops.object.mode_set(mode="EDIT")
bm = bmesh.from_edit_mesh(cage.data)
for v in bm.verts:
    if v.co.x > 0.5:
        v.co.x += 0.5
bmesh.update_edit_mesh(cage.data)
bpy.context.view_layer.update()
edit_mode = evaluated(ball)
bpy.ops.object.mode_set(mode="OBJECT")
select_only(ball)
# Moving the cage object carries the mesh.
cage.location = (0.0, 0.0, 1.0)
bpy.context.view_layer.update()
moved = evaluated(ball)
# Animate the cage with its own shape key, then bake and replay without the extension.
cage.location = (0.0, 0.0, 0.0)
cage.shape_key_add(name="Basis")
squash = cage.shape_key_add(name="Squash", from_mix=False)
for p in squash.points:
    p.co.z *= 0.5
squash.value = 0.0; squash.keyframe_insert("value", frame=1)
squash.value = 1.0; squash.keyframe_insert("value", frame=5)
frames_live = {}
for f in (1, 3, 5):
    bpy.context.scene.frame_set(f)
    frames_live[f] = evaluated(ball)
bpy.ops.wm.save_as_mainfile(filepath=params["path"])
s = ball.logexp_cage
s.frame_start, s.frame_end, s.cache_path = 1, 5, "//ball.pc2"
ret, msg = run_op(bpy.ops.logexp.cage_bake)
addon_utils.disable(ADDON_MODULE)
frames_baked = {}
for f in (1, 3, 5):
    bpy.context.scene.frame_set(f)
    frames_baked[f] = evaluated(ball)
result = {"rest": rest, "edit_mode": edit_mode, "moved": moved, "ret": ret, "msg": msg,
          "live": frames_live, "baked": frames_baked}
"""
    out = blender.run(code, path=str(tmp_path / "cage.blend"))
    rest = np.array(out["rest"])
    edit_mode = np.array(out["edit_mode"])
    right = rest[:, 0] > 0.3
    assert edit_mode[right, 0].mean() > rest[right, 0].mean() + 0.05  # the mesh followed
    # Leaving Edit Mode keeps the cage edit; moving the cage object then carries that shape.
    np.testing.assert_allclose(out["moved"], edit_mode + [0, 0, 1.0], atol=1e-4)
    live5 = np.array(out["live"]["5"])
    assert np.ptp(live5[:, 2]) < 0.8 * np.ptp(rest[:, 2])  # squashed with the cage
    assert out["ret"] == ["FINISHED"], out["msg"]
    for f in ("1", "3", "5"):
        np.testing.assert_allclose(out["baked"][f], out["live"][f], atol=1e-5)


def test_logexp_strength_zero_on_a_region_changes_that_region(blender):
    code = SETUP + """
ball, cage = make_scene("LOGEXP")
rest = bridge.vertex_positions(ball.data)
V, _ = cage_now(ball)
vg = cage.vertex_groups.new(name="Top")
vg.add([int(i) for i in np.flatnonzero(V[:, 2] > 0.5)], 1.0, "REPLACE")
ret, msg = run_op(bpy.ops.logexp.cage_bind)
for v in cage.data.vertices:
    v.co.x *= 1.6  # stretch the cage along x
cage.data.update()
bpy.context.view_layer.update()
full = evaluated(ball)
s = ball.logexp_cage
s.stretch_group = "Top"
s.stretch_strength = 0.0
held = evaluated(ball)
result = {"ret": ret, "msg": msg, "rest": rest, "full": full, "held": held}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    rest, full, held = (np.array(out[k]) for k in ("rest", "full", "held"))
    top = rest[:, 2] > 0.4
    width = lambda X, m: np.ptp(X[m, 0])  # noqa: E731
    assert width(full, top) > 1.2 * width(rest, top)  # stretched with the cage
    assert width(held, top) < width(full, top) - 0.05  # strength 0 holds the top back


def test_cli_cage_and_refusals(blender, tmp_path):
    code = SETUP + """
cli = __import__(ADDON_MODULE + ".operators.cli", fromlist=["cli"])
out = {}
ball, cage = make_scene("MVC")
cage.keyframe_insert("location", frame=1)
cage.location.x = 1.0; cage.keyframe_insert("location", frame=3)
bpy.ops.wm.save_as_mainfile(filepath=params["src"])
out["rc"] = cli.main(["cage", "--input", params["src"], "--object", "Ball", "--cage", "Cage",
                      "--frames", "1:3", "--output", params["out"]])
ball = bpy.data.objects["Ball"]
out["mods"] = [m.type for m in ball.modifiers]
bpy.context.scene.frame_set(3)
out["end_shift"] = float(np.mean(evaluated(ball)[:, 0]))
out["bad_rc"] = cli.main(["cage", "--input", params["src"], "--object", "Ball", "--cage",
                          "Nope", "--frames", "1:3", "--output", params["out"]])

bpy.ops.wm.read_homefile(use_empty=True)
ball, cage = make_scene("MVC")
keys_before = ball.data.shape_keys
s = ball.logexp_cage
s.cage = None
out["no_cage"] = run_op(bpy.ops.logexp.cage_bind)
s.cage = cage
bm = bmesh.new(); bm.from_mesh(cage.data)
bm.faces.ensure_lookup_table()
bmesh.ops.delete(bm, geom=[bm.faces[0]], context="FACES_ONLY")
bm.to_mesh(cage.data); bm.free(); cage.data.update()
out["open"] = run_op(bpy.ops.logexp.cage_bind)
out["untouched"] = ball.data.shape_keys is None and not s.bound

bpy.ops.wm.read_homefile(use_empty=True)
ball, cage = make_scene("MVC")
cage.location = (10.0, 0.0, 0.0)
bpy.context.view_layer.update()
out["outside"] = run_op(bpy.ops.logexp.cage_bind)
cage.location = (0.0, 0.0, 0.0)
bpy.context.view_layer.update()
out["bound"] = run_op(bpy.ops.logexp.cage_bind)
bm = bmesh.new(); bm.from_mesh(cage.data)
bm.edges.ensure_lookup_table()
bmesh.ops.subdivide_edges(bm, edges=bm.edges[:1], cuts=1)
bm.to_mesh(cage.data); bm.free(); cage.data.update()
bpy.context.view_layer.update()
out["cage_topology"] = cage_live.status(ball)
bpy.data.objects.remove(cage)
bpy.context.scene.frame_set(2)
out["deleted"] = cage_live.status(ball)
result = out
"""
    out = blender.run(code, src=str(tmp_path / "src.blend"), out=str(tmp_path / "out.blend"))
    assert out["rc"] == 0 and out["bad_rc"] == 1
    assert out["mods"] == ["MESH_CACHE"]
    assert out["end_shift"] == pytest.approx(1.0, abs=1e-3)
    assert out["no_cage"][0] == ["CANCELLED"] and "Choose a cage" in out["no_cage"][1]
    assert out["open"][0] == ["CANCELLED"] and "boundary edge" in out["open"][1]
    assert out["untouched"]
    assert out["outside"][0] == ["CANCELLED"] and "encloses none" in out["outside"][1]
    assert out["bound"][0] == ["FINISHED"], out["bound"][1]
    assert "Bind again" in out["cage_topology"]
    assert "deleted" in out["deleted"]


def test_rendering_an_animated_cage_and_the_same_object_refusal(blender, tmp_path):
    code = SETUP + """
ball, cage = make_scene("MVC")
ret, msg = run_op(bpy.ops.logexp.cage_bind)
cage.keyframe_insert("location", frame=1)
cage.location.z = 1.0; cage.keyframe_insert("location", frame=3)
scene = bpy.context.scene
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
scene.collection.objects.link(cam); scene.camera = cam
cam.location = (0, -8, 0.5); cam.rotation_euler = (math.radians(90), 0, 0)
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x = scene.render.resolution_y = 32
scene.frame_start, scene.frame_end = 1, 3
scene.render.filepath = os.path.join(params["out"], "frame_")
bpy.ops.render.render(animation=True)
scene.frame_set(3)
lifted = float(evaluated(ball)[:, 2].mean())
other, _ = make_scene("MVC")
other.logexp_cage.cage = other  # a script can assign it; Bind must refuse
select_only(other)
same = run_op(bpy.ops.logexp.cage_bind)
result = {"ret": ret, "msg": msg, "files": sorted(os.listdir(params["out"])), "lifted": lifted,
          "same": same}
"""
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run(code, out=str(out_dir))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert out["lifted"] == pytest.approx(1.0, abs=1e-3)  # the mesh rode up with its cage
    assert out["same"][0] == ["CANCELLED"] and "same object" in out["same"][1]


def test_logexp_bake_is_the_same_from_any_frame_and_group_weights_count(blender, tmp_path):
    """A cage spun 0 -> 360 deg with rotation strength 0.5 turns the mesh 90 deg at frame 13
    and 180 deg at frame 25 when played; baking while sitting on the last frame gives the
    same (the rotation tracking restarts). Editing a region group's weights re-evaluates."""
    code = SETUP + """
from bpy_extras import anim_utils
ball, cage = make_scene("LOGEXP")
scene = bpy.context.scene
cage.rotation_mode = "XYZ"
for f, deg in ((1, 0.0), (25, 360.0)):
    cage.rotation_euler = (0, 0, math.radians(deg)); cage.keyframe_insert("rotation_euler", frame=f)
ad = cage.animation_data
for fc in anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves:
    for kp in fc.keyframe_points:
        kp.interpolation = "LINEAR"
ball.logexp_cage.rotation_strength = 0.5
scene.frame_set(1)
select_only(ball)
ret, msg = run_op(bpy.ops.logexp.cage_bind)
rest = bridge.vertex_positions(ball.data)
tip = int(np.argmax(rest[:, 0]))

def angle():
    X = evaluated(ball)
    return math.degrees(math.atan2(X[tip, 1], X[tip, 0]))

played = {}
for f in range(1, 26):
    scene.frame_set(f)
    if f in (13, 25):
        played[f] = angle()

# Region weights: put the top cage vertices in a group at weight 0, then raise it to 1.
scene.frame_set(13)
s = ball.logexp_cage
V, _ = cage_now(ball)
vg = cage.vertex_groups.new(name="Top")
vg.add([int(i) for i in np.flatnonzero(V[:, 2] > 0.5)], 0.0, "REPLACE")
s.rotation_group = "Top"
before = evaluated(ball)
vg.add([int(i) for i in np.flatnonzero(V[:, 2] > 0.5)], 1.0, "REPLACE")
cage.data.update()
bpy.context.view_layer.update()
after = evaluated(ball)
s.rotation_group = ""

bpy.ops.wm.save_as_mainfile(filepath=params["path"])
s.frame_start, s.frame_end, s.cache_path = 1, 25, "//spin.pc2"
scene.frame_set(25)  # the user sits on the last frame, then bakes
bake = run_op(bpy.ops.logexp.cage_bake)
baked = {}
for f in (13, 25):
    scene.frame_set(f)
    baked[f] = angle()
result = {"ret": ret, "msg": msg, "played": played, "baked": baked, "bake": bake,
          "moved_by_weights": float(np.abs(after - before).max())}
"""
    out = blender.run(code, path=str(tmp_path / "spin.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["bake"][0] == ["FINISHED"], out["bake"][1]
    assert out["played"]["13"] == pytest.approx(90.0, abs=2.0)
    assert abs(abs(out["played"]["25"]) - 180.0) < 2.0
    assert out["baked"]["13"] == pytest.approx(out["played"]["13"], abs=1e-3)
    assert out["baked"]["25"] == pytest.approx(out["played"]["25"], abs=1e-3)
    assert out["moved_by_weights"] > 1e-3
