"""Maximum-likelihood (output-error) refinement: Levenberg–Marquardt on the weighted FRF misfit.

Minimises ``Σ |x - x̂(θ)|² / σ²`` over the parameters of the unknown matrix
(:mod:`specbasis.outputerror`), each value weighted by its noise variance:

``"multiplicative"`` (default)
    ``σ² = a² (|x̂|² + (floor · peak)²)``: each value's error is a fraction ``a`` of
    the value, as the paper's noise model and most measured FRFs have it, down to
    a noise floor at ``floor`` times the largest magnitude of that FRF over the band
    (an analyser's dynamic range: ``floor = 1e-5`` is 100 dB). The weights follow the
    model's prediction ``x̂``, updated after every step (iteratively reweighted), and
    ``a`` is estimated from the residual.
``"data"``
    As multiplicative, but with the measured ``|x|`` in place of the model's and
    fixed: the same weights for every candidate, so that fits from several starts
    can be compared (and the first stage of a refinement is robust to a poor
    start); it is biased a little (the noise enters the weights), which the
    multiplicative stage then removes.
``"variance"``
    ``σ²`` known for every value (from coherence, repeats or the user): fixed weights,
    and ``a = 1``.
``"uniform"``
    The same weight for every value of a line, ``|ω|^(2k)`` (``k`` = 1 for mobility,
    2 for accelerance), over the data's mean weighted power: the plain relative misfit
    ``‖x̂ − x‖_F / ‖x‖_F`` that :func:`specbasis.validate` reports — the fit in the
    user's measure when the model does not describe the structure and no weighting is
    right.

Each iteration is a Gauss–Newton step with the exact gradient, damped
(Levenberg–Marquardt, Jacobi-scaled) until it lowers the misfit with the current
weights; the normal matrix is exact while it is affordable (``O(L n R⁴)``) and
otherwise the separable approximation, which slows the convergence but not its
limit. At the optimum the inverse of the normal matrix, times ``a²``, is the
covariance of the parameters (the Cramér–Rao bound for Gaussian noise of that
variance).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

# As progress_line: ``progress`` is an argument of fit_output_error.
from . import progress as progress_line
from .budget import check_memory, memory_budget
from .errors import SpecbasisError
from .outputerror import OutputErrorModel

__all__ = [
    "DENSE_COPIES", "HESSIAN_BUDGET", "MATRIX_FREE_CG", "MAX_PARAMETERS", "NOISE_MODELS",
    "SAMPLE_PREDICTS", "SCREEN_STEPS", "STAT_DROP", "Fit", "NoiseModel",
    "conjugate_gradients", "dense_bytes", "fit_bytes", "fit_output_error", "hessian_sample",
    "inverse_normal", "sample_budget", "screened_fit",
]

#: Noise models of the refinement.
NOISE_MODELS = ("multiplicative", "data", "variance", "uniform")

#: Complex multiply-adds a normal matrix may cost (~5 s on one core, the kernel summed over
#: rows first); above, a sample of lines (the Fisher covariance of a linear estimate: 4x).
HESSIAN_BUDGET = 1e10
# Largest number of parameters whose dense normal matrix is formed (8 P² bytes: 290 MB).
MAX_PARAMETERS = 6000
#: ``P × P`` arrays a dense step holds at once (the normal matrix, its scaled copy and
#: factor, the kernel's two accumulators); beyond the budget, the matrix-free path.
DENSE_COPIES = 5
#: The sampled normal matrix costs at most this many predictions over every line
#: (:func:`sample_budget`).
SAMPLE_PREDICTS = 4
#: Conjugate-gradient iterations per step of the matrix-free path.
MATRIX_FREE_CG = 60
#: A fit whose normal matrix is not formed afresh at every step (sampled, separable,
#: none, or a costly one kept once the steps are small: its convergence is then linear)
#: stops once a step lowers the misfit by less than this fraction of the estimate's
#: expected spread, ``2 Δφ / a² < STAT_DROP · P``, or once the rest its last two drops
#: foretell (``Δφ ρ / (1 - ρ)``, ``ρ`` their ratio, below 1/2) is: what remains is far
#: inside the statistical error (a 60-mass chain over 4,000 lines from the modal start:
#: drops of 2.4 P, 0.08 P, 0.002 P in those units; it now stops after the second).
STAT_DROP = 0.01


@dataclass(frozen=True, eq=False)
class NoiseModel:
    """How the variance of each measured value is modelled (see the module notes).

    Attributes
    ----------
    kind : {"multiplicative", "data", "variance", "uniform"}
    floor : float
        Multiplicative: the noise floor, as a fraction of each FRF's largest
        magnitude over the band.
    variance : numpy.ndarray, shape (L, R, n), or None
        Variance: ``σ²`` of every value in the line layout.
    power : int
        Uniform: the weight of a line is ``|ω|^(2 power)``.
    """

    kind: str = "multiplicative"
    floor: float = 1e-5
    variance: np.ndarray | None = None
    power: int = 0

    @property
    def iterative(self) -> bool:
        return self.kind == "multiplicative"

    def shape(self, model: OutputErrorModel, Xh: np.ndarray, peaks: np.ndarray) -> np.ndarray:
        """``σ²`` of every value up to the factor ``a²``: ``(L, R, n)``, inf where absent."""
        lines = model.lines
        if self.kind == "multiplicative":
            s = np.abs(Xh) ** 2 + (self.floor * peaks) ** 2
        elif self.kind == "data":
            s = np.abs(lines.X) ** 2 + (self.floor * peaks) ** 2
        elif self.kind == "variance":
            s = np.array(self.variance, dtype=float)
        else:
            s = np.broadcast_to(np.abs(lines.omega)[:, None, None] ** (-2.0 * self.power),
                                Xh.shape).copy()
            # In units of the data's mean weighted power, so that chi2 is the squared
            # relative misfit per degree of freedom, whatever the units (the fit is not
            # changed by a common factor of the weights).
            present = np.broadcast_to(lines.present[:, None, :], s.shape)
            power = np.abs(lines.X[present]) ** 2 / s[present]
            level = float(np.mean(power)) if power.size else 0.0
            s *= level if level > 0 and np.isfinite(level) else 1.0
        s[~np.broadcast_to(lines.present[:, None, :], s.shape)] = np.inf
        # A value of zero variance (exact zero response and no floor) would get infinite
        # weight; give it the smallest positive variance seen instead.
        bad = ~(s > 0)
        if bad.any():
            finite = s[np.isfinite(s) & (s > 0)]
            s[bad] = finite.min() if finite.size else 1.0
        return s


@dataclass(frozen=True, eq=False)
class Fit:
    """Result of :func:`fit_output_error`.

    Attributes
    ----------
    theta : numpy.ndarray, shape (P,)
        The parameters at the optimum.
    H, Xh : numpy.ndarray
        Receptance (L, R, R) and predicted responses (L, R, n) there.
    sigma2 : numpy.ndarray, shape (L, R, n)
        ``σ²`` of every value up to ``scale`` (inf where absent).
    scale : float
        ``a²``: estimated (multiplicative, uniform) or 1 (known variance).
    chi2 : float
        ``Σ |x - x̂|² / σ²`` over the degrees of freedom ``n_obs - P/2`` (1 when the
        residual is the modelled noise, for a known variance); for a multiplicative
        model over the values above the noise floor.
    normal : numpy.ndarray, shape (P, P), or None
        The Gauss–Newton normal matrix ``2 Re Jᴴ Σ⁻¹ J`` at the optimum, with ``σ²``
        up to ``scale``: the covariance of ``theta`` is ``scale · normal⁻¹``. None
        on the matrix-free path (it does not fit the memory budget).
    hessian : str
        ``"exact"`` (every line or a sample of them), ``"separable"`` (the weights'
        separable approximation: for large ``R``, and then ``normal`` — hence the
        covariance — is approximate) or ``"matrix-free"`` (no ``P × P`` matrix fits
        ``SPECBASIS_MAX_BYTES``: conjugate gradients on Jacobian products with the
        normal matrix's diagonal as preconditioner; the optimum is the same).
    iterations : int
    converged : bool
    history : tuple of float
        The weighted misfit after each accepted step.
    needed : int
        Matrix-free: the bytes the dense path would have needed.
    """

    theta: np.ndarray
    H: np.ndarray
    Xh: np.ndarray
    sigma2: np.ndarray
    scale: float
    chi2: float
    normal: np.ndarray | None
    hessian: str
    iterations: int
    converged: bool
    history: tuple = field(default=())
    needed: int = 0

    def covariance(self) -> np.ndarray:
        """Covariance of the parameters, ``scale · normal⁻¹`` (pseudo-inverse if singular).

        Raises
        ------
        MemoryBudgetError
            On the matrix-free path: the ``P × P`` matrices do not fit the budget.
        """
        if self.normal is None:
            P = self.theta.size
            check_memory(self.needed, f"std: the covariance of {P} parameters beside the "
                         "fit's arrays", "fewer parameters (elements=) or fewer coordinates")
            raise SpecbasisError("std: the fit ran matrix-free under a smaller memory "
                                 "budget; fit again to form the covariance")
        return self.scale * inverse_normal(self.normal)


def inverse_normal(N: np.ndarray) -> np.ndarray:
    """``N⁻¹`` of a normal matrix (Jacobi-scaled; a pseudo-inverse where it is singular).

    By a Cholesky factor where the scaled matrix is well conditioned (reciprocal
    condition, LAPACK's estimate, above 1e-10): a ninth of the eigendecomposition's
    work (P = 5,050 at R = 100: seconds, not minutes); else the eigendecomposition,
    whose directions below 1e-13 of the largest are cut.
    """
    d = np.sqrt(np.clip(np.diag(N), np.finfo(float).tiny, None))
    Ns = N / np.outer(d, d)
    Ns = (Ns + Ns.T) / 2
    c, info = sla.lapack.dpotrf(Ns, lower=0, clean=1)
    if info == 0:
        rcond, info_c = sla.lapack.dpocon(c, float(np.abs(Ns).sum(axis=0).max()), uplo="U")
        if info_c == 0 and rcond > 1e-10:
            inv, info_i = sla.lapack.dpotri(c, lower=0)
            if info_i == 0:
                inv = np.triu(inv) + np.triu(inv, 1).T
                return inv / np.outer(d, d)
    lam, V = np.linalg.eigh(Ns)
    keep = lam > lam.max() * 1e-13
    inv = (V[:, keep] / lam[keep]) @ V[:, keep].T
    return inv / np.outer(d, d)


def _solve(N: np.ndarray, b: np.ndarray, lam: float) -> np.ndarray:
    """``(N + λ diag N)⁻¹ b`` on the Jacobi-scaled system."""
    d = np.sqrt(np.clip(np.diag(N), np.finfo(float).tiny, None))
    A = N / np.outer(d, d)
    A[np.diag_indices_from(A)] += lam
    try:
        return sla.solve(A, b / d, assume_a="pos", check_finite=False) / d
    except (np.linalg.LinAlgError, sla.LinAlgError, ValueError):
        lamv, V = np.linalg.eigh((A + A.T) / 2)
        keep = lamv > max(lamv.max(), 0) * 1e-13
        return (V[:, keep] @ ((V[:, keep].T @ (b / d)) / lamv[keep])) / d


def conjugate_gradients(apply, b, precond, tol: float = 1e-3, max_iter: int = 30) -> np.ndarray:
    """Preconditioned conjugate gradients for ``A x = b`` (``A`` symmetric positive definite)."""
    x = np.zeros_like(b)
    r = b.copy()
    z = precond(r)
    p = z.copy()
    rz = float(r @ z)
    stop = tol * np.linalg.norm(b)
    for _ in range(max_iter):
        Ap = apply(p)
        denom = float(p @ Ap)
        if not denom > 0:
            break
        alpha = rz / denom
        x += alpha * p
        r -= alpha * Ap
        if np.linalg.norm(r) <= stop:
            break
        z = precond(r)
        rz_new = float(r @ z)
        p = z + (rz_new / rz) * p
        rz = rz_new
    return x


def _preconditioner(N: np.ndarray, lam: float):
    """``v -> (N + λ diag N)⁻¹ v`` by a Cholesky factor of the Jacobi-scaled matrix."""
    d = np.sqrt(np.clip(np.diag(N), np.finfo(float).tiny, None))
    A = N / np.outer(d, d)
    A[np.diag_indices_from(A)] += lam
    try:
        c = sla.cho_factor(A, check_finite=False)
        return lambda v: sla.cho_solve(c, v / d, check_finite=False) / d
    except (np.linalg.LinAlgError, sla.LinAlgError):
        return lambda v: _solve(N, v, lam)


def hessian_sample(model: OutputErrorModel, information: np.ndarray,
                   budget: float | None = None):
    """The lines of the normal matrix: all of them while affordable, else a weighted sample.

    A systematic sample, in frequency order so that every part of the band is
    represented, with probabilities proportional to ``s_f``, half each line's share
    of the ``information`` (see :meth:`OutputErrorModel.line_information`) and half
    a uniform share (a defensive mixture): a line is kept with probability
    ``π_f = min(1, m s_f / Σ s)`` for the ``m`` lines the budget affords and
    weighted by ``1 / π_f``, so that the sampled matrix estimates the whole one
    (Horvitz–Thompson); the most informative lines (``π_f = 1``) are always in. The
    uniform half bounds every weight by ``2 L / m``: sampling by the information
    alone gives the rare lines of the weakly informed parameters (the heavily damped
    modes) weights in the thousands, and the sampled matrix, as a preconditioner of
    the exact one, a condition number of 1e9 (a 30-mass chain, 50 of 1,000 lines;
    the mixture: 460, uniform alone 590).

    ``budget``: complex multiply-adds allowed (default :data:`HESSIAN_BUDGET`).

    Returns
    -------
    lines : numpy.ndarray of int or None
        The sampled lines, ascending (None: all).
    weights : numpy.ndarray or None
        The weight ``1 / π_f`` of each.
    """
    L = model.lines.L
    budget = HESSIAN_BUDGET if budget is None else budget
    m = int(budget // max(model.normal_cost(), 1.0))
    if m >= L:
        return None, None
    m = max(m, min(L, 8))
    s = np.maximum(np.asarray(information, dtype=float), 0.0)
    total = float(s.sum())
    s = (0.5 * s / total if total > 0 and np.isfinite(total) else 0.0 * s) + 0.5 / L
    pi = np.zeros(L)
    free = np.ones(L, dtype=bool)
    for _ in range(L):  # certainties first: lines whose share exceeds one draw
        quota = m - np.count_nonzero(~free)
        pi[free] = quota * s[free] / s[free].sum()
        over = free & (pi >= 1.0)
        if not over.any():
            break
        pi[over] = 1.0
        free &= ~over
    cum = np.cumsum(pi)
    marks = np.arange(0.5, cum[-1], 1.0)
    picked = np.unique(np.searchsorted(cum, marks))
    picked = np.union1d(picked, np.flatnonzero(pi >= 1.0))
    return picked, 1.0 / pi[picked]


def sample_budget(model: OutputErrorModel) -> float:
    """Multiply-adds for the normal matrix: :data:`HESSIAN_BUDGET` (every line while it
    affords them); when it does not and lines are sampled, less where
    :data:`SAMPLE_PREDICTS` predictions over every line cost less (a sample of at least
    ``R`` lines): a sample that costs far more than the steps it preconditions is no
    saving (R = 60 over 4,000 lines: 67 lines, a third of the budget's)."""
    L, R, n = model.lines.L, model.lines.R, model.lines.n
    if L * model.normal_cost() <= HESSIAN_BUDGET:
        return HESSIAN_BUDGET
    predict = float(L) * R * R * (R + n)  # one receptance and its responses, every line
    return min(HESSIAN_BUDGET, max(SAMPLE_PREDICTS * predict, R * model.normal_cost()))


def fit_bytes(model: OutputErrorModel) -> int:
    """Bytes of the arrays a fit holds that grow with the lines: about six ``(L, R, R)``
    (``Z`` and ``H`` with their workspace, the weights' fits, the kernel's products) and twenty
    ``(L, R, n)`` complex (responses, residuals, weights, their trials)."""
    L, R, n = model.lines.L, model.lines.R, model.lines.n
    return 16 * L * R * (6 * R + 20 * n)


def dense_bytes(model: OutputErrorModel) -> int:
    """Bytes of the ``P × P`` arrays of a dense step (:data:`DENSE_COPIES` of them)."""
    return DENSE_COPIES * 8 * model.n_params**2


def _line_weights(weights, L, sample):
    out = np.zeros(L)
    out[sample] = weights
    return out[:, None, None]


def _project_psd(model: OutputErrorModel, theta: np.ndarray) -> np.ndarray:
    """``θ`` with every unknown made positive semi-definite (elements: ``θ ≥ 0``)."""
    out = theta.copy()
    for k, (u, Th) in enumerate(zip(model.unknowns, model.matrices(theta), strict=True)):
        a, b = model.offsets[k], model.offsets[k + 1]
        if u.elements is not None:
            out[a:b] = np.maximum(out[a:b], 0.0)
        else:
            lam, V = np.linalg.eigh((Th + Th.T) / 2)
            out[a:b] = model.unknown_parameters(k, (V * np.maximum(lam, 0.0)) @ V.T)
    return out


def fit_output_error(
    model: OutputErrorModel,
    theta0: np.ndarray,
    noise: NoiseModel,
    *,
    psd: bool = False,
    max_iter: int = 60,
    rtol: float = 1e-9,
    hessian: str | None = None,
    progress: bool | None = None,
) -> Fit:
    """Levenberg–Marquardt fit of the output-error model from ``theta0``.

    Parameters
    ----------
    model : OutputErrorModel
    theta0 : numpy.ndarray, shape (P,)
        The start (a linear estimate).
    noise : NoiseModel
    psd : bool
        Keep every unknown positive semi-definite (projected steps).
    max_iter : int
        Most Gauss–Newton steps.
    rtol : float
        Converged when a step changes ``θ`` by less than ``rtol`` (relative) or the
        misfit by less than ``rtol²``.
    hessian : {"exact", "separable"}, optional
        How each line's part of the normal matrix is formed (default ``"exact"``);
        the lines are all of them or, when they cost more than
        :data:`HESSIAN_BUDGET`, a sample (:func:`hessian_sample`).
    progress : bool or None
        A progress line on stderr (:mod:`specbasis.progress`): None shows it on
        the display that is on (the command line's) or else on a terminal once
        the fit has taken 2 s; True always; False never.

    Returns
    -------
    Fit

    Raises
    ------
    SpecbasisError
        The start makes the impedance singular at a line, or there are more
        parameters than :data:`MAX_PARAMETERS`.
    """
    with progress_line.shown(progress), \
            progress_line.step("fit", total=max_iter, bound=True, unit="steps") as bar:
        return _fit(model, theta0, noise, psd, max_iter, rtol, hessian, bar)


def _fit(model: OutputErrorModel, theta0, noise: NoiseModel, psd: bool, max_iter: int,
         rtol: float, hessian, bar: progress_line.Step) -> Fit:
    """:func:`fit_output_error`, reporting its steps to ``bar``."""
    if model.n_params > MAX_PARAMETERS:
        raise SpecbasisError(
            f"refine: {model.n_params} parameters are more than the {MAX_PARAMETERS} whose "
            "normal matrix is formed"
        )
    lines = model.lines
    check_memory(fit_bytes(model), f"refine: the fit's arrays over {lines.L} lines "
                 f"(R = {lines.R}, {lines.n} load cases per line)",
                 "fewer lines (a coarser band) or fewer coordinates")
    method = hessian or "exact"
    # The P × P matrices do not fit beside the fit's arrays: the matrix-free path.
    free = fit_bytes(model) + dense_bytes(model) > memory_budget()
    if free:
        method = "matrix-free"
    peaks = lines.peaks()
    theta = np.array(theta0, dtype=float)
    if psd:
        theta = _project_psd(model, theta)
    try:
        H, Xh = model.predict(theta)
    except np.linalg.LinAlgError:
        raise SpecbasisError(
            "refine: the start makes the impedance singular at a frequency line"
        ) from None
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    n_values = int(present.sum())
    S = noise.shape(model, Xh, peaks)
    W = np.where(present, 1.0 / S, 0.0)
    sample, sample_weights = (None, None) if free else hessian_sample(
        model, model.line_information(H, Xh, W), sample_budget(model))
    # A normal matrix that costs little is formed at every step (Gauss–Newton); a costly
    # one while the steps are large, then kept (the gradient stays exact, so the limit is
    # the same; the convergence becomes linear).
    cheap = sample is None and lines.L * model.normal_cost() <= HESSIAN_BUDGET / 4
    # Too few lines to sample for a good matrix (large R): the separable approximation
    # over every line, O(L R⁴), as the preconditioner instead.
    separable = not free and sample is not None and sample.size < max(8, lines.R // 4)
    if separable:
        method = "separable"

    def normal_matrix(H, Xh, W):
        if sample is None or separable:
            return model.normal(H, Xh, W, method)
        return model.normal(H, Xh, W * _line_weights(sample_weights, W.shape[0], sample),
                            method, lines=sample)

    lam = 1e-4
    history = []
    drops: list[float] = []
    converged = False
    N = None
    theta_N = theta
    change = math.inf
    it = 0
    for it in range(1, max_iter + 1):
        if it > 1:
            bar.update(it - 1, detail=f"relative change {change:.1e}")
        E = np.where(present, lines.X - Xh, 0.0)
        phi = float(np.sum(W * (E.real**2 + E.imag**2)))
        lin = model.linearize(H, Xh, W)
        b = lin.rhs(E)
        if free:
            diag = np.clip(model.normal_diagonal(H, Xh, W), np.finfo(float).tiny, None)
        elif N is None or cheap or (sample is None and change > 1e-2):
            N = normal_matrix(H, Xh, W)
            theta_N = theta
        while True:
            if free:
                def apply_free(v, lin=lin, damp=lam * diag):
                    return lin.normal_apply(v) + damp * v

                step = conjugate_gradients(apply_free, b, lambda v, d=diag * (1 + lam): v / d,
                                           tol=min(0.1, max(1e-6, 0.5 * change)),
                                           max_iter=MATRIX_FREE_CG)
            elif sample is None:
                assert N is not None  # formed above on this path
                step = _solve(N, b, lam)
            else:
                assert N is not None
                # The sampled matrix preconditions conjugate gradients on the exact one.
                damp = lam * np.clip(np.diag(N), np.finfo(float).tiny, None)

                def apply(v, lin=lin, damp=damp):
                    return lin.normal_apply(v) + damp * v

                # Inexact Newton: a loose solve while the steps are large, tighter near the end.
                step = conjugate_gradients(apply, b, _preconditioner(N, lam),
                            tol=min(0.1, max(1e-4, 0.5 * change)))
            trial = theta + step
            if psd:
                trial = _project_psd(model, trial)
            try:
                # The trial's responses alone (LU solves by blocks of lines, no second
                # (L, R, R) array); its receptance only once it is accepted.
                H_t, Xh_t = None, model.responses(trial)
                E_t = np.where(present, lines.X - Xh_t, 0.0)
                phi_t = float(np.sum(W * (E_t.real**2 + E_t.imag**2)))
            except np.linalg.LinAlgError:
                phi_t = math.inf
            if phi_t <= phi:
                lam = max(lam / 4, 1e-12)
                break
            lam *= 8
            if lam > 1e12:
                phi_t, trial, H_t, Xh_t = phi, theta, H, Xh
                break
        change = float(np.linalg.norm(trial - theta)) / max(float(np.linalg.norm(trial)),
                                                             float(np.finfo(float).tiny))
        drop = (phi - phi_t) / max(phi, np.finfo(float).tiny)
        if H_t is None:
            try:
                H_t, Xh_t = model.predict(trial)
            except np.linalg.LinAlgError:  # solvable by LU yet not inverted: keep theta
                trial, H_t, Xh_t, phi_t = theta, H, Xh, phi
        theta, H, Xh = trial, H_t, Xh_t
        history.append(phi_t)
        if noise.iterative:
            S = noise.shape(model, Xh, peaks)
            W = np.where(present, 1.0 / S, 0.0)
        # With a sampled matrix each step costs conjugate gradients: stop at an optimisation
        # error far below any statistical one (relative errors of 1e-3 and more at this size).
        enough = rtol if sample is None and not free else max(
            rtol, 1e-5 if not separable else 1e-4)
        # Or converged to well within the statistical error: a step whose drop moves θ by
        # less than a hundredth of the estimate's own spread (Mahalanobis² 2 Δφ / a² under
        # STAT_DROP · P, P its expectation), when the normal matrix is not formed afresh
        # at every step (conjugate gradients, or a costly matrix kept: linear convergence).
        # The rest of a linearly converging fit is about drop · ρ / (1 - ρ), ρ the ratio of
        # the last two drops: once that too is negligible the next step need not be made.
        scale_now = phi_t / max(n_values - model.n_params / 2, 1.0)
        last = phi - phi_t
        ratio = last / drops[-1] if drops and drops[-1] > 0 else math.inf
        rest = last * ratio / (1 - ratio) if ratio < 0.5 else math.inf
        drops.append(last)
        settled = (not cheap and it > 1 and scale_now > 0
                   and 2 * min(last, rest) / scale_now < STAT_DROP * model.n_params)
        if change < enough or (drop < enough**2 and it > 1) or settled or lam > 1e12:
            converged = change < enough or drop < enough**2 or settled
            break
    bar.update(it, detail="converged" if converged else "stopped")
    E = np.where(present, lines.X - Xh, 0.0)
    r2 = W * (E.real**2 + E.imag**2)
    if noise.kind in ("multiplicative", "data"):
        # a² from the values the multiplicative model describes: above the floor, where an
        # error is a fraction of the value (below, a simulated relative error would be
        # smaller than the floor says and bias a² low).
        ref = np.abs(Xh if noise.kind == "multiplicative" else lines.X)
        counted = present & (ref > noise.floor * peaks)
        if not counted.any():
            counted = present
    else:
        counted = present
    n_counted = int(counted.sum())
    dof = max(n_counted - model.n_params / 2 * n_counted / max(int(present.sum()), 1), 1.0)
    chi2 = float(np.sum(np.where(counted, r2, 0.0))) / dof
    scale = 1.0 if noise.kind == "variance" else chi2
    if sample is not None and lines.L * model.normal_cost() <= 4 * HESSIAN_BUDGET:
        sample = None  # the covariance deserves the exact matrix when it is within reach
        normal = normal_matrix(H, Xh, W)
    elif free:
        normal = None
    elif sample is not None and N is not None and float(np.linalg.norm(theta - theta_N)) <= (
            1e-2 * max(float(np.linalg.norm(theta)), float(np.finfo(float).tiny))):
        # A sampled matrix formed within 1 % of the optimum: the information there to well
        # within its own sampling error (forming it again costs as much as a few steps).
        normal = N
    else:
        normal = normal_matrix(H, Xh, W)
    return Fit(theta=theta, H=H, Xh=Xh, sigma2=S, scale=scale, chi2=chi2, normal=normal,
               hessian=method, iterations=it, converged=converged, history=tuple(history),
               needed=fit_bytes(model) + dense_bytes(model) if free else 0)


#: Steps each start gets before the best of them is iterated to convergence: the
#: minima are told apart within a few steps, and polishing all costs several times more.
SCREEN_STEPS = 10


@progress_line.scoped
def screened_fit(model, thetas: dict, noise: NoiseModel, psd: bool, score, max_iter: int = 60):
    """``(fit, name)``: :data:`SCREEN_STEPS` steps from each start, the best run in full.

    ``thetas`` maps a name to a start, ``score(fit)`` ranks the screened fits (lowest
    best). Raises :class:`SpecbasisError` when every start makes ``Z`` singular.

    The best is fitted again from its start rather than continued: a restart resets
    the Levenberg–Marquardt damping, whose first small steps can pass for convergence.
    """
    best = None
    screening = progress_line.phase("screening the starts", total=len(thetas))
    for name, theta0 in thetas.items():
        screening.update(detail="the refined fit" if name is None else f"from {name}")
        try:
            fit = fit_output_error(model, theta0, noise, psd=psd,
                                   max_iter=min(SCREEN_STEPS, max_iter))
        except SpecbasisError:
            continue
        finally:
            screening.advance()
        objective = score(fit)
        if best is None or objective < best[0]:
            best = (objective, fit, name)
    if best is None:
        raise SpecbasisError("refine: every start makes the impedance singular")
    _, fit, name = best
    if not fit.converged and max_iter > SCREEN_STEPS:
        progress_line.phase(f"from the best start ({name})")
        fit = fit_output_error(model, thetas[name], noise, psd=psd, max_iter=max_iter)
    return fit, name
