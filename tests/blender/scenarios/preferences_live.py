"""The Live Preview Quality preference drives the edit's viewport updates
(test_preferences_live.py; issue 14 row 4)."""

import math
import os
import shutil

import bpy
import numpy as np

from scenarios import addon, edit, scene
from scenarios.scene import evaluated


def _prefs():
    return bpy.context.preferences.addons[addon.NAME].preferences


def quality_changes_live_updates():
    """A bound ARAP edit with Live Iterations 4: the control moved to a new place for each
    quality in turn, as the viewport's depsgraph update does it. Per quality: what the live
    update wrote (float32 key), what the live path computes (float64), the core at the
    iterations the quality stands for, and the panel's quality line."""
    obj, X, groups, ctrl, ret, msg = edit.bar_with_control()
    obj.logexp_edit.live_iterations = 4
    faces = addon.bridge.triangles(obj.data)
    plan = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]])
    runtime = addon.edit_live.runtime
    out = {"ret": ret, "msg": msg, "default": _prefs().live_quality, "rest": X, "runs": {}}
    for i, quality in enumerate(("FAST", "BALANCED", "FINAL")):
        _prefs().live_quality = quality
        # Each quality's control turned 40 deg on, past WARM_TURN, so the live update
        # starts afresh (as the cold core solves below do) instead of continuing the last.
        ctrl.rotation_euler = (math.radians(60 + 40 * i), 0.0, 0.0)
        ctrl.location = (0.8 + 0.1 * i, 0.0, 4.2)
        scene.refresh()  # the depsgraph update the viewport would send
        shown = runtime.quality(obj)
        live_key = evaluated(obj)
        live64 = runtime.evaluate_live(obj, runtime.inputs(obj))
        C_bind = np.eye(4)
        C_bind[:3, 3] = (0, 0, 4.0)
        T = np.array(ctrl.matrix_world) @ np.linalg.inv(C_bind)
        cores = {}
        for name, k in (("FAST", 1), ("BALANCED", 4), ("FINAL", None)):
            cores[name] = plan.evaluate(T[None], iterations=k)
            if name == quality:
                core_iterations = plan.iterations
        out["runs"][quality] = {
            "shown": shown, "live_key": live_key, "live64": live64, "cores": cores,
            "core_iterations": core_iterations,
            "module": addon.edit_live.preview_quality()}
    _prefs().live_quality = "BALANCED"
    return out


def quality_is_saved_with_the_preferences():
    """Save the preferences with Final, change it in memory, read the saved preferences
    back: Final again. The user config folder is put back as it was afterwards (it is shared
    by the other scenarios of the session)."""
    config = bpy.utils.user_resource("CONFIG")
    path = os.path.join(config, "userpref.blend")
    backup = path + ".logexp-test"
    existed = os.path.isfile(path)
    if existed:
        shutil.copyfile(path, backup)
    try:
        _prefs().live_quality = "FINAL"
        bpy.ops.wm.save_userpref()
        saved = os.path.isfile(path)
        _prefs().live_quality = "FAST"
        in_memory = addon.edit_live.preview_quality()
        bpy.ops.wm.read_userpref()
        prefs = _prefs()
        return {"saved": saved, "in_memory": in_memory, "read": prefs.live_quality,
                "module": addon.edit_live.preview_quality()}
    finally:
        if existed:
            shutil.move(backup, path)
        elif os.path.isfile(path):
            os.remove(path)
