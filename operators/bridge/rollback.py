"""All-or-nothing changes: what a bake adds to an object is taken away again when it fails.

``all_or_nothing(obj)`` notes what the object has before the block (shape keys with their
mute and value, drivers on them, custom properties, f-curves, modifiers) and, when the block
raises, removes what was added, puts mute and value back and re-raises, so the operator can
report the error with the file as it was. Values of f-curves that existed before are not
tracked: a bake only adds f-curves.
"""

import contextlib

import bpy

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
        self.props = set(obj.keys())
        self.fcurves = {(fc.data_path, fc.array_index) for fc in _fcurves(obj)}
        self.anim = obj.animation_data is not None
        self.action = obj.animation_data.action if self.anim else None
        self.actions = set(bpy.data.actions)
        self.modifiers = {m.name for m in obj.modifiers}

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
                    for fc in [fc for fc in bag.fcurves
                               if (fc.data_path, fc.array_index) not in self.fcurves]:
                        bag.fcurves.remove(fc)
            if not self.anim:
                obj.animation_data_clear()
        for name in [n for n in obj.keys() if n not in self.props]:
            del obj[name]
        for mod in [m for m in obj.modifiers if m.name not in self.modifiers]:
            obj.modifiers.remove(mod)


def _channelbag(obj):
    from bpy_extras import anim_utils

    ad = obj.animation_data
    if ad is None or ad.action is None:
        return None
    return anim_utils.action_get_channelbag_for_slot(ad.action, ad.action_slot)


@contextlib.contextmanager
def all_or_nothing(obj):
    """Run the block; if it raises, undo what it added to ``obj`` and re-raise."""
    snapshot = _Snapshot(obj)
    try:
        yield
    except BaseException:
        snapshot.restore()
        raise
