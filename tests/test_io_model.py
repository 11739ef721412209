"""Model files: a System and its diagnostics in one .npz, round trip."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from specbasis import SpecbasisError, System
from specbasis.examples import random_system
from specbasis.io.model import read_model, write_model


def test_model_round_trip_is_exact(tmp_path):
    s = random_system(4, rng=2, damping="both")
    model = System(s.M, s.K, C=s.C, D=s.D, retained=[3, 7, 11, 20])
    path = write_model(tmp_path / "m.npz", model, info={"rank": np.int64(4), "x": [1.5]})
    back, info = read_model(path, with_info=True)
    for name in ("M", "K", "C", "D"):
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name))
    assert back.retained == (3, 7, 11, 20)
    assert info == {"rank": 4, "x": [1.5]}


def test_model_without_damping_or_retained_reads_back_none(tmp_path):
    s = random_system(3, rng=1, damping=None)
    back = read_model(write_model(tmp_path / "m.npz", System(s.M, s.K)))
    assert back.C is None and back.D is None and back.retained is None


def test_model_file_errors_name_the_problem(tmp_path):
    s = random_system(3, rng=1, damping=None)
    with pytest.raises(SpecbasisError, match=r"\.npz"):
        write_model(tmp_path / "m.mat", System(s.M, s.K))
    with pytest.raises(SpecbasisError, match="sparse"):
        write_model(tmp_path / "m.npz", System(sp.csr_array(s.M), sp.csr_array(s.K)))
    with pytest.raises(SpecbasisError, match="no such model file"):
        read_model(tmp_path / "missing.npz")
    np.savez(tmp_path / "only_m.npz", M=s.M)
    with pytest.raises(SpecbasisError, match=r"lacks \['K'\]"):
        read_model(tmp_path / "only_m.npz")


def test_model_labels_round_trip_and_are_checked(tmp_path):
    from specbasis.io.model import read_model_labels

    system = System(np.diag([1.0, 2.0]), np.array([[3.0, -1.0], [-1.0, 2.0]]))
    path = write_model(tmp_path / "m.npz", system, labels=["1:+Z", "7:+Y"])
    assert read_model_labels(path) == ["1:+Z", "7:+Y"]
    assert read_model(path).n == 2
    assert read_model_labels(write_model(tmp_path / "n.npz", system)) is None
    with pytest.raises(SpecbasisError, match="expected 2 distinct labels"):
        write_model(tmp_path / "x.npz", system, labels=["1:+Z", "1:+Z"])
    np.savez(tmp_path / "bad.npz", M=system.M, K=system.K, labels=np.arange(2))
    with pytest.raises(SpecbasisError, match="not strings"):
        read_model_labels(tmp_path / "bad.npz")
