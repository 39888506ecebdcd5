"""Run test code inside Blender (the `bpy` module) in fresh processes.

bpy cannot be re-imported or reset cleanly, so every test snippet runs in its own subprocess
with the same Python as pytest and a private BLENDER_USER_RESOURCES in which the built
extension zip was installed once, the way a user installs it.

This file has two roles and imports only the standard library at module level:

* In pytest (see conftest.py): `Blender` (the `blender` fixture's type), `find_zip`.
* In the subprocess: `python harness.py PAYLOAD.json` runs the prelude (import bpy, enable the
  installed add-on, empty scene), the test code, and prints `result` as JSON on a marker line.
  The helpers below (`make_grid_object`, `make_cube_object`, `select_only`) are meant for that
  code; they are in its namespace and importable as `harness`.

Test code sees: bpy, np / numpy, json, params (the keyword arguments of `Blender.run`),
addon (the enabled add-on module), ADDON_MODULE, harness and the helpers. It sets `result`
to a JSON-serialisable dict (numpy scalars and arrays are converted).

Enabling in a second process works: the extension stays in
<BLENDER_USER_RESOURCES>/extensions/user_default/logexp_deform, the default "user_default"
repository is always known to Blender, and the wheels installed at install time live in
<BLENDER_USER_RESOURCES>/extensions/.local/lib/pythonX.Y/site-packages, which Blender puts on
sys.path ahead of the venv's site-packages at startup (checked with bpy 4.5 and 5.3). The
add-on is not enabled by itself in the new process (preferences are not saved in background
mode), hence the explicit `addon_utils.enable` in the prelude.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import textwrap
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(os.path.dirname(HERE))
MANIFEST = os.path.join(REPO_ROOT, "blender_manifest.toml")
REPO_MODULE = "user_default"
RESULT_MARKER = "@@LOGEXP_DEFORM_RESULT@@ "
TAIL_CHARS = 6000


def manifest() -> dict:
    with open(MANIFEST, "rb") as fh:
        return tomllib.load(fh)


def addon_module_name() -> str:
    return "bl_ext.{}.{}".format(REPO_MODULE, manifest()["id"])


ADDON_MODULE = addon_module_name()


def zip_path() -> str:
    data = manifest()
    return os.path.join(REPO_ROOT, "dist", "{}-{}.zip".format(data["id"], data["version"]))


def package_sources() -> list[str]:
    """Files whose change makes a built zip stale."""
    paths = [MANIFEST, os.path.join(REPO_ROOT, "__init__.py")]
    for folder in ("core", "operators", "ui"):
        for dirpath, dirnames, filenames in os.walk(os.path.join(REPO_ROOT, folder)):
            dirnames[:] = [d for d in dirnames if d != "__pycache__"]
            paths += [os.path.join(dirpath, f) for f in filenames if not f.endswith(".pyc")]
    return [p for p in paths if os.path.isfile(p)]


def find_zip() -> str:
    """The built package, or AssertionError saying how to build it (tests never build it)."""
    path = zip_path()
    rel = os.path.relpath(path, REPO_ROOT)
    if not os.path.isfile(path):
        raise AssertionError("{} not found: run `make extension` first".format(rel))
    built = os.path.getmtime(path)
    newer = [os.path.relpath(p, REPO_ROOT) for p in package_sources()
             if os.path.getmtime(p) > built]
    if newer:
        raise AssertionError("{} is older than {}: run `make extension` again".format(
            rel, ", ".join(sorted(newer)[:5])))
    return path


def tail(text: str, limit: int = TAIL_CHARS) -> str:
    text = text or ""
    return text if len(text) <= limit else "[...]\n" + text[-limit:]


class Blender:
    """A private Blender user-resources folder with the extension installed in it."""

    def __init__(self, user_resources: str, python: str = sys.executable, zip_file: str = ""):
        self.user_resources = os.path.abspath(str(user_resources))
        self.python = python
        self.zip = zip_file
        self.install_result: dict = {}

    @property
    def extension_dir(self) -> str:
        return os.path.join(self.user_resources, "extensions", REPO_MODULE, manifest()["id"])

    def site_packages(self, python_version: str = "") -> str:
        """Where Blender installs the extension's wheels (`python_version` like '3.13')."""
        version = python_version or "{}.{}".format(*sys.version_info[:2])
        return os.path.join(self.user_resources, "extensions", ".local", "lib",
                            "python" + version, "site-packages")

    def env(self) -> dict:
        env = dict(os.environ)
        env["BLENDER_USER_RESOURCES"] = self.user_resources
        env.pop("PYTHONSTARTUP", None)
        return env

    @classmethod
    def install(cls, zip_file: str, user_resources: str, python: str = sys.executable,
                timeout: float = 600) -> "Blender":
        """Make a fresh user-resources folder and install `zip_file` into it as a user would."""
        b = cls(user_resources, python, zip_file)
        # Must exist before bpy is imported, or Blender does not set up the repository.
        os.makedirs(os.path.join(b.user_resources, "extensions", REPO_MODULE), exist_ok=True)
        code = """
            import addon_utils
            ret = bpy.ops.extensions.package_install_files(
                filepath=params["zip"], repo=params["repo"], enable_on_install=True)
            result = {
                "ret": sorted(ret),
                "check": list(addon_utils.check(ADDON_MODULE)),
            }
        """
        b.install_result = b.run(code, timeout=timeout, _enable=False,
                                 zip=os.path.abspath(zip_file), repo=REPO_MODULE)
        if b.install_result["ret"] != ["FINISHED"] or not b.install_result["check"][1]:
            raise AssertionError("installing {} did not enable {}: {}".format(
                zip_file, ADDON_MODULE, b.install_result))
        return b

    def run(self, code: str, timeout: float = 300, _enable: bool = True, **params) -> dict:
        """Run `code` in a fresh Blender process and return the dict it put in `result`."""
        with tempfile.TemporaryDirectory(prefix="logexp_run_") as tmp:
            code_file = os.path.join(tmp, "blender_test_code.py")
            with open(code_file, "w", encoding="utf-8") as fh:
                fh.write(textwrap.dedent(code))
            payload = os.path.join(tmp, "payload.json")
            with open(payload, "w", encoding="utf-8") as fh:
                json.dump({"code_file": code_file, "params": params, "enable": _enable}, fh)
            cmd = [self.python, os.path.join(HERE, "harness.py"), payload]
            try:
                proc = subprocess.run(cmd, cwd=tmp, env=self.env(), stdin=subprocess.DEVNULL,
                                      capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired as ex:
                out = ex.stdout.decode(errors="replace") if isinstance(ex.stdout, bytes) else ex.stdout
                err = ex.stderr.decode(errors="replace") if isinstance(ex.stderr, bytes) else ex.stderr
                raise AssertionError("Blender subprocess timed out after {} s\n--- stdout:\n{}\n"
                                     "--- stderr:\n{}".format(timeout, tail(out), tail(err))) from None
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(RESULT_MARKER)]
        if proc.returncode != 0 or not lines:
            raise AssertionError(
                "Blender subprocess {} (exit code {})\n--- stdout:\n{}\n--- stderr:\n{}".format(
                    "failed" if proc.returncode else "printed no result", proc.returncode,
                    tail(proc.stdout), tail(proc.stderr)))
        return json.loads(lines[-1][len(RESULT_MARKER):])


