"""``logexp.inbetween``: keys in-betweens along screw motions and log-exp paths."""

import bpy
import numpy as np
from bpy.props import EnumProperty, IntProperty

from ..core import inbetween as path_core
from . import bridge, common

METHOD_ITEMS = [
    ("SCREW", "Screw Motion",
     "Rigid part along the screw motion (dual-quaternion ScLERP), scale log-linear"),
    ("LOGEXP", "Log-Exp",
     "Rotation along the geodesic, scale log-linear, location straight"),
]
TIMING_ITEMS = [
    ("LINEAR", "Linear", "Constant speed between the two keys"),
    ("EASE", "Ease In-Out", "Slow in and slow out, like Blender's default keys"),
]
# A channel whose in-between values move less than this is left unkeyed. Channels are float32
# and the path starts from a polar decomposition of them, so a still channel reads ~1e-7 off.
_CHANGE_TOL = 1e-5


def selected_targets(context):
    """Selected pose bones in Pose Mode, selected objects otherwise."""
    if context.mode == "POSE":
        return list(context.selected_pose_bones or [])
    return list(context.selected_objects or [])


def _label(target):
    if isinstance(target, bpy.types.PoseBone):
        return f'{target.id_data.name}: bone "{target.name}"'
    return f'"{target.name}"'


class InbetweenOptions:
    """The in-between settings, declared once: the operator's properties and, through
    ``ui.settings.LOGEXP_PG_inbetween``, the sidebar's ``Scene.logexp.inbetween`` (a mixin:
    Blender registers its annotations with each class that inherits it)."""

    frame_start: IntProperty(name="Start Frame", description="Frame of the first key",
                             default=1, min=-1048574, max=1048574)
    frame_end: IntProperty(name="End Frame", description="Frame of the second key",
                           default=25, min=-1048574, max=1048574)
    step: IntProperty(name="Step", description="Insert a key every this many frames",
                      default=2, min=1, max=10000, soft_max=24)
    method: EnumProperty(name="Path", items=METHOD_ITEMS, default="SCREW",
                         description="How the transform moves between the keys")
    timing: EnumProperty(name="Timing", items=TIMING_ITEMS, default="LINEAR",
                         description="How fast the transform moves along the path")


def copy_options(source, target):
    """Copy every in-between setting from ``source`` to ``target`` (settings, operator)."""
    for name in InbetweenOptions.__annotations__:
        setattr(target, name, getattr(source, name))


