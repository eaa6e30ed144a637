"""Calibration in service: four wheels' models refined together on one drive.

A model from the size prior (:mod:`smarttire.prior`) or an old rig campaign
knows its tyre only roughly. On a car the four tyres measure one thing
together: the four quasi-static loads carry the vehicle's weight, and they
move between the wheels as the bus's accelerations say (quasi-static rigid
body on a level road, as in :mod:`smarttire.vehicle`). Each wheel's load
estimate ``P_i`` from its starting model is taken to be off by a gain and an
offset, ``F_i = g_i·P_i + o_i``, and over the drive, averaged over short
bins (:data:`BIN`), every bin ``b`` gives one equation per wheel:

    g_i·P_ib + o_i = S_i + c_i·A·a_x,b + d_i·a_y,b          (+ noise)

with ``S_i`` the wheel's static load, ``A = m·h/(2L)`` the longitudinal
transfer per wheel and m/s² (``c_i = −1`` front, ``+1`` rear), and the lateral
transfer per axle ``B_f = m·h·ρ/t``, ``B_r = m·h·(1−ρ)/t`` (``d_i = −B`` on the
left, ``+B`` on the right); and one for the vehicle:

    S_FL + S_FR + S_RL + S_RR = m·g.

The noise is in the measurement ``P``, so the estimate is made in two steps.
First, per wheel, ordinary least squares of the binned measurement on the
bus: ``P_ib = α_i + β_i·a_x,b + γ_i·a_y,b``. Then the physics behind the slopes
and intercepts — ``β_i = c_i·A/g_i + κ_x``, ``γ_i = d_i·B_axle/g_i + κ_y``,
``Σ(g_i·α_i + o_i) = m·g`` — is solved for ``φ = (g, o, A, B_f, B_r, m, κ_x,
κ_y)`` by Gauss–Newton with Gaussian priors. ``κ_x`` and ``κ_y`` are what an
acceleration does to every wheel's measurement alike beside the load it moves
(the sensors feel the braking and the slip angle too); the load transfer is
antisymmetric between the wheels, so the two separate. The priors: each
wheel's correction is held as its level ``r = g + o/α`` (the truth over the
model at the wheel's static measurement) and its slope ``g``. Four size-prior
models (one tyre type on four sensor units) share the prior's error across
worlds in level and slope (``load_bias``: the tyre's stiffness) and differ by
the units' spreads the prior measured on fitted worlds' four units
(:func:`smarttire.prior.unit_spreads`: a unit that reads high does so in
level and slope alike); rig models are independent (``load_bias``, a share
:data:`OFFSET_SHARE` of it the offset's). The offsets about 0, the mass
``N(m, σ)`` where it is given (``--mass 1650±30``) and a wide state
otherwise. The second step is the iterated extended Kalman filter's
measurement update over the calibration parameters (Gauss–Newton on the
posterior; Simon, *Optimal State Estimation*, 2006, section 13.2); the
slopes' covariance is the first step's (its residuals) plus a model error
relative to each slope — what the rigid-body transfer leaves out, each
wheel's own sensor feeling the accelerations — whose size is the drive's
own: the value of :data:`MODEL_ERROR_GRID` under which the measured slopes
are most likely (type-II maximum likelihood on the linearised problem).
Without it a drive's slopes are trusted to their regression's σ, and a
wheel whose sensor feels the cornering pulls the common scale.

What the drive can and cannot tell:

- the equations are homogeneous in the gains, offsets, transfers and mass:
  a car twice as heavy on tyres twice as stiff reads the same. Without a
  known mass the common scale of the four gains is not observable; it stays
  where the starting models put it (their prior), and the result says so in
  words, with no mass;
- the gains relative to each other, the centre of gravity's height
  ``h = 2·L·A/m`` and its position behind the front axle
  ``x = L·(S_RL + S_RR)/ΣS`` are ratios and are observable either way, given
  longitudinal acceleration (braking, accelerating); the lateral transfer
  separates left from right;
- the offsets trade with the static loads; they keep their prior: one
  wheel's level against another's is what the starting models' prior says
  (for four size-prior models, the units' spread), the drive cannot tell it;
- four tyres that aged together since their models were made (wear: the
  deflection falls some 2 % from new to the limit) moved together: a stated
  ``drift`` widens the four levels and slopes by a common σ, which a given
  mass then fixes (without it, a rig model's own small bias holds them).
  Wear does not move every feature alike: a rig's cross-validation on the new
  tyre may have chosen the contact length, which moves 15–20 % over the tread's
  life. With a mass given, the weight is asked first whether the starting
  method's static loads carry it (:func:`choose_by_weight`); where they are more
  than :data:`WEIGHT_Z` σ off and another method's agree better, that one is
  refined and chosen.

The refined model of each wheel is its starting model with the chosen load
method's equation (1) transformed exactly so that it gives ``g·P + o`` (for a
size prior's model, every polynomial method's load axis alike, the tread
depth's included: they share the prior's error)
(``p10, p11 ÷ g``; ``p00 − o·p10/g``, ``p01 − o·p11/g``), its ``load_bias``
the posterior's relative σ, and its expected error (``cv_error_mean``,
``cv_error_p95``) that of the tracked load per revolution: the bias on top of
the drive's own scatter of the wheel's refined tracked load about the fitted
physics (:func:`expected_error`; the road's dynamic load, the tracker's lag,
what the rigid-body transfer leaves out — a bias σ alone states only the
calibration's share of the error). What it moved and what it expects are in
the model file's ``campaign.in_service``.

Refused, naming them: recordings that do not overlap in time
(:data:`MIN_OVERLAP`), wheels whose mean speeds over the overlap disagree by
more than :data:`SPEED_AGREEMENT`, a mass outside :data:`MASS_RANGE`.
"""

from __future__ import annotations

import copy
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd

from smarttire.constants import G
from smarttire.errors import DataError
from smarttire.estimators.model import CalibratedModel
from smarttire.recording import Recording

__all__ = [
    "BIN",
    "BUS_CHANNELS",
    "MASS_RANGE",
    "MIN_OVERLAP",
    "SPEED_AGREEMENT",
    "WEIGHT_Z",
    "WHEELS",
    "InServiceResult",
    "WheelResult",
    "bus_per_revolution",
    "calibrate_in_service",
    "choose_by_weight",
    "choose_method",
    "expected_error",
    "method_loads",
    "parse_mass",
    "refine",
    "refined_model",
    "wheel_table",
]

