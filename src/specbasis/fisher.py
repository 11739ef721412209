"""Uncertainty from the Fisher information: standard deviations of the matrix and its modes.

At the estimate, the covariance of the parameters is ``a² N⁻¹`` (``N`` the Gauss–Newton
normal matrix, ``a²`` the noise level): the Cramér–Rao bound for Gaussian noise of the
modelled variance, which the refined estimate attains (``benchmarks/results/refine.md``).
From it:

- :func:`entry_std` — the standard deviation of every entry of each unknown matrix;
- :func:`determined` — the largest relative standard deviation, how well the data
  determine the matrix (the verdict's uniqueness measure);
- :func:`damped_modes_with_std` — the damped modes of the identified model with the
  standard deviations of their natural frequencies and damping ratios, by first-order
  perturbation of the poles, ``dλ = -ψᵀ dZ(λ) ψ / ψᵀ Z'(λ) ψ``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .outputerror import OutputErrorModel
from .refine import HESSIAN_BUDGET, NoiseModel, hessian_sample, inverse_normal
from .system import System

__all__ = ["Modal", "covariance_at", "damped_modes_with_std", "determined", "entry_std"]


@dataclass(frozen=True, eq=False)
class Modal:
    """The damped modes of the identified model, with their standard deviations.

    Attributes
    ----------
    natural_frequencies : numpy.ndarray, shape (R,)
        ``|λ_r|``, rad/s, ascending.
    damping_ratios : numpy.ndarray, shape (R,)
        ``-Re λ_r / |λ_r|``.
    eigenvalues : numpy.ndarray, complex, shape (R,)
        The poles ``λ_r`` (positive imaginary part).
    natural_frequency_std, damping_ratio_std : numpy.ndarray, shape (R,)
        Their standard deviations from the Fisher information (first order).
    """

    natural_frequencies: np.ndarray
    damping_ratios: np.ndarray
    eigenvalues: np.ndarray
    natural_frequency_std: np.ndarray
    damping_ratio_std: np.ndarray


def entry_std(model: OutputErrorModel, cov: np.ndarray) -> list[np.ndarray]:
    """Standard deviation of every entry of each unknown: ``sqrt(diag(L cov Lᵀ))``."""
    out = []
    R = model.lines.R
    for k in range(len(model.unknowns)):
        a, b = model.offsets[k], model.offsets[k + 1]
        Lm = model.parameter_map(k)  # sparse (R², P_k)
        LC = Lm @ cov[a:b, a:b]  # (R², P_k)
        var = np.asarray((Lm.multiply(LC)).sum(axis=1)).ravel()
        out.append(np.sqrt(np.clip(var, 0, None)).reshape(R, R))
    return out


def covariance_at(model: OutputErrorModel, theta, noise: NoiseModel, noise_fit: float
                  ) -> np.ndarray:
    """The Fisher covariance at ``theta`` (a linear estimate): the Cramér–Rao bound there."""
    lines = model.lines
    H, Xh = model.predict(theta)
    S = noise.shape(model, Xh, lines.peaks())
    present = np.broadcast_to(lines.present[:, None, :], Xh.shape)
    W = np.where(present, 1.0 / S, 0.0)
    sample, weights = hessian_sample(model, model.line_information(H, Xh, W),
                                     4 * HESSIAN_BUDGET)
    if sample is not None:
        line_w = np.zeros(lines.L)
        line_w[sample] = weights
        N = model.normal(H, Xh, W * line_w[:, None, None], lines=sample)
    else:
        N = model.normal(H, Xh, W)
    scale = 1.0 if noise.kind == "variance" else noise_fit**2
    return scale * inverse_normal(N)


def determined(model: OutputErrorModel, theta, cov) -> float:
    """The largest relative standard deviation ``‖std(Θ_k)‖ / ‖Θ_k‖`` of the unknowns."""
    worst = 0.0
    for std, Th in zip(entry_std(model, cov), model.matrices(theta), strict=True):
        norm = float(np.linalg.norm(Th))
        worst = max(worst, float(np.linalg.norm(std)) / norm if norm > 0 else math.inf)
    return worst


def damped_modes_with_std(unknowns, model: OutputErrorModel, system: System, cov) -> Modal:
    """Damped modes and their standard deviations by first-order perturbation of the poles.

    ``unknowns``: ``(name, c(ω), c(s))`` of each unknown (the Laplace factor ``c(s)``
    gives ``∂Z(λ)/∂θ_p = c(λ) B_p`` at a pole).
    """
    modes = system.damped_modes()
    lam, psi = modes.eigenvalues, modes.shapes
    M = system.M
    C = system.C if system.C is not None else np.zeros_like(M)
    # dλ = -ψᵀ dZ(λ) ψ / ψᵀ Z'(λ) ψ, Z(s) = M s² + C s + K + iD.
    denom = np.array([psi[:, r] @ ((2 * lam[r]) * M + C) @ psi[:, r] for r in range(lam.size)])
    rigid = modes.natural_frequencies == 0
    denom[rigid] = 1.0
    grads = []
    R = lam.size
    outer = (psi[:, None, :] * psi[None, :, :]).reshape(R * R, R)  # vec(ψ_r ψ_rᵀ)
    for k, (_, _, laplace) in enumerate(unknowns):
        quad = model.parameter_map(k).T @ outer  # ψ_rᵀ B_p ψ_r, (P_k, R)
        grads.append(-laplace(lam)[None, :] * quad / denom[None, :])
    dlam = np.concatenate(grads, axis=0)  # (P, R)
    x, y = lam.real, lam.imag
    # A rigid-body mode (λ = 0) has no damping ratio and a double root the first-order
    # perturbation does not describe: its std is left undefined.
    mag = np.where(rigid, 1.0, np.abs(lam))
    dz = (-(y**2) * dlam.real + x * y * dlam.imag) / mag**3
    dw = (x * dlam.real + y * dlam.imag) / mag
    std_z = np.sqrt(np.clip(np.sum(dz * (cov @ dz), axis=0), 0, None))
    std_w = np.sqrt(np.clip(np.sum(dw * (cov @ dw), axis=0), 0, None))
    std_z[rigid] = np.nan
    std_w[rigid] = np.nan
    return Modal(modes.natural_frequencies, modes.damping_ratios, modes.eigenvalues,
                 std_w, std_z)
