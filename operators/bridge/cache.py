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


def cache_file_name(obj, tool):
    """``<object>_<tool>.pc2``, the default cache file name of one object and tool."""
    return bpy.path.clean_name(f"{obj.name}_{tool}") + ".pc2"


def default_cache_path(obj, tool):
    """``<object>_<tool>.pc2``, one file per object and tool: in the preferences' Point Cache
    Folder when one is set, else next to the .blend (``//``)."""
    name = cache_file_name(obj, tool)
    folder = preferred_cache_folder()
    return os.path.join(bpy.path.abspath(folder), name) if folder else "//" + name


def cache_paths(path):
    """``(absolute, stored)`` for a cache path as the user typed it, or ValueError saying what
    to change: ``absolute`` is where the file is written, ``stored`` what the Mesh Cache
    modifier keeps. A path relative to the .blend (``//``) is kept so; a relative path without
    ``//`` is taken relative to the .blend too (never to the process's working directory) and
    stored with ``//``; an absolute path stays absolute."""
    if not path:
        raise ValueError("Give a cache file path")
    saved = bool(bpy.data.filepath)
    if path.startswith("//"):
        if not saved:
            raise ValueError("Save the .blend file first (the cache path is relative to it), "
                             "or give an absolute cache path")
        stored = path
    elif os.path.isabs(path):
        stored = path
    else:
        if not saved:
            raise ValueError(f'The cache path "{path}" is relative: save the .blend file first '
                             "(it is then relative to the .blend), or give an absolute path")
        stored = "//" + os.path.normpath(path).replace(os.sep, "/")
    absolute = os.path.normpath(bpy.path.abspath(stored))
    folder = os.path.dirname(absolute) or "."
    if not os.path.isdir(folder):
        raise ValueError(f"The folder of the cache file does not exist: {folder}")
    if os.path.isdir(absolute):
        raise ValueError(f"The cache path is a folder: {absolute}; give a file name ending "
                         "in .pc2")
    return absolute, stored


def check_cache_path(path):
    """The absolute path of a cache file, or ValueError saying what to change (see
    ``cache_paths``)."""
    return cache_paths(path)[0]


def point_cache_writer(absolute, points, frame_start):
    """A ``core.pointcache.PC2Writer`` streaming frames from ``frame_start`` to ``absolute``
    (through a temporary file beside it, renamed when closed)."""
    return pointcache.PC2Writer(absolute, points, start=frame_start, rate=1.0)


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


def remove_modifier(obj, mod):
    obj.modifiers.remove(mod)


def relative_to_blend(absolute):
    """``absolute`` as a ``//`` path relative to the saved .blend."""
    return bpy.path.relpath(absolute)


def mesh_cache_modifiers(obj):
    """The object's Mesh Cache modifiers."""
    return [m for m in obj.modifiers if m.type == "MESH_CACHE"]