WHEELS = ("FL", "FR", "RL", "RR")
#: The bus channels read from the recordings: longitudinal and lateral acceleration [m/s²].
BUS_CHANNELS = ("vehicle_acc_longitudinal", "vehicle_acc_lateral")
#: Length of the bins the revolutions are averaged over [s].
BIN = 0.5
#: Shortest common stretch of the four recordings [s].
MIN_OVERLAP = 5.0
#: Largest disagreement of two wheels' mean speeds over the overlap [-].
SPEED_AGREEMENT = 0.02
#: Plausible mass of a road vehicle on four wheels [kg].
MASS_RANGE = (300.0, 10000.0)
#: Share of the starting models' gain variance that the four tyres share when
#: they come from one size prior (one tyre type: its stiffness within the size
#: is common, the sensor units' gains are not); rig models are independent.
PRIOR_COMMON_SHARE = 0.8
#: The offset's share of a starting model's relative bias σ (the rest is the
#: gain's): a tyre stiffer or softer than its model is off in proportion.
OFFSET_SHARE = 0.3
#: Smallest share of a drive's revolutions the chosen load method must measure on
#: every wheel before another refinable method that measures more replaces it
#: (:func:`choose_method`): the tracker holds the load over the rest.
MIN_AVAILABLE = 0.8
#: The weight's prior-predictive z (:func:`choose_by_weight`) beyond which the
#: starting models' load method is asked whether another agrees better (a
#: two-sided 3σ: one drive in 370 of good models would ask).
WEIGHT_Z = 3.0
#: The polynomial load methods whose equation (1) can be refined.
REFINABLE = ("deflection_rls", "deflection_tread", "contact_length_rls")
#: Prior σ of the acceleration's direct effect on every wheel's measurement
#: (``κ_x``), relative to the longitudinal transfer per wheel: it trades with
#: the front axle's gains against the rear's, so it is held near 0.
DIRECT_X_PRIOR = 0.0
#: Methods whose equation (1) has the load as an axis (a feature in load,
#: pressure, speed and tread depth), which a rescaled load axis moves alike.
LOAD_AXIS = ("deflection_rls", "deflection_tread", "contact_length_rls", "contact_length_tread")
#: Smallest prior relative σ of a gain (a model that claims no bias still has some).
MIN_GAIN_PRIOR = 0.005
#: Candidate relative model errors of the load-transfer slopes (each wheel's
#: slope's σ beyond its regression's, relative to the slope); the drive picks
#: the most likely one.
MODEL_ERROR_GRID = (0.0, 0.005, 0.01, 0.02, 0.03, 0.05, 0.08, 0.12, 0.2, 0.3)
#: Candidate common drifts of the four starting models (:func:`refine`'s
#: ``fit_drift``): how far they may have moved together since they were made [-].
DRIFT_GRID = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4)
#: The mass's posterior σ relative to its prior one (the common scale) above
#: which the mass is reported as unobservable.
UNOBSERVABLE = 0.8


def parse_mass(text: str) -> tuple[float, float]:
    """A mass and its σ [kg] from ``1650±30``, ``1650+-30``, ``1650+/-30`` or ``1650``.

    Without a σ it is 1 % of the mass.

    Raises
    ------
    DataError
        For text that is not a mass, a σ that is not positive, or a mass
        outside :data:`MASS_RANGE`.

    Examples
    --------
    >>> parse_mass("1650±30"), parse_mass("1650")
    ((1650.0, 30.0), (1650.0, 16.5))
    """
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(?:(?:±|\+-|\+/-)\s*([0-9]*\.?[0-9]+))?\s*(?:kg)?\s*",
                     str(text))
    if m is None:
        raise DataError(f"mass {text!r} is not a number of kilograms with an optional σ "
                        "(1650±30 or 1650+-30)")
    mass = float(m.group(1))
    sigma = float(m.group(2)) if m.group(2) else 0.01 * mass
    if not MASS_RANGE[0] <= mass <= MASS_RANGE[1]:
        raise DataError(f"mass {mass:g} kg is outside the plausible {MASS_RANGE[0]:g}-"
                        f"{MASS_RANGE[1]:g} kg of a car or van on four wheels")
    if not sigma > 0:
        raise DataError(f"mass {text!r}: its σ must be positive")
    return mass, sigma


def bus_per_revolution(recording: Recording, time: np.ndarray, period: np.ndarray
                       ) -> dict[str, np.ndarray]:
    """The bus channels averaged over each revolution (``time ± period/2``), or
    absent when the recording has none."""
    t = np.asarray(recording.time, dtype=np.float64)
    out = {}
    for name in BUS_CHANNELS:
        if name not in recording.channels:
            continue
        x = np.asarray(recording[name], dtype=np.float64)
        ok = np.isfinite(x)
        cum = np.concatenate([[0.0], np.cumsum(np.where(ok, x, 0.0))])
        cnt = np.concatenate([[0.0], np.cumsum(ok)])
        half = np.where(np.isfinite(period), period, 0.1) / 2.0
        lo = np.searchsorted(t, time - half)
        hi = np.searchsorted(t, time + half)
        with np.errstate(invalid="ignore", divide="ignore"):
            out[name] = (cum[hi] - cum[lo]) / (cnt[hi] - cnt[lo])
    return out


def wheel_table(recording: Recording, model: CalibratedModel) -> pd.DataFrame:
    """A wheel's per-revolution table under ``model`` with the bus channels beside it:
    ``time``, ``period``, ``speed``, ``load_revolution`` (the starting model's
    measurement), the bus channels."""
    from smarttire.pipeline import estimate

    table = estimate(recording, model).table
    out = table[["time", "period", "speed", "load", "load_revolution"]].copy()
    for name, values in bus_per_revolution(recording, table["time"].to_numpy(dtype=float),
                                           table["period"].to_numpy(dtype=float)).items():
        out[name] = values
    for name, values in method_loads(model, table).items():
        out[f"load_revolution_{name}"] = values
    return out


def method_loads(model: CalibratedModel, data: Any) -> dict[str, np.ndarray]:
    """Each revolution's load from every refinable method of ``model`` but its
    chosen one (:data:`REFINABLE`), on ``data`` (a per-revolution table or the
    front end's revolutions); methods whose inputs ``data`` lacks are left out."""
    out = {}
    for name in REFINABLE:
        if name == model.chosen.get("load") or name not in model.methods:
            continue
        try:
            out[name] = np.asarray(model.methods[name].predict(data), dtype=np.float64)
        except Exception:  # a method the data cannot feed is no candidate
            continue
    return out


def choose_method(tables: Mapping[str, pd.DataFrame], models: Mapping[str, CalibratedModel],
                  switch: bool = True
                  ) -> tuple[dict[str, pd.DataFrame], dict[str, CalibratedModel], list[str]]:
    """The load method to refine: the starting models' chosen one, unless it
    measures fewer than :data:`MIN_AVAILABLE` of some wheel's revolutions on
    this drive (a sensor channel that saturates at speed) and another
    refinable method of all four models measures more of them (its column
    ``load_revolution_<name>``, :func:`wheel_table`). Returns the tables with
    that method's loads as ``load_revolution``, the models with it chosen,
    and a note when it changed; with ``switch`` False, the tables and models
    as they are and a note saying what measured more.

    A switch is not free: the contact length moves 15–20 % over the tread's
    life (the paper's Table 3), the deflection some 2 %, so a model switched to
    it is good on this drive and drifts with wear unless refined again.
    """
    def share(values: pd.Series) -> float:
        return float(np.mean(np.isfinite(values.to_numpy(dtype=np.float64))))

    chosen = {w: models[w].chosen.get("load") for w in WHEELS}
    have = min(share(tables[w]["load_revolution"]) for w in WHEELS)
    if have >= MIN_AVAILABLE or len(set(chosen.values())) != 1:
        return dict(tables), dict(models), []
    best, best_share = None, have
    for name in REFINABLE:
        column = f"load_revolution_{name}"
        if not all(column in tables[w] for w in WHEELS):
            continue
        got = min(share(tables[w][column]) for w in WHEELS)
        if got > best_share:
            best, best_share = name, got
    if best is None:
        return dict(tables), dict(models), []
    if not switch:
        return dict(tables), dict(models), [
            f"load method: {chosen['FL']} measured only {100 * have:.0f} % of the drive's "
            f"revolutions on some wheel (a channel saturating?), {best} "
            f"{100 * best_share:.0f} %: --switch-method refines and chooses {best} (good on "
            "this drive; it drifts with wear unless refined again)"]
    switched = _with_method(tables, models, best)
    assert switched is not None
    new_tables, new_models = switched
    note = (f"load method: {chosen['FL']} measured {100 * have:.0f} % of the drive's "
            f"revolutions at least (a channel saturating?), {best} {100 * best_share:.0f} %: "
            f"{best} is refined and chosen")
    return new_tables, new_models, [note]


