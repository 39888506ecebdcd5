"""Run Blender scenarios (functions in tests/blender/scenarios/) in fresh bpy processes.

bpy cannot be re-imported or reset cleanly, so every scenario runs in its own subprocess with
the same Python as pytest and a private BLENDER_USER_RESOURCES in which the built extension
zip was installed once, the way a user installs it.

This file has two roles and imports only the standard library at module level:

* In pytest (see conftest.py): `Blender` (the `blender` fixture's type), `find_zip`,
  `scenario_functions`.
* In the subprocess: `python harness.py PAYLOAD.json` imports bpy, enables the installed
  add-on, empties the scene, imports `scenarios.<module>`, calls `<function>(**params)` and
  prints the dict it returns as JSON on a marker line. A scenario that raises leaves Python's
  own traceback, with the scenario's file and line, in the AssertionError pytest shows.

A scenario is named "module.function", e.g. `blender.run("morph.live_frames", path=p)` calls
`live_frames(path=p)` in tests/blender/scenarios/morph.py. Scenarios return a JSON-serialisable
dict (numpy scalars and arrays, tuples and sets are converted; dict keys become strings).

Enabling in a second process works: the extension stays in
<BLENDER_USER_RESOURCES>/extensions/user_default/logexp_deform, the default "user_default"
repository is always known to Blender, and the wheels installed at install time live in
<BLENDER_USER_RESOURCES>/extensions/.local/lib/pythonX.Y/site-packages, which Blender puts on
sys.path ahead of the venv's site-packages at startup (checked with bpy 4.5 and 5.3). The
add-on is not enabled by itself in the new process (preferences are not saved in background
mode), hence the explicit `addon_utils.enable` before the scenario runs.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import tomllib

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIOS = os.path.join(HERE, "scenarios")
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


def this_platform() -> str:
    """Blender's name for the platform the tests run on, e.g. "linux-x64", "macos-arm64"."""
    import platform

    system = {"darwin": "macos"}.get(platform.system().lower(), platform.system().lower())
    machine = platform.machine().lower()
    machine = {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64"}.get(machine, machine)
    return "{}-{}".format(system, machine)


def wheel_platform(filename: str) -> str:
    """The Blender platform a wheel is for, read from its filename's platform tag (an
    independent reading of PEP 425 tags, not Blender's own): "linux-x64" for
    ``manylinux_2_28_x86_64``, "windows-arm64" for ``win_arm64``, "macos-arm64" for
    ``macosx_12_0_arm64``; "any" for a pure-Python wheel (``none-any``), which every
    platform's zip carries."""
    tag = os.path.basename(filename)[: -len(".whl")].split("-")[-1].split(".")[0]
    if tag == "any":
        return "any"
    if tag.startswith(("manylinux", "musllinux", "linux")):
        system = "linux"
    elif tag.startswith("win"):
        system = "windows"
    elif tag.startswith("macosx"):
        system = "macos"
    else:
        raise ValueError("wheel {}: unknown platform tag {!r}".format(filename, tag))
    machine = {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64", "arm64": "arm64"}
    for suffix, name in machine.items():
        if tag.endswith(suffix):
            return "{}-{}".format(system, name)
    raise ValueError("wheel {}: unknown machine in platform tag {!r}".format(filename, tag))


def platform_wheels(platform: str = "") -> list[str]:
    """The manifest's wheels for `platform` (default: this machine's)."""
    platform = platform or this_platform()
    return [w for w in manifest()["wheels"] if wheel_platform(w) in (platform, "any")]


def zip_path(platform: str = "") -> str:
    """dist/<id>-<version>-<platform>.zip, the zip `make extension` builds for `platform`
    (default: this machine's)."""
    data = manifest()
    platform = platform or this_platform()
    return os.path.join(REPO_ROOT, "dist", "{}-{}-{}.zip".format(
        data["id"], data["version"], platform.replace("-", "_")))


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


def scenario_functions(module: str) -> set[str]:
    """Names of the top-level public functions of scenarios/<module>.py, read as text."""
    path = os.path.join(SCENARIOS, module + ".py")
    with open(path, encoding="utf-8") as fh:
        tree = ast.parse(fh.read(), filename=path)
    return {node.name for node in tree.body
            if isinstance(node, ast.FunctionDef) and not node.name.startswith("_")}


def check_scenario_name(name: str) -> None:
    """AssertionError unless `name` is "module.function" of a scenario that exists."""
    module, _, function = name.partition(".")
    if not (module.isidentifier() and function.isidentifier()):
        raise AssertionError("a scenario is named 'module.function', got {!r}".format(name))
    if not os.path.isfile(os.path.join(SCENARIOS, module + ".py")):
        raise AssertionError("no scenario module scenarios/{}.py".format(module))
    if function not in scenario_functions(module):
        raise AssertionError("scenarios/{}.py has no function {}".format(module, function))


def tail(text: str, limit: int = TAIL_CHARS) -> str:
    text = text or ""
    return text if len(text) <= limit else "[...]\n" + text[-limit:]


def _text(stream) -> str:
    return stream.decode(errors="replace") if isinstance(stream, bytes) else (stream or "")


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
        b.install_result = b.run("install.package_install_files", timeout=timeout,
                                 _enable=False, zip=os.path.abspath(zip_file), repo=REPO_MODULE)
        if b.install_result["ret"] != ["FINISHED"] or not b.install_result["check"][1]:
            raise AssertionError("installing {} did not enable {}: {}".format(
                zip_file, ADDON_MODULE, b.install_result))
        return b

    def run(self, scenario: str, timeout: float = 300, _enable: bool = True, **params) -> dict:
        """Call scenario "module.function" with `params` in a fresh Blender process and
        return the dict it returned."""
        check_scenario_name(scenario)
        with tempfile.TemporaryDirectory(prefix="logexp_run_") as tmp:
            payload = os.path.join(tmp, "payload.json")
            with open(payload, "w", encoding="utf-8") as fh:
                json.dump({"scenario": scenario, "params": params, "enable": _enable}, fh)
            cmd = [self.python, os.path.join(HERE, "harness.py"), payload]
            try:
                proc = subprocess.run(cmd, cwd=tmp, env=self.env(), stdin=subprocess.DEVNULL,
                                      capture_output=True, text=True, timeout=timeout)
            except subprocess.TimeoutExpired as ex:
                raise AssertionError("scenario {} timed out after {} s\n--- stdout:\n{}\n"
                                     "--- stderr:\n{}".format(scenario, timeout,
                                                              tail(_text(ex.stdout)),
                                                              tail(_text(ex.stderr)))) from None
        lines = [ln for ln in proc.stdout.splitlines() if ln.startswith(RESULT_MARKER)]
        if proc.returncode != 0 or not lines:
            raise AssertionError(
                "scenario {} {} (exit code {})\n--- stdout:\n{}\n--- stderr:\n{}".format(
                    scenario, "failed" if proc.returncode else "printed no result",
                    proc.returncode, tail(proc.stdout), tail(proc.stderr)))
        return json.loads(lines[-1][len(RESULT_MARKER):])


# ---------------------------------------------------------------------------------------------
# Subprocess side.

def _json_default(value):
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return value.tolist()
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    raise TypeError("not JSON-serialisable in a scenario's result: {!r}".format(type(value)))


def _enable_addon():
    import traceback

    import addon_utils

    errors = []

    def on_error(ex):
        traceback.print_exception(ex)
        errors.append(ex)

    mod = addon_utils.enable(ADDON_MODULE, default_set=True, handle_error=on_error)
    if errors:
        raise RuntimeError("enabling {} raised: {!r}".format(
            ADDON_MODULE, errors[0])) from errors[0]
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
    # LOGEXP_WITHOUT (passed on in the environment) blocks packages here too.
    spec = importlib.util.spec_from_file_location(
        "logexp_without", os.path.join(os.path.dirname(HERE), "without.py"))
    without = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(without)
    without.install()

    import bpy

    if payload["enable"]:
        _enable_addon()
        bpy.ops.wm.read_homefile(use_empty=True)
        import addon_utils

        if not addon_utils.check(ADDON_MODULE)[1]:
            raise RuntimeError("{} got disabled by read_homefile".format(ADDON_MODULE))

    module, _, function = payload["scenario"].partition(".")
    scenario = getattr(importlib.import_module("scenarios." + module), function)
    result = scenario(**payload["params"])
    if not isinstance(result, dict):
        raise TypeError("scenario {} must return a dict as its result, not {!r}".format(
            payload["scenario"], type(result).__name__))
    text = json.dumps(result, default=_json_default)
    sys.stdout.write("\n" + RESULT_MARKER + text + "\n")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1]))
