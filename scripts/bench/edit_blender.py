"""Poisson editing inside Blender against Blender's Laplacian Deform, on the bar of
``bench.poisson`` (the same anchor and handle groups), in a fresh bpy process.

Two objects, each with its own Empty at the handle end: Laplacian Deform on "Anchor+Handle"
after a Hook on "Handle" (Repeat 1, bound at rest), and LogExp Edit (``logexp.edit_bind``,
blend Log-Exp, live through the depsgraph handler). An evaluation moves the Empty to a new
bend (10..80 deg), runs ``view_layer.update()`` and reads the evaluated mesh; two warm-ups,
then the median of 7: ``laplacian_deform_ms_100k`` and ``edit_blender_update_ms_100k``. With
the Empty at a 90 deg bend, the per-face stretch ``|log S|`` of each result
(``edit_stretch_p95`` against ``laplacian_deform_stretch_p95``; a true bend of this bar needs
about its half width over the bend radius). Then the ARAP mode, live as a drag makes it: the
Empty moved 1 deg per update from 45 deg, each update continuing from the last, at the default
live iterations and at 1 (``edit_blender_arap_live_ms_100k``, ``..._live1_ms_100k``).
"""

import math
import time

import numpy as np

from ..common import process as P
from ..common.meshes import bend_map
from .poisson import bar_groups

EVALUATIONS, WARMUP, BEND_DEG = 7, 2, 90.0
DRAG_FROM = 45.0  # the ARAP drag's first bend, degrees
PART_TIMEOUT = 1200


