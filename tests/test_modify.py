"""Tests of specbasis.modify: structural modifications and their predicted FRFs."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import specbasis as sb
from helpers import rel
from specbasis.errors import MatrixPropertyError, NonFiniteError, ShapeError, SpecbasisError
from specbasis.examples import beam_translations, chain, clamped_beam, fabunmi_1988
from specbasis.modify import (
    CoordinateNotRetainedError,
    Modification,
    modified,
    parse_entry,
    predict_modification,
)

W = np.linspace(0.5, 8.0, 120)


def chain4(**damping) -> sb.System:
    return chain([1.0, 0.8, 1.2, 0.6], [10.0, 8.0, 12.0, 6.0], **damping)



# --------------------------------------------------------------------------- exactness


@pytest.mark.parametrize("weighting", ["none", "column-norm"])
def test_noise_free_identified_damping_predicts_the_modified_chain_exactly(weighting):
    truth = chain4(viscous=[0.6, 0.2, 0.5, 0.3])
    driven = [0, 2]
    data = sb.ResponseData.from_frf(truth.frf(W)[:, :, driven], W, inputs=driven)
    C = sb.identify_damping(data, truth.M, truth.K, model="viscous", weighting=weighting,
                            noise=0.0)
    model = sb.System(truth.M, truth.K, C=C)
    mod = Modification(dM=[(3, 3, 0.3)], dK=[(0, 3, 4.0), (0, 1, 4.0)], dC=[(1, 1, 0.5)])
    H_true = modified(truth, **mod.as_kwargs()).frf(W)
    assert rel(predict_modification(model, mod, W), H_true) < 1e-9
    # The modification changes the response: the comparison is not vacuous.
    assert rel(truth.frf(W), H_true) > 0.3


def test_noise_free_complex_stiffness_predicts_the_modified_paper_example_exactly():
    truth = fabunmi_1988()
    w = np.linspace(0.1, 8.0, 150)
    Kc = sb.identify_complex_stiffness(sb.ResponseData.from_frf(truth.frf(w), w), truth.M,
                                       weighting="none", noise=0.0)
    model = sb.System(truth.M, Kc.real, D=Kc.imag)
    mod = {"dM": [(2, 2, 0.4)], "dK": [(0, 2, 0.5)]}
    assert rel(predict_modification(model, mod, w), modified(truth, **mod).frf(w)) < 1e-9


# --------------------------------------------------------------------------- forms


def test_entry_list_and_matrix_forms_agree():
    s = chain4(viscous=[0.6, 0.2, 0.5, 0.3], hysteretic=[0.1, 0.1, 0.2, 0.1])
    entries = {
        "dM": [(3, 3, 0.3), (1, 1, 0.1)],
        "dK": [(0, 3, 4.0), (2, 2, 1.5), (0, 3, 1.0)],  # repeated entries add up
        "dC": [(1, 2, 0.5)],
        "dD": [(0, 0, 0.2)],
    }
    dM = np.diag([0.0, 0.1, 0.0, 0.3])
    dK = np.zeros((4, 4))
    dK[0, 0] = dK[3, 3] = 5.0
    dK[0, 3] = dK[3, 0] = -5.0
    dK[2, 2] = 1.5
    dC = np.zeros((4, 4))
    dC[1, 1] = dC[2, 2] = 0.5
    dC[1, 2] = dC[2, 1] = -0.5
    dD = np.diag([0.2, 0.0, 0.0, 0.0])
    a = modified(s, **entries)
    b = modified(s, dM=dM, dK=dK, dC=dC, dD=dD)
    c = modified(s, dM=sp.csr_array(dM), dK=dK, dC=dC, dD=dD)
    for name in "MKCD":
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-15)
        assert not sp.issparse(getattr(c, name))  # a sparse change of a dense model
        np.testing.assert_allclose(getattr(c, name), getattr(b, name), rtol=0, atol=1e-15)
    np.testing.assert_allclose(a.K - s.K, dK, atol=1e-15)


def test_modified_leaves_the_original_and_no_modification_is_a_copy():
    s = chain4(viscous=[0.6, 0.2, 0.5, 0.3])
    K0 = s.K.copy()
    modified(s, dK=[(0, 1, 2.0)])
    np.testing.assert_array_equal(s.K, K0)
    same = modified(s)
    assert same is not s
    np.testing.assert_array_equal(same.K, s.K)


def test_damper_added_to_a_hysteretic_model_makes_it_both():
    s = chain4(hysteretic=[0.6, 0.2, 0.5, 0.3])
    m = modified(s, dC=[(1, 1, 0.5)])
    assert m.C is not None and m.D is not None
    np.testing.assert_array_equal(m.D, s.D)
    assert m.C[1, 1] == 0.5 and np.count_nonzero(m.C) == 1
    undamped = modified(chain4(), dD=[(0, 1, 0.2)])
    assert undamped.C is None and undamped.D[0, 1] == -0.2


def test_softening_within_the_structure_is_allowed():
    s = chain4()
    m = modified(s, dK=[(0, 1, -4.0)])  # the spring between 0 and 1 from 8 to 4
    assert m.K[0, 1] == -4.0
    assert np.all(m.natural_frequencies() > 0)


# --------------------------------------------------------------------------- sparse


def test_sparse_model_stays_sparse_and_matches_the_dense_one():
    dense, sparse = clamped_beam(20), clamped_beam(20, sparse=True)
    tip = int(beam_translations(20)[-1])
    dK = np.zeros((dense.n, dense.n))
    dK[10, 10] = 50.0
    kwargs = {"dM": [(tip, tip, 0.1)], "dK": dK, "dC": [(tip, 10, 0.05)]}
    a, b = modified(sparse, **kwargs), modified(dense, **kwargs)
    assert a.is_sparse and sp.issparse(a.M) and sp.issparse(a.K) and sp.issparse(a.C)
    assert not b.is_sparse
    for name in "MKC":
        np.testing.assert_allclose(getattr(a, name).toarray(), getattr(b, name), atol=1e-12)
    w = np.linspace(1.0, 60.0, 20)
    np.testing.assert_allclose(a.frf(w, [tip]), b.frf(w, [tip]), rtol=1e-9)


def test_sparse_indefinite_results_are_refused_without_densifying():
    beam = clamped_beam(20, sparse=True)
    with pytest.raises(MatrixPropertyError, match="dK: makes K indefinite"):
        modified(beam, dK=[(0, 0, -1e9)])
    dM = sp.csr_array(([-10.0], ([4], [4])), shape=(beam.n, beam.n))
    with pytest.raises(MatrixPropertyError, match="dM: makes M indefinite"):
        modified(beam, dM=dM)


# --------------------------------------------------------------------------- condensed


@pytest.fixture(scope="module")
def condensed_beam():
    full = clamped_beam(20)
    retained = [int(beam_translations(20)[k]) for k in (4, 9, 14, 19)]  # 8, 18, 28, 38
    w = np.linspace(1.0, 150.0, 200)
    return full, sb.condense(full.M, full.K, retained, w), w


def test_condensed_model_is_modified_at_full_model_coordinates(condensed_beam):
    full, reduced, w = condensed_beam
    tip, mid = reduced.retained[-1], reduced.retained[1]
    mod = Modification(dM=[(tip, tip, 0.1)], dK=[(mid, tip, 20.0)])
    H, new = predict_modification(reduced, mod, w, return_model=True)
    local = modified(reduced, dM=[(3, 3, 0.1)], dK=[(1, 3, 20.0)])
    np.testing.assert_allclose(new.M, local.M)
    np.testing.assert_allclose(new.K, local.K)
    assert new.retained == reduced.retained
    np.testing.assert_allclose(H, local.frf(w))
    # Output coordinates are in the full numbering too.
    Ht = predict_modification(reduced, mod, w, coordinates=[tip])
    np.testing.assert_allclose(Ht[:, 0, 0], H[:, 3, 3])
    # The reduced prediction follows the modified full beam's first mode.
    wn_full = mod.apply(full).natural_frequencies()[0]
    assert abs(new.natural_frequencies()[0] - wn_full) / wn_full < 1e-2


def test_not_retained_coordinate_is_an_error_naming_it(condensed_beam):
    _, reduced, w = condensed_beam
    with pytest.raises(CoordinateNotRetainedError, match=r"coordinate\(s\) \[9\]") as exc:
        predict_modification(reduced, Modification(dM=[(9, 9, 0.1)]), w)
    assert exc.value.coordinates == (9,)
    with pytest.raises(CoordinateNotRetainedError, match=r"coordinates: \[7\]"):
        predict_modification(reduced, Modification(dM=[(8, 8, 0.1)]), w, coordinates=[7])
    # modified() takes the model's own numbering and says so.
    with pytest.raises(ShapeError, match="dM: .*condensed"):
        modified(reduced, dM=[(38, 38, 0.1)])


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"dM": [(4, 4, 0.1)]}, ShapeError, r"dM: entry 0 .* coordinate 4, outside .*0\.\.3"),
        ({"dK": [(0, 7, 1.0)]}, ShapeError, r"dK: .*coordinate 7"),
        ({"dC": [(-1, 0, 1.0)]}, ShapeError, "dC: .*>= 0"),
        ({"dK": np.eye(3)}, ShapeError, r"dK: .*shape \(4, 4\), got shape \(3, 3\)"),
        ({"dM": np.ones(4)}, ShapeError, "dM: .*shape"),
        ({"dD": [(0, 0)]}, ShapeError, r"dD: entry 0 .*\(i, j, value\)"),
        ({"dK": [(0.0, 0, 1.0)]}, ShapeError, "dK: .*integer"),
        ({"dK": (1, 1, 2.0)}, ShapeError, "dK: entry 0"),
        ({"dM": [(2, 2, -0.1)]}, MatrixPropertyError, "dM: .*negative mass"),
        ({"dM": [(1, 2, 0.1)]}, MatrixPropertyError, "dM: .*connects two coordinates"),
        ({"dM": -2.0 * np.eye(4)}, MatrixPropertyError, "dM: makes M indefinite"),
        ({"dK": [(1, 2, -30.0)]}, MatrixPropertyError, "dK: makes K indefinite"),
        ({"dC": [(0, 0, -0.1)]}, MatrixPropertyError, "dC: makes C indefinite"),
        ({"dC": [(0, 0, np.nan)]}, NonFiniteError, "dC: .*nan"),
        ({"dD": np.full((4, 4), np.inf)}, NonFiniteError, "dD"),
        ({"dK": np.triu(np.ones((4, 4)))}, MatrixPropertyError, "dK: must be symmetric"),
        ({"dK": np.eye(4) * 1j}, MatrixPropertyError, "dK: must be real"),
    ],
)
def test_bad_modifications_are_clear_errors(kwargs, error, match):
    with pytest.raises(error, match=match):
        modified(chain4(), **kwargs)


def test_errors_are_specbasis_errors_and_value_errors():
    with pytest.raises(SpecbasisError):
        modified("not a system", dM=[(0, 0, 1.0)])
    with pytest.raises(ValueError):
        modified(chain4(), dM=[(9, 9, 1.0)])
    with pytest.raises(SpecbasisError, match="modification: unknown key"):
        predict_modification(chain4(), {"dX": [(0, 0, 1.0)]}, W)


def test_modification_validates_entries_at_construction():
    with pytest.raises(MatrixPropertyError, match="dM: .*negative mass"):
        Modification(dM=[(0, 0, -1.0)])
    with pytest.raises(NonFiniteError, match="dK"):
        Modification(dK=[(0, 1, float("inf"))])


# --------------------------------------------------------------------------- CLI syntax


def test_cli_syntax_parses_into_entries():
    mod = Modification.from_cli(add_mass=["3:0.4"], add_spring=["2-4:3.0", "1:2"],
                                ground_spring=["5:1e3"], add_damper=["0-1:0.1,2:0.2"])
    assert mod.dM == ((3, 3, 0.4),)
    assert mod.dK == ((2, 4, 3.0), (1, 1, 2.0), (5, 5, 1000.0))
    assert mod.dC == ((0, 1, 0.1), (2, 2, 0.2))
    assert mod.coordinates == (0, 1, 2, 3, 4, 5)
    assert mod.describe()[0] == "point mass 0.4 at coordinate 3"
    names = {3: "40:+Z", 2: "12:+Z"}
    assert mod.describe(names.get)[:2] == ["point mass 0.4 at coordinate 3 (40:+Z)",
                                          "spring 3 between coordinates 2 (12:+Z) and 4"]
    assert parse_entry("2-4:-1.5", "--add-spring") == [(2, 4, -1.5)]


@pytest.mark.parametrize(
    ("option", "text", "match"),
    [
        ("add_mass", "3", "--add-mass: .*lacks ':VALUE'"),
        ("add_mass", "2-4:0.1", "--add-mass: .*two coordinates"),
        ("add_mass", "3:-0.1", "--add-mass: .*negative mass"),
        ("add_spring", "a-4:1", "--add-spring: .*coordinate"),
        ("add_spring", "2-2:1", "--add-spring: .*to itself"),
        ("ground_spring", "2-3:1", "--ground-spring: .*two coordinates"),
        ("add_damper", "1:x", "--add-damper: .*not a number"),
        ("add_damper", "1:nan", "--add-damper: .*non-finite"),
    ],
)
def test_cli_syntax_errors_name_the_option(option, text, match):
    with pytest.raises(SpecbasisError, match=match):
        Modification.from_cli(**{option: [text]})


def test_plot_prediction_draws_original_and_predicted():
    from specbasis.plots import plot_prediction

    s = chain4(viscous=[0.6, 0.2, 0.5, 0.3])
    mod = Modification(dM=[(3, 3, 0.3)])
    H0, H1 = s.frf(W), mod.apply(s).frf(W)
    fig = plot_prediction(W, H0[:, [0, 3], [0, 3]].T, H1[:, [0, 3], [0, 3]].T,
                          ["H[0,0]", "H[3,3]"],
                          natural_frequencies=(s.natural_frequencies(),
                                               mod.apply(s).natural_frequencies()))
    assert len(fig.axes) == 2
    assert len(fig.axes[0].get_lines()) >= 4


def test_system_modified_method_equals_the_function():
    from specbasis import System, modified
    from specbasis.examples import chain

    s = chain([1.0, 2.0, 1.5], [10.0, 20.0, 15.0], viscous=[0.1, 0.2, 0.1])
    a = s.modified(dM=[(2, 2, 0.4)], dK=[(0, 1, 3.0)])
    b = modified(s, dM=[(2, 2, 0.4)], dK=[(0, 1, 3.0)])
    assert isinstance(a, System)
    np.testing.assert_array_equal(a.M, b.M)
    np.testing.assert_array_equal(a.K, b.K)
    assert a.M[2, 2] == s.M[2, 2] + 0.4 and a.K[0, 1] == s.K[0, 1] - 3.0


def test_parse_entry_with_labels_splits_at_the_joining_dash_and_the_last_colon():
    from specbasis.modify import parse_entry

    table = {"12:+Z": 0, "12:-Z": 1, "13:-Z": 2, "=7": 3}

    def coordinate(token):
        if token.isdigit():
            return int(token)
        return table[token]

    assert parse_entry("12:+Z:0.4", "--add-mass", "mass", coordinate) == [(0, 0, 0.4)]
    assert parse_entry("12:-Z-13:-Z:-3e4", "--add-spring", "either", coordinate) == [
        (1, 2, -3e4)]
    assert parse_entry("=7-5:2,4:1", "--add-spring", "either", coordinate) == [
        (3, 5, 2.0), (4, 4, 1.0)]
    # Without a callback, indices only, as before.
    assert parse_entry("2-4:3.0") == [(2, 4, 3.0)]
