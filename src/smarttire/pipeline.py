"""The pipeline: campaign → calibrated model; recording → per-revolution table.

Chains the layers below it (revolutions, features, models, estimators) and
holds no signal processing of its own:

- :func:`calibrate` fits every model a campaign supports (Singh & Taheri,
  section 4: equation (1) on the peak radial deflection, the same form on the
  contact length for comparison, the slip angle regression of section 4.2, and
  a tread depth model);
- :func:`estimate` gives the per-revolution table of the contract
  (DESIGN.md section 5), load tracked by RLS (equation 2);
- :func:`evaluate` sets that table against the recording's labels, in the
  paper's terms: load error in %, convergence in revolutions, slip angle error
  in degrees.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from smarttire.errors import DataError, MissingInputError
from smarttire.estimation import ESTIMATE_COLUMNS, EXTRA_COLUMNS, RevolutionEstimator
from smarttire.features import FeatureSettings, extract_features
from smarttire.models.calibrated import CalibratedModel, EstimatorSettings
from smarttire.models.linear import LinearModel
from smarttire.models.load import ContactLengthLoadModel, DeflectionLoadModel, TreadDepthModel
from smarttire.recording import Recording

__all__ = [
    "ESTIMATE_COLUMNS",
    "EXTRA_COLUMNS",
    "CampaignFeatures",
    "Evaluation",
    "calibrate",
    "campaign_features",
    "campaign_files",
    "estimate",
    "evaluate",
    "load_error_summary",
]

#: Tolerance of the convergence criterion (the paper's "predict the load within").
CONVERGENCE_TOLERANCE = 0.05
#: A campaign whose speeds span more than this [m/s] gets the speed term.
SPEED_TERM_SPAN = 5.0
#: Slip angle regressors (section 4.2).
SLIP_TERMS = ("lateral_deflection", "lateral_slope")
#: A campaign whose tread depths span more than this [mm] gets the tread models.
TREAD_TERM_SPAN = 1.0

ProgressFactory = Callable[[Iterable[Any], int], Iterable[Any]]


# -- campaigns --------------------------------------------------------------------


def campaign_files(inputs: Sequence[str | os.PathLike[str]]) -> list[Path]:
    """Recording files of a campaign: files as given, folders expanded (sorted).

    A folder contributes every file of a supported format in it, except an
    index named ``campaign.*`` (the simulator's list of conditions).
    """
    from smarttire.io import FORMATS

    files: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            found = sorted(
                p
                for p in path.iterdir()
                if p.is_file() and p.suffix.lower() in FORMATS and p.stem != "campaign"
            )
            if not found:
                raise DataError("the folder holds no recordings", str(path))
            files.extend(found)
        else:
            files.append(path)
    if not files:
        raise DataError("no recordings given")
    return files


@dataclass
class CampaignFeatures:
    """Per-revolution features of a whole campaign, one table."""

    table: pd.DataFrame
    n_recordings: int
    files: list[str] = field(default_factory=list)


def campaign_features(
    campaign: Sequence[Recording | str | os.PathLike[str]],
    settings: FeatureSettings | None = None,
    progress: ProgressFactory | None = None,
    channels: Any = None,
) -> CampaignFeatures:
    """Features of every revolution of every recording in ``campaign``.

    ``campaign`` holds recordings, files or folders (read through the
    channel map ``channels`` when given, see :func:`smarttire.io.read`). The
    table gets a ``recording`` column (index of the recording).
    """
    from smarttire.io import read

    settings = settings or FeatureSettings()
    items: list[Recording | Path] = []
    for item in campaign:
        if isinstance(item, Recording):
            items.append(item)
        else:
            items.extend(campaign_files([item]))
    iterator: Iterable[Recording | Path] = items
    if progress is not None:
        iterator = progress(items, len(items))
    tables, names = [], []
    for i, item in enumerate(iterator):
        recording = item if isinstance(item, Recording) else read(item, channels)
        names.append(str(item) if not isinstance(item, Recording) else f"recording {i}")
        table = extract_features(recording, settings)
        table.insert(0, "recording", i)
        tables.append(table)
    table = pd.concat(tables, ignore_index=True) if tables else pd.DataFrame()
    return CampaignFeatures(table, len(items), names)


def _clean(table: pd.DataFrame, columns: Sequence[str]) -> pd.DataFrame:
    """Rows where ``columns`` are finite and the revolution itself is sound.

    A flag on one axis (NaN or saturation) has already blanked the features of
    that axis, so those rows drop out only of the fits that need them.
    """
    flags = table["flags"].astype(str)
    mask = ~flags.str.contains(r"\b(?:gap|period|no_edges)\b", regex=True)
    for name in columns:
        mask &= np.isfinite(table[name].to_numpy(dtype=np.float64))
    return table[mask]


def _spans(table: pd.DataFrame, name: str, span: float) -> bool:
    """True when column ``name`` is finite throughout and spans more than ``span``."""
    if name not in table or len(table) == 0:
        return False
    values = table[name].to_numpy(dtype=np.float64)
    return bool(np.isfinite(values).all() and np.ptp(values) > span)


def _range(table: pd.DataFrame, name: str) -> list[float] | None:
    if name not in table:
        return None
    values = table[name].to_numpy(dtype=np.float64)
    values = values[np.isfinite(values)]
    return [float(values.min()), float(values.max())] if values.size else None


def calibrate(
    campaign: Sequence[Recording | str | os.PathLike[str]],
    features: FeatureSettings | None = None,
    estimator: EstimatorSettings | None = None,
    progress: ProgressFactory | None = None,
    channels: Any = None,
) -> CalibratedModel:
    """Fit a :class:`CalibratedModel` on a campaign.

    Parameters
    ----------
    campaign : sequence of Recording, file or folder
        Recordings at known conditions, with ``load`` and ``pressure`` (column
        or constant) at least; ``slip_angle`` and ``tread_depth`` labels add
        the slip angle and tread depth models.
    features, estimator : optional
        Processing settings (stored in the model).
    progress : callable, optional
        ``progress(iterable, total)`` wrapping the loop over recordings.
    channels : channel map or its TOML path, optional
        For campaign files in a logger's own channel names and units.

    Raises
    ------
    DataError
        If the campaign lacks the labels the load model needs, or has too few
        clean revolutions.
    """
    features = features or FeatureSettings()
    estimator = estimator or EstimatorSettings()
    data = campaign_features(campaign, features, progress, channels)
    table = data.table
    for name in ("load", "pressure"):
        if name not in table or not np.isfinite(table[name].to_numpy(dtype=float)).any():
            raise MissingInputError(
                f"the campaign has no {name!r} (a column or a metadata constant in each "
                "recording): it is needed to fit the load model"
            )
    base = _clean(table, ["load", "pressure", "radial_deflection"])
    if len(base) < 5:
        raise DataError(
            f"the campaign has {len(base)} clean revolutions with load and pressure; "
            "at least 5 are needed"
        )
    # Optional terms only where the campaign spans the variable (models.load).
    speed_term = _spans(base, "speed", SPEED_TERM_SPAN)
    tread_term = _spans(base, "tread_depth", TREAD_TERM_SPAN)
    deflection = DeflectionLoadModel(speed_term=speed_term, tread_term=tread_term).fit(
        base["load"], base["pressure"], base["radial_deflection"], base["speed"],
        base["tread_depth"] if tread_term else None,
    )
    contact = None
    tread = None
    cl = _clean(table, ["load", "pressure", "contact_length", "speed"])
    if len(cl) >= 7:
        contact = ContactLengthLoadModel(speed_term=speed_term).fit(
            cl["load"], cl["pressure"], cl["contact_length"], cl["speed"]
        )
        td = _clean(cl, ["tread_depth"]) if "tread_depth" in cl else cl.iloc[:0]
        if len(td) >= 10 and _spans(td, "tread_depth", TREAD_TERM_SPAN):
            tread = TreadDepthModel(speed_term=speed_term).fit(
                td["load"], td["pressure"], td["contact_length"], td["speed"], td["tread_depth"]
            )
    slip = None
    if "slip_angle" in table:
        sl = _clean(table, ["slip_angle", *SLIP_TERMS])
        if len(sl) >= 10 and np.ptp(sl["slip_angle"]) > 0.5:
            slip = LinearModel("slip_angle", SLIP_TERMS).fit(sl)
    circumference = None
    if "speed_channel" in table:
        sp = _clean(table, ["speed_channel", "period"])
        if len(sp):
            circumference = float(np.median(sp["speed_channel"] * sp["period"]))
    campaign_info: dict[str, Any] = {
        "n_recordings": data.n_recordings,
        "n_revolutions": len(table),
        "n_clean_revolutions": int(table["flags"].eq("").sum()),
        "range": {
            name: rng
            for name in ("load", "pressure", "tread_depth", "slip_angle", "speed")
            if (rng := _range(table, name)) is not None
        },
        "files": [os.path.basename(f) for f in data.files],
    }
    return CalibratedModel(
        deflection=deflection,
        contact_length=contact,
        slip_angle=slip,
        tread_depth=tread,
        rolling_circumference=circumference,
        features=features,
        estimator=estimator,
        campaign=campaign_info,
    )


# -- estimation -------------------------------------------------------------------


@dataclass
class EstimateResult:
    """What :func:`estimate` gives: the table, what could not be computed, and
    the features it came from (with the per-revolution means of the labels)."""

    table: pd.DataFrame
    warnings: list[str] = field(default_factory=list)
    features: pd.DataFrame = field(default_factory=pd.DataFrame)


def estimate(
    recording: Recording, model: CalibratedModel, method: str | None = None
) -> EstimateResult:
    """The per-revolution table of ``recording`` under ``model``.

    Returns the contract's columns (:data:`ESTIMATE_COLUMNS`) and a few more
    (:data:`EXTRA_COLUMNS`); a column the data cannot give is present and NaN,
    and a warning says why.

    ``method`` names one of the Table 1 methods fitted into the model file
    (``calibrate --methods``): its estimate then fills the ``load`` (and
    ``load_std``) or the ``slip_angle`` column, by the quantity it estimates,
    instead of the paper's method.

    Raises
    ------
    MissingInputError
        If the recording has no pressure (column or constant): the load models
        need it.
    """
    if not recording.has("pressure"):
        raise MissingInputError(
            "no 'pressure' (neither a column nor a metadata constant): the load "
            "models need the inflation pressure [kPa]"
        )
    feats = extract_features(recording, model.features, model.rolling_circumference)
    has_lateral = recording.acc_lateral is not None
    estimator = RevolutionEstimator(model)
    warnings = estimator.warnings(has_lateral)
    if len(feats) == 0:
        warnings.insert(
            0,
            "no complete revolution found (a recording needs at least three contact "
            "patches, about two revolutions)",
        )
    table = estimator.process(feats, has_lateral)
    if method is not None:
        _use_method(table, recording, model, method)
        warnings.append(f"the {_method_quantity(method)} column is from method {method}")
    return EstimateResult(table, warnings, feats)


def _method_quantity(name: str) -> str:
    from smarttire.estimators import base

    return str(base.get(name).quantity)


def _use_method(table: pd.DataFrame, recording: Recording, model: CalibratedModel,
                name: str) -> None:
    """Put the estimate of the fitted Table 1 method ``name`` into ``table``."""
    from smarttire.estimators.base import MethodSet

    if model.methods is None:
        raise MissingInputError(
            "the model file holds no Table 1 methods: calibrate with --methods"
        )
    methods = MethodSet.from_dict(model.methods)
    out = methods.estimate(recording, [name]).set_index("revolution")
    quantity = _method_quantity(name)
    values = out[name].reindex(table["revolution"]).to_numpy(dtype=np.float64)
    table[quantity] = values
    if quantity == "load":
        std = out.get(f"{name}_std")
        table["load_std"] = (
            std.reindex(table["revolution"]).to_numpy(dtype=np.float64)
            if std is not None else np.nan
        )


# -- evaluation -------------------------------------------------------------------


def load_error_summary(
    estimate_n: np.ndarray, truth_n: np.ndarray, tolerance: float = CONVERGENCE_TOLERANCE
) -> dict[str, float]:
    """Load error in the paper's terms.

    Parameters
    ----------
    estimate_n, truth_n : ndarray
        Estimated and true load per revolution [N].
    tolerance : float
        Relative error band of the convergence criterion.

    Returns
    -------
    dict
        ``convergence``: the first revolution after which the error stays
        within ``tolerance`` until the first load step (or the end), in
        revolutions from the start; ``recovery``: the longest such time after
        a load step (a change of the true load by more than ``tolerance``
        within three revolutions); ``error_mean`` and ``error_max`` [%]: mean
        and largest absolute error over the revolutions after convergence,
        transients after steps included; ``error_steady`` [%]: the mean
        without those transients.
    """
    est = np.asarray(estimate_n, dtype=np.float64)
    true = np.asarray(truth_n, dtype=np.float64)
    ok = np.isfinite(est) & np.isfinite(true) & (true > 0)
    nan = float("nan")
    if ok.sum() == 0:
        return {"convergence": nan, "recovery": nan, "error_mean": nan,
                "error_max": nan, "error_steady": nan, "n": 0}
    rel = np.full(est.size, np.inf)
    rel[ok] = np.abs(est[ok] - true[ok]) / true[ok]
    # Load steps: a change of more than the tolerance over three revolutions.
    shifted = np.r_[true[:3], true[:-3]] if true.size > 3 else true
    with np.errstate(invalid="ignore"):
        jumps = np.flatnonzero(np.abs(true - shifted) > tolerance * np.abs(shifted))
    # Keep the first index of each run of step indices.
    steps = jumps[np.r_[True, np.diff(jumps) > 3]] if jumps.size else jumps
    bounds = [0, *steps.tolist(), est.size]

    def settle(lo: int, hi: int) -> int:
        """Revolutions from ``lo`` until the error stays in the band up to ``hi``."""
        inside = rel[lo:hi] <= tolerance
        if inside.size == 0:
            return 0
        if not inside[-1]:
            return hi - lo
        outside = np.flatnonzero(~inside)
        return int(outside[-1] + 1) if outside.size else 0

    times = [settle(bounds[i], bounds[i + 1]) for i in range(len(bounds) - 1)]
    convergence = times[0]
    transient = np.zeros(est.size, dtype=bool)
    for i, t in enumerate(times):
        transient[bounds[i] : bounds[i] + t] = True
    after = np.arange(est.size) >= convergence
    sel = after & ok
    steady = sel & ~transient
    pct = 100.0 * np.where(np.isfinite(rel), rel, np.nan)
    return {
        "convergence": float(convergence),
        "recovery": float(max(times[1:])) if len(times) > 1 else 0.0,
        "error_mean": float(np.nanmean(pct[sel])) if sel.any() else nan,
        "error_max": float(np.nanmax(pct[sel])) if sel.any() else nan,
        "error_steady": float(np.nanmean(pct[steady])) if steady.any() else nan,
        "n": int(ok.sum()),
    }


@dataclass
class Evaluation:
    """Errors of an estimate against the recording's labels."""

    summary: dict[str, dict[str, float]]
    table: pd.DataFrame
    warnings: list[str] = field(default_factory=list)

    def rows(self) -> list[tuple[str, str, str, float]]:
        """(quantity, metric, unit, value) rows for printing."""
        units = {"convergence": "rev", "recovery": "rev", "n": "rev"}
        out = []
        for quantity, metrics in self.summary.items():
            for metric, value in metrics.items():
                unit = units.get(metric, "%" if quantity.startswith("load") else
                                 ("deg" if quantity == "slip_angle" else
                                  ("mm" if quantity == "tread_depth" else "m/s")))
                out.append((quantity, metric, unit, value))
        return out


def evaluate(recording: Recording, model: CalibratedModel) -> Evaluation:
    """Estimate ``recording`` and set the result against its labels.

    Quantities without a label in the recording are left out of the summary.
    """
    result = estimate(recording, model)
    table = result.table
    feats_truth = result.features
    summary: dict[str, dict[str, float]] = {}
    warnings = list(result.warnings)
    if "load" in feats_truth:
        true_load = feats_truth["load"].to_numpy(dtype=np.float64)
        table["true_load"] = true_load
        summary["load"] = load_error_summary(table["load"].to_numpy(), true_load)
        summary["load_contact_length"] = load_error_summary(
            table["load_contact_length"].to_numpy(), true_load
        )
    else:
        warnings.append("no load label: load errors are not computed")
    if "slip_angle" in feats_truth:
        truth = feats_truth["slip_angle"].to_numpy(dtype=np.float64)
        table["true_slip_angle"] = truth
        err = table["slip_angle"].to_numpy() - truth
        ok = np.isfinite(err)
        summary["slip_angle"] = {
            "error_rms": float(np.sqrt(np.mean(err[ok] ** 2))) if ok.any() else np.nan,
            "error_max": float(np.max(np.abs(err[ok]))) if ok.any() else np.nan,
            "error_mean": float(np.mean(err[ok])) if ok.any() else np.nan,
            "n": int(ok.sum()),
        }
    if "tread_depth" in feats_truth:
        truth = feats_truth["tread_depth"].to_numpy(dtype=np.float64)
        table["true_tread_depth"] = truth
        err = table["tread_depth"].to_numpy() - truth
        ok = np.isfinite(err)
        half = np.arange(err.size) >= err.size // 2  # after the tracker settled
        sel = ok & half
        summary["tread_depth"] = {
            "error_mean": float(np.mean(err[sel])) if sel.any() else np.nan,
            "error_rms": float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else np.nan,
            "n": int(sel.sum()),
        }
    if "speed" in recording and model.rolling_circumference:
        err = table["speed_from_period"].to_numpy() - table["speed"].to_numpy()
        ok = np.isfinite(err)
        summary["speed_from_period"] = {
            "error_rms": float(np.sqrt(np.mean(err[ok] ** 2))) if ok.any() else np.nan,
            "error_max": float(np.max(np.abs(err[ok]))) if ok.any() else np.nan,
            "n": int(ok.sum()),
        }
    return Evaluation(summary, table, warnings)
