"""Scene builders and helpers shared by the scenarios (inside Blender only)."""

import math
import os
import sys
import tempfile

import bmesh
import bpy
import numpy as np
from bpy_extras import anim_utils

from scenarios import addon


def reset():
    """An empty scene, as the runner leaves it before a scenario starts."""
    bpy.ops.wm.read_homefile(use_empty=True)


def save(path):
    bpy.ops.wm.save_as_mainfile(filepath=path)


def select_only(obj):
    """Deselect everything, then select `obj` and make it the active object."""
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def link_mesh_object(name, verts, faces):
    """A mesh object from vertex and face lists, linked to the scene, selected and active."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(f) for f in faces])
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return select_only(obj)


def make_grid_object(name, nx, ny, size=2.0):
    """A flat quad grid of nx by ny vertices in the XY plane, centred, size wide in x.

    Vertex (i, j) has index j * nx + i; spacing is size / (nx - 1) in both directions.
    """
    if nx < 2 or ny < 2:
        raise ValueError("a grid needs at least 2 x 2 vertices")
    step = size / (nx - 1)
    x0, y0 = -0.5 * step * (nx - 1), -0.5 * step * (ny - 1)
    verts = [(x0 + i * step, y0 + j * step, 0.0) for j in range(ny) for i in range(nx)]
    faces = [(j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i)
             for j in range(ny - 1) for i in range(nx - 1)]
    return link_mesh_object(name, verts, faces)


def make_cube_object(name, size=2.0):
    """An axis-aligned cube (8 vertices, 6 outward quads) centred at the origin."""
    h = 0.5 * size
    verts = [(x, y, z) for z in (-h, h) for y in (-h, h) for x in (-h, h)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return link_mesh_object(name, verts, faces)


def add_empty(name, location=(0.0, 0.0, 0.0)):
    """An empty (a control object) linked to the scene."""
    obj = bpy.data.objects.new(name, None)
    bpy.context.scene.collection.objects.link(obj)
    obj.location = location
    return obj


def subdivided_primitive(add, name, cuts, **kw):
    """A mesh primitive (`add` is a bpy.ops.mesh operator) with its edges cut `cuts` times."""
    add(**kw)
    obj = bpy.context.active_object
    obj.name = name
    bpy.ops.object.mode_set(mode="EDIT")
    bpy.ops.mesh.subdivide(number_cuts=cuts)
    bpy.ops.object.mode_set(mode="OBJECT")
    return obj


def add_group(obj, name, indices, weight=1.0):
    """A vertex group holding `indices` at `weight`."""
    vg = obj.vertex_groups.new(name=name)
    vg.add([int(i) for i in indices], weight, "REPLACE")
    return vg


def vertex_positions(obj):
    """The object's mesh vertex positions as an (n, 3) float64 array."""
    mesh = obj.data
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def evaluated(obj):
    """The object's evaluated (deformed) vertex positions, through the add-on's bridge."""
    return addon.bridge.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())


def positions_at(obj, frames):
    """{frame: evaluated positions} after setting each frame in turn."""
    out = {}
    for f in frames:
        bpy.context.scene.frame_set(f)
        out[f] = evaluated(obj)
    return out


def refresh(obj=None):
    """Tag `obj` (if given) and update the view layer, as the UI does after an edit."""
    if obj is not None:
        obj.update_tag()
    bpy.context.view_layer.update()


def shape_key_names(obj):
    keys = obj.data.shape_keys
    return [k.name for k in keys.key_blocks] if keys else []


def run_op(op, **kw):
    """(sorted return set, error message): a refusal raises RuntimeError in background mode."""
    try:
        return sorted(op(**kw)), ""
    except RuntimeError as err:
        return ["CANCELLED"], str(err)


def run_op_reporting(op, **kw):
    """(sorted return set, error message, what the operator reported): in background mode
    Blender prints reports on the process's stdout, so that file descriptor is captured."""
    import sys
    import tempfile

    sys.stdout.flush()
    saved = os.dup(1)
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 1)
        try:
            ret, msg = run_op(op, **kw)
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        tmp.seek(0)
        printed = tmp.read().decode(errors="replace")
    return ret, msg, printed


