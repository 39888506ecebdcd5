"""What the live tools share: the update handlers, the per-object runtime, point-cache bakes.

Each tool (morph, edit, cage) is a ``Runtime`` subclass; ``operators.register`` hands one
instance of each to ``register``. A runtime knows:

- ``bound_objects(scene)``: the objects it drives;
- ``apply(obj)``: evaluate and write the result, returning False when skipped;
- ``watched(obj)``: names of other objects whose change must re-evaluate ``obj`` (control
  objects, cages), or an empty set;
- ``forget(obj=None)``: drop cached plans (after load and undo everything is rebuilt lazily).

Handlers are ``@persistent`` so they survive file loads. A frame change and the depsgraph
update it causes would both evaluate: tools skip work when their inputs did not change
(see ``unchanged``).
"""

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core import mesh as mesh_core
from . import bridge, plans

_tools = []
_busy = False
_last_inputs = {}  # (tool name, object) -> inputs of the last evaluation


def unchanged(tool_name, obj, inputs):
    """True when ``inputs`` (a tuple or an array) equal those of the last evaluation of
    ``obj`` by this tool; records them otherwise."""
    key = (tool_name, obj.name_full)
    previous = _last_inputs.get(key)
    same = previous is not None and _equal(previous, inputs)
    if not same:
        _last_inputs[key] = inputs
    return same


def same_as_last(tool_name, obj, inputs):
    """True when ``inputs`` equal those of the last evaluation of ``obj`` (records nothing)."""
    previous = _last_inputs.get((tool_name, obj.name_full))
    return previous is not None and _equal(previous, inputs)


def invalidate(tool_name=None, obj=None):
    """Forget recorded inputs so the next evaluation runs."""
    if tool_name is None:
        _last_inputs.clear()
        return
    _last_inputs.pop((tool_name, obj.name_full), None)


