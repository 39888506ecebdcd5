"""core.pointcache.PC2Writer: a point cache written one frame at a time.

Oracles: ``read_pc2`` and the byte layout (a 32-byte header, 12 bytes per point and frame), so
how much of a cache is on disk can be read off the temporary file's size."""

import os

import numpy as np
import pytest

from core import pointcache
from sampling import assert_close, expect_value_error

FLOAT32_ATOL = 1e-6  # O(1) coordinates rounded to float32 (2^-24 relative)
HEADER_BYTES = 32


def test_streamed_frames_read_back_with_header_fields(rng, tmp_path):
    P = rng.normal(size=(6, 7, 3))
    path = tmp_path / "stream.pc2"
    writer = pointcache.PC2Writer(path, 7, start=3.0, rate=1.0)
    sizes = []
    for frame in P:
        writer.append(frame)
        sizes.append(os.path.getsize(writer.temp_path))
    assert not path.exists(), "the target appears only when the writer is closed"
    assert writer.close() == os.fspath(path)
    # Every frame reached the file as it was appended: the file grew by one frame each time.
    assert sizes == [HEADER_BYTES + 7 * 12 * (k + 1) for k in range(6)]
    out, start, rate = pointcache.read_pc2(path)
    assert out.shape == P.shape and (start, rate) == (3.0, 1.0)
    assert_close(out, P, FLOAT32_ATOL)
    assert os.listdir(tmp_path) == ["stream.pc2"], "no temporary file is left behind"


def test_write_pc2_and_the_stream_write_the_same_bytes(rng, tmp_path):
    P = rng.normal(size=(3, 4, 3))
    pointcache.write_pc2(tmp_path / "a.pc2", P, start=2.0, rate=0.5)
    with pointcache.PC2Writer(tmp_path / "b.pc2", 4, start=2.0, rate=0.5) as writer:
        for frame in P:
            writer.append(frame)
    assert (tmp_path / "a.pc2").read_bytes() == (tmp_path / "b.pc2").read_bytes()


def test_an_error_inside_the_stream_keeps_the_old_file(rng, tmp_path):
    path = tmp_path / "old.pc2"
    old = rng.normal(size=(2, 4, 3))
    pointcache.write_pc2(path, old)
    before = path.read_bytes()
    with pytest.raises(RuntimeError):
        with pointcache.PC2Writer(path, 4) as writer:
            writer.append(rng.normal(size=(4, 3)))
            raise RuntimeError("the bake failed at frame 2")
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["old.pc2"]


def test_a_bad_frame_is_refused_and_abort_leaves_nothing(rng, tmp_path):
    path = tmp_path / "new.pc2"
    writer = pointcache.PC2Writer(path, 4)
    writer.append(rng.normal(size=(4, 3)))
    expect_value_error(writer.append, (np.zeros((5, 3)),), must_contain="expected shape")
    bad = np.zeros((4, 3))
    bad[2, 1] = np.inf
    expect_value_error(writer.append, (bad,))
    writer.abort()
    assert os.listdir(tmp_path) == []


def test_an_empty_stream_is_refused_and_leaves_nothing(tmp_path):
    writer = pointcache.PC2Writer(tmp_path / "empty.pc2", 3)
    expect_value_error(writer.close, (), must_contain="at least one frame")
    assert os.listdir(tmp_path) == []
    expect_value_error(pointcache.PC2Writer, (tmp_path / "none.pc2", 0),
                       must_contain="at least one point")
