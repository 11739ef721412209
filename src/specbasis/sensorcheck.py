"""Responses whose labels look swapped, or whose sign looks flipped, from the data's mode shapes.

A labelled model is matched to the FRF responses by label; two sensors whose
labels were exchanged (or one mounted the other way round) leave the data sound
and the model wrong at those coordinates. The FRFs show the structure's mode
shapes at the sensors: near a resonance the response is dominated by that mode,
so the dominant left singular vectors of the responses at the lines around it
are its shape (with close modes, the subspace of the few modes near it). The
model's undamped modes at the same coordinates should match them:
:func:`sensor_suspicion` compares the two with the MAC (for a group of close modes,
the mean squared cosine of the principal angles between the subspaces, which is
the MAC for one mode) and finds the exchange of two responses, or the negation of
one, that raises it most.

Every exchange is scored at once: exchanging rows ``i`` and ``j`` of the measured
shapes ``Ψ`` is a rank-one change of ``Uᴴ Ψ`` (``U`` the model's shapes, orthonormal),
so its effect on ``‖Uᴴ Ψ‖²`` is a sum of entries of three ``R × R`` matrices
(``U Uᴴ``, ``Ψ Ψᴴ`` and ``Ψ (Uᴴ Ψ)ᴴ Uᴴ``) — no ``R²`` MACs are formed.

A finding is named when the exchange (or negation) raises the mean MAC by a clear
margin, removes most of the misfit of the responses concerned, and those responses
stood out from the others before (their misfit an order of magnitude above the
others'), so that noise and the smooth misfit of a slightly wrong model, spread over
every response, are not taken for a mistake. With fewer than two of the model's
modes in the band nothing is judged.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .suspects import Suspect

__all__ = ["MIN_MAC_RISE", "sensor_suspicion"]

#: The rise of the mean MAC (over the modes in the band) below which an exchange is not
#: named: a slip of two sensors of ordinary amplitude among R lowers it by about 4 / R.
MIN_MAC_RISE = 0.005

# Modes within this relative distance of each other form one group (their shapes mix).
_GROUP = 0.03
# Half-width (relative) of the window around a group in which its peak is sought.
_WINDOW = 0.06
# The model's modes within this relative distance of a group explain its responses.
_WIDE = 0.1
# The responses concerned must have had this many times the others' median misfit.
_OUTLIER = 10.0
# ... and the finding must remove at least this fraction of their misfit.
_EXPLAINED = 0.5
# Findings sought one after another (several swaps).
_ROUNDS = 4
# Other passing findings within this fraction of the best one's gain are alternatives
# (the mirror-image pair of a symmetric structure gains exactly as much, up to noise);
# at most _ALTERNATIVES of them, the fit that confirms the finding choosing.
_TIE = 0.2
_ALTERNATIVES = 3


def _groups(wn: np.ndarray) -> list[np.ndarray]:
    """Indices into ``wn`` (ascending) of runs of modes closer than :data:`_GROUP`."""
    if wn.size == 0:
        return []
    cut = np.flatnonzero(wn[1:] > wn[:-1] * (1 + _GROUP)) + 1
    return np.split(np.arange(wn.size), cut)


def _measured_subspaces(X, omega, wn, groups):
    """Per group: (model mode indices, lines used) where the FRFs peak near the modes."""
    # |X|² summed per line on the real and imaginary views: no copy of X.
    re, im = X.real, X.imag
    power = np.einsum("lrn,lrn->l", re, re) + np.einsum("lrn,lrn->l", im, im)
    out = []
    for g, idx in enumerate(groups):
        lo = wn[idx[0]] * (1 - _WINDOW)
        hi = wn[idx[-1]] * (1 + _WINDOW)
        if g > 0:  # not beyond half-way to the neighbouring groups
            lo = max(lo, (wn[groups[g - 1][-1]] + wn[idx[0]]) / 2)
        if g + 1 < len(groups):
            hi = min(hi, (wn[idx[-1]] + wn[groups[g + 1][0]]) / 2)
        lines = []
        for k in idx:
            a = max(lo, wn[k] * (1 - _WINDOW / 2))
            b = min(hi, wn[k] * (1 + _WINDOW / 2))
            inside = np.flatnonzero((omega >= a) & (omega <= b))
            if inside.size < 3:
                continue
            top = inside[np.argmax(power[inside])]
            if top in (inside[0], inside[-1]) and top not in (0, omega.size - 1):
                continue  # no resonance in the window: a neighbour's flank
            lines += [top - 1, top, top + 1]
        lines = np.unique(np.clip(lines, 0, omega.size - 1))
        if lines.size:
            out.append((idx, lines))
    return out


def _orthonormal(A: np.ndarray, p: int) -> np.ndarray:
    """The ``p`` dominant left singular vectors of ``A`` (R, c)."""
    u, _, _ = np.linalg.svd(A, full_matrices=False)
    return u[:, :p]


class _Comparison:
    """The model's and the measured subspaces of each group, and what changes them."""

    def __init__(self, U: list, Psi: list):
        self.U, self.Psi = U, Psi

    def scores(self) -> np.ndarray:
        return np.array([np.linalg.norm(u.conj().T @ s) ** 2
                         for u, s in zip(self.U, self.Psi, strict=True)])

    def residuals(self) -> np.ndarray:
        """Misfit of each response, summed over the groups (shape (R,))."""
        rho = 0.0
        for u, s in zip(self.U, self.Psi, strict=True):
            rho = rho + np.sum(np.abs(s - u @ (u.conj().T @ s)) ** 2, axis=1)
        return np.asarray(rho)

    def gains(self):
        """Rise of the summed score by exchanging rows (R, R), by negating one (R,)."""
        R = self.Psi[0].shape[0]
        swap = np.zeros((R, R))
        flip = np.zeros(R)
        for u, s in zip(self.U, self.Psi, strict=True):
            A = u.conj().T @ s
            G = u @ u.conj().T
            Q = s @ s.conj().T
            B = s @ A.conj().T @ u.conj().T
            g, q, b = np.diag(G).real, np.diag(Q).real, np.diag(B)
            du = g[:, None] + g[None, :] - 2 * G.real
            dv = q[:, None] + q[None, :] - 2 * Q.real
            cross = B.T - b[None, :] - b[:, None] + B  # (i, j): B_ji - B_jj - B_ii + B_ij
            swap += 2 * cross.real + du * dv
            flip += 4 * g * q - 4 * b.real
        np.fill_diagonal(swap, -np.inf)
        return swap, flip

    def apply(self, rows: tuple, flip: bool) -> _Comparison:
        if flip:
            (i,) = rows
            sign = np.ones(self.Psi[0].shape[0])
            sign[i] = -1.0
            return _Comparison(self.U, [s * sign[:, None] for s in self.Psi])
        i, j = rows
        perm = np.arange(self.Psi[0].shape[0])
        perm[[i, j]] = perm[[j, i]]
        return _Comparison(self.U, [s[perm] for s in self.Psi])


