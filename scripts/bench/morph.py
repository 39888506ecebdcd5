"""The shape-key morph on a generated tube of 100,096 vertices, bent 150 deg and twisted 180.

- core (this process): ``bind`` (median of 3); ``plan.evaluate(t)`` at 15 different t, its
  parts (the right-hand side ``plan.rhs(t)``, the positions: the rest of ``evaluate``, and a
  bare back-substitution of a Cholesky factor of the same Laplacian), numpy's linear blend of
  the keys as the baseline, and the N-way blend of two keys (``bind_blend``, 9 weight pairs);
  the live morph's path table: ``plan.tabulate()`` once and a frame read from it
  (``plan.preview(t)`` into a float32 array, the same 15 t), with its error in the notes;
- memory (fresh processes): the resident-set peak growth of one ``bind`` (counts SuperLU's and
  CHOLMOD's C mallocs) and, for comparison, tracemalloc's peak (numpy and Python only);
- Blender (a fresh bpy process, the add-on from this tree): the same mesh with shape keys Basis
  and Target; Blender's linear shape-key frame, then the live morph (Bind, factor keyed 0 -> 1
  over frames 1-100). A frame is ``scene.frame_set(f)`` (the frame_change_post handler writes
  the morph) plus reading the evaluated mesh back. Bind tabulates the path, so those frames
  read the table; the same frames solved (the plan's table set aside) are the baseline
  ``morph_blender_solved_frame_ms_100k``, and ``morph_blender_frame_over_linear_100k`` is the
  live frame over Blender's linear one (issue 15: at most 13).

One cProfile of ``plan.evaluate(0.5)`` goes to .bench/morph_evaluate_profile.txt.
"""

import cProfile
import io
import os
import pstats
import time

import numpy as np

from ..common import process as P
from ..common.meshes import tube_pair

PROFILE_FILE = os.path.join(P.BENCH_DIR, "morph_evaluate_profile.txt")
FRAME_TS = np.linspace(0.04, 0.96, 15)
WARMUP_TS = (0.5, 0.3, 0.7, 0.1, 0.9)
BLEND_WEIGHTS = [(w, 1.0 - w) for w in np.linspace(0.05, 0.95, 9)]
BLENDER_FRAMES = list(range(4, 100, 6))  # 16 frames of 1..100
BLENDER_WARMUP = [2, 3, 5, 8, 11]
PART_TIMEOUT = 900


def _core_morph():
    from core import morph  # the repository root is on sys.path (child_env)

    return morph


def core_part():
    morph = _core_morph()
    source, target, faces = tube_pair()
    out, notes = {}, {"vertices": len(source), "triangles": len(faces)}
    binds, plan = P.seconds(lambda: morph.bind(source, target, faces), 3)
    out["morph_prepare_s_100k"] = P.stats(binds)
    scale = float(np.linalg.norm(np.ptp(source, axis=0)))
    notes["endpoint_error_rel"] = max(float(np.abs(plan.evaluate(0.0) - source).max()),
                                      float(np.abs(plan.evaluate(1.0) - target).max())) / scale
    for t in WARMUP_TS:  # the worker thread starts, first temporaries page in
        plan.evaluate(t)
    out["morph_frame_ms_100k"] = P.stats([P.ms(plan.evaluate, t)[0] for t in FRAME_TS])
    out["linear_core_frame_ms_100k"] = P.stats(
        [P.ms(lambda t: (1.0 - t) * source + t * target, t)[0] for t in FRAME_TS])
    out.update(_frame_parts(plan, source, faces))
    # The live morph's path table (what Bind in Blender adds): its build, a frame read from
    # it, and how far those frames are from the solved ones.
    tabulate_s, table = P.seconds(lambda: plan.tabulate(), 1)
    out["morph_tabulate_s_100k"] = P.stats(tabulate_s)
    frame = np.empty((len(source), 3), dtype=np.float32)
    for t in WARMUP_TS:
        plan.preview(t, frame)
    out["morph_preview_frame_ms_100k"] = P.stats([P.ms(plan.preview, t, frame)[0]
                                                  for t in FRAME_TS])
    notes["table"] = {"intervals": table.count, "usable": int(table.usable.sum()),
                      "mb": table.nbytes / 2**20, "checked_error_rel": table.checked_error,
                      "error_rel": max(float(np.abs(plan.preview(t) - plan.evaluate(t)).max())
                                       for t in FRAME_TS) / scale}
    plan.table = None
    blend = morph.bind_blend(source, [target, source + 0.3 * np.sin(source[:, [2, 0, 1]])],
                             faces)
    for w in BLEND_WEIGHTS[:2]:
        blend.evaluate(w)
    out["morph_blend_frame_ms_100k"] = P.stats([P.ms(blend.evaluate, w)[0]
                                                for w in BLEND_WEIGHTS])
    notes["profile"] = _profile(plan)
    return out, notes


