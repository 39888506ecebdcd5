"""Benchmark of cage deformation inside Blender against Blender's Mesh Deform modifier, on the
~100k-vertex mesh and the 480-triangle cage of scripts/bench_cage.py.

    .venv/bin/python scripts/bench_cage_blender.py [--frames 7] [--json out.json]

``run()`` measures in two fresh interpreters with the ``bpy`` module, one per deformer, each
building the scene of the core benchmark as Blender objects: the wavy ellipsoid
(``bench_cage.ellipsoid_mesh``, 100,172 vertices, here with its 317 x 316 grid of quads) and
the box cage (``bench_cage.box_cage``, 242 vertices, 480 triangles), both at the origin.

- ``--part meshdeform``: a Mesh Deform modifier on the mesh, the cage as its object, precision
  left at its default (5), bound with ``object.meshdeform_bind`` (context override on the
  mesh): ``meshdeform_bind_s_100k`` is that call (Blender binds inside it) plus a
  ``view_layer.update()``, the median of BIND_REPEATS (3) binds (the operator unbinds a bound
  modifier; that is not timed). A bind that takes longer than MESHDEFORM_BIND_LIMIT (10 minutes) is
  stopped: the figure is then a lower bound (``meshdeform_bind_s_100k_is_lower_bound`` = 1)
  and the frame is not measured.
- ``--part logexp``: ``logexp.cage_bind`` with method Mean Value (``cage_blender_bind_s_100k``,
  the call plus a ``view_layer.update()``, median of 3: the operator binds a bound mesh again);
  the mesh then follows the cage through the extension's depsgraph handler.

A frame, the same for both: write new cage vertex positions (``bench_cage.pose``, a twist and a
bend of a different amount each frame, into the cage mesh's "position" attribute), tag the
mesh (``Mesh.update()``), ``view_layer.update()``, then read the evaluated mesh (``to_mesh`` +
``foreach_get`` of "position" + ``to_mesh_clear``). Two warm-up frames, then the median over
``--frames`` (>= 5): ``meshdeform_frame_ms_100k`` and ``cage_blender_frame_ms_100k``. The
machine is shared (two cores): medians, with the fastest and slowest beside.

Checks: Mesh Deform is bound and moved the mesh; the live mesh after the last frame is the
operator's own binding deformed by the evaluated cage (``cage_live.get_binding``); and, as a
note, how far the harmonic (Mesh Deform) and mean value results lie apart for the last pose.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

SCRIPTS_DIR = os.path.dirname(os.path.abspath(__file__))
REPO_ROOT = os.path.dirname(SCRIPTS_DIR)
PACKAGE = "logexp_deform"
FRAMES = 7
WARMUP = 2
BIND_REPEATS = 3  # binds per deformer (median); one when the first took over REPEAT_BELOW s
REPEAT_BELOW = 60.0
MESHDEFORM_BIND_LIMIT = 600.0  # seconds: a longer bind is stopped and reported as a bound
SETUP_TIMEOUT = 300.0  # seconds for a part's scene building, frames and checks, on top
PART_TIMEOUT = 900.0


# ============================================================================ Blender side

def _scene_arrays():
    sys.path.insert(0, SCRIPTS_DIR)
    import bench_cage  # the generators of the core benchmark

    X = bench_cage.ellipsoid_mesh()
    V, F = bench_cage.box_cage()
    rings, segments = bench_cage.RINGS, bench_cage.SEGMENTS
    i = np.arange(rings - 1)[:, None]
    j = np.arange(segments)[None, :]
    a = i * segments + j
    b = i * segments + (j + 1) % segments
    quads = np.stack([a, b, b + segments, a + segments], axis=-1).reshape(-1, 4)
    return bench_cage, X, quads, V, F


def _mesh_object(bpy, name, V, polys):
    """A mesh object from numpy arrays (polygons of one size), linked to the scene."""
    n, (m, k) = len(V), polys.shape
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", np.ascontiguousarray(V, np.float32).ravel())
    mesh.loops.add(k * m)
    mesh.loops.foreach_set("vertex_index", np.ascontiguousarray(polys, np.int32).ravel())
    mesh.polygons.add(m)
    mesh.polygons.foreach_set("loop_start", np.arange(0, k * m, k, dtype=np.int32))
    mesh.update(calc_edges=True)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def _select(bpy, obj):
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj


def _read(bpy, obj, buf):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    obj_eval = obj.evaluated_get(depsgraph)
    mesh = obj_eval.to_mesh()
    mesh.attributes["position"].data.foreach_get("vector", buf)
    obj_eval.to_mesh_clear()


def _frames(bpy, bench_cage, obj, cage, V, count, buf):
    """Per frame: new cage positions, tag, view_layer.update(), read the evaluated mesh."""
    amounts = np.linspace(0.2, 1.2, WARMUP + count)
    poses = [np.ascontiguousarray(bench_cage.pose(V, a), np.float32).ravel() for a in amounts]
    position = cage.data.attributes["position"].data
    times = []
    for pose in poses:
        t0 = time.perf_counter()
        position.foreach_set("vector", pose)
        cage.data.update()
        bpy.context.view_layer.update()
        _read(bpy, obj, buf)
        times.append(1e3 * (time.perf_counter() - t0))
    return times[WARMUP:], poses[-1].reshape(-1, 3).astype(np.float64)


def _stats(samples):
    a = np.asarray(samples, dtype=float)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": int(a.size)}


def meshdeform_part(frames, folder):
    """Mesh Deform at its default precision: bind, then frames (in a fresh bpy process)."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    bench_cage, X, quads, V, F = _scene_arrays()
    t0 = time.perf_counter()
    obj = _mesh_object(bpy, "Ellipsoid (Mesh Deform)", X, quads)
    cage = _mesh_object(bpy, "Cage", V, F)
    notes = {"vertices": len(X), "quads": len(quads), "cage_vertices": len(V),
             "cage_triangles": len(F), "bpy": bpy.app.version_string,
             "mesh_build_s": time.perf_counter() - t0}
    md = obj.modifiers.new("MeshDeform", "MESH_DEFORM")
    md.object = cage
    notes["precision"] = md.precision
    notes["dynamic_bind"] = md.use_dynamic_bind
    bpy.context.view_layer.update()
    _select(bpy, obj)
    with open(os.path.join(folder, "meshdeform_bind_started"), "w") as fh:
        fh.write(repr(time.time()))

    def toggle():  # binds an unbound modifier, unbinds a bound one
        with bpy.context.temp_override(object=obj, active_object=obj):
            ret = bpy.ops.object.meshdeform_bind(modifier=md.name)
        bpy.context.view_layer.update()
        if ret != {"FINISHED"}:
            raise RuntimeError(f"meshdeform_bind returned {ret}")

    binds = []
    while len(binds) < (BIND_REPEATS if not binds or binds[0] < REPEAT_BELOW else 1):
        if md.is_bound:
            toggle()
        t0 = time.perf_counter()
        toggle()
        binds.append(time.perf_counter() - t0)
        if len(binds) == 1:
            with open(os.path.join(folder, "meshdeform_bind_done"), "w") as fh:
                fh.write(repr(time.time()))
        if not md.is_bound:
            raise RuntimeError("Mesh Deform did not bind")
    stats = {"meshdeform_bind_s_100k": _stats(binds)}
    buf = np.empty(3 * len(X), dtype=np.float32)
    _read(bpy, obj, buf)
    notes["rest_gap_after_bind"] = float(np.abs(buf.reshape(-1, 3) - X).max())
    times, _ = _frames(bpy, bench_cage, obj, cage, V, frames, buf)
    stats["meshdeform_frame_ms_100k"] = _stats(times)
    Y = buf.reshape(-1, 3).astype(np.float64)
    notes["moved"] = float(np.abs(Y - X).max())
    if not notes["moved"] > 0.05:
        raise RuntimeError(f"Mesh Deform did not move the mesh (max {notes['moved']:.3g})")
    np.save(os.path.join(folder, "meshdeform_last.npy"), Y)
    return stats, notes


