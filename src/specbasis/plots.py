"""Figures: FRFs (the paper's Fig. 2) and spectral basis functions (Fig. 3).

Uses matplotlib's object API with the Agg canvas, never pyplot, so it works
headless and importing specbasis does not import matplotlib.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._atomic import atomic_path

__all__ = ["plot_basis", "plot_frfs", "save_figure"]

_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _figure(**kwargs):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _mark_frequencies(ax, natural_frequencies, lo, hi):
    for wn in natural_frequencies if natural_frequencies is not None else ():
        if lo <= wn <= hi:
            ax.axvline(wn, color="0.6", lw=0.8, ls="--", zorder=0)


def plot_frfs(omega, Y, labels, natural_frequencies=None, title=None, quantity="receptance"):
    """Magnitude (log scale) and phase of FRFs against frequency (cf. Fig. 2).

    Parameters
    ----------
    omega : ndarray, shape (n_freq,)
        Angular frequency, rad/s.
    Y : ndarray, complex, shape (n_frf, n_freq)
        One FRF per row.
    labels : sequence of str, length n_frf
    natural_frequencies : ndarray, optional
        Drawn as dashed vertical lines where they fall in the band.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure(figsize=(8, 6.5), layout="constrained")
    ax_mag, ax_ph = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    for k, (row, label) in enumerate(zip(Y, labels, strict=True)):
        color = _COLORS[k % len(_COLORS)]
        ax_mag.semilogy(omega, np.abs(row), color=color, lw=1.2, label=label)
        ax_ph.plot(omega, np.degrees(np.angle(row)), ".", color=color, ms=2.5)
    for ax in (ax_mag, ax_ph):
        _mark_frequencies(ax, natural_frequencies, omega[0], omega[-1])
        ax.grid(True, which="both", alpha=0.3)
    ax_mag.set_ylabel(f"|{quantity}|")
    ax_mag.legend(ncol=3, fontsize=8)
    ax_ph.set_ylabel("phase (deg)")
    ax_ph.set_yticks([-180, -90, 0, 90, 180])
    ax_ph.set_xlabel("ω (rad/s)")
    ax_mag.set_title(title or "Frequency response functions")
    return fig


def plot_basis(omega, basis, labels=None, natural_frequencies=None, title=None):
    """The orthonormal spectral basis functions against frequency (cf. Fig. 3).

    One panel per row of ``basis.phi``: magnitude, real and imaginary part.
    Dynamical basis functions (``basis.dynamical``) are drawn in colour, the
    ones at the noise level in grey, each titled with its residual.

    Parameters
    ----------
    omega : ndarray, shape (N,)
        Frequency of each column of the basis, rad/s (one load case).
    basis : SpectralBasis
    labels : sequence of str, optional
        Coordinate names (the row of X each basis function starts from).

    Returns
    -------
    matplotlib.figure.Figure
    """
    phi = basis.phi
    R = phi.shape[0]
    ncols = 2 if R > 1 else 1
    nrows = -(-R // ncols)
    fig = _figure(figsize=(9, 1.9 * nrows + 1.0), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, squeeze=False)).ravel()
    for i, ax in enumerate(axes):
        if i >= R:
            ax.set_visible(False)
            continue
        dyn = bool(basis.dynamical[i])
        color = "tab:blue" if dyn else "0.55"
        ax.plot(omega, np.abs(phi[i]), color=color, lw=1.4, label="|φ|")
        ax.plot(omega, phi[i].real, color=color, lw=0.7, ls="--", alpha=0.8, label="Re φ")
        ax.plot(omega, phi[i].imag, color=color, lw=0.7, ls=":", alpha=0.8, label="Im φ")
        _mark_frequencies(ax, natural_frequencies, omega[0], omega[-1])
        name = f" ({labels[i]})" if labels is not None else ""
        verdict = "dynamical" if dyn else "noise level"
        ax.set_title(
            f"basis {i + 1}{name}: {verdict}, residual {basis.residuals[i]:.3g}",
            fontsize=9,
            color="black" if dyn else "0.4",
        )
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="upper right")
    for ax in axes[-ncols:]:
        ax.set_xlabel("ω (rad/s)")
    fig.suptitle(
        title
        or (
            f"Orthonormal spectral basis: dynamical rank {basis.rank} of {R} "
            f"(threshold {basis.threshold:.3g} = 3 × noise {basis.noise:.3g})"
        ),
        fontsize=10,
    )
    return fig


def save_figure(fig, path, dpi: int = 130) -> Path:
    """Save ``fig`` to ``path`` atomically (format from the extension)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    return path
