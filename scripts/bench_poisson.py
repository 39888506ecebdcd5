"""Benchmark of Poisson mesh editing (core/poisson.py) on a ~100k-vertex bar, with libigl's ARAP
on the same fixed vertices as the peer.

    .venv/bin/python scripts/bench_poisson.py [--repeats 7] [--json out.json]

``run()`` returns the metrics for ``.bench/results.json``:

- ``edit_bind_s_100k``: ``poisson.bind`` (weights + factorisation), median over the repeats;
- ``edit_update_ms_100k``: one ``PoissonPlan.solve`` for a new handle transform (blend, right-hand
  side, back-substitution), median over a sweep of bends each seen once;
- ``igl_arap_solve_ms_100k``: ``igl.arap_solve`` with 10 iterations, same fixed vertices and
  targets, median over the repeats;

plus figures that explain them (the update with a non-uniform scale, with the SuperLU fallback
when cholespy is missing, the biharmonic bind, the per-face stretch of both results after a 90 deg
bend). The machine is shared: medians, with the fastest run beside.
"""

import argparse
import json
import os
import sys
import time

import numpy as np

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if REPO_ROOT not in sys.path:
    sys.path.insert(0, REPO_ROOT)

from core import poisson


def box_bar(length=8.0, width=1.0, cells=54):
    """Closed box bar along x, cross-section width x width, ``cells`` edges per unit of width:
    six grid sides welded at their shared borders. cells=54 gives 99 146 vertices."""
    h = width / cells
    nx = round(length / h)
    sides = []

    def grid(origin, du, dv, nu, nv):
        u, v = np.meshgrid(np.arange(nu + 1), np.arange(nv + 1), indexing="ij")
        P = origin + u[..., None] * du + v[..., None] * dv
        idx = np.arange((nu + 1) * (nv + 1)).reshape(nu + 1, nv + 1)
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
        return P.reshape(-1, 3), np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])

    half = 0.5 * width
    X, Y, Z = np.eye(3)
    for origin, du, dv, nu, nv in (
            ((0, -half, -half), X * h, Y * h, nx, cells),      # bottom
            ((0, -half, half), Y * h, X * h, cells, nx),       # top
            ((0, -half, -half), Z * h, X * h, cells, nx),      # side y = -w/2
            ((0, half, -half), X * h, Z * h, nx, cells),       # side y = +w/2
            ((0, -half, -half), Y * h, Z * h, cells, cells),   # cap x = 0
            ((length, -half, -half), Z * h, Y * h, cells, cells)):  # cap x = L
        sides.append(grid(np.asarray(origin, dtype=float), du, dv, nu, nv))
    offset = np.cumsum([0] + [len(P) for P, _ in sides[:-1]])
    V = np.concatenate([P for P, _ in sides])
    F = np.concatenate([T + o for (_, T), o in zip(sides, offset)])
    # Weld the borders: vertices on a lattice of spacing h, keyed by their lattice coordinates.
    key = np.round((V - V.min(axis=0)) / h).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return V[first], inverse.reshape(-1)[F].astype(np.int64)


def bend(length, degrees):
    """4x4 map of the far end turned about z and carried to where an arc of the bar puts it."""
    turn = np.radians(degrees)
    radius = length / turn
    R = np.array([[np.cos(turn), -np.sin(turn), 0.0], [np.sin(turn), np.cos(turn), 0.0],
                  [0.0, 0.0, 1.0]])
    end = np.array([length, 0.0, 0.0])
    target = np.array([radius * np.sin(turn), radius * (1.0 - np.cos(turn)), 0.0])
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = target - R @ end
    return M


def _timed(func, repeats):
    times = []
    result = None
    for i in range(repeats):
        start = time.perf_counter()
        result = func(i)
        times.append(time.perf_counter() - start)
    return np.asarray(times), result


