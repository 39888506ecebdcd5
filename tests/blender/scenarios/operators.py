"""The buttons no other test presses, through bpy.ops as the sidebar calls them
(test_operators.py): list add and remove, Unbind, Apply, Keys Around Current Frame."""

import math

import bpy
import numpy as np

from scenarios import addon, scene
from scenarios.scene import evaluated, make_cube_object, make_grid_object
from scenarios.scene import shape_key_names


def ok(op, **kw):
    """True when `op` finished, else the message it was refused with (or False)."""
    ret, msg = scene.run_op(op, **kw)
    return True if ret == ["FINISHED"] else (msg or False)


def list_buttons(obj, out):
    for prefix, attr, coll in (("morph_constraint", "logexp_morph", "constraints"),
                               ("morph_blend_key", "logexp_morph", "blend_keys"),
                               ("edit_handle", "logexp_edit", "handles")):
        op_add = getattr(bpy.ops.logexp, prefix + "_add")
        op_remove = getattr(bpy.ops.logexp, prefix + "_remove")

        def count():
            return len(getattr(getattr(obj, attr), coll))

        counts = [count()]
        ok(op_add)
        ok(op_add)
        counts.append(count())
        ok(op_remove)
        counts.append(count())
        ok(op_remove)
        out[prefix] = {"counts": counts, "remove_poll_empty": op_remove.poll()}


def morph_unbind(obj, out):
    """Morph Unbind: the result key goes, the muted target is unmuted."""
    rest = addon.bridge.vertex_positions(obj.data)
    obj.shape_key_add(name="Basis")
    bend = obj.shape_key_add(name="Bend", from_mix=False)
    B = rest.copy()
    B[:, 2] = 0.3 * B[:, 0] ** 2
    addon.bridge.set_shape_key_positions(bend, B)
    s = obj.logexp_morph
    s.source_key, s.target_key = "Basis", "Bend"
    out["morph_bind"] = ok(bpy.ops.logexp.morph_bind)
    out["morph_bound_keys"] = shape_key_names(obj)
    out["target_muted"] = obj.data.shape_keys.key_blocks["Bend"].mute
    out["morph_unbind"] = ok(bpy.ops.logexp.morph_unbind)
    out["morph_keys_after"] = shape_key_names(obj)
    out["target_unmuted"] = not obj.data.shape_keys.key_blocks["Bend"].mute
    out["morph_unbind_poll"] = bpy.ops.logexp.morph_unbind.poll()


def edit_apply_and_unbind(out):
    """Edit: Apply keeps the result at final quality (in ARAP mode, the converged solve the
    viewport shows once the control is still) as a shape key; Unbind restores the rest
    shape."""
    bar = make_grid_object("Bar", 12, 3)
    X = addon.bridge.vertex_positions(bar.data)
    scene.add_group(bar, "Anchor", np.flatnonzero(X[:, 0] < X[:, 0].min() + 1e-6))
    scene.add_group(bar, "Tip", np.flatnonzero(X[:, 0] > X[:, 0].max() - 1e-6))
    ctrl = scene.add_empty("Ctrl", (float(X[:, 0].max()), 0.0, 0.0))
    scene.select_only(bar)
    e = bar.logexp_edit
    e.anchor_group = "Anchor"
    ok(bpy.ops.logexp.edit_handle_add)
    e.handles[0].vertex_group, e.handles[0].control = "Tip", ctrl
    out["edit_bind"] = ok(bpy.ops.logexp.edit_bind)
    ctrl.rotation_euler = (0.0, 0.0, math.radians(60))
    scene.refresh()
    final = addon.edit_live.runtime.evaluate(bar)
    out["edit_apply"] = ok(bpy.ops.logexp.edit_apply)
    out["edit_keys"] = shape_key_names(bar)
    applied = bar.data.shape_keys.key_blocks["LogExp Edit Applied"]
    applied_positions = addon.bridge.shape_key_positions(applied)
    out["applied_matches_final"] = float(np.abs(applied_positions - final).max())
    out["applied_moved"] = float(np.abs(applied_positions - X).max())
    out["edit_bound_after_apply"] = bar.logexp_edit.bound
    out["edit_bind_again"] = ok(bpy.ops.logexp.edit_bind)
    applied.value = 0.0
    out["edit_unbind"] = ok(bpy.ops.logexp.edit_unbind)
    out["edit_keys_after_unbind"] = shape_key_names(bar)
    out["edit_rest_after_unbind"] = float(np.abs(evaluated(bar) - X).max())


def cage_apply_and_unbind(out):
    """Cage: Apply and Unbind; a Basis the tool added is removed again by Unbind."""
    ball = make_cube_object("Ball", size=0.5)
    cage = make_cube_object("Cage", size=2.0)
    scene.select_only(ball)
    ball.logexp_cage.cage = cage
    out["cage_bind"] = ok(bpy.ops.logexp.cage_bind)
    out["cage_bound_keys"] = shape_key_names(ball)
    out["cage_unbind"] = ok(bpy.ops.logexp.cage_unbind)
    out["cage_keys_after_unbind"] = shape_key_names(ball)
    out["cage_bind_again"] = ok(bpy.ops.logexp.cage_bind)
    cage.location.x = 0.5
    scene.refresh()
    out["cage_apply"] = ok(bpy.ops.logexp.cage_apply)
    out["cage_keys_after_apply"] = shape_key_names(ball)
    out["cage_applied_shift"] = float(np.mean(evaluated(ball)[:, 0]))


def keys_around_current_frame(out):
    prop = make_cube_object("Prop")
    for f in (1, 10, 30):
        prop.location.x = f
        prop.keyframe_insert("location", frame=f)
    bpy.context.scene.frame_set(14)
    out["range"] = ok(bpy.ops.logexp.inbetween_range_from_keys)
    r = bpy.context.scene.logexp.inbetween
    out["range_frames"] = [r.frame_start, r.frame_end]
    bpy.context.scene.frame_set(40)
    out["range_past_end"] = ok(bpy.ops.logexp.inbetween_range_from_keys)


def list_buttons_unbind_and_apply():
    out = {}
    obj = make_grid_object("Sheet", 8, 4)
    list_buttons(obj, out)
    morph_unbind(obj, out)
    for part in (edit_apply_and_unbind, cage_apply_and_unbind, keys_around_current_frame):
        scene.reset()
        part(out)
    return out
