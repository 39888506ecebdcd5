"""The built zip installs like a user's and works in a later, separate Blender process."""

from __future__ import annotations

import os
import sys
import zipfile

import harness

PY = "{}.{}".format(*sys.version_info[:2])


def wheel_tags(filename: str) -> tuple[str, str, str, str]:
    """(distribution, version, python tag, abi tag) of a wheel filename."""
    parts = os.path.basename(filename)[: -len(".whl")].split("-")
    return parts[0], parts[1], parts[-3], parts[-2]


def expected_wheels() -> dict[str, str]:
    """distribution -> version that Blender should install for the running Python."""
    here = sys.version_info[0] * 100 + sys.version_info[1]
    best: dict[str, tuple[int, str]] = {}
    for wheel in harness.manifest()["wheels"]:
        dist, version, py_tag, abi_tag = wheel_tags(wheel)
        tag_version = int(py_tag[2:3]) * 100 + int(py_tag[3:])
        if abi_tag == "abi3" and tag_version <= here:
            rank = 1
        elif abi_tag == py_tag and tag_version == here:
            rank = 2
        else:
            continue
        if rank > best.get(dist, (0, ""))[0]:
            best[dist] = (rank, version)
    return {dist: version for dist, (_, version) in best.items()}


def test_zip_contents(extension_zip):
    with zipfile.ZipFile(extension_zip) as zf:
        names = set(zf.namelist())
    wheels = {w.removeprefix("./") for w in harness.manifest()["wheels"]}
    assert wheels <= names, "wheels missing from the zip: {}".format(sorted(wheels - names))
    assert not [n for n in names if n.endswith(".whl") and "numpy" in n.lower()]
    assert {"blender_manifest.toml", "__init__.py"} <= names
    for folder in ("tests/", "tools/", "scripts/", "requirements/", "dist/", "out/"):
        assert not [n for n in names if n.startswith(folder)], folder + " must not be packaged"
    assert not [n for n in names if "__pycache__" in n or os.path.basename(n).startswith(".")]
    for name in ("Makefile", "pyproject.toml"):
        assert name not in names


def test_wheels_cover_this_python():
    assert set(expected_wheels()) == {"scipy", "libigl", "cholespy"}, (
        "the manifest has no scipy, libigl and cholespy wheel for Python " + PY)


def test_installed_files(blender):
    assert os.path.isfile(os.path.join(blender.extension_dir, "__init__.py"))
    assert os.path.isfile(os.path.join(blender.extension_dir, "blender_manifest.toml"))
    site = blender.site_packages(PY)
    assert os.path.isdir(site), "Blender did not install the wheels into " + site
    installed = set(os.listdir(site))
    for module in ("scipy", "igl", "cholespy"):
        assert module in installed, "{} missing from {} ({})".format(module, site, sorted(installed))
    for dist, version in expected_wheels().items():
        info = "{}-{}.dist-info".format(dist, version)
        assert info in installed, "{} missing from {}".format(info, site)
    assert not [n for n in installed if n.lower().startswith("numpy")], "numpy must not be installed"


def test_enabled_in_fresh_process(blender):
    result = blender.run("""
        import addon_utils
        try:
            rna = bpy.ops.logexp.inbetween.get_rna_type().identifier
        except KeyError:
            rna = None
        result = {
            "check": list(addon_utils.check(ADDON_MODULE)),
            "file": addon.__file__,
            "package": addon.__package__,
            "ops": sorted(dir(bpy.ops.logexp)),
            "rna": rna,
            "objects": len(bpy.data.objects),
        }
    """)
    assert result["check"] == [True, True]
    assert result["package"] == harness.ADDON_MODULE
    assert os.path.realpath(result["file"]).startswith(os.path.realpath(blender.extension_dir))
    assert result["objects"] == 0, "the prelude should leave an empty scene"
    assert "inbetween" in result["ops"], "bpy.ops.logexp has: {}".format(result["ops"])
    assert result["rna"] == "LOGEXP_OT_inbetween"


