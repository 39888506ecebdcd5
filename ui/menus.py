"""Object › LogExp Deform in the 3D View (and the object context menu): every operator by
name, so F3 menu search finds it; the sidebar panels stay the place for settings."""

import bpy

# (submenu id, label, [(operator, text)]): texts name the tool, so a search result reads
# "Apply Edit as Shape Key" rather than one of three "Apply as Shape Key".
TOOLS = [
    ("LOGEXP_MT_morph", "Morph", [
        ("logexp.morph_bind", "Bind Morph"),
        ("logexp.morph_show_distortion", "Show Morph Distortion"),
        ("logexp.morph_bake", "Bake Morph"),
        ("logexp.morph_unbind", "Unbind Morph"),
        None,
        ("logexp.morph_constraint_add", "Add Morph Path Constraint"),
        ("logexp.morph_constraint_remove", "Remove Morph Path Constraint"),
        ("logexp.morph_blend_key_add", "Add Morph Blend Key"),
        ("logexp.morph_blend_key_remove", "Remove Morph Blend Key"),
        None,
        # Shared by the three tools; listed once, here.
        ("logexp.make_single_user", "Make Single User to Bind a Morph, Edit or Cage"),
    ]),
    ("LOGEXP_MT_edit", "Edit", [
        ("logexp.edit_bind", "Bind Edit"),
        ("logexp.edit_apply", "Apply Edit as Shape Key"),
        ("logexp.edit_bake", "Bake Edit Point Cache"),
        ("logexp.edit_unbind", "Unbind Edit"),
        None,
        ("logexp.edit_handle_add", "Add Edit Handle"),
        ("logexp.edit_handle_remove", "Remove Edit Handle"),
    ]),
    ("LOGEXP_MT_cage", "Cage", [
        ("logexp.cage_make", "Make Cage"),
        ("logexp.cage_bind", "Bind Cage"),
        ("logexp.cage_apply", "Apply Cage as Shape Key"),
        ("logexp.cage_bake", "Bake Cage Point Cache"),
        ("logexp.cage_unbind", "Unbind Cage"),
    ]),
    ("LOGEXP_MT_inbetween", "In-between", [
        ("logexp.inbetween", "Insert In-betweens"),
        ("logexp.inbetween_range_from_keys", "In-between Range From Keys Around Frame"),
    ]),
]


def _tool_menu(idname, label, entries):
    def draw(self, context):
        for entry in entries:
            if entry is None:
                self.layout.separator()
            else:
                self.layout.operator(entry[0], text=entry[1])

    return type(idname, (bpy.types.Menu,), {"bl_idname": idname, "bl_label": label,
                                            "draw": draw})


class LOGEXP_MT_object(bpy.types.Menu):
    bl_idname = "LOGEXP_MT_object"
    bl_label = "LogExp Deform"

    def draw(self, context):
        for idname, _, _ in TOOLS:
            self.layout.menu(idname)


def draw_in_object_menu(self, context):
    self.layout.separator()
    self.layout.menu(LOGEXP_MT_object.bl_idname)


classes = tuple(_tool_menu(*tool) for tool in TOOLS) + (LOGEXP_MT_object,)
# The 3D View's Object menu and its right-click menu in Object Mode (the tools work outside
# Edit Mode, so the Edit Mode mesh menus are not theirs).
HOSTS = ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu")


def register():
    for cls in classes:
        bpy.utils.register_class(cls)
    for host in HOSTS:
        getattr(bpy.types, host).append(draw_in_object_menu)


def unregister():
    for host in reversed(HOSTS):
        getattr(bpy.types, host).remove(draw_in_object_menu)
    for cls in reversed(classes):
        bpy.utils.unregister_class(cls)
