"""The `logexp` command line: operators/cli.py main(argv), called with argv lists the way
`blender -b file.blend --command logexp ...` calls it (the bpy module has no --command).
Scenarios: scenarios/cli.py."""

import math

import pytest


def test_inbetween_subcommand_writes_keys_and_reports_errors(blender, tmp_path):
    out = blender.run("cli.inbetween_subcommand", source=str(tmp_path / "shot.blend"),
                      output=str(tmp_path / "shot_inbetween.blend"))
    assert out["rc"] == 0
    assert out["frames"] == [1.0, 6.0, 11.0, 16.0, 21.0, 26.0, 31.0]
    assert math.degrees(out["mid"]) == pytest.approx(150.0, abs=1e-3)
    assert out["errors"] == {"missing_object": 1, "bad_frames": 2, "refused": 1}

