"""What the live handlers cost and when they re-bind (test_reliability_handlers.py): renames
keep the plans, a reload says that it re-binds, unbound objects cost no scan."""


import bpy

from scenarios import addon, cage, edit, morph, scene
from scenarios.scene import evaluated

RUNTIMES = {"morph": "morph_live", "edit": "edit_live", "cage": "cage_live"}


def _runtime(tool):
    return getattr(addon, RUNTIMES[tool]).runtime


def _bound(tool):
    """A bound object of ``tool`` whose result moves over frames 1..10; (object, mover)."""
    if tool == "morph":
        obj, X, B = morph.make_bar()
        morph.bind(obj)
        morph.key_factor(obj, frames=(1, 10), values=(0.0, 1.0))
        return obj, obj
    if tool == "edit":
        obj, X, groups, ctrl, ret, msg = edit.bar_with_control(mode="HARMONIC")
        ctrl.keyframe_insert("location", frame=1)
        ctrl.location.x = 1.0
        ctrl.keyframe_insert("location", frame=10)
        return obj, ctrl
    ball, cage_obj = cage.make_scene("MVC")
    cage.bind()
    cage_obj.keyframe_insert("location", frame=1)
    cage_obj.location.z = 1.0
    cage_obj.keyframe_insert("location", frame=10)
    return ball, cage_obj


def rename_keeps_the_plan(tool):
    """Bind ``tool``, play a frame, rename the bound object (and its control or cage), play
    another frame. The plan object must be the one built at Bind."""
    runtime = _runtime(tool)
    obj, mover = _bound(tool)
    bpy.context.scene.frame_set(3)
    plan = runtime.get_plan(obj)
    builds = getattr(runtime, "builds", None)
    obj.name = obj.name + " renamed"
    if mover is not obj:
        mover.name = mover.name + " renamed"
    bpy.context.scene.frame_set(7)
    live = evaluated(obj)
    return {"same_plan": runtime.get_plan(obj) is plan,
            "builds": [builds, getattr(runtime, "builds", None)],
            "live": live, "own": runtime.evaluate(obj), "status": runtime.status(obj)}


def save_bound_morph(path):
    """A bound, keyed morph played to frame 6 and saved."""
    obj, _ = _bound("morph")
    bpy.context.scene.frame_set(6)
    before = evaluated(obj)
    scene.save(path)
    return {"before": before}


def reload_reports_the_rebind(path):
    """Open the file and play a frame: the re-bind prints a line with its time."""
    bpy.ops.wm.open_mainfile(filepath=path)
    obj = bpy.data.objects["Bar"]
    runtime = _runtime("morph")

    def play():
        bpy.context.scene.frame_set(5)
        bpy.context.scene.frame_set(6)

    _, printed = scene.printed(play)
    return {"printed": printed, "after": evaluated(obj),
            "builds": getattr(runtime, "builds", None)}


def _ours(handlers):
    return [fn.__name__ for fn in handlers
            if getattr(fn, "__module__", "").startswith(addon.NAME)]


def unbound_objects_cost_no_scan(count):
    """``count`` unbound mesh objects (one shared mesh): which of our handlers are installed,
    and how many full scans frames and depsgraph updates cause; then the same after a Bind,
    a duplicate of the bound object, and an Unbind."""
    mesh = bpy.data.meshes.new("Shared")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    collection = bpy.context.scene.collection
    for i in range(count):
        collection.objects.link(bpy.data.objects.new(f"Unbound {i}", mesh))
    some = bpy.data.objects["Unbound 0"]
    bpy.context.view_layer.update()
    live = addon.addon_module("operators.live")
    handlers = bpy.app.handlers

    def scans():
        return getattr(live, "scans", None)

    out = {"scans": [scans()]}
    for f in (2, 3, 4):
        bpy.context.scene.frame_set(f)
    some.location.x += 1.0
    bpy.context.view_layer.update()
    out["scans"].append(scans())
    out["unbound"] = {"frame": _ours(handlers.frame_change_post),
                      "depsgraph": _ours(handlers.depsgraph_update_post)}

    obj, _ = _bound("morph")
    out["bound"] = {"frame": _ours(handlers.frame_change_post)}
    bpy.context.scene.frame_set(5)
    factor = obj.logexp_morph.factor
    out["bound"]["live"] = evaluated(obj)
    out["bound"]["own"] = addon.morph_live.runtime.evaluate(obj)
    scene.select_only(obj)
    bpy.ops.object.duplicate()
    copy = bpy.context.active_object
    bpy.context.view_layer.update()
    copy.logexp_morph.factor = 0.25
    bpy.context.scene.frame_set(8)  # the copy's factor is keyed too (its action is copied)
    out["copy"] = {"name": copy.name, "factor": copy.logexp_morph.factor,
                   "live": evaluated(copy), "own": addon.morph_live.runtime.evaluate(copy)}
    out["scans"].append(scans())
    for o in (obj, copy):
        scene.select_only(o)
        scene.run_op(bpy.ops.logexp.morph_unbind)
    out["unbound_again"] = {"frame": _ours(handlers.frame_change_post)}
    out["factor"] = factor
    return out


def enabling_with_unbound_objects(count):
    """Disable the add-on, make ``count`` unbound mesh objects, enable it again: which of our
    handlers are installed, then after a few frames."""
    import addon_utils

    addon_utils.disable(addon.NAME)
    mesh = bpy.data.meshes.new("Shared")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    for i in range(count):
        bpy.context.scene.collection.objects.link(bpy.data.objects.new(f"Unbound {i}", mesh))
    addon_utils.enable(addon.NAME)
    enabled = _ours(bpy.app.handlers.frame_change_post)
    for f in (2, 3):
        bpy.context.scene.frame_set(f)
    return {"enabled": enabled, "after_frames": _ours(bpy.app.handlers.frame_change_post),
            "depsgraph": _ours(bpy.app.handlers.depsgraph_update_post)}
