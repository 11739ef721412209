"""Bootstrap confidence intervals for identified matrices.

The identifications of :mod:`specbasis.identify` are fits over the columns of
the forced-response matrix, one column per (frequency line, load case).
Resampling those columns with replacement — or resampling independent repeated
measurements — and identifying again gives the bootstrap distribution of
every matrix entry, from which :func:`bootstrap_identify` forms confidence
intervals; :func:`bootstrap` does the same for any estimator.

Fast path (the least-squares estimators, ``weighting="none"`` and
``"column-norm"``). Resampling columns with replacement is the same as giving
column ``f`` an integer weight ``c_f``, its multiplicity, and the estimate is
then the column-weighted fit

    W_c = (B c Xᴴ)(X c Xᴴ)⁻¹,

``B`` the bracket of Eqs. (20)–(24) (e.g. ``F + M X Ω²`` for Eq. 22) and ``c``
applied as column scaling. With the QR factorisation ``Xᴴ = Q Rq`` of the
plain identification (``Q = φᴴ``, ``Rq = Aᴴ`` of Eq. 7), ``X c Q = Rqᴴ H`` with
``H = Qᴴ c Q`` Hermitian, so ``W_c = (B c Q) H⁻¹ Rq⁻ᴴ``: well conditioned
(``H`` is near the identity; the error is that of the plain identification,
~cond(A) eps, not cond(A)²), and with all weights 1 (``H = I``) exactly
``B φᴴ A⁻¹ = B X⁺`` of Eq. (9). The products for all resamples at once are
``counts @ Z``: the (resamples × lines) matrix of multiplicities times the
per-line outer products ``b_f q_fᵀ`` and ``q̄_f q_fᵀ`` (upper triangle),
summed over the load cases of a line — one real GEMM, ``X`` never copied.
Measured (``benchmarks/bench_bootstrap.py``, R = 20, 2,000 lines, one BLAS
thread, loaded machine): 200 resamples in 0.06–0.11 s, 12–20 times one plain
identification, 8–14 times faster than copying the drawn columns and
identifying each copy (R = 100, 5,000 lines, where one resample at a time is
used: 43 times, 5 times faster).
:func:`bootstrap_identify` checks the formula against the library's own
estimate on every call.
"""

from __future__ import annotations

import inspect
import numbers
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._linalg import times_pow2, unit_exponent
from ._validate import integer
from .basis import estimate_noise_level
from .data import ResponseData
from .errors import EmptyDataError, NonUniqueWarning, ShapeError, SpecbasisError
from .estimators import mean_of
from .identify import identify_complex_stiffness, identify_damping, identify_mass
from .resampling import Regression, as_repeats, resampling_units, unit_counts, window_free

__all__ = [
    "BOOTSTRAP_METHODS",
    "INTERVALS",
    "BootstrapResult",
    "bootstrap",
    "bootstrap_identify",
]

#: Resampling schemes: ``"lines"`` (frequency lines, all load cases of a line
#: together), ``"columns"`` (columns, independently within each load case) and
#: ``"repeats"`` (whole repeated measurements).
BOOTSTRAP_METHODS = ("lines", "columns", "repeats")

#: Interval constructions from the bootstrap samples.
INTERVALS = ("percentile", "basic", "normal")

#: Quantities of :func:`bootstrap_identify` and the library function of each.
QUANTITIES = {
    "damping": identify_damping,
    "complex_stiffness": identify_complex_stiffness,
    "mass": identify_mass,
}

# Estimators of identify.py computed here as a column-weighted fit (each
# checked against the library on every call): weighting -> column normalisation.
_FAST = {"none": False, "column-norm": True}

# Estimators whose estimate on a data set with duplicated columns (the same
# columns in every repeat) is the column-weighted fit: each regression column
# depends on its own data column only. "lag-iv" is not among them (its
# instrument is the neighbouring lines, and a duplicate would be its own
# neighbour), nor are unknown ones.
_COPYABLE = ("none", "column-norm", "iv")

# Estimators that use the repeats as instruments: a resample of repeats drawing
# one twice would make it its own instrument.
_REPEAT_INSTRUMENTS = ("iv",)

#: The fast path must reproduce the library's estimate to this relative
#: (Frobenius) accuracy with unit weights; rounding is ~1e-12, a different
#: estimator differs by the noise level.
SELF_CHECK_RTOL = 1e-7

