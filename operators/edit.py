"""Poisson editing operators: Bind, Apply as Shape Key, Bake Point Cache, Unbind."""

import bpy

from . import bridge, edit_live, live


def _active_mesh(cls, context):
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        cls.poll_message_set("Select the mesh object to edit")
        return None
    if obj.mode == "EDIT":
        cls.poll_message_set("Leave Edit Mode first")
        return None
    return obj


def _bound(cls, context):
    obj = _active_mesh(cls, context)
    if obj is not None and not obj.logexp_edit.bound:
        cls.poll_message_set("Bind the edit first")
        return None
    return obj


def _cancel(op, err):
    op.report({"ERROR"}, str(err))
    return {"CANCELLED"}


def unbind(obj):
    s = obj.logexp_edit
    live.remove_result_key(obj, s.result_key or edit_live.RESULT_KEY,
                           remove_basis=s.created_basis)
    s.bound = False
    s.result_key = ""
    s.created_basis = False
    edit_live.forget(obj)


class LOGEXP_OT_edit_bind(bpy.types.Operator):
    """Bind the mesh for Poisson editing: moving, turning or scaling a handle's control object
    then edits the mesh, carrying the rotation into the details"""

    bl_idname = "logexp.edit_bind"
    bl_label = "Bind Edit"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _active_mesh(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_edit
        try:
            edit_live.check_object(obj)
            if s.bound:
                unbind(obj)
            edit_live.forget(obj)
            plan = edit_live.build_plan(obj)
        except ValueError as err:
            return _cancel(self, err)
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


class LOGEXP_OT_edit_unbind(bpy.types.Operator):
    """Remove the live edit and its result shape key; the mesh returns to its rest shape"""

    bl_idname = "logexp.edit_unbind"
    bl_label = "Unbind Edit"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        unbind(context.active_object)
        return {"FINISHED"}


class LOGEXP_OT_edit_apply(bpy.types.Operator):
    """Keep the current edit as an ordinary shape key and unbind"""

    bl_idname = "logexp.edit_apply"
    bl_label = "Apply as Shape Key"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        try:
            X = edit_live.evaluate(obj)
        except ValueError as err:
            return _cancel(self, err)
        s = obj.logexp_edit
        s.created_basis = False  # the basis now carries a real key: keep it
        unbind(obj)
        block = obj.shape_key_add(name="LogExp Edit Applied", from_mix=False)
        block.relative_key = obj.data.shape_keys.reference_key
        bridge.set_shape_key_positions(block, X)
        block.value = 1.0
        self.report({"INFO"}, f'Applied the edit as shape key "{block.name}"')
        return {"FINISHED"}


class LOGEXP_OT_edit_bake(bpy.types.Operator):
    """Bake the animated edit to a point cache played by a Mesh Cache modifier, so it renders
    without this extension"""

    bl_idname = "logexp.edit_bake"
    bl_label = "Bake Point Cache"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_edit
        try:
            plan = edit_live.get_plan(obj)
            path = live.bake_point_cache(context, obj, lambda: edit_live.evaluate(obj, plan),
                                         s.frame_start, s.frame_end, s.cache_path, "edit")
        except (ValueError, OSError) as err:
            return _cancel(self, err)
        unbind(obj)
        self.report({"INFO"}, f"Baked frames {s.frame_start}-{s.frame_end} to {path} and "
                    "added a Mesh Cache modifier")
        return {"FINISHED"}


class LOGEXP_OT_edit_handle_add(bpy.types.Operator):
    """Add a handle: a vertex group moved by a control object"""

    bl_idname = "logexp.edit_handle_add"
    bl_label = "Add Handle"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _active_mesh(cls, context) is not None

    def execute(self, context):
        s = context.active_object.logexp_edit
        s.handles.add()
        s.handle_index = len(s.handles) - 1
        return {"FINISHED"}


class LOGEXP_OT_edit_handle_remove(bpy.types.Operator):
    """Remove the selected handle"""

    bl_idname = "logexp.edit_handle_remove"
    bl_label = "Remove Handle"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        obj = _active_mesh(cls, context)
        return obj is not None and len(obj.logexp_edit.handles) > 0

    def execute(self, context):
        s = context.active_object.logexp_edit
        s.handles.remove(s.handle_index)
        s.handle_index = max(0, s.handle_index - 1)
        return {"FINISHED"}


classes = (LOGEXP_OT_edit_bind, LOGEXP_OT_edit_unbind, LOGEXP_OT_edit_apply,
           LOGEXP_OT_edit_bake, LOGEXP_OT_edit_handle_add, LOGEXP_OT_edit_handle_remove)
