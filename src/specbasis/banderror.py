"""Band FRF error of a reduced model at its retained coordinates against the full model.

What a condensation is for is the response at the retained coordinates over the
band, so that is what :func:`band_frf_error` measures: with the same light
hysteretic damping ``D = eta K`` added to the full and the reduced model (the
undamped FRFs are infinite at resonance), the relative error of the reduced
receptance over all lines and the error of each driving-point FRF. The full
model's FRFs (:func:`specbasis.reductions.full_frf`: a modal sum for small
models, the fast modal sweep of :mod:`specbasis.sweep` for large ones) are
computed once for all methods compared; the reduced ones are small dense solves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._linalg import times_pow2, unit_exponent

__all__ = ["BAND_LOSS_FACTOR", "REFERENCE_RTOL", "BandError", "band_frf_error"]

#: Loss factor eta of the damping ``D = eta K`` added to both models for the comparison.
#: Damping of a few per cent is typical of test articles; condensation leaves ``eta K``
#: as ``eta K_R`` for every method here (all give K_R = Tᵀ K T).
BAND_LOSS_FACTOR = 0.02

#: Target error of the full model's FRFs by the modal sweep: well below the errors worth
#: telling apart.
REFERENCE_RTOL = 1e-6


@dataclass(frozen=True)
class BandError:
    """Band FRF error of a reduced model at its R retained coordinates.

    Attributes
    ----------
    overall : float
        ``||H_red - H_full||_F / ||H_full||_F`` over all lines and all R×R
        entries (receptance, both models with ``D = eta K``); ``inf`` when the
        reduced impedance is singular at a line.
    driving_points : numpy.ndarray, shape (R,)
        ``||H_red[:, i, i] - H_full[:, i, i]|| / ||H_full[:, i, i]||`` over the
        lines, one per retained coordinate, in the order of ``retained``.
    """

    overall: float
    driving_points: np.ndarray

    @property
    def worst(self) -> int:
        """Position (in ``retained``) of the worst driving point."""
        return int(np.argmax(self.driving_points))


def band_frf_error(H_full: np.ndarray, Mr, Kr, omega,
                   loss_factor: float = BAND_LOSS_FACTOR) -> BandError:
    """Band FRF error of the reduced model ``(Mr, Kr)`` against ``H_full``.

    Parameters
    ----------
    H_full : numpy.ndarray, complex, shape (n_freq, R, R)
        Receptance of the full model with ``D = loss_factor K`` at the retained
        coordinates (:func:`specbasis.reductions.full_frf`).
    Mr, Kr : numpy.ndarray, shape (R, R)
        Reduced mass and stiffness, in the order of the retained coordinates.
    omega : numpy.ndarray, shape (n_freq,)
        Frequency lines, rad/s.
    loss_factor : float
        ``eta`` of the damping ``eta K_R`` added to the reduced model, as to the full.

    Returns
    -------
    BandError
    """
    w = np.asarray(omega, dtype=float)
    Z = (1.0 + 1j * loss_factor) * Kr[None] - (w**2)[:, None, None] * Mr[None]
    R = Kr.shape[0]
    # Solved and compared at unit scale (both receptances times 2**e, exact): far above the
    # model's frequencies they are 1e-200 and their squares in the norms underflow to 0/0.
    e = unit_exponent(Z)
    H_full = times_pow2(H_full, e)
    try:
        H = np.linalg.solve(times_pow2(Z, -e),
                            np.broadcast_to(np.eye(R, dtype=complex), Z.shape))
    except np.linalg.LinAlgError:
        return BandError(np.inf, np.full(R, np.inf))
    if not np.isfinite(H).all():
        return BandError(np.inf, np.full(R, np.inf))
    # Relative errors are scale-free, the squares of the norms are not.
    e = unit_exponent(H_full)
    H, H_full = times_pow2(H, -e), times_pow2(H_full, -e)
    overall = float(np.linalg.norm(H - H_full) / np.linalg.norm(H_full))
    d = np.arange(R)
    dp = (np.linalg.norm(H[:, d, d] - H_full[:, d, d], axis=0)
          / np.linalg.norm(H_full[:, d, d], axis=0))
    return BandError(overall, dp)
