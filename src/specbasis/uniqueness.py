"""Uniqueness of identified matrices: the same matrix from different excitations and noise.

A model is *unique to the structure* (Fabunmi 1988, Eq. 19 and the Appendix)
when data from other excitations or other noise realisations give the same
matrix. :func:`uniqueness_study` measures that directly: it simulates FRFs
of a known :class:`~specbasis.System`, identifies one matrix from many
(excitation set, noise realisation) pairs, with the spectral basis
estimators or a baseline of :mod:`specbasis.baselines`, and reports the
spread of the estimates and their error against the truth.
"""

from __future__ import annotations

import numbers
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ._validate import choice as _choice
from ._validate import frequencies, integer, is_integer
from .baselines import impedance_inversion, mck_least_squares
from .data import ResponseData
from .errors import ShapeError, SpecbasisError
from .identify import WEIGHTINGS, identify_complex_stiffness, identify_damping, identify_mass
from .noise import add_noise
from .system import System

__all__ = ["METHODS", "QUANTITIES", "UniquenessResult", "uniqueness_study"]

#: Matrices a study can identify.
QUANTITIES = ("damping", "complex_stiffness", "mass")

#: Estimators: the spectral basis (Eqs. 20–24, other matrices known), the Appendix's
#: simultaneous M, C, K fit, and impedance inversion of a square FRF.
METHODS = ("spectral", "mck", "impedance")


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    nb = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / nb) if nb > 0 else float(np.linalg.norm(a - b))


@dataclass(frozen=True, eq=False)
class UniquenessResult:
    """Estimates of one matrix from many excitation sets and noise realisations.

    Attributes
    ----------
    quantity, method, model : str
        What was identified, how, and with which damping model.
    coordinates : tuple of int
        The system coordinates of the model (its ``R`` rows).
    noise : float
        Level given to :func:`specbasis.add_noise`.
    truth : numpy.ndarray, shape (R, R)
        The matrix of the reference model (complex for ``complex_stiffness``).
    estimates : numpy.ndarray, shape (n_runs, R, R)
        One estimate per run, runs ordered seed by seed, then excitation set.
    excitations : tuple of tuple of int
        Driving points (system coordinates) of each run.
    seeds : tuple
        Noise seed of each run.
    run_warnings : tuple of tuple of str
        Warnings issued during each run, as ``"Category: message"``.

    Notes
    -----
    Derived quantities (all relative Frobenius norms):

    ``mean``, ``std``
        mean and per-entry standard deviation over the runs (for complex
        estimates, ``std`` is ``sqrt(mean |est − mean|²)``);
    ``deviations``, ``spread``
        ``‖est_r − mean‖ / ‖mean‖`` per run, and its maximum;
    ``rms_spread``
        ``‖std‖ / ‖mean‖``;
    ``errors``, ``max_error``, ``median_error``
        ``‖est_r − truth‖ / ‖truth‖`` per run, its maximum and median;
    ``bias``
        ``‖mean − truth‖ / ‖truth‖``;
    ``excitation_means``, ``excitation_spread``
        mean over the seeds of each excitation set, shape (n_sets, R, R), and
        ``max ‖mean_e − mean‖ / ‖mean‖``: the part of the spread that comes
        from the choice of excitation rather than from the noise;
    ``non_unique``
        per run, whether a :class:`~specbasis.NonUniqueWarning` was issued.
    """

    quantity: str
    method: str
    model: str
    coordinates: tuple[int, ...]
    noise: float
    truth: np.ndarray
    estimates: np.ndarray
    excitations: tuple[tuple[int, ...], ...]
    seeds: tuple
    run_warnings: tuple[tuple[str, ...], ...] = field(repr=False)

    @property
    def R(self) -> int:
        return self.truth.shape[0]

    @property
    def n_runs(self) -> int:
        return self.estimates.shape[0]

    @cached_property
    def mean(self) -> np.ndarray:
        return self.estimates.mean(axis=0)

    @cached_property
    def std(self) -> np.ndarray:
        return self.estimates.std(axis=0)

    @cached_property
    def deviations(self) -> np.ndarray:
        scale = max(np.linalg.norm(self.mean), np.finfo(float).tiny)
        return np.linalg.norm(self.estimates - self.mean, axis=(1, 2)) / scale

    @property
    def spread(self) -> float:
        return float(self.deviations.max())

    @property
    def rms_spread(self) -> float:
        scale = max(np.linalg.norm(self.mean), np.finfo(float).tiny)
        return float(np.linalg.norm(self.std) / scale)

    @cached_property
    def errors(self) -> np.ndarray:
        return np.array([_rel(e, self.truth) for e in self.estimates])

    @property
    def max_error(self) -> float:
        return float(self.errors.max())

    @property
    def median_error(self) -> float:
        return float(np.median(self.errors))

    @property
    def bias(self) -> float:
        return _rel(self.mean, self.truth)

    @cached_property
    def excitation_sets(self) -> tuple[tuple[int, ...], ...]:
        return tuple(dict.fromkeys(self.excitations))

    @cached_property
    def excitation_means(self) -> np.ndarray:
        return np.stack(
            [
                self.estimates[[i for i, e in enumerate(self.excitations) if e == s]].mean(axis=0)
                for s in self.excitation_sets
            ]
        )

    @property
    def excitation_spread(self) -> float:
        scale = max(np.linalg.norm(self.mean), np.finfo(float).tiny)
        return float(np.linalg.norm(self.excitation_means - self.mean, axis=(1, 2)).max() / scale)

    @cached_property
    def non_unique(self) -> np.ndarray:
        return np.array(
            [any(w.startswith("NonUniqueWarning") for w in ws) for ws in self.run_warnings]
        )

    def summary(self) -> dict:
        """The scalar measures as a dict (for tables and logs)."""
        return {
            "quantity": self.quantity,
            "method": self.method,
            "model": self.model,
            "R": self.R,
            "n_runs": self.n_runs,
            "n_excitation_sets": len(self.excitation_sets),
            "noise": self.noise,
            "spread": self.spread,
            "rms_spread": self.rms_spread,
            "excitation_spread": self.excitation_spread,
            "max_error": self.max_error,
            "median_error": self.median_error,
            "bias": self.bias,
            "n_non_unique": int(self.non_unique.sum()),
        }

    def __repr__(self) -> str:
        return (
            f"UniquenessResult({self.quantity!r} by {self.method!r}, {self.model}, R={self.R}, "
            f"runs={self.n_runs}, spread={self.spread:.3g}, max_error={self.max_error:.3g}, "
            f"non_unique={int(self.non_unique.sum())})"
        )




