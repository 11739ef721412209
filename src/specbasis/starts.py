"""Starts of the refinement that do not come from the linear estimators: modal fits.

The output-error misfit of a lightly damped structure has many minima: a peak's
height goes as ``1/ζ``, and a start whose damping is wrong in the wrong places (the
linear estimators under model error, which the paper's brackets amplify) leads
Gauss–Newton to a minimum that is not the best fit. A model with the known modes
and one coefficient per mode — proportional (modal) damping, ``R`` parameters
instead of ``R(R+1)/2`` — has a nearly separable misfit, one resonance per
parameter, and its fit from a typical damping ratio lands next to the best one.
Measured on a 4,107-DOF plate SEREP-condensed to 4 coordinates (test data from the
full model): from ``ζ0`` between 0.001 and 0.05 the modal fit recovered the
projected truth's modal damping, and the full fit from it reached the truth's FRF
misfit (7.8 %) where every linear start led to 13.7 % or worse.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from . import progress
from .errors import SpecbasisError
from .outputerror import Lines, OutputErrorModel, Unknown
from .refine import NoiseModel, fit_output_error

__all__ = ["MODAL_PASSES", "ZETA0", "band_modes", "mass_normalised_modes",
           "modal_damping_estimate", "modal_elements", "modal_fit", "modal_mass",
           "proportional_damping", "proportional_stiffness", "spec_matrices"]

#: Damping ratio every mode starts from (typical of built-up structures: 0.1-5 %).
ZETA0 = 0.01
#: Passes of the weighted modal equation-error fit (:func:`modal_damping_estimate`):
#: each re-centres the weights on the damping found; from ζ0 the third is within the
#: noise of the fourth.
MODAL_PASSES = 4


def mass_normalised_modes(M: np.ndarray, K: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(ω_r², Φ)`` of the symmetric parts of ``(K, M)``, ``Φᵀ M Φ = I``.

    Raises
    ------
    SpecbasisError
        ``M`` is not positive definite.
    """
    try:
        return sla.eigh((K + K.T) / 2, (M + M.T) / 2)
    except (np.linalg.LinAlgError, ValueError):
        raise SpecbasisError("modal start: M is not positive definite") from None


def modal_elements(M: np.ndarray, K: np.ndarray, modes=None) -> tuple[np.ndarray, np.ndarray]:
    """Rank-one element matrices of the modes of ``(K, M)`` and their ``ω_r²``.

    ``modes``: :func:`mass_normalised_modes` of ``(M, K)`` when already found.

    Returns
    -------
    elements : numpy.ndarray, shape (R, R, R)
        ``E_r = (M φ_r)(M φ_r)ᵀ`` with ``φ_r`` mass-normalised: ``Σ_r c_r E_r`` has
        ``φ_rᵀ (Σ c E) φ_s = c_r δ_rs`` (a proportional matrix).
    lam : numpy.ndarray, shape (R,)
        ``ω_r²`` (rad²/s²), clipped at 0 (rigid-body modes).

    Raises
    ------
    SpecbasisError
        ``M`` is not positive definite.
    """
    lam, phi = mass_normalised_modes(M, K) if modes is None else modes
    Mphi = M @ phi
    return np.einsum("ir,jr->rij", Mphi, Mphi), np.clip(lam, 0.0, None)


def proportional_damping(M: np.ndarray, K: np.ndarray, model: str, lines: Lines | None = None,
                         sigma: float = 0.0):
    """Modal damping of the known ``M``, ``K``: ``[(elements, c0)]``.

    With ``lines``, each mode's coefficient read from the data
    (:func:`modal_damping_estimate`), :data:`ZETA0` where the data say nothing of a
    mode; without, :data:`ZETA0` for all: viscous ``c_r = 2 ζ0 ω_r``, hysteretic
    ``d_r = 2 ζ0 ω_r²`` (loss factor ``η = 2 ζ0``). Rigid-body modes start undamped.
    ``sigma``: the data's exponential window (1/s), whose decay the modes read from
    them carry: ``C + 2σM`` (``c_r + 2σ``, exact), hysteretic ``D + 2σωM`` (about
    ``d_r + 2σω_r`` at the resonance); it is taken out (:mod:`specbasis.windowcorrection`).
    """
    modes = mass_normalised_modes(M, K)
    elements, lam = modal_elements(M, K, modes)
    c0 = 2 * ZETA0 * (np.sqrt(lam) if model == "viscous" else lam)
    if lines is not None:
        est = modal_damping_estimate(M, K, lines, model, modes)
        if sigma:
            est = np.clip(est - 2 * sigma * (1.0 if model == "viscous" else np.sqrt(lam)),
                          0.0, None)
        c0 = np.where(np.isfinite(est), est, c0)
    return [(elements, c0)]


