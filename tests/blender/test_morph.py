"""The shape-key morph in Blender: live frames, reload, both bakes, N-way, CLI, refusals.

Scenarios: scenarios/morph.py. Blender stores positions as float32, so positions read back
from an evaluated mesh agree with the float64 core to about 1e-7 of the coordinates;
F32_TOL = 1e-5 (relative to the bounding box of a 4-unit bar) leaves room for that.
"""

import numpy as np

from checks import assert_moved, assert_refused, bbox

F32_TOL = 1e-5


def test_live_frames_match_core_and_resume_after_reload(blender, tmp_path):
    path = str(tmp_path / "live.blend")
    first = blender.run("morph.live_frames_match_core", path=path)
    assert first["ret"] == ["FINISHED"], first["msg"]
    assert 0.0 < first["factor"] < 1.0  # an interpolated factor, not a key's value
    scale = bbox(first["core"])
    np.testing.assert_allclose(first["live"], first["core"], atol=F32_TOL * scale)
    # The morph is not the linear blend (else this test could not tell them apart).
    assert np.abs(np.array(first["core"]) - first["linear"]).max() > 0.05 * scale
    assert first["lock"] is True

    second = blender.run("morph.live_frame_after_reload", path=path)
    assert second["factor"] == first["factor"]
    np.testing.assert_allclose(second["live"], first["core"], atol=F32_TOL * scale)


def test_inbetween_bake_plays_through_drivers_without_the_extension(blender):
    out = blender.run("morph.inbetween_bake_plays_through_drivers")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["enabled"] is False  # played by Blender alone
    assert out["simple"] and all(out["simple"])  # no Python needed on a render farm
    assert "LogExp Morph" not in out["names"]  # the live result key is gone
    for check in out["checks"]:
        scale = bbox(check["core"])
        np.testing.assert_allclose(check["blender"], check["core"], atol=F32_TOL * scale,
                                   err_msg=f"t = {check['t']}")


def test_point_cache_bake_plays_every_frame_without_the_extension(blender, tmp_path):
    out = blender.run("morph.point_cache_bake_plays_every_frame",
                      path=str(tmp_path / "cache.blend"))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["file"] and out["modifiers"] == ["MESH_CACHE"]
    for frame in out["frames"]:
        scale = bbox(frame["core"])
        np.testing.assert_allclose(frame["blender"], frame["core"], atol=F32_TOL * scale,
                                   err_msg=f"frame {frame['frame']}")
    # The .pc2 file itself holds the core's frames 1..10 (read back with core.pointcache).
    cache = np.array(out["cache"])
    assert out["cache_start"] == 1.0 and cache.shape[0] == 10
    core = np.array([frame["core"] for frame in out["frames"]])
    np.testing.assert_allclose(cache, core, atol=F32_TOL * bbox(core[-1]))
    assert_moved(cache[-1], out["rest"], 1.0)  # the last frame is bent (by 3.4)


def test_nway_weights_are_keyframable_and_match_the_core(blender):
    out = blender.run("morph.nway_weights_are_keyframable")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert 0.0 < out["w"][0] < 1.0
    scale = bbox(out["core"])
    np.testing.assert_allclose(out["live"], out["core"], atol=F32_TOL * scale)
    np.testing.assert_allclose(out["full"], out["core_full"], atol=F32_TOL * scale)


def test_rendering_an_animation_with_a_live_morph(blender, tmp_path):
    out_dir = tmp_path / "render"
    out_dir.mkdir()
    out = blender.run("morph.render_live_morph", out=str(out_dir))
    assert out["files"] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    np.testing.assert_allclose(out["end"], out["target"], atol=F32_TOL * bbox(out["target"]))


def test_viewport_frames_read_the_path_table_and_renders_solve(blender):
    """Issue 15's live frame: a viewport frame reads the morph's path table
    (core.morph.MorphPlan.tabulate), the solved frame to within 1e-6 of the size (the core's
    test_morph_table.py holds that bound); a render of that frame solves it again."""
    out = blender.run("morph.viewport_frames_read_the_path_table")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["tabulated_at_bind"] is True and out["usable"]
    assert 0.0 < out["factor"] < 1.0
    assert out["calls"]["preview"] == 1  # the viewport frame was read from the table
    np.testing.assert_array_equal(out["key"], out["read"])  # the key holds the table's frame
    scale = bbox(out["core"])
    np.testing.assert_allclose(out["key"], out["core"], atol=1e-6 * scale)
    assert out["calls"]["evaluate"] >= 1  # the render solved the frame
    # The panel says where the viewport's frames come from.
    assert out["playback"] == (f"Viewport: read from {out['intervals'] + 1} solved factors; "
                               "renders solve")


def test_show_distortion_paints_stretched_faces(blender):
    out = blender.run("morph.show_distortion_paints_stretched_faces")
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["domain"] == "CORNER" and out["active"] == "LogExp Distortion"
    red, z = np.array(out["red"]), np.array(out["z"])
    # Corners in the stretched upper half are redder than those of the untouched lower half.
    assert red[z > 0.5].mean() > 0.5 > red[z < -0.5].mean()


