"""Memory of a point-cache bake inside Blender: a morph of a 90k-vertex tube baked over 400
frames, in a fresh bpy process.

``pointcache_bake_peak_mb_90k_400``: resident-set peak growth while Bake Point Cache runs
(``logexp.morph_bake``, frames streamed to disk). Baseline of the same run,
``pointcache_inmemory_peak_mb_90k_400``: the same 400 frames made the way bakes did before
they streamed, every frame kept as float64 until the end and then written as one float32
block. The frames themselves are 400 x 90k x 3 float64 = 865 MB.
"""

import importlib
import os
import struct
import time

import numpy as np

from ..common import process as P
from ..common.meshes import tube_pair

FRAMES = 400
RING, ROWS = 256, 352  # 90,112 vertices
PART_TIMEOUT = 1800


def blender_part(folder):
    import bpy

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    B.import_extension()
    pointcache = importlib.import_module(B.PACKAGE + ".core.pointcache")
    morph_live = importlib.import_module(B.PACKAGE + ".operators.morph_live")
    source, target, faces = tube_pair(ring=RING, rows=ROWS)
    obj = B.mesh_object("Tube", source, faces, smooth=None)
    B.add_shape_key(obj, "Bend", target)
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, FRAMES
    bpy.ops.wm.save_as_mainfile(filepath=os.path.join(folder, "tube.blend"))
    s = obj.logexp_morph
    s.source_key, s.target_key = "Basis", "Bend"
    B.select_only([obj])
    t0 = time.perf_counter()
    B.op(bpy.ops.logexp.morph_bind)
    bind_s = time.perf_counter() - t0
    for frame, value in ((1, 0.0), (FRAMES, 1.0)):
        s.factor = value
        obj.keyframe_insert("logexp_morph.factor", frame=frame)
    s.frame_start, s.frame_end = 1, FRAMES
    plan = morph_live.runtime.get_plan(obj)
    n = len(source)

    def in_memory():
        """The bake before it streamed: every frame kept as float64, then one write."""
        frames = np.empty((FRAMES, n, 3))
        for i, frame in enumerate(range(1, FRAMES + 1)):
            scene.frame_set(frame)
            frames[i] = plan.evaluate(s.factor)
        with open(os.path.join(folder, "inmemory.pc2"), "wb") as fh:
            fh.write(struct.pack("<12siiffi", b"POINTCACHE2\0", 1, n, 1.0, 1.0, FRAMES))
            fh.write(np.ascontiguousarray(frames, dtype="<f4").tobytes())

    # The streamed bake first, so that memory the in-memory way frees but the allocator keeps
    # cannot hide its growth; the bake unbinds, the plan stays usable for the baseline.
    s.cache_path = "//streamed.pc2"
    t0 = time.perf_counter()
    new = P.peak_rss(lambda: B.op(bpy.ops.logexp.morph_bake, target="POINTCACHE"))
    new_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    old = P.peak_rss(in_memory)
    old_s = time.perf_counter() - t0
    written, _, _ = pointcache.read_pc2(os.path.join(folder, "streamed.pc2"))
    if written.shape != (FRAMES, n, 3):
        raise RuntimeError(f"the bake wrote {written.shape}, expected {(FRAMES, n, 3)}")
    return {"stats": {"pointcache_bake_peak_mb_90k_400": P.single(new["peak_mb"]),
                      "pointcache_bake_retained_mb_90k_400": P.single(new["retained_mb"]),
                      "pointcache_inmemory_peak_mb_90k_400": P.single(old["peak_mb"])},
            "notes": {"vertices": n, "bind_s": bind_s, "bake_s": new_s, "inmemory_s": old_s,
                      "frames_mb": FRAMES * n * 3 * 8 / 2**20, "memory": new,
                      "bpy": bpy.app.version_string}}


def describe(n, seconds):
    return (
        f"bench pointcache_blender: tube of {n['vertices']:,} vertices, {FRAMES} frames "
        f"({n['frames_mb']:.0f} MB as float64); bpy {n['bpy']} "
        f"({seconds:.0f} s)",
        [f"bind {n['bind_s']:.1f} s, streamed bake {n['bake_s']:.1f} s, in-memory way "
         f"{n['inmemory_s']:.1f} s", P.peak_note(n["memory"])])


def run():
    return P.run_and_report(__name__, "blender", PART_TIMEOUT, describe)


if __name__ == "__main__":
    raise SystemExit(P.serve_part({"blender": blender_part}))
