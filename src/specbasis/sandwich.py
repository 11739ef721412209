"""A covariance of the refined parameters that holds when the model is wrong: the sandwich.

The Fisher covariance ``a² N⁻¹`` (:mod:`specbasis.fisher`) is the spread of the
estimate when the residual is the modelled noise: independent from value to value,
of variance ``a² σ²``. Under model error (a condensed model, a damping model that
does not describe the structure) the residual is mostly the model's error, smooth
across the frequency lines, and the lines disagree with each other about the
parameters by more than the noise says. The maximum-likelihood estimate solves the
estimating equation ``Σ_l g_l(θ̂) = 0``, ``g_l = 2 Re J_lᴴ W_l e_l`` the score of
line ``l`` (minus half the gradient of its weighted misfit), whatever the truth;
its covariance is then the sandwich (Huber 1967, White 1982)

.. math::

    \\operatorname{cov} \\hat\\theta = N^{-1}\\, \\Omega\\, N^{-1}, \\qquad
    \\Omega = \\operatorname{var} \\sum_l g_l ,

``N = 2 Re Jᴴ W J`` the normal matrix (the bread). The lines are independent
observations of the noise, so ``Ω = Σ_l g_l g_lᵀ`` (:data:`METHODS` ``"sandwich"``);
a smooth residual makes neighbouring lines' scores correlated, and then ``Ω`` is
estimated from the sums of ``b`` adjacent lines' scores (``"block-sandwich"``,
overlapping batch means, which is the Bartlett-kernel HAC estimator of Newey &
West 1987 with bandwidth ``b - 1``), the block length ``b`` chosen from the
lag-1 correlation of the scores by Andrews' (1991) AR(1) plug-in rule.

What it estimates is the spread of the estimate over data sets whose lines differ
as these lines differ from each other: under model error that spread holds the
estimate's sensitivity to the model's error, which the Fisher information ignores;
it does not hold the part of the error that every line shares (a bias common to
the whole band), so it is not a bound on the distance to a projected truth
(``benchmarks/results/coverage.md`` measures both).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .budget import check_memory
from .outputerror import OutputErrorModel
from .refine import HESSIAN_BUDGET, NoiseModel, hessian_sample, inverse_normal

__all__ = ["METHODS", "Sandwich", "block_length", "covariance_of_fit", "line_scores",
           "noise_covariance", "sandwich_covariance"]

#: What a standard deviation can come from (``Identification.std_method``).
METHODS = ("fisher", "sandwich", "block-sandwich", "bootstrap")

# Bytes of complex temporaries per chunk of lines in the scores.
_CHUNK_BYTES = 2**25
# Multiply-adds of the overlapping sum Σ_t w_t w_tᵀ allowed; above, non-overlapping blocks.
_OUTER_BUDGET = 2e10


@dataclass(frozen=True, eq=False)
class Sandwich:
    """The sandwich covariance and how it was formed.

    Attributes
    ----------
    covariance : numpy.ndarray, shape (P, P)
        ``N⁻¹ Ω N⁻¹``.
    method : {"sandwich", "block-sandwich"}
        Lines one by one (``block == 1``) or blocks of adjacent lines.
    block : int
        The block length ``b``, lines.
    correlation : float
        The lag-1 correlation of the scores along the lines that chose ``b``.
    """

    covariance: np.ndarray
    method: str
    block: int
    correlation: float


def line_scores(model: OutputErrorModel, H: np.ndarray, Xh: np.ndarray, W: np.ndarray,
                E: np.ndarray) -> np.ndarray:
    """Each line's share of ``2 Re Jᴴ W e``: the scores ``g_l``, shape ``(L, P)``.

    Their sum over the lines is :meth:`OutputErrorModel.rhs` (zero at the optimum).

    Parameters
    ----------
    model : OutputErrorModel
    H : numpy.ndarray, complex, shape (L, R, R)
        Receptance at the estimate.
    Xh : numpy.ndarray, complex, shape (L, R, n)
        Predicted responses.
    W : numpy.ndarray, shape (L, R, n)
        Weights ``1/σ²`` (0 where a slot is empty).
    E : numpy.ndarray, complex, shape (L, R, n)
        The residual ``x - x̂``.
    """
    L, R, n = Xh.shape
    P = model.n_params
    check_memory(8 * L * P, f"the scores of {L} lines for {P} parameters (sandwich covariance)")
    out = np.empty((L, P))
    step = max(1, _CHUNK_BYTES // (16 * R * (2 * R + n)))
    for a in range(0, L, step):
        b = min(L, a + step)
        # Per line: B = (W ∘ e) x̂ᴴ, then -2 Re conj(c) Hᴴ B mapped to the parameters,
        # as in Linearization.rhs but without the sum over the lines.
        B = (W[a:b] * E[a:b]) @ np.conj(np.swapaxes(Xh[a:b], 1, 2))
        HB = np.conj(np.swapaxes(H[a:b], 1, 2)) @ B
        for k, u in enumerate(model.unknowns):
            G = -2.0 * np.real(np.conj(u.coef[a:b])[:, None, None] * HB).reshape(b - a, R * R)
            lo, hi = model.offsets[k], model.offsets[k + 1]
            out[a:b, lo:hi] = np.asarray(model.parameter_map(k).T @ G.T).T
    return out


def block_length(scores: np.ndarray, bread_inverse: np.ndarray) -> tuple[int, float]:
    """``(b, ρ)``: the block length for the scores and the lag-1 correlation that chose it.

    The scores are taken through ``N⁻¹`` (each line's pull on the estimate) and
    scaled to unit variance; ``ρ_p`` of each parameter's series gives Andrews'
    (1991) AR(1) plug-in bandwidth for the Bartlett kernel,
    ``S = 1.1447 (α L)^{1/3}``, ``α = Σ 4ρ²/((1-ρ)⁶(1+ρ)²) / Σ 1/(1-ρ)⁴``,
    and ``b = S + 1`` (at most ``L / 4``, so that the blocks still vary).
    ``b = 1`` (lines one by one) when the scores are uncorrelated (``ρ`` within
    the ``2/√L`` of white noise).
    """
    L = scores.shape[0]
    u = scores @ bread_inverse
    u = u - u.mean(axis=0)
    var = np.sum(u * u, axis=0)
    ok = var > 0
    if L < 8 or not ok.any():
        return 1, 0.0
    rho_p = np.sum(u[1:, ok] * u[:-1, ok], axis=0) / var[ok]
    rho_p = np.clip(rho_p, -0.97, 0.97)
    # The parameters' pulls weighted equally (each scaled to unit variance).
    rho = float(np.mean(rho_p))
    if rho <= 2.0 / math.sqrt(L):
        return 1, rho
    alpha = float(np.sum(4 * rho_p**2 / ((1 - rho_p) ** 6 * (1 + rho_p) ** 2))
                  / np.sum(1 / (1 - rho_p) ** 4))
    S = 1.1447 * (alpha * L) ** (1 / 3)
    return int(min(max(1, math.ceil(S) + 1), max(1, L // 4))), rho


def sandwich_covariance(model: OutputErrorModel, H: np.ndarray, Xh: np.ndarray,
                        W: np.ndarray, normal: np.ndarray, block: int | None = None
                        ) -> Sandwich:
    """The sandwich covariance ``N⁻¹ Ω N⁻¹`` of the output-error estimate (module notes).

    Parameters
    ----------
    model : OutputErrorModel
    H, Xh : numpy.ndarray
        Receptance ``(L, R, R)`` and predicted responses ``(L, R, n)`` at the estimate.
    W : numpy.ndarray, shape (L, R, n)
        The fit's weights ``1/σ²`` (up to a common factor: it cancels).
    normal : numpy.ndarray, shape (P, P)
        The normal matrix ``2 Re Jᴴ W J`` with the same weights.
    block : int, optional
        Lines per block; default from the scores' correlation (:func:`block_length`).

    Returns
    -------
    Sandwich

    Notes
    -----
    ``Ω = c/b Σ_t w_t w_tᵀ`` over the overlapping windows ``w_t`` of ``b`` lines'
    scores (non-overlapping ones when that sum would cost more than
    ``2·10¹⁰`` multiply-adds), ``c = L / (L - b + 1)`` for the windows and
    ``L / (L - P)`` for the scores' own fit (the residual is shorter than the
    noise by the ``P`` directions fitted, HC1 of MacKinnon & White 1985).
    """
    lines = model.lines
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    E = np.where(present, lines.X - Xh, 0.0)
    Wm = np.where(present, W, 0.0)
    g = line_scores(model, H, Xh, Wm, E)
    L, P = g.shape
    Ninv = inverse_normal(normal)
    if block is None:
        b, rho = block_length(g, Ninv)
    else:
        b, rho = max(1, min(int(block), L)), math.nan
    c = L / max(L - P, 1)
    if b == 1:
        meat = c * (g.T @ g)
    elif (L - b + 1) * P * P <= _OUTER_BUDGET:
        cum = np.concatenate([np.zeros((1, P)), np.cumsum(g, axis=0)])
        w = cum[b:] - cum[:-b]
        meat = (c * L / ((L - b + 1) * b)) * (w.T @ w)
    else:
        edges = np.arange(0, L, b)
        w = np.add.reduceat(g, edges, axis=0)
        meat = c * (w.T @ w)
    cov = Ninv @ meat @ Ninv
    return Sandwich((cov + cov.T) / 2, "sandwich" if b == 1 else "block-sandwich", b, rho)



def noise_covariance(model: OutputErrorModel, H: np.ndarray, Xh: np.ndarray, W: np.ndarray,
                     normal: np.ndarray, variance: np.ndarray) -> np.ndarray:
    """The covariance of an estimate fitted with weights ``W`` under noise of ``variance``.

    ``N⁻¹ (2 Re Jᴴ W Σ W J) N⁻¹`` with ``Σ = diag(variance)``: the sandwich whose meat
    is the noise model's (exact to first order when the data's noise has that variance,
    whatever weights the fit used); with ``W = Σ⁻¹`` it is the Fisher covariance
    ``N⁻¹``. A meat above :data:`~specbasis.refine.HESSIAN_BUDGET` is formed on a
    sample of lines (:func:`~specbasis.refine.hessian_sample`).
    """
    Ninv = inverse_normal(normal)
    WSW = W * W * np.where(W > 0, variance, 0.0)
    # The meat on the fit's own budget: a sampled meat errs by a fraction of the variance.
    sample, weights = hessian_sample(model, model.line_information(H, Xh, WSW),
                                     HESSIAN_BUDGET)
    if sample is None:
        meat = model.normal(H, Xh, WSW)
    else:
        line_w = np.zeros(model.lines.L)
        line_w[sample] = weights
        meat = model.normal(H, Xh, WSW * line_w[:, None, None], lines=sample)
    cov = Ninv @ meat @ Ninv
    return (cov + cov.T) / 2


def covariance_of_fit(model: OutputErrorModel, fit, fisher: np.ndarray, verdict: str,
                      noise: NoiseModel, noise_level: float) -> tuple[np.ndarray, str]:
    """``(covariance, method)`` the identification reports (``Identification.std_method``).

    Parameters
    ----------
    model : OutputErrorModel
    fit : Fit or None
        The refinement's result; None (a linear estimate): ``fisher`` is kept.
    fisher : numpy.ndarray, shape (P, P)
        The Fisher covariance ``a² N⁻¹`` of the fit (NaN where there is none: kept).
    verdict : str
        The identification's: ``"consistent"`` keeps ``fisher`` (the model describes
        the data and the fit is the noise model's maximum likelihood: the
        Cramér–Rao bound is the spread, ``benchmarks/results/coverage.md``).
    noise : NoiseModel
        The noise model of the data (``σ²`` up to ``a²``).
    noise_level : float
        ``a``: the known relative noise level or the white part of the residual
        (ignored for known variances, ``a = 1``).

    Returns
    -------
    covariance : numpy.ndarray, shape (P, P)
    method : {"fisher", "sandwich", "block-sandwich"}

    Notes
    -----
    Otherwise (model error, non-unique) the covariance is the larger (in the
    Loewner order, ``C_n + (C_s - C_n)₊``) of two sandwiches with the fit's
    weights and normal matrix: ``C_n`` with the noise model's meat at the noise
    level ``a`` (:func:`noise_covariance`: the spread of the noise alone, right
    when the fit's weights are not the noise model's, as in the least-squares
    fit in the user's measure under model error), and ``C_s`` with the scores'
    own (:func:`sandwich_covariance`: the lines' disagreement, which holds the
    model error's). Each is a bound from below of the spread (``C_n`` ignores the
    model error; ``C_s`` is low where a few lines at the resonances carry a
    parameter alone), so the larger of the two is taken; ``C_n`` alone with fewer
    than ``2P`` lines (too few scores for a ``P × P`` meat).
    """
    if fit is None or verdict == "consistent" or not np.all(np.isfinite(fisher)):
        return fisher, "fisher"
    present = np.broadcast_to(model.lines.present[:, None, :], fit.Xh.shape)
    W = np.where(present, 1.0 / fit.sigma2, 0.0)
    a2 = 1.0 if noise.kind == "variance" else float(noise_level) ** 2
    variance = a2 * noise.shape(model, fit.Xh, model.lines.peaks())
    Cn = noise_covariance(model, fit.H, fit.Xh, W, fit.normal, variance)
    if model.lines.L < 2 * model.n_params:
        # Too few lines to estimate a P × P meat from their scores: the noise model's.
        return Cn, "sandwich"
    s = sandwich_covariance(model, fit.H, fit.Xh, W, fit.normal)
    # C_n + (C_s - C_n)_+ in the Jacobi scaling of C_n (the parameters' units differ).
    d = np.sqrt(np.clip(np.diag(Cn), np.finfo(float).tiny, None))
    lam, V = np.linalg.eigh((s.covariance - Cn) / np.outer(d, d))
    cov = Cn + ((V * np.clip(lam, 0, None)) @ V.T) * np.outer(d, d)
    return (cov + cov.T) / 2, s.method
