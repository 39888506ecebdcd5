"""`make demo`: LogExp Deform's in-betweens on generated scenes, rendered headless, plus the
core's measured figures.

    .venv/bin/python scripts/demo.py [--output out/demo] [--skip-figures] [--skip-check]

Writes into the output folder (default <repo>/out/demo):

- inbetween_euler_wobble.png, inbetween_spin_travel.png, inbetween_two_turns.png,
  inbetween_scale_rotation.png: Workbench renders, one per scene;
- logexp_demo.blend: the four scenes (keys, onion-skin copies, trails, labels); it only holds
  keys and static geometry, so it opens and plays in Blender without the extension;
- core_figures.txt / core_figures.json: round-trip errors, agreement with scipy.linalg.expm
  and throughput of the pure-numpy core;
- edit_bend_twist.png, edit_figures.json, logexp_edit_demo.blend and its point caches
  logexp_edit_*.pc2 (scripts/demo_edit.py): a bar bent 90 deg and twisted 180 and 360 deg by
  one handle, LogExp Edit beside Blender's Laplacian Deform and the linear blend, with the
  per-face stretch of each; the LogExp bars are baked, so the file plays without the extension;
- cage_bend_stretch_twist.png, cage_stretch_regions.png, cage_figures.json,
  logexp_cage_demo.blend and its point caches logexp_cage_*.pc2 (scripts/demo_cage.py): a
  bumpy ellipsoid in a box cage bent, stretched and twisted, by mean value, Green and log-exp
  cage coordinates, and log-exp with stretch strength 0 on the cage's top half; baked.

The extension is imported from this source tree (no install): a temporary folder on sys.path
holds a link named after the add-on's package that points at the repository root.
"""

import argparse
import atexit
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PACKAGE = "logexp_deform"
DOCS_PICTURES = {  # rendered picture -> README copy in docs/
    "inbetween_euler_wobble.png": "inbetween.png",
    "inbetween_spin_travel.png": "inbetween_screw.png",
    "edit_bend_twist.png": "edit.png",
    "cage_bend_stretch_twist.png": "cage.png",
}


def run_standalone(run, doc, argv=None):
    """Run one demo module on its own: ``run(out_dir, check=..., core=...)`` with the
    add-on imported as the full demo imports it."""
    import argparse

    here = os.path.dirname(os.path.abspath(__file__))
    parser = argparse.ArgumentParser(description=doc.split("\n\n")[0])
    parser.add_argument("--output", default=os.path.join(os.path.dirname(here), "out", "demo"))
    parser.add_argument("--skip-check", action="store_true")
    args = parser.parse_args(argv)
    addon, _ = import_extension()
    try:
        written = run(os.path.abspath(args.output), check=not args.skip_check, core=addon.core)
    finally:
        addon.unregister()
    for path in written:
        print(f"  {path}  ({os.path.getsize(path) / 1024:.0f} KB)")
    return 0


def import_extension():
    """Import the add-on from this repository as ``logexp_deform`` and register it."""
    link_dir = tempfile.mkdtemp(prefix="logexp_demo_")
    link = os.path.join(link_dir, PACKAGE)
    try:
        os.symlink(REPO_ROOT, link, target_is_directory=True)
    except OSError:  # no symlinks (e.g. Windows without developer mode): copy the sources
        shutil.copytree(REPO_ROOT, link, ignore=shutil.ignore_patterns(
            ".git", ".venv*", "out", "dist", "wheels", "__pycache__", "tests"))
    sys.path.insert(0, link_dir)
    atexit.register(_remove_link, link_dir, link)
    import importlib

    module = importlib.import_module(PACKAGE)
    module.register()
    return module, link_dir


def _remove_link(link_dir, link):
    """Remove the temporary import folder: only the link itself, never what it points at."""
    if os.path.islink(link):
        os.unlink(link)
    elif os.path.isdir(link):
        shutil.rmtree(link, ignore_errors=True)
    try:
        os.rmdir(link_dir)
    except OSError:
        pass


# ============================================================================ the scenes

def _rotation_angle_between(Ma, Mb):
    """Angles (degrees) of the relative rotations between the rotation parts of two tracks."""
    Ra = Ma[:, :3, :3] / np.linalg.norm(Ma[:, :3, :3], axis=1, keepdims=True)
    Rb = Mb[:, :3, :3] / np.linalg.norm(Mb[:, :3, :3], axis=1, keepdims=True)
    rel = np.swapaxes(Ra, 1, 2) @ Rb
    c = np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    return np.degrees(np.arccos(c))


