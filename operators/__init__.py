"""Blender operators: thin classes that read and write Blender data through ``bridge`` and
compute through ``core``; ``live`` drives the bound tools on frame changes."""

import bpy

from . import cage, cage_live, common, edit, edit_live, inbetween, live, morph, morph_live

classes = (inbetween.classes + morph.classes + edit.classes + cage.classes
           + common.classes)
runtimes = (morph_live.runtime, edit_live.runtime, cage_live.runtime)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    live.register(runtimes)


def unregister():
    live.unregister()
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
