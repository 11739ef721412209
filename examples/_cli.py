"""Run the specbasis command line in-process, as a user would type it, and keep what it says.

Shared by the worked examples in this folder; not part of the specbasis package.
"""

from __future__ import annotations

import contextlib
import io
import json
import shlex
import sys
import warnings
from pathlib import Path

from specbasis.cli import main as specbasis_main


class CommandFailed(RuntimeError):
    """A specbasis command exited with a non-zero code."""


def shell_line(args) -> str:
    """The command as it would be typed in a shell."""
    return "specbasis " + shlex.join(str(a) for a in args)


def run(args, *, cwd=None, echo: bool = True) -> dict | str:
    """Run ``specbasis ARGS`` through :func:`specbasis.cli.main`, in folder ``cwd``.

    ``cwd`` (default: the current folder) is where the command runs: its relative file
    names are read there, as a shell in that folder would. The command is printed
    first (``$ specbasis ...``). Its standard output is
    captured: parsed as JSON when ``--json`` is among the arguments, returned as
    text otherwise. Warnings and the standard error pass through to the
    terminal, one line each, as the installed command would show them.

    Raises
    ------
    CommandFailed
        The command exited with a non-zero code (its output is in the message).
    """
    args = [str(a) for a in args]
    if echo:
        print(f"$ {shell_line(args)}", flush=True)
    out, err = io.StringIO(), io.StringIO()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                contextlib.chdir(cwd if cwd is not None else "."):
            code = specbasis_main(args)
    for w in caught:
        if issubclass(w.category, DeprecationWarning) and "specbasis" not in w.filename:
            continue  # another library's notice to its callers (pyparsing under old matplotlib)
        print(f"  warning ({w.category.__name__}): {w.message}", file=sys.stderr)
    if err.getvalue().strip():
        print("  " + err.getvalue().strip().replace("\n", "\n  "), file=sys.stderr)
    if code != 0:
        raise CommandFailed(
            f"`{shell_line(args)}` exited with code {code}\n"
            f"stdout: {out.getvalue()[-2000:]}\nstderr: {err.getvalue()[-2000:]}"
        )
    text = out.getvalue()
    if "--json" in args:
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise CommandFailed(
                f"`{shell_line(args)}` printed no single JSON object on stdout ({exc}): "
                f"{text[:2000]!r}"
            ) from None
    return text


def command_folder(out) -> Path:
    """Where the commands of an example writing into ``out`` run.

    The current folder when ``out`` lies below it (``--out results`` from the project
    folder: the commands name ``results/...``, as typed there); otherwise the folder that
    holds ``out``, so that the commands name ``OUT_NAME/...`` rather than an absolute path
    of this machine (the documentation's gallery writes outside the current folder).
    """
    out, here = Path(out).resolve(), Path.cwd().resolve()
    if out.is_relative_to(here):
        return here
    # The commands run there before any of them has written into it (a fresh clone's
    # first docs build has no docs/_build yet).
    out.parent.mkdir(parents=True, exist_ok=True)
    return out.parent


def relative(path, start=None) -> str:
    """``path`` relative to ``start`` (default: the current folder) when it lies below it."""
    try:
        return str(Path(path).resolve().relative_to(Path(start or Path.cwd()).resolve()))
    except ValueError:
        return str(path)
