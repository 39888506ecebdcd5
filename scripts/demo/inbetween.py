"""In-betweens: four generated scenes keyed by hand, Blender's own interpolation beside
``logexp.inbetween`` (Euler wobble, spin and travel, two turns, scale with rotation).

Each case builds a scene (keys, onion-skin copies, trails, labels) and returns it with a
summary of what it measured; ``run`` renders them, saves logexp_demo.blend (keys and static
geometry only) and checks it plays the same without the extension.
"""

import math
import os
import time

import numpy as np
from mathutils import Euler, Matrix

from ..common.blender import set_interpolation
from . import replay
from . import scene as S

PICTURES = ("inbetween_euler_wobble.png", "inbetween_spin_travel.png",
            "inbetween_two_turns.png", "inbetween_scale_rotation.png")


def _rotation_angle_between(Ma, Mb):
    """Angles (degrees) of the relative rotations between the rotation parts of two tracks."""
    Ra = Ma[:, :3, :3] / np.linalg.norm(Ma[:, :3, :3], axis=1, keepdims=True)
    Rb = Mb[:, :3, :3] / np.linalg.norm(Mb[:, :3, :3], axis=1, keepdims=True)
    rel = np.swapaxes(Ra, 1, 2) @ Rb
    c = np.clip(0.5 * (np.trace(rel, axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    return np.degrees(np.arccos(c))


def case_euler_wobble(core):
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
        set_interpolation(obj)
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
    top = S.TOP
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
        S.text_at(deco, f"frame {f}", tuple((M @ tip)[:3] + shift), 0.28, facing=cam)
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


def case_spin_travel(core):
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
        set_interpolation(obj)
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
    top = S.TOP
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


def case_two_turns(core):
    """A propeller keyed 0 -> 720 deg: Euler keys, quaternion keys, LogExp in-betweens."""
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
        set_interpolation(obj)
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
        S.add_object(f"key {f}", dot, plot, S.LOGEXP, S.translation(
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
    top = S.TOP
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


def case_scale_rotation(core):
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
        set_interpolation(obj)
    # The animated pair (hidden in the render) plays below the film strip in the viewport.
    blender.location, ours.location = (-2.5, -2.2 * ROW, 0.0), (2.5, -2.2 * ROW, 0.0)
    S.run_inbetween(scene, [ours], step=2, method="SCREW", timing="LINEAR")
    frames = list(range(S.FRAME_START, S.FRAME_END + 1, 4))
    columns = np.arange(len(frames)) - 0.5 * (len(frames) - 1)
    mid = len(frames) // 2
    plate = S.boxes_mesh("plate", [((-0.5 * COLUMN + 0.1, -ROW - 2.6, -0.4),
                                    (0.5 * COLUMN - 0.1, 2.85, -0.3))])
    S.add_object("midpoint plate", plate, deco, (0.9, 0.9, 0.91),
                 S.translation((columns[mid] * COLUMN, 0.0, 0.0)))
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
    top = S.TOP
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


CASES = dict(zip(PICTURES, (case_euler_wobble, case_spin_travel, case_two_turns,
                            case_scale_rotation)))


def run(out_dir, core, pictures, check=True):
    """Build and render the cases named in ``pictures``, save them in one .blend; returns
    the paths written."""
    placeholder = S.fresh_file()
    written, scenes, summaries = [], [], {}
    for picture in pictures:
        t0 = time.perf_counter()
        scene, summary = CASES[picture](core)
        written.append(S.render(scene, os.path.join(out_dir, picture)))
        scenes.append(scene)
        summary["picture"] = picture
        summary["seconds"] = round(time.perf_counter() - t0, 2)
        summaries[scene.name] = summary
        print(f"[demo] {scene.name} -> {picture} ({summary['seconds']:.1f} s): "
              f"{summary['headline']}")
    if not scenes:
        return written
    S.activate(scenes[0])
    expected = {}
    for scene in scenes:  # matrix_world of every animated object at every frame
        S.activate(scene)
        for obj in scene.objects:
            if obj.animation_data is not None and obj.animation_data.action is not None:
                expected[f"{scene.name}/{obj.name}"] = {
                    "frames": S.FRAMES, "matrices": S.sample_matrices(scene, obj, S.FRAMES)}
    blend = S.file_of_scenes(placeholder, scenes, os.path.join(out_dir, "logexp_demo.blend"))
    written.append(blend)
    if check:
        gap = replay.worst(replay.check(blend, expected), "max_gap_to_this_session")
        summaries["_blend_check"] = {"objects": len(expected), "max_matrix_difference": gap}
        print(f"[demo] {os.path.basename(blend)} reopened without the extension: "
              f"{len(expected)} animated objects play as built (max difference {gap:.1e})")
    return written + [S.write_json(out_dir, "scenes.json", summaries)]
