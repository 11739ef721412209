"""The ``specbasis-cli`` directive: the command-line reference, read from the parsers.

``.. specbasis-cli::`` writes one section per subcommand of
:func:`specbasis.cli.build_parser` (in the order ``specbasis --help`` lists them): its
summary, usage, description, every option with its help (as ``--help`` prints it, the
``%(default)s`` filled in) and the examples of its epilog. Options are Sphinx
``program``/``option`` objects, so ``:option:`specbasis basis --band``` links to them.

Nothing is copied by hand: a subcommand or option added to a parser shows at the next
build. The help texts are plain text (escaped, never read as reST), so no wording in a
parser can break the ``-W`` build.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
from contextlib import contextmanager
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles

#: Width of the usage lines (argparse wraps them to the terminal otherwise).
USAGE_WIDTH = 76

# An option named in running text (``--band``, ``-o``); not a range such as 1-2 or a
# hyphenated word, whose dash follows a letter or digit.
_OPTION_NAME = re.compile(r"(?<![\w`-])(--?[A-Za-z][\w-]*)")
_EXAMPLES_HEADING = re.compile(r"examples?:", re.IGNORECASE)


def _escaped(text: str) -> str:
    """``text`` as reST that shows it literally: every punctuation character escaped."""
    return "".join("\\" + c if not (c.isalnum() or c.isspace()) else c for c in text)


def inline(text: str) -> str:
    """Running text as reST: option names as code, everything else literal."""
    parts = _OPTION_NAME.split(" ".join(text.split()))
    # "\ " is reST's empty separator: inline markup needs a boundary around it.
    return "".join(f"\\ ``{p}``\\ " if i % 2 else _escaped(p) for i, p in enumerate(parts))


def blocks(text: str | None) -> list[str]:
    """reST of a description or epilog written for ``RawDescriptionHelpFormatter``.

    Lines at the left margin make paragraphs; indented lines (tables of values, example
    commands) are kept as they are in a literal block; "examples:" becomes a heading.
    """
    out: list[str] = []
    if not text:
        return out
    lines = text.strip("\n").splitlines()
    i = 0
    while i < len(lines):
        line = lines[i]
        if not line.strip():
            i += 1
        elif line[0].isspace():
            j = i
            while j < len(lines) and (not lines[j].strip() or lines[j][0].isspace()):
                j += 1
            chunk = lines[i:j]
            while not chunk[-1].strip():
                chunk.pop()
            margin = min(len(s) - len(s.lstrip()) for s in chunk if s.strip())
            out += [".. code-block:: none", ""]
            out += ["   " + s[margin:] if s.strip() else "" for s in chunk]
            out.append("")
            i = j
        else:
            j = i
            while j < len(lines) and lines[j].strip() and not lines[j][0].isspace():
                j += 1
            paragraph = " ".join(lines[i:j])
            if _EXAMPLES_HEADING.fullmatch(paragraph.strip()):
                out += [".. rubric:: Examples", ""]
            else:
                out += [inline(paragraph), ""]
            i = j
    return out


def _metavar(action: argparse.Action) -> str:
    if action.metavar is not None:
        m = action.metavar
        return " ".join(m) if isinstance(m, tuple) else str(m)
    if action.choices is not None:
        return "{" + ",".join(map(str, action.choices)) + "}"
    return action.dest if not action.option_strings else action.dest.upper()


def signature(action: argparse.Action) -> str:
    """The option's forms as ``--help`` writes them: ``-o FILE, --out FILE``."""
    m = _metavar(action)
    nargs = action.nargs
    if nargs == 0:
        arg = ""
    elif nargs is None:
        arg = m
    elif nargs == "?":
        arg = f"[{m}]"
    elif nargs in ("*", "+"):
        arg = f"{m} [{m} ...]" if nargs == "+" else f"[{m} ...]"
    elif isinstance(nargs, int):
        # a tuple metavar names each value already
        arg = m if isinstance(action.metavar, tuple) else " ".join([m] * nargs)
    else:  # argparse.REMAINDER and the like
        arg = "..."
    if not action.option_strings:
        # A positional: its name first (Sphinx takes the first word as the name), then
        # how many; whether it may be left out is said in its text (see options()).
        if nargs in (None, 1, "?"):
            return m
        return f"{m} [{m} ...]" if nargs == "+" else f"{m} ..."
    return ", ".join(f"{s} {arg}".rstrip() for s in action.option_strings)