def change_topology(mesh, edges=2):
    """Cut the first `edges` edges of `mesh` once: its vertex count changes."""
    bm = bmesh.new()
    bm.from_mesh(mesh)
    bm.edges.ensure_lookup_table()
    bmesh.ops.subdivide_edges(bm, edges=bm.edges[:edges], cuts=1)
    bm.to_mesh(mesh)
    bm.free()
    mesh.update()


def fcurves(idblock):
    """The F-curves of the action slot that animates `idblock` (empty when unanimated)."""
    ad = idblock.animation_data
    if ad is None or ad.action is None:
        return []
    return list(anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot).fcurves)


def make_linear(idblock):
    """Linear interpolation on every key of `idblock`'s animation."""
    for fc in fcurves(idblock):
        for kp in fc.keyframe_points:
            kp.interpolation = "LINEAR"


def key_rotation_z(obj, frames_degrees):
    """Key the object's Euler rotation about z: ((frame, degrees), ...)."""
    for f, deg in frames_degrees:
        obj.rotation_euler = (0, 0, math.radians(deg))
        obj.keyframe_insert("rotation_euler", frame=f)


def workbench_camera(location, rotation_deg, size):
    """A camera at ``location`` turned ``rotation_deg`` (Euler XYZ, degrees), rendering with
    Workbench at ``size`` x ``size`` pixels."""
    scene = bpy.context.scene
    cam = bpy.data.objects.new("Cam", bpy.data.cameras.new("Cam"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    cam.location = location
    cam.rotation_euler = [math.radians(a) for a in rotation_deg]
    scene.render.engine = "BLENDER_WORKBENCH"
    scene.render.resolution_x = scene.render.resolution_y = size
    return cam


def render_animation(out_dir, camera_location, camera_rotation_deg, frames=3):
    """Render frames 1..frames with Workbench at 32 x 32 into out_dir; the file names."""
    scene = bpy.context.scene
    workbench_camera(camera_location, camera_rotation_deg, 32)
    scene.frame_start, scene.frame_end = 1, frames
    scene.render.filepath = os.path.join(out_dir, "frame_")
    bpy.ops.render.render(animation=True)
    return sorted(os.listdir(out_dir))


def link_from_library(path, name):
    """Save the scene as the library `path`, start empty and link object `name` from it."""
    save(path)
    reset()
    with bpy.data.libraries.load(path, link=True) as (_, dst):
        dst.objects = [name]
    linked = dst.objects[0]
    bpy.context.scene.collection.objects.link(linked)
    return select_only(linked)


def mesh_cache_frames(obj):
    """(frames, start) read back from the .pc2 file that `obj`'s Mesh Cache modifier plays."""
    mod = next(m for m in obj.modifiers if m.type == "MESH_CACHE")
    frames, start, _ = addon.pointcache.read_pc2(bpy.path.abspath(mod.filepath))
    return frames, start


def printed(fn):
    """``(fn(), what was written to the process's stdout and stderr meanwhile)``."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    with tempfile.TemporaryFile() as tmp:
        saved = [os.dup(1), os.dup(2)]
        os.dup2(tmp.fileno(), 1)
        os.dup2(tmp.fileno(), 2)
        try:
            result = fn()
            for stream in (sys.stdout, sys.stderr):
                stream.flush()
        finally:
            for fd, copy in zip((1, 2), saved):
                os.dup2(copy, fd)
                os.close(copy)
        tmp.seek(0)
        return result, tmp.read().decode("utf-8", errors="replace")


def run_op_printed(op, **kw):
    """``run_op`` plus what Blender printed meanwhile (``(ret, msg), text``): in background
    mode an operator's INFO and WARNING reports go to the console, not to an exception."""
    return printed(lambda: run_op(op, **kw))
