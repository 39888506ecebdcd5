"""Benchmark of the shape-key morph on a generated ~100k-vertex tube: core and Blender.

    .venv/bin/python scripts/bench_morph.py [--profile]

`run()` returns a flat dict of metric name -> number and prints its own table; `make bench`
(scripts/bench.py) calls it in a subprocess of its own. Timings are medians and are never
checked against the goals here: the machine has two cores and is shared, so a figure is a
measurement to report, not a pass/fail. What is measured:

- core (this process): `bind` (median of 3), `plan.evaluate(t)` at 15 different t,
  the parts of one evaluation (right-hand side, positions, bare back-substitution), numpy's
  linear blend ``(1 - t) A + t B`` of the same keys as the core baseline, and the N-way blend
  of two keys (`bind_blend`, `evaluate(weights)` at 9 weight pairs);
- memory (two fresh processes, `--part memory` and `--part tracemalloc`): the peak growth of
  the resident set during one `bind`, from /proc/self/status (VmHWM, reset through
  /proc/self/clear_refs just before the call, minus VmRSS then), which counts every allocation
  including SuperLU's C mallocs; and, for comparison, tracemalloc's peak, which sees numpy and
  Python allocations only;
- Blender (a fresh process, `--part blender`, the `bpy` module with the add-on imported from
  this tree): the same mesh as an object with shape keys Basis and Target. First Blender's own
  linear shape-key frame (Target's value keyed 0 at frame 1, 1 at frame 100), then the live
  morph (Bind, factor keyed the same way): each frame is ``scene.frame_set(f)`` (the
  frame_change_post handler evaluates the morph and writes the result key) plus reading the
  evaluated mesh back (``to_mesh`` + ``foreach_get`` of "position" + ``to_mesh_clear``).

One cProfile of `plan.evaluate(0.5)` is written to .bench/morph_evaluate_profile.txt
(`--profile` also prints its top lines).
"""

import argparse
import cProfile
import gc
import importlib
import io
import json
import os
import pstats
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BENCH_DIR = os.path.join(REPO_ROOT, ".bench")
PROFILE_FILE = os.path.join(BENCH_DIR, "morph_evaluate_profile.txt")
PACKAGE = "logexp_deform"

# The tube: RING vertices around, ROWS rings along z; 100,096 vertices, 199,680 triangles.
RING, ROWS = 256, 391
RADIUS, LENGTH = 0.3, 4.0
BEND_DEG, TWIST_DEG = 150.0, 180.0

FRAME_TS = np.linspace(0.04, 0.96, 15)  # core evaluations, all different
WARMUP_TS = (0.5, 0.3, 0.7, 0.1, 0.9)
BLEND_WEIGHTS = [(w, 1.0 - w) for w in np.linspace(0.05, 0.95, 9)]  # two keys, all different
PREPARE_REPEATS = 3
BLENDER_FRAMES = list(range(4, 100, 6))  # 16 frames of 1..100
BLENDER_WARMUP = [2, 3, 5, 8, 11]
PART_TIMEOUT = 900  # seconds, per subprocess

GOALS = {
    "morph_frame_ms_100k": ("<=", 33.0),
    "morph_prepare_s_100k": ("<=", 3.0),
    "morph_prepare_peak_mb_100k": ("<=", 500.0),
    "morph_blender_frame_ms_100k": ("<=", 40.0),
}
BASELINES = {
    "morph_frame_ms_100k": "linear_core_frame_ms_100k",
    "morph_blender_frame_ms_100k": "linear_blender_frame_ms_100k",
}


# ============================================================================ the mesh

def tube_pair(ring=RING, rows=ROWS):
    """An open tube along z and its target, bent ``BEND_DEG`` about y and twisted
    ``TWIST_DEG`` about its own axis: (source (n, 3), target (n, 3), faces (m, 3) int64)."""
    theta = np.arange(ring) * (2.0 * np.pi / ring)
    z = np.linspace(-0.5 * LENGTH, 0.5 * LENGTH, rows)
    th, zz = np.meshgrid(theta, z)  # (rows, ring)
    source = np.stack([RADIUS * np.cos(th), RADIUS * np.sin(th), zz], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(ring), indexing="ij")
    a = (i * ring + j).ravel()
    b = (i * ring + (j + 1) % ring).ravel()
    c = ((i + 1) * ring + (j + 1) % ring).ravel()
    d = ((i + 1) * ring + j).ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.int64)

    s = (source[:, 2] + 0.5 * LENGTH) / LENGTH  # 0..1 along the tube
    twist = np.radians(TWIST_DEG) * s
    x = source[:, 0] * np.cos(twist) - source[:, 1] * np.sin(twist)
    y = source[:, 0] * np.sin(twist) + source[:, 1] * np.cos(twist)
    bend = np.radians(BEND_DEG)
    R = LENGTH / bend  # the centre line keeps its length
    phi = s * bend
    target = np.stack([R - (R - x) * np.cos(phi), y,
                       (R - x) * np.sin(phi) - 0.5 * LENGTH], axis=1)
    return source, target, faces


