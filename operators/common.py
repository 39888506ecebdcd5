"""What the tools' operators share: polls, error reports, and the steps of the operators that
differ only in which tool they act on (Bind, Unbind, Apply as Shape Key, Bake Point Cache,
list add/remove). Each is a mixin; every operator is a class of its tool's module that names
its ``runtime`` (or list) in class attributes, e.g.::

    class LOGEXP_OT_edit_unbind(common.Unbind, bpy.types.Operator):
        \"\"\"Remove the live edit ...\"\"\"
        bl_idname = "logexp.edit_unbind"
        bl_label = "Unbind Edit"
        runtime = edit_live.runtime
"""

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


def cancel(op, err):
    """Report an error the user can fix; the operator changes nothing."""
    op.report({"ERROR"}, str(err))
    return {"CANCELLED"}


class Undoable:
    """Every LogExp operator registers for redo and undo."""

    bl_options = {"REGISTER", "UNDO"}


class OnActiveMesh(Undoable):
    """Runs on the active mesh object, outside Edit Mode."""

    @classmethod
    def poll(cls, context):
        return active_mesh(cls, context) is not None


class OnBoundMesh(Undoable):
    """Runs on the active mesh once ``runtime`` (a ``live.Runtime``) has bound it."""

    runtime = None

    @classmethod
    def poll(cls, context):
        obj = active_mesh(cls, context)
        if obj is not None and not cls.runtime.settings(obj).bound:
            cls.poll_message_set(f"Bind the {cls.runtime.tool} first")
            return False
        return obj is not None


# Settings whose value follows the add-on preferences until it is set (ui/settings.py).
PREFERRED_SETTINGS = ("interpolation", "order", "method")


def pin_preferred(settings):
    """Store the preferred methods a bind used, so a later change of the preferences does not
    change a bound object."""
    for prop in PREFERRED_SETTINGS:
        if prop in settings.bl_rna.properties:
            setattr(settings, prop, getattr(settings, prop))


SOLVER_NOTES = {
    "cholesky": "solver: Cholesky (cholespy)",
    "superlu": "solver: SuperLU (scipy; cholespy is not installed here, frames are slower)",
}


def solver_note(plan):
    """", solver: ..." for a plan that solves a linear system per frame, else ""."""
    backend = getattr(plan, "solver_backend", None)
    return f", {SOLVER_NOTES.get(backend, 'solver: ' + str(backend))}" if backend else ""


class Bind(OnActiveMesh):
    """Bind the active mesh with ``runtime`` (again, when it is bound) and show the result."""

    runtime = None

    def build(self, context, obj):
        """The plan the object's settings describe (ValueError on bad input)."""
        return self.runtime.build_plan(obj)

    def bound_message(self, obj):
        return f'Bound "{obj.name}"'

    def execute(self, context):
        obj = context.active_object
        runtime = self.runtime
        try:
            runtime.check_object(obj)
            if runtime.settings(obj).bound:
                runtime.unbind(obj)
            runtime.forget(obj)
            plan = self.build(context, obj)
        except ValueError as err:
            return cancel(self, err)
        pin_preferred(runtime.settings(obj))
        runtime.bind(context, obj, plan)
        for kind, message in self.bound_reports(obj, plan, getattr(plan, "warnings", [])):
            self.report(kind, message)
        return {"FINISHED"}

    def bound_reports(self, obj, plan, notes):
        """(report type, message) pairs for a successful Bind: the bound message with the
        plan's warnings."""
        notes = "; ".join(notes)
        return [({"WARNING"} if notes else {"INFO"},
                 self.bound_message(obj) + solver_note(plan) + (f" ({notes})" if notes else ""))]


class Unbind(OnBoundMesh):
    """Remove the tool's live result; the mesh returns to what it was before Bind."""

    def execute(self, context):
        obj = context.active_object
        if bridge.is_linked(obj):
            return cancel(self, ValueError(f'"{obj.name}" is linked from a library'))
        self.runtime.unbind(obj)
        self.report({"INFO"}, f'Unbound "{obj.name}"')
        return {"FINISHED"}


