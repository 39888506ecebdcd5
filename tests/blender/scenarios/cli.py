"""The `logexp` command line's in-between subcommand (test_cli.py)."""

import math

import bpy

from scenarios import addon, scene


def inbetween_subcommand(source, output):
    cli = addon.cli
    obj = scene.make_cube_object("Prop")
    obj.keyframe_insert("rotation_euler", frame=1)
    obj.rotation_euler.z = math.radians(300)
    obj.keyframe_insert("rotation_euler", frame=31)
    scene.save(source)
    scene.reset()

    rc = cli.main(["inbetween", "--input", source, "--object", "Prop",
                   "--frames", "1:31", "--step", "5", "--output", output])
    bpy.ops.wm.open_mainfile(filepath=output)
    prop = bpy.data.objects["Prop"]
    bpy.context.scene.frame_set(16)
    mid = prop.rotation_euler.z
    frames = sorted({kp.co.x for fc in scene.fcurves(prop) for kp in fc.keyframe_points})
    args = ["inbetween", "--input", source, "--object"]
    errors = {
        "missing_object": cli.main(args + ["Nope", "--frames", "1:31", "--output", output]),
        "bad_frames": cli.main(["inbetween", "--object", "Prop", "--frames", "one",
                                "--output", output]),
        "refused": cli.main(args + ["Prop", "--frames", "1:40", "--output", output]),
    }
    return {"rc": rc, "mid": mid, "frames": frames, "errors": errors}
