"""Poisson mesh editing (core.poisson) on a closed box bar of 99,146 vertices, anchored at its
first 2 % along x and moved by its last 2 %, with libigl's ARAP on the same fixed vertices.

- ``edit_bind_s_100k``: ``poisson.bind`` (weights and factorisation), median of 7;
- ``edit_update_ms_100k``: one ``plan.evaluate`` in the harmonic mode for a new handle
  transform (a bend of 10..90 deg, each seen once), median of 28; also with a non-uniform
  scale and with SuperLU;
- ``edit_arap_live_ms_100k`` / ``edit_arap_final_ms_100k``: the ARAP mode (the default) at
  live quality (its default iterations, each update started again from the log-exp solution)
  and at final quality (converged), with its stretch;
- ``edit_arap_live_warm1_ms_100k`` / ``edit_arap_live_warm_ms_100k``: live updates as the
  viewport makes them (``warm=True``: each continues from the last), over a drag of 1 deg per
  update, at 1 iteration and at the default live iterations, median of 28;
- ``igl_arap_solve_ms_100k``: ``igl.arap_solve`` with 10 iterations, median of 7;
- the order-2 bind and the 99th percentile of the per-face stretch of both after a 90 deg bend.
"""

import time

import numpy as np

from ..common import process as P
from ..common.meshes import bend_map, box_bar

REPEATS = 7


def bar_groups(cells=54):
    """The bar (``cells`` edges per width), its length and the anchor and handle vertices."""
    V, F = box_bar(cells=cells)
    length = float(V[:, 0].max())
    return (V, F, length, np.flatnonzero(V[:, 0] <= 0.02 * length + 1e-9),
            np.flatnonzero(V[:, 0] >= 0.98 * length - 1e-9))


def _timed(func, count):
    times = []
    for i in range(count):
        t0 = time.perf_counter()
        func(i)
        times.append(time.perf_counter() - t0)
    return np.asarray(times)


def run():
    import igl

    from core import mesh, poisson

    V, F, length, anchor, handle = bar_groups()
    bind_times, plan = P.seconds(
        lambda: poisson.bind(V, F, anchor, [handle], mode="harmonic"), REPEATS)
    bind2_times, _ = P.seconds(
        lambda: poisson.bind(V, F, anchor, [handle], order=2, mode="harmonic"), 2)
    angles = np.linspace(10.0, 90.0, 4 * REPEATS)
    stretchy = np.diag([1.4, 0.8, 1.1, 1.0])
    plan.evaluate(bend_map(length, 45.0)[None])  # first call: allocations, caches
    update = _timed(lambda i: plan.evaluate(bend_map(length, angles[i])[None]), len(angles))
    stretched = _timed(lambda i: plan.evaluate((bend_map(length, angles[i]) @ stretchy)[None]),
                       len(angles))
    fallback = poisson.bind(V, F, anchor, [handle], backend="superlu", mode="harmonic")
    fallback.evaluate(bend_map(length, 45.0)[None])
    superlu = _timed(lambda i: fallback.evaluate(bend_map(length, angles[i])[None]),
                     len(angles))
    fallback = None

    M = bend_map(length, 90.0)
    ours = plan.distortion(plan.evaluate(M[None])).stretch
    arap_plan = poisson.bind(V, F, anchor, [handle])
    live = arap_plan.live_iterations
    arap_plan.evaluate(bend_map(length, 45.0)[None], iterations=live)
    arap_live = _timed(lambda i: arap_plan.evaluate(bend_map(length, angles[i])[None],
                                                    iterations=live), REPEATS)
    drag = 46.0 + np.arange(8 * REPEATS)  # 1 deg per update, as a control dragged
    arap_plan.evaluate(bend_map(length, 45.0)[None], iterations=1, warm=True)
    warm1 = _timed(lambda i: arap_plan.evaluate(bend_map(length, drag[i])[None], iterations=1,
                                                warm=True), 4 * REPEATS)
    warm = _timed(lambda i: arap_plan.evaluate(bend_map(length, drag[4 * REPEATS + i])[None],
                                               iterations=live, warm=True), 4 * REPEATS)
    t0 = time.perf_counter()
    arap_final_X = arap_plan.evaluate(M[None], iterations=None)
    arap_final = time.perf_counter() - t0
    ours_arap = arap_plan.distortion(arap_final_X).stretch
    data = igl.ARAPData()
    data.max_iter = 10
    t0 = time.perf_counter()
    igl.arap_precomputation(V, F, 3, np.concatenate([anchor, handle]).astype(np.int32), data)
    arap_pre = time.perf_counter() - t0
    bc = np.concatenate([V[anchor], V[handle] @ M[:3, :3].T + M[:3, 3]])
    arap_out = []
    arap = _timed(lambda i: arap_out.append(igl.arap_solve(bc, data, V)), REPEATS)
    theirs = mesh.face_distortion(V, arap_out[-1], F).stretch

    def line(times, unit=1e3, digits=1):
        return f"{np.median(times) * unit:.{digits}f} (fastest {times.min() * unit:.{digits}f})"

    for key, value in (
            ("mesh", (f"{len(V)} vertices, {len(F)} faces; anchor {len(anchor)}, handle "
                      f"{len(handle)} vertices")),
            ("solver backend", plan.backend),
            ("bind (order 1), s", line(np.asarray(bind_times), 1, 3)),
            ("bind (order 2), s", f"{np.median(bind2_times):.3f}"),
            ("update, rigid handle, ms", line(update) + ", goal 33"),
            ("update, stretched handle, ms", line(stretched)),
            ("update, SuperLU backend, ms", line(superlu)),
            ("igl ARAP precompute, s", f"{arap_pre:.3f}"),
            ("igl ARAP solve, 10 it., ms", line(arap, digits=0)),
            ("ARAP mode live / final, ms", f"{line(arap_live, digits=0)} / "
                                           f"{arap_final * 1e3:.0f}"),
            ("ARAP live in a drag, 1 it., ms", line(warm1) + ", goal 33"),
            (f"ARAP live in a drag, {live} it., ms", line(warm)),
            ("|log S| 90 deg bend, p99/max", (f"ours {np.nanpercentile(ours, 99):.3f}/"
                                              f"{np.nanmax(ours):.3f}, ARAP "
                                              f"{np.nanpercentile(theirs, 99):.3f}/"
                                              f"{np.nanmax(theirs):.3f}"))):
        print(f"{key:<30}  {value}")
    return {
        "edit_update_ms_100k": float(np.median(update) * 1e3),
        "edit_bind_s_100k": float(np.median(bind_times)),
        "igl_arap_solve_ms_100k": float(np.median(arap) * 1e3),
        "edit_update_stretch_ms_100k": float(np.median(stretched) * 1e3),
        "edit_update_superlu_ms_100k": float(np.median(superlu) * 1e3),
        "edit_bind_order2_s_100k": float(np.median(bind2_times)),
        "edit_stretch_p99_100k": float(np.nanpercentile(ours, 99)),
        "igl_arap_stretch_p99_100k": float(np.nanpercentile(theirs, 99)),
        "edit_arap_live_ms_100k": float(np.median(arap_live) * 1e3),
        "edit_arap_live_warm1_ms_100k": float(np.median(warm1) * 1e3),
        "edit_arap_live_warm_ms_100k": float(np.median(warm) * 1e3),
        "edit_arap_final_ms_100k": float(arap_final * 1e3),
        "edit_arap_stretch_p99_100k": float(np.nanpercentile(ours_arap, 99)),
    }
