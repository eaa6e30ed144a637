"""Calibration by grouped cross-validation: fit every method, score each on
held-out conditions, choose per quantity.

A campaign is a set of recordings, each a steady condition (a load ×
pressure × tread depth cell) or a slip sweep. A method is scored on
recordings it was not fitted on, through the same runner and tracker that
``estimate`` runs (:class:`~smarttire.estimators.runner.ModelRunner`), so the
score is that of the number a user will get:

- folds hold out whole conditions (:func:`condition_groups`): two recordings
  with the same labels (a repeat, or one file under two names) share a group,
  so one can never be in the training set while the other is scored;
- per held-out recording, the error of what ``estimate`` reports:
  the tracked load's mean absolute error [%] after a warm-up of
  :data:`WARMUP` revolutions; the slip angle's RMS error [deg]; the tracked
  tread depth's RMS error [mm] after the warm-up;
- per method, the mean and the 95th percentile of that error over the
  held-out recordings; the lowest mean wins its quantity.

The tread depth is chosen first (with the paper's load method feeding it),
then the load (with the chosen tread depth method feeding the methods that
need a tread depth), then the slip angle.

References
----------
T. Hastie, R. Tibshirani, J. Friedman, *The Elements of Statistical Learning*,
2nd ed., Springer 2009, section 7.10 (cross-validation; groups must not be
split across folds).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from smarttire.errors import DataError
from smarttire.estimators import base
from smarttire.estimators.model import CalibratedModel, TrackingSettings
from smarttire.estimators.runner import ModelRunner
from smarttire.features import RevolutionData

__all__ = [
    "WARMUP",
    "Selection",
    "condition_groups",
    "cross_validate",
    "fit_methods",
    "with_noise_priors",
]

#: Revolutions after the start of a recording before the tracked error counts.
WARMUP = 10
#: Folds of the cross-validation (fewer when the campaign has fewer conditions).
N_FOLDS = 5
#: The paper's methods: the default where nothing can be cross-validated.
PAPER_CHOICE = {"load": "deflection_rls", "slip_angle": "lateral_mlr",
                "tread_depth": "contact_length_tread", "load_contact_length": "contact_length_rls"}


def condition_groups(data: RevolutionData) -> np.ndarray:
    """A group number per revolution: recordings with the same conditions share one.

    The key of a recording is its labels' means (load [N] to 1 N, pressure
    [kPa] to 0.1, tread depth [mm] to 0.01, slip angle mean and span [deg]
    to 0.01, speed [m/s] to 0.1): a repeat of a condition, or the same file
    under two names, gets the same group.
    """
    n = len(data)
    if "recording" not in data.columns:
        return np.zeros(n, dtype=np.int64)
    keys: dict[tuple[float, ...], int] = {}
    out = np.zeros(n, dtype=np.int64)
    rounding = {"load": 0, "pressure": 1, "tread_depth": 2, "speed": 1}
    if data.has("camber"):
        rounding["camber"] = 2
    for idx in data.groups():
        key: list[float] = []
        for name, digits in rounding.items():
            v = data.column(name)[idx]
            v = v[np.isfinite(v)]
            key.append(round(float(v.mean()), digits) if v.size else float("nan"))
        slip = data.column("slip_angle")[idx]
        slip = slip[np.isfinite(slip)]
        key += [round(float(slip.mean()), 2), round(float(np.ptp(slip)), 2)] if slip.size \
            else [float("nan")] * 2
        k = tuple(-1e300 if x != x else x for x in key)
        out[idx] = keys.setdefault(k, len(keys))
    return out


def fit_methods(
    data: RevolutionData,
    names: Iterable[str],
    params: Mapping[str, Mapping[str, Any]] | None = None,
) -> tuple[dict[str, base.Estimator], dict[str, str]]:
    """Fit every method of ``names`` on ``data``; those that fail are skipped.

    Returns the fitted methods and, for each skipped one, why.
    """
    fitted: dict[str, base.Estimator] = {}
    skipped: dict[str, str] = {}
    for name in names:
        est = base.create(name, **dict((params or {}).get(name, {})))
        try:
            fitted[name] = est.fit(data)
        except (DataError, ValueError, np.linalg.LinAlgError) as exc:
            skipped[name] = str(exc)
    return fitted, skipped


@dataclass
class Selection:
    """What the cross-validation found.

    Attributes
    ----------
    scores : dict of str to dict
        Per method: ``quantity``, ``cv_error_mean``, ``cv_error_p95``,
        ``n_held_out`` (recordings scored), ``n_folds``, ``unit``.
    chosen : dict of str to str
        Output → method.
    residual_std : dict of str to float
        Per load and tread depth method: the pooled per-revolution residual σ
        on held-out recordings [N], [mm] (the trackers' noise priors).
    bias : dict of str to float
        Per load method: the relative RMS of its per-recording mean error on
        held-out recordings (a bias the tracker cannot see); per tread depth
        method, the same in mm (absolute).
    failures : dict of str to str
        Methods that failed in a fold, and why (they are not chosen).
    """

    scores: dict[str, dict[str, Any]] = field(default_factory=dict)
    chosen: dict[str, str] = field(default_factory=dict)
    residual_std: dict[str, float] = field(default_factory=dict)
    bias: dict[str, float] = field(default_factory=dict)
    failures: dict[str, str] = field(default_factory=dict)


def _folds(groups: np.ndarray, n_folds: int) -> list[np.ndarray]:
    """Boolean held-out masks; groups spread over folds in a fixed order."""
    unique = np.unique(groups)
    k = min(n_folds, unique.size)
    # Interleave the groups (they are numbered in campaign order, which runs
    # through the conditions), so every fold sees the whole design.
    assignment = {g: i % k for i, g in enumerate(unique)}
    fold_of = np.array([assignment[g] for g in groups])
    return [fold_of == i for i in range(k)]


def _recording_errors(truth: np.ndarray, estimate: np.ndarray, kind: str) -> float:
    ok = np.isfinite(truth) & np.isfinite(estimate)
    start = WARMUP if ok.sum() > WARMUP + 3 else 0
    sel = ok & (np.arange(truth.size) >= start)
    if not sel.any():
        return float("nan")
    err = estimate[sel] - truth[sel]
    if kind == "load":
        return float(100.0 * np.mean(np.abs(err) / truth[sel]))
    return float(np.sqrt(np.mean(err**2)))


def cross_validate(
    data: RevolutionData,
    names: Iterable[str],
    tracking: TrackingSettings,
    params: Mapping[str, Mapping[str, Any]] | None = None,
    n_folds: int = N_FOLDS,
    progress: Callable[[Iterable[Any], int], Iterable[Any]] | None = None,
) -> Selection:
    """Score every method of ``names`` by grouped cross-validation on ``data``.

    Parameters
    ----------
    data : RevolutionData
        The campaign (with a ``recording`` column and the labels).
    names : iterable of str
        Candidate methods.
    tracking : TrackingSettings
        The trackers the scores are measured through.
    params : mapping, optional
        Options per method.
    n_folds : int
    progress : callable, optional
        ``progress(iterable, total)`` around the folds.

    Returns
    -------
    Selection
    """
    names = list(names)
    groups = condition_groups(data)
    folds = _folds(groups, n_folds)
    selection = Selection()
    if len(folds) < 2:
        return selection
    rec = np.asarray(data.columns["recording"])
    per_fold: list[tuple[dict[str, base.Estimator], RevolutionData, list[np.ndarray]]] = []
    iterator: Iterable[Any] = folds
    if progress is not None:
        iterator = progress(folds, len(folds))
    for held in iterator:
        fitted, skipped = fit_methods(data.take(~held), names, params)
        for name, why in skipped.items():
            selection.failures.setdefault(name, why)
        test = data.take(held)
        test_rec = rec[held]
        parts = [np.flatnonzero(test_rec == r) for r in np.unique(test_rec)]
        per_fold.append((fitted, test, parts))

    errors: dict[str, list[float]] = {}
    residuals: dict[str, list[np.ndarray]] = {}
    biases: dict[str, list[float]] = {}

    def run(fitted: dict[str, base.Estimator], chosen: dict[str, str], test: RevolutionData,
            parts: list[np.ndarray]) -> Iterable[tuple[RevolutionData, dict[str, Any]]]:
        model = CalibratedModel(methods=fitted, chosen=chosen, tracking=tracking)
        runner = ModelRunner(model)
        for idx in parts:
            part = test.take(idx)
            runner.reset()
            yield part, runner.process(part)

    def score(name: str, output: str, chosen: dict[str, str]) -> None:
        quantity = base.get(name).quantity
        for fitted, test, parts in per_fold:
            if name not in fitted or any(m not in fitted for m in chosen.values()):
                continue
            for part, out in run(fitted, chosen, test, parts):
                truth = part.column(quantity)
                errors.setdefault(name, []).append(
                    _recording_errors(truth, np.asarray(out[quantity]), quantity))
                if quantity == "load":
                    meas = np.asarray(out["load_revolution"])
                    ok = np.isfinite(meas) & np.isfinite(truth)
                    residuals.setdefault(name, []).append(meas[ok] - truth[ok])
                    if ok.any():
                        biases.setdefault(name, []).append(
                            float(np.mean((meas[ok] - truth[ok]) / truth[ok])))
                elif quantity == "tread_depth":
                    meas = np.asarray(out["tread_depth"])
                    ok = np.isfinite(meas) & np.isfinite(truth)
                    residuals.setdefault(name, []).append(meas[ok] - truth[ok])
                    if ok.any():  # absolute [mm]: a tread depth's bias is not relative
                        biases.setdefault(name, []).append(
                            float(np.mean(meas[ok] - truth[ok])))
        values = np.array([e for e in errors.get(name, []) if np.isfinite(e)])
        pooled = np.concatenate(residuals.get(name, [np.zeros(0)]))
        if pooled.size:
            selection.residual_std[name] = float(np.sqrt(np.mean(pooled**2)))
        b = np.array(biases.get(name, []))
        if b.size:
            selection.bias[name] = float(np.sqrt(np.mean(b**2)))
        selection.scores[name] = {
            "quantity": quantity,
            "output": output,
            "cv_error_mean": float(values.mean()) if values.size else float("nan"),
            "cv_error_p95": float(np.percentile(values, 95)) if values.size else float("nan"),
            "n_held_out": int(values.size),
            "n_folds": len(folds),
            "unit": {"load": "%", "slip_angle": "deg", "tread_depth": "mm"}[quantity],
        }

    def best(candidates: list[str]) -> str | None:
        scored = [(selection.scores[c]["cv_error_mean"], c) for c in candidates
                  if c in selection.scores and np.isfinite(selection.scores[c]["cv_error_mean"])]
        return min(scored)[1] if scored else None

    by_quantity = {q: [n for n in names if base.get(n).quantity == q] for q in base.QUANTITIES}
    feeder = "deflection_rls" if "deflection_rls" in names else next(
        (n for n in by_quantity["load"] if base.get(n).depends_on is None), None)
    # 1. tread depth, fed by the paper's load method
    if feeder is not None:
        for name in by_quantity["tread_depth"]:
            score(name, "tread_depth", {"load": feeder, "tread_depth": name})
    tread = best(by_quantity["tread_depth"])
    if tread is not None:
        selection.chosen["tread_depth"] = tread
    # 2. load, fed by the chosen tread depth method
    for name in by_quantity["load"]:
        chosen = {"load": name}
        if base.get(name).depends_on == "tread_depth":
            if tread is None:
                continue
            chosen["tread_depth"] = tread
        score(name, "load", chosen)
    load = best(by_quantity["load"])
    if load is not None:
        selection.chosen["load"] = load
    # 3. slip angle
    for name in by_quantity["slip_angle"]:
        score(name, "slip_angle", {"slip_angle": name})
    slip = best(by_quantity["slip_angle"])
    if slip is not None:
        selection.chosen["slip_angle"] = slip
    return selection


def with_noise_priors(tracking: TrackingSettings, selection: Selection,
                      chosen: Mapping[str, str]) -> TrackingSettings:
    """The trackers' noise priors and the load and tread depth biases, from the
    cross-validation of the methods in ``chosen`` (output → method: the choice,
    overrides included)."""
    load, tread = tracking.load, tracking.tread_depth
    name = chosen.get("load", "")
    r = selection.residual_std.get(name, float("nan"))
    if np.isfinite(r) and r > 0:
        load = replace(load, measurement_noise=r**2)
    bias = selection.bias.get(name, 0.0)
    r = selection.residual_std.get(chosen.get("tread_depth", ""), float("nan"))
    if np.isfinite(r) and r > 0:
        tread = replace(tread, measurement_noise=r**2)
    tread_bias = selection.bias.get(chosen.get("tread_depth", ""), 0.0)
    return replace(tracking, load=load, tread_depth=tread, load_bias=bias,
                   tread_bias=tread_bias)