def _int_index(name: str, value, n: int) -> int:
    return integer(name, value, 0, n - 1, expected=f"integer coordinates in 0..{n - 1}")


def _dense(A) -> np.ndarray | None:
    if A is None:
        return None
    return A.toarray() if sp.issparse(A) else np.asarray(A, dtype=float)


def _model_of(system: System, model) -> str:
    if model is not None:
        return _choice("model", model, ("viscous", "hysteretic"))
    if system.C is not None and system.D is not None:
        raise SpecbasisError(
            "model: the system has both viscous C and hysteretic D damping; the estimators fit "
            "one damping model, so give model='viscous' or model='hysteretic'"
        )
    return "viscous" if system.C is not None else "hysteretic"


def _coordinates(system: System, coordinates, R) -> tuple[int, ...]:
    n = system.n
    if coordinates is None:
        if R is None:
            return tuple(range(n))
        return tuple(range(integer("R", R, 1, n, expected=f"an integer model order in 1..{n}")))
    try:
        coords = tuple(_int_index("coordinates", c, n) for c in coordinates)
    except TypeError:
        raise SpecbasisError(
            f"coordinates: expected a sequence of integers, got {coordinates!r}"
        ) from None
    if not coords or len(set(coords)) != len(coords):
        raise SpecbasisError(f"coordinates: expected distinct coordinates, got {coordinates!r}")
    if R is not None and R != len(coords):
        raise ShapeError(f"R: is {R!r} but {len(coords)} coordinates are given")
    return coords


def _excitations(excitations, coords, method) -> list[tuple[int, ...]]:
    if excitations is None:
        if method == "impedance" or len(coords) == 1:
            return [coords]
        return [(c,) for c in coords] + [coords]
    if isinstance(excitations, (str, bytes)) or not isinstance(excitations, Iterable):
        raise SpecbasisError(
            f"excitations: expected a sequence of driving-point sets, e.g. [(0,), (1, 3)], got "
            f"{excitations!r}"
        )
    out = []
    for k, ex in enumerate(excitations):
        if is_integer(ex):
            ex = (ex,)
        try:
            ex = tuple(int(c) if is_integer(c) else c for c in ex)
        except TypeError:
            raise SpecbasisError(
                f"excitations: entry {k} is {ex!r}; expected a sequence of driving points"
            ) from None
        if not ex or len(set(ex)) != len(ex) or any(c not in coords for c in ex):
            raise SpecbasisError(
                f"excitations: entry {k} is {ex!r}; expected distinct driving points among the "
                f"measured coordinates {list(coords)}"
            )
        if method == "impedance" and set(ex) != set(coords):
            raise SpecbasisError(
                f"excitations: entry {k} drives {list(ex)}, but method='impedance' inverts the "
                f"square FRF, so every coordinate {list(coords)} must be driven"
            )
        out.append(ex)
    if not out:
        raise SpecbasisError("excitations: is empty; give at least one driving-point set")
    return out