def _with_method(tables: Mapping[str, pd.DataFrame], models: Mapping[str, CalibratedModel],
                 name: str) -> tuple[dict[str, pd.DataFrame], dict[str, CalibratedModel]] | None:
    """The tables with ``name``'s loads as ``load_revolution`` and the models with it
    chosen; None if some wheel's table lacks them (:func:`wheel_table`)."""
    new_tables, new_models = {}, {}
    for w in WHEELS:
        if models[w].chosen.get("load") == name:
            new_tables[w], new_models[w] = tables[w], models[w]
            continue
        column = f"load_revolution_{name}"
        if column not in tables[w]:
            return None
        new_tables[w] = tables[w].assign(load_revolution=tables[w][column])
        m = CalibratedModel.from_dict(copy.deepcopy(models[w].to_dict()))
        m.chosen = {**m.chosen, "load": name}
        new_models[w] = m
    return new_tables, new_models


def choose_by_weight(tables: Mapping[str, pd.DataFrame], models: Mapping[str, CalibratedModel],
                     mass: tuple[float, float] | None, *, drift: float = 0.0,
                     names: Mapping[str, str] | None = None
                     ) -> tuple[dict[str, pd.DataFrame], dict[str, CalibratedModel], list[str]]:
    """The load method the vehicle's weight agrees with, when the starting one's does not.

    A rig chooses its load method by cross-validation on the tyre as it was on
    the rig; nothing there says how each method's feature drifts as the tyre
    wears or ages (the contact length moves 15–20 % from new tread to the
    limit, the deflection some 2 %). A given mass is a measurement the rig
    never had: the four static loads must carry it. Before refining, each
    refinable method (:data:`REFINABLE`) that all four models have is asked how
    well its static loads predict the weight (:func:`_weight_check`: the
    innovation over what the models and the mass claim). The starting method
    stays unless its ``|z|`` exceeds :data:`WEIGHT_Z`; then the method whose
    loads make the weight most likely is refined and chosen, with a note. No
    mass, or no method more likely: the tables and models as they are.
    """
    if mass is None:
        return dict(tables), dict(models), []

    def check(tabs: Mapping[str, pd.DataFrame], mods: Mapping[str, CalibratedModel]
              ) -> tuple[float, float]:
        res = refine(tabs, mods, mass, names=names, drift=drift, model_errors=(0.0,))
        return res.weight_z, res.weight_log_likelihood

    z0, ll0 = check(tables, models)
    if not abs(z0) > WEIGHT_Z:
        return dict(tables), dict(models), []
    start = "/".join(sorted({str(models[w].chosen.get("load")) for w in WHEELS}))
    best: tuple[float, float, str, tuple[dict[str, pd.DataFrame],
                                         dict[str, CalibratedModel]]] | None = None
    for name in REFINABLE:
        if all(models[w].chosen.get("load") == name for w in WHEELS):
            continue
        cand = _with_method(tables, models, name)
        if cand is None:
            continue
        try:
            z, ll = check(*cand)
        except DataError:
            continue
        if ll > ll0 and (best is None or ll > best[0]):
            best = (ll, z, name, cand)
    said = (f"load method: the starting models' static loads ({start}) are {z0:+.1f}σ off "
            f"the weight ({mass[0]:.0f}±{mass[1]:.0f} kg)")
    if best is None:
        return dict(tables), dict(models), [
            said + ": no other refinable method agrees better (the models or the mass are "
            "off; --drift auto lets the weight widen them)"]
    _, z, name, (new_tables, new_models) = best
    return new_tables, new_models, [
        said + f", {name}'s {z:+.1f}σ (the tyres moved since the models were made?): {name} "
        "is refined and chosen"]


@dataclass
class WheelResult:
    """One wheel's refinement.

    Attributes
    ----------
    gain, gain_std, offset, offset_std : float
        ``F = gain·P + offset`` [-], [N].
    moved : float
        How much the model's load moved at the wheel's mean load [%].
    mean_load : float
        The wheel's mean refined load over the drive [N].
    bias_before, bias_after : float
        The model's relative load bias σ before (its ``load_bias``) and after [-].
    scatter : float
        The RMS of the refined model's tracked load per revolution about the
        fitted physics over the drive, relative [-] (:func:`expected_error`).
    error_mean, error_p95 : float
        The expected absolute error of the tracked load per revolution and its
        95th percentile, relative [-]: the bias (σ ``bias_after``) on top of
        the drive's own scatter about the physics (:func:`expected_error`);
        NaN where the drive gave no revolutions to measure it on.
    """

    gain: float
    gain_std: float
    offset: float
    offset_std: float
    moved: float
    mean_load: float
    bias_before: float
    bias_after: float
    scatter: float = math.nan
    error_mean: float = math.nan
    error_p95: float = math.nan


