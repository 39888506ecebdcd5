"""Sidebar panels and the settings they edit."""

import bpy

from . import panels, settings


def register():
    settings.register()
    for cls in panels.classes:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(panels.classes):
        bpy.utils.unregister_class(cls)
    settings.unregister()
