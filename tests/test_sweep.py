"""Tests of specbasis.sweep: exact and modal band FRF sweeps, executors, progress, errors."""

from __future__ import annotations

import functools
import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from specbasis.errors import SpecbasisError
from specbasis.examples import grid_frame, grid_frame_dof
from specbasis.sweep import AUTO_RULE, SweepResult, SweepWarning
from specbasis.sweep.api import auto_choice
from specbasis.sweep.operators import Operators
from specbasis.sweep.runner import one_blas_thread
from specbasis.system import System

NX = 24  # grid_frame(24, 24): 1656 DOFs clamped-edge, 1728 free-free
N_LINES = 60
SUPPORTS = ("clamped-edge", "free")
DAMPINGS = (None, "viscous", "hysteretic")


def same(H, H_ref, tol=1e-10):
    """Equal up to rounding: the BLAS thread count (threadpoolctl) may reorder sums."""
    return np.abs(H - H_ref).max() <= tol * np.abs(H_ref).max()


def rel_errors(H, H_ref):
    """Per-line relative error ||H_f - H_ref_f||_F / ||H_ref_f||_F, as the sweep defines it."""
    return np.linalg.norm(H - H_ref, axis=(1, 2)) / np.linalg.norm(H_ref, axis=(1, 2))


def frame_coordinates(nx, support, rows=3, cols=3):
    i0 = 1 if support == "clamped-edge" else 0
    nodes = [(int(i), int(j)) for i in np.linspace(i0, nx - 1, rows).round()
             for j in np.linspace(0, nx - 1, cols).round()]
    return [grid_frame_dof(nx, nx, i, j, "uv"[k % 2], support=support)
            for k, (i, j) in enumerate(nodes)]


