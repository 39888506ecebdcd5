"""operators/bridge.py: Blender mesh data to float64 arrays and back, on generated meshes.

Scenarios: scenarios/bridge.py. Blender stores positions as float32:
values written and read back agree to float32 rounding, so round trips are checked at
F32_TOL = 1e-6 on unit-size meshes.
"""

import numpy as np

F32_TOL = 1e-6


def test_positions_and_shape_keys_round_trip(blender):
    out = blender.run("bridge.positions_and_shape_keys_round_trip")
    assert out["dtype"] == "float64" and out["shape"] == [20, 3]
    np.testing.assert_allclose(out["read_back"], out["moved"], atol=F32_TOL)
    np.testing.assert_allclose(out["key"], out["lifted"], atol=F32_TOL)
    # The evaluated mesh shows the shape key at value 1.
    np.testing.assert_allclose(out["evaluated"], out["lifted"], atol=F32_TOL)
    assert "expected shape (20, 3)" in out["wrong"]


def test_triangles_of_ngons_are_cached_by_topology(blender):
    out = blender.run("bridge.triangles_cached_by_topology")
    tris = np.array(out["tris"])
    assert out["dtype"] == "int64"
    assert tris.shape == (2 + 3 + 1, 3)  # a quad, a pentagon and a triangle
    faces = [set(range(0, 4)), set(range(4, 9)), set(range(9, 12))]
    per_face = [sum(1 for t in tris if set(t) <= f) for f in faces]
    assert per_face == [2, 3, 1]
    assert out["same_object"]  # served from the cache
    assert out["changed"]  # an edit changes the signature ...
    assert out["after"] > tris.shape[0]  # ... and the triangles are read again