# ---------------------------------------------------------------------------------------------
# Helpers for code running inside Blender (bpy imported lazily).

def _link_mesh_object(name: str, verts, faces):
    import bpy

    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([tuple(map(float, v)) for v in verts], [], [tuple(f) for f in faces])
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    select_only(obj)
    return obj


def make_grid_object(name: str, nx: int, ny: int, size: float = 2.0):
    """A flat quad grid of nx by ny vertices in the XY plane, centred, size wide in x.

    Vertex (i, j) has index j * nx + i; spacing is size / (nx - 1) in both directions.
    The object is linked to the scene, selected and active.
    """
    if nx < 2 or ny < 2:
        raise ValueError("a grid needs at least 2 x 2 vertices")
    step = size / (nx - 1)
    x0, y0 = -0.5 * step * (nx - 1), -0.5 * step * (ny - 1)
    verts = [(x0 + i * step, y0 + j * step, 0.0) for j in range(ny) for i in range(nx)]
    faces = [(j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i)
             for j in range(ny - 1) for i in range(nx - 1)]
    return _link_mesh_object(name, verts, faces)


def make_cube_object(name: str, size: float = 2.0):
    """An axis-aligned cube (8 vertices, 6 outward quads) centred at the origin."""
    h = 0.5 * size
    verts = [(x, y, z) for z in (-h, h) for y in (-h, h) for x in (-h, h)]
    faces = [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]
    return _link_mesh_object(name, verts, faces)


