"""The report's figures, one function per figure of the paper.

Each ``figure_*`` function is a pure function of data (per-revolution tables,
the model, and a :class:`~smarttire.recording.Recording` where the figure
draws the raw signal; never a file path) that returns a
:class:`matplotlib.figure.Figure`, drawn without pyplot, so no global state
and no display is needed. Each is the counterpart of one figure of Singh &
Taheri, "Accelerometer Based Method for Tire Load and Slip Angle Estimation"
(the paper, in ``reference/``):

==========================================  ====================================
function                                    the paper's
==========================================  ====================================
:func:`figure_revolution`                   Figure 4: one wheel turn, three axes
:func:`figure_contact_length_load`          Figure 5: patch length, load, pressure
:func:`figure_contact_length_tread`         Figure 6: patch length, tread depth
:func:`figure_integration`                  Figure 8: integration without/with filter
:func:`figure_deflection_load`              Figure 9: radial deflection, load, pressure
:func:`figure_model_surface`                Figure 10: the fitted equation (1)
:func:`figure_rls`                          Figure 11: tracked load against the truth
:func:`figure_lateral_profiles`             Figure 12: lateral profiles, slip angles
:func:`figure_lateral_features`             Figure 13: lateral features, slip angle
:func:`figure_sensitivity`                  Table 3: sensitivity summary
==========================================  ====================================

:func:`figure_estimates` draws every per-revolution estimate of a recording
against its label.

Units on the figures are the field's: load in kN, deflection and contact
length in mm, acceleration in g, slip angle in degrees.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from smarttire.constants import G
from smarttire.estimators.model import CalibratedModel
from smarttire.features import FeatureSettings, profiles
from smarttire.recording import Recording
from smarttire.report.analysis import (
    FEATURE_LABELS,
    clean_revolutions,
    condition_means,
    nominal_pressure,
    slip_subset,
    steady_conditions,
)
from smarttire.report.legends import (
    PLAIN_LEGENDS,
    estimate_legends,
    estimate_methods,
    method_source,
    tracker_name,
)
from smarttire.revolutions import segment_revolutions
from smarttire.signal import double_integrate_highpass

__all__ = [
    "LBF",
    "PSI",
    "G",
    "figure_contact_length_load",
    "figure_contact_length_tread",
    "figure_deflection_load",
    "figure_estimates",
    "figure_integration",
    "figure_lateral_features",
    "figure_lateral_profiles",
    "figure_model_surface",
    "figure_revolution",
    "figure_rls",
    "figure_sensitivity",
]

#: Standard gravity [m/s²], to show accelerations in g.
LBF = 4.4482216152605  # N per lbf
PSI = 6.894757293168  # kPa per psi


# -- helpers ----------------------------------------------------------------------


def _figure(width: float = 7.5, height: float = 4.6) -> Figure:
    return Figure(figsize=(width, height), dpi=110, layout="constrained")


def _no_data(fig: Figure, title: str, message: str) -> Figure:
    ax = fig.add_subplot()
    ax.set_axis_off()
    ax.text(0.5, 0.5, message, ha="center", va="center", wrap=True, fontsize=11)
    fig.suptitle(title)
    return fig


def _speed_note(ax: Axes, table: pd.DataFrame) -> None:
    """Say on the axes that the conditions were run at different speeds."""
    if "speed" not in table:
        return
    speed = table["speed"].to_numpy(dtype=float) * 3.6
    speed = speed[np.isfinite(speed)]
    if speed.size and np.ptp(speed) > 5.0:
        ax.text(0.99, 0.02, f"each condition at its own speed, {speed.min():.0f}–"
                f"{speed.max():.0f} km/h", transform=ax.transAxes, ha="right", va="bottom",
                fontsize=7, color="0.4")


def _lbf_axis(ax: Axes) -> None:
    """A second x axis on top in lbf for an axis in kN (the paper's unit)."""
    def to_lbf(kn: Any) -> Any:
        return np.asarray(kn) * 1e3 / LBF

    def to_kn(lbf: Any) -> Any:
        return np.asarray(lbf) * LBF / 1e3

    sec = ax.secondary_xaxis("top", functions=(to_lbf, to_kn))
    sec.set_xlabel("load [lbf]")


def _lines_by(
    ax: Axes, means: pd.DataFrame, x: str, y: str, by: str, xscale: float, yscale: float,
    label: Any,
) -> None:
    for level, group in means.groupby(by, sort=True):
        g = group.sort_values(x)
        ax.errorbar(
            g[x] * xscale, g[y] * yscale, yerr=g[f"{y}_std"].fillna(0.0) * yscale,
            marker="o", capsize=3, label=label(level),
        )


def _check_columns(table: pd.DataFrame, names: Sequence[str]) -> str | None:
    missing = [n for n in names if n not in table]
    if missing:
        return f"the data lacks {', '.join(missing)}"
    if len(clean_revolutions(table)) == 0:
        return "no clean revolution"
    return None


# -- Figure 4: one revolution ---------------------------------------------------------


def _pick_revolution(recording: Recording, revolution: int | None) -> tuple[Recording, Any, int]:
    """A window of ``recording`` around its middle, its revolutions and the one to show."""
    rec = recording
    if revolution is None and recording.duration > 3.0:
        mid = float(recording.time[0]) + 0.5 * recording.duration
        rec = recording.slice(mid - 1.0, mid + 1.0)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    if revs.n_revolutions == 0:
        return rec, revs, -1
    if revolution is None:
        revolution = revs.n_revolutions // 2
    if not 0 <= revolution < revs.n_revolutions:
        raise ValueError(f"revolution {revolution} is not in 0..{revs.n_revolutions - 1}")
    return rec, revs, revolution


def figure_revolution(recording: Recording, revolution: int | None = None,
                      title: str | None = None) -> Figure:
    """One wheel revolution on the three axes (the paper's Figure 4).

    Parameters
    ----------
    recording : Recording
        Acceleration channels [m/s²]; drawn in g.
    revolution : int, optional
        Index of the revolution (:func:`~smarttire.revolutions.
        segment_revolutions`); default one in the middle of the recording.
    title : str, optional
        Appended to the figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Three stacked panels against time from the contact patch centre [ms],
        with the patch edges found from the tangential peaks marked.
    """
    fig = _figure(7.5, 6.0)
    head = "Figure 4 — one wheel revolution, three axes"
    if title:
        head += " ({})".format(title.replace("$", r"\$"))  # a name is no mathtext
    rec, revs, k = _pick_revolution(recording, revolution)
    if k < 0:
        return _no_data(fig, head, "no complete revolution found")
    lo, hi = np.searchsorted(rec.time, [revs.start[k], revs.stop[k]])
    t_ms = (rec.time[lo:hi] - revs.centre[k]) * 1e3
    axes = fig.subplots(3, 1, sharex=True)
    channels = [("acc_radial", "radial"), ("acc_tangential", "tangential"),
                ("acc_lateral", "lateral")]
    for ax, (name, label), colour in zip(axes, channels, ("C0", "C1", "C2"), strict=True):
        if name not in rec:
            ax.text(0.5, 0.5, f"no {name} channel", transform=ax.transAxes, ha="center")
        else:
            ax.plot(t_ms, rec[name][lo:hi] / G, color=colour, lw=0.8)
        ax.set_ylabel(f"{label} [g]")
        for edge in (revs.leading[k], revs.trailing[k]):
            if np.isfinite(edge):
                ax.axvline((edge - revs.centre[k]) * 1e3, color="0.5", ls="--", lw=0.8)
        ax.grid(alpha=0.3)
    axes[0].set_title(
        f"revolution {k}: period {revs.period[k] * 1e3:.1f} ms; dashed: contact patch "
        "edges (tangential peaks)", fontsize=9,
    )
    axes[-1].set_xlabel("time from contact patch centre [ms]")
    fig.suptitle(head)
    return fig


# -- Figures 5, 6, 9: campaign features against the conditions --------------------------


def _against_load_and_pressure(table: pd.DataFrame, feature: str, head: str,
                               ylabel: str) -> Figure:
    """A feature [m, drawn in mm] against load, one line per pressure (Figures 5 and 9)."""
    fig = _figure()
    problem = _check_columns(table, [feature, "load", "pressure"])
    if problem:
        return _no_data(fig, head, problem)
    means = steady_conditions(condition_means(table, [feature]))
    note = ""
    if "tread_depth" in means:
        tread = float(means["tread_depth"].max())
        means = means[means["tread_depth"] == tread]
        note = f" at tread depth {tread:g} mm"
    ax = fig.add_subplot()
    _lines_by(ax, means, "load", feature, "pressure", 1e-3, 1e3,
              lambda p: f"{p:g} kPa ({p / PSI:.0f} psi)")
    ax.set_xlabel("load [kN]")
    ax.set_ylabel(ylabel)
    ax.legend(title="inflation pressure")
    _speed_note(ax, table)
    ax.grid(alpha=0.3)
    _lbf_axis(ax)
    fig.suptitle(head + note, fontsize=11)
    return fig


def figure_contact_length_load(table: pd.DataFrame) -> Figure:
    """Contact patch length against load, one line per pressure (the paper's Figure 5).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution campaign features with ``contact_length`` [m] and the
        labels ``load`` [N], ``pressure`` [kPa] (and ``tread_depth`` [mm],
        ``slip_angle`` [deg]: conditions at the largest tread depth and zero
        slip are drawn).

    Returns
    -------
    matplotlib.figure.Figure
        Mean ± standard deviation over each condition's revolutions.
    """
    return _against_load_and_pressure(
        table, "contact_length",
        "Figure 5 — contact patch length against load and inflation pressure",
        "contact patch length [mm]",
    )


def figure_contact_length_tread(table: pd.DataFrame) -> Figure:
    """Contact patch length against tread depth, one line per load (the paper's Figure 6).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution campaign features with ``contact_length`` [m] and the
        labels ``load`` [N], ``pressure`` [kPa], ``tread_depth`` [mm]; drawn
        at the campaign's middle pressure and zero slip.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure()
    head = "Figure 6 — contact patch length against remaining tread depth"
    problem = _check_columns(table, ["contact_length", "load", "pressure", "tread_depth"])
    if problem:
        return _no_data(fig, head, problem)
    means = steady_conditions(condition_means(table, ["contact_length"]))
    pressure = nominal_pressure(means)
    means = means[means["pressure"] == pressure]
    if means["tread_depth"].nunique() < 2:
        return _no_data(fig, head, "the campaign has a single tread depth")
    ax = fig.add_subplot()
    _lines_by(ax, means, "tread_depth", "contact_length", "load", 1.0, 1e3,
              lambda f: f"{f / 1e3:.2f} kN ({f / LBF:.0f} lbf)")
    ax.set_xlabel("remaining tread depth [mm]")
    ax.set_ylabel("contact patch length [mm]")
    ax.legend(title="load")
    _speed_note(ax, table)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{head} at {pressure:g} kPa", fontsize=11)
    return fig


def figure_deflection_load(table: pd.DataFrame) -> Figure:
    """Peak radial deflection against load, one line per pressure (the paper's Figure 9).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution campaign features with ``radial_deflection`` [m] and
        the labels ``load`` [N], ``pressure`` [kPa]; conditions at the largest
        tread depth and zero slip are drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return _against_load_and_pressure(
        table, "radial_deflection",
        "Figure 9 — peak radial deflection against load and inflation pressure",
        "peak radial deflection [mm]",
    )


# -- Figure 10: the fitted model ------------------------------------------------------


def figure_model_surface(table: pd.DataFrame, model: CalibratedModel) -> Figure:
    """Equation (1) fitted on the campaign, with the data (the paper's Figure 10).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution campaign features with ``radial_deflection`` [m],
        ``load`` [N] and ``pressure`` [kPa].
    model : CalibratedModel
        Its ``deflection`` model is drawn.

    Returns
    -------
    matplotlib.figure.Figure
        (a) the surface peak deflection(load, pressure) [mm] with the
        condition means; (b) fitted against measured deflection per
        revolution, with R² and RMSE.
    """
    fig = _figure(11.0, 4.8)
    head = "Figure 10 — model fit: equation (1), peak deflection = f(load, pressure)"
    problem = _check_columns(table, ["radial_deflection", "load", "pressure"])
    if model.deflection is None:
        problem = "the model has no equation (1) on the deflection (deflection_rls not fitted)"
    if problem:
        return _no_data(fig, head, problem)
    data = clean_revolutions(table)
    finite = np.isfinite(data[["radial_deflection", "load", "pressure"]].to_numpy(dtype=float))
    data = data[finite.all(axis=1)]
    means = condition_means(data, ["radial_deflection"])
    # The optional terms of the model (speed², tread depth) are evaluated at
    # each revolution's own values in (b), and at the campaign's median speed
    # and largest tread depth on the surface of (a).
    speed = data["speed"].to_numpy(dtype=float) if "speed" in data else None
    tread = data["tread_depth"].to_numpy(dtype=float) if "tread_depth" in data else None
    ref_speed = float(np.nanmedian(speed)) if speed is not None else None
    ref_tread = float(np.nanmax(tread)) if tread is not None else None
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    lo_l, hi_l = data["load"].min(), data["load"].max()
    lo_p, hi_p = data["pressure"].min(), data["pressure"].max()
    grid_l, grid_p = np.meshgrid(np.linspace(lo_l, hi_l, 25), np.linspace(lo_p, hi_p, 25))
    surface = model.deflection.predict(grid_l, grid_p, speed=ref_speed, tread_depth=ref_tread)
    ax3.plot_surface(grid_l * 1e-3, grid_p, surface * 1e3, cmap="viridis", alpha=0.6,
                     linewidth=0)
    ax3.scatter(means["load"] * 1e-3, means["pressure"], means["radial_deflection"] * 1e3,
                color="k", s=12, depthshade=False, label="condition means")
    ax3.set_xlabel("load [kN]")
    ax3.set_ylabel("pressure [kPa]")
    ax3.set_zlabel("peak deflection [mm]")
    ax3.set_title("(a) fitted surface and campaign", fontsize=10)
    ax3.legend(loc="upper left", fontsize=8)
    ax = fig.add_subplot(1, 2, 2)
    fitted = model.deflection.predict(data["load"], data["pressure"], speed=speed,
                                      tread_depth=tread) * 1e3
    measured = data["radial_deflection"].to_numpy() * 1e3
    ax.scatter(measured, fitted, s=6, alpha=0.5)
    span = [min(measured.min(), fitted.min()), max(measured.max(), fitted.max())]
    ax.plot(span, span, color="k", lw=0.8, label="1:1")
    stats = model.deflection.stats_
    ax.set_title(
        f"(b) R² = {stats.get('r2', float('nan')):.4f}, RMSE = "
        f"{stats.get('rmse', float('nan')) * 1e3:.3f} mm, n = {stats.get('n', len(data))}",
        fontsize=10,
    )
    ax.set_xlabel("measured peak deflection [mm]")
    ax.set_ylabel("equation (1) [mm]")
    units = {"p00": "m", "p10": "m/N", "p01": "m/kPa", "p11": "m/(N·kPa)", "p02": "m/kPa²",
             "pv2": "m/(m/s)²", "pt": "m/mm"}
    lines = [f"{k} = {v:.3e} {units.get(k, '')}" for k, v in model.deflection.coef_.items()
             if v != 0.0 or k in ("p00", "p10", "p01", "p11", "p02")]
    ax.text(0.02, 0.98, "\n".join(lines), transform=ax.transAxes, va="top", fontsize=8,
            family="monospace")
    if ref_speed is not None and model.deflection.coef_.get("pv2", 0.0):
        ax3.set_title(f"(a) fitted surface at {ref_speed * 3.6:.0f} km/h, and campaign",
                      fontsize=10)
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    fig.suptitle(head, fontsize=11)
    return fig


# -- Figure 8: integration without and with filtering ---------------------------------


def figure_integration(recording: Recording, n_revolutions: int = 5,
                       cutoff: float | None = None,
                       settings: FeatureSettings | None = None) -> Figure:
    """Double integration of the radial acceleration without and with
    filtering (the paper's Figure 8).

    Parameters
    ----------
    recording : Recording
        A recording with at least ``n_revolutions + 2`` contact patches.
    n_revolutions : int
        Revolutions drawn (from the start of the recording, or from its middle
        when it is longer than 3 s).
    cutoff : float, optional
        High-pass cutoff of the time-domain chain [Hz]; default twice the
        wheel frequency: above the drift and the once-per-turn gravity
        (1 g at the wheel frequency is a displacement of g/ω², about 4 mm at
        60 km/h), far below the contact patch's harmonics (5 to 50).
    settings : FeatureSettings, optional
        Angle grid and harmonics of smarttire's own per-revolution integration.

    Returns
    -------
    matplotlib.figure.Figure
        (a) integrated without filtering [m]: the sensor offset and the
        centripetal term grow as t²/2; (b) with filtering [mm]: the paper's
        time-domain chain of Figure 7 (high-pass, integrate, high-pass,
        integrate, high-pass) and smarttire's per-revolution integration in the
        angle domain, with each revolution's peak.
    """
    settings = settings or FeatureSettings()
    fig = _figure(7.5, 6.0)
    head = "Figure 8 — (a) integration without filtering, (b) with filtering"
    rec = recording
    if recording.duration > 3.0:
        mid = float(recording.time[0]) + 0.5 * recording.duration
        rec = recording.slice(mid - 1.0, mid + 1.0)
    revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential, rec.sample_rate)
    if revs.n_revolutions == 0:
        return _no_data(fig, head, "no complete revolution found")
    n = min(n_revolutions, revs.n_revolutions)
    t0, t1 = float(revs.start[0]), float(revs.stop[n - 1])
    lo, hi = np.searchsorted(rec.time, [t0, t1])
    t = rec.time[lo:hi] - t0
    acc = rec.acc_radial[lo:hi]
    wheel_hz = 1.0 / float(np.median(revs.period[:n]))
    cutoff = 2.0 * wheel_hz if cutoff is None else cutoff
    raw = double_integrate_highpass(acc, rec.sample_rate, None)
    filt = double_integrate_highpass(acc, rec.sample_rate, cutoff)
    ax_a, ax_b = fig.subplots(2, 1, sharex=True)
    ax_a.plot(t, raw, color="C3", lw=1.0)
    ax_a.set_ylabel("radial displacement [m]")
    ax_a.set_title("(a) without filtering: the mean (offset, v²/R) grows as t²/2",
                   fontsize=10)
    ax_a.grid(alpha=0.3)
    ax_b.plot(t, filt * 1e3, color="C0", lw=1.0,
              label=f"time domain, high-pass {cutoff:.1f} Hz (Figure 7 chain)")
    prof = profiles(rec.time, rec.acc_radial, revs, settings.n_points, settings.n_drop,
                    bool(settings.anti_alias))
    for k in range(n):
        tk = revs.start[k] - t0 + revs.period[k] * np.arange(settings.n_points) / settings.n_points
        ax_b.plot(tk, prof[k] * 1e3, color="C1", lw=1.2,
                  label="per revolution, angle domain (smarttire)" if k == 0 else None)
        j = int(np.argmax(prof[k]))
        ax_b.plot(tk[j], prof[k][j] * 1e3, "kv", ms=5,
                  label="peak radial deflection" if k == 0 else None)
    ax_b.set_ylabel("radial displacement [mm]")
    ax_b.set_xlabel("time [s]")
    ax_b.set_title("(b) with filtering: drift removed, the deflection at each contact patch",
                   fontsize=10)
    lo_b, hi_b = ax_b.get_ylim()
    ax_b.set_ylim(lo_b, hi_b + 0.6 * (hi_b - lo_b))
    ax_b.legend(fontsize=8, loc="upper center", ncols=2)
    ax_b.grid(alpha=0.3)
    fig.suptitle(head, fontsize=11)
    return fig


# -- Figure 11: the tracked load ------------------------------------------------------


def figure_rls(table: pd.DataFrame, title: str | None = None, *,
               model: CalibratedModel | None = None,
               chosen: Mapping[str, str] | None = None) -> Figure:
    """The tracked load over revolutions against the truth (the paper's Figure 11).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution table of :func:`smarttire.pipeline.evaluate` (or
        ``estimate``): ``revolution``, ``load`` and ``load_std`` [N] (the
        chosen load method, tracked), ``load_revolution`` [N] (each
        revolution's own measurement), ``load_contact_length`` [N] and, when
        the recording was labelled, ``true_load`` [N].
    title : str, optional
        Appended to the title (e.g. the drive's name).
    model : CalibratedModel, optional
        The model the table was made with: the legends and the title name its
        methods, their sources and the tracker
        (:func:`~smarttire.report.legends.estimate_legends`); without it they
        say what each line is and name no method.
    chosen : mapping, optional
        Output → method that overrode the model's choice for the table.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _figure(8.5, 4.6)
    methods = estimate_methods(model, chosen)
    load_name, contact_name = methods.get("load"), methods.get("load_contact_length")
    names = dict(PLAIN_LEGENDS)
    if load_name is not None:
        names.update(load=f"{load_name}, tracked", load_std=f"{load_name} ± 2σ",
                     load_revolution=f"{load_name}, each revolution's own")
    if contact_name is not None:
        names["load_contact_length"] = f"{contact_name}, tracked"
    head = "Figure 11 — load prediction"
    if title:
        head += " ({})".format(title.replace("$", r"\$"))  # a name is no mathtext
    if "load" not in table or not np.isfinite(table["load"].to_numpy(dtype=float)).any():
        return _no_data(fig, head, "no load estimate")
    ax = fig.add_subplot()
    rev = table["revolution"].to_numpy()
    if "load_revolution" in table:
        ax.plot(rev, table["load_revolution"] * 1e-3, ".", color="0.6", ms=3,
                label=names["load_revolution"])
    if "load_contact_length" in table and np.isfinite(
            table["load_contact_length"].to_numpy(dtype=float)).any():
        ax.plot(rev, table["load_contact_length"] * 1e-3, color="C2", lw=1.0,
                label=names["load_contact_length"])
    load = table["load"].to_numpy(dtype=float) * 1e-3
    if "load_std" in table:
        std = table["load_std"].to_numpy(dtype=float) * 1e-3
        ax.fill_between(rev, load - 2 * std, load + 2 * std, color="C0", alpha=0.2,
                        label=names["load_std"])
    ax.plot(rev, load, color="C0", lw=1.5, label=names["load"])
    if "true_load" in table:
        ax.plot(rev, table["true_load"] * 1e-3, color="k", lw=1.2, ls="--", label="truth")
    ax.set_xlabel("wheel revolution")
    ax.set_ylabel("load [kN]")
    ax.legend(fontsize=8, ncols=2)
    ax.grid(alpha=0.3)
    if load_name is not None:
        ax.set_title(f"{method_source(model, load_name)}, tracked by a "
                     f"{tracker_name(model, 'load')}", fontsize=8)
    fig.suptitle(head, fontsize=11)
    return fig


# -- Figures 12 and 13: lateral deflection --------------------------------------------


def figure_lateral_profiles(recordings: Sequence[Recording],
                            settings: FeatureSettings | None = None,
                            window: float = 45.0) -> Figure:
    """Lateral displacement profiles at several slip angles (the paper's Figure 12).

    Parameters
    ----------
    recordings : sequence of Recording
        Steady conditions with an ``acc_lateral`` channel and a ``slip_angle``
        label [deg] (column or constant), one per slip angle.
    settings : FeatureSettings, optional
        Angle grid and harmonics removed (those of the model).
    window : float
        Half-width of the angle range shown around the patch centre [deg].

    Returns
    -------
    matplotlib.figure.Figure
        The mean profile over each recording's revolutions [mm] against the
        angle from the contact patch centre [deg], one line per slip angle.
    """
    settings = settings or FeatureSettings()
    fig = _figure()
    head = "Figure 12 — lateral displacement from the lateral acceleration"
    curves = []
    for rec in recordings:
        if rec.acc_lateral is None or not rec.has("slip_angle"):
            continue
        revs = segment_revolutions(rec.time, rec.acc_radial, rec.acc_tangential,
                                   rec.sample_rate)
        if revs.n_revolutions == 0:
            continue
        prof = profiles(rec.time, rec.acc_lateral, revs, settings.n_points, settings.n_drop)
        ok = ~revs.spans_gap
        if not ok.any():
            continue
        slip = float(np.nanmean(rec.value("slip_angle")))
        curves.append((slip, prof[ok].mean(axis=0)))
    if not curves:
        return _no_data(fig, head, "no recording with acc_lateral and a slip_angle label")
    curves.sort(key=lambda c: c[0])
    angle = 360.0 * np.arange(settings.n_points) / settings.n_points - 180.0
    sel = np.abs(angle) <= window
    ax = fig.add_subplot()
    cmap = colormaps["coolwarm"]
    slips = np.array([c[0] for c in curves])
    span = max(float(np.max(np.abs(slips))), 1e-9)
    for slip, profile in curves:
        ax.plot(angle[sel], profile[sel] * 1e3, color=cmap(0.5 + 0.5 * slip / span),
                label=f"{slip:+.1f}°")
    ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel("angle from contact patch centre [deg] (rolling direction →)")
    ax.set_ylabel("lateral displacement [mm]")
    ax.legend(title="slip angle", fontsize=8, ncols=2 if len(curves) > 6 else 1)
    ax.grid(alpha=0.3)
    fig.suptitle(head + " at different slip angles", fontsize=11)
    return fig


def figure_lateral_features(table: pd.DataFrame) -> Figure:
    """Peak lateral deflection and initial slope against slip angle (the paper's Figure 13).

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution campaign features with ``lateral_deflection`` [m],
        ``lateral_slope`` [m/m] and the label ``slip_angle`` [deg]; the
        revolutions at the pressure and tread depth of the slip conditions
        are drawn, coloured by load.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, each with a least-squares line and its R².
    """
    fig = _figure(10.0, 4.4)
    head = "Figure 13 — lateral features against slip angle"
    problem = _check_columns(table, ["lateral_deflection", "lateral_slope", "slip_angle"])
    if problem:
        return _no_data(fig, head, problem)
    data = slip_subset(table)
    data = data[np.isfinite(data[["lateral_deflection", "lateral_slope", "slip_angle"]]
                            .to_numpy(dtype=float)).all(axis=1)]
    if data["slip_angle"].nunique() < 2 if len(data) else True:
        return _no_data(fig, head, "the campaign has no range of slip angles")
    axes = fig.subplots(1, 2)
    panels = [("lateral_deflection", 1e3, "peak lateral deflection [mm]", "(a)"),
              ("lateral_slope", 1e3, "initial slope of the lateral profile [mm/m]", "(b)")]
    loads = data["load"] if "load" in data else pd.Series(np.zeros(len(data)))
    levels = np.sort(loads.round(0).unique())
    for ax, (name, scale, label, tag) in zip(axes, panels, strict=True):
        x = data["slip_angle"].to_numpy(dtype=float)
        y = data[name].to_numpy(dtype=float) * scale
        for i, level in enumerate(levels):
            sel = loads.round(0).to_numpy() == level
            ax.plot(x[sel], y[sel], "o", ms=3, alpha=0.6, color=f"C{i}",
                    label=f"{level / 1e3:.2f} kN" if "load" in data else None)
        slope, intercept = np.polyfit(x, y, 1)
        fit = slope * x + intercept
        r2 = 1.0 - np.sum((y - fit) ** 2) / np.sum((y - y.mean()) ** 2)
        xs = np.array([x.min(), x.max()])
        ax.plot(xs, slope * xs + intercept, color="k", lw=1.0,
                label=f"linear fit, R² = {r2:.3f}")
        ax.set_xlabel("slip angle [deg]")
        ax.set_ylabel(label)
        ax.set_title(f"{tag} {label.split(' [')[0]}", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, title="load" if "load" in data else None)
    fig.suptitle(head, fontsize=11)
    return fig


# -- Table 3: sensitivities -----------------------------------------------------------


def figure_sensitivity(sensitivity: pd.DataFrame) -> Figure:
    """Table 3 as a chart: smarttire's sensitivities next to the paper's ranges.

    Parameters
    ----------
    sensitivity : pandas.DataFrame
        :func:`~smarttire.report.analysis.sensitivity_table`.

    Returns
    -------
    matplotlib.figure.Figure
        Bars [%] (with the spread over the other factors' levels) on the
        paper's ranges, drawn as grey bands.
    """
    fig = _figure(8.5, 4.4)
    ax = fig.add_subplot()
    labels, y = [], 0.0
    ticks = []
    for i, (feature, group) in enumerate(sensitivity.groupby("feature", sort=False)):
        for _, row in group.iterrows():
            ax.add_patch(Rectangle(
                (row["paper_low"], y - 0.4), row["paper_high"] - row["paper_low"], 0.8,
                color="0.8", zorder=0, label="the paper's range" if y == 0 else None))
            value = row["sensitivity"]
            if np.isfinite(value):
                err = [[value - row["sensitivity_min"]], [row["sensitivity_max"] - value]]
                ax.barh(y, value, height=0.5, color=f"C{i}", xerr=err, capsize=3,
                        label=FEATURE_LABELS[str(feature)] if row["factor"] == "load" else None)
                ax.text(max(value, row["sensitivity_max"]) + 1.0, y, f"{value:.1f} %",
                        va="center", fontsize=8, fontweight="bold")
            else:
                ax.text(1.0, y, "not spanned by the campaign", va="center", fontsize=8)
            ax.text(row["paper_low"], y - 0.5, f"paper: {row['paper']}", va="bottom",
                    fontsize=7, color="0.35")
            labels.append(f"{row['factor'].replace('_', ' ')}\n{row['range']}")
            ticks.append(y)
            y += 1.0
        y += 0.5
    ax.set_yticks(ticks, labels, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("change of the feature over the range tested [%]")
    ax.set_xlim(0, max(100.0, float(np.nanmax(sensitivity["sensitivity_max"].to_numpy(
        dtype=float), initial=0.0)) + 15))
    ax.legend(fontsize=8, loc="lower right")
    ax.grid(alpha=0.3, axis="x")
    fig.suptitle("Table 3 — sensitivity summary, computed from the campaign", fontsize=11)
    return fig


# -- per-revolution estimates of a recording -------------------------------------------


def figure_estimates(table: pd.DataFrame, title: str | None = None, *,
                     model: CalibratedModel | None = None,
                     chosen: Mapping[str, str] | None = None) -> Figure:
    """Every per-revolution estimate against its label, where there is one.

    Parameters
    ----------
    table : pandas.DataFrame
        Per-revolution table of :func:`smarttire.pipeline.evaluate` (labels
        in ``true_load`` [N], ``true_slip_angle`` [deg], ``true_tread_depth``
        [mm]; the wheel speed channel in ``speed`` [m/s]) or of ``estimate``.
    title : str, optional
        Appended to the title.
    model : CalibratedModel, optional
        The model the table was made with: each estimate's legend names the
        method that filled it, its source and its tracker
        (:func:`~smarttire.report.legends.estimate_legends`); without it the
        legends name no method.
    chosen : mapping, optional
        Output → method that overrode the model's choice for the table.

    Returns
    -------
    matplotlib.figure.Figure
        One panel per quantity with finite estimates: load [kN], slip angle
        [deg], tread depth [mm], speed [km/h], contact length [mm];
        flagged revolutions are marked with red ticks on the axis.
    """

    def finite(name: str) -> bool:
        return name in table and bool(np.isfinite(table[name].to_numpy(dtype=float)).any())

    names = {**PLAIN_LEGENDS, **estimate_legends(model, chosen)}
    panels: list[tuple[str, list[tuple[str, str, float, dict[str, Any]]]]] = []
    if finite("load"):
        panels.append(("load [kN]", [
            ("load", names["load"], 1e-3, {"color": "C0"}),
            ("load_contact_length", names["load_contact_length"], 1e-3, {"color": "C2"}),
            ("true_load", "truth", 1e-3, {"color": "k", "ls": "--"}),
        ]))
    if finite("slip_angle"):
        panels.append(("slip angle [deg]", [
            ("slip_angle", names["slip_angle"], 1.0, {"color": "C1"}),
            ("true_slip_angle", "truth", 1.0, {"color": "k", "ls": "--"}),
        ]))
    if finite("tread_depth"):
        panels.append(("tread depth [mm]", [
            ("tread_depth", names["tread_depth"], 1.0, {"color": "C4"}),
            ("true_tread_depth", "truth", 1.0, {"color": "k", "ls": "--"}),
        ]))
    if finite("speed_from_period"):
        panels.append(("speed [km/h]", [
            ("speed_from_period", "from the period", 3.6, {"color": "C5"}),
            ("speed", "wheel speed", 3.6, {"color": "k", "ls": "--"}),
        ]))
    if finite("contact_length"):
        panels.append(("contact length [mm]", [
            ("contact_length", "measured (no label)", 1e3, {"color": "C6"}),
        ]))
    labelled = any(finite(n) for n in ("true_load", "true_slip_angle", "true_tread_depth"))
    head = "Estimates per revolution" + (" against the labels" if labelled else "")
    if title:
        head += " ({})".format(title.replace("$", r"\$"))  # a name is no mathtext
    fig = _figure(8.5, 1.9 * max(len(panels), 1) + 0.8)
    if not panels:
        return _no_data(fig, head, "no estimate")
    axes = np.atleast_1d(fig.subplots(len(panels), 1, sharex=True))
    rev = table["revolution"].to_numpy()
    flagged = rev[table["flags"].fillna("").to_numpy() != ""] if "flags" in table else rev[:0]
    for ax, (ylabel, lines) in zip(axes, panels, strict=True):
        for name, label, scale, style in lines:
            if finite(name):
                ax.plot(rev, table[name].to_numpy(dtype=float) * scale, lw=1.0, label=label,
                        **style)
        if flagged.size:
            ax.plot(flagged, np.full(flagged.size, 0.0), "|", color="red", ms=8,
                    transform=ax.get_xaxis_transform(), label="flagged")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("wheel revolution")
    fig.suptitle(head, fontsize=11)
    return fig
