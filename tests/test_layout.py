"""Repository layout and manifest checks; pure Python, no bpy."""

from __future__ import annotations

import ast
import glob
import os
import sys
import tomllib

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANIFEST = os.path.join(ROOT, "blender_manifest.toml")

# Modules that exist only inside Blender: core/ must run (and be tested) without them.
BLENDER_ONLY = {"bpy", "bpy_extras", "bpy_types", "mathutils", "bmesh", "bl_math", "gpu",
                "gpu_extras", "addon_utils", "bgl", "blf", "aud", "freestyle", "imbuf", "idprop"}


@pytest.fixture(scope="module")
def manifest() -> dict:
    with open(MANIFEST, "rb") as fh:
        return tomllib.load(fh)


def core_files() -> list[str]:
    files = sorted(glob.glob(os.path.join(ROOT, "core", "**", "*.py"), recursive=True))
    return [f for f in files if "__pycache__" not in f]


def imported_modules(path: str) -> list[tuple[int, str]]:
    """(line, top-level module) for every import in the file, nested ones included.

    Relative imports that climb out of core/ are reported as "<parent package>", and
    `__import__("x")` / `importlib.import_module("x")` with a literal name count too.
    """
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), filename=path)
    depth = len(os.path.relpath(path, os.path.join(ROOT, "core")).split(os.sep))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                found.append((node.lineno, (node.module or "").split(".")[0]))
            elif node.level > depth:
                found.append((node.lineno, "<parent package>"))
        elif isinstance(node, ast.Call) and node.args:
            func = node.func
            name = func.id if isinstance(func, ast.Name) else (
                func.attr if isinstance(func, ast.Attribute) else "")
            arg = node.args[0]
            if name in ("__import__", "import_module") and isinstance(arg, ast.Constant) \
                    and isinstance(arg.value, str):
                found.append((node.lineno, arg.value.split(".")[0]))
    return found


def test_core_has_python_files():
    assert core_files(), "core/ has no .py files"


@pytest.mark.parametrize("path", core_files(), ids=lambda p: os.path.relpath(p, ROOT))
def test_core_does_not_import_blender(path):
    bad = [(line, mod) for line, mod in imported_modules(path)
           if mod in BLENDER_ONLY or mod == "<parent package>"]
    assert not bad, "{} imports {}".format(
        os.path.relpath(path, ROOT), ", ".join("{} (line {})".format(m, n) for n, m in bad))


def test_import_checker_sees_nested_imports(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text(
        "import numpy as np\n"
        "def f():\n"
        "    if True:\n"
        "        from mathutils import Vector\n"
        "    import bmesh.ops\n"
        "class C:\n"
        "    def g(self):\n"
        "        return __import__('bpy')\n"
    )
    assert {m for _, m in imported_modules(str(sample))} == {"numpy", "mathutils", "bmesh", "bpy"}


def test_layout():
    for name in ("blender_manifest.toml", "__init__.py", "README.md"):
        assert os.path.isfile(os.path.join(ROOT, name)), name + " missing at the repository root"
    for name in ("operators", "core", "ui", "tests"):
        assert os.path.isdir(os.path.join(ROOT, name)), name + "/ missing at the repository root"


def test_init_defines_register_and_unregister():
    with open(os.path.join(ROOT, "__init__.py"), encoding="utf-8") as fh:
        tree = ast.parse(fh.read())
    names = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            names.add(node.name)
        elif isinstance(node, ast.Assign):  # register, unregister = register_classes_factory(...)
            for target in node.targets:
                elts = target.elts if isinstance(target, ast.Tuple) else [target]
                names |= {e.id for e in elts if isinstance(e, ast.Name)}
    assert {"register", "unregister"} <= names


def test_manifest_fields(manifest):
    assert manifest["schema_version"] == "1.0.0"
    assert manifest["id"] == "logexp_deform"
    assert manifest["name"] == "LogExp Deform"
    assert manifest["type"] == "add-on"
    assert manifest["license"] == ["SPDX:GPL-3.0-or-later"]
    assert manifest["blender_version_min"] == "4.5.0"
    assert manifest["website"].startswith("https://")
    assert manifest["copyright"] and all(c[:4].isdigit() for c in manifest["copyright"])
    tagline = manifest["tagline"]
    assert len(tagline) <= 64 and (tagline[-1].isalnum() or tagline[-1] in ")]}")
    version = manifest["version"].split(".")
    assert len(version) == 3 and all(v.isdigit() for v in version)


def test_manifest_tags_are_blender_tags(manifest):
    # tags.py ships inside the bpy wheel; read it as text, bpy itself is not imported.
    found = glob.glob(os.path.join(sys.prefix, "lib", "python*", "site-packages", "bpy", "*",
                                   "scripts", "modules", "_bpy_internal", "extensions", "tags.py"))
    if not found:
        pytest.skip("no bpy wheel in this environment to read the valid tags from")
    namespace: dict = {}
    with open(found[0], encoding="utf-8") as fh:
        exec(compile(fh.read(), found[0], "exec"), namespace)
    assert set(manifest["tags"]) <= namespace["addons"]


def test_manifest_wheels(manifest):
    wheels = manifest["wheels"]
    assert wheels
    for wheel in wheels:
        assert wheel.startswith("./wheels/") and wheel.endswith(".whl") and "\\" not in wheel
        assert "numpy" not in os.path.basename(wheel).lower(), "never bundle numpy: " + wheel
    if os.path.isdir(os.path.join(ROOT, "wheels")):
        missing = [w for w in wheels if not os.path.isfile(os.path.join(ROOT, w))]
        assert not missing, "listed but not in ./wheels/: {}".format(missing)
    # What each platform gets for each Python: tests/test_package.py.


def test_manifest_build_excludes(manifest):
    patterns = manifest["build"]["paths_exclude_pattern"]
    for default in ("__pycache__/", ".*", "/*.zip"):
        assert default in patterns, "re-add Blender's default exclude " + default
    for dev in ("/tests/", "/tools/", "/scripts/", "/requirements/", "/dist/", "/out/"):
        assert dev in patterns, dev + " must be excluded from the package"
