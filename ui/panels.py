"""The "LogExp" tab of the 3D View sidebar."""

import bpy

from ..operators import bridge
from ..operators.inbetween import selected_targets


class LOGEXP_OT_inbetween_range_from_keys(bpy.types.Operator):
    """Set the in-between range to the keys around the current frame of the active target"""

    bl_idname = "logexp.inbetween_range_from_keys"
    bl_label = "Keys Around Current Frame"
    bl_options = {"REGISTER", "UNDO"}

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
            self.report({"ERROR"}, f'"{target.name}" needs a transform key on each side of '
                        f"frame {frame}")
            return {"CANCELLED"}
        settings.frame_start, settings.frame_end = int(before[-1]), int(after[0])
        return {"FINISHED"}


class LOGEXP_PT_inbetween(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "LogExp"
    bl_label = "In-betweens"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.logexp.inbetween
        layout.use_property_split = True
        col = layout.column(align=True)
        col.prop(settings, "frame_start")
        col.prop(settings, "frame_end")
        layout.operator(LOGEXP_OT_inbetween_range_from_keys.bl_idname, icon="KEYFRAME")
        layout.prop(settings, "step")
        layout.prop(settings, "method")
        layout.prop(settings, "timing")
        op = layout.operator("logexp.inbetween", icon="IPO_EASE_IN_OUT")
        op.frame_start = settings.frame_start
        op.frame_end = settings.frame_end
        op.step = settings.step
        op.method = settings.method
        op.timing = settings.timing


classes = (LOGEXP_OT_inbetween_range_from_keys, LOGEXP_PT_inbetween)
