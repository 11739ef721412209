"""One self-contained HTML page: headings, text, tables, matrices and figures.

The page has inline CSS only, no scripts and no external references of any
kind (figures are embedded as ``data:`` PNGs), so it can be mailed, archived
or opened offline and shows the same everywhere. Everything supplied by the
caller (file names, labels, cells) is escaped.

Examples
--------
>>> import numpy as np
>>> from specbasis.html_report import HtmlReport
>>> page = (HtmlReport("Identification", subtitle="model.npz")
...         .key_values({"coordinates": 3, "band": "0.1-3.0 rad/s"})
...         .matrix(np.eye(2), labels=["1:+Z", "2:+Z"], caption="damping C")
...         .to_html())
>>> page.startswith("<!DOCTYPE html>")
True
"""

from __future__ import annotations

import base64
import html
import io
import numbers
import re
from collections.abc import Iterable, Mapping, Sequence
from datetime import UTC, datetime

import numpy as np

from . import progress
from ._atomic import write_text
from ._validate import coordinate_names, dense_square, integer
from .errors import SpecbasisError

__all__ = ["HtmlReport"]

#: Above this size a matrix is shown as a heat map only: a table of 1,600+
#: cells is unreadable and makes the page heavy.
MATRIX_TABLE_MAX = 40

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

# A cell that reads as a number (optionally signed, with exponent or a
# trailing %) is right aligned like a number, so columns of formatted
# values line up on their digits.
_NUMERIC = re.compile(
    r"^\s*[+\-−]?(\d[\d,_]*\.?\d*|\.\d+)([eE][+\-]?\d+)?\s*%?\s*$|^\s*[+\-]?(nan|inf)\s*$",
    re.IGNORECASE,
)

_CSS = """
:root { color-scheme: light; }
body { font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue",
       Arial, sans-serif; color: #1b1f24; background: #fff; max-width: 62em;
       margin: 2em auto; padding: 0 1.2em; }
h1 { font-size: 1.7em; margin: 0 0 .2em; }
h2 { font-size: 1.3em; margin: 1.6em 0 .5em; border-bottom: 1px solid #d0d7de;
     padding-bottom: .2em; }
h3, h4, h5, h6 { font-size: 1.05em; margin: 1.3em 0 .4em; }
.subtitle { color: #57606a; margin: 0 0 1.2em; }
table { border-collapse: collapse; margin: .6em 0 1em; font-size: .92em; }
th, td { border: 1px solid #c8ced6; padding: .2em .6em; vertical-align: top; }
th { background: #f3f5f7; text-align: left; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
caption { caption-side: top; text-align: left; color: #57606a; padding-bottom: .3em; }
table.kv th { font-weight: 600; white-space: nowrap; }
table.matrix td { text-align: right; font-family: ui-monospace, "SFMono-Regular", Menlo,
                  Consolas, monospace; font-size: .9em; white-space: nowrap; }
table.matrix th { text-align: center; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; display: block; }
figcaption { color: #57606a; font-size: .92em; margin-top: .3em; }
.note { border-left: 4px solid #0969da; background: #ddf4ff; padding: .5em .9em;
        margin: 1em 0; }
.note.warning { border-left-color: #bf8700; background: #fff8c5; }
pre { background: #f6f8fa; border: 1px solid #d0d7de; padding: .7em; overflow-x: auto;
      font-size: .88em; white-space: pre-wrap; }
footer { margin-top: 3em; padding-top: .5em; border-top: 1px solid #d0d7de;
         color: #57606a; font-size: .85em; }
@media print {
  body { max-width: none; margin: 0; padding: 0; font-size: 11pt; }
  figure, table, .note, pre { page-break-inside: avoid; break-inside: avoid; }
  h2, h3 { page-break-after: avoid; break-after: avoid; }
  td, th, .note { -webkit-print-color-adjust: exact; print-color-adjust: exact; }
}
"""


def _esc(value) -> str:
    return html.escape(str(value), quote=True)


def _is_number(value) -> bool:
    if isinstance(value, bool | np.bool_):
        return False
    if isinstance(value, numbers.Number):
        return True
    return isinstance(value, str) and bool(_NUMERIC.match(value))


def _cell(tag: str, value) -> str:
    cls = ' class="num"' if _is_number(value) else ""
    return f"<{tag}{cls}>{_esc(value)}</{tag}>"


def _format_value(v, digits: int) -> str:
    """``v`` with ``digits`` significant digits; complex as ``a+bi``."""
    if np.iscomplexobj(v):
        re_, im = float(np.real(v)), float(np.imag(v))
        sign = "-" if im < 0 or (im == 0 and np.signbit(im)) else "+"
        return f"{re_:.{digits}g}{sign}{abs(im):.{digits}g}i"
    return f"{float(v):.{digits}g}"


