"""Figures of the spectral basis: its functions against frequency (the paper's Fig. 3)
and the Gram–Schmidt residuals behind the dynamical rank.

Re-exported by :mod:`specbasis.plots`; the same headless Agg canvas, no pyplot.
"""

from __future__ import annotations

import numpy as np

from ._validate import coordinate_names
from .errors import ShapeError
from .plots_common import (
    COLORS,
    fit_text,
    frequency_label,
    legend_columns,
    literal_text,
    mark_frequencies,
    new_figure,
    shorten,
    text_chars,
    text_width,
)

__all__ = ["plot_basis", "plot_residuals"]

# Tick labels of the residual chart are cut to this many characters (in the middle).
_TICK_CHARS = 24


def plot_basis(omega, basis, labels=None, natural_frequencies=None, title=None, unit="rad/s",
               load_cases=None):
    """The orthonormal spectral basis functions against frequency (cf. Fig. 3).

    One panel per row of ``basis.phi``, titled with its residual and verdict:
    dynamical (``basis.dynamical``) or at the noise level (grey title). A
    basis function can live in one load case alone (a mode only the second
    shaker excites), so with several load cases each is drawn where it is seen:

    - one load case: magnitude, real and imaginary part, in colour when
      dynamical, grey at the noise level;
    - 2 to 6 load cases: the magnitude in every load case, one colour per
      load case (legend below the panels), faint at the noise level;
    - more: magnitude, real and imaginary part in the function's strongest
      load case (the title names it: "strongest of 8: ...").

    With several load cases every title names the strongest load case and its
    share of the function's energy (``Σ_f |φ_i|²`` over its lines; the shares
    of a function sum to 1).

    Parameters
    ----------
    omega : ndarray, shape (n_freq,)
        Frequency of the lines of one load case, in ``unit``.
    basis : SpectralBasis
        Its ``phi`` (R, N) has ``N = n_load_cases × n_freq`` columns in load
        case blocks, the layout of :meth:`ResponseData.from_frf`.
    labels : sequence of str, length R, optional
        Coordinate names (the row of X each basis function starts from).
    natural_frequencies : ndarray, optional
        Drawn as dashed vertical lines where they fall in the band.
    title : str, optional
    unit : str
        Unit of ``omega``, for the axis label (only drawn).
    load_cases : sequence of str, length n_load_cases, optional
        Names of the load cases (the references); default "load case 1", ...

    Returns
    -------
    matplotlib.figure.Figure
        One visible axes per basis function, in order; its first line is the
        magnitude in the first load case drawn (the strongest beyond 6).

    Raises
    ------
    ShapeError
        ``phi``'s columns not a whole number of load cases of ``omega``'s
        lines, or ``labels`` / ``load_cases`` of the wrong length.
    """
    omega = np.asarray(omega, dtype=float)
    phi = np.asarray(basis.phi)
    R, N = phi.shape
    n_freq = omega.size
    if n_freq == 0 or N % n_freq:
        raise ShapeError(f"basis: its phi has {N} columns, not load cases of the {n_freq} "
                         "lines of omega (expected a multiple of omega.size)")
    n_lc = N // n_freq
    names = coordinate_names("labels", labels, R) if labels is not None else None
    cases = (coordinate_names("load_cases", load_cases, n_lc) if load_cases is not None
             else [f"load case {j + 1}" for j in range(n_lc)])
    blocks = phi.reshape(R, n_lc, n_freq)
    energy = (blocks.real**2 + blocks.imag**2).sum(axis=2)
    share = energy / np.maximum(energy.sum(axis=1, keepdims=True), np.finfo(float).tiny)
    strongest = share.argmax(axis=1)
    per_case = 1 < n_lc <= len(COLORS)
    ncols = 1 if R == 1 else 2 if R <= 8 else 3
    nrows = -(-R // ncols)
    width = 9.0 if ncols < 3 else 12.0
    fontsize = 9 if ncols < 3 else 8
    fig = new_figure(figsize=(width, (1.9 if ncols < 3 else 1.7) * nrows + 1.2),
                     layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, sharex=True, squeeze=False)).ravel()
    for i, ax in enumerate(axes):
        if i >= R:
            ax.set_visible(False)
            continue
        dyn = bool(_sequential(basis)[i])
        j0 = int(strongest[i])
        if per_case:
            for j in range(n_lc):
                ax.plot(omega, np.abs(blocks[i, j]), color=COLORS[j],
                        lw=1.4 if j == j0 else 0.9, alpha=1.0 if dyn else 0.55)
        else:
            f = blocks[i, j0]
            color = "tab:blue" if dyn else "0.55"
            ax.plot(omega, np.abs(f), color=color, lw=1.4, label="|φ|")
            ax.plot(omega, f.real, color=color, lw=0.7, ls="--", alpha=0.8, label="Re φ")
            ax.plot(omega, f.imag, color=color, lw=0.7, ls=":", alpha=0.8, label="Im φ")
            if i == 0:
                ax.legend(fontsize=7, loc="upper right")
        mark_frequencies(ax, natural_frequencies, omega[0], omega[-1])
        verdict = "dynamical" if dyn else "noise level"
        where = None
        if n_lc > 1:
            where = (f"{share[i, j0]:.0%} in {{}}" if per_case else
                     f"strongest of {n_lc}: {{}} ({share[i, j0]:.0%})")
        ax.set_title(_panel_title(i, names[i] if names is not None else None,
                                  f"{verdict}, residual {basis.residuals[i]:.3g}", where,
                                  cases[j0], width / ncols - 0.3, fontsize),
                     fontsize=fontsize, color="black" if dyn else "0.4")
        ax.grid(True, alpha=0.3)
    # The lowest visible panel of each column carries the axis: with an odd R
    # the bottom-right panel is hidden and sharex has hidden the labels above it.
    for col in range(min(ncols, R)):
        lowest = axes[max(i for i in range(col, R, ncols))]
        lowest.xaxis.set_tick_params(labelbottom=True)
        lowest.set_xlabel(frequency_label(unit))
    if per_case:
        from matplotlib.lines import Line2D

        entries = [f"|φ| in {shorten(c, 32)}" for c in cases]
        handles = [Line2D([], [], color=COLORS[j], lw=1.4) for j in range(n_lc)]
        fig.legend(handles, entries, loc="outside lower center", fontsize=8, frameon=False,
                   ncol=legend_columns(entries, width - 0.4, 8))
    heading = title or (
        f"Orthonormal spectral basis: dynamical rank {basis.rank} of {R}"
        + (f" (joint test); the paper's test: {int(np.count_nonzero(_sequential(basis)))}"
           if getattr(basis, "joint", None) is not None else "")
        + f" (threshold {basis.threshold:.3g} = 3 × noise {basis.noise:.3g})"
    )
    fig.suptitle(fit_text(heading, width - 0.3, 10), fontsize=10)
    return literal_text(fig)


