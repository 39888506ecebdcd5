"""Cage deformation operators: Bind (with progress), Apply as Shape Key, Bake, Unbind."""

import bpy

from . import bridge, cage_live, common, live


class LOGEXP_OT_cage_bind(bpy.types.Operator):
    """Bind the mesh to its cage as both are now; editing, moving or animating the cage then
    deforms the mesh"""

    bl_idname = "logexp.cage_bind"
    bl_label = "Bind Cage"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return common.active_mesh(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_cage
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            cage_live.check_object(obj)
            if s.bound:
                cage_live.unbind(obj)
            cage_live.forget(obj)
            rest_cage = cage_live.current_cage(obj)
            binding = cage_live.build_binding(
                obj, rest_cage, progress=lambda f: wm.progress_update(int(100 * f)))
        except ValueError as err:
            return common.cancel(self, err)
        finally:
            wm.progress_end()
        block, created = live.result_key(obj, cage_live.RESULT_KEY)
        s.result_key = block.name
        s.created_basis = created
        s.signature = bridge.topology_text(obj.data)
        s.cage_name = s.cage.name
        s.bound = True
        live.lock_interface_for_render(context.scene)
        cage_live.remember(obj, binding, rest_cage)
        cage_live.apply(obj)
        notes = "; ".join(getattr(binding, "warnings", []))
        self.report({"WARNING"} if notes else {"INFO"},
                    f'Bound "{obj.name}" to cage "{s.cage.name}"'
                    + (f" ({notes})" if notes else ""))
        return {"FINISHED"}


LOGEXP_OT_cage_unbind = common.unbind_operator(
    "logexp.cage_unbind", "Unbind Cage",
    "Remove the cage deformation and its result shape key", cage_live.runtime)
LOGEXP_OT_cage_apply = common.apply_operator(
    "logexp.cage_apply", "Apply as Shape Key",
    "Keep the current deformation as an ordinary shape key and unbind",
    cage_live.runtime, cage_live.evaluate, "LogExp Cage Applied")
LOGEXP_OT_cage_bake = common.bake_operator(
    "logexp.cage_bake", "Bake Point Cache",
    "Bake the animated cage deformation to a point cache played by a Mesh Cache modifier",
    cage_live.runtime, cage_live.get_binding, cage_live.evaluate,
    restart=lambda obj, binding: binding.reset_tracking())

classes = (LOGEXP_OT_cage_bind, LOGEXP_OT_cage_unbind, LOGEXP_OT_cage_apply,
           LOGEXP_OT_cage_bake)
