"""The sidebar panels draw in every mode, and everything they show exists: each property they
draw is a registered property of its data, each button a registered operator."""


def test_every_panel_draws_real_properties_and_operators(blender):
    code = """
panels = __import__(ADDON_MODULE + ".ui.panels", fromlist=["panels"])
problems = []
drawn = []

class Recorder:
    # Stands in for UILayout: checks what a panel asks it to draw.
    def __getattr__(self, name):
        return lambda *args, **kwargs: Recorder()

    def __setattr__(self, name, value):
        pass

    def prop(self, data, name, **kwargs):
        if name not in data.bl_rna.properties:
            problems.append(f"{type(data).__name__} has no property {name!r}")
        drawn.append(name)
        return Recorder()

    def prop_search(self, data, name, search_data, search_name, **kwargs):
        self.prop(data, name)
        if search_name not in search_data.bl_rna.properties:
            problems.append(f"{type(search_data).__name__} has no collection {search_name!r}")
        return Recorder()

    def operator(self, idname, **kwargs):
        module, op = idname.split(".")
        try:
            getattr(getattr(bpy.ops, module), op).get_rna_type()
        except (KeyError, AttributeError):
            problems.append(f"no operator {idname}")
        drawn.append(idname)
        return Recorder()

    def template_list(self, list_id, _, data, collection, active_data, index, **kwargs):
        if not hasattr(bpy.types, list_id):
            problems.append(f"no UIList {list_id}")
        self.prop(data, collection)
        self.prop(active_data, index)

obj = make_cube_object("Mesh")
obj.shape_key_add(name="Basis"); obj.shape_key_add(name="Key")
cage = make_cube_object("Cage")
select_only(obj)
obj.logexp_cage.cage = cage
contexts = []
for morph_mode in ("TWO_KEY", "BLEND"):
    for cage_method in ("MVC", "LOGEXP"):
        obj.logexp_morph.mode = morph_mode
        obj.logexp_cage.method = cage_method
        for cls in panels.classes:
            if issubclass(cls, bpy.types.Panel) and (not hasattr(cls, "poll")
                                                     or cls.poll(bpy.context)):
                cls.draw(type("Panel", (), {"layout": Recorder()})(), bpy.context)
                contexts.append(cls.__name__)
result = {"problems": problems, "panels": sorted(set(contexts)), "drawn": sorted(set(drawn))}
"""
    out = blender.run(code)
    assert out["problems"] == []
    assert out["panels"] == ["LOGEXP_PT_cage", "LOGEXP_PT_edit", "LOGEXP_PT_inbetween",
                             "LOGEXP_PT_morph"]
    for expected in ("logexp.morph_bind", "logexp.edit_bake", "logexp.cage_apply",
                     "logexp.inbetween", "factor", "stretch_strength", "anchor_group"):
        assert expected in out["drawn"], expected