def damped(base: System, nx: int, support: str, damping: str | None, top: float) -> System:
    """Non-proportional damping: C = a M + b K + two dashpots, or D = 0.02 K + a lossy patch."""
    n, M, K = base.n, base.M, base.K
    C = D = None
    if damping == "viscous":
        mid = 0.5 * top
        dash = [grid_frame_dof(nx, nx, nx // 3, nx // 3, "u", support=support),
                grid_frame_dof(nx, nx, nx - 1, nx - 1, "v", support=support)]
        C = 0.01 * mid * M + (0.01 / mid) * K + sp.csr_array(
            (np.full(2, 0.5), (dash, dash)), shape=(n, n))
    elif damping == "hysteretic":
        mask = np.zeros(n)
        for i in range(nx // 2, nx // 2 + 4):
            for j in range(nx // 2, nx // 2 + 4):
                for c in ("u", "v", "theta"):
                    mask[grid_frame_dof(nx, nx, i, j, c, support=support)] = 1.0
        P = sp.diags_array(mask)
        D = 0.02 * K + 0.2 * (P @ K @ P)
    return System(M, K, C=C, D=D)


@functools.cache
def case(support: str, damping: str | None):
    """Frame model, coordinates, a band holding ten elastic modes, and its exact sweep."""
    base = grid_frame(NX, NX, support=support)
    n_rigid = 3 if support == "free" else 0
    lam = spla.eigsh(sp.csc_array(base.K), k=n_rigid + 11, M=sp.csc_array(base.M),
                     sigma=-1e-2, which="LM", return_eigenvectors=False)
    wn = np.sqrt(np.clip(np.sort(lam), 0.0, None))[n_rigid:]
    top = 0.5 * (wn[9] + wn[10])
    system = damped(base, NX, support, damping, top)
    coords = frame_coordinates(NX, support)
    w = np.linspace(0.05 * top, top, N_LINES)
    exact = system.frf_sweep(w, coordinates=coords, method="exact")
    return system, coords, w, exact


# --------------------------------------------------------------------------- exact


@pytest.mark.parametrize("support", SUPPORTS)
def test_sparse_exact_sweep_equals_dense_batched_solve(support):
    base = grid_frame(10, 10, support=support)  # 270 / 300 DOFs
    n = base.n
    rng = np.random.default_rng(0)
    far = rng.choice(n, 2, replace=False)
    # A dashpot between two distant DOFs puts C entries outside the pattern of K and M.
    link = sp.csr_array(([0.3, -0.3, -0.3, 0.3], ([far[0], far[0], far[1], far[1]],
                                                   [far[0], far[1], far[0], far[1]])),
                        shape=(n, n))
    C = 0.02 * base.M + 1e-4 * base.K + link
    D = 0.01 * base.K
    sparse = System(base.M, base.K, C=C, D=D)
    dense = System(base.M.toarray(), base.K.toarray(), C=C.toarray(), D=D.toarray())
    coords = frame_coordinates(10, support)
    w = np.linspace(0.5, 20.0, 30)
    H_sparse = sparse.frf_sweep(w, coordinates=coords, method="exact")
    H_dense = dense.frf_sweep(w, coordinates=coords, method="exact")
    assert H_sparse.method == H_dense.method == "exact"
    assert H_sparse.H.shape == (w.size, len(coords), len(coords))
    assert rel_errors(H_sparse.H, H_dense.H).max() < 1e-10


def test_exact_sweep_equals_a_fresh_factorisation_per_line():
    system, coords, w, exact = case("clamped-edge", "viscous")
    E = np.zeros((system.n, len(coords)), dtype=complex)
    E[coords, np.arange(len(coords))] = 1.0
    for f in (0, 37, N_LINES - 1):
        Z = sp.csc_array(system.K - w[f] ** 2 * system.M + 1j * w[f] * system.C)
        with one_blas_thread():  # scipy's default COLAMD ordering: an independent path
            H = spla.splu(Z).solve(E)[coords]
        assert np.linalg.norm(exact.H[f] - H) <= 1e-11 * np.linalg.norm(H)


def test_frf_returns_only_the_receptance_of_frf_sweep():
    system, coords, w, exact = case("free", None)
    H = system.frf(w[:5], coordinates=coords, method="exact")
    np.testing.assert_array_equal(H, exact.H[:5])
    assert isinstance(exact, SweepResult)
    assert exact.error_estimate is None and exact.line_errors is None
    assert exact.n_modes == 0 and exact.timings["total"] > 0


# --------------------------------------------------------------------------- modal


@pytest.mark.parametrize("damping", DAMPINGS)
@pytest.mark.parametrize("support", SUPPORTS)
def test_modal_sweep_matches_exact_and_its_estimate_is_honest(support, damping):
    system, coords, w, exact = case(support, damping)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SweepWarning)
        fast = system.frf_sweep(w, coordinates=coords, method="modal")
    assert fast.method == "modal" and fast.requested == "modal"
    err = rel_errors(fast.H, exact.H)
    assert err.max() <= 1e-6
    # The estimate is not smaller than the true error by more than 10x, nor absurdly large.
    assert fast.error_estimate <= 1e-6
    assert err.max() / 10 <= fast.error_estimate <= 1e3 * err.max()
    assert fast.line_errors.shape == (w.size,)
    # Per line too, wherever the error is above the rounding of the solves (~1e-11).
    above = err > 1e-9
    assert above.any()
    assert np.all(fast.line_errors[above] >= err[above] / 10)
    assert fast.n_modes > 10 and fast.basis_size > fast.n_modes


def test_tighter_rtol_grows_the_basis_and_is_met():
    system, coords, w, exact = case("clamped-edge", None)
    loose = system.frf_sweep(w, coordinates=coords, method="modal", rtol=1e-4)
    tight = system.frf_sweep(w, coordinates=coords, method="modal", rtol=1e-10)
    assert tight.method == "modal" and tight.error_estimate <= 1e-10
    assert tight.basis_size > loose.basis_size
    assert rel_errors(tight.H, exact.H).max() <= 1e-9


def test_modal_falls_back_to_exact_with_a_warning_when_the_basis_is_capped():
    system, coords, w, exact = case("free", "viscous")
    with pytest.warns(SweepWarning, match="max_basis = 50.*falling back to the exact sweep"):
        result = system.frf_sweep(w, coordinates=coords, method="modal", max_basis=50)
    assert result.method == "exact" and result.requested == "modal"
    assert same(result.H, exact.H)


def test_modal_sweep_of_a_dense_model_matches_exact():
    base = grid_frame(12, 12, support="free", sparse=False)  # 432 DOFs
    system = System(base.M, base.K, D=0.02 * base.K)
    coords = frame_coordinates(12, "free")
    w = np.linspace(1.0, 20.0, 60)
    fast = system.frf_sweep(w, coordinates=coords, method="modal")
    exact = system.frf_sweep(w, coordinates=coords, method="exact")
    assert fast.method == "modal"
    assert rel_errors(fast.H, exact.H).max() <= 1e-6


# --------------------------------------------------------------------------- auto


def test_auto_rule_is_documented_and_applied():
    assert "dense" in AUTO_RULE and "5000" in AUTO_RULE
    dense = System(np.eye(3), 2 * np.eye(3))
    assert auto_choice(Operators.from_system(dense), 1000, 1)[0] == "exact"
    small = System(sp.eye_array(100, format="csr"), sp.eye_array(100, format="csr"))
    assert auto_choice(Operators.from_system(small), 1000, 1)[0] == "exact"
    big = System(sp.eye_array(6000, format="csr"), sp.eye_array(6000, format="csr"))
    ops = Operators.from_system(big)
    assert auto_choice(ops, 400, 20)[0] == "modal"
    assert auto_choice(ops, 29, 20)[0] == "exact"  # few lines
    assert auto_choice(ops, 40, 60)[0] == "exact"  # fewer lines than coordinates
    assert auto_choice(ops, 400, 301)[0] == "exact"  # R > L / 20


@functools.cache
def big_frame():
    return grid_frame(41, 41, support="free"), frame_coordinates(41, "free")  # 5043 DOFs


def test_auto_uses_modal_on_a_long_sparse_sweep_and_exact_on_a_short_one():
    system, coords = big_frame()
    w = np.linspace(0.1, 2.0, 300)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SweepWarning)
        long = system.frf_sweep(w, coordinates=coords)
    assert long.method == "modal" and long.requested == "auto"
    assert any("auto: modal" in note for note in long.notes)
    short = system.frf_sweep(w[:10], coordinates=coords)
    assert short.method == "exact"
    assert rel_errors(long.H[:10], short.H).max() <= 1e-6


def test_auto_abandons_a_modal_set_up_that_would_not_pay_quietly(monkeypatch):
    import specbasis.sweep.api as sweep

    monkeypatch.setattr(sweep, "AUTO_BUDGET", 1e-9)
    system, coords = big_frame()
    w = np.linspace(0.1, 2.0, 40)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SweepWarning)
        result = system.frf_sweep(w, coordinates=coords)
    assert result.method == "exact" and result.requested == "auto"
    assert any("would not pay" in note for note in result.notes)


