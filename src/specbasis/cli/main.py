"""The ``specbasis`` command line: one entry point, a module per subcommand.

Exit codes: 0 success, 1 unexpected failure (e.g. an output that cannot be
written), 2 bad usage or input, 3 an input that looks like a mistake the data confirm
(frequencies in Hz as rad/s, accelerance as receptance, M and K swapped, two sensor
labels swapped: nothing is written, the message says what to change; ``--force``
writes anyway), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import warnings

from .. import progress
from .._atomic import recording_writes
from ..errors import SpecbasisError
from . import basis, condense, demo, frf, identify, predict, validate
from .common import HELP_FORMATTER
from .mistakes import EXIT_SUSPECT, MistakeStop

EXAMPLES = """\
examples:
  specbasis frf hammer.uff --out test.uff --report frf.html   FRFs from time data
  specbasis basis test.uff --band 20:400 --hz --report basis.html
  specbasis identify damping test.uff --mass M.mtx --stiffness K.mtx --out C.mtx
  specbasis validate test.uff --mass M.mtx --stiffness K.mtx --damping C.mtx --plot v.png
  specbasis demo                      reproduce the paper's example into ./specbasis-demo
  specbasis demo --out results --seed 7
  specbasis condense --mass M.mtx --stiffness K.mtx --retain 10,20,30-33 \\
      --band 5:400 --lines 400 --method spectral --out reduced.npz
  specbasis predict --model reduced.npz --add-mass 30:0.4 --add-spring 10-20:3e4 \\
      --band 5:400 --lines 400 --report predicted.html

exit codes: 0 success, 1 unexpected failure, 2 bad usage or input, 3 an input that
  looks like a mistake the data confirm (nothing written; --force writes anyway),
  130 interrupted, 143 terminated
"""


_COMMANDS = (demo, frf, basis, identify, validate, condense, predict)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of every subcommand (``specbasis --help`` lists them).

    ``command`` (a subcommand's name): that one alone, for a run of it (it parses its
    arguments as the whole parser does, without building the others' options).
    """
    from .._version import __version__

    parser = argparse.ArgumentParser(
        prog="specbasis",
        description="Structural dynamic identification by spectral basis theory "
        "(Fabunmi, AIAA J. 1988).",
        epilog=EXAMPLES,
        formatter_class=HELP_FORMATTER,
    )
    parser.add_argument("--version", action="version", version=f"specbasis {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the full traceback of an error instead of one line")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _COMMANDS:
        if command is None or _name(module) == command:
            module.add_parser(sub)
    return parser


def _name(module) -> str:
    return module.__name__.rpartition(".")[2]


def _named_command(argv) -> str | None:
    """The subcommand ``argv`` runs, if only ``--debug`` comes before it, else None.

    Anything else before it (``--help``, ``--version``, a typo) needs the whole parser:
    its help lists every command, its errors name them.
    """
    for token in argv:
        if not isinstance(token, str):
            return None
        if token in {_name(m) for m in _COMMANDS}:
            return token
        if not (len(token) >= 3 and "--debug".startswith(token)):
            return None
    return None


#: ``SPECBASIS_PROGRESS`` values: what they make of the progress line.
_PROGRESS_ENV = {"1": "always", "yes": "always", "on": "always", "always": "always",
                 "0": "never", "no": "never", "off": "never", "never": "never",
                 "": "auto", "auto": "auto"}


def progress_mode(args) -> str:
    """``"auto"``, ``"always"`` or ``"never"``: the progress line of this run.

    ``--progress`` / ``--no-progress`` decide; else ``--quiet`` silences it; else the
    environment's ``SPECBASIS_PROGRESS`` (1/0/auto); else it shows on a terminal.
    """
    given = getattr(args, "progress", None)
    if given is not None:
        return "always" if given else "never"
    if getattr(args, "quiet", False):
        return "never"
    value = os.environ.get("SPECBASIS_PROGRESS", "")
    mode = _PROGRESS_ENV.get(value.strip().lower())
    if mode is None:
        raise SpecbasisError(
            f"SPECBASIS_PROGRESS: expected 1 (always), 0 (never) or auto, got {value!r}")
    return mode


