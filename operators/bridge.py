"""The one place that touches Blender data: meshes, shape keys and transform keys.

Everything crosses as numpy arrays: positions ``(n, 3)`` float64, triangles ``(m, 3)``
int64, 4x4 matrices ``(k, 4, 4)`` float64. Reads and writes use the fast paths
(``attributes["position"]``, ``ShapeKey.points``, ``loop_triangles``) with float32 buffers,
which is what Blender stores.
"""

import hashlib

import bpy
import numpy as np
from bpy_extras import anim_utils

TRANSFORM_CHANNELS = ("location", "rotation_euler", "rotation_quaternion",
                      "rotation_axis_angle", "scale")


# ----------------------------------------------------------------------------- meshes

def vertex_positions(mesh):
    """Rest positions of a mesh, ``(n, 3)`` float64."""
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def set_vertex_positions(mesh, positions):
    """Write ``(n, 3)`` positions into the mesh and tag it for redraw."""
    buf = _float32_buffer(positions, len(mesh.vertices))
    mesh.attributes["position"].data.foreach_set("vector", buf)
    mesh.update()


def shape_key_positions(key_block):
    """Positions stored in one shape key, ``(n, 3)`` float64."""
    buf = np.empty(len(key_block.points) * 3, dtype=np.float32)
    key_block.points.foreach_get("co", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def set_shape_key_positions(key_block, positions):
    """Write ``(n, 3)`` positions into one shape key."""
    buf = _float32_buffer(positions, len(key_block.points))
    key_block.points.foreach_set("co", buf)
    key_block.id_data.update_tag()


def evaluated_positions(obj, depsgraph):
    """Positions of the object's evaluated mesh (modifiers and shape keys applied)."""
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        return vertex_positions(mesh)
    finally:
        obj_eval.to_mesh_clear()


def _float32_buffer(positions, n):
    arr = np.asarray(positions, dtype=np.float64)
    if arr.shape != (n, 3):
        raise ValueError(f"positions: expected shape ({n}, 3), got {arr.shape}")
    return np.ascontiguousarray(arr, dtype=np.float32).reshape(-1)


def vertex_group_indices(obj, name):
    """Indices of the vertices in vertex group ``name`` with weight > 0, (k,) int64.

    Blender has no bulk read of vertex-group weights, so this walks the vertices once; it is
    called at Bind, never per frame.
    """
    group = obj.vertex_groups.get(name)
    if group is None:
        raise ValueError(f'"{obj.name}" has no vertex group "{name}"')
    gi = group.index
    idx = [v.index for v in obj.data.vertices for g in v.groups if g.group == gi and g.weight > 0]
    return np.asarray(idx, dtype=np.int64)


def vertex_group_weights(obj, name):
    """Weights of vertex group ``name`` for every vertex, (n,) float64 (0 where unassigned).
    Walks the vertices once (no bulk read exists): for small meshes such as cages, at Bind."""
    group = obj.vertex_groups.get(name)
    if group is None:
        raise ValueError(f'"{obj.name}" has no vertex group "{name}"')
    gi = group.index
    weights = np.zeros(len(obj.data.vertices))
    for v in obj.data.vertices:
        for g in v.groups:
            if g.group == gi:
                weights[v.index] = g.weight
    return weights


def evaluated_mesh_in(obj, into_obj, depsgraph):
    """Positions (n, 3) and triangles (m, 3) of ``obj``'s evaluated mesh (shape keys,
    armature, modifiers, Edit Mode changes applied), in ``into_obj``'s local space."""
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        X = vertex_positions(mesh)
        mesh.calc_loop_triangles()
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
    finally:
        obj_eval.to_mesh_clear()
    M = np.array(into_obj.matrix_world.inverted() @ obj_eval.matrix_world, dtype=np.float64)
    return X @ M[:3, :3].T + M[:3, 3], tris.reshape(-1, 3).astype(np.int64)


def curve_points(curve_obj, into_obj, resolution=64):
    """Polyline of a curve object's first spline, (k, 3), in ``into_obj``'s local space.

    The curve is evaluated by Blender (bevel and modifiers aside) at the given resolution.
    """
    depsgraph = bpy.context.evaluated_depsgraph_get()
    curve_eval = curve_obj.evaluated_get(depsgraph)
    mesh = curve_eval.to_mesh()
    try:
        pts = vertex_positions(mesh)
        edges = np.empty(len(mesh.edges) * 2, dtype=np.int32)
        mesh.edges.foreach_get("vertices", edges)
    finally:
        curve_eval.to_mesh_clear()
    if len(pts) < 2:
        raise ValueError(f'curve "{curve_obj.name}" has fewer than two points')
    order = _polyline_order(len(pts), edges.reshape(-1, 2))
    M = np.array(into_obj.matrix_world.inverted() @ curve_obj.matrix_world, dtype=np.float64)
    pts = pts[order]
    return pts @ M[:3, :3].T + M[:3, 3]


def _polyline_order(n, edges):
    """Vertex order along a chain of edges starting at an end (or 0 for a closed loop)."""
    if len(edges) == 0:
        return np.arange(n)
    neighbours = [[] for _ in range(n)]
    for a, b in edges.tolist():
        neighbours[a].append(b)
        neighbours[b].append(a)
    ends = [i for i in range(n) if len(neighbours[i]) == 1]
    start = ends[0] if ends else 0
    order, prev, cur = [start], -1, start
    while True:
        nxt = [v for v in neighbours[cur] if v != prev]
        if not nxt or nxt[0] == start:
            break
        prev, cur = cur, nxt[0]
        order.append(cur)
    return np.asarray(order)


def ensure_shape_key(obj, name, reference=None):
    """The shape key ``name``, created (from the basis, value 0) when missing."""
    keys = obj.data.shape_keys
    block = keys.key_blocks.get(name) if keys else None
    if block is None:
        block = obj.shape_key_add(name=name, from_mix=False)
    if reference is not None:
        block.relative_key = reference
    return block


def set_face_colors(mesh, name, rgba):
    """Paint per-polygon colours ``(polygons, 4)`` into the colour attribute ``name``.

    Colour attributes live on points or face corners (5.x lists no face-domain colours), so
    every corner of a polygon gets the polygon's colour: flat per face in the viewport.
    """
    attr = mesh.color_attributes.get(name)
    if attr is not None and (attr.domain != "CORNER" or attr.data_type != "FLOAT_COLOR"):
        mesh.color_attributes.remove(attr)
        attr = None
    if attr is None:
        attr = mesh.color_attributes.new(name, "FLOAT_COLOR", "CORNER")
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    starts = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_start", starts)
    per_corner = np.empty((len(mesh.loops), 4), dtype=np.float32)
    per_corner[np.repeat(starts, sizes) + _ranges(sizes)] = np.repeat(
        np.asarray(rgba, dtype=np.float32), sizes, axis=0)
    attr.data.foreach_set("color", per_corner.reshape(-1))
    mesh.color_attributes.active_color = attr
    mesh.update()


def _ranges(sizes):
    """0..size-1 for every size, concatenated (vectorised)."""
    ends = np.cumsum(sizes)
    return np.arange(ends[-1] if len(ends) else 0) - np.repeat(ends - sizes, sizes)


def triangle_polygons(mesh):
    """For each loop triangle (as ``triangles`` returns them) its polygon index, (m,)."""
    triangles(mesh)  # makes sure loop triangles are current
    out = np.empty(len(mesh.loop_triangles), dtype=np.int32)
    mesh.loop_triangles.foreach_get("polygon_index", out)
    return out.astype(np.int64)


def add_mesh_cache(obj, filepath, frame_start):
    """A Mesh Cache modifier first in the stack that plays a PC2 file from ``frame_start``."""
    mod = obj.modifiers.new("LogExp Point Cache", "MESH_CACHE")
    mod.cache_format = "PC2"
    mod.filepath = filepath
    mod.play_mode = "SCENE"
    mod.time_mode = "FRAME"
    mod.frame_start = float(frame_start)
    mod.deform_mode = "OVERWRITE"
    mod.interpolation = "NONE"
    with bpy.context.temp_override(object=obj):
        while obj.modifiers[0] != mod:
            bpy.ops.object.modifier_move_up(modifier=mod.name)
    return mod


def topology_signature(mesh):
    """A cheap fingerprint of the mesh topology: counts plus a hash of the corner vertices.

    Used to tell that a bound mesh was edited (vertices added, faces changed) since Bind.
    """
    corners = np.empty(len(mesh.loops), dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    digest = hashlib.blake2b(corners.tobytes() + sizes.tobytes(), digest_size=8).hexdigest()
    return (len(mesh.vertices), len(mesh.edges), len(mesh.loops), len(mesh.polygons), digest)


def topology_text(mesh):
    """``topology_signature`` as a string, stable across sessions (saved with the file)."""
    return ",".join(str(v) for v in topology_signature(mesh))


_triangle_cache = {}


def triangles(mesh):
    """Triangles of the mesh's faces (n-gons split by Blender), ``(m, 3)`` int64.

    ``loop_triangles`` is slow to read on big meshes and topology rarely changes, so the
    result is cached per mesh under its topology signature.
    """
    signature = topology_signature(mesh)
    key = mesh.name_full
    hit = _triangle_cache.get(key)
    if hit is not None and hit[0] == signature:
        return hit[1]
    mesh.calc_loop_triangles()
    tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
    mesh.loop_triangles.foreach_get("vertices", tris)
    tris = tris.reshape(-1, 3).astype(np.int64)
    _triangle_cache[key] = (signature, tris)
    return tris


def clear_caches():
    """Forget cached triangles (after file load or undo, mesh pointers are new)."""
    _triangle_cache.clear()


# ---------------------------------------------------------------- transforms and keys

def transform_fcurves(target):
    """F-curves of the target's own location/rotation/scale channels, by data path.

    ``target`` is an Object or a PoseBone. Works with slotted actions (4.4+) and 5.x, where
    ``Action.fcurves`` is gone. Returns {channel: [fcurve, ...]}.
    """
    owner = target.id_data
    ad = owner.animation_data
    if ad is None or ad.action is None:
        return {}
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    if bag is None:
        return {}
    prefix = "" if isinstance(target, bpy.types.Object) else target.path_from_id() + "."
    found = {}
    for fc in bag.fcurves:
        if fc.data_path.startswith(prefix):
            channel = fc.data_path[len(prefix):]
            if channel in TRANSFORM_CHANNELS:
                found.setdefault(channel, []).append(fc)
    return found


def keyed_frames(target):
    """Sorted frames at which any transform channel of the target has a keyframe."""
    frames = set()
    for curves in transform_fcurves(target).values():
        for fc in curves:
            frames.update(round(kp.co.x, 3) for kp in fc.keyframe_points)
    return sorted(frames)


def select_pose_bone(pose_bone, state):
    """Select or deselect a pose bone: 5.0+ keeps selection on the PoseBone, 4.5 on its Bone."""
    owner = pose_bone if "select" in pose_bone.bl_rna.properties else pose_bone.bone
    owner.select = state


def sample_basis_matrices(scene, targets, frames):
    """``matrix_basis`` of every target at every frame: ``(len(targets), len(frames), 4, 4)``.

    The frame is restored afterwards. matrix_basis is what the channels hold (local to the
    parent and, for bones, to the rest pose), so constraints and drivers do not leak in.
    """
    current = (scene.frame_current, scene.frame_subframe)
    out = np.empty((len(targets), len(frames), 4, 4))
    try:
        for j, frame in enumerate(frames):
            scene.frame_set(int(frame))
            for i, target in enumerate(targets):
                out[i, j] = np.array(target.matrix_basis, dtype=np.float64)
    finally:
        scene.frame_set(current[0], subframe=current[1])
    return out


def key_transforms(target, frames, location, rotation, scale, channels):
    """Insert keys on ``target`` at ``frames``.

    ``location (k, 3)``, ``rotation (k, 3, 3)``, ``scale (k, 3)``; ``channels`` is the subset
    of {"location", "rotation", "scale"} to key. Rotations are written in the target's own
    rotation mode, each converted compatibly with the previous key (Euler angles keep their
    winding, quaternions their hemisphere), starting from the channel values at the frame
    before the first one, which the caller has set.
    """
    from mathutils import Matrix, Quaternion

    group = target.name if isinstance(target, bpy.types.PoseBone) else ""
    mode = target.rotation_mode
    prev_quat = target.rotation_quaternion.copy()
    prev_euler = target.rotation_euler.copy()
    inserted = 0
    for i, frame in enumerate(frames):
        if "location" in channels:
            target.location = location[i]
            target.keyframe_insert("location", frame=frame, group=group)
            inserted += 1
        if "rotation" in channels:
            quat = Matrix(rotation[i].tolist()).to_quaternion()
            if quat.dot(prev_quat) < 0:
                quat.negate()
            prev_quat = quat
            if mode == "QUATERNION":
                target.rotation_quaternion = quat
                path = "rotation_quaternion"
            elif mode == "AXIS_ANGLE":
                axis, angle = quat.to_axis_angle()
                target.rotation_axis_angle = (angle, axis.x, axis.y, axis.z)
                path = "rotation_axis_angle"
            else:
                euler = Quaternion(quat).to_euler(mode, prev_euler)
                prev_euler = euler
                target.rotation_euler = euler
                path = "rotation_euler"
            target.keyframe_insert(path, frame=frame, group=group)
            inserted += 1
        if "scale" in channels:
            target.scale = scale[i]
            target.keyframe_insert("scale", frame=frame, group=group)
            inserted += 1
    return inserted
