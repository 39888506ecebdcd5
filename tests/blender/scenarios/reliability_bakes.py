"""Bakes that are all-or-nothing, stream to disk, keep paths relative to the .blend, and a
command line that checks before it writes (test_reliability_bakes.py; issue 13 rows 8, 11,
14, 15)."""

import contextlib
import hashlib
import io
import os

import addon_utils
import bpy
import numpy as np

from scenarios import addon, edit, morph, scene
from scenarios.scene import evaluated, run_op, select_only, shape_key_names


def _files(folder):
    """{name: size} of the files in ``folder`` (the .blend files left out)."""
    return {name: os.path.getsize(os.path.join(folder, name)) for name in os.listdir(folder)
            if os.path.isfile(os.path.join(folder, name))
            and not name.endswith((".blend", ".blend1"))}


def _digest(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def _state(obj):
    """What a failed bake must leave as it was."""
    keys = obj.data.shape_keys
    drivers = keys.animation_data.drivers if keys and keys.animation_data else []
    return {"keys": [(k.name, k.mute, round(k.value, 6)) for k in keys.key_blocks]
            if keys else [],
            "drivers": sorted(fc.data_path for fc in drivers),
            "props": sorted(k for k in obj.keys()),
            "fcurves": sorted(fc.data_path for fc in scene.fcurves(obj)),
            "modifiers": [m.name for m in obj.modifiers]}


def inbetween_bake_with_names_that_need_escaping(names):
    """One bar per target key name; each is bound, its factor keyed 0 -> 1 over 1..21, and
    baked to in-betweens. Then, without the extension, each slider is checked at frame 11 and
    at 0.5 against the core."""
    out = []
    bars = []
    for i, name in enumerate(names):
        obj, X, B = morph.make_bar(f"Bar{i}", cuts=6)
        obj.data.shape_keys.key_blocks["Bend"].name = name
        select_only(obj)
        morph.bind(obj, "Basis", name)
        morph.key_factor(obj, frames=(1, 21), values=(0.0, 1.0))
        scene.make_linear(obj)
        obj.logexp_morph.inbetweens = 3  # keys at t = 0, 0.25, 0.5, 0.75, 1
        before = _state(obj)
        ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
        keys = obj.data.shape_keys
        drivers = keys.animation_data.drivers if keys.animation_data else []
        slider = f"LogExp {name}"
        out.append({"name": name, "ret": ret, "msg": msg, "before": before,
                    "after": _state(obj), "bound": obj.logexp_morph.bound,
                    "valid": [fc.driver.is_valid for fc in drivers],
                    "targets_resolve": [_resolves(obj, fc.driver.variables[0].targets[0]
                                                  .data_path) for fc in drivers],
                    "slider": slider in obj.keys(),
                    "slider_keys": [len(fc.keyframe_points) for fc in scene.fcurves(obj)
                                    if fc.data_path == _property_path(slider)]})
        bars.append((obj, slider, addon.core_morph.bind(X, B, addon.bridge.triangles(obj.data))))
    addon_utils.disable(addon.NAME)
    for entry, (obj, slider, plan) in zip(out, bars):
        if not entry["slider"]:
            continue
        bpy.context.scene.frame_set(11)  # the slider is keyed like the factor: 0.5 here
        entry["played_slider"] = float(obj[slider])
        entry["played"] = evaluated(obj)
        entry["core"] = plan.evaluate(0.5)
    return {"bars": out}


def _property_path(name):
    return '["{}"]'.format(bpy.utils.escape_identifier(name))


def _resolves(obj, path):
    try:
        obj.path_resolve(path)
    except ValueError:
        return False
    return True


def inbetween_bake_refuses_an_overlong_name():
    """A target key name that leaves no room for the slider's "LogExp " prefix (Blender keeps
    63 bytes of a property name)."""
    obj, _, _ = morph.make_bar(cuts=4)
    name = "K" * 60
    obj.data.shape_keys.key_blocks["Bend"].name = name
    morph.bind(obj, "Basis", name)
    morph.key_factor(obj)
    before = _state(obj)
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="INBETWEENS")
    return {"ret": ret, "msg": msg, "before": before, "after": _state(obj),
            "bound": obj.logexp_morph.bound}


