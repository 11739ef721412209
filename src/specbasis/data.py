"""The data the identification works on: measured FRFs and the paper's forced responses.

:class:`FRFData`
    measured FRFs ``H[f, response, reference]`` with the labels of their
    responses and references, as read from files (:func:`specbasis.read_frf`).
:class:`ResponseData`
    the paper's forced-response data ``X``, ``F`` and the angular frequency
    of each column (Eqs. 5-6), built from FRFs by
    :meth:`ResponseData.from_frf` or :meth:`FRFData.to_response_data`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._validate import band_ends, check_finite, choice, finite_array, frequencies, str_sequence
from .coordinates import resolve_coordinates
from .errors import EmptyDataError, ShapeError, SpecbasisError, ZeroFrequencyError
from .labels import fold_directions
from .noiselevel import nonnegative_variance
from .spikes import check_spikes
from .timedata import TimeData  # beside FRFData: the data before FRFs are estimated
from .windows import Window, checked_window

__all__ = ["FRF_KINDS", "FRFData", "ResponseData", "TimeData", "to_receptance", "x_layout"]

#: FRF kinds accepted by :meth:`ResponseData.from_frf`.
FRF_KINDS = ("receptance", "mobility", "accelerance")


@dataclass(frozen=True, eq=False)
class ResponseData:
    """Forced responses ``X``, forces ``F`` and frequencies, as in Eqs. (5)–(6).

    Each column is one (frequency line, load case) pair, so several
    excitations simply add columns.

    Parameters
    ----------
    X : array_like, complex, shape (R, N)
        Receptance responses (displacement per unit force) at the ``R``
        coordinates, one column per frequency line and load case.
    forces : array_like, shape (R, N)
        Force vectors of the columns, in the same units as the force that
        ``X`` responds to (unity for FRFs).
    omega : array_like, shape (N,)
        Angular frequency of each column, rad/s.
    load_case : array_like of int, shape (N,), optional
        Load case of each column (0-based). Default: all columns one case.

    Attributes
    ----------
    R, N : int
        Number of coordinates and of columns.
    n_load_cases : int
        Number of distinct load cases.

    Raises
    ------
    ShapeError, NonFiniteError, EmptyDataError
        When shapes disagree or values are NaN/Inf or empty.
    SpecbasisError
        A value at least :data:`specbasis.spikes.REFUSE_FACTOR` times the lines
        beside it (:mod:`specbasis.spikes`).

    Warns
    -----
    SpikeWarning
        An isolated spike: a value at least :data:`specbasis.spikes.SPIKE_FACTOR`
        times the lines beside it where the other responses show no resonance.
    """

    X: np.ndarray
    forces: np.ndarray
    omega: np.ndarray
    load_case: np.ndarray = None  # type: ignore[assignment]  # set in __post_init__

    def __post_init__(self):
        # C order: identification views each row block as interleaved (re, im) pairs.
        X = np.ascontiguousarray(finite_array("X", self.X, ndim=2), dtype=complex)
        F = finite_array("forces", self.forces, ndim=2)
        if F.shape != X.shape:
            raise ShapeError(
                f"forces: shape {F.shape} does not match X {X.shape}; "
                "expected one force vector per column of X"
            )
        w = frequencies("omega", self.omega, n=X.shape[1])
        if self.load_case is None:
            lc = np.zeros(X.shape[1], dtype=np.intp)
        else:
            lc = finite_array("load_case", self.load_case, ndim=1)
            if lc.shape[0] != X.shape[1] or not np.issubdtype(lc.dtype, np.integer):
                raise ShapeError(
                    f"load_case: expected {X.shape[1]} integers (one per column), "
                    f"got shape {lc.shape} of dtype {lc.dtype}"
                )
        check_spikes(X, lc, w)
        object.__setattr__(self, "X", X)
        object.__setattr__(self, "forces", F)
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "load_case", np.asarray(lc, dtype=np.intp))

    @property
    def R(self) -> int:
        return self.X.shape[0]

    @property
    def N(self) -> int:
        return self.X.shape[1]

    @property
    def n_load_cases(self) -> int:
        return int(np.unique(self.load_case).size)

    @classmethod
    def from_frf(cls, H, omega, inputs=None, kind: str = "receptance") -> ResponseData:
        """Build ``X``, ``F`` and per-column ``omega`` from an FRF array.

        Parameters
        ----------
        H : array_like, complex, shape (n_freq, n_out, n_in)
            Frequency response functions, frequency first: ``H[f, i, j]`` is
            the response at output ``i`` to a unit force at input ``j``.
        omega : array_like, shape (n_freq,)
            Angular frequencies of the lines, rad/s, strictly increasing.
        inputs : sequence of int, length n_in, optional
            ``inputs[j]`` is the output index (coordinate) driven in load
            case ``j``. Default: ``H`` is square and input ``j`` drives
            output ``j``.
        kind : {"receptance", "mobility", "accelerance"}
            What ``H`` holds. Mobility (velocity/force) is ``i·omega`` times
            receptance, accelerance ``-omega**2`` times receptance; both are
            converted to receptance here.

        Returns
        -------
        ResponseData
            ``R = n_out``, ``N = n_freq · n_in``; columns ordered load case
            by load case, frequencies ascending as given within each. Column
            ``j·n_freq + f`` has a unit force in row ``inputs[j]``.

        Raises
        ------
        ShapeError
            Wrong dimensions, ``omega`` length not ``n_freq``, inputs out of
            range or of the wrong length.
        ZeroFrequencyError
            A 0 rad/s line with ``kind`` mobility or accelerance (the
            conversion divides by omega there).
        SpecbasisError
            Unknown ``kind``.

        Examples
        --------
        >>> import numpy as np
        >>> from specbasis import examples
        >>> w = np.linspace(0.1, 8.0, 400)
        >>> H = examples.fabunmi_1988().frf(w)                     # (400, 3, 3) receptance
        >>> ResponseData.from_frf(H, w)                            # 3 load cases of 400 lines
        ResponseData(R=3, N=1200, load_cases=3, omega=[0.1, 8] rad/s)
        """
        if kind not in FRF_KINDS:
            raise SpecbasisError(f"kind: {kind!r} is not one of {FRF_KINDS}")
        H = finite_array("H", H, ndim=3)
        n_freq, n_out, n_in = H.shape
        n_omega = np.shape(omega)[0] if np.ndim(omega) == 1 else None
        if n_omega is not None and n_omega != n_freq and n_omega == H.shape[2]:
            raise ShapeError(
                f"H: has shape {H.shape}, and omega's {n_omega} lines match its last axis: H "
                "looks like (n_out, n_in, n_freq); the frequency is the first axis here, "
                "(n_freq, n_out, n_in) — pass np.moveaxis(H, -1, 0)")
        w = frequencies("omega", omega, n=n_freq)
        if np.any(w < 0):
            bad = np.flatnonzero(w < 0)
            raise SpecbasisError(
                f"omega: {bad.size} of the {w.size} lines are negative (first: omega[{bad[0]}] "
                f"= {w[bad[0]]:.6g} rad/s); FRF lines are non-negative angular frequencies, "
                "as the file readers require (a two-sided spectrum's negative half is the "
                "conjugate of its positive one: keep omega >= 0)")
        if n_freq > 1 and np.any(np.diff(w) <= 0):
            f = int(np.flatnonzero(np.diff(w) <= 0)[0])
            raise ShapeError(
                f"omega: frequency lines must be strictly increasing (unique), but "
                f"omega[{f + 1}] = {w[f + 1]:.6g} follows omega[{f}] = {w[f]:.6g} rad/s"
            )
        if inputs is None:
            if n_out != n_in:
                raise ShapeError(
                    f"inputs: H has {n_out} outputs and {n_in} inputs, so which output "
                    "each input drives must be given (inputs=[...], one per input)"
                )
            inputs = np.arange(n_in)
        inputs = np.asarray(inputs)
        if inputs.shape != (n_in,) or not np.issubdtype(inputs.dtype, np.integer):
            raise ShapeError(f"inputs: expected {n_in} integer output indices, got {inputs!r}")
        if inputs.min() < 0 or inputs.max() >= n_out:
            raise ShapeError(f"inputs: indices must lie in 0..{n_out - 1}, got {inputs.tolist()}")

        H = to_receptance(H, w, kind)

        X = x_layout(H)
        check_finite("H converted to receptance", X)
        F = np.zeros((n_out, n_in * n_freq))
        cols = np.arange(n_in * n_freq)
        F[np.repeat(inputs, n_freq), cols] = 1.0
        return cls(X, F, np.tile(w, n_in), np.repeat(np.arange(n_in), n_freq))

    def __repr__(self) -> str:
        return (
            f"ResponseData(R={self.R}, N={self.N}, load_cases={self.n_load_cases}, "
            f"omega=[{self.omega.min():.4g}, {self.omega.max():.4g}] rad/s)"
        )


def to_receptance(H: np.ndarray, omega: np.ndarray, kind: str) -> np.ndarray:
    """Convert an FRF array of ``kind`` to receptance (displacement per force).

    Parameters
    ----------
    H : ndarray, complex, shape (n_freq, ...)
        FRFs, frequency first (already validated).
    omega : ndarray, shape (n_freq,)
        Angular frequencies, rad/s.
    kind : {"receptance", "mobility", "accelerance"}
        Mobility is ``i·omega`` times receptance, accelerance ``-omega**2`` times.

    Raises
    ------
    ZeroFrequencyError
        A 0 rad/s line with mobility or accelerance (division by omega).
    SpecbasisError
        Unknown ``kind``.
    """
    if kind not in FRF_KINDS:
        raise SpecbasisError(f"kind: {kind!r} is not one of {FRF_KINDS}")
    if kind == "receptance":
        return H
    if np.any(omega == 0):
        raise ZeroFrequencyError(
            f"omega: line {int(np.flatnonzero(omega == 0)[0])} is 0 rad/s, where {kind} "
            "cannot be converted to receptance (division by omega); drop the 0 Hz line "
            "(command line: start --band above 0)"
        )
    power = 1 if kind == "mobility" else 2
    check_conversion(H, omega, -power, f"the receptance of these {kind} FRFs")
    factor = 1j * omega if kind == "mobility" else -(omega**2)
    return H / factor.reshape((-1,) + (1,) * (H.ndim - 1))


def check_conversion(H: np.ndarray, omega: np.ndarray, step: int, what: str) -> None:
    """Refuse ``(i omega)**step H`` (``what``) when its values leave the float range.

    Judged in logarithms, before converting: a receptance at 1e300 rad/s has an
    accelerance near 1e600 (an overflow: NaN downstream, for data holding none), one
    at 1e-300 rad/s an accelerance that underflows to 0. Lines at 0 rad/s are left to
    the zero-frequency checks.
    """
    w = np.abs(np.asarray(omega, dtype=float)).reshape((-1,) + (1,) * (H.ndim - 1))
    with np.errstate(divide="ignore", over="ignore"):
        size = np.log2(np.abs(H)) + step * np.log2(np.where(w > 0, w, 1.0))
    size = size[(H != 0) & (w > 0)]
    # Below 2**-1074 a value is 0: lost, where subnormal ones keep some digits.
    if not step or not size.size or -1074 <= size.min() and size.max() < 1024:
        return
    over = size.max() >= 1024
    reach = f"reaches about 1e{size.max() * np.log10(2):.0f}, beyond" if over else \
        f"falls to about 1e{size.min() * np.log10(2):.0f}, below"
    raise SpecbasisError(
        f"omega: {what} (times (i omega)^{step}, omega {w.min():.3g}-{w.max():.3g} rad/s) "
        f"{reach} the float range; give omega in other units (or the FRFs in the kind they "
        "were measured in)")


def x_layout(A: np.ndarray) -> np.ndarray:
    """``A[f, i, j]`` as ``X``'s layout: ``(n_out, n_in · n_freq)``, load case by load case.

    The layout of :meth:`ResponseData.from_frf` (and the one the noise estimator
    expects): column ``j·n_freq + f`` holds line ``f`` of load case ``j``.
    """
    n_freq, n_out, n_in = A.shape
    return np.ascontiguousarray(A.transpose(1, 2, 0).reshape(n_out, n_in * n_freq))


def require_nonzero_omega(data: ResponseData, equation: str) -> None:
    """Refuse 0 rad/s columns for equations with 1/omega (Eqs. 20, 23, 24, 32)."""
    zero = data.omega == 0
    if zero.any():
        raise ZeroFrequencyError(
            f"data.omega: {int(zero.sum())} column(s) at 0 rad/s (first: "
            f"{int(np.flatnonzero(zero)[0])}), but {equation} divides by omega; "
            "drop the 0 Hz line (command line: start --band above 0)"
        )


# Each kind is receptance times this power of i*omega (mobility i*omega, accelerance -omega**2).
_POWER_OF_I_OMEGA = {"receptance": 0, "mobility": 1, "accelerance": 2}
_KIND_OF_POWER = {p: k for k, p in _POWER_OF_I_OMEGA.items()}


def _labels(what: str, labels, n: int) -> tuple[str, ...]:
    labels = str_sequence(what, labels)
    if len(labels) != n:
        raise ShapeError(f"{what}: got {len(labels)} labels for {n} entries; expected one each")
    seen: set[str] = set()
    dup = []
    for x in labels:
        if x in seen:
            dup.append(x)
        seen.add(x)
    if dup:
        raise SpecbasisError(f"{what}: label(s) {sorted(set(dup))} occur more than once")
    return labels


@dataclass(frozen=True, eq=False)
class FRFData:
    """Measured FRFs with the labels of their responses and references.

    Parameters
    ----------
    H : array_like, complex, shape (n_freq, n_out, n_in)
        ``H[f, i, j]``: response ``responses[i]`` to a unit force at
        ``references[j]``, of the given ``kind``. Finite.
    omega : array_like, shape (n_freq,)
        Angular frequencies, rad/s, non-negative and strictly increasing.
    kind : {"receptance", "mobility", "accelerance"}
        Displacement, velocity or acceleration per unit force.
    responses, references : sequence of str, optional
        Unique labels, ``"node:direction"`` such as ``"12:+Z"`` where they
        come from a UFF file. Default (square ``H`` only): ``"1:+X"``,
        ``"2:+X"``, ... for both, so input ``j`` drives output ``j``.
    coherence : array_like, real, shape (n_freq, n_out, n_in), optional
        Ordinary coherence ``γ²`` of each FRF estimate, in [0, 1] (from
        :func:`specbasis.estimate_frf` or a file's coherence records).
    variance : array_like, real, shape (n_freq, n_out, n_in), optional
        Variance ``E|Ĥ - H|²`` of each value, in the units of ``H`` squared
        (from coherence and the number of averages, or the scatter of
        repeats). Where given, the spectral basis takes its noise threshold
        and the identification its weights from it.
    window : Window, optional
        The windows the FRFs were estimated under (:mod:`specbasis.windows`): an
        exponential one's decay is undone by the identification. None: not known.

    Raises
    ------
    SpecbasisError
        Shapes, values, kind or labels that do not fit.
    """

    H: np.ndarray
    omega: np.ndarray
    kind: str = "receptance"
    responses: Sequence[str] = None  # type: ignore[assignment]  # set in __post_init__
    references: Sequence[str] = None  # type: ignore[assignment]  # set in __post_init__
    coherence: np.ndarray | None = None
    variance: np.ndarray | None = None
    window: Window | None = None

    def __post_init__(self):
        if self.kind not in FRF_KINDS:
            raise SpecbasisError(f"kind: {self.kind!r} is not one of {FRF_KINDS}")
        H = np.array(finite_array("H", self.H, ndim=3), dtype=complex)
        n_freq, n_out, n_in = H.shape
        w = finite_array("omega", self.omega, ndim=1)
        if np.iscomplexobj(w):
            raise ShapeError("omega: angular frequencies must be real (rad/s), got complex")
        w = np.array(w, dtype=float)
        if w.shape[0] != n_freq:
            raise ShapeError(f"omega: has {w.shape[0]} entries but H has {n_freq} lines")
        if w[0] < 0 or np.any(np.diff(w) <= 0):
            raise SpecbasisError(
                "omega: expected non-negative, strictly increasing angular frequencies (rad/s)"
            )
        responses, references = self.responses, self.references
        if responses is None and references is None and n_out == n_in:
            responses = references = [f"{i + 1}:+X" for i in range(n_out)]
        if responses is None or references is None:
            raise SpecbasisError(
                f"responses, references: H is {n_out} x {n_in} (not square), so both label "
                "lists must be given"
            )
        for name, lo, hi in (("coherence", 0.0, 1.0), ("variance", 0.0, np.inf)):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.array(finite_array(name, value, ndim=3), dtype=float)
            if value.shape != H.shape:
                raise ShapeError(f"{name}: has shape {value.shape}, expected that of H, {H.shape}")
            if name == "variance":
                value = nonnegative_variance(value, H)  # relative tolerance of signs
            # Estimates rounded in a file may stray just outside [0, 1].
            elif value.min() < lo - 1e-9 or value.max() > hi + 1e-9:
                raise SpecbasisError(
                    f"{name}: values must lie in [{lo:g}, {hi:g}], got [{value.min():.6g}, "
                    f"{value.max():.6g}]")
            value = np.clip(value, lo, hi)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        H.setflags(write=False)
        w.setflags(write=False)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "responses", _labels("responses", responses, n_out))
        object.__setattr__(self, "references", _labels("references", references, n_in))
        object.__setattr__(self, "window", checked_window(self.window))

    @property
    def inputs(self) -> list[int]:
        """Index of each reference among the responses (the driven output of each input).

        Raises
        ------
        SpecbasisError
            A reference whose label is not among the responses (no
            driving-point FRF was measured there), naming it.
        """
        index = {label: i for i, label in enumerate(self.responses)}
        missing = [r for r in self.references if r not in index]
        if missing:
            raise SpecbasisError(
                f"references: {missing} are not among the responses {list(self.responses)}, "
                "so the force of those load cases has no row in X; measure (or fill by "
                "reciprocity) the responses at the driven coordinates"
            )
        return [index[r] for r in self.references]

    def to_response_data(self) -> ResponseData:
        """The FRFs as receptance :class:`~specbasis.ResponseData` (via ``from_frf``)."""
        return ResponseData.from_frf(self.H, self.omega, inputs=self.inputs, kind=self.kind)

    def response_variance(self) -> np.ndarray | None:
        """:attr:`variance` in receptance units, laid out as the ``X`` of :meth:`to_response_data`.

        Returns
        -------
        numpy.ndarray, shape (n_out, n_in · n_freq), or None
            ``variance / |i ω|^(2p)`` (``p`` = 1 for mobility, 2 for accelerance),
            column ``j·n_freq + f`` for line ``f`` of load case ``j``; None when
            the FRFs carry no variance.
        """
        if self.variance is None:
            return None
        power = 2 * _POWER_OF_I_OMEGA[self.kind]
        with np.errstate(divide="ignore"):
            scale = np.abs(self.omega) ** -power if power else np.ones_like(self.omega)
        if not np.all(np.isfinite(scale)):
            raise ZeroFrequencyError(
                f"omega: a 0 rad/s line, where the variance of {self.kind} cannot be "
                "converted to receptance; drop it first (select(band=(low, None)))")
        return x_layout(self.variance * scale[:, None, None])

    def transposed(self) -> FRFData:
        """The FRFs by reciprocity, ``H_ij = H_ji``: responses and references exchanged.

        For a roving-hammer test (one or a few sensors, many impact points), the
        transpose is the response × reference matrix of the impact points as
        coordinates, one load case per sensor (Maxwell–Betti: a linear, passive
        structure has a symmetric receptance).
        """
        def swap(A):
            return np.swapaxes(A, 1, 2)

        return FRFData(swap(self.H), self.omega, self.kind, self.references, self.responses,
                       **self._extras(swap))

    def _extras(self, index) -> dict:
        """``coherence``, ``variance`` indexed like ``H`` and the window (for derived FRFData)."""
        extras = {k: None if getattr(self, k) is None else index(getattr(self, k))
                  for k in ("coherence", "variance")}
        return {**extras, "window": self.window}

    def select(self, responses=None, references=None, band=None) -> FRFData:
        """A subset of the FRFs: some responses, some references, a frequency band.

        Parameters
        ----------
        responses, references : str or sequence of (int or str), optional
            Which rows / columns to keep, in the order given: zero-based
            indices, inclusive index ranges or labels, as
            :func:`specbasis.coordinates.resolve_coordinates` reads them
            (``"0,2-3"``, ``"12:+Z,13:+Z"``, ``[0, "12:+Z"]``). Labels in the
            opposite direction (``"3:-Z"`` for ``"3:+Z"``) are refused; see
            :meth:`fold_directions`. Default: all.
        band : (float or None, float or None), optional
            ``(low, high)`` in rad/s: keep the lines with
            ``low <= omega <= high``; None leaves that end open. Default:
            all lines.

        Returns
        -------
        FRFData
            Same kind, labels of the kept responses and references.

        Raises
        ------
        SpecbasisError
            A bad coordinate specification (message names the option and
            token); a malformed band or ``low > high``.
        EmptyDataError
            No frequency line lies in ``band`` (the message gives the data's
            range).

        Examples
        --------
        >>> import numpy as np
        >>> from specbasis import examples
        >>> w = np.linspace(0.1, 8.0, 400)
        >>> frf = FRFData(examples.fabunmi_1988().frf(w), w)       # labels "1:+X", "2:+X", "3:+X"
        >>> frf.select(responses="1:+X,3:+X", band=(1.0, 3.0))
        FRFData(receptance, n_freq=101, 2 responses x 3 references, omega=[1.011, 2.991] rad/s)
        >>> frf.as_kind("accelerance").kind
        'accelerance'
        """
        rows = (
            slice(None) if responses is None
            else resolve_coordinates(responses, self.responses, "responses")
        )
        cols = (
            slice(None) if references is None
            else resolve_coordinates(references, self.references, "references")
        )
        lines = slice(None) if band is None else self._band_lines(band)
        def index(A):
            return A[lines][:, rows][:, :, cols]

        return FRFData(
            index(self.H), self.omega[lines], self.kind,
            np.asarray(self.responses, dtype=object)[rows].tolist(),
            np.asarray(self.references, dtype=object)[cols].tolist(),
            **self._extras(index),
        )

    def _band_lines(self, band) -> np.ndarray:
        """Boolean mask of the lines inside ``band`` (validated)."""
        lo, hi = band_ends(band)
        keep = (self.omega >= lo) & (self.omega <= hi)
        if not keep.any():
            w = self.omega
            raise EmptyDataError(
                f"band: [{lo:g}, {hi:g}] rad/s holds no frequency line; the data covers "
                f"[{w[0]:.6g}, {w[-1]:.6g}] rad/s ([{w[0] / (2 * np.pi):.6g}, "
                f"{w[-1] / (2 * np.pi):.6g}] Hz) in {w.size} lines"
            )
        return keep

    def fold_directions(self) -> FRFData:
        """The FRFs with every negative direction folded onto the positive axis.

        A response measured along ``-Z`` is minus the response along ``+Z``,
        and a unit force along ``-Z`` is a force of -1 along ``+Z``; so the
        rows of responses and the columns of references labelled ``"3:-Z"``
        are negated and relabelled ``"3:+Z"``. UFF labels come back written
        canonically (``"3:z"`` -> ``"3:+Z"``); other labels are unchanged.
        After folding, a reference ``"3:-Z"`` matches a response ``"3:+Z"``
        in :attr:`inputs`.

        Returns
        -------
        FRFData
            ``H[f, i, j] * s_i * t_j`` with the signs ``s`` of the responses
            and ``t`` of the references; same kind and frequencies.

        Raises
        ------
        SpecbasisError
            Two responses (or two references) fold onto one label, as when
            both ``"3:+Z"`` and ``"3:-Z"`` are present; the message names
            them.
        """
        responses, s = fold_directions(self.responses, "responses")
        references, t = fold_directions(self.references, "references")
        H = self.H * s[None, :, None] * t[None, None, :]
        # A sign changes neither the coherence nor the variance.
        return FRFData(H, self.omega, self.kind, responses, references,
                       **self._extras(lambda A: A))

    def as_kind(self, kind: str) -> FRFData:
        """The FRFs converted to receptance, mobility or accelerance.

        Parameters
        ----------
        kind : {"receptance", "mobility", "accelerance"}
            Target kind.

        Returns
        -------
        FRFData
            Same frequencies and labels. With ``R`` the receptance, mobility
            is ``i omega R`` and accelerance ``-omega**2 R = (i omega)**2 R``,
            so converting multiplies or divides by powers of ``i omega``.

        Raises
        ------
        SpecbasisError
            Unknown ``kind``; converted values beyond the float range (the
            accelerance at 1e300 rad/s), the message names omega's range.
        ZeroFrequencyError
            The conversion divides by omega (to receptance from mobility or
            accelerance, to mobility from accelerance) and a line is 0 rad/s;
            the message names the line. Drop it first (``select(band=...)``).
        """
        kind = choice("kind", kind, FRF_KINDS)
        step = _POWER_OF_I_OMEGA[kind] - _POWER_OF_I_OMEGA[self.kind]
        check_conversion(self.H, self.omega, step, f"the {kind} of these {self.kind} FRFs")
        if step >= 0:
            H = self.H * ((1j * self.omega) ** step)[:, None, None]
        else:
            # to_receptance divides by (i omega)**1 for "mobility" and **2 for "accelerance".
            try:
                H = to_receptance(self.H, self.omega, _KIND_OF_POWER[-step])
            except ZeroFrequencyError:
                f = int(np.flatnonzero(self.omega == 0)[0])
                raise ZeroFrequencyError(
                    f"omega: line {f} is 0 rad/s, where {self.kind} cannot be converted to "
                    f"{kind} (division by omega); drop the 0 Hz line first, e.g. with "
                    "select(band=(low, None)) and low > 0"
                ) from None
        variance = None
        if self.variance is not None:
            check_conversion(self.variance, self.omega, 2 * step, f"the variance of the {kind}")
            variance = self.variance * (np.abs(self.omega) ** (2 * step))[:, None, None]
        return FRFData(H, self.omega, kind, self.responses, self.references,
                       coherence=self.coherence, variance=variance, window=self.window)

    def __repr__(self) -> str:
        n_freq, n_out, n_in = self.H.shape
        return (
            f"FRFData({self.kind}, n_freq={n_freq}, {n_out} responses x {n_in} references, "
            f"omega=[{self.omega[0]:.4g}, {self.omega[-1]:.4g}] rad/s)"
        )
