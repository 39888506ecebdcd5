"""Cage deformation in Blender: bind, live cage edits (object, Edit Mode, animation), bakes.

Scenarios: scenarios/cage.py. Positions cross Blender as float32; F32_TOL = 1e-5 of the mesh
size covers the rounding.
"""

import numpy as np
import pytest

from checks import assert_moved, assert_refused, bbox

F32_TOL = 1e-5

try:  # as on a platform without the libigl wheel when LOGEXP_WITHOUT=libigl
    import igl  # noqa: F401
    HAS_LIBIGL = True
except ImportError:
    HAS_LIBIGL = False
needs_libigl = pytest.mark.skipif(not HAS_LIBIGL, reason="Make Cage needs libigl; without it "
                                  "test_make_cage_without_libigl_says_so runs instead")


@pytest.mark.parametrize("method", ["MVC", "GREEN", "LOGEXP"])
def test_unchanged_cage_keeps_the_mesh_and_a_moved_vertex_matches_the_core(blender, method):
    out = blender.run("cage.moved_vertex_matches_core", method=method)
    assert out["ret"] == ["FINISHED"], out["msg"]
    rest = np.array(out["rest"])
    size = bbox(rest)
    np.testing.assert_allclose(out["unchanged"], rest, atol=F32_TOL * size)
    np.testing.assert_allclose(out["moved"], out["core"], atol=F32_TOL * size)
    assert np.abs(np.array(out["moved"]) - rest).max() > 1e-3


def test_edit_mode_object_motion_and_animation_drive_the_mesh(blender, tmp_path):
    out = blender.run("cage.edit_mode_motion_and_animation", path=str(tmp_path / "cage.blend"))
    rest = np.array(out["rest"])
    edit_mode = np.array(out["edit_mode"])
    right = rest[:, 0] > 0.3
    assert edit_mode[right, 0].mean() > rest[right, 0].mean() + 0.05  # the mesh followed
    # Leaving Edit Mode keeps the cage edit; moving the cage object then carries that shape.
    np.testing.assert_allclose(out["moved"], edit_mode + [0, 0, 1.0], atol=1e-4)
    live5 = np.array(out["live"]["5"])
    assert np.ptp(live5[:, 2]) < 0.8 * np.ptp(rest[:, 2])  # squashed with the cage
    assert out["ret"] == ["FINISHED"], out["msg"]
    for f in ("1", "3", "5"):
        np.testing.assert_allclose(out["baked"][f], out["live"][f], atol=1e-5)
    # The bake is compared with the live cage: the squash must have moved the baked frames
    # from frame 1 (the poles by 0.15 at frame 3 and 0.3 at frame 5).
    assert_moved(out["baked"]["3"], out["baked"]["1"], 0.1)
    assert_moved(out["baked"]["5"], out["baked"]["1"], 0.2)


def test_logexp_strength_zero_on_a_region_changes_that_region(blender):
    out = blender.run("cage.strength_zero_holds_a_region")
    assert out["ret"] == ["FINISHED"], out["msg"]
    rest, full, held = (np.array(out[k]) for k in ("rest", "full", "held"))
    top = rest[:, 2] > 0.4
    width = lambda X, m: np.ptp(X[m, 0])  # noqa: E731
    assert width(full, top) > 1.2 * width(rest, top)  # stretched with the cage
    assert width(held, top) < width(full, top) - 0.05  # strength 0 holds the top back


def test_cli_cage_and_refusals(blender, tmp_path):
    out = blender.run("cage.cli_and_refusals", src=str(tmp_path / "src.blend"),
                      out=str(tmp_path / "out.blend"))
    assert out["rc"] == 0 and out["bad_rc"] == 1
    assert out["mods"] == ["MESH_CACHE"]
    assert out["end_shift"] == pytest.approx(1.0, abs=1e-3)
    assert_refused(out["no_cage"], "Choose a cage")
    assert_refused(out["open"], "boundary edge")
    assert out["untouched"]
    assert_refused(out["outside"], "encloses none")
    assert out["bound"][0] == ["FINISHED"], out["bound"][1]
    assert "Bind again" in out["cage_topology"]
    assert "deleted" in out["deleted"]


def test_rendering_an_animated_cage_and_the_same_object_refusal(blender, tmp_path):
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run("cage.render_animated_cage", out=str(out_dir))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    assert out["lifted"] == pytest.approx(1.0, abs=1e-3)  # the mesh rode up with its cage
    assert_refused(out["same"], "same object")


