"""What the live handlers cost a file with many objects and nothing bound, in a fresh bpy
process: 20,000 mesh objects (one shared triangle), first without the extension, then with it
imported and registered (as when it is enabled).

- A frame change: ``scene.frame_set`` to the next frame; two warm-ups, then the median of 15
  (``blender_frame_change_ms_20k`` without the extension, ``handlers_frame_change_ms_20k_unbound``
  with it, and their difference ``handlers_frame_change_extra_ms_20k_unbound``).
- A depsgraph update: one object moved, ``view_layer.update()``; the same counts
  (``blender_depsgraph_update_ms_20k``, ``handlers_depsgraph_update_ms_20k_unbound``,
  ``handlers_depsgraph_update_extra_ms_20k_unbound``).
"""

import time

import numpy as np

from ..common import process as P

OBJECTS, SAMPLES, WARMUP = 20000, 15, 2
PART_TIMEOUT = 900


def blender_part(folder):
    import bpy

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    t0 = time.perf_counter()
    mesh = bpy.data.meshes.new("Shared")
    mesh.from_pydata([(0, 0, 0), (1, 0, 0), (0, 1, 0)], [], [(0, 1, 2)])
    collection = bpy.context.scene.collection
    for i in range(OBJECTS):
        collection.objects.link(bpy.data.objects.new(f"Unbound {i}", mesh))
    bpy.context.view_layer.update()
    notes = {"objects": OBJECTS, "scene_build_s": time.perf_counter() - t0,
             "bpy": bpy.app.version_string}
    scene = bpy.context.scene
    mover = bpy.data.objects["Unbound 0"]

    def frames():
        times = []
        for _ in range(WARMUP + SAMPLES):
            times.append(P.ms(scene.frame_set, scene.frame_current + 1)[0])
        return times[WARMUP:]

    def updates():
        times = []
        for _ in range(WARMUP + SAMPLES):
            mover.location.x += 0.01
            times.append(P.ms(bpy.context.view_layer.update)[0])
        return times[WARMUP:]

    stats = {"blender_frame_change_ms_20k": P.stats(frames()),
             "blender_depsgraph_update_ms_20k": P.stats(updates())}
    t0 = time.perf_counter()
    B.import_extension()
    notes["enable_s"] = time.perf_counter() - t0
    stats["handlers_frame_change_ms_20k_unbound"] = P.stats(frames())
    stats["handlers_depsgraph_update_ms_20k_unbound"] = P.stats(updates())
    for what in ("frame_change", "depsgraph_update"):
        extra = (stats[f"handlers_{what}_ms_20k_unbound"]["median"]
                 - stats[f"blender_{what}_ms_20k"]["median"])
        stats[f"handlers_{what}_extra_ms_20k_unbound"] = P.single(extra)
    notes["handlers"] = sorted(
        fn.__name__ for fn in bpy.app.handlers.frame_change_post
        + bpy.app.handlers.depsgraph_update_post if fn.__module__.startswith(B.PACKAGE))
    return {"stats": stats, "notes": notes}


def describe(n, seconds):
    return (
        f"bench handlers_blender: {n['objects']:,} unbound mesh objects; bpy {n['bpy']} "
        f"({seconds:.0f} s)",
        [f"enabling took {n['enable_s']:.2f} s; our frame/depsgraph handlers installed: "
         f"{', '.join(n['handlers']) or 'none'}"])


def run():
    return P.run_and_report(__name__, "blender", PART_TIMEOUT, describe)


if __name__ == "__main__":
    raise SystemExit(P.serve_part({"blender": blender_part}))