def case_euler_wobble(S, core):
    """A rod keyed with Euler XYZ (0, 0, 0) -> END: Blender's channels vs the geodesic."""
    END = (120.0, 0.0, 120.0)
    LENGTH = 3.0
    scene = S.new_scene("Euler wobble")
    anim = S.collection(scene, "Animated")
    onion = S.collection(scene, "Onion skin (static)")
    deco = S.collection(scene, "Trails and labels")

    rod = S.boxes_mesh("rod", [((-0.045, 0.0, -0.045), (0.045, LENGTH, 0.045)),
                               ((-0.025, 0.3, 0.0), (0.025, LENGTH - 0.22, 0.14)),
                               ((-0.11, LENGTH - 0.22, -0.11), (0.11, LENGTH, 0.11))])
    blender = S.add_object("Rod (Blender keys)", rod, anim, S.BLENDER_EULER)
    ours = S.add_object("Rod (LogExp in-betweens)", rod, anim, S.LOGEXP)
    for obj in (blender, ours):
        obj.rotation_mode = "XYZ"
        S.key_transform(obj, S.FRAME_START, euler=(0.0, 0.0, 0.0))
        S.key_transform(obj, S.FRAME_END, euler=END)
        S.set_interpolation(obj, "LINEAR")
    S.run_inbetween(scene, [ours], step=2, method="LOGEXP", timing="LINEAR")

    frames = list(range(S.FRAME_START, S.FRAME_END + 1, 2))
    dense = S.dense_frames(4)
    tip = np.array([0.0, LENGTH, 0.0, 1.0])
    tracks = {}
    for obj, color in ((blender, S.BLENDER_EULER), (ours, S.LOGEXP)):
        M = S.sample_matrices(scene, obj, frames)
        S.ghosts(obj, M, frames, color, onion, faded=0.7)
        Md = S.sample_matrices(scene, obj, dense)
        tracks[obj] = (M, Md)
        S.trail(f"{obj.name} tip trail", (Md @ tip)[:, :3], color, deco, radius=0.035)
        obj.hide_render = True
    S.add_object("pivot", S.uv_sphere_mesh("pivot", 0.14), deco, S.INK)

    # The geodesic the in-betweens should follow: R(t) = exp(t omega), omega = log R(END).
    R1 = tracks[blender][0][-1, :3, :3]
    omega = core.so3.log(R1)
    t = (np.asarray(frames, float) - S.FRAME_START) / (S.FRAME_END - S.FRAME_START)
    geodesic = core.so3.exp(t[:, None] * omega)
    M_ours, M_blender = tracks[ours][0], tracks[blender][0]
    err_ours = _rotation_angle_between(M_ours, np.pad(geodesic, ((0, 0), (0, 1), (0, 1))))
    wobble = _rotation_angle_between(M_blender, M_ours)
    tip_gap = np.linalg.norm((tracks[blender][1] @ tip - tracks[ours][1] @ tip)[:, :3], axis=1)
    # The rotation axis of the geodesic, drawn through the pivot.
    axis = omega / np.linalg.norm(omega)
    S.segment("geodesic axis", -0.6 * LENGTH * axis, 1.25 * LENGTH * axis, S.GREY, deco, 0.02)

    # Looking down the geodesic's axis: the in-betweens' tip then draws a circular arc.
    target = np.array([0.1, 1.4, 1.2])
    view = np.array([0.45, 0.8, 0.45])  # close to the axis of omega
    view /= np.linalg.norm(view)
    cam = S.camera_look(scene, deco, tuple(target + 15.5 * view), tuple(target), lens=45,
                        shift=(-0.14, 0.0))
    top = S.top_edge()
    S.label(cam, deco, "Euler wobble", -0.48, top - 0.04, 0.034)
    S.label(cam, deco, "a rod keyed with XYZ Euler angles", -0.48, top - 0.085, 0.021)
    S.label(cam, deco, f"(0, 0, 0) at frame 1, ({END[0]:.0f}, {END[1]:.0f}, {END[2]:.0f})° "
            "at frame 25", -0.48, top - 0.113, 0.021)
    S.label(cam, deco, "every 2nd frame shown, tip trails", -0.48, top - 0.141, 0.021)
    S.label(cam, deco, "Blender's own keys", -0.48, top - 0.19, 0.026, S.BLENDER_EULER)
    S.label(cam, deco, "(Euler channels, one by one)", -0.48, top - 0.22, 0.021,
            S.BLENDER_EULER)
    S.label(cam, deco, "LogExp in-betweens", -0.48, top - 0.27, 0.026, S.LOGEXP)
    S.label(cam, deco, "(one turn about one axis)", -0.48, top - 0.30, 0.021, S.LOGEXP)
    mid = len(frames) // 2
    S.label(cam, deco, f"frame {frames[mid]}: the rods differ by {wobble[mid]:.0f}°,",
            -0.48, -top + 0.085, 0.021)
    S.label(cam, deco, f"tips up to {tip_gap.max():.2f} apart (rod {LENGTH:g} long)",
            -0.48, -top + 0.055, 0.021)
    # Frame labels beside the end tips, offset in the picture plane (camera right / up).
    cam_axes = np.array(cam.rotation_euler.to_matrix())
    right, up = cam_axes[:, 0], cam_axes[:, 1]
    for f, M, shift in ((S.FRAME_START, M_ours[0], 0.55 * right - 0.35 * up),
                        (S.FRAME_END, M_ours[-1], -1.05 * right + 0.15 * up)):
        S.text_facing(cam, deco, f"frame {f}", tuple((M @ tip)[:3] + shift), 0.28)
    return scene, {
        "headline": f"Blender's rod is up to {wobble.max():.0f} deg off the geodesic (tips "
                    f"{tip_gap.max():.2f} apart); the LogExp keys lie on it to "
                    f"{err_ours.max():.0e} deg",
        "keys": {"frame 1": [0, 0, 0], "frame 25": list(END), "rotation_mode": "XYZ"},
        "operator": "logexp.inbetween(step=2, method='LOGEXP', timing='LINEAR')",
        "keys_after": S.key_count(ours), "keys_before": S.key_count(blender),
        "max_deg_between_blender_and_logexp": float(wobble.max()),
        "deg_between_at_mid_frame": float(wobble[mid]),
        "max_tip_gap": float(tip_gap.max()),
        "max_deg_logexp_vs_core_geodesic": float(err_ours.max()),
    }



ARROW = [(-0.4, -0.14), (0.11, -0.14), (0.11, -0.29), (0.42, 0.0), (0.11, 0.29), (0.11, 0.14),
         (-0.4, 0.14)]


def _angle_about_z(M):
    """Unwrapped angle (degrees) of the x axis of the rotation parts about z."""
    a = np.unwrap(np.arctan2(M[:, 1, 0], M[:, 0, 0]))
    return np.degrees(a - a[0])


