"""Benchmark of the cage deformer core on a ~100k-point mesh inside a 480-triangle cage.

    .venv/bin/python scripts/bench_cage.py [--quick]

`run()` returns a flat dict of metric name -> number and prints its own table; `make bench`
(scripts/bench.py) calls it in a subprocess of its own and merges the numbers into
.bench/results.json. Timings are medians over repeated runs and are never checked against
the goals here: the machine has two cores and is shared, so a figure is a measurement to
report, not a pass/fail. What is measured:

- the scene: a closed box cage with a 7 x 6 x 6 grid on its sides (480 triangles, 242
  vertices) around a wavy ellipsoid surface of 100,172 vertices (the "mesh"), all inside;
  frames pose the cage with a twist and a bend whose amount changes every frame;
- core (this process): ``cage.bind(..., "mvc")`` (median of 5), one mean value frame
  ``CageBinding.evaluate`` (median of 21 poses), and the same for Green coordinates (bind once)
  and the log-exp mode (bind once; frames with global strengths, and with a per-face stretch
  strength field);
- memory (a fresh process, ``--part memory``): the peak growth of the resident set during one
  mean value bind, from /proc/self/status (VmHWM, reset through /proc/self/clear_refs just
  before the call, minus VmRSS then), and what the binding keeps; the same for the log-exp
  bind.
"""

import argparse
import gc
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

GRID = (7, 6, 6)  # cage grid per side along x, y, z: 480 triangles, 242 vertices
RINGS, SEGMENTS = 317, 316  # the ellipsoid mesh: 100,172 vertices
BIND_REPEATS = 5
FRAMES = 21
PART_TIMEOUT = 900  # seconds

# As issue 5 states them; the Mesh Deform figures come from the Blender side of the bench.
GOALS = {
    "cage_bind_s_100k": [("<=", 10.0), ("<", "meshdeform_bind_s_100k")],
    "cage_frame_ms_100k": [("<=", 15.0)],
    "cage_logexp_frame_ms_100k": [("<=", 50.0)],
    "cage_bind_peak_mb_100k": [("<=", 600.0)],
}


# ============================================================================ the scene

def box_cage(grid=GRID):
    """Closed box [-1, 1]^3 with a grid on each side, outward triangles: (V, F)."""
    verts, index, faces = [], {}, []

    def vid(p):
        key = tuple(np.round(p, 12))
        if key not in index:
            index[key] = len(verts)
            verts.append(p)
        return index[key]

    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        gu = np.linspace(-1.0, 1.0, grid[u] + 1)
        gv = np.linspace(-1.0, 1.0, grid[v] + 1)
        for sign in (-1.0, 1.0):
            for i in range(grid[u]):
                for j in range(grid[v]):
                    quad = []
                    for a, b in ((i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)):
                        p = np.zeros(3)
                        p[axis], p[u], p[v] = sign, gu[a], gv[b]
                        quad.append(vid(p))
                    if sign < 0:
                        quad = quad[::-1]
                    faces += [[quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]]
    return np.array(verts) * [1.2, 1.0, 1.6], np.array(faces, dtype=np.int64)


def ellipsoid_mesh(rings=RINGS, segments=SEGMENTS):
    """Vertices of a wavy ellipsoid surface inside the cage (its faces are not needed)."""
    theta = np.linspace(0.02, np.pi - 0.02, rings)[:, None]
    phi = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)[None, :]
    r = 1.0 + 0.05 * np.sin(5 * phi) * np.sin(3 * theta)
    x = 1.0 * r * np.sin(theta) * np.cos(phi)
    y = 0.8 * r * np.sin(theta) * np.sin(phi)
    z = 1.35 * r * np.cos(theta)
    return np.stack([x, y, z], axis=-1).reshape(-1, 3)


def pose(V, amount):
    """The cage twisted about its long axis and bent along x."""
    x, y, z = V.T
    ang = 0.5 * amount * z
    c, s = np.cos(ang), np.sin(ang)
    out = np.stack([c * x - s * y, s * x + c * y, z], axis=1)
    out[:, 0] += 0.2 * amount * z * z
    return out


