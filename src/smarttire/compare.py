"""Every method on the same data: calibrate on a campaign, run on drives, one table.

Singh & Taheri's Table 1 lists how others estimate load and slip angle from a
tyre accelerometer; each author reports on their own data. :func:`compare`
settles it on one campaign and the same drives, through the one estimation
path:

1. :func:`smarttire.pipeline.calibrate` fits every method asked for that the
   campaign supports (one it does not is skipped with the reason) and scores
   each by grouped cross-validation;
2. each drive's front end is made once and every fitted method runs on it
   through :class:`~smarttire.estimators.runner.ModelRunner`, as the chosen
   method for its quantity, tracked by the same tracker: exactly what
   ``estimate --method NAME`` gives;
3. one table, a row per method and drive: ``method``, ``source``,
   ``quantity``, ``error_mean`` (load [%]: the mean over every revolution
   after the warm-up; slip angle [deg]: mean absolute error; tread depth
   [mm]), ``error_max``, ``convergence`` [revolutions: the first after which
   the load error stays within 5 %, :func:`smarttire.pipeline.load_error_summary`],
   ``coverage`` (share of revolutions with an estimate), ``cv_error`` (the
   calibration's cross-validated error), ``chosen``, ``cost`` [µs per
   revolution, measured: the method's own measurement on the drive, best of
   ``repeat`` runs; the shared front end is measured once per drive and
   reported as ``front_end_cost``]; :attr:`Comparison.summary` aggregates it
   per method; and a figure.

Inferred details: where a method's source did not publish its algorithm, each
class's docstring says what was inferred (:mod:`smarttire.estimators.table1`).

``compare --save-model`` writes the model it calibrated, a normal model file,
so ``estimate -m MODEL --method NAME`` runs any of its methods.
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
from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.runner import ModelRunner
from smarttire.estimators.selection import WARMUP
from smarttire.features import front_end
from smarttire.io import read
from smarttire.pipeline import CampaignData, calibrate, campaign_files, load_error_summary
from smarttire.recording import Recording
from smarttire.units import significant

__all__ = ["Comparison", "compare", "drive_errors"]

Source = Recording | str | os.PathLike[str]
UNITS = {"load": "%", "slip_angle": "deg", "tread_depth": "mm"}


def _recordings(items: Iterable[Source]) -> Iterable[tuple[str, Recording]]:
    """(name, recording) of each item; folders are expanded."""
    for i, item in enumerate(items):
        if isinstance(item, Recording):
            yield str(item.metadata.get("scenario", f"recording {i}")), item
        else:
            for path in campaign_files([item]):
                try:
                    yield path.stem, read(path)
                except DataError as exc:
                    raise exc.with_source(str(path)) from None


def drive_errors(estimate: np.ndarray, truth: np.ndarray, quantity: str) -> dict[str, float]:
    """Errors of one method on one drive.

    Load: :func:`smarttire.pipeline.load_error_summary` (``error_mean``: the
    mean over every revolution after the warm-up, ``error_max`` [%] after it,
    ``convergence`` [revolutions]). Slip angle and tread depth: mean and
    largest absolute error [deg, mm] over the revolutions with an estimate.
    ``coverage``: share of revolutions with a finite estimate.
    """
    est = np.asarray(estimate, dtype=np.float64)
    true = np.asarray(truth, dtype=np.float64)
    coverage = float(np.isfinite(est).mean()) if est.size else float("nan")
    if quantity == "load":
        s = load_error_summary(est, true)
        err = 100.0 * np.abs(est - true) / true
        warm = np.isfinite(err) & (np.arange(err.size) >= WARMUP)
        return {"error_mean": s["error_after_warmup"],
                "error_max": float(err[warm].max()) if warm.any() else float("nan"),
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
    model : CalibratedModel
        The calibrated model (every method, the cross-validated choice).
    """

    table: pd.DataFrame
    summary: pd.DataFrame
    skipped: dict[str, str] = field(default_factory=dict)
    missing: list[tuple[str, str, str]] = field(default_factory=list)
    model: CalibratedModel = field(default_factory=CalibratedModel)

    def format(self) -> str:
        """The summary as aligned text, then what was skipped."""
        head = ["method", "quantity", "error mean", "error worst", "conv [rev]",
                "CV error", "chosen", "cost [µs/rev]", "source"]
        rows = [head]
        for r in self.summary.itertuples():
            convergence = float(r.convergence)  # type: ignore[arg-type]
            conv = "" if not np.isfinite(convergence) else f"{convergence:.0f}"
            cv = float(r.cv_error)  # type: ignore[arg-type]
            rows.append([
                str(r.method), str(r.quantity),
                f"{significant(float(r.error_mean))} {r.unit}",  # type: ignore[arg-type]
                f"{significant(float(r.error_max))} {r.unit}", conv,  # type: ignore[arg-type]
                "" if not np.isfinite(cv) else f"{significant(cv)} {r.unit}",
                "yes" if r.chosen else "",
                significant(float(r.cost), 2), str(r.source),  # type: ignore[arg-type]
            ])
        widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
        lines = ["  ".join(c.ljust(w) if i in (0, 1, 6, 8) else c.rjust(w)
                           for i, (c, w) in enumerate(zip(row, widths, strict=True)))
                 for row in rows]
        if len(self.table):
            lines.append(f"front end (segmentation, features, windows), shared: "
                         f"{significant(np.nanmedian(self.table['front_end_cost']), 2)} "
                         "µs/rev")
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
            unit = UNITS[q]
            ax.set_ylabel(f"{q} error [{unit}]")
            ax.set_yscale("log")
            ax.grid(axis="y", alpha=0.3)
            ax.set_title(f"{q}: mean absolute error (bars), worst (dashes)", fontsize=9)
        if drives:
            axes[0].legend(fontsize=7, ncols=min(len(drives), 4))
        return fig

    def save_figure(self, path: str | os.PathLike[str]) -> Path:
        """Write :meth:`figure` as PNG."""
        from smarttire.io._files import atomic_paths
        from smarttire.io.outputs import PNG_MARK

        path = Path(path)
        figure = self.figure()
        with atomic_paths(path) as (tmp,):
            figure.savefig(tmp, dpi=110, format="png", metadata=dict(PNG_MARK))
        return path


