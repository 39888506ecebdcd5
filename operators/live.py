"""What the live tools share: the update handlers, result shape keys and point-cache bakes.

Each tool (morph, edit, cage) registers an adapter object with:

- ``bound_objects(scene)``: the objects it drives;
- ``apply(obj)``: evaluate and write the result, returning False when skipped;
- ``watched(obj)``: names of other objects whose change must re-evaluate ``obj`` (control
  objects, cages), or an empty set;
- ``forget(obj=None)``: drop cached plans (after load and undo everything is rebuilt lazily).

Handlers are ``@persistent`` so they survive file loads. A frame change and the depsgraph
update it causes would both evaluate: tools skip work when their inputs did not change
(see ``unchanged``).
"""

import os

import bpy
import numpy as np
from bpy.app.handlers import persistent

from ..core import pointcache
from . import bridge

_tools = []
_busy = False
_last_inputs = {}  # (tool name, object) -> inputs of the last evaluation


def register_tool(tool):
    if tool not in _tools:
        _tools.append(tool)


def unregister_tool(tool):
    if tool in _tools:
        _tools.remove(tool)


def unchanged(tool_name, obj, inputs):
    """True when ``inputs`` (a tuple or an array) equal those of the last evaluation of
    ``obj`` by this tool; records them otherwise."""
    key = (tool_name, obj.name_full)
    previous = _last_inputs.get(key)
    same = previous is not None and _equal(previous, inputs)
    if not same:
        _last_inputs[key] = inputs
    return same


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


def result_key(obj, name):
    """The result shape key ``name`` (value 1, relative to the basis), made if missing;
    a Basis is added first when the mesh has no shape keys. Returns (key, created_basis)."""
    created_basis = obj.data.shape_keys is None
    if created_basis:
        obj.shape_key_add(name="Basis", from_mix=False)
    keys = obj.data.shape_keys
    block = bridge.ensure_shape_key(obj, name, keys.reference_key)
    block.value = 1.0
    block.mute = False
    return block, created_basis


def remove_result_key(obj, name, remove_basis=False):
    keys = obj.data.shape_keys
    if keys is None:
        return
    block = keys.key_blocks.get(name)
    if block is not None:
        obj.shape_key_remove(block)
    if remove_basis and keys.key_blocks and len(keys.key_blocks) == 1:
        obj.shape_key_clear()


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


@persistent
def on_depsgraph_update(scene, depsgraph):
    if _busy:
        return  # our own writes
    changed = set()
    for update in depsgraph.updates:
        id_ = update.id
        if isinstance(id_, bpy.types.Object) and (update.is_updated_transform
                                                   or update.is_updated_geometry):
            changed.add(id_.original.name)
    if not changed:
        return
    for tool in _tools:
        for obj in tool.bound_objects(scene):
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


def register():
    for handlers, fn in _handlers:
        if fn not in handlers:
            handlers.append(fn)


def unregister():
    for handlers, fn in _handlers:
        while fn in handlers:
            handlers.remove(fn)
    for tool in list(_tools):
        tool.forget()
    _last_inputs.clear()


def lock_interface_for_render(scene):
    """Rendering runs on another thread: live tools may only write while it waits."""
    scene.render.use_lock_interface = True


def check_cache_path(path):
    """The absolute path of a cache file, or ValueError saying what to change."""
    if not path:
        raise ValueError("Give a cache file path")
    if path.startswith("//") and not bpy.data.filepath:
        raise ValueError("Save the .blend file first (the cache path is relative to it), or "
                         "give an absolute cache path")
    absolute = bpy.path.abspath(path)
    folder = os.path.dirname(absolute) or "."
    if not os.path.isdir(folder):
        raise ValueError(f"The folder of the cache file does not exist: {folder}")
    return absolute


def default_cache_path(obj, tool):
    """``//<object>_<tool>.pc2``: next to the .blend, one file per object and tool."""
    return "//" + bpy.path.clean_name(f"{obj.name}_{tool}") + ".pc2"