def _equal(a, b):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, tuple) and isinstance(b, tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b


def tools():
    """The runtimes the handlers drive."""
    return list(_tools)


def result_keys(obj):
    """Names of the result keys the tools bound on ``obj`` made (theirs, not the user's)."""
    return {tool.settings(obj).result_key for tool in _tools
            if tool.settings(obj).bound and tool.settings(obj).result_key}


def _run(tool, obj):
    global _busy
    if _busy:
        return False
    _busy = True
    try:
        return tool.apply(obj)
    finally:
        _busy = False


@persistent
def on_frame_change(scene, depsgraph=None):
    for tool in _tools:
        for obj in tool.bound_objects(scene):
            _run(tool, obj)
        tool.frame_written()


@persistent
def on_depsgraph_update(scene, depsgraph):
    if _busy:
        return  # our own writes
    changed = bridge.changed_objects(depsgraph)
    if not changed:
        return
    for tool in _tools:
        for obj in tool.bound_objects(scene):
            if obj.name in changed:
                tool.data_changed(obj)
            if tool.watched(obj) & changed:
                _run(tool, obj)


@persistent
def on_load(*_args):
    _last_inputs.clear()
    bridge.clear_caches()
    for tool in _tools:
        tool.forget()


_handlers = (
    (bpy.app.handlers.frame_change_post, on_frame_change),
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
    (bpy.app.handlers.load_post, on_load),
    (bpy.app.handlers.undo_post, on_load),
    (bpy.app.handlers.redo_post, on_load),
)


def register(tools):
    """Install the handlers and drive the given runtimes."""
    for tool in tools:
        if tool not in _tools:
            _tools.append(tool)
    for handlers, fn in _handlers:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    for handlers, fn in _handlers:
        while fn in handlers:
            handlers.remove(fn)
    for tool in _tools:
        tool.forget()
    _tools.clear()
    _last_inputs.clear()


def on_setting_changed(settings, context):
    """``update=`` callback of a setting that changes the result (a factor, a weight, a
    strength): re-evaluate the bound object the setting belongs to."""
    obj = settings.id_data
    if not isinstance(obj, bpy.types.Object) or obj.type != "MESH":
        return
    try:
        attr = settings.path_from_id().split(".", 1)[0]
    except ValueError:  # not reachable from the object
        return
    for tool in _tools:
        if tool.attr == attr and tool.settings(obj).bound:
            tool.apply(obj)


def checked_positions(obj, positions, key=None):
    """``positions`` of ``obj``, refused (ValueError naming the vertex and the shape key) when
    one is at an infinite or undefined position. ``key``: the shape key they were read from;
    None for the basis a tool starts from (``bridge.rest_positions``)."""
    key = key or bridge.reference_key_name(obj)
    what = f'the shape key "{key}" of "{obj.name}"' if key else f'the mesh "{obj.name}"'
    return mesh_core.check_positions(positions, what)


def bake_point_cache(context, obj, evaluate, frame_start, frame_end, path, tool):
    """Write ``evaluate()`` at every frame of the range into a PC2 file and add a Mesh Cache
    modifier that plays it. ``evaluate`` is called after ``frame_set`` of each frame; the live
    handlers are paused meanwhile (each frame is solved once). An empty ``path`` means
    ``default_cache_path``. Returns the absolute path written.

    Each frame goes to disk as it is made (memory does not grow with the frame count), into
    a temporary file beside the cache that replaces it only once every frame is written and
    the modifier added: on any error the temporary file and the modifier are removed and an
    older cache file is left as it was. Progress shows in the status bar and, in background
    runs, as a printed line every tenth of the frames."""
    global _busy
    if frame_end < frame_start:
        raise ValueError(f"End frame ({frame_end}) comes before start frame ({frame_start})")
    absolute, stored = bridge.cache_paths(path or bridge.default_cache_path(obj, tool))
    scene = context.scene
    wm = context.window_manager
    count = frame_end - frame_start + 1
    report_every = max(1, -(-count // 10)) if bpy.app.background else 0
    writer = bridge.point_cache_writer(absolute, bridge.vertex_count(obj), frame_start)
    mod = None
    try:
        wm.progress_begin(0, count)
        with bridge.kept_frame(scene):  # back to the user's frame once the handlers run again
            _busy = True
            try:
                for i, frame in enumerate(range(frame_start, frame_end + 1)):
                    bridge.set_frame(scene, frame)
                    writer.append(evaluate())
                    wm.progress_update(i + 1)
                    if report_every and ((i + 1) % report_every == 0 or i + 1 == count):
                        print(f"LogExp: baked frame {frame} ({i + 1} of {count}, "
                              f"{100 * (i + 1) // count}%) to {absolute}", flush=True)
            finally:
                _busy = False
                wm.progress_end()
        mod = bridge.add_mesh_cache(obj, stored, frame_start)
        writer.close()
    except BaseException:
        writer.abort()
        if mod is not None:
            bridge.remove_modifier(obj, mod)
        raise
    return absolute


class Runtime:
    """What a live tool keeps per object (its cached plan, a message for the panel) and the
    steps every tool shares: apply (look up the result key, skip unchanged inputs, evaluate,
    write), get_plan (rebuild lazily after load or undo), bind state, unbind.

    A subclass names the tool (``tool = "edit"``), its settings on Object
    (``attr = "logexp_edit"``), its result shape key (``result_name``) and supplies
    ``plan_key(obj)`` (the settings the plan depends on), ``build_plan(obj)``,
    ``inputs(obj)`` (what a frame depends on besides the plan) and
    ``evaluate(obj, plan=None, inputs=None)`` (positions; it may reuse what ``inputs`` read);
    optionally ``check_object(obj)`` / ``check_data(obj)`` (more checks),
    ``watched(obj)``, ``evaluate_live(obj, inputs)`` (a cheaper quality for viewport
    updates), ``note(obj)`` (a message after a good frame, e.g. fallbacks
    the core reported), ``on_bind(obj, plan)`` (tool state saved at Bind) and
    ``restart(obj, plan)`` (drop state carried between frames before a bake).

    What a plan was built from is its fingerprint (``operators.plans``): the parts that
    ``fingerprint_parts(obj)`` lists (the topology here; each tool adds the keys, basis and
    groups it reads, and may add more, e.g. a world matrix), saved in the settings at Bind.
    A plan whose parts changed is never applied: the tool stops, says what changed in the
    panel and writes nothing, before and after a reload alike. A mesh shared by several
    objects (a linked duplicate) is refused the same way.
    """

    tool = ""
    attr = ""
    result_name = ""
    applied_name = ""  # the shape key Apply as Shape Key makes
    # check_object's wording, per tool
    select_message = "Select a mesh object"
    not_mesh_hint = ""
    edit_mode_message = "Leave Edit Mode first"

    def __init__(self):
        self._plans = {}
        self._status = {}
        self._dirty = set()  # objects whose data changed since their costly parts were read
        self._stale = {}  # object -> the message of a costly part found changed
        self._wrote = set()  # objects this tool wrote since the last depsgraph update
        self._checked = None  # the object ``apply`` has just checked

    # ------------------------------------------------------------ what a tool supplies

    def check_object(self, obj):
        """Raise ValueError, in words saying what to change, when ``obj`` cannot be used."""
        if obj is None:
            raise ValueError(self.select_message)
        if obj.type != "MESH":
            raise ValueError(f'"{obj.name}" is a {obj.type.lower()}, not a mesh'
                             + self.not_mesh_hint)
        if bridge.is_linked(obj):
            raise ValueError(f'"{obj.name}" is linked from a library and cannot be changed: '
                             "make it local or use a library override")
        self.check_shared(obj)
        self.check_data(obj)
        if obj.mode == "EDIT":
            raise ValueError(self.edit_mode_message)

    def check_data(self, obj):
        """Tool-specific checks of the object's data, before the Edit Mode check."""

    def plan_key(self, obj):
        raise NotImplementedError

    def build_plan(self, obj):
        raise NotImplementedError

    def inputs(self, obj):
        raise NotImplementedError

    def evaluate(self, obj, plan=None, inputs=None):
        raise NotImplementedError

    def watched(self, obj):
        return set()

    def fingerprint_parts(self, obj):
        """What the plan is built from, as ``plans.Part``s. A tool extends the list
        (``super().fingerprint_parts(obj) + [...]``) with what its plan reads."""
        return [plans.Part(
            "topology", lambda: bridge.topology_buffer(obj.data),
            f'The mesh of "{obj.name}" changed since Bind (vertices or faces added, '
            "removed or sorted): press Bind again")]

    def evaluate_live(self, obj, inputs):
        """Positions for a viewport update (``apply``); tools with a cheaper live quality
        override it, ``evaluate`` stays the final quality that Bake and Apply use."""
        return self.evaluate(obj, inputs=inputs)

    def note(self, obj):
        return ""

    def on_bind(self, obj, plan):
        pass

    def restart(self, obj, plan):
        pass

    # ------------------------------------------------------------------ shared steps

    def settings(self, obj):
        return getattr(obj, self.attr)

    def status(self, obj):
        """Why the last evaluation was skipped, or ""."""
        return self._status.get(obj.name_full, "")

    def set_status(self, obj, message):
        if message:
            self._status[obj.name_full] = message
        else:
            self._status.pop(obj.name_full, None)

    def notes(self, obj):
        """The bound plan's warnings (e.g. faces left out), or []."""
        hit = self._plans.get(obj.name_full)
        return list(getattr(hit[1], "warnings", [])) if hit else []

    def forget(self, obj=None):
        if obj is None:
            self._plans.clear()
            self._status.clear()
            self._dirty.clear()
            self._stale.clear()
            self._wrote.clear()
        else:
            for state in (self._plans, self._status, self._stale):
                state.pop(obj.name_full, None)
            self._dirty.discard(obj.name_full)
            invalidate(self.tool, obj)

    # ------------------------------------------------------------ what the plan is from

    def data_changed(self, obj):
        """The depsgraph reported ``obj``'s data changed: read its costly parts (groups)
        again before the next evaluation, unless the change was this tool's own write."""
        if obj.name_full in self._wrote:
            self._wrote.discard(obj.name_full)
        else:
            self._dirty.add(obj.name_full)

    def frame_written(self):
        """After a frame change: its writes cause no depsgraph update to discount."""
        self._wrote.clear()

    def save_fingerprint(self, obj):
        """Save what the plan is built from now in the settings (at Bind, and after a plan is
        rebuilt for changed settings)."""
        self.settings(obj).fingerprint = plans.dumps(
            plans.fingerprint(self.fingerprint_parts(obj)))
        self._dirty.discard(obj.name_full)
        self._stale.pop(obj.name_full, None)

    def check_shared(self, obj):
        """ValueError when the object's mesh is also another object's (a linked duplicate):
        both would write the one result key."""
        if bridge.mesh_users(obj) > 1:
            others = [name for name in bridge.objects_using(obj.data) if name != obj.name]
            who = f'"{others[0]}"' if others else "another object"
            if len(others) > 1:
                who += f" and {len(others) - 1} more"
            raise ValueError(
                f'"{obj.name}" shares its mesh with {who} (a linked duplicate): make it '
                "single-user (Object > Relations > Make Single User > Object & Data), then "
                "press Bind")

    def check_current(self, obj, costly=False):
        """ValueError, saying what changed, when the data the plan was built from is not as it
        was at Bind (the mesh shared, re-sorted, a key sculpted, a group edited or renamed).
        Costly parts are read when ``costly``, or when the object's data changed since they
        were last read."""
        self.check_shared(obj)
        saved = plans.loads(self.settings(obj).fingerprint)
        if saved is None:  # bound before fingerprints: the topology test of get_plan only
            return
        name = obj.name_full
        if name in self._stale:
            raise ValueError(self._stale[name])
        costly = costly or name in self._dirty
        parts = self.fingerprint_parts(obj)
        message = plans.stale(parts, saved, costly=False)
        if not message and costly:
            message = plans.stale([p for p in parts if p.costly], saved)
            if message:
                self._stale[name] = message  # until Bind, a load or an undo
            self._dirty.discard(name)
        if message:
            raise ValueError(message)

    def remember(self, obj, plan):
        self._plans[obj.name_full] = (self.plan_key(obj), plan)
        invalidate(self.tool, obj)

    def cached(self, obj):
        """The cached plan if it still fits the object's settings and topology, else None."""
        hit = self._plans.get(obj.name_full)
        return hit[1] if hit is not None and hit[0] == self.plan_key(obj) else None

    def rebuild(self, obj):
        """The plan of an object bound earlier (before a load or an undo)."""
        return self.build_plan(obj)

    def get_plan(self, obj):
        """The cached plan of a bound object, rebuilt when its settings changed or after a
        load; ValueError when what it is built from changed since Bind."""
        plan = self.cached(obj)
        if plan is not None:
            if self._checked != obj.name_full:
                self.check_current(obj)
            return plan
        settings_changed = obj.name_full in self._plans  # else a load or an undo
        self.check_current(obj, costly=True)
        if bridge.topology_text(obj.data) != self.settings(obj).signature:
            raise ValueError(f'The mesh of "{obj.name}" changed since Bind (vertices or faces '
                             "added or removed): press Bind again")
        plan = self.rebuild(obj)
        self.remember(obj, plan)
        if settings_changed or not self.settings(obj).fingerprint:
            self.save_fingerprint(obj)
        return plan

    def bound_objects(self, scene):
        return [o for o in bridge.mesh_objects(scene) if self.settings(o).bound]

    def apply(self, obj):
        """Evaluate a bound object into its result key; returns False when skipped."""
        name = self.settings(obj).result_key
        points = bridge.key_point_count(obj, name)
        if points is None:
            self._status[obj.name_full] = "The result shape key was removed: press Bind again"
            return False
        if bridge.vertex_count(obj) != points:
            self._status[obj.name_full] = "The mesh changed since Bind: press Bind again"
            return False
        try:
            if self.cached(obj) is not None:
                self.check_current(obj)  # before the inputs: a stale plan is never kept
                self._checked = obj.name_full
            inputs = self.inputs(obj)
            if self.cached(obj) is not None and unchanged(self.tool, obj, inputs):
                return False  # same plan, same inputs: the key already holds this result
            X = self.evaluate_live(obj, inputs)
        except ValueError as err:
            self._status[obj.name_full] = str(err)
            invalidate(self.tool, obj)
            return False
        finally:
            self._checked = None
        self.write(obj, X)
        self.set_status(obj, self.note(obj))
        return True

    def write(self, obj, X):
        """Write positions into the object's result key (a change of the tool's own, which
        ``data_changed`` does not count as the user's)."""
        bridge.write_key(obj, self.settings(obj).result_key, X)
        self._wrote.add(obj.name_full)

    def bind(self, context, obj, plan):
        """Make the result key, save the bind state with the file, cache the plan and show
        the first result."""
        s = self.settings(obj)
        s.result_key, s.created_basis = bridge.result_key(obj, self.result_name)
        self.on_bind(obj, plan)
        s.signature = bridge.topology_text(obj.data)
        self.save_fingerprint(obj)
        s.bound = True
        bridge.lock_interface_for_render(context.scene)
        self.remember(obj, plan)
        self.apply(obj)

    def unbind(self, obj):
        """Remove the result key Bind made (and a Basis it added) and forget the plan; keys of
        the user's are left alone, whatever their names."""
        s = self.settings(obj)
        if s.result_key:
            bridge.remove_result_key(obj, s.result_key, remove_basis=s.created_basis)
        s.bound = False
        s.result_key = ""
        s.created_basis = False
        s.fingerprint = ""
        self.forget(obj)
