"""Shape keys: positions, the tools' result keys, muting, and keys added by Apply and Bake.

Keys are named by their names; the ``ShapeKey`` level (``shape_key_positions``,
``set_shape_key_positions``) is there for callers that already hold a key block.
"""

import zlib

import numpy as np

from .anim import property_path
from .mesh import float32_buffer, vertex_positions


def shape_key_positions(key_block):
    """Positions stored in one shape key, ``(n, 3)`` float64."""
    buf = np.empty(len(key_block.points) * 3, dtype=np.float32)
    key_block.points.foreach_get("co", buf)
    return buf.reshape(-1, 3).astype(np.float64)


def set_shape_key_positions(key_block, positions):
    """Write ``(n, 3)`` positions into one shape key."""
    buf = float32_buffer(positions, len(key_block.points))
    key_block.points.foreach_set("co", buf)
    key_block.id_data.update_tag()


def _blocks(obj):
    keys = obj.data.shape_keys
    return keys.key_blocks if keys is not None else {}


def _block(obj, name):
    block = _blocks(obj).get(name) if name else None
    if block is None:
        raise ValueError(f'"{obj.name}" has no shape key "{name}"')
    return block


def shape_key_names(obj):
    """Names of the object's shape keys in stack order ([] when it has none)."""
    return [block.name for block in _blocks(obj)]


def reference_key_name(obj):
    """Name of the basis the other keys are relative to, or None without shape keys."""
    keys = obj.data.shape_keys
    return keys.reference_key.name if keys is not None else None


def shape_keys_linked(obj):
    """True when the object's shape keys come from a library."""
    keys = obj.data.shape_keys
    return keys is not None and keys.library is not None


def key_positions(obj, name):
    """Positions stored in the shape key ``name``, ``(n, 3)`` float64."""
    return shape_key_positions(_block(obj, name))


def rest_positions(obj):
    """The basis a tool starts from: the reference shape key, or the mesh itself."""
    keys = obj.data.shape_keys
    if keys is not None:
        return shape_key_positions(keys.reference_key)
    return vertex_positions(obj.data)


def key_buffer(obj, name):
    """The shape key ``name`` as the flat float32 buffer Blender stores, or None when there is
    no such key (for checksums: no conversion, no copy beyond the read)."""
    block = _blocks(obj).get(name) if name else None
    if block is None:
        return None
    buf = np.empty(len(block.points) * 3, dtype=np.float32)
    block.points.foreach_get("co", buf)
    return buf


def rest_buffer(obj):
    """The basis a tool starts from (``rest_positions``) as a flat float32 buffer."""
    keys = obj.data.shape_keys
    if keys is not None:
        return key_buffer(obj, keys.reference_key.name)
    mesh = obj.data
    buf = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
    mesh.attributes["position"].data.foreach_get("vector", buf)
    return buf


def relative_key_name(obj, name):
    """The name of the key that shape key ``name`` is Relative To (its own name when it is
    relative to itself, as the basis is)."""
    return _block(obj, name).relative_key.name


def shown_key_positions(obj, name):
    """The positions Blender shows for shape key ``name`` alone at value 1, ``(n, 3)`` float64:
    the basis plus the key's offset from the key it is Relative To."""
    block = _block(obj, name)
    reference = obj.data.shape_keys.reference_key
    relative = block.relative_key
    if relative == block or relative == reference or block == reference:
        return shape_key_positions(block)
    return (shape_key_positions(reference) + shape_key_positions(block)
            - shape_key_positions(relative))


def key_point_count(obj, name):
    """Number of points of the shape key ``name``, or None when there is no such key."""
    block = _blocks(obj).get(name) if name else None
    return None if block is None else len(block.points)


def write_key(obj, name, positions):
    """Write ``(n, 3)`` positions into the existing shape key ``name``."""
    set_shape_key_positions(_block(obj, name), positions)