def point_cache_streams_to_a_temporary_file(folder, old):
    """Bake 8 frames to ``//bar.pc2`` (``old``: an older cache is there first) while a
    frame-change handler of the scenario's own notes the folder's files at each frame."""
    path = os.path.join(folder, "shot.blend")
    obj, X, B = morph.make_bar(cuts=6)
    morph.bind(obj)
    morph.key_factor(obj, frames=(1, 8), values=(0.0, 1.0))
    scene.save(path)
    target = os.path.join(folder, "bar.pc2")
    if old:
        addon.pointcache.write_pc2(target, np.zeros((2, len(X), 3)))
    old_digest = _digest(target) if old else ""
    s = obj.logexp_morph
    s.frame_start, s.frame_end, s.cache_path = 1, 8, "//bar.pc2"
    seen = []

    def note(scene_, *_):
        seen.append({"frame": scene_.frame_current, "files": _files(folder),
                     "old_intact": (not old) or _digest(target) == old_digest})

    bpy.app.handlers.frame_change_post.append(note)
    bpy.context.scene.frame_set(4)  # the user's frame, restored after the bake
    seen.clear()
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
    bpy.app.handlers.frame_change_post.remove(note)
    frames, start = scene.mesh_cache_frames(obj)
    return {"ret": ret, "msg": msg, "seen": seen, "points": len(X), "after": _files(folder),
            "frames": len(frames), "start": start, "frame": bpy.context.scene.frame_current,
            "modifiers": [m.type for m in obj.modifiers]}


def failed_point_cache_bakes_change_nothing(folder):
    """Two real failures, an older cache at the path each time: (1) an edit whose object is
    scaled to 0 at frame 4 (its matrix cannot be inverted there), failing mid-bake; (2) a
    morph whose cache path is taken by a folder, made by another program at frame 3, so
    putting the finished file in place fails after the Mesh Cache modifier was added."""
    path = os.path.join(folder, "shot.blend")
    out = {}

    obj, X, groups, ctrl, bind_ret, bind_msg = edit.bar_with_control()
    obj.scale = (1.0, 1.0, 1.0)
    obj.keyframe_insert("scale", frame=1)
    obj.scale = (0.0, 0.0, 0.0)
    obj.keyframe_insert("scale", frame=4)
    scene.make_linear(obj)
    scene.save(path)
    target = os.path.join(folder, "edit.pc2")
    addon.pointcache.write_pc2(target, np.ones((3, len(X), 3)))
    old = _digest(target)
    s = obj.logexp_edit
    s.frame_start, s.frame_end, s.cache_path = 1, 6, "//edit.pc2"
    bpy.context.scene.frame_set(2)
    before = _state(obj)
    ret, msg = run_op(bpy.ops.logexp.edit_bake)
    out["mid_bake"] = {"bind": bind_ret, "bind_msg": bind_msg, "ret": ret, "msg": msg,
                       "before": before, "after": _state(obj), "bound": s.bound,
                       "files": _files(folder),
                       "old_intact": _digest(target) == old,
                       "frame": bpy.context.scene.frame_current}

    bar, _, _ = morph.make_bar("MBar", cuts=4)
    select_only(bar)
    morph.bind(bar)
    morph.key_factor(bar, frames=(1, 5), values=(0.0, 1.0))
    scene.save(path)
    target = os.path.join(folder, "taken.pc2")
    bar.logexp_morph.frame_start, bar.logexp_morph.frame_end = 1, 5
    bar.logexp_morph.cache_path = "//taken.pc2"

    def take(scene_, *_):
        if scene_.frame_current == 3 and not os.path.exists(target):
            os.mkdir(target)

    bpy.app.handlers.frame_change_post.append(take)
    before = _state(bar)
    ret, msg = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
    bpy.app.handlers.frame_change_post.remove(take)
    out["at_the_end"] = {"ret": ret, "msg": msg, "before": before, "after": _state(bar),
                         "bound": bar.logexp_morph.bound,
                         "files": sorted(n for n in _files(folder) if n != "edit.pc2"),
                         "folder_left": os.path.isdir(target)}
    return out


def relative_cache_paths_follow_the_blend(folder):
    """A cache path typed without ``//`` while the process's working directory is elsewhere:
    written beside the .blend and kept as ``//``; refused in words before the .blend is
    saved."""
    project = os.path.join(folder, "project")
    elsewhere = os.path.join(folder, "elsewhere")
    for sub in (os.path.join(project, "caches"), os.path.join(elsewhere, "caches")):
        os.makedirs(sub)
    cwd = os.getcwd()
    os.chdir(elsewhere)
    try:
        obj, X, B = morph.make_bar(cuts=4)
        morph.bind(obj)
        morph.key_factor(obj, frames=(1, 3), values=(0.0, 1.0))
        s = obj.logexp_morph
        s.frame_start, s.frame_end, s.cache_path = 1, 3, "caches/bar.pc2"
        unsaved_before = _state(obj)
        ret_u, msg_u = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
        unsaved = {"ret": ret_u, "msg": msg_u, "bound": s.bound,
                   "changed": _state(obj) != unsaved_before,
                   "written": sorted(os.listdir(os.path.join(elsewhere, "caches")))}
        scene.save(os.path.join(project, "shot.blend"))
        ret, msg = run_op(bpy.ops.logexp.morph_bake, target="POINTCACHE")
        mod = next((m for m in obj.modifiers if m.type == "MESH_CACHE"), None)
        stored = mod.filepath if mod else None
        scene.save(os.path.join(project, "shot.blend"))
    finally:
        os.chdir(cwd)
    # Opened from another working directory, the modifier still finds its file.
    os.chdir(folder)
    try:
        bpy.ops.wm.open_mainfile(filepath=os.path.join(project, "shot.blend"))
        reopened = bpy.data.objects["Bar"].modifiers[0]
        found = os.path.isfile(bpy.path.abspath(reopened.filepath))
    finally:
        os.chdir(cwd)
    return {"unsaved": unsaved, "ret": ret, "msg": msg,
            "stored": stored,
            "in_project": sorted(os.listdir(os.path.join(project, "caches"))),
            "in_elsewhere": sorted(os.listdir(os.path.join(elsewhere, "caches"))),
            "found_after_reopen": found}


