"""Live ARAP updates in Blender continue from the last one (test_edit_live_quality.py)."""

import math

import numpy as np
from mathutils import Matrix

from scenarios import addon, scene
from scenarios.edit import bar_with_control
from scenarios.scene import evaluated

STEPS = 12


def drag_continues_like_the_core():
    """The bar's control turned 3 deg about x and carried 0.02 sideways per viewport update,
    12 updates: the shown shape after each against the core plan making the same warm
    updates (``warm=True``) and against a cold solve of the last transforms."""
    obj, X, groups, ctrl, ret, msg = bar_with_control()
    faces = addon.bridge.triangles(obj.data)
    plan = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]])
    k = obj.logexp_edit.live_iterations
    plan.evaluate(np.eye(4)[None], iterations=k, warm=True)  # Bind shows the rest shape, live
    C_bind = np.array(Matrix.Translation((0.0, 0.0, 4.0)))
    live, core, transforms = [], [], []
    for step in range(1, STEPS + 1):
        ctrl.rotation_euler = (math.radians(3.0 * step), 0.0, 0.0)
        ctrl.location = (0.02 * step, 0.0, 4.0)
        scene.refresh()  # the depsgraph update a viewport drag sends
        live.append(evaluated(obj))
        T = np.array(ctrl.matrix_world) @ np.linalg.inv(C_bind)
        transforms.append(T)
        core.append(plan.evaluate(T[None], rotation_reference=plan.handle_logs, iterations=k,
                                  warm=True))
    cold = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]]).evaluate(
        transforms[-1][None], iterations=k)
    final = addon.poisson.bind(X, faces, groups["Anchor"], [groups["Top"]]).evaluate(
        transforms[-1][None])
    return {"ret": ret, "msg": msg, "live": live, "core": core, "cold": cold, "final": final,
            "T": transforms, "top": groups["Top"], "anchor": groups["Anchor"], "rest": X,
            "quality": addon.edit_live.runtime.quality(obj)}
