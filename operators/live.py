"""What the live tools share: the update handlers, the per-object runtime, point-cache bakes.

Each tool (morph, edit, cage) is a ``Runtime`` subclass; ``operators.register`` hands one
instance of each to ``register``. A runtime knows:

- ``bound_objects(scene)``: the objects it drives;
- ``apply(obj, depsgraph)``: evaluate and write the result, returning False when skipped;
  the inputs of the frame (animated settings, control matrices, the cage) are read as
  ``depsgraph`` evaluated them, so a render's own depsgraph renders its own frame;
- ``watched(obj)``: names of other objects whose change must re-evaluate ``obj`` (control
  objects, cages), or an empty set;
- ``forget(obj=None)``: drop cached plans (after load and undo everything is rebuilt lazily).

Handlers are ``@persistent`` so they survive file loads. A frame change and the depsgraph
update it causes would both evaluate: tools skip work when their inputs did not change
(see ``unchanged``).

The handlers never scan the file: the bound objects are kept in a registry (by session id,
so a rename keeps them) that Bind and Unbind maintain, that a full scan rebuilds once after a
load, an undo or a redo, and that the depsgraph handler extends with the bound objects an
update brings in (a duplicate, an append). The frame handler is installed only while the
registry holds something; the depsgraph handler looks only at what an update touched.
"""

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core import mesh as mesh_core
from . import bridge, jobs, plans

_tools = []
_busy = False
_last_inputs = {}  # (tool name, object id) -> inputs of the last evaluation
_bound = {}  # object id -> Object: the objects some tool drives
_scanned = False  # whether _bound was built since the add-on was enabled
scans = 0  # full scans of the file's objects so far (for tests: frames never scan)


def unchanged(tool_name, obj, inputs):
    """True when ``inputs`` (a tuple or an array) equal those of the last evaluation of
    ``obj`` by this tool; records them otherwise."""
    key = (tool_name, bridge.object_id(obj))
    previous = _last_inputs.get(key)
    same = previous is not None and _equal(previous, inputs)
    if not same:
        _last_inputs[key] = inputs
    return same


def same_as_last(tool_name, obj, inputs):
    """True when ``inputs`` equal those of the last evaluation of ``obj`` (records nothing)."""
    previous = _last_inputs.get((tool_name, bridge.object_id(obj)))
    return previous is not None and _equal(previous, inputs)


def invalidate(tool_name=None, obj=None):
    """Forget recorded inputs so the next evaluation runs."""
    if tool_name is None:
        _last_inputs.clear()
        return
    _last_inputs.pop((tool_name, bridge.object_id(obj)), None)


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


def _run(tool, obj, depsgraph=None):
    global _busy
    if _busy:
        return False
    _busy = True
    try:
        return tool.apply(obj, depsgraph)
    finally:
        _busy = False


def _is_bound(obj):
    return obj.type == "MESH" and any(tool.settings(obj).bound for tool in _tools)


def track(obj):
    """Bind: ``obj`` is driven from now on."""
    _bound[bridge.object_id(obj)] = obj
    _install_frame_handler()


def untrack(obj):
    """Unbind: ``obj`` is no longer driven once no tool has it bound."""
    if not _is_bound(obj):
        _bound.pop(bridge.object_id(obj), None)
        _install_frame_handler()


def rescan(within_handler=False):
    """Rebuild the registry from every object of the file (after a load, an undo, a redo,
    or when the add-on is enabled)."""
    global _scanned, scans
    _bound.clear()
    for obj in bridge.file_mesh_objects():
        if _is_bound(obj):
            _bound[bridge.object_id(obj)] = obj
    _scanned = True
    scans += 1
    _install_frame_handler(remove=not within_handler)


def _install_frame_handler(remove=True):
    """The frame handler runs while something is bound. It is not removed while a handler
    runs (Blender would then skip the handler after it), only at the next change."""
    handlers = bpy.app.handlers.frame_change_post
    if _bound and on_frame_change not in handlers:
        handlers.append(on_frame_change)
    elif not _bound and remove:
        while on_frame_change in handlers:
            handlers.remove(on_frame_change)


def live_objects(scene, depsgraph=None):
    """The bound objects ``scene`` (its ``depsgraph``) shows, from the registry."""
    if not _scanned:
        rescan(within_handler=True)
    found = []
    for uid, obj in list(_bound.items()):
        if not bridge.is_alive(obj, uid):
            del _bound[uid]  # deleted, or freed by an undo that the next scan catches
        elif bridge.in_view(obj, scene, depsgraph):
            found.append(obj)
    return found


def tracked(uid):
    """The bound object of this id (``bridge.object_id``), or None."""
    obj = _bound.get(uid)
    return obj if obj is not None and bridge.is_alive(obj, uid) else None


