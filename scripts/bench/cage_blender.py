"""Cage deformation inside Blender against Blender's Mesh Deform, on the mesh (here with its
317 x 316 grid of quads) and the cage of ``bench.cage``, one fresh bpy process per deformer.

- ``meshdeform``: a Mesh Deform modifier (default precision 5) bound with
  ``object.meshdeform_bind``: ``meshdeform_bind_s_100k`` is that call plus a
  ``view_layer.update()``, median of 3 (one when the first took over a minute). A bind over 10
  minutes is stopped: the figure is then a lower bound (``meshdeform_bind_s_100k_is_lower_bound``
  = 1) and its frame is not measured.
- ``logexp``: ``logexp.cage_bind`` with method Mean Value (``cage_blender_bind_s_100k``, the
  call plus an update, median of 3); the mesh follows the cage through the depsgraph handler.

A frame, the same for both: new cage positions (``cage_pose``) into the cage mesh, its update
tag, ``view_layer.update()``, then the evaluated mesh read back; two warm-ups, then the median
of 7 (``meshdeform_frame_ms_100k``, ``cage_blender_frame_ms_100k``). Checks: Mesh Deform moved
the mesh; the live mesh is the operator's binding deformed by the last pose.
"""

import os
import time

import numpy as np

from ..common import process as P
from ..common.meshes import cage_pose, grid_quads, wavy_ellipsoid
from .cage import scene

FRAMES, WARMUP = 7, 2
BIND_REPEATS, REPEAT_BELOW = 3, 60.0  # one bind when the first took longer (seconds)
MESHDEFORM_BIND_LIMIT = 600.0
SETUP_TIMEOUT, PART_TIMEOUT = 300.0, 900.0  # scene, frames and checks; a part


def _objects(name, rings=317, segments=316):
    """The cage and the mesh inside (``rings`` x ``segments`` vertices: ``bench.scale`` asks
    for a larger one)."""
    from ..common import blender as B

    V, F, X = scene()
    if (rings, segments) != (317, 316):
        X = wavy_ellipsoid(rings, segments)
    t0 = time.perf_counter()
    obj = B.mesh_object(name, X, grid_quads(rings, segments), smooth=None)
    cage = B.mesh_object("Cage", V, F, smooth=None)
    return V, F, X, obj, cage, time.perf_counter() - t0


def _binds(bind):
    """Seconds of each ``bind()`` (which returns them): BIND_REPEATS, or one if it was slow."""
    times = []
    while len(times) < (BIND_REPEATS if not times or times[0] < REPEAT_BELOW else 1):
        times.append(bind())
    return times


def _frames(obj, cage, V, buf):
    """Per frame: new cage positions, tag, view_layer.update(), read the evaluated mesh."""
    import bpy

    from ..common import blender as B

    poses = [np.ascontiguousarray(cage_pose(V, a), np.float32).ravel()
             for a in np.linspace(0.2, 1.2, WARMUP + FRAMES)]
    position = cage.data.attributes["position"].data
    times = []
    for pose in poses:
        t0 = time.perf_counter()
        position.foreach_set("vector", pose)
        cage.data.update()
        bpy.context.view_layer.update()
        B.read_evaluated(obj, buf)
        times.append(1e3 * (time.perf_counter() - t0))
    return times[WARMUP:], poses[-1].reshape(-1, 3).astype(np.float64)


def meshdeform_part(folder, rings=317, segments=316):
    import bpy

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    V, F, X, obj, cage, build_s = _objects("Ellipsoid (Mesh Deform)", rings, segments)
    notes = {"vertices": len(X), "quads": len(obj.data.polygons), "cage_vertices": len(V),
             "cage_triangles": len(F), "bpy": bpy.app.version_string, "mesh_build_s": build_s}
    md = obj.modifiers.new("MeshDeform", "MESH_DEFORM")
    md.object = cage
    notes.update(precision=md.precision, dynamic_bind=md.use_dynamic_bind)
    bpy.context.view_layer.update()
    B.select_only([obj])

    def toggle():  # binds an unbound modifier, unbinds a bound one
        with bpy.context.temp_override(object=obj, active_object=obj):
            B.op(bpy.ops.object.meshdeform_bind, modifier=md.name)
        bpy.context.view_layer.update()

    def bind():
        if md.is_bound:
            toggle()  # the unbind is not timed
        t0 = time.perf_counter()
        toggle()
        seconds = time.perf_counter() - t0
        open(os.path.join(folder, "meshdeform_bind_done"), "w").close()
        if not md.is_bound:
            raise RuntimeError("Mesh Deform did not bind")
        return seconds

    with open(os.path.join(folder, "meshdeform_bind_started"), "w") as fh:
        fh.write(repr(time.time()))
    stats = {"meshdeform_bind_s_100k": P.stats(_binds(bind))}
    buf = np.empty(3 * len(X), dtype=np.float32)
    notes["rest_gap_after_bind"] = float(np.abs(B.read_evaluated(obj, buf).reshape(-1, 3)
                                                - X).max())
    times, _ = _frames(obj, cage, V, buf)
    stats["meshdeform_frame_ms_100k"] = P.stats(times)
    Y = buf.reshape(-1, 3).astype(np.float64)
    notes["moved"] = float(np.abs(Y - X).max())
    if not notes["moved"] > 0.05:
        raise RuntimeError(f"Mesh Deform did not move the mesh (max {notes['moved']:.3g})")
    np.save(os.path.join(folder, "meshdeform_last.npy"), Y)
    return {"stats": stats, "notes": notes}


