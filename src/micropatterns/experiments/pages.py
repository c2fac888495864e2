"""HTML pages and text tables of the experiments."""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from typing import Sequence

# ------------------------------------------------------------------------------ tables

@dataclass
class Table:
    """A table of a page: column names and rows of cells (numbers are formatted)."""

    header: Sequence[str]
    rows: Sequence[Sequence]


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return " / ".join(_cell(x) for x in v)
    return str(v)


def metrics_table(rows: Sequence[dict], variants: Sequence[str], key: str = "color_rmse_srgb",
                  labels: dict | None = None, names: bool = True) -> Table:
    """One line per footprint: pixels, samples per pixel and ``row[key]`` of each variant
    (column ``"name: words"`` where ``labels`` has words for it; the words alone when ``names``
    is False, for a page without the variants' short names)."""
    columns = [(f"{v}: {labels[v]}" if names else labels[v]) if labels and v in labels else v for v in variants]
    return Table(["footprint", "pixels", "spp", *columns],
                 [[r["footprint"], r["pixels"], r.get("spp", ""), *(r[key][v] for v in variants)] for r in rows])


def moments_table(rows: Sequence[dict]) -> Table:
    """One line per footprint: the moment errors per channel (in σ, or σ² for the variance)."""
    return Table(["footprint", "mean RMSE / sigma", "std RMSE / sigma", "var RMSE / sigma^2"],
                 [[r["footprint"], r["mean_rmse"], r["std_rmse"], r["var_rmse"]] for r in rows])


def text_table(table: Table) -> str:
    """A table as aligned plain text, for terminals."""
    cells = [list(map(str, table.header))] + [[_cell(v) for v in row] for row in table.rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(cells[0]))]
    # Names read best left-aligned, numbers right-aligned.
    lines = ["  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths)))
             for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


# ------------------------------------------------------------------------------ pages

@dataclass
class Figure:
    """An image (PNG or SVG, path relative to the page) and its caption."""

    src: str
    caption: str = ""


@dataclass
class Section:
    """A titled part of a page: a paragraph, links, figures and an optional table."""

    title: str
    text: str = ""
    figures: Sequence[Figure] = field(default_factory=list)
    table: Table | None = None
    links: Sequence[tuple[str, str]] = field(default_factory=list)


_CSS = """
body { font-family: sans-serif; margin: 2em; color: #141414; max-width: 1400px; }
figure { margin: 1em 0 2em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; image-rendering: pixelated; }
figcaption { font-size: 0.9em; color: #444; margin-top: 0.3em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.6em; text-align: right; }
th { background: #f2f2f2; }
"""


def _html_table(t: Table) -> str:
    esc = html.escape
    head = "".join(f"<th>{esc(str(h))}</th>" for h in t.header)
    body = "".join("<tr>" + "".join(f"<td>{esc(_cell(v))}</td>" for v in row) + "</tr>" for row in t.rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def index_html(title: str, sections: Sequence[Section]) -> str:
    """A standalone HTML page showing figures with captions and tables.

    Parameters
    ----------
    title : str
    sections : list of Section

    Returns
    -------
    str
        HTML5 text; every user-supplied string is escaped, images are linked (click for
        full size), not embedded.
    """
    esc = html.escape
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{esc(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{esc(title)}</h1>"]
    for s in sections:
        parts.append(f"<h2>{esc(s.title)}</h2>")
        if s.text:
            parts.append(f"<p>{esc(s.text)}</p>")
        if s.links:
            items = "".join(f'<li><a href="{esc(href, quote=True)}">{esc(text)}</a></li>' for href, text in s.links)
            parts.append(f"<ul>{items}</ul>")
        for f in s.figures:
            src = esc(f.src, quote=True)
            parts.append(f'<figure><a href="{src}"><img src="{src}" alt="{esc(f.caption, quote=True)}"></a>'
                         f"<figcaption>{esc(f.caption)}</figcaption></figure>")
        if s.table is not None:
            parts.append(_html_table(s.table))
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
