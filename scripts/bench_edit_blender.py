"""Benchmark of Poisson editing inside Blender against Blender's Laplacian Deform modifier, on
the ~100k-vertex bar of scripts/bench_poisson.py.

    .venv/bin/python scripts/bench_edit_blender.py [--evaluations 7] [--json out.json]

``run()`` starts a fresh interpreter with the ``bpy`` module (``--part blender``), which builds
the bar (``bench_poisson.box_bar``: 1 x 1 x 8 along x, anchor x <= 2 % of the length, handle
x >= 98 %, the same groups as the core benchmark) twice as mesh objects, each with its own
Empty at the handle end:

- Blender's Laplacian Deform: a Hook modifier on the handle group driven by the Empty, then
  Laplacian Deform on the anchor + handle group (Repeat 1, the default), bound with
  ``object.laplaciandeform_bind`` at rest;
- LogExp Edit: ``logexp.edit_bind`` with the anchor group and one handle (the group, the Empty),
  blend Log-Exp; the mesh follows the Empty through the extension's depsgraph handler.

An evaluation is: move the Empty to a new pose (the bar's end turned about z and carried to
where an arc of the bar puts it, a different angle each time, 10..80 deg), ``view_layer.update()``,
then read the evaluated mesh (``to_mesh`` + ``foreach_get`` of "position" + ``to_mesh_clear``).
Two warm-up evaluations, then the median over ``--evaluations`` (>= 5):

- ``laplacian_deform_ms_100k``: the Laplacian Deform object's evaluation;
- ``edit_blender_update_ms_100k``: LogExp Edit's live update (handler: blend + solve + write of
  the result shape key; then the evaluated mesh);

and with the Empty at a 90 deg bend, the 95th percentile of the per-face stretch ``|log S|``
(``core.poisson.face_distortion``) of each evaluated mesh: ``edit_stretch_p95`` and
``laplacian_deform_stretch_p95`` (a true bend of this bar needs about +-0.1: its half width over
the bend radius). Also the binds, the medians of the stretch and the fastest evaluation.
The machine is shared (two cores): medians, with the fastest beside.
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

SCRIPTS_DIR = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(SCRIPTS_DIR)
PACKAGE = "logexp_deform"
EVALUATIONS = 7
WARMUP = 2
BEND_DEG = 90.0
PART_TIMEOUT = 1200  # seconds

GOALS = {
    "edit_stretch_p95": ("<", "laplacian_deform_stretch_p95"),
}
BASELINES = {
    "edit_blender_update_ms_100k": ["laplacian_deform_ms_100k"],
    "edit_stretch_p95": ["laplacian_deform_stretch_p95"],
}


# ============================================================================ Blender side

def _mesh_object(bpy, name, V, F, groups):
    """A triangle-mesh object from numpy arrays, linked to the scene, with vertex groups."""
    n, m = len(V), len(F)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", V.astype(np.float32).ravel())
    mesh.loops.add(3 * m)
    mesh.loops.foreach_set("vertex_index", F.astype(np.int32).ravel())
    mesh.polygons.add(m)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    for group, indices in groups.items():
        vg = obj.vertex_groups.new(name=group)
        vg.add(indices.tolist(), 1.0, "REPLACE")
    return obj


def _select(bpy, obj):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def _positions(bpy, obj, buf):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    mesh.attributes["position"].data.foreach_get("vector", buf)
    obj_eval.to_mesh_clear()


def _pose(bench_poisson, empty, rest_matrix, length, degrees):
    """Put the Empty where the bend map of ``degrees`` carries its rest matrix."""
    from mathutils import Matrix

    M = bench_poisson.bend(length, degrees)
    empty.matrix_world = Matrix((M @ rest_matrix).tolist())
    return M


def _timed_evaluations(bpy, bench_poisson, obj, empty, rest_matrix, length, angles, buf):
    """Per angle: move the Empty, view_layer.update(), read the evaluated mesh; ms each."""
    times = []
    for deg in angles:
        t0 = time.perf_counter()
        _pose(bench_poisson, empty, rest_matrix, length, deg)
        bpy.context.view_layer.update()
        _positions(bpy, obj, buf)
        times.append(1e3 * (time.perf_counter() - t0))
    return times


def _stats(samples):
    a = np.asarray(samples, dtype=float)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": int(a.size)}


def blender_part(evaluations=EVALUATIONS):
    """In a fresh process with bpy: Laplacian Deform + Hook, then the live edit, same bar."""
    import importlib

    import bpy

    sys.path.insert(0, SCRIPTS_DIR)
    import bench_poisson  # the mesh generator and the bend map of the core benchmark
    sys.path.insert(0, REPO_ROOT)
    from scripts.common.blender import import_extension

    bpy.ops.wm.read_homefile(use_empty=True)
    import_extension()
    poisson = importlib.import_module(PACKAGE + ".core.poisson")

    t0 = time.perf_counter()
    V, F = bench_poisson.box_bar()
    length = float(V[:, 0].max())
    x = V[:, 0]
    anchor = np.flatnonzero(x <= 0.02 * length + 1e-9)
    handle = np.flatnonzero(x >= 0.98 * length - 1e-9)
    groups = {"Anchor": anchor, "Handle": handle,
              "Anchor+Handle": np.union1d(anchor, handle)}
    lap_obj = _mesh_object(bpy, "Bar (Laplacian Deform)", V, F, groups)
    edit_obj = _mesh_object(bpy, "Bar (LogExp Edit)", V, F, groups)
    rest = np.empty(3 * len(V), dtype=np.float32)
    edit_obj.data.attributes["position"].data.foreach_get("vector", rest)
    rest = rest.reshape(-1, 3).astype(np.float64)
    notes = {"vertices": len(V), "triangles": len(F), "anchor": len(anchor),
             "handle": len(handle), "mesh_build_s": time.perf_counter() - t0,
             "bpy": bpy.app.version_string}
    rest_matrix = np.eye(4)
    rest_matrix[:3, 3] = (length, 0.0, 0.0)
    empties = {}
    for key in ("laplacian", "edit"):
        empty = bpy.data.objects.new(f"Empty ({key})", None)
        bpy.context.scene.collection.objects.link(empty)
        empty.location = (length, 0.0, 0.0)
        empties[key] = empty
    bpy.context.view_layer.update()
    stats = {}

    # ---- Blender's Laplacian Deform, the handle moved by a Hook
    empty = empties["laplacian"]
    hook = lap_obj.modifiers.new("Hook", "HOOK")
    hook.object = empty
    hook.vertex_group = "Handle"
    hook.matrix_inverse = empty.matrix_world.inverted() @ lap_obj.matrix_world
    lap = lap_obj.modifiers.new("LaplacianDeform", "LAPLACIANDEFORM")
    lap.vertex_group = "Anchor+Handle"
    _select(bpy, lap_obj)
    t0 = time.perf_counter()
    with bpy.context.temp_override(object=lap_obj, active_object=lap_obj):
        ret = bpy.ops.object.laplaciandeform_bind(modifier=lap.name)
    bpy.context.view_layer.update()  # the bind is done by the next evaluation
    stats["laplacian_deform_bind_s_100k"] = _stats([time.perf_counter() - t0])
    if ret != {"FINISHED"} or not lap.is_bind:
        raise RuntimeError(f"laplaciandeform_bind returned {ret}, is_bind={lap.is_bind}")
    notes["laplacian_repeat"] = lap.iterations
    buf = np.empty(3 * len(V), dtype=np.float32)
    angles = np.linspace(10.0, 80.0, WARMUP + evaluations)
    times = _timed_evaluations(bpy, bench_poisson, lap_obj, empty, rest_matrix, length,
                               angles, buf)
    M = bench_poisson.bend(length, angles[-1])
    want = rest[handle] @ M[:3, :3].T + M[:3, 3]
    got = buf.reshape(-1, 3)
    notes["laplacian_handle_error"] = float(np.abs(got[handle] - want).max())
    # Laplacian Deform holds its anchors in the least-squares sense (not exactly): it only
    # has to have followed the hook, which moved the handle by metres.
    if not notes["laplacian_handle_error"] < 0.01 * length:
        raise RuntimeError("Laplacian Deform did not follow the hook "
                           f"(handle off by {notes['laplacian_handle_error']:.3g})")
    stats["laplacian_deform_ms_100k"] = _stats(times[WARMUP:])
    _pose(bench_poisson, empty, rest_matrix, length, BEND_DEG)
    bpy.context.view_layer.update()
    _positions(bpy, lap_obj, buf)
    lap_bend = buf.reshape(-1, 3).astype(np.float64)
    # Laplacian Deform keeps no state between evaluations, so the 90 deg bend straight from
    # rest gives the same shape (recorded, as a check of that).
    _pose(bench_poisson, empty, rest_matrix, length, 0.0)
    bpy.context.view_layer.update()
    _pose(bench_poisson, empty, rest_matrix, length, BEND_DEG)
    bpy.context.view_layer.update()
    _positions(bpy, lap_obj, buf)
    notes["laplacian_history_gap"] = float(np.abs(buf.reshape(-1, 3) - lap_bend).max())
    # Leave the Laplacian object alone from here: hidden, its Empty at rest.
    _pose(bench_poisson, empty, rest_matrix, length, 0.0)
    lap_obj.hide_viewport = True
    bpy.context.view_layer.update()

    # ---- LogExp Edit, live through the depsgraph handler
    empty = empties["edit"]
    s = edit_obj.logexp_edit
    s.anchor_group = "Anchor"
    item = s.handles.add()
    item.vertex_group = "Handle"
    item.control = empty
    _select(bpy, edit_obj)
    t0 = time.perf_counter()
    ret = bpy.ops.logexp.edit_bind()
    bpy.context.view_layer.update()
    stats["edit_blender_bind_s_100k"] = _stats([time.perf_counter() - t0])
    if ret != {"FINISHED"}:
        raise RuntimeError(f"logexp.edit_bind returned {ret}")
    times = _timed_evaluations(bpy, bench_poisson, edit_obj, empty, rest_matrix, length,
                               angles, buf)
    # The evaluated mesh must be the core's solve for the last pose, or the timing is void.
    plan = poisson.bind(rest, F, anchor, [handle])
    expected = plan.evaluate(bench_poisson.bend(length, angles[-1])[None])
    notes["edit_readback_error"] = float(np.abs(buf.reshape(-1, 3) - expected).max())
    if not notes["edit_readback_error"] < 1e-4 * length:
        raise RuntimeError("the evaluated mesh is not the edit of the last pose (off by "
                           f"{notes['edit_readback_error']:.3g}): the handler did not run")
    stats["edit_blender_update_ms_100k"] = _stats(times[WARMUP:])
    _pose(bench_poisson, empty, rest_matrix, length, BEND_DEG)
    bpy.context.view_layer.update()
    _positions(bpy, edit_obj, buf)
    edit_bend = buf.reshape(-1, 3).astype(np.float64)

    for key, X in (("edit", edit_bend), ("laplacian_deform", lap_bend)):
        stretch = poisson.face_distortion(rest, F, X).stretch
        finite = stretch[np.isfinite(stretch)]
        notes[f"{key}_flipped_faces"] = int(stretch.size - finite.size)
        stats[f"{key}_stretch_p95"] = {"median": float(np.percentile(finite, 95)), "n": 1}
        stats[f"{key}_stretch_median"] = {"median": float(np.median(finite)), "n": 1}
        stats[f"{key}_stretch_max"] = {"median": float(finite.max()), "n": 1}
    notes["bend_stretch_floor"] = 0.5 * float(np.ptp(V[:, 1])) / (length / math.radians(BEND_DEG))
    return stats, notes


# ============================================================================ driver side

def _run_part(evaluations):
    with tempfile.TemporaryDirectory(prefix="logexp_bench_edit_") as tmp:
        answer = os.path.join(tmp, "answer.json")
        env = dict(os.environ, BLENDER_USER_RESOURCES=tmp)  # no user preferences or add-ons
        env.pop("PYTHONSTARTUP", None)
        cmd = [sys.executable, os.path.abspath(__file__), "--part", "blender", "--answer",
               answer, "--evaluations", str(evaluations)]
        proc = subprocess.run(cmd, cwd=tmp, env=env, stdin=subprocess.DEVNULL, check=False,
                              capture_output=True, text=True, timeout=PART_TIMEOUT)
        if proc.returncode != 0 or not os.path.isfile(answer):
            raise RuntimeError(f"bench_edit_blender --part blender failed (exit "
                               f"{proc.returncode}):\n{proc.stdout[-3000:]}\n"
                               f"{proc.stderr[-6000:]}")
        with open(answer, encoding="utf-8") as fh:
            return json.load(fh)


def run(evaluations=EVALUATIONS, verbose=True):
    """Measure in a bpy subprocess, print a table (when ``verbose``), return the metrics."""
    started = time.perf_counter()
    answer = _run_part(max(5, int(evaluations)))
    stats, notes = answer["stats"], answer["notes"]
    if verbose:
        print(f"bench_edit_blender: bar of {notes['vertices']:,} vertices, "
              f"{notes['triangles']:,} triangles; anchor {notes['anchor']}, handle "
              f"{notes['handle']} vertices; bpy {notes['bpy']} "
              f"({time.perf_counter() - started:.0f} s)")
        print(f"  {'metric':34s} {'median':>10s} {'min':>10s} {'max':>10s} {'n':>3s}")
        for name, s in stats.items():
            lo = f"{s['min']:10.4g}" if "min" in s else f"{'':10s}"
            hi = f"{s['max']:10.4g}" if "max" in s else f"{'':10s}"
            print(f"  {name:34s} {s['median']:10.4g} {lo} {hi} {s['n']:3d}")
        print(f"  Laplacian Deform Repeat {notes['laplacian_repeat']}; stretch |log S| at a "
              f"{BEND_DEG:g} deg bend (a true bend of this bar: about "
              f"±{notes['bend_stretch_floor']:.3f}); flipped faces: edit "
              f"{notes['edit_flipped_faces']}, Laplacian Deform "
              f"{notes['laplacian_deform_flipped_faces']}")
        print(f"  checks: edit read-back vs core {notes['edit_readback_error']:.1e}, Laplacian "
              f"handle vs hook {notes['laplacian_handle_error']:.1e}, Laplacian 90 deg after a "
              f"sweep vs from rest {notes['laplacian_history_gap']:.1e}")
    return {name: s["median"] for name, s in stats.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--evaluations", type=int, default=EVALUATIONS)
    parser.add_argument("--json", help="also write the metrics to this file")
    parser.add_argument("--part", choices=("blender",), help=argparse.SUPPRESS)
    parser.add_argument("--answer", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.part:
        stats, notes = blender_part(max(5, args.evaluations))
        with open(args.answer, "w", encoding="utf-8") as fh:
            json.dump({"stats": stats, "notes": notes}, fh)
        return 0
    metrics = run(evaluations=args.evaluations)
    print(json.dumps(metrics, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(metrics, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
