"""The sidebar panels drawn against a recording layout (test_panels.py)."""

import bpy

from scenarios import addon, scene


class Recorder:
    """Stands in for UILayout: checks what a panel asks it to draw."""

    def __init__(self, problems, drawn):
        object.__setattr__(self, "problems", problems)
        object.__setattr__(self, "drawn", drawn)

    def _child(self):
        return Recorder(self.problems, self.drawn)

    def __getattr__(self, name):
        return lambda *args, **kwargs: self._child()

    def __setattr__(self, name, value):
        pass

    def prop(self, data, name, **kwargs):
        if name not in data.bl_rna.properties:
            self.problems.append(f"{type(data).__name__} has no property {name!r}")
        self.drawn.append(name)
        return self._child()

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        self.prop(data, name)
        if search_name not in search_data.bl_rna.properties:
            self.problems.append(f"{type(search_data).__name__} has no collection "
                                 f"{search_name!r}")
        return self._child()

    def operator(self, idname, **kwargs):
        module, op = idname.split(".")
        try:
            getattr(getattr(bpy.ops, module), op).get_rna_type()
        except (KeyError, AttributeError):
            self.problems.append(f"no operator {idname}")
        self.drawn.append(idname)
        return self._child()

    def template_list(self, list_id, _, data, collection, active_data, index, **kwargs):
        if not hasattr(bpy.types, list_id):
            self.problems.append(f"no UIList {list_id}")
        self.prop(data, collection)
        self.prop(active_data, index)


def every_panel_draws():
    problems, drawn, contexts = [], [], []
    obj = scene.make_cube_object("Mesh")
    obj.shape_key_add(name="Basis")
    obj.shape_key_add(name="Key")
    cage = scene.make_cube_object("Cage")
    scene.select_only(obj)
    obj.logexp_cage.cage = cage
    for morph_mode in ("TWO_KEY", "BLEND"):
        for cage_method in ("MVC", "LOGEXP"):
            obj.logexp_morph.mode = morph_mode
            obj.logexp_cage.method = cage_method
            for cls in addon.panels.classes:
                if issubclass(cls, bpy.types.Panel) and (not hasattr(cls, "poll")
                                                         or cls.poll(bpy.context)):
                    panel = type("Panel", (), {"layout": Recorder(problems, drawn)})()
                    cls.draw(panel, bpy.context)
                    contexts.append(cls.__name__)
    return {"problems": problems, "panels": sorted(set(contexts)), "drawn": sorted(set(drawn))}