def test_dense_auto_is_the_exact_batched_solve():
    base = grid_frame(6, 6, support="clamped-edge", sparse=False)
    w = np.linspace(1.0, 30.0, 25)
    assert base.frf_sweep(w, coordinates=[0, 7]).method == "exact"


# --------------------------------------------------------------------------- executors


@pytest.mark.parametrize("method", ["exact", "modal"])
def test_thread_pool_executor_equals_serial(method):
    system, coords, w, exact = case("clamped-edge", "viscous")
    serial = exact if method == "exact" else system.frf_sweep(w, coords, method=method)
    with ThreadPoolExecutor(max_workers=2) as pool:
        threaded = system.frf_sweep(w, coords, method=method, executor=pool, chunk_size=7)
    assert threaded.method == method
    assert same(threaded.H, serial.H)


def test_dask_local_cluster_equals_serial():
    distributed = pytest.importorskip("dask.distributed")
    system, coords, w, exact = case("free", "viscous")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        result = system.frf_sweep(w[:20], coords, method="exact", executor=client, chunk_size=4)
        modal = system.frf_sweep(w, coords, method="modal", executor=client)
    assert same(result.H, exact.H[:20])
    assert modal.method == "modal"
    assert rel_errors(modal.H, exact.H).max() <= 1e-6