def modal_damping_estimate(M: np.ndarray, K: np.ndarray, lines: Lines,
                           model: str, modes=None) -> np.ndarray:
    """Each mode's damping coefficient read from the data in modal coordinates, ``(R,)``.

    With modal damping the modal response ``q = Φᵀ M x`` of mode ``r`` (``φ_r``
    mass-normalised) obeys ``(ω_r² - ω² + c(ω) θ_r) q_r = g_r``, ``g = Φᵀ f``
    (``c = iω`` viscous, ``i`` hysteretic): linear in ``θ_r``. Each mode's
    equation error is fitted by weighted least squares, the weight of a value the
    inverse variance of its equation error, ``1 / (|ω_r² - ω² + c θ_r|² s_r)`` with
    ``s_r = Σ_i (Mφ_r)_i² |x_i|²`` the variance of ``q_r`` under a relative error of
    the responses (the multiplicative noise) up to its level: largest at the
    resonance, where the response is that mode's. The weights need ``θ_r``: a few
    passes from :data:`ZETA0` (each ``O(L n R)``; the modal responses, ``O(L n R²)``,
    once). The noise of ``q_r`` leaves the numerator unbiased (its correlated part
    is real and drops out) and inflates the denominator by the relative variance
    of ``q_r`` near the resonance (the noise level squared, small). Clipped at 0;
    NaN for a mode the data do not excite or a rigid-body mode.

    ``modes``: :func:`mass_normalised_modes` of ``(M, K)`` when already found.

    Raises
    ------
    SpecbasisError
        ``M`` is not positive definite.
    """
    lam, phi = mass_normalised_modes(M, K) if modes is None else modes
    L, R, n = lines.X.shape
    Mphi = M @ phi
    # (L, n, R) modal responses and forces, by two GEMMs over all columns at once.
    q = (lines.X.transpose(0, 2, 1).reshape(L * n, R) @ Mphi).reshape(L, n, R)
    g = (lines.F.transpose(0, 2, 1).reshape(L * n, R) @ phi).reshape(L, n, R)
    var = ((np.abs(lines.X) ** 2).transpose(0, 2, 1).reshape(L * n, R)
           @ Mphi**2).reshape(L, n, R)
    w2 = lines.omega**2
    c = np.abs(lines.omega) if model == "viscous" else np.ones(L)
    ok = lines.present[:, :, None] & (var > 0) & (c[:, None, None] > 0)
    var = np.where(ok, var, 1.0)
    # c θ q = g - (ω_r² - ω²) q: with c = i|c|, θ = Re[conj(i|c| q) b] / (|c|² |q|²).
    rhs = g - (lam[None, None, :] - w2[:, None, None]) * q
    num_f = np.real(np.conj(1j * c[:, None, None] * q) * rhs)
    den_f = c[:, None, None] ** 2 * np.abs(q) ** 2
    est = 2 * ZETA0 * (np.sqrt(np.clip(lam, 0.0, None)) if model == "viscous" else lam)
    for _ in range(MODAL_PASSES):
        Zr = lam[None, None, :] - w2[:, None, None] + 1j * c[:, None, None] * est
        v = np.where(ok, 1.0 / (np.abs(Zr) ** 2 * var), 0.0)
        den = (v * den_f).sum(axis=(0, 1))
        with np.errstate(divide="ignore", invalid="ignore"):
            est = np.clip((v * num_f).sum(axis=(0, 1)) / den, 0.0, None)
        est = np.where(den > 0, est, 0.0)
    excited = np.abs(g).max(axis=(0, 1)) > 0
    return np.where(excited & (lam > 0) & np.isfinite(est), est, np.nan)


