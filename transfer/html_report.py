"""Report documents: one list of blocks, written as report.md and as a self-contained report.html.

    doc = [Heading(1, "Trot vs DR"), Paragraph("Pooled rows (member `all`) mix members."),
           Table(["member", "success", "speed cm/s"], [["rocks", "95% [80–99]", "8.1 [7.0–9.2]"]]),
           Image("success_by_member.png"), Items(["robustness.png: not drawn"])]
    md_path, html_path = write_documents(doc, out_dir)     # out_dir/report.md, out_dir/report.html

The reports (`transfer.report`, `transfer.residual.report`, `sysid.report`) build their
content once as blocks; Markdown and HTML are two renderings of the same blocks, so the
page holds every heading, row and plot of the Markdown file.

Markdown: GitHub tables, images by their path relative to out_dir. HTML: one file that
reads offline and alone: every image is read from out_dir and inlined as a base64 `data:`
URI (PNG or SVG); the CSS and the sort script are inline; no font, script or style is
loaded from anywhere. An image whose file is missing becomes a line saying so (and a
warning), never a broken link.

Inline markup, in both renderings: `code` and [text](href) only; everything else is
text, HTML-escaped. Table cells are text: an interval such as "95% [80–99]" stays one
cell. A column whose cells all start with a number (or are "-" / empty) is numeric: its
cells are right-aligned and sort by that leading number, placeholders last. Cells keep
to one line unless longer than `WRAP` characters (a note). Clicking a column header
sorts the rows by it, clicking again reverses (a few lines of inline JavaScript; the
table reads in its written order without it).
"""

from __future__ import annotations

import base64
import html
import logging
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

logger = logging.getLogger(__name__)

WRAP = 24
"""Text cells longer than this [characters] may wrap; shorter ones (intervals) stay on one line."""
PLACEHOLDERS = ("", "-")
"""Cells that stand for a missing number: they do not make a column textual."""
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_INLINE = re.compile(r"`([^`]+)`|\[([^\]]+)\]\(([^)\s]+)\)")
_MIME = {".png": "image/png", ".svg": "image/svg+xml", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}


@dataclass(frozen=True)
class Heading:
    level: int
    """1 (the title) to 4."""
    text: str


@dataclass(frozen=True)
class Paragraph:
    text: str


@dataclass(frozen=True)
class Items:
    """A bulleted list."""

    items: Sequence[str]


@dataclass(frozen=True)
class Table:
    """A header and rows of text cells, every row as long as the header."""

    header: Sequence[str]
    rows: Sequence[Sequence[str]]

    def __post_init__(self) -> None:
        for i, row in enumerate(self.rows):
            if len(row) != len(self.header):
                raise ValueError(f"table row {i} has {len(row)} cells, the header {len(self.header)}: {list(row)}")


@dataclass(frozen=True)
class Image:
    """An image file; path relative to the report's folder."""

    path: str
    alt: str = ""


Block = Heading | Paragraph | Items | Table | Image


def to_markdown(doc: Sequence[Block]) -> str:
    return "\n\n".join(_md(b) for b in doc) + "\n"


def _md(b: Block) -> str:
    if isinstance(b, Heading):
        return "#" * b.level + " " + b.text
    if isinstance(b, Paragraph):
        return b.text
    if isinstance(b, Items):
        return "\n".join(f"- {t}" for t in b.items)
    if isinstance(b, Table):
        def line(cells):
            return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"
        return "\n".join([line(b.header), "|" + "---|" * len(b.header)] + [line(r) for r in b.rows])
    return f"![{b.alt or Path(b.path).stem}]({b.path})"


def numeric_columns(table: Table) -> list[bool]:
    """Per column: every cell starts with a number or is a placeholder, and one does."""
    out = []
    for j in range(len(table.header)):
        cells = [str(r[j]).strip() for r in table.rows]
        filled = [c for c in cells if c not in PLACEHOLDERS]
        out.append(bool(filled) and all(_NUMBER.match(c) for c in filled))
    return out


def _inline(text: str) -> str:
    out, pos = [], 0
    for m in _INLINE.finditer(text):
        out.append(html.escape(text[pos:m.start()]))
        if m.group(1) is not None:
            out.append(f"<code>{html.escape(m.group(1))}</code>")
        else:
            out.append(f'<a href="{html.escape(m.group(3))}">{html.escape(m.group(2))}</a>')
        pos = m.end()
    return "".join(out) + html.escape(text[pos:])


