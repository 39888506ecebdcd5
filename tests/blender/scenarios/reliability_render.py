"""Animation renders of the live tools show every frame's result (test_reliability_render.py).

Each scenario animates one live tool over frames 1..4, renders them with
``render.render(animation=True)`` (what ``blender -b file -a`` does) and then each frame as a
still (``frame_set`` + ``render.render(write_still=True)``), and returns the pictures and, per
frame, the result key as it was when the frame had been rendered (a ``render_post`` handler
reads it) beside the tool's own evaluation of that frame.
"""

import math
import os

import bpy
import numpy as np

from scenarios import addon, cage, edit, morph, scene

FRAMES = (1, 2, 3, 4)
SIZE = 48


def _camera(location, rotation_deg):
    sc = bpy.context.scene
    scene.workbench_camera(location, rotation_deg, SIZE)
    sc.display.render_aa = "OFF"  # a pixel is one sample: equal scenes give equal pictures
    sc.render.resolution_percentage = 100
    sc.render.image_settings.file_format = "PNG"
    sc.frame_start, sc.frame_end = FRAMES[0], FRAMES[-1]


def _pixels(path):
    image = bpy.data.images.load(path)
    try:
        return np.array(image.pixels[:], dtype=np.float64).reshape(SIZE, SIZE, -1)[..., :3]
    finally:
        bpy.data.images.remove(image)


def _render(obj, result_name, runtime, out):
    """Render the animation, then the stills; the pictures, the key at each render and the
    tool's own evaluation of each frame."""
    sc = bpy.context.scene
    recorded = {}

    def record(scene_, *_args):
        recorded.setdefault(scene_.frame_current, []).append(
            addon.bridge.key_positions(obj, result_name))

    bpy.app.handlers.render_post.append(record)
    sc.frame_set(2)  # the render starts from another frame than its first
    sc.render.filepath = os.path.join(out, "anim_")
    bpy.ops.render.render(animation=True)
    animation_keys = {f: recorded[f][0] for f in FRAMES}
    animation = {f: _pixels(os.path.join(out, f"anim_{f:04d}.png")) for f in FRAMES}
    recorded.clear()
    stills, still_keys, own = {}, {}, {}
    for f in FRAMES:
        sc.frame_set(f)
        own[f] = runtime.evaluate(obj)  # final quality, from the settings of this frame
        sc.render.filepath = os.path.join(out, f"still_{f}.png")
        bpy.ops.render.render(write_still=True)
        stills[f] = _pixels(os.path.join(out, f"still_{f}.png"))
        still_keys[f] = recorded[f][-1]
    bpy.app.handlers.render_post.remove(record)
    return {"frames": list(FRAMES), "animation": [animation[f] for f in FRAMES],
            "stills": [stills[f] for f in FRAMES],
            "animation_keys": [animation_keys[f] for f in FRAMES],
            "still_keys": [still_keys[f] for f in FRAMES], "own": [own[f] for f in FRAMES]}


def render_morph(out):
    """A bar bending with a keyed factor 0 -> 1 over frames 1..4."""
    obj, X, B = morph.make_bar()
    ret, msg = morph.bind(obj)
    morph.key_factor(obj, frames=(1, 4), values=(0.0, 1.0))
    scene.make_linear(obj)
    _camera((0, -12, 0), (90, 0, 0))
    out_ = _render(obj, "LogExp Morph", addon.morph_live.runtime, out)
    return dict(out_, ret=ret, msg=msg)


def render_morph_driven(out):
    """The factor driven (not keyed): a driver ``(frame - 1) / 3`` on Factor, as a rigger
    wires a slider to a control."""
    obj, X, B = morph.make_bar()
    ret, msg = morph.bind(obj)
    driver = obj.driver_add(obj.logexp_morph.path_from_id("factor")).driver
    driver.type = "SCRIPTED"
    driver.expression = "(frame - 1) / 3"
    _camera((0, -12, 0), (90, 0, 0))
    out_ = _render(obj, "LogExp Morph", addon.morph_live.runtime, out)
    return dict(out_, ret=ret, msg=msg)


def render_morph_blend(out):
    """The N-way blend: a keyed weight 0 -> 1 over frames 1..4."""
    obj, X, B = morph.make_bar()
    s = obj.logexp_morph
    s.mode = "BLEND"
    s.blend_keys.add().key = "Bend"
    ret, msg = scene.run_op(bpy.ops.logexp.morph_bind)
    item = s.blend_keys[0]
    for frame, w in ((1, 0.0), (4, 1.0)):
        item.weight = w
        obj.keyframe_insert(item.path_from_id("weight"), frame=frame)
    scene.make_linear(obj)
    _camera((0, -12, 0), (90, 0, 0))
    out_ = _render(obj, "LogExp Morph", addon.morph_live.runtime, out)
    return dict(out_, ret=ret, msg=msg)


def render_edit(out):
    """A bar whose top follows a control (an empty) keyed from 0 to 90 degrees."""
    obj, X, groups, ctrl, ret, msg = edit.bar_with_control()
    ctrl.keyframe_insert("rotation_euler", frame=1)
    ctrl.rotation_euler = (math.radians(90), 0, 0)
    ctrl.keyframe_insert("rotation_euler", frame=4)
    scene.make_linear(ctrl)
    _camera((12, 0, 0), (90, 0, 90))
    out_ = _render(obj, "LogExp Edit", addon.edit_live.runtime, out)
    return dict(out_, ret=ret, msg=msg)


def render_cage(out, hidden=False):
    """A ball in a cage keyed upwards by 1 over frames 1..4; the cage drawn as a wire, or
    disabled in renders (as the cages the extension makes are)."""
    ball, cage_obj = cage.make_scene("MVC")
    ret, msg = cage.bind()
    cage_obj.display_type = "WIRE"
    cage_obj.hide_render = hidden
    cage_obj.keyframe_insert("location", frame=1)
    cage_obj.location.z = 1.0
    cage_obj.keyframe_insert("location", frame=4)
    scene.make_linear(cage_obj)
    _camera((0, -8, 0.5), (90, 0, 0))
    out_ = _render(ball, "LogExp Cage", addon.cage_live.runtime, out)
    return dict(out_, ret=ret, msg=msg)


def render_cage_hidden(out):
    """The cage disabled in renders: the render's depsgraph must still animate it."""
    return render_cage(out, hidden=True)


def render(out, tool):
    """The render check of one live tool: ``tool`` is morph, morph_driven, morph_blend, edit,
    cage or cage_hidden."""
    return {"morph": render_morph, "morph_driven": render_morph_driven,
            "morph_blend": render_morph_blend, "edit": render_edit,
            "cage": render_cage, "cage_hidden": render_cage_hidden}[tool](out)