def test_risky_pair_is_reported_and_shown(blender):
    out = blender.run("morph.risky_pair_is_reported_and_shown")
    bind_ret, bind_msg = out["bind"]
    assert bind_ret == ["FINISHED"] and "past 180" in bind_msg, bind_msg
    assert out["ret"] == ["FINISHED"]
    yellow, z = np.array(out["yellow"]), np.array(out["z"])
    # The twist passes 180 degrees two thirds of the way up: the top is painted, the side
    # of the bottom quarter (under 70 degrees) is not (the fan-split caps hold slivers).
    side = (z > -1.9) & (z < -1.0)
    assert yellow[z > 1.5].mean() > 0.9 and side.any() and not yellow[side].any()


def test_cli_morph_bakes_both_ways(blender, tmp_path):
    # The N-way bake writes its default cache (next to its output) in a folder of its own,
    # so it does not overwrite the two-key bake's.
    (tmp_path / "nway").mkdir()
    out = blender.run("morph.cli_morph_bakes", src=str(tmp_path / "src.blend"),
                      out_cache=str(tmp_path / "cache.blend"), out_inb=str(tmp_path / "inb.blend"),
                      out_nway=str(tmp_path / "nway" / "nway.blend"),
                      out_bad=str(tmp_path / "bad.blend"))
    assert out["rc"] == [0, 0, 0, 1]
    assert all(out["outputs"])
    assert out["tables"] == 0  # the bake solved its frames: no path table was made first
    scale = bbox(out["core_half"])
    np.testing.assert_allclose(out["cache_mid"], out["core_f3"], atol=F32_TOL * scale)
    np.testing.assert_allclose(out["inb_mid"], out["core_half"], atol=F32_TOL * scale)
    # The N-way bake's .pc2, read back: frames 1 and 2, both the core's blend at weight 0.5.
    nway = np.array(out["nway_cache"])
    assert out["nway_start"] == 1.0 and nway.shape[0] == 2
    for frame in nway:
        np.testing.assert_allclose(frame, out["nway_core"], atol=F32_TOL * scale)
    # Half of the 150 deg bend moves the bar's free end by 2.3: not the rest shape.
    assert_moved(nway[0], out["rest"], 1.0)


def test_refusals_report_and_change_nothing(blender, tmp_path):
    out = blender.run("morph.refusals_change_nothing", library=str(tmp_path / "lib.blend"))
    for name, phrase in (("missing", 'no shape key "Nope"'), ("same", "same shape key"),
                         ("unset", "Choose a target")):
        assert_refused(out[name], phrase, name)
        assert out[name]["keys"] == out["before"] and not out[name]["bound"], name
    assert_refused(out["no_keys"], "needs at least two shape keys")
    assert out["non_mesh_poll"] is False and out["edit_poll"] is False
    assert out["zero_area"]["ret"] == ["FINISHED"]
    assert out["zero_area"]["finite"]
    # The cylinder's subdivided caps already hold collinear (zero-area) triangles; the
    # collapsed polygon adds to them (and Bind counts the slivers around it). Rebinding keeps
    # a single result key.
    notes = out["zero_area"]["notes"]
    assert any("zero-area face(s) were left out" in n for n in notes), notes
    assert out["zero_area"]["again"] == notes
    assert out["zero_area"]["keys"].count("LogExp Morph") == 1
    assert_refused(out["topology"], "changed since Bind")
    assert "press Bind again" in out["topology"]["status"]
    assert_refused(out["linked"], "linked from a library")


def test_path_constraint_follows_a_curve_object(blender):
    """A vertex group constrained to a poly curve that runs from its source to its target
    position follows the curve (by arc length) at every factor."""
    out = blender.run("morph.path_constraint_follows_a_curve")
    assert out["ret"] == ["FINISHED"], out["msg"]
    P = np.array(out["polyline"])
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0], np.cumsum(seg)]) / seg.sum()
    for t, pos in out["got"].items():
        expected = [np.interp(float(t), s, P[:, d]) for d in range(3)]
        np.testing.assert_allclose(pos, expected, atol=1e-5)


def test_bind_reports_the_solver_in_use(blender):
    """Users on a platform without cholespy learn from Bind why frames are slower."""
    import os

    out = blender.run("morph.bind_reports_solver")
    assert out["ret"] == ["FINISHED"], out["msg"]
    missing = "cholespy" in os.environ.get("LOGEXP_WITHOUT", "")
    assert out["backend"] == ("superlu" if missing else "cholesky")
    expected = "solver: SuperLU" if missing else "solver: Cholesky"
    reported = [line for line in out["printed"].splitlines() if "Bound" in line]
    assert reported and expected in reported[0], out["printed"]
    assert ("cholespy is not installed" in reported[0]) == missing


def test_render_farm_chunks_join_to_the_one_run_bake(blender, tmp_path):
    """README "Render farm": each farm node bakes its own frame range; the chunks' caches,
    joined in frame order, are the one-run bake bit for bit (every frame is solved from the
    bound plan alone, never from the frame before)."""
    out = blender.run("morph.render_farm_chunks", src=str(tmp_path / "shot.blend"),
                      folder=str(tmp_path))
    assert out["rc"] == [0, 0, 0]
    c = out["caches"]
    assert [c[k]["start"] for k in ("whole", "first", "second")] == [1.0, 1.0, 13.0]
    whole = np.array(c["whole"]["frames"])
    joined = np.concatenate([np.array(c["first"]["frames"]), np.array(c["second"]["frames"])])
    assert whole.shape[0] == 24
    assert np.array_equal(joined, whole)
    assert np.abs(whole[-1] - whole[0]).max() > 0.5, "the morph must move between the ends"
