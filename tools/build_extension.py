"""Build one zip per platform, dist/<id>-<version>-<platform>.zip, with the validator and builder
that ship inside the bpy wheel.

Run with the Python of a venv that has `bpy` installed (bpy itself is not imported, only located):

    .venv/bin/python tools/build_extension.py [--skip-download]

Steps:
1. Read blender_manifest.toml; download each wheel it lists into ./wheels/ unless already there.
   The pip arguments (platform, Python version, ABI) are derived from the wheel filename, so the
   download works from any interpreter and the manifest stays the only list of wheels.
2. `blender_ext.py build --split-platforms --source-dir . --output-dir dist --valid-tags <tags.py>`:
   one zip per entry of the manifest's `platforms`, e.g. `logexp_deform-0.1.0-windows_x64.zip`,
   each with only the wheels whose platform tag matches (the builder filters them).
3. `blender_ext.py validate --valid-tags <tags.py> <zip>` on each of them, and a check that no
   zip carries a numpy wheel and every zip carries a scipy wheel.
"""

from __future__ import annotations

import argparse
import glob
import importlib.util
import os
import subprocess
import sys
import time
import tomllib
import zipfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANIFEST = os.path.join(ROOT, "blender_manifest.toml")


def fail(msg: str) -> None:
    print("build_extension: error: " + msg, file=sys.stderr)
    sys.exit(1)


def load_manifest() -> dict:
    with open(MANIFEST, "rb") as fh:
        return tomllib.load(fh)


def bpy_scripts_dir() -> str:
    """`<site-packages>/bpy/<ver>/scripts` of the bpy wheel importable by this interpreter."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or spec.origin is None:
        fail(
            "the bpy module is not installed for {} (run this with the venv's python, e.g. "
            ".venv/bin/python, or `make venv`)".format(sys.executable)
        )
    bpy_dir = os.path.dirname(spec.origin)
    found = sorted(glob.glob(os.path.join(bpy_dir, "*", "scripts", "addons_core", "bl_pkg")))
    if not found:
        fail("no scripts/addons_core/bl_pkg inside {}".format(bpy_dir))
    return os.path.dirname(os.path.dirname(found[-1]))


def pip_args_for_wheel(filename: str) -> list[str]:
    """pip download arguments that select exactly this wheel (PEP 427 filename)."""
    stem = filename[: -len(".whl")]
    parts = stem.split("-")
    if len(parts) == 6:  # with a build tag
        dist, version, _build, py_tag, abi_tag, plat_tag = parts
    elif len(parts) == 5:
        dist, version, py_tag, abi_tag, plat_tag = parts
    else:
        fail("not a wheel filename: " + filename)
    py_tag = py_tag.split(".")[0]
    if (abi_tag, plat_tag) == ("none", "any"):  # pure Python: the same file everywhere
        return ["--no-deps", "--only-binary=:all:",
                "{}=={}".format(dist.replace("_", "-"), version)]
    if not py_tag.startswith("cp"):
        fail("only CPython and pure-Python wheels are handled here: " + filename)
    digits = py_tag[2:]
    args = [
        "--no-deps",
        "--only-binary=:all:",
        "--implementation", "cp",
        "--python-version", digits[0] + "." + digits[1:],
        "--abi", abi_tag,
    ]
    for plat in plat_tag.split("."):
        args += ["--platform", plat]
    return args + ["{}=={}".format(dist.replace("_", "-"), version)]


def download_wheels(wheels: list[str]) -> None:
    for rel in wheels:
        path = os.path.normpath(os.path.join(ROOT, rel))
        if os.path.isfile(path):
            continue
        dest = os.path.dirname(path)
        os.makedirs(dest, exist_ok=True)
        name = os.path.basename(path)
        if "numpy" in name.lower():
            fail("numpy must not be bundled (Blender ships its own): " + rel)
        print("downloading " + name, flush=True)
        cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--dest", dest]
        cmd += pip_args_for_wheel(name)
        subprocess.run(cmd, check=True)
        if not os.path.isfile(path):
            got = sorted(os.path.basename(p) for p in glob.glob(os.path.join(dest, "*.whl")))
            fail("pip did not produce {} (wheels/ holds: {})".format(name, ", ".join(got)))


def zip_name(manifest: dict, platform: str) -> str:
    """The builder's name for a platform's zip: `<id>-<version>-<platform, _ for ->.zip`."""
    return "{}-{}-{}.zip".format(manifest["id"], manifest["version"], platform.replace("-", "_"))


def run_ext(blender_ext: str, *args: str) -> None:
    cmd = [sys.executable, blender_ext, *args]
    proc = subprocess.run(cmd, cwd=ROOT)
    if proc.returncode != 0:
        fail("`{}` exited with {}".format(" ".join(cmd), proc.returncode))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--output-dir", default=os.path.join(ROOT, "dist"))
    parser.add_argument(
        "--skip-download", action="store_true", help="fail instead of downloading missing wheels"
    )
    opts = parser.parse_args()

    t0 = time.monotonic()
    manifest = load_manifest()
    wheels = manifest.get("wheels", [])
    if opts.skip_download:
        missing = [w for w in wheels if not os.path.isfile(os.path.join(ROOT, w))]
        if missing:
            fail("missing wheels: " + ", ".join(missing))
    else:
        download_wheels(wheels)

    if not os.path.isfile(os.path.join(ROOT, "__init__.py")):
        fail("no __init__.py at the repository root: nothing to package yet")

    scripts = bpy_scripts_dir()
    blender_ext = os.path.join(scripts, "addons_core", "bl_pkg", "cli", "blender_ext.py")
    tags = os.path.join(scripts, "modules", "_bpy_internal", "extensions", "tags.py")
    for path in (blender_ext, tags):
        if not os.path.isfile(path):
            fail("not found in the bpy wheel: " + path)

    out_dir = os.path.abspath(opts.output_dir)
    os.makedirs(out_dir, exist_ok=True)
    # Old zips (also the single all-platform zip of earlier builds) would pass for new ones.
    for old in glob.glob(os.path.join(out_dir, "{}-*.zip".format(manifest["id"]))):
        os.remove(old)

    run_ext(blender_ext, "build", "--split-platforms", "--source-dir", ROOT,
            "--output-dir", out_dir, "--valid-tags=" + tags)
    for platform in manifest["platforms"]:
        zip_path = os.path.join(out_dir, zip_name(manifest, platform))
        if not os.path.isfile(zip_path):
            fail("the builder did not write " + zip_path)
        run_ext(blender_ext, "validate", "--valid-tags=" + tags, zip_path)
        with zipfile.ZipFile(zip_path) as zf:
            names = zf.namelist()
        bundled = sorted(os.path.basename(n) for n in names if n.endswith(".whl"))
        if any("numpy" in n.lower() for n in bundled):
            fail("a numpy wheel ended up in " + zip_path)
        if not any(n.startswith("scipy-") for n in bundled):
            fail("no scipy wheel in {}: the manifest lists none for {}".format(zip_path, platform))
        print("built {} ({:.1f} MB, {} files, wheels: {})".format(
            os.path.relpath(zip_path, ROOT), os.path.getsize(zip_path) / 1e6, len(names),
            ", ".join(bundled)))
    print("built {} zips in {:.1f} s".format(len(manifest["platforms"]), time.monotonic() - t0))


if __name__ == "__main__":
    main()
