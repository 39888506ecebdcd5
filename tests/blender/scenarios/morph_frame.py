"""Live morph frames of several objects written through the bridge (test_morph_frame.py)."""

import bpy

from scenarios import morph
from scenarios.scene import evaluated, select_only


def objects_of_different_sizes_keep_their_own_frames():
    """Two bound bars of different vertex counts, keyed differently, stepped through frames
    (forwards, back, and a repeated frame): every frame's evaluated mesh of each, beside the
    core's morph at the factor Blender animated."""
    bars = [morph.make_bar("BarA", bend_deg=150.0, cuts=10),
            morph.make_bar("BarB", bend_deg=90.0, cuts=6)]
    keyed = [((1, 24), (0.0, 1.0)), ((1, 24), (1.0, 0.2))]
    out = {"counts": [len(X) for _, X, _ in bars], "rets": [], "frames": []}
    plans = []
    for (obj, X, B), (frames, values) in zip(bars, keyed):
        select_only(obj)
        out["rets"].append(morph.bind(obj))
        morph.key_factor(obj, frames, values)
        plans.append(morph.core_plan(obj, X, B))
    for frame in (5, 12, 19, 3, 12):
        bpy.context.scene.frame_set(frame)
        rows = []
        for (obj, _, _), plan in zip(bars, plans):
            factor = obj.logexp_morph.factor
            rows.append({"factor": factor, "live": evaluated(obj),
                         "core": plan.evaluate(factor)})
        out["frames"].append({"frame": frame, "objects": rows})
    return out