class LOGEXP_OT_inbetween(InbetweenOptions, bpy.types.Operator):
    """Insert in-between keys along the screw motion or log-exp path between two keys, so
    the motion neither wobbles nor shrinks the way per-channel interpolation does"""

    bl_idname = "logexp.inbetween"
    bl_label = "Insert In-betweens"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        if context.mode not in {"OBJECT", "POSE"}:
            cls.poll_message_set("Switch to Object Mode (or Pose Mode for bones)")
            return False
        if not selected_targets(context):
            cls.poll_message_set("Select objects, or pose bones in Pose Mode, that have keys")
            return False
        return True

    def execute(self, context):
        try:
            plan, shear = self._plan(context)
        except ValueError as err:
            return common.cancel(self, err)
        scene = context.scene
        wm = context.window_manager
        inserted = 0
        wm.progress_begin(0, len(plan))
        try:
            # Keys on every target or on none: an error removes the keys added so far.
            with bridge.kept_frame(scene), \
                    bridge.all_or_nothing(*(step[0].id_data for step in plan)):
                try:
                    bridge.set_frame(scene, self.frame_start)
                    for i, (target, frames, loc, rot, scale, channels) in enumerate(plan):
                        inserted += bridge.key_transforms(target, frames, loc, rot, scale,
                                                          channels)
                        wm.progress_update(i + 1)
                finally:
                    wm.progress_end()
        except (ValueError, RuntimeError) as err:
            return common.cancel(self, err)
        if shear > 1e-4:
            self.report({"WARNING"},
                        f"The path passes through shear of {shear:.3g} that location, "
                        "rotation and scale channels cannot hold; the nearest was keyed")
        self.report({"INFO"}, f"Inserted {inserted} keys on {len(plan)} target(s), frames "
                    f"{self.frame_start}-{self.frame_end} every {self.step}")
        return {"FINISHED"}

    def _plan(self, context):
        """Validate everything and compute every key before anything is changed."""
        f0, f1, step = self.frame_start, self.frame_end, self.step
        if f1 <= f0:
            raise ValueError(f"End frame ({f1}) must come after start frame ({f0})")
        frames = list(range(f0 + step, f1, step))
        if not frames:
            raise ValueError(f"No frame lies between {f0} and {f1} with step {step}: "
                             "lower the step or widen the range")
        targets = selected_targets(context)
        if not targets:
            raise ValueError("Select objects, or pose bones in Pose Mode, that have keys")
        for target in targets:
            if bridge.is_linked(target, data=False):
                raise ValueError(f"{_label(target)} is linked from a library and cannot be "
                                 "keyed: make it local or use a library override")
            keyed = bridge.keyed_frames(target)
            missing = [f for f in (f0, f1) if round(float(f), 3) not in keyed]
            if missing:
                raise ValueError(f"{_label(target)} has no transform key at frame "
                                 f"{missing[0]}: key it at {f0} and {f1} first")

        samples = list(range(f0, f1 + 1))
        basis = bridge.sample_basis_matrices(context.scene, targets, samples)
        t = path_core.timing((np.asarray(frames, float) - f0) / (f1 - f0),
                             self.timing.lower())
        plan = []
        max_shear = 0.0
        for target, track in zip(targets, basis):
            try:
                rotations = path_core.split(track)[0]
            except ValueError as err:
                raise ValueError(f"{_label(target)}: {err}") from None
            turn = path_core.unwrap_rotations(rotations)[-1]
            M = path_core.path(track[0], track[-1], t, self.method.lower(), turn)
            loc, rot, scale, shear = path_core.to_channels(M)
            max_shear = max(max_shear, float(shear.max()))
            channels = self._channels_to_key(target, track[0], loc, rot, scale)
            plan.append((target, frames, loc, rot, scale, channels))
        return plan, max_shear

    @staticmethod
    def _channels_to_key(target, start, loc, rot, scale):
        """Key the channels that are animated or that move along the path."""
        animated = bridge.animated_channels(target)
        start_loc, start_rot, start_scale, _ = path_core.to_channels(start)
        keyed = set()
        if "location" in animated or np.abs(loc - start_loc).max() > _CHANGE_TOL:
            keyed.add("location")
        if any(c.startswith("rotation") for c in animated) or \
                np.abs(rot - start_rot).max() > _CHANGE_TOL:
            keyed.add("rotation")
        if "scale" in animated or np.abs(scale - start_scale).max() > _CHANGE_TOL:
            keyed.add("scale")
        return keyed


class LOGEXP_OT_inbetween_range_from_keys(common.Undoable, bpy.types.Operator):
    """Set the in-between range to the keys around the current frame of the active target"""

    bl_idname = "logexp.inbetween_range_from_keys"
    bl_label = "Keys Around Current Frame"

    @classmethod
    def poll(cls, context):
        if not selected_targets(context):
            cls.poll_message_set("Select a keyed object, or pose bone in Pose Mode")
            return False
        return True

    def execute(self, context):
        settings = context.scene.logexp.inbetween
        frame = context.scene.frame_current
        target = context.active_pose_bone if context.mode == "POSE" else context.active_object
        target = target or selected_targets(context)[0]
        keyed = bridge.keyed_frames(target)
        before = [f for f in keyed if f <= frame]
        after = [f for f in keyed if f > frame]
        if not before or not after:
            return common.cancel(self, ValueError(
                f'"{target.name}" needs a transform key on each side of frame {frame}'))
        settings.frame_start, settings.frame_end = int(before[-1]), int(after[0])
        return {"FINISHED"}


classes = (LOGEXP_OT_inbetween, LOGEXP_OT_inbetween_range_from_keys)
