"""Plans that notice change, keys Relative To others, linked duplicates, ownership of result
keys and the mute state Unbind restores (test_reliability_plans.py)."""

import bpy
import numpy as np

from scenarios import addon, edit, morph, scene
from scenarios.scene import evaluated, run_op


def _result(obj, tool="morph"):
    name = getattr(obj, f"logexp_{tool}").result_key
    return addon.bridge.key_positions(obj, name) if name else None


def _status(obj, tool="morph"):
    return getattr(addon, f"{tool}_live").runtime.status(obj)


def _edges(obj):
    E = np.empty(len(obj.data.edges) * 2, dtype=np.int64)
    obj.data.edges.foreach_get("vertices", E)
    return E.reshape(-1, 2)


def _stretch(obj, X, rest):
    """Largest edge length of X over the same edge's length in rest."""
    E = _edges(obj)
    a = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    b = np.linalg.norm(rest[E[:, 0]] - rest[E[:, 1]], axis=1)
    return float((a / b).max())


def _morph_bar():
    obj, X, B = morph.make_bar()
    ret, msg = morph.bind(obj)
    morph.key_factor(obj)  # factor 0 at frame 1, 1 at frame 24
    bpy.context.scene.frame_set(12)
    scene.refresh()  # as the interface does after an operator
    return obj, X, B, ret, msg


def _reload_and_show(path, name, frame, tool="morph"):
    """Save, reopen, and show ``frame``: (evaluated positions, the panel's status)."""
    scene.save(path)
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects[name]
    bpy.context.scene.frame_set(frame - 1)
    bpy.context.scene.frame_set(frame)
    return evaluated(obj), _status(obj, tool)


def morph_after_sorting(path):
    """Bind, then sort the vertices in reverse (same counts) and play on."""
    obj, X, B, ret, msg = _morph_bar()
    shown = evaluated(obj)
    scene.select_only(obj)
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.select_all(action="SELECT")
    bpy.ops.mesh.sort_elements(type="REVERSE", elements={"VERT"})
    bpy.ops.object.mode_set(mode="OBJECT")
    scene.refresh(obj)
    rest = addon.bridge.key_positions(obj, "Basis")
    kept = _result(obj)
    bpy.context.scene.frame_set(18)
    X18, status = evaluated(obj), _status(obj)
    written = float(np.abs(_result(obj) - kept).max())
    stretch_before, stretch = _stretch(obj, shown[::-1], rest), _stretch(obj, X18, rest)
    after, status_after = _reload_and_show(path, obj.name, 18)
    return {"ret": ret, "msg": msg, "stretch_before": stretch_before, "stretch": stretch,
            "status": status, "written": written, "shown": X18, "after": after,
            "status_after": status_after}


def morph_after_editing(path, what):
    """Bind, then edit what the plan was built from (``what``: "target", "basis" with the
    basis as source, "rename" the target) and play on."""
    obj, X, B, ret, msg = _morph_bar()
    keys = obj.data.shape_keys.key_blocks
    if what == "target":
        moved = addon.bridge.key_positions(obj, "Bend")
        moved[-10:] += (0.0, 0.3, 0.0)  # a sculpt stroke on the target
        addon.bridge.set_shape_key_positions(keys["Bend"], moved)
    elif what == "basis":
        moved = addon.bridge.key_positions(obj, "Basis")
        moved[0] += (0.0, 0.0, -0.5)  # a basis vertex moved (the source is the basis)
        addon.bridge.set_shape_key_positions(keys["Basis"], moved)
    elif what == "rename":
        keys["Bend"].name = "Bent"
    scene.refresh(obj)
    kept = _result(obj)
    bpy.context.scene.frame_set(18)
    shown, status = evaluated(obj), _status(obj)
    written = float(np.abs(_result(obj) - kept).max())
    after, status_after = _reload_and_show(path, obj.name, 18)
    return {"ret": ret, "msg": msg, "status": status, "written": written, "shown": shown,
            "after": after, "status_after": status_after, "rest": X}