@persistent
def on_frame_change(scene, depsgraph=None):
    objects = live_objects(scene, depsgraph)
    for tool in _tools:
        for obj in tool.bound_objects(scene, objects):
            _run(tool, obj, depsgraph)
        tool.frame_written()


@persistent
def on_depsgraph_update(scene, depsgraph):
    if _busy:
        return  # our own writes
    if not _scanned:
        rescan()  # (the frame handler's list may change here)
    for obj in bridge.updated_objects(depsgraph):  # a duplicate or an append of a bound
        if bridge.object_id(obj) not in _bound and _is_bound(obj):  # object is bound too
            track(obj)
    if not _bound:
        return
    changed = bridge.changed_objects(depsgraph)
    if not changed:
        return
    objects = live_objects(scene, depsgraph)
    for tool in _tools:
        for obj in tool.bound_objects(scene, objects):
            if obj.name in changed:
                tool.data_changed(obj)
            if tool.watched(obj) & changed:
                _run(tool, obj, depsgraph)


@persistent
def on_load(*_args):
    _last_inputs.clear()
    bridge.clear_caches()
    for tool in _tools:
        tool.forget()
    rescan()


_handlers = (
    (bpy.app.handlers.depsgraph_update_post, on_depsgraph_update),
    (bpy.app.handlers.load_post, on_load),
    (bpy.app.handlers.undo_post, on_load),
    (bpy.app.handlers.redo_post, on_load),
)


def register(tools):
    """Install the handlers and drive the given runtimes (``start`` then finds what is
    bound, once the settings are registered too)."""
    global _scanned
    for tool in tools:
        if tool not in _tools:
            _tools.append(tool)
    for handlers, fn in _handlers:
        if fn not in handlers:
            handlers.append(fn)
    _scanned = False


def start():
    """Build the registry of bound objects when the add-on is enabled (its settings are
    registered by then); while Blender starts up the file cannot be read yet, so the frame
    handler is installed to scan at its first call (a load scans first, as a rule)."""
    global _scanned
    try:
        rescan()
    except AttributeError:  # bpy.data is restricted while add-ons register at start-up
        _scanned = False
        if on_frame_change not in bpy.app.handlers.frame_change_post:
            bpy.app.handlers.frame_change_post.append(on_frame_change)


