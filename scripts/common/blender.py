"""Blender-side helpers of the demo and the benchmarks (import only where bpy runs): the
add-on imported from this tree, meshes from numpy arrays, evaluated positions, selection."""

import atexit
import importlib
import os
import shutil
import sys
import tempfile

import bpy
import numpy as np

from .process import REPO_ROOT

PACKAGE = "logexp_deform"


def import_extension():
    """Import the add-on from this tree as ``logexp_deform`` (a temporary folder on sys.path
    holds a link to the repository root) and register it."""
    link_dir = tempfile.mkdtemp(prefix="logexp_import_")
    link = os.path.join(link_dir, PACKAGE)
    try:
        os.symlink(REPO_ROOT, link, target_is_directory=True)
    except OSError:  # no symlinks (Windows without developer mode): copy the sources
        shutil.copytree(REPO_ROOT, link, ignore=shutil.ignore_patterns(
            ".git", ".venv*", "out", "dist", "wheels", "__pycache__", "tests"))

    def remove():  # the link only, never what it points at
        if os.path.islink(link):
            os.unlink(link)
        shutil.rmtree(link_dir, ignore_errors=True)

    atexit.register(remove)
    sys.path.insert(0, link_dir)
    module = importlib.import_module(PACKAGE)
    module.register()
    return module


def mesh(name, V, polys, smooth=False):
    """A mesh of vertices ``V`` and polygons (any sizes), flat or smooth shaded (None: as
    built, without a "sharp_face" attribute)."""
    me = bpy.data.meshes.new(name)
    if isinstance(polys, np.ndarray) and polys.ndim == 2:
        flat = polys.astype(np.int32).ravel()
        sizes = np.full(len(polys), polys.shape[1], dtype=np.int32)
    else:
        flat = np.array([i for p in polys for i in p], dtype=np.int32)
        sizes = np.array([len(p) for p in polys], dtype=np.int32)
    me.vertices.add(len(V))
    me.vertices.foreach_set("co", np.ascontiguousarray(V, np.float32).ravel())
    me.loops.add(len(flat))
    me.loops.foreach_set("vertex_index", flat)
    me.polygons.add(len(sizes))
    me.polygons.foreach_set("loop_start", (np.cumsum(sizes) - sizes).astype(np.int32))
    me.update(calc_edges=True)
    if smooth:
        me.shade_smooth()
    elif smooth is not None:
        me.shade_flat()
    return me


def mesh_object(name, V, polys, coll=None, groups=None, smooth=False):
    """A mesh object linked to ``coll`` (the scene's collection by default), with vertex
    groups {name: vertex indices} at weight 1."""
    obj = bpy.data.objects.new(name, mesh(name, V, polys, smooth))
    (coll or bpy.context.scene.collection).objects.link(obj)
    for group, indices in (groups or {}).items():
        obj.vertex_groups.new(name=group).add([int(i) for i in indices], 1.0, "REPLACE")
    return obj


def add_shape_key(obj, name, positions):
    """A relative shape key of ``positions`` (a Basis first when there is none)."""
    if obj.data.shape_keys is None:
        obj.shape_key_add(name="Basis", from_mix=False)
    block = obj.shape_key_add(name=name, from_mix=False)
    block.points.foreach_set("co", np.ascontiguousarray(positions, np.float32).ravel())
    obj.data.update()
    return block


def read_evaluated(obj, buf):
    """The evaluated mesh's positions into the float32 buffer ``buf`` (3 n)."""
    obj_eval = obj.evaluated_get(bpy.context.evaluated_depsgraph_get())
    me = obj_eval.to_mesh()
    try:
        me.attributes["position"].data.foreach_get("vector", buf)
    finally:
        obj_eval.to_mesh_clear()
    return buf


def evaluated(obj):
    """Positions of the object's evaluated mesh (modifiers, shape keys), (n, 3) float64."""
    buf = np.empty(3 * len(obj.data.vertices), dtype=np.float32)
    return read_evaluated(obj, buf).reshape(-1, 3).astype(np.float64)


def rest(me):
    buf = np.empty(3 * len(me.vertices), dtype=np.float32)
    me.attributes["position"].data.foreach_get("vector", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def loop_triangles(me):
    me.calc_loop_triangles()
    buf = np.empty(3 * len(me.loop_triangles), dtype=np.int32)
    me.loop_triangles.foreach_get("vertices", buf)
    return buf.reshape(-1, 3).astype(np.int64)


def select_only(objects, scene=None):
    """Select ``objects`` (the first one active) and nothing else."""
    layer = scene.view_layers[0] if scene else bpy.context.view_layer
    for obj in layer.objects:
        obj.select_set(False, view_layer=layer)
    for obj in objects:
        obj.select_set(True, view_layer=layer)
    layer.objects.active = objects[0] if objects else None


def op(operator, **kw):
    """Call an operator; raise unless it finished."""
    result = operator(**kw)
    if result != {"FINISHED"}:
        raise RuntimeError(f"{operator.idname_py()}({kw}) returned {result}")


def fcurves(id_data):
    """The F-curves of an ID's action (slotted actions: no Action.fcurves in 5.x)."""
    from bpy_extras import anim_utils

    ad = id_data.animation_data
    if ad is None or ad.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return list(bag.fcurves) if bag is not None else []


def set_interpolation(id_data, kind="LINEAR"):
    for fc in fcurves(id_data):
        for kp in fc.keyframe_points:
            kp.interpolation = kind
