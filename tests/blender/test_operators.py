"""The buttons no other test presses, through bpy.ops as the sidebar calls them: list add and
remove, Unbind for every tool, Apply for edit and cage, Keys Around Current Frame."""

import numpy as np

F32_TOL = 1e-5


def test_list_buttons_unbind_and_apply(blender):
    code = """
import math
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])

def ok(op, **kw):
    try:
        return sorted(op(**kw)) == ["FINISHED"]
    except RuntimeError as err:
        return str(err)

def keys(obj):
    return [k.name for k in obj.data.shape_keys.key_blocks] if obj.data.shape_keys else []

def evaluated(obj):
    return bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())

out = {}
obj = make_grid_object("Sheet", 8, 4)
# List buttons of all three tools.
for prefix, attr, coll in (("morph_constraint", "logexp_morph", "constraints"),
                           ("morph_blend_key", "logexp_morph", "blend_keys"),
                           ("edit_handle", "logexp_edit", "handles")):
    op_add = getattr(bpy.ops.logexp, prefix + "_add")
    op_remove = getattr(bpy.ops.logexp, prefix + "_remove")
    counts = [len(getattr(getattr(obj, attr), coll))]
    ok(op_add); ok(op_add)
    counts.append(len(getattr(getattr(obj, attr), coll)))
    ok(op_remove)
    counts.append(len(getattr(getattr(obj, attr), coll)))
    out[prefix] = {"counts": counts, "remove_poll_empty": None}
    ok(op_remove)
    out[prefix]["remove_poll_empty"] = op_remove.poll()

# Morph Unbind: the result key goes, the muted target is unmuted.
rest = bridge.vertex_positions(obj.data)
obj.shape_key_add(name="Basis")
bend = obj.shape_key_add(name="Bend", from_mix=False)
B = rest.copy(); B[:, 2] = 0.3 * B[:, 0] ** 2
bridge.set_shape_key_positions(bend, B)
s = obj.logexp_morph
s.source_key, s.target_key = "Basis", "Bend"
out["morph_bind"] = ok(bpy.ops.logexp.morph_bind)
out["morph_bound_keys"] = keys(obj)
out["target_muted"] = obj.data.shape_keys.key_blocks["Bend"].mute
out["morph_unbind"] = ok(bpy.ops.logexp.morph_unbind)
out["morph_keys_after"] = keys(obj)
out["target_unmuted"] = not obj.data.shape_keys.key_blocks["Bend"].mute
out["morph_unbind_poll"] = bpy.ops.logexp.morph_unbind.poll()

# Edit: Apply keeps the live result as a shape key; Unbind restores the rest shape.
bpy.ops.wm.read_homefile(use_empty=True)
bar = make_grid_object("Bar", 12, 3)
X = bridge.vertex_positions(bar.data)
for name, mask in (("Anchor", X[:, 0] < X[:, 0].min() + 1e-6), ("Tip", X[:, 0] > X[:, 0].max() - 1e-6)):
    bar.vertex_groups.new(name=name).add([int(i) for i in np.flatnonzero(mask)], 1.0, "REPLACE")
ctrl = bpy.data.objects.new("Ctrl", None); bpy.context.scene.collection.objects.link(ctrl)
ctrl.location = (float(X[:, 0].max()), 0.0, 0.0)
select_only(bar)
e = bar.logexp_edit
e.anchor_group = "Anchor"
ok(bpy.ops.logexp.edit_handle_add)
e.handles[0].vertex_group, e.handles[0].control = "Tip", ctrl
out["edit_bind"] = ok(bpy.ops.logexp.edit_bind)
ctrl.rotation_euler = (0.0, 0.0, math.radians(60))
bpy.context.view_layer.update()
live = evaluated(bar)
out["edit_apply"] = ok(bpy.ops.logexp.edit_apply)
out["edit_keys"] = keys(bar)
applied = bar.data.shape_keys.key_blocks["LogExp Edit Applied"]
out["applied_matches_live"] = float(np.abs(bridge.shape_key_positions(applied) - live).max())
out["edit_bound_after_apply"] = bar.logexp_edit.bound
out["edit_bind_again"] = ok(bpy.ops.logexp.edit_bind)
applied.value = 0.0
out["edit_unbind"] = ok(bpy.ops.logexp.edit_unbind)
out["edit_keys_after_unbind"] = keys(bar)
out["edit_rest_after_unbind"] = float(np.abs(evaluated(bar) - X).max())

# Cage: Apply and Unbind; a Basis the tool added is removed again by Unbind.
bpy.ops.wm.read_homefile(use_empty=True)
ball = make_cube_object("Ball", size=0.5)
cage = make_cube_object("Cage", size=2.0)
select_only(ball)
ball.logexp_cage.cage = cage
out["cage_bind"] = ok(bpy.ops.logexp.cage_bind)
out["cage_bound_keys"] = keys(ball)
out["cage_unbind"] = ok(bpy.ops.logexp.cage_unbind)
out["cage_keys_after_unbind"] = keys(ball)
out["cage_bind_again"] = ok(bpy.ops.logexp.cage_bind)
cage.location.x = 0.5
bpy.context.view_layer.update()
out["cage_apply"] = ok(bpy.ops.logexp.cage_apply)
out["cage_keys_after_apply"] = keys(ball)
out["cage_applied_shift"] = float(np.mean(evaluated(ball)[:, 0]))

# Keys Around Current Frame fills the in-between range.
bpy.ops.wm.read_homefile(use_empty=True)
prop = make_cube_object("Prop")
for f in (1, 10, 30):
    prop.location.x = f; prop.keyframe_insert("location", frame=f)
bpy.context.scene.frame_set(14)
out["range"] = ok(bpy.ops.logexp.inbetween_range_from_keys)
r = bpy.context.scene.logexp.inbetween
out["range_frames"] = [r.frame_start, r.frame_end]
bpy.context.scene.frame_set(40)
out["range_past_end"] = ok(bpy.ops.logexp.inbetween_range_from_keys)
result = out
"""
    out = blender.run(code)
    for prefix in ("morph_constraint", "morph_blend_key", "edit_handle"):
        assert out[prefix]["counts"] == [0, 2, 1], prefix
        assert out[prefix]["remove_poll_empty"] is False, prefix
    assert out["morph_bind"] is True and out["target_muted"] is True
    assert "LogExp Morph" in out["morph_bound_keys"]
    assert out["morph_unbind"] is True
    assert out["morph_keys_after"] == ["Basis", "Bend"] and out["target_unmuted"]
    assert out["morph_unbind_poll"] is False
    assert out["edit_bind"] is True and out["edit_apply"] is True
    assert out["edit_keys"] == ["Basis", "LogExp Edit Applied"]
    assert out["applied_matches_live"] < F32_TOL
    assert out["edit_bound_after_apply"] is False
    assert out["edit_bind_again"] is True and out["edit_unbind"] is True
    assert out["edit_keys_after_unbind"] == ["Basis", "LogExp Edit Applied"]
    assert out["edit_rest_after_unbind"] < F32_TOL
    assert out["cage_bind"] is True and out["cage_bound_keys"] == ["Basis", "LogExp Cage"]
    assert out["cage_unbind"] is True and out["cage_keys_after_unbind"] == []
    assert out["cage_bind_again"] is True and out["cage_apply"] is True
    assert out["cage_keys_after_apply"] == ["Basis", "LogExp Cage Applied"]
    assert abs(out["cage_applied_shift"] - 0.5) < 1e-4
    assert out["range"] is True and out["range_frames"] == [10, 30]
    assert isinstance(out["range_past_end"], str) and "on each side" in out["range_past_end"]
