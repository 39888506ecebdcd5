"""The `logexp` command line: operators/cli.py main(argv), called with argv lists the way
`blender -b file.blend --command logexp ...` calls it (the bpy module has no --command)."""

import math


def test_inbetween_subcommand_writes_keys_and_reports_errors(blender, tmp_path):
    source = str(tmp_path / "shot.blend")
    output = str(tmp_path / "shot_inbetween.blend")
    code = """
import math
cli = __import__(ADDON_MODULE + ".operators.cli", fromlist=["cli"])
obj = make_cube_object("Prop")
obj.keyframe_insert("rotation_euler", frame=1)
obj.rotation_euler.z = math.radians(300); obj.keyframe_insert("rotation_euler", frame=31)
bpy.ops.wm.save_as_mainfile(filepath=params["source"])
bpy.ops.wm.read_homefile(use_empty=True)

rc = cli.main(["inbetween", "--input", params["source"], "--object", "Prop",
               "--frames", "1:31", "--step", "5", "--output", params["output"]])
bpy.ops.wm.open_mainfile(filepath=params["output"])
prop = bpy.data.objects["Prop"]
bpy.context.scene.frame_set(16)
mid = prop.rotation_euler.z
from bpy_extras import anim_utils
ad = prop.animation_data
bag = anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)
frames = sorted({kp.co.x for fc in bag.fcurves for kp in fc.keyframe_points})
errors = {
    "missing_object": cli.main(["inbetween", "--input", params["source"], "--object", "Nope",
                                "--frames", "1:31", "--output", params["output"]]),
    "bad_frames": cli.main(["inbetween", "--object", "Prop", "--frames", "one",
                            "--output", params["output"]]),
    "refused": cli.main(["inbetween", "--input", params["source"], "--object", "Prop",
                         "--frames", "1:40", "--output", params["output"]]),
}
result = {"rc": rc, "mid": mid, "frames": frames, "errors": errors}
"""
    out = blender.run(code, source=source, output=output)
    assert out["rc"] == 0
    assert out["frames"] == [1.0, 6.0, 11.0, 16.0, 21.0, 26.0, 31.0]
    assert math.degrees(out["mid"]) == pytest_approx(150.0)
    assert out["errors"] == {"missing_object": 1, "bad_frames": 2, "refused": 1}


def pytest_approx(value, tol=1e-3):
    import pytest

    return pytest.approx(value, abs=tol)