# Resamples per pass: bounds the (chunk, 1.5 R²) products to ~64 MiB.
_CHUNK_ELEMENTS = 2**22


@dataclass(frozen=True, eq=False)
class BootstrapResult:
    """Bootstrap distribution and confidence interval of an identified matrix.

    Attributes
    ----------
    estimate : ndarray
        The identification from the data as given (the library function's
        own result).
    lower, upper : ndarray
        Entry-wise confidence bounds, same shape as ``estimate``. For a
        complex estimate (complex stiffness) the real and imaginary parts
        have separate intervals: ``lower.real`` to ``upper.real`` bounds the
        real part, ``lower.imag`` to ``upper.imag`` the imaginary part.
    std : ndarray
        Bootstrap standard deviation of each entry (``ddof=1``); complex
        ``std(real) + 1j std(imag)`` for a complex estimate.
    samples : ndarray or None
        The ``(n_resamples, *estimate.shape)`` bootstrap replicates, or None
        when ``keep_samples=False``.
    ci : float
        Nominal coverage of the interval.
    interval : str
        How the interval was formed (see :func:`bootstrap_identify`).
    method : str
        What was resampled, e.g. ``"lines (3 load cases together)"``.
    n_resamples : int
    mean : ndarray
        Mean of the replicates.
    """

    estimate: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    std: np.ndarray
    samples: np.ndarray | None
    ci: float
    interval: str
    method: str
    n_resamples: int
    mean: np.ndarray | None = field(repr=False, default=None)

    @property
    def bias(self) -> np.ndarray:
        """Bootstrap estimate of the bias, ``mean(samples) - estimate``.

        It measures the bias the resampling can see (finite-sample bias of
        the fit) — not the errors-in-variables bias that noise in ``X``
        gives the least-squares estimators, which every resample shares.
        """
        return self.mean - self.estimate

    def covers(self, truth) -> np.ndarray:
        """Whether each entry of ``truth`` lies in its interval (both parts if complex)."""
        t = np.asarray(truth)
        if t.shape != self.estimate.shape:
            raise ShapeError(f"truth: expected shape {self.estimate.shape}, got {t.shape}")
        ok = (self.lower.real <= t.real) & (t.real <= self.upper.real)
        if np.iscomplexobj(self.estimate):
            ok &= (self.lower.imag <= t.imag) & (t.imag <= self.upper.imag)
        return ok

    def __repr__(self) -> str:
        return (
            f"BootstrapResult(shape={self.estimate.shape}, ci={self.ci:g}, "
            f"interval={self.interval!r}, method={self.method!r}, "
            f"n_resamples={self.n_resamples})"
        )


# ---------------------------------------------------------------------------- public API


