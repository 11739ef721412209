"""Lumped models: spring–mass chains, the paper's 3-mass system and random test systems.

Constants of the paper's numerical example (Fabunmi 1988):

``FABUNMI_BAND``
    Frequency band of interest, ``(0.1, 3.0)`` rad/s.
``FABUNMI_N_FREQ``
    Number of frequency lines, 100.
``FABUNMI_NOISE``
    Measurement error level, 0.05 (errors up to 5 % of each value; see
    :func:`specbasis.add_noise`).
``FABUNMI_PAIRS``
    The six distinct mobilities Y11, Y22, Y33, Y12, Y13, Y23 as zero-based
    (response, force) coordinate pairs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .._linalg import symmetric_part
from .._validate import integer
from ..errors import NonFiniteError, ShapeError, SpecbasisError
from ..system import System

__all__ = [
    "FABUNMI_BAND",
    "FABUNMI_NOISE",
    "FABUNMI_N_FREQ",
    "FABUNMI_PAIRS",
    "chain",
    "fabunmi_1988",
    "fabunmi_1988_omega",
    "random_system",
]

FABUNMI_BAND = (0.1, 3.0)
FABUNMI_N_FREQ = 100
FABUNMI_NOISE = 0.05
FABUNMI_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))

_DAMPING_KINDS = ("viscous", "hysteretic", "both", None)


def chain(
    masses: Sequence[float],
    springs: Sequence[float],
    viscous: Sequence[float] | None = None,
    hysteretic: Sequence[float] | None = None,
    grounded: bool = True,
) -> System:
    """Lumped spring-mass chain.

    Grounded (default): ground -k1- m1 -k2- m2 - ... -kn- mn, so ``n`` springs
    for ``n`` masses and the last mass is free. Free-free
    (``grounded=False``): m1 -k1- m2 - ... -k(n-1)- mn, ``n - 1`` springs.

    Parameters
    ----------
    masses : sequence of float, length n
        Lumped masses, all > 0.
    springs : sequence of float, length n (grounded) or n - 1 (free-free)
        Spring stiffnesses (force per displacement), all > 0, in chain order.
    viscous : sequence of float, same length as ``springs``, optional
        Viscous dashpot coefficient (force per velocity) in parallel with
        each spring, all >= 0; assembled like the springs into ``C``.
    hysteretic : sequence of float, same length as ``springs``, optional
        Hysteretic coefficient ``d`` of each spring's complex stiffness
        ``k + i d``, all >= 0; assembled into ``D``.
    grounded : bool
        Whether the first spring ties mass 1 to the ground.

    Returns
    -------
    System
        Dense model of order n: ``M = diag(masses)``, tridiagonal ``K``
        (and ``C``, ``D`` when given).

    Raises
    ------
    ShapeError
        A sequence is not 1-D or has the wrong length.
    NonFiniteError
        A coefficient is NaN or infinite.
    SpecbasisError
        A mass or spring is not positive, or a damping coefficient negative.

    Examples
    --------
    >>> chain([1.0, 2.0], [10.0, 20.0]).K
    array([[ 30., -20.],
           [-20.,  20.]])
    """
    m = _coefficients("masses", masses, None, positive=True)
    n = m.size
    n_springs = n if grounded else n - 1
    k = _coefficients("springs", springs, n_springs, positive=True, grounded=grounded)
    c = None if viscous is None else _coefficients("viscous", viscous, n_springs, grounded=grounded)
    d = (
        None
        if hysteretic is None
        else _coefficients("hysteretic", hysteretic, n_springs, grounded=grounded)
    )
    return System(
        np.diag(m),
        _assemble(k, n, grounded),
        C=None if c is None else _assemble(c, n, grounded),
        D=None if d is None else _assemble(d, n, grounded),
    )


def _coefficients(name, value, length, positive=False, grounded=True) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name}: expected a 1-D sequence of numbers, got {value!r}") from None
    if arr.size == 0:
        arr = arr.reshape(0)
    if arr.ndim != 1:
        raise ShapeError(f"{name}: expected a 1-D sequence, got shape {arr.shape}")
    if length is None and arr.size == 0:
        raise ShapeError(f"{name}: is empty; a chain needs at least one mass")
    if length is not None and arr.size != length:
        layout = (
            "one per mass for a grounded chain (ground-k1-m1-...-kn-mn)"
            if grounded
            else "one between each pair of consecutive masses for a free-free chain"
        )
        raise ShapeError(f"{name}: has {arr.size} entries but {length} are expected: {layout}")
    if not np.isfinite(arr).all():
        raise NonFiniteError(f"{name}: holds NaN or infinite values; expected finite numbers")
    bad = arr <= 0 if positive else arr < 0
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        need = "> 0" if positive else ">= 0"
        raise SpecbasisError(f"{name}: entry {i} is {arr[i]:g}; every entry must be {need}")
    return arr


def _assemble(coeffs: np.ndarray, n: int, grounded: bool) -> np.ndarray:
    """Stiffness-like matrix of two-node elements along the chain."""
    ground = coeffs[0] if grounded else 0.0
    links = coeffs[1:] if grounded else coeffs
    diag = np.zeros(n)
    diag[0] += ground
    diag[:-1] += links
    diag[1:] += links
    return np.diag(diag) - np.diag(links, 1) - np.diag(links, -1)


def fabunmi_1988() -> System:
    """The 3-mass hysteretically damped chain of the paper's numerical example.

    Returns
    -------
    System
        ``M = diag(1, 0.5, 0.5)`` (slug), springs ``k = (1, 1, 10)`` (lb/ft)
        with hysteretic parts ``d = 0.05 k = (0.05, 0.05, 0.5)``, as the
        grounded chain ground -k1- m1 -k2- m2 -k3- m3; ``C`` is None.

    Notes
    -----
    Fig. 1 of Fabunmi (1988) ("Lumped spring-mass system with hysteretic
    damping") is missing from the available text, so the topology is an
    assumption. This one gives undamped natural frequencies 0.616, 1.603 and
    6.407 rad/s: exactly two resonances lie in the band 0.1-3.0 rad/s,
    as the paper states. Use with :func:`fabunmi_1988_omega`,
    ``FABUNMI_PAIRS`` and ``add_noise(..., FABUNMI_NOISE)`` to reproduce the
    example's data.
    """
    k = [1.0, 1.0, 10.0]
    return chain([1.0, 0.5, 0.5], k, hysteretic=[0.05 * v for v in k])


def fabunmi_1988_omega() -> np.ndarray:
    """Frequency lines of the paper's example.

    Returns
    -------
    omega : numpy.ndarray, shape (100,)
        ``numpy.linspace(0.1, 3.0, 100)`` in rad/s.
    """
    return np.linspace(*FABUNMI_BAND, FABUNMI_N_FREQ)


def random_system(
    n: int,
    rng=None,
    damping: str | None = "viscous",
    band: tuple[float, float] = (0.5, 5.0),
    damping_ratio: float = 0.02,
) -> System:
    """Well-conditioned random model with natural frequencies in a band.

    Meant for tests and benchmarks: the true matrices and modes are known,
    the damping is non-proportional (it couples the modes), and every matrix
    is real, symmetric and positive definite.

    Parameters
    ----------
    n : int
        Order of the model, >= 1.
    rng : None, int or numpy.random.Generator, optional
        Source of randomness (an int is a seed).
    damping : {"viscous", "hysteretic", "both", None}
        Which damping matrices to build: ``C``, ``D``, both, or none.
    band : (float, float)
        ``(low, high)`` in rad/s, ``0 < low < high``. The undamped natural
        frequencies are evenly spread over it with random jitter, all
        distinct and strictly inside.
    damping_ratio : float
        Target modal damping ratio ``zeta >= 0``: the modal viscous damping
        is ``2 zeta omega_r`` and the modal hysteretic damping (loss factor
        times modal stiffness) is ``2 zeta omega_r^2``.

    Returns
    -------
    System
        Dense model of order n.

    Raises
    ------
    SpecbasisError
        Invalid ``n``, ``band``, ``damping`` or ``damping_ratio``.

    Notes
    -----
    ``M = Q_m diag(s) Q_m^T`` with ``s`` uniform in [0.5, 5] (condition
    number <= 10). With ``Phi = M^{-1/2} Q`` for a random orthogonal ``Q``
    (so ``Phi^T M Phi = I``), ``K = M Phi diag(omega_n^2) Phi^T M``, hence
    ``K Phi = M Phi diag(omega_n^2)``. The damping matrices are
    ``M Phi B Phi^T M`` with modal matrix ``B = 2 zeta W^{1/2} S W^{1/2}``,
    ``W = diag(omega_n)`` (viscous) or ``diag(omega_n^2)`` (hysteretic) and
    ``S`` a random correlation matrix (unit diagonal, positive definite,
    off-diagonal entries of order ``1 / (3 sqrt(n))``), so ``B`` has the
    target diagonal but is not diagonal.
    """
    n = integer("n", n, 1, expected="a positive integer model order")
    if damping not in _DAMPING_KINDS:  # None is one of them, so not _choice
        raise SpecbasisError(
            f"damping: unknown kind {damping!r}; expected one of "
            + ", ".join(repr(d) for d in _DAMPING_KINDS)
        )
    try:
        low, high = (float(b) for b in band)
    except (TypeError, ValueError):
        raise SpecbasisError(
            f"band: expected a pair (low, high) of frequencies in rad/s, got {band!r}"
        ) from None
    if not (np.isfinite(low) and np.isfinite(high) and 0 < low < high):
        raise SpecbasisError(
            f"band: expected finite 0 < low < high in rad/s, got ({low:g}, {high:g})"
        )
    zeta = float(damping_ratio)
    if not np.isfinite(zeta) or zeta < 0:
        raise SpecbasisError(f"damping_ratio: must be a finite number >= 0, got {damping_ratio!r}")
    gen = np.random.default_rng(rng)
    n = int(n)

    # Centres of n equal cells plus jitter of at most a quarter cell keep the frequencies
    # distinct (separated by at least half a cell) and strictly inside the band.
    width = (high - low) / n
    omega_n = low + width * (np.arange(n) + 0.5 + gen.uniform(-0.25, 0.25, n))

    s = gen.uniform(0.5, 5.0, n)
    Qm = _orthogonal(gen, n)
    M = (Qm * s) @ Qm.T
    M_half = (Qm * np.sqrt(s)) @ Qm.T
    # M Phi = M^{1/2} Q, so every matrix below is M^{1/2} Q (modal) Q^T M^{1/2}.
    MPhi = M_half @ _orthogonal(gen, n)

    def from_modal(B):
        A = (MPhi @ B) @ MPhi.T
        return symmetric_part(A)

    K = from_modal(np.diag(omega_n**2))
    C = D = None
    if damping in ("viscous", "both"):
        C = from_modal(_modal_damping(gen, 2 * zeta, omega_n))
    if damping in ("hysteretic", "both"):
        D = from_modal(_modal_damping(gen, 2 * zeta, omega_n**2))
    return System(symmetric_part(M), K, C=C, D=D)


def _orthogonal(gen: np.random.Generator, n: int) -> np.ndarray:
    # QR of a Gaussian matrix with the signs of R's diagonal folded in is Haar-distributed.
    q, r = np.linalg.qr(gen.standard_normal((n, n)))
    return q * np.where(np.diag(r) < 0, -1.0, 1.0)


def _modal_damping(gen: np.random.Generator, scale: float, diag: np.ndarray) -> np.ndarray:
    n = diag.size
    G = gen.standard_normal((n, n))
    # (G G^T / n) has O(1) diagonal and O(1/sqrt(n)) off-diagonal; adding 2 I keeps the
    # correlation matrix well conditioned while the off-diagonals still couple the modes.
    S = G @ G.T / n + 2.0 * np.eye(n)
    d = np.sqrt(np.diag(S))
    S = S / np.outer(d, d)
    root = np.sqrt(diag)
    return scale * (root[:, None] * S * root[None, :])
