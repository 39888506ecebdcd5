"""World space, limits and messages (test_reliability_space.py).

World space: a mesh with an unapplied transform (its own, or a parent's) against a copy whose
vertices are those world positions and whose transform is the identity (what Apply Scale, or
Apply All Transforms of the whole chain, gives). Both are bound to the same cage or control and
deformed by the same motion; the scenario returns both results in world space.
"""

import math

import bpy
import numpy as np
from mathutils import Euler, Matrix

from scenarios import addon, scene
from scenarios.scene import evaluated, run_op, select_only

# (location, rotation, scale) of the object, or of its parent (the object then has a rotation
# of its own, so the world 3x3 is a general linear map, not a scaled rotation).
OBJECT_TRANSFORM = ((0.3, -0.2, 0.1), (0.3, 0.0, 0.5), (1.6, 0.6, 1.1))
PARENT_TRANSFORM = ((-0.2, 0.1, 0.3), (0.0, 0.4, 0.2), (0.7, 1.5, 1.0))
CHILD_ROTATION = (0.4, 0.3, -0.2)


def _set(obj, transform):
    obj.location, obj.rotation_euler, obj.scale = transform


def _place(obj, how):
    """Give ``obj`` an unapplied transform: "object" (its own) or "parent" (a scaled empty's)."""
    if how == "object":
        _set(obj, OBJECT_TRANSFORM)
    else:
        parent = scene.add_empty(obj.name + " Parent")
        _set(parent, PARENT_TRANSFORM)
        obj.parent = parent
        obj.rotation_euler = CHILD_ROTATION
    bpy.context.view_layer.update()


def _world(obj, X):
    W = np.array(obj.matrix_world, dtype=np.float64)
    return np.asarray(X) @ W[:3, :3].T + W[:3, 3]


def _applied_copy(obj, name):
    """A mesh object holding ``obj``'s world positions, the same faces and vertex groups,
    identity transform."""
    mesh = obj.data
    X = _world(obj, addon.bridge.vertex_positions(mesh))
    faces = [tuple(p.vertices) for p in mesh.polygons]
    copy = scene.link_mesh_object(name, X, faces)
    for group in obj.vertex_groups:
        members = [v.index for v in mesh.vertices
                   if any(g.group == group.index for g in v.groups)]
        scene.add_group(copy, group.name, members)
    return copy


def world_space_cage(method, how):
    """A ball with an unapplied transform and its applied copy in one cage; the cage is moved
    rigidly, then one of its vertices is pulled."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=16, ring_count=8)
    ball = bpy.context.active_object
    ball.name = "Ball"
    _place(ball, how)
    copy = _applied_copy(ball, "Applied")
    cage = scene.subdivided_primitive(bpy.ops.mesh.primitive_cube_add, "Cage", 1, size=3.0)
    rets = []
    for obj in (ball, copy):
        obj.logexp_cage.cage = cage
        obj.logexp_cage.method = method
        select_only(obj)
        rets.append(run_op(bpy.ops.logexp.cage_bind))
    rest = _world(copy, evaluated(copy))
    out = {"rets": rets, "rest": rest, "steps": []}
    cage.rotation_euler = (0.5, -0.3, 0.8)
    cage.location = (0.4, -0.3, 0.2)
    scene.refresh()
    out["steps"].append({"scaled": _world(ball, evaluated(ball)),
                         "applied": _world(copy, evaluated(copy))})
    corner = int(np.argmax(addon.bridge.vertex_positions(cage.data) @ np.array([1.0, 1, 1])))
    cage.data.vertices[corner].co.x += 0.6
    cage.data.update()
    scene.refresh()
    out["steps"].append({"scaled": _world(ball, evaluated(ball)),
                         "applied": _world(copy, evaluated(copy))})
    out["status"] = [addon.cage_live.runtime.status(o) for o in (ball, copy)]
    return out


def world_space_edit(mode, how):
    """The edit bar with an unapplied transform and its applied copy, both handled by one
    control at the bar's top that turns and moves."""
    from scenarios import edit as edit_scenarios

    bar, _, _ = edit_scenarios.make_bar()
    _place(bar, how)
    copy = _applied_copy(bar, "Applied")
    top = _world(bar, np.array([[0.0, 0.0, edit_scenarios.LENGTH / 2]]))[0]
    ctrl = edit_scenarios.control(location=tuple(top))
    rets = [edit_scenarios.setup_edit(obj, [("Top", ctrl)], mode=mode) for obj in (bar, copy)]
    rest = _world(copy, evaluated(copy))
    ctrl.rotation_euler = (math.radians(70), math.radians(20), 0.0)
    ctrl.location = tuple(top + np.array([0.8, -0.4, -1.0]))
    scene.refresh()
    # A viewport update is live quality in ARAP mode; Apply and Bake use the final solve.
    out = {"rets": rets, "rest": rest, "steps": []}
    for obj in (bar, copy):
        select_only(obj)
    finals = [addon.edit_live.runtime.evaluate(obj) for obj in (bar, copy)]
    out["steps"].append({"scaled": _world(bar, finals[0]), "applied": _world(copy, finals[1])})
    out["iterations"] = []
    out["steps"].append({"scaled": _world(bar, evaluated(bar)),
                         "applied": _world(copy, evaluated(copy))})
    out["status"] = [addon.edit_live.runtime.status(o) for o in (bar, copy)]
    return out