def logexp_part(frames, folder):
    """The extension's live cage deformation (mean value): bind, then frames."""
    import importlib

    import bpy

    sys.path.insert(0, SCRIPTS_DIR)
    sys.path.insert(0, REPO_ROOT)
    from scripts.common.blender import import_extension

    bpy.ops.wm.read_homefile(use_empty=True)
    import_extension()
    cage_live = importlib.import_module(PACKAGE + ".operators.cage_live")
    bench_cage, X, quads, V, F = _scene_arrays()
    t0 = time.perf_counter()
    obj = _mesh_object(bpy, "Ellipsoid (LogExp cage)", X, quads)
    cage = _mesh_object(bpy, "Cage", V, F)
    notes = {"mesh_build_s": time.perf_counter() - t0}
    s = obj.logexp_cage
    s.cage = cage
    s.method = "MVC"
    bpy.context.view_layer.update()
    _select(bpy, obj)
    binds = []
    while len(binds) < (BIND_REPEATS if not binds or binds[0] < REPEAT_BELOW else 1):
        t0 = time.perf_counter()
        ret = bpy.ops.logexp.cage_bind()  # binds again when bound
        bpy.context.view_layer.update()
        binds.append(time.perf_counter() - t0)
        if ret != {"FINISHED"} or not s.bound:
            raise RuntimeError(f"logexp.cage_bind returned {ret}, bound={s.bound}")
    stats = {"cage_blender_bind_s_100k": _stats(binds)}
    buf = np.empty(3 * len(X), dtype=np.float32)
    times, last_pose = _frames(bpy, bench_cage, obj, cage, V, frames, buf)
    stats["cage_blender_frame_ms_100k"] = _stats(times)
    Y = buf.reshape(-1, 3).astype(np.float64)
    # The evaluated mesh must be the binding deformed by the last pose, or the timing is void.
    binding = cage_live.get_binding(obj)
    want = binding.evaluate(last_pose)
    size = float(np.linalg.norm(np.ptp(X, axis=0)))
    notes["readback_error_rel"] = float(np.abs(Y - want).max()) / size
    if not notes["readback_error_rel"] < 1e-5:
        raise RuntimeError("the evaluated mesh is not the cage deformation of the last pose "
                           f"(off by {notes['readback_error_rel']:.2g} of the size): the "
                           "handler did not run")
    notes["outside"] = int(np.count_nonzero(binding.outside))
    np.save(os.path.join(folder, "logexp_last.npy"), Y)
    return stats, notes


