"""Render report sections as Markdown (figures linked) and as one self-contained HTML page
(figures embedded as base64 PNG, no external files). The HTML page renders the same Markdown text
(markdown-it-py, CommonMark with tables; raw HTML in the text is escaped, never passed through), so
the page shows what the Markdown report says: headings, lists and emphasis, not their syntax."""

from __future__ import annotations

import base64
import html
import os
from pathlib import Path

import pandas as pd
from markdown_it import MarkdownIt

from ..io import read_bytes
from .build import Section

_MARKDOWN = MarkdownIt("commonmark", {"html": False}).enable("table")

CSS = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;font-size:13px;margin:.6em 0}
td,th{border:1px solid #ccc;padding:3px 7px;text-align:right}
th{background:#f3f3f3}img{max-width:100%;border:1px solid #eee}pre{background:#f7f7f7;padding:1em;overflow-x:auto}
h2{border-bottom:1px solid #ddd;padding-bottom:.2em}"""


def _cell(value) -> str:
    """A number as a reader wants it: whole numbers without ``.0``, others to 4 significant digits."""
    if isinstance(value, bool) or value is None:
        return "" if value is None else str(value)
    if isinstance(value, float):
        if value != value:  # NaN: an empty cell
            return ""
        if value.is_integer() and abs(value) < 1e12:
            return str(int(value))
        return f"{value:.0f}" if abs(value) >= 1e4 else f"{value:.4g}"
    return str(value)


def display_table(table: pd.DataFrame) -> pd.DataFrame:
    """The table as the report shows it: a named index becomes a column and a plain 0, 1, 2 index is
    left out, one header row (no empty row for an index or column-axis name), every cell a string."""
    t = table if isinstance(table.index, pd.RangeIndex) else table.reset_index()
    t = t.reset_index(drop=True)
    if isinstance(t.columns, pd.MultiIndex):
        t.columns = [" ".join(str(p) for p in col if str(p)) for col in t.columns]
    t.columns = [str(c) for c in t.columns]
    t.columns.name = None
    return t.map(_cell)


def to_markdown(title: str, intro: str, sections: list[Section], base: Path) -> str:
    lines = [f"# {title}", "", intro, ""]
    for s in sections:
        lines += [f"## {s.title}", ""]
        for t in s.text:
            lines += [t, ""]
        for name, table in s.tables:
            lines += [f"**{name}**", "", display_table(table).to_markdown(index=False), ""]
        for caption, path in s.figures:
            if Path(path).exists():
                lines += [f"![{caption}]({os.path.relpath(path, base)})", ""]
        if s.code:
            lines += ["```yaml", s.code.rstrip(), "```", ""]
    return "\n".join(lines)


def _image(path: Path) -> str:
    data = base64.b64encode(read_bytes(path)).decode()
    return f'<img src="data:image/png;base64,{data}">'


def to_html(title: str, intro: str, sections: list[Section]) -> str:
    parts = [
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{CSS}</style></head><body><h1>{html.escape(title)}</h1>{_MARKDOWN.render(intro)}"
    ]
    for s in sections:
        parts.append(f"<h2>{html.escape(s.title)}</h2>")
        for t in s.text:
            parts.append(_MARKDOWN.render(t))
        for name, table in s.tables:
            parts.append(f"<h4>{html.escape(name)}</h4>{display_table(table).to_html(border=0, index=False)}")
        for caption, path in s.figures:
            if Path(path).exists():
                parts.append(f"<figure>{_image(path)}<figcaption>{html.escape(caption)}</figcaption></figure>")
        if s.code:
            parts.append(f"<pre>{html.escape(s.code)}</pre>")
    parts.append("</body></html>")
    return "\n".join(parts)
