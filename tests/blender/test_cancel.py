"""Esc stops long binds and bakes and leaves the file as it was (issue 14 row 4).

Scenarios: scenarios/cancel.py. Each operator is cancelled at every one of its progress steps
in turn (a fresh copy of the file each time), as Esc does it (``job.cancel()``); after each:
the operator returned CANCELLED with a "cancelled" warning, and the object's shape keys (with
their coordinates), vertices, modifiers, properties, f-curves, the three tools' settings (no
binding left, or the earlier one kept), the scene frame and the files beside the .blend
(no partial .pc2, an earlier cache intact) are exactly as before. A run with the cancel
requested after the last step finishes, so every step was covered.
"""

import numpy as np
import pytest


def _check_runs(out, min_cancelled=1):
    runs = out["runs"]
    cancelled, last = runs[:-1], runs[-1]
    assert len(cancelled) >= min_cancelled, runs
    for run in cancelled:
        assert run["ret"] == ["CANCELLED"], run
        assert run["cancelled_report"], run
        assert run["unchanged"], (run["step"], run["diff"])
    assert last["ret"] == ["FINISHED"], last  # cancel requested after the last step
    assert len(last["steps"]) == len(cancelled), last


CASES = [
    ("morph_bind", 1),
    ("morph_rebind", 1),
    ("cage_bind", 3),  # the core's chunks report progress too: cancelled inside the core
    ("edit_bind", 1),
    ("morph_bake_inbetweens", 3),
    ("morph_bake_point_cache", 5),
    ("cage_bake", 4),
    ("edit_bake", 3),
]


@pytest.mark.parametrize("name,min_cancelled", CASES, ids=[c[0] for c in CASES])
def test_cancel_at_every_step_changes_nothing(blender, tmp_path, name, min_cancelled):
    out = blender.run("cancel.case", name=name, path=str(tmp_path / "shot.blend"))
    _check_runs(out, min_cancelled)


def test_cancel_running_is_what_esc_calls(blender, tmp_path):
    out = blender.run("cancel.cancel_running_is_esc", path=str(tmp_path / "shot.blend"))
    assert out["idle"] is False  # nothing to cancel outside an operator
    assert out["ret"] == ["CANCELLED"] and out["report"] and out["unchanged"], out


def test_invoke_without_a_window_runs_at_once_with_progress_lines(blender, tmp_path):
    out = blender.run("cancel.invoke_without_a_window", path=str(tmp_path / "shot.blend"))
    assert out["background"] is True
    assert out["bind"] == ["FINISHED"] and out["bake"] == ["FINISHED"], out
    assert out["cache"] is True
    assert out["lines"][0] == 'LogExp Deform: Bind Morph "Bar" 0%', out["lines"]
    assert out["lines"][-1] == 'LogExp Deform: Bind Morph "Bar" 100%', out["lines"]


def test_stepwise_run_with_the_core_on_a_worker_thread_equals_a_run_at_once(blender, tmp_path):
    out = blender.run("cancel.stepwise_bind_on_a_worker", path=str(tmp_path / "shot.blend"),
                      cancel=False)
    assert out["outcome"] == "finished" and out["worker"], out
    assert out["rest_cages_set"] == 1
    # The same numpy work on another thread: the same binding, to rounding.
    np.testing.assert_allclose(out["stepwise"], out["whole"], rtol=0, atol=1e-12)


def test_esc_while_the_core_runs_on_the_worker_stops_the_job(blender, tmp_path):
    out = blender.run("cancel.stepwise_bind_on_a_worker", path=str(tmp_path / "shot.blend"),
                      cancel=True)
    assert out["outcome"] == "test cancelled: nothing was changed", out
    assert out["worker"] is True
    assert out["rest_cages_set"] == 0  # the runtime kept nothing of the cancelled build
    assert out["bound"] is False


def test_bind_in_the_interface_makes_the_path_table_and_esc_stops_it(blender, tmp_path):
    """In the interface a morph's Bind also makes the path table its viewport frames read
    (core.morph.MorphPlan.tabulate), each snapshot a progress step; Esc during it cancels the
    whole Bind and changes nothing. (Headless, the table waits for the first viewport frame.)"""
    out = blender.run("cancel.morph_bind_in_the_interface", path=str(tmp_path / "shot.blend"))
    done, stopped = out["finished"], out["cancelled"]
    assert done["ret"] == ["FINISHED"] and done["tabulated"] and done["table"], done
    assert done["table_steps"] >= 30  # one progress step per snapshot (33 or more)
    assert stopped["ret"] == ["CANCELLED"] and stopped["cancelled_report"], stopped
    assert stopped["unchanged"] and 0 < stopped["table_steps"] < done["table_steps"], stopped
