"""The numerical example of Fabunmi (1988), end to end (Figs. 2 and 3).

Three masses on hysteretically damped springs, 5 % measurement noise, 100
lines in 0.1–3.0 rad/s, the six distinct mobilities and their Gram–Schmidt
basis; plus what the paper says follows from it for identification.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from .basis import SpectralBasis, spectral_basis
from .data import ResponseData
from .dynrank import JointRank
from .errors import NonUniqueWarning
from .examples import (
    FABUNMI_BAND,
    FABUNMI_N_FREQ,
    FABUNMI_NOISE,
    FABUNMI_PAIRS,
    fabunmi_1988,
    fabunmi_1988_omega,
)
from .identify import identify_complex_stiffness
from .noise import add_noise
from .system import System

__all__ = ["PaperExample", "run_paper_example"]

#: The band of the identification comparison that holds all three resonances.
FULL_BAND = (0.1, 8.0)


@dataclass
class PaperExample:
    """Everything computed for the paper's numerical example.

    Attributes
    ----------
    system : System
        The 3-mass model (``examples.fabunmi_1988``).
    omega : ndarray, shape (100,)
        Frequency lines, rad/s.
    labels : list of str
        ``["Y11", "Y22", "Y33", "Y12", "Y13", "Y23"]``.
    Y, Y_exact : ndarray, complex, shape (6, 100)
        Noisy and noise-free displacement mobilities (receptances), rows in
        ``labels`` order: the X whose spectral basis is Fig. 3.
    basis : SpectralBasis
        Basis of ``Y`` with the noise level estimated from the data.
    basis_given_noise : SpectralBasis
        Basis of ``Y`` with the noise level given (``noise_level``).
    basis_exact : SpectralBasis
        Basis of the noise-free ``Y_exact``. These three use the paper's
        sequential test (``method="sequential"``), as Fig. 3 judges each basis
        function alone.
    basis_joint : SpectralBasis
        Basis of ``Y`` with the library's default joint rank test: it finds 3,
        the third being the quasi-static term of the mode above the band
        (6.4 rad/s), about 2.1–2.6 times the noise edge at 5 % noise — a term
        without resonance, which the paper's criterion does not count.
    identification : dict
        K + iD of the 3-DOF model identified from noisy 3×3 FRFs, over the
        paper's band and over a band with all three resonances.
    """

    seed: int
    noise_level: float
    system: System
    omega: np.ndarray
    labels: list
    Y: np.ndarray
    Y_exact: np.ndarray
    basis: SpectralBasis
    basis_given_noise: SpectralBasis
    basis_exact: SpectralBasis
    basis_joint: SpectralBasis
    identification: dict

    @property
    def natural_frequencies(self) -> np.ndarray:
        return self.system.natural_frequencies()

    @property
    def resonances_in_band(self) -> int:
        wn = self.natural_frequencies
        return int(np.count_nonzero((wn >= self.omega[0]) & (wn <= self.omega[-1])))

    def summary(self) -> dict:
        """JSON-ready results (plain floats, ints and lists)."""
        b = self.basis
        return {
            "paper": "Fabunmi, Spectral Basis Theory ..., AIAA Journal 1988, numerical example",
            "seed": self.seed,
            "noise_level": self.noise_level,
            "noise_model": "(1 + e_r) + i e_i, e_r and e_i uniform in [-level, level]",
            "band_rad_s": [float(self.omega[0]), float(self.omega[-1])],
            "n_frequency_lines": int(self.omega.size),
            "mobilities": self.labels,
            "natural_frequencies_rad_s": [float(v) for v in self.natural_frequencies],
            "resonances_in_band": self.resonances_in_band,
            "dynamic_rank": b.rank,
            "dynamic_rank_given_noise": self.basis_given_noise.rank,
            "dynamic_rank_noise_free": self.basis_exact.rank,
            "dynamic_rank_joint": self.basis_joint.rank,
            "joint_margins": [float(m) for m in _joint(self.basis_joint).margins],
            "numerical_rank": int(np.linalg.matrix_rank(self.Y)),
            "basis_residuals": [float(r) for r in b.residuals],
            "basis_residuals_noise_free": [float(r) for r in self.basis_exact.residuals],
            "dynamical_basis_functions": [int(i) + 1 for i in np.flatnonzero(b.dynamical)],
            "noise_estimated": b.noise,
            "noise_true_rms": self.noise_level * np.sqrt(2 / 3),
            "rank_threshold": b.threshold,
            "moore_penrose_errors": [float(e) for e in b.moore_penrose_errors()],
            "moore_penrose_max_error": float(b.moore_penrose_errors().max()),
            "identification": self.identification,
        }


def _joint(basis: SpectralBasis) -> JointRank:
    """The joint test's findings of a basis formed with it (the default)."""
    assert basis.joint is not None
    return basis.joint


def _complex_stiffness_study(system: System, level: float, rng) -> dict:
    """Eq. (22) on the 3-DOF model from noisy square FRFs, in two bands."""
    truth = system.K + 1j * system.D
    out = {}
    for name, band in (("paper_band", FABUNMI_BAND), ("all_resonances_band", FULL_BAND)):
        w = np.linspace(*band, FABUNMI_N_FREQ)
        data = ResponseData.from_frf(add_noise(system.frf(w), level, rng), w)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NonUniqueWarning)
            # The paper's own estimator, as the example is about the paper.
            Kc = identify_complex_stiffness(data, system.M, weighting="none", refine=False)
        basis = spectral_basis(data.X, load_case=data.load_case, method="sequential")
        joint = spectral_basis(data.X, load_case=data.load_case)
        out[name] = {
            "band_rad_s": list(band),
            "model_order_R": data.R,
            "dynamic_rank": basis.rank,
            "dynamic_rank_joint": joint.rank,
            "joint_weakest_margin": float(_joint(joint).margins[data.R - 1]),
            "non_unique_warning": any(issubclass(c.category, NonUniqueWarning) for c in caught),
            "stiffness_relative_error": float(
                np.linalg.norm(Kc.real - truth.real) / np.linalg.norm(truth.real)
            ),
            "damping_relative_error": float(
                np.linalg.norm(Kc.imag - truth.imag) / np.linalg.norm(truth.imag)
            ),
        }
    return out


def run_paper_example(seed: int = 0, noise: float = FABUNMI_NOISE) -> PaperExample:
    """Reproduce the paper's numerical example.

    Parameters
    ----------
    seed : int
        Seed of the measurement noise.
    noise : float
        Noise level of :func:`add_noise` (0.05 in the paper).

    Returns
    -------
    PaperExample
    """
    rng = np.random.default_rng(seed)
    system = fabunmi_1988()
    omega = fabunmi_1988_omega()
    H = system.frf(omega)
    H_noisy = add_noise(H, noise, rng)
    rows, cols = np.array(FABUNMI_PAIRS).T
    Y = H_noisy[:, rows, cols].T.copy()
    Y_exact = H[:, rows, cols].T.copy()
    labels = [f"Y{i + 1}{j + 1}" for i, j in FABUNMI_PAIRS]
    return PaperExample(
        seed=seed,
        noise_level=noise,
        system=system,
        omega=omega,
        labels=labels,
        Y=Y,
        Y_exact=Y_exact,
        # The paper judges each basis function alone (Fig. 3): its sequential test.
        basis=spectral_basis(Y, method="sequential"),
        basis_given_noise=spectral_basis(Y, noise=noise, method="sequential"),
        basis_exact=spectral_basis(Y_exact, method="sequential"),
        basis_joint=spectral_basis(Y),
        identification=_complex_stiffness_study(system, noise, rng),
    )
