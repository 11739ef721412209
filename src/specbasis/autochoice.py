"""``condense(..., method="auto")``: the method of least band FRF error, for a few times the
cost of running that method alone.

Every method is judged by its band FRF error (:mod:`specbasis.banderror`) against one
:class:`~specbasis.bandreference.BandReference`, built from what the methods share (the
lowest modes, ``K_SS``'s factorisation, Guyan's transformation), on every line. What
would make judging expensive is avoided:

- SEREP, Guyan and IRS are run: with the reference's ingredients they cost a few solves.
- The spectral method and Kidder's are judged first by stand-ins made from the
  reference's modal form — Eq. (32) fitted to its undamped receptance, and Kidder's
  projections from its response at the frequency of exactness — instead of their own
  solves of the full model (a modal sweep, a factorisation of ``Z_SS``). A method is run
  only when its stand-in has the least error, and then judged again by its own model.
- Iterated IRS converges to the SEREP model of the lowest R modes (Friswell, Garvey &
  Penny 1995). When SEREP kept exactly those modes, iterated IRS can only differ from it
  by what its iteration has not converged yet, so it is not run (``skipped_methods``
  says so); otherwise it is run.

The model returned is always the method's own, with its own diagnostics and warnings.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from . import progress
from ._choices import SINGLE_MEASUREMENT_WEIGHTINGS as WEIGHTINGS
from .banderror import BandError, band_frf_error
from .bandreference import BandReference
from .errors import SpecbasisError
from .freefree import NULL_RTOL
from .reductions import LOAD_CASES, REDUCERS, Partition, guyan, spectral_fit

__all__ = ["ORDER", "best_method"]

#: The order in which ``"auto"`` considers the methods (the cheap ones first).
ORDER = ("serep", "guyan", "irs", "iterated-irs", "kidder", "spectral")

# Iterated IRS's limit is SEREP's model only when the R-th and (R+1)-th eigenvalues differ
# (it converges as (lambda_R / lambda_R+1)^k); closer than this, relatively, they are one.
_GAP_RTOL = 1e-6


@dataclass
class _Trial:
    Mr: np.ndarray
    Kr: np.ndarray
    error: BandError
    info: dict | None = None  # None: a stand-in, not the method's own model
    caught: list | None = None


def best_method(part: Partition, ref: BandReference, options: dict, info: dict):
    """The method of least band FRF error: its ``(M_R, K_R, BandError)``.

    ``options`` are the reducers' keyword arguments (``omega`` the band lines). The
    chosen method's diagnostics go into ``info`` with ``method``, ``band_errors`` (every
    method judged; stand-ins for those not chosen), ``skipped_methods`` and
    ``failed_methods``; its warnings are issued again.
    """
    trials: dict[str, _Trial] = {}
    failed: dict[str, str] = {}
    skipped: dict[str, str] = {}

    def run(name: str) -> None:
        local: dict[str, object] = {}
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                Mr, Kr = REDUCERS[name](part, info=local, **options)
            except (SpecbasisError, np.linalg.LinAlgError) as exc:
                trials.pop(name, None)
                failed[name] = str(exc)
                return
        trials[name] = _Trial(Mr, Kr, band_frf_error(ref.H, Mr, Kr, ref.w), local,
                              list(caught))

    each = progress.phase("every method (auto)", total=len(ORDER))
    for k, name in enumerate(ORDER):
        each.update(k, detail=name)
        if name == "iterated-irs" and (why := _dominated(part, trials)) is not None:
            skipped[name] = why
            continue
        standin = _standin(name, part, ref, options, trials) if ref.modal else None
        if standin is None:
            run(name)
        else:
            Mr, Kr = standin
            trials[name] = _Trial(Mr, Kr, band_frf_error(ref.H, Mr, Kr, ref.w))
    while trials:
        best = min(trials, key=lambda k: trials[k].error.overall)
        if trials[best].info is not None:
            break
        progress.phase(f"condensing by {best!r} (its stand-in won)")
        run(best)  # the stand-in won: judge the method's own model
    if not trials:
        raise SpecbasisError(
            "method: 'auto' found no method that condenses this model: "
            + "; ".join(f"{k}: {v}" for k, v in failed.items())
        )
    chosen = trials[best]
    for c in chosen.caught or ():
        warnings.warn(c.message, c.category, stacklevel=3)
    info.update(chosen.info or {})
    info["method"] = best
    info["band_errors"] = {k: float(trials[k].error.overall) for k in ORDER if k in trials}
    if skipped:
        info["skipped_methods"] = skipped
    if failed:
        info["failed_methods"] = failed
    return chosen.Mr, chosen.Kr, chosen.error


def _dominated(part: Partition, trials: dict) -> str | None:
    """Why iterated IRS need not be run (its limit is SEREP's model), or None."""
    serep = trials.get("serep")
    R = part.R
    if serep is None or serep.info is None or R >= part.L:
        return None
    chosen = list(serep.info.get("serep_modes", ()))
    skipped = list(serep.info.get("serep_skipped", ()))
    # Rigid-body motions that vanish at R and couple to nothing there are constrained out
    # of the static solve (AUTOSPC), so the iteration never sees them either: SEREP skipping
    # exactly those still keeps the iteration's limit.
    n_free = 0 if part.free is None else part.free.decoupled.shape[1]
    n = R + len(skipped)
    if sorted(chosen + skipped) != list(range(n)) or len(skipped) != n_free:
        return None
    lam = part.lowest_modes(n + 1)[0]
    rigid = NULL_RTOL * part.lam_ref
    if any(lam[j] > rigid for j in skipped):
        return None
    if lam.size <= n or lam[n] - lam[n - 1] <= _GAP_RTOL * abs(lam[n]):
        return None
    lowest = f"lowest {R} modes" + (" other than the constrained rigid-body motions"
                                    if skipped else "")
    return (f"not run: it converges to SEREP's model of the {lowest} (Friswell, Garvey & "
            "Penny 1995), which SEREP kept, so it can differ from SEREP only by its "
            "unconverged remainder")


def _standin(name: str, part: Partition, ref: BandReference, options: dict, trials: dict):
    """``(M_R, K_R)`` of the method from the reference's modal form, or None to run it."""
    w = options.get("omega")
    if w is None:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if name == "kidder":
                frequency = options.get("frequency")
                if frequency is None:
                    frequency = float(np.median(w))
                return ref.kidder_model(float(frequency))
            if name == "spectral":
                if (options.get("load_cases") not in LOAD_CASES
                        or options.get("weighting") not in WEIGHTINGS):
                    return None  # the method's own checks say what is wrong
                H = ref.receptance(w)
                if not np.isfinite(H).all():
                    return None
                Kr = trials["guyan"].Kr if "guyan" in trials else guyan(part)[1]
                return spectral_fit(part, w, H, Kr, options["load_cases"],
                                    options["weighting"], options.get("noise", 0.0))
    except (SpecbasisError, np.linalg.LinAlgError):
        return None
    return None