# ============================================================================ driver side

def _run_part(part, frames, folder, timeout, bind_limit=None):
    """Run one part in a fresh interpreter; returns its answer, or None when it was stopped:
    after ``timeout`` seconds, or (with ``bind_limit``) when its bind ran longer than that."""
    answer = os.path.join(folder, f"{part}.json")
    started_marker = os.path.join(folder, f"{part}_bind_started")
    done_marker = os.path.join(folder, f"{part}_bind_done")
    env = dict(os.environ, BLENDER_USER_RESOURCES=folder)  # no user preferences or add-ons
    env.pop("PYTHONSTARTUP", None)
    cmd = [sys.executable, os.path.abspath(__file__), "--part", part, "--answer", answer,
           "--frames", str(frames), "--folder", folder]
    log_path = os.path.join(folder, f"{part}.log")
    with open(log_path, "w+", encoding="utf-8", errors="replace") as log:
        proc = subprocess.Popen(cmd, cwd=folder, env=env, stdin=subprocess.DEVNULL,
                                stdout=log, stderr=subprocess.STDOUT)
        t0 = time.perf_counter()
        stopped = False
        try:
            while proc.poll() is None:
                time.sleep(0.5)
                over_time = time.perf_counter() - t0 > timeout
                over_bind = (bind_limit is not None and os.path.isfile(started_marker)
                             and not os.path.isfile(done_marker)
                             and time.time() - os.path.getmtime(started_marker) > bind_limit)
                if over_time or over_bind:
                    proc.kill()
                    proc.wait()
                    stopped = True
        except BaseException:
            proc.kill()
            proc.wait()
            raise
        if stopped:
            return None
        log.seek(0)
        output = log.read()
    if proc.returncode != 0 or not os.path.isfile(answer):
        raise RuntimeError(f"bench_cage_blender --part {part} failed (exit {proc.returncode}):"
                           f"\n{output[-6000:]}")
    with open(answer, encoding="utf-8") as fh:
        return json.load(fh)


