"""Add-on preferences: worker threads, where point caches go, the method each tool starts with,
the live preview quality."""

import bpy
from bpy.props import EnumProperty, IntProperty, StringProperty

from ..core import threads
from ..operators import edit_live

# The add-on's package (this module is <package>.ui.preferences): Blender finds the
# preferences of an add-on under that name.
ADDON_PACKAGE = __package__.rpartition(".")[0]

MORPH_INTERPOLATIONS = [
    ("LOGEXP", "Log-Exp", "Rotation and stretch both by exp and log"),
    ("LINEAR_STRETCH", "Linear Stretch", "Rotation by exp and log, stretch linearly"),
]
EDIT_ORDERS = [
    ("1", "Harmonic", "Weights of order 1"),
    ("2", "Biharmonic", "Weights of order 2: a smoother falloff"),
]
CAGE_METHODS = [
    ("MVC", "Mean Value", "Mean value coordinates: affine changes of the cage move the mesh "
     "exactly"),
    ("GREEN", "Green", "Green coordinates: shape-preserving (quasi-conformal)"),
    ("LOGEXP", "Log-Exp", "Blend the cage faces' maps in the Lie algebra, with control of "
     "rotation, scale and stretch"),
]

LIVE_PREVIEW_QUALITIES = [
    ("FAST", "Fast", "At most one ARAP iteration per viewport update of an edit: the quickest "
     "feedback, rougher while a control moves"),
    ("BALANCED", "Balanced", "Each edit's own Live Iterations per viewport update"),
    ("FINAL", "Final", "Every viewport update of an edit iterated until converged, as Bake "
     "and Apply do: slow on big meshes"),
]


def get():
    """The preferences, or None while the add-on is not enabled."""
    addon = bpy.context.preferences.addons.get(ADDON_PACKAGE)
    return addon.preferences if addon is not None else None


def _threads_changed(self, context):
    threads.set_count(self.threads)


def _live_quality():
    prefs = get()
    return prefs.live_quality if prefs is not None else None


class LOGEXP_AP_preferences(bpy.types.AddonPreferences):
    bl_idname = ADDON_PACKAGE

    threads: IntProperty(
        name="Threads", default=0, min=0, max=64, update=_threads_changed,
        description="Worker threads for binds, live frames and bakes; 0: automatic "
        "(the LOGEXP_THREADS environment variable, else up to 2)")
    cache_folder: StringProperty(
        name="Point Cache Folder", subtype="DIR_PATH", default="",
        description="Where Bake Point Cache writes when a tool's Cache File is empty; "
        "empty: next to the .blend file")
    morph_interpolation: EnumProperty(
        name="Morph Interpolation", items=MORPH_INTERPOLATIONS, default="LOGEXP",
        description="Interpolation of a mesh whose morph settings were never changed")
    edit_order: EnumProperty(
        name="Edit Falloff", items=EDIT_ORDERS, default="1",
        description="Falloff of a mesh whose edit settings were never changed")
    cage_method: EnumProperty(
        name="Cage Method", items=CAGE_METHODS, default="MVC",
        description="Method of a mesh whose cage settings were never changed")
    live_quality: EnumProperty(
        name="Live Preview Quality", items=LIVE_PREVIEW_QUALITIES, default="BALANCED",
        description="What a viewport update of an ARAP edit solves while a control moves; "
        "Bake, Apply, renders and a control at rest always iterate until converged")

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "threads")
        layout.prop(self, "cache_folder")
        layout.prop(self, "live_quality")
        col = layout.column(heading="New Objects Start With")
        col.prop(self, "morph_interpolation")
        col.prop(self, "edit_order")
        col.prop(self, "cage_method")


def follows_preference(prop, preference, items):
    """get/set for an enum setting that reads ``preference`` until it is set on the object
    (stored under its own name, as Blender would store it, so saved files stay compatible)."""

    def getter(self):
        if prop in self:
            return self[prop]
        prefs = get()
        chosen = getattr(prefs, preference, items[0][0]) if prefs is not None else items[0][0]
        return next(i for i, item in enumerate(items) if item[0] == chosen)

    def setter(self, value):
        self[prop] = value

    return getter, setter


def register():
    bpy.utils.register_class(LOGEXP_AP_preferences)
    prefs = get()
    if prefs is not None:
        threads.set_count(prefs.threads)
    edit_live.read_preview_quality_from(_live_quality)


def unregister():
    threads.set_count(None)
    edit_live.read_preview_quality_from(None)
    bpy.utils.unregister_class(LOGEXP_AP_preferences)