def scale_changed_after_bind(tool):
    """Bound at unit scale, then scaled non-uniformly: the next update is refused in words
    (the plan was made for the old world shape), the result key keeps its last good frame,
    and setting the scale back resumes."""
    if tool == "edit":
        from scenarios import edit as edit_scenarios

        obj, _, _, ctrl, ret, msg = edit_scenarios.bar_with_control(mode="HARMONIC")
        mover, runtime = ctrl, addon.edit_live.runtime
    else:
        bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=16, ring_count=8)
        obj = bpy.context.active_object
        mover = scene.subdivided_primitive(bpy.ops.mesh.primitive_cube_add, "Cage", 1,
                                           size=3.0)
        obj.logexp_cage.cage = mover
        obj.logexp_cage.method = tool
        select_only(obj)
        ret, msg = run_op(bpy.ops.logexp.cage_bind)
        runtime = addon.cage_live.runtime
    mover.rotation_euler = (0.5, -0.3, 0.8)
    scene.refresh()
    before = evaluated(obj)
    obj.scale = OBJECT_TRANSFORM[2]
    scene.refresh()
    mover.rotation_euler = (0.9, -0.3, 0.8)
    scene.refresh()
    refused = runtime.status(obj)
    kept = evaluated(obj)
    obj.scale = (1.0, 1.0, 1.0)
    scene.refresh()
    mover.rotation_euler = (0.5, -0.3, 0.8)
    scene.refresh()
    return {"ret": ret, "msg": msg, "before": before, "kept": kept, "refused": refused,
            "resumed": evaluated(obj), "status": runtime.status(obj)}


# ------------------------------------------------------------------ limits (row 4)

def _stretched_twisted_bar():
    """The morph bar whose target "Bend" is stretched 5x along it, 3x and 0.3x across and
    twisted by 300 degrees: extrapolating it grows fast."""
    from scenarios import morph as morph_scenarios

    obj, X, _ = morph_scenarios.make_bar()
    a = (X[:, 2] + 2.0) / 4.0 * math.radians(300.0)
    x, y = 3.0 * X[:, 0], 0.3 * X[:, 1]
    B = np.c_[np.cos(a) * x - np.sin(a) * y, np.sin(a) * x + np.cos(a) * y, 5.0 * X[:, 2]]
    addon.bridge.set_shape_key_positions(obj.data.shape_keys.key_blocks["Bend"], B)
    return obj, X, B


def factor_and_weights_at_the_limits():
    """Factor and blend weights typed as +-1000 (and keyed there): what Blender keeps, and
    the positions that result."""
    obj, X, B = _stretched_twisted_bar()
    s = obj.logexp_morph
    s.source_key, s.target_key = "Basis", "Bend"
    out = {"bind": run_op(bpy.ops.logexp.morph_bind), "two_key": []}
    for value in (1000.0, -1000.0):
        s.factor = value
        scene.refresh(obj)
        out["two_key"].append({"kept": s.factor, "positions": evaluated(obj),
                               "status": addon.morph_live.runtime.status(obj)})
    select_only(obj)
    run_op(bpy.ops.logexp.morph_unbind)
    s.mode = "BLEND"
    s.blend_keys.add().key = "Bend"
    out["blend_bind"] = run_op(bpy.ops.logexp.morph_bind)
    out["blend"] = []
    for value in (1000.0, -1000.0):
        s.blend_keys[0].weight = value
        scene.refresh(obj)
        out["blend"].append({"kept": s.blend_keys[0].weight, "positions": evaluated(obj),
                             "status": addon.morph_live.runtime.status(obj)})
    return out


def cage_strengths_at_the_limits():
    """Cage strengths typed as 1000 on a log-exp cage stretched non-uniformly."""
    from scenarios import cage as cage_scenarios

    ball, cage = cage_scenarios.make_scene("LOGEXP")
    bind = run_op(bpy.ops.logexp.cage_bind)
    cage.scale = (3.0, 1.0, 0.3)
    cage.rotation_euler = (0.0, 0.0, 1.0)
    s = ball.logexp_cage
    s.rotation_strength = s.scale_strength = s.stretch_strength = 1000.0
    scene.refresh(ball)
    return {"bind": bind, "kept": [s.rotation_strength, s.scale_strength, s.stretch_strength],
            "positions": evaluated(ball), "status": addon.cage_live.runtime.status(ball)}


