"""`make bench-scale`: the production-scale table of issue 15, each figure beside Blender's own
tool measured in the same run. Long (tens of minutes on two shared cores), so not part of
plain `make bench`.

- morph, core (fresh process): ``bind`` of the 1M-vertex tube (500 around x 2000 along, bent
  150 deg and twisted 180) -- seconds (wall, and CPU of all threads: the steadier figure on a
  loaded machine), the resident-set peak growth and what the plan keeps -- then the frame
  ``plan.evaluate(t)`` (median of 7), then a point-cache bake of 20 frames streamed through
  ``pointcache.PC2Writer``: its own peak, and the peak of bind and bake together from before
  the bind (``pointcache_bake_peak_mb_1m_20``); then the live morph's path table
  (``plan.tabulate()``, its size) and a frame read from it (``plan.preview(t)``, median of 7);
- the same morph part on an older tree when ``LOGEXP_BENCH_BASELINE`` names one (a checkout of
  the code before a change): the ``*_baseline`` figures, the A/B of the same run;
- Blender's linear shape-key frame on the same 1M tube (``bench.morph``'s Blender part);
- cage, core: a 200k-point wavy ellipsoid in the ~250-vertex box cage of ``bench.cage``, bind
  and frame for every method; Blender's Mesh Deform on the same (``bench.cage_blender``);
- edit, core: harmonic edit of the box bar at 300k vertices (``bench.poisson``'s groups), bind
  and update; Blender's Laplacian Deform and LogExp Edit on the same bar (``bench.edit_blender``,
  two evaluations after two warm-ups: one of Laplacian Deform takes over half a minute).
"""

import os
import sys
import time

import numpy as np

from ..common import process as P
from ..common.meshes import bend_map, tube_pair, wavy_ellipsoid

RING, ROWS = 500, 2000  # the 1M tube
CAGE_RINGS, CAGE_SEGMENTS = 448, 447  # 200,256 points
BAR_CELLS = 94  # 300,424 vertices
FRAME_TS = np.linspace(0.08, 0.92, 7)
BAKE_FRAMES = 20
CAGE_FRAMES, EDIT_UPDATES = 9, 9
LAPLACIAN_EVALUATIONS = 2
PART_TIMEOUT = 3600
BASELINE_VARIABLE = "LOGEXP_BENCH_BASELINE"


def _status_mb(field):
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError(f"no {field} in /proc/self/status")


def morph_part(folder, root=None, ring=RING, rows=ROWS):
    """The 1M morph: bind, frame, streamed bake. ``root`` puts another tree's ``core`` first
    on the path (the baseline)."""
    if root:
        sys.path.insert(0, root)
    from core import morph, pointcache

    where = os.path.dirname(os.path.dirname(os.path.abspath(morph.__file__)))
    if root and os.path.realpath(where) != os.path.realpath(root):
        raise RuntimeError(f"core came from {where}, not from {root}")
    source, target, faces = tube_pair(ring=ring, rows=rows)
    morph.bind(*tube_pair(16, 12))  # loads lazily imported code first
    before = _status_mb("VmRSS")
    bound = {}

    def bind():
        t0, c0 = time.perf_counter(), time.process_time()
        bound["plan"] = morph.bind(source, target, faces)
        bound["seconds"] = time.perf_counter() - t0
        bound["cpu"] = time.process_time() - c0

    memory = P.peak_rss(bind)
    plan = bound.pop("plan")
    for t in (0.5, 0.3):
        plan.evaluate(t)
    frames = [P.ms(plan.evaluate, t)[0] for t in FRAME_TS]
    path = os.path.join(folder, "tube.pc2")

    def bake():
        with pointcache.PC2Writer(path, len(source)) as writer:
            for t in np.linspace(0.0, 1.0, BAKE_FRAMES):
                writer.append(plan.evaluate(t))

    bake_start = _status_mb("VmRSS")
    baked = P.peak_rss(bake)
    whole = max(memory["peak_mb"], bake_start - before + baked["peak_mb"])
    stats = {"morph_bind_s_1m": P.stats([bound["seconds"]]),
             "morph_bind_cpu_s_1m": P.stats([bound["cpu"]]),
             "morph_bind_peak_mb_1m": P.single(memory["peak_mb"]),
             "morph_bind_retained_mb_1m": P.single(memory["retained_mb"]),
             "morph_frame_ms_1m": P.stats(frames),
             "pointcache_bake_only_peak_mb_1m_20": P.single(baked["peak_mb"]),
             "pointcache_bake_peak_mb_1m_20": P.single(whole)}
    notes = {"vertices": len(source), "triangles": len(faces),
             "backend": plan.solver_backend, "core": where}
    if hasattr(plan, "tabulate"):  # the live morph's path table (not in older trees)
        t0 = time.perf_counter()
        table = plan.tabulate()
        stats["morph_tabulate_s_1m"] = P.stats([time.perf_counter() - t0])
        if table is not None:
            out = np.empty((len(source), 3), dtype=np.float32)
            plan.preview(0.5, out)
            stats["morph_preview_frame_ms_1m"] = P.stats(
                [P.ms(plan.preview, t, out)[0] for t in FRAME_TS])
            stats["morph_table_mb_1m"] = P.single(table.nbytes / 2**20)
            size = float(np.linalg.norm(np.ptp(source, axis=0)))
            notes["table"] = {
                "intervals": table.count, "usable": int(table.usable.sum()),
                "checked_error_rel": table.checked_error,
                "error_rel": max(float(np.abs(plan.preview(t) - plan.evaluate(t)).max())
                                 for t in FRAME_TS[:3]) / size}
    return {"stats": stats, "notes": notes}