def _import_core_morph():
    if REPO_ROOT not in sys.path:
        sys.path.insert(0, REPO_ROOT)
    from core import morph

    return morph


def _stats(samples):
    a = np.asarray(samples, dtype=np.float64)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": int(a.size)}


def _ms(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return 1e3 * (time.perf_counter() - t0), out


# ============================================================================ core

def core_part(profile_file=PROFILE_FILE):
    """Prepare and frame timings of the core; returns {metric: stats dict} and notes."""
    morph = _import_core_morph()
    source, target, faces = tube_pair()
    out, notes = {}, {"vertices": len(source), "triangles": len(faces)}

    prepare, plan = [], None
    for _ in range(PREPARE_REPEATS):
        plan = None
        gc.collect()
        t0 = time.perf_counter()
        plan = morph.bind(source, target, faces)
        prepare.append(time.perf_counter() - t0)
    out["morph_prepare_s_100k"] = _stats(prepare)

    scale = float(np.linalg.norm(np.ptp(source, axis=0)))
    notes["endpoint_error_rel"] = max(
        float(np.abs(plan.evaluate(0.0) - source).max()),
        float(np.abs(plan.evaluate(1.0) - target).max())) / scale
    # Warm-up: the face-products thread starts on first use, and the first evaluations after
    # the prepares pay page faults for their temporaries (about 10 ms more here).
    for t in WARMUP_TS:
        plan.evaluate(t)
    frames = [_ms(plan.evaluate, t)[0] for t in FRAME_TS]
    out["morph_frame_ms_100k"] = _stats(frames)
    linear = [_ms(lambda t: (1.0 - t) * source + t * target, t)[0] for t in FRAME_TS]
    out["linear_core_frame_ms_100k"] = _stats(linear)
    out.update(_frame_parts(plan, source, target))
    out.update(_blend_frames(morph, source, target, faces))
    notes["profile"] = _profile(plan, profile_file)
    return out, notes


def _blend_frames(morph, source, target, faces):
    """The N-way blend on the same mesh with two keys (the bent tube and a waved one):
    ``bind_blend`` once and ``evaluate(weights)`` at BLEND_WEIGHTS (no goal; reported so
    the blend's frame can be compared with the two-key morph's)."""
    waved = source + 0.3 * np.sin(source[:, [2, 0, 1]])
    plan = morph.bind_blend(source, [target, waved], faces)
    for w in BLEND_WEIGHTS[:2]:
        plan.evaluate(w)  # warm-up
    return {"morph_blend_frame_ms_100k": _stats([_ms(plan.evaluate, w)[0]
                                                 for w in BLEND_WEIGHTS])}


def _frame_parts(plan, source, target):
    """The parts of ``plan.evaluate`` timed one by one: the right-hand side (per-face
    products and their sparse sum), the positions (solve with fixed values and barycenter
    placement) and, inside that, the bare back-substitution (private attributes of the plan,
    read only; an empty dict if they changed)."""
    try:
        rb = plan._rebuild
        solver = rb.solver
        parts = {"rhs": [], "positions": [], "backsub": []}
        for t in FRAME_TS:
            lerp = (1.0 - t) * source + t * target
            targets = (1.0 - t) * plan._c0 + t * plan._c1
            ms, rhs = _ms(plan.rhs, t)
            parts["rhs"].append(ms)
            b = rhs.copy()
            parts["positions"].append(
                _ms(rb.positions, rhs, t, lerp[rb.anchors], targets, lerp[rb.loose])[0])
            parts["backsub"].append(_ms(solver._factor.solve, b)[0])
    except (AttributeError, TypeError) as err:
        print(f"[bench_morph] frame parts skipped: the plan's internals changed ({err})")
        return {}
    return {"morph_frame_rhs_ms_100k": _stats(parts["rhs"]),
            "morph_frame_positions_ms_100k": _stats(parts["positions"]),
            "morph_frame_backsub_ms_100k": _stats(parts["backsub"])}


def _profile(plan, path):
    """cProfile one evaluation; writes the full table to ``path`` and returns the top lines.
    Half of the per-face products runs on the plan's worker thread: the main thread's wait
    for it shows as ``Future.result``, and since Python 3.12 (cProfile on sys.monitoring) the
    worker's calls are counted too, so the per-face rows add up both threads' time."""
    profiler = cProfile.Profile()
    profiler.enable()
    plan.evaluate(0.5)
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.sort_stats("tottime").print_stats(25)
    stats.sort_stats("cumulative").print_stats(25)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as fh:
        fh.write("cProfile of one MorphPlan.evaluate(0.5) on the 100k tube\n")
        fh.write(text.getvalue())
    top = []
    for (file, line, name), (cc, nc, tt, ct, _) in sorted(
            stats.stats.items(), key=lambda kv: -kv[1][2])[:10]:
        top.append({"function": f"{os.path.basename(file)}:{line}({name})",
                    "tottime_ms": 1e3 * tt, "cumtime_ms": 1e3 * ct, "calls": nc})
    return top


# ============================================================================ memory

def _status_kb(*fields):
    values = {}
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            key, _, rest = line.partition(":")
            if key in fields:
                values[key] = int(rest.split()[0])
    return values


def memory_part():
    """In a fresh process: resident-set peak growth of one bind (MB)."""
    morph = _import_core_morph()
    source, target, faces = tube_pair()
    s, t, f = tube_pair(16, 12)
    morph.bind(s, t, f)  # loads lazily imported code before measuring
    gc.collect()
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")  # resets VmHWM to the current VmRSS (Linux 4.0+)
        reset = True
    except OSError:
        reset = False
    before = _status_kb("VmRSS", "VmHWM")
    plan = morph.bind(source, target, faces)
    after = _status_kb("VmRSS", "VmHWM")
    base = before["VmRSS"] if reset else before["VmHWM"]
    result = {"peak_mb": (after["VmHWM"] - base) / 1024.0,
              "retained_mb": (after["VmRSS"] - before["VmRSS"]) / 1024.0,
              "rss_before_mb": before["VmRSS"] / 1024.0,
              "hwm_reset": reset}
    del plan
    return result


def tracemalloc_part():
    """In a fresh process: tracemalloc's peak during one bind (MB)."""
    import tracemalloc

    morph = _import_core_morph()
    source, target, faces = tube_pair()
    s, t, f = tube_pair(16, 12)
    morph.bind(s, t, f)
    gc.collect()
    tracemalloc.start()
    start, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    plan = morph.bind(source, target, faces)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del plan
    return {"peak_mb": (peak - start) / 2**20, "retained_mb": (current - start) / 2**20}


# ============================================================================ Blender

def _import_extension():
    """Import the add-on from this tree as ``logexp_deform`` through a temporary folder on
    sys.path that holds a link to the repository root, then register it."""
    import atexit

    link_dir = tempfile.mkdtemp(prefix="logexp_bench_")
    link = os.path.join(link_dir, PACKAGE)
    os.symlink(REPO_ROOT, link, target_is_directory=True)

    def remove():
        if os.path.islink(link):
            os.unlink(link)  # the link only, never what it points at
        shutil.rmtree(link_dir, ignore_errors=True)

    atexit.register(remove)
    sys.path.insert(0, link_dir)
    module = importlib.import_module(PACKAGE)
    module.register()
    return module


def _blender_mesh_object(bpy, name, source, target, faces):
    """A mesh object of triangles with shape keys Basis (source) and Target, linked to the
    scene, selected and active."""
    n, m = len(source), len(faces)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(n)
    mesh.vertices.foreach_set("co", source.astype(np.float32).ravel())
    mesh.loops.add(3 * m)
    mesh.loops.foreach_set("vertex_index", faces.astype(np.int32).ravel())
    mesh.polygons.add(m)
    mesh.polygons.foreach_set("loop_start", np.arange(0, 3 * m, 3, dtype=np.int32))
    mesh.update(calc_edges=True)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    for other in bpy.context.view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    bpy.context.view_layer.objects.active = obj
    obj.shape_key_add(name="Basis")
    key = obj.shape_key_add(name="Target", from_mix=False)
    key.points.foreach_set("co", target.astype(np.float32).ravel())
    mesh.update()
    return obj, key


def _frames(bpy, scene, obj, frames, buf, on_frame=None):
    """Per frame: frame_set, then the evaluated mesh read back; returns the total ms and the
    ms of the read-back part (which includes evaluating the depsgraph after the handler)."""
    total, readback = [], []
    for f in frames:
        t0 = time.perf_counter()
        scene.frame_set(f)
        t1 = time.perf_counter()
        depsgraph = bpy.context.evaluated_depsgraph_get()
        obj_eval = obj.evaluated_get(depsgraph)
        mesh = obj_eval.to_mesh()
        mesh.attributes["position"].data.foreach_get("vector", buf)
        obj_eval.to_mesh_clear()
        t2 = time.perf_counter()
        total.append(1e3 * (t2 - t0))
        readback.append(1e3 * (t2 - t1))
        if on_frame is not None:
            on_frame(f)
    return total, readback


def blender_part():
    """In a fresh process with bpy: Blender's linear shape-key frames, then the live morph."""
    import bpy

    bpy.ops.wm.read_homefile(use_empty=True)
    _import_extension()

    source, target, faces = tube_pair()
    scale = float(np.linalg.norm(np.ptp(source, axis=0)))
    scene = bpy.context.scene
    scene.frame_start, scene.frame_end = 1, 100
    scene.frame_set(1)
    t0 = time.perf_counter()
    obj, key = _blender_mesh_object(bpy, "Tube", source, target, faces)
    build_s = time.perf_counter() - t0
    buf = np.empty(3 * len(source), dtype=np.float32)
    out, notes = {}, {"mesh_build_s": build_s}

    # Blender's own linear blend of the keys.
    for frame, value in ((1, 0.0), (100, 1.0)):
        key.value = value
        key.keyframe_insert("value", frame=frame)
    _frames(bpy, scene, obj, BLENDER_WARMUP, buf)
    total, readback = _frames(bpy, scene, obj, BLENDER_FRAMES, buf)
    v = key.value
    linear = (1.0 - v) * source + v * target
    notes["linear_readback_error_rel"] = float(np.abs(buf.reshape(-1, 3) - linear).max()) / scale
    out["linear_blender_frame_ms_100k"] = _stats(total)
    out["linear_blender_readback_ms_100k"] = _stats(readback)

    # The live morph on the same object: its key animation removed, Bind, the factor keyed.
    obj.data.shape_keys.animation_data_clear()
    key.value = 0.0
    settings = obj.logexp_morph
    settings.source_key, settings.target_key = "Basis", "Target"
    t0 = time.perf_counter()
    ret = bpy.ops.logexp.morph_bind()
    out["morph_blender_bind_s_100k"] = _stats([time.perf_counter() - t0])
    if ret != {"FINISHED"}:
        raise RuntimeError(f"logexp.morph_bind returned {ret}")
    for frame, value in ((1, 0.0), (100, 1.0)):
        settings.factor = value
        obj.keyframe_insert("logexp_morph.factor", frame=frame)

    # Handlers that bracket all others in frame_change_post time the extension's handler.
    marks = []

    @bpy.app.handlers.persistent
    def mark(*_args):
        marks.append(time.perf_counter())

    handlers = bpy.app.handlers.frame_change_post
    handlers.insert(0, mark)
    handlers.append(mark)
    try:
        _frames(bpy, scene, obj, BLENDER_WARMUP, buf)
        marks.clear()
        total, readback = _frames(bpy, scene, obj, BLENDER_FRAMES, buf)
    finally:
        while mark in handlers:
            handlers.remove(mark)
    if len(marks) != 2 * len(BLENDER_FRAMES):
        raise RuntimeError(f"frame_change_post ran {len(marks) // 2} times in "
                           f"{len(BLENDER_FRAMES)} frames")
    handler_ms = [1e3 * (b - a) for a, b in zip(marks[0::2], marks[1::2])]
    try:  # the bound plan; if the operators' internals moved, the same plan made here
        plan = importlib.import_module(PACKAGE + ".operators.morph_live").get_plan(obj)
    except (ImportError, AttributeError):
        plan = importlib.import_module(PACKAGE + ".core.morph").bind(
            source, target, faces)
    factor = settings.factor
    expected = plan.evaluate(factor)
    error = float(np.abs(buf.reshape(-1, 3) - expected).max()) / scale
    notes["morph_readback_error_rel"] = error
    notes["last_factor"] = factor
    if not error < 1e-4:  # float32 positions: about 1e-7
        raise RuntimeError(f"the evaluated mesh is not the morph at factor {factor:.3f} "
                           f"(max deviation {error:.2e} of the size): frame timing is void")
    out["morph_blender_frame_ms_100k"] = _stats(total)
    out["morph_blender_handler_ms_100k"] = _stats(handler_ms)
    out["morph_blender_readback_ms_100k"] = _stats(readback)
    notes["bpy"] = bpy.app.version_string
    return out, notes


# ============================================================================ subprocesses

def _run_part(part, env=None):
    """Run ``--part PART`` in a fresh interpreter; returns its JSON answer."""
    with tempfile.TemporaryDirectory(prefix="logexp_bench_part_") as tmp:
        answer = os.path.join(tmp, "answer.json")
        cmd = [sys.executable, os.path.abspath(__file__), "--part", part, "--answer", answer]
        proc = subprocess.run(cmd, cwd=tmp, env=env, stdin=subprocess.DEVNULL,
                              capture_output=True, text=True, timeout=PART_TIMEOUT)
        if proc.returncode != 0 or not os.path.isfile(answer):
            raise RuntimeError(f"bench_morph --part {part} failed (exit {proc.returncode}):\n"
                               f"{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}")
        with open(answer, encoding="utf-8") as fh:
            return json.load(fh)


def _blender_env(user_resources):
    env = dict(os.environ)
    env["BLENDER_USER_RESOURCES"] = user_resources  # no user preferences or add-ons
    env.pop("PYTHONSTARTUP", None)
    return env


def run(profile=False):
    """All morph metrics, {name: number}; prints a table of medians with min and max."""
    started = time.perf_counter()
    stats, notes = {}, {}

    memory = _run_part("memory")
    traced = _run_part("tracemalloc")
    stats["morph_prepare_peak_mb_100k"] = {"median": memory["peak_mb"], "n": 1}
    stats["morph_prepare_retained_mb_100k"] = {"median": memory["retained_mb"], "n": 1}
    stats["morph_prepare_tracemalloc_peak_mb_100k"] = {"median": traced["peak_mb"], "n": 1}
    notes["memory"] = memory

    core, core_notes = core_part()
    stats.update(core)
    notes.update(core_notes)

    with tempfile.TemporaryDirectory(prefix="logexp_bench_blender_") as user_resources:
        blender = _run_part("blender", env=_blender_env(user_resources))
    stats.update(blender["stats"])
    notes["blender"] = blender["notes"]

    _print_table(stats, notes, time.perf_counter() - started)
    if profile:
        print(f"cProfile of one evaluate, top by own time (full table in "
              f"{os.path.relpath(PROFILE_FILE, REPO_ROOT)}):")
        for row in notes["profile"]:
            print(f"  {row['tottime_ms']:8.2f} ms own {row['cumtime_ms']:8.2f} ms cum "
                  f"{row['calls']:4d}x  {row['function']}")
    return {name: s["median"] for name, s in stats.items()}


def _print_table(stats, notes, seconds):
    print(f"bench_morph: tube of {notes['vertices']:,} vertices, {notes['triangles']:,} "
          f"triangles, bent {BEND_DEG:g} deg and twisted {TWIST_DEG:g} deg "
          f"({seconds:.0f} s)")
    print(f"  {'metric':42s} {'median':>10s} {'min':>10s} {'max':>10s} {'n':>3s}")
    for name, s in stats.items():
        lo = f"{s['min']:10.4g}" if "min" in s else f"{'':10s}"
        hi = f"{s['max']:10.4g}" if "max" in s else f"{'':10s}"
        print(f"  {name:42s} {s['median']:10.4g} {lo} {hi} {s['n']:3d}")
    memory = notes["memory"]
    how = ("VmHWM reset via /proc/self/clear_refs, minus VmRSS before" if memory["hwm_reset"]
           else "VmHWM after minus VmHWM before (reset refused: a lower bound)")
    print(f"  peak memory: fresh process, {how}; RSS before {memory['rss_before_mb']:.0f} MB")
    b = notes["blender"]
    print(f"  checks: endpoints {notes['endpoint_error_rel']:.1e}, Blender morph read-back vs "
          f"core {b['morph_readback_error_rel']:.1e}, linear read-back "
          f"{b['linear_readback_error_rel']:.1e} (of the size); bpy {b['bpy']}, "
          f"mesh built in {b['mesh_build_s']:.2f} s")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("memory", "tracemalloc", "blender"),
                        help="run one part in this process (used by run())")
    parser.add_argument("--answer", help="with --part: write the part's JSON here")
    parser.add_argument("--profile", action="store_true",
                        help="print the top of one evaluate's cProfile")
    args = parser.parse_args(argv)
    if args.part is None:
        results = run(profile=args.profile)
        print(json.dumps(results, indent=1))
        return 0
    if args.part == "memory":
        answer = memory_part()
    elif args.part == "tracemalloc":
        answer = tracemalloc_part()
    else:
        stats, notes = blender_part()
        answer = {"stats": stats, "notes": notes}
    with open(args.answer, "w", encoding="utf-8") as fh:
        json.dump(answer, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
