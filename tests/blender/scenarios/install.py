"""The extension as a user installs it: the zip, the enabled add-on, its bundled wheels."""

import importlib.metadata
import math
import sys

import addon_utils
import bpy
import numpy as np

from scenarios import addon, scene


def package_install_files(zip, repo):
    """Install the zip into the user repository `repo`, as Preferences > Install does."""
    ret = bpy.ops.extensions.package_install_files(filepath=zip, repo=repo,
                                                   enable_on_install=True)
    return {"ret": sorted(ret), "check": list(addon_utils.check(addon.NAME))}


def enabled_in_fresh_process():
    try:
        rna = bpy.ops.logexp.inbetween.get_rna_type().identifier
    except KeyError:
        rna = None
    package = addon.package()
    return {
        "check": list(addon_utils.check(addon.NAME)),
        "file": package.__file__,
        "package": package.__package__,
        "ops": sorted(dir(bpy.ops.logexp)),
        "rna": rna,
        "objects": len(bpy.data.objects),
    }


def bundled_wheels_import():
    import cholespy
    import igl
    import scipy
    import scipy.sparse.linalg  # noqa: F401
    import threadpoolctl

    with addon.threads.one_blas_thread():
        limited = [pool["num_threads"] for pool in threadpoolctl.threadpool_info()
                   if pool["user_api"] == "blas"]

    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    f = np.array([[0, 1, 2], [2, 1, 3]])
    lap = igl.cotmatrix(v, f)
    return {
        "scipy": [scipy.__version__, scipy.__file__],
        "igl": igl.__file__,
        "libigl_version": importlib.metadata.version("libigl"),
        "cholespy": cholespy.__file__,
        "threadpoolctl": threadpoolctl.__file__,
        "blas_threads_limited": limited,
        "backend": addon.solve.DirichletSolver(-lap, [0]).backend,
        "row_sums": np.abs(np.asarray(lap.sum(axis=1))).max(),
        "site": [p for p in sys.path if "extensions" in p],
    }


def helpers_build_meshes(nx, ny):
    grid = scene.make_grid_object("Grid", nx, ny)
    cube = scene.make_cube_object("Cube")
    cube.data.calc_loop_triangles()
    co = scene.vertex_positions(grid)
    vs = cube.data.vertices
    return {
        "grid": [len(grid.data.vertices), len(grid.data.polygons)],
        "cube": [len(cube.data.vertices), len(cube.data.polygons)],
        "cube_volume": sum(
            np.dot(vs[t.vertices[0]].co, np.cross(vs[t.vertices[1]].co, vs[t.vertices[2]].co))
            / 6.0 for t in cube.data.loop_triangles),
        "extent": co.max(axis=0) - co.min(axis=0),
        "active": bpy.context.view_layer.objects.active.name,
    }


def inbetween_operator_smoke():
    """One call through bpy.ops on a keyed cube."""
    obj = scene.make_cube_object("Cube")
    obj.rotation_mode = "XYZ"
    for frame, loc, angle in ((1, (0, 0, 0), 0.0), (25, (2, 0, 0), math.pi / 2)):
        bpy.context.scene.frame_set(frame)
        obj.location = loc
        obj.rotation_euler = (0.0, 0.0, angle)
        obj.keyframe_insert("location", frame=frame)
        obj.keyframe_insert("rotation_euler", frame=frame)
    ret = bpy.ops.logexp.inbetween(frame_start=1, frame_end=25, step=4)
    rot_z = [c for c in scene.fcurves(obj)
             if c.data_path == "rotation_euler" and c.array_index == 2][0]
    bpy.context.scene.frame_set(13)
    q = obj.matrix_world.to_quaternion()
    return {
        "ret": sorted(ret),
        "frames": sorted(round(k.co[0]) for k in rot_z.keyframe_points),
        "angle_13": q.angle,
        "axis_13": list(q.axis),
    }
