"""The shape-key morph in Blender: live frames, reload, both bakes, N-way, CLI, refusals.

Blender stores positions as float32, so positions read back from an evaluated mesh agree
with the float64 core to about 1e-7 of the coordinates; F32_TOL = 1e-5 (relative to the
bounding box of a 4-unit bar) leaves room for that.
"""

import numpy as np

F32_TOL = 1e-5

SETUP = """
import math, os
import addon_utils
core_morph = __import__(ADDON_MODULE + ".core.morph", fromlist=["morph"])
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])

def make_bar(name="Bar", bend_deg=150.0, cuts=10):
    bpy.ops.mesh.primitive_cylinder_add(vertices=12, depth=4.0, radius=0.3)
    obj = bpy.context.active_object
    obj.name = name
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=cuts)
    bpy.ops.object.mode_set(mode="OBJECT")
    X = bridge.vertex_positions(obj.data)
    obj.shape_key_add(name="Basis")
    bent = obj.shape_key_add(name="Bend", from_mix=False)
    total = math.radians(bend_deg)
    R = 4.0 / total
    s = X[:, 2] + 2.0
    th = s / R
    B = np.c_[R - (R - X[:, 0]) * np.cos(th), X[:, 1], (R - X[:, 0]) * np.sin(th) - 2.0]
    bridge.set_shape_key_positions(bent, B)
    return obj, X, B

def evaluated(obj):
    return bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())

def bind(obj, source="Basis", target="Bend"):
    s = obj.logexp_morph
    s.source_key, s.target_key = source, target
    return run_op(bpy.ops.logexp.morph_bind)

def run_op(op, **kw):
    try:
        return sorted(op(**kw)), ""
    except RuntimeError as err:
        return ["CANCELLED"], str(err)

def key_factor(obj, frames=(1, 24), values=(0.0, 1.0)):
    for f, v in zip(frames, values):
        obj.logexp_morph.factor = v
        obj.keyframe_insert("logexp_morph.factor", frame=f)
"""


def bbox(points):
    points = np.asarray(points)
    return float(np.linalg.norm(np.ptp(points, axis=0)))


def test_live_frames_match_core_and_resume_after_reload(blender, tmp_path):
    path = str(tmp_path / "live.blend")
    code = SETUP + """
obj, X, B = make_bar()
ret, msg = bind(obj)
key_factor(obj)
scene = bpy.context.scene
scene.frame_set(12)
factor = obj.logexp_morph.factor
live = evaluated(obj)
core = core_morph.bind(X, B, bridge.triangles(obj.data)).evaluate(factor)
linear = (1 - factor) * X + factor * B
bpy.ops.wm.save_as_mainfile(filepath=params["path"])
result = {"ret": ret, "msg": msg, "factor": factor, "live": live, "core": core,
          "linear": linear, "lock": scene.render.use_lock_interface}
"""
    first = blender.run(code, path=path)
    assert first["ret"] == ["FINISHED"], first["msg"]
    assert 0.0 < first["factor"] < 1.0  # an interpolated factor, not a key's value
    scale = bbox(first["core"])
    np.testing.assert_allclose(first["live"], first["core"], atol=F32_TOL * scale)
    # The morph is not the linear blend (else this test could not tell them apart).
    assert np.abs(np.array(first["core"]) - first["linear"]).max() > 0.05 * scale
    assert first["lock"] is True

    reload = """
bpy.ops.wm.open_mainfile(filepath=params["path"])
obj = bpy.data.objects["Bar"]
bpy.context.scene.frame_set(1)
bpy.context.scene.frame_set(12)
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])
result = {"live": bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get()),
          "factor": obj.logexp_morph.factor}
"""
    second = blender.run(reload, path=path)
    assert second["factor"] == first["factor"]
    np.testing.assert_allclose(second["live"], first["core"], atol=F32_TOL * scale)


def test_inbetween_bake_plays_through_drivers_without_the_extension(blender):
    code = SETUP + """
obj, X, B = make_bar()
bind(obj)
obj.logexp_morph.inbetweens = 3
ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
plan = core_morph.bind(X, B, bridge.triangles(obj.data))
slider = "LogExp Bend"
keys = obj.data.shape_keys
simple = [fc.driver.is_simple_expression for fc in keys.animation_data.drivers]
addon_utils.disable(ADDON_MODULE)
checks = []
for t in (0.0, 0.25, 0.5, 0.75, 1.0):
    obj[slider] = t
    obj.update_tag()  # as the UI does when the slider is dragged
    bpy.context.view_layer.update()
    checks.append({"t": t, "blender": evaluated(obj), "core": plan.evaluate(t)})
result = {"ret": ret, "msg": msg, "simple": simple, "checks": checks,
          "names": [k.name for k in keys.key_blocks],
          "enabled": addon_utils.check(ADDON_MODULE)[1]}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["enabled"] is False  # played by Blender alone
    assert out["simple"] and all(out["simple"])  # no Python needed on a render farm
    assert "LogExp Morph" not in out["names"]  # the live result key is gone
    for check in out["checks"]:
        scale = bbox(check["core"])
        np.testing.assert_allclose(check["blender"], check["core"], atol=F32_TOL * scale,
                                   err_msg=f"t = {check['t']}")


def test_point_cache_bake_plays_every_frame_without_the_extension(blender, tmp_path):
    path = str(tmp_path / "cache.blend")
    code = SETUP + """