def run(frames=FRAMES, verbose=True):
    """Measure both deformers (each in a bpy subprocess), print a table, return the metrics."""
    started = time.perf_counter()
    frames = max(5, int(frames))
    stats, notes = {}, {}
    with tempfile.TemporaryDirectory(prefix="logexp_bench_cage_blender_") as folder:
        t0 = time.perf_counter()
        md = _run_part("meshdeform", frames, folder, MESHDEFORM_BIND_LIMIT + SETUP_TIMEOUT,
                       bind_limit=MESHDEFORM_BIND_LIMIT)
        notes["meshdeform_part_s"] = time.perf_counter() - t0
        if md is None:
            marker = os.path.join(folder, "meshdeform_bind_started")
            if not os.path.isfile(marker):
                raise RuntimeError("the Mesh Deform part timed out before its bind started")
            with open(marker, encoding="utf-8") as fh:
                bound = time.time() - float(fh.read())  # at least this long: it was stopped
            stats["meshdeform_bind_s_100k"] = {"median": bound, "n": 1}
            stats["meshdeform_bind_s_100k_is_lower_bound"] = {"median": 1.0, "n": 1}
            notes["meshdeform"] = {"timed_out_after_s": bound}
        else:
            stats.update(md["stats"])
            notes["meshdeform"] = md["notes"]
        t0 = time.perf_counter()
        ours = _run_part("logexp", frames, folder, PART_TIMEOUT)
        notes["logexp_part_s"] = time.perf_counter() - t0
        if ours is None:
            raise RuntimeError(f"the LogExp part took longer than {PART_TIMEOUT:.0f} s")
        stats.update(ours["stats"])
        notes["logexp"] = ours["notes"]
        a, b = (os.path.join(folder, f) for f in ("meshdeform_last.npy", "logexp_last.npy"))
        if os.path.isfile(a) and os.path.isfile(b):
            Ya, Yb = np.load(a), np.load(b)
            size = float(np.linalg.norm(np.ptp(Yb, axis=0)))
            gap = np.linalg.norm(Ya - Yb, axis=1) / size
            notes["harmonic_vs_mvc_gap_rel"] = {"median": float(np.median(gap)),
                                                "max": float(gap.max())}
    if verbose:
        _print_table(stats, notes, time.perf_counter() - started)
    return {name: s["median"] for name, s in stats.items()}


def _print_table(stats, notes, seconds):
    md = notes["meshdeform"]
    if "vertices" in md:
        head = (f"{md['vertices']:,} vertices ({md['quads']:,} quads) in a cage of "
                f"{md['cage_triangles']} triangles ({md['cage_vertices']} vertices); bpy "
                f"{md['bpy']}")
    else:
        head = "Mesh Deform bind stopped"
    print(f"bench_cage_blender: {head} ({seconds:.0f} s; load {os.getloadavg()[0]:.2f})")
    print(f"  {'metric':40s} {'median':>10s} {'min':>10s} {'max':>10s} {'n':>3s}")
    for name, s in stats.items():
        lo = f"{s['min']:10.4g}" if "min" in s else f"{'':10s}"
        hi = f"{s['max']:10.4g}" if "max" in s else f"{'':10s}"
        print(f"  {name:40s} {s['median']:10.4g} {lo} {hi} {s['n']:3d}")
    if "timed_out_after_s" in md:
        print(f"  Mesh Deform bind stopped after {md['timed_out_after_s']:.0f} s (limit "
              f"{MESHDEFORM_BIND_LIMIT:.0f} s): a lower bound; its frame was not measured")
    else:
        print(f"  Mesh Deform precision {md['precision']} (default), dynamic bind "
              f"{md['dynamic_bind']}; off the rest positions after its bind by "
              f"{md['rest_gap_after_bind']:.1e}; moved the mesh by up to {md['moved']:.2f}")
    ours = notes["logexp"]
    line = (f"  checks: live mesh vs the operator's binding {ours['readback_error_rel']:.1e} "
            f"of the size; {ours['outside']} points outside the cage")
    if "harmonic_vs_mvc_gap_rel" in notes:
        g = notes["harmonic_vs_mvc_gap_rel"]
        line += (f"; Mesh Deform vs mean value at the last pose: median {g['median']:.1e}, "
                 f"max {g['max']:.1e} of the size")
    print(line)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=FRAMES)
    parser.add_argument("--json", help="also write the metrics to this file")
    parser.add_argument("--part", choices=("meshdeform", "logexp"), help=argparse.SUPPRESS)
    parser.add_argument("--answer", help=argparse.SUPPRESS)
    parser.add_argument("--folder", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.part:
        part = meshdeform_part if args.part == "meshdeform" else logexp_part
        stats, notes = part(max(5, args.frames), args.folder)
        with open(args.answer, "w", encoding="utf-8") as fh:
            json.dump({"stats": stats, "notes": notes}, fh)
        return 0
    metrics = run(frames=args.frames)
    print(json.dumps(metrics, indent=1))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(metrics, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
