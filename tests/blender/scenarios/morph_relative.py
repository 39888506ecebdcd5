"""N-way blends of keys Relative To other keys (test_morph_relative.py)."""

import math

import bpy
import numpy as np

from scenarios import addon
from scenarios.morph import make_bar
from scenarios.scene import evaluated, run_op


def _bent(X, degrees):
    """The bar of ``make_bar`` bent by ``degrees`` in xz along its whole length."""
    if degrees == 0:
        return X.copy()
    R = 4.0 / math.radians(degrees)
    th = (X[:, 2] + 2.0) / R
    return np.c_[R - (R - X[:, 0]) * np.cos(th), X[:, 1], (R - X[:, 0]) * np.sin(th) - 2.0]


def correction_on_top(weights):
    """Bend (150 degrees) and More (300 degrees, sculpted Relative To Bend) in one blend."""
    obj, X, B = make_bar(bend_deg=150.0)
    M = _bent(X, 300.0)
    more = obj.shape_key_add(name="More", from_mix=False)
    addon.bridge.set_shape_key_positions(more, M)
    more.relative_key = obj.data.shape_keys.key_blocks["Bend"]
    s = obj.logexp_morph
    s.mode = "BLEND"
    for name in ("Bend", "More"):
        s.blend_keys.add().key = name
    ret, msg = run_op(bpy.ops.logexp.morph_bind)
    faces = addon.bridge.triangles(obj.data)
    composed = addon.core_morph.bind_blend(X, [B, M], faces, relative_to=[None, 0])
    whole = addon.core_morph.bind(X, M, faces)  # the two-key morph of the whole bend
    out = {"ret": ret, "msg": msg, "rest": X, "frames": []}
    for w in weights:
        for item, value in zip(s.blend_keys, w):
            item.weight = value
        out["frames"].append({
            "weights": w, "live": evaluated(obj), "core": composed.evaluate(np.array(w)),
            "linear": X + w[0] * (B - X) + w[1] * (M - B),
            "whole": whole.evaluate((w[0] + w[1]) / 2.0),
            "expected": _bent(X, 150.0 * (w[0] + w[1]))})
    return out


def relative_loop_is_refused():
    obj, X, B = make_bar()
    T = obj.shape_key_add(name="Twist", from_mix=False)
    addon.bridge.set_shape_key_positions(T, B + 0.1)
    blocks = obj.data.shape_keys.key_blocks
    blocks["Bend"].relative_key = T
    T.relative_key = blocks["Bend"]
    s = obj.logexp_morph
    s.mode = "BLEND"
    for name in ("Bend", "Twist"):
        s.blend_keys.add().key = name
    before = {k.name: addon.bridge.shape_key_positions(k) for k in blocks}
    ret, msg = run_op(bpy.ops.logexp.morph_bind)
    after = {k.name: addon.bridge.shape_key_positions(k) for k in obj.data.shape_keys.key_blocks}
    return {"ret": ret, "msg": msg, "before": before, "after": after,
            "mute": [k.mute for k in obj.data.shape_keys.key_blocks]}
