"""Cage deformation operators: Bind (with progress), Apply as Shape Key, Bake, Unbind."""

import bpy

from . import bridge, cage_live, live


def _active_mesh(cls, context):
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        cls.poll_message_set("Select the mesh object to deform")
        return None
    if obj.mode == "EDIT":
        cls.poll_message_set("Leave Edit Mode first")
        return None
    return obj


def _bound(cls, context):
    obj = _active_mesh(cls, context)
    if obj is not None and not obj.logexp_cage.bound:
        cls.poll_message_set("Bind the cage first")
        return None
    return obj


def _cancel(op, err):
    op.report({"ERROR"}, str(err))
    return {"CANCELLED"}


def unbind(obj):
    s = obj.logexp_cage
    live.remove_result_key(obj, s.result_key or cage_live.RESULT_KEY,
                           remove_basis=s.created_basis)
    s.bound = False
    s.result_key = ""
    s.created_basis = False
    cage_live.forget(obj)


class LOGEXP_OT_cage_bind(bpy.types.Operator):
    """Bind the mesh to its cage as both are now; editing, moving or animating the cage then
    deforms the mesh"""

    bl_idname = "logexp.cage_bind"
    bl_label = "Bind Cage"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _active_mesh(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_cage
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            cage_live.check_object(obj)
            if s.bound:
                unbind(obj)
            cage_live.forget(obj)
            rest_cage = cage_live.current_cage(obj)
            binding = cage_live.build_binding(
                obj, rest_cage, progress=lambda f: wm.progress_update(int(100 * f)))
        except ValueError as err:
            return _cancel(self, err)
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


class LOGEXP_OT_cage_unbind(bpy.types.Operator):
    """Remove the cage deformation and its result shape key"""

    bl_idname = "logexp.cage_unbind"
    bl_label = "Unbind Cage"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        unbind(context.active_object)
        return {"FINISHED"}


class LOGEXP_OT_cage_apply(bpy.types.Operator):
    """Keep the current deformation as an ordinary shape key and unbind"""

    bl_idname = "logexp.cage_apply"
    bl_label = "Apply as Shape Key"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        try:
            X = cage_live.evaluate(obj)
        except ValueError as err:
            return _cancel(self, err)
        obj.logexp_cage.created_basis = False
        unbind(obj)
        block = obj.shape_key_add(name="LogExp Cage Applied", from_mix=False)
        block.relative_key = obj.data.shape_keys.reference_key
        bridge.set_shape_key_positions(block, X)
        block.value = 1.0
        self.report({"INFO"}, f'Applied the cage deformation as shape key "{block.name}"')
        return {"FINISHED"}


class LOGEXP_OT_cage_bake(bpy.types.Operator):
    """Bake the animated cage deformation to a point cache played by a Mesh Cache modifier"""

    bl_idname = "logexp.cage_bake"
    bl_label = "Bake Point Cache"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        return _bound(cls, context) is not None

    def execute(self, context):
        obj = context.active_object
        s = obj.logexp_cage
        try:
            binding = cage_live.get_binding(obj)
            path = live.bake_point_cache(context, obj,
                                         lambda: cage_live.evaluate(obj, binding),
                                         s.frame_start, s.frame_end, s.cache_path, "cage")
        except (ValueError, OSError) as err:
            return _cancel(self, err)
        unbind(obj)
        self.report({"INFO"}, f"Baked frames {s.frame_start}-{s.frame_end} to {path} and "
                    "added a Mesh Cache modifier")
        return {"FINISHED"}


classes = (LOGEXP_OT_cage_bind, LOGEXP_OT_cage_unbind, LOGEXP_OT_cage_apply,
           LOGEXP_OT_cage_bake)
