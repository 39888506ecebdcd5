"""Animation: transform f-curves, sampling and keying transforms, keyed custom properties."""

import bpy
import numpy as np
from bpy_extras import anim_utils

from .objects import basis_matrix
from .scene import kept_frame

TRANSFORM_CHANNELS = ("location", "rotation_euler", "rotation_quaternion",
                      "rotation_axis_angle", "scale")


def _fcurves(owner):
    """F-curves of the ID's action slot (slotted actions, 4.4+ and 5.x), or []."""
    ad = owner.animation_data
    if ad is None or ad.action is None:
        return []
    bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
    return [] if bag is None else list(bag.fcurves)


def transform_fcurves(target):
    """F-curves of the target's own location/rotation/scale channels, by data path.

    ``target`` is an Object or a PoseBone. Works with slotted actions (4.4+) and 5.x, where
    ``Action.fcurves`` is gone. Returns {channel: [fcurve, ...]}.
    """
    prefix = "" if isinstance(target, bpy.types.Object) else target.path_from_id() + "."
    found = {}
    for fc in _fcurves(target.id_data):
        if fc.data_path.startswith(prefix):
            channel = fc.data_path[len(prefix):]
            if channel in TRANSFORM_CHANNELS:
                found.setdefault(channel, []).append(fc)
    return found


def animated_channels(target):
    """Names of the target's transform channels that have f-curves."""
    return set(transform_fcurves(target))


def keyed_frames(target):
    """Sorted frames at which any transform channel of the target has a keyframe."""
    frames = set()
    for curves in transform_fcurves(target).values():
        for fc in curves:
            frames.update(round(kp.co.x, 3) for kp in fc.keyframe_points)
    return sorted(frames)


def is_animated(obj, data_path):
    """True when the object's action has an f-curve for ``data_path``."""
    return any(fc.data_path == data_path for fc in _fcurves(obj))


def key_property(obj, data_path, frame, value):
    """Set a property of ``obj`` given by ``data_path`` (e.g. ``"logexp_morph.factor"``) and
    key it at ``frame``."""
    owner, _, name = data_path.rpartition(".")
    setattr(obj.path_resolve(owner) if owner else obj, name, value)
    obj.keyframe_insert(data_path, frame=frame)


def property_path(name):
    """The data path of the custom property ``name`` (quotes, backslashes escaped)."""
    return f'["{bpy.utils.escape_identifier(name)}"]'


def add_slider(obj, name, value, description):
    """A custom float property ``name`` on ``obj`` from 0 to 1, set to ``value``."""
    obj[name] = float(value)
    ui = obj.id_properties_ui(name)
    ui.update(min=0.0, max=1.0, soft_min=0.0, soft_max=1.0, description=description)


def copy_keyframes(obj, source_path, target_prop):
    """Key the custom property ``target_prop`` like ``source_path`` is keyed (values, timing,
    interpolation and handles), so it plays the same. Nothing when the source is not keyed."""
    curves = _fcurves(obj)
    source = next((fc for fc in curves if fc.data_path == source_path), None)
    if source is None:
        return
    path = property_path(target_prop)
    for kp in source.keyframe_points:
        obj[target_prop] = kp.co.y
        obj.keyframe_insert(path, frame=kp.co.x)
    target = next(fc for fc in _fcurves(obj) if fc.data_path == path)
    for kp_src, kp_dst in zip(source.keyframe_points, target.keyframe_points):
        kp_dst.interpolation = kp_src.interpolation
        kp_dst.easing = kp_src.easing
        kp_dst.handle_left_type, kp_dst.handle_right_type = (kp_src.handle_left_type,
                                                             kp_src.handle_right_type)
        kp_dst.handle_left, kp_dst.handle_right = kp_src.handle_left, kp_src.handle_right


def sample_basis_matrices(scene, targets, frames):
    """``matrix_basis`` of every target at every frame: ``(len(targets), len(frames), 4, 4)``.

    The frame is restored afterwards. matrix_basis is what the channels hold (local to the
    parent and, for bones, to the rest pose), so constraints and drivers do not leak in.
    """
    out = np.empty((len(targets), len(frames), 4, 4))
    with kept_frame(scene):
        for j, frame in enumerate(frames):
            scene.frame_set(int(frame))
            for i, target in enumerate(targets):
                out[i, j] = basis_matrix(target)
    return out


def key_transforms(target, frames, location, rotation, scale, channels):
    """Insert keys on ``target`` at ``frames``.

    ``location (k, 3)``, ``rotation (k, 3, 3)``, ``scale (k, 3)``; ``channels`` is the subset
    of {"location", "rotation", "scale"} to key. Rotations are written in the target's own
    rotation mode, each converted compatibly with the previous key (Euler angles keep their
    winding, quaternions their hemisphere), starting from the channel values at the frame
    before the first one, which the caller has set.
    """
    from mathutils import Matrix, Quaternion

    group = target.name if isinstance(target, bpy.types.PoseBone) else ""
    mode = target.rotation_mode
    prev_quat = target.rotation_quaternion.copy()
    prev_euler = target.rotation_euler.copy()
    inserted = 0
    for i, frame in enumerate(frames):
        if "location" in channels:
            target.location = location[i]
            target.keyframe_insert("location", frame=frame, group=group)
            inserted += 1
        if "rotation" in channels:
            quat = Matrix(rotation[i].tolist()).to_quaternion()
            if quat.dot(prev_quat) < 0:
                quat.negate()
            prev_quat = quat
            if mode == "QUATERNION":
                target.rotation_quaternion = quat
                path = "rotation_quaternion"
            elif mode == "AXIS_ANGLE":
                axis, angle = quat.to_axis_angle()
                target.rotation_axis_angle = (angle, axis.x, axis.y, axis.z)
                path = "rotation_axis_angle"
            else:
                euler = Quaternion(quat).to_euler(mode, prev_euler)
                prev_euler = euler
                target.rotation_euler = euler
                path = "rotation_euler"
            target.keyframe_insert(path, frame=frame, group=group)
            inserted += 1
        if "scale" in channels:
            target.scale = scale[i]
            target.keyframe_insert("scale", frame=frame, group=group)
            inserted += 1
    return inserted


def depend_on(obj, key_name, others):
    """Make the evaluation of ``obj`` depend on the objects ``others`` (a cage, controls):
    the value of its shape key ``key_name`` (the tool's result key, at 1) gets a driver that
    stays 1 and reads each of them. A render's depsgraph then holds and animates them even
    when they are disabled in renders, so the live handlers read their frame there. The
    driver goes with the key."""
    block = obj.data.shape_keys.key_blocks[key_name]
    block.driver_remove("value")
    others = [o for o in others if o is not None]
    if not others:
        return
    driver = block.driver_add("value").driver
    driver.type = "SCRIPTED"
    for i, other in enumerate(others):
        var = driver.variables.new()
        var.name = f"source{i}"
        var.type = "SINGLE_PROP"
        var.targets[0].id_type = "OBJECT"
        var.targets[0].id = other
        var.targets[0].data_path = "location"
    driver.expression = "1.0"