def proportional_stiffness(M: np.ndarray, K_start: np.ndarray, lines: Lines):
    """``K`` and ``D`` in modes whose shapes are known: ``[(E, ω_r²), (E, η_r ω_r²)]``.

    For the complex stiffness, whose modes are unknown: those the FRFs show
    (:func:`band_modes`, made ``M``-orthonormal) when every one of the ``R`` modes has
    its resonance in the band, else those of the linear estimate's ``K`` (the
    stiffness dominates the impedance, so its estimate is the better one) at
    :data:`ZETA0`.
    """
    modes = band_modes(lines)
    g = None
    if modes is not None:
        wn, zeta, phi = modes
        G = phi.T @ M @ phi
        g, V = np.linalg.eigh((G + G.T) / 2)
    if g is None or g.min() <= 0:
        elements, lam = modal_elements(M, K_start)
        return [(elements, lam), (elements, 2 * ZETA0 * lam)]
    Mphi = M @ (phi @ (V / np.sqrt(g)) @ V.T)  # Löwdin: the nearest M-orthonormal shapes
    elements = np.einsum("ir,jr->rij", Mphi, Mphi)
    return [(elements, wn**2), (elements, 2 * zeta * wn**2)]


def modal_mass(K: np.ndarray, lines: Lines):
    """The mass that gives the known ``K`` the modes the FRFs show: ``[(M0[None], [1])]``.

    ``M φ_r = K φ_r / ω_r²`` for every mode (:func:`band_modes`), so
    ``M0 = sym(K Φ Λ⁻¹ Φ⁻¹)``; the fit scales it. On a condensed plate (588 DOFs to 4
    coordinates) this start led to the best fit where the mass implied by the
    residues alone (``Φ⁻ᵀ Φ⁻¹``, whose frequencies with ``K`` are off) and every
    linear estimate led to local minima 45 % and more above it. None when the band
    does not show all ``R`` modes.
    """
    modes = band_modes(lines)
    if modes is None:
        return None
    wn, _, phi = modes
    try:
        M0 = np.linalg.solve(phi.T, (K @ phi / wn**2).T)  # (K Φ Λ⁻¹ Φ⁻¹)ᵀ
    except np.linalg.LinAlgError:
        return None
    return [(((M0 + M0.T) / 2)[None], np.ones(1))]


def band_modes(lines: Lines):
    """Natural frequencies, damping ratios and shapes of the ``R`` modes the FRFs show.

    The peaks of the first singular value of ``H(ω)`` (the complex mode indicator
    function) give ``ω_r``, their half-power widths ``ζ_r``; the residues ``A_r`` of
    ``H(ω) = Σ_r A_r / (ω_r² - ω² + 2iζ_r ω_r ω) + U`` (linear least squares, ``U``
    the residual of the modes above the band) give the shapes, ``A_r ≈ φ_r φ_rᵀ``.

    Returns
    -------
    (wn, zeta, phi) : (R,), (R,), (R, R) arrays, or None
        None when the data have fewer load cases than coordinates (no ``H``) or the
        band holds fewer than ``R`` resonances.
    """
    R, L = lines.R, lines.L
    if lines.n < R or L < 8:
        return None
    full = lines.present.sum(axis=1) >= R
    if full.sum() < 8:
        return None
    X, F, w = lines.X[full], lines.F[full], lines.omega[full]
    try:
        H = np.linalg.solve(np.swapaxes(F @ np.conj(np.swapaxes(F, 1, 2)), 1, 2),
                            np.swapaxes(X @ np.conj(np.swapaxes(F, 1, 2)), 1, 2))
    except np.linalg.LinAlgError:
        return None
    H = np.swapaxes(H, 1, 2)  # H_l = X_l F_lᴴ (F_l F_lᴴ)⁻¹
    cmif = np.linalg.svd(H, compute_uv=False)[:, 0]
    found = [p for p in _resonances(w, cmif) if p[2] > 1.0]
    if len(found) < R:
        return None
    found = sorted(found, key=lambda p: -p[2])[:R]
    wn = np.array([p[0] for p in sorted(found)])
    zeta = np.array([p[1] for p in sorted(found)])
    den = wn[None, :] ** 2 - w[:, None] ** 2 + 2j * (zeta * wn)[None, :] * w[:, None]
    B = np.column_stack([1 / den, np.ones(w.size)])
    coef = np.linalg.lstsq(B, H.reshape(w.size, R * R), rcond=None)[0]
    phi = np.empty((R, R))
    for r in range(R):
        A = coef[r].reshape(R, R)
        ev, V = np.linalg.eigh(np.real(A + A.T) / 2)
        k = int(np.argmax(np.abs(ev)))
        if ev[k] <= 0:
            return None  # not the residue of a mode
        phi[:, r] = V[:, k] * np.sqrt(ev[k])
    return wn, zeta, phi


