"""Inputs that look like a mistake stop a command: exit code 3, nothing written.

A suspicion is decisive (:attr:`specbasis.suspects.Suspect.decisive`) when the data
fit far better under the corrected reading of the input (Hz for rad/s, accelerance
for receptance, ``M`` and ``K`` exchanged, two sensor labels swapped): the result
would answer the wrong question. The command then writes nothing, says what to
change in command-line terms and exits with :data:`EXIT_SUSPECT`; ``--force`` writes
anyway (the warning is still printed). Suspicions that are not decisive (a given
``M`` not positive definite, with no better reading) only warn.
"""

from __future__ import annotations

#: Exit code of a command stopped by an input that looks like a mistake.
EXIT_SUSPECT = 3

FORCE_HELP = ("write the outputs even when an input looks like a mistake that the data "
              "confirm (without it the command stops with exit code 3 and writes nothing)")

_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}
_KIND = {p: k for k, p in _POWER.items()}


class MistakeStop(Exception):
    """A command stopped by a decisive suspicion; :func:`specbasis.cli.main.main` exits 3."""


def add_force_option(parser) -> None:
    """``--force``: write even when a decisive suspicion would stop the command."""
    parser.add_argument("--force", action="store_true", help=FORCE_HELP)


def _quoted(labels, rows) -> list[str]:
    return [repr(str(labels[r])) if labels is not None else str(r) for r in rows]


def fix_in_cli_terms(suspect, labels=None, file_kind: str = "receptance",
                     file_frequency: str = "rad/s") -> str:
    """What to change on the command line (or in the files) for a suspicion.

    Parameters
    ----------
    suspect : Suspect
    labels : sequence of str, optional
        The FRF responses, to name the sensors of ``"sensors"`` suspicions.
    file_kind : str
        What the FRF file was read as (its kind or ``--file-kind``).
    file_frequency : {"rad/s", "hz"}
        The unit its frequency axis was read in (its format's or ``--file-frequency``).
    """
    reading = suspect.reading
    if reading == "hz":
        if file_frequency == "rad/s":
            return ("the FRF file's frequencies look like Hz, read as rad/s: give "
                    "--file-frequency hz (or store rad/s: an .npz's 'omega' is rad/s)")
        return ("the FRF file's frequencies, read in Hz, look 2π too low: check the file's "
                "frequency axis and the units of the matrices")
    if reading == "2pi-too-high":
        if file_frequency == "hz":
            return ("the FRF file's frequencies look like rad/s, read as Hz: give "
                    "--file-frequency rad/s")
        return "the FRF file's frequencies look 2π too high: divide them by 2π"
    if reading in ("mobility", "accelerance"):
        power = _POWER.get(file_kind, 0) + _POWER[reading]
        if power in _KIND:
            return (f"the FRFs look like {_KIND[power]}, not {file_kind}: give "
                    f"--file-kind {_KIND[power]}")
        return (f"the FRFs read as {file_kind} look {_POWER[reading]} power(s) of iω too "
                "high: check the file's kind (--file-kind)")
    if reading is not None and reading.startswith("kind-"):
        kind = reading.removeprefix("kind-")
        return f"the FRFs look like {kind}, not {file_kind}: give --file-kind {kind}"
    if reading == "swap-mk":
        return "M and K look swapped: exchange the files of --mass and --stiffness"
    if reading == "swap-responses":
        a, b = _quoted(labels, suspect.coordinates)
        return (f"the responses {a} and {b} look swapped: exchange their labels in the FRF "
                "file (or the sensors' cables)")
    if reading == "flip-response":
        (a,) = _quoted(labels, suspect.coordinates)
        return (f"the response {a} looks to have the wrong sign: label it in the opposite "
                "direction (e.g. ':-Z' for ':+Z'; its FRFs are then negated on reading)")
    return suspect.correction or suspect.message


def stop_if_mistaken(args, out, suspects, *, labels=None, file_kind="receptance",
                     file_frequency="rad/s", payload=None) -> None:
    """Stop the command (:class:`MistakeStop`) on a decisive suspicion, unless ``--force``.

    Parameters
    ----------
    args : argparse.Namespace
        With ``force`` and ``command``.
    out : Output
        Where the note goes under ``--force``, and the JSON under ``--json``.
    suspects : sequence of Suspect
    labels : sequence of str, optional
        The FRF responses.
    file_kind : str
        What the FRF file was read as.
    file_frequency : {"rad/s", "hz"}
        The unit its frequency axis was read in.
    payload : dict, optional
        What ``--json`` prints when the command stops (``stopped``, ``exit_code``
        and ``suspects`` are added).

    Raises
    ------
    MistakeStop
        With the fixes in command-line terms.
    """
    decisive = [s for s in suspects if s.decisive]
    if not decisive:
        return
    fixes = list(dict.fromkeys(fix_in_cli_terms(s, labels, file_kind, file_frequency)
                               for s in decisive))
    evidence = "; ".join(
        f"FRF misfit {s.misfit_given:.3g} as given, {s.misfit_corrected:.3g} corrected"
        for s in decisive[:1])
    if getattr(args, "force", False):
        out.note(f"SuspectInput: --force: written although {'; '.join(fixes)} ({evidence})")
        return
    result = dict(payload or {})
    result.update(stopped=True, exit_code=EXIT_SUSPECT,
                  suspects=[s.to_dict() for s in suspects], fixes=fixes,
                  warnings=list(out.warnings))
    out.result(result)
    raise MistakeStop(f"an input looks mistaken, so nothing was written: {'; '.join(fixes)} "
                      f"({evidence}). Fix the input, or give --force to write the results "
                      "anyway")
