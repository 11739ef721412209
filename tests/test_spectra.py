"""Tests of specbasis.spectra's engine: chunked, in-place spectral sums against a naive one.

The truth is the textbook definition written out in the test, segment by segment: detrend
(the segment's mean, or the force window's baseline), window, DFT, then
``G_uv = 2 / (fs Σ w² n_avg) Σ U V^H`` halved at 0 Hz and Nyquist. The engine reads
segments where they lie, detrends an unwindowed segment by zeroing its 0 Hz line, stages
scaled or windowed ones in a reused buffer, and sums products one reference at a time;
each of those paths is compared with the definition here.
"""

from __future__ import annotations

import numpy as np
import pytest

import specbasis.spectra as spectra
from specbasis.spectra import cross_spectra, record_spectra

FS = 200.0


def naive(blocks, refs, outs, n_seg, step, w_ref, w_out, detrend, tail=None):
    """Gxx, Gyx, Gyy, Gyy_matrix by the definition, one segment at a time."""
    X, Y = [], []
    for block in blocks:
        for record in block:
            for start in range(0, record.shape[1] - n_seg + 1, step):
                seg = record[:, start:start + n_seg]
                x, y = seg[refs], seg[outs]
                if detrend:
                    x = x - (x[:, tail:] if tail is not None else x).mean(axis=1, keepdims=True)
                    y = y - y.mean(axis=1, keepdims=True)
                X.append(np.fft.rfft(x * w_ref, axis=1))
                Y.append(np.fft.rfft(y * w_out, axis=1))
    X, Y = np.array(X), np.array(Y)                            # (n_avg, n_ch, n_freq)
    scale = np.full(n_seg // 2 + 1, 2.0 / (FS * np.sum(w_out * w_out) * len(X)))
    scale[0] /= 2
    if n_seg % 2 == 0:
        scale[-1] /= 2
    Gxx = np.einsum("sif,sjf->fij", X, X.conj()) * scale[:, None, None]
    Gyx = np.einsum("sif,sjf->fij", Y, X.conj()) * scale[:, None, None]
    Gyy = np.einsum("sif,sif->fi", Y, Y.conj()).real * scale[:, None]
    full = np.einsum("sif,sjf->fij", Y, Y.conj()) * scale[:, None, None]
    return Gxx, Gyx, Gyy, full


def spectra_of(blocks, refs, outs, **options):
    defaults = dict(window="rect", segment=None, overlap=0.5, detrend="constant",
                    force_window=None, exponential_decay=None, response_matrix=True)
    return record_spectra(blocks, refs, outs, FS, **{**defaults, **options})


def assert_close(sp, truth, rtol=1e-12):
    for name, want in zip(("Gxx", "Gyx", "Gyy", "Gyy_matrix"), truth, strict=True):
        got = getattr(sp, name)
        assert got.shape == want.shape and got.flags.c_contiguous, name
        # Sums of products of O(1) samples: round-off relative to the largest entry.
        np.testing.assert_allclose(got, want, rtol=0, atol=rtol * np.abs(want).max(),
                                   err_msg=name)


@pytest.fixture
def records():
    # Three records of five channels with offsets (a detrend that matters), of two lengths
    # through two blocks; channels in an order where the references are not the first.
    rng = np.random.default_rng(21)
    offsets = np.array([3.0, -1.0, 0.5, 10.0, -4.0])[:, None]
    return [rng.standard_normal((2, 5, 3000)) + offsets,
            rng.standard_normal((1, 5, 2200)) + offsets]


@pytest.mark.parametrize("refs, outs", [([0], [1, 2, 3, 4]), ([3], [0, 1, 2, 4]),
                                        ([1, 4], [0, 2, 3]), ([2], [4, 0])])
@pytest.mark.parametrize("detrend", ["constant", None])
def test_welch_segments_with_any_channel_order_equal_the_definition(records, refs, outs,
                                                                    detrend):
    n, step = 256, 128
    hann = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)      # periodic, as csd's
    for window, w in (("hann", hann), ("rect", np.ones(n))):
        sp = spectra_of(records, refs, outs, window=window, segment=n, detrend=detrend)
        assert sp.n_averages == 2 * 22 + 16
        assert_close(sp, naive(records, refs, outs, n, step, w, w, detrend))


