"""Command line: ``blender -b file.blend --command logexp <subcommand> ...``.

Registered with ``bpy.utils.register_cli_command``; ``main(argv)`` is the whole command and
returns 0 on success, so scripts and tests can call it with an argv list.
"""

import argparse
import os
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

    m = sub.add_parser("morph", help="rotation-aware shape-key morph, baked")
    m.add_argument("--input", help="blend file to open first (default: the one already open)")
    m.add_argument("--object", required=True, help="mesh object with shape keys")
    m.add_argument("--source", help="shape key at factor 0 (two-key morph)")
    m.add_argument("--target", help="shape key at factor 1 (two-key morph)")
    m.add_argument("--blend", action="append", default=[], metavar="KEY[=WEIGHT]",
                   help="N-way blend key (repeatable); weights keep their animation in the "
                   "file unless given here")
    m.add_argument("--interpolation", choices=("logexp", "linear_stretch"), default="logexp")
    m.add_argument("--turns", type=int, default=0, help="extra whole turns")
    m.add_argument("--frames", type=_frame_range, default=None,
                   help="frame range START:END; an unkeyed factor is keyed 0 -> 1 over it")
    m.add_argument("--bake", choices=("inbetweens", "pointcache", "none"), default="pointcache")
    m.add_argument("--inbetweens", type=int, default=3, help="number of in-between keys")
    m.add_argument("--cache", help="point cache file (default: next to the output file)")
    m.add_argument("--output", required=True, help="blend file to write")

    e = sub.add_parser("edit", help="Poisson mesh editing with handles, baked")
    e.add_argument("--input", help="blend file to open first (default: the one already open)")
    e.add_argument("--object", required=True, help="mesh object to edit")
    e.add_argument("--anchor", default="", help="vertex group that stays at rest")
    e.add_argument("--handle", action="append", default=[], metavar="GROUP:CONTROL",
                   help="vertex group moved by a control object (repeatable)")
    e.add_argument("--order", choices=("1", "2"), default="1", help="falloff order")
    e.add_argument("--blend", choices=("logexp", "linear"), default="logexp")
    e.add_argument("--frames", type=_frame_range, required=True, help="frames START:END")
    e.add_argument("--bake", choices=("pointcache", "none"), default="pointcache")
    e.add_argument("--cache", help="point cache file (default: next to the output file)")
    e.add_argument("--output", required=True, help="blend file to write")

    c = sub.add_parser("cage", help="cage deformation, baked")
    c.add_argument("--input", help="blend file to open first (default: the one already open)")
    c.add_argument("--object", required=True, help="mesh object to deform")
    c.add_argument("--cage", required=True, help="closed cage mesh object")
    c.add_argument("--method", choices=("mvc", "green", "logexp"), default="mvc")
    c.add_argument("--frames", type=_frame_range, required=True, help="frames START:END")
    c.add_argument("--bake", choices=("pointcache", "none"), default="pointcache")
    c.add_argument("--cache", help="point cache file (default: next to the output file)")
    c.add_argument("--output", required=True, help="blend file to write")
    for subparser in (p, m, e, c):
        subparser.add_argument("--overwrite", action="store_true",
                               help="allow --output to be the input file, which is then "
                               "replaced (refused without it)")
    return parser


def _fail(message):
    print(f"logexp: error: {message}", file=sys.stderr)
    return 1


def _run_inbetween(args):
    obj = bridge.object_named(args.object)
    if obj is None:
        return _fail(f"no object named {args.object!r} in {bpy.data.filepath or 'the file'}")
    view_layer = bpy.context.view_layer
    if obj.name not in view_layer.objects:
        return _fail(f"object {args.object!r} is not in the view layer")
    if args.bone:
        if obj.type != "ARMATURE":
            return _fail(f"--bone needs an armature, {args.object!r} is a {obj.type.lower()}")
        missing = [b for b in args.bone if b not in obj.pose.bones]
        if missing:
            return _fail(f"armature {args.object!r} has no bone {missing[0]!r}")
    override = bridge.select_only(view_layer, obj, args.bone)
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


def _call(op, override, **kwargs):
    """Run an operator; its error report becomes the message of a RuntimeError."""
    with bpy.context.temp_override(**override):
        return op(**kwargs)