class _Terminated(BaseException):
    """SIGTERM, raised where the program is, so that ``finally`` and cleanups run."""


@contextlib.contextmanager
def _terminated_as_interrupt():
    """Turn SIGTERM into :class:`_Terminated` and SIGINT into ``KeyboardInterrupt`` while a
    command runs (main thread only); the previous handlers come back after it."""
    def raise_terminated(signum, frame):
        raise _Terminated

    wanted = {"SIGTERM": raise_terminated, "SIGINT": signal.default_int_handler}
    previous = {}
    try:
        for name, handler in wanted.items():
            if hasattr(signal, name):
                previous[name] = signal.signal(getattr(signal, name), handler)
    except (ValueError, OSError):  # not the main thread
        pass
    try:
        yield
    finally:
        for name, handler in previous.items():
            signal.signal(getattr(signal, name), handler)


def main(argv=None) -> int:
    """Run the command line with ``argv`` (default ``sys.argv[1:]``); return the exit code."""
    with _terminated_as_interrupt():
        try:
            parser = build_parser(_named_command(sys.argv[1:] if argv is None else argv))
            args = parser.parse_args(argv)
        except _Terminated:
            print("specbasis: terminated", file=sys.stderr)
            return 143
        except KeyboardInterrupt:
            print("specbasis: interrupted", file=sys.stderr)
            return 130
        if args.command is None:
            parser.print_help()
            return 2
        with recording_writes() as written:
            return _run(args, written)


def _outputs(written) -> str:
    """What a failed run had written already (outputs are written one after another)."""
    if not written:
        return ""
    return f" (written before it: {', '.join(str(p) for p in dict.fromkeys(written))})"


@contextlib.contextmanager
def _warnings_in_one_line(quiet: bool):
    """Warnings no command collected, printed as its own are: one line, no source line."""
    seen = set()

    def show(message, category, filename, lineno, file=None, line=None):
        text = f"  warning ({category.__name__}: {message})"
        if not quiet and text not in seen:
            seen.add(text)
            with progress.paused():
                print(text, file=sys.stderr)

    with warnings.catch_warnings():
        warnings.showwarning = show
        # Layout advice about a crowded figure (very long labels): the figure is drawn.
        warnings.filterwarnings("ignore", "constrained_layout not applied", UserWarning)
        yield


def _run(args, written) -> int:
    try:
        # SIGTERM and SIGINT raise here: main() installed the handlers before parsing.
        with _warnings_in_one_line(getattr(args, "quiet", False)), \
                progress.showing(progress_mode(args)):
            progress.stage(f"{args.command}: starting")  # until its first stage
            return args.func(args)
    except _Terminated:
        # As SIGINT: outputs are atomic, the temporary files are removed on the way out.
        print(f"specbasis {args.command}: terminated{_outputs(written)}", file=sys.stderr)
        return 143
    except MistakeStop as exc:
        print(f"specbasis {args.command}: stopped: {exc}{_outputs(written)}", file=sys.stderr)
        return EXIT_SUSPECT
    except SpecbasisError as exc:
        if args.debug:
            raise
        print(f"specbasis {args.command}: error: {exc}{_outputs(written)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader of stdout went away (``specbasis ... --json | head``): not our failure
        # to report; point stdout at nothing so the interpreter's final flush is silent.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:
        if args.debug:
            raise
        what = f"{exc.strerror}: {exc.filename!r}" if exc.filename and exc.strerror else exc
        print(f"specbasis {args.command}: cannot write output: {what}{_outputs(written)}",
              file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        # Outputs are written atomically: an interrupted run leaves the previous files.
        print(f"specbasis {args.command}: interrupted{_outputs(written)}", file=sys.stderr)
        return 130
