"""Sidebar panels and the settings they edit, the Object menu entries and the preferences."""

import bpy

from . import menus, panels, preferences, settings


def register():
    preferences.register()
    settings.register()
    for cls in panels.classes:
        bpy.utils.register_class(cls)
    menus.register()


def unregister():
    menus.unregister()
    for cls in reversed(panels.classes):
        bpy.utils.unregister_class(cls)
    settings.unregister()
    preferences.unregister()