def case_spin_travel(S, core):
    """A box keyed 0 -> 270 deg about z while moving 6 units: channels vs screw vs log-exp."""
    TURN, TRAVEL, SPACING = 270.0, 6.0, 9.8
    scene = S.new_scene("Spin and travel", light="FLAT")
    anim = S.collection(scene, "Animated")
    onion = S.collection(scene, "Onion skin (static)")
    deco = S.collection(scene, "Trails and labels")
    arrow = S.prism_mesh("arrow", ARROW, 0.0, 0.12)
    panels = (
        ("Blender's own keys", "Euler and location channels", S.BLENDER_EULER, None),
        ("LogExp: log-exp path", "method='LOGEXP'", S.LOGEXP, "LOGEXP"),
        ("LogExp: screw motion", "method='SCREW'", S.SCREW, "SCREW"),
    )
    frames = list(range(S.FRAME_START, S.FRAME_END + 1, 3))
    dense = S.dense_frames(4)
    objects, starts, points, info = [], [], [], {}
    for i, (title, sub, color, method) in enumerate(panels):
        x0 = i * SPACING - 0.5 * TRAVEL
        starts.append(x0)
        obj = S.add_object(f"Box ({title})", arrow, anim, color)
        obj.rotation_mode = "XYZ"
        S.key_transform(obj, S.FRAME_START, location=(x0, 0.0, 0.0), euler=(0.0, 0.0, 0.0))
        S.key_transform(obj, S.FRAME_END, location=(x0 + TRAVEL, 0.0, 0.0),
                        euler=(0.0, 0.0, TURN))
        S.set_interpolation(obj, "LINEAR")
        if method is not None:
            S.run_inbetween(scene, [obj], step=2, method=method, timing="LINEAR")
        objects.append(obj)
    for obj, (title, sub, color, method) in zip(objects, panels):
        M = S.sample_matrices(scene, obj, frames)
        S.ghosts(obj, M, frames, color, onion, faded=0.72, lift=0.02)
        Md = S.sample_matrices(scene, obj, dense)
        centre = Md[:, :3, 3] + np.array([0.0, 0.0, -0.05])
        S.trail(f"{obj.name} path", centre, S.fade(color, 0.3), deco, radius=0.025)
        points.append(S.mesh_points(obj, M))
        turn = _angle_about_z(Md)[-1]
        length = float(np.linalg.norm(np.diff(Md[:, :3, 3], axis=0), axis=1).sum())
        info[method or "BLENDER"] = {"turn_deg": float(turn), "path_length": length}
        obj.hide_render = True
    # The screw's fixed axis: the point p with R p + b = p for the keyed end transform
    # (the motion is planar here), marked with a cross.
    M1 = S.sample_matrices(scene, objects[2], [S.FRAME_END])[0]
    M0 = S.sample_matrices(scene, objects[2], [S.FRAME_START])[0]
    rel = M1 @ np.linalg.inv(M0)
    p = np.linalg.solve(np.eye(2) - rel[:2, :2], rel[:2, 3])
    for d in (np.array([0.25, 0.0]), np.array([0.0, 0.25])):
        S.segment("screw axis", (*(p - d), 0.0), (*(p + d), 0.0), S.SCREW, deco, 0.03)
    S.text_at(deco, "axis", (p[0], p[1] - 0.55, 0.0), 0.42, S.SCREW)
    info["SCREW"]["axis_point"] = [float(p[0]), float(p[1])]
    cam = S.fit_top_camera(scene, deco, np.concatenate(points), margin=0.5, top_space=0.3,
                           bottom_space=0.02)
    top = S.top_edge()
    S.label(cam, deco, "Spin and travel", -0.48, top - 0.04, 0.034)
    S.label(cam, deco, f"a box keyed at frames 1 and 25: turned 0° → {TURN:.0f}° about z, "
            f"moved {TRAVEL:g} units along x; from above, every 3rd frame", -0.48, top - 0.085,
            0.021)
    for x0, (title, sub, color, method) in zip(starts, panels):
        u = (x0 + 0.5 * TRAVEL - cam.location.x) / cam.data.ortho_scale
        S.label(cam, deco, title, u, top - 0.14, 0.025, color, align="CENTER")
        S.label(cam, deco, sub, u, top - 0.172, 0.019, color, align="CENTER")
    blender, screw = info["BLENDER"], info["SCREW"]
    S.label(cam, deco, "channels and log-exp: the centre slides straight "
            f"({blender['path_length']:.1f} units) while the box turns "
            f"{blender['turn_deg']:.0f}°", -0.48, -top + 0.075, 0.019)
    S.label(cam, deco, f"screw: one rigid turn about a fixed vertical axis, an arc of "
            f"{screw['path_length']:.1f} units, turn {screw['turn_deg']:.0f}°", -0.48,
            -top + 0.045, 0.019, S.SCREW)
    return scene, {
        "headline": f"all turn {screw['turn_deg']:.0f} deg; the centre travels "
                    f"{blender['path_length']:.1f} (channels), {info['LOGEXP']['path_length']:.1f}"
                    f" (LOGEXP), {screw['path_length']:.1f} (SCREW, an arc about a fixed axis)",
        "keys": {"frame 1": "location (x0, 0, 0), euler (0, 0, 0)",
                 "frame 25": f"location (x0 + {TRAVEL:g}, 0, 0), euler (0, 0, {TURN:g})"},
        "operator": "logexp.inbetween(step=2, method='LOGEXP' | 'SCREW', timing='LINEAR')",
        "paths": info,
    }