def test_whole_records_unwindowed_detrended_by_their_0_hz_line_alone(records):
    # Each record one segment, read where it lies (no staging): the mean only moves the
    # 0 Hz line, which the detrend zeroes; every other line is the raw record's.
    block = [records[0]]
    sp = spectra_of(block, [0], [1, 2, 3, 4])
    truth = naive(block, [0], [1, 2, 3, 4], 3000, 3000, np.ones(3000), np.ones(3000), "constant")
    assert_close(sp, truth)
    assert np.all(sp.Gxx[0] == 0) and np.all(sp.Gyx[0] == 0) and np.all(sp.Gyy[0] == 0)
    raw = spectra_of(block, [0], [1, 2, 3, 4], detrend=None)
    np.testing.assert_array_equal(raw.Gyx[1:], sp.Gyx[1:])
    # Undetrended, the 0 Hz line holds the records' sums: (Σx)² scaled, halved at 0 Hz.
    sums = block[0][:, 0].sum(axis=1)
    dc = 2.0 / (FS * 3000 * 2) / 2 * np.sum(sums ** 2)
    assert raw.Gxx[0, 0, 0].real == pytest.approx(dc, rel=1e-12)
    assert dc > 1e3 * np.median(sp.Gxx[1:, 0, 0].real)              # the offset is there


def test_force_and_exponential_windows_are_detrended_at_the_force_baseline(records):
    # The force window keeps 40 samples: the references' offset is their level after it.
    block = [records[0]]
    n, kept, decay = 3000, 40, 0.05
    e = decay ** (np.arange(n) / (n - 1))
    w_ref = np.where(np.arange(n) < kept, 1.0, 0.0) * e
    sp = spectra_of(block, [0], [1, 2], window="force+exponential", force_window=kept / FS,
                    exponential_decay=decay)
    assert_close(sp, naive(block, [0], [1, 2], n, n, w_ref, e, "constant", tail=kept))
    assert sp.decay_rate == pytest.approx(-np.log(decay) * FS / (n - 1), rel=1e-14)


def test_chunks_of_one_segment_and_numpy_without_rfft_out_give_the_same_sums(records,
                                                                            monkeypatch):
    options = dict(window="hann", segment=512)
    whole = spectra_of(records, [3], [0, 1, 2, 4], **options)
    monkeypatch.setattr(spectra, "CHUNK_BYTES", 1)
    # One segment per chunk; with the responses' full matrix 16 (its sum is added to
    # once per chunk), so the 27 segments make 2 chunks there.
    one = spectra_of(records, [3], [0, 1, 2, 4], **options)
    single = spectra_of(records, [3], [0, 1, 2, 4], response_matrix=False, **options)
    assert one.n_averages == whole.n_averages == single.n_averages == 2 * 10 + 7
    n = 512
    truth = naive(records, [3], [0, 1, 2, 4], n, n // 2,
                  0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n),
                  0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n), "constant")
    assert_close(one, truth)
    assert_close(whole, truth)
    assert single.Gyy_matrix is None
    for got, want in zip((single.Gxx, single.Gyx, single.Gyy), truth[:3], strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * np.abs(want).max())
    # NumPy < 2.0 has no rfft(out=): the transform is copied into the buffer instead,
    # the same numbers bit for bit.
    monkeypatch.setattr(spectra, "_RFFT_OUT", False)
    old = spectra_of(records, [3], [0, 1, 2, 4], **options)
    for name in ("Gxx", "Gyx", "Gyy", "Gyy_matrix"):
        np.testing.assert_array_equal(getattr(old, name), getattr(one, name))


def test_binary_exponents_scale_the_sums_exactly(records):
    # Channels scaled by 2**-e as they are staged: every sum is the unscaled one times
    # 2**-(e_i + e_j), bit for bit (a power of two commutes with every rounding).
    e = np.array([3, -2, 5, 0, -7])
    for window, segment in (("rect", None), ("hann", 300)):
        block = [records[0]]
        plain = spectra_of(block, [0], [1, 2, 3, 4], window=window, segment=segment)
        scaled = spectra_of(block, [0], [1, 2, 3, 4], window=window, segment=segment,
                            exponents=e)
        ex, ey = e[[0]], e[1:]
        np.testing.assert_array_equal(scaled.Gxx, np.ldexp(plain.Gxx.real, -2 * ex[0])
                                      + 1j * np.ldexp(plain.Gxx.imag, -2 * ex[0]))
        d = -(ey[:, None] + ex[None, :])
        np.testing.assert_array_equal(scaled.Gyx, np.ldexp(plain.Gyx.real, d)
                                      + 1j * np.ldexp(plain.Gyx.imag, d))
        np.testing.assert_array_equal(scaled.Gyy, np.ldexp(plain.Gyy, -2 * ey))


def test_the_records_are_read_not_copied_or_changed(records):
    # The engine takes segments where they lie; read-only records stay as they were.
    for b in records:
        b.setflags(write=False)
    before = [b.copy() for b in records]
    cross = cross_spectra(records[0][:, :1], records[0][:, 1:], FS, window="hann", segment=256)
    spectra_of(records, [0], [1, 2, 3, 4], window="exponential", segment=400)
    for b, was in zip(records, before, strict=True):
        np.testing.assert_array_equal(b, was)
    assert cross.Gyx.shape == (129, 4, 1)