@dataclass
class InServiceResult:
    """What :func:`refine` found.

    Attributes
    ----------
    wheels : dict of str to WheelResult
    mass, mass_std : float
        [kg]; NaN when the mass is not observable (:attr:`mass_observable`).
    mass_given : bool
    mass_observable : bool
    cg_height, cg_height_std : float
        [m] (NaN without a wheelbase or without longitudinal acceleration).
    cg_to_front, cg_to_front_std : float
        Behind the front axle [m] (NaN without a wheelbase).
    roll_split_front : float
        The front axle's share of the lateral transfer (NaN without cornering).
    slope_model_error : float
        The load-transfer slopes' relative model error the drive chose
        (:data:`MODEL_ERROR_GRID`) [-].
    drift : float
        The four starting models' common drift taken (stated, or with the mass
        given the most likely from it up, :data:`DRIFT_GRID`) [-].
    scale_information : float
        What the drive tells of the common scale (every gain, offset,
        transfer and the mass ×s): its Fisher information along that
        direction over the best-told direction's, both in units of the
        prior's σ [-]. 0 to rounding: the drive says nothing of it, and only
        a given mass (a prior, not a measurement) fixes it.
    n_bins : int
    overlap : tuple of float
        The drive's common stretch [s].
    weight_z, weight_log_likelihood : float
        With a given mass: how far the starting models' static loads were from
        the weight, in σ of what they and the mass claim, and that innovation's
        log likelihood (:func:`choose_by_weight` compares load methods by it);
        NaN without a mass.
    notes : list of str
        What could not be told, and why.
    """

    wheels: dict[str, WheelResult]
    mass: float
    mass_std: float
    mass_given: bool
    mass_observable: bool
    cg_height: float = math.nan
    cg_height_std: float = math.nan
    cg_to_front: float = math.nan
    cg_to_front_std: float = math.nan
    roll_split_front: float = math.nan
    slope_model_error: float = math.nan
    drift: float = 0.0
    scale_information: float = math.nan
    n_bins: int = 0
    overlap: tuple[float, float] = (math.nan, math.nan)
    weight_z: float = math.nan
    weight_log_likelihood: float = math.nan
    notes: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready (NaN as None)."""
        def clean(x: Any) -> Any:
            return None if isinstance(x, float) and not math.isfinite(x) else x

        out: dict[str, Any] = {k: clean(v) for k, v in self.__dict__.items()
                               if k not in ("wheels", "overlap", "notes")}
        out["overlap"] = [clean(x) for x in self.overlap]
        out["notes"] = list(self.notes)
        out["wheels"] = {w: {k: clean(v) for k, v in r.__dict__.items()}
                         for w, r in self.wheels.items()}
        return out


def _check_overlap(tables: Mapping[str, pd.DataFrame], names: Mapping[str, str]
                   ) -> tuple[float, float]:
    spans = {}
    for w in WHEELS:
        t = tables[w]["time"].to_numpy(dtype=np.float64)
        t = t[np.isfinite(t)]
        if t.size < 2:
            raise DataError(f"{names[w]}: fewer than two revolutions")
        spans[w] = (float(t[0]), float(t[-1]))
    lo = max(s[0] for s in spans.values())
    hi = min(s[1] for s in spans.values())
    if hi - lo < MIN_OVERLAP:
        # name the recordings that do not overlap the others most
        apart = []
        for w in WHEELS:
            others_lo = max(spans[o][0] for o in WHEELS if o != w)
            others_hi = min(spans[o][1] for o in WHEELS if o != w)
            if min(spans[w][1], others_hi) - max(spans[w][0], others_lo) < MIN_OVERLAP:
                apart.append(w)
        shown = apart if 0 < len(apart) < 4 else list(WHEELS)
        spans_text = "; ".join(f"{names[w]} {spans[w][0]:.1f}-{spans[w][1]:.1f} s"
                               for w in shown)
        raise DataError(f"the four drives must overlap in time by {MIN_OVERLAP:g} s at least "
                        f"(one drive, one clock); they overlap by {max(hi - lo, 0.0):.1f} s: "
                        f"{spans_text}")
    return lo, hi


def _check_speeds(tables: Mapping[str, pd.DataFrame], names: Mapping[str, str], lo: float,
                  hi: float) -> None:
    means = {}
    for w in WHEELS:
        t = tables[w]["time"].to_numpy(dtype=np.float64)
        v = tables[w]["speed"].to_numpy(dtype=np.float64)
        ok = (t >= lo) & (t <= hi) & np.isfinite(v)
        if not ok.any():
            raise DataError(f"{names[w]}: no speed over the drive's common stretch")
        means[w] = float(np.mean(v[ok]))
    ref = float(np.median(list(means.values())))
    worst = max(WHEELS, key=lambda w: abs(means[w] / ref - 1.0))
    fast, slow = max(means, key=lambda w: means[w]), min(means, key=lambda w: means[w])
    if means[fast] / means[slow] - 1.0 > SPEED_AGREEMENT:
        odd = [w for w in WHEELS if abs(means[w] / ref - 1.0) > SPEED_AGREEMENT / 2]
        odd = odd or [worst]
        raise DataError(
            f"the four drives' speeds disagree by {100 * (means[fast] / means[slow] - 1):.1f} % "
            f"(more than {100 * SPEED_AGREEMENT:g} %): "
            + ", ".join(f"{names[w]} {means[w]:.2f} m/s" for w in odd)
            + f" against the median {ref:.2f} m/s; are they one vehicle's drive?")


def _bins(tables: Mapping[str, pd.DataFrame], lo: float, hi: float, step: float
          ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Per bin: each wheel's mean measured load, the bus's a_x and a_y."""
    edges = np.arange(lo, hi + step, step)
    nb = edges.size - 1
    loads = {}
    notes: list[str] = []
    ax_sum = np.zeros(nb)
    ay_sum = np.zeros(nb)
    ax_n = np.zeros(nb)
    ay_n = np.zeros(nb)
    speed_sum = np.zeros(nb)
    speed_n = np.zeros(nb)
    has_ay = any(BUS_CHANNELS[1] in tables[w] for w in WHEELS)
    has_ax = any(BUS_CHANNELS[0] in tables[w] for w in WHEELS)
    for w in WHEELS:
        tab = tables[w]
        t = tab["time"].to_numpy(dtype=np.float64)
        idx = np.searchsorted(edges, t, side="right") - 1
        inside = (idx >= 0) & (idx < nb)
        p = tab["load_revolution"].to_numpy(dtype=np.float64)
        ok = inside & np.isfinite(p)
        s = np.bincount(idx[ok], p[ok], nb)
        n = np.bincount(idx[ok], None, nb)
        with np.errstate(invalid="ignore", divide="ignore"):
            loads[w] = s / n
        v = tab["speed"].to_numpy(dtype=np.float64)
        okv = inside & np.isfinite(v)
        speed_sum += np.bincount(idx[okv], v[okv], nb)
        speed_n += np.bincount(idx[okv], None, nb)
        for name, acc_sum, acc_n in ((BUS_CHANNELS[0], ax_sum, ax_n),
                                     (BUS_CHANNELS[1], ay_sum, ay_n)):
            if name in tab:
                a = tab[name].to_numpy(dtype=np.float64)
                oka = inside & np.isfinite(a)
                acc_sum += np.bincount(idx[oka], a[oka], nb)
                acc_n += np.bincount(idx[oka], None, nb)
    with np.errstate(invalid="ignore", divide="ignore"):
        ax = ax_sum / ax_n
        ay = ay_sum / ay_n if has_ay else np.zeros(nb)
        if not has_ax:
            v = speed_sum / speed_n
            ax = np.gradient(v, step) if nb > 1 else np.zeros(nb)
            notes.append(f"no {BUS_CHANNELS[0]} channel: the longitudinal acceleration is the "
                         "derivative of the wheels' mean speed")
    if not has_ay:
        notes.append(f"no {BUS_CHANNELS[1]} channel: the lateral load transfer is not "
                     "modelled (corners then look like noise)")
    with np.errstate(invalid="ignore", divide="ignore"):
        speed = speed_sum / speed_n
    return loads, ax, ay, speed, notes