def select_only(obj):
    """Deselect everything, then select `obj` and make it the active object."""
    import bpy

    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    return obj


def vertex_positions(obj):
    """The object's mesh vertex positions as an (n, 3) float64 array."""
    import numpy as np

    mesh = obj.data
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.vertices.foreach_get("co", buf)
    return buf.reshape(-1, 3).astype(np.float64)


# ---------------------------------------------------------------------------------------------
# Subprocess side.

def _json_default(value):
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    raise TypeError("not JSON-serialisable in `result`: {!r}".format(type(value)))


def _enable_addon():
    import addon_utils

    import traceback

    errors = []

    def on_error(ex):
        traceback.print_exception(ex)
        errors.append(ex)

    mod = addon_utils.enable(ADDON_MODULE, default_set=True, handle_error=on_error)
    if errors:
        raise RuntimeError("enabling {} raised: {!r}".format(ADDON_MODULE, errors[0])) from errors[0]
    if mod is None or not addon_utils.check(ADDON_MODULE)[1]:
        raise RuntimeError("{} did not enable (installed under {}?)".format(
            ADDON_MODULE, os.environ.get("BLENDER_USER_RESOURCES")))
    user_resources = os.path.realpath(os.environ["BLENDER_USER_RESOURCES"])
    if not os.path.realpath(mod.__file__).startswith(user_resources + os.sep):
        raise RuntimeError("{} was loaded from {}, not from the installed extension".format(
            ADDON_MODULE, mod.__file__))
    return mod


def _main(payload_file: str) -> int:
    with open(payload_file, encoding="utf-8") as fh:
        payload = json.load(fh)
    sys.modules.setdefault("harness", sys.modules[__name__])

    import bpy
    import numpy

    namespace = {
        "__name__": "__blender_test__",
        "bpy": bpy,
        "np": numpy,
        "numpy": numpy,
        "json": json,
        "params": payload["params"],
        "ADDON_MODULE": ADDON_MODULE,
        "harness": sys.modules[__name__],
        "make_grid_object": make_grid_object,
        "make_cube_object": make_cube_object,
        "select_only": select_only,
        "vertex_positions": vertex_positions,
        "addon": None,
    }
    if payload["enable"]:
        namespace["addon"] = _enable_addon()
        bpy.ops.wm.read_homefile(use_empty=True)
        import addon_utils

        if not addon_utils.check(ADDON_MODULE)[1]:
            raise RuntimeError("{} got disabled by read_homefile".format(ADDON_MODULE))

    code_file = payload["code_file"]
    with open(code_file, encoding="utf-8") as fh:
        source = fh.read()
    exec(compile(source, code_file, "exec"), namespace)

    result = namespace.get("result")
    if not isinstance(result, dict):
        raise TypeError("the test code must set `result` to a dict, found {!r}".format(
            type(result).__name__))
    text = json.dumps(result, default=_json_default)
    sys.stdout.write("\n" + RESULT_MARKER + text + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1]))