class ApplyAsShapeKey(OnBoundMesh):
    """Keep the current result as an ordinary shape key (named by the runtime's
    ``applied_name``), then unbind."""

    def execute(self, context):
        obj = context.active_object
        try:
            X = self.runtime.evaluate(obj)
            with bridge.all_or_nothing(obj):
                name = bridge.add_shape_key(obj, self.runtime.applied_name, X, value=1.0)
        except (ValueError, OSError, RuntimeError) as err:  # Blender raises RuntimeError
            return cancel(self, err)
        self.runtime.settings(obj).created_basis = False  # the basis now carries a real key
        self.runtime.unbind(obj)
        self.report({"INFO"}, f'Applied as shape key "{name}"')
        return {"FINISHED"}


class BakePointCache(OnBoundMesh):
    """Bake the frame range to a point cache played by a Mesh Cache modifier, then unbind.

    The runtime's ``restart`` drops state carried from earlier frames (rotation tracking) so
    the bake is the same whatever frame the user was on."""

    def bake_point_cache(self, context, obj):
        """Bake and unbind; returns the message to report (ValueError, OSError on failure,
        with nothing changed: the unbind comes last)."""
        runtime = self.runtime
        s = runtime.settings(obj)
        runtime.check_object(obj)
        plan = runtime.get_plan(obj)
        runtime.restart(obj, plan)
        path = live.bake_point_cache(context, obj, lambda: runtime.evaluate(obj, plan),
                                     s.frame_start, s.frame_end, s.cache_path, runtime.tool)
        runtime.unbind(obj)
        return (f"Baked frames {s.frame_start}-{s.frame_end} to {path} and added a Mesh Cache "
                "modifier")

    def bake(self, context, obj):
        return self.bake_point_cache(context, obj)

    def execute(self, context):
        obj = context.active_object
        try:
            with bridge.all_or_nothing(obj):  # a failed bake leaves the object as it was
                message = self.bake(context, obj)
        except (ValueError, OSError, RuntimeError) as err:  # Blender raises RuntimeError
            return cancel(self, err)
        self.report({"INFO"}, message)
        return {"FINISHED"}


class _ListOperator(OnActiveMesh):
    """Acts on the CollectionProperty ``collection`` of the active object's settings
    ``settings_attr``, whose active item is ``index``."""

    settings_attr = collection = index = ""

    def items(self, context):
        s = getattr(context.active_object, self.settings_attr)
        return s, getattr(s, self.collection)


class ListAdd(_ListOperator):
    def execute(self, context):
        s, items = self.items(context)
        items.add()
        setattr(s, self.index, len(items) - 1)
        return {"FINISHED"}


class ListRemove(_ListOperator):
    @classmethod
    def poll(cls, context):
        obj = active_mesh(cls, context)
        return obj is not None and len(getattr(getattr(obj, cls.settings_attr),
                                               cls.collection)) > 0

    def execute(self, context):
        s, items = self.items(context)
        items.remove(getattr(s, self.index))
        setattr(s, self.index, max(0, getattr(s, self.index) - 1))
        return {"FINISHED"}


class LOGEXP_OT_make_single_user(OnActiveMesh, bpy.types.Operator):
    """Give the active object its own copy of the mesh it shares with other objects (a
    linked duplicate), shape keys included, so a LogExp tool can bind it; the other objects
    keep the mesh. The same as Object > Relations > Make Single User > Object & Data for this
    object"""

    bl_idname = "logexp.make_single_user"
    bl_label = "Make Single User"

    @classmethod
    def poll(cls, context):
        obj = active_mesh(cls, context)
        if obj is not None and bridge.mesh_users(obj) < 2:
            cls.poll_message_set("The mesh of the active object is its own already")
            return False
        return obj is not None

    def execute(self, context):
        obj = context.active_object
        if bridge.is_linked(obj):
            return cancel(self, ValueError(f'"{obj.name}" is linked from a library'))
        bridge.make_single_user(obj)
        for tool in live.tools():
            tool.forget(obj)
        self.report({"INFO"}, f'"{obj.name}" has its own mesh "{obj.data.name}" now')
        return {"FINISHED"}


classes = (LOGEXP_OT_make_single_user,)
