"""Cage deformation: bind, live cage edits (object, Edit Mode, animation), bakes (test_cage.py)."""

import math
import time

import addon_utils
import bmesh
import bpy
import numpy as np

from scenarios import addon, scene
from scenarios.scene import evaluated, run_op, select_only


def make_scene(method="MVC"):
    """A UV sphere "Ball" of radius 0.6 inside a once-subdivided 2-unit cube "Cage"."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=0.6, segments=16, ring_count=8)
    ball = bpy.context.active_object
    ball.name = "Ball"
    cage = scene.subdivided_primitive(bpy.ops.mesh.primitive_cube_add, "Cage", 1, size=2.0)
    s = ball.logexp_cage
    s.cage = cage
    s.method = method
    select_only(ball)
    return ball, cage


def cage_now(ball):
    return addon.cage_live.current_cage(ball)


def bind():
    return run_op(bpy.ops.logexp.cage_bind)


def bake(obj, frames, cache_path):
    s = obj.logexp_cage
    (s.frame_start, s.frame_end), s.cache_path = frames, cache_path
    return run_op(bpy.ops.logexp.cage_bake)


def moved_vertex_matches_core(method):
    ball, cage = make_scene(method)
    rest = addon.bridge.vertex_positions(ball.data)
    ret, msg = bind()
    unchanged = evaluated(ball)
    V0, F0 = cage_now(ball)
    binding = addon.core_cage.bind(rest, V0, F0, method=method.lower())
    # Move one cage vertex in Object Mode data (what a script or a shape key does).
    corner = int(np.argmax(V0 @ np.array([1.0, 1.0, 1.0])))
    cage.data.vertices[corner].co.x += 0.4
    cage.data.update()
    scene.refresh()
    moved = evaluated(ball)
    V1, _ = cage_now(ball)
    return {"ret": ret, "msg": msg, "rest": rest, "unchanged": unchanged, "moved": moved,
            "core": binding.evaluate(V1)}


def edit_mode_motion_and_animation(path):
    ball, cage = make_scene("MVC")
    rest = addon.bridge.vertex_positions(ball.data)
    bind()
    # Edit Mode on the cage: move all vertices with x > 0 further out.
    select_only(cage)
    bpy.ops.object.mode_set(mode="EDIT")
    bm = bmesh.from_edit_mesh(cage.data)
    for v in bm.verts:
        if v.co.x > 0.5:
            v.co.x += 0.5
    bmesh.update_edit_mesh(cage.data)
    scene.refresh()
    edit_mode = evaluated(ball)
    bpy.ops.object.mode_set(mode="OBJECT")
    select_only(ball)
    # Moving the cage object carries the mesh.
    cage.location = (0.0, 0.0, 1.0)
    scene.refresh()
    moved = evaluated(ball)
    # Animate the cage with its own shape key, then bake and replay without the extension.
    cage.location = (0.0, 0.0, 0.0)
    cage.shape_key_add(name="Basis")
    squash = cage.shape_key_add(name="Squash", from_mix=False)
    for p in squash.points:
        p.co.z *= 0.5
    for frame, value in ((1, 0.0), (5, 1.0)):
        squash.value = value
        squash.keyframe_insert("value", frame=frame)
    frames_live = scene.positions_at(ball, (1, 3, 5))
    scene.save(path)
    ret, msg = bake(ball, (1, 5), "//ball.pc2")
    addon_utils.disable(addon.NAME)
    return {"rest": rest, "edit_mode": edit_mode, "moved": moved, "ret": ret, "msg": msg,
            "live": frames_live, "baked": scene.positions_at(ball, (1, 3, 5))}


def strength_zero_holds_a_region():
    ball, cage = make_scene("LOGEXP")
    rest = addon.bridge.vertex_positions(ball.data)
    V, _ = cage_now(ball)
    scene.add_group(cage, "Top", np.flatnonzero(V[:, 2] > 0.5))
    ret, msg = bind()
    for v in cage.data.vertices:
        v.co.x *= 1.6  # stretch the cage along x
    cage.data.update()
    scene.refresh()
    full = evaluated(ball)
    s = ball.logexp_cage
    s.stretch_group = "Top"
    s.stretch_strength = 0.0
    return {"ret": ret, "msg": msg, "rest": rest, "full": full, "held": evaluated(ball)}


def open_cage(cage):
    bm = bmesh.new()
    bm.from_mesh(cage.data)
    bm.faces.ensure_lookup_table()
    bmesh.ops.delete(bm, geom=[bm.faces[0]], context="FACES_ONLY")
    bm.to_mesh(cage.data)
    bm.free()
    cage.data.update()


def cli_and_refusals(src, out):
    result = {}
    ball, cage = make_scene("MVC")
    cage.keyframe_insert("location", frame=1)
    cage.location.x = 1.0
    cage.keyframe_insert("location", frame=3)
    scene.save(src)
    args = ["cage", "--input", src, "--object", "Ball", "--frames", "1:3", "--output", out]
    result["rc"] = addon.cli.main(args + ["--cage", "Cage"])
    ball = bpy.data.objects["Ball"]
    result["mods"] = [m.type for m in ball.modifiers]
    bpy.context.scene.frame_set(3)
    result["end_shift"] = float(np.mean(evaluated(ball)[:, 0]))
    result["bad_rc"] = addon.cli.main(args + ["--cage", "Nope"])

    scene.reset()
    ball, cage = make_scene("MVC")
    s = ball.logexp_cage
    s.cage = None
    result["no_cage"] = bind()
    s.cage = cage
    open_cage(cage)
    result["open"] = bind()
    result["untouched"] = ball.data.shape_keys is None and not s.bound

    scene.reset()
    ball, cage = make_scene("MVC")
    cage.location = (10.0, 0.0, 0.0)
    scene.refresh()
    result["outside"] = bind()
    cage.location = (0.0, 0.0, 0.0)
    scene.refresh()
    result["bound"] = bind()
    scene.change_topology(cage.data, edges=1)
    scene.refresh()
    result["cage_topology"] = addon.cage_live.status(ball)
    bpy.data.objects.remove(cage)
    bpy.context.scene.frame_set(2)
    result["deleted"] = addon.cage_live.status(ball)
    return result


def render_animated_cage(out):
    ball, cage = make_scene("MVC")
    ret, msg = bind()
    cage.keyframe_insert("location", frame=1)
    cage.location.z = 1.0
    cage.keyframe_insert("location", frame=3)
    files = scene.render_animation(out, (0, -8, 0.5), (90, 0, 0))
    bpy.context.scene.frame_set(3)
    lifted = float(evaluated(ball)[:, 2].mean())
    other, _ = make_scene("MVC")
    other.logexp_cage.cage = other  # a script can assign it; Bind must refuse
    select_only(other)
    return {"ret": ret, "msg": msg, "files": files, "lifted": lifted, "same": bind()}


def spin_bake_from_any_frame_and_group_weights(path):
    ball, cage = make_scene("LOGEXP")
    cage.rotation_mode = "XYZ"
    scene.key_rotation_z(cage, ((1, 0.0), (25, 360.0)))
    scene.make_linear(cage)
    ball.logexp_cage.rotation_strength = 0.5
    bpy.context.scene.frame_set(1)
    select_only(ball)
    ret, msg = bind()
    rest = addon.bridge.vertex_positions(ball.data)
    tip = int(np.argmax(rest[:, 0]))

    def angles(frames):
        return {f: math.degrees(math.atan2(X[tip, 1], X[tip, 0]))
                for f, X in scene.positions_at(ball, frames).items()}

    played = {f: a for f, a in angles(range(1, 26)).items() if f in (13, 25)}

    # Region weights: put the top cage vertices in a group at weight 0, then raise it to 1.
    bpy.context.scene.frame_set(13)
    s = ball.logexp_cage
    V, _ = cage_now(ball)
    top = np.flatnonzero(V[:, 2] > 0.5)
    vg = scene.add_group(cage, "Top", top, 0.0)
    s.rotation_group = "Top"
    before = evaluated(ball)
    vg.add([int(i) for i in top], 1.0, "REPLACE")
    cage.data.update()
    scene.refresh()
    after = evaluated(ball)
    s.rotation_group = ""

    scene.save(path)
    bpy.context.scene.frame_set(25)  # the user sits on the last frame, then bakes
    baked = bake(ball, (1, 25), "//spin.pc2")
    return {"ret": ret, "msg": msg, "played": played, "baked": angles((13, 25)), "bake": baked,
            "moved_by_weights": float(np.abs(after - before).max())}


def make_cage_then_bind(method):
    """Make Cage around a Suzanne (open eye holes, separate parts), then Bind to it and
    stretch the cage object: the mesh follows."""
    bpy.ops.mesh.primitive_monkey_add()
    monkey = bpy.context.active_object
    monkey.name = "Monkey"
    monkey.location = (0.5, -0.2, 0.3)
    monkey.rotation_euler = (0.3, 0.0, 0.7)
    select_only(monkey)
    scene.refresh()
    s = monkey.logexp_cage
    s.method = method
    before = sorted(o.name for o in bpy.data.objects)
    made, printed = scene.run_op_printed(bpy.ops.logexp.cage_make, faces=150)
    cage = s.cage
    rest = addon.bridge.vertex_positions(monkey.data)
    V, F = cage_now(monkey)
    # Inside every vertex: the core's mean value inside test, independent of Make Cage.
    probe = addon.core_cage.bind(rest, V, F, method="mvc")
    bound, bind_printed = scene.run_op_printed(bpy.ops.logexp.cage_bind)
    unchanged = evaluated(monkey)
    same_matrix = bool(np.allclose(np.array(cage.matrix_world), np.array(monkey.matrix_world),
                                   atol=1e-6))
    cage.scale = (1.5, 1.0, 1.0 / 1.5)  # in the cage's own frame: an affine map of the cage
    scene.refresh()
    V1, _ = cage_now(monkey)
    return {"made": made, "printed": printed, "bound": bound, "bind_printed": bind_printed,
            "new_objects": sorted(set(o.name for o in bpy.data.objects) - set(before)),
            "cage": cage.name if cage else "", "display": cage.display_type,
            "active": bpy.context.view_layer.objects.active.name,
            "same_matrix": same_matrix,
            "n_faces": len(F), "outside": int(probe.outside.sum()),
            "notes": addon.cage_live.runtime.notes(monkey),
            "rest": rest, "unchanged": unchanged, "stretched": evaluated(monkey),
            "expected": probe.evaluate(V1)}


def make_cage_refusals():
    """Make Cage refuses a bound mesh, a mesh without vertices and Edit Mode, creating
    nothing and keeping the chosen cage."""
    result = {}
    ball, cage = make_scene("MVC")
    bind()
    names = sorted(o.name for o in bpy.data.objects)
    result["bound"] = scene.run_op(bpy.ops.logexp.cage_make)
    result["bound_kept"] = ball.logexp_cage.cage == cage and ball.logexp_cage.bound
    empty = bpy.data.objects.new("Empty Mesh", bpy.data.meshes.new("Empty Mesh"))
    bpy.context.scene.collection.objects.link(empty)
    select_only(empty)
    names.append(empty.name)
    result["empty"] = scene.run_op(bpy.ops.logexp.cage_make)
    result["empty_cage"] = empty.logexp_cage.cage is None
    select_only(cage)
    bpy.ops.object.mode_set(mode="EDIT")
    result["edit_mode"] = scene.run_op(bpy.ops.logexp.cage_make)
    bpy.ops.object.mode_set(mode="OBJECT")
    result["unchanged_objects"] = sorted(o.name for o in bpy.data.objects) == sorted(names)
    return result


def bind_reports_outside_points(method):
    """A cage squeezed in x leaves the ball's sides outside: Bind still binds, and says how
    many vertices are outside and what the method does with them."""
    ball, cage = make_scene(method)
    for v in cage.data.vertices:
        v.co.x *= 0.5
    cage.data.update()
    scene.refresh()
    rest = addon.bridge.vertex_positions(ball.data)
    V, F = cage_now(ball)
    core = addon.core_cage.bind(rest, V, F, method=method.lower())
    ret, printed = scene.run_op_printed(bpy.ops.logexp.cage_bind)
    return {"ret": ret, "printed": printed, "n": len(rest),
            "core_outside": int(core.outside.sum()),
            "notes": addon.cage_live.runtime.notes(ball)}


def make_cage_on_a_dense_mesh():
    """Make Cage on a 100,100-vertex UV sphere squashed into an ellipsoid: how long the
    operator takes (reading the mesh, building the cage, adding the object)."""
    bpy.ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=402, ring_count=250)
    obj = bpy.context.active_object
    obj.scale = (1.6, 0.8, 0.5)
    bpy.ops.object.transform_apply(scale=True)
    select_only(obj)
    start = time.perf_counter()
    ret = run_op(bpy.ops.logexp.cage_make)
    elapsed = time.perf_counter() - start
    rest = addon.bridge.vertex_positions(obj.data)
    V, F = cage_now(obj)
    return {"ret": ret, "seconds": elapsed, "n": len(rest), "n_faces": len(F),
            "clearance": float(addon.core_cage_make.clearance(V, F, rest).min())}


def make_cage_without_libigl():
    """Make Cage where the libigl wheel is missing (LOGEXP_WITHOUT=libigl): refused with a
    reason, no object added."""
    bpy.ops.mesh.primitive_monkey_add()
    monkey = bpy.context.active_object
    select_only(monkey)
    before = sorted(o.name for o in bpy.data.objects)
    made, printed = scene.run_op_printed(bpy.ops.logexp.cage_make, faces=150)
    cage = monkey.logexp_cage.cage
    return {"made": made, "printed": printed, "cage": cage.name if cage else None,
            "same_objects": sorted(o.name for o in bpy.data.objects) == before}
