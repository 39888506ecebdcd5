"""Blender operators: thin wrappers that convert data through ``bridge`` and call ``core``."""

import bpy

from . import cage, cage_live, edit, edit_live, inbetween, live, morph, morph_live

_modules = (inbetween, morph, edit, cage)


def register():
    for module in _modules:
        for cls in module.classes:
            bpy.utils.register_class(cls)
    live.register()
    morph_live.register()
    edit_live.register()
    cage_live.register()


def unregister():
    cage_live.unregister()
    edit_live.unregister()
    morph_live.unregister()
    live.unregister()
    for module in reversed(_modules):
        for cls in reversed(module.classes):
            bpy.utils.unregister_class(cls)
