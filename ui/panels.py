"""The "LogExp" tab of the 3D View sidebar: one panel per tool and the lists they show."""

import bpy

from ..operators import cage_live, edit_live, morph_live
from ..operators.cage_live import STRENGTHS
from ..operators.inbetween import copy_options


class _SidebarPanel:
    """The LogExp tab of the 3D View sidebar."""

    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "LogExp"


def draw_list(layout, list_id, settings, collection, index, prefix, rows=2):
    row = layout.row()
    row.template_list(list_id, "", settings, collection, settings, index, rows=rows)
    sub = row.column(align=True)
    sub.operator(f"logexp.{prefix}_add", icon="ADD", text="")
    sub.operator(f"logexp.{prefix}_remove", icon="REMOVE", text="")


def split_column(layout):
    """A column with labels beside the fields."""
    col = layout.column()
    col.use_property_split = True
    return col


def draw_cache(layout, settings, operator, text="Bake Point Cache", target=None):
    row = layout.row(align=True)
    row.prop(settings, "frame_start")
    row.prop(settings, "frame_end")
    layout.prop(settings, "cache_path")
    op = layout.operator(operator, text=text, icon="FILE_CACHE")
    if target is not None:
        op.target = target


class _MeshToolPanel(_SidebarPanel):
    """A tool panel shown for the active mesh object. Its ``draw`` uses nothing of ``self``
    but ``layout`` (the tests draw panels on a stand-in)."""

    @classmethod
    def poll(cls, context):
        obj = context.active_object
        return obj is not None and obj.type == "MESH"


def draw_bind(layout, runtime, obj):
    """Bind / Unbind buttons, then what the last evaluation had to say."""
    tool = runtime.tool
    row = layout.row(align=True)
    row.operator(f"logexp.{tool}_bind", text="Re-bind" if runtime.settings(obj).bound
                 else "Bind", icon="LINKED")
    row.operator(f"logexp.{tool}_unbind", text="Unbind", icon="UNLINKED")
    message = runtime.status(obj)
    if message:
        layout.label(text=message, icon="ERROR")
    if obj.data.users - obj.data.use_fake_user > 1:  # a linked duplicate
        layout.operator("logexp.make_single_user", icon="UNLINKED")
    for note in runtime.notes(obj):
        # A note is clauses joined by "; ": one line each, so a narrow panel keeps them.
        for i, clause in enumerate(note.split("; ")):
            layout.label(text=clause, icon="INFO" if i == 0 else "BLANK1")


def draw_keep(layout, runtime, obj):
    """Bind and the two ways of keeping the result: Apply as Shape Key, Bake Point Cache."""
    draw_bind(layout, runtime, obj)
    layout.operator(f"logexp.{runtime.tool}_apply", icon="SHAPEKEY_DATA")
    draw_cache(layout.box(), runtime.settings(obj), f"logexp.{runtime.tool}_bake")


class LOGEXP_PT_inbetween(_SidebarPanel, bpy.types.Panel):
    bl_label = "In-betweens"

    def draw(self, context):
        layout = self.layout
        settings = context.scene.logexp.inbetween
        layout.use_property_split = True
        col = layout.column(align=True)
        col.prop(settings, "frame_start")
        col.prop(settings, "frame_end")
        layout.operator("logexp.inbetween_range_from_keys", icon="KEYFRAME")
        layout.prop(settings, "step")
        layout.prop(settings, "method")
        layout.prop(settings, "timing")
        copy_options(settings, layout.operator("logexp.inbetween", icon="IPO_EASE_IN_OUT"))


class _RowList:
    """A UIList drawing each item as one aligned row (``draw_row``)."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property,
                  index=0):
        self.draw_row(layout.row(align=True), data.id_data, item)


class LOGEXP_UL_morph_constraints(_RowList, bpy.types.UIList):
    def draw_row(self, row, obj, item):
        row.prop_search(item, "vertex_group", obj, "vertex_groups", text="")
        row.prop(item, "curve", text="")
        row.prop(item, "hard", text="", icon="PINNED" if item.hard else "UNPINNED")
        if not item.hard:
            row.prop(item, "weight", text="")


class LOGEXP_UL_blend_keys(_RowList, bpy.types.UIList):
    def draw_row(self, row, obj, item):
        if obj.data.shape_keys:
            row.prop_search(item, "key", obj.data.shape_keys, "key_blocks", text="")
        row.prop(item, "weight", text="")


class LOGEXP_UL_edit_handles(_RowList, bpy.types.UIList):
    def draw_row(self, row, obj, item):
        row.prop_search(item, "vertex_group", obj, "vertex_groups", text="")
        row.prop(item, "control", text="")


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
        col = split_column(layout)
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
        draw_bind(layout, morph_live.runtime, obj)
        playback = morph_live.runtime.playback(obj)
        if playback:
            layout.label(text=playback, icon="PLAY")
        box = layout.box()
        box.label(text="Bake")
        col = split_column(box)
        col.prop(s, "inbetweens")
        col.operator("logexp.morph_bake", text="Bake In-betweens").target = "INBETWEENS"
        draw_cache(col, s, "logexp.morph_bake", target="POINTCACHE")
        layout.operator("logexp.morph_show_distortion", icon="MOD_VERTEX_WEIGHT")


class LOGEXP_PT_edit(_MeshToolPanel, bpy.types.Panel):
    bl_label = "Edit"

    def draw(self, context):
        layout, obj = self.layout, context.active_object
        s = obj.logexp_edit
        split_column(layout).prop_search(s, "anchor_group", obj, "vertex_groups")
        layout.label(text="Handles (vertex group, control object)")
        draw_list(layout, "LOGEXP_UL_edit_handles", s, "handles", "handle_index", "edit_handle")
        col = split_column(layout)
        col.prop(s, "mode")
        col.prop(s, "order")
        if s.mode == "ARAP":
            col.prop(s, "live_iterations")
            box = layout.box()
            live = edit_live.runtime.live_iterations(obj)
            box.label(text=f"While moving: {live} iteration(s) per update" if live is not None
                      else "While moving: iterated until converged (Live Preview Quality)",
                      icon="PLAY")
            box.label(text="At rest, Bake, Apply: iterated until converged", icon="CHECKMARK")
            shown = edit_live.runtime.quality(obj)
            if shown:
                box.label(text=f"Shown: {shown}", icon="INFO")
        else:
            col.prop(s, "blend")
        draw_keep(layout, edit_live.runtime, obj)


class LOGEXP_PT_cage(_MeshToolPanel, bpy.types.Panel):
    bl_label = "Cage"

    def draw(self, context):
        obj = context.active_object
        s = obj.logexp_cage
        col = split_column(self.layout)
        row = col.row(align=True)
        row.prop(s, "cage")
        row.operator("logexp.cage_make", text="", icon="MESH_ICOSPHERE")
        col.prop(s, "method")
        if s.method == "LOGEXP":
            for name in STRENGTHS:
                row = col.row(align=True)
                row.prop(s, f"{name}_strength")
                if s.cage is not None:
                    row.prop_search(s, f"{name}_group", s.cage, "vertex_groups", text="")
        draw_keep(self.layout, cage_live.runtime, obj)


classes = (LOGEXP_PT_inbetween,
           LOGEXP_UL_morph_constraints, LOGEXP_UL_blend_keys, LOGEXP_PT_morph,
           LOGEXP_UL_edit_handles, LOGEXP_PT_edit, LOGEXP_PT_cage)
