"""What a bound plan was built from: a fingerprint made at Bind, saved with the file, and
compared before the plan is used again.

A tool lists the parts of the object's data its plan reads (``Runtime.fingerprint_parts``):
the topology, the keys or the basis, the vertex groups, and whatever else a tool adds (a
world matrix, say). Each part is a ``Part``: a stable label, a reader, and the words to show
when it no longer matches. The fingerprint is ``{label: crc32}``; ``stale`` names the first
part that changed. Parts marked ``costly`` (coordinates, topology, vertex-group weights:
what costs a read of the whole mesh) are read at Bind, when a plan is rebuilt after a load
or an undo, and after the depsgraph reported the object's data changed by something else
than the tool's own write (a sculpt stroke, Edit Mode, a weight edit, a script); the others
(does a key or group of that name still exist, what is it Relative To) on every
evaluation, so playing a bound object back reads no coordinates.

The parts tools share (a key, the basis, a vertex group) are made here; what they read,
``bridge`` reads.
"""

import json
import zlib
from typing import Callable, NamedTuple

import numpy as np

from . import bridge


class Part(NamedTuple):
    label: str  # its name in the saved fingerprint, e.g. 'key "Smile"'
    read: Callable  # () -> array, bytes, str or number; None when what it reads is gone
    changed: str  # what the panel says when it differs from Bind
    gone: str = ""  # what it says when read() is None (default: ``changed``)
    costly: bool = False  # read at Bind, at load and after the object's data changed only


def checksum(value):
    """CRC-32 of what a part read (None stays None)."""
    if value is None:
        return None
    if isinstance(value, np.ndarray):
        data = np.ascontiguousarray(value).tobytes()
    elif isinstance(value, bytes):
        data = value
    else:
        data = str(value).encode("utf-8")
    return zlib.crc32(data)


def fingerprint(parts):
    """``{label: checksum}`` of every part, as ``dumps`` saves it."""
    return {part.label: checksum(part.read()) for part in parts}


def dumps(prints):
    return json.dumps(prints, sort_keys=True)


def loads(text):
    """The saved fingerprint, or None for an object bound before fingerprints existed."""
    return json.loads(text) if text else None


def stale(parts, saved, costly=True):
    """The message of the first part whose checksum differs from ``saved``, or "".

    Parts ``saved`` does not know (a setting changed since Bind, so the plan is rebuilt from
    the data as it is now) are not compared; ``costly=False`` skips costly parts."""
    for part in parts:
        if part.label not in saved or (part.costly and not costly):
            continue
        value = part.read()
        if checksum(value) != saved[part.label]:
            return part.gone if value is None and part.gone else part.changed
    return ""


def key_part(obj, name, what):
    """Shape key ``name``: that it exists (cheap) and its coordinates (costly); ``what``
    names it in messages. Returns a list of parts."""
    gone = f"{what} was renamed or removed since Bind: choose it again and press Bind"
    return [Part(f'has key "{name}"',
                 lambda: True if name in bridge.shape_key_names(obj) else None, gone, gone),
            Part(f'key "{name}"', lambda: bridge.key_buffer(obj, name),
                 f"{what} was edited since Bind: press Bind again", gone, costly=True)]


def basis_part(obj):
    """The basis a tool starts from (the reference key, or the mesh without keys)."""
    return Part("basis", lambda: bridge.rest_buffer(obj),
                f'The basis of "{obj.name}" was edited since Bind (vertices moved): press Bind '
                "again", costly=True)


def group_parts(obj, group):
    """A vertex group a plan reads: its name (cheap) and its weights (costly)."""
    gone = (f'The vertex group "{group}" was renamed or removed since Bind: choose it again '
            "and press Bind")
    return [Part(f'group "{group}"',
                 lambda: True if bridge.has_vertex_group(obj, group) else None, gone, gone),
            Part(f'weights "{group}"', lambda: bridge.vertex_group_buffer(obj, group),
                 f'The vertex group "{group}" was edited since Bind: press Bind again', gone,
                 costly=True)]