obj, X, B = make_bar()
bind(obj)
key_factor(obj, frames=(1, 10), values=(0.0, 1.0))
bpy.ops.wm.save_as_mainfile(filepath=params["path"])
s = obj.logexp_morph
s.frame_start, s.frame_end, s.cache_path = 1, 10, "//bar.pc2"
factors = {}
for f in range(1, 11):
    bpy.context.scene.frame_set(f)
    factors[f] = obj.logexp_morph.factor
ret, msg = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
plan = core_morph.bind(X, B, bridge.triangles(obj.data))
addon_utils.disable(ADDON_MODULE)
frames = []
for f in range(1, 11):
    bpy.context.scene.frame_set(f)
    frames.append({"frame": f, "blender": evaluated(obj), "core": plan.evaluate(factors[f])})
result = {"ret": ret, "msg": msg, "frames": frames,
          "modifiers": [m.type for m in obj.modifiers],
          "file": os.path.isfile(os.path.join(os.path.dirname(params["path"]), "bar.pc2"))}
"""
    out = blender.run(code, path=path)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["file"] and out["modifiers"] == ["MESH_CACHE"]
    for frame in out["frames"]:
        scale = bbox(frame["core"])
        np.testing.assert_allclose(frame["blender"], frame["core"], atol=F32_TOL * scale,
                                   err_msg=f"frame {frame['frame']}")


def test_nway_weights_are_keyframable_and_match_the_core(blender):
    code = SETUP + """
obj, X, B = make_bar()
twist = obj.shape_key_add(name="Twist", from_mix=False)
a = (X[:, 2] + 2.0) / 4.0 * math.radians(200)
T = np.c_[np.cos(a) * X[:, 0] - np.sin(a) * X[:, 1], np.sin(a) * X[:, 0] + np.cos(a) * X[:, 1],
          X[:, 2]]
bridge.set_shape_key_positions(twist, T)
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
plan = core_morph.bind_blend(X, [B, T], bridge.triangles(obj.data))
live = evaluated(obj)
bpy.context.scene.frame_set(21)
full = evaluated(obj)
result = {"ret": ret, "msg": msg, "w": w, "live": live, "core": plan.evaluate(np.array(w)),
          "full": full, "core_full": plan.evaluate(np.array([1.0, 1.0]))}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert 0.0 < out["w"][0] < 1.0
    scale = bbox(out["core"])
    np.testing.assert_allclose(out["live"], out["core"], atol=F32_TOL * scale)
    np.testing.assert_allclose(out["full"], out["core_full"], atol=F32_TOL * scale)


def test_rendering_an_animation_with_a_live_morph(blender, tmp_path):
    code = SETUP + """
obj, X, B = make_bar()
bind(obj)
key_factor(obj, frames=(1, 3), values=(0.0, 1.0))
scene = bpy.context.scene
cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
scene.collection.objects.link(cam); scene.camera = cam
cam.location = (0, -12, 0); cam.rotation_euler = (math.radians(90), 0, 0)
scene.render.engine = "BLENDER_WORKBENCH"
scene.render.resolution_x = scene.render.resolution_y = 32
scene.frame_start, scene.frame_end = 1, 3
scene.render.filepath = os.path.join(params["out"], "frame_")
bpy.ops.render.render(animation=True)
scene.frame_set(3)
result = {"files": sorted(os.listdir(params["out"])),
          "end": evaluated(obj), "target": B}
"""
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run(code, out=str(out_dir))
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    np.testing.assert_allclose(out["end"], out["target"], atol=F32_TOL * bbox(out["target"]))


