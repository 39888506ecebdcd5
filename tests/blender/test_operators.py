"""The buttons no other test presses, through bpy.ops as the sidebar calls them: list add and
remove, Unbind for every tool, Apply for edit and cage, Keys Around Current Frame.
Scenarios: scenarios/operators.py."""

F32_TOL = 1e-5


def test_list_buttons_unbind_and_apply(blender):
    out = blender.run("operators.list_buttons_unbind_and_apply")
    for prefix in ("morph_constraint", "morph_blend_key", "edit_handle"):
        assert out[prefix]["counts"] == [0, 2, 1], prefix
        assert out[prefix]["remove_poll_empty"] is False, prefix
    assert out["morph_bind"] is True and out["target_muted"] is True
    assert "LogExp Morph" in out["morph_bound_keys"]
    assert out["morph_unbind"] is True
    assert out["morph_keys_after"] == ["Basis", "Bend"] and out["target_unmuted"]
    assert out["morph_unbind_poll"] is False
    assert out["edit_bind"] is True and out["edit_apply"] is True
    assert out["edit_keys"] == ["Basis", "LogExp Edit Applied"]
    assert out["applied_matches_final"] < F32_TOL
    # The tip turned 60 deg about its control: the applied shape is not the rest shape (it
    # moved by 0.25).
    assert out["applied_moved"] > 0.1
    assert out["edit_bound_after_apply"] is False
    assert out["edit_bind_again"] is True and out["edit_unbind"] is True
    assert out["edit_keys_after_unbind"] == ["Basis", "LogExp Edit Applied"]
    assert out["edit_rest_after_unbind"] < F32_TOL
    assert out["cage_bind"] is True and out["cage_bound_keys"] == ["Basis", "LogExp Cage"]
    assert out["cage_unbind"] is True and out["cage_keys_after_unbind"] == []
    assert out["cage_bind_again"] is True and out["cage_apply"] is True
    assert out["cage_keys_after_apply"] == ["Basis", "LogExp Cage Applied"]
    assert abs(out["cage_applied_shift"] - 0.5) < 1e-4
    assert out["range"] is True and out["range_frames"] == [10, 30]
    assert isinstance(out["range_past_end"], str) and "on each side" in out["range_past_end"]
