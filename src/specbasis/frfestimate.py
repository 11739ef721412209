"""FRFs estimated from time data: H1, H2 and Hv, with coherence and variance.

:func:`estimate_frf` takes a :class:`~specbasis.TimeData` (Welch averaging
over segments, or the whole record), several of them (repeats, averaged
together) or the :class:`~specbasis.impacts.Impacts` of a hammer test (one
average per impact), and returns :class:`~specbasis.FRFData` carrying the
ordinary coherence and the variance of each FRF. :func:`frf_from_spectra`
does the division for spectra of plain arrays (:func:`~specbasis.spectra.cross_spectra`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from ._choices import ESTIMATORS
from ._linalg import unit_exponent
from ._validate import band_ends, choice
from .coordinates import resolve_coordinates
from .data import FRF_KINDS, FRFData
from .errors import (
    EmptyDataError,
    ExcitationBandWarning,
    SaturationWarning,
    ShapeError,
    SpecbasisError,
)
from .excitedband import (
    COHERENT_RCOND,
    check_references,
    excited_lines,
    left_out_message,
    refuse_no_line,
)
from .repeats import average_frfs, refuse_identical
from .saturation import Clipping, channel_extremes, find_saturation, saturation_message
from .spectra import Spectra, record_spectra
from .windows import applied_window

__all__ = ["COHERENT_RCOND", "ESTIMATORS", "FRF_WINDOWS", "FRFEstimate", "average_frfs",
           "estimate_frf", "frf_from_spectra"]


#: Windows of :func:`estimate_frf`.
FRF_WINDOWS = ("auto", "hann", "none", "rect", "force", "exponential", "force+exponential")

#: Signals within 2**±100 of unit size, at rates within 2**±100 Hz, are estimated as they
#: are: every square and product of squares the estimators form stays far from the limits.
_SAFE_EXPONENT = 100

_KIND_OF_QUANTITY = {"displacement": "receptance", "velocity": "mobility",
                     "acceleration": "accelerance"}


@dataclass(frozen=True, eq=False)
class FRFEstimate:
    """An estimated FRF with what the estimate rests on.

    Attributes
    ----------
    frf : FRFData
        The FRFs (carrying ``coherence`` and ``variance``), positive lines only.
    coherence : numpy.ndarray, shape (n_freq, n_out, n_in)
        Ordinary coherence ``|G_yx|² / (G_xx G_yy)`` of each response and reference.
    multiple_coherence : numpy.ndarray, shape (n_freq, n_out)
        Multiple coherence of each response with all references,
        ``G_yx G_xx⁻¹ G_xy / G_yy`` (the ordinary one for one reference).
    variance : numpy.ndarray, shape (n_freq, n_out, n_in)
        Variance ``E|Ĥ - H|²`` of each value, units of ``H`` squared.
    n_averages : int
        Segments (impacts, records) averaged.
    estimator : str
        ``"H1"``, ``"H2"`` or ``"Hv"``.
    window : str
        The windows applied, in words.
    decay_rate : float
        Decay rate ``σ`` (1/s) of the exponential window, 0 without one. It
        adds ``σ / ω_r`` to the damping ratio of a mode at ``ω_r`` rad/s.
    spectra : Spectra
        The averaged spectral matrices, on the lines of ``frf``.
    """

    frf: FRFData
    coherence: np.ndarray
    multiple_coherence: np.ndarray
    variance: np.ndarray
    n_averages: int
    estimator: str
    window: str
    decay_rate: float
    spectra: Spectra

    def __repr__(self) -> str:
        return (f"FRFEstimate({self.estimator}, {self.n_averages} averages, window "
                f"{self.window}, {self.frf!r})")


def estimate_frf(
    source,
    *,
    excitation=None,
    estimator: str = "H1",
    window: str = "auto",
    segment: int | None = None,
    overlap: float = 0.5,
    exponential_decay: float | None = None,
    force_window: float | None = None,
    kind: str | None = None,
    detrend: str | None = "constant",
    band=None,
    full_output: bool = False,
):
    """Estimate FRFs, their coherence and variance from excitation and response signals.

    Parameters
    ----------
    source : TimeData, sequence of TimeData, Impacts, or sequence of Impacts
        One recording; repeats of one measurement (same channels and
        sampling rate: their segments are pooled into one average); or the
        impact records of a hammer test (one average per impact), or of
        several recordings of it (their records pooled, as
        :func:`~specbasis.impacts.pool_impacts` does, without a copy).
    excitation : str or sequence of (int or str), optional
        The excitation (reference) channels, by label or index; the others
        are the responses. Default: the channels the source marks as
        excitation.
    estimator : {"H1", "H2", "Hv"}
        ``H1 = G_yx G_xx⁻¹`` (noise on the responses; any number of
        references); ``H2 = G_yy G_xy⁻¹`` (noise on the excitation; one
        reference, or as many responses as references); ``Hv``, the total
        least-squares solution per response (noise on both, of equal power).
    window : {"auto", "hann", "none", "rect", "force", "exponential", "force+exponential"}
        ``"auto"``: ``"force+exponential"`` for Impacts, ``"hann"`` with
        ``segment``, ``"rect"`` (no window) for whole records. See
        :func:`~specbasis.spectra.cross_spectra` for each.
    segment : int, optional
        Samples per Welch segment (random excitation). Default: each record
        is one average. Not for Impacts.
    overlap : float, default 0.5
        Overlap of consecutive segments, a fraction in [0, 1).
    exponential_decay : float, optional
        The exponential window's value at the record's end, in (0, 1]
        (default 0.01).
    force_window : float, optional
        The force window's cut-off, s from each record's start. Default: one
        pulse width after the end of the latest force pulse.
    kind : {"receptance", "mobility", "accelerance"}, optional
        What the FRFs are. Default: from the response channels' quantities
        (displacement, velocity, acceleration); given, it overrides them.
    detrend : {"constant", None}
        Subtract each segment's mean before windowing, or not.
    band : (float or None, float or None), optional
        ``(low, high)``, rad/s: only the lines with ``low <= omega <= high`` are
        estimated, and the checks of the references apply to them alone (None leaves
        an end open). Default: every positive line.
    full_output : bool
        Return an :class:`FRFEstimate` instead of the FRFData alone.

    Returns
    -------
    FRFData or FRFEstimate
        ``H[f, i, j]`` of response ``i`` to reference ``j`` on the positive
        lines ``omega = 2π f`` (rad/s) of the segment's DFT, with
        ``coherence`` and ``variance``; the 0 Hz line is dropped (detrended
        records carry nothing there, and mobility and accelerance cannot be
        converted to receptance there). Labels: the response and excitation
        channels'.

    Raises
    ------
    CoherentReferencesError
        Several references coherent with each other at every excited line (fewer
        averages than references, or one source driving them).
    EmptyDataError
        No line lies in ``band``.
    SpecbasisError
        No excitation or no response channel; repeats that differ in
        sampling rate, labels or channels; unknown or mixed response
        quantities without ``kind``; an excitation channel that is not a
        force or carries no power at any line; repeats that hold the same samples;
        options that do not fit (segment longer
        than a record, overlap outside [0, 1), ...); H2 with several
        references but not as many responses.

    Notes
    -----
    Spectral matrices ``G_uv = E[U V^H]`` of the windowed segment DFTs, so a
    system ``y = H x`` has ``G_yx = H G_xx``. Hv for response ``i`` is the
    eigenvector of the smallest eigenvalue of the ``(n_in + 1)``-square
    matrix ``[[G_xx, G_xy_i], [G_y_i x, G_y_i y_i]]``, scaled to ``-1`` in its
    last entry (the Hv of Leuridan and of Allemang); for one reference it is
    the ``Hv`` of [SH08]_ with noise ratio 1. It assumes noise of equal power
    on every channel, so it depends on the channels' units.

    Lines that carry no FRF are left out, with one
    :class:`~specbasis.errors.ExcitationBandWarning` naming them and the band kept:
    lines where a reference's power is below
    :data:`~specbasis.excitedband.UNEXCITED_FRACTION` (1e-5) of its largest line in
    ``band`` (outside a shaker's band: leakage and sensor noise), and for several
    references the lines where their coherence matrix is singular (condition number
    above 1e8: forces coherent with each other there).

    The variance is the first-order random error of H1 [BP10]_ (Chapter 9,
    in its multiple-input form)::

        Var[Ĥ_ij] ≈ (1 - γ²_i:x) G_y_i y_i [G_xx⁻¹]_jj / n_d

    with ``γ²_i:x`` the multiple coherence and ``n_d`` the number of
    averages; for one reference ``(1 - γ²) |H|² / (n_d γ²)``. It is also
    returned for H2 and Hv, whose first-order variance is the same. It
    counts overlapped Welch segments as independent (with Hann and 50 %
    overlap that understates the variance by about 5 %), and with one
    average the coherence is 1 and the variance 0 by construction.

    Signals of any size and rate are estimated alike: channels beyond 2**±100 of
    unit size, or a rate beyond 2**±100 Hz, are taken at unit scale (each channel
    times a power of two, exact) and the FRFs answered in their units; an FRF
    or variance beyond the float range is refused naming its channels. The
    ``spectra`` of such an estimate are infinite or zero where the densities
    themselves lie beyond the float range.

    The exponential window is a decaying exponential on every channel, so a
    mode's pole moves left by the window's decay rate ``σ``
    (``FRFEstimate.decay_rate``): the FRF shows the apparent damping ratio
    ``ζ + σ / ω_r``. It is not corrected here: the FRFData carry it (``window``),
    and the identification undoes it (:mod:`specbasis.windowcorrection`).

    References
    ----------
    .. [BP10] Bendat, J. S., Piersol, A. G., *Random Data: Analysis and
       Measurement Procedures*, 4th ed., Wiley, 2010.
    .. [SH08] Shin, K., Hammond, J. K., *Fundamentals of Signal Processing for
       Sound and Vibration Engineers*, Wiley, 2008.

    Examples
    --------
    >>> import numpy as np
    >>> from specbasis.timedata import TimeData
    >>> rng = np.random.default_rng(1)
    >>> f = rng.standard_normal(8192)
    >>> a = np.convolve(f, [1.0, -0.5])[:8192]                # a[k] = f[k] - 0.5 f[k-1]
    >>> td = TimeData(np.vstack([f, a]), fs=256.0, labels=["1:+Z", "2:+Z"],
    ...               quantities=["force", "acceleration"])
    >>> frf = estimate_frf(td, segment=512)
    >>> frf
    FRFData(accelerance, n_freq=256, 1 responses x 1 references, omega=[3.142, 804.2] rad/s)
    >>> bool(np.all(frf.coherence > 0.99))
    True
    """
    estimator = choice("estimator", estimator, ESTIMATORS, "FRF estimator")
    band = None if band is None else band_ends(band)   # checked before the spectra's work
    window = choice("window", window, FRF_WINDOWS, "window")
    if not isinstance(full_output, bool):
        raise SpecbasisError(f"full_output: expected True or False, got {full_output!r}")
    blocks, fs, labels, flags, quantities, impacts = _source(source)
    if impacts and segment is not None:
        raise SpecbasisError(
            "segment: Impacts are averaged one record per impact; segment= applies to "
            "continuous TimeData (random excitation)"
        )
    if window == "auto":
        window = "force+exponential" if impacts else ("hann" if segment is not None else "rect")
    if excitation is None:
        refs = [i for i, e in enumerate(flags) if e]
        if not refs:
            raise SpecbasisError(
                f"excitation: the data mark no excitation channel; name the force channel(s) "
                f"among {', '.join(labels)} (excitation=[...])"
            )
    else:
        refs = resolve_coordinates(excitation, labels, "excitation")
    outs = [i for i in range(len(labels)) if i not in refs]
    if not outs:
        raise SpecbasisError(
            f"excitation: every channel ({', '.join(labels)}) is an excitation; no response "
            "is left to estimate FRFs of"
        )
    not_force = [f"{labels[i]} ({quantities[i]})" for i in refs
                 if quantities[i] not in ("force", None)]
    if not_force:
        raise SpecbasisError(
            f"excitation: channel(s) {', '.join(not_force)} measure no force; an FRF here is "
            "a response per unit force"
        )
    kind = _kind(kind, [labels[i] for i in outs], [quantities[i] for i in outs])
    if estimator == "H2" and len(refs) > 1 and len(outs) != len(refs):
        raise SpecbasisError(
            f"estimator: H2 = G_yy G_xy⁻¹ with {len(refs)} references needs as many "
            f"responses, got {len(outs)}; use H1 or Hv"
        )
    extremes = [channel_extremes(b) for b in blocks]     # one pass each, shared by both
    e = _unit_exponents(extremes, fs, estimator)
    # The records are not copied: segments are scaled by 2**-e as they are taken.
    spectra = record_spectra(
        blocks, refs, outs, fs, window=window,
        segment=segment, overlap=overlap, detrend=detrend, force_window=force_window,
        exponential_decay=exponential_decay,
        response_matrix=estimator == "H2" and len(refs) > 1, per_hz=e is None, exponents=e,
    ).positive_lines()
    _warn_saturation(blocks, extremes, labels, refs, impacts, segment, overlap)  # options valid
    ref_labels = [labels[i] for i in refs]
    spectra = _excited(spectra, band, ref_labels)
    H, coh, mcoh, var = frf_from_spectra(spectra, estimator, references=ref_labels)
    if e is not None:
        H, var, spectra = _in_signal_units(H, var, spectra, e[outs], e[refs], fs,
                                           [labels[i] for i in outs], ref_labels)
    frf = FRFData(H, 2 * np.pi * spectra.frequencies, kind, [labels[i] for i in outs],
                  ref_labels, coherence=coh, variance=var,
                  window=applied_window(window, spectra.decay_rate))
    if not full_output:
        return frf
    assert frf.coherence is not None and frf.variance is not None  # estimates carry both
    return FRFEstimate(frf, frf.coherence, mcoh, frf.variance, spectra.n_averages, estimator,
                       spectra.window, spectra.decay_rate, spectra)


def _warn_saturation(blocks, extremes, labels, refs, impacts, segment, overlap) -> None:
    """One SaturationWarning per clipped channel (impact records, or repeats, named)."""
    runs: dict[int, list] = {}
    levels: dict[int, set] = {}
    first = 0   # impact records are numbered through every recording's, in order
    for k, block in enumerate(blocks):
        for clip in find_saturation(block, extremes=extremes[k]):
            runs.setdefault(clip.channel, []).extend(
                (first + r if impacts else k, a, b) for r, a, b in clip.runs)
            levels.setdefault(clip.channel, set()).update(clip.levels)
        first += block.shape[0]
    if not runs:
        return
    n_rec = first if impacts else len(blocks)
    segments = None
    if segment is not None and not impacts:
        n_overlap = min(int(round(float(overlap) * int(segment))), int(segment) - 1)
        segments = (int(segment), int(segment) - n_overlap, [b.shape[2] for b in blocks])
    for c, found in runs.items():
        clip = Clipping(c, tuple(sorted(levels[c])), tuple(found))
        warnings.warn(saturation_message(clip, labels[c], c in refs,
                                         "impact record" if impacts else "repeat", n_rec,
                                         segments), SaturationWarning, stacklevel=4)


def _excited(spectra: Spectra, band, names) -> Spectra:
    """The spectra in ``band`` (rad/s) at the lines every reference excites, independently."""
    f = spectra.frequencies
    peak = np.real(np.einsum("fjj->fj", spectra.Gxx)).max(axis=0)   # over every line
    if band is not None:
        lo, hi = band
        w = 2 * np.pi * f
        inside = (w >= lo) & (w <= hi)
        if not inside.any():
            raise EmptyDataError(
                f"band: ({lo:g}, {hi:g}) rad/s holds no line of the spectra "
                f"({f[0]:.6g}-{f[-1]:.6g} Hz, {2 * np.pi * f[0]:.6g}-{2 * np.pi * f[-1]:.6g} "
                "rad/s)")
        spectra = spectra.lines(inside)
        f = spectra.frequencies
    keep, unexcited, coherent = excited_lines(spectra.Gxx, peak=peak)
    if not keep.any():
        refuse_no_line(f, unexcited, coherent, names)
    if keep.all():
        return spectra
    warnings.warn(left_out_message(f, keep, unexcited, coherent, names),
                  ExcitationBandWarning, stacklevel=4)
    return spectra.lines(keep)


def _unit_exponents(extremes, fs: float, estimator: str):
    """Binary exponents taking each channel to unit scale, or None to run as they are.

    Spectra square the signals: near 1e±154 they overflow or underflow, and far from
    1 Hz the density's ``1 / fs`` takes them there too. Channels within 2**±100 of unit
    size at ``fs`` within 2**±100 Hz are left as they are (bit for bit); otherwise each
    channel is scaled by a power of two (exact) and the spectra are taken without
    ``1 / fs``. Hv weighs the channels' noise alike, so it gets one exponent for all.
    """
    # The largest |x| of each channel over every block, from its extremes (no |x| copy).
    peak = np.max([np.maximum(-lo, hi) for lo, hi in extremes], axis=0)
    e = np.array([unit_exponent(p) for p in peak])
    if np.abs(e).max() <= _SAFE_EXPONENT and abs(math.frexp(fs)[1]) <= _SAFE_EXPONENT:
        return None
    return np.full_like(e, e.max()) if estimator == "Hv" else e


def _in_signal_units(H, variance, spectra: Spectra, e_out, e_in, fs, outs, refs):
    """The FRFs, their variance and the spectra of unit-scaled channels, in the signals' units.

    ``H[f, i, j]`` is scaled by ``2**(e_out[i] - e_in[j])`` and the variance by its square;
    the spectra by the exponents of their channels and ``1 / fs`` (infinite or zero where
    the signals' densities lie beyond the float range: the FRFs do not depend on them).
    """
    d = e_out[:, None] - e_in[None, :]
    tiny = np.finfo(float).tiny
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        nonzero = (H != 0, variance != 0)
        H = np.ldexp(H.real, d) + 1j * np.ldexp(H.imag, d)
        variance = np.ldexp(variance, 2 * d)
        # Below the normal range a value keeps fewer digits, then none (0): an FRF of zeros
        # with coherence 1 and variance 0 would be written. Beyond the range it is inf.
        lost = [~np.isfinite(A) | (nz & (np.abs(A) < tiny))
                for A, nz in zip((H, variance), nonzero, strict=True)]

        def back(G, e):
            return (np.ldexp(G.real, e) + 1j * np.ldexp(G.imag, e)) / fs

        Gxx = back(spectra.Gxx, e_in[:, None] + e_in[None, :])
        Gyy_matrix = (None if spectra.Gyy_matrix is None
                      else back(spectra.Gyy_matrix, e_out[:, None] + e_out[None, :]))
        spectra = Spectra(spectra.frequencies, Gxx, back(spectra.Gyx, d + 2 * e_in[None, :]),
                          back(spectra.Gyy, 2 * e_out).real, spectra.n_averages,
                          spectra.window, spectra.decay_rate, Gyy_matrix)
    for what, A, power, bad in (("FRF", H, 1, lost[0]), ("variance", variance, 2, lost[1])):
        bad = np.argwhere(bad)
        if bad.size:
            f, i, j = bad[0]
            where = "beyond" if not np.isfinite(A[f, i, j]) else "below"
            raise SpecbasisError(
                f"source: the {what} of response {outs[i]} per force {refs[j]} is {where} "
                f"the float range (the response is about 2**{int(e_out[i])} in its units, the "
                f"force 2**{int(e_in[j])}{', squared' if power == 2 else ''}); record them in "
                "units nearer each other's size, or cut the spike if one sample towers over "
                "the rest")
    return H, variance, spectra


def frf_from_spectra(spectra: Spectra, estimator: str = "H1", *, references=None):
    """FRFs, coherences and variance from averaged spectral matrices.

    Parameters
    ----------
    spectra : Spectra
        From :func:`~specbasis.spectra.cross_spectra` (``response_matrix=True``
        for H2 with several references). Use ``spectra.positive_lines()``
        for detrended records: their 0 Hz line carries no power.
    estimator : {"H1", "H2", "Hv"}
        See :func:`estimate_frf`.
    references : sequence of str, optional
        Names of the excitations, for messages. Default: ``"x0"``, ``"x1"``, ...

    Returns
    -------
    H : numpy.ndarray, complex, shape (n_freq, n_out, n_in)
        Response per unit excitation, in the signals' units.
    coherence : numpy.ndarray, shape (n_freq, n_out, n_in)
        Ordinary coherence of each pair.
    multiple_coherence : numpy.ndarray, shape (n_freq, n_out)
    variance : numpy.ndarray, shape (n_freq, n_out, n_in)
        First-order variance ``E|Ĥ - H|²`` (see :func:`estimate_frf`).

    Raises
    ------
    SpecbasisError
        An excitation without power at some lines; H2 not square; a singular
        ``G_xy`` for H2.
    CoherentReferencesError
        Coherent references at some lines (the message names them and the
        lines, Hz).
    """
    estimator = choice("estimator", estimator, ESTIMATORS, "FRF estimator")
    f, Gxx, Gyx, Gyy = spectra.frequencies, spectra.Gxx, spectra.Gyx, spectra.Gyy
    n_in = Gxx.shape[1]
    names = [f"x{j}" for j in range(n_in)] if references is None else list(references)
    Pxx = np.real(np.einsum("fjj->fj", Gxx))
    check_references(f, Gxx, names)
    if n_in == 1:
        Gxx_inv = 1.0 / Gxx
        H1 = Gyx / Pxx[:, None, :]
    else:
        Gxx_inv = np.linalg.inv(Gxx)
        H1 = Gyx @ Gxx_inv
    with np.errstate(invalid="ignore", divide="ignore"):
        # A dead response channel (all zero) has H = 0; call its coherence 0, not 0/0.
        live = Gyy > 0
        inv_yy = np.where(live, 1.0 / np.where(live, Gyy, 1.0), 0.0)
    coherence = np.clip(np.abs(Gyx) ** 2 / Pxx[:, None, :] * inv_yy[:, :, None], 0.0, 1.0)
    multiple = np.clip(np.real(np.einsum("fij,fij->fi", H1, Gyx.conj())) * inv_yy, 0.0, 1.0)
    diag_inv = np.real(np.einsum("fjj->fj", Gxx_inv))
    variance = ((1.0 - multiple) * Gyy)[:, :, None] * diag_inv[:, None, :] / spectra.n_averages
    if estimator == "H1":
        H = H1
    elif estimator == "H2":
        H = _h2(spectra)
    else:
        H = _hv(Gxx, Gyx, Gyy)
    return H, coherence, multiple, np.maximum(variance, 0.0)


def _h2(spectra: Spectra) -> np.ndarray:
    """``H2 = G_yy G_xy⁻¹``: per response for one reference, else square MIMO."""
    Gyx, Gyy = spectra.Gyx, spectra.Gyy
    n_out, n_in = Gyx.shape[1:]
    if n_in == 1:
        with np.errstate(invalid="ignore", divide="ignore"):
            H = (Gyy / Gyx[:, :, 0].conj())[:, :, None]
        zero = Gyx[:, :, 0] == 0
        if zero.any():
            f, i = np.argwhere(zero)[0]
            raise SpecbasisError(
                f"estimator: H2 divides by G_xy, which is zero for response {int(i)} at "
                f"{spectra.frequencies[f]:.6g} Hz (response uncorrelated with the force there)"
            )
        return H
    if n_out != n_in or spectra.Gyy_matrix is None:
        raise SpecbasisError(
            f"estimator: H2 with {n_in} references needs as many responses and the full "
            "response matrix (cross_spectra(..., response_matrix=True))"
        )
    # H2 G_xy = G_yy with G_xy = G_yx^H, solved as G_xy^T H2^T = G_yy^T.
    Gxy = Gyx.conj().swapaxes(1, 2)
    try:
        return np.linalg.solve(Gxy.swapaxes(1, 2), spectra.Gyy_matrix.swapaxes(1, 2)
                               ).swapaxes(1, 2)
    except np.linalg.LinAlgError:
        raise SpecbasisError(
            "estimator: G_xy is singular at some line, so H2 is undetermined; use H1"
        ) from None


def _hv(Gxx, Gyx, Gyy) -> np.ndarray:
    """Total least squares per response: the null direction of ``[x; y_i]``'s spectral matrix."""
    n_freq, n_out, n_in = Gyx.shape
    Z = np.empty((n_freq, n_out, n_in + 1, n_in + 1), dtype=complex)
    Z[:, :, :n_in, :n_in] = Gxx[:, None]
    Z[:, :, :n_in, n_in] = Gyx.conj()                       # G_x y_i = E[X conj(Y_i)]
    Z[:, :, n_in, :n_in] = Gyx
    Z[:, :, n_in, n_in] = Gyy
    # Scale each block to unit trace so the eigenvectors come out at a common precision.
    Z /= np.real(np.trace(Z, axis1=2, axis2=3))[:, :, None, None]
    u = np.linalg.eigh(Z)[1][..., 0]                        # (n_freq, n_out, n_in + 1)
    # Minimising E|a^T z|² = u^H G_zz u for u = conj(a), a = [-h; 1].
    return -(u[..., :n_in] / u[..., n_in:]).conj()


def _kind(kind, labels, quantities) -> str:
    if kind is not None:
        return choice("kind", kind, FRF_KINDS, "FRF kind")
    unknown = [lab for lab, q in zip(labels, quantities, strict=True) if q is None]
    if unknown:
        raise SpecbasisError(
            f"kind: the quantity of response channel(s) {unknown} is unknown, so the kind of "
            "FRF is too; pass kind='receptance', 'mobility' or 'accelerance'"
        )
    found = {q: lab for lab, q in zip(labels, quantities, strict=True)}
    if any(q not in _KIND_OF_QUANTITY for q in found):
        bad = [lab for lab, q in zip(labels, quantities, strict=True)
               if q not in _KIND_OF_QUANTITY]
        raise SpecbasisError(
            f"excitation: response channel(s) {bad} measure force; mark them as excitation "
            "or leave them out (TimeData.select)"
        )
    kinds = {_KIND_OF_QUANTITY[q] for q in found}
    if len(kinds) > 1:
        raise SpecbasisError(
            "kind: the responses mix " + ", ".join(f"{q} ({lab})" for q, lab in found.items())
            + "; one FRFData holds one kind: estimate them separately (TimeData.select)"
        )
    return kinds.pop()


def _source(source):
    """Blocks ``(n_records, n_channels, n_samples)``, fs and channel metadata of the source."""
    if hasattr(source, "records"):
        return ([np.asarray(source.records, dtype=float)], float(source.fs),
                list(source.labels), list(source.excitation), list(source.quantities), True)
    if (isinstance(source, list | tuple) and source
            and all(hasattr(s, "records") for s in source)):
        # Impacts of repeated recordings: each one's records a block (pooled as averages,
        # never concatenated into one copy).
        from .impacts import pool_check

        pool_check(source, "source")
        refuse_identical([s.records for s in source],
                         [f"source: impacts {k}" for k in range(len(source))], "records")
        first = source[0]
        return ([np.asarray(s.records, dtype=float) for s in source], float(first.fs),
                list(first.labels), list(first.excitation), list(first.quantities), True)
    if hasattr(source, "data") and hasattr(source, "fs"):
        repeats = [source]
    elif isinstance(source, list | tuple) and source:
        repeats = list(source)
    else:
        raise SpecbasisError(
            "source: expected a TimeData, a non-empty sequence of TimeData (repeats) or "
            f"Impacts, got {type(source).__name__}"
        )
    first = repeats[0]
    for k, td in enumerate(repeats):
        if not (hasattr(td, "data") and hasattr(td, "fs")):
            raise SpecbasisError(
                f"source: repeat {k} is a {type(td).__name__}, not a TimeData")
        for name in ("fs", "labels", "excitation", "quantities"):
            a, b = getattr(td, name), getattr(first, name)
            if (a != b) if name == "fs" else (tuple(a) != tuple(b)):
                raise SpecbasisError(
                    f"source: repeat {k} differs from repeat 0 in {name} ({a!r} against "
                    f"{b!r}); repeats must share sampling rate and channels"
                )
        if np.ndim(td.data) != 2:
            raise ShapeError(f"source: repeat {k}'s data is not (n_channels, n_samples)")
    refuse_identical([td.data for td in repeats],
                     [f"source: repeat {k}" for k in range(len(repeats))], "samples")
    return ([np.asarray(td.data, dtype=float)[None] for td in repeats], float(first.fs),
            list(first.labels), list(first.excitation), list(first.quantities), False)