def _frame_parts(plan, source, faces):
    """``evaluate``'s parts: the right-hand side, the positions (evaluate less its right-hand
    side, at the same t) and a bare back-substitution: the cotangent Laplacian with one vertex
    held, factored here as the core does (Cholesky when cholespy is there)."""
    import igl
    import scipy.sparse as sp

    parts = {"rhs": [], "positions": [], "backsub": []}
    L = (-igl.cotmatrix(source, faces)).tocsc()
    keep = np.ones(len(source))
    keep[0] = 0.0  # the plan holds its one component by its first vertex
    K = (sp.diags(keep) @ L @ sp.diags(keep) + sp.diags(1.0 - keep)).tocoo()
    try:
        import cholespy

        chol = cholespy.CholeskySolverD(K.shape[0], K.row.astype(np.int32),
                                        K.col.astype(np.int32), K.data,
                                        cholespy.MatrixType.COO)

        def backsub(b):
            x = np.empty_like(b)
            chol.solve(b, x)
            return x
    except ImportError:
        import scipy.sparse.linalg as spla

        lu = spla.splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
        backsub = lu.solve
    for t in FRAME_TS:
        rhs_ms, rhs = P.ms(plan.rhs, t)
        parts["rhs"].append(rhs_ms)
        parts["positions"].append(max(P.ms(plan.evaluate, t)[0] - P.ms(plan.rhs, t)[0], 0.0))
        parts["backsub"].append(P.ms(backsub, np.ascontiguousarray(rhs))[0])
    return {f"morph_frame_{k}_ms_100k": P.stats(v) for k, v in parts.items()}


def _profile(plan):
    """cProfile one evaluation into PROFILE_FILE; returns the top lines by own time. Half of
    the per-face products run on the plan's worker thread (the main thread's wait shows as
    ``Future.result``; since Python 3.12 the worker's calls are counted too)."""
    profiler = cProfile.Profile()
    profiler.enable()
    plan.evaluate(0.5)
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.sort_stats("tottime").print_stats(25)
    stats.sort_stats("cumulative").print_stats(25)
    os.makedirs(P.BENCH_DIR, exist_ok=True)
    with open(PROFILE_FILE, "w", encoding="utf-8") as fh:
        fh.write("cProfile of one MorphPlan.evaluate(0.5) on the 100k tube\n" + text.getvalue())
    return [{"function": f"{os.path.basename(file)}:{line}({name})", "tottime_ms": 1e3 * tt,
             "cumtime_ms": 1e3 * ct, "calls": nc}
            for (file, line, name), (_, nc, tt, ct, _) in
            sorted(stats.stats.items(), key=lambda kv: -kv[1][2])[:10]]


def memory_part(folder):
    morph = _core_morph()
    source, target, faces = tube_pair()
    morph.bind(*tube_pair(16, 12))  # loads lazily imported code first
    return P.peak_rss(lambda: morph.bind(source, target, faces))


def tracemalloc_part(folder):
    import gc
    import tracemalloc

    morph = _core_morph()
    source, target, faces = tube_pair()
    morph.bind(*tube_pair(16, 12))
    gc.collect()
    tracemalloc.start()
    start, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    plan = morph.bind(source, target, faces)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del plan
    return {"peak_mb": (peak - start) / 2**20, "retained_mb": (current - start) / 2**20}


