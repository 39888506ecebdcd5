"""The built zip installs like a user's and works in a later, separate Blender process.

Scenarios: scenarios/install.py."""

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
    for wheel in harness.platform_wheels():
        dist, version, py_tag, abi_tag = wheel_tags(wheel)
        if (py_tag, abi_tag) == ("py3", "none"):  # pure Python: any Python 3
            best.setdefault(dist, (3, version))
            continue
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
    wheels = {w.removeprefix("./") for w in harness.platform_wheels()}
    assert wheels == {n for n in names if n.endswith(".whl")}, (
        "the zip's wheels differ from the manifest's for " + harness.this_platform())
    assert not [n for n in names if n.endswith(".whl") and "numpy" in n.lower()]
    assert {"blender_manifest.toml", "__init__.py"} <= names
    for folder in ("tests/", "tools/", "scripts/", "requirements/", "dist/", "out/"):
        assert not [n for n in names if n.startswith(folder)], folder + " must not be packaged"
    assert not [n for n in names if "__pycache__" in n or os.path.basename(n).startswith(".")]
    for name in ("Makefile", "pyproject.toml"):
        assert name not in names


def test_wheels_cover_this_python():
    assert set(expected_wheels()) == {"scipy", "libigl", "cholespy", "threadpoolctl"}, (
        "the manifest has no scipy, libigl, cholespy and threadpoolctl wheel for Python " + PY)


def test_installed_files(blender):
    assert os.path.isfile(os.path.join(blender.extension_dir, "__init__.py"))
    assert os.path.isfile(os.path.join(blender.extension_dir, "blender_manifest.toml"))
    site = blender.site_packages(PY)
    assert os.path.isdir(site), "Blender did not install the wheels into " + site
    installed = set(os.listdir(site))
    for module in ("scipy", "igl", "cholespy", "threadpoolctl.py"):
        assert module in installed, "{} missing from {} ({})".format(
            module, site, sorted(installed))
    for dist, version in expected_wheels().items():
        info = "{}-{}.dist-info".format(dist, version)
        assert info in installed, "{} missing from {}".format(info, site)
    assert not [n for n in installed if n.lower().startswith("numpy")], \
        "numpy must not be installed"


def test_enabled_in_fresh_process(blender):
    result = blender.run("install.enabled_in_fresh_process")
    assert result["check"] == [True, True]
    assert result["package"] == harness.ADDON_MODULE
    assert os.path.realpath(result["file"]).startswith(os.path.realpath(blender.extension_dir))
    assert result["objects"] == 0, "the runner should leave an empty scene"
    assert "inbetween" in result["ops"], "bpy.ops.logexp has: {}".format(result["ops"])
    assert result["rna"] == "LOGEXP_OT_inbetween"


def test_bundled_wheels_import_in_blender(blender):
    result = blender.run("install.bundled_wheels_import")
    site = os.path.realpath(blender.site_packages(PY))
    expected = expected_wheels()
    assert result["scipy"][0] == expected["scipy"]
    assert result["libigl_version"] == expected["libigl"]
    # The venv has scipy and libigl too; Blender puts the extension's site-packages first.
    assert os.path.realpath(result["scipy"][1]).startswith(site + os.sep), result
    assert os.path.realpath(result["igl"]).startswith(site + os.sep), result
    assert os.path.realpath(result["cholespy"]).startswith(site + os.sep), result
    assert os.path.realpath(result["threadpoolctl"]).startswith(site + os.sep), result
    # It finds the BLAS Blender's numpy runs on, and the cage bind's limit takes hold there.
    assert result["blas_threads_limited"] == [1] * len(result["blas_threads_limited"]) != []
    assert result["backend"] == "cholesky"  # the bundled solver is the one in use
    assert result["row_sums"] < 1e-9


def test_helpers_build_meshes(blender):
    result = blender.run("install.helpers_build_meshes", nx=5, ny=3)
    assert result["grid"] == [15, 8]
    assert result["cube"] == [8, 6]
    assert abs(result["cube_volume"] - 8.0) < 1e-6, "cube faces must point outwards"
    assert result["extent"] == [2.0, 1.0, 0.0]
    assert result["active"] == "Cube"


def test_inbetween_operator_smoke(blender):
    """One call through bpy.ops on a keyed cube; the operator's behaviour is tested elsewhere."""
    result = blender.run("install.inbetween_operator_smoke")
    assert result["ret"] == ["FINISHED"]
    assert result["frames"] == [1, 5, 9, 13, 17, 21, 25]
    assert abs(result["angle_13"] - 0.25 * 3.141592653589793) < 1e-4
    assert abs(abs(result["axis_13"][2]) - 1.0) < 1e-6
