"""The .npy header read without numpy's parser, for the headers numpy writes.

The truth is numpy's own parser (np.lib.format.read_array_header_1_0/2_0): on every
header numpy writes, specbasis.io._common.npy_header gives its shape, order and dtype;
on headers written otherwise it answers as numpy does or leaves them to it.
"""

from __future__ import annotations

import io

import numpy as np
import pytest

from specbasis.io._common import npy_header


def numpy_header(raw: bytes):
    fh = io.BytesIO(raw)
    fmt = np.lib.format
    version = fmt.read_magic(fh)
    read = fmt.read_array_header_1_0 if version[0] == 1 else fmt.read_array_header_2_0
    try:
        shape, fortran, dtype = read(fh)
    except ValueError:
        return None
    return None if dtype.hasobject else (version, shape, fortran, dtype)


def written(array, version=None) -> bytes:
    fh = io.BytesIO()
    np.lib.format.write_array(fh, array, version=version)
    return fh.getvalue()


ARRAYS = [np.zeros((6, 25_600)), np.zeros(5, dtype=np.int16), np.float32(1.0),
          np.zeros((0, 3), dtype=">c16"), np.asfortranarray(np.zeros((3, 4))),
          np.zeros((2, 3, 4), dtype=bool), np.zeros(10, dtype="S7"), np.zeros(3, dtype="<U4"),
          np.zeros(4, dtype="V8"), np.zeros(3, dtype="M8[ns]"), np.zeros(1, dtype=np.uint64),
          np.zeros(3, dtype=[("a", "<f8"), ("b", "<i4")])]


@pytest.mark.parametrize("version", [(1, 0), (2, 0)])
def test_headers_numpy_writes_read_as_numpy_reads_them(version):
    for array in ARRAYS:
        raw = written(array, version)
        fh = io.BytesIO(raw)
        assert npy_header(fh) == numpy_header(raw), array.dtype
        assert fh.read() == raw[len(raw) - array.nbytes:]   # left at the first data byte


def test_simple_headers_do_not_need_numpys_parser(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("numpy's parser called")

    simple = [a for a in ARRAYS if a.dtype.names is None and "[" not in a.dtype.str]
    expected = [numpy_header(written(a)) for a in simple]
    monkeypatch.setattr(np.lib.format, "read_array_header_1_0", refuse)
    monkeypatch.setattr(np.lib.format, "read_array_header_2_0", refuse)
    assert len(simple) == 10
    assert [npy_header(io.BytesIO(written(a))) for a in simple] == expected


@pytest.mark.filterwarnings("ignore:Reading `.npy` or `.npz` file required additional")
@pytest.mark.parametrize("shape_text", [b"(05, 3)", b"(5)", b"(5, )", b"(5,3)", b"( 5,)",
                                        b"(5L,)", b"(-5,)", b"[5]", b"(5,\t3)"])
def test_headers_numpy_does_not_write_are_judged_as_numpy_judges_them(shape_text):
    raw = written(np.zeros((5, 3)))
    header_len = int.from_bytes(raw[8:10], "little")
    text = raw[10:10 + header_len].replace(b"(5, 3)", shape_text).rstrip(b" \n")
    text = text.ljust(header_len - 1) + b"\n"
    damaged = raw[:10] + text + raw[10 + header_len:]
    assert npy_header(io.BytesIO(damaged)) == numpy_header(damaged)