def _summary(table: pd.DataFrame) -> pd.DataFrame:
    if table.empty:
        return pd.DataFrame(columns=["method", "source", "quantity", "unit", "error_mean",
                                     "error_max", "convergence", "coverage", "cv_error",
                                     "chosen", "cost"])
    g = table.groupby("method", sort=False)
    out = g.agg(
        source=("source", "first"), quantity=("quantity", "first"), unit=("unit", "first"),
        error_mean=("error_mean", "mean"), error_max=("error_max", "max"),
        convergence=("convergence", "max"), coverage=("coverage", "min"),
        cv_error=("cv_error", "first"), chosen=("chosen", "first"), cost=("cost", "median"),
    )
    return out.reset_index()


def compare(
    campaign: Any,
    drives: Mapping[str, Source] | Sequence[Source],
    methods: str | Iterable[str] = "all",
    repeat: int = 3,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    progress: Any = None,
) -> Comparison:
    """Calibrate every method the campaign supports and run each on each drive.

    Parameters
    ----------
    campaign : recordings, files or folders; CampaignData; or a CalibratedModel
        The calibration campaign (its front end, or a model calibrated already).
    drives : mapping of name to recording or file, or a sequence of them
        Drives not used for calibration, with their labels.
    methods : str or iterable of str
        Names, ``"a,b"`` or ``"all"``.
    repeat : int
        Timing runs per method and drive (the best is kept).
    params : mapping, optional
        Options per method name.
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the loops over the campaign's
        recordings and over the drives (:func:`smarttire.progress.progress_factory`).

    Returns
    -------
    Comparison

    Examples
    --------
    Every method of a model calibrated already, on one drive it never saw:

    >>> from smarttire import sample_data
    >>> result = compare(sample_data.model(), {"straight": sample_data.drive()}, repeat=1)
    >>> row = result.summary.set_index("method").loc["deflection_rls"]   # the paper's
    >>> row["quantity"], row["unit"], bool(row["error_mean"] < 5.0)
    ('load', '%', True)
    """
    if isinstance(campaign, CalibratedModel):
        model = campaign
    elif isinstance(campaign, CampaignData):
        model = calibrate([], methods=methods, params=params, data=campaign,
                          require_load=False)
    else:
        model = calibrate(campaign, methods=methods, params=params, require_load=False,
                          progress=progress)
    items: Iterable[tuple[str | None, Source]]
    if isinstance(drives, Mapping):
        items = list(drives.items())
    else:
        items = [(None, d) for d in drives]
    if progress is not None:
        items = progress(items, len(items))
    rows: list[dict[str, Any]] = []
    missing: list[tuple[str, str, str]] = []
    chosen_names = set(model.chosen.values())
    for given, item in items:
        for name, rec in _recordings([item]):
            drive = given or name
            t0 = time.perf_counter()
            data = front_end(rec, model.features, model.window, model.rolling_circumference)
            n = max(len(data), 1)
            front = (time.perf_counter() - t0) / n * 1e6
            has_lateral = rec.acc_lateral is not None
            for method, est in model.methods.items():
                quantity = est.quantity
                if not data.has(quantity):
                    missing.append((method, drive, f"the drive has no {quantity!r} label"))
                    continue
                if est.depends_on == "tread_depth" and "tread_depth" not in model.chosen:
                    missing.append((method, drive, "the model has no tread depth method"))
                    continue
                try:
                    est.check_inputs(data)
                    best = np.inf
                    for _ in range(max(1, repeat)):
                        t0 = time.perf_counter()
                        est.measure(data)
                        best = min(best, time.perf_counter() - t0)
                except MissingInputError as exc:
                    missing.append((method, drive, str(exc)))
                    continue
                out = ModelRunner(model, {quantity: method}).process(data, has_lateral)
                errors = drive_errors(np.asarray(out[quantity]), data.column(quantity),
                                      quantity)
                score = model.selection.get(method, {})
                rows.append({
                    "method": method, "source": est.source, "quantity": quantity,
                    "drive": drive, "unit": UNITS[quantity], **errors,
                    "cv_error": score.get("cv_error_mean", float("nan")),
                    "chosen": method in chosen_names and model.chosen.get(quantity) == method,
                    "cost": best / n * 1e6, "front_end_cost": front,
                    "n_revolutions": len(data),
                })
    table = pd.DataFrame(rows)
    return Comparison(table, _summary(table), dict(model.skipped), missing, model)
