"""The scene: frames, render locking, timers, and which objects a depsgraph update changed."""

import contextlib
import sys
import time

import bpy


def set_frame(scene, frame):
    scene.frame_set(int(frame))


def set_frame_range(scene, start, end):
    scene.frame_start, scene.frame_end = start, end


@contextlib.contextmanager
def kept_frame(scene):
    """Run the block, then go back to the frame (and subframe) the scene was on."""
    current = (scene.frame_current, scene.frame_subframe)
    try:
        yield
    finally:
        scene.frame_set(current[0], subframe=current[1])


def lock_interface_for_render(scene):
    """Rendering runs on another thread: live tools may only write while it waits."""
    scene.render.use_lock_interface = True


def changed_objects(depsgraph):
    """Names of the (original) objects whose transform or geometry the update changed."""
    changed = set()
    for update in depsgraph.updates:
        id_ = update.id
        if isinstance(id_, bpy.types.Object) and (update.is_updated_transform
                                                   or update.is_updated_geometry):
            changed.add(id_.original.name)
    return changed


def mesh_objects(scene):
    """The scene's mesh objects."""
    return [o for o in scene.objects if o.type == "MESH"]


def file_mesh_objects():
    """Every mesh object of the file (a scan of them all: for loads and undo, not frames)."""
    return [o for o in bpy.data.objects if o.type == "MESH"]


def object_id(obj):
    """What identifies an (original) object for this session whatever it is renamed to; a
    duplicate has its own."""
    return obj.session_uid


def is_alive(obj, uid):
    """True while the Python object ``obj`` still is the object ``uid`` names (not deleted,
    not freed by an undo or a load)."""
    try:
        return obj.session_uid == uid
    except ReferenceError:
        return False


def updated_objects(depsgraph):
    """The (original) objects whose geometry a depsgraph update touched, which includes the
    objects it brings in (a duplicate, an append): as many as the update holds, whatever the
    file's size; objects only moved are left out."""
    if not depsgraph.id_type_updated("OBJECT"):
        return []
    return [u.id.original for u in depsgraph.updates
            if isinstance(u.id, bpy.types.Object) and u.is_updated_geometry]


def in_view(obj, scene, depsgraph):
    """True when ``obj`` is part of what ``depsgraph`` (of ``scene``) shows; with one scene in
    the file, True without looking."""
    if len(bpy.data.scenes) == 1:
        return True
    if depsgraph is not None:
        return obj.evaluated_get(depsgraph).is_evaluated
    return scene.objects.get(obj.name) is not None


@contextlib.contextmanager
def progress(text):
    """Show that ``text`` (e.g. 're-binding morph of "Bar"') runs: the window manager's
    progress cursor and the status bar where there is a window, a line on the console in
    background runs (with the time it took)."""
    wm = bpy.context.window_manager
    workspace = bpy.context.workspace if bpy.context.window is not None else None
    started = time.perf_counter()
    if bpy.app.background:
        print(f"LogExp Deform: {text} ...", end="", flush=True)
    if workspace is not None:
        workspace.status_text_set(f"LogExp Deform: {text} ...")
    if wm is not None:
        wm.progress_begin(0, 1)
    done = False
    try:
        yield
        done = True
    finally:
        if wm is not None:
            wm.progress_end()
        if workspace is not None:
            workspace.status_text_set(None)
        if bpy.app.background:
            outcome = f"done in {time.perf_counter() - started:.1f} s" if done else "stopped"
            print(f" {outcome}", flush=True)
            sys.stdout.flush()


class ProgressDisplay:
    """The progress of a long operator where the user sees it: with a window, the status bar
    (``text``, the percentage and ``hint``) and the progress cursor; in background runs, a
    printed line at every tenth when ``printed``. ``end()`` clears both."""

    def __init__(self, context, text, hint="", printed=True):
        self.wm = context.window_manager
        self.workspace = context.workspace if context.window is not None else None
        self.text, self.hint = text, hint
        self.printed = printed and bpy.app.background
        self._tenth = -1
        if self.wm is not None:
            self.wm.progress_begin(0, 100)
        self.update(0.0)

    def update(self, fraction):
        percent = int(100 * min(max(fraction, 0.0), 1.0))
        if self.workspace is not None:
            self.workspace.status_text_set(f"LogExp Deform: {self.text} {percent}%{self.hint}")
        if self.wm is not None:
            self.wm.progress_update(percent)
        if self.printed and percent // 10 > self._tenth:
            self._tenth = percent // 10
            print(f"LogExp Deform: {self.text} {percent}%", flush=True)

    def end(self):
        if self.wm is not None:
            self.wm.progress_end()
        if self.workspace is not None:
            self.workspace.status_text_set(None)


def is_headless():
    """True in ``blender --background`` (scripts, bakes and renders from the command line)."""
    return bool(bpy.app.background)


def is_rendering():
    """True while a render job runs (frames are then evaluated for the picture)."""
    return bool(bpy.app.is_job_running("RENDER"))


def is_render_depsgraph(depsgraph):
    """True for the depsgraph of a render (final quality is due), False for the viewport's or
    without one."""
    return depsgraph is not None and depsgraph.mode == "RENDER"


def call_later(callback, seconds):
    """Run ``callback()`` once after ``seconds`` on Blender's main thread (a timer); calling
    it again before then moves the time on instead of adding a second call."""
    if bpy.app.timers.is_registered(callback):
        bpy.app.timers.unregister(callback)
    bpy.app.timers.register(callback, first_interval=seconds)
