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

from . import bridge, jobs, live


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


class _CurrentContext:
    """Blender's context as it is when an attribute is read (a modal operator's work runs in
    calls after the one that started it)."""

    def __getattr__(self, name):
        return getattr(bpy.context, name)


class Long:
    """An operator whose work may take long (a bind, a bake). ``work(context, obj)`` is the
    job's generator (``jobs``); it returns the (report type, message) pairs to report.

    ``execute`` runs the work at once, with the progress cursor (and in background runs a
    printed line at every tenth, unless ``prints_progress`` is False). ``invoke`` with a
    window runs it modally from a timer: progress in the status bar, the rest of the input
    held, Esc cancels. A cancelled or failed job reports it and returns CANCELLED with the
    user's data as it was."""

    prints_progress = True
    TICK = 0.05  # seconds between two steps of a modal run
    STEP = 0.1  # seconds of work per step (the offloaded core runs on meanwhile)

    def work(self, context, obj):
        raise NotImplementedError

    def _new_job(self, context, work_context=None):
        obj = context.active_object
        return jobs.Job(self.work(work_context or context, obj),
                        f'{self.bl_label} "{obj.name}"')

    def _end(self, outcome):
        """Report what ``outcome()`` (the job's result, or what it raised) says."""
        try:
            reports = outcome()
        except jobs.Cancelled as err:
            self.report({"WARNING"}, str(err))
            return {"CANCELLED"}
        except (ValueError, OSError, RuntimeError) as err:  # Blender raises RuntimeError
            return cancel(self, err)
        for kind, message in reports:
            self.report(kind, message)
        return {"FINISHED"}

    def execute(self, context):
        job = self._new_job(context)
        display = bridge.ProgressDisplay(context, job.text, printed=self.prints_progress)
        job.on_progress = lambda j: display.update(j.fraction)
        try:
            result = self._end(job.run)
            if result == {"FINISHED"}:
                display.update(1.0)
            return result
        finally:
            display.end()

    def invoke(self, context, event):
        if context.window is None or bpy.app.background:
            return self.execute(context)
        # The work runs in later modal calls, when invoke's context is no longer valid.
        self._job = self._new_job(context, _CurrentContext())
        self._display = bridge.ProgressDisplay(context, self._job.text,
                                               hint="  (Esc to cancel)")
        wm = context.window_manager
        self._timer = wm.event_timer_add(self.TICK, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        job = self._job
        if event.type == "ESC" and event.value == "PRESS":
            job.cancel()
        elif event.type != "TIMER":
            return {"RUNNING_MODAL"}  # the file stays as the work found it until it ends
        error = None
        try:
            done = job.step(self.STEP)
        except BaseException as err:  # noqa: BLE001 - reported by _end
            done, error = True, err
        if not done:
            self._display.update(job.fraction)
            return {"RUNNING_MODAL"}
        self._stop(context)

        def outcome():
            if error is not None:
                raise error
            return job.result

        return self._end(outcome)

    def cancel(self, context):
        """Blender stops the modal run (a file load, the window closed): drop the work."""
        self._job.close()
        self._stop(context)

    def _stop(self, context):
        context.window_manager.event_timer_remove(self._timer)
        self._display.end()


class Bind(Long, OnActiveMesh):
    """Bind the active mesh with ``runtime`` (again, when it is bound) and show the result.
    The plan is built before anything changes: a cancelled or failed Bind leaves the object
    as it was (bound as before, or not bound)."""

    runtime = None

    def bound_message(self, obj):
        return f'Bound "{obj.name}"'

    def work(self, context, obj):
        runtime = self.runtime
        runtime.check_object(obj)
        plan = yield from runtime.build_steps(obj, fresh=True)
        # From here on without a yield: nothing can stop it half way.
        if runtime.settings(obj).bound:
            runtime.unbind(obj)
        runtime.forget(obj)
        pin_preferred(runtime.settings(obj))
        runtime.bind(context, obj, plan)
        return self.bound_reports(obj, plan, getattr(plan, "warnings", []))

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


class BakePointCache(Long, OnBoundMesh):
    """Bake the frame range to a point cache played by a Mesh Cache modifier, then unbind.

    The runtime's ``restart`` drops state carried from earlier frames (rotation tracking) so
    the bake is the same whatever frame the user was on."""

    prints_progress = False  # the bake prints its frames

    def bake_point_cache(self, context, obj):
        """Bake and unbind (job steps); returns the message to report (ValueError, OSError on
        failure, with nothing changed: the unbind comes last)."""
        runtime = self.runtime
        s = runtime.settings(obj)
        runtime.check_object(obj)
        plan = runtime.get_plan(obj)
        runtime.restart(obj, plan)
        path = yield from live.bake_point_cache(
            context, obj, lambda: runtime.evaluate(obj, plan), s.frame_start, s.frame_end,
            s.cache_path, runtime.tool)
        runtime.unbind(obj)
        return (f"Baked frames {s.frame_start}-{s.frame_end} to {path} and added a Mesh Cache "
                "modifier")

    def bake(self, context, obj):
        """The bake's job steps; returns the message to report."""
        return (yield from self.bake_point_cache(context, obj))

    def work(self, context, obj):
        with bridge.all_or_nothing(obj):  # a failed or cancelled bake leaves it as it was
            message = yield from self.bake(context, obj)
        return [({"INFO"}, message)]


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