def cage_part(folder, rings=CAGE_RINGS, segments=CAGE_SEGMENTS):
    """Every cage method on the large ellipsoid: bind, then frames as ``bench.cage`` times
    them."""
    from core import cage

    from .cage import _frames, scene

    V, F, _ = scene()
    X = wavy_ellipsoid(rings, segments)
    stats = {}
    for method, name in (("mvc", "cage"), ("green", "cage_green"), ("logexp", "cage_logexp")):
        binding = None
        t0 = time.perf_counter()
        binding = cage.bind(X, V, F, method)
        stats[f"{name}_bind_s_200k"] = P.stats([time.perf_counter() - t0])
        stats[f"{name}_frame_ms_200k"] = _frames(binding, V, CAGE_FRAMES)
    return {"stats": stats, "notes": {"points": len(X), "cage_vertices": len(V)}}


def edit_part(folder, cells=BAR_CELLS):
    """The harmonic edit of the large bar: bind, then updates at bends of 10..80 deg."""
    from core import poisson

    from .poisson import bar_groups

    V, F, length, anchor, handle = bar_groups(cells)
    t0 = time.perf_counter()
    plan = poisson.bind(V, F, anchor, [handle], mode="harmonic")
    bind_s = time.perf_counter() - t0
    plan.evaluate(bend_map(length, 45.0)[None])
    updates = [P.ms(plan.evaluate, bend_map(length, a)[None])[0]
               for a in np.linspace(10.0, 80.0, EDIT_UPDATES)]
    return {"stats": {"edit_bind_s_300k": P.stats([bind_s]),
                      "edit_update_ms_300k": P.stats(updates)},
            "notes": {"vertices": len(V)}}


def _renamed(stats, label):
    """Another bench module's figures at this size: ``_100k`` in their names becomes
    ``label``."""
    return {name.replace("_100k", label): value for name, value in stats.items()}


def run():
    started = time.perf_counter()
    table, lines = {}, []
    ours = P.run_part(__name__, "morph", PART_TIMEOUT)
    table.update(ours["stats"])
    n = ours["notes"]
    lines.append(f"morph: tube of {n['vertices']:,} vertices, {n['triangles']:,} triangles, "
                 f"solver {n['backend']}")
    baseline = os.environ.get(BASELINE_VARIABLE)
    if baseline:
        old = P.run_part(__name__, "morph", PART_TIMEOUT, root=os.path.abspath(baseline))
        table.update({f"{k}_baseline": v for k, v in old["stats"].items()})
        lines.append(f"baseline: the same morph part with core from {old['notes']['core']}")
    linear = P.run_part("scripts.bench.morph", "blender", PART_TIMEOUT, ring=RING, rows=ROWS,
                        live=False)
    table.update(_renamed({k: v for k, v in linear["stats"].items() if k.startswith("linear")},
                          "_1m"))
    lines.append(f"Blender: bpy {linear['notes']['bpy']}")
    cage = P.run_part(__name__, "cage", PART_TIMEOUT)
    table.update(cage["stats"])
    lines.append(f"cage: {cage['notes']['points']:,} points in a cage of "
                 f"{cage['notes']['cage_vertices']} vertices")
    meshdeform = P.run_part("scripts.bench.cage_blender", "meshdeform", PART_TIMEOUT,
                            rings=CAGE_RINGS, segments=CAGE_SEGMENTS)
    table.update(_renamed(meshdeform["stats"], "_200k"))
    edit = P.run_part(__name__, "edit", PART_TIMEOUT)
    table.update(edit["stats"])
    lines.append(f"edit: bar of {edit['notes']['vertices']:,} vertices")
    laplacian = P.run_part("scripts.bench.edit_blender", "blender", PART_TIMEOUT,
                           cells=BAR_CELLS, evaluations=LAPLACIAN_EVALUATIONS)
    table.update(_renamed({k: v for k, v in laplacian["stats"].items()
                           if k.startswith(("laplacian_deform", "edit_blender"))}, "_300k"))
    return P.report(f"bench scale ({time.perf_counter() - started:.0f} s)", table, lines)


PARTS = {"morph": morph_part, "cage": cage_part, "edit": edit_part}

if __name__ == "__main__":
    raise SystemExit(P.serve_part(PARTS))