def run(repeats=7, verbose=True):
    """Measure, print a table (when ``verbose``) and return the metrics dict."""
    import igl

    repeats = max(5, int(repeats))
    V, F = box_bar()
    length = float(V[:, 0].max())
    x = V[:, 0]
    anchor = np.flatnonzero(x <= 0.02 * length + 1e-9)
    handle = np.flatnonzero(x >= 0.98 * length - 1e-9)

    bind_times, plan = _timed(lambda i: poisson.bind(V, F, anchor, [handle]), repeats)
    bind2_times, _ = _timed(lambda i: poisson.bind(V, F, anchor, [handle], order=2), 2)

    plan.evaluate(bend(length, 45.0)[None])  # first call: allocations, caches
    sweep = 4 * repeats
    angles = np.linspace(10.0, 90.0, sweep)
    update_times, _ = _timed(lambda i: plan.evaluate(bend(length, angles[i])[None]), sweep)
    stretchy = np.diag([1.4, 0.8, 1.1, 1.0])
    stretch_times, _ = _timed(lambda i: plan.evaluate((bend(length, angles[i]) @ stretchy)[None]),
                              sweep)

    fallback = poisson.bind(V, F, anchor, [handle], backend="superlu")
    fallback.evaluate(bend(length, 45.0)[None])
    superlu_times, _ = _timed(lambda i: fallback.evaluate(bend(length, angles[i])[None]), sweep)
    del fallback

    M = bend(length, 90.0)
    ours = plan.evaluate(M[None])
    ours_stretch = plan.distortion(ours).stretch

    fixed = np.concatenate([anchor, handle])
    bc = np.concatenate([V[anchor], V[handle] @ M[:3, :3].T + M[:3, 3]])
    data = igl.ARAPData()
    data.max_iter = 10
    start = time.perf_counter()
    igl.arap_precomputation(V, F, 3, fixed.astype(np.int32), data)
    arap_pre = time.perf_counter() - start
    arap_times, arap = _timed(lambda i: igl.arap_solve(bc, data, V), repeats)
    arap_stretch = poisson.face_distortion(V, F, arap).stretch

    metrics = {
        "edit_update_ms_100k": float(np.median(update_times) * 1e3),
        "edit_bind_s_100k": float(np.median(bind_times)),
        "igl_arap_solve_ms_100k": float(np.median(arap_times) * 1e3),
        "edit_update_stretch_ms_100k": float(np.median(stretch_times) * 1e3),
        "edit_update_superlu_ms_100k": float(np.median(superlu_times) * 1e3),
        "edit_bind_order2_s_100k": float(np.median(bind2_times)),
        "edit_stretch_p99_100k": float(np.nanpercentile(ours_stretch, 99)),
        "igl_arap_stretch_p99_100k": float(np.nanpercentile(arap_stretch, 99)),
    }
    if verbose:
        ms = 1e3
        stretch_text = (f"ours {np.nanpercentile(ours_stretch, 99):.3f}/"
                        f"{np.nanmax(ours_stretch):.3f}, ARAP "
                        f"{np.nanpercentile(arap_stretch, 99):.3f}/{np.nanmax(arap_stretch):.3f}")
        rows = [
            ("mesh", (f"{len(V)} vertices, {len(F)} faces; anchor {len(anchor)}, "
                      f"handle {len(handle)} vertices")),
            ("solver backend", plan.backend),
            ("bind (order 1)", f"{np.median(bind_times):.3f} s  (fastest {bind_times.min():.3f})"),
            ("bind (order 2)", f"{np.median(bind2_times):.3f} s"),
            ("update, rigid handle", (f"{np.median(update_times) * ms:.1f} ms  "
                                     f"(fastest {update_times.min() * ms:.1f}, goal 33)")),
            ("update, stretched handle", (f"{np.median(stretch_times) * ms:.1f} ms  "
                                         f"(fastest {stretch_times.min() * ms:.1f})")),
            ("update, SuperLU backend", (f"{np.median(superlu_times) * ms:.1f} ms  "
                                        f"(fastest {superlu_times.min() * ms:.1f})")),
            ("igl ARAP precompute", f"{arap_pre:.3f} s"),
            ("igl ARAP solve, 10 it.", (f"{np.median(arap_times) * ms:.0f} ms  "
                                       f"(fastest {arap_times.min() * ms:.0f})")),
            ("|log S| 90 deg bend, p99/max", stretch_text),
        ]
        width = max(len(k) for k, _ in rows)
        for key, value in rows:
            print(f"{key:<{width}}  {value}")
    return metrics


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", help="also write the metrics to this file")
    args = parser.parse_args(argv)
    metrics = run(repeats=args.repeats)
    print(json.dumps(metrics, indent=2))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(metrics, f, indent=2)


if __name__ == "__main__":
    main()
