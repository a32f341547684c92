"""The HTML report: figures and files linked by relative paths that resolve, named and sized."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import pytest

from stst.report import Report, ReportLinkWarning


class _Links(HTMLParser):
    """Every href and src of a page, and the text of each <a>."""

    def __init__(self):
        super().__init__()
        self.refs: list[tuple[str, str]] = []  # (tag, url)
        self.anchors: list[tuple[str, str]] = []  # (href, text)
        self._href = None
        self._text = ""

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        for key in ("href", "src"):
            if key in attrs:
                self.refs.append((tag, attrs[key]))
        if tag == "a":
            self._href, self._text = attrs.get("href"), ""

    def handle_data(self, data):
        if self._href is not None:
            self._text += data

    def handle_endtag(self, tag):
        if tag == "a" and self._href is not None:
            self.anchors.append((self._href, self._text))
            self._href = None


def _parse(path: Path) -> _Links:
    parser = _Links()
    parser.feed(path.read_text(encoding="utf-8"))
    return parser


def _files(root: Path) -> tuple[Path, Path, Path]:
    (root / "results").mkdir(parents=True)
    figure = root / "fig8_stst_pid.png"
    figure.write_bytes(b"\x89PNG" + bytes(100))
    h5 = root / "results" / "table3_pid_none.h5"
    h5.write_bytes(bytes(2_500_000))
    odd = root / "results" / "a file & more.csv"
    odd.write_text("time [s]\n0\n")
    return figure, h5, odd


def test_every_link_resolves_and_names_its_file(tmp_path):
    figure, h5, odd = _files(tmp_path)
    report = Report("Paper")
    report.figure("fig8_stst_pid.png", "Figure 8: STST with PID")
    report.files("Results", [h5, odd])  # absolute paths become relative links
    report.files("Again, relative to a base", ["table3_pid_none.h5"], base=tmp_path / "results")
    out = tmp_path / "report.html"
    report.write(out)

    page = _parse(out)
    assert {tag for tag, _ in page.refs} == {"a", "img"}
    for _, url in page.refs:
        assert not Path(unquote(url)).is_absolute()
        assert (out.parent / unquote(url)).is_file(), url
    texts = {text for _, text in page.anchors}
    assert {"fig8_stst_pid.png", "results/table3_pid_none.h5", "results/a file & more.csv"} <= texts
    for href, text in page.anchors:  # each link shows the path it goes to (or wraps its image)
        assert unquote(href) == text or (text == "" and href == "fig8_stst_pid.png")
    html = out.read_text()
    assert '<a href="results/table3_pid_none.h5">results/table3_pid_none.h5</a>' in html
    assert "2.5 MB" in html and "<td>11 B</td>" in html
    assert '<img src="fig8_stst_pid.png"' in html


def test_links_are_relative_to_the_folder_of_the_report(tmp_path):
    figure, h5, _ = _files(tmp_path / "run")
    report = Report("Nested")
    report.figure(figure, "Figure 8")
    report.files("Results", [h5])
    out = tmp_path / "pages" / "report.html"
    report.write(out)
    page = _parse(out)
    urls = {url for _, url in page.refs}
    assert urls == {"../run/fig8_stst_pid.png", "../run/results/table3_pid_none.h5"}
    assert all((out.parent / unquote(u)).is_file() for u in urls)


def test_a_missing_file_is_refused_and_nothing_is_written(tmp_path):
    report = Report("Broken")
    report.figure("fig9.png", "Figure 9")
    report.files("Results", ["results/missing.h5"])
    out = tmp_path / "report.html"
    with pytest.raises(FileNotFoundError, match=r"2 linked file\(s\).*fig9.png, results/missing.h5"):
        report.write(out)
    assert not out.exists()


def test_a_missing_file_can_be_a_warning(tmp_path):
    report = Report("Broken")
    report.files("Results", ["results/missing.h5"])
    out = tmp_path / "report.html"
    with pytest.warns(ReportLinkWarning, match="results/missing.h5"):
        report.write(out, missing="warn")
    assert "missing" in out.read_text()


def test_linked_lists_every_figure_and_file(tmp_path):
    report = Report("R")
    report.heading("A")
    report.figure("a.png", "A")
    report.files("F", ["x.h5", "y.h5"], base="results")
    assert [p.as_posix() for p in report.linked()] == ["a.png", "results/x.h5", "results/y.h5"]
    assert report.linked(tmp_path)[0] == tmp_path / "a.png"


def test_text_is_escaped(tmp_path):
    report = Report("<T>")
    report.paragraph("a & b")
    report.table("c", ["<h>"], [[1.234, None]])
    report.write(tmp_path / "r.html")
    html = (tmp_path / "r.html").read_text()
    assert "&lt;T&gt;" in html and "a &amp; b" in html and "&lt;h&gt;" in html and "1.23" in html
