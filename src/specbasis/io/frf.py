"""Read and write measured frequency response functions, choosing the format from the suffix.

Every format lives in its own module (:mod:`.uff` for Universal File Format
dataset 58/58b, :mod:`.frf_npz` for NumPy archives); this module holds the
:class:`FRFData` container, applies one set of rules at the door for every
format (dropping unusable frequency lines, validating what comes back) and
makes every write atomic.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from .._atomic import atomic_path
from .._validate import choice, finite_array, str_sequence
from ..data import FRF_KINDS, ResponseData, to_receptance
from ..errors import (
    EmptyDataError,
    FRFFileNotFoundError,
    FRFReadWarning,
    ShapeError,
    SpecbasisError,
    ZeroFrequencyError,
)
from . import frf_npz, uff
from ._common import format_of, quoted

__all__ = [
    "FRF_FORMATS", "FRFData", "FRFFileNotFoundError", "FRFReadWarning", "read_frf", "write_frf",
]

_FORMATS = {s: m for m in (uff, frf_npz) for s in m.SUFFIXES}

#: Supported suffixes (lower case, with the dot) and what each format holds.
FRF_FORMATS = MappingProxyType({s: _FORMATS[s].DESCRIPTION for s in sorted(_FORMATS)})

# Each kind is receptance times this power of i*omega (mobility i*omega, accelerance -omega**2).
_POWER_OF_I_OMEGA = {"receptance": 0, "mobility": 1, "accelerance": 2}
_KIND_OF_POWER = {p: k for k, p in _POWER_OF_I_OMEGA.items()}

# Any exception from a format reader (numpy, zlib, pyuff raise many unrelated classes on a
# damaged file) means the file cannot be read as that format.
_READ_ERRORS = (Exception,)


def _labels(what: str, labels, n: int) -> tuple[str, ...]:
    labels = str_sequence(what, labels)
    if len(labels) != n:
        raise ShapeError(f"{what}: got {len(labels)} labels for {n} entries; expected one each")
    seen = set()
    dup = [x for x in labels if x in seen or seen.add(x)]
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

    Raises
    ------
    SpecbasisError
        Shapes, values, kind or labels that do not fit.
    """

    H: np.ndarray
    omega: np.ndarray
    kind: str = "receptance"
    responses: tuple = field(default=None)
    references: tuple = field(default=None)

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
        H.setflags(write=False)
        w.setflags(write=False)
        object.__setattr__(self, "H", H)
        object.__setattr__(self, "omega", w)
        object.__setattr__(self, "responses", _labels("responses", responses, n_out))
        object.__setattr__(self, "references", _labels("references", references, n_in))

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
        """
        # Imported here: coordinates imports io.uff, and this module is imported by io.
        from ..coordinates import resolve_coordinates

        rows = (
            slice(None) if responses is None
            else resolve_coordinates(responses, self.responses, "responses")
        )
        cols = (
            slice(None) if references is None
            else resolve_coordinates(references, self.references, "references")
        )
        lines = slice(None) if band is None else self._band_lines(band)
        H = self.H[lines][:, rows][:, :, cols]
        return FRFData(
            H, self.omega[lines], self.kind,
            np.asarray(self.responses, dtype=object)[rows].tolist(),
            np.asarray(self.references, dtype=object)[cols].tolist(),
        )

    def _band_lines(self, band) -> np.ndarray:
        """Boolean mask of the lines inside ``band`` (validated)."""
        import numbers

        if isinstance(band, str | bytes) or not hasattr(band, "__len__") or len(band) != 2:
            raise SpecbasisError(f"band: expected (low, high) in rad/s, got {band!r}")
        ends = []
        for end, default in zip(band, (-np.inf, np.inf), strict=True):
            if end is None:
                ends.append(default)
            elif (isinstance(end, bool) or not isinstance(end, numbers.Real)
                  or np.isnan(end)):
                raise SpecbasisError(f"band: ends must be real numbers (rad/s), got {band!r}")
            else:
                ends.append(float(end))
        lo, hi = ends
        if lo > hi:
            raise SpecbasisError(f"band: low {lo:g} exceeds high {hi:g} rad/s")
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
        from ..coordinates import fold_directions

        responses, s = fold_directions(self.responses, "responses")
        references, t = fold_directions(self.references, "references")
        H = self.H * s[None, :, None] * t[None, None, :]
        return FRFData(H, self.omega, self.kind, responses, references)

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
            Unknown ``kind``.
        ZeroFrequencyError
            The conversion divides by omega (to receptance from mobility or
            accelerance, to mobility from accelerance) and a line is 0 rad/s;
            the message names the line. Drop it first (``select(band=...)``).
        """
        kind = choice("kind", kind, FRF_KINDS)
        step = _POWER_OF_I_OMEGA[kind] - _POWER_OF_I_OMEGA[self.kind]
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
        return FRFData(H, self.omega, kind, self.responses, self.references)

    def __repr__(self) -> str:
        n_freq, n_out, n_in = self.H.shape
        return (
            f"FRFData({self.kind}, n_freq={n_freq}, {n_out} responses x {n_in} references, "
            f"omega=[{self.omega[0]:.4g}, {self.omega[-1]:.4g}] rad/s)"
        )


