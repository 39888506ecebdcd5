"""Issue 13, rows 2, 5, 6, 7, 9 and 10: a plan knows what it was built from and is never
applied once that changed (before and after a reload alike); keys Relative To another key
are morphed as Blender shows them; a mesh shared by a linked duplicate is refused; a key of
the user's named like a result key is never taken over or deleted; Unbind restores the mute
and value state it found.

Scenarios: scenarios/reliability_plans.py. Positions are float32 in Blender: F32_TOL = 1e-5
of the bounding box (as test_morph.py). "Nothing written" is exact: the result key's
coordinates do not change at all.
"""

import numpy as np
import pytest

from checks import assert_refused, bbox

F32_TOL = 1e-5


def _same_before_and_after_reload(out):
    assert out["status_after"] == out["status"]
    np.testing.assert_allclose(out["after"], out["shown"], atol=F32_TOL * bbox(out["shown"]))


def test_sorted_vertices_stop_the_morph_and_say_so(blender, tmp_path):
    """Row 2: sorting the vertices after Bind (same counts) left the plan applied in the old
    order (edges stretched 2.3 times)."""
    out = blender.run("reliability_plans.morph_after_sorting", path=str(tmp_path / "s.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert "sorted" in out["status"] and "press Bind again" in out["status"], out["status"]
    assert out["written"] == 0.0
    # What is shown is the last good frame, carried along by the sort: no edge torn.
    assert out["stretch_before"] < 1.2
    assert out["stretch"] < 1.2
    _same_before_and_after_reload(out)


@pytest.mark.parametrize("what, words", [
    ("target", 'The target key "Bend" was edited since Bind'),
    ("basis", 'The source key "Basis" was edited since Bind'),
    ("rename", 'The target key "Bend" was renamed or removed since Bind'),
])
def test_morph_stops_when_its_keys_changed_and_a_reload_agrees(blender, tmp_path, what, words):
    """Row 5: a sculpted target, a moved basis vertex or a renamed target was ignored until
    the file was reloaded, then rebuilt: the same file gave two results."""
    out = blender.run("reliability_plans.morph_after_editing", path=str(tmp_path / "m.blend"),
                      what=what)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert words in out["status"], out["status"]
    assert out["written"] == 0.0
    _same_before_and_after_reload(out)


@pytest.mark.parametrize("what, words", [
    ("weights", 'The vertex group "Top" was edited since Bind'),
    ("rename", 'The vertex group "Top" was renamed or removed since Bind'),
    ("basis", 'The basis of "Bar" was edited since Bind'),
])
def test_edit_stops_when_its_groups_or_basis_changed(blender, tmp_path, what, words):
    """Row 5 for the edit: the handle group's weights edited, the group renamed, a basis
    vertex moved after Bind; then the control moved."""
    out = blender.run("reliability_plans.edit_after_editing", path=str(tmp_path / "e.blend"),
                      what=what)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert words in out["status"], out["status"]
    assert out["written"] == 0.0
    _same_before_and_after_reload(out)


def test_unrelated_edits_stop_nothing(blender, tmp_path):
    """The checks do not cry wolf: another key sculpted and a new vertex group leave the
    morph playing, equal to the core, before and after a reload."""
    out = blender.run("reliability_plans.unchanged_data_keeps_playing",
                      path=str(tmp_path / "u.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["status"] == "" and out["status_after"] == ""
    np.testing.assert_allclose(out["shown"], out["core"], atol=F32_TOL * bbox(out["core"]))
    _same_before_and_after_reload(out)


def test_target_relative_to_another_key_is_morphed_as_blender_shows_it(blender):
    """Row 6: the morph used the raw key coordinates, 1.0 unit from what Blender shows."""
    out = blender.run("reliability_plans.relative_to_another_key")
    assert out["ret"] == ["FINISHED"], out["msg"]
    scale = bbox(out["blender"])
    assert np.abs(np.array(out["raw"]) - out["blender"]).max() > 0.9  # the case matters
    np.testing.assert_allclose(out["morph"], out["blender"], atol=F32_TOL * scale)


def test_linked_duplicate_is_refused_and_stops_the_original(blender):
    """Row 7: an Alt+D duplicate shares the mesh; both wrote the one result key."""
    out = blender.run("reliability_plans.linked_duplicate")
    assert out["written"] == 0.0
    assert "Make Single User" in out["status"], out["status"]
    np.testing.assert_allclose(out["shown"], out["own"], atol=F32_TOL * bbox(out["own"]))
    assert_refused(out["refused"], "Object > Relations > Make Single User > Object & Data")
    assert out["keys_after"] == out["keys_before"]
    # With consent: the duplicate gets its own mesh and binds.
    assert out["single"][0] == ["FINISHED"], out["single"]
    assert out["bind_single"][0] == ["FINISHED"], out["bind_single"]
    assert out["users"] == 1
    np.testing.assert_allclose(out["dup_shown"], out["dup_core"],
                               atol=F32_TOL * bbox(out["dup_core"]))


def test_a_users_key_named_like_the_result_is_never_taken_or_deleted(blender):
    """Row 9: Bind took over the user's own "LogExp Morph" key and Unbind deleted it (and
    Show Distortion repainted or replaced a colour attribute of theirs so named)."""
    out = blender.run("reliability_plans.own_key_named_like_the_result")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["result_key"] != "LogExp Morph" and out["result_key"].startswith("LogExp Morph")
    scale = bbox(out["expected"])
    np.testing.assert_allclose(out["during"], out["expected"], atol=F32_TOL * scale)
    assert out["unbound"][0] == ["FINISHED"]
    assert "LogExp Morph" in out["names"] and out["result_key"] not in out["names"]
    np.testing.assert_allclose(out["after"], out["expected"], atol=F32_TOL * scale)
    assert out["state"] == [pytest.approx(0.3), -1.0, True]
    # The user's colour attribute "LogExp Distortion" is not repainted or replaced.
    assert all(ret == ["FINISHED"] for ret, _ in out["painted"]), out["painted"]
    assert out["attributes"] == ["LogExp Distortion", "LogExp Distortion.001"]
    assert out["user_paint"][:2] == ["POINT", "BYTE_COLOR"]
    assert out["user_paint"][2:] == [pytest.approx(0.5, abs=0.01)] * 2


@pytest.mark.parametrize("reload", [False, True])
def test_unbind_restores_mute_and_value_after_rename_and_odd_names(blender, tmp_path, reload):
    """Row 10: a target renamed after Bind, or a name holding a tab, stayed muted after
    Unbind (the mutes were kept as tab-joined names)."""
    out = blender.run("reliability_plans.mute_state_after_unbind",
                      path=str(tmp_path / "k.blend"), reload=reload)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["during"]['Be\tnd "x"'] is True and out["during"]["So\turce"] is True
    assert out["unbound"][0] == ["FINISHED"]
    expected = dict(out["before"])
    expected["Renamed"] = expected.pop('Be\tnd "x"')
    assert out["after"] == expected
