"""Every Table 1 method on the same data: calibrate on a campaign, run on drives, one table.

Singh & Taheri's Table 1 lists how others estimate load and slip angle from a
tyre accelerometer; each author reports on their own data. :func:`compare`
settles it on one campaign and the same drives:

1. :func:`calibrate_methods` makes the campaign's revolutions once
   (:func:`~smarttire.estimators.base.revolution_data`: features and windows
   of signal around each patch) and fits every method asked for that the
   campaign supports; one it does not (no shoulder sensors, no pressure, one
   load only) is skipped with the reason;
2. each drive's revolutions are made once and every fitted method runs on
   them; a method whose inputs a drive lacks is skipped for that drive, with
   the reason;
3. one table, a row per method and drive: ``method``, ``source``,
   ``quantity``, ``error_mean`` and ``error_max`` (load [%]; slip angle
   absolute error [deg]), ``convergence`` [revolutions: the first after which
   the load error stays within 5 %, :func:`smarttire.pipeline.load_error_summary`],
   ``coverage`` (share of revolutions with an estimate), ``cost`` [µs per
   revolution, measured: the method's own predict on the drive, best of
   ``repeat`` runs; the front end shared by all, segmentation, features and
   windows, is measured once per drive and reported as ``front_end_cost``];
   :attr:`Comparison.summary` aggregates it per method (mean of the drives'
   mean errors, worst of their worst, worst convergence, median cost); and a
   figure.

Inferred details: where a method's source did not publish its algorithm, the
implementation follows ``shared/reference/table1-methods.md``, and each class's
docstring says what was inferred (:mod:`smarttire.estimators.table1`).

The normal commands use the same pieces:

- ``calibrate --methods NAME,...|all``: ``calibrate_methods(campaign, spec)``
  gives a :class:`~smarttire.estimators.base.MethodSet`; its ``to_dict()`` is
  the value of a ``"methods"`` key added to the model file (or ``save(path)``
  writes it alone);
- ``estimate --method NAME``: ``MethodSet.load(model_file).estimate(recording,
  [NAME])`` gives the per-revolution column ``NAME`` (and ``NAME_std``), of
  quantity ``base.get(NAME).quantity`` (``load`` [N] or ``slip_angle`` [deg]).
"""

from __future__ import annotations

import os
import time
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smarttire.errors import DataError, MissingInputError
from smarttire.estimators import base
from smarttire.estimators.base import MethodSet, RevolutionData, WindowSettings
from smarttire.features import FeatureSettings
from smarttire.recording import Recording

__all__ = ["Comparison", "calibrate_methods", "campaign_data", "compare", "drive_errors"]

Source = Recording | str | os.PathLike[str]


def _recordings(items: Iterable[Source]) -> Iterable[tuple[str, Recording]]:
    """(name, recording) of each item; folders are expanded."""
    from smarttire.io import read
    from smarttire.pipeline import campaign_files

    for i, item in enumerate(items):
        if isinstance(item, Recording):
            yield str(item.metadata.get("scenario", f"recording {i}")), item
        else:
            for path in campaign_files([item]):
                try:
                    yield path.stem, read(path)
                except DataError as exc:
                    raise exc.with_source(str(path)) from None


def campaign_data(
    campaign: Sequence[Source],
    features: FeatureSettings | None = None,
    window: WindowSettings | None = None,
) -> RevolutionData:
    """The revolutions of every recording of ``campaign`` (recordings, files or folders)."""
    parts = [base.revolution_data(rec, features, window) for _, rec in _recordings(campaign)]
    if not parts:
        raise DataError("the campaign holds no recordings")
    return RevolutionData.concat(parts)


def _circumference(data: RevolutionData) -> float | None:
    """Distance rolled per revolution [m] from the speed channel, as the pipeline does."""
    if "speed_channel" not in data.table:
        return None
    d = data.column("speed_channel") * data.column("period")
    d = d[np.isfinite(d) & data.clean()]
    return float(np.median(d)) if d.size else None


