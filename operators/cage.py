"""Cage deformation operators: Bind (with progress), Apply as Shape Key, Bake, Unbind."""

import bpy

from . import cage_live, common


class _Cage:
    runtime = cage_live.runtime


class LOGEXP_OT_cage_bind(_Cage, common.Bind, bpy.types.Operator):
    """Bind the mesh to its cage as both are now; editing, moving or animating the cage then
    deforms the mesh"""

    bl_idname = "logexp.cage_bind"
    bl_label = "Bind Cage"

    def build(self, context, obj):
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            return self.runtime.build_plan(
                obj, progress=lambda f: wm.progress_update(int(100 * f)))
        finally:
            wm.progress_end()

    def bound_message(self, obj):
        return f'Bound "{obj.name}" to cage "{obj.logexp_cage.cage.name}"'


class LOGEXP_OT_cage_unbind(_Cage, common.Unbind, bpy.types.Operator):
    """Remove the cage deformation and its result shape key"""

    bl_idname = "logexp.cage_unbind"
    bl_label = "Unbind Cage"


class LOGEXP_OT_cage_apply(_Cage, common.ApplyAsShapeKey, bpy.types.Operator):
    """Keep the current deformation as an ordinary shape key and unbind"""

    bl_idname = "logexp.cage_apply"
    bl_label = "Apply as Shape Key"


class LOGEXP_OT_cage_bake(_Cage, common.BakePointCache, bpy.types.Operator):
    """Bake the animated cage deformation to a point cache played by a Mesh Cache modifier"""

    bl_idname = "logexp.cage_bake"
    bl_label = "Bake Point Cache"


classes = (LOGEXP_OT_cage_bind, LOGEXP_OT_cage_unbind, LOGEXP_OT_cage_apply,
           LOGEXP_OT_cage_bake)