def help_text(action: argparse.Action, prog: str) -> str:
    """The help of ``action`` as ``--help`` prints it (``%(default)s`` and the like filled)."""
    if not action.help:
        return ""
    params = dict(vars(action), prog=prog)
    params = {k: getattr(v, "__name__", v) for k, v in params.items()
              if v is not argparse.SUPPRESS}
    if params.get("choices") is not None:
        params["choices"] = ", ".join(map(str, params["choices"]))
    return action.help % params


def _subcommands(parser: argparse.ArgumentParser):
    """(name, summary, parser) of each subcommand, in the order they were added."""
    # argparse has no public way to walk a parser; these attributes are the ones its own
    # help formatter reads, stable since Python 3.2.
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            summaries = {a.dest: help_text(a, parser.prog) for a in action._choices_actions}
            seen = set()
            for name, sub in action.choices.items():
                if id(sub) not in seen:  # aliases share a parser
                    seen.add(id(sub))
                    yield name, summaries.get(name) or "", sub


@contextmanager
def _columns(width: int):
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = str(width)
    try:
        yield
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


def options(parser: argparse.ArgumentParser, program: str) -> list[str]:
    """reST of every argument of ``parser``, group by group, as ``option`` objects."""
    out = [f".. program:: {program}", ""]
    for group in parser._action_groups:
        actions = [a for a in group._group_actions if a.help is not argparse.SUPPRESS
                   and not isinstance(a, argparse._SubParsersAction)]
        if not actions:
            continue
        title = group.title or "options"
        out += [f".. rubric:: {_escaped(title[0].upper() + title[1:])}", ""]
        if group.description:
            out += [inline(group.description), ""]
        for action in actions:
            out += [f".. option:: {signature(action)}", ""]
            text = help_text(action, parser.prog)
            out += [f"   {inline(text)}" if text else "   (no help text)", ""]
            if action.required and action.option_strings:
                out += ["   *Required.*", ""]
            elif not action.option_strings and action.nargs in ("?", "*"):
                out += ["   *Optional.*", ""]
    for exclusive in parser._mutually_exclusive_groups:
        names = [a.option_strings[0] if a.option_strings else _metavar(a)
                 for a in exclusive._group_actions if a.help is not argparse.SUPPRESS]
        if len(names) > 1:
            listed = ", ".join(f"``{n}``" for n in names)
            out += [f"At most one of {listed} can be given.", ""]
    return out


def _usage(parser: argparse.ArgumentParser) -> list[str]:
    with _columns(USAGE_WIDTH):
        usage = parser.format_usage().strip()
    return [".. code-block:: none", "", *("   " + s for s in usage.splitlines()), ""]


def reference(parser: argparse.ArgumentParser, exit_codes: str | None = None) -> list[str]:
    """reST lines of the whole reference: the command, then a section per subcommand."""
    prog = parser.prog
    out = [_escaped(prog), "-" * len(prog), ""]
    out += blocks(parser.description) + _usage(parser)
    subs = list(_subcommands(parser))
    if subs:
        out += [".. rubric:: Commands", ""]
        out += [f"- :ref:`{prog} {name} <cli-{name}>`: {inline(summary)}"
                for name, summary, _ in subs]
        out.append("")
    out += options(parser, prog)
    if exit_codes:
        out += [".. rubric:: Exit codes", "", inline(exit_codes), ""]
    out += blocks(parser.epilog)
    for name, summary, sub in subs:
        title = f"{prog} {name}"
        out += [f".. _cli-{name}:", "", _escaped(title), "-" * len(title), ""]
        if summary:
            out += [inline(summary[0].upper() + summary[1:]) + "\\.", ""]
        out += _usage(sub) + blocks(sub.description) + options(sub, title)
        out += blocks(sub.epilog)
    return out


class CommandLineReference(SphinxDirective):
    """``.. specbasis-cli::``: the reference of ``specbasis.cli.build_parser()``."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        # The module, not the function specbasis.cli re-exports under the same name.
        cli = importlib.import_module("specbasis.cli.main")

        # Re-read this page whenever a parser or this file changes (Sphinx caches doctrees).
        for source in [*sorted(Path(cli.__file__).parent.glob("*.py")), Path(__file__)]:
            self.env.note_dependency(str(source))
        doc = cli.__doc__ or ""
        found = re.search(r"Exit codes:(.*?)(?:\n\s*\n|$)", doc, re.S)
        lines = reference(cli.build_parser(), found.group(1) if found else None)
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(lines, source="specbasis-cli"),
                                 container)
        return container.children


def setup(app):
    app.add_directive("specbasis-cli", CommandLineReference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