def bootstrap_identify(
    quantity,
    data,
    *matrices,
    ci: float = 0.95,
    n_resamples: int = 200,
    rng=None,
    method: str = "lines",
    block_length: int = 1,
    interval: str = "percentile",
    keep_samples: bool = True,
    **kwargs,
) -> BootstrapResult:
    """Identify a matrix and bootstrap confidence intervals for all its entries.

    Parameters
    ----------
    quantity : {"damping", "complex_stiffness", "mass"} or callable
        What to identify: the name, or the library function itself
        (:func:`~specbasis.identify_damping`,
        :func:`~specbasis.identify_complex_stiffness`,
        :func:`~specbasis.identify_mass`).
    data : ResponseData, FRFData or a sequence of either
        The measurements, as the identify function takes them (a sequence
        holds independent repeats of one test). FRFs estimated under an
        exponential window are resampled with the window undone as the
        identify function undoes it (``window_correction``): the intervals
        are of the structure's matrix, not of the windowed FRFs'
        (:func:`~specbasis.resampling.window_free`).
    *matrices
        The known model matrices, positionally as the identify function
        takes them (``M, K`` for damping, ``M`` for complex stiffness, ``K``
        for mass).
    ci : float
        Nominal coverage of the intervals, ``0 < ci < 1``.
    n_resamples : int
        Number of bootstrap resamples (>= 2; 200 or more for 95 % intervals).
    rng : None, int or numpy.random.Generator
        Source of the resampling (an int seeds a new Generator).
    method : {"lines", "columns", "repeats"}
        ``"lines"`` (default): resample frequency lines with replacement,
        keeping all load cases (and, with repeats, all repeats) of a line
        together — the safe unit, also right when the columns of one line
        share errors (FRFs of several shakers estimated from the same
        records, H1 of a MIMO test); it needs every load case to hold the
        same set of lines, else it falls back to ``"columns"``.
        ``"columns"``: resample columns independently within each load case
        (each load case keeps its number of columns); valid when every
        column's errors are independent. ``"repeats"``: resample whole
        repeated measurements (``data`` a sequence of at least 2) and
        identify from each resampled set as the identify function does
        (from their mean); it assumes nothing about how errors are
        correlated across lines, but with few repeats it is coarse: there
        are only C(2p−1, p) distinct resamples of p repeats and the spread
        is low by a factor ≈ sqrt((p−1)/p) — use it with p >= 10.
    block_length : int
        With ``"lines"``/``"columns"``: resample runs of this many
        consecutive lines (circular block bootstrap, each stratum keeping its
        size), for errors correlated between neighbouring lines (e.g. from
        spectral leakage or smoothing). 1: independent lines.
    interval : {"percentile", "basic", "normal"}
        ``"percentile"``: the ``(1 ± ci)/2`` quantiles of the replicates.
        ``"basic"``: those quantiles reflected about the estimate,
        ``2·estimate − q``. ``"normal"``: ``estimate ± z·std``.
    keep_samples : bool
        Keep the replicates in the result.
    **kwargs
        Passed to the identify function (``model``, ``weighting``, ``noise``,
        ``C``, ``D``).

    Returns
    -------
    BootstrapResult
        ``estimate`` (exactly the identify function's result), ``lower``,
        ``upper``, ``std``, ``samples``.

    Raises
    ------
    SpecbasisError
        Bad options; ``method="repeats"`` with a single measurement or with
        the ``"iv"`` estimators (a resample with a repeat drawn twice makes
        it its own instrument); a resample whose columns do not determine
        the matrix (too few distinct lines).
    Any error of the identify function on ``data``.

    Warns
    -----
    NonUniqueWarning
        From the identify function on the data as given (not from the
        resamples).

    Notes
    -----
    **Estimators.** ``weighting`` ``"none"`` and ``"column-norm"`` take the
    fast path (module docstring); ``"iv"`` (repeats as instruments) is
    bootstrapped over lines by identifying copies of the drawn columns, in
    every repeat alike (valid: each of its regression columns depends on
    its own line only), and refuses ``method="repeats"`` (a resample that
    draws a repeat twice makes it its own instrument). ``"lag-iv"``
    (neighbouring lines as instruments) can only be bootstrapped over
    repeats: a line drawn twice would be its own neighbour. ``"auto"`` is
    resolved as the identify functions do.

    **What the interval means.** The bootstrap measures how much the
    estimate moves when the lines (or repeats) are redrawn: the *sampling
    spread* of the estimator, which it reproduces well (bootstrap standard
    deviation within ±7 % of the true spread over 200 simulated data sets,
    3-DOF chain, 100 lines, 1 % noise). It does not see the estimator's
    bias: every resample carries the same noise level, so the bias of the
    least-squares estimators due to noise in ``X`` (errors in variables:
    ``X Xᴴ`` holds the noise power) is in every replicate. That bias grows
    like ``ε²`` and the spread like ``ε/sqrt(N)``, so the interval covers
    the truth at its nominal rate only when the bias is small against the
    spread: low noise, few lines, or an estimator with little bias. The
    paper's estimator (``"none"``) is the worst: at 1 % noise on the 3-DOF
    chain (100 lines, 0.1–8 rad/s) its bias reaches three standard
    deviations and some entries are covered in 0–20 % of data sets;
    ``"column-norm"`` there has bias below a quarter of a standard
    deviation and covers 93–94 % of entries for a nominal 95 % (the
    ~1–2 point shortfall is the usual small-sample undercoverage of
    bootstrap intervals; ``interval="normal"`` is about half a point
    closer). It is otherwise an interval for the estimator's expectation,
    and only as good as the model: a model order above the dynamical rank
    (a :class:`NonUniqueWarning`) makes the fit follow noise and the
    interval meaningless.

    **Computation.** For ``"none"`` and ``"column-norm"`` the replicates are
    the column-weighted fit of the module docstring, computed without
    copying ``X``; its unit-weight result is compared with the library's
    estimate on every call (relative difference above 1e-7: a
    ``RuntimeWarning`` and the copy-and-identify route instead).
    ``"iv"`` and ``method="repeats"`` call the identify function on every
    resample.

    Examples
    --------
    >>> import numpy as np
    >>> from specbasis import ResponseData, add_noise, examples
    >>> s = examples.random_system(3, rng=0, damping="hysteretic")
    >>> w = np.linspace(0.3, 6.0, 200)
    >>> data = ResponseData.from_frf(add_noise(s.frf(w), 0.002, rng=1), w)
    >>> res = bootstrap_identify("damping", data, s.M, s.K, model="hysteretic", rng=2)
    >>> bool(np.all(res.lower <= res.upper))
    True
    """
    fn = _identify_function(quantity)
    _check_common(ci, n_resamples, method, block_length, interval)
    # The bootstrap resamples the linear estimators (its fast path is their weighted fit);
    # a refined estimate is identified again on every resample, which costs its time.
    kwargs.setdefault("refine", False)
    if kwargs.get("full_output"):
        raise SpecbasisError("full_output: the bootstrap needs the matrix; pass full_output=False")
    gen = _generator(rng)
    drawn = window_free(fn, data, matrices, kwargs)    # what the resamples are drawn from
    estimate = np.asarray(fn(data, *matrices, **kwargs))
    data = drawn
    reps = as_repeats(data)
    weighting = _resolve(kwargs.get("weighting", _default_of(fn, "weighting")), len(reps))
    run = dict(gen=gen, n_resamples=n_resamples, ci=ci, interval=interval,
               keep_samples=keep_samples)

    if method == "repeats":
        if weighting in _REPEAT_INSTRUMENTS:
            raise SpecbasisError(
                f"method: 'repeats' cannot bootstrap weighting={weighting!r}, which uses the "
                "repeats as instruments: a resample drawing a repeat twice makes it its own "
                "instrument. Use method='lines' (valid for it), or weighting='column-norm'"
            )
        return _generic(fn, data, matrices, kwargs, estimate, method=method,
                        block_length=block_length, **run)
    if weighting not in _COPYABLE:
        raise SpecbasisError(
            f"weighting: the estimator {weighting!r} cannot be bootstrapped by resampling "
            f"{method}: "
            + (
                "its instrument is the neighbouring lines, and a line drawn twice would be "
                "its own neighbour. Use method='repeats' with repeated measurements, or "
                "another weighting"
                if weighting == "lag-iv"
                else "it is unknown here. Use specbasis.uncertainty.bootstrap with your own "
                "estimator if identifying from duplicated columns is a valid resample for it"
            )
        )
    units, strata, label = resampling_units(reps[0], method)
    counts = unit_counts(gen, units.max() + 1, strata, n_resamples, block_length)
    generic = dict(method=method, block_length=block_length, counts=(units, counts, label), **run)
    if weighting not in _FAST or kwargs["refine"]:
        return _generic(fn, data, matrices, kwargs, estimate, **generic)

    reg = Regression.build(fn, reps, matrices, kwargs, _FAST[weighting])
    # Self-check: unit weights must reproduce the library's estimate.
    unit_of_col = units  # the fit's columns are the data's columns, in order
    check = reg.finish(reg.solve(np.ones((1, 1)), np.zeros(units.size, dtype=np.intp)))[0]
    e = unit_exponent(estimate)  # the norms' squares of matrices at 1e±200 over/underflow
    scale = max(np.linalg.norm(times_pow2(estimate, -e)), np.finfo(float).tiny)
    difference = np.linalg.norm(times_pow2(check - estimate, -e)) / scale
    if difference > SELF_CHECK_RTOL:
        warnings.warn(
            f"the column-weighted fit no longer reproduces {fn.__name__}(weighting="
            f"{weighting!r}) (relative difference {difference:.1e}); "
            "bootstrapping by identifying copies of the data instead (slower)",
            RuntimeWarning,
            stacklevel=2,
        )
        return _generic(fn, data, matrices, kwargs, estimate, **generic)

    samples = np.empty((n_resamples, *estimate.shape), dtype=estimate.dtype)
    R = reps[0].R
    chunk = max(1, _CHUNK_ELEMENTS // (2 * R * R))  # resamples per pass
    for b0 in range(0, n_resamples, chunk):
        samples[b0 : b0 + chunk] = reg.finish(reg.solve(counts[b0 : b0 + chunk], unit_of_col))
    return _result(estimate, samples, ci, interval, label, keep_samples)


def bootstrap(
    estimator: Callable,
    data,
    *args,
    ci: float = 0.95,
    n_resamples: int = 200,
    rng=None,
    method: str = "lines",
    block_length: int = 1,
    interval: str = "percentile",
    keep_samples: bool = True,
    workers: int | None = None,
    **kwargs,
) -> BootstrapResult:
    """Bootstrap any estimator ``estimator(data, *args, **kwargs) -> array``.

    The general (slow) route: every resample is a new :class:`ResponseData`
    holding copies of the drawn columns (in their original order, so load
    cases stay grouped and frequencies ascending), or the drawn repeats, and
    ``estimator`` is called on it. Use it for estimators
    :func:`bootstrap_identify` does not know — but only when identifying
    from duplicated columns is a valid resample of the estimator (true of
    least-squares fits; false of estimators that use neighbouring lines as
    instruments or difference along frequency).

    Parameters
    ----------
    estimator : callable
        ``estimator(data, *args, **kwargs)`` returning an array (or scalar).
    data : ResponseData or sequence of ResponseData
    *args, **kwargs
        Passed to ``estimator``. If it takes ``noise=`` and none is given,
        the noise level of ``data`` is estimated once and passed to every
        call (an estimate from duplicated columns would be meaningless).
    workers : int, optional
        Run the resamples in this many threads (NumPy releases the GIL in
        LAPACK); default serial.
    ci, n_resamples, rng, method, block_length, interval, keep_samples
        As :func:`bootstrap_identify`.

    Returns
    -------
    BootstrapResult

    Notes
    -----
    :class:`NonUniqueWarning` is issued by the call on ``data`` as given and
    suppressed in the resamples.
    """
    if not callable(estimator):
        raise SpecbasisError(f"estimator: expected a callable, got {type(estimator).__name__}")
    _check_common(ci, n_resamples, method, block_length, interval)
    if workers is not None:
        integer("workers", workers, 1, expected="a positive integer or None")
    gen = _generator(rng)
    estimate = np.asarray(estimator(data, *args, **kwargs))
    return _generic(estimator, data, args, kwargs, estimate, gen=gen, n_resamples=n_resamples,
                    ci=ci, method=method, block_length=block_length, interval=interval,
                    keep_samples=keep_samples, workers=workers)


# ------------------------------------------------------------------------------ internals


def _identify_function(quantity):
    if callable(quantity):
        for fn in QUANTITIES.values():
            if quantity is fn:
                return fn
        raise SpecbasisError(
            f"quantity: {getattr(quantity, '__name__', quantity)!r} is not one of the library's "
            "identify functions; use specbasis.uncertainty.bootstrap for other estimators"
        )
    if quantity not in QUANTITIES:
        raise SpecbasisError(f"quantity: {quantity!r} is not one of {tuple(QUANTITIES)}")
    return QUANTITIES[quantity]


def _resolve(weighting, n_repeats: int):
    """The estimator a weighting names; "auto" as identify.py resolves it."""
    if weighting == "auto":
        return "iv" if n_repeats >= 2 else "column-norm"
    return weighting


def _default_of(fn, name):
    p = inspect.signature(fn).parameters.get(name)
    return None if p is None or p.default is inspect.Parameter.empty else p.default


def _check_common(ci, n_resamples, method, block_length, interval) -> None:
    if isinstance(ci, bool) or not isinstance(ci, numbers.Real) or not 0 < float(ci) < 1:
        raise SpecbasisError(f"ci: expected a coverage strictly between 0 and 1, got {ci!r}")
    integer("n_resamples", n_resamples, 2)
    if method not in BOOTSTRAP_METHODS:
        raise SpecbasisError(f"method: {method!r} is not one of {BOOTSTRAP_METHODS}")
    integer("block_length", block_length, 1)
    if interval not in INTERVALS:
        raise SpecbasisError(f"interval: {interval!r} is not one of {INTERVALS}")


def _generator(rng) -> np.random.Generator:
    try:
        return np.random.default_rng(rng)
    except (TypeError, ValueError) as exc:
        raise SpecbasisError(
            f"rng: cannot make a numpy random Generator from {rng!r} ({exc}); expected None, "
            "an int seed or a numpy.random.Generator"
        ) from None


def _generic(fn, data, args, kwargs, estimate, *, gen, n_resamples, ci, method, block_length,
             interval, keep_samples, workers=None, counts=None):
    """Resample by building new data and calling ``fn`` on each resample."""
    kwargs = dict(kwargs)
    try:
        takes_noise = "noise" in inspect.signature(fn).parameters
    except (TypeError, ValueError):  # builtins without a signature
        takes_noise = False
    if takes_noise and kwargs.get("noise") is None:
        reps = as_repeats(data)
        X = mean_of(reps)[0]
        try:
            kwargs["noise"] = estimate_noise_level(X, reps[0].load_case, check_finite=False)
        except EmptyDataError:
            kwargs["noise"] = 0.0  # too few lines to estimate; only the rank check uses it
    if method == "repeats":
        reps = as_repeats(data)
        p = len(reps)
        if p < 2:
            raise SpecbasisError(
                "data: method='repeats' needs a sequence of at least 2 repeated measurements"
            )
        draws = np.sort(gen.integers(0, p, size=(n_resamples, p)), axis=1)
        label = f"repeats ({p})"

        def make(b):
            return [reps[k] for k in draws[b]]
    else:
        reps = as_repeats(data)
        if counts is None:
            units, strata, label = resampling_units(reps[0], method)
            cnt = unit_counts(gen, units.max() + 1, strata, n_resamples, block_length)
        else:
            units, cnt, label = counts
        single = isinstance(data, ResponseData)

        def make(b):
            idx = np.repeat(np.arange(units.size), cnt[b][units])
            new = [ResponseData(d.X[:, idx], d.forces[:, idx], d.omega[idx], d.load_case[idx])
                   for d in reps]
            return new[0] if single else new

    def one(b):
        return np.asarray(fn(make(b), *args, **kwargs))

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonUniqueWarning)
        if workers and workers > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(max_workers=workers) as pool:
                out = list(pool.map(one, range(n_resamples)))
        else:
            out = [one(b) for b in range(n_resamples)]
    for o in out:
        if o.shape != estimate.shape:
            raise ShapeError(
                f"estimator: returned shape {o.shape} on a resample but {estimate.shape} on "
                "the data; it must return an array of fixed shape"
            )
    samples = np.stack(out)
    return _result(estimate, samples, ci, interval, label, keep_samples)


