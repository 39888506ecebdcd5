"""Command line: ``blender -b file.blend --command logexp <subcommand> ...``.

Registered with ``bpy.utils.register_cli_command``; ``main(argv)`` is the whole command and
returns 0 on success, so scripts and tests can call it with an argv list.
"""

import argparse
import sys

import bpy

from . import bridge

COMMAND = "logexp"
_handle = None


def _frame_range(text):
    try:
        start, end = (int(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected START:END, e.g. 1:48, got {text!r}")
    return start, end


def build_parser():
    parser = argparse.ArgumentParser(
        prog="blender -b FILE.blend --command logexp",
        description="LogExp Deform from the command line.")
    sub = parser.add_subparsers(dest="subcommand", required=True)
    p = sub.add_parser("inbetween", help="key in-betweens along screw / log-exp paths")
    p.add_argument("--input", help="blend file to open first (default: the one already open)")
    p.add_argument("--object", required=True, help="object to key")
    p.add_argument("--bone", action="append", default=[],
                   help="pose bone of the object to key instead (repeatable)")
    p.add_argument("--frames", required=True, type=_frame_range,
                   help="the two keyed frames, START:END")
    p.add_argument("--step", type=int, default=2, help="key every STEP frames (default 2)")
    p.add_argument("--method", choices=("screw", "logexp"), default="screw")
    p.add_argument("--timing", choices=("linear", "ease"), default="linear")
    p.add_argument("--output", required=True, help="blend file to write")
    return parser


def _fail(message):
    print(f"logexp: error: {message}", file=sys.stderr)
    return 1


def _run_inbetween(args):
    obj = bpy.data.objects.get(args.object)
    if obj is None:
        return _fail(f"no object named {args.object!r} in {bpy.data.filepath or 'the file'}")
    view_layer = bpy.context.view_layer
    if obj.name not in view_layer.objects:
        return _fail(f"object {args.object!r} is not in the view layer")
    for other in view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj
    override = {"selected_objects": [obj], "active_object": obj, "object": obj}
    if args.bone:
        if obj.type != "ARMATURE":
            return _fail(f"--bone needs an armature, {args.object!r} is a {obj.type.lower()}")
        missing = [b for b in args.bone if b not in obj.pose.bones]
        if missing:
            return _fail(f"armature {args.object!r} has no bone {missing[0]!r}")
        with bpy.context.temp_override(**override):
            bpy.ops.object.mode_set(mode="POSE")
        for pb in obj.pose.bones:
            bridge.select_pose_bone(pb, pb.name in args.bone)
        override["selected_pose_bones"] = [obj.pose.bones[b] for b in args.bone]
    with bpy.context.temp_override(**override):
        if args.bone and bpy.context.mode != "POSE":
            return _fail("could not enter Pose Mode")
        try:
            result = bpy.ops.logexp.inbetween(
                frame_start=args.frames[0], frame_end=args.frames[1], step=args.step,
                method=args.method.upper(), timing=args.timing.upper())
        except RuntimeError as err:  # bpy.ops raises the operator's error report
            return _fail(str(err).removeprefix("Error: ").strip())
        finally:
            if args.bone:
                bpy.ops.object.mode_set(mode="OBJECT")
    if result != {"FINISHED"}:
        return _fail("in-betweens were not inserted")
    bpy.ops.wm.save_as_mainfile(filepath=args.output, copy=True)
    print(f"logexp: wrote {args.output}")
    return 0


def main(argv):
    """Run one subcommand; ``argv`` excludes the program and command name. Returns 0 on
    success, 1 on a reported error, 2 on bad arguments."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exit_:
        return int(exit_.code or 0) if exit_.code not in (None, 0) else 0
    if getattr(args, "input", None):
        try:
            bpy.ops.wm.open_mainfile(filepath=args.input)
        except RuntimeError as err:
            return _fail(f"cannot open {args.input}: {err}")
    if args.subcommand == "inbetween":
        return _run_inbetween(args)
    return _fail(f"unknown subcommand {args.subcommand!r}")


def register():
    global _handle
    _handle = bpy.utils.register_cli_command(COMMAND, main)


def unregister():
    global _handle
    if _handle is not None:
        bpy.utils.unregister_cli_command(_handle)
        _handle = None
