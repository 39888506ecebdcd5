"""The "LogExp" tab of the 3D View sidebar."""

import bpy

from ..operators import bridge, cage_live, edit_live, morph_live
from ..operators.inbetween import selected_targets


class _SidebarPanel:
    """The LogExp tab of the 3D View sidebar."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "LogExp"


class _MeshToolPanel(_SidebarPanel):
    """A tool panel shown for the active mesh object."""

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"


def draw_list(layout, list_id, settings, collection, index, prefix, rows=2):
    row = layout.row()
    row.template_list(list_id, "", settings, collection, settings, index, rows=rows)
    sub = row.column(align=True)
    sub.operator(f"logexp.{prefix}_add", icon="ADD", text="")
    sub.operator(f"logexp.{prefix}_remove", icon="REMOVE", text="")


def draw_bind(layout, tool, settings, runtime, obj):
    """Bind / Unbind buttons, then what the last evaluation had to say."""
    row = layout.row(align=True)
    row.operator(f"logexp.{tool}_bind", text="Re-bind" if settings.bound else "Bind",
                 icon="LINKED")
    row.operator(f"logexp.{tool}_unbind", text="Unbind", icon="UNLINKED")
    message = runtime.status(obj)
    if message:
        layout.label(text=message, icon="ERROR")
    for note in runtime.notes(obj):
        layout.label(text=note, icon="INFO")


def draw_cache(layout, settings, operator, text="Bake Point Cache", target=None):
    row = layout.row(align=True)
    row.prop(settings, "frame_start")
    row.prop(settings, "frame_end")
    layout.prop(settings, "cache_path")
    op = layout.operator(operator, text=text, icon="FILE_CACHE")
    if target is not None:
        op.target = target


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


class LOGEXP_PT_inbetween(_SidebarPanel, bpy.types.Panel):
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


class LOGEXP_UL_morph_constraints(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0):
        obj = data.id_data
        row = layout.row(align=True)
        row.prop_search(item, "vertex_group", obj, "vertex_groups", text="")
        row.prop(item, "curve", text="")
        row.prop(item, "hard", text="", icon="PINNED" if item.hard else "UNPINNED")
        if not item.hard:
            row.prop(item, "weight", text="")


class LOGEXP_UL_blend_keys(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0):
        obj = data.id_data
        row = layout.row(align=True)
        if obj.data.shape_keys:
            row.prop_search(item, "key", obj.data.shape_keys, "key_blocks", text="")
        row.prop(item, "weight", text="")


class LOGEXP_PT_morph(_MeshToolPanel, bpy.types.Panel):
    bl_label = "Morph"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        s = obj.logexp_morph
        keys = obj.data.shape_keys
        if keys is None:
            layout.label(text="Add shape keys to morph between", icon="INFO")
            return
        layout.prop(s, "mode", expand=True)
        col = layout.column()
        col.use_property_split = True
        if s.mode == "TWO_KEY":
            col.prop_search(s, "source_key", keys, "key_blocks")
            col.prop_search(s, "target_key", keys, "key_blocks")
            col.prop(s, "interpolation")
            col.prop(s, "turns")
        col.prop(s, "area_weighting")
        if s.mode == "TWO_KEY":
            layout.label(text="Path Constraints")
            draw_list(layout, "LOGEXP_UL_morph_constraints", s, "constraints",
                      "constraint_index", "morph_constraint")
            layout.prop(s, "factor", slider=True)
        else:
            draw_list(layout, "LOGEXP_UL_blend_keys", s, "blend_keys", "blend_index",
                      "morph_blend_key", rows=3)
        draw_bind(layout, "morph", s, morph_live.runtime, obj)
        box = layout.box()
        box.label(text="Bake")
        col = box.column()
        col.use_property_split = True
        col.prop(s, "inbetweens")
        col.operator("logexp.morph_bake", text="Bake In-betweens").target = "INBETWEENS"
        draw_cache(col, s, "logexp.morph_bake", target="POINTCACHE")
        layout.operator("logexp.morph_show_distortion", icon="MOD_VERTEX_WEIGHT")


class LOGEXP_UL_edit_handles(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0):
        obj = data.id_data
        row = layout.row(align=True)
        row.prop_search(item, "vertex_group", obj, "vertex_groups", text="")
        row.prop(item, "control", text="")


class LOGEXP_PT_edit(_MeshToolPanel, bpy.types.Panel):
    bl_label = "Edit"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        s = obj.logexp_edit
        col = layout.column()
        col.use_property_split = True
        col.prop_search(s, "anchor_group", obj, "vertex_groups")
        layout.label(text="Handles (vertex group, control object)")
        draw_list(layout, "LOGEXP_UL_edit_handles", s, "handles", "handle_index", "edit_handle")
        col = layout.column()
        col.use_property_split = True
        col.prop(s, "order")
        col.prop(s, "blend")
        draw_bind(layout, "edit", s, edit_live.runtime, obj)
        layout.operator("logexp.edit_apply", icon="SHAPEKEY_DATA")
        draw_cache(layout.box(), s, "logexp.edit_bake")


class LOGEXP_PT_cage(_MeshToolPanel, bpy.types.Panel):
    bl_label = "Cage"

    def draw(self, context):
        layout = self.layout
        obj = context.active_object
        s = obj.logexp_cage
        col = layout.column()
        col.use_property_split = True
        col.prop(s, "cage")
        col.prop(s, "method")
        if s.method == "LOGEXP":
            for name in ("rotation", "scale", "stretch"):
                row = col.row(align=True)
                row.prop(s, f"{name}_strength")
                if s.cage is not None:
                    row.prop_search(s, f"{name}_group", s.cage, "vertex_groups", text="")
        draw_bind(layout, "cage", s, cage_live.runtime, obj)
        layout.operator("logexp.cage_apply", icon="SHAPEKEY_DATA")
        draw_cache(layout.box(), s, "logexp.cage_bake")


classes = (LOGEXP_OT_inbetween_range_from_keys, LOGEXP_PT_inbetween,
           LOGEXP_UL_morph_constraints, LOGEXP_UL_blend_keys, LOGEXP_PT_morph,
           LOGEXP_UL_edit_handles, LOGEXP_PT_edit, LOGEXP_PT_cage)
