"""Transform in-betweens through bpy.ops.logexp.inbetween on generated objects and bones
(test_inbetween.py). Each scenario keys an object at two frames, runs the operator and samples
matrix_basis and the rotation channels."""

import math

import bpy

from scenarios import addon, scene
from scenarios.scene import make_cube_object, select_only


CHANNELS = {"loc": "location", "euler": "rotation_euler", "quat": "rotation_quaternion",
            "scale": "scale"}


def key(obj, frame, **values):
    """Key the channels given as loc=, euler= (degrees), quat=, scale= at `frame`."""
    for name, value in values.items():
        path = CHANNELS[name]
        setattr(obj, path, [math.radians(a) for a in value] if name == "euler" else value)
        obj.keyframe_insert(path, frame=frame)


def sample(targets, frames):
    out = {"basis": [], "euler": [], "quat": []}
    for f in frames:
        bpy.context.scene.frame_set(f)
        out["basis"].append([[list(row) for row in t.matrix_basis] for t in targets])
        out["euler"].append([list(t.rotation_euler) for t in targets])
        out["quat"].append([list(t.rotation_quaternion) for t in targets])
    return out


def key_count(target):
    prefix = "" if isinstance(target, bpy.types.Object) else target.path_from_id()
    return sum(len(fc.keyframe_points) for fc in scene.fcurves(target.id_data)
               if fc.data_path.startswith(prefix))


def run(**kw):
    return scene.run_op(bpy.ops.logexp.inbetween, **kw)


def result(ret_msg, **values):
    ret, msg = ret_msg
    return {"ret": ret, "msg": msg, **values}


def euler_keys_become_the_geodesic():
    obj = make_cube_object("Rod")
    key(obj, 1, euler=(0, 0, 0))
    key(obj, 25, euler=(90, 0, 120))
    frames = list(range(1, 26))
    before = sample([obj], frames)
    done = run(frame_start=1, frame_end=25, step=2, method="LOGEXP", timing="LINEAR")
    return result(done, before=before, after=sample([obj], frames),
                  paths=sorted({fc.data_path for fc in scene.fcurves(obj)}))


def screw_between_two_keys(turn, end, step):
    """A cube keyed at the origin (frame 1) and at `end` turned `turn` deg about z (frame 25),
    with screw in-betweens every `step` frames."""
    obj = make_cube_object("Spinner")
    key(obj, 1, loc=(0, 0, 0), euler=(0, 0, 0))
    key(obj, 25, loc=end, euler=(0, 0, turn))
    done = run(frame_start=1, frame_end=25, step=step, method="SCREW")
    return result(done, after=sample([obj], list(range(1, 26, step))))


def scale_with_rotation():
    obj = make_cube_object("Grower")
    key(obj, 1, euler=(0, 0, 0), scale=(1, 1, 1))
    key(obj, 21, euler=(0, 0, 90), scale=(4, 4, 4))
    done = run(frame_start=1, frame_end=21, step=5, method="SCREW")
    bpy.context.scene.frame_set(11)
    return result(done, scale=list(obj.scale), z=obj.rotation_euler.z, keys=key_count(obj))


def pose_bones_slerp():
    arm_data = bpy.data.armatures.new("Rig")
    arm = bpy.data.objects.new("Rig", arm_data)
    bpy.context.scene.collection.objects.link(arm)
    select_only(arm)
    bpy.ops.object.mode_set(mode="EDIT")
    for i, name in enumerate(("Upper", "Lower")):
        eb = arm_data.edit_bones.new(name)
        eb.head, eb.tail = (0, 0, i), (0, 0, i + 1)
    bpy.ops.object.mode_set(mode="POSE")
    upper, lower = arm.pose.bones["Upper"], arm.pose.bones["Lower"]
    half = math.radians(170) / 2
    for pb in (upper, lower):
        pb.rotation_mode = "QUATERNION"
        key(pb, 1, quat=(1, 0, 0, 0))
        key(pb, 17, quat=(math.cos(half), math.sin(half), 0, 0))
    for pb in arm.pose.bones:
        addon.bridge.select_pose_bone(pb, pb.name == "Upper")
    lower_keys = key_count(lower)
    done = run(frame_start=1, frame_end=17, step=4)
    return result(done, lower_before=lower_keys, lower_after=key_count(lower),
                  upper=sample([upper], [1, 5, 9, 13, 17]))


def shared_action_slots():
    a = make_cube_object("A")
    key(a, 1, loc=(0, 0, 0))
    key(a, 21, loc=(3, 0, 0))
    b = make_cube_object("B")
    b.animation_data_create()
    b.animation_data.action = a.animation_data.action
    key(b, 1, loc=(0, 0, 0))
    key(b, 21, loc=(0, 5, 0))
    before = (key_count(a), key_count(b))
    select_only(a)
    done = run(frame_start=1, frame_end=21, step=5)
    return result(done, before=before, after=(key_count(a), key_count(b)),
                  slots=len(a.animation_data.action.slots))


def refused(obj, unchanged=None, **kw):
    count = key_count(obj)
    done = run(**kw)
    return result(done, unchanged=key_count(obj) == count if unchanged is None else unchanged())


def refusals_change_nothing():
    obj = make_cube_object("Keyed")
    key(obj, 1, loc=(0, 0, 0), euler=(0, 0, 0))
    key(obj, 20, loc=(1, 0, 0), euler=(0, 0, 50))
    out = {name: refused(obj, **kw) for name, kw in {
        "no_key_at_end": dict(frame_start=1, frame_end=30),
        "reversed": dict(frame_start=20, frame_end=1),
        "no_room": dict(frame_start=1, frame_end=20, step=40),
    }.items()}
    mirrored = make_cube_object("Mirrored")
    key(mirrored, 1, scale=(1, 1, 1))
    key(mirrored, 20, scale=(-1, 1, 1))
    out["mirrored"] = refused(mirrored, frame_start=1, frame_end=20)
    bare = make_cube_object("Unkeyed")
    out["unkeyed"] = refused(bare, lambda: bare.animation_data is None,
                             frame_start=1, frame_end=20)

    bpy.ops.object.mode_set(mode="EDIT")
    out["edit_mode_poll"] = bpy.ops.logexp.inbetween.poll()
    bpy.ops.object.mode_set(mode="OBJECT")
    for o in bpy.context.view_layer.objects:
        o.select_set(False)
    out["nothing_selected_poll"] = bpy.ops.logexp.inbetween.poll()
    out["undo_flag"] = "UNDO" in bpy.types.LOGEXP_OT_inbetween.bl_options
    return out


def linked_object_is_refused(library):
    obj = make_cube_object("Prop")
    key(obj, 1, loc=(0, 0, 0))
    key(obj, 9, loc=(2, 0, 0))
    linked = scene.link_from_library(library, "Prop")
    return result(run(frame_start=1, frame_end=9), library=linked.library is not None)