def test_logexp_bake_is_the_same_from_any_frame_and_group_weights_count(blender, tmp_path):
    """A cage spun 0 -> 360 deg with rotation strength 0.5 turns the mesh 90 deg at frame 13
    and 180 deg at frame 25 when played; baking while sitting on the last frame gives the
    same (the rotation tracking restarts). Editing a region group's weights re-evaluates."""
    out = blender.run("cage.spin_bake_from_any_frame_and_group_weights",
                      path=str(tmp_path / "spin.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["bake"][0] == ["FINISHED"], out["bake"][1]
    assert out["played"]["13"] == pytest.approx(90.0, abs=2.0)
    assert abs(abs(out["played"]["25"]) - 180.0) < 2.0
    assert out["baked"]["13"] == pytest.approx(out["played"]["13"], abs=1e-3)
    assert out["baked"]["25"] == pytest.approx(out["played"]["25"], abs=1e-3)
    assert out["moved_by_weights"] > 1e-3


@needs_libigl
@pytest.mark.parametrize("method", ["MVC", "LOGEXP"])
def test_make_cage_encloses_the_mesh_and_bind_follows_it(blender, method):
    out = blender.run("cage.make_cage_then_bind", method=method)
    assert out["made"][0] == ["FINISHED"], out["made"]
    assert out["new_objects"] == ["Monkey Cage"] and out["cage"] == "Monkey Cage"
    assert "press Bind" in out["printed"]
    assert out["display"] == "WIRE" and out["same_matrix"]
    assert out["active"] == "Monkey"  # Bind can follow at once
    assert 0.9 * 150 <= out["n_faces"] <= 150
    assert out["outside"] == 0  # every vertex inside (mean value inside test)
    assert out["bound"][0] == ["FINISHED"], out["bound"]
    assert not any("outside" in note for note in out["notes"])
    rest = np.array(out["rest"])
    size = bbox(rest)
    np.testing.assert_allclose(out["unchanged"], rest, atol=F32_TOL * size)
    # Stretching the cage object is an affine map of the cage: both methods reproduce it.
    np.testing.assert_allclose(out["stretched"], out["expected"], atol=F32_TOL * size)
    assert_moved(out["stretched"], rest, 0.1)


def test_make_cage_refusals_report_and_change_nothing(blender):
    out = blender.run("cage.make_cage_refusals")
    assert_refused(out["bound"], "Unbind it before making a new cage")
    assert out["bound_kept"]
    assert_refused(out["empty"], "no vertices")
    assert out["empty_cage"]
    assert_refused(out["edit_mode"], "Edit Mode")
    assert out["unchanged_objects"]


@pytest.mark.parametrize("method, words", [("MVC", "mean value coordinates extrapolate"),
                                           ("GREEN", "Green coordinates continue"),
                                           ("LOGEXP", "log-exp blends the face maps")])
def test_bind_reports_how_many_points_are_outside_and_what_happens(blender, method, words):
    out = blender.run("cage.bind_reports_outside_points", method=method)
    assert out["ret"][0] == ["FINISHED"], out["ret"]
    n_out = out["core_outside"]
    assert 0 < n_out < out["n"]
    line = f"{n_out} of {out['n']} point(s) lie outside the cage"
    warnings = [ln for ln in out["printed"].splitlines() if line in ln]
    assert len(warnings) == 1 and words in warnings[0], out["printed"]
    assert "Make Cage" in warnings[0]
    assert any(line in note for note in out["notes"])  # the panel shows it too


@needs_libigl
def test_make_cage_on_100k_vertices_through_the_operator(blender):
    """Make Cage on a dense mesh through the operator (its speed, measured 1.5-2.5 s on a
    loaded machine against the 5 s goal, is a benchmark figure, not a test)."""
    out = blender.run("cage.make_cage_on_a_dense_mesh")
    assert out["ret"] == [["FINISHED"], ""], out["ret"]
    assert out["n"] >= 100_000
    assert out["clearance"] > 0 and out["n_faces"] <= 200


@pytest.mark.skipif(HAS_LIBIGL, reason="runs where libigl is missing (LOGEXP_WITHOUT=libigl)")
def test_make_cage_without_libigl_says_so(blender):
    out = blender.run("cage.make_cage_without_libigl")
    assert out["made"][0] == ["CANCELLED"], out["made"]
    assert "needs libigl" in out["made"][1] + out["printed"], out
    assert out["same_objects"] and out["cage"] is None
