"""What the tools' operators share: polls, error reports, and the operators that differ only
in which tool they act on (Unbind, Apply as Shape Key, Bake Point Cache, list add/remove)."""

import bpy

from . import bridge, live


def active_mesh(cls, context):
    """The active mesh object outside Edit Mode, or None with a poll message."""
    obj = context.active_object
    if obj is None or obj.type != "MESH":
        cls.poll_message_set("Select a mesh object")
        return None
    if obj.mode == "EDIT":
        cls.poll_message_set("Leave Edit Mode first")
        return None
    return obj


def bound_mesh(cls, context, runtime):
    """``active_mesh`` that the tool has bound, or None with a poll message."""
    obj = active_mesh(cls, context)
    if obj is not None and not runtime.settings(obj).bound:
        cls.poll_message_set(f"Bind the {runtime.tool} first")
        return None
    return obj


def cancel(op, err):
    """Report an error the user can fix; the operator changes nothing."""
    op.report({"ERROR"}, str(err))
    return {"CANCELLED"}


def unbind_operator(idname, label, doc, runtime, unbind=None):
    unbind = unbind or runtime.unbind

    def execute(self, context):
        obj = context.active_object
        if obj.library is not None or obj.data.library is not None:
            return cancel(self, ValueError(f'"{obj.name}" is linked from a library'))
        unbind(obj)
        self.report({"INFO"}, f'Unbound "{obj.name}"')
        return {"FINISHED"}

    return _operator(idname, label, doc, execute,
                     lambda cls, context: bound_mesh(cls, context, runtime) is not None)


def apply_operator(idname, label, doc, runtime, evaluate, applied_name):
    """Keep the current result as an ordinary shape key, then unbind."""

    def execute(self, context):
        obj = context.active_object
        try:
            X = evaluate(obj)
        except ValueError as err:
            return cancel(self, err)
        s = runtime.settings(obj)
        s.created_basis = False  # the basis now carries a real key: keep it
        runtime.unbind(obj)
        block = obj.shape_key_add(name=applied_name, from_mix=False)
        block.relative_key = obj.data.shape_keys.reference_key
        bridge.set_shape_key_positions(block, X)
        block.value = 1.0
        self.report({"INFO"}, f'Applied as shape key "{block.name}"')
        return {"FINISHED"}

    return _operator(idname, label, doc, execute,
                     lambda cls, context: bound_mesh(cls, context, runtime) is not None)


def bake_operator(idname, label, doc, runtime, get_plan, evaluate, restart=None):
    """Bake the frame range to a point cache with a Mesh Cache modifier, then unbind.

    ``restart(obj, plan)``, if given, drops state carried from earlier frames (rotation
    tracking) so the bake is the same whatever frame the user was on."""

    def execute(self, context):
        obj = context.active_object
        s = runtime.settings(obj)
        try:
            plan = get_plan(obj)
            if restart is not None:
                restart(obj, plan)
            path = live.bake_point_cache(context, obj, lambda: evaluate(obj, plan),
                                         s.frame_start, s.frame_end, s.cache_path, runtime.tool)
        except (ValueError, OSError) as err:
            return cancel(self, err)
        runtime.unbind(obj)
        self.report({"INFO"}, f"Baked frames {s.frame_start}-{s.frame_end} to {path} and "
                    "added a Mesh Cache modifier")
        return {"FINISHED"}

    return _operator(idname, label, doc, execute,
                     lambda cls, context: bound_mesh(cls, context, runtime) is not None)


def list_operators(prefix, attr, collection, index, what):
    """Add and Remove operators for a CollectionProperty of the active object's settings."""

    def items(context):
        return getattr(context.active_object, attr)

    def add(self, context):
        s = items(context)
        getattr(s, collection).add()
        setattr(s, index, len(getattr(s, collection)) - 1)
        return {"FINISHED"}

    def remove(self, context):
        s = items(context)
        getattr(s, collection).remove(getattr(s, index))
        setattr(s, index, max(0, getattr(s, index) - 1))
        return {"FINISHED"}

    def can_remove(cls, context):
        obj = active_mesh(cls, context)
        return obj is not None and len(getattr(getattr(obj, attr), collection)) > 0

    return (
        _operator(f"logexp.{prefix}_add", f"Add {what}", f"Add a {what.lower()}", add,
                  lambda cls, context: active_mesh(cls, context) is not None),
        _operator(f"logexp.{prefix}_remove", f"Remove {what}",
                  f"Remove the selected {what.lower()}", remove, can_remove),
    )


def _operator(idname, label, doc, execute, poll):
    name = "LOGEXP_OT_" + idname.split(".", 1)[1]
    return type(name, (bpy.types.Operator,), {
        "__doc__": doc,
        "bl_idname": idname,
        "bl_label": label,
        "bl_options": {"REGISTER", "UNDO"},
        "poll": classmethod(poll),
        "execute": execute,
    })
