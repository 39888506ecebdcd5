"""core.pointcache: the PC2 files Blender's Mesh Cache modifier plays.

Oracle: the layout written out here with struct (12-byte magic, int32 version, int32 points,
float32 start, float32 rate, int32 samples, then float32 xyz), independent of the module."""

import struct

import numpy as np
import pytest

from core import pointcache
from sampling import assert_close, expect_value_error

# Positions are stored as float32: a round trip rounds to 24 bits, a relative error <= 2^-24
# (6e-8); coordinates here are O(1), so 1e-6 absolute.
FLOAT32_ATOL = 1e-6


def frames(rng, samples=4, points=5):
    return rng.normal(size=(samples, points, 3))


def test_round_trip_with_header_fields(rng, tmp_path):
    P = frames(rng)
    path = tmp_path / "cache.pc2"
    pointcache.write_pc2(path, P, start=12.0, rate=0.5)
    out, start, rate = pointcache.read_pc2(path)
    assert out.shape == P.shape and out.dtype == np.float64
    assert_close(out, P, FLOAT32_ATOL)
    assert (start, rate) == (12.0, 0.5)  # both exact in float32


def test_file_layout_is_pc2(rng, tmp_path):
    P = frames(rng, samples=3, points=2)
    path = tmp_path / "cache.pc2"
    pointcache.write_pc2(path, P, start=1.0, rate=2.0)
    data = path.read_bytes()
    header = struct.unpack("<12siiffi", data[:32])
    assert header == (b"POINTCACHE2\0", 1, 2, 1.0, 2.0, 3)
    assert len(data) == 32 + 3 * 2 * 3 * 4
    body = np.frombuffer(data[32:], dtype="<f4").reshape(3, 2, 3)
    assert_close(body.astype(float), P, FLOAT32_ATOL)


def test_defaults_start_at_frame_one_every_frame(rng, tmp_path):
    path = tmp_path / "cache.pc2"
    pointcache.write_pc2(path, frames(rng))
    _, start, rate = pointcache.read_pc2(path)
    assert (start, rate) == (1.0, 1.0)


def test_reads_a_file_written_by_another_tool(tmp_path):
    P = np.arange(2 * 3 * 3, dtype="<f4").reshape(2, 3, 3)
    path = tmp_path / "other.pc2"
    path.write_bytes(struct.pack("<12siiffi", b"POINTCACHE2\0", 1, 3, -5.0, 0.25, 2)
                     + P.tobytes())
    out, start, rate = pointcache.read_pc2(path)
    assert_close(out, P.astype(float), 0.0)
    assert (start, rate) == (-5.0, 0.25)


@pytest.mark.parametrize("shape", [(5, 3), (2, 5, 2), (0, 4, 3)], ids=["2d", "xy", "empty"])
def test_write_rejects_bad_frames(tmp_path, shape):
    path = tmp_path / "bad.pc2"
    expect_value_error(pointcache.write_pc2, (path, np.zeros(shape)), must_contain="expected")
    assert not path.exists(), "a refused write must not leave a file behind"


def test_write_rejects_non_finite_positions(tmp_path):
    P = np.zeros((2, 3, 3))
    P[1, 2, 0] = np.nan
    expect_value_error(pointcache.write_pc2, (tmp_path / "nan.pc2", P))


def _write(path, header, body=b""):
    path.write_bytes(header + body)
    return path


@pytest.mark.parametrize("case", ["short_header", "bad_magic", "truncated_body", "extra_body"])
def test_read_rejects_broken_files(tmp_path, case):
    good = struct.pack("<12siiffi", b"POINTCACHE2\0", 1, 2, 1.0, 1.0, 3)
    body = np.zeros(2 * 3 * 3, dtype="<f4").tobytes()
    path = tmp_path / f"{case}.pc2"
    if case == "short_header":
        _write(path, good[:20])
        words = "header"
    elif case == "bad_magic":
        _write(path, b"POINTCACHE1\0" + good[12:], body)
        words = "not a pc2"
    elif case == "truncated_body":
        _write(path, good, body[:-4])
        words = "expected 18"
    else:
        _write(path, good, body + body[:12])
        words = "expected 18"
    expect_value_error(pointcache.read_pc2, (path,), must_contain=words)
