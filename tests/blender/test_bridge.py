"""operators/bridge.py: Blender mesh data to float64 arrays and back, on generated meshes.

Blender stores positions as float32: values written and read back agree to float32 rounding,
so round trips are checked at F32_TOL = 1e-6 on unit-size meshes.
"""

import numpy as np

F32_TOL = 1e-6

PRELUDE = """
bridge = __import__(ADDON_MODULE + ".operators.bridge", fromlist=["bridge"])
"""


def test_positions_and_shape_keys_round_trip(blender):
    code = PRELUDE + """
obj = make_grid_object("Grid", 5, 4)
mesh = obj.data
rest = bridge.vertex_positions(mesh)
moved = rest + np.array([0.25, -0.5, 1.0])
bridge.set_vertex_positions(mesh, moved)
obj.shape_key_add(name="Basis")
key = obj.shape_key_add(name="Lifted", from_mix=False)
lifted = moved.copy(); lifted[:, 2] += np.linspace(0, 1, len(lifted))
bridge.set_shape_key_positions(key, lifted)
key.value = 1.0
depsgraph = bpy.context.evaluated_depsgraph_get()
evaluated = bridge.evaluated_positions(obj, depsgraph)
try:
    bridge.set_vertex_positions(mesh, moved[:-1])
    wrong = ""
except ValueError as err:
    wrong = str(err)
result = {"dtype": str(rest.dtype), "shape": rest.shape, "rest": rest,
          "read_back": bridge.vertex_positions(mesh), "moved": moved,
          "key": bridge.shape_key_positions(key), "lifted": lifted,
          "evaluated": evaluated,
          "wrong": wrong}
"""
    out = blender.run(code)
    assert out["dtype"] == "float64" and out["shape"] == [20, 3]
    np.testing.assert_allclose(out["read_back"], out["moved"], atol=F32_TOL)
    np.testing.assert_allclose(out["key"], out["lifted"], atol=F32_TOL)
    # The evaluated mesh shows the shape key at value 1.
    np.testing.assert_allclose(out["evaluated"], out["lifted"], atol=F32_TOL)
    assert "expected shape (20, 3)" in out["wrong"]


def test_triangles_of_ngons_are_cached_by_topology(blender):
    code = PRELUDE + """
import bmesh
mesh = bpy.data.meshes.new("Mixed")
verts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),            # quad
         (2, 0, 0), (3, 0.5, 0), (2.8, 1.5, 0), (2, 1.8, 0), (1.5, 0.8, 0),  # pentagon
         (4, 0, 0), (5, 0, 0), (4.5, 1, 0)]                       # triangle
faces = [(0, 1, 2, 3), (4, 5, 6, 7, 8), (9, 10, 11)]
mesh.from_pydata(verts, [], faces); mesh.update()
obj = bpy.data.objects.new("Mixed", mesh); bpy.context.scene.collection.objects.link(obj)
tris = bridge.triangles(mesh)
again = bridge.triangles(mesh)
sig = bridge.topology_signature(mesh)
bm = bmesh.new(); bm.from_mesh(mesh)
bmesh.ops.subdivide_edges(bm, edges=bm.edges[:1], cuts=1)
bm.to_mesh(mesh); bm.free(); mesh.update()
result = {"tris": tris, "dtype": str(tris.dtype), "same_object": again is tris,
          "changed": bridge.topology_signature(mesh) != sig,
          "after": bridge.triangles(mesh).shape[0]}
"""
    out = blender.run(code)
    tris = np.array(out["tris"])
    assert out["dtype"] == "int64"
    assert tris.shape == (2 + 3 + 1, 3)  # a quad, a pentagon and a triangle
    faces = [set(range(0, 4)), set(range(4, 9)), set(range(9, 12))]
    per_face = [sum(1 for t in tris if set(t) <= f) for f in faces]
    assert per_face == [2, 3, 1]
    assert out["same_object"]  # served from the cache
    assert out["changed"]  # an edit changes the signature ...
    assert out["after"] > tris.shape[0]  # ... and the triangles are read again