def blender_part(folder, cells=54, evaluations=EVALUATIONS):
    """Both deformers on the bar of ``cells`` edges per width (``bench.scale``: a larger bar,
    fewer evaluations)."""
    import importlib

    import bpy
    from mathutils import Matrix

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    B.import_extension()
    poisson = importlib.import_module(B.PACKAGE + ".core.poisson")
    edit_live = importlib.import_module(B.PACKAGE + ".operators.edit_live")
    mesh = importlib.import_module(B.PACKAGE + ".core.mesh")
    t0 = time.perf_counter()
    V, F, length, anchor, handle = bar_groups(cells)
    groups = {"Anchor": anchor, "Handle": handle, "Anchor+Handle": np.union1d(anchor, handle)}
    lap_obj, edit_obj = (B.mesh_object(f"Bar ({name})", V, F, groups=groups, smooth=None)
                         for name in ("Laplacian Deform", "LogExp Edit"))
    rest = B.rest(edit_obj.data)
    notes = {"vertices": len(V), "triangles": len(F), "anchor": len(anchor),
             "handle": len(handle), "mesh_build_s": time.perf_counter() - t0,
             "bpy": bpy.app.version_string}
    rest_matrix = np.eye(4)
    rest_matrix[:3, 3] = (length, 0.0, 0.0)
    empties = {}
    for key in ("laplacian", "edit"):
        empties[key] = bpy.data.objects.new(f"Empty ({key})", None)
        bpy.context.scene.collection.objects.link(empties[key])
        empties[key].location = (length, 0.0, 0.0)
    bpy.context.view_layer.update()
    buf = np.empty(3 * len(V), dtype=np.float32)
    angles = np.linspace(10.0, 80.0, WARMUP + evaluations)

    def evaluation(empty, obj, degrees):
        """The Empty where the bend carries its rest matrix, update, read ``obj`` into buf."""
        empty.matrix_world = Matrix((bend_map(length, degrees) @ rest_matrix).tolist())
        bpy.context.view_layer.update()
        B.read_evaluated(obj, buf)

    def pose(empty, obj, degrees):
        evaluation(empty, obj, degrees)
        return buf.reshape(-1, 3).astype(np.float64)

    def sweep(empty, obj):
        return [P.ms(evaluation, empty, obj, deg)[0] for deg in angles][WARMUP:]

    stats = {}
    empty = empties["laplacian"]  # ---- Blender's Laplacian Deform, moved by a Hook
    hook = lap_obj.modifiers.new("Hook", "HOOK")
    hook.object, hook.vertex_group = empty, "Handle"
    hook.matrix_inverse = empty.matrix_world.inverted() @ lap_obj.matrix_world
    lap = lap_obj.modifiers.new("LaplacianDeform", "LAPLACIANDEFORM")
    lap.vertex_group = "Anchor+Handle"
    B.select_only([lap_obj])
    t0 = time.perf_counter()
    with bpy.context.temp_override(object=lap_obj, active_object=lap_obj):
        B.op(bpy.ops.object.laplaciandeform_bind, modifier=lap.name)
    bpy.context.view_layer.update()  # the bind is done by the next evaluation
    stats["laplacian_deform_bind_s_100k"] = P.stats([time.perf_counter() - t0])
    if not lap.is_bind:
        raise RuntimeError("Laplacian Deform did not bind")
    notes["laplacian_repeat"] = lap.iterations
    times = sweep(empty, lap_obj)
    M = bend_map(length, angles[-1])
    got = buf.reshape(-1, 3)
    notes["laplacian_handle_error"] = float(np.abs(got[handle] - rest[handle] @ M[:3, :3].T
                                                   - M[:3, 3]).max())
    # It holds its anchors in the least-squares sense: it only has to follow the hook.
    if not notes["laplacian_handle_error"] < 0.01 * length:
        raise RuntimeError("Laplacian Deform did not follow the hook "
                           f"(handle off by {notes['laplacian_handle_error']:.3g})")
    stats["laplacian_deform_ms_100k"] = P.stats(times)
    lap_bend = pose(empty, lap_obj, BEND_DEG)
    pose(empty, lap_obj, 0.0)  # it keeps no state: the bend straight from rest is the same
    notes["laplacian_history_gap"] = float(np.abs(pose(empty, lap_obj, BEND_DEG)
                                                  - lap_bend).max())
    empty.matrix_world = Matrix(rest_matrix.tolist())
    lap_obj.hide_viewport = True
    bpy.context.view_layer.update()

    empty = empties["edit"]  # ---- LogExp Edit, live through the depsgraph handler
    s = edit_obj.logexp_edit
    s.mode = "HARMONIC"  # the figure's meaning since it was first measured; ARAP: bench.poisson
    s.anchor_group = "Anchor"
    item = s.handles.add()
    item.vertex_group, item.control = "Handle", empty
    B.select_only([edit_obj])
    t0 = time.perf_counter()
    B.op(bpy.ops.logexp.edit_bind)
    bpy.context.view_layer.update()
    stats["edit_blender_bind_s_100k"] = P.stats([time.perf_counter() - t0])
    times = sweep(empty, edit_obj)
    expected = poisson.bind(rest, F, anchor, [handle], mode="harmonic").evaluate(
        bend_map(length, angles[-1])[None])
    notes["edit_readback_error"] = float(np.abs(buf.reshape(-1, 3) - expected).max())
    if not notes["edit_readback_error"] < 1e-4 * length:
        raise RuntimeError("the evaluated mesh is not the edit of the last pose (off by "
                           f"{notes['edit_readback_error']:.3g}): the handler did not run")
    stats["edit_blender_update_ms_100k"] = P.stats(times)
    edit_bend = pose(empty, edit_obj, BEND_DEG)

    # ARAP mode, live: a drag of 1 deg per update, each update continuing from the last,
    # at the default live iterations and at 1.
    s.mode = "ARAP"
    pose(empty, edit_obj, DRAG_FROM)
    for key, iterations in (("edit_blender_arap_live_ms_100k", s.live_iterations),
                            ("edit_blender_arap_live1_ms_100k", 1)):
        s.live_iterations = iterations
        start = DRAG_FROM if iterations != 1 else DRAG_FROM + WARMUP + EVALUATIONS
        drag = start + 1.0 + np.arange(WARMUP + EVALUATIONS)
        stats[key] = P.stats([P.ms(evaluation, empty, edit_obj, deg)[0]
                              for deg in drag][WARMUP:])
        notes[key.replace("_ms_100k", "_quality")] = edit_live.runtime.quality(edit_obj)

    for key, X in (("edit", edit_bend), ("laplacian_deform", lap_bend)):
        stretch = mesh.face_distortion(rest, X, F).stretch
        finite = stretch[np.isfinite(stretch)]
        notes[f"{key}_flipped_faces"] = int(stretch.size - finite.size)
        stats[f"{key}_stretch_p95"] = P.single(np.percentile(finite, 95))
        stats[f"{key}_stretch_median"] = P.single(np.median(finite))
        stats[f"{key}_stretch_max"] = P.single(finite.max())
    notes["bend_stretch_floor"] = 0.5 * float(np.ptp(V[:, 1])) / (length / math.radians(BEND_DEG))
    return {"stats": stats, "notes": notes}


def describe(n, seconds):
    return (
        f"bench edit_blender: bar of {n['vertices']:,} vertices, {n['triangles']:,} triangles; "
        f"anchor {n['anchor']}, handle {n['handle']} vertices; bpy {n['bpy']} "
        f"({seconds:.0f} s)",
        [(f"Laplacian Deform Repeat {n['laplacian_repeat']}; stretch |log S| at a "
          f"{BEND_DEG:g} deg bend (a true bend of this bar: about "
          f"±{n['bend_stretch_floor']:.3f}); flipped faces: edit {n['edit_flipped_faces']}, "
          f"Laplacian Deform {n['laplacian_deform_flipped_faces']}"),
         (f"ARAP live drag of 1 deg per update: shown as \"{n['edit_blender_arap_live_quality']}"
          f"\" and \"{n['edit_blender_arap_live1_quality']}\""),
         (f"checks: edit read-back vs core {n['edit_readback_error']:.1e}, Laplacian handle "
          f"vs hook {n['laplacian_handle_error']:.1e}, Laplacian 90 deg after a sweep vs from "
          f"rest {n['laplacian_history_gap']:.1e}")])


def run():
    return P.run_and_report(__name__, "blender", PART_TIMEOUT, describe)


if __name__ == "__main__":
    raise SystemExit(P.serve_part({"blender": blender_part}))
