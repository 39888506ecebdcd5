"""The scene: frames, render locking, timers, and which objects a depsgraph update changed."""

import contextlib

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


def is_rendering():
    """True while a render job runs (frames are then evaluated for the picture)."""
    return bool(bpy.app.is_job_running("RENDER"))


def call_later(callback, seconds):
    """Run ``callback()`` once after ``seconds`` on Blender's main thread (a timer); calling
    it again before then moves the time on instead of adding a second call."""
    if bpy.app.timers.is_registered(callback):
        bpy.app.timers.unregister(callback)
    bpy.app.timers.register(callback, first_interval=seconds)
