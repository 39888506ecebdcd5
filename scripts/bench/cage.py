"""The cage deformer core on 100,172 points (a wavy ellipsoid) inside a closed box cage of 480
triangles (a 7 x 6 x 6 grid per side, 242 vertices), posed with a twist and a bend whose
amount changes every frame.

- core (this process): ``cage.bind(..., "mvc")`` (median of 5) and a mean value frame
  ``evaluate`` (median of 21 poses); the same for Green coordinates and for log-exp (one bind
  each; log-exp frames with global strengths and with a per-face stretch strength);
- memory (fresh processes): the resident-set peak growth of one mean value bind and of one
  log-exp bind, and what each binding keeps;
- 200k points (a fresh process; issue 15's cage rows): the same cage around a finer wavy
  ellipsoid (200,256 points), one mean value bind and one log-exp bind, their frames;
- Make Cage (``cage_make.enclosing_cage``, default 200 faces) around the 100k-vertex wavy
  ellipsoid mesh (median of 3).
"""

import gc
import time

import numpy as np

from ..common import process as P
from ..common.meshes import box_cage, cage_pose, grid_quads, triangles, wavy_ellipsoid

BIND_REPEATS, FRAMES = 5, 21
MAKE_REPEATS = 3
# The 200k ellipsoid: rings x segments points.
RINGS_200K, SEGMENTS_200K = 448, 447
PART_TIMEOUT = 900


def scene():
    """The cage (vertices, triangles) and the points inside."""
    V, quads = box_cage((1.2, 1.0, 1.6), (7, 6, 6))
    return V, triangles(quads), wavy_ellipsoid()


def _frames(binding, V, count, **strengths):
    amounts = np.linspace(0.2, 1.2, count)
    for a in amounts[:3]:  # warm-up: first calls page in their temporaries
        binding.evaluate(cage_pose(V, a), **strengths)
    times = []
    for a in amounts:
        Vd = cage_pose(V, a)
        times.append(P.ms(binding.evaluate, Vd, **strengths)[0])
    return P.stats(times)


def core_part():
    from core import cage

    V, F, X = scene()
    out, notes = {}, {"points": len(X), "cage_vertices": len(V), "cage_triangles": len(F)}
    binds, binding = P.seconds(lambda: cage.bind(X, V, F, "mvc"), BIND_REPEATS)
    out["cage_bind_s_100k"] = P.stats(binds)
    notes["outside"] = int(binding.outside.sum())
    A = np.array([[1.1, 0.2, -0.1], [0.0, 0.9, 0.3], [0.1, -0.2, 1.2]])
    notes["mvc_affine_error_rel"] = float(np.abs(binding.evaluate(V @ A.T) - X @ A.T).max()
                                          / np.linalg.norm(np.ptp(X, axis=0)))
    out["cage_frame_ms_100k"] = _frames(binding, V, FRAMES)
    for method in ("green", "logexp"):
        binding = None
        gc.collect()
        t0 = time.perf_counter()
        binding = cage.bind(X, V, F, method)
        out[f"cage_{method}_bind_s_100k"] = P.stats([time.perf_counter() - t0])
        out[f"cage_{method}_frame_ms_100k"] = _frames(binding, V, FRAMES)
    regions = np.where(V[F][:, :, 2].mean(axis=1) > 0.8, 0.0, 1.0)
    out["cage_logexp_regions_frame_ms_100k"] = _frames(binding, V, FRAMES, stretch=regions)
    W = binding.face_weights  # dense (n, nf), made on request: after the timings
    notes["logexp_weight_density"] = np.count_nonzero(W) / W.size
    binding = W = None
    gc.collect()
    out["cage_make_s_100k"] = P.stats(_make_cage_seconds())
    return out, notes


def _make_cage_seconds():
    from core import cage, cage_make

    X, F = wavy_ellipsoid(), triangles(grid_quads(317, 316))
    times, (V, T) = P.seconds(lambda: cage_make.enclosing_cage(X, F), MAKE_REPEATS)
    binding = cage.bind(X[::50], V, T, "mvc")  # what Make Cage offers to: Bind works
    if binding.outside.any():
        raise RuntimeError("Make Cage left points outside its cage")
    return times


def scale_part(folder=None):
    """Issue 15's cage rows: 200k points, the same ~250-vertex cage."""
    from core import cage

    V, quads = box_cage((1.2, 1.0, 1.6), (7, 6, 6))
    F, X = triangles(quads), wavy_ellipsoid(RINGS_200K, SEGMENTS_200K)
    out = {"points": len(X)}
    for method, key in (("mvc", ""), ("logexp", "_logexp")):
        binding = None
        gc.collect()
        t0 = time.perf_counter()
        binding = cage.bind(X, V, F, method)
        out[f"cage{key}_bind_s_200k"] = time.perf_counter() - t0
        out[f"cage{key}_frame_ms_200k"] = _frames(binding, V, FRAMES)
    return out


def memory_part(method, folder):
    from core import cage

    V, F, X = scene()
    cage.bind(X[:500], V, F, method)  # loads lazily imported code first
    return P.peak_rss(lambda: cage.bind(X, V, F, method))


def run():
    started = time.perf_counter()
    memory = P.run_part(__name__, "memory", PART_TIMEOUT, method="mvc")
    logexp = P.run_part(__name__, "memory", PART_TIMEOUT, method="logexp")
    table = {"cage_bind_peak_mb_100k": P.single(memory["peak_mb"]),
             "cage_bind_retained_mb_100k": P.single(memory["retained_mb"]),
             "cage_logexp_bind_peak_mb_100k": P.single(logexp["peak_mb"]),
             "cage_logexp_bind_retained_mb_100k": P.single(logexp["retained_mb"])}
    scale = P.run_part(__name__, "scale", PART_TIMEOUT)
    notes_200k = scale.pop("points")
    for key, value in scale.items():
        table[key] = P.single(value) if key.endswith("_s_200k") else value
    core, notes = core_part()
    table.update(core)
    return P.report(
        f"bench cage: {notes['points']:,} points inside a cage of {notes['cage_triangles']} "
        f"triangles ({notes['cage_vertices']} vertices), {time.perf_counter() - started:.0f} s",
        table, [P.peak_note(memory),
                (f"checks: {notes['outside']} points outside; mean value affine error "
                 f"{notes['mvc_affine_error_rel']:.1e} of the size; log-exp weights "
                 f"{100 * notes['logexp_weight_density']:.0f}% nonzero"),
                f"200k rows: {notes_200k:,} points in the same cage"])


if __name__ == "__main__":
    raise SystemExit(P.serve_part({"memory": memory_part, "scale": scale_part}))