def result_key(obj, name):
    """A new result shape key (value 1 from a minimum of 0, unmuted, relative to the basis),
    named ``name``, or ``name`` with a number when the user has a key of that name: a key of
    theirs is never taken over. A Basis is added first when the mesh has no shape keys.
    Returns (the new key's exact name, whether a Basis was added)."""
    created_basis = obj.data.shape_keys is None
    if created_basis:
        obj.shape_key_add(name="Basis", from_mix=False)
    block = obj.shape_key_add(name=name, from_mix=False)
    block.relative_key = obj.data.shape_keys.reference_key
    block.value = 1.0
    block.slider_min = 0.0
    block.mute = False
    return block.name, created_basis


def remove_result_key(obj, name, remove_basis=False):
    """Remove the shape key ``name`` if present, and the Basis when ``remove_basis`` and it is
    the last key left."""
    keys = obj.data.shape_keys
    if keys is None:
        return
    block = keys.key_blocks.get(name)
    if block is not None:
        obj.shape_key_remove(block)
    if remove_basis and keys.key_blocks and len(keys.key_blocks) == 1:
        obj.shape_key_clear()


def mute_keys(obj, names):
    """Mute the named keys (the basis is never muted); returns the names that were playing."""
    reference = reference_key_name(obj)
    blocks = _blocks(obj)
    muted = []
    for name in names:
        block = blocks.get(name)
        if block is not None and name != reference:
            if not block.mute:
                muted.append(name)
            block.mute = True
    return muted


def key_checksum(obj, name):
    """A checksum of the coordinates of shape key ``name`` (None without such a key): finds a
    key again after it was renamed."""
    buf = key_buffer(obj, name)
    return None if buf is None else zlib.crc32(buf.tobytes())


def key_states(obj, names):
    """(name, mute, value, coordinate checksum) of each named key that exists."""
    blocks = _blocks(obj)
    return [(name, blocks[name].mute, blocks[name].value, key_checksum(obj, name))
            for name in names if name in blocks]


def restore_key_state(obj, name, checksum, mute, value):
    """Give the key ``name`` (or, when it was renamed, the one key whose coordinates have
    ``checksum``) the mute and value state ``mute``, ``value``; returns the key's name now, or
    None when it is not found."""
    blocks = _blocks(obj)
    block = blocks.get(name)
    if block is None or (checksum is not None and key_checksum(obj, name) != checksum
                         and _by_checksum(obj, checksum) is not None):
        block = _by_checksum(obj, checksum)
    if block is None:
        return None
    block.mute = bool(mute)
    block.value = float(value)
    return block.name


def _by_checksum(obj, checksum):
    if checksum is None:
        return None
    found = [block for block in _blocks(obj) if key_checksum(obj, block.name) == checksum]
    return found[0] if len(found) == 1 else None


def unmute_keys(obj, names):
    """Unmute the named keys that still exist."""
    blocks = _blocks(obj)
    for name in names:
        block = blocks.get(name)
        if block is not None:
            block.mute = False


def add_shape_key(obj, name, positions, value=0.0):
    """A new shape key relative to the basis holding ``positions``; returns its name (Blender
    may add a number to keep names unique)."""
    block = obj.shape_key_add(name=name, from_mix=False)
    block.relative_key = obj.data.shape_keys.reference_key
    set_shape_key_positions(block, positions)
    block.value = value
    return block.name


def drive_key_by_property(obj, key_name, prop, expression):
    """Drive the value of shape key ``key_name`` by ``expression`` of the object's custom
    property ``prop`` (the variable ``s``)."""
    fcurve = _block(obj, key_name).driver_add("value")
    driver = fcurve.driver
    driver.type = "SCRIPTED"
    var = driver.variables.new()
    var.name = "s"
    var.type = "SINGLE_PROP"
    var.targets[0].id_type = "OBJECT"
    var.targets[0].id = obj
    var.targets[0].data_path = property_path(prop)
    driver.expression = expression