class HtmlReport:
    """Builder of one self-contained HTML page, sections in the order added.

    Every section method returns the report itself, so calls chain::

        HtmlReport("title").heading("Inputs").key_values({...}).write("report.html")

    Parameters
    ----------
    title : str
        Page title (``<title>`` and the top heading).
    subtitle : str, optional
        A line under the title (e.g. the input file).
    """

    def __init__(self, title: str, subtitle: str | None = None):
        self.title = str(title)
        self.subtitle = None if subtitle is None else str(subtitle)
        self._parts: list[str] = []

    # ------------------------------------------------------------------ text

    def heading(self, text: str, level: int = 2) -> HtmlReport:
        """A section heading, ``<h2>`` by default (``<h1>`` is the title).

        Parameters
        ----------
        text : str
        level : int
            1 to 6.
        """
        level = integer("level", level, 1, 6, expected="an integer from 1 to 6")
        self._parts.append(f"<h{level}>{_esc(text)}</h{level}>")
        return self

    def paragraph(self, text: str) -> HtmlReport:
        """A paragraph of plain text (escaped; line breaks are kept)."""
        body = "<br>\n".join(_esc(line) for line in str(text).split("\n"))
        self._parts.append(f"<p>{body}</p>")
        return self

    def items(self, lines: Iterable) -> HtmlReport:
        """A bullet list, one item per element of ``lines`` (plain text)."""
        body = "\n".join(f"<li>{_esc(line)}</li>" for line in lines)
        self._parts.append(f"<ul>\n{body}\n</ul>")
        return self

    def note(self, text: str, level: str = "info") -> HtmlReport:
        """A highlighted box: ``level="info"`` (blue) or ``"warning"`` (amber).

        Use warnings for results that exist but are not unique to the
        structure (a :class:`specbasis.NonUniqueWarning`).
        """
        if level not in ("info", "warning"):
            raise SpecbasisError(f"level: expected 'info' or 'warning', got {level!r}")
        label = "Warning: " if level == "warning" else ""
        role = ' role="alert"' if level == "warning" else ""
        body = "<br>\n".join(_esc(line) for line in str(text).split("\n"))
        self._parts.append(
            f'<div class="note {level}"{role}><strong>{label}</strong>{body}</div>'
        )
        return self

    def preformatted(self, text: str) -> HtmlReport:
        """Text in a monospaced block, whitespace kept (e.g. a log)."""
        self._parts.append(f"<pre>{_esc(text)}</pre>")
        return self

    # ---------------------------------------------------------------- tables

    def key_values(self, mapping: Mapping, caption: str | None = None) -> HtmlReport:
        """A two-column table: key, value (inputs, diagnostics).

        Parameters
        ----------
        mapping : mapping
            Keys and values are converted with ``str`` and escaped.
        caption : str, optional
        """
        cap = f"<caption>{_esc(caption)}</caption>\n" if caption is not None else ""
        body = "\n".join(
            f"<tr><th scope=\"row\">{_esc(k)}</th>{_cell('td', v)}</tr>"
            for k, v in mapping.items()
        )
        self._parts.append(f'<table class="kv">\n{cap}{body}\n</table>')
        return self

    def table(self, rows: Iterable[Sequence], header: Sequence | None = None,
              caption: str | None = None) -> HtmlReport:
        """A table of rows of cells.

        Parameters
        ----------
        rows : iterable of sequences
            Cells are converted with ``str`` and escaped; numbers (and
            strings that read as numbers, such as ``"+2.5%"``) are right
            aligned.
        header : sequence, optional
            Column headings.
        caption : str, optional
        """
        parts = ["<table>"]
        if caption is not None:
            parts.append(f"<caption>{_esc(caption)}</caption>")
        if header is not None:
            parts.append(
                "<thead><tr>" + "".join(f"<th>{_esc(c)}</th>" for c in header) + "</tr></thead>"
            )
        parts.append("<tbody>")
        parts += ["<tr>" + "".join(_cell("td", c) for c in row) + "</tr>" for row in rows]
        parts.append("</tbody>\n</table>")
        self._parts.append("\n".join(parts))
        return self

    def matrix(self, A, labels: Sequence | None = None, caption: str | None = None,
               digits: int = 4) -> HtmlReport:
        """A square matrix as a table of values, shaded by magnitude.

        Each cell's background is tinted in proportion to ``|A_ij| / max |A|``
        (blue for positive, red for negative real values; violet by magnitude
        for complex ones), so the coupling structure is visible at a glance.
        Matrices larger than ``MATRIX_TABLE_MAX`` (40) are shown as a heat map
        (:func:`specbasis.plots.plot_matrix`) with a note instead.

        Parameters
        ----------
        A : array_like, real or complex, shape (R, R)
            Dense matrix (a ``scipy.sparse`` matrix is converted).
        labels : sequence of str, length R, optional
            Coordinate names of the rows and columns; default 1..R.
        caption : str, optional
            What the matrix is (e.g. ``"identified damping C (N s/m)"``).
        digits : int
            Significant digits of each value; complex values are written
            ``a+bi``.
        """
        A = dense_square("A", A)
        R = A.shape[0]
        names = coordinate_names("labels", labels, R)
        if R > MATRIX_TABLE_MAX:
            from .plots import plot_matrix

            self.note(f"{caption + ': ' if caption else ''}the {R} × {R} matrix is shown as a "
                      f"heat map only (tables are written up to {MATRIX_TABLE_MAX} × "
                      f"{MATRIX_TABLE_MAX}).")
            return self.figure(plot_matrix(A, labels=names, title=caption), caption=caption)
        complex_ = np.iscomplexobj(A)
        scale = float(np.max(np.abs(A)))
        parts = ['<table class="matrix">']
        if caption is not None:
            parts.append(f"<caption>{_esc(caption)}</caption>")
        parts.append("<thead><tr><th></th>" + "".join(f'<th scope="col">{_esc(n)}</th>'
                                                      for n in names) + "</tr></thead>")
        parts.append("<tbody>")
        for i in range(R):
            cells = []
            for j in range(R):
                v = A[i, j]
                alpha = abs(v) / scale if scale > 0 else 0.0
                if complex_:
                    rgb = "130,80,200"
                else:
                    # The colours of plot_matrix's RdBu_r map: red positive, blue negative.
                    rgb = "178,24,43" if v >= 0 else "33,102,172"
                # At most 0.45 opaque, so dark text stays readable on the darkest cell.
                style = f' style="background:rgba({rgb},{0.45 * alpha:.3f})"' if alpha else ""
                cells.append(f"<td{style}>{_esc(_format_value(v, digits))}</td>")
            parts.append(f'<tr><th scope="row">{_esc(names[i])}</th>' + "".join(cells) + "</tr>")
        parts.append("</tbody>\n</table>")
        self._parts.append("\n".join(parts))
        return self

    # --------------------------------------------------------------- figures

    def figure(self, fig, caption: str | None = None, dpi: int = 110,
               alt: str | None = None) -> HtmlReport:
        """A figure embedded as a PNG ``data:`` URI.

        Parameters
        ----------
        fig : matplotlib.figure.Figure or bytes
            A figure (rendered here at ``dpi``) or the bytes of a PNG file.
        caption : str, optional
        dpi : int
            Resolution of the rendering, dots per inch.
        alt : str, optional
            Alternative text; default the caption, else "figure".

        Raises
        ------
        SpecbasisError
            ``fig`` is bytes that are not a PNG, or neither a figure nor bytes.
        """
        if isinstance(fig, bytes | bytearray | memoryview):
            png = bytes(fig)
            if not png.startswith(_PNG_SIGNATURE):
                raise SpecbasisError("fig: the bytes given are not a PNG image")
        elif hasattr(fig, "savefig"):
            from .plots_common import literal_text  # labels from files drawn literally

            buf = io.BytesIO()
            literal_text(fig).savefig(buf, format="png", dpi=dpi)
            png = buf.getvalue()
        else:
            raise SpecbasisError(
                f"fig: expected a matplotlib Figure or PNG bytes, got {type(fig).__name__}"
            )
        data = base64.b64encode(png).decode("ascii")
        text = alt if alt is not None else caption if caption is not None else "figure"
        cap = f"\n<figcaption>{_esc(caption)}</figcaption>" if caption is not None else ""
        self._parts.append(
            f'<figure><img alt="{_esc(text)}" src="data:image/png;base64,{data}">{cap}</figure>'
        )
        progress.advance("figures")  # for the progress line of whoever counts them
        return self

    # ---------------------------------------------------------------- output

    def to_html(self) -> str:
        """The whole page as a string (UTF-8 HTML5)."""
        from ._version import __version__

        now = datetime.now(UTC).replace(microsecond=0).isoformat().replace("+00:00", "Z")
        sub = f'<p class="subtitle">{_esc(self.subtitle)}</p>\n' if self.subtitle else ""
        body = "\n".join(self._parts)
        return (
            "<!DOCTYPE html>\n"
            '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f'<meta name="generator" content="specbasis {_esc(__version__)}">\n'
            f"<title>{_esc(self.title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
            f"<header><h1>{_esc(self.title)}</h1>\n{sub}</header>\n<main>\n{body}\n</main>\n"
            f'<footer>specbasis {_esc(__version__)} · generated <time datetime="{now}">'
            f"{now}</time> (UTC)</footer>\n</body>\n</html>\n"
        )

    def write(self, path):
        """Write the page to ``path`` atomically (UTF-8) and return it as a Path."""
        return write_text(path, self.to_html())

    def __repr__(self) -> str:
        return f"HtmlReport({self.title!r}, sections={len(self._parts)})"
