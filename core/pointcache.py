"""The PC2 point-cache format that Blender's Mesh Cache modifier plays.

Layout (little-endian): the 12 bytes ``b"POINTCACHE2\\0"``, int32 version (1), int32 point
count, float32 start frame, float32 sample rate (frames per sample), int32 sample count, then
float32 x, y, z of every point for every sample.

``PC2Writer`` streams a cache frame by frame (memory does not grow with the frame count) into
a temporary file beside the target, renamed over it only when the writer is closed cleanly;
``write_pc2`` writes frames already in memory through it.
"""

import os
import struct
import tempfile

import numpy as np

from . import _checks

_MAGIC = b"POINTCACHE2\0"
_HEADER = struct.Struct("<12siiffi")


# The sample count sits in the last 4 bytes of the header.
_COUNT_OFFSET = _HEADER.size - 4


class PC2Writer:
    """Write a PC2 file one frame at a time: the header first, each ``append``ed frame as
    float32 at once (flushed to the file), the sample count fixed up by ``close``.

    The frames go to a temporary file in the target's folder (``temp_path``); ``close``
    renames it to ``path``, replacing an older file only then. ``abort`` (or leaving a
    ``with`` block by an exception) deletes the temporary file and leaves any older file as it
    was. A cache needs at least one frame: closing an empty writer raises ValueError.
    """

    def __init__(self, path, points, start=1.0, rate=1.0):
        points = int(points)
        if points < 1:
            raise ValueError(f"a point cache needs at least one point, got {points}")
        self.path = os.fspath(path)
        self.points = points
        self.samples = 0
        folder = os.path.dirname(os.path.abspath(self.path))
        fd, self.temp_path = tempfile.mkstemp(
            prefix="." + os.path.basename(self.path) + ".", suffix=".part", dir=folder)
        self._fh = os.fdopen(fd, "wb")
        try:
            self._fh.write(_HEADER.pack(_MAGIC, 1, points, float(start), float(rate), 0))
            self._fh.flush()
        except BaseException:
            self.abort()
            raise

    def append(self, positions):
        """Add the next frame, ``(points, 3)`` positions (checked: finite, right shape)."""
        if self._fh is None:
            raise ValueError("the point cache is already closed")
        P = _checks.batch(positions, (3,), "frame")
        if P.shape != (self.points, 3):
            raise ValueError(f"frame {self.samples}: expected shape ({self.points}, 3), "
                             f"got {P.shape}")
        self._fh.write(np.ascontiguousarray(P, dtype="<f4").tobytes())
        self._fh.flush()  # on disk now, not held in a buffer
        self.samples += 1

    def close(self):
        """Fix the sample count and move the file into place; returns ``path``."""
        if self._fh is None:
            raise ValueError("the point cache is already closed")
        try:
            if self.samples < 1:
                raise ValueError("a point cache needs at least one frame")
            self._fh.seek(_COUNT_OFFSET)
            self._fh.write(struct.pack("<i", self.samples))
            self._fh.close()
            self._fh = None
            os.chmod(self.temp_path, 0o666 & ~_umask())  # mkstemp made it private
            os.replace(self.temp_path, self.path)
        except BaseException:
            self.abort()
            raise
        return self.path

    def abort(self):
        """Drop the temporary file; the target path is left as it was."""
        if self._fh is not None:
            self._fh.close()
            self._fh = None
        if os.path.exists(self.temp_path):
            os.remove(self.temp_path)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_pc2(path, frames, start=1.0, rate=1.0):
    """Write ``frames (samples, n, 3)`` positions to ``path``."""
    P = _checks.batch(frames, (3,), "frames")
    if P.ndim != 3 or P.shape[0] < 1 or P.shape[1] < 1:
        raise ValueError(f"frames: expected shape (samples, n, 3), got {P.shape}")
    with PC2Writer(path, P.shape[1], start=start, rate=rate) as writer:
        for frame in P:
            writer.append(frame)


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
