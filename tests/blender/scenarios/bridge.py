"""operators/bridge.py on generated meshes (test_bridge.py)."""

import numpy as np

from scenarios import addon, scene


def positions_and_shape_keys_round_trip():
    bridge = addon.bridge
    obj = scene.make_grid_object("Grid", 5, 4)
    mesh = obj.data
    rest = bridge.vertex_positions(mesh)
    moved = rest + np.array([0.25, -0.5, 1.0])
    bridge.set_vertex_positions(mesh, moved)
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="Lifted", from_mix=False)
    lifted = moved.copy()
    lifted[:, 2] += np.linspace(0, 1, len(lifted))
    bridge.set_shape_key_positions(key, lifted)
    key.value = 1.0
    evaluated = scene.evaluated(obj)
    try:
        bridge.set_vertex_positions(mesh, moved[:-1])
        wrong = ""
    except ValueError as err:
        wrong = str(err)
    return {"dtype": str(rest.dtype), "shape": rest.shape, "rest": rest,
            "read_back": bridge.vertex_positions(mesh), "moved": moved,
            "key": bridge.shape_key_positions(key), "lifted": lifted,
            "evaluated": evaluated, "wrong": wrong}


def triangles_cached_by_topology():
    bridge = addon.bridge
    verts = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0),  # quad
             (2, 0, 0), (3, 0.5, 0), (2.8, 1.5, 0), (2, 1.8, 0), (1.5, 0.8, 0),  # pentagon
             (4, 0, 0), (5, 0, 0), (4.5, 1, 0)]  # triangle
    faces = [(0, 1, 2, 3), (4, 5, 6, 7, 8), (9, 10, 11)]
    mesh = scene.link_mesh_object("Mixed", verts, faces).data
    tris = bridge.triangles(mesh)
    again = bridge.triangles(mesh)
    sig = bridge.topology_signature(mesh)
    scene.change_topology(mesh, edges=1)
    return {"tris": tris, "dtype": str(tris.dtype), "same_object": again is tris,
            "changed": bridge.topology_signature(mesh) != sig,
            "after": bridge.triangles(mesh).shape[0]}
