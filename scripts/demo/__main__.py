"""`make demo`: ``python -m scripts.demo [--output out/demo] [--only NAME] [--skip-figures]
[--skip-check] [--docs]``.

Writes into the output folder (default <repo>/out/demo), per tool its pictures, a .blend that
plays without the extension (baked where the tool needs it, with its .pc2 point caches) and a
JSON of what it measured: inbetween_*.png, logexp_demo.blend, scenes.json; morph_*.png,
logexp_morph_demo.blend, morph_figures.json; edit_bend_twist.png, logexp_edit_demo.blend,
edit_figures.json; cage_*.png, logexp_cage_demo.blend, cage_figures.json; and
core_figures.txt / .json. No .blend1 backups are left behind. The extension is imported from
this tree (no install).
"""

import argparse
import glob
import importlib
import os
import shutil
import sys
import time

from ..common.process import REPO_ROOT

DOCS_PICTURES = {  # rendered picture -> its copy in docs/ (the README shows them)
    "inbetween_euler_wobble.png": "inbetween.png",
    "inbetween_spin_travel.png": "inbetween_screw.png",
    "morph_arm.png": "morph.png",
    "edit_bend_twist.png": "edit.png",
    "cage_bend_stretch_twist.png": "cage.png",
}
CORE_MODULES = ("so3", "se3", "quaternion", "dual_quaternion", "affine", "sym", "morph",
                "poisson", "cage", "mesh")


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m scripts.demo",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--output", default=os.path.join(REPO_ROOT, "out", "demo"),
                        help="folder to write into (default: <repo>/out/demo)")
    parser.add_argument("--only", action="append", default=[],
                        help="build only the scenes whose picture name contains this "
                        "(e.g. --only morph for the shape-key morphs)")
    parser.add_argument("--skip-figures", action="store_true", help="no core figures")
    parser.add_argument("--skip-check", action="store_true",
                        help="do not reopen the .blend files without the extension")
    parser.add_argument("--docs", action="store_true",
                        help="also copy the README pictures into docs/")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    out_dir = os.path.abspath(args.output)
    os.makedirs(out_dir, exist_ok=True)
    for stale in glob.glob(os.path.join(out_dir, "*.blend1")):  # left by older demos
        os.remove(stale)

    import bpy  # noqa: F401  (first, so the add-on's own `import bpy` finds it)

    from ..common.blender import PACKAGE, import_extension
    from . import cage, edit, figures, inbetween, morph

    addon = import_extension()
    for name in CORE_MODULES:
        importlib.import_module(f"{PACKAGE}.core.{name}")
    written = []
    try:
        for tool in (inbetween, morph, edit, cage):
            pictures = [p for p in tool.PICTURES
                        if not args.only or any(o in p for o in args.only)]
            if pictures:
                written += tool.run(out_dir, addon.core, pictures, check=not args.skip_check)
        if not args.skip_figures:
            written += figures.write(addon.core, out_dir)
    finally:
        addon.unregister()  # Blender 4.5 reports leaked blocks at exit otherwise
    if args.docs:
        for picture, copy in DOCS_PICTURES.items():
            if os.path.join(out_dir, picture) in written:
                shutil.copyfile(os.path.join(out_dir, picture),
                                os.path.join(REPO_ROOT, "docs", copy))
                print(f"[demo] copied {picture} to docs/{copy}")
    backups = glob.glob(os.path.join(out_dir, "*.blend1"))
    if backups:
        raise RuntimeError(f"the demo left .blend1 backups: {backups}")
    print(f"[demo] finished in {time.perf_counter() - started:.1f} s; wrote into {out_dir} "
          "(no .blend1 backups):")
    for path in written:
        print(f"  {os.path.relpath(path, out_dir)}  ({os.path.getsize(path) / 1024:.0f} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