def sensor_suspicion(X, omega, natural_frequencies, shapes, *, labels=None) -> list[Suspect]:
    """Responses that look exchanged, or negated, against a model's mode shapes.

    Parameters
    ----------
    X : numpy.ndarray, complex, shape (L, R, n)
        The responses at each line for each load case (an FRF matrix ``H`` with the
        references as load cases), any kind (receptance, mobility, accelerance:
        the shapes are the same).
    omega : numpy.ndarray, shape (L,)
        The lines, rad/s, ascending.
    natural_frequencies : numpy.ndarray, shape (m,)
        The model's undamped natural frequencies, rad/s.
    shapes : numpy.ndarray, shape (R, m)
        The model's mode shapes at the responses' coordinates, in the order of
        ``X``'s rows (any scaling).
    labels : sequence of str, length R, optional
        The responses' labels, for the messages (default: zero-based row numbers).

    Returns
    -------
    list of Suspect
        ``check="sensors"``, ``reading`` ``"swap-responses"`` (``coordinates`` the
        two rows) or ``"flip-response"`` (one row), in the order found (each one
        after correcting the ones before), each with the findings the shapes
        support as well as its ``alternatives``; not decisive (the identification
        confirms them with a fit, which also picks among the alternatives). Empty
        when nothing stands out, or when fewer than two of the model's modes lie in
        the band (nothing can be judged).

    Notes
    -----
    Per group ``g`` of close modes (within 3 %), ``U_g`` (R, p) is an orthonormal
    basis of the model's shapes and ``Ψ_g`` the ``p`` dominant left singular vectors
    of the responses at the lines where the FRFs peak near them; the score
    ``s_g = ‖U_gᴴ Ψ_g‖²_F / p`` is the MAC for one mode. A finding must raise the
    mean score by :data:`MIN_MAC_RISE` at least, remove half the misfit
    ``Σ_g ‖(Ψ_g - U_g U_gᴴ Ψ_g)_r‖² / p`` of the responses concerned, and those must
    have had ten times the median misfit of the others.
    """
    X = np.asarray(X)
    omega = np.asarray(omega, dtype=float)
    L, R, _ = X.shape
    wn = np.asarray(natural_frequencies, dtype=float)
    phi = np.asarray(shapes)
    inband = np.flatnonzero((wn > omega[0]) & (wn < omega[-1]))
    if R < 3 or inband.size < 2:
        return []
    order = inband[np.argsort(wn[inband])]
    U, Psi, modes = [], [], []
    for idx, lines in _measured_subspaces(X, omega, wn[order], _groups(wn[order])):
        # The model's modes near the group too: off their own peak, the responses are
        # still mostly theirs (a neighbour's flank, a mode the forces hardly excite).
        lo, hi = wn[order[idx[0]]] / (1 + _WIDE), wn[order[idx[-1]]] * (1 + _WIDE)
        near = np.flatnonzero((wn >= lo) & (wn <= hi))
        Y = np.moveaxis(X[lines], 0, 1).reshape(R, -1)
        size = np.linalg.norm(Y)
        if near.size >= R - 1 or size == 0 or not np.any(phi[:, near]):
            continue  # the subspace is (nearly) everything: no evidence
        U.append(_orthonormal(phi[:, near], near.size))
        Psi.append(Y / size)
        modes.append(order[idx])
    if len(U) < 2:
        return []
    names = [f"{r}" for r in range(R)] if labels is None else [str(s) for s in labels]
    comp = _Comparison(U, Psi)
    found = []
    for _ in range(_ROUNDS):
        findings = _best(comp, len(U))
        if not findings:
            break
        named = [_suspect(rows, flip, comp.scores(), comp.apply(rows, flip).scores(), modes,
                          names) for rows, flip in findings]
        first = named[0]
        if len(named) > 1:
            # Say so from the start: the confirming fit may name one of the others.
            shown = "; ".join(_what(s, names) for s in named[1:])
            first = dataclasses.replace(first, message=f"{first.message} (or, as well "
                                        f"supported by the mode shapes: {shown})")
        found.append(dataclasses.replace(first, alternatives=tuple(named[1:])))
        comp = comp.apply(*findings[0])
    return found