def case_two_turns(S, core):
    """A propeller keyed 0 -> 720 deg: Euler keys, quaternion keys, LogExp in-betweens."""
    from mathutils import Euler, Matrix

    TURN = 720.0
    X_PER_FRAME, Y_PER_DEG = 0.5, 1.0 / 120.0
    scene = S.new_scene("Two turns", light="FLAT")
    anim = S.collection(scene, "Animated")
    plot = S.collection(scene, "Plot (static)")
    blade = S.prism_mesh("propeller", [(-0.12, -0.06), (0.5, -0.04), (0.56, 0.0), (0.5, 0.04),
                                       (-0.12, 0.06)], 0.0, 0.05)
    hub = S.uv_sphere_mesh("hub", 0.1, 12, 6)
    euler = S.add_object("Propeller (Blender, Euler keys)", blade, anim, S.BLENDER_EULER)
    quat = S.add_object("Propeller (Blender, quaternion keys)", blade, anim, S.BLENDER_QUAT)
    ours = S.add_object("Propeller (LogExp in-betweens)", blade, anim, S.LOGEXP)
    for k, obj in enumerate((euler, quat, ours)):
        obj.location = (2.0 + 4.0 * k, -2.5, 0.0)  # below the plot; hidden in the render
        if obj is quat:
            obj.rotation_mode = "QUATERNION"
            for f, angle in ((S.FRAME_START, 0.0), (S.FRAME_END, TURN)):
                q = Euler((0.0, 0.0, math.radians(angle)), "XYZ").to_quaternion()
                S.key_transform(obj, f, quaternion=q)
        else:
            obj.rotation_mode = "XYZ"
            S.key_transform(obj, S.FRAME_START, euler=(0.0, 0.0, 0.0))
            S.key_transform(obj, S.FRAME_END, euler=(0.0, 0.0, TURN))
        S.set_interpolation(obj, "LINEAR")
    S.run_inbetween(scene, [ours], step=2, method="SCREW", timing="LINEAR")

    dense = S.dense_frames(4)
    frames = np.asarray(dense)
    curves = {}
    for obj, color, radius, z in ((euler, S.BLENDER_EULER, 0.11, 0.0),
                                  (quat, S.BLENDER_QUAT, 0.06, 0.1),
                                  (ours, S.LOGEXP, 0.045, 0.2)):
        M = S.sample_matrices(scene, obj, dense)
        angle = _angle_about_z(M)
        curves[obj] = (M, angle)
        pts = np.stack([(frames - S.FRAME_START) * X_PER_FRAME, angle * Y_PER_DEG,
                        np.full_like(frames, z)], axis=1)
        S.trail(f"{obj.name} angle", pts, color, plot, radius=radius)
        obj.hide_render = True
    # Axes, grid and ticks.
    x_end = (S.FRAME_END - S.FRAME_START) * X_PER_FRAME
    for deg in (0, 180, 360, 540, 720):
        y = deg * Y_PER_DEG
        S.segment(f"grid {deg}", (0.0, y, -0.3), (x_end, y, -0.3),
                  S.GREY if deg % 360 == 0 else S.LIGHT, plot, 0.012 if deg % 360 else 0.02)
        S.text_at(plot, f"{deg}°", (-0.25, y, 0.0), 0.32, S.INK, align="RIGHT")
    for f in (1, 7, 13, 19, 25):
        x = (f - S.FRAME_START) * X_PER_FRAME
        S.segment(f"tick {f}", (x, -0.15, -0.3), (x, 0.0, -0.3), S.GREY, plot, 0.015)
        S.text_at(plot, f"{f}", (x, -0.45, 0.0), 0.32)
    S.text_at(plot, "frame", (0.5 * x_end, -0.95, 0.0), 0.32)
    S.text_at(plot, "angle", (-1.45, 3.0, 0.0), 0.32).rotation_euler = (0.0, 0.0, 0.5 * math.pi)
    # The keys LogExp inserted (every 2nd frame) as dots on its curve.
    dot = S.uv_sphere_mesh("key dot", 0.11, 12, 6)
    M, angle = curves[ours]
    for f in range(S.FRAME_START, S.FRAME_END + 1, 2):
        j = dense.index(float(f))
        S.add_object(f"key {f}", dot, plot, S.LOGEXP, S.Matrix_translation(
            ((f - S.FRAME_START) * X_PER_FRAME, angle[j] * Y_PER_DEG, 0.3)))
    # Propeller glyphs on the curves every 4th frame, turned as the object is at that frame.
    for obj, color, dy in ((quat, S.BLENDER_QUAT, 0.55), (ours, S.LOGEXP, 0.0)):
        M, angle = curves[obj]
        for f in range(S.FRAME_START + 4, S.FRAME_END, 4):
            j = dense.index(float(f))
            R = Matrix(M[j].tolist()).to_3x3().normalized().to_4x4()
            place = Matrix.Translation(((f - S.FRAME_START) * X_PER_FRAME - 0.5,
                                        angle[j] * Y_PER_DEG + dy + 0.45, 0.4))
            S.add_object(f"{obj.name} f{f}", blade, plot, color,
                         place @ R @ Matrix.Scale(1.25, 4))
            S.add_object(f"{obj.name} f{f} hub", hub, plot, S.INK, place @ R)

    points = np.array([[-1.7, -1.2], [x_end + 7.5, TURN * Y_PER_DEG + 0.6]])
    cam = S.fit_top_camera(scene, plot, points, margin=0.2, top_space=0.22, bottom_space=0.0)
    top = S.top_edge()
    S.label(cam, plot, "Two turns", -0.48, top - 0.04, 0.034)
    S.label(cam, plot, f"a propeller keyed 0° at frame 1 and {TURN:.0f}° about z at frame 25:"
            " its angle at every frame", -0.48, top - 0.085, 0.021)
    ends = {obj: curves[obj][1] for obj in (euler, quat, ours)}
    mid = dense.index(13.0)
    u = (x_end + 0.9 - cam.location.x) / cam.data.ortho_scale
    v = (TURN * Y_PER_DEG - 0.3 - cam.location.y) / cam.data.ortho_scale
    lines = (
        (f"Euler keys: {ends[euler][-1]:.0f}°", 0.024, S.BLENDER_EULER),
        ("Blender's channels, per axis", 0.019, S.BLENDER_EULER),
        (None, 0.012, None),
        (f"LogExp in-betweens: {ends[ours][-1]:.0f}°", 0.024, S.LOGEXP),
        ("computed from the Euler keys,", 0.019, S.LOGEXP),
        ("keyed every 2nd frame (dots)", 0.019, S.LOGEXP),
        (None, 0.012, None),
        (f"quaternion keys: {ends[quat][-1]:.0f}°", 0.024, S.BLENDER_QUAT),
        ("720° and 0° are the", 0.019, S.BLENDER_QUAT),
        ("same quaternion: no turn", 0.019, S.BLENDER_QUAT),
    )
    for text, size, color in lines:
        if text:
            S.label(cam, plot, text, u, v, size, color)
        v -= 1.45 * size
    return scene, {
        "headline": f"angle at frame 13 / 25: Euler keys {ends[euler][mid]:.0f} / "
                    f"{ends[euler][-1]:.0f}, quaternion keys {ends[quat][mid]:.0f} / "
                    f"{ends[quat][-1]:.0f}, LogExp {ends[ours][mid]:.0f} / {ends[ours][-1]:.0f}",
        "keys": {"frame 1": "0 deg about z", "frame 25": f"{TURN:g} deg about z (Euler; "
                 "the quaternion copy keys Euler((0, 0, 720)).to_quaternion())"},
        "operator": "logexp.inbetween(step=2, method='SCREW') on the Euler-keyed copy",
        "deg_at_frame_13": {"euler": float(ends[euler][mid]), "quaternion": float(ends[quat][mid]),
                            "logexp": float(ends[ours][mid])},
        "deg_at_frame_25": {"euler": float(ends[euler][-1]), "quaternion": float(ends[quat][-1]),
                            "logexp": float(ends[ours][-1])},
    }


