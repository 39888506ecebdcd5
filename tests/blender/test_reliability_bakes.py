"""Issue 13, rows 8, 11, 14 and 15: names escaped in data paths, bakes that change nothing
when they fail, point caches streamed to disk, cache paths relative to the .blend, and a
command line that checks its arguments before it writes anything.

Scenarios: scenarios/reliability_bakes.py. Positions cross Blender as float32: F32_TOL = 1e-5
of the bar's size covers the rounding (as in test_morph.py).
"""

import numpy as np

from checks import bbox

F32_TOL = 1e-5
PC2_HEADER = 32  # bytes before the first frame
NAMES = ['Say "cheese"', "back\\slash", "tab\there", 'all "three"\\\t']


def test_inbetween_bake_escapes_key_names_in_drivers_and_keyframes(blender):
    for bar in blender.run("reliability_bakes.inbetween_bake_with_names_that_need_escaping",
                           names=NAMES)["bars"]:
        name = bar["name"]
        assert bar["ret"] == ["FINISHED"], (name, bar["msg"])
        assert "Traceback" not in bar["msg"]
        assert bar["bound"] is False and bar["slider"], name
        # 4 keys (t = 0 is the basis itself), each driven by a valid driver whose variable
        # reads the slider, and the slider keyed like the factor (2 keys).
        assert len(bar["valid"]) == 4 and all(bar["valid"]), (name, bar["valid"])
        assert all(bar["targets_resolve"]), name
        assert bar["slider_keys"] == [2], name
        # Played by Blender alone at frame 11: the slider at 0.5, where a baked key is, and
        # the shape the core's at 0.5.
        assert abs(bar["played_slider"] - 0.5) < 1e-6, name
        np.testing.assert_allclose(bar["played"], bar["core"],
                                   atol=F32_TOL * bbox(bar["core"]), err_msg=name)


def test_inbetween_bake_refuses_an_overlong_name_and_changes_nothing(blender):
    out = blender.run("reliability_bakes.inbetween_bake_refuses_an_overlong_name")
    assert out["ret"] == ["CANCELLED"]
    assert "Traceback" not in out["msg"] and "shorter" in out["msg"], out["msg"]
    assert out["after"] == out["before"] and out["bound"] is True


def _check_streamed(out, old):
    assert out["ret"] == ["FINISHED"], out["msg"]
    frame_bytes = 12 * out["points"]
    bake = out["seen"][:8]  # frame_set of frames 1..8; then the user's frame 4 again
    assert [s["frame"] for s in bake] == list(range(1, 9))
    for k, seen in enumerate(bake):
        temp = {n: size for n, size in seen["files"].items() if n != "bar.pc2"}
        # Exactly one temporary file beside the target, holding the k frames made so far.
        assert len(temp) == 1, seen
        assert list(temp.values()) == [PC2_HEADER + k * frame_bytes], (k, seen)
        assert ("bar.pc2" in seen["files"]) == old and seen["old_intact"], seen
    # Done: the cache holds the 8 frames, no temporary file is left, the frame is restored.
    assert out["after"] == {"bar.pc2": PC2_HEADER + 8 * frame_bytes}
    assert out["frames"] == 8 and out["start"] == 1.0
    assert out["frame"] == 4 and out["modifiers"] == ["MESH_CACHE"]


def test_point_cache_bake_streams_frames_to_disk(blender, tmp_path):
    _check_streamed(blender.run("reliability_bakes.point_cache_streams_to_a_temporary_file",
                                folder=str(tmp_path), old=False), old=False)


def test_point_cache_bake_replaces_an_older_cache_only_at_the_end(blender, tmp_path):
    _check_streamed(blender.run("reliability_bakes.point_cache_streams_to_a_temporary_file",
                                folder=str(tmp_path), old=True), old=True)


def test_failed_point_cache_bakes_leave_the_file_as_it_was(blender, tmp_path):
    out = blender.run("reliability_bakes.failed_point_cache_bakes_change_nothing",
                      folder=str(tmp_path))
    mid = out["mid_bake"]
    assert mid["bind"] == ["FINISHED"], mid["bind_msg"]
    assert mid["ret"] == ["CANCELLED"] and mid["msg"] and "Traceback" not in mid["msg"]
    assert mid["after"] == mid["before"] and mid["bound"] is True
    assert mid["old_intact"] and list(mid["files"]) == ["edit.pc2"], mid["files"]
    assert mid["frame"] == 2
    end = out["at_the_end"]
    assert end["ret"] == ["CANCELLED"] and end["msg"] and "Traceback" not in end["msg"]
    assert end["after"] == end["before"] and end["bound"] is True  # no modifier left
    assert end["files"] == [] and end["folder_left"], end["files"]  # no temporary file


def test_relative_cache_paths_are_kept_relative_to_the_blend(blender, tmp_path):
    out = blender.run("reliability_bakes.relative_cache_paths_follow_the_blend",
                      folder=str(tmp_path))
    unsaved = out["unsaved"]
    assert unsaved["ret"] == ["CANCELLED"] and "save the .blend" in unsaved["msg"].lower()
    assert unsaved["bound"] and not unsaved["changed"] and unsaved["written"] == []
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["stored"] == "//caches/bar.pc2"
    assert out["in_project"] == ["bar.pc2"] and out["in_elsewhere"] == []
    assert out["found_after_reopen"]


def test_cli_checks_all_arguments_before_it_writes(blender, tmp_path):
    out = blender.run("reliability_bakes.cli_checks_arguments_before_writing",
                      folder=str(tmp_path))
    for label in ("no_frames", "same_output", "same_output_relative", "missing_cache_folder",
                  "backwards_frames"):
        assert out[label]["rc"] != 0, label
        assert out[label]["input_intact"] and not any(out[label]["written"]), (label,
                                                                               out[label])
    assert out["bind_fails"]["rc"] != 0 and not any(out["bind_fails"]["written"])
    assert out["inbetween_same_output"]["rc"] != 0
    assert out["inbetween_same_output"]["input_intact"]
    over = out["overwrite"]
    assert over["rc"] == 0 and over["replaced"] and over["cache"]
    assert over["modifier"] == "//Bar_morph.pc2"
    assert all(out["help"].values()), out["help"]


def test_point_cache_bake_prints_progress_in_background_runs(blender, tmp_path):
    out = blender.run("reliability_bakes.point_cache_bake_prints_progress",
                      folder=str(tmp_path))
    assert out["ret"] == ["FINISHED"], out["msg"]
    assert out["background"] is True
    # A line every tenth of the 20 frames: frames 2, 4, ..., 20, the last at 100%.
    assert len(out["lines"]) == 10, out["lines"]
    assert "baked frame 2 (2 of 20, 10%)" in out["lines"][0]
    assert "baked frame 20 (20 of 20, 100%)" in out["lines"][-1]