def _resonances(w: np.ndarray, s: np.ndarray) -> list:
    """``(ω_r, ζ_r, prominence)`` of each local maximum of ``s``.

    The prominence is the peak over the higher of the two lowest values between it
    and the nearest higher value (or the band edge) on each side, as a ratio; ``ζ``
    is the half-power width over ``2 ω_r``, the crossings interpolated linearly,
    twice one side's half width when the other side does not fall to half power
    (a neighbouring mode), :data:`ZETA0` when neither does.
    """
    out = []
    top_ratio = 1 / np.sqrt(2)
    for i in np.flatnonzero((s[1:-1] > s[:-2]) & (s[1:-1] >= s[2:])) + 1:
        top = s[i] * top_ratio
        half = []
        valley = []
        for step in (-1, 1):
            j, low, cross = i, s[i], None
            while 0 <= j + step < s.size and s[j + step] <= s[i]:
                j += step
                low = min(low, s[j])
                if cross is None and s[j] <= top:
                    a = j - step  # above half power; j at or below it
                    t = (s[a] - top) / (s[a] - s[j])
                    cross = abs(w[a] + t * (w[j] - w[a]) - w[i])
            valley.append(low)
            half.append(cross)
        found = [h for h in half if h is not None]
        zeta = (sum(found) if len(found) == 2 else 2 * found[0]) / (2 * w[i]) if found \
            else ZETA0
        out.append((float(w[i]), float(zeta), float(s[i] / max(valley))))
    return out


def spec_matrices(spec) -> list[np.ndarray]:
    """The unknown matrices of a modal ``spec``'s start, ``Σ_r c0_r E_r`` for each."""
    return [np.tensordot(np.asarray(c0, dtype=float), E, axes=1) for E, c0 in spec]


def modal_fit(model: OutputErrorModel, spec, noise: NoiseModel, *, psd: bool = False):
    """Fit the coefficients of ``spec``'s element matrices; the matrices fitted.

    Parameters
    ----------
    model : OutputErrorModel
        The full problem (its lines, known impedance and unknowns' factors).
    spec : list of (elements, c0)
        Per unknown of ``model``: element matrices ``(m, R, R)`` and start coefficients.
    noise : NoiseModel
        The weights of the fit.
    psd : bool
        Keep the fitted matrices positive semi-definite.

    Returns
    -------
    list of numpy.ndarray
        The fitted unknown matrices, ``(R, R)`` each.

    Raises
    ------
    SpecbasisError
        The start makes the impedance singular at a line.
    """
    small = OutputErrorModel(model.lines, model.known_part, [
        Unknown(u.name, u.coef, E) for u, (E, _) in zip(model.unknowns, spec, strict=True)])
    theta0 = np.concatenate([np.asarray(c0, dtype=float) for _, c0 in spec])
    with progress.step("modal start (a fit of the modes in the band)"):
        fit = fit_output_error(small, theta0, noise, psd=psd, max_iter=20)
    return small.matrices(fit.theta)
