"""Interactive figures of a per-revolution table (Plotly): zoom, pan and hover.

:func:`figure_interactive` draws every estimate of a per-revolution table
against time or against the distance rolled, one panel per quantity on a
shared axis: the estimate, its ±2σ band where the table has the standard
deviation (``load_std``, ``slip_angle_std``, ``tread_depth_std``,
``load_revolution_std``), the label where the table has one (``true_load``
… of :func:`smarttire.pipeline.evaluate`, or :func:`label_columns` of a
recording), and the flagged revolutions as red crosses whose hover names the
flags. :func:`interactive_html` makes them one HTML document with plotly.js
embedded (:func:`smarttire.report.html.render_html`), so it opens offline and
makes no network request.

The paper's figures stay PNG (:mod:`smarttire.report.figures`); these are for
looking into a drive.
"""

from __future__ import annotations

import html
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from smarttire.io._files import atomic_paths
from smarttire.recording import Recording
from smarttire.report.html import Section, render_html
from smarttire.units import count

if TYPE_CHECKING:
    import plotly.graph_objects as go

__all__ = [
    "LABELS",
    "PANELS",
    "distance_rolled",
    "figure_interactive",
    "has_labels",
    "interactive_html",
    "label_columns",
    "write_interactive",
]

#: The recording's label channels that :func:`label_columns` averages per
#: revolution, and the table column each becomes.
LABELS: dict[str, str] = {
    "load": "true_load",
    "load_dynamic": "true_load_dynamic",
    "slip_angle": "true_slip_angle",
    "tread_depth": "true_tread_depth",
}


@dataclass(frozen=True)
class Line:
    """One line of a panel: a table column, its legend name, its standard
    deviation's column (for the ±2σ band), and its colour."""

    column: str
    name: str
    std: str | None = None
    color: str = "#1f77b4"
    label: bool = False


@dataclass(frozen=True)
class Panel:
    """One panel: its axis title, the scale from the table's unit to the
    shown unit, and its lines (the first is the estimate flags are marked on)."""

    title: str
    unit: str
    scale: float
    lines: tuple[Line, ...]


#: The panels, top to bottom; a panel with no finite estimate is left out.
PANELS: tuple[Panel, ...] = (
    Panel("load", "kN", 1e-3, (
        Line("load", "load (tracked)", "load_std", "#1f77b4"),
        Line("load_revolution", "load per revolution", "load_revolution_std", "#aec7e8"),
        Line("load_contact_length", "load from contact length", None, "#2ca02c"),
        Line("true_load", "load label", None, "#000000", label=True),
        Line("true_load_dynamic", "dynamic load label", None, "#7f7f7f", label=True),
    )),
    Panel("slip angle", "deg", 1.0, (
        Line("slip_angle", "slip angle", "slip_angle_std", "#ff7f0e"),
        Line("true_slip_angle", "slip angle label", None, "#000000", label=True),
    )),
    Panel("tread depth", "mm", 1.0, (
        Line("tread_depth", "tread depth", "tread_depth_std", "#9467bd"),
        Line("true_tread_depth", "tread depth label", None, "#000000", label=True),
    )),
    Panel("speed", "km/h", 3.6, (
        Line("speed_from_period", "speed from the period", None, "#8c564b"),
        Line("speed", "wheel speed", None, "#000000"),
    )),
    Panel("contact length", "mm", 1e3, (
        Line("contact_length", "contact length", None, "#e377c2"),
    )),
)


def _values(table: pd.DataFrame, name: str | None) -> np.ndarray | None:
    if name is None or name not in table:
        return None
    values = pd.to_numeric(table[name], errors="coerce").to_numpy(dtype=np.float64)
    return values if np.isfinite(values).any() else None


def has_labels(table: pd.DataFrame) -> bool:
    """True when the table has a finite label column (``true_*``)."""
    return any(_values(table, column) is not None for column in table.columns
               if str(column).startswith("true_"))


def distance_rolled(table: pd.DataFrame) -> np.ndarray | None:
    """Distance rolled at each revolution's patch centre [m], from 0.

    The speed (the wheel speed ``speed``, else ``speed_from_period``) [m/s],
    integrated over the table's ``time`` [s] by the trapezoid rule; a
    revolution without speed takes it interpolated in time. None when the
    table has no finite speed or fewer than two finite times.
    """
    if "time" not in table or len(table) < 2:
        return None
    time = pd.to_numeric(table["time"], errors="coerce").to_numpy(dtype=np.float64)
    speed = _values(table, "speed")
    other = _values(table, "speed_from_period")
    if speed is None:
        speed = other
    elif other is not None:
        speed = np.where(np.isfinite(speed), speed, other)
    ok_time = np.isfinite(time)
    if speed is None or ok_time.sum() < 2:
        return None
    ok = np.isfinite(speed) & ok_time
    if not ok.any():
        return None
    time = np.interp(np.arange(time.size), np.flatnonzero(ok_time), time[ok_time])
    speed = np.interp(time, time[ok], speed[ok])
    step = 0.5 * (speed[1:] + speed[:-1]) * np.diff(time)
    return np.concatenate([[0.0], np.cumsum(step)])