def _html_table(t: Table) -> str:
    num = numeric_columns(t)

    def cls(j, text=""):
        return ' class="num"' if num[j] else ' class="long"' if len(text) > WRAP else ""
    head = "".join(f'<th{cls(j)} title="sort">{html.escape(str(h))}</th>' for j, h in enumerate(t.header))
    body = "\n".join("<tr>" + "".join(f"<td{cls(j, str(c))}>{html.escape(str(c))}</td>" for j, c in enumerate(r))
                     + "</tr>" for r in t.rows)
    return (f'<div class="wide"><table class="sortable">\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n'
            "</tbody>\n</table></div>")


def _html_image(b: Image, folder: Path) -> str:
    path = folder / b.path
    mime = _MIME.get(path.suffix.lower())
    alt = b.alt or path.stem
    if mime is None or not path.is_file():
        logger.warning("%s: %s; left out of the HTML report", path, "not a file" if mime else "not PNG, SVG or JPEG")
        return f"<p class=\"missing\">{html.escape(b.path)}: missing</p>"
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:{mime};base64,{data}" alt="{html.escape(alt)}">'
            f"<figcaption>{html.escape(b.path)}</figcaption></figure>")


def _html_block(b: Block, folder: Path) -> str:
    if isinstance(b, Heading):
        return f"<h{b.level}>{_inline(b.text)}</h{b.level}>"
    if isinstance(b, Paragraph):
        return f"<p>{_inline(b.text)}</p>"
    if isinstance(b, Items):
        return "<ul>" + "".join(f"<li>{_inline(t)}</li>" for t in b.items) + "</ul>"
    if isinstance(b, Table):
        return _html_table(b)
    return _html_image(b, folder)


STYLE = """
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #222; margin: 0; }
main { max-width: 1100px; margin: 0 auto; padding: 1em 1.5em 3em; }
h1 { font-size: 1.6em; } h2 { margin-top: 1.8em; border-bottom: 1px solid #ddd; } h3 { margin-top: 1.4em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 13px; }
th, td { border: 1px solid #d0d0d0; padding: 3px 8px; text-align: left; vertical-align: top; white-space: nowrap; }
td.long { white-space: normal; min-width: 10em; }
.wide { overflow-x: auto; }
th { background: #f2f2f2; cursor: pointer; user-select: none; }
th[data-dir="asc"]::after { content: " \\25B2"; } th[data-dir="desc"]::after { content: " \\25BC"; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
tbody tr:nth-child(even) { background: #fafafa; }
code { background: #f2f2f2; padding: 0 3px; border-radius: 3px; }
figure { margin: 1em 0; } img { max-width: 100%; } figcaption { color: #666; font-size: 12px; }
.missing { color: #a00; }
"""

SORT_SCRIPT = """
document.querySelectorAll("table.sortable th").forEach(function (th) {
  th.addEventListener("click", function () {
    var body = th.closest("table").tBodies[0], col = th.cellIndex, num = th.classList.contains("num");
    var dir = th.dataset.dir === "asc" ? -1 : 1;
    th.parentNode.querySelectorAll("th").forEach(function (h) { delete h.dataset.dir; });
    th.dataset.dir = dir === 1 ? "asc" : "desc";
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = a.cells[col].textContent.trim(), y = b.cells[col].textContent.trim();
      if (!num) return dir * x.localeCompare(y, undefined, {numeric: true});
      var p = parseFloat(x), q = parseFloat(y);
      if (isNaN(p) || isNaN(q)) return isNaN(p) - isNaN(q);  // placeholders last either way
      return dir * (p - q);
    });
    rows.forEach(function (r) { body.appendChild(r); });
  });
});
"""


def to_html(doc: Sequence[Block], folder: Path) -> str:
    """One self-contained page; images are read from folder (the report's folder)."""
    title = next((b.text for b in doc if isinstance(b, Heading)), "report")
    body = "\n".join(_html_block(b, Path(folder)) for b in doc)
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{html.escape(re.sub(r'`', '', title))}</title>\n<style>{STYLE}</style>\n</head>\n"
            f"<body>\n<main>\n{body}\n</main>\n<script>{SORT_SCRIPT}</script>\n</body>\n</html>\n")


def write_documents(doc: Sequence[Block], folder: Path, stem: str = "report") -> tuple[Path, Path]:
    """Write folder/{stem}.md and folder/{stem}.html (images already in folder); returns both paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    md, page = folder / f"{stem}.md", folder / f"{stem}.html"
    md.write_bytes(to_markdown(doc).encode("utf-8"))  # UTF-8 whatever the locale: cells hold "–", "±"
    page.write_bytes(to_html(doc, folder).encode("utf-8"))
    logger.info("wrote %s and %s", md, page.name)
    return md, page
