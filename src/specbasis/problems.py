"""The three identification problems of Eqs. (20)-(24): what is known, what is sought.

Each builder turns the known matrices into a
:class:`~specbasis.identification.Problem` (the known part of the dynamic stiffness,
the unknowns with their frequency factors, the linear estimator, the modal start) that
:func:`~specbasis.identification.identify_with_evidence` runs; the public functions
are :mod:`specbasis.identify`.
"""

from __future__ import annotations

import numpy as np

from ._linalg import real_symmetric_part, symmetric_part
from .estimators import bracket_pinv, prepare
from .identification import Problem
from .readings import undamped_modes
from .starts import modal_mass, proportional_damping, proportional_stiffness
from .system import System

__all__ = ["DAMPING_MODELS", "damping_problem", "mass_problem", "stiffness_problem"]

DAMPING_MODELS = ("viscous", "hysteretic")


def damping_problem(M, K, model: str) -> Problem:
    """The damping sought, ``M`` and ``K`` known: Eqs. (20)-(21)."""
    def linear(reps, weighting, noise, check):
        cols, basis, iv, _ = prepare(reps, weighting, noise, check=check)
        if model == "viscous":
            # Eq. (20): -i [F - K X + M X Ω²] Ω⁻¹ X⁺
            B = bracket_pinv(basis, cols, 1.0, [(-1.0, K, 0), (1.0, M, 2)], power=-1, iv=iv)
        else:
            # Eq. (21): -i {[F + M X Ω²] X⁺ - K} = -i [F + M X Ω² - K X] X⁺, as X X⁺ = I.
            B = bracket_pinv(basis, cols, 1.0, [(1.0, M, 2), (-1.0, K, 0)], power=0, iv=iv)
        return real_symmetric_part(-1j * B)

    if model == "viscous":
        unknowns = (("C", lambda w: 1j * w, lambda s: s),)
        system = (lambda A: System(M, K, C=A))  # noqa: E731
    else:
        unknowns = (("D", lambda w: 1j * np.ones_like(w), lambda s: 1j * np.ones_like(s)),)
        system = (lambda A: System(M, K, D=A))  # noqa: E731
    modes = undamped_modes(M, K)
    return Problem(
        quantity="damping", model=model,
        known_impedance=lambda w: K[None] - (w**2)[:, None, None] * M[None],
        unknowns=unknowns, linear=linear, system=system,
        checks=(("M", M, True), ("K", K, False)),
        natural_frequencies=None if modes is None else modes[0],
        modal=lambda lines, _, sigma=0.0: proportional_damping(M, K, model, lines, sigma),
        swapped=lambda: damping_problem(K, M, model),
        modes=modes,
    )


def stiffness_problem(M) -> Problem:
    """The complex stiffness ``K + iD`` sought, ``M`` known: Eq. (22)."""
    def linear(reps, weighting, noise, check):
        cols, basis, iv, _ = prepare(reps, weighting, noise, check=check)
        Kc = bracket_pinv(basis, cols, 1.0, [(1.0, M, 2)], power=0, iv=iv)  # Eq. (22)
        return symmetric_part(Kc)

    return Problem(
        quantity="complex_stiffness", model=None,
        known_impedance=lambda w: -(w**2)[:, None, None] * M[None],
        unknowns=(("K", np.ones_like, np.ones_like),
                  ("D", lambda w: 1j * np.ones_like(w), lambda s: 1j * np.ones_like(s))),
        linear=linear, system=lambda A: System(M, np.real(A), D=np.imag(A)),
        checks=(("M", M, True),),
        modal=lambda lines, start, sigma=0.0: proportional_stiffness(M, start[0], lines),
    )


def mass_problem(K, C, D) -> Problem:
    """The mass sought, ``K`` and ``C`` or ``D`` (or neither) known: Eqs. (23)-(24)."""
    R = K.shape[0]
    terms: list[tuple[complex, np.ndarray, int]] = [(1.0, K, 0)]
    if C is not None:
        terms.append((1j, C, 1))  # Eq. (23): i C X Ω
    if D is not None:
        terms.append((1j, D, 0))  # Eq. (24): i D X

    def linear(reps, weighting, noise, check):
        cols, basis, iv, _ = prepare(reps, weighting, noise, check=check)
        # [i C X Ω + (K + iD) X - F] Ω⁻² X⁺
        return real_symmetric_part(bracket_pinv(basis, cols, -1.0, terms, power=-2, iv=iv))

    def known(w):
        Z = np.broadcast_to(K.astype(complex), (w.size, R, R)).copy()
        if C is not None:
            Z += 1j * w[:, None, None] * C[None]
        if D is not None:
            Z += 1j * D[None]
        return Z

    return Problem(
        quantity="mass", model=None, known_impedance=known,
        unknowns=(("M", lambda w: -(w**2) + 0j, lambda s: s**2),),
        linear=linear, system=lambda A: System(A, K, C=C, D=D),
        checks=(("K", K, False),), rescalable=C is not None,
        modal=lambda lines, _, sigma=0.0: modal_mass(K, lines),
    )