def test_show_distortion_paints_stretched_faces(blender):
    code = SETUP + """
obj, X, B = make_bar()
stretch = obj.shape_key_add(name="Stretch", from_mix=False)
S = X.copy(); S[:, 2] = np.where(S[:, 2] > 0, S[:, 2] * 1.8, S[:, 2])
bridge.set_shape_key_positions(stretch, S)
bind(obj, target="Stretch")
obj.logexp_morph.factor = 1.0
ret, msg = run_op(bpy.ops.logexp.morph_show_distortion)
mesh = obj.data
attr = mesh.color_attributes["LogExp Distortion"]
buf = np.empty(len(mesh.loops) * 4, dtype=np.float32)
attr.data.foreach_get("color", buf)
corner_vert = np.empty(len(mesh.loops), dtype=np.int32)
mesh.loops.foreach_get("vertex_index", corner_vert)
result = {"ret": ret, "msg": msg, "domain": attr.domain, "red": buf.reshape(-1, 4)[:, 0],
          "z": X[corner_vert, 2], "active": mesh.color_attributes.active_color.name}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["domain"] == "CORNER" and out["active"] == "LogExp Distortion"
    red, z = np.array(out["red"]), np.array(out["z"])
    # Corners in the stretched upper half are redder than those of the untouched lower half.
    assert red[z > 0.5].mean() > 0.5 > red[z < -0.5].mean()


def test_cli_morph_bakes_both_ways(blender, tmp_path):
    src = str(tmp_path / "src.blend")
    code = SETUP + """
cli = __import__(ADDON_MODULE + ".operators.cli", fromlist=["cli"])
obj, X, B = make_bar()
bpy.ops.wm.save_as_mainfile(filepath=params["src"])
plan = core_morph.bind(X, B, bridge.triangles(obj.data))
rc_cache = cli.main(["morph", "--input", params["src"], "--object", "Bar", "--source", "Basis",
                     "--target", "Bend", "--frames", "1:5", "--bake", "pointcache",
                     "--output", params["out_cache"]])
bpy.context.scene.frame_set(3)
obj = bpy.data.objects["Bar"]
f3 = obj.logexp_morph.factor
cache_mid = evaluated(obj)
rc_inb = cli.main(["morph", "--input", params["src"], "--object", "Bar", "--source", "Basis",
                   "--target", "Bend", "--bake", "inbetweens", "--inbetweens", "1",
                   "--output", params["out_inb"]])
obj = bpy.data.objects["Bar"]
obj["LogExp Bend"] = 0.5
obj.update_tag()
bpy.context.view_layer.update()
inb_mid = evaluated(obj)
rc_nway = cli.main(["morph", "--input", params["src"], "--object", "Bar", "--blend", "Bend=0.5",
                    "--frames", "1:2", "--bake", "pointcache", "--output", params["out_nway"]])
rc_bad = cli.main(["morph", "--input", params["src"], "--object", "Bar", "--source", "Basis",
                   "--target", "Nope", "--output", params["out_bad"]])
result = {"rc": [rc_cache, rc_inb, rc_nway, rc_bad], "f3": f3,
          "cache_mid": cache_mid, "core_f3": plan.evaluate(f3),
          "inb_mid": inb_mid, "core_half": plan.evaluate(0.5),
          "outputs": [os.path.isfile(params[k]) for k in ("out_cache", "out_inb", "out_nway")]}
"""
    out = blender.run(code, src=src, out_cache=str(tmp_path / "cache.blend"),
                      out_inb=str(tmp_path / "inb.blend"), out_nway=str(tmp_path / "nway.blend"),
                      out_bad=str(tmp_path / "bad.blend"))
    assert out["rc"] == [0, 0, 0, 1]
    assert all(out["outputs"])
    scale = bbox(out["core_half"])
    np.testing.assert_allclose(out["cache_mid"], out["core_f3"], atol=F32_TOL * scale)
    np.testing.assert_allclose(out["inb_mid"], out["core_half"], atol=F32_TOL * scale)


def test_refusals_report_and_change_nothing(blender, tmp_path):
    library = str(tmp_path / "lib.blend")
    code = SETUP + """
import bmesh
out = {}
obj, X, B = make_bar()
before = [k.name for k in obj.data.shape_keys.key_blocks]
for name, (src, tgt) in {"missing": ("Basis", "Nope"), "same": ("Bend", "Bend"),
                         "unset": ("Basis", "")}.items():
    ret, msg = bind(obj, src, tgt)
    out[name] = {"ret": ret, "msg": msg, "keys": [k.name for k in obj.data.shape_keys.key_blocks],
                 "bound": obj.logexp_morph.bound}
out["before"] = before

plain = make_cube_object("Plain")
ret, msg = run_op(bpy.ops.logexp.morph_bind)
out["no_keys"] = {"ret": ret, "msg": msg}

empty = bpy.data.objects.new("Empty", None); bpy.context.scene.collection.objects.link(empty)
select_only(empty)
out["non_mesh_poll"] = bpy.ops.logexp.morph_bind.poll()

