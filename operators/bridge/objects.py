"""Objects and pose bones: matrices, rotation channels, library links, selection, new
objects."""

import bpy
import numpy as np

from ...core import polar

EULER_MODES = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}


def evaluated(obj, depsgraph=None):
    """``obj`` as ``depsgraph`` evaluated it (its animated settings and matrices at the frame
    that depsgraph shows, e.g. a render's), or ``obj`` itself without a depsgraph."""
    return obj if depsgraph is None or obj is None else obj.evaluated_get(depsgraph)


def world_matrix(obj):
    """The object's world matrix, ``(4, 4)`` float64."""
    return np.array(obj.matrix_world, dtype=np.float64)


def world_stretch(obj):
    """What the object's world matrix does to lengths and angles: the symmetric factor
    ``S`` of its 3x3 part ``Q S`` (``Q`` a rotation or a mirror), ``(3, 3)`` float64.

    Tools whose result depends on lengths and angles (not only on affine combinations) bind
    and evaluate on ``positions @ S`` (the world shape up to a rigid motion), so an unapplied
    scale of the object or its parents deforms it like the same mesh with its scale applied.
    Raises ValueError for a zero scale."""
    S = polar.stretch(world_matrix(obj)[:3, :3])
    sigma = np.linalg.eigvalsh(S)
    if sigma[0] <= 1e-12 * max(sigma[-1], 1e-300):
        raise ValueError(f'"{obj.name}" (or a parent) has a zero scale on an axis: give it a '
                         "non-zero scale")
    return S


def check_world_stretch(obj, bound):
    """ValueError when the object's world shape (``world_stretch``) is no longer ``bound``,
    the one a tool bound it in: its scale, or a parent's, changed since Bind."""
    now = world_stretch(obj)
    if np.abs(now - bound).max() > 1e-9 * np.abs(bound).max():
        raise ValueError(f'The scale of "{obj.name}" (or of a parent) changed since Bind: set '
                         "it back, or press Bind again")


def basis_matrix(target):
    """``matrix_basis`` (what the transform channels hold), ``(4, 4)`` float64."""
    return np.array(target.matrix_basis, dtype=np.float64)


def rotation_euler(target):
    """The Euler rotation channels, a tuple of 3 floats (whatever the rotation mode)."""
    return tuple(target.rotation_euler)


def rotates_in_euler(target):
    """True when the target's rotation mode is an Euler mode."""
    return target.rotation_mode in EULER_MODES


def euler_matrices(target, angles):
    """Rotation matrices ``(k, 3, 3)`` of Euler angles ``(k, 3)`` in the target's rotation
    mode (an Euler mode)."""
    from mathutils import Euler

    mode = target.rotation_mode
    return np.array([np.array(Euler(a, mode).to_matrix(), dtype=np.float64)
                     for a in np.asarray(angles, dtype=np.float64).tolist()])


def object_named(name):
    """The object called ``name`` in the file, or None."""
    return bpy.data.objects.get(name)


def exists(obj):
    """True while ``obj`` is an object of the file (not None, not deleted)."""
    return obj is not None and obj.name in bpy.data.objects


def is_linked(target, data=True):
    """True when the target (an object or pose bone) comes from a library; with ``data``,
    also when the object's data does."""
    if target.id_data.library is not None:
        return True
    return data and isinstance(target, bpy.types.Object) and target.data is not None \
        and target.data.library is not None


def select_pose_bone(pose_bone, state):
    """Select or deselect a pose bone: 5.0+ keeps selection on the PoseBone, 4.5 on its Bone."""
    owner = pose_bone if "select" in pose_bone.bl_rna.properties else pose_bone.bone
    owner.select = state


def select_only(view_layer, obj, bones=None):
    """Make ``obj`` the active and only selected object; with ``bones`` (names), enter Pose
    Mode and select just those bones. Returns the context override for operators."""
    for other in view_layer.objects:
        other.select_set(False)
    obj.select_set(True)
    view_layer.objects.active = obj
    override = {"selected_objects": [obj], "active_object": obj, "object": obj}
    if bones:
        with bpy.context.temp_override(**override):
            bpy.ops.object.mode_set(mode="POSE")
        for pb in obj.pose.bones:
            select_pose_bone(pb, pb.name in bones)
        override["selected_pose_bones"] = [obj.pose.bones[b] for b in bones]
    return override


def make_active(view_layer, obj):
    """Make ``obj`` the active object when it is in the view layer; returns the context
    override for operators acting on it."""
    if obj.name in view_layer.objects:
        view_layer.objects.active = obj
    return {"active_object": obj, "object": obj, "selected_objects": [obj]}


def add_mesh_object(name, positions, triangles, like, wire=True):
    """A new mesh object from ``(n, 3)`` positions and ``(m, 3)`` triangles, placed like the
    object ``like`` (its world matrix, its collections), so its local coordinates are
    ``like``'s; shown as a wireframe that does not render when ``wire``. Returns the object."""
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(np.asarray(positions, dtype=np.float64).tolist(), [],
                     np.asarray(triangles, dtype=np.int64).tolist())
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    collections = list(like.users_collection) or [bpy.context.scene.collection]
    for collection in collections:
        collection.objects.link(obj)
    bpy.context.view_layer.update()  # like's world matrix as the user now sees it
    obj.matrix_world = like.matrix_world.copy()
    if wire:
        obj.display_type = "WIRE"
        obj.hide_render = True
    return obj


def mesh_users(obj):
    """How many objects share the mesh of ``obj`` (a linked duplicate shares it): the mesh's
    users, less a fake user. Cheap: no object is visited."""
    mesh = obj.data
    return mesh.users - (1 if mesh.use_fake_user else 0)


def objects_using(mesh):
    """Names of the objects whose data is ``mesh`` (visits every object: for messages)."""
    return [o.name for o in bpy.data.objects if o.data == mesh]


def make_single_user(obj):
    """Give ``obj`` its own copy of its mesh (shape keys included), as Object > Relations >
    Make Single User > Object & Data does for it; the other users keep the original."""
    obj.data = obj.data.copy()
