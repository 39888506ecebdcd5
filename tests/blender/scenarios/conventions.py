"""Blender conventions: the Object menu, operator descriptions, add-on preferences
(test_conventions.py)."""

import os
import types

import bpy

from scenarios import addon, scene


class _Recorder:
    """Stands in for a menu's layout: records what its draw() puts in it."""

    def __init__(self):
        self.operators, self.menus = [], []

    def operator(self, idname, text="", **_):
        self.operators.append([idname, text])
        return types.SimpleNamespace()

    def menu(self, idname, **_):
        self.menus.append(idname)

    def separator(self, **_):
        pass


def _drawn(menu_class):
    layout = _Recorder()
    menu_class.draw(types.SimpleNamespace(layout=layout), bpy.context)
    return layout


def object_menu_lists_every_operator():
    hosts = {}
    for host in ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu"):
        funcs = getattr(bpy.types, host)._dyn_ui_initialize()
        entries = [m for f in funcs if f.__module__.startswith(addon.NAME)
                   for m in _drawn_function(f).menus]
        hosts[host] = entries
    top = _drawn(bpy.types.LOGEXP_MT_object)
    entries = []
    for idname in top.menus:
        menu = getattr(bpy.types, idname)
        entries += [[idname, menu.bl_label, op, text] for op, text in _drawn(menu).operators]
    operators = {}
    for name in dir(bpy.types):
        if name.startswith("LOGEXP_OT_"):
            cls = getattr(bpy.types, name)
            module, _, op = cls.bl_idname.partition(".")
            rna = getattr(getattr(bpy.ops, module), op).get_rna_type()
            operators[cls.bl_idname] = [rna.name, rna.description]
    return {"hosts": hosts, "top_label": bpy.types.LOGEXP_MT_object.bl_label,
            "entries": entries, "operators": operators}


def _drawn_function(func):
    layout = _Recorder()
    func(types.SimpleNamespace(layout=layout), bpy.context)
    return layout


def preferences_take_effect(folder):
    prefs = bpy.context.preferences.addons[addon.NAME].preferences
    threads = addon.threads
    out = {"defaults": [prefs.threads, prefs.cache_folder, prefs.morph_interpolation,
                        prefs.edit_order, prefs.cage_method],
           "count_auto": threads.count()}
    prefs.threads = 3
    out["count_3"] = threads.count()
    prefs.threads = 0
    out["count_back"] = threads.count()

    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    out["cache_default"] = addon.bridge.default_cache_path(cube, "morph")
    prefs.cache_folder = folder
    out["cache_folder"] = addon.bridge.default_cache_path(cube, "morph")

    bpy.ops.mesh.primitive_cube_add()  # a second object whose settings a user set
    other = bpy.context.active_object
    other.logexp_cage.method = "MVC"
    other.logexp_morph.interpolation = "LOGEXP"
    prefs.morph_interpolation = "LINEAR_STRETCH"
    prefs.edit_order = "2"
    prefs.cage_method = "GREEN"
    out["follows"] = [cube.logexp_morph.interpolation, cube.logexp_edit.order,
                      cube.logexp_cage.method]
    out["kept"] = [other.logexp_morph.interpolation, other.logexp_cage.method]
    # A set value survives saving and loading; an unset one still follows the preference.
    # Bind stores the method it used: the bound object no longer follows the preferences.
    bpy.ops.mesh.primitive_cube_add(location=(4.0, 0.0, 0.0))
    bound = bpy.context.active_object
    bound.shape_key_add(name="Basis")
    bound.shape_key_add(name="Target", from_mix=False)
    bound.logexp_morph.source_key, bound.logexp_morph.target_key = "Basis", "Target"
    out["bind"] = scene.run_op(bpy.ops.logexp.morph_bind)
    prefs.morph_interpolation = "LOGEXP"
    out["pinned"] = [bound.logexp_morph.interpolation, cube.logexp_morph.interpolation]
    prefs.morph_interpolation = "LINEAR_STRETCH"
    names = cube.name, other.name
    path = os.path.join(folder, "prefs.blend")
    scene.save(path)
    bpy.ops.wm.open_mainfile(filepath=path)
    prefs.cage_method = "LOGEXP"
    out["reloaded"] = [bpy.data.objects[n].logexp_cage.method for n in names]
    return out
