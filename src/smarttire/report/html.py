"""The self-contained HTML document of the report.

A report is a list of :class:`Section` (a title and HTML fragments: text,
tables, figures embedded as base64 PNG, interactive Plotly figures);
:func:`render_html` makes them one document with no reference to anything
outside it: when a section holds a Plotly figure, plotly.js is embedded once,
inline, so the file opens offline and requests nothing.
"""

from __future__ import annotations

import base64
import html
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from smarttire.io.outputs import HTML_MARK, PNG_MARK

if TYPE_CHECKING:
    import plotly.graph_objects as go
    from matplotlib.figure import Figure

__all__ = ["Section", "figure_png", "html_table", "plotly_div", "plotly_script", "render_html",
           "save_figure"]


def figure_png(fig: Figure) -> bytes:
    """The figure as PNG bytes, marked as smarttire's (:data:`~smarttire.io.outputs.PNG_MARK`)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata=dict(PNG_MARK))
    return buf.getvalue()


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write the figure as a PNG file (folders created; a temporary name, then
    renamed) and return its path."""
    from smarttire.io._files import atomic_paths

    path = Path(path)
    png = figure_png(fig)
    with atomic_paths(path) as (tmp,):
        tmp.write_bytes(png)
    return path


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em;border-bottom:2px solid #444}h2{font-size:1.3em;margin-top:2em;
border-bottom:1px solid #bbb}h3{font-size:1.1em}
table{border-collapse:collapse;margin:.6em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f0f0f0}td:first-child,th:first-child{text-align:left}
img{max-width:100%;height:auto;border:1px solid #ddd;margin:.5em 0}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.8em}
.note{color:#555;font-size:.9em}.warn{color:#a40}
"""


@dataclass
class Section:
    """A section of the HTML report: a title and HTML fragments (already escaped)."""

    title: str
    parts: list[str] = field(default_factory=list)
    level: int = 2
    #: True when a part is a Plotly figure (the document then embeds plotly.js).
    plotly: bool = False

    def add_text(self, text: str, css: str | None = None) -> Section:
        """Add a paragraph of plain text."""
        cls = f' class="{css}"' if css else ""
        self.parts.append(f"<p{cls}>{html.escape(text)}</p>")
        return self

    def add_figure(self, fig: Figure | bytes, alt: str) -> Section:
        """Add a figure (or PNG bytes), embedded as base64."""
        png = fig if isinstance(fig, bytes) else figure_png(fig)
        data = base64.b64encode(png).decode("ascii")
        self.parts.append(f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">')
        return self

    def add_plotly(self, fig: go.Figure, div_id: str) -> Section:
        """Add an interactive Plotly figure (``div_id``: its element's id, unique
        in the document); :func:`render_html` embeds plotly.js for it."""
        self.parts.append(plotly_div(fig, div_id))
        self.plotly = True
        return self

    def add_table(self, df: pd.DataFrame, float_format: str = "{:.4g}", index: bool = False,
                  caption: str | None = None) -> Section:
        """Add a table (cells escaped; floats formatted, NaN as –)."""
        self.parts.append(html_table(df, float_format, index, caption))
        return self


def _cell(value: Any, float_format: str) -> str:
    if isinstance(value, float | np.floating):
        return "–" if not math.isfinite(float(value)) else float_format.format(float(value))
    if value is None:
        return "–"
    return html.escape(str(value))


def html_table(df: pd.DataFrame, float_format: str = "{:.4g}", index: bool = False,
               caption: str | None = None) -> str:
    """A pandas table as an escaped HTML ``<table>``."""
    if index:
        df = df.reset_index()
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{_cell(v, float_format)}</td>" for v in row) + "</tr>"
        for row in df.itertuples(index=False)
    )
    cap = f"<caption>{html.escape(caption)}</caption>" if caption else ""
    return f"<table>{cap}<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def plotly_script() -> str:
    """plotly.js as one inline ``<script>`` element (the library itself, embedded)."""
    from plotly.offline import get_plotlyjs

    return f'<script type="text/javascript">{get_plotlyjs()}</script>'


def plotly_div(fig: go.Figure, div_id: str) -> str:
    """The figure as an HTML ``<div>`` and the script that draws it; plotly.js
    itself is not included (:func:`plotly_script`, once, before it)."""
    return str(fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id,
                           config={"displaylogo": False, "responsive": True}))


def render_html(title: str, sections: Sequence[Section], intro: str | None = None) -> str:
    """The whole report as one HTML document with no external resource.

    No script either, unless a section holds a Plotly figure
    (:meth:`Section.add_plotly`): then plotly.js is embedded once, in the head.
    """
    library = plotly_script() if any(s.plotly for s in sections) else ""
    out = [
        "<!DOCTYPE html>",
        f'<html lang="en"><head><meta charset="utf-8">{HTML_MARK}',  # smarttire's mark
        f"<title>{html.escape(title)}</title><style>{_CSS}</style>{library}</head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    if intro:
        out.append(f'<p class="note">{html.escape(intro)}</p>')
    toc = [s for s in sections if s.level == 2]
    if len(toc) > 2:
        out.append("<p>" + " · ".join(html.escape(s.title) for s in toc) + "</p>")
    for s in sections:
        out.append(f"<h{s.level}>{html.escape(s.title)}</h{s.level}>")
        out.extend(s.parts)
    out.append("</body></html>")
    return "\n".join(out)