def _import_cage():
    if REPO_ROOT not in sys.path:
        sys.path.insert(0, REPO_ROOT)
    from core import cage

    return cage


def _stats(samples):
    a = np.asarray(samples, dtype=np.float64)
    return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max()),
            "n": int(a.size)}


def _frames(binding, V, count, **strengths):
    amounts = np.linspace(0.2, 1.2, count)
    for a in amounts[:3]:  # warm-up: first calls pay page faults for their temporaries
        binding.evaluate(pose(V, a), **strengths)
    times = []
    for a in amounts:
        Vd = pose(V, a)
        t0 = time.perf_counter()
        binding.evaluate(Vd, **strengths)
        times.append(1e3 * (time.perf_counter() - t0))
    return _stats(times)


# ============================================================================ parts

def core_part(quick=False):
    cage = _import_cage()
    V, F = box_cage()
    X = ellipsoid_mesh()
    repeats = 1 if quick else BIND_REPEATS
    frames = 7 if quick else FRAMES
    out, notes = {}, {"points": len(X), "cage_vertices": len(V), "cage_triangles": len(F)}

    binds = []
    for _ in range(repeats):
        binding = None
        gc.collect()
        t0 = time.perf_counter()
        binding = cage.bind(X, V, F, "mvc")
        binds.append(time.perf_counter() - t0)
    out["cage_bind_s_100k"] = _stats(binds)
    notes["outside"] = int(binding.outside.sum())
    A = np.array([[1.1, 0.2, -0.1], [0.0, 0.9, 0.3], [0.1, -0.2, 1.2]])
    notes["mvc_affine_error_rel"] = float(
        np.abs(binding.evaluate(V @ A.T) - X @ A.T).max() / np.linalg.norm(np.ptp(X, axis=0)))
    out["cage_frame_ms_100k"] = _frames(binding, V, frames)
    binding = None
    gc.collect()

    t0 = time.perf_counter()
    green = cage.bind(X, V, F, "green")
    out["cage_green_bind_s_100k"] = _stats([time.perf_counter() - t0])
    out["cage_green_frame_ms_100k"] = _frames(green, V, frames)
    green = None
    gc.collect()

    t0 = time.perf_counter()
    logexp = cage.bind(X, V, F, "logexp")
    out["cage_logexp_bind_s_100k"] = _stats([time.perf_counter() - t0])
    W = logexp._face_weights  # dense, or CSR row blocks
    nnz = np.count_nonzero(W) if isinstance(W, np.ndarray) else sum(b.nnz for _, b in W)
    notes["logexp_weight_density"] = nnz / (len(X) * len(F))
    out["cage_logexp_frame_ms_100k"] = _frames(logexp, V, frames)
    regions = np.where(V[F][:, :, 2].mean(axis=1) > 0.8, 0.0, 1.0)
    out["cage_logexp_regions_frame_ms_100k"] = _frames(logexp, V, frames, stretch=regions)
    return out, notes


def _status_kb(*fields):
    values = {}
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            key, _, rest = line.partition(":")
            if key in fields:
                values[key] = int(rest.split()[0])
    return values


def memory_part(method):
    """In a fresh process: resident-set peak growth of one bind (MB) and what it keeps."""
    cage = _import_cage()
    V, F = box_cage()
    X = ellipsoid_mesh()
    cage.bind(X[:500], V, F, method)  # loads lazily imported code before measuring
    gc.collect()
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")  # resets VmHWM to the current VmRSS (Linux 4.0+)
        reset = True
    except OSError:
        reset = False
    before = _status_kb("VmRSS", "VmHWM")
    binding = cage.bind(X, V, F, method)
    after = _status_kb("VmRSS", "VmHWM")
    base = before["VmRSS"] if reset else before["VmHWM"]
    result = {"peak_mb": (after["VmHWM"] - base) / 1024.0,
              "retained_mb": (after["VmRSS"] - before["VmRSS"]) / 1024.0,
              "rss_before_mb": before["VmRSS"] / 1024.0, "hwm_reset": reset}
    del binding
    return result


