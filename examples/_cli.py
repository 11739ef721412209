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


def run(args, *, echo: bool = True) -> dict | str:
    """Run ``specbasis ARGS`` through :func:`specbasis.cli.main`.

    The command is printed first (``$ specbasis ...``). Its standard output is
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
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = specbasis_main(args)
    for w in caught:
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


def relative(path: Path) -> str:
    """``path`` relative to the current folder when it lies below it (shorter commands)."""
    try:
        return str(Path(path).resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)
