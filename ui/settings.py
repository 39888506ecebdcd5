"""Settings saved with the file: one PropertyGroup per tool behind ``Scene.logexp``."""

import bpy
from bpy.props import EnumProperty, IntProperty, PointerProperty

from ..operators.inbetween import METHOD_ITEMS, TIMING_ITEMS


class LOGEXP_PG_inbetween(bpy.types.PropertyGroup):
    frame_start: IntProperty(name="Start", description="Frame of the first key", default=1)
    frame_end: IntProperty(name="End", description="Frame of the second key", default=25)
    step: IntProperty(name="Step", description="Insert a key every this many frames",
                      default=2, min=1)
    method: EnumProperty(name="Path", items=METHOD_ITEMS, default="SCREW")
    timing: EnumProperty(name="Timing", items=TIMING_ITEMS, default="LINEAR")


class LOGEXP_PG_settings(bpy.types.PropertyGroup):
    inbetween: PointerProperty(type=LOGEXP_PG_inbetween)


classes = (LOGEXP_PG_inbetween, LOGEXP_PG_settings)


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    bpy.types.Scene.logexp = PointerProperty(type=LOGEXP_PG_settings)


def unregister():
    del bpy.types.Scene.logexp
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
