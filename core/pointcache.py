"""The PC2 point-cache format that Blender's Mesh Cache modifier plays.

Layout (little-endian): the 12 bytes ``b"POINTCACHE2\\0"``, int32 version (1), int32 point
count, float32 start frame, float32 sample rate (frames per sample), int32 sample count, then
float32 x, y, z of every point for every sample.
"""

import struct

import numpy as np

from . import _checks

_MAGIC = b"POINTCACHE2\0"
_HEADER = struct.Struct("<12siiffi")


def write_pc2(path, frames, start=1.0, rate=1.0):
    """Write ``frames (samples, n, 3)`` positions to ``path``."""
    P = _checks.batch(frames, (3,), "frames")
    if P.ndim != 3 or P.shape[0] < 1:
        raise ValueError(f"frames: expected shape (samples, n, 3), got {P.shape}")
    with open(path, "wb") as fh:
        fh.write(_HEADER.pack(_MAGIC, 1, P.shape[1], float(start), float(rate), P.shape[0]))
        fh.write(np.ascontiguousarray(P, dtype="<f4").tobytes())


def read_pc2(path):
    """Read a PC2 file: ``(frames (samples, n, 3) float64, start, rate)``."""
    with open(path, "rb") as fh:
        head = fh.read(_HEADER.size)
        if len(head) != _HEADER.size:
            raise ValueError(f"{path}: too short for a PC2 header")
        magic, version, n, start, rate, samples = _HEADER.unpack(head)
        if magic != _MAGIC:
            raise ValueError(f"{path}: not a PC2 point cache")
        data = np.frombuffer(fh.read(), dtype="<f4")
    if data.size != samples * n * 3:
        raise ValueError(f"{path}: expected {samples * n * 3} floats, found {data.size}")
    return data.reshape(samples, n, 3).astype(np.float64), start, rate