class _DuckClient:
    """Anything with submit(fn, *args, **kw) -> future and gather(future) is accepted."""

    def __init__(self):
        self.calls = 0

    def submit(self, fn, *args):
        self.calls += 1
        return fn(*args)

    def gather(self, future):
        return future


def test_duck_typed_client_is_used():
    system, coords, w, exact = case("clamped-edge", None)
    client = _DuckClient()
    result = system.frf_sweep(w[:12], coords, method="exact", executor=client, chunk_size=5)
    assert client.calls == 3  # line 0 fixes the ordering; lines 1-11 in chunks of 5
    assert same(result.H, exact.H[:12])


# --------------------------------------------------------------------------- progress


@pytest.mark.parametrize("method", ["exact", "modal"])
def test_progress_is_printed_when_forced(method, capsys):
    system, coords, w, _ = case("clamped-edge", None)
    system.frf_sweep(w[:40], coords, method=method, progress=True)
    err = capsys.readouterr().err
    assert f"{method} sweep 40/40 lines (100 %)" in err
    assert err.endswith("\n")


@pytest.mark.parametrize("progress", [False, None])
def test_progress_is_silent_when_disabled_or_not_a_terminal(progress, capsys):
    system, coords, w, _ = case("clamped-edge", None)
    system.frf_sweep(w[:40], coords, method="exact", progress=progress)
    system.frf_sweep(w, coords, method="modal", progress=progress)
    captured = capsys.readouterr()
    assert captured.err == "" and captured.out == ""


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"method": "lanczos"}, "method: unknown FRF method 'lanczos'"),
        ({"method": None}, "method: unknown FRF method None"),
        ({"executor": "threads"}, "executor: expected None, a concurrent.futures.Executor"),
        ({"executor": 4}, "executor: "),
        ({"rtol": 0.0}, "rtol: expected a relative tolerance 0 < rtol < 1"),
        ({"rtol": 1.5}, "rtol: "),
        ({"rtol": float("nan")}, "rtol: "),
        ({"rtol": "tight"}, "rtol: "),
        ({"rtol": True}, "rtol: "),
        ({"progress": "yes"}, "progress: expected None"),
        ({"chunk_size": 0}, "chunk_size: expected a positive integer"),
        ({"chunk_size": 2.5}, "chunk_size: "),
        ({"cutoff": 0.9}, "cutoff: expected the ratio 1 < cutoff < 100"),
        ({"max_basis": -3}, "max_basis: expected a positive integer"),
    ],
)
def test_bad_arguments_are_refused_naming_them(kwargs, match):
    system = grid_frame(4, 4, support="clamped-edge")
    with pytest.raises(SpecbasisError, match=match):
        system.frf_sweep([1.0, 2.0], coordinates=[0, 1], **kwargs)


def test_all_coordinates_of_a_large_sparse_model_are_refused():
    system = grid_frame(40, 40, support="free")
    with pytest.raises(SpecbasisError, match="coordinates: is required for a sparse model"):
        system.frf([1.0])


# --------------------------------------------------------------------------- singular lines


