"""Figures of test–analysis correlation: the MAC matrix of two sets of modes.

Kept apart from :mod:`specbasis.plots` (which is at its size limit); the same
headless Agg canvas, no pyplot.
"""

from __future__ import annotations

import numpy as np

from ._validate import coordinate_names
from .errors import ShapeError
from .plots import new_figure

__all__ = ["plot_mac"]


def plot_mac(mac, model_labels=None, reference_labels=None, pairs=None, title=None):
    """Heat map of a MAC matrix, pairs outlined.

    Parameters
    ----------
    mac : array_like, shape (n_model, n_reference)
        MAC values in [0, 1] (:func:`specbasis.correlation.mac`); rows are
        the model's modes, columns the reference's.
    model_labels : sequence of str, length n_model, optional
        Tick labels of the rows (e.g. ``"3 (41.2 Hz)"``); default 1..n_model.
    reference_labels : sequence of str, length n_reference, optional
        Tick labels of the columns; default 1..n_reference.
    pairs : array_like of int, shape (n_pairs, 2), optional
        ``(model, reference)`` zero-based indices of paired modes, outlined
        in red (:attr:`specbasis.correlation.ModeCorrelation.pairs`).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure
        One panel; its image array is ``mac``, on a fixed 0–1 grey scale so
        that figures of different models compare. Values are written in the
        cells up to 12 modes a side.

    Raises
    ------
    ShapeError
        ``mac`` not 2-D or empty, labels of the wrong length, or pairs not
        of shape (n_pairs, 2) within the matrix.
    """
    from matplotlib.patches import Rectangle

    A = np.asarray(mac, dtype=float)
    if A.ndim != 2 or A.size == 0:
        raise ShapeError(f"mac: expected a non-empty (n_model, n_reference) matrix, got shape "
                         f"{A.shape}")
    n_model, n_ref = A.shape
    rows = coordinate_names("model_labels", model_labels, n_model)
    cols = coordinate_names("reference_labels", reference_labels, n_ref)
    P = np.zeros((0, 2), dtype=int) if pairs is None else np.asarray(pairs, dtype=int)
    if P.size and (P.ndim != 2 or P.shape[1] != 2 or (P < 0).any()
                   or (P[:, 0] >= n_model).any() or (P[:, 1] >= n_ref).any()):
        raise ShapeError(f"pairs: expected (model, reference) indices within the {n_model} x "
                         f"{n_ref} matrix, got shape {P.shape}")
    w = min(9.0, max(3.6, 0.45 * n_ref + 2.4))
    h = min(9.0, max(3.2, 0.45 * n_model + 1.6))
    fig = new_figure(figsize=(w, h), layout="constrained")
    ax = fig.subplots()
    # Grey, 0 white to 1 black: a MAC is a magnitude, not a signed quantity.
    im = ax.imshow(A, cmap="Greys", vmin=0.0, vmax=1.0, interpolation="nearest", aspect="auto")
    fig.colorbar(im, ax=ax, shrink=0.85, label="MAC")
    for i, j in P.reshape(-1, 2):
        ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="tab:red", lw=1.6))
    if max(n_model, n_ref) <= 12:
        for (i, j), v in np.ndenumerate(A):
            ax.text(j, i, f"{v:.2f}", ha="center", va="center", fontsize=7,
                    color="white" if v > 0.55 else "black")
    if n_ref <= 40:
        ax.set_xticks(np.arange(n_ref), cols, rotation=90 if max(map(len, cols)) > 3 else 0,
                      fontsize=8)
    if n_model <= 40:
        ax.set_yticks(np.arange(n_model), rows, fontsize=8)
    ax.set_xlabel("reference mode")
    ax.set_ylabel("model mode")
    ax.set_title(title or f"MAC ({n_model} model × {n_ref} reference modes)", fontsize=10)
    return fig