def logexp_part(folder):
    import importlib

    import bpy

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    B.import_extension()
    V, F, X, obj, cage, build_s = _objects("Ellipsoid (LogExp cage)")
    notes = {"mesh_build_s": build_s}
    s = obj.logexp_cage
    s.cage, s.method = cage, "MVC"
    bpy.context.view_layer.update()
    B.select_only([obj])

    def bind():  # binds again when bound
        t0 = time.perf_counter()
        B.op(bpy.ops.logexp.cage_bind)
        bpy.context.view_layer.update()
        seconds = time.perf_counter() - t0
        if not s.bound:
            raise RuntimeError("logexp.cage_bind did not bind")
        return seconds

    stats = {"cage_blender_bind_s_100k": P.stats(_binds(bind))}
    buf = np.empty(3 * len(X), dtype=np.float32)
    times, last_pose = _frames(obj, cage, V, buf)
    stats["cage_blender_frame_ms_100k"] = P.stats(times)
    Y = buf.reshape(-1, 3).astype(np.float64)
    binding = importlib.import_module(B.PACKAGE + ".operators.cage_live").get_plan(obj)
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    notes["readback_error_rel"] = float(np.abs(Y - binding.evaluate(last_pose)).max()) / size
    if not notes["readback_error_rel"] < 1e-5:
        raise RuntimeError("the evaluated mesh is not the cage deformation of the last pose "
                           f"(off by {notes['readback_error_rel']:.2g} of the size)")
    notes["outside"] = int(np.count_nonzero(binding.outside))
    np.save(os.path.join(folder, "logexp_last.npy"), Y)
    return {"stats": stats, "notes": notes}


def run():
    import tempfile

    started = time.perf_counter()
    stats, notes = {}, {}
    with tempfile.TemporaryDirectory(prefix="logexp_bench_cage_blender_") as folder:
        marker, done = (os.path.join(folder, f"meshdeform_bind_{m}") for m in ("started",
                                                                              "done"))

        def bind_overran():
            return (os.path.isfile(marker) and not os.path.isfile(done)
                    and time.time() - os.path.getmtime(marker) > MESHDEFORM_BIND_LIMIT)

        md = P.run_part(__name__, "meshdeform", MESHDEFORM_BIND_LIMIT + SETUP_TIMEOUT,
                        stop=bind_overran, folder=folder)
        if md is None:
            if not os.path.isfile(marker):
                raise RuntimeError("the Mesh Deform part timed out before its bind started")
            with open(marker, encoding="utf-8") as fh:
                bound = time.time() - float(fh.read())  # at least this long: it was stopped
            stats["meshdeform_bind_s_100k"] = P.single(bound)
            stats["meshdeform_bind_s_100k_is_lower_bound"] = P.single(1.0)
            notes["meshdeform"] = {"timed_out_after_s": bound}
        else:
            stats.update(md["stats"])
            notes["meshdeform"] = md["notes"]
        ours = P.run_part(__name__, "logexp", PART_TIMEOUT, folder=folder)
        stats.update(ours["stats"])
        a, b = (os.path.join(folder, f"{k}_last.npy") for k in ("meshdeform", "logexp"))
        gap = None
        if os.path.isfile(a) and os.path.isfile(b):
            Ya, Yb = np.load(a), np.load(b)
            gap = np.linalg.norm(Ya - Yb, axis=1) / float(np.linalg.norm(np.ptp(Yb, axis=0)))
    m, o = notes["meshdeform"], ours["notes"]
    lines = [f"Mesh Deform bind stopped after {m['timed_out_after_s']:.0f} s (limit "
             f"{MESHDEFORM_BIND_LIMIT:.0f} s): a lower bound; its frame was not measured"
             if "timed_out_after_s" in m else
             f"Mesh Deform precision {m['precision']} (default), dynamic bind "
             f"{m['dynamic_bind']}; off the rest positions after its bind by "
             f"{m['rest_gap_after_bind']:.1e}; moved the mesh by up to {m['moved']:.2f}",
             f"checks: live mesh vs the operator's binding {o['readback_error_rel']:.1e} of the "
             f"size; {o['outside']} points outside the cage" + (
                 "" if gap is None else f"; Mesh Deform vs mean value at the last pose: median "
                 f"{np.median(gap):.1e}, max {gap.max():.1e} of the size")]
    head = (f"{m['vertices']:,} vertices ({m['quads']:,} quads) in a cage of "
            f"{m['cage_triangles']} triangles ({m['cage_vertices']} vertices); bpy {m['bpy']}"
            if "vertices" in m else "Mesh Deform bind stopped")
    return P.report(f"bench cage_blender: {head} ({time.perf_counter() - started:.0f} s)",
                    stats, lines)


PARTS = {"meshdeform": meshdeform_part, "logexp": logexp_part}

if __name__ == "__main__":
    raise SystemExit(P.serve_part(PARTS))
