"""All-or-nothing changes: what a bake adds to an object is taken away again when it fails.

``all_or_nothing(obj)`` notes what the object has before the block (shape keys with their
mute and value, drivers on them, custom properties, f-curves and their keys, modifiers, the
transform channels of the object and its pose bones) and, when the block
raises, removes what was added, puts mute and value back and re-raises, so the operator can
report the error with the file as it was. In f-curves that existed before, keys added at new
frames are removed and keys at the old frames get their old values back.
"""

import contextlib

import bpy
import numpy as np

from .anim import _fcurves


def _key(obj):
    return obj.data.shape_keys if obj.type == "MESH" else None


def _drivers(id_):
    ad = getattr(id_, "animation_data", None) if id_ is not None else None
    return {(fc.data_path, fc.array_index) for fc in ad.drivers} if ad is not None else set()


class _Snapshot:
    def __init__(self, obj):
        self.obj = obj
        key = _key(obj)
        self.had_key = key is not None
        self.blocks = ({b.name: (b.mute, b.value) for b in key.key_blocks}
                       if key is not None else {})
        self.key_drivers = _drivers(key)
        self.key_anim = key is not None and key.animation_data is not None
        self.props = {k: obj[k] for k in obj.keys()}
        self.fcurves = {(fc.data_path, fc.array_index): _points(fc) for fc in _fcurves(obj)}
        self.anim = obj.animation_data is not None
        self.action = obj.animation_data.action if self.anim else None
        self.actions = set(bpy.data.actions)
        self.modifiers = {m.name for m in obj.modifiers}
        # Transform channels a keying step sets before it keys them.
        self.basis = obj.matrix_basis.copy()
        self.bones = ({b.name: b.matrix_basis.copy() for b in obj.pose.bones}
                      if obj.pose is not None else {})

    def restore(self):
        obj = self.obj
        key = _key(obj)
        if key is not None:
            ad = key.animation_data
            if ad is not None:
                for fc in [fc for fc in ad.drivers
                           if (fc.data_path, fc.array_index) not in self.key_drivers]:
                    ad.drivers.remove(fc)
            for block in [b for b in key.key_blocks if b.name not in self.blocks][::-1]:
                obj.shape_key_remove(block)
            key = _key(obj)
            if key is not None:
                for block in key.key_blocks:
                    block.mute, block.value = self.blocks[block.name]
                if not self.key_anim and key.animation_data is not None:
                    key.animation_data_clear()
        ad = obj.animation_data
        if ad is not None:
            action = ad.action
            if action is not None and action not in self.actions:
                ad.action = None
                bpy.data.actions.remove(action)
            else:
                bag = _channelbag(obj)
                if bag is not None:
                    for fc in list(bag.fcurves):
                        old = self.fcurves.get((fc.data_path, fc.array_index))
                        if old is None:
                            bag.fcurves.remove(fc)
                        else:
                            _restore_points(fc, old)
            if not self.anim:
                obj.animation_data_clear()
        for name in list(obj.keys()):
            if name not in self.props:
                del obj[name]
            elif isinstance(self.props[name], (int, float, str)) and \
                    obj[name] != self.props[name]:
                obj[name] = self.props[name]
        for mod in [m for m in obj.modifiers if m.name not in self.modifiers]:
            obj.modifiers.remove(mod)
        obj.matrix_basis = self.basis
        for name, matrix in self.bones.items():
            bone = obj.pose.bones.get(name)
            if bone is not None:
                bone.matrix_basis = matrix


def _points(fc):
    """The keys of an f-curve as a (k, 2) array of (frame, value)."""
    co = np.empty(2 * len(fc.keyframe_points), dtype=np.float32)
    fc.keyframe_points.foreach_get("co", co)
    return co.reshape(-1, 2)


def _restore_points(fc, old):
    """Remove keys at frames ``old`` did not have; give the others their old values."""
    now = _points(fc)
    if np.array_equal(now, old):
        return
    values = {float(x): float(y) for x, y in old}
    points = fc.keyframe_points
    for i in range(len(points) - 1, -1, -1):
        x = float(now[i, 0])
        if x not in values:
            points.remove(points[i])
        elif points[i].co.y != values[x]:
            points[i].co.y = values[x]
    fc.update()


def _channelbag(obj):
    from bpy_extras import anim_utils

    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None
    return anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)


@contextlib.contextmanager
def all_or_nothing(*objects):
    """Run the block; if it raises, undo what it added to ``objects`` and re-raise."""
    snapshots = [_Snapshot(obj) for obj in dict.fromkeys(objects)]
    try:
        yield
    except BaseException:
        for snapshot in snapshots:
            snapshot.restore()
        raise
