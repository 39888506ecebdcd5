"""Cage deformation operators: Make Cage, Bind, Apply as Shape Key, Bake,
Unbind."""

import bpy
from bpy.props import FloatProperty, IntProperty

from ..core import cage as cage_core, cage_make
from . import bridge, cage_live, common


class _Cage:
    runtime = cage_live.runtime


class LOGEXP_OT_cage_bind(_Cage, common.Bind, bpy.types.Operator):
    """Bind the mesh to its cage as both are now; editing, moving or animating the cage then
    deforms the mesh"""

    bl_idname = "logexp.cage_bind"
    bl_label = "Bind Cage"

    def bound_message(self, obj):
        return f'Bound "{obj.name}" to cage "{obj.logexp_cage.cage.name}"'

    def bound_reports(self, obj, plan, notes):
        # Points outside the cage are the warning users must not miss: a line of its own,
        # with how many and what the method does with them.
        n_out = int(plan.outside.sum())
        if not n_out:
            return super().bound_reports(obj, plan, notes)
        outside = cage_core.outside_warning(plan.method, n_out, plan.n_points)
        others = [note for note in notes if note != outside]
        return super().bound_reports(obj, plan, others) + [({"WARNING"}, outside)]


class LOGEXP_OT_cage_make(common.OnActiveMesh, bpy.types.Operator):
    """Build a closed low-poly cage around the mesh, with a margin, and choose it as the cage
    to bind to"""

    bl_idname = "logexp.cage_make"
    bl_label = "Make Cage"

    faces: IntProperty(name="Faces", default=cage_make.DEFAULT_FACES, min=12, soft_max=2000,
                       max=10000, description="Number of cage triangles to aim for (the cage "
                       "has at most that many)")
    margin: FloatProperty(name="Margin", default=cage_make.DEFAULT_MARGIN, min=0.005, max=0.5,
                          precision=3, description="Distance of the cage from the mesh, as a "
                          "fraction of the mesh's size (its bounding-box diagonal)")

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_cage
        if s.bound:
            return common.cancel(self, ValueError(
                f'"{obj.name}" is bound to the cage "{s.cage_name}": Unbind it before making '
                "a new cage"))
        if bridge.is_linked(obj, data=False):
            return common.cancel(self, ValueError(f'"{obj.name}" is linked from a library'))
        if bridge.vertex_count(obj) == 0:
            return common.cancel(self, ValueError(
                f'"{obj.name}" has no vertices to make a cage around'))
        try:
            V, F = cage_make.enclosing_cage(bridge.rest_positions(obj),
                                            bridge.triangles(obj.data), faces=self.faces,
                                            margin=self.margin)
        except ValueError as err:
            return common.cancel(self, err)
        cage = bridge.add_mesh_object(f"{obj.name} Cage", V, F, like=obj)
        s.cage = cage
        self.report({"INFO"}, f'Made the cage "{cage.name}" ({len(F)} triangles) around '
                    f'"{obj.name}" and chose it as its cage: press Bind')
        return {"FINISHED"}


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


classes = (LOGEXP_OT_cage_make, LOGEXP_OT_cage_bind, LOGEXP_OT_cage_unbind, LOGEXP_OT_cage_apply,
           LOGEXP_OT_cage_bake)
