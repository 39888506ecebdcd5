"""Poisson editing in Blender: handles driven by control objects, live, animated, baked.

Scenarios: scenarios/edit.py. Positions cross Blender as float32: F32_TOL = 1e-5 of the bar's
size covers the rounding.
"""

import numpy as np
from scipy.spatial import ConvexHull

from checks import assert_moved, bbox

F32_TOL = 1e-5


def section_areas(X, rest):
    """Convex-hull area of every inner cross-section (rest z levels) of the bar."""
    levels = np.unique(np.round(rest[:, 2], 5))[1:-1]
    areas = []
    for z in levels:
        ring = np.abs(rest[:, 2] - z) < 1e-4
        pts = np.asarray(X)[ring]
        # Project on the plane through the section's points (least squares normal).
        centred = pts - pts.mean(axis=0)
        _, _, vt = np.linalg.svd(centred)
        areas.append(ConvexHull(centred @ vt[:2].T).volume)
    return np.array(areas)


def test_twist_keyed_to_a_full_turn_keeps_sections_and_linear_collapses(blender):
    out = blender.run("edit.twist_to_a_full_turn")
    for blend in ("LOGEXP", "LINEAR"):
        assert out[blend]["ret"] == ["FINISHED"], out[blend]["msg"]
    rest = np.array(out["LOGEXP"]["rest"])
    rest_areas = section_areas(rest, rest)
    # Rotation-only target gradients cannot hold the shear a twist needs, so sections shrink
    # with twist rate x radius: on this 20:1 bar about 7% at the full turn (an 8:1 bar loses
    # about 30%); the bound is 10%.
    for f, X in out["LOGEXP"]["frames"].items():
        ratio = section_areas(X, rest) / rest_areas
        assert np.all(np.abs(ratio - 1.0) <= 0.10), (f, ratio.min(), ratio.max())
    # Frame 7 is 180 deg at the top: linear blending of the matrices collapses a section.
    linear = section_areas(out["LINEAR"]["frames"]["7"], rest) / rest_areas
    assert linear.min() < 0.5
    # Frame 13 is a full turn: the middle of the bar has turned half a turn (not zero).
    X13 = np.array(out["LOGEXP"]["frames"]["13"])
    mid = np.abs(rest[:, 2] - np.median(np.unique(np.round(rest[:, 2], 5)))) < 1e-4
    corner = mid & (rest[:, 0] > 0.19) & (rest[:, 1] > 0.19)
    assert np.all(X13[corner, 0] < 0) and np.all(X13[corner, 1] < 0)


def test_live_control_move_matches_the_core_and_lands_handles(blender):
    out = blender.run("edit.live_control_move_matches_core")
    assert out["ret"] == ["FINISHED"], out["msg"]
    live, core, rest = (np.array(out[k]) for k in ("live", "core", "rest"))
    scale = bbox(rest)
    # ARAP mode, live quality: the bound number of iterations, which is not yet converged.
    np.testing.assert_allclose(live, core, atol=F32_TOL * scale)
    assert np.abs(live - np.array(out["final"])).max() > 100 * F32_TOL * scale
    assert out["quality"].startswith("live, 4 iteration")
    T = np.array(out["T"])
    top, anchor = out["top"], out["anchor"]
    np.testing.assert_allclose(live[top], rest[top] @ T[:3, :3].T + T[:3, 3],
                               atol=F32_TOL * scale)
    np.testing.assert_allclose(live[anchor], rest[anchor], atol=F32_TOL * scale)
    assert np.abs(live - rest).max() > 0.5  # it did move


def test_gimbal_lock_euler_equals_quaternion_and_two_handles(blender):
    out = blender.run("edit.gimbal_lock_and_two_handles")
    np.testing.assert_allclose(out["XYZ"], out["QUATERNION"], atol=1e-5)
    # Both are the bar bent by the 90 deg turn of its top (by 1.27 at most), not two equal
    # rest shapes.
    assert_moved(out["XYZ"], out["rest"], 0.5)
    two = out["two"]
    assert two["ret"] == ["FINISHED"], two["msg"]
    np.testing.assert_allclose(two["mid_shift"], np.tile([1.0, 0, 0], (len(two["mid_shift"]), 1)),
                               atol=1e-5)
    # The top turned 60 deg about its control: its corners (0.28 from the axis) moved.
    assert np.abs(np.array(two["top"]) - two["rest_top"]).max() > 0.1


