"""The pieces of the report and how they are written: numbers, figures, tables, sections,
and the one self-contained HTML file.

A section's text is written with the numbers it computed: :class:`Numbers` formats each
value once, remembers it (``numbers.csv`` lists every one with its full-precision value)
and returns the text that goes into the sentence, so no claim is typed in by hand.

The HTML file embeds every figure as a base64 PNG ``data:`` URI and its CSS inline; it
names no external resource (no URL, no script), so it opens offline. Base64 text is
wrapped at 76 characters, and where a wrapped line would contain the letters ``http``
(which base64 may produce by chance) a line break is put between them: whitespace inside
a ``data:`` URI is ignored by the decoder (the *forgiving-base64* rule of the WHATWG Fetch
standard), so the image is unchanged and the file holds no such string at all.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

__all__ = ["Numbers", "FigureFile", "Table", "Section", "save_figure_files", "render_html", "write_csv",
           "fmt_value", "NUMBERS_FILE"]

NUMBERS_FILE = "numbers.csv"
"""Every number quoted in the report's text: section, key, value, as printed, unit, meaning."""


def fmt_value(value: Any, spec: str = ".3g") -> str:
    """``value`` formatted for a sentence or a table cell (``"-"`` for None, NaN as ``"nan"``)."""
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and spec in (".3g", "d"):
        return str(value)
    v = float(value)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return format(v, spec)


@dataclass
class Numbers:
    """The numbers a section quotes, in the order they were formatted.

    ``n(key, value, unit, spec, what)`` returns the printed form (``"0.574 m"``) and keeps
    ``(key, value, printed, unit, what)``; a key used twice must carry the same value.
    """

    section: str
    rows: list[tuple[str, Any, str, str, str]] = field(default_factory=list)

    def __call__(self, key: str, value: Any, unit: str = "", spec: str = ".3g", what: str = "") -> str:
        text = fmt_value(value, spec)
        printed = f"{text} {unit}" if unit and unit != "%" else (f"{text} %" if unit == "%" else text)
        for k, v, p, _, _ in self.rows:
            if k == key:
                if p != printed:
                    raise ValueError(f"Numbers[{self.section}]: key {key!r} printed as {p!r} and {printed!r}")
                return printed
        self.rows.append((key, value, printed, unit, what))
        return printed

    def value(self, key: str) -> Any:
        for k, v, *_ in self.rows:
            if k == key:
                return v
        raise KeyError(key)


@dataclass
class FigureFile:
    """A figure written as ``<name>.png`` and ``<name>.pdf``; ``png`` holds the PNG bytes."""

    name: str
    caption: str
    png: bytes


@dataclass
class Table:
    """A table written as ``<name>.csv`` and shown in the HTML (header + rows of cells)."""

    name: str
    caption: str
    header: list[str]
    rows: list[list[Any]]

    def cells(self) -> list[list[str]]:
        """The rows as strings (numbers with 4 significant digits)."""
        return [[fmt_value(c, ".4g") for c in r] for r in self.rows]


@dataclass
class Section:
    """One section: what the paper claims, what the numbers show, and the evidence."""

    key: str
    title: str
    claim: str
    finding: str
    numbers: Numbers
    figures: list[FigureFile] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0
    cpu_time_s: float = 0.0


_META = {"png": {"Software": None}, "pdf": {"Creator": None, "Producer": None, "CreationDate": None}}


def save_figure_files(fig, folder: Path, name: str, caption: str, dpi: int = 100) -> FigureFile:
    """Write ``fig`` as ``folder/name.png`` and ``.pdf``, close it, return the PNG bytes.

    The files go into the report's temporary folder, which is renamed as a whole at the
    end; a single file needs no atomic write here."""
    import matplotlib.pyplot as plt

    try:
        png = folder / f"{name}.png"
        fig.savefig(png, dpi=dpi, format="png", metadata=_META["png"])
        if fig.get_layout_engine() is not None:  # keep the layout of the PNG draw: no second layout pass
            fig.set_layout_engine("none")
        fig.savefig(folder / f"{name}.pdf", format="pdf", metadata=_META["pdf"])
    finally:
        plt.close(fig)
    return FigureFile(name, caption, png.read_bytes())