def _prior_cov(models: Mapping[str, CalibratedModel], alpha: np.ndarray,
               drift: float = 0.0) -> np.ndarray:
    """The prior covariance of the gains and offsets ``(g_1..g_4, o_1..o_4)``.

    Each wheel's correction ``F = g·P + o`` is held as its **level** ``r``
    (the truth over the model's load at the wheel's static measurement ``α``:
    ``r = g + o/α``) and its **slope** ``g``; the two are different numbers of
    a model (its load–deflection line can be off in height and in slope), and
    the drive measures them differently: the weight fixes the levels' sum, the
    load transfer the slopes relative to each other.

    Four size-prior models (one tyre type on four sensor units; the prior's
    ``campaign.prior`` carries its measured spreads): the levels share the
    prior's error across worlds (``load_bias``, the tyre's stiffness) and
    differ by the units' ``unit_level_std``; the slopes share the same and
    differ from their levels by ``slope_level_std`` in common and
    ``unit_slope_std`` each. A prior without those (or rig models, each fitted
    on its own wheel) falls back on independent wheels (a rig model) or
    :data:`PRIOR_COMMON_SHARE` (a prior): the gain and the offset from
    ``load_bias``, :data:`OFFSET_SHARE` of it the offset's.

    ``drift``: a relative σ common to the four wheels' levels and slopes alike,
    added to either (the four tyres aged together since their models were made).
    """
    from smarttire.prior import unit_spreads

    infos = [models[w].campaign.get("prior") or {} for w in WHEELS]
    from_prior = all(infos)
    spreads = unit_spreads() if from_prior else None
    if spreads is not None:
        common = max(float(np.mean([models[w].tracking.load_bias for w in WHEELS])),
                     MIN_GAIN_PRIOR)
        unit_level = spreads["unit_level_std"]
        unit_diff = spreads["unit_slope_level_std"]
        slope_level = spreads["slope_level_std"]
        eye = np.eye(4)
        ones = np.ones((4, 4))
        # r = R + e, g = R + u + e + f (module docstring)
        c_rr = common**2 * ones + unit_level**2 * eye
        c_gg = (common**2 + slope_level**2) * ones + (unit_level**2 + unit_diff**2) * eye
        c_rg = common**2 * ones + unit_level**2 * eye
        rg = np.block([[c_rr, c_rg], [c_rg.T, c_gg]])
        # (g, o) = T·(r, g): o = (r − g)·α
        T = np.zeros((8, 8))
        T[:4, 4:] = eye
        T[4:, :4] = np.diag(alpha)
        T[4:, 4:] = -np.diag(alpha)
        go = T @ rg @ T.T
        go[:4, :4] += drift**2
        return go
    cov = np.zeros((8, 8))
    share = PRIOR_COMMON_SHARE if from_prior else 0.0
    blocks = []
    for k, w in enumerate(WHEELS):
        info = infos[k]
        bias = max(float(models[w].tracking.load_bias), MIN_GAIN_PRIOR)
        if from_prior and info.get("gain_std") is not None and info.get("offset_std") is not None:
            sg, so = float(info["gain_std"]), float(info["offset_std"])
            rho = float(info.get("gain_offset_correlation") or 0.0)
        else:
            sg = bias * math.sqrt(1.0 - OFFSET_SHARE**2)
            so, rho = OFFSET_SHARE * bias * alpha[k], 0.0
        blocks.append((sg, so, rho))
    for i in range(4):
        for j in range(4):
            f = 1.0 if i == j else share
            gi, oi, ri = blocks[i]
            gj, oj, rj = blocks[j]
            r = 0.5 * (ri + rj)
            cov[i, j] = f * gi * gj
            cov[4 + i, 4 + j] = f * oi * oj
            cov[i, 4 + j] = cov[4 + j, i] = f * r * gi * oj
    cov[:4, :4] += drift**2
    return cov


def _weight_check(alpha: np.ndarray, alpha_var: np.ndarray, go_cov: np.ndarray,
                  mass: tuple[float, float] | None) -> tuple[float, float]:
    """How well the starting models' static loads predict a given weight, before
    anything is refined: the weight's innovation ``Σα − m·g`` over its prior
    predictive σ (the models' gains and offsets as :func:`_prior_cov` holds
    them, the given mass's σ, the static loads' own), and its Gaussian log
    likelihood ``−z²/2 − log σ`` (up to a constant). NaN without a mass."""
    if mass is None:
        return math.nan, math.nan
    lever = np.concatenate([alpha, np.ones(4)])
    var = float(lever @ go_cov @ lever + (G * mass[1]) ** 2 + np.sum(alpha_var)) + 1e-6
    z = float((np.sum(alpha) - G * mass[0]) / math.sqrt(var))
    return z, float(-0.5 * z * z - 0.5 * math.log(var))


def _scale_information(info: np.ndarray, prior_cov: np.ndarray, phi: np.ndarray,
                       invariant: tuple[int, ...]) -> float:
    """The Rayleigh quotient of the drive's information ``info`` along the common
    scale at ``phi`` (every parameter ×(1+ε) but the ``invariant`` ones, which are
    in the measurement's units), over its largest eigenvalue, whitened by the
    prior's covariance."""
    u = phi.copy()
    u[list(invariant)] = 0.0
    root = np.linalg.cholesky(prior_cov)
    whitened = root.T @ info @ root
    u_w = np.linalg.solve(root, u)
    top = float(np.max(np.linalg.eigvalsh(whitened)))
    if not top > 0:
        return math.nan
    return float(u_w @ whitened @ u_w / (u_w @ u_w) / top)


def expected_error(residuals: np.ndarray, bias: float, quantile: float = 0.95
                   ) -> tuple[float, float]:
    """The expected absolute error ``E|b + e|`` and its ``quantile`` over a drive
    whose errors per revolution are ``b + e``: ``e`` the measured ``residuals``
    (as they come, their mean included), ``b ~ N(0, bias²)`` the calibration's
    bias, one draw for the whole drive.

    Closed form per residual (the folded normal's mean,
    ``σ·√(2/π)·exp(−e²/2σ²) + e·(1 − 2Φ(−e/σ))``), averaged over the residuals;
    the quantile solves ``mean_r[Φ((x − e_r)/σ) − Φ((−x − e_r)/σ)] = q``.
    With no residuals the bias alone: ``√(2/π)·σ`` and ``Φ⁻¹((1+q)/2)·σ``.

    Examples
    --------
    >>> m, q = expected_error(np.array([]), 0.01)
    >>> round(m, 5), round(q, 4)
    (0.00798, 0.0196)
    >>> expected_error(np.array([0.02, -0.02]), 0.0)
    (0.02, 0.02)
    """
    from scipy.special import ndtr, ndtri

    e = np.asarray(residuals, dtype=np.float64)
    e = e[np.isfinite(e)]
    sigma = max(float(bias), 0.0)
    if e.size == 0:
        return math.sqrt(2.0 / math.pi) * sigma, float(ndtri(0.5 + quantile / 2.0)) * sigma
    if sigma <= 0.0:
        a = np.abs(e)
        return float(np.mean(a)), float(np.quantile(a, quantile))
    mean = float(np.mean(sigma * math.sqrt(2.0 / math.pi) * np.exp(-0.5 * (e / sigma) ** 2)
                         + e * (1.0 - 2.0 * ndtr(-e / sigma))))

    def share(x: float) -> float:
        return float(np.mean(ndtr((x - e) / sigma) - ndtr((-x - e) / sigma)))

    lo, hi = 0.0, float(np.max(np.abs(e))) + 6.0 * sigma
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if share(mid) < quantile:
            lo = mid
        else:
            hi = mid
    return mean, 0.5 * (lo + hi)


def _revolution_residuals(table: pd.DataFrame, lo: float, hi: float, gain: float,
                          offset: float, static: float, long_transfer: float,
                          lat_transfer: float, edges: np.ndarray, ax_bins: np.ndarray,
                          ay_bins: np.ndarray) -> np.ndarray:
    """A wheel's refined tracked load per revolution over ``lo..hi`` (``gain·L +
    offset``, ``L`` the table's tracked ``load``, or its ``load_revolution``
    where it has none) relative to the fitted physics at the revolution's bus
    accelerations (``static + long_transfer·a_x + lat_transfer·a_y``; the
    bin's where the revolution has none), less 1."""
    t = table["time"].to_numpy(dtype=np.float64)
    column = "load" if "load" in table and np.isfinite(
        table["load"].to_numpy(dtype=np.float64)).any() else "load_revolution"
    load = table[column].to_numpy(dtype=np.float64)
    idx = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, max(ax_bins.size - 1, 0))
    accs = []
    for name, bins in zip(BUS_CHANNELS, (ax_bins, ay_bins), strict=True):
        a = table[name].to_numpy(dtype=np.float64) if name in table else np.full(t.size, np.nan)
        accs.append(np.where(np.isfinite(a), a, bins[idx]))
    physics = static + long_transfer * accs[0] + lat_transfer * accs[1]
    ok = (t >= lo) & (t <= hi) & np.isfinite(load) & np.isfinite(physics) & (physics > 0)
    return (gain * load[ok] + offset) / physics[ok] - 1.0