def test_bake_point_cache_and_cli_play_without_the_extension(blender, tmp_path):
    out = blender.run("edit.bake_and_cli_play_without_the_extension",
                      src=str(tmp_path / "edit_src.blend"), out=str(tmp_path / "edit.blend"))
    assert out["rc"] == 0 and out["bad"] == 1
    assert out["mods"] == ["MESH_CACHE"]
    for f in ("1", "5", "9"):
        np.testing.assert_allclose(out["played"][f], out["final"][f], atol=1e-5)
    # Played and final quality agree on a top turned by 135 deg (frame 5) and 270 deg
    # (frame 9): its corners, 0.28 from the axis, moved by 0.48.
    for f in ("5", "9"):
        assert_moved(out["final"][f], out["rest"], 0.2)


def test_refusals_and_warnings(blender):
    out = blender.run("edit.refusals_and_warnings")
    for name, phrase in (("single_no_anchor", "anchor"), ("overlap", "overlap"),
                         ("empty", "empty"), ("missing_group", 'no vertex group "Nope"'),
                         ("no_control", "no control object")):
        ret, msg = out[name]
        assert ret == ["CANCELLED"], name
        assert phrase in msg.lower() or phrase in msg, (name, msg)
    assert "share 3 vert" in out["overlap"][1]  # says how many vertices overlap
    assert out["unchanged"]
    assert out["bound"][0] == ["FINISHED"]
    assert "was deleted" in out["deleted_status"]
    assert out["island"]["ret"] == ["FINISHED"]
    assert any("island" in note.lower() for note in out["island"]["notes"])
    assert "press Bind again" in out["topology_status"]


def test_rendering_an_animation_with_a_live_edit(blender, tmp_path):
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run("edit.render_live_edit", out=str(out_dir))
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert out["lock"] is True
    # The top cap (flat in xy at rest) turned 90 deg about x with its control: now flat in xz.
    spread = np.array(out["spread"])
    assert spread[2] > 0.35 and spread[1] < 0.05


def test_default_cache_files_are_per_object(blender, tmp_path):
    """Two bars baked with the default cache path get a file each and play their own motion."""
    out = blender.run("edit.default_cache_files_per_object", path=str(tmp_path / "two.blend"))
    assert out["files"] == ["Bar0_edit.pc2", "Bar1_edit.pc2"]
    for name in ("Bar0", "Bar1"):
        np.testing.assert_allclose(out["baked"][name], out["live"][name], atol=1e-5)
        # A quarter turn of the top bends each bar (by 1.23 at most).
        assert_moved(out["live"][name], out["rest"][name], 0.5)
    assert out["keys"] == [True, True]  # the Basis the edit had to add is gone again


def test_arap_bake_and_apply_use_final_quality(blender, tmp_path):
    out = blender.run("edit.arap_bake_and_apply_use_final_quality",
                      path=str(tmp_path / "arap.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["bake"][0] == ["FINISHED"], out["bake"][1]
    assert out["apply"][0] == ["FINISHED"], out["apply"][1]
    rest = np.array(out["rest"])
    scale = bbox(rest)
    live, final = np.array(out["live"]), np.array(out["final"])
    np.testing.assert_allclose(live, np.array(out["live_core"]), atol=F32_TOL * scale)
    assert out["live_quality"].startswith("live")
    # The pulled top (1.5 sideways, 0.5 down) moves the converged result visibly away from
    # the live one, so the two comparisons below tell the qualities apart.
    assert np.abs(live - final).max() > 100 * F32_TOL * scale
    np.testing.assert_allclose(np.array(out["baked"]), final, atol=F32_TOL * scale)
    np.testing.assert_allclose(np.array(out["applied"]), final, atol=F32_TOL * scale)