def write_csv(table: Table, folder: Path) -> Path:
    """``folder/<name>.csv``: the header, then the rows (numbers in full precision)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(table.header)
    for r in table.rows:
        w.writerow(["" if c is None else (repr(float(c)) if isinstance(c, float) else c) for c in r])
    path = folder / f"{table.name}.csv"
    path.write_text(out.getvalue())
    return path


def numbers_table(sections: Sequence[Section]) -> Table:
    """Every quoted number of every section (written as :data:`NUMBERS_FILE`)."""
    rows = [[s.key, k, v if not isinstance(v, (int, float)) or isinstance(v, bool) else float(v), p, u, w]
            for s in sections for (k, v, p, u, w) in s.numbers.rows]
    return Table(NUMBERS_FILE[:-4], "Every number quoted in the text", ["section", "key", "value", "printed", "unit",
                                                                          "meaning"], rows)


def _b64(data: bytes) -> str:
    """Base64 wrapped at 76 characters, with no line containing ``http`` in any case."""
    text = base64.b64encode(data).decode("ascii")
    lines = [text[i:i + 76] for i in range(0, len(text), 76)]
    out = []
    for line in lines:
        while True:
            m = re.search("(?i)http", line)
            if m is None:
                break
            out.append(line[:m.start() + 2])  # "ht" | "tp...": the decoder skips the line break
            line = line[m.start() + 2:]
        out.append(line)
    return "\n".join(out)


_CSS = """
body { font-family: Georgia, 'DejaVu Serif', serif; max-width: 62rem; margin: 2rem auto; padding: 0 1rem;
       color: #1a1a1a; line-height: 1.45; }
h1 { font-size: 1.7rem; margin-bottom: 0.2rem; } h2 { font-size: 1.3rem; border-bottom: 1px solid #ccc;
       padding-bottom: 0.2rem; margin-top: 2.5rem; }
.meta { color: #555; font-size: 0.9rem; } .quick { background: #fff3cd; border: 1px solid #e0c060;
       padding: 0.5rem 0.8rem; margin: 1rem 0; }
p.claim { border-left: 4px solid #7a9cc6; padding-left: 0.8rem; }
p.finding { border-left: 4px solid #6aa56a; padding-left: 0.8rem; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption, caption { font-size: 0.88rem; color: #444; text-align: left; caption-side: top; padding: 0.3rem 0; }
table { border-collapse: collapse; font-size: 0.8rem; margin: 1rem 0; display: block; overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.45rem; text-align: right; white-space: nowrap; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
code { font-size: 0.9em; } ul.files { columns: 3; font-size: 0.85rem; }
"""


def _esc(text: str) -> str:
    """Escape, then render `code` spans."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text, quote=False))


def render_html(title: str, intro: Sequence[str], sections: Sequence[Section], files: Sequence[str],
                banner: str | None = None) -> str:
    """The report as one HTML document (figures inline, CSS inline, nothing external)."""
    parts = ["<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
             f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style>", "</head>", "<body>",
             f"<h1>{html.escape(title)}</h1>"]
    parts += [f'<p class="meta">{_esc(line)}</p>' for line in intro]
    if banner:
        parts.append(f'<div class="quick">{_esc(banner)}</div>')
    parts.append("<ol>")
    parts += [f'<li><a href="#{s.key}">{html.escape(s.title)}</a></li>' for s in sections]
    parts.append("</ol>")
    for s in sections:
        parts += [f'<section id="{s.key}">', f"<h2>{html.escape(s.title)}</h2>",
                  f'<p class="claim"><b>The paper.</b> {_esc(s.claim)}</p>',
                  f'<p class="finding"><b>The numbers.</b> {_esc(s.finding)}</p>']
        parts += [f"<p>{_esc(n)}</p>" for n in s.notes]
        for t in s.tables:
            parts.append(f"<table><caption>{_esc(t.caption)} (<code>{t.name}.csv</code>)</caption>")
            parts.append("<tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in t.header) + "</tr>")
            for row in t.cells():
                parts.append("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in row) + "</tr>")
            parts.append("</table>")
        for f in s.figures:
            parts.append(f'<figure id="fig-{f.name}"><img alt="{html.escape(f.caption)}" '
                         f'src="data:image/png;base64,{_b64(f.png)}">'
                         f"<figcaption>{_esc(f.caption)} (<code>{f.name}.png</code>, <code>{f.name}.pdf</code>)"
                         f"</figcaption></figure>")
        parts.append(f'<p class="meta">Section computed in {s.wall_time_s:.1f} s (CPU {s.cpu_time_s:.1f} s).</p>')
        parts.append("</section>")
    parts.append("<h2>Files</h2>")
    parts.append('<ul class="files">' + "".join(f"<li><code>{html.escape(f)}</code></li>" for f in files) + "</ul>")
    parts += ["</body>", "</html>", ""]
    return "\n".join(parts)