def _best(comp: _Comparison, n_groups: int) -> list:
    """The exchanges or negations that pass the tests (see module notes): the one of most
    gain first, then those within :data:`_TIE` of it; empty when none passes."""
    swap, flip = comp.gains()
    rho = comp.residuals()
    R = flip.size
    upper = np.triu_indices(R, 1)
    gains = swap[upper]
    top = np.argsort(gains)[::-1][:4 * (_ALTERNATIVES + 1)]
    candidates: list[tuple[tuple[int, ...], bool, float]] = [
        ((int(upper[0][t]), int(upper[1][t])), False, float(gains[t])) for t in top]
    candidates += [((int(k),), True, float(flip[k]))
                   for k in np.argsort(flip)[::-1][:_ALTERNATIVES + 1]]
    candidates.sort(key=lambda c: -c[2])
    passing: list = []
    for rows, is_flip, gain in candidates:
        if passing and (gain < (1 - _TIE) * passing[0][2] or len(passing) > _ALTERNATIVES):
            break
        others = np.delete(rho, list(rows))
        typical = float(np.median(others)) if others.size else 0.0
        concerned = float(rho[list(rows)].sum())
        # Most of the misfit of every response, or of those concerned when they stand
        # out (among many responses, a slip of two is a small part of the whole misfit).
        explains_all = gain >= _EXPLAINED * float(rho.sum())
        stands_out = gain >= _EXPLAINED * concerned and \
            min(rho[list(rows)]) >= _OUTLIER * typical
        if gain < MIN_MAC_RISE * n_groups or not (explains_all or stands_out):
            continue
        # Once corrected, the responses concerned look like the others.
        rho_after = comp.apply(rows, is_flip).residuals()
        if max(rho_after[list(rows)]) > _OUTLIER * max(typical, 1e-9 * n_groups):
            continue
        passing.append((rows, is_flip, gain))
    return [(rows, is_flip) for rows, is_flip, _ in passing]


def _suspect(rows, flip, before, after, modes, names) -> Suspect:
    changed = np.flatnonzero(after - before > 0.01 * max(1.0, float(np.max(after))) - 1e-12)
    if changed.size == 0:
        changed = np.arange(before.size)
    numbers = sorted(int(m) + 1 for g in changed for m in modes[g])
    shown = _ranges(numbers)
    b, a = float(before[changed].mean()), float(after[changed].mean())
    what = (f"the MAC of the model's mode{'s' if len(numbers) > 1 else ''} {shown} with the "
            f"shapes the FRFs show rises from {b:.3g} to {a:.3g} when")
    if flip:
        (i,) = rows
        return Suspect(
            "sensors",
            f"response {names[i]!r} looks to have the wrong sign (a sensor mounted the "
            f"other way round?): {what} it is negated",
            f"negate response {names[i]!r} (row {i})", "flip-response", (i,))
    i, j = rows
    return Suspect(
        "sensors",
        f"responses {names[i]!r} and {names[j]!r} look swapped: {what} they are exchanged",
        f"exchange the labels of responses {names[i]!r} and {names[j]!r} (rows {i} and {j})",
        "swap-responses", (i, j))


def _what(s: Suspect, names) -> str:
    """A finding in a few words: ``"'2:+Z' and '4:+Z' swapped"``, ``"'3:+Z' negated"``."""
    if s.reading == "swap-responses":
        i, j = s.coordinates
        return f"{names[i]!r} and {names[j]!r} swapped"
    return f"{names[s.coordinates[0]]!r} negated"


def _ranges(numbers: list[int]) -> str:
    """``[1, 2, 3, 5]`` -> ``"1-3, 5"``."""
    parts, start = [], None
    for k, n in enumerate(numbers):
        if start is None:
            start = n
        if k + 1 == len(numbers) or numbers[k + 1] != n + 1:
            parts.append(f"{start}" if start == n else f"{start}-{n}")
            start = None
    return ", ".join(parts)