def bake_point_cache(context, obj, evaluate, frame_start, frame_end, path, tool):
    """Write ``evaluate()`` at every frame of the range into a PC2 file and add a Mesh Cache
    modifier that plays it. ``evaluate`` is called after ``frame_set`` of each frame; the live
    handlers are paused meanwhile (each frame is solved once). An empty ``path`` means
    ``default_cache_path``. Returns the absolute path written."""
    global _busy
    if frame_end < frame_start:
        raise ValueError(f"End frame ({frame_end}) comes before start frame ({frame_start})")
    path = path or default_cache_path(obj, tool)
    absolute = check_cache_path(path)
    scene = context.scene
    wm = context.window_manager
    current = (scene.frame_current, scene.frame_subframe)
    frames = np.empty((frame_end - frame_start + 1, len(obj.data.vertices), 3))
    wm.progress_begin(0, len(frames))
    _busy = True
    try:
        for i, frame in enumerate(range(frame_start, frame_end + 1)):
            scene.frame_set(frame)
            frames[i] = evaluate()
            wm.progress_update(i + 1)
    finally:
        _busy = False
        wm.progress_end()
        scene.frame_set(current[0], subframe=current[1])
    pointcache.write_pc2(absolute, frames, start=frame_start, rate=1.0)
    bridge.add_mesh_cache(obj, path, frame_start)
    return absolute


class Runtime:
    """What each live tool keeps per object: its cached plan, a message for the panel, and
    the shared apply step (look up the result key, skip unchanged inputs, evaluate, write).

    ``tool`` names the tool (``"edit"``), ``attr`` its settings on Object (``"logexp_edit"``),
    ``result_name`` its result shape key. The tool supplies ``plan_key(obj)`` (what the plan
    depends on), ``inputs(obj)`` (what a frame depends on besides the plan),
    ``evaluate(obj, inputs)`` (positions; it may reuse what ``inputs`` read), ``watched(obj)`` (objects whose change re-evaluates ``obj``) and optionally
    ``note(obj)``, a message to show after a good frame (e.g. fallbacks the core reported).
    """

    def __init__(self, tool, attr, result_name, plan_key, inputs, evaluate, watched,
                 note=None):
        self.tool, self.attr, self.result_name = tool, attr, result_name
        self._plan_key, self._inputs, self._evaluate = plan_key, inputs, evaluate
        self.watched = watched
        self._note = note  # obj -> message worth showing after a good frame, or ""
        self._plans = {}
        self._status = {}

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
        else:
            self._plans.pop(obj.name_full, None)
            self._status.pop(obj.name_full, None)
            invalidate(self.tool, obj)

    def remember(self, obj, plan):
        self._plans[obj.name_full] = (self._plan_key(obj), plan)
        invalidate(self.tool, obj)

    def cached(self, obj):
        """The cached plan if it still fits the object's settings and topology, else None."""
        hit = self._plans.get(obj.name_full)
        return hit[1] if hit is not None and hit[0] == self._plan_key(obj) else None

    def bound_objects(self, scene):
        return [o for o in scene.objects if o.type == "MESH" and self.settings(o).bound]

    def apply(self, obj):
        """Evaluate a bound object into its result key; returns False when skipped."""
        s = self.settings(obj)
        keys = obj.data.shape_keys
        block = keys.key_blocks.get(s.result_key or self.result_name) if keys else None
        if block is None:
            self._status[obj.name_full] = "The result shape key was removed: press Bind again"
            return False
        if len(obj.data.vertices) != len(block.points):
            self._status[obj.name_full] = "The mesh changed since Bind: press Bind again"
            return False
        try:
            inputs = self._inputs(obj)
            if self.cached(obj) is not None and unchanged(self.tool, obj, inputs):
                return False  # same plan, same inputs: the key already holds this result
            X = self._evaluate(obj, inputs)
        except ValueError as err:
            self._status[obj.name_full] = str(err)
            invalidate(self.tool, obj)
            return False
        bridge.set_shape_key_positions(block, X)
        self.set_status(obj, self._note(obj) if self._note else "")
        return True

    def on_setting_changed(self, settings, context):
        """``update=`` callback of a setting that changes the result (a factor, a strength)."""
        obj = settings.id_data
        if isinstance(obj, bpy.types.Object) and obj.type == "MESH" and \
                self.settings(obj).bound:
            self.apply(obj)

    def unbind(self, obj):
        """Remove the result key (and a Basis the tool added) and forget the plan."""
        s = self.settings(obj)
        remove_result_key(obj, s.result_key or self.result_name, remove_basis=s.created_basis)
        s.bound = False
        s.result_key = ""
        s.created_basis = False
        self.forget(obj)