def _mesh_object(name):
    """The mesh object ``name``, or the error message saying why not."""
    obj = bridge.object_named(name)
    if obj is None:
        return None, f"no object named {name!r}"
    if obj.type != "MESH":
        return None, f"{name!r} is a {obj.type.lower()}, not a mesh"
    return obj, ""


def _run_morph(args):
    obj, error = _mesh_object(args.object)
    if obj is None:
        return _fail(error)
    s = obj.logexp_morph
    if args.blend:
        if args.source or args.target:
            return _fail("give either --source/--target or --blend, not both")
        if args.bake == "inbetweens":
            return _fail("an N-way blend bakes to a point cache (--bake pointcache)")
        s.mode = "BLEND"
        s.blend_keys.clear()
        for spec in args.blend:
            name, _, weight = spec.partition("=")
            item = s.blend_keys.add()
            item.key = name
            if weight:
                try:
                    item.weight = float(weight)
                except ValueError:
                    return _fail(f"--blend {spec!r}: the weight is not a number")
    else:
        if not (args.source and args.target):
            return _fail("give --source and --target (or --blend for an N-way blend)")
        s.mode = "TWO_KEY"
        s.source_key, s.target_key = args.source, args.target
        s.interpolation = args.interpolation.upper().replace("-", "_")
        s.turns = args.turns
    if args.bake == "inbetweens":
        s.inbetweens = args.inbetweens

    def key_factor():
        """An unkeyed factor is keyed 0 -> 1 over the frame range."""
        bridge.set_frame_range(bpy.context.scene, *args.frames)
        if s.mode == "TWO_KEY" and not bridge.is_animated(obj, "logexp_morph.factor"):
            bridge.key_property(obj, "logexp_morph.factor", args.frames[0], 0.0)
            bridge.key_property(obj, "logexp_morph.factor", args.frames[1], 1.0)

    from .morph_live import runtime

    with runtime.solving_frames():  # a bake solves its frames: no path table to make first
        return _bind_and_bake(args, obj, s, bpy.ops.logexp.morph_bind,
                              bpy.ops.logexp.morph_bake,
                              bake_options={"target": args.bake.upper()}, at_start=False,
                              after_bind=key_factor if args.frames else None)


def _run_edit(args):
    obj, error = _mesh_object(args.object)
    if obj is None:
        return _fail(error)
    if not args.handle:
        return _fail("give at least one --handle GROUP:CONTROL")
    s = obj.logexp_edit
    s.handles.clear()
    s.anchor_group = args.anchor
    s.order = args.order
    s.blend = args.blend.upper()
    for spec in args.handle:
        group, sep, control = spec.partition(":")
        if not sep or not group or not control:
            return _fail(f"--handle {spec!r}: expected GROUP:CONTROL")
        ctrl = bridge.object_named(control)
        if ctrl is None:
            return _fail(f"--handle {spec!r}: no object named {control!r}")
        item = s.handles.add()
        item.vertex_group, item.control = group, ctrl
    return _bind_and_bake(args, obj, s, bpy.ops.logexp.edit_bind, bpy.ops.logexp.edit_bake)


def _run_cage(args):
    obj = bridge.object_named(args.object)
    if obj is None:
        return _fail(f"no object named {args.object!r}")
    cage = bridge.object_named(args.cage)
    if cage is None:
        return _fail(f"no cage object named {args.cage!r}")
    obj, error = _mesh_object(args.object)
    if obj is None:
        return _fail(error)
    s = obj.logexp_cage
    s.cage = cage if cage.type == "MESH" and cage != obj else None
    if s.cage is None:
        return _fail(f"{args.cage!r} cannot be the cage: it must be a separate mesh object")
    s.method = args.method.upper()
    return _bind_and_bake(args, obj, s, bpy.ops.logexp.cage_bind, bpy.ops.logexp.cage_bake)


def _same_file(a, b):
    if not a or not b:
        return False
    if os.path.exists(a) and os.path.exists(b):
        return os.path.samefile(a, b)
    return os.path.normcase(os.path.abspath(a)) == os.path.normcase(os.path.abspath(b))


