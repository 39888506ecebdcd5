"""Meshes: positions, triangles, topology, evaluated meshes, curves as polylines, colours.

Positions cross as ``(n, 3)`` float64 and triangles as ``(m, 3)`` int64. Reads and writes use
the fast paths (``attributes["position"]``, ``loop_triangles``) with float32 buffers, which is
what Blender stores.
"""

import hashlib

import bpy
import numpy as np


def vertex_positions(mesh):
    """Rest positions of a mesh, ``(n, 3)`` float64."""
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def set_vertex_positions(mesh, positions):
    """Write ``(n, 3)`` positions into the mesh and tag it for redraw."""
    buf = float32_buffer(positions, len(mesh.vertices))
    mesh.attributes["position"].data.foreach_set("vector", buf)
    mesh.update()


# The float32 buffer the writes hand to ``foreach_set`` (which copies it), kept between
# writes: a live tool's frame converts its positions into it and allocates nothing.
_write_buffer = np.empty(0, dtype=np.float32)


def float32_buffer(positions, n):
    """``(n, 3)`` positions as the flat float32 buffer ``foreach_set`` takes: the shared
    write buffer, valid until the next call (pass it straight to ``foreach_set``)."""
    global _write_buffer
    arr = np.asarray(positions)
    if arr.shape != (n, 3):
        raise ValueError(f"positions: expected shape ({n}, 3), got {arr.shape}")
    if _write_buffer.size != 3 * n:
        _write_buffer = np.empty(3 * n, dtype=np.float32)
    np.copyto(_write_buffer.reshape(n, 3), arr, casting="same_kind")
    return _write_buffer


def vertex_count(obj):
    """Number of vertices of a mesh object."""
    return len(obj.data.vertices)


def polygon_count(obj):
    """Number of polygons (faces before triangulation) of a mesh object."""
    return len(obj.data.polygons)


def counts(obj):
    """(vertices, polygons, corners) of a mesh object: a cheap part of what a plan depends on."""
    mesh = obj.data
    return len(mesh.vertices), len(mesh.polygons), len(mesh.loops)


def evaluated_positions(obj, depsgraph):
    """Positions of the object's evaluated mesh (modifiers and shape keys applied)."""
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        return vertex_positions(mesh)
    finally:
        obj_eval.to_mesh_clear()


def evaluated_mesh_in(obj, into_obj, depsgraph=None):
    """Positions (n, 3) and triangles (m, 3) of ``obj``'s evaluated mesh (shape keys,
    armature, modifiers, Edit Mode changes applied), in ``into_obj``'s local space.
    ``depsgraph`` defaults to the context's evaluated one."""
    depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    try:
        X = vertex_positions(mesh)
        mesh.calc_loop_triangles()
        tris = np.empty(len(mesh.loop_triangles) * 3, dtype=np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
    finally:
        obj_eval.to_mesh_clear()
    into_eval = into_obj.evaluated_get(depsgraph)
    M = np.array(into_eval.matrix_world.inverted() @ obj_eval.matrix_world, dtype=np.float64)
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


def set_face_colors(mesh, name, rgba, ours=""):
    """Paint per-polygon colours ``(polygons, 4)`` into the colour attribute ``ours`` (one an
    earlier call made), or else into a new one named ``name`` (with a number when the user
    has an attribute of that name: theirs is never reused). Returns the attribute's name.

    Colour attributes live on points or face corners (5.x lists no face-domain colours), so
    every corner of a polygon gets the polygon's colour: flat per face in the viewport.
    """
    attr = mesh.color_attributes.get(ours) if ours else None
    if attr is not None and (attr.domain != "CORNER" or attr.data_type != "FLOAT_COLOR"):
        attr = None  # no longer what we made: leave it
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
    return attr.name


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


def topology_signature(mesh):
    """A cheap fingerprint of the mesh topology: counts plus a hash of the corner vertices.

    Used to tell that a bound mesh was edited (vertices added, faces changed) since Bind.
    """
    corners = _corner_vertices(mesh)
    sizes = np.empty(len(mesh.polygons), dtype=np.int32)
    mesh.polygons.foreach_get("loop_total", sizes)
    digest = hashlib.blake2b(corners.tobytes() + sizes.tobytes(), digest_size=8).hexdigest()
    return (len(mesh.vertices), len(mesh.edges), len(mesh.loops), len(mesh.polygons), digest)


def _corner_vertices(mesh):
    """Each corner's vertex, ``(corners,)`` int32: the ``.corner_vert`` attribute (fast), or
    ``mesh.loops`` where a mesh has none."""
    n = len(mesh.loops)
    if mesh.attributes.get(".corner_vert") is not None:
        return _int_attribute(mesh, ".corner_vert", n)
    corners = np.empty(n, dtype=np.int32)
    mesh.loops.foreach_get("vertex_index", corners)
    return corners


def _int_attribute(mesh, name, n):
    """The int attribute ``name`` (e.g. ".corner_vert"), ``(n,)`` int32; zeros without it."""
    out = np.zeros(n, dtype=np.int32)
    attr = mesh.attributes.get(name)
    if attr is not None and n:
        attr.data.foreach_get("value", out)
    return out


def topology_buffer(mesh):
    """The topology as one int32 buffer, for a checksum each frame: the counts, each corner's
    vertex and each corner's edge (which says where each face closes). Read from the corner
    attributes, a thousand times faster than ``mesh.loops`` (a 100k-vertex mesh: under a
    millisecond); vertex or face order, added or removed elements all change it."""
    n = len(mesh.loops)
    counts = np.array([len(mesh.vertices), len(mesh.edges), n, len(mesh.polygons)],
                      dtype=np.int32)
    return np.concatenate([counts, _corner_vertices(mesh),
                           _int_attribute(mesh, ".corner_edge", n)])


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
    """Forget cached triangles (after file load or undo, mesh pointers are new) and the write
    buffer."""
    global _write_buffer
    _triangle_cache.clear()
    _write_buffer = np.empty(0, dtype=np.float32)
