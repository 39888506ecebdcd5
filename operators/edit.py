"""Poisson editing operators: Bind, Apply as Shape Key, Bake Point Cache, Unbind."""

import bpy

from . import bridge, common, edit_live, live


class LOGEXP_OT_edit_bind(bpy.types.Operator):
    """Bind the mesh for Poisson editing: moving, turning or scaling a handle's control object
    then edits the mesh, carrying the rotation into the details"""

    bl_idname = "logexp.edit_bind"
    bl_label = "Bind Edit"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return common.active_mesh(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_edit
        try:
            edit_live.check_object(obj)
            if s.bound:
                edit_live.unbind(obj)
            edit_live.forget(obj)
            plan = edit_live.build_plan(obj)
        except ValueError as err:
            return common.cancel(self, err)
        block, created = live.result_key(obj, edit_live.RESULT_KEY)
        s.result_key = block.name
        s.created_basis = created
        s.bind_matrix = [v for row in obj.matrix_world for v in row]
        for h in s.handles:
            h.bind_matrix = [v for row in h.control.matrix_world for v in row]
            h.bind_euler = tuple(h.control.rotation_euler)
            h.last_log = (0.0, 0.0, 0.0)
        s.signature = bridge.topology_text(obj.data)
        s.bound = True
        live.lock_interface_for_render(context.scene)
        edit_live.remember(obj, plan)
        edit_live.apply(obj)
        notes = "; ".join(plan.warnings)
        self.report({"WARNING"} if notes else {"INFO"},
                    f'Bound "{obj.name}" with {len(s.handles)} handle(s)'
                    + (f" ({notes})" if notes else ""))
        return {"FINISHED"}


LOGEXP_OT_edit_unbind = common.unbind_operator(
    "logexp.edit_unbind", "Unbind Edit",
    "Remove the live edit and its result shape key; the mesh returns to its rest shape",
    edit_live.runtime)
LOGEXP_OT_edit_apply = common.apply_operator(
    "logexp.edit_apply", "Apply as Shape Key",
    "Keep the current edit as an ordinary shape key and unbind",
    edit_live.runtime, edit_live.evaluate, "LogExp Edit Applied")
LOGEXP_OT_edit_bake = common.bake_operator(
    "logexp.edit_bake", "Bake Point Cache",
    "Bake the animated edit to a point cache played by a Mesh Cache modifier, so it renders "
    "without this extension", edit_live.runtime, edit_live.get_plan, edit_live.evaluate,
    restart=lambda obj, plan: edit_live.restart_tracking(obj))
LOGEXP_OT_edit_handle_add, LOGEXP_OT_edit_handle_remove = common.list_operators(
    "edit_handle", "logexp_edit", "handles", "handle_index", "Handle")

classes = (LOGEXP_OT_edit_bind, LOGEXP_OT_edit_unbind, LOGEXP_OT_edit_apply,
           LOGEXP_OT_edit_bake, LOGEXP_OT_edit_handle_add, LOGEXP_OT_edit_handle_remove)
