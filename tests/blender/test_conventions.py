"""Blender conventions users expect: every operator in Object › LogExp Deform (so F3 menu search
finds it by name) with a tooltip, and add-on preferences that take effect.

Scenarios: scenarios/conventions.py."""

import os

HOSTS = ("VIEW3D_MT_object", "VIEW3D_MT_object_context_menu")


def test_every_operator_is_in_the_object_menu_with_a_description(blender):
    out = blender.run("conventions.object_menu_lists_every_operator")
    for host in HOSTS:
        assert out["hosts"][host] == ["LOGEXP_MT_object"], host
    assert out["top_label"] == "LogExp Deform"
    listed = [entry[2] for entry in out["entries"]]
    operators = out["operators"]
    assert len(operators) >= 20, sorted(operators)
    missing = sorted(set(operators) - set(listed))
    assert not missing, "operators in no menu (F3 cannot find them): {}".format(missing)
    assert not sorted(set(listed) - set(operators)), "menu entries of no operator"
    for idname, (label, description) in operators.items():
        assert label and len(description) >= 10, (idname, label, description)
        assert not description.endswith("."), "Blender tooltips end without a period: " + idname
    # The names shown (and searched) say which tool they belong to, and none repeats.
    texts = [entry[3] for entry in out["entries"]]
    assert len(texts) == len(set(texts)), sorted(texts)
    for submenu, tool, _, text in out["entries"]:
        word = {"Morph": "Morph", "Edit": "Edit", "Cage": "Cage", "In-between": "In-between"}
        assert word[tool] in text, (submenu, text)


def test_preferences_take_effect(blender, tmp_path):
    out = blender.run("conventions.preferences_take_effect", folder=str(tmp_path))
    assert out["defaults"] == [0, "", "LOGEXP", "1", "MVC"]
    assert 1 <= out["count_auto"] <= 2 or "LOGEXP_THREADS" in os.environ
    assert out["count_3"] == 3 and out["count_back"] == out["count_auto"]
    assert out["cache_default"] == "//Cube_morph.pc2"
    assert out["cache_folder"] == os.path.join(str(tmp_path), "Cube_morph.pc2")
    # Objects never set follow the preferred methods; ones a user set keep theirs.
    assert out["follows"] == ["LINEAR_STRETCH", "2", "GREEN"]
    assert out["kept"] == ["LOGEXP", "MVC"]
    assert out["reloaded"] == ["LOGEXP", "MVC"]
    assert out["bind"][0] == ["FINISHED"], out["bind"]
    assert out["pinned"] == ["LINEAR_STRETCH", "LOGEXP"]