def settings_ranges_and_units():
    """Every numeric setting of every tool: its hard and soft range, subtype and unit."""
    pkg = addon.package()
    types = {cls.__name__: cls for cls in addon.addon_module("ui.settings").classes}
    out = {}
    for type_name, cls in types.items():
        for prop in cls.bl_rna.properties:
            if prop.type not in {"INT", "FLOAT"} or prop.identifier == "rna_type":
                continue
            out[f"{type_name}.{prop.identifier}"] = {
                "hidden": bool(prop.is_hidden), "min": prop.hard_min, "max": prop.hard_max,
                "soft_min": prop.soft_min, "soft_max": prop.soft_max, "subtype": prop.subtype,
                "unit": prop.unit, "animatable": bool(prop.is_animatable),
                "type": prop.type, "size": prop.array_length}
    return {"props": out, "package": pkg.__name__}


# --------------------------------------------------------------- messages (row 16)

def edit_control_scaled_to_zero():
    """A control scaled to zero before Bind, and one scaled to zero after Bind."""
    from scenarios import edit as edit_scenarios

    obj, _, _ = edit_scenarios.make_bar()
    ctrl = edit_scenarios.control()
    ctrl.scale = (1.0, 0.0, 1.0)
    before = edit_scenarios.setup_edit(obj, [("Top", ctrl)], mode="HARMONIC")
    ctrl.scale = (1.0, 1.0, 1.0)
    select_only(obj)
    bound = run_op(bpy.ops.logexp.edit_bind)
    ctrl.scale = (0.0, 0.0, 0.0)
    scene.refresh()
    return {"before": before, "bound": bound, "after": addon.edit_live.runtime.status(obj)}


def unwelded_cage():
    """A closed cube cage whose one side was split off (Edge Split / a separate face with
    duplicated vertices): it looks closed."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.5, segments=12, ring_count=6)
    ball = bpy.context.active_object
    h = 1.0
    verts = [(x, y, z) for z in (-h, h) for y in (-h, h) for x in (-h, h)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2)]
    verts += [verts[1], verts[3], verts[7], verts[5]]  # the +x side, unwelded
    faces.append((8, 9, 10, 11))
    cage = scene.link_mesh_object("Cage", verts, faces)
    ball.logexp_cage.cage = cage
    select_only(ball)
    return {"ret": run_op(bpy.ops.logexp.cage_bind)}


def self_intersecting_cage():
    """A subdivided cube cage whose top centre was pulled down through its bottom: the mesh,
    at the centre, is now inside the spike, outside the cage."""
    bpy.ops.mesh.primitive_ico_sphere_add(radius=0.1, subdivisions=2)
    ball = bpy.context.active_object
    ball.name = "Ball"
    cage = scene.subdivided_primitive(bpy.ops.mesh.primitive_cube_add, "Cage", 1, size=2.0)
    V = addon.bridge.vertex_positions(cage.data)
    top = int(np.argmax(V[:, 2] - np.abs(V[:, 0]) - np.abs(V[:, 1])))
    cage.data.vertices[top].co = (0.1, 0.07, -3.0)
    cage.data.update()
    ball.logexp_cage.cage = cage
    select_only(ball)
    return {"ret": run_op(bpy.ops.logexp.cage_bind), "points": len(ball.data.vertices)}


def infinite_basis_vertex(tool):
    """Vertex 5 of the basis moved to infinity (typed as inf: Blender keeps the largest float),
    then Bind; and for the morph, vertex 5 of the target key written as inf by a script."""
    out = {}
    if tool == "edit":
        from scenarios import edit as edit_scenarios

        obj, _, _ = edit_scenarios.make_bar()
        obj.data.vertices[5].co.x = float("inf")
        out["stored"] = obj.data.vertices[5].co.x
        ctrl = edit_scenarios.control()
        out["ret"] = edit_scenarios.setup_edit(obj, [("Top", ctrl)])
    elif tool == "cage":
        from scenarios import cage as cage_scenarios

        ball, cage = cage_scenarios.make_scene("MVC")
        ball.data.vertices[5].co.x = float("inf")
        out["stored"] = ball.data.vertices[5].co.x
        out["ret"] = run_op(bpy.ops.logexp.cage_bind)
    else:
        from scenarios import morph as morph_scenarios

        obj, _, _ = morph_scenarios.make_bar()
        keys = obj.data.shape_keys.key_blocks
        keys["Basis"].data[5].co.x = float("inf")
        out["stored"] = keys["Basis"].data[5].co.x
        out["ret"] = morph_scenarios.bind(obj)
        keys["Basis"].data[5].co.x = 0.0
        B = addon.bridge.shape_key_positions(keys["Bend"])
        B[5, 0] = np.inf
        buf = B.astype(np.float32).reshape(-1)
        keys["Bend"].points.foreach_set("co", buf)  # a script: no clamping
        out["target_stored"] = keys["Bend"].data[5].co.x
        select_only(obj)
        out["target_ret"] = morph_scenarios.bind(obj)
    return out
