"""Tests of specbasis.html_report: a self-contained page, everything escaped.

The page is parsed back with the standard library's HTMLParser: the element
tree, the attributes that could reference something outside the page, the
embedded PNGs (decoded) and the matrix values (read back as numbers).
"""

from __future__ import annotations

import base64
import io
import re
from datetime import UTC, datetime, timedelta
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

import specbasis
from specbasis.cli.reports import prediction_html
from specbasis.errors import ShapeError, SpecbasisError
from specbasis.html_report import MATRIX_TABLE_MAX, HtmlReport
from specbasis.plots import new_figure

EVIL = '<script>alert("x")</script> & "quoted" \'single\''
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


class Page(HTMLParser):
    """Elements, attributes and the text of each table cell of a page."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict]] = []
        self.stack: list[str] = []
        self.tables: list[dict] = []  # {"class": ..., "rows": [[(tag, attrs, text), ...]]}
        self._cell = None
        self.text: list[str] = []
        self.feed(text)
        self.close()

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        self.tags.append((tag, attrs))
        if tag not in ("meta", "img", "br"):
            self.stack.append(tag)
        if tag == "table":
            self.tables.append({"class": attrs.get("class"), "rows": []})
        elif tag == "tr":
            self.tables[-1]["rows"].append([])
        elif tag in ("td", "th"):
            self._cell = [tag, attrs, ""]

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-3:])
        self.stack.pop()
        if tag in ("td", "th"):
            self.tables[-1]["rows"][-1].append(tuple(self._cell))
            self._cell = None

    def handle_data(self, data):
        self.text.append(data)
        if self._cell is not None:
            self._cell[2] += data

    def all(self, tag):
        return [attrs for t, attrs in self.tags if t == tag]


def small_figure():
    fig = new_figure(figsize=(3, 2))
    ax = fig.subplots()
    ax.bar([1, 2, 3], [3, 1, 2], color="tab:blue")
    return fig


def full_report(text=EVIL):
    return (
        HtmlReport(f"title {text}", subtitle=f"file {text}.uff")
        .heading(f"heading {text}")
        .heading(f"sub {text}", level=3)
        .paragraph(f"para {text}\nsecond line")
        .items([f"item {text}", "plain item"])
        .key_values({f"key {text}": f"value {text}", "n": 3})
        .table([[1, "2.5", f"cell {text}"], [-4e-3, "+2.50%", "x"]],
               header=["a", f"h {text}", "c"], caption=f"cap {text}")
        .matrix(np.array([[1.0, -2.0], [-2.0, 4.0]]), labels=[f"L {text}", "2:+Z"],
                caption=f"matrix {text}")
        .figure(small_figure(), caption=f"fig {text}", dpi=50)
        .note(f"info {text}")
        .note(f"warn {text}", level="warning")
        .preformatted(f"pre {text}\n  indented")
    )


def images(page_text):
    out = []
    for attrs in Page(page_text).all("img"):
        src = attrs["src"]
        assert src.startswith("data:image/png;base64,")
        out.append(base64.b64decode(src.split(",", 1)[1], validate=True))
    return out


# --------------------------------------------------------------------------- escaping


def test_user_text_is_escaped_everywhere():
    page = full_report().to_html()
    parsed = Page(page)
    assert "<script" not in page.lower()
    assert not parsed.all("script")
    # Every place the text went shows it literally, once per place.
    text = "".join(parsed.text)
    for where in ("title", "file", "heading", "sub", "para", "item", "key", "value", "cell",
                  "h", "cap", "L", "matrix", "fig", "info", "warn", "pre"):
        assert f"{where} {EVIL}" in text, where
    # The alt text (an attribute) is escaped too and parses back to the caption.
    assert parsed.all("img")[0]["alt"] == f"fig {EVIL}"


def test_page_structure_is_well_formed():
    # The parser asserts that every end tag closes the innermost open element.
    parsed = Page(full_report().to_html())
    assert parsed.stack == []
    assert [t for t, _ in parsed.tags[:3]] == ["html", "head", "meta"]
    assert parsed.all("meta")[0] == {"charset": "utf-8"}
    assert len(parsed.all("h1")) == 1 and len(parsed.all("h2")) == 1
    assert len(parsed.all("h3")) == 1
    assert [a.get("class") for a in parsed.all("div")] == ["note info", "note warning"]


def test_paragraph_keeps_line_breaks_and_preformatted_keeps_whitespace():
    page = HtmlReport("t").paragraph("one\ntwo").preformatted("a\n  b").to_html()
    assert "<p>one<br>\ntwo</p>" in page
    assert "<pre>a\n  b</pre>" in page


# --------------------------------------------------------------------------- self-contained


def test_page_references_nothing_outside_itself():
    page = full_report(text="plain").to_html()
    assert "http" not in page.lower() and "//" not in page.replace("://", "")
    assert "url(" not in page and "@import" not in page
    parsed = Page(page)
    assert not parsed.all("link") and not parsed.all("script") and not parsed.all("iframe")
    for tag, attrs in parsed.tags:
        for name in ("src", "href", "srcset", "action", "data", "poster"):
            if name in attrs:
                assert attrs[name].startswith("data:"), (tag, name, attrs[name][:40])


def test_footer_names_the_version_and_the_utc_generation_time():
    before = datetime.now(UTC).replace(microsecond=0)
    page = HtmlReport("t").to_html()
    footer = page[page.index("<footer>"):page.index("</footer>")]
    assert f"specbasis {specbasis.__version__}" in footer
    (stamp,) = re.findall(r'datetime="([^"]+)"', footer)
    when = datetime.fromisoformat(stamp.replace("Z", "+00:00"))
    assert when.tzinfo is not None and when.utcoffset() == timedelta(0)
    assert before <= when <= datetime.now(UTC) + timedelta(seconds=1)
    assert "(UTC)" in footer


# --------------------------------------------------------------------------- figures


def test_each_embedded_image_is_a_valid_png_of_the_figure():
    fig = small_figure()
    png = io.BytesIO()
    fig.savefig(png, format="png", dpi=40)
    page = HtmlReport("t").figure(fig, dpi=50).figure(png.getvalue(), caption="raw").to_html()
    rendered, raw = images(page)
    assert rendered.startswith(PNG_SIGNATURE) and raw == png.getvalue()
    image = imread(io.BytesIO(rendered), format="png")
    assert image.shape[:2] == (100, 150)  # (2 in x 50 dpi, 3 in x 50 dpi)
    assert image[..., :3].std() > 0.05
    assert imread(io.BytesIO(raw), format="png").shape[:2] == (80, 120)


def test_figure_refuses_bytes_that_are_not_png_and_other_objects():
    with pytest.raises(SpecbasisError, match="not a PNG"):
        HtmlReport("t").figure(b"GIF89a...")
    with pytest.raises(SpecbasisError, match="Figure or PNG bytes"):
        HtmlReport("t").figure("plot.png")


# --------------------------------------------------------------------------- tables


def cells(table, tag="td"):
    return [[c for c in row if c[0] == tag] for row in table["rows"]]


def test_table_cells_are_strings_of_the_values_and_numbers_are_right_aligned():
    page = HtmlReport("t").table([[1, "2.5", "x", 3.25], ["-1e-3", "+2.50%", "−4", "nan"]],
                                 header=["a", "b", "c", "d"], caption="cap").to_html()
    (table,) = Page(page).tables
    header, *body = table["rows"]
    assert [c[2] for c in header] == ["a", "b", "c", "d"]
    assert [[c[2] for c in row] for row in body] == [["1", "2.5", "x", "3.25"],
                                                     ["-1e-3", "+2.50%", "−4", "nan"]]
    assert [[c[1].get("class") for c in row] for row in body] == [
        ["num", "num", None, "num"], ["num", "num", "num", "num"]]
    assert "<caption>cap</caption>" in page


def test_key_values_is_a_two_column_table_in_order():
    page = HtmlReport("t").key_values({"noise": 0.05, "file": "a.uff", "flag": True}).to_html()
    (table,) = Page(page).tables
    assert table["class"] == "kv"
    assert [[c[2] for c in row] for row in table["rows"]] == [
        ["noise", "0.05"], ["file", "a.uff"], ["flag", "True"]]
    # A boolean is not a number.
    assert table["rows"][2][1][1].get("class") is None


def parse_number(text):
    return complex(text.replace("i", "j")) if text.endswith("i") else float(text)


def matrix_values(page):
    (table,) = [t for t in Page(page).tables if t["class"] == "matrix"]
    return table, np.array([[parse_number(c[2]) for c in row] for row in cells(table)[1:]])


def test_matrix_table_values_read_back_to_the_matrix():
    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5)) * 10.0 ** rng.integers(-6, 6, (5, 5))
    table, values = matrix_values(HtmlReport("t").matrix(A, digits=6).to_html())
    np.testing.assert_allclose(values, A, rtol=5e-6)
    labels = [c[2] for c in table["rows"][0]]
    assert labels == ["", "1", "2", "3", "4", "5"]
    assert [row[0][2] for row in table["rows"][1:]] == ["1", "2", "3", "4", "5"]
    _, coarse = matrix_values(HtmlReport("t").matrix(A, digits=2).to_html())
    np.testing.assert_allclose(coarse, A, rtol=5e-2)
    assert not np.allclose(coarse, A, rtol=1e-4, atol=0)


def test_complex_matrix_is_written_a_plus_bi():
    KD = np.array([[2 + 0.1j, -1 - 0.05j], [-1 - 0.05j, 11 + 0.55j]])
    page = HtmlReport("t").matrix(KD, labels=["1:+Z", "2:+Z"]).to_html()
    table, values = matrix_values(page)
    np.testing.assert_allclose(values, KD)
    assert table["rows"][1][2][2] == "-1-0.05i"
    assert table["rows"][1][1][2] == "2+0.1i"


def test_matrix_cells_are_shaded_in_proportion_to_magnitude():
    A = np.array([[4.0, -2.0], [-2.0, 0.0]])
    table, _ = matrix_values(HtmlReport("t").matrix(A).to_html())
    styles = [[c[1].get("style") for c in row] for row in cells(table)[1:]]
    alpha = [[float(re.search(r",([\d.]+)\)$", s).group(1)) if s else 0.0 for s in row]
             for row in styles]
    np.testing.assert_allclose(alpha, 0.45 * np.abs(A) / 4.0, atol=1e-3)
    assert "178,24,43" in styles[0][0] and "33,102,172" in styles[0][1]  # sign by hue
    assert styles[1][1] is None  # a zero is not shaded


def test_zero_and_one_by_one_matrices():
    _, zeros = matrix_values(HtmlReport("t").matrix(np.zeros((2, 2))).to_html())
    np.testing.assert_array_equal(zeros, 0.0)
    _, one = matrix_values(HtmlReport("t").matrix([[7.5]]).to_html())
    np.testing.assert_array_equal(one, [[7.5]])


def test_large_matrix_is_shown_as_a_heat_map_with_a_note():
    n = MATRIX_TABLE_MAX + 1
    page = HtmlReport("t").matrix(np.eye(n), caption="stiffness").to_html()
    parsed = Page(page)
    assert not parsed.tables
    assert f"{n} × {n}" in "".join(parsed.text)
    assert [a.get("class") for a in parsed.all("div")] == ["note info"]
    (png,) = images(page)
    assert imread(io.BytesIO(png), format="png")[..., :3].std() > 0.05


def test_matrix_refuses_non_square_and_wrong_labels():
    with pytest.raises(ShapeError, match="square"):
        HtmlReport("t").matrix(np.ones((2, 3)))
    with pytest.raises(ShapeError, match="labels"):
        HtmlReport("t").matrix(np.ones((2, 2)), labels=["a"])


def test_levels_are_checked():
    with pytest.raises(SpecbasisError, match="level"):
        HtmlReport("t").heading("x", level=7)
    with pytest.raises(SpecbasisError, match="level"):
        HtmlReport("t").note("x", level="error")


# --------------------------------------------------------------------------- chaining, order


def test_every_section_method_returns_the_report_and_sections_keep_their_order():
    report = HtmlReport("t")
    calls = [
        lambda r: r.heading("H"), lambda r: r.paragraph("P"), lambda r: r.items(["I"]),
        lambda r: r.key_values({"K": 1}), lambda r: r.table([[1]]),
        lambda r: r.figure(small_figure(), dpi=20), lambda r: r.matrix(np.eye(1)),
        lambda r: r.note("N"), lambda r: r.preformatted("R"),
    ]
    for call in calls:
        assert call(report) is report
    page = report.to_html()
    marks = ["<h2>H", "<p>P", "<li>I", 'class="kv"', "<td", "<img", 'class="matrix"',
             'class="note', "<pre>R"]
    positions = [page.index(m) for m in marks]
    assert positions == sorted(positions)


# --------------------------------------------------------------------------- writing


def test_write_returns_the_path_and_writes_utf8(tmp_path):
    path = full_report(text="µ – ω").write(tmp_path / "sub" / "report.html")
    assert path == tmp_path / "sub" / "report.html" and isinstance(path, Path)
    page = path.read_text(encoding="utf-8")
    assert page.startswith("<!DOCTYPE html>") and "title µ – ω" in page


def test_a_failed_write_leaves_the_previous_page_and_no_temporary_file(tmp_path, monkeypatch):
    target = tmp_path / "report.html"
    HtmlReport("version one").write(target)
    first = target.read_text(encoding="utf-8")

    real_write_text = Path.write_text

    def half_then_interrupt(self, text, *args, **kwargs):
        real_write_text(self, text[: len(text) // 2], *args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(Path, "write_text", half_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        full_report().write(target)
    monkeypatch.undo()
    assert target.read_text(encoding="utf-8") == first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]
    # And a first write that fails leaves nothing at all.
    monkeypatch.setattr(Path, "write_text", half_then_interrupt)
    with pytest.raises(KeyboardInterrupt):
        HtmlReport("t").write(tmp_path / "new.html")
    monkeypatch.undo()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]


# --------------------------------------------------------------------------- prediction page


def test_prediction_html_keeps_summary_table_and_figure():
    buf = io.BytesIO()
    small_figure().savefig(buf, format="png", dpi=30)
    rows = [["mode", "before (rad/s)", "after (rad/s)", "change"],
            [1, "12.5", "11.9", "-4.80%"], [2, "40.1", "40.1", "+0.00%"]]
    page = prediction_html("specbasis predict", ["model: <m>.npz", "band 1-150 rad/s"], rows,
                           buf.getvalue())
    parsed = Page(page)
    assert page.startswith("<!DOCTYPE html>") and "data:image/png;base64," in page
    assert [a for a in parsed.all("title")] == [{}] and "specbasis predict" in parsed.text
    text = "".join(parsed.text)
    assert "model: <m>.npz" in text and "<m>" not in page
    assert "Undamped natural frequencies" in text and "FRFs" in text
    (table,) = parsed.tables
    assert [[c[2] for c in row] for row in table["rows"]] == [[str(c) for c in r] for r in rows]
    assert [c[0] for c in table["rows"][0]] == ["th"] * 4
    (png,) = images(page)
    assert png == buf.getvalue()
    assert parsed.all("img")[0]["alt"] == "original and predicted FRFs"