def _format_of(path):
    return format_of(path, _FORMATS, "FRF", FRF_FORMATS)


def _hz(w) -> str:
    return ", ".join(f"{x / (2 * np.pi):.6g}" for x in w[:10]) + (" ..." if len(w) > 10 else "")


def _usable_lines(path, H, omega, kind):
    """Drop NaN/Inf lines and, for mobility/accelerance, the 0 Hz line, with a warning."""
    H, omega = np.asarray(H), np.asarray(omega)
    if not (np.issubdtype(H.dtype, np.number) and np.issubdtype(omega.dtype, np.number)):
        raise ShapeError(f"path: {quoted(path)} holds non-numeric H or omega")
    if H.ndim != 3 or omega.shape != H.shape[:1]:
        raise ShapeError(
            f"path: {quoted(path)} holds H of shape {H.shape} and omega of shape "
            f"{omega.shape}; expected (n_freq, n_out, n_in) and (n_freq,)"
        )
    if np.iscomplexobj(omega):
        raise ShapeError(f"path: {quoted(path)} holds complex omega; expected rad/s")
    keep = np.isfinite(H).all(axis=(1, 2)) & np.isfinite(omega)
    if (~keep).any():
        warnings.warn(
            f"{quoted(path)}: dropped {int((~keep).sum())} frequency line(s) holding NaN or "
            f"infinite values, at {_hz(omega[~keep])} Hz",
            FRFReadWarning, stacklevel=3,
        )
    if kind != "receptance":
        zero = keep & (omega == 0)
        if zero.any():
            warnings.warn(
                f"{quoted(path)}: dropped the 0 Hz line, where {kind} cannot be converted to "
                "receptance (division by omega)",
                FRFReadWarning, stacklevel=3,
            )
            keep &= ~zero
    if not keep.any():
        raise EmptyDataError(f"path: {quoted(path)} has no usable frequency line left")
    return H[keep], omega[keep]


def read_frf(path, *, reciprocity: bool = False) -> FRFData:
    """Read FRFs from a file; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        ``.uff``/``.unv`` (Universal File Format, dataset 58 ASCII or 58b
        binary) or ``.npz`` (arrays ``H``, ``omega``, ``kind``,
        ``responses``, ``references``, as :func:`write_frf` writes them).
    reciprocity : bool, default False
        UFF only: fill a missing ``H[response a, reference b]`` from the
        record of response ``b`` to reference ``a`` (Maxwell–Betti), with a
        :class:`FRFReadWarning` naming the filled pairs.

    Returns
    -------
    FRFData
        Frequencies in rad/s (UFF stores Hz: ``omega = 2 pi f``).

    Warns
    -----
    FRFReadWarning
        Frequency lines holding NaN/Inf in any FRF are dropped for every FRF;
        for mobility and accelerance the 0 Hz line is dropped (converting to
        receptance divides by omega there); the message says how many and
        which frequencies. Also: UFF records of other function types skipped
        beside the FRFs, pairs filled by reciprocity.

    Raises
    ------
    SpecbasisError
        Unknown suffix; file missing (also a ``FileNotFoundError``), damaged
        or truncated; a UFF file holding no FRF (the message says what it
        holds), frequency axes that differ across records, unknown ordinate
        types, (response, reference) pairs without a record (named by label).
    """
    path, fmt = _format_of(path)
    try:
        open(path, "rb").close()
    except FileNotFoundError as exc:
        raise FRFFileNotFoundError(f"path: no FRF file there ({exc})") from None
    except IsADirectoryError as exc:
        raise SpecbasisError(f"path: is a folder, expected an FRF file ({exc})") from None
    try:
        H, omega, kind, responses, references = fmt.read(path, reciprocity=reciprocity)
    except SpecbasisError:
        raise
    except _READ_ERRORS as exc:
        raise SpecbasisError(
            f"path: {quoted(path)} cannot be read as {fmt.DESCRIPTION}: "
            f"{type(exc).__name__}: {exc}"
        ) from exc
    H, omega = _usable_lines(path, H, omega, kind)
    return FRFData(H, omega, kind, responses, references)


def write_frf(path, frf: FRFData, *, binary: bool = False) -> Path:
    """Write FRFs to a file atomically; the suffix picks the format.

    Parameters
    ----------
    path : str or os.PathLike
        ``.uff``/``.unv`` or ``.npz``; missing folders are created. Written to
        a temporary file beside it, renamed over ``path`` once complete.
    frf : FRFData
    binary : bool, default False
        UFF only: write dataset 58b (binary doubles, frequencies exact)
        instead of ASCII 58 (values to 12, frequencies to 6 significant
        digits, the format's limit).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SpecbasisError
        Unknown suffix; ``frf`` not an :class:`FRFData`; labels that UFF
        cannot hold (it needs ``"node:direction"``); ``binary`` for ``.npz``.
    """
    path, fmt = _format_of(path)
    if not isinstance(frf, FRFData):
        raise SpecbasisError(f"frf: expected an FRFData, got {type(frf).__name__}")
    if binary and fmt is not uff:
        raise SpecbasisError(f"binary: only UFF files have a binary variant, not {path.suffix}")
    with atomic_path(path) as tmp:
        fmt.write(tmp, frf, binary=binary)
    return path
