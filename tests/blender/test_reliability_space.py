"""World space, limits and messages of the live tools (issue 13 rows 3, 4, 16; issue 14's
ranges and units). Scenarios: scenarios/reliability_space.py.

World space: a mesh with an unapplied non-uniform transform (its own or a parent's) must
deform like the same mesh with the transform applied. Blender stores positions as float32
(about 1e-7 of the coordinates), so WORLD_TOL = 1e-6 of the mesh's size is what the issue
asks and leaves room for that rounding.
"""

import numpy as np
import pytest

from checks import assert_moved, bbox

WORLD_TOL = 1e-6


def _assert_same_world(out, what):
    for ret, msg in out["rets"]:
        assert ret == ["FINISHED"], (what, msg)
    assert not any(out["status"]), (what, out["status"])
    size = bbox(out["rest"])
    steps = out["steps"] if "steps" in out else [out]
    for i, step in enumerate(steps):
        assert_moved(step["applied"], out["rest"], 0.1 * size)
        np.testing.assert_allclose(step["scaled"], step["applied"], atol=WORLD_TOL * size,
                                   err_msg=f"{what}, step {i}")


@pytest.mark.parametrize("how", ["object", "parent"])
@pytest.mark.parametrize("method", ["GREEN", "LOGEXP", "MVC"])
def test_cage_on_a_scaled_object_deforms_as_with_its_scale_applied(blender, method, how):
    out = blender.run("reliability_space.world_space_cage", method=method, how=how)
    _assert_same_world(out, f"{method}, scaled {how}")


@pytest.mark.parametrize("how", ["object", "parent"])
@pytest.mark.parametrize("mode", ["ARAP", "HARMONIC"])
def test_edit_on_a_scaled_object_deforms_as_with_its_scale_applied(blender, mode, how):
    out = blender.run("reliability_space.world_space_edit", mode=mode, how=how)
    _assert_same_world(out, f"{mode}, scaled {how}")


@pytest.mark.parametrize("tool", ["GREEN", "LOGEXP", "MVC", "edit"])
def test_a_scale_changed_after_bind_is_reported(blender, tool):
    out = blender.run("reliability_space.scale_changed_after_bind", tool=tool)
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert "changed since Bind" in out["refused"] and "scale" in out["refused"], out["refused"]
    # The result key keeps the last frame made in the bound world shape, not a wrong one.
    size = bbox(out["before"])
    np.testing.assert_allclose(out["kept"], out["before"], atol=WORLD_TOL * size)
    np.testing.assert_allclose(out["resumed"], out["before"], atol=WORLD_TOL * size)
    assert out["status"] == ""


# ------------------------------------------------------------------ limits (row 4)

FACTOR_LIMIT = 10.0  # ui/settings.py: the hard range of Factor and blend weights is +-10


def test_factor_and_blend_weights_stop_at_their_hard_limits_with_finite_positions(blender):
    out = blender.run("reliability_space.factor_and_weights_at_the_limits")
    assert out["bind"][0] == ["FINISHED"], out["bind"]
    assert out["blend_bind"][0] == ["FINISHED"], out["blend_bind"]
    for what in ("two_key", "blend"):
        kept = [case["kept"] for case in out[what]]
        assert kept == [FACTOR_LIMIT, -FACTOR_LIMIT], (what, kept)
        for case in out[what]:
            assert case["status"] == "", (what, case["status"])
            P = np.array(case["positions"], dtype=np.float64)
            assert np.all(np.isfinite(P)), (what, case["kept"])


def test_cage_strengths_stop_at_their_hard_limit_with_finite_positions(blender):
    out = blender.run("reliability_space.cage_strengths_at_the_limits")
    assert out["bind"][0] == ["FINISHED"], out["bind"]
    assert out["kept"] == [10.0, 10.0, 10.0]
    assert out["status"] == "", out["status"]
    assert np.all(np.isfinite(np.array(out["positions"], dtype=np.float64)))