def label_columns(recording: Recording, table: pd.DataFrame) -> pd.DataFrame:
    """The recording's labels averaged over each revolution of ``table``.

    Parameters
    ----------
    recording : Recording
        The drive the table was estimated from; its labels ``load`` [N],
        ``load_dynamic`` [N], ``slip_angle`` [deg], ``tread_depth`` [mm],
        columns or metadata constants.
    table : pandas.DataFrame
        Its per-revolution table (``time`` [s] of the patch centre and
        ``period`` [s]).

    Returns
    -------
    pandas.DataFrame
        One column ``true_X`` per label the recording has (:data:`LABELS`),
        aligned with ``table``: the mean over the revolution (the period
        centred on the patch), NaN where no sample falls in it.
    """
    time = recording.time
    centre = pd.to_numeric(table["time"], errors="coerce").to_numpy(dtype=np.float64)
    period = (pd.to_numeric(table["period"], errors="coerce").to_numpy(dtype=np.float64)
              if "period" in table else np.full(centre.size, np.nan))
    step = float(np.median(np.diff(time))) if time.size > 1 else 0.0
    half = np.where(np.isfinite(period), 0.5 * period, step)
    lo = np.searchsorted(time, centre - half, side="left")
    hi = np.searchsorted(time, centre + half, side="right")
    out: dict[str, np.ndarray] = {}
    for label, column in LABELS.items():
        if not recording.has(label):
            continue
        values = recording.value(label).astype(np.float64)
        cumulative = np.concatenate([[0.0], np.cumsum(np.nan_to_num(values))])
        counts = np.concatenate([[0], np.cumsum(np.isfinite(values))])
        ok = np.isfinite(centre) & np.isfinite(half)
        n = np.where(ok, counts[hi] - counts[lo], 0)
        total = np.where(ok, cumulative[hi] - cumulative[lo], 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[column] = np.where(n > 0, total / np.maximum(n, 1), np.nan)
    return pd.DataFrame(out, index=table.index)


def _flag_text(table: pd.DataFrame) -> np.ndarray:
    if "flags" not in table:
        return np.full(len(table), "", dtype=object)
    return table["flags"].fillna("").astype(str).to_numpy(dtype=object)


def _title(name: str | None, against: str, labelled: bool) -> str:
    head = "Estimates per revolution" + (" against the labels" if labelled else "")
    head += f", against {against}"
    return head + (f": {name}" if name else "")


def figure_interactive(table: pd.DataFrame, x: str = "time", name: str | None = None,
                       labels: pd.DataFrame | None = None,
                       legends: Mapping[str, str] | None = None) -> go.Figure:
    """Every estimate of a per-revolution table against time or distance.

    Parameters
    ----------
    table : pandas.DataFrame
        The per-revolution table (of :func:`smarttire.pipeline.estimate` or
        ``evaluate``, or read with :func:`smarttire.io.tables.read_table`),
        in its units (N, deg, mm, m, m/s).
    x : {"time", "distance"}
        The shared axis: the patch centre's ``time`` [s], or the distance
        rolled [m] (:func:`distance_rolled`).
    name : str, optional
        Of the drive, in the title.
    labels : pandas.DataFrame, optional
        ``true_*`` columns aligned with ``table`` (:func:`label_columns`),
        drawn as the labels; the table's own ``true_*`` columns are used
        otherwise.
    legends : mapping, optional
        Column → legend, in place of :data:`PANELS`' names (the methods that
        filled them: :func:`smarttire.report.legends.estimate_legends`).

    Returns
    -------
    plotly.graph_objects.Figure
        One panel per quantity with a finite estimate (load [kN], slip angle
        [deg], tread depth [mm], speed [km/h], contact length [mm]): each
        estimate with its ±2σ band when the table has its ``*_std``, the
        labels dashed, flagged revolutions as red crosses (hover: the flags).
        The title says "against the labels" only when a label is drawn.

    Raises
    ------
    ValueError
        If ``x`` is "distance" and the table has no speed
        (:func:`distance_rolled` is None), or ``x`` is neither.
    """
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    if labels is not None:
        table = table.drop(columns=[c for c in labels.columns if c in table]).join(labels)
    if x == "time":
        xs = pd.to_numeric(table["time"], errors="coerce").to_numpy(dtype=np.float64)
        x_title, against, x_format = "time [s]", "time", ".2f"
    elif x == "distance":
        dist = distance_rolled(table)
        if dist is None:
            raise ValueError("the table has no speed: no distance rolled to draw against")
        xs, x_title, against, x_format = dist, "distance rolled [m]", "distance", ".1f"
    else:
        raise ValueError(f"x is 'time' or 'distance', not {x!r}")
    panels = [p for p in PANELS if _values(table, p.lines[0].column) is not None
              or any(_values(table, line.column) is not None and not line.label
                     for line in p.lines)]
    labelled = any(_values(table, line.column) is not None
                   for p in panels for line in p.lines if line.label)
    title = _title(name, against, labelled)
    rows = max(len(panels), 1)
    fig = make_subplots(rows=rows, cols=1, shared_xaxes=True, vertical_spacing=0.04,
                        subplot_titles=[f"{p.title} [{p.unit}]" for p in panels] or None)
    flags = _flag_text(table)
    flagged = flags != ""
    revolution = (table["revolution"].to_numpy() if "revolution" in table
                  else np.arange(len(table)))
    for row, panel in enumerate(panels, start=1):
        first: np.ndarray | None = None
        for line in panel.lines:
            values = _values(table, line.column)
            if values is None:
                continue
            if legends and line.column in legends:
                line = replace(line, name=legends[line.column])
            y = values * panel.scale
            std = _values(table, line.std)
            if std is not None:
                upper, lower = y + 2 * std * panel.scale, y - 2 * std * panel.scale
                group = f"{line.column}-band"
                fig.add_trace(go.Scatter(x=xs, y=upper, mode="lines", line={"width": 0},
                                         showlegend=False, hoverinfo="skip",
                                         legendgroup=group), row=row, col=1)
                fig.add_trace(go.Scatter(x=xs, y=lower, mode="lines", line={"width": 0},
                                         fill="tonexty", fillcolor=_rgba(line.color, 0.2),
                                         name=f"{line.name} ±2σ", hoverinfo="skip",
                                         legendgroup=group), row=row, col=1)
            fig.add_trace(go.Scatter(
                x=xs, y=y, mode="lines", name=line.name,
                line={"color": line.color, "width": 1.2,
                      "dash": "dash" if line.label else "solid"},
                customdata=revolution,
                hovertemplate=(f"{line.name}: %{{y:.4g}} {panel.unit}<br>revolution "
                               "%{customdata}<extra></extra>"),
            ), row=row, col=1)
            if first is None and not line.label:
                first = y
        if first is not None and flagged.any():
            fig.add_trace(go.Scatter(
                x=xs[flagged], y=_filled(first)[flagged], mode="markers",
                marker={"symbol": "x", "color": "#d62728", "size": 7},
                name="flagged", legendgroup="flagged", showlegend=row == 1,
                customdata=np.stack([revolution[flagged], flags[flagged]], axis=-1),
                hovertemplate="flagged revolution %{customdata[0]}: "
                              "%{customdata[1]}<extra></extra>",
            ), row=row, col=1)
    fig.update_xaxes(hoverformat=x_format)
    fig.update_xaxes(title_text=x_title, row=rows, col=1)
    if not panels:
        fig.add_annotation(text="no estimate in the table", showarrow=False,
                           xref="paper", yref="paper", x=0.5, y=0.5)
    fig.update_layout(title={"text": html.escape(title)}, height=230 * rows + 140,
                      hovermode="x unified", template="plotly_white",
                      legend={"orientation": "h", "y": -0.08 if rows > 1 else -0.25},
                      margin={"l": 60, "r": 20, "t": 80, "b": 60})
    return fig


def _filled(values: np.ndarray) -> np.ndarray:
    """NaNs replaced by the nearest finite values (so a flag is drawn beside its line)."""
    ok = np.isfinite(values)
    if ok.all() or not ok.any():
        return values
    index = np.arange(values.size)
    return np.interp(index, index[ok], values[ok])


def _rgba(color: str, alpha: float) -> str:
    r, g, b = (int(color[i:i + 2], 16) for i in (1, 3, 5))
    return f"rgba({r},{g},{b},{alpha})"


def interactive_html(table: pd.DataFrame, name: str | None = None,
                     labels: pd.DataFrame | None = None,
                     notes: Sequence[str] = ()) -> str:
    """One HTML document: the table's estimates against time and against distance.

    Parameters
    ----------
    table, name, labels
        As in :func:`figure_interactive`.
    notes : sequence of str
        Lines of text shown under the title (the warnings, say).

    Returns
    -------
    str
        The document, plotly.js embedded (it opens offline and requests
        nothing); against distance only when the table has a speed.
    """
    sections = []
    for x in ("time", "distance"):
        sec = Section(f"Against {x}")
        try:
            fig = figure_interactive(table, x, name, labels)
        except ValueError as exc:
            sec.add_text(str(exc), "note")
        else:
            sec.add_plotly(fig, f"estimates-{x}")
        sections.append(sec)
    n = len(table)
    n_flagged = int((_flag_text(table) != "").sum())
    intro = f"{count(n, 'revolution')}, {n_flagged} flagged. " + " ".join(notes)
    head = f"smarttire: {name}" if name else "smarttire: per-revolution estimates"
    return render_html(head, sections, intro.strip())


def write_interactive(path: str | os.PathLike[str], table: pd.DataFrame,
                      name: str | None = None, labels: pd.DataFrame | None = None,
                      notes: Sequence[str] = ()) -> Path:
    """Write :func:`interactive_html` to ``path`` (a temporary name, then renamed).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    text = interactive_html(table, name, labels, notes)
    with atomic_paths(path) as (tmp,):
        tmp.write_text(text, encoding="utf-8")
    return path
