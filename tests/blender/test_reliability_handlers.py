"""The live handlers after a rename, after a reload and in big files (issue 13, rows 12-13).

Scenarios: scenarios/reliability_handlers.py. Positions are compared to F32_TOL of the
object's size (Blender keeps them as float32). Nothing here is timed: the cost of a frame
change with many unbound objects is a figure of `scripts/bench` (bench_handlers_blender).
"""

import numpy as np
import pytest

from checks import bbox

F32_TOL = 1e-5
UNBOUND = 20000


@pytest.mark.parametrize("tool", ["morph", "edit", "cage"])
def test_renaming_a_bound_object_keeps_its_plan(blender, tool):
    out = blender.run("reliability_handlers.rename_keeps_the_plan", tool=tool)
    assert out["same_plan"], f"renaming the bound object re-bound the {tool}"
    before, after = out["builds"]
    assert before == after, f"{after - before} plan(s) built after the rename"
    assert out["status"] == "", out["status"]
    np.testing.assert_allclose(out["live"], out["own"], atol=F32_TOL * bbox(out["own"]))


def test_reopening_a_file_says_it_rebinds_and_gives_the_same_result(blender, tmp_path):
    path = str(tmp_path / "bound.blend")
    saved = blender.run("reliability_handlers.save_bound_morph", path=path)
    out = blender.run("reliability_handlers.reload_reports_the_rebind", path=path)
    lines = [line for line in out["printed"].splitlines() if "re-binding" in line]
    assert lines == [lines[0]] and lines[0].startswith(
        'LogExp Deform: re-binding morph of "Bar" ... done in '), out["printed"]
    assert lines[0].endswith(" s")
    assert out["builds"] == 1
    np.testing.assert_allclose(out["after"], saved["before"],
                               atol=F32_TOL * bbox(saved["before"]))


def test_unbound_objects_install_no_frame_handler_and_cause_no_scan(blender):
    out = blender.run("reliability_handlers.unbound_objects_cost_no_scan", count=UNBOUND,
                      timeout=600)
    # Nothing bound: no frame handler at all; frames and updates scan nothing.
    assert out["unbound"]["frame"] == [], out["unbound"]
    first, after_frames, after_copy = out["scans"]
    assert first is not None and after_frames == first, out["scans"]
    # Bound: the handler is there and drives the object, and a duplicate of it.
    assert out["bound"]["frame"] == ["on_frame_change"]
    scale = bbox(out["bound"]["own"])
    np.testing.assert_allclose(out["bound"]["live"], out["bound"]["own"], atol=F32_TOL * scale)
    copy = out["copy"]
    np.testing.assert_allclose(copy["live"], copy["own"], atol=F32_TOL * scale)
    assert after_copy == first  # the duplicate came in through the update, not a scan
    # Unbound again: the frame handler is gone.
    assert out["unbound_again"]["frame"] == []


def test_enabling_the_extension_in_a_big_file_installs_no_frame_handler(blender):
    out = blender.run("reliability_handlers.enabling_with_unbound_objects", count=2000)
    assert out["enabled"] == [] and out["after_frames"] == [], out
    assert out["depsgraph"] == ["on_depsgraph_update"]  # it stays, to see bound objects come