def refine(
    tables: Mapping[str, pd.DataFrame],
    models: Mapping[str, CalibratedModel],
    mass: tuple[float, float] | None = None,
    wheelbase: float | None = None,
    *,
    names: Mapping[str, str] | None = None,
    step: float = BIN,
    model_errors: tuple[float, ...] = MODEL_ERROR_GRID,
    drift: float = 0.0,
    fit_drift: bool = False,
) -> InServiceResult:
    """The joint estimate of the four wheels' gains and offsets (module docstring).

    Parameters
    ----------
    tables : mapping
        By wheel (:data:`WHEELS`): :func:`wheel_table` of its drive under its
        starting model (``time``, ``speed``, ``load_revolution``, the bus channels).
    models : mapping
        The starting models, by wheel.
    mass : (float, float), optional
        Known mass and its σ [kg]; None: the mass is a state.
    wheelbase : float, optional
        [m], for the centre of gravity's height and position.
    names : mapping, optional
        How to name each wheel's drive in messages (default: the wheel).
    step : float
        Bin length [s].
    model_errors : tuple of float
        The candidate relative model errors of the slopes (``(0.0,)``: the
        regression's σ alone).
    drift : float
        How far the four tyres may have moved together since their starting
        models were made (wear, ageing; a relative σ common to the four
        wheels' levels and slopes) [-]; 0: the models' own ``load_bias`` only.
    fit_drift : bool
        With the mass given, take the most likely common drift of
        :data:`DRIFT_GRID` from ``drift`` up (``result.drift``); False: ``drift``.
        One weight is one number: it catches four models gone far off together
        (a rig model's contact length on a worn tyre) but also moves good ones
        by the given mass's own error, so it is asked for, not the default.

    Raises
    ------
    DataError
        Drives that do not overlap or disagree in speed, a wheel missing, a
        mass outside :data:`MASS_RANGE`, too few bins.
    """
    names = {w: (names or {}).get(w, w) for w in WHEELS}
    missing = [w for w in WHEELS if w not in tables or w not in models]
    if missing:
        raise DataError(f"no drive or model for wheel(s) {', '.join(missing)}; need "
                        f"{', '.join(WHEELS)}")
    if mass is not None and not MASS_RANGE[0] <= mass[0] <= MASS_RANGE[1]:
        raise DataError(f"mass {mass[0]:g} kg is outside the plausible {MASS_RANGE[0]:g}-"
                        f"{MASS_RANGE[1]:g} kg of a car or van on four wheels")
    lo, hi = _check_overlap(tables, names)
    _check_speeds(tables, names, lo, hi)
    loads, ax, ay, speed, notes = _bins(tables, lo, hi, step)
    use = np.isfinite(ax) & np.isfinite(ay) & np.isfinite(speed)
    for w in WHEELS:
        use &= np.isfinite(loads[w])
    nb = int(use.sum())
    if nb < 10:
        raise DataError(f"only {nb} stretches of {step:g} s where all four wheels measured: "
                        "too short a common drive")
    P = np.column_stack([loads[w][use] for w in WHEELS])
    edges, ax_bins, ay_bins = np.arange(lo, hi + step, step), ax, ay
    ax, ay, speed = ax[use], ay[use], speed[use]
    mean_p = P.mean(axis=0)
    scale_load = float(np.mean(mean_p))

    lateral = bool(np.ptp(ay) > 0.5)
    longitudinal = bool(np.ptp(ax) > 0.5)

    # 1. per wheel, its measured load against the bus: P = α + β·a_x + γ·a_y
    #    (the noise is in the measurement only: ordinary least squares)
    # (with each wheel's own speed term: a model's speed dependence is its own,
    # and braking changes the speed as it moves the load)
    v2 = (speed / 10.0) ** 2
    v2 = v2 - float(np.mean(v2))
    columns = [np.ones(nb), ax, *([ay] if lateral else [])]
    if np.ptp(v2) > 0.5:
        columns.append(v2)
    X = np.column_stack(columns)
    xtx_inv = np.linalg.inv(X.T @ X)
    coef = np.empty((4, X.shape[1]))
    coef_cov = []
    for k in range(4):
        c, *_ = np.linalg.lstsq(X, P[:, k], rcond=None)
        resid = P[:, k] - X @ c
        s2 = float(resid @ resid) / max(nb - X.shape[1], 1)
        coef[k] = c
        coef_cov.append(s2 * xtx_inv)
    alpha = coef[:, 0]
    alpha_var = np.array([c[0, 0] for c in coef_cov])

    # 2. the physics behind the slopes (module docstring), by Gauss-Newton on
    #    φ = g(4), o(4), A, Bf, Br, m with the priors: the slopes β_i = c_i·A/g_i,
    #    γ_i = d_i·B_axle/g_i, and the weight Σ(g_i·α_i + o_i) = m·g
    ig, io_, iA, iBf, iBr, im, ikx, iky = 0, 4, 8, 9, 10, 11, 12, 13
    n_par = 14
    mu = np.zeros(n_par)
    cov = np.zeros((n_par, n_par))
    if not (math.isfinite(drift) and 0.0 <= drift < 1.0):
        raise DataError(f"drift {drift!r}: a relative σ in [0, 1)")
    go_cov = _prior_cov(models, alpha, drift)
    cov[:8, :8] = go_cov
    mu[ig:ig + 4] = 1.0
    # the common scale's prior relative σ at the mean load (for the mass's observability)
    lever = np.concatenate([mean_p, np.ones(4)]) / float(np.sum(mean_p))
    common_rel = float(np.sqrt(lever @ go_cov @ lever))
    c_long = np.array([-1.0 if w[0] == "F" else 1.0 for w in WHEELS])
    d_lat = np.array([-1.0 if w[1] == "L" else 1.0 for w in WHEELS])
    A0 = float(np.mean(c_long * coef[:, 1]))
    mu[iA], cov[iA, iA] = A0, (abs(A0) + 0.1 * scale_load) ** 2
    if lateral:
        Bf0 = float(np.mean(d_lat[:2] * coef[:2, 2]))
        Br0 = float(np.mean(d_lat[2:] * coef[2:, 2]))
        mu[iBf], mu[iBr] = Bf0, Br0
        cov[iBf, iBf] = (abs(Bf0) + 0.1 * scale_load) ** 2
        cov[iBr, iBr] = (abs(Br0) + 0.1 * scale_load) ** 2
    else:
        cov[iBf, iBf] = cov[iBr, iBr] = 1.0
    # what an acceleration does to every wheel's measurement alike, beside the
    # transfer (the sensors feel the braking and the slip angle, not only the load)
    cov[ikx, ikx] = (DIRECT_X_PRIOR * abs(A0) + 1e-6) ** 2
    cov[iky, iky] = ((0.1 * abs(mu[iBf] + mu[iBr]) + 1.0) if lateral else 1e-6) ** 2
    mass_start = float(np.sum(alpha) / G)
    if mass is not None:
        mu[im], cov[im, im] = mass[0], mass[1] ** 2
    else:
        mu[im], cov[im, im] = mass_start, (0.5 * mass_start) ** 2
    prior_info = np.linalg.inv(cov)
    weight_z, weight_ll = _weight_check(alpha, alpha_var, go_cov, mass)

    def measure(phi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The modelled slopes and weight, their Jacobian, their covariance."""
        g = phi[ig:ig + 4]
        rows_h: list[float] = []
        rows_J: list[np.ndarray] = []

        def slope(k: int, c: float, transfer: int, direct: int) -> None:
            """Wheel k's modelled slope c·T/g_k + d, and its Jacobian row."""
            j = np.zeros(n_par)
            j[transfer] = c / g[k]
            j[ig + k] = -c * phi[transfer] / g[k] ** 2
            j[direct] = 1.0
            rows_h.append(c * phi[transfer] / g[k] + phi[direct])
            rows_J.append(j)

        for k in range(4):
            slope(k, c_long[k], iA, ikx)
        blocks = [np.array([[cv[1, 1]]]) for cv in coef_cov]
        if lateral:
            for k in range(4):
                slope(k, d_lat[k], iBf if k < 2 else iBr, iky)
            blocks = [cv[1:3, 1:3] for cv in coef_cov]
        # the weight: Σ (g_i·α_i + o_i) − m·g, measured 0
        j = np.zeros(n_par)
        j[ig:ig + 4] = alpha
        j[io_:io_ + 4] = 1.0
        j[im] = -G
        rows_h.append(float(g @ alpha + phi[io_:io_ + 4].sum() - G * phi[im]))
        rows_J.append(j)
        n_s = len(rows_h) - 1
        R = np.zeros((n_s + 1, n_s + 1))
        # slopes, ordered β(4) then γ(4): each wheel's 1×1 or 2×2 block
        for k in range(4):
            idx = [k, 4 + k] if lateral else [k]
            R[np.ix_(idx, idx)] = blocks[k]
        R[n_s, n_s] = float(np.sum(g**2 * alpha_var)) + 1e-6
        return np.array(rows_h), np.vstack(rows_J), R

    z = [*coef[:, 1]] + ([*coef[:, 2]] if lateral else []) + [0.0]
    z_arr = np.array(z)
    n_slopes = z_arr.size - 1
    # the slopes' model error: what the rigid-body transfer leaves out of each
    # wheel's slope (its own sensor's feel of the accelerations, beside the
    # load), relative to the slope; its size is the drive's own, the one of
    # MODEL_ERROR_GRID that makes the slopes most likely (type-II maximum
    # likelihood on the linearised problem)
    slope_scale = np.abs(z_arr[:n_slopes])

    def solve(rel: float, phi: np.ndarray, P_info: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        extra = np.zeros(z_arr.size)
        extra[:n_slopes] = (rel * slope_scale) ** 2
        for _ in range(20):
            h, H, R = measure(phi)
            R = R + np.diag(extra)
            R_inv = np.linalg.inv(R)
            info = H.T @ R_inv @ H + P_info
            post = np.linalg.inv(info)
            new = mu + post @ (H.T @ R_inv @ (z_arr - h + H @ (phi - mu)))
            done = bool(np.max(np.abs(new - phi) / np.sqrt(np.diag(cov))) < 1e-9)
            phi = new
            if done:
                break
        h, H, R = measure(phi)
        return phi, h, H, R + np.diag(extra)

    def evidence(phi: np.ndarray, h: np.ndarray, H: np.ndarray, R: np.ndarray,
                 P: np.ndarray) -> float:
        nu = z_arr - h - H @ (mu - phi)
        S = H @ P @ H.T + R
        _, logdet = np.linalg.slogdet(S)
        return float(-0.5 * (nu @ np.linalg.solve(S, nu) + logdet))

    # with the mass given, the weight tells whether the four models moved
    # together beyond what they claim (wear since a rig): the common drift too
    # is the most likely of DRIFT_GRID from the stated one up
    drifts = [drift]
    if mass is not None and fit_drift:
        drifts += [d for d in DRIFT_GRID if d > drift]
    best: tuple[float, float, float, np.ndarray] | None = None
    for d in drifts:
        P = cov.copy()
        P[:4, :4] += d**2 - drift**2
        P_info = np.linalg.inv(P)
        for rel in model_errors:
            phi_r, h, H, R = solve(rel, mu.copy(), P_info)
            ev = evidence(phi_r, h, H, R, P)
            if best is None or ev > best[0]:
                best = (ev, rel, d, phi_r)
    assert best is not None
    model_error, chosen_drift = best[1], best[2]
    cov = cov.copy()
    cov[:4, :4] += chosen_drift**2 - drift**2
    prior_info = np.linalg.inv(cov)
    phi, h, H, R = solve(model_error, best[3], prior_info)
    if chosen_drift > drift:
        notes.append(f"the weight says the four models moved together since they were made: "
                     f"their common drift taken as {100 * chosen_drift:g} % (the most likely; "
                     f"stated {100 * drift:g} %)")
    data_info = H.T @ np.linalg.inv(R) @ H
    cov_post = np.linalg.inv(data_info + prior_info)
    std = np.sqrt(np.diag(cov_post))
    scale_information = _scale_information(data_info, cov, phi, (ikx, iky))

    g, o = phi[ig:ig + 4], phi[io_:io_ + 4]
    wheels = {}
    for k, w in enumerate(WHEELS):
        grad = np.zeros(n_par)
        grad[ig + k], grad[io_ + k] = mean_p[k], 1.0
        new_mean = g[k] * mean_p[k] + o[k]
        rel = float(np.sqrt(grad @ cov_post @ grad)) / max(new_mean, 1.0)
        # the drive's own scatter of this wheel's tracked load about the fitted
        # physics (the road's dynamic load, the tracker's lag, what the
        # rigid-body transfer leaves out): what an error per revolution has on
        # top of the calibration's bias
        lat = d_lat[k] * phi[iBf if k < 2 else iBr] if lateral else 0.0
        resid = _revolution_residuals(
            tables[w], lo, hi, float(g[k]), float(o[k]), float(g[k] * alpha[k] + o[k]),
            float(c_long[k] * phi[iA]), float(lat), edges, ax_bins, ay_bins)
        err_mean, err_p95 = expected_error(resid, rel)
        wheels[w] = WheelResult(
            gain=float(g[k]), gain_std=float(std[ig + k]), offset=float(o[k]),
            offset_std=float(std[io_ + k]), moved=float(100.0 * (new_mean / mean_p[k] - 1.0)),
            mean_load=float(new_mean), bias_before=float(models[w].tracking.load_bias),
            bias_after=rel,
            scatter=float(np.sqrt(np.mean(resid**2))) if resid.size else math.nan,
            error_mean=err_mean if resid.size else math.nan,
            error_p95=err_p95 if resid.size else math.nan)
    m, m_std = float(phi[im]), float(std[im])
    # the mass's σ through the common scale of the gains, had nothing been measured
    common_prior = common_rel * m
    observable = mass is not None or m_std < UNOBSERVABLE * common_prior
    if not observable:
        notes.append(
            "mass: unobservable from these drives - the four tyres' loads are fixed relative to "
            "each other, not their common scale (a heavier car on stiffer tyres reads the "
            "same: the drive's information along that scale is "
            f"{abs(scale_information):.0e} of its best-told direction's); give --mass. The "
            f"models keep their starting common scale (±{100 * common_rel:.1f} %)")
    result = InServiceResult(
        wheels=wheels, mass=m if observable else math.nan,
        mass_std=m_std if observable else math.nan, mass_given=mass is not None,
        mass_observable=observable, slope_model_error=model_error, drift=chosen_drift,
        scale_information=scale_information, n_bins=nb,
        overlap=(lo, hi), weight_z=weight_z, weight_log_likelihood=weight_ll, notes=notes)
    S = g * alpha + o
    if lateral:
        bf, br = phi[iBf], phi[iBr]
        if bf + br > 0:
            result.roll_split_front = float(bf / (bf + br))
    if wheelbase is not None:
        L = float(wheelbase)
        total = float(np.sum(S))
        rear = float(S[2] + S[3])
        # x = L·rear/total, with S_i = g_i·α_i + o_i
        dS = np.zeros((4, n_par))
        for k in range(4):
            dS[k, ig + k], dS[k, io_ + k] = alpha[k], 1.0
        grad = L * ((dS[2] + dS[3]) / total - rear * dS.sum(axis=0) / total**2)
        result.cg_to_front = L * rear / total
        result.cg_to_front_std = float(np.sqrt(grad @ cov_post @ grad))
        if longitudinal:
            A = float(phi[iA])
            hgt = 2.0 * L * A / m
            grad = np.zeros(n_par)
            grad[iA], grad[im] = 2.0 * L / m, -hgt / m
            result.cg_height = hgt
            result.cg_height_std = float(np.sqrt(grad @ cov_post @ grad))
        else:
            notes.append("cg height not identifiable: the drive's longitudinal acceleration "
                         "spans less than 0.5 m/s² (it needs braking or accelerating)")
    else:
        notes.append("no --wheelbase: the centre of gravity's height and position are not given")
    return result


def refined_model(model: CalibratedModel, wheel: WheelResult, *, wheel_name: str = "",
                  info: Mapping[str, Any] | None = None) -> CalibratedModel:
    """``model`` with its chosen load method giving ``gain·P + offset``, its bias and
    expected error the refinement's."""
    name = model.chosen.get("load")
    if name not in REFINABLE:
        raise DataError(f"the model's load method is {name!r}; in service only "
                        f"{', '.join(REFINABLE)} (equation 1) can be refined: calibrate "
                        "with --use load=deflection_rls, or start from --prior")
    new = CalibratedModel.from_dict(copy.deepcopy(model.to_dict()))
    g, o = wheel.gain, wheel.offset
    # A size prior's methods share its error (the tyre's stiffness: every feature
    # depends on load over stiffness), so the load axis of each of its
    # polynomial methods moves alike, the tread depth's too; a rig model's
    # methods were fitted each on its own and only the chosen one moves.
    names = [name]
    if "prior" in new.campaign:
        names += [n for n in LOAD_AXIS if n in new.methods and n != name]
    for n in names:
        c = new.methods[n].model_.coef_  # type: ignore[attr-defined]
        p10, p11 = c["p10"], c["p11"]
        c["p00"] = c["p00"] - o * p10 / g
        c["p01"] = c["p01"] - o * p11 / g
        c["p10"], c["p11"] = p10 / g, p11 / g
    new.tracking = replace(new.tracking, load_bias=min(max(wheel.bias_after, 0.0), 1.0))
    score = dict(new.selection.get(name, {"quantity": "load", "output": "load", "unit": "%"}))
    before_mean = score.get("cv_error_mean")
    # the expected error of the tracked load per revolution: the bias on top of
    # the drive's scatter about the physics (WheelResult); the bias alone where
    # the drive gave nothing to measure that on
    if math.isfinite(wheel.error_mean) and math.isfinite(wheel.error_p95):
        after, after_p95 = 100.0 * wheel.error_mean, 100.0 * wheel.error_p95
    else:
        after = 100.0 * math.sqrt(2.0 / math.pi) * wheel.bias_after
        after_p95 = 100.0 * 1.96 * wheel.bias_after
    score.update({"cv_error_mean": after, "cv_error_p95": after_p95, "chosen": True})
    score.setdefault("n_held_out", 0)
    score.setdefault("n_folds", 0)
    new.selection[name] = score
    new.campaign = dict(new.campaign)
    new.campaign["in_service"] = {
        "wheel": wheel_name, "gain": g, "gain_std": wheel.gain_std, "offset": o,
        "offset_std": wheel.offset_std, "moved": abs(wheel.moved),
        "load_error_before": before_mean, "load_error_after": after,
        "load_bias_before": min(max(wheel.bias_before, 0.0), 1.0),
        "load_bias_after": min(max(wheel.bias_after, 0.0), 1.0),
        **dict(info or {})}
    return new


def calibrate_in_service(
    recordings: Mapping[str, Recording | str | os.PathLike[str]],
    models: Mapping[str, CalibratedModel],
    mass: tuple[float, float] | None = None,
    wheelbase: float | None = None,
    drift: float = 0.0,
    switch_method: bool = False,
    fit_drift: bool = False,
    weigh_method: bool = True,
) -> tuple[InServiceResult, dict[str, CalibratedModel]]:
    """Refine four wheels' models on their recordings of one drive.

    Returns the result and the four refined models (by wheel); ``drift`` and
    ``fit_drift`` as :func:`refine`'s, ``switch_method`` as
    :func:`choose_method`'s ``switch``; ``weigh_method``: with a mass, the
    load method the weight agrees with (:func:`choose_by_weight`).
    """
    from smarttire.io import read

    recs: dict[str, Recording] = {}
    names: dict[str, str] = {}
    for w in WHEELS:
        item = recordings[w]
        names[w] = f"{w} ({item})" if not isinstance(item, Recording) else w
        recs[w] = item if isinstance(item, Recording) else read(item)
    tables = {w: wheel_table(recs[w], models[w]) for w in WHEELS}
    tables, models, switched = choose_method(tables, models, switch_method)
    if weigh_method:
        tables, models, weighed = choose_by_weight(tables, models, mass, drift=drift,
                                                   names=names)
        switched += weighed
    result = refine(tables, models, mass, wheelbase, names=names, drift=drift,
                    fit_drift=fit_drift)
    result.notes[:0] = switched
    info = {"mass": result.mass if result.mass_observable else None,
            "mass_std": result.mass_std if result.mass_observable else None,
            "mass_given": result.mass_given,
            "duration": float(result.overlap[1] - result.overlap[0]),
            "files": [str(recordings[w]) for w in WHEELS if not isinstance(recordings[w],
                                                                             Recording)]}
    refined = {w: refined_model(models[w], result.wheels[w], wheel_name=w, info=info)
               for w in WHEELS}
    return result, refined


def summary_lines(result: InServiceResult) -> list[str]:
    """What ``calibrate-in-service`` prints."""
    span = result.overlap[1] - result.overlap[0]
    lines = [f"{result.n_bins} stretches of {BIN:g} s over {span:.0f} s of one drive"]
    lines.append("wheel  gain            offset [N]   moved   expected bias σ before -> after"
                 "   scatter about the physics")
    for w, r in result.wheels.items():
        lines.append(f"{w:5}  {r.gain:.4f}±{r.gain_std:.4f}  {r.offset:+7.1f}±{r.offset_std:<5.1f}"
                     f" {r.moved:+6.2f} %  {100 * r.bias_before:5.2f} % -> "
                     f"{100 * r.bias_after:.2f} %          {100 * r.scatter:.2f} %")
    if result.mass_observable:
        given = " (given, refined)" if result.mass_given else ""
        lines.append(f"mass {result.mass:.0f} ± {result.mass_std:.0f} kg{given}")
    if math.isfinite(result.cg_height):
        lines.append(f"cg height {result.cg_height:.3f} ± {result.cg_height_std:.3f} m")
    if math.isfinite(result.cg_to_front):
        lines.append(f"cg behind the front axle {result.cg_to_front:.3f} ± "
                     f"{result.cg_to_front_std:.3f} m")
    if math.isfinite(result.roll_split_front):
        lines.append(f"front axle's share of the lateral transfer {result.roll_split_front:.2f}")
    if math.isfinite(result.slope_model_error):
        lines.append("the load transfer's slopes: model error "
                     f"{100 * result.slope_model_error:.1f} % of each (what the drive's own "
                     "scatter says)")
    lines += [f"note: {n}" for n in result.notes]
    return lines
