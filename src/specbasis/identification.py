"""Identification with its evidence: the linear start, the refinement, the verdict, the errors.

Every identify function (:mod:`specbasis.identify`) runs the same pipeline on its
:class:`Problem` — the known part of the dynamic stiffness and the unknown
matrices with their frequency factors:

1. the uniqueness check of the data (Eq. 19), and checks of the given matrices,
   of the frequency units and of the sensors against the model's mode shapes
   (:mod:`specbasis.readings`);
2. the linear spectral-basis estimators (``weighting=``) and a modal fit
   (:mod:`specbasis.starts`), each scored by its weighted FRF misfit;
3. the maximum-likelihood refinement (:func:`specbasis.refine.fit_output_error`)
   from the starts, with the noise variances given, from repeats, or multiplicative;
4. the verdict (:mod:`specbasis.verdict`); on model error, the fit is made again
   in the user's measure (plain relative FRF misfit) from the candidates that
   reproduce the FRFs best, and other readings of the input are tried: one that
   fits far better makes its suspicion decisive (``Identification.suspects``);
5. the standard deviations from the Fisher information (a sandwich under model error,
   :mod:`specbasis.sandwich`), the directions they leave undetermined
   (:mod:`specbasis.undetermined`) and the damped modes with theirs.

With ``full_output=True`` the result is an :class:`Identification` that carries all
of it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from . import progress
from ._linalg import array_sum
from ._validate import choice, finite_array, real_number, system_matrix
from .data import ResponseData
from .errors import (
    MemoryBudgetError,
    NonUniqueWarning,
    NotPositiveDefiniteWarning,
    SpecbasisError,
    VarianceWarning,
)
from .estimators import mean_of, resolve_weighting, uniqueness_check, warn_if_weak
from .fisher import Modal, covariance_at, damped_modes_with_std, determined, entry_std
from .identified import Identification
from .noiselevel import informative_variance, nonnegative_variance
from .nonunique import answer_at_once, every_mode_in_band
from .outputerror import Lines, OutputErrorModel, Unknown
from .readings import confirmed_suspects, data_suspects, matrix_suspects, misfits
from .refine import (
    HESSIAN_BUDGET,
    MAX_PARAMETERS,
    NoiseModel,
    fit_output_error,
    screened_fit,
)
from .sandwich import covariance_of_fit
from .starts import modal_fit, spec_matrices
from .suspects import warn_suspect
from .undetermined import Undetermined, undetermined_directions, unseen_entries
from .verdict import chi2_of_variances, residual_statistics, verdict
from .windowcorrection import correction, shifted_problem

__all__ = ["MEASURES", "Identification", "Modal", "Problem", "identify_with_evidence"]

#: The modal start is skipped when a linear start's FRF misfit is within this factor of
#: the noise level (data noise estimate or known noise).
MODAL_START_RATIO = 3.0

#: The quantity in which the FRF misfit is measured, and its power of ``iω``.
MEASURES = {"receptance": 0, "mobility": 1, "accelerance": 2}

#: Default noise floor of the refinement, as a fraction of each FRF's peak (100 dB).
DEFAULT_NOISE_FLOOR = 1e-5

# Linear estimators tried for the start of a refinement (those that apply to the data).
_STARTS = ("column-norm", "none", "lag-iv", "iv")


@dataclass(frozen=True, eq=False)
class Problem:
    """One identification: what is known and what is sought.

    Attributes
    ----------
    quantity : str
        ``"damping"``, ``"complex_stiffness"`` or ``"mass"``.
    model : str or None
        The damping model.
    known_impedance : callable
        ``omega (L,) -> Z0 (L, R, R)``, the known part of ``Z(ω)``.
    unknowns : tuple of (str, callable, callable)
        ``(name, c(ω), c(s))`` of each unknown matrix: its factor in ``Z(ω)`` and in
        the Laplace-domain ``Z(s)`` (``iω`` and ``s`` for ``C``).
    linear : callable
        ``(reps, weighting, noise, check) -> matrix``: the linear estimator.
    system : callable
        ``matrix -> System``: the identified model.
    checks : tuple of (str, ndarray, bool)
        Known matrices to check (name, matrix, positive definite expected).
    natural_frequencies : numpy.ndarray or None
        Of the given ``M`` and ``K`` (damping only), for the frequency-unit check.
    modal : callable or None
        ``(lines, matrices of the best linear start, sigma=0) -> [(elements, c0)]`` per
        unknown or None: the modal model the ``"modal"`` start fits
        (:mod:`specbasis.starts`); ``sigma`` the data's exponential window, 1/s, whose
        decay the modes read from the data carry.
    swapped : callable or None
        ``() -> Problem`` with ``M`` and ``K`` exchanged (damping only).
    rescalable : bool
        Whether a frequency axis off by 2π would show in the fit (not for a mass
        without viscous damping, which absorbs it: ``(2πω)² M = ω² (4π² M)``).
    modes : tuple or None
        ``(natural frequencies (m,), shapes (R, m))`` of the given ``M`` and ``K``,
        for the sensor check (:mod:`specbasis.sensorcheck`; damping only).
    """

    quantity: str
    model: str | None
    known_impedance: Callable
    unknowns: tuple
    linear: Callable
    system: Callable
    checks: tuple = ()
    natural_frequencies: np.ndarray | None = None
    modal: Callable | None = None
    swapped: Callable | None = None
    rescalable: bool = True
    modes: tuple | None = None

    def split(self, matrix: np.ndarray) -> list[np.ndarray]:
        if len(self.unknowns) == 2:
            return [np.real(matrix), np.imag(matrix)]
        return [np.real(matrix)]

    def join(self, mats) -> np.ndarray:
        if len(mats) == 2:
            return mats[0] + 1j * mats[1]
        return mats[0]


def _options(refine, full_output, psd, measure, noise_floor):
    for name, flag in (("refine", refine), ("full_output", full_output), ("psd", psd)):
        if not isinstance(flag, bool | np.bool_):
            raise SpecbasisError(f"{name}: expected True or False, got {flag!r}")
    measure = choice("measure", measure, tuple(MEASURES), "FRF quantity")
    floor = real_number("noise_floor", noise_floor, minimum=0.0)
    return measure, floor


def _elements(elements, R: int):
    if elements is None:
        return None
    try:
        items = list(elements)
    except TypeError:
        raise SpecbasisError(
            "elements: expected a sequence of (R, R) element matrices") from None
    if not items:
        raise SpecbasisError("elements: is empty; give at least one element matrix")
    return np.stack([system_matrix(f"elements[{k}]", B, n=R) for k, B in enumerate(items)])


def _variance(variance, reps, Xm, lines: Lines):
    """The variance of the mean ``Xm`` of the repeats, in the line layout (validated)."""
    R, N = reps[0].X.shape
    v = finite_array("variance", variance)
    try:
        v = np.broadcast_to(v, (R, N))
    except ValueError:
        raise SpecbasisError(
            f"variance: shape {np.shape(variance)} does not broadcast to X's ({R}, {N})"
        ) from None
    if np.iscomplexobj(v):
        raise SpecbasisError("variance: expected real variances >= 0, got complex")
    v = nonnegative_variance(v, Xm, value="x")  # round-off negatives (relative) are 0
    # Zeros (one average: coherence 1) say nothing: the level is estimated from the data
    # (None); some zero: taken as typical. Stack: warn <- informative_variance <- here <-
    # identify_with_evidence <- identify_in_unit_scale <- identify_* <- the caller.
    v = informative_variance(v, Xm, stacklevel=6)
    return None if v is None else lines.from_columns(np.asarray(v, dtype=float) / len(reps))


def _repeat_level(reps, lines: Lines, floor: float) -> float:
    """Relative rms noise of the mean of the repeats, from their scatter."""
    p = len(reps)
    Xm, _ = mean_of(reps)
    scatter = array_sum(np.abs(d.X - Xm) ** 2 for d in reps) / (p * (p - 1))
    s = lines.from_columns(scatter)
    ref = np.abs(lines.X) ** 2 + (floor * lines.peaks()) ** 2
    ok = np.broadcast_to(lines.present[:, None, :], ref.shape) & (ref > 0)
    return math.sqrt(float(np.mean(s[ok] / ref[ok])))


def _refit_in_measure(model: OutputErrorModel, problem: Problem, starts: dict, refined,
                      spec, uniform: NoiseModel, psd: bool):
    """The least-squares fit in the user's measure, and the start it came from.

    The candidates are the refined fit, every start and (with ``spec``) the modal
    model fitted in the same measure; the fit is run from those that reproduce the
    FRFs best (all when that is cheap, else two) and the lowest misfit is kept: the
    misfit has several minima, and a weighted fit's may not be near the measure's.
    """
    theta, name = refined
    power, floor = uniform.power, uniform.floor
    candidates = {n: model.parameters(problem.split(A)) for n, A in starts.items()}
    candidates[None] = theta  # the refined fit, which came from ``name``
    if spec is not None:
        try:
            candidates["modal"] = model.parameters(modal_fit(model, spec, uniform, psd=psd))
        except SpecbasisError:
            pass
    error = {n: misfits(model, th, model.lines, floor, power)[1]
             for n, th in candidates.items()}
    order = sorted(error, key=lambda n: error[n])
    if model.lines.L * model.normal_cost() * len(order) > HESSIAN_BUDGET / 8:
        order = order[:2]
    fit, n = screened_fit(model, {n: candidates[n] for n in order}, uniform, psd,
                       lambda f: misfits(model, f.theta, model.lines, floor, power)[1])
    return fit, name if n is None else n


def _covariance(form, issued: list):
    """``form()``, or None with a warning when its ``P × P`` matrices exceed the budget."""
    try:
        return form()
    except MemoryBudgetError as e:
        message = f"std: not formed: {e}"
        warnings.warn(message, RuntimeWarning, stacklevel=5)
        issued.append(message)
        return None


def _path(fit, issued: list) -> str:
    """``", matrix-free"`` when the fit took that path (said in a warning), else ``""``."""
    if fit.hessian != "matrix-free":
        return ""
    message = ("refine: the normal matrix does not fit SPECBASIS_MAX_BYTES: the fit ran "
               "matrix-free (conjugate gradients, diagonal preconditioner); no covariance")
    warnings.warn(message, RuntimeWarning, stacklevel=5)
    issued.append(message)
    return ", matrix-free"


def _definiteness(problem: Problem, matrix, issued: list) -> None:
    """Warn when an identified matrix is not positive (semi-)definite."""
    for name, A in zip((u[0] for u in problem.unknowns), problem.split(matrix), strict=True):
        lam = np.linalg.eigvalsh((A + A.T) / 2)
        scale = max(float(np.abs(lam).max()), np.finfo(float).tiny)
        strict = problem.quantity == "mass"
        if (lam.min() <= 0 if strict else lam.min() < -1e-8 * scale):
            what = "positive definite" if strict else "positive semi-definite"
            message = (f"the identified {name} is not {what} (eigenvalues {lam.min():.3g} .. "
                       f"{lam.max():.3g}): not a physical matrix; psd=True constrains it")
            # Stack: warnings.warn <- here <- identify_with_evidence <- identify_in_unit_scale <-
            # identify_* <- caller.
            warnings.warn(message, NotPositiveDefiniteWarning, stacklevel=5)
            issued.append(message)


def _refine(model: OutputErrorModel, starts: dict, scores: dict, problem: Problem,
            noise: NoiseModel, psd: bool, floor: float):
    """The refined fit, and the start it came from.

    When that is cheap (small models), stage 1 fits with the data's own multiplicative
    weights (fixed: the same objective for every start, robust to a poor one) from
    every linear start, keeping the lowest misfit, since a poor linear estimate (the
    paper's, at high noise) can lead to another minimum; stage 2 iterates the weights
    of ``noise`` from there. Otherwise one fit from the best start (the next one if it
    does not converge).
    """
    order = sorted(starts, key=lambda n: scores[n][0])
    cost = model.lines.L * model.normal_cost()
    if cost * len(order) > HESSIAN_BUDGET / 8 and noise.kind == "multiplicative":
        # Not cheap: one stage from the best start, the next start only if it fails.
        last = None
        for name in order[:2]:
            theta0 = model.parameters(problem.split(starts[name]))
            try:
                last = (fit_output_error(model, theta0, noise, psd=psd), name)
            except SpecbasisError:
                continue
            if last[0].converged:
                break
        if last is None:
            raise SpecbasisError("refine: every linear start makes the impedance singular")
        return last
    data_weights = NoiseModel("data", floor) if noise.kind == "multiplicative" else noise

    def objective(fit):
        # Relative weights have a trivial minimum under model error: a model that
        # predicts almost nothing leaves every entry a 100 % error, chi2 ~ 1. A fit
        # that leaves more than half the response unexplained ranks after the others.
        useless = misfits(model, fit.theta, model.lines, floor, 0)[1] > 0.5
        return (useless, fit.chi2)

    stage1, name = screened_fit(
        model, {n: model.parameters(problem.split(starts[n])) for n in order}, data_weights,
        psd, objective, max_iter=40)
    if data_weights is noise:
        return stage1, name
    return fit_output_error(model, stage1.theta, noise, psd=psd), name


def identify_with_evidence(problem: Problem, reps, *, weighting, noise, refine=True,
                           full_output=False, variance=None, elements=None, psd=False,
                           noise_floor=DEFAULT_NOISE_FLOOR, measure="receptance",
                           return_basis=False, labels=None, window=None,
                           window_correction=True):
    """Run the identification pipeline (module notes) for ``problem`` on the repeats ``reps``.

    ``labels`` (one per response, optional) name the responses in the messages; ``window``
    (the data's :class:`~specbasis.windows.Window`) is undone with ``window_correction``
    (:mod:`specbasis.windowcorrection`).
    """
    measure, floor = _options(refine, full_output, psd, measure, noise_floor)
    sigma, note = correction(window, window_correction)
    problem = shifted_problem(problem, sigma)
    said = {"window": window, "window_corrected": sigma > 0, "window_note": note}
    power = MEASURES[measure]
    R = reps[0].R
    issued = []
    # Stack: warnings.warn <- warn_suspect <- here <- identify_in_unit_scale <- identify_*
    # <- the caller.
    suspects = matrix_suspects(problem)
    for s in suspects:
        issued.append(warn_suspect(s.message, stacklevel=5))
    # Eq. (19) on the data, as the paper judges it; the verdict adds the fit's information.
    progress.phase("spectral basis of X (uniqueness, Eq. 19)")
    check = uniqueness_check(reps, noise, stacklevel=6)
    Xm, Fm = mean_of(reps)
    mean = reps[0] if len(reps) == 1 else ResponseData(Xm, Fm, reps[0].omega,
                                                        reps[0].load_case)
    lines = Lines.from_data(mean)
    if variance is not None:
        # Once, in the line layout; None when they say nothing (then as if not given).
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", VarianceWarning)
            variance = _variance(variance, reps, Xm, lines)
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
            issued.append(str(w.message))
    found = data_suspects(problem, reps, lines, labels)
    for s in found:
        issued.append(warn_suspect(s.message, stacklevel=5))
    suspects += found
    p = len(reps)
    if not refine and not full_output:
        # The linear estimator as it is: its checks, no verdict to make.
        warn_if_weak(check, R, stacklevel=5)
        matrix = problem.linear(reps, resolve_weighting(weighting, p), noise, check)
        _definiteness(problem, matrix, issued)
        return (matrix, check) if return_basis else matrix
    weak_only = 2 * check.rank >= R and every_mode_in_band(problem.modes, reps[0].omega, R)
    if check.rank < R and not weak_only:
        # Eq. (19) before the expensive work: no refinement makes these data determine
        # the matrix (module notes of specbasis.nonunique). Where the known model puts
        # all R of its modes in the band, each mode's damping responds there: a few
        # terms under the rank test's edge are weak, not absent, and the fit's
        # information judges them (a 60-mass chain with all 60 modes in band, zeta up
        # to 15 %: rank 55). Fewer than half of them above the noise is no test of them.
        early = answer_at_once(
            problem, reps, lines, check, weighting=weighting, noise=noise, floor=floor,
            power=power, elements=_elements(elements, R), labels=labels,
            variance=variance)
        if early is not None:
            _definiteness(problem, early["matrix"], issued)
            if full_output:
                early = Identification(**early, measure=measure, warnings=tuple(issued),
                                       suspects=tuple(suspects), **said)
            else:
                early = early["matrix"]
            return (early, check) if return_basis else early

    E = _elements(elements, R)
    model = OutputErrorModel(
        lines, problem.known_impedance,  # formed by blocks of lines where it can be
        [Unknown(name, coef(lines.omega).astype(complex), E)
         for name, coef, _ in problem.unknowns])

    # Linear estimates: the one asked for, or (refining from "auto") every one that applies.
    if refine and weighting == "auto":
        names = [w for w in _STARTS if w != "iv" or p >= 2]
    else:
        names = [resolve_weighting(weighting, p)]
    starts = {}
    progress.phase(f"the starts ({', '.join(names)})")
    for name in names:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                starts[name] = problem.linear(reps, name, noise, check)
        except SpecbasisError:
            if len(names) == 1:
                raise
    scores = {n: misfits(model, model.parameters(problem.split(A)), lines, floor, power)
              for n, A in starts.items()}
    start = min(scores, key=lambda n: scores[n][0])

    known_level = None
    if variance is not None:
        nm = NoiseModel("variance", floor, variance)
    else:
        nm = NoiseModel("multiplicative", floor)
        if p >= 2:
            known_level = _repeat_level(reps, lines, floor)
        elif noise is not None:
            known_level = float(noise)
    spec = None
    # A start that already reproduces the FRFs to about their noise leads the refinement
    # to the right minimum; the modal fit (the costliest step at large R) is for starts
    # far off, as under model error.
    level = max(check.noise or 0.0, known_level or 0.0)
    near = level > 0 and min(v[1] for v in scores.values()) <= MODAL_START_RATIO * level
    if refine and E is None and problem.modal is not None:
        try:
            spec = problem.modal(lines, problem.split(starts[start]))
        except SpecbasisError:
            pass  # M not positive definite: checked and reported on its own
    if spec is not None:
        # The modal model's own start (each mode's damping read from the data where the
        # problem can, O(L n R²)) is always a candidate; its fit (O(L n R³) a step) only
        # when neither it nor a linear start reproduces the FRFs to about their noise.
        starts["modal"] = problem.join(spec_matrices(spec))
        scores["modal"] = misfits(model, model.parameters(problem.split(starts["modal"])),
                                  lines, floor, power)
        if not near and not (level > 0 and scores["modal"][1] <= MODAL_START_RATIO * level):
            weights = NoiseModel("data", floor) if nm.kind == "multiplicative" else nm
            try:
                starts["modal"] = problem.join(modal_fit(model, spec, weights, psd=psd))
                scores["modal"] = misfits(
                    model, model.parameters(problem.split(starts["modal"])), lines, floor,
                    power)
            except SpecbasisError:
                pass  # a modal fit that makes Z singular is no start
        start = min(scores, key=lambda n: scores[n][0])
    start_errors = {n: s[1] for n, s in scores.items()}
    theta = model.parameters(problem.split(starts[start]))

    fit = None
    estimator = start
    if refine and model.n_params <= MAX_PARAMETERS:
        progress.phase("refinement (maximum likelihood)")
        fit, start = _refine(model, starts, scores, problem, nm, psd, floor)
        theta = fit.theta
        estimator = f"refined ({nm.kind} noise{_path(fit, issued)})"
    elif refine:
        message = (f"refine: {model.n_params} parameters exceed the {MAX_PARAMETERS} a "
                   f"refinement forms; the linear estimate ({start}) is returned unrefined")
        warnings.warn(message, RuntimeWarning, stacklevel=4)
        issued.append(message)
    # The fit holds its responses; else by blocks (no (L, R, R) receptance).
    Xh = fit.Xh if fit is not None else model.responses(theta)
    stats = residual_statistics(lines, Xh, power, floor, dof_used=model.n_params)
    if nm.kind == "variance":
        assert nm.variance is not None  # the kind says it is given
        ref = np.abs(lines.X) ** 2 + (floor * lines.peaks()) ** 2
        ok = np.broadcast_to(lines.present[:, None, :], ref.shape) & (ref > 0)
        known_level = math.sqrt(float(np.median(nm.variance[ok] / ref[ok])))
    progress.phase("standard deviations (Fisher information) and damped modes")
    cov = None
    if fit is not None:
        cov = _covariance(fit.covariance, issued)
        if fit.hessian == "separable":
            message = (f"std: the standard deviations come from an approximate normal "
                       f"matrix (R = {R}: separable weights), within a factor of a few")
            warnings.warn(message, RuntimeWarning, stacklevel=4)
            issued.append(message)
    elif full_output and model.n_params <= MAX_PARAMETERS:
        cov = _covariance(lambda: covariance_at(model, theta, nm, stats.noise_fit), issued)

    def judge():
        relative_std = None if cov is None else determined(model, theta, cov)
        weakest = (float(check.joint.margins[R - 1])
                   if check.joint is not None and check.rank >= R else None)
        return verdict(stats, rank=check.rank, R=R, known_noise=known_level, weakest=weakest,
                       data_noise=check.noise, determined=relative_std,
                       chi2=None if nm.kind != "variance" else chi2_of_variances(
                           lines, Xh, nm.variance, model.n_params))  # the fit's, as judged

    outcome, reasons, noise_level = judge()
    if refine and outcome == "model-error" and fit is not None:
        # Where no weighting is right, fit in the user's measure; judge that fit (a
        # weighted fit that missed its minimum looks like model error too).
        progress.phase(f"least-squares fit in {measure} (model error)")
        fit, start = _refit_in_measure(model, problem, starts, (theta, start), spec,
                                       NoiseModel("uniform", floor, power=power), psd)
        estimator = f"refined (least squares in {measure}, model error)"
        theta, cov = fit.theta, _covariance(fit.covariance, issued)
        Xh = fit.Xh  # the fit holds its responses
        stats = residual_statistics(lines, Xh, power, floor, dof_used=model.n_params)
        outcome, reasons, noise_level = judge()
        if outcome != "model-error":
            kept = (fit, estimator, theta, cov, stats, outcome, reasons, noise_level)
            try:
                fit = fit_output_error(model, theta, nm, psd=psd)
            except SpecbasisError:
                fit = None
            if fit is not None:
                estimator = f"refined ({nm.kind} noise)"
                theta, cov = fit.theta, _covariance(fit.covariance, issued)
                Xh = fit.Xh  # the fit holds its responses
                stats = residual_statistics(lines, Xh, power, floor, dof_used=model.n_params)
                outcome, reasons, noise_level = judge()
            if fit is None or outcome == "model-error":  # the weights lead away: keep it
                fit, estimator, theta, cov, stats, outcome, reasons, noise_level = kept
    if outcome == "non-unique" and check.rank == R:
        # Full rank, yet the fit leaves the matrix undetermined (the basis check is silent).
        warnings.warn(f"{reasons[0]}; the identified matrix is not unique to the structure",
                      NonUniqueWarning, stacklevel=4)

    if not refine:
        reasons = reasons + (
            f"this is the linear estimate ({start}): its misfit holds the estimator's own "
            "error too (refine=True separates it from model error)",)
    if outcome == "model-error":
        progress.phase("other readings of the input (model error)")
        # Other readings of the input, each fitted: one that explains the data far better
        # makes a suspicion decisive (the command line stops on it).
        nominal = min(v for n, v in start_errors.items() if n != "modal")
        confirmed = confirmed_suspects(problem, reps, suspects, nominal, stats.noise_white,
                                       floor, power)
        for s in confirmed:
            if s.check == "reading":  # not suspected before: the others warned above
                issued.append(warn_suspect(s.message, stacklevel=5))
        suspects = confirmed

    mats = model.matrices(theta)
    if E is None and fit is None:
        matrix = starts[start]
    else:
        matrix = problem.join(mats)
    _definiteness(problem, matrix, issued)
    if not full_output:
        return (matrix, check) if return_basis else matrix

    if fit is not None:
        chi2, iterations, converged = fit.chi2, fit.iterations, fit.converged
    else:
        chi2, iterations, converged = stats.noise_fit**2, 0, True
    P = model.n_params
    formed = cov is not None
    if cov is None:  # no covariance: NaN, without P × P arrays (3.2 GB at R = 200)
        cov = np.broadcast_to(np.nan, (P, P))
        std_fisher = std = problem.join([np.full((R, R), np.nan)] * len(problem.unknowns))
        std_method = "fisher"
        undetermined: tuple[Undetermined, ...] = ()
    else:
        std_fisher = problem.join(entry_std(model, cov))
        cov, std_method = covariance_of_fit(model, fit, cov, outcome, nm, noise_level)
        undetermined = undetermined_directions(model, theta, cov, labels,
                                               None if fit is None else fit.normal)
        reasons = reasons + tuple(u.message for u in undetermined)
        std = unseen_entries(problem.join(entry_std(model, cov)), undetermined,
                             len(problem.unknowns))
    try:
        if not formed:
            m = problem.system(matrix).damped_modes()
            modal = Modal(m.natural_frequencies, m.damping_ratios, m.eigenvalues,
                          np.full(R, np.nan), np.full(R, np.nan))
        else:
            modal = damped_modes_with_std(problem.unknowns, model, problem.system(matrix),
                                          cov)
    except (SpecbasisError, np.linalg.LinAlgError):
        nan = np.full(R, np.nan)
        modal = Modal(nan, nan, nan + 0j, nan, nan)
    result = Identification(
        matrix=matrix, std=std, estimator=estimator, start=start, modal=modal,
        frf_error=stats.frf_error, noise_level=float(noise_level), verdict=outcome,
        reasons=reasons, quantity=problem.quantity, model=problem.model, measure=measure,
        noise_estimated=known_level is None, whiteness=stats.whiteness, chi2=float(chi2),
        iterations=int(iterations), converged=bool(converged), start_frf_errors=start_errors,
        covariance=cov, basis=check, warnings=tuple(issued), suspects=tuple(suspects),
        std_method=std_method, std_fisher=std_fisher, undetermined=undetermined, **said,
    )
    return (result, check) if return_basis else result
