"""Tests of specbasis.io.npy_block: several .npy files read into one allocation.

The truth is each file read on its own (np.load's values): inside the block the same
samples, shape, order and errors, and the arrays views of one buffer.
"""

from __future__ import annotations

import numpy as np
import pytest

from specbasis.errors import SpecbasisError
from specbasis.io.npy import load_plain
from specbasis.io.npy_block import MIN_BLOCK, one_block
from specbasis.io.time import read_time


def root(a):
    while a.base is not None:
        a = a.base
    return a


@pytest.fixture()
def files(tmp_path):
    """Five recordings (rows time, force, response) of 1 MB each, 5 MB in all."""
    rng = np.random.default_rng(0)
    n = 40_000
    t = np.arange(n) / 1000.0
    paths = []
    for k in range(5):
        path = tmp_path / f"run_{k}.npy"
        np.save(path, np.vstack([t, rng.standard_normal((2, n))]))
        paths.append(path)
    assert sum(p.stat().st_size for p in paths) > MIN_BLOCK   # a block is made
    return paths


def test_files_read_in_one_block_are_those_read_alone_as_views_of_one_buffer(files):
    alone = [read_time(p, excitation=[1]) for p in files]
    with one_block(files):
        together = [read_time(p, excitation=[1]) for p in files]
    for a, b in zip(alone, together, strict=True):
        assert np.array_equal(a.data, b.data) and (a.fs, a.labels, a.t0) == (b.fs, b.labels, b.t0)
        assert not b.data.flags.writeable
    bases = {id(root(td.data)) for td in together}
    assert len(bases) == 1 and len({id(root(td.data)) for td in alone}) == len(alone)


def test_dtypes_and_orders_read_in_the_block_as_numpy_reads_them(files, tmp_path):
    rng = np.random.default_rng(1)
    arrays = {"i16": rng.integers(-999, 999, (3, 5_000)).astype(np.int16),
              "big": rng.standard_normal((3, 5_000)).astype(">f8"),
              "fortran": np.asfortranarray(rng.standard_normal((3, 5_000))),
              "complex": rng.standard_normal(4_001) + 1j,
              "bool": rng.random(7) > 0.5, "scalar": np.float32(2.5), "empty": np.zeros((0, 3))}
    paths = []
    for name, a in arrays.items():
        np.save(tmp_path / f"{name}.npy", a)
        paths.append(tmp_path / f"{name}.npy")
    with one_block([*files, *paths]):
        back = [load_plain(p) for p in paths]
        assert all(root(b) is root(back[0]) for b in back[:4])   # taken from the block
    for path, b in zip(paths, back, strict=True):
        ref = np.load(path)
        assert b.dtype == ref.dtype and b.shape == ref.shape and np.array_equal(b, ref)
        assert b.flags.f_contiguous == ref.flags.f_contiguous


def test_a_truncated_file_is_refused_in_the_block_as_alone(files):
    files[2].write_bytes(files[2].read_bytes()[:-100])
    with pytest.raises(SpecbasisError) as alone:
        read_time(files[2])
    with one_block(files), pytest.raises(SpecbasisError) as together:
        read_time(files[2])
    assert str(together.value) == str(alone.value) and "Failed to read all data" in str(
        alone.value)


def test_a_file_that_grew_or_a_budget_too_small_gets_its_own_array(files, monkeypatch):
    data = np.load(files[4])
    with one_block(files):
        np.save(files[4], np.hstack([data, data]))      # now larger than the block left
        grown = [load_plain(p) for p in files]
    assert np.array_equal(grown[4], np.hstack([data, data]))
    assert root(grown[4]) is not root(grown[0]) and root(grown[3]) is root(grown[0])
    monkeypatch.setenv("SPECBASIS_MAX_BYTES", str(MIN_BLOCK))   # one block would exceed it
    with one_block(files):
        alone = [load_plain(p) for p in files]
    assert len({id(root(a)) for a in alone}) == len(files)