def _scale_free(reduce, part):
    """``reduce(part)`` of the samples at unit scale (their squares and sums overflow)."""
    e = unit_exponent(part)
    return times_pow2(reduce(times_pow2(part, -e)), e)


def _std(part):
    return _scale_free(lambda p: p.std(axis=0, ddof=1), part)


def _result(estimate, samples, ci, interval, label, keep_samples) -> BootstrapResult:
    alpha = (1.0 - ci) / 2.0
    n = samples.shape[0]

    def bounds(part_est, part):
        if interval == "normal":
            from scipy.stats import norm

            z = norm.ppf(1.0 - alpha)
            s = _std(part)
            return part_est - z * s, part_est + z * s
        lo, hi = np.quantile(part, [alpha, 1.0 - alpha], axis=0)
        if interval == "basic":
            return 2 * part_est - hi, 2 * part_est - lo
        return lo, hi

    if np.iscomplexobj(samples):
        lr, ur = bounds(estimate.real, samples.real)
        li, ui = bounds(estimate.imag, samples.imag)
        lower, upper = lr + 1j * li, ur + 1j * ui
        std = _std(samples.real) + 1j * _std(samples.imag)
    else:
        lower, upper = bounds(estimate, samples)
        std = _std(samples)
    return BootstrapResult(
        estimate=estimate,
        lower=lower,
        upper=upper,
        std=std,
        samples=samples if keep_samples else None,
        ci=float(ci),
        interval=interval,
        method=label,
        n_resamples=n,
        mean=_scale_free(lambda p: p.mean(axis=0), samples),
    )