def _run_part(part):
    """Run ``--part PART`` in a fresh interpreter; returns its JSON answer."""
    with tempfile.TemporaryDirectory(prefix="logexp_bench_cage_") as tmp:
        answer = os.path.join(tmp, "answer.json")
        cmd = [sys.executable, os.path.abspath(__file__), "--part", part, "--answer", answer]
        proc = subprocess.run(cmd, cwd=tmp, stdin=subprocess.DEVNULL, capture_output=True,
                              text=True, timeout=PART_TIMEOUT, check=False)
        if proc.returncode != 0 or not os.path.isfile(answer):
            raise RuntimeError(f"bench_cage --part {part} failed (exit {proc.returncode}):\n"
                               f"{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}")
        with open(answer, encoding="utf-8") as fh:
            return json.load(fh)


def run(quick=False):
    """All cage metrics, {name: number}; prints a table of medians with min and max."""
    started = time.perf_counter()
    stats, notes = {}, {}
    memory = _run_part("memory-mvc")
    stats["cage_bind_peak_mb_100k"] = {"median": memory["peak_mb"], "n": 1}
    stats["cage_bind_retained_mb_100k"] = {"median": memory["retained_mb"], "n": 1}
    logexp_memory = _run_part("memory-logexp")
    stats["cage_logexp_bind_peak_mb_100k"] = {"median": logexp_memory["peak_mb"], "n": 1}
    stats["cage_logexp_bind_retained_mb_100k"] = {"median": logexp_memory["retained_mb"],
                                                  "n": 1}
    notes["memory"] = memory
    core, core_notes = core_part(quick)
    stats.update(core)
    notes.update(core_notes)
    _print_table(stats, notes, time.perf_counter() - started)
    return {name: s["median"] for name, s in stats.items()}


def _print_table(stats, notes, seconds):
    print(f"bench_cage: {notes['points']:,} points inside a cage of {notes['cage_triangles']} "
          f"triangles ({notes['cage_vertices']} vertices), {seconds:.0f} s; load "
          f"{os.getloadavg()[0]:.2f}")
    print(f"  {'metric':42s} {'median':>10s} {'min':>10s} {'max':>10s} {'n':>3s} {'goal':>8s}")
    for name, s in stats.items():
        lo = f"{s['min']:10.4g}" if "min" in s else f"{'':10s}"
        hi = f"{s['max']:10.4g}" if "max" in s else f"{'':10s}"
        goal = "".join(f"{op}{value:g}" for op, value in GOALS.get(name, [])
                       if not isinstance(value, str))
        print(f"  {name:42s} {s['median']:10.4g} {lo} {hi} {s['n']:3d} {goal:>8s}")
    memory = notes["memory"]
    how = ("VmHWM reset via /proc/self/clear_refs, minus VmRSS before" if memory["hwm_reset"]
           else "VmHWM after minus VmHWM before (reset refused: a lower bound)")
    print(f"  peak memory: fresh process, {how}; RSS before {memory['rss_before_mb']:.0f} MB")
    print(f"  checks: {notes['outside']} points outside; mean value affine error "
          f"{notes['mvc_affine_error_rel']:.1e} of the size; log-exp weights "
          f"{100 * notes['logexp_weight_density']:.0f}% nonzero")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--part", choices=("memory-mvc", "memory-logexp"),
                        help="run one part in this process (used by run())")
    parser.add_argument("--answer", help="with --part: write the part's JSON here")
    parser.add_argument("--quick", action="store_true", help="one bind, 7 frames")
    args = parser.parse_args(argv)
    if args.part is None:
        print(json.dumps(run(quick=args.quick), indent=1))
        return 0
    answer = memory_part(args.part.split("-", 1)[1])
    with open(args.answer, "w", encoding="utf-8") as fh:
        json.dump(answer, fh)
    return 0


if __name__ == "__main__":
    sys.exit(main())