def calibrate_methods(
    campaign: Sequence[Source] | RevolutionData,
    methods: str | Iterable[str] = "all",
    features: FeatureSettings | None = None,
    window: WindowSettings | None = None,
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> MethodSet:
    """Fit every method of ``methods`` that the campaign supports.

    Parameters
    ----------
    campaign : sequence of recordings, files or folders, or RevolutionData
        At known conditions, with the labels the methods learn (``load`` [N],
        ``slip_angle`` [deg]).
    methods : str or iterable of str
        Registered names, ``"a,b"``, or ``"all"``.
    features, window : optional
        Settings of the revolution data (stored in the set).
    params : mapping, optional
        Options per method name (``{"ekf_shape_teerhuis2015": {"process_std": 100}}``).

    Returns
    -------
    MethodSet
        The fitted methods; those the campaign cannot support are in
        ``skipped`` with the reason (the missing input, or too little data).

    Raises
    ------
    KeyError
        For an unknown method name.
    """
    names = base.parse_methods(methods)
    features = features or FeatureSettings()
    window = window or WindowSettings()
    data = (
        campaign
        if isinstance(campaign, RevolutionData)
        else campaign_data(campaign, features, window)
    )
    fitted: dict[str, base.Estimator] = {}
    skipped: dict[str, str] = {}
    for name in names:
        est = base.create(name, **dict((params or {}).get(name, {})))
        try:
            fitted[name] = est.fit(data)
        except (DataError, ValueError, np.linalg.LinAlgError) as exc:
            skipped[name] = str(exc)
    return MethodSet(fitted, features, window, _circumference(data), skipped)


def drive_errors(estimate: np.ndarray, truth: np.ndarray, quantity: str) -> dict[str, float]:
    """Errors of one method on one drive.

    Load: :func:`smarttire.pipeline.load_error_summary` (``error_mean``,
    ``error_max`` [%] after convergence, ``convergence`` [revolutions]).
    Slip angle: mean and largest absolute error [deg] over the revolutions
    with an estimate (``convergence`` NaN: the methods are static).
    ``coverage``: share of revolutions with a finite estimate.
    """
    from smarttire.pipeline import load_error_summary

    est = np.asarray(estimate, dtype=np.float64)
    true = np.asarray(truth, dtype=np.float64)
    coverage = float(np.isfinite(est).mean()) if est.size else float("nan")
    if quantity == "load":
        s = load_error_summary(est, true)
        return {"error_mean": s["error_mean"], "error_max": s["error_max"],
                "convergence": s["convergence"], "coverage": coverage}
    err = np.abs(est - true)
    ok = np.isfinite(err)
    return {
        "error_mean": float(err[ok].mean()) if ok.any() else float("nan"),
        "error_max": float(err[ok].max()) if ok.any() else float("nan"),
        "convergence": float("nan"),
        "coverage": coverage,
    }


@dataclass
class Comparison:
    """What :func:`compare` gives.

    Attributes
    ----------
    table : pandas.DataFrame
        A row per method and drive: ``method``, ``source``, ``quantity``,
        ``drive``, ``unit`` (``%`` or ``deg``), ``error_mean``, ``error_max``,
        ``convergence`` [rev], ``coverage``, ``cost`` [µs/rev],
        ``front_end_cost`` [µs/rev], ``n_revolutions``.
    summary : pandas.DataFrame
        A row per method: ``method``, ``source``, ``quantity``, ``unit``,
        ``error_mean`` (mean over drives), ``error_max`` (worst drive),
        ``convergence`` (worst drive), ``coverage`` (lowest), ``cost`` (median).
    skipped : dict of str to str
        Methods not calibrated, and why.
    missing : list of (str, str, str)
        (method, drive, reason) where a calibrated method could not run.
    methods : MethodSet
        The fitted methods.
    """

    table: pd.DataFrame
    summary: pd.DataFrame
    skipped: dict[str, str] = field(default_factory=dict)
    missing: list[tuple[str, str, str]] = field(default_factory=list)
    methods: MethodSet = field(default_factory=MethodSet)

    def format(self) -> str:
        """The summary as aligned text, then what was skipped."""
        head = ["method", "quantity", "error mean", "error worst", "conv [rev]",
                "cost [µs/rev]", "source"]
        rows = [head]
        for r in self.summary.itertuples():
            convergence = float(r.convergence)  # type: ignore[arg-type]
            conv = "" if not np.isfinite(convergence) else f"{convergence:.0f}"
            rows.append([
                str(r.method), str(r.quantity), f"{r.error_mean:.2f} {r.unit}",
                f"{r.error_max:.2f} {r.unit}", conv, f"{r.cost:.0f}", str(r.source),
            ])
        widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
        lines = ["  ".join(c.ljust(w) if i in (0, 1, 6) else c.rjust(w)
                           for i, (c, w) in enumerate(zip(row, widths, strict=True)))
                 for row in rows]
        if len(self.table):
            lines.append(f"front end (segmentation, features, windows), shared: "
                         f"{np.nanmedian(self.table['front_end_cost']):.0f} µs/rev")
        for name, why in self.skipped.items():
            lines.append(f"skipped {name}: {why}")
        for name, drive, why in self.missing:
            lines.append(f"not run {name} on {drive}: {why}")
        return "\n".join(lines)

    def figure(self) -> Any:
        """Mean (bar) and worst (marker) error per method and drive, load and slip angle."""
        from matplotlib.figure import Figure

        quantities = [q for q in base.QUANTITIES if (self.table["quantity"] == q).any()]
        fig = Figure(figsize=(11, 3.6 * max(1, len(quantities))), layout="constrained")
        axes = fig.subplots(max(1, len(quantities)), 1, squeeze=False)[:, 0]
        drives = list(dict.fromkeys(self.table["drive"])) if len(self.table) else []
        for ax, q in zip(axes, quantities, strict=False):
            part = self.table[self.table["quantity"] == q]
            methods = list(dict.fromkeys(part["method"]))
            width = 0.8 / max(1, len(drives))
            for j, drive in enumerate(drives):
                sub = part[part["drive"] == drive].set_index("method").reindex(methods)
                x = np.arange(len(methods)) + (j - (len(drives) - 1) / 2) * width
                ax.bar(x, sub["error_mean"], width, label=drive)
                ax.plot(x, sub["error_max"], "k_", markersize=6)
            ax.set_xticks(np.arange(len(methods)), methods, rotation=20, ha="right",
                          fontsize=8)
            unit = "%" if q == "load" else "deg"
            ax.set_ylabel(f"{q} error [{unit}]")
            ax.set_yscale("log")
            ax.grid(axis="y", alpha=0.3)
            ax.set_title(f"{q}: mean absolute error (bars), worst (dashes)", fontsize=9)
        if drives:
            axes[0].legend(fontsize=7, ncols=min(len(drives), 4))
        return fig

    def save_figure(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`figure` as PNG."""
        path = Path(path)
        self.figure().savefig(path, dpi=110)
        return path


def _summary(table: pd.DataFrame) -> pd.DataFrame:
    if table.empty:
        return pd.DataFrame(columns=["method", "source", "quantity", "unit", "error_mean",
                                     "error_max", "convergence", "coverage", "cost"])
    g = table.groupby("method", sort=False)
    out = g.agg(
        source=("source", "first"), quantity=("quantity", "first"), unit=("unit", "first"),
        error_mean=("error_mean", "mean"), error_max=("error_max", "max"),
        convergence=("convergence", "max"), coverage=("coverage", "min"),
        cost=("cost", "median"),
    )
    return out.reset_index()


def compare(
    campaign: Sequence[Source] | RevolutionData | MethodSet,
    drives: Mapping[str, Source] | Sequence[Source],
    methods: str | Iterable[str] = "all",
    repeat: int = 3,
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> Comparison:
    """Calibrate every method the campaign supports and run each on each drive.

    Parameters
    ----------
    campaign : recordings, files or folders; RevolutionData; or a fitted MethodSet
        The calibration campaign (or methods fitted already).
    drives : mapping of name to recording or file, or a sequence of them
        Drives not used for calibration, with their labels.
    methods : str or iterable of str
        Names, ``"a,b"`` or ``"all"``.
    repeat : int
        Timing runs per method and drive (the best is kept).
    params : mapping, optional
        Options per method name.

    Returns
    -------
    Comparison
    """
    fitted = (
        campaign
        if isinstance(campaign, MethodSet)
        else calibrate_methods(campaign, methods, params=params)
    )
    items: Iterable[tuple[str, Source]]
    if isinstance(drives, Mapping):
        items = drives.items()
    else:
        items = [(None, d) for d in drives]  # type: ignore[misc]
    rows: list[dict[str, Any]] = []
    missing: list[tuple[str, str, str]] = []
    for given, item in items:
        for name, rec in _recordings([item]):
            drive = given or name
            t0 = time.perf_counter()
            data = fitted.data(rec)
            n = max(len(data), 1)
            front = (time.perf_counter() - t0) / n * 1e6
            for method, est in fitted.estimators.items():
                if not data.has(est.quantity):
                    missing.append((method, drive, f"the drive has no {est.quantity!r} label"))
                    continue
                try:
                    best = np.inf
                    for _ in range(max(1, repeat)):
                        t0 = time.perf_counter()
                        estimate = est.predict(data)
                        best = min(best, time.perf_counter() - t0)
                except MissingInputError as exc:
                    missing.append((method, drive, str(exc)))
                    continue
                errors = drive_errors(estimate, data.column(est.quantity), est.quantity)
                rows.append({
                    "method": method, "source": est.source, "quantity": est.quantity,
                    "drive": drive, "unit": "%" if est.quantity == "load" else "deg",
                    **errors, "cost": best / n * 1e6, "front_end_cost": front,
                    "n_revolutions": len(data),
                })
    table = pd.DataFrame(rows)
    return Comparison(table, _summary(table), dict(fitted.skipped), missing, fitted)
