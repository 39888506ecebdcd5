"""The sidebar panels draw in every mode, and everything they show exists: each property they
draw is a registered property of its data, each button a registered operator.
Scenarios: scenarios/panels.py."""


def test_every_panel_draws_real_properties_and_operators(blender):
    out = blender.run("panels.every_panel_draws")
    assert out["problems"] == []
    assert out["panels"] == ["LOGEXP_PT_cage", "LOGEXP_PT_edit", "LOGEXP_PT_inbetween",
                             "LOGEXP_PT_morph"]
    for expected in ("logexp.morph_bind", "logexp.edit_bake", "logexp.cage_apply",
                     "logexp.cage_make", "logexp.inbetween", "factor", "stretch_strength",
                     "anchor_group"):
        assert expected in out["drawn"], expected