def unregister():
    global _scanned
    for handlers, fn in _handlers + ((bpy.app.handlers.frame_change_post, on_frame_change),):
        while fn in handlers:
            handlers.remove(fn)
    for tool in _tools:
        tool.forget()
    _tools.clear()
    _last_inputs.clear()
    _bound.clear()
    _scanned = False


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
    modifier that plays it, as the steps of a job (``jobs``: it yields after each frame, so
    Esc stops it there). ``evaluate`` is called after ``frame_set`` of each frame; the live
    handlers are paused meanwhile (each frame is solved once). An empty ``path`` means
    ``default_cache_path``. Returns the absolute path written.

    Each frame goes to disk as it is made (memory does not grow with the frame count), into
    a temporary file beside the cache that replaces it only once every frame is written and
    the modifier added: on any error, and on a cancel, the temporary file and the modifier are
    removed and an older cache file is left as it was. In background runs a line is printed
    every tenth of the frames."""
    global _busy
    if frame_end < frame_start:
        raise ValueError(f"End frame ({frame_end}) comes before start frame ({frame_start})")
    absolute, stored = bridge.cache_paths(path or bridge.default_cache_path(obj, tool))
    scene = context.scene
    count = frame_end - frame_start + 1
    report_every = max(1, -(-count // 10)) if bpy.app.background else 0
    writer = bridge.point_cache_writer(absolute, bridge.vertex_count(obj), frame_start)
    mod = None
    try:
        with bridge.kept_frame(scene):  # back to the user's frame once the handlers run again
            _busy = True
            try:
                for i, frame in enumerate(range(frame_start, frame_end + 1)):
                    bridge.set_frame(scene, frame)
                    writer.append(evaluate())
                    if report_every and ((i + 1) % report_every == 0 or i + 1 == count):
                        print(f"LogExp: baked frame {frame} ({i + 1} of {count}, "
                              f"{100 * (i + 1) // count}%) to {absolute}", flush=True)
                    if i + 1 < count:
                        yield (i + 1) / count  # the handlers stay paused in between
            finally:
                _busy = False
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
    ``plan_key(obj)`` (what the plan depends on), ``build_steps(obj, fresh)`` (the plan's
    build as ``jobs`` steps: Blender data read on the main thread, the core's bind offloaded;
    ``build_plan(obj)`` runs it at once),
    ``inputs(obj, depsgraph=None)`` (what a frame depends on besides the plan, as the
    depsgraph evaluated it; the objects themselves without one) and
    ``evaluate(obj, plan=None, inputs=None, depsgraph=None)`` (positions; it may reuse what
    ``inputs`` read); optionally ``check_object(obj)`` / ``check_data(obj)`` (more checks),
    ``watched(obj)`` and ``sources(obj)``, ``evaluate_live(obj, inputs, depsgraph)`` (a
    cheaper quality for viewport updates) with ``final_due(obj, depsgraph)``, ``note(obj)``
    (a message after a good frame, e.g. fallbacks the core reported), ``on_bind(obj, plan)``
    (tool state saved at Bind) and ``restart(obj, plan)`` (drop state carried between frames
    before a bake).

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
        self._plans = {}  # object id -> (plan key, plan)
        self._status = {}  # object id -> message
        self.builds = 0  # plans built by get_plan (re-binds after a load, an undo, a change)
        self._dirty = set()  # objects whose data changed since their costly parts were read
        self._stale = {}  # object -> the message of a costly part found changed
        self._wrote = set()  # objects this tool wrote since the last depsgraph update
        self._checked = None  # the object ``apply`` has just checked
        # Objects whose result key holds a viewport-quality frame (``shown_live``), which a
        # render solves again (``final_due``); a tool's settle pass takes them (edit).
        self._live_shown = set()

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

    def build_steps(self, obj, fresh=False):
        """Build the plan the object's settings describe, as steps of a job (``jobs``): reads
        of Blender data here, the core's bind as a yielded ``jobs.Offload``; returns the plan,
        and changes nothing of the object or of this runtime's state until its last step.
        ``fresh``: for a Bind (again) of a bound object, built as if it were not bound.
        Raises ValueError on bad input."""
        raise NotImplementedError

    def build_plan(self, obj):
        """The plan, built at once (``build_steps`` without a job)."""
        return jobs.run(self.build_steps(obj))

    def inputs(self, obj, depsgraph=None):
        raise NotImplementedError

    def evaluate(self, obj, plan=None, inputs=None, depsgraph=None):
        raise NotImplementedError

    def watched(self, obj):
        return set()

    def fingerprint_parts(self, obj):
        """What the plan is built from, as ``plans.Part``s. A tool extends the list
        (``super().fingerprint_parts(obj) + [...]``) with what its plan reads."""
        return [plans.Part(
            "topology", lambda: bridge.topology_buffer(obj.data),
            f'The mesh of "{obj.name}" changed since Bind (vertices or faces added, '
            "removed or sorted): press Bind again", costly=True)]

    def sources(self, obj):
        """The other objects whose animation the result reads (the control objects, the
        cage), for the render's depsgraph to hold them."""
        return []

    def evaluate_live(self, obj, inputs, depsgraph=None):
        """Positions for a viewport update (``apply``); tools with a cheaper live quality
        override it, ``evaluate`` stays the final quality that Bake, Apply and renders use."""
        return self.evaluate(obj, inputs=inputs, depsgraph=depsgraph)

    def note(self, obj):
        return ""

    def shown_live(self, obj, cheaper):
        """Record whether the frame ``evaluate_live`` just made for ``obj`` is of a cheaper,
        viewport-only quality (``final_due``)."""
        uid = bridge.object_id(obj)
        if cheaper:
            self._live_shown.add(uid)
        else:
            self._live_shown.discard(uid)

    def final_due(self, obj, depsgraph):
        """True when the key holds a cheaper quality than ``depsgraph`` (a render's) needs,
        so unchanged inputs must still be evaluated again: a render of a frame the viewport
        shows at its cheaper quality (``shown_live``) solves it."""
        return (bridge.is_render_depsgraph(depsgraph)
                and bridge.object_id(obj) in self._live_shown)

    def on_bind(self, obj, plan):
        pass

    def restart(self, obj, plan):
        pass

    # ------------------------------------------------------------------ shared steps

    def settings(self, obj):
        return getattr(obj, self.attr)

    def status(self, obj):
        """Why the last evaluation was skipped, or ""."""
        return self._status.get(bridge.object_id(obj), "")

    def set_status(self, obj, message):
        if message:
            self._status[bridge.object_id(obj)] = message
        else:
            self._status.pop(bridge.object_id(obj), None)

    def notes(self, obj):
        """The bound plan's warnings (e.g. faces left out), or []."""
        hit = self._plans.get(bridge.object_id(obj))
        return list(getattr(hit[1], "warnings", [])) if hit else []

    def forget(self, obj=None):
        if obj is None:
            self._plans.clear()
            self._status.clear()
            self._dirty.clear()
            self._stale.clear()
            self._wrote.clear()
            self._live_shown.clear()
        else:
            for state in (self._plans, self._status, self._stale):
                state.pop(bridge.object_id(obj), None)
            self._dirty.discard(bridge.object_id(obj))
            self._live_shown.discard(bridge.object_id(obj))
            invalidate(self.tool, obj)

    # ------------------------------------------------------------ what the plan is from

    def data_changed(self, obj):
        """The depsgraph reported ``obj``'s data changed: read its costly parts
        again before the next evaluation, unless the change was this tool's own write."""
        if bridge.object_id(obj) in self._wrote:
            self._wrote.discard(bridge.object_id(obj))
        else:
            self._dirty.add(bridge.object_id(obj))

    def frame_written(self):
        """After a frame change: its writes cause no depsgraph update to discount."""
        self._wrote.clear()

    def save_fingerprint(self, obj):
        """Save what the plan is built from now in the settings (at Bind, and after a plan is
        rebuilt for changed settings)."""
        self.settings(obj).fingerprint = plans.dumps(
            plans.fingerprint(self.fingerprint_parts(obj)))
        self._dirty.discard(bridge.object_id(obj))
        self._stale.pop(bridge.object_id(obj), None)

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
        name = bridge.object_id(obj)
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
        self._plans[bridge.object_id(obj)] = (self.plan_key(obj), plan)
        invalidate(self.tool, obj)

    def cached(self, obj):
        """The cached plan if it still fits the object's settings and topology, else None."""
        hit = self._plans.get(bridge.object_id(obj))
        return hit[1] if hit is not None and hit[0] == self.plan_key(obj) else None

    def rebuild(self, obj):
        """The plan of an object bound earlier (before a load or an undo)."""
        return self.build_plan(obj)

    def get_plan(self, obj):
        """The cached plan of a bound object, rebuilt when its settings changed or after a
        load; ValueError when what it is built from changed since Bind."""
        plan = self.cached(obj)
        if plan is not None:
            if self._checked != bridge.object_id(obj):
                self.check_current(obj)
            return plan
        settings_changed = bridge.object_id(obj) in self._plans  # else a load or an undo
        self.check_current(obj, costly=True)
        if bridge.topology_text(obj.data) != self.settings(obj).signature:
            raise ValueError(f'The mesh of "{obj.name}" changed since Bind (vertices or faces '
                             "added or removed): press Bind again")
        with bridge.progress(f're-binding {self.tool} of "{obj.name}"'):
            plan = self.rebuild(obj)
        self.builds += 1
        self.remember(obj, plan)
        if settings_changed or not self.settings(obj).fingerprint:
            self.save_fingerprint(obj)
        return plan

    def bound_objects(self, scene, objects=None):
        """The objects of ``scene`` this tool drives (among ``objects``, the registry's)."""
        objects = live_objects(scene) if objects is None else objects
        return [o for o in objects if self.settings(o).bound]

    def apply(self, obj, depsgraph=None):
        """Evaluate a bound object into its result key; returns False when skipped. With a
        depsgraph (the handlers'), the frame's inputs are read as it evaluated them; the
        result goes into the original's key, which that depsgraph then shows."""
        name = self.settings(obj).result_key
        points = bridge.key_point_count(obj, name)
        if points is None:
            self.set_status(obj, "The result shape key was removed: press Bind again")
            return False
        if bridge.vertex_count(obj) != points:
            self.set_status(obj, "The mesh changed since Bind: press Bind again")
            return False
        try:
            if self.cached(obj) is not None:
                self.check_current(obj)  # before the inputs: a stale plan is never kept
                self._checked = bridge.object_id(obj)
            inputs = self.inputs(obj, depsgraph)
            if self.cached(obj) is not None and unchanged(self.tool, obj, inputs) \
                    and not self.final_due(obj, depsgraph):
                return False  # same plan, same inputs: the key already holds this result
            X = self.evaluate_live(obj, inputs, depsgraph)
        except ValueError as err:
            self.set_status(obj, str(err))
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
        self._wrote.add(bridge.object_id(obj))

    def bind(self, context, obj, plan):
        """Make the result key, save the bind state with the file, cache the plan and show
        the first result."""
        s = self.settings(obj)
        s.result_key, s.created_basis = bridge.result_key(obj, self.result_name)
        bridge.depend_on(obj, s.result_key, self.sources(obj))
        self.on_bind(obj, plan)
        s.signature = bridge.topology_text(obj.data)
        self.save_fingerprint(obj)
        s.bound = True
        bridge.lock_interface_for_render(context.scene)
        self.remember(obj, plan)
        track(obj)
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
        untrack(obj)