# What a setting's range may be, per kind: floats and ints shown in the panel have both hard
# limits set (not the type's extremes); factors, weights and strengths are FACTOR sliders
# soft-limited to what the tool means.
INT_EXTREMES = (-2 ** 31, 2 ** 31 - 1)
FACTOR_SETTINGS = {"LOGEXP_PG_morph.factor": (-10.0, 10.0, 0.0, 1.0),
                   "LOGEXP_PG_blend_key.weight": (-10.0, 10.0, 0.0, 1.0),
                   "LOGEXP_PG_cage.rotation_strength": (0.0, 10.0, 0.0, 2.0),
                   "LOGEXP_PG_cage.scale_strength": (0.0, 10.0, 0.0, 2.0),
                   "LOGEXP_PG_cage.stretch_strength": (0.0, 10.0, 0.0, 2.0)}


def test_every_numeric_setting_has_a_range_and_factors_are_sliders(blender):
    props = blender.run("reliability_space.settings_ranges_and_units")["props"]
    assert len(props) >= 15, sorted(props)
    for name, p in props.items():
        if p["hidden"]:  # bind state saved with the file, never typed by a user
            continue
        if p["type"] == "INT":
            assert p["min"] > INT_EXTREMES[0], (name, p)
            if not name.endswith("_index"):  # a list's active row: the list bounds it
                assert p["max"] < INT_EXTREMES[1], (name, p)
        else:
            assert abs(p["min"]) < 1e30 and abs(p["max"]) < 1e30, (name, p)
    for name, (lo, hi, soft_lo, soft_hi) in FACTOR_SETTINGS.items():
        p = props[name]
        assert (p["min"], p["max"], p["soft_min"], p["soft_max"]) == (lo, hi, soft_lo, soft_hi), \
            (name, p)
        assert p["subtype"] == "FACTOR" and p["animatable"], (name, p)
    hidden = {name: p for name, p in props.items() if p["hidden"]}
    assert hidden["LOGEXP_PG_edit_handle.bind_euler"]["unit"] == "ROTATION"


# --------------------------------------------------------------- messages (row 16)

def _refused(case, *phrases):
    ret, msg = case
    assert ret == ["CANCELLED"], (ret, msg)
    for phrase in phrases:
        assert phrase in msg, (phrase, msg)
    assert "np." not in msg and "Singular matrix" not in msg, msg


def test_a_control_scaled_to_zero_is_named_and_told_to_get_a_scale(blender):
    out = blender.run("reliability_space.edit_control_scaled_to_zero")
    _refused(out["before"], 'The control "Ctrl" of handle "Top"', "give it a non-zero scale")
    assert out["bound"][0] == ["FINISHED"], out["bound"]
    assert 'The control "Ctrl" of handle "Top" has a zero scale' in out["after"], out["after"]
    assert "give it a non-zero scale" in out["after"]


def test_an_unwelded_cage_is_told_to_merge_by_distance(blender):
    out = blender.run("reliability_space.unwelded_cage")
    _refused(out["ret"], "not welded", "Merge by Distance")


def test_a_self_intersecting_cage_is_told_it_intersects_itself(blender):
    out = blender.run("reliability_space.self_intersecting_cage")
    _refused(out["ret"], f"encloses none of the {out['points']} points", "intersects itself")


@pytest.mark.parametrize("tool", ["edit", "cage", "morph"])
def test_an_infinite_basis_vertex_is_refused_naming_vertex_and_key(blender, tool):
    out = blender.run("reliability_space.infinite_basis_vertex", tool=tool)
    assert not np.isfinite(out["stored"]) or abs(out["stored"]) > 1e38, out["stored"]
    where = {"edit": 'the mesh "Bar"', "cage": 'the mesh "Ball"',
             "morph": 'the shape key "Basis" of "Bar"'}[tool]
    _refused(out["ret"], f"Vertex 5 of {where} is at an infinite or undefined position")
    if tool == "morph":
        _refused(out["target_ret"], 'Vertex 5 of the shape key "Bend" of "Bar"')