def edit_after_editing(path, what):
    """An edit bound with its "Top" group as handle; then ``what``: "weights" (vertices added
    to the handle group), "rename" (the group renamed), "basis" (a vertex moved), and the
    control moved."""
    obj, X, groups = edit.make_bar()
    ctrl = edit.control()
    ret, msg = edit.setup_edit(obj, [("Top", ctrl)], mode="HARMONIC")
    scene.refresh()
    if what == "weights":
        middle = np.flatnonzero(np.abs(X[:, 2]) < 0.3)
        obj.vertex_groups["Top"].add([int(i) for i in middle], 1.0, "REPLACE")
    elif what == "rename":
        obj.vertex_groups["Top"].name = "Head"
    elif what == "basis":  # as Edit Mode writes it: into the basis key
        basis = obj.data.shape_keys.reference_key
        moved = addon.bridge.shape_key_positions(basis)
        moved[0, 0] += 0.2
        addon.bridge.set_shape_key_positions(basis, moved)
    scene.refresh(obj)
    kept = _result(obj, "edit")
    ctrl.location.x += 1.0
    scene.refresh(ctrl)
    bpy.context.scene.frame_set(2)
    shown, status = evaluated(obj), _status(obj, "edit")
    written = float(np.abs(_result(obj, "edit") - kept).max())
    after, status_after = _reload_and_show(path, obj.name, 2, tool="edit")
    return {"ret": ret, "msg": msg, "status": status, "written": written, "shown": shown,
            "after": after, "status_after": status_after}


def unchanged_data_keeps_playing(path):
    """Nothing edited: the morph plays, and an unrelated edit (another key sculpted, a vertex
    group added) stops nothing."""
    obj, X, B, ret, msg = _morph_bar()
    other = obj.shape_key_add(name="Other", from_mix=False)
    addon.bridge.set_shape_key_positions(other, X * 1.1)
    other.value = 0.0  # a new key takes the value of the one before it
    scene.add_group(obj, "Unrelated", range(5))
    scene.refresh(obj)
    bpy.context.scene.frame_set(18)
    shown, status = evaluated(obj), _status(obj)
    core = morph.core_plan(obj, X, B).evaluate(obj.logexp_morph.factor)
    after, status_after = _reload_and_show(path, obj.name, 18)
    return {"ret": ret, "msg": msg, "status": status, "shown": shown, "after": after,
            "status_after": status_after, "core": core}


def relative_to_another_key():
    """The target "Bend" is Relative To "Half" (Blender shows Basis + Bend - Half): the morph
    at factor 1 is what Blender shows for Bend at value 1."""
    obj, X, B = morph.make_bar()
    keys = obj.data.shape_keys.key_blocks
    half = obj.shape_key_add(name="Half", from_mix=False)
    addon.bridge.set_shape_key_positions(half, X + (1.0, 0.0, 0.0))
    keys["Bend"].relative_key = half
    keys["Bend"].value = 1.0
    half.value = 0.0  # an update of the key values, as any change in the interface makes
    scene.refresh(obj)
    blender_shows = evaluated(obj)
    keys["Bend"].value = 0.0
    ret, msg = morph.bind(obj)
    obj.logexp_morph.factor = 1.0
    scene.refresh(obj)
    return {"ret": ret, "msg": msg, "blender": blender_shows, "morph": evaluated(obj),
            "raw": B}


def linked_duplicate():
    """A bound morph duplicated with Alt+D: the two objects share one mesh."""
    obj, X, B = morph.make_bar()
    morph.bind(obj)
    obj.logexp_morph.factor = 0.25
    scene.refresh(obj)
    own = evaluated(obj)
    kept = _result(obj)
    scene.select_only(obj)
    bpy.ops.object.duplicate_move_linked()
    dup = bpy.context.active_object
    dup.logexp_morph.factor = 0.9
    scene.refresh(dup)
    bpy.context.scene.frame_set(2)
    written = float(np.abs(_result(obj) - kept).max())
    status = _status(obj)
    # Bind on a shared mesh is refused, and leaves it as it was.
    keys_before = scene.shape_key_names(obj)
    scene.select_only(dup)
    refused = run_op(bpy.ops.logexp.morph_bind)
    keys_after = scene.shape_key_names(obj)
    # With the user's consent, Make Single User gives the duplicate its own mesh.
    single = run_op(bpy.ops.logexp.make_single_user)
    bind_single = morph.bind(dup)
    dup.logexp_morph.factor = 0.9
    scene.refresh(dup)
    return {"written": written, "status": status, "own": own, "shown": evaluated(obj),
            "refused": refused, "keys_before": keys_before, "keys_after": keys_after,
            "single": single, "bind_single": bind_single, "users": obj.data.users,
            "dup_shown": evaluated(dup),
            "dup_core": morph.core_plan(dup, X, B).evaluate(0.9)}