select_only(obj)
bpy.ops.object.mode_set(mode="EDIT")
out["edit_poll"] = bpy.ops.logexp.morph_bind.poll()
bpy.ops.object.mode_set(mode="OBJECT")

# Zero-area faces: collapse one face in the target; the bind warns with a count.
flat, Xf, Bf = make_bar("Flat")
poly = flat.data.polygons[5]
Bf[list(poly.vertices)] = Bf[poly.vertices[0]]
bridge.set_shape_key_positions(flat.data.shape_keys.key_blocks["Bend"], Bf)
ret, msg = bind(flat)
live = __import__(ADDON_MODULE + ".operators.morph_live", fromlist=["morph_live"])
first_notes = live.notes(flat)
flat.logexp_morph.factor = 0.5
bpy.ops.logexp.morph_bind()  # rebinding replaces the old binding
out["zero_area"] = {"ret": ret, "notes": first_notes, "again": live.notes(flat),
                    "keys": [k.name for k in flat.data.shape_keys.key_blocks],
                    "finite": bool(np.isfinite(evaluated(flat)).all())}

# Topology changed after Bind: detected, the mesh is left alone, Bake refuses.
select_only(obj)
ret, msg = bind(obj)
bm = bmesh.new(); bm.from_mesh(obj.data)
bmesh.ops.subdivide_edges(bm, edges=bm.edges[:2], cuts=1)
bm.to_mesh(obj.data); bm.free(); obj.data.update()
bpy.context.scene.frame_set(5)
ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
live = __import__(ADDON_MODULE + ".operators.morph_live", fromlist=["morph_live"])
out["topology"] = {"ret": ret, "msg": msg, "status": live.status(obj)}

# Linked data cannot be bound.
bpy.ops.wm.save_as_mainfile(filepath=params["library"])
bpy.ops.wm.read_homefile(use_empty=True)
with bpy.data.libraries.load(params["library"], link=True) as (src, dst):
    dst.objects = ["Flat"]
linked = dst.objects[0]
bpy.context.scene.collection.objects.link(linked)
select_only(linked)
ret, msg = run_op(bpy.ops.logexp.morph_bind)
out["linked"] = {"ret": ret, "msg": msg}
result = out
"""
    out = blender.run(code, library=library)
    for name, phrase in (("missing", 'no shape key "Nope"'), ("same", "same shape key"),
                         ("unset", "Choose a target")):
        case = out[name]
        assert case["ret"] == ["CANCELLED"], name
        assert phrase in case["msg"], (name, case["msg"])
        assert case["keys"] == out["before"] and not case["bound"], name
    assert out["no_keys"]["ret"] == ["CANCELLED"]
    assert "needs at least two shape keys" in out["no_keys"]["msg"]
    assert out["non_mesh_poll"] is False and out["edit_poll"] is False
    assert out["zero_area"]["ret"] == ["FINISHED"]
    assert out["zero_area"]["finite"]
    # The cylinder's subdivided caps already hold collinear (zero-area) triangles; the
    # collapsed polygon adds to them. Rebinding keeps a single result key.
    notes = out["zero_area"]["notes"]
    assert len(notes) == 1 and "zero-area face(s) were left out" in notes[0]
    assert out["zero_area"]["again"] == notes
    assert out["zero_area"]["keys"].count("LogExp Morph") == 1
    assert out["topology"]["ret"] == ["CANCELLED"]
    assert "changed since Bind" in out["topology"]["msg"]
    assert "press Bind again" in out["topology"]["status"]
    assert out["linked"]["ret"] == ["CANCELLED"]
    assert "linked from a library" in out["linked"]["msg"]


def test_path_constraint_follows_a_curve_object(blender):
    """A vertex group constrained to a poly curve that runs from its source to its target
    position follows the curve (by arc length) at every factor."""
    code = SETUP + """
obj, X, B = make_bar()
tip = int(np.argmax(X[:, 2]))
vg = obj.vertex_groups.new(name="Tip"); vg.add([tip], 1.0, "REPLACE")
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
c = obj.logexp_morph.constraints.add(); c.vertex_group = "Tip"; c.curve = path; c.hard = True
select_only(obj)
ret, msg = bind(obj)
got = {}
for t in (0.25, 0.5, 0.75):
    obj.logexp_morph.factor = t
    got[t] = evaluated(obj)[tip]
result = {"ret": ret, "msg": msg, "got": got, "polyline": [start, mid, end]}
"""
    out = blender.run(code)
    assert out["ret"] == ["FINISHED"], out["msg"]
    P = np.array(out["polyline"])
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)]) / seg.sum()
    for t, pos in out["got"].items():
        expected = [np.interp(float(t), s, P[:, d]) for d in range(3)]
        np.testing.assert_allclose(pos, expected, atol=1e-5)