def case_scale_rotation(S, core):
    """A box keyed from scale 1 to scale (3, 1, 1) while turning 90 deg: linear vs log-linear."""
    SCALE, TURN, COLUMN, ROW = 3.0, 90.0, 3.7, 4.6
    scene = S.new_scene("Scale with rotation", light="FLAT")
    anim = S.collection(scene, "Animated")
    strip = S.collection(scene, "Film strip (static)")
    deco = S.collection(scene, "Labels")
    slab = S.prism_mesh("slab", [(-0.5, -0.5), (0.5, -0.5), (0.5, -0.18), (0.68, 0.0),
                                 (0.5, 0.18), (0.5, 0.5), (-0.5, 0.5)], 0.0, 0.1)
    blender = S.add_object("Box (Blender keys)", slab, anim, S.BLENDER_EULER)
    ours = S.add_object("Box (LogExp in-betweens)", slab, anim, S.LOGEXP)
    for obj in (blender, ours):
        obj.rotation_mode = "XYZ"
        S.key_transform(obj, S.FRAME_START, euler=(0.0, 0.0, 0.0), scale=(1.0, 1.0, 1.0))
        S.key_transform(obj, S.FRAME_END, euler=(0.0, 0.0, TURN), scale=(SCALE, 1.0, 1.0))
        S.set_interpolation(obj, "LINEAR")
    # The animated pair (hidden in the render) plays below the film strip in the viewport.
    blender.location, ours.location = (-2.5, -2.2 * ROW, 0.0), (2.5, -2.2 * ROW, 0.0)
    S.run_inbetween(scene, [ours], step=2, method="SCREW", timing="LINEAR")
    frames = list(range(S.FRAME_START, S.FRAME_END + 1, 4))
    columns = np.arange(len(frames)) - 0.5 * (len(frames) - 1)
    mid = len(frames) // 2
    plate = S.boxes_mesh("plate", [((-0.5 * COLUMN + 0.1, -ROW - 2.6, -0.4),
                                    (0.5 * COLUMN - 0.1, 2.85, -0.3))])
    S.add_object("midpoint plate", plate, deco, (0.9, 0.9, 0.91),
                 S.Matrix_translation((columns[mid] * COLUMN, 0.0, 0.0)))
    rows = {}
    points = []
    for r, (obj, color) in enumerate(((blender, S.BLENDER_EULER), (ours, S.LOGEXP))):
        M = S.sample_matrices(scene, obj, frames)
        offsets = np.stack([columns * COLUMN, np.full(len(frames), -r * ROW),
                            np.zeros(len(frames))], axis=1) - M[:, :3, 3]
        S.ghosts(obj, M, frames, color, strip, offsets=offsets, faded=0.0)
        sx = np.linalg.norm(M[:, :3, 0], axis=1)
        rows[obj] = sx
        for c, f in enumerate(frames):
            S.text_at(deco, f"{sx[c]:.2f}", (columns[c] * COLUMN, -r * ROW - 2.1, 0.0), 0.42,
                      color)
        shifted = M.copy()
        shifted[:, :3, 3] = offsets + M[:, :3, 3]
        points.append(S.mesh_points(obj, shifted))
        obj.hide_render = True
    for c, f in enumerate(frames):
        S.text_at(deco, f"frame {f}", (columns[c] * COLUMN, 2.45, 0.0), 0.4, S.INK)
    below_labels = np.array([[0.0, -ROW - 2.4, 0.0]])
    cam = S.fit_top_camera(scene, deco, np.concatenate(points + [below_labels]), margin=0.4,
                           top_space=0.34, bottom_space=0.0)
    top = S.top_edge()
    S.label(cam, deco, "Scale with rotation", -0.48, top - 0.04, 0.034)
    S.label(cam, deco, f"a box keyed scale 1 at frame 1 and scale ({SCALE:g}, 1, 1) turned "
            f"{TURN:.0f}° at frame 25; x scale under each box", -0.48, top - 0.085, 0.021)
    S.label(cam, deco, "Blender's own keys: scale channels linear, 1 + 2t", -0.48,
            top - 0.13, 0.022, S.BLENDER_EULER)
    S.label(cam, deco, f"LogExp in-betweens: scale log-linear, {SCALE:g}^t "
            f"(midpoint √{SCALE:g} = {math.sqrt(SCALE):.2f}, same ratio every frame)", -0.48,
            top - 0.165, 0.022, S.LOGEXP)
    ratio_b = rows[blender][1:] / rows[blender][:-1]
    ratio_o = rows[ours][1:] / rows[ours][:-1]
    return scene, {
        "headline": f"x scale at frame 13: Blender {rows[blender][mid]:.3f}, LogExp "
                    f"{rows[ours][mid]:.3f} (sqrt {SCALE:g} = {math.sqrt(SCALE):.3f}); LogExp "
                    f"ratio per 4 frames {ratio_o.min():.4f}..{ratio_o.max():.4f}",
        "keys": {"frame 1": "scale (1, 1, 1), euler (0, 0, 0)",
                 "frame 25": f"scale ({SCALE:g}, 1, 1), euler (0, 0, {TURN:g})"},
        "operator": "logexp.inbetween(step=2, method='SCREW', timing='LINEAR')",
        "frames": frames,
        "x_scale_blender": [round(float(v), 4) for v in rows[blender]],
        "x_scale_logexp": [round(float(v), 4) for v in rows[ours]],
        "x_scale_ratio_per_4_frames_blender": [round(float(v), 4) for v in ratio_b],
        "x_scale_ratio_per_4_frames_logexp": [round(float(v), 4) for v in ratio_o],
    }


# ============================================================================ core figures
# Inputs are built with numpy and scipy, the references (expm, hat, twist and quaternion
# matrices) are written out here, so no figure checks the core against itself.

SEED = 20260514
ROUND_TRIP_SAMPLES = 100_000
EXPM_SAMPLES = 1_000
BATCH = 100_000
REPEATS = 5
# Share of the samples per rotation-angle kind (see _angles).
ANGLE_MIX = {"generic": 0.6, "zero": 0.05, "near_zero": 0.15, "near_pi": 0.15, "pi": 0.05}


def _angles(rng, n, kinds=ANGLE_MIX):
    """Rotation angles: generic in (0, pi), exactly 0, 1e-18..1e-8, pi - (1e-12..1e-8), pi."""
    parts = []
    weights = np.array(list(kinds.values()))
    counts = np.floor(weights / weights.sum() * n).astype(int)
    counts[0] += n - counts.sum()
    for kind, k in zip(kinds, counts):
        if kind == "generic":
            parts.append(rng.uniform(1e-3, np.pi - 1e-3, k))
        elif kind == "zero":
            parts.append(np.zeros(k))
        elif kind == "near_zero":
            parts.append(10.0 ** rng.uniform(-18, -8, k))
        elif kind == "near_pi":
            parts.append(np.pi - 10.0 ** rng.uniform(-12, -8, k))
        elif kind == "pi":
            parts.append(np.full(k, np.pi))
    return rng.permutation(np.concatenate(parts))