def blender_part(folder, ring=256, rows=391, live=True):
    """Blender's linear shape-key frame, then (``live``) the live morph, on the tube of
    ``ring`` x ``rows`` vertices (``bench.scale`` asks for the 1M one, linear only)."""
    import importlib

    import bpy

    from ..common import blender as B

    bpy.ops.wm.read_homefile(use_empty=True)
    B.import_extension()
    source, target, faces = tube_pair(ring=ring, rows=rows)
    scale = float(np.linalg.norm(np.ptp(source, axis=0)))
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 100
    scene.frame_set(1)
    t0 = time.perf_counter()
    obj = B.mesh_object("Tube", source, faces, smooth=None)
    B.select_only([obj])
    key = B.add_shape_key(obj, "Target", target)
    out, notes = {}, {"mesh_build_s": time.perf_counter() - t0}
    buf = np.empty(3 * len(source), dtype=np.float32)

    def frames(frame_list):
        total, readback = [], []
        for f in frame_list:
            t0 = time.perf_counter()
            scene.frame_set(f)
            t1 = time.perf_counter()
            B.read_evaluated(obj, buf)
            total.append(1e3 * (time.perf_counter() - t0))
            readback.append(1e3 * (time.perf_counter() - t1))
        return total, readback

    for frame, value in ((1, 0.0), (100, 1.0)):  # Blender's own linear blend of the keys
        key.value = value
        key.keyframe_insert("value", frame=frame)
    frames(BLENDER_WARMUP)
    total, readback = frames(BLENDER_FRAMES)
    linear = (1.0 - key.value) * source + key.value * target
    notes["linear_readback_error_rel"] = float(np.abs(buf.reshape(-1, 3) - linear).max()) / scale
    out["linear_blender_frame_ms_100k"] = P.stats(total)
    out["linear_blender_readback_ms_100k"] = P.stats(readback)
    notes["bpy"] = bpy.app.version_string
    if not live:
        return {"stats": out, "notes": notes}

    obj.data.shape_keys.animation_data_clear()  # the live morph on the same object
    key.value = 0.0
    settings = obj.logexp_morph
    settings.source_key, settings.target_key = "Basis", "Target"
    t0 = time.perf_counter()
    B.op(bpy.ops.logexp.morph_bind)
    out["morph_blender_bind_s_100k"] = P.stats([time.perf_counter() - t0])
    for frame, value in ((1, 0.0), (100, 1.0)):
        settings.factor = value
        obj.keyframe_insert("logexp_morph.factor", frame=frame)
    marks = []  # handlers bracketing all others in frame_change_post time the extension's

    @bpy.app.handlers.persistent
    def mark(*_args):
        marks.append(time.perf_counter())

    handlers = bpy.app.handlers.frame_change_post
    handlers.insert(0, mark)
    handlers.append(mark)
    try:
        frames(BLENDER_WARMUP)
        marks.clear()
        total, readback = frames(BLENDER_FRAMES)
    finally:
        while mark in handlers:
            handlers.remove(mark)
    if len(marks) != 2 * len(BLENDER_FRAMES):
        raise RuntimeError(f"frame_change_post ran {len(marks) // 2} times in "
                           f"{len(BLENDER_FRAMES)} frames")
    plan = importlib.import_module(B.PACKAGE + ".operators.morph_live").get_plan(obj)
    error = float(np.abs(buf.reshape(-1, 3) - plan.evaluate(settings.factor)).max()) / scale
    notes.update(morph_readback_error_rel=error, last_factor=settings.factor,
                 bpy=bpy.app.version_string)
    if not error < 1e-4:  # float32 positions: about 1e-7
        raise RuntimeError(f"the evaluated mesh is not the morph at factor {settings.factor:.3f}"
                           f" (off by {error:.2e} of the size): the frame timing is void")
    out["morph_blender_frame_ms_100k"] = P.stats(total)
    out["morph_blender_handler_ms_100k"] = P.stats([1e3 * (b - a)
                                                    for a, b in zip(marks[0::2], marks[1::2])])
    out["morph_blender_readback_ms_100k"] = P.stats(readback)
    out["morph_blender_frame_over_linear_100k"] = P.single(
        out["morph_blender_frame_ms_100k"]["median"]
        / out["linear_blender_frame_ms_100k"]["median"])
    notes["table"] = None if plan.table is None else {
        "intervals": plan.table.count, "usable": int(plan.table.usable.sum()),
        "checked_error_rel": plan.table.checked_error}
    # The same frames solved (the plan without its table), as before the table: the baseline.
    table, plan.table = plan.table, None
    try:
        frames(BLENDER_WARMUP)
        solved, _ = frames(BLENDER_FRAMES)
    finally:
        plan.table = table
    out["morph_blender_solved_frame_ms_100k"] = P.stats(solved)
    # What each frame pays to know the plan is not stale (the keys' names: coordinates and
    # topology are checksummed only after the depsgraph reported a change of the object's
    # data), and what that full check costs.
    runtime = importlib.import_module(B.PACKAGE + ".operators.morph_live").runtime
    for metric, costly in (("morph_blender_plan_check_ms_100k", False),
                           ("morph_blender_plan_check_full_ms_100k", True)):
        checks = []
        for _ in BLENDER_FRAMES:
            t0 = time.perf_counter()
            runtime.check_current(obj, costly=costly)
            checks.append(1e3 * (time.perf_counter() - t0))
        out[metric] = P.stats(checks)
    return {"stats": out, "notes": notes}


def run():
    started = time.perf_counter()
    memory = P.run_part(__name__, "memory", PART_TIMEOUT)
    traced = P.run_part(__name__, "tracemalloc", PART_TIMEOUT)
    table = {"morph_prepare_peak_mb_100k": P.single(memory["peak_mb"]),
             "morph_prepare_retained_mb_100k": P.single(memory["retained_mb"]),
             "morph_prepare_tracemalloc_peak_mb_100k": P.single(traced["peak_mb"])}
    core, notes = core_part()
    table.update(core)
    blender = P.run_part(__name__, "blender", PART_TIMEOUT)
    table.update(blender["stats"])
    b = blender["notes"]
    return P.report(
        f"bench morph: tube of {notes['vertices']:,} vertices, {notes['triangles']:,} triangles "
        f"({time.perf_counter() - started:.0f} s)", table,
        [P.peak_note(memory),
         (f"checks: endpoints {notes['endpoint_error_rel']:.1e}, Blender morph read-back vs "
          f"core {b['morph_readback_error_rel']:.1e}, linear read-back "
          f"{b['linear_readback_error_rel']:.1e} (of the size); bpy {b['bpy']}, mesh built "
          f"in {b['mesh_build_s']:.2f} s")])


PARTS = {"memory": memory_part, "tracemalloc": tracemalloc_part, "blender": blender_part}

if __name__ == "__main__":
    raise SystemExit(P.serve_part(PARTS))