def _seeds(seeds) -> list:
    if is_integer(seeds):
        seeds = [seeds]
    try:
        out = list(seeds)
    except TypeError:
        raise SpecbasisError(f"seeds: expected a sequence of int seeds, got {seeds!r}") from None
    for s in out:
        if s is not None and not is_integer(s):
            raise SpecbasisError(f"seeds: expected int seeds (or None), got {s!r}")
    if not out:
        raise SpecbasisError("seeds: is empty; give at least one noise seed")
    return out


def uniqueness_study(
    system: System,
    omega,
    quantity: str = "damping",
    method: str = "spectral",
    excitations: Sequence[Sequence[int]] | None = None,
    noise: float = 0.02,
    seeds: Iterable[int] = range(20),
    weighting: str = "none",
    R: int | None = None,
    coordinates: Sequence[int] | None = None,
    model: str | None = None,
    reference: System | None = None,
) -> UniquenessResult:
    """Identify one matrix from many excitation sets and noise realisations; report the spread.

    Parameters
    ----------
    system : System
        The structure: FRFs are simulated from it (:meth:`System.frf`).
    omega : array_like, shape (n_freq,)
        Frequency lines, rad/s.
    quantity : {"damping", "complex_stiffness", "mass"}
        The matrix identified: ``C`` or ``D`` (by the damping model), the
        complex stiffness ``K + iD`` (hysteretic model), or ``M``.
    method : {"spectral", "mck", "impedance"}
        ``"spectral"``: the spectral basis estimators with the other
        matrices known from the reference model —
        :func:`~specbasis.identify_damping` (given ``M``, ``K``),
        :func:`~specbasis.identify_complex_stiffness` (given ``M``) or
        :func:`~specbasis.identify_mass` (given ``K`` and ``C`` or ``D``).
        ``"mck"``: :func:`~specbasis.baselines.mck_least_squares`, all
        matrices from the data alone (Appendix). ``"impedance"``:
        :func:`~specbasis.baselines.impedance_inversion` of the square FRF.
    excitations : sequence of sequence of int, optional
        Driving-point sets, as system coordinates among the measured ones;
        each set is one experiment, with one load case (unit force) per
        driving point. Default: each coordinate alone, then all together
        (``"impedance"``: all together only, the one set it accepts).
    noise : float
        Level of :func:`~specbasis.add_noise` (errors up to ``noise`` in the
        real and imaginary parts of each FRF value), ``>= 0``.
    seeds : iterable of int
        Noise seeds. For each seed one noisy copy of the full square FRF at
        the measured coordinates is drawn, and every excitation set uses its
        own columns of it: within a seed, the sets differ only in which
        columns were measured.
    weighting : str
        ``weighting=`` of the spectral estimators (one of
        :data:`specbasis.identify.WEIGHTINGS` that works on a single
        measurement, e.g. ``"none"``, the paper's estimator, or
        ``"column-norm"``); ignored by the baselines.
    R : int, optional
        Model order: shorthand for ``coordinates=range(R)``.
    coordinates : sequence of int, optional
        The measured coordinates (the model's ``R`` rows). Default: all.
    model : {"viscous", "hysteretic"}, optional
        Damping model of the estimators. Default: that of ``system``
        (``"hysteretic"`` for an undamped one).
    reference : System, optional
        Model of order ``R`` at the measured coordinates, giving the known
        matrices of the spectral estimators and the truth (for example a
        condensed model). Required when the coordinates are a strict subset;
        default: ``system`` itself.

    Returns
    -------
    UniquenessResult
        ``len(seeds) · len(excitations)`` estimates, with their mean, spread
        and errors against the truth (see :class:`UniquenessResult`).

    Raises
    ------
    SpecbasisError
        Invalid options, a quantity the chosen damping model has no such
        matrix for (``complex_stiffness`` of a viscous model), a strict
        subset of coordinates without ``reference``, or any error of the
        estimators (e.g. a singular FRF at a line for ``"impedance"``).

    Notes
    -----
    Warnings issued by a run (e.g. :class:`~specbasis.NonUniqueWarning` when
    the dynamical rank is below ``R``, or by the simultaneous fit when fewer
    than ``R`` coordinates are driven) are recorded in
    ``run_warnings`` and counted in ``non_unique``, not re-issued. The
    spectral estimators' rank check is given the true rms noise
    ``noise · sqrt(2/3)`` of :func:`~specbasis.add_noise`, so it does not
    depend on the noise estimate.
    """
    if not isinstance(system, System):
        raise SpecbasisError(f"system: expected a specbasis.System, got {type(system).__name__}")
    w = frequencies("omega", omega)
    quantity = _choice("quantity", quantity, QUANTITIES)
    method = _choice("method", method, METHODS)
    weighting = _choice("weighting", weighting, WEIGHTINGS)
    if (
        isinstance(noise, bool)
        or not isinstance(noise, numbers.Real)
        or not (np.isfinite(noise) and noise >= 0)
    ):
        raise SpecbasisError(f"noise: expected a finite level >= 0 (e.g. 0.02), got {noise!r}")
    noise = float(noise)
    coords = _coordinates(system, coordinates, R)
    sets = _excitations(excitations, coords, method)
    seed_list = _seeds(seeds)

    ref = reference
    if ref is None:
        if sorted(coords) != list(range(system.n)):
            raise SpecbasisError(
                f"reference: the coordinates {list(coords)} are a strict subset of the "
                f"{system.n} of the system, so the model of order {len(coords)} they "
                "support is not a submatrix of the system's; give reference= (e.g. a "
                "condensed model, specbasis.condense)"
            )
        idx = np.ix_(coords, coords)
        mats = {k: _dense(getattr(system, k)) for k in "MKCD"}
        mats = {k: None if v is None else v[idx] for k, v in mats.items()}
    else:
        if not isinstance(ref, System) or ref.n != len(coords):
            raise SpecbasisError(
                f"reference: expected a System of order {len(coords)} (one coordinate per "
                f"measured coordinate), got {ref!r}"
            )
        mats = {k: _dense(getattr(ref, k)) for k in "MKCD"}
    model = _model_of(ref if ref is not None else system, model)
    Rm = len(coords)
    zero = np.zeros((Rm, Rm))
    damping_true = mats["C"] if model == "viscous" else mats["D"]
    damping_true = zero if damping_true is None else damping_true
    if quantity == "complex_stiffness":
        if model != "hysteretic":
            raise SpecbasisError(
                "quantity: 'complex_stiffness' (K + iD) needs the hysteretic model, but "
                f"model is {model!r}; identify 'damping' or 'mass' instead"
            )
        truth = mats["K"] + 1j * damping_true
    elif quantity == "damping":
        truth = damping_true
    else:
        truth = mats["M"]

    H_full = system.frf(w, coordinates=coords)
    position = {c: i for i, c in enumerate(coords)}
    rank_noise = noise * np.sqrt(2.0 / 3.0)

    def estimate(Hn: np.ndarray, inputs: list[int]) -> np.ndarray:
        if method == "impedance":
            order = np.argsort(inputs)
            M, Dm, K = impedance_inversion(Hn[:, :, order], w, model=model)
            return _pick(quantity, M, Dm, K)
        data = ResponseData.from_frf(Hn, w, inputs=inputs)
        if method == "mck":
            M, Dm, K = mck_least_squares(data, model=model)
            return _pick(quantity, M, Dm, K)
        if quantity == "damping":
            return identify_damping(
                data, mats["M"], mats["K"], model=model, weighting=weighting, noise=rank_noise,
                refine=False,
            )
        if quantity == "complex_stiffness":
            return identify_complex_stiffness(
                data, mats["M"], weighting=weighting, noise=rank_noise, refine=False
            )
        known = {"C": damping_true} if model == "viscous" else {"D": damping_true}
        return identify_mass(data, mats["K"], **known, weighting=weighting, noise=rank_noise,
                             refine=False)

    estimates, run_exc, run_seed, run_warn = [], [], [], []
    for seed in seed_list:
        Hn = add_noise(H_full, noise, rng=seed) if noise > 0 else H_full
        for ex in sets:
            inputs = [position[c] for c in ex]
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                est = estimate(Hn[:, :, inputs], inputs)
            estimates.append(est)
            run_exc.append(ex)
            run_seed.append(seed)
            run_warn.append(tuple(f"{c.category.__name__}: {c.message}" for c in caught))
    dtype = complex if quantity == "complex_stiffness" else float
    return UniquenessResult(
        quantity=quantity,
        method=method,
        model=model,
        coordinates=coords,
        noise=noise,
        truth=np.asarray(truth, dtype=dtype),
        estimates=np.asarray(estimates, dtype=dtype),
        excitations=tuple(run_exc),
        seeds=tuple(run_seed),
        run_warnings=tuple(run_warn),
    )


def _pick(quantity: str, M: np.ndarray, damping: np.ndarray, K: np.ndarray) -> np.ndarray:
    if quantity == "damping":
        return damping
    if quantity == "mass":
        return M
    return K + 1j * damping
