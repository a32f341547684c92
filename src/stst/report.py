"""A self-contained HTML report: text, tables (simulated beside the paper) and figures.

Figures and files are linked by their paths relative to the report's folder
(given relative to it, or absolute), each link names its file, and
:meth:`Report.write` refuses to write a page with a link that does not resolve.

Examples
--------
>>> import tempfile, pathlib
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> _ = (folder / "results").mkdir(), (folder / "results" / "run.h5").write_bytes(b"x" * 2048)
>>> report = Report("Demo")
>>> report.paragraph("Numbers & <figures>.")
>>> report.table("T", ["a", "b"], [[1, 2.5]])
>>> report.files("Results", [folder / "results" / "run.h5"])
>>> report.write(folder / "report.html")
>>> page = (folder / "report.html").read_text()
>>> "&amp; &lt;figures&gt;" in page, '<a href="results/run.h5">results/run.h5</a>' in page
(True, True)
"""

from __future__ import annotations

import html
import os
import warnings
from collections.abc import Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from urllib.parse import quote

from stst.errors import check_choice
from stst.results import atomic_path

__all__ = ["Report", "ReportLinkWarning", "file_size"]

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto; line-height: 1.45; color: #222; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2rem; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #bbb; padding: 0.25rem 0.6rem; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
caption { caption-side: top; text-align: left; font-weight: 600; padding-bottom: 0.3rem; }
figure { margin: 1rem 0; } figure img { max-width: 100%; } figcaption { font-size: 0.85rem; color: #555; }
table.files td:first-child { font-family: ui-monospace, monospace; }
.note { background: #fff8e0; border-left: 4px solid #e0b000; padding: 0.5rem 0.8rem; }
footer { margin-top: 3rem; font-size: 0.8rem; color: #777; }
"""


class ReportLinkWarning(UserWarning):
    """A report links a file that does not exist (written with ``missing="warn"``).

    Examples
    --------
    >>> issubclass(ReportLinkWarning, UserWarning)
    True
    """


def file_size(n_bytes: int) -> str:
    """A file size for people: bytes, kB, MB or GB (powers of 1000).

    Examples
    --------
    >>> file_size(512), file_size(2_345), file_size(9_187_150)
    ('512 B', '2.3 kB', '9.2 MB')
    """
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n_bytes >= scale:
            return f"{n_bytes / scale:.1f} {unit}"
    return f"{n_bytes} B"


@dataclass(frozen=True)
class _Link:
    """A file the page links to: where it is, and how to show it."""

    path: Path
    base: Path | None  # folder a relative ``path`` is relative to; None: the report's folder

    def target(self, folder: Path) -> Path:
        return self.path if self.path.is_absolute() else (self.base or folder) / self.path

    def href(self, folder: Path) -> str:
        """The path relative to the report's folder, with ``/`` separators."""
        return Path(os.path.relpath(self.target(folder), folder)).as_posix()


@dataclass(frozen=True)
class _Figure:
    link: _Link
    caption: str

    def links(self) -> list[_Link]:
        return [self.link]

    def render(self, folder: Path) -> str:
        rel = self.link.href(folder)
        url, text = html.escape(quote(rel)), html.escape(rel)
        return (
            f'<figure><a href="{url}"><img src="{url}" alt="{html.escape(self.caption)}"></a>'
            f'<figcaption>{html.escape(self.caption)} (<a href="{url}">{text}</a>)</figcaption></figure>'
        )


@dataclass(frozen=True)
class _Files:
    title: str
    items: tuple[_Link, ...]

    def links(self) -> list[_Link]:
        return list(self.items)

    def render(self, folder: Path) -> str:
        rows = []
        for link in self.items:
            rel, target = link.href(folder), link.target(folder)
            size = file_size(target.stat().st_size) if target.is_file() else "missing"
            rows.append(
                f'<tr><td><a href="{html.escape(quote(rel))}">{html.escape(rel)}</a></td>'
                f"<td>{html.escape(size)}</td></tr>"
            )
        return (
            f'<table class="files"><caption>{html.escape(self.title)}</caption>'
            f"<tr><th>file</th><th>size</th></tr>{''.join(rows)}</table>"
        )


def _cell(value) -> str:
    if isinstance(value, float):
        return f"{value:.2f}"
    return html.escape("—" if value is None else str(value))


@dataclass
class Report:
    """An HTML report built section by section.

    Parameters
    ----------
    title : str
        Page title.

    Examples
    --------
    >>> r = Report("Results")
    >>> r.heading("Table 3")
    >>> r.figure("fig.png", "Figure 8")
    >>> [link.as_posix() for link in r.linked()]
    ['fig.png']
    """

    title: str
    _parts: list = field(default_factory=list)

    def heading(self, text: str) -> None:
        """Start a section."""
        self._parts.append(f"<h2>{html.escape(text)}</h2>")

    def paragraph(self, text: str, note: bool = False) -> None:
        """Add a paragraph (escaped); ``note=True`` highlights it."""
        css = ' class="note"' if note else ""
        self._parts.append(f"<p{css}>{html.escape(text)}</p>")

    def table(self, caption: str, headers: list[str], rows: list[list]) -> None:
        """Add a table; floats are shown with two decimals."""
        head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
        body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>" for row in rows)
        self._parts.append(f"<table><caption>{html.escape(caption)}</caption><tr>{head}</tr>{body}</table>")

    def figure(self, path: str | Path, caption: str) -> None:
        """Add an image, linked to itself and named in its caption.

        Parameters
        ----------
        path : str or pathlib.Path
            The image file, relative to the report's folder or absolute; the
            page refers to it by its path relative to the report's folder.
        caption : str
            Caption (the caller adds the paper's figure number).
        """
        self._parts.append(_Figure(_Link(Path(path), None), caption))

    def files(self, title: str, paths: Iterable[str | Path], base: str | Path | None = None) -> None:
        """Add a table of links to files, each named by its relative path, with its size.

        Parameters
        ----------
        title : str
            Caption of the table.
        paths : iterable of str or pathlib.Path
            The files: absolute, or relative to ``base``.
        base : str or pathlib.Path, optional
            The folder relative ``paths`` start from; by default the report's
            own folder.

        Examples
        --------
        >>> r = Report("Results")
        >>> r.files("Results", ["results/table3_pid_none.h5"], base="/data/run")
        >>> [p.as_posix() for p in r.linked("/data/run")]
        ['/data/run/results/table3_pid_none.h5']
        """
        base_path = None if base is None else Path(base)
        self._parts.append(_Files(title, tuple(_Link(Path(p), base_path) for p in paths)))

    def linked(self, folder: str | Path | None = None) -> list[Path]:
        """Every file the page links or embeds, in order.

        Parameters
        ----------
        folder : str or pathlib.Path, optional
            The report's folder: paths given relative to it are returned joined
            to it; without it they are returned as given.

        Returns
        -------
        list of pathlib.Path
        """
        links = [link for part in self._parts if not isinstance(part, str) for link in part.links()]
        if folder is None:
            return [link.path if link.base is None else link.base / link.path for link in links]
        return [link.target(Path(folder)) for link in links]

    def write(self, path: str | Path, missing: str = "raise") -> None:
        """Write the page atomically to ``path``, after checking that every link resolves.

        Parameters
        ----------
        path : str or pathlib.Path
            The HTML file; links are written relative to its folder.
        missing : {'raise', 'warn'}
            What to do when a linked or embedded file does not exist:
            raise :class:`FileNotFoundError` (nothing is written) or emit a
            :class:`ReportLinkWarning` and write the page anyway.

        Raises
        ------
        FileNotFoundError
            A linked file is missing and ``missing='raise'``; the message lists them all.
        """
        from stst import __version__

        check_choice("missing", missing, ("raise", "warn"))
        path = Path(path)
        folder = path.parent
        absent = [p for p in self.linked(folder) if not p.is_file()]
        if absent:
            names = ", ".join(Path(os.path.relpath(p, folder)).as_posix() for p in absent)
            message = f"report {path}: {len(absent)} linked file(s) not found relative to {folder}: {names}"
            if missing == "raise":
                raise FileNotFoundError(message)
            warnings.warn(message, ReportLinkWarning, stacklevel=2)
        body = "\n".join(part if isinstance(part, str) else part.render(folder) for part in self._parts)
        stamp = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
        page = (
            f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{html.escape(self.title)}</h1>"
            + body
            + f"<footer>stst {html.escape(__version__)}, generated {stamp}</footer></body></html>"
        )
        with atomic_path(path) as tmp:
            tmp.write_text(page, encoding="utf-8")
