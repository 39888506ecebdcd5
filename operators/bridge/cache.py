"""Point caches: where the .pc2 file goes, writing it, and the Mesh Cache modifier that plays it."""

import os

import bpy

from ...core import pointcache


# The add-on's package (this module is <package>.operators.bridge.cache).
_ADDON_PACKAGE = __package__.rsplit(".", 2)[0]


def preferred_cache_folder():
    """The Point Cache Folder of the add-on preferences ("" when unset or not enabled)."""
    addon = bpy.context.preferences.addons.get(_ADDON_PACKAGE)
    return getattr(addon.preferences, "cache_folder", "") if addon is not None else ""


def default_cache_path(obj, tool):
    """``<object>_<tool>.pc2``, one file per object and tool: in the preferences' Point Cache
    Folder when one is set, else next to the .blend (``//``)."""
    name = bpy.path.clean_name(f"{obj.name}_{tool}") + ".pc2"
    folder = preferred_cache_folder()
    return os.path.join(bpy.path.abspath(folder), name) if folder else "//" + name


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


def add_mesh_cache(obj, filepath, frame_start):
    """A Mesh Cache modifier first in the stack that plays a PC2 file from ``frame_start``."""
    mod = obj.modifiers.new("LogExp Point Cache", "MESH_CACHE")
    mod.cache_format = "PC2"
    mod.filepath = filepath
    mod.play_mode = "SCENE"
    mod.time_mode = "FRAME"
    mod.frame_start = float(frame_start)
    mod.deform_mode = "OVERWRITE"
    mod.interpolation = "NONE"
    with bpy.context.temp_override(object=obj):
        while obj.modifiers[0] != mod:
            bpy.ops.object.modifier_move_up(modifier=mod.name)
    return mod


def write_point_cache(obj, path, frames, frame_start):
    """Write ``frames (samples, n, 3)`` to the PC2 file ``path`` (as the user gave it; checked
    with ``check_cache_path``) and play it on ``obj`` with a Mesh Cache modifier from
    ``frame_start``. Returns the absolute path written."""
    absolute = check_cache_path(path)
    pointcache.write_pc2(absolute, frames, start=frame_start, rate=1.0)
    add_mesh_cache(obj, path, frame_start)
    return absolute