def own_key_named_like_the_result():
    """The user has a key of their own named "LogExp Morph"; Bind and Unbind leave it be."""
    obj, X, B = morph.make_bar()
    mine = obj.shape_key_add(name="LogExp Morph", from_mix=False)
    addon.bridge.set_shape_key_positions(mine, X + (0.0, 0.0, 0.5))
    mine.value, mine.slider_min, mine.mute = 0.3, -1.0, True
    paint = obj.data.color_attributes.new("LogExp Distortion", "BYTE_COLOR", "POINT")
    paint.data.foreach_set("color", np.full(4 * len(paint.data), 0.5, dtype=np.float32))
    ret, msg = morph.bind(obj)
    result_key = obj.logexp_morph.result_key
    obj.logexp_morph.factor = 0.5
    scene.refresh(obj)
    during = addon.bridge.key_positions(obj, "LogExp Morph")
    # Show Distortion paints an attribute of its own, twice the same one.
    painted = [run_op(bpy.ops.logexp.morph_show_distortion) for _ in range(2)]
    attributes = sorted(a.name for a in obj.data.color_attributes)
    user_paint = obj.data.color_attributes.get("LogExp Distortion")
    colors = np.empty(4 * len(user_paint.data), dtype=np.float32)
    user_paint.data.foreach_get("color", colors)
    unbound = run_op(bpy.ops.logexp.morph_unbind)
    keys = obj.data.shape_keys.key_blocks
    mine = keys.get("LogExp Morph")
    return {"ret": ret, "msg": msg, "result_key": result_key, "unbound": unbound,
            "names": scene.shape_key_names(obj), "during": during, "expected": X + (0, 0, 0.5),
            "after": addon.bridge.key_positions(obj, "LogExp Morph") if mine else None,
            "state": [mine.value, mine.slider_min, mine.mute] if mine else None,
            "painted": painted, "attributes": attributes,
            "user_paint": [user_paint.domain, user_paint.data_type, float(colors.min()),
                           float(colors.max())]}


def mute_state_after_unbind(path, reload=False):
    """Keys with a tab and quotes in their names, one already muted by the user, a value set
    by the user; the target renamed after Bind; then Unbind (after a reload if asked)."""
    obj, X, B = morph.make_bar()
    keys = obj.data.shape_keys.key_blocks
    keys["Bend"].name = 'Be\tnd "x"'
    target = keys['Be\tnd "x"']
    target.value = 0.4
    src = obj.shape_key_add(name="So\turce", from_mix=False)
    addon.bridge.set_shape_key_positions(src, X * 1.01)
    src.mute, src.value = True, 0.7  # muted by the user before Bind
    before = {k.name: [k.mute, round(k.value, 6)] for k in keys}
    ret, msg = morph.bind(obj, source="So\turce", target='Be\tnd "x"')
    during = {k.name: k.mute for k in keys}
    target.name = "Renamed"
    if reload:
        scene.save(path)
        bpy.ops.wm.open_mainfile(filepath=path)
        obj = bpy.data.objects["Bar"]
        scene.select_only(obj)
    unbound = run_op(bpy.ops.logexp.morph_unbind)
    after = {k.name: [k.mute, round(k.value, 6)] for k in obj.data.shape_keys.key_blocks}
    return {"ret": ret, "msg": msg, "before": before, "during": during, "unbound": unbound,
            "after": after}
