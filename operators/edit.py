"""Poisson editing operators: Bind, Apply as Shape Key, Bake Point Cache, Unbind, handles."""

import bpy

from . import common, edit_live


class _Edit:
    runtime = edit_live.runtime


class LOGEXP_OT_edit_bind(_Edit, common.Bind, bpy.types.Operator):
    """Bind the mesh for Poisson editing: moving, turning or scaling a handle's control object
    then edits the mesh, carrying the rotation into the details"""

    bl_idname = "logexp.edit_bind"
    bl_label = "Bind Edit"

    def bound_message(self, obj):
        return f'Bound "{obj.name}" with {len(obj.logexp_edit.handles)} handle(s)'


class LOGEXP_OT_edit_unbind(_Edit, common.Unbind, bpy.types.Operator):
    """Remove the live edit and its result shape key; the mesh returns to its rest shape"""

    bl_idname = "logexp.edit_unbind"
    bl_label = "Unbind Edit"


class LOGEXP_OT_edit_apply(_Edit, common.ApplyAsShapeKey, bpy.types.Operator):
    """Keep the current edit as an ordinary shape key and unbind"""

    bl_idname = "logexp.edit_apply"
    bl_label = "Apply as Shape Key"


class LOGEXP_OT_edit_bake(_Edit, common.BakePointCache, bpy.types.Operator):
    """Bake the animated edit to a point cache played by a Mesh Cache modifier, so it renders
    without this extension"""

    bl_idname = "logexp.edit_bake"
    bl_label = "Bake Point Cache"


class _Handles:
    settings_attr, collection, index = "logexp_edit", "handles", "handle_index"


class LOGEXP_OT_edit_handle_add(_Handles, common.ListAdd, bpy.types.Operator):
    """Add a handle"""

    bl_idname = "logexp.edit_handle_add"
    bl_label = "Add Handle"


class LOGEXP_OT_edit_handle_remove(_Handles, common.ListRemove, bpy.types.Operator):
    """Remove the selected handle"""

    bl_idname = "logexp.edit_handle_remove"
    bl_label = "Remove Handle"


classes = (LOGEXP_OT_edit_bind, LOGEXP_OT_edit_unbind, LOGEXP_OT_edit_apply,
           LOGEXP_OT_edit_bake, LOGEXP_OT_edit_handle_add, LOGEXP_OT_edit_handle_remove)