def cli_checks_arguments_before_writing(folder):
    """The morph subcommand: bad arguments write nothing; the input is replaced only with
    --overwrite."""
    cli = addon.cli
    src = os.path.join(folder, "shot.blend")
    obj, _, _ = morph.make_bar(cuts=4)
    scene.save(src)
    digest = _digest(src)
    base = ["morph", "--input", src, "--object", "Bar", "--source", "Basis", "--target",
            "Bend"]
    out = {}

    def run(label, extra, files=()):
        rc = cli.main(base + extra)
        out[label] = {"rc": rc, "input_intact": _digest(src) == digest,
                      "written": [os.path.exists(os.path.join(folder, f)) for f in files]}

    run("no_frames", ["--bake", "pointcache", "--output", os.path.join(folder, "a.blend")],
        ["a.blend", "Bar_morph.pc2"])
    run("same_output", ["--frames", "1:3", "--output", src], ["Bar_morph.pc2"])
    run("same_output_relative", ["--frames", "1:3", "--output",
                                 os.path.relpath(src)], ["Bar_morph.pc2"])
    run("missing_cache_folder", ["--frames", "1:3", "--cache",
                                 os.path.join(folder, "nope", "c.pc2"), "--output",
                                 os.path.join(folder, "b.blend")], ["b.blend"])
    run("backwards_frames", ["--frames", "5:2", "--output", os.path.join(folder, "c.blend")],
        ["c.blend"])
    # The bake itself fails (no key "Nope"): nothing is written either.
    rc = cli.main(["morph", "--input", src, "--object", "Bar", "--source", "Basis",
                   "--target", "Nope", "--frames", "1:3", "--output",
                   os.path.join(folder, "d.blend")])
    out["bind_fails"] = {"rc": rc, "written": [os.path.exists(os.path.join(folder, f))
                                               for f in ("d.blend", "Bar_morph.pc2")]}
    # The inbetween subcommand refuses to overwrite its input too.
    rc = cli.main(["inbetween", "--input", src, "--object", "Bar", "--frames", "1:9",
                   "--output", src])
    out["inbetween_same_output"] = {"rc": rc, "input_intact": _digest(src) == digest}

    rc = cli.main(base + ["--frames", "1:3", "--output", src, "--overwrite"])
    bpy.ops.wm.open_mainfile(filepath=src)
    bar = bpy.data.objects["Bar"]
    mod = next((m for m in bar.modifiers if m.type == "MESH_CACHE"), None)
    out["overwrite"] = {"rc": rc, "replaced": _digest(src) != digest,
                        "modifier": mod.filepath if mod else None,
                        "cache": os.path.isfile(os.path.join(folder, "Bar_morph.pc2"))}
    helps = {}
    for sub in ("morph", "edit", "cage", "inbetween"):
        text = io.StringIO()
        with contextlib.redirect_stdout(text):
            cli.main([sub, "--help"])
        helps[sub] = "--overwrite" in text.getvalue()
    out["help"] = helps
    return out


def point_cache_bake_prints_progress(folder):
    """A 20-frame bake in a background run: what it prints."""
    obj, _, _ = morph.make_bar(cuts=4)
    morph.bind(obj)
    morph.key_factor(obj, frames=(1, 20), values=(0.0, 1.0))
    scene.save(os.path.join(folder, "shot.blend"))
    s = obj.logexp_morph
    s.frame_start, s.frame_end, s.cache_path = 1, 20, "//bar.pc2"
    (ret, msg), printed = scene.run_op_printed(bpy.ops.logexp.morph_bake, target="POINTCACHE")
    return {"ret": ret, "msg": msg, "background": bpy.app.background,
            "lines": [ln for ln in printed.splitlines() if ln.startswith("LogExp: baked")]}