def test_bundled_wheels_import_in_blender(blender):
    result = blender.run("""
        import igl
        import scipy
        import scipy.sparse.linalg

        v, f = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float), \\
            np.array([[0, 1, 2], [2, 1, 3]])
        lap = igl.cotmatrix(v, f)
        result = {
            "scipy": [scipy.__version__, scipy.__file__],
            "igl": igl.__file__,
            "libigl_version": __import__("importlib.metadata").metadata.version("libigl"),
            "cholespy": __import__("cholespy").__file__,
            "backend": __import__(ADDON_MODULE + ".core.solve", fromlist=["solve"])
                .DirichletSolver(-lap, [0]).backend,
            "row_sums": np.abs(np.asarray(lap.sum(axis=1))).max(),
            "site": [p for p in __import__("sys").path if "extensions" in p],
        }
    """)
    site = os.path.realpath(blender.site_packages(PY))
    expected = expected_wheels()
    assert result["scipy"][0] == expected["scipy"]
    assert result["libigl_version"] == expected["libigl"]
    # The venv has scipy and libigl too; Blender puts the extension's site-packages first.
    assert os.path.realpath(result["scipy"][1]).startswith(site + os.sep), result
    assert os.path.realpath(result["igl"]).startswith(site + os.sep), result
    assert os.path.realpath(result["cholespy"]).startswith(site + os.sep), result
    assert result["backend"] == "cholesky"  # the bundled solver is the one in use
    assert result["row_sums"] < 1e-9


def test_helpers_build_meshes(blender):
    result = blender.run("""
        grid = make_grid_object("Grid", params["nx"], params["ny"])
        cube = make_cube_object("Cube")
        cube.data.calc_loop_triangles()
        co = vertex_positions(grid)
        result = {
            "grid": [len(grid.data.vertices), len(grid.data.polygons)],
            "cube": [len(cube.data.vertices), len(cube.data.polygons)],
            "cube_volume": sum(
                np.dot(cube.data.vertices[t.vertices[0]].co,
                       np.cross(cube.data.vertices[t.vertices[1]].co,
                                cube.data.vertices[t.vertices[2]].co)) / 6.0
                for t in cube.data.loop_triangles),
            "extent": co.max(axis=0) - co.min(axis=0),
            "active": bpy.context.view_layer.objects.active.name,
        }
    """, nx=5, ny=3)
    assert result["grid"] == [15, 8]
    assert result["cube"] == [8, 6]
    assert abs(result["cube_volume"] - 8.0) < 1e-6, "cube faces must point outwards"
    assert result["extent"] == [2.0, 1.0, 0.0]
    assert result["active"] == "Cube"


def test_run_reports_errors(blender):
    try:
        blender.run("raise ValueError('boom from Blender')")
    except AssertionError as ex:
        assert "boom from Blender" in str(ex)
    else:
        raise AssertionError("a failing snippet must raise")
    try:
        blender.run("x = 1")
    except AssertionError as ex:
        assert "result" in str(ex)
    else:
        raise AssertionError("a snippet without `result` must raise")


def test_inbetween_operator_smoke(blender):
    """One call through bpy.ops on a keyed cube; the operator's behaviour is tested elsewhere."""
    result = blender.run("""
        import math
        from bpy_extras import anim_utils

        scene = bpy.context.scene
        obj = make_cube_object("Cube")
        obj.rotation_mode = "XYZ"
        for frame, loc, angle in ((1, (0, 0, 0), 0.0), (25, (2, 0, 0), math.pi / 2)):
            scene.frame_set(frame)
            obj.location = loc
            obj.rotation_euler = (0.0, 0.0, angle)
            obj.keyframe_insert("location", frame=frame)
            obj.keyframe_insert("rotation_euler", frame=frame)

        ret = bpy.ops.logexp.inbetween(frame_start=1, frame_end=25, step=4)

        adt = obj.animation_data
        if hasattr(adt, "action_slot"):  # 4.4+: slotted actions
            curves = anim_utils.action_get_channelbag_for_slot(adt.action, adt.action_slot).fcurves
        else:
            curves = adt.action.fcurves
        rot_z = [c for c in curves if c.data_path == "rotation_euler" and c.array_index == 2][0]
        scene.frame_set(13)
        q = obj.matrix_world.to_quaternion()
        result = {
            "ret": sorted(ret),
            "frames": sorted(round(k.co[0]) for k in rot_z.keyframe_points),
            "angle_13": q.angle,
            "axis_13": list(q.axis),
        }
    """)
    assert result["ret"] == ["FINISHED"]
    assert result["frames"] == [1, 5, 9, 13, 17, 21, 25]
    assert abs(result["angle_13"] - 0.25 * 3.141592653589793) < 1e-4
    assert abs(abs(result["axis_13"][2]) - 1.0) < 1e-6