def _panel_title(i, label, verdict, where, case, width, fontsize) -> str:
    """``basis i (label): verdict[; where]`` in one line, else in two, names cut to fit.

    ``where`` is a format string for the (strongest) load case ``case``.
    """
    chars = text_chars(width, fontsize, f"{label or ''}{verdict}{case}")
    name = f" ({label})" if label is not None else ""
    one = f"basis {i + 1}{name}: {verdict}" + (f"; {where.format(case)}" if where else "")
    if len(one) <= chars:
        return one
    first = f"basis {i + 1}" + (f": {shorten(label, chars - 11)}" if label is not None else "")
    second = verdict
    if where:
        room = chars - len(verdict) - len(where.format("")) - 2
        second += "; " + where.format(shorten(case, max(12, room)))
    return f"{first}\n{second}"


def plot_residuals(basis, labels=None, title=None):
    """Bar chart of the Gram–Schmidt residuals that decide the dynamical rank.

    One bar per basis function, in coordinate order: coloured when the
    function is dynamical (residual above ``basis.threshold``), grey when it
    is at the noise level; the threshold is drawn as a labelled horizontal
    line. The y axis is logarithmic.

    Parameters
    ----------
    basis : SpectralBasis
        Uses ``residuals`` (R,), ``dynamical`` (R,), ``threshold``,
        ``noise`` and ``rank``.
    labels : sequence of str, length R, optional
        Coordinate names (the row of X each basis function starts from);
        default 1..R. Longer than 24 characters they are cut in the middle.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One axes; its bar heights are the residuals (dimensionless, 0–1),
        except that a residual of exactly 0 (a row that is a combination of
        earlier rows) is drawn at a floor a decade below the smallest
        positive value, since a log axis cannot show 0.
    """
    residuals = np.asarray(basis.residuals, dtype=float)
    dynamical = np.asarray(_sequential(basis), dtype=bool)
    R = residuals.size
    names = [shorten(s, _TICK_CHARS) for s in coordinate_names("labels", labels, R)]
    threshold = float(basis.threshold)
    positive = residuals[residuals > 0]
    floor = 0.1 * min(positive.min() if positive.size else threshold, threshold)
    heights = np.maximum(residuals, floor)
    long_names = max(map(len, names)) > 3
    # Rotated names need their length below the axes (8 pt text).
    below = text_width(max(names, key=len), 8) * 0.71 if long_names else 0.0
    width = min(14.0, max(6.5, 0.45 * R + 2.5))
    fig = new_figure(figsize=(width, 4.3 + below), layout="constrained")
    ax = fig.subplots()
    x = np.arange(1, R + 1)
    colors = np.where(dynamical, "tab:blue", "0.65")
    ax.bar(x, heights, color=colors, edgecolor="0.25", linewidth=0.5)
    ax.set_yscale("log")
    ax.set_axisbelow(True)  # grid lines behind the bars
    ax.axhline(threshold, color="tab:red", ls="--", lw=1.0,
               label=f"threshold {threshold:.3g} (dynamical above)")
    own = np.asarray(getattr(basis, "thresholds", np.full(R, threshold)), dtype=float)
    if not np.allclose(own, threshold, rtol=1e-9, atol=0):
        # Coordinates with noise-only FRFs (or measured noise) have their own threshold.
        ax.scatter(x, own, marker="_", s=300, color="tab:red", zorder=3,
                   label="threshold of the coordinate")
    ax.set_ylim(floor / 2, max(1.0, heights.max()) * 1.6)
    # Every tick labelled up to 40 bars; beyond, every step-th so they stay legible.
    step = -(-R // 40)
    ax.set_xticks(x[::step], names[::step], rotation=45 if long_names else 0,
                  ha="right" if long_names else "center", rotation_mode="anchor",
                  fontsize=8)
    ax.set_xlim(0.4, R + 0.6)
    ax.set_xlabel("coordinate (row of X the basis function starts from)")
    ax.set_ylabel("Gram–Schmidt residual |A_ii| / ||x_i||")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    from matplotlib.patches import Patch

    handles = [Patch(color="tab:blue", label="dynamical"), Patch(color="0.65", label="noise level"),
               *ax.get_legend_handles_labels()[0]]
    entries = [h.get_label() for h in handles]
    # Below the axes, where it covers no bar and no title, in as few rows as fit.
    fig.legend(handles=handles, fontsize=8, loc="outside lower center", frameon=False,
               ncol=legend_columns(entries, width - 0.4, 8))
    estimated = " (estimated)" if getattr(basis, "noise_estimated", False) else ""
    heading = (title or f"Gram–Schmidt residuals: sequential rank "
               f"{int(np.count_nonzero(dynamical))} of {R}{_joint_note(basis)}, "
               f"noise {basis.noise:.3g}{estimated}")
    # Centred on the axes, which start after the y labels (about 0.9 in) and the
    # first rotated name.
    ax.set_title(fit_text(heading, width - 1.1 - below, 9), fontsize=9)
    return literal_text(fig)


def _sequential(basis):
    """Which basis functions the paper's test calls dynamical: what the residuals show
    (``basis.dynamical`` of a basis formed with ``method="joint"`` marks kept coordinates)."""
    return getattr(basis, "sequential_dynamical", basis.dynamical)


def _joint_note(basis) -> str:
    """The joint test's rank beside, when it set ``basis.rank``."""
    if getattr(basis, "joint", None) is None:
        return ""
    return f" (joint test: {basis.rank})"