def check_arguments(args):
    """What is wrong with the arguments as a whole ("" when nothing), checked before the
    input is opened and anything is written. Relative paths are relative to the working
    directory, as for any command."""
    source = os.path.abspath(args.input) if getattr(args, "input", None) else bpy.data.filepath
    output = os.path.abspath(args.output)
    if os.path.isdir(output):
        return f"--output {args.output} is a folder: give a .blend file name"
    if not os.path.isdir(os.path.dirname(output)):
        return f"the folder of --output does not exist: {os.path.dirname(output)}"
    if _same_file(source, output) and not args.overwrite:
        return (f"--output {args.output} is the input file: give another --output, or add "
                "--overwrite to replace the input")
    if getattr(args, "bake", "none") == "pointcache":
        if not args.frames:
            return "--bake pointcache needs --frames START:END"
        if args.frames[1] < args.frames[0]:
            return (f"--frames {args.frames[0]}:{args.frames[1]}: the end comes before the "
                    "start")
        if args.cache:
            cache = os.path.abspath(args.cache)
            if os.path.isdir(cache):
                return f"--cache {args.cache} is a folder: give a .pc2 file name"
            if not os.path.isdir(os.path.dirname(cache)):
                return f"the folder of --cache does not exist: {os.path.dirname(cache)}"
            if _same_file(cache, source) or _same_file(cache, output):
                return "--cache must be a .pc2 file, not the input or output .blend"
    return ""


def _bind_and_bake(args, obj, settings, bind_op, bake_op, bake_options=None, at_start=True,
                   after_bind=None):
    """Bind (``at_start``: as the shot starts, controls and cages where frame START has
    them), run ``after_bind``, bake (its point cache next to the output unless ``--cache``
    says where, with ``bake_options`` for the bake operator), then write the output. A bake
    that fails writes nothing: the output is saved only after it. The Mesh Cache modifier
    keeps the cache path relative to the output (``//``), unless ``--cache`` was absolute."""
    override = bridge.make_active(bpy.context.view_layer, obj)
    scene = bpy.context.scene
    output = os.path.abspath(args.output)
    cache = ""
    try:
        if at_start:
            with bridge.kept_frame(scene):
                bridge.set_frame(scene, args.frames[0])
                _call(bind_op, override)
        else:
            _call(bind_op, override)
        if args.frames:
            settings.frame_start, settings.frame_end = args.frames
        if after_bind is not None:
            after_bind()
        if args.bake == "pointcache":
            tool = settings.path_from_id().removeprefix("logexp_")
            cache = os.path.abspath(args.cache) if args.cache else os.path.join(
                os.path.dirname(output), bridge.cache_file_name(obj, tool))
            settings.cache_path = cache
        if args.bake != "none":
            _call(bake_op, override, **(bake_options or {}))
    except RuntimeError as err:
        return _fail(str(err).removeprefix("Error: ").strip())
    bpy.ops.wm.save_as_mainfile(filepath=output)
    if cache and not (args.cache and os.path.isabs(args.cache)):
        relative = bridge.relative_to_blend(cache)
        settings.cache_path = relative
        for mod in bridge.mesh_cache_modifiers(obj):
            if _same_file(bpy.path.abspath(mod.filepath), cache):
                mod.filepath = relative
        bpy.ops.wm.save_mainfile()
    print(f"logexp: wrote {output}")
    return 0


def main(argv):
    """Run one subcommand; ``argv`` excludes the program and command name. Returns 0 on
    success, 1 on a reported error, 2 on bad arguments."""
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv))
    except SystemExit as exit_:
        return int(exit_.code or 0) if exit_.code not in (None, 0) else 0
    problem = check_arguments(args)
    if problem:
        return _fail(problem)
    if getattr(args, "input", None):
        try:
            bpy.ops.wm.open_mainfile(filepath=args.input)
        except RuntimeError as err:
            return _fail(f"cannot open {args.input}: {err}")
    if args.subcommand == "inbetween":
        return _run_inbetween(args)
    if args.subcommand == "morph":
        return _run_morph(args)
    if args.subcommand == "edit":
        return _run_edit(args)
    if args.subcommand == "cage":
        return _run_cage(args)
    return _fail(f"unknown subcommand {args.subcommand!r}")


def register():
    global _handle
    _handle = bpy.utils.register_cli_command(COMMAND, main)


def unregister():
    global _handle
    if _handle is not None:
        bpy.utils.unregister_cli_command(_handle)
        _handle = None