def _below_pi(kinds=ANGLE_MIX):
    return {k: v for k, v in kinds.items() if k != "pi"}


def _units(rng, n, dim=3):
    v = rng.normal(size=(n, dim))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _rotvecs(rng, n, kinds=ANGLE_MIX):
    return _angles(rng, n, kinds)[:, None] * _units(rng, n)


def _hat(w):
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return K


def _twist(xi):
    M = np.zeros(xi.shape[:-1] + (4, 4))
    M[..., :3, :3] = _hat(xi[..., :3])
    M[..., :3, 3] = xi[..., 3:]
    return M


def _left(q):
    """4x4 matrix of left multiplication by q (w first): expm(L(q)) = L(exp q)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    rows = [[w, -x, -y, -z], [x, w, -z, y], [y, z, w, -x], [z, -y, x, w]]
    return np.stack([np.stack(r, -1) for r in rows], -2)


def _rigid(R, t):
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3], T[..., :3, 3], T[..., 3, 3] = R, t, 1.0
    return T


def _spd(rng, n, spread=1.0):
    from scipy.spatial.transform import Rotation

    Q = Rotation.random(n, random_state=rng).as_matrix()
    lam = np.exp(rng.uniform(-spread, spread, (n, 3)))
    return (Q * lam[:, None, :]) @ np.swapaxes(Q, 1, 2)


def _symmetric(rng, n, scale=0.5):
    M = rng.normal(scale=scale, size=(n, 3, 3))
    return 0.5 * (M + np.swapaxes(M, 1, 2))


def _max(x):
    return float(np.max(np.abs(x)))


def _round_trips(core, rng, n):
    from scipy.spatial.transform import Rotation

    so3, se3, quat, dq, affine = (core.so3, core.se3, core.quaternion, core.dual_quaternion,
                                  core.affine)
    out = {}
    w = _rotvecs(rng, n, _below_pi())
    out["so3 log(exp(w)) - w, angle < pi"] = _max(so3.log(so3.exp(w)) - w)
    R = Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix()
    out["so3 exp(log(R)) - R, angle <= pi"] = _max(so3.exp(so3.log(R)) - R)

    xi = np.concatenate([_rotvecs(rng, n, _below_pi()), rng.normal(size=(n, 3))], axis=1)
    out["se3 log(exp(xi)) - xi, angle < pi"] = _max(se3.log(se3.exp(xi)) - xi)
    T = _rigid(Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix(), rng.normal(size=(n, 3)))
    out["se3 exp(log(T)) - T, angle <= pi"] = _max(se3.exp(se3.log(T)) - T)

    v = _rotvecs(rng, n, _below_pi())
    q = np.concatenate([rng.uniform(-1.0, 1.0, (n, 1)), v], axis=1)
    out["quaternion log(exp(q)) - q, |vector| < pi"] = _max(quat.log(quat.exp(q)) - q)
    phi = _angles(rng, n)  # angle of q in the 4D sense: q = |q| (cos phi, sin phi u)
    r = np.exp(rng.uniform(-1.0, 1.0, n))
    q = r[:, None] * np.concatenate([np.cos(phi)[:, None],
                                     np.sin(phi)[:, None] * _units(rng, n)], axis=1)
    out["quaternion |exp(log(q)) - q| / |q|, q near -1 included"] = _max(
        np.linalg.norm(quat.exp(quat.log(q)) - q, axis=1) / r)

    T = _rigid(Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix(), rng.normal(size=(n, 3)))
    d = dq.from_rigid(T)
    out["dual quaternion as_matrix(from_rigid(T)) - T"] = _max(dq.as_matrix(d) - T)
    t = rng.uniform(-1.0, 2.0, n)
    split = dq.multiply(dq.power(d, t), dq.power(d, 1.0 - t))
    out["dual quaternion d^t d^(1-t) - d (exp of t log d), t in [-1, 2]"] = _max(split - d)
    # ScLERP against the SE(3) screw G0 exp(t log(G0^-1 G1)): two independent routes.
    G0 = _rigid(Rotation.random(n, random_state=rng).as_matrix(), rng.normal(size=(n, 3)))
    rel = _rigid(Rotation.from_rotvec(_rotvecs(rng, n, _below_pi())).as_matrix(),
                 rng.normal(size=(n, 3)))
    G1 = G0 @ rel
    t = rng.uniform(0.0, 1.0, n)
    via_se3 = G0 @ se3.exp(t[:, None] * se3.log(rel))
    via_dq = dq.as_matrix(dq.sclerp(dq.from_rigid(G0), dq.from_rigid(G1), t))
    out["dual quaternion sclerp vs se3 screw, relative angle < pi"] = _max(via_dq - via_se3)

    A = Rotation.from_rotvec(_rotvecs(rng, n)).as_matrix() @ _spd(rng, n)
    b = rng.normal(size=(n, 3))
    A2, b2 = affine.phi(*affine.psi(A, b))
    out["affine phi(psi(A, b)) - (A, b), rotation angle <= pi"] = max(_max(A2 - A),
                                                                      _max(b2 - b))
    X = _hat(_rotvecs(rng, n, _below_pi()))
    Y = _symmetric(rng, n)
    X2, Y2, b2 = affine.psi(*affine.phi(X, Y, b))
    out["affine psi(phi(X, Y, b)) - (X, Y, b), angle < pi"] = max(_max(X2 - X), _max(Y2 - Y),
                                                                  _max(b2 - b))
    return out


def _expm_agreement(core, rng, n):
    from scipy.linalg import expm

    so3, se3, quat, dq, affine, sym = (core.so3, core.se3, core.quaternion,
                                       core.dual_quaternion, core.affine, core.sym)
    out = {}
    # exp has no branch, so expm is a reference at any angle; beyond pi both lose a little
    # (expm scales and squares a larger matrix), hence two bins.
    w = _rotvecs(rng, n)
    far = rng.uniform(np.pi, 3.0 * np.pi, n)[:, None] * _units(rng, n)
    out["so3.exp(w) vs expm(hat w), angle <= pi"] = _max(so3.exp(w) - expm(_hat(w)))
    out["so3.exp(w) vs expm(hat w), angle pi..3 pi"] = _max(so3.exp(far) - expm(_hat(far)))
    for label, ww in (("angle <= pi", w), ("angle pi..3 pi", far)):
        xi = np.concatenate([ww, rng.normal(size=(n, 3))], axis=1)
        out[f"se3.exp(xi) vs expm(twist), {label}"] = _max(se3.exp(xi) - expm(_twist(xi)))
    w = np.concatenate([w[: n // 2], far[n // 2:]])
    q = np.concatenate([rng.uniform(-1.0, 1.0, (n, 1)), w], axis=1)
    out["quaternion.exp(q) vs expm(L(q)) e, |vector| up to 3 pi"] = _max(
        quat.exp(q) - expm(_left(q))[..., :, 0])
    X = _hat(_rotvecs(rng, n))
    Y = _symmetric(rng, n)
    A, _ = affine.phi(X, Y, np.zeros((n, 3)))
    out["affine.phi(X, Y) vs expm(X) expm(Y)"] = _max(A - expm(X) @ expm(Y))
    out["sym.exp(Y) vs expm(Y)"] = _max(sym.exp(Y) - expm(Y))
    xi = np.concatenate([_rotvecs(rng, n, _below_pi()), rng.normal(size=(n, 3))], axis=1)
    t = rng.uniform(-1.0, 2.0, n)
    d = dq.from_rigid(expm(_twist(xi)))
    out["dual_quaternion.power(dq(expm xi), t) vs expm(t xi)"] = _max(
        dq.as_matrix(dq.power(d, t)) - expm(_twist(t[:, None] * xi)))
    return out


def _time(fn, repeats):
    fn()  # warm-up
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        runs.append(time.perf_counter() - t0)
    return float(np.median(runs))


def _throughput(core, rng, n, repeats):
    from scipy.spatial.transform import Rotation

    so3, affine, dq = core.so3, core.affine, core.dual_quaternion
    w = _rotvecs(rng, n)
    R = Rotation.from_rotvec(w).as_matrix()
    A = R @ _spd(rng, n)
    b = rng.normal(size=(n, 3))
    X, Y, _ = affine.psi(A, b)
    B = rng.normal(size=(n, 3, 3))
    d0 = dq.from_rigid(_rigid(R, b))
    d1 = dq.from_rigid(_rigid(Rotation.random(n, random_state=rng).as_matrix(),
                              rng.normal(size=(n, 3))))
    t = rng.uniform(0.0, 1.0, n)
    cases = {
        "np.matmul (n, 3, 3) @ (n, 3, 3) [baseline]": lambda: np.matmul(A, B),
        "so3.exp": lambda: so3.exp(w),
        "so3.log": lambda: so3.log(R),
        "affine.psi": lambda: affine.psi(A, b),
        "affine.phi": lambda: affine.phi(X, Y, b),
        "dual_quaternion.sclerp": lambda: dq.sclerp(d0, d1, t),
    }
    out = {}
    for name, fn in cases.items():
        out[name] = _time(fn, repeats) / n * 1e6
    return out


def core_figures(core):
    rng = np.random.default_rng(SEED)
    t0 = time.perf_counter()
    figures = {
        "seed": SEED,
        "environment": {
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": __import__("scipy").__version__,
            "machine": platform.machine(),
            "cpu": _cpu_name(),
            "cpus": os.cpu_count(),
        },
        "round_trip_max_abs_error": {"samples": ROUND_TRIP_SAMPLES,
                                     "angle_mix": ANGLE_MIX,
                                     "errors": _round_trips(core, rng, ROUND_TRIP_SAMPLES)},
        "expm_max_abs_difference": {"samples": EXPM_SAMPLES,
                                    "differences": _expm_agreement(core, rng, EXPM_SAMPLES)},
    }
    per_element = _throughput(core, rng, BATCH, REPEATS)
    base = per_element["np.matmul (n, 3, 3) @ (n, 3, 3) [baseline]"]
    figures["throughput"] = {
        "batch": BATCH, "runs": REPEATS, "statistic": "median",
        "microseconds_per_element": per_element,
        "times_matmul": {k: v / base for k, v in per_element.items()},
    }
    figures["seconds"] = round(time.perf_counter() - t0, 2)
    return figures


def _cpu_name():
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def figures_text(fig):
    env = fig["environment"]
    lines = [
        "LogExp Deform: the core's figures",
        f"python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, "
        f"{env['cpu']} ({env['cpus']} cpus); seed {fig['seed']}",
        "",
    ]
    rt = fig["round_trip_max_abs_error"]
    mix = ", ".join(f"{k} {v:.0%}" for k, v in rt["angle_mix"].items())
    lines += [f"Round trips, max abs error over {rt['samples']:,} samples each",
              f"  (rotation angles: {mix}; near_zero 1e-18..1e-8, near_pi pi - 1e-12..1e-8)"]
    lines += [f"  {err:9.2e}  {name}" for name, err in rt["errors"].items()]
    ex = fig["expm_max_abs_difference"]
    lines += ["", f"Agreement with scipy.linalg.expm, max abs difference over {ex['samples']:,}"
              " samples"]
    lines += [f"  {err:9.2e}  {name}" for name, err in ex["differences"].items()]
    th = fig["throughput"]
    lines += ["", f"Throughput on batches of {th['batch']:,}, median of {th['runs']} runs",
              f"  {'us/element':>10}  {'x matmul':>8}  function"]
    for name, us in th["microseconds_per_element"].items():
        lines.append(f"  {us:10.3f}  {th['times_matmul'][name]:8.1f}  {name}")
    lines += ["", f"({fig['seconds']:.1f} s)"]
    return "\n".join(lines) + "\n"


# ============================================================================ main

CASES = (
    ("inbetween_euler_wobble.png", "case_euler_wobble"),
    ("inbetween_spin_travel.png", "case_spin_travel"),
    ("inbetween_two_turns.png", "case_two_turns"),
    ("inbetween_scale_rotation.png", "case_scale_rotation"),
)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--output", default=os.path.join(REPO_ROOT, "out", "demo"),
                        help="folder to write into (default: <repo>/out/demo)")
    parser.add_argument("--only", action="append", default=[],
                        help="build only the scenes whose picture name contains this "
                        "(e.g. --only morph for the shape-key morphs)")
    parser.add_argument("--skip-figures", action="store_true", help="no core figures")
    parser.add_argument("--skip-check", action="store_true",
                        help="do not reopen the .blend without the extension")
    parser.add_argument("--docs", action="store_true",
                        help="also copy the README pictures into docs/")
    args = parser.parse_args(argv)
    started = time.perf_counter()
    out_dir = os.path.abspath(args.output)
    os.makedirs(out_dir, exist_ok=True)

    import bpy  # noqa: F401  (first, so the add-on's own `import bpy` finds it)

    addon, _ = import_extension()
    try:
        written = _run(args, addon, out_dir)
    finally:
        addon.unregister()  # Blender 4.5 reports leaked blocks at exit otherwise
    print(f"[demo] finished in {time.perf_counter() - started:.1f} s; wrote into {out_dir}:")
    for path in written:
        print(f"  {os.path.relpath(path, out_dir)}  ({os.path.getsize(path) / 1024:.0f} KB)")
    return 0


def _run(args, addon, out_dir):
    import bpy

    import _demo_scene as S

    from importlib import import_module

    for name in ("so3", "se3", "quaternion", "dual_quaternion", "affine", "sym"):
        import_module(f"{PACKAGE}.core.{name}")
    core = addon.core
    written = []

    bpy.ops.wm.read_homefile(use_empty=True)
    placeholder = bpy.context.window.scene
    summaries, scenes = {}, []
    for picture, builder in CASES:
        if args.only and not any(o in picture for o in args.only):
            continue
        t0 = time.perf_counter()
        scene, summary = globals()[builder](S, core)
        path = S.render(scene, os.path.join(out_dir, picture))
        written.append(path)
        scenes.append(scene)
        summary["picture"] = picture
        summary["seconds"] = round(time.perf_counter() - t0, 2)
        summaries[scene.name] = summary
        print(f"[demo] {scene.name} -> {picture} ({summary['seconds']:.1f} s): "
              f"{summary['headline']}")

    # One .blend with a scene per case; the animated objects are in each "Animated" collection.
    if scenes:
        S.activate(scenes[0])
        bpy.data.scenes.remove(placeholder)
        for scene in scenes:
            scene.frame_set(S.FRAME_START)
        expected = _animated_tracks(S, scenes)
        S.viewport_object_colours()
        blend = os.path.join(out_dir, "logexp_demo.blend")
        bpy.ops.wm.save_as_mainfile(filepath=blend, check_existing=False, compress=True)
        written.append(blend)
        if not args.skip_check:
            gap = _check_blend_without_extension(blend, expected)
            summaries["_blend_check"] = {"objects": len(expected),
                                         "max_matrix_difference": gap}
            print(f"[demo] {os.path.basename(blend)} reopened without the extension: "
                  f"{len(expected)} animated objects play as built (max difference {gap:.1e})")
        summary_path = os.path.join(out_dir, "scenes.json")
        with open(summary_path, "w") as fh:
            json.dump(summaries, fh, indent=2)
        written.append(summary_path)

    import demo_morph  # shape-key morphs: their own scenes, .blend and morph_figures.json

    written += demo_morph.run(out_dir, only=args.only, check=not args.skip_check, core=core)

    import demo_edit  # Poisson editing beside Laplacian Deform: its own scene, .blend, caches

    written += demo_edit.run(out_dir, only=args.only, check=not args.skip_check, core=core)

    import demo_cage  # cage deformation, three methods and a stretch region: .blend, caches

    written += demo_cage.run(out_dir, only=args.only, check=not args.skip_check, core=core)

    if not args.skip_figures:
        fig = core_figures(core)
        text = figures_text(fig)
        print(text, end="")
        for ext, payload in (("txt", text), ("json", json.dumps(fig, indent=2) + "\n")):
            path = os.path.join(out_dir, f"core_figures.{ext}")
            with open(path, "w") as fh:
                fh.write(payload)
            written.append(path)

    if args.docs:
        docs = os.path.join(REPO_ROOT, "docs")
        os.makedirs(docs, exist_ok=True)
        for picture, copy in DOCS_PICTURES.items():
            src = os.path.join(out_dir, picture)
            if os.path.isfile(src):
                shutil.copyfile(src, os.path.join(docs, copy))
                print(f"[demo] copied {picture} to docs/{copy} "
                      f"({os.path.getsize(src) / 1024:.0f} KB)")
    return written


def _animated_tracks(S, scenes):
    """matrix_world of every animated object at every frame: {scene/object: [16 * k floats]}."""
    frames = list(range(S.FRAME_START, S.FRAME_END + 1))
    tracks = {}
    for scene in scenes:
        S.activate(scene)
        for obj in scene.objects:
            if obj.animation_data is not None and obj.animation_data.action is not None:
                M = S.sample_matrices(scene, obj, frames)
                tracks[f"{scene.name}/{obj.name}"] = M.reshape(-1).tolist()
    S.activate(scenes[0])
    return tracks


_CHECK_SCRIPT = """
import json, sys
import bpy
import numpy as np
assert not hasattr(bpy.types, "LOGEXP_OT_inbetween"), "the extension is loaded"
assert "logexp_deform" not in sys.modules
bpy.ops.wm.open_mainfile(filepath=sys.argv[1])
expected = json.load(open(sys.argv[2]))
gap = 0.0
for key, flat in expected.items():
    scene_name, obj_name = key.split("/", 1)
    scene, obj = bpy.data.scenes[scene_name], bpy.data.objects[obj_name]
    bpy.context.window.scene = scene
    bpy.context.evaluated_depsgraph_get()  # 4.5 builds a switched-to scene's depsgraph lazily
    want = np.asarray(flat).reshape(-1, 4, 4)
    for i, M in enumerate(want):
        scene.frame_set(scene.frame_start + i)
        gap = max(gap, float(np.abs(np.array(obj.matrix_world) - M).max()))
print("@@GAP@@", gap)
"""


def _check_blend_without_extension(blend, expected):
    """Reopen the .blend in a fresh Blender (bpy) without the extension and replay the keys."""
    with tempfile.TemporaryDirectory(prefix="logexp_demo_check_") as tmp:
        data = os.path.join(tmp, "expected.json")
        with open(data, "w") as fh:
            json.dump(expected, fh)
        env = dict(os.environ, BLENDER_USER_RESOURCES=tmp, PYTHONPATH="")
        proc = subprocess.run([sys.executable, "-c", _CHECK_SCRIPT, blend, data], env=env,
                              capture_output=True, text=True, timeout=300, cwd=tmp)
    for line in proc.stdout.splitlines():
        if line.startswith("@@GAP@@"):
            return float(line.split()[1])
    raise RuntimeError("reopening the .blend without the extension failed:\n"
                       + proc.stdout[-3000:] + proc.stderr[-3000:])


if __name__ == "__main__":
    sys.exit(main())