def fixed_chain(n_masses: int) -> System:
    """Fixed-fixed chain, unit masses, springs 2: omega = 2 rad/s is a natural frequency
    exactly (lambda = 2 k (1 - cos(j pi / (n + 1))) = 4 for j = (n + 1) / 2)."""
    main = np.full(n_masses, 4.0)
    off = np.full(n_masses - 1, -2.0)
    K = sp.diags_array([off, main, off], offsets=[-1, 0, 1], format="csr")
    return System(sp.eye_array(n_masses, format="csr"), K)


@pytest.mark.parametrize("method", ["exact", "modal"])
def test_undamped_line_exactly_at_a_natural_frequency_raises_naming_it(method):
    with pytest.raises(SpecbasisError, match=r"omega: .* singular at omega\[1\] = 2 rad/s"):
        fixed_chain(41).frf_sweep([1.0, 2.0, 3.0], coordinates=[0, 7], method=method)


@pytest.mark.parametrize("method", ["exact", "modal"])
@pytest.mark.parametrize("support", SUPPORTS)
def test_frame_at_a_computed_natural_frequency_raises_naming_it(method, support):
    system = grid_frame(10, 10, support=support)
    wn = system.natural_frequencies()[5]
    w = np.array([0.5 * wn, wn, 1.2 * wn])
    with pytest.raises(SpecbasisError, match=r"singular at omega\[1\] = .* working precision"):
        system.frf_sweep(w, coordinates=[0, 40, 100], method=method)
    # A line 1e-9 (relative) off the resonance is fine, and both engines agree.
    near = [system.frf_sweep(w * (1 + 1e-9), coordinates=[0, 40, 100], method=m).H
            for m in ("exact", "modal")]
    assert rel_errors(near[1], near[0]).max() < 1e-5


@pytest.mark.parametrize("method", ["exact", "modal"])
def test_free_free_model_at_zero_frequency_raises_naming_the_line(method):
    system = grid_frame(10, 10, support="free")
    with pytest.raises(SpecbasisError, match=r"omega\[0\] = 0 rad/s"):
        system.frf_sweep([0.0, 1.0, 2.0], coordinates=[0, 50], method=method)


# --------------------------------------------------------------------------- scale


@pytest.mark.slow
def test_modal_sweep_of_a_ten_thousand_dof_frame_matches_exact():
    nx = 58  # 10 092 DOFs free-free
    system = grid_frame(nx, nx, support="free")
    coords = frame_coordinates(nx, "free", 4, 5)
    w = np.linspace(0.05, 1.2, 300)
    fast = system.frf_sweep(w, coordinates=coords)
    assert fast.method == "modal"
    sub = np.unique(np.concatenate([np.linspace(0, 299, 10).astype(int),
                                    np.argsort(fast.line_errors)[-3:]]))
    exact = system.frf_sweep(w[sub], coordinates=coords, method="exact")
    assert rel_errors(fast.H[sub], exact.H).max() <= 1e-6


def test_the_modal_engine_returns_an_outcome_with_its_estimate_or_why_it_gave_up():
    from specbasis.sweep.modal import ModalOutcome, modal_sweep
    from specbasis.sweep.runner import Progress, Runner

    system, coords, w, exact = case("clamped-edge", "hysteretic")
    ops = Operators.from_system(system)
    run = Runner(None, "serial", Progress(False))
    coords = np.asarray(coords)
    done = modal_sweep(ops, w, coords, 1e-6, 2.0, 1000, run, None)
    assert isinstance(done, ModalOutcome) and done.failure is None
    assert done.error_estimate == pytest.approx(float(done.line_errors.max()))
    assert rel_errors(done.H, exact.H).max() <= 10 * max(done.error_estimate, 1e-9)
    assert done.n_modes > 0 and done.basis_size > done.n_modes
    gave_up = modal_sweep(ops, np.zeros(3), coords, 1e-6, 2.0, 1000, run, None)
    assert gave_up.failure.startswith("has no band") and gave_up.H is None
    assert gave_up.error_estimate is None
