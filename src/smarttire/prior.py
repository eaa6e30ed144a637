"""A size prior: a tyre's calibration from its designation and its pressure, no rig.

Every method is calibrated on a rig campaign of its own tyre. Most tyres on
the road never see a rig, but each carries its size on the sidewall. The size
prior predicts what a campaign would have measured from that alone:

1. the features the methods read — the peak radial deflection, the contact
   length, the lateral deflection and the initial lateral slope — as
   functions of load, pressure, speed, tread depth and slip angle, in
   physics-normalised form (:func:`regressors`): deflection and contact length
   over the outer radius ``R``, against the load over ``p·w·R`` (pressure
   times section width times radius: what the air alone would carry over a
   patch of the tyre's scale), the pressure, the aspect ratio, the radius and
   ``v²/(g·R)`` (the belt's centrifugal stiffening); lateral deflection over
   ``R·tan α`` and lateral slope over ``tan α``. One least-squares fit
   (numpy) across many randomized worlds' rig campaigns
   (``benchmarks/fit_size_prior.py``, from a stated set of world seeds),
   shipped as package data (``size_prior.json``);
2. a campaign grid of those predicted features for this tyre (the paper's
   loads 3.6–6.7 kN, the pressure ×0.91, ×1, ×1.1, 40–100 km/h, tread 2–8 mm,
   slip −4…+4°) on which the methods themselves are fitted as on a rig
   (:func:`prior_model`): ``deflection_rls`` (equation 1, the chosen load
   method), ``contact_length_rls``, ``contact_length_tread`` and ``lateral_mlr``.
   Their coefficients are the prior's prediction of the tyre's coefficients.

What a size cannot say — this tyre's stiffness within its size (a carcass,
a compound), its sensor unit's gain and misalignment — is the prior's error.
It is measured, not assumed: on worlds held out of the fit, the prior's model
runs on each world's own rig campaign through the same runner as
``calibrate``'s cross-validation, and the mean and 95th percentile of that
load error over the held-out worlds are the model file's expected error
(``selection.deflection_rls``), their RMS bias its ``load_bias`` (so the
tracker's ``load_std`` says it). Calibration in service
(:mod:`smarttire.in_service`) then narrows it.

The load index, where the designation has one, is parsed and kept in the
model file; the predictor does not use it (the worlds it is fitted on carry
none).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from smarttire.constants import G
from smarttire.errors import DataError
from smarttire.estimators.model import CalibratedModel, TrackingSettings
from smarttire.estimators.selection import fit_methods
from smarttire.estimators.tracking import TrackerSettings
from smarttire.pressure import parse_pressure as _parse_pressure

__all__ = [
    "FEATURES",
    "PRIOR_FILE",
    "Designation",
    "SizePrior",
    "fit_prior",
    "load_prior",
    "parse_designation",
    "parse_pressure",
    "prior_model",
    "regressors",
]

#: The package data file of the fitted prior.
PRIOR_FILE = "size_prior.json"
#: The features predicted, and the methods fitted on them.
FEATURES = ("radial_deflection", "contact_length", "lateral_deflection", "lateral_slope")
PRIOR_METHODS = ("deflection_rls", "contact_length_rls", "contact_length_tread", "lateral_mlr")
#: Reference pressure of the regressors [kPa].
P_REF = 220.0
#: The prior's campaign grid: loads [N] (the paper's 800–1500 lbf), pressure
#: factors (the paper's 29, 32, 35 psi around the middle), speeds [km/h],
#: tread depths [mm] and slip angles [deg].
GRID_LOADS = (3600.0, 4375.0, 5150.0, 5925.0, 6700.0)
GRID_PRESSURE_FACTORS = (200.0 / 220.0, 1.0, 241.0 / 220.0)
GRID_SPEEDS = (40.0, 60.0, 80.0, 100.0)
GRID_TREADS = (2.0, 5.0, 8.0)
GRID_SLIPS = (-4.0, -2.0, 2.0, 4.0)
#: The prior's measured spreads that its model file carries (``campaign.prior``) for
#: calibration in service: across worlds, its error as a gain and an offset.
PRIOR_SPREADS = ("gain_std", "offset_std", "gain_offset_correlation")
#: Within a world (one tyre on a car's four sensor units), the spread of the
#: prior's level between the units, of their slope minus level, and of the
#: tyre's common slope minus level (:func:`unit_spreads`).
UNIT_SPREADS = ("unit_level_std", "unit_slope_level_std", "slope_level_std")
#: Plausible inflation pressures [kPa].
PRESSURE_RANGE = (80.0, 600.0)

_DESIGNATION = re.compile(
    r"^\s*(?:P|LT)?\s*(\d{3})\s*/\s*(\d{2})\s*Z?R[F]?\s*(\d{2}(?:\.\d)?)"
    r"(?:\s+(\d{2,3})(?:/\d{2,3})?\s*([A-Z])?)?\s*$",
    re.IGNORECASE,
)


@dataclass(frozen=True)
class Designation:
    """A tyre size designation (ISO metric): ``225/60R16 98V``.

    Attributes
    ----------
    text : str
        As given.
    width : float
        Section width [mm].
    aspect : float
        Aspect ratio [%].
    rim : float
        Rim diameter [in].
    load_index : int or None
        ISO load index, where given.
    speed_symbol : str or None
        Speed symbol, where given.
    """

    text: str
    width: float
    aspect: float
    rim: float
    load_index: int | None = None
    speed_symbol: str | None = None

    @property
    def size(self) -> str:
        """``WWW/AARDD``."""
        return f"{self.width:.0f}/{self.aspect:.0f}R{self.rim:g}"

    @property
    def outer_radius(self) -> float:
        """Unloaded outer radius with new tread [m]: ``D/2 + W·AR``."""
        return self.rim * 0.0254 / 2.0 + self.width * self.aspect / 100.0 * 1e-3


def parse_designation(text: str) -> Designation:
    """Parse a tyre designation such as ``225/60R16`` or ``225/60 R16 98V``.

    Raises
    ------
    DataError
        One line saying what a designation looks like.

    Examples
    --------
    >>> d = parse_designation("225/60R16 98V")
    >>> d.size, d.load_index, round(d.outer_radius, 4)
    ('225/60R16', 98, 0.3382)
    """
    m = _DESIGNATION.match(str(text))
    if m is None:
        raise DataError(f"{text!r} is not a tyre designation like 225/60R16 (width/aspect, R, "
                        "rim in inches; a load index and speed symbol may follow: 225/60R16 98V)")
    width, aspect, rim = float(m.group(1)), float(m.group(2)), float(m.group(3))
    if not (100.0 <= width <= 400.0 and 20.0 <= aspect <= 90.0 and 10.0 <= rim <= 24.0):
        raise DataError(f"{text!r}: width {width:g} mm, aspect {aspect:g} % or rim {rim:g} in "
                        "is not a passenger or light-truck tyre's (100-400 mm, 20-90 %, "
                        "10-24 in)")
    li = int(m.group(4)) if m.group(4) else None
    return Designation(str(text).strip(), width, aspect, rim, li,
                       m.group(5).upper() if m.group(5) else None)


def parse_pressure(text: str | float) -> float:
    """An inflation pressure [kPa] from ``2.4bar``, ``35psi``, ``240kPa`` or a bare
    number, by :func:`smarttire.pressure.parse_pressure` (the rule of every
    command), within the plausible :data:`PRESSURE_RANGE` of a tyre.

    Examples
    --------
    >>> parse_pressure("2.4"), parse_pressure("35psi"), parse_pressure("230 kPa")
    (240.0, 241.3, 230.0)
    """
    kpa = _parse_pressure(text)
    if not PRESSURE_RANGE[0] <= kpa <= PRESSURE_RANGE[1]:
        raise DataError(f"pressure {text!r} ({kpa:g} kPa) is outside the plausible "
                        f"{PRESSURE_RANGE[0]:g}-{PRESSURE_RANGE[1]:g} kPa of a tyre")
    return kpa


#: Names of the regressors (:func:`regressors`), in order.
TERMS = ("1", "q", "lp", "la", "lr", "s", "t", "q2", "q_lp", "q_la", "q_lr", "q_s", "lp2",
         "lp_la", "t_q")


def regressors(outer_radius: Any, width: Any, aspect: Any, load: Any, pressure: Any,
               speed: Any, tread_depth: Any) -> np.ndarray:
    """The physics-normalised regressors, one row per condition (:data:`TERMS`).

    ``q = ln(F / (p·w·R))`` (load over pressure × section width × radius),
    ``lp = ln(p / 220 kPa)``, ``la = ln(aspect / 100)``, ``lr = ln(R / 0.33 m)``,
    ``s = v² / (g·R)``, ``t`` the tread depth [cm], and the products that let
    the load's share between the springs move with pressure, shape and size.
    """
    R, w, ar, F, p, v, t = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (
        outer_radius, width, aspect, load, pressure, speed, tread_depth)))
    q = np.log(F / (p * 1e3 * w * 1e-3 * R))
    lp = np.log(p / P_REF)
    la = np.log(ar / 100.0)
    lr = np.log(R / 0.33)
    s = v**2 / (G * R)
    tc = t / 10.0
    return np.column_stack([np.ones_like(q), q, lp, la, lr, s, tc, q * q, q * lp, q * la,
                            q * lr, q * s, lp * lp, lp * la, tc * q])


def _target(feature: str, values: np.ndarray, R: np.ndarray, slip: np.ndarray) -> np.ndarray:
    """The normalised, log target of ``feature`` (NaN where it is undefined)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        if feature in ("radial_deflection", "contact_length"):
            ratio = values / R
        elif feature == "lateral_deflection":
            ratio = values / (R * np.tan(np.radians(slip)))
        else:
            ratio = values / np.tan(np.radians(slip))
        return np.log(ratio)


def _feature(feature: str, target: np.ndarray, R: np.ndarray, slip: np.ndarray) -> np.ndarray:
    ratio = np.exp(target)
    if feature in ("radial_deflection", "contact_length"):
        return ratio * R
    if feature == "lateral_deflection":
        return ratio * R * np.tan(np.radians(slip))
    return ratio * np.tan(np.radians(slip))


@dataclass
class SizePrior:
    """The fitted predictor and what it was measured to be worth.

    Attributes
    ----------
    coefficients : dict of str to list of float
        Per feature, the least-squares coefficients of :data:`TERMS`.
    residual_std : dict of str to float
        Per feature, the RMS residual of its log target over the fit [-].
    n_fit : dict of str to int
        Conditions per feature in the fit.
    fit_seeds, held_out_seeds : list of int
        The worlds fitted on and the worlds held out to measure it.
    held_out : dict
        Measured on the held-out worlds: ``load_error_mean`` and
        ``load_error_p95`` [%] (per world, the mean over its campaign's
        recordings of the tracked load's mean absolute error), ``load_bias``
        (RMS over worlds of the relative mean error), ``n_worlds``, and the
        spread of the prior's error as a gain and an offset (the truth
        against the prior's load over each world's loads, ``F = g·P + o``):
        ``gain_std`` (RMS of ``g − 1``), ``offset_std`` [N] and
        ``gain_offset_correlation``; and, measured on fitted worlds' four
        wheel sensor units each (one tyre on a car), the within-world spread
        of the prior's level between units (``unit_level_std``), of each
        unit's slope minus level (``unit_slope_level_std``) and of the tyre's
        common slope minus level (``slope_level_std``), with
        ``n_unit_worlds`` (:func:`unit_spreads`).
    coefficient_std : dict of str to dict of str to float
        Per method, the RMS difference (1σ) between the prior's and the rig's
        coefficients over the fitted worlds (``deflection_rls``:
        ``p00`` … ``pv2``).
    """

    coefficients: dict[str, list[float]]
    residual_std: dict[str, float] = field(default_factory=dict)
    n_fit: dict[str, int] = field(default_factory=dict)
    fit_seeds: list[int] = field(default_factory=list)
    held_out_seeds: list[int] = field(default_factory=list)
    held_out: dict[str, float] = field(default_factory=dict)
    coefficient_std: dict[str, dict[str, float]] = field(default_factory=dict)

    def predict(self, feature: str, designation: Designation, load: Any, pressure: Any,
                speed: Any, tread_depth: Any = 5.0, slip_angle: Any = 0.0) -> np.ndarray:
        """The predicted ``feature`` [m, or m/m for the slope] of a tyre at a condition."""
        R = designation.outer_radius
        X = regressors(R, designation.width, designation.aspect, load, pressure, speed,
                       tread_depth)
        y = X @ np.asarray(self.coefficients[feature])
        slip = np.broadcast_to(np.asarray(slip_angle, dtype=np.float64), y.shape)
        return _feature(feature, y, np.full(y.shape, R), slip)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (the package data file)."""
        return {"format": "smarttire-size-prior", "version": 1, "terms": list(TERMS),
                "coefficients": self.coefficients, "residual_std": self.residual_std,
                "n_fit": self.n_fit, "fit_seeds": self.fit_seeds,
                "held_out_seeds": self.held_out_seeds, "held_out": self.held_out,
                "coefficient_std": self.coefficient_std}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SizePrior:
        """From :meth:`to_dict`."""
        if data.get("format") != "smarttire-size-prior" or list(data.get("terms", [])) != list(
                TERMS):
            raise DataError("not a size prior of this smarttire (format or terms differ)")
        return cls(
            coefficients={k: [float(x) for x in v] for k, v in data["coefficients"].items()},
            residual_std={k: float(v) for k, v in data.get("residual_std", {}).items()},
            n_fit={k: int(v) for k, v in data.get("n_fit", {}).items()},
            fit_seeds=[int(s) for s in data.get("fit_seeds", [])],
            held_out_seeds=[int(s) for s in data.get("held_out_seeds", [])],
            held_out={k: float(v) for k, v in data.get("held_out", {}).items()},
            coefficient_std={m: {k: float(v) for k, v in c.items()}
                             for m, c in data.get("coefficient_std", {}).items()},
        )


def load_prior() -> SizePrior:
    """The prior shipped with the package (``smarttire/size_prior.json``)."""
    from importlib import resources

    text = resources.files("smarttire").joinpath(PRIOR_FILE).read_text(encoding="utf-8")
    return SizePrior.from_dict(json.loads(text))


def fit_prior(rows: pd.DataFrame, ridge: float = 1e-6) -> SizePrior:
    """Fit the predictor on per-condition rows of many tyres' campaigns.

    Parameters
    ----------
    rows : DataFrame
        One row per campaign recording: ``size`` (designation), ``load`` [N],
        ``pressure`` [kPa], ``speed`` [m/s], ``tread_depth`` [mm],
        ``slip_angle`` [deg] and the median of each of :data:`FEATURES` over
        the recording's clean revolutions. The load features are fitted on
        the rows at slip 0, the lateral ones on those at ±1.5° and more.
    ridge : float
        A small ridge on the standardised regressors (conditioning only).
    """
    sizes = {s: parse_designation(s) for s in rows["size"].unique()}
    R = np.array([sizes[s].outer_radius for s in rows["size"]])
    w = np.array([sizes[s].width for s in rows["size"]])
    ar = np.array([sizes[s].aspect for s in rows["size"]])
    slip = rows["slip_angle"].to_numpy(dtype=np.float64)
    X = regressors(R, w, ar, rows["load"], rows["pressure"], rows["speed"], rows["tread_depth"])
    coefficients, residual, n_fit = {}, {}, {}
    for feature in FEATURES:
        use = (np.abs(slip) < 0.25) if feature in ("radial_deflection", "contact_length") \
            else (np.abs(slip) >= 1.5)
        y = _target(feature, rows[feature].to_numpy(dtype=np.float64), R, slip)
        ok = use & np.isfinite(y) & np.all(np.isfinite(X), axis=1)
        if ok.sum() < 3 * len(TERMS):
            raise DataError(f"size prior: {int(ok.sum())} usable conditions for {feature}, "
                            f"at least {3 * len(TERMS)} needed")
        Xf, yf = X[ok], y[ok]
        scale = np.where(np.std(Xf, axis=0) > 0, np.std(Xf, axis=0), 1.0)
        scale[0] = 1.0
        Z = Xf / scale
        coef = np.linalg.solve(Z.T @ Z + ridge * len(yf) * np.diag([0.0, *[1.0] * (Z.shape[1]
                                                                                 - 1)]),
                               Z.T @ yf) / scale
        coefficients[feature] = [float(c) for c in coef]
        residual[feature] = float(np.sqrt(np.mean((yf - Xf @ coef) ** 2)))
        n_fit[feature] = int(ok.sum())
    return SizePrior(coefficients, residual, n_fit)


def _grid(designation: Designation, pressure: float, prior: SizePrior) -> pd.DataFrame:
    """The prior's campaign for a tyre: predicted features at the grid's conditions."""
    rows = []
    for load in GRID_LOADS:
        for factor in GRID_PRESSURE_FACTORS:
            for v_kmh in GRID_SPEEDS:
                for tread in GRID_TREADS:
                    rows.append((load, pressure * factor, v_kmh / 3.6, tread, 0.0))
    middle = GRID_LOADS[len(GRID_LOADS) // 2]
    for slip in GRID_SLIPS:
        for v_kmh in GRID_SPEEDS:
            rows.append((middle, pressure, v_kmh / 3.6, 8.0, slip))
    df = pd.DataFrame(rows, columns=["load", "pressure", "speed", "tread_depth", "slip_angle"])
    args = (designation, df["load"], df["pressure"], df["speed"], df["tread_depth"])
    for feature in ("radial_deflection", "contact_length"):
        df[feature] = prior.predict(feature, *args)
    slipping = df["slip_angle"].to_numpy() != 0.0
    for feature in ("lateral_deflection", "lateral_slope"):
        values = prior.predict(feature, *args, slip_angle=df["slip_angle"])
        df[feature] = np.where(slipping, values, 0.0)
    df["recording"] = np.arange(len(df))
    df["flags"] = ""
    return df


def prior_model(
    designation: str | Designation,
    pressure: float,
    prior: SizePrior | None = None,
) -> CalibratedModel:
    """A model for a tyre of ``designation`` at ``pressure`` [kPa], from the size prior.

    The methods of :data:`PRIOR_METHODS` are fitted on the prior's predicted
    campaign (see the module docstring); their residual and the model's
    expected error (``selection``, ``tracking.load_bias``) are the held-out
    worlds' (:attr:`SizePrior.held_out`), so ``estimate`` reads it as any
    model and its ``load_std`` carries the prior's uncertainty.

    Raises
    ------
    DataError
        For a designation that does not parse or an implausible pressure.
    """
    from smarttire.pipeline import LOAD_BANDWIDTHS, LOAD_NOISE_WEIGHT, TREAD_WALK

    d = designation if isinstance(designation, Designation) else parse_designation(designation)
    if not PRESSURE_RANGE[0] <= float(pressure) <= PRESSURE_RANGE[1]:
        raise DataError(f"pressure {pressure:g} kPa is outside the plausible "
                        f"{PRESSURE_RANGE[0]:g}-{PRESSURE_RANGE[1]:g} kPa")
    prior = prior or load_prior()
    grid = _grid(d, float(pressure), prior)
    from smarttire.features import RevolutionData

    fitted, skipped = fit_methods(RevolutionData(grid), PRIOR_METHODS,
                                  {"deflection_rls": {"speed_term": True},
                                   "contact_length_rls": {"speed_term": True},
                                   # the prior predicts a length: its grid has no
                                   # rolling circumference to make a fraction of
                                   "contact_length_tread": {"speed_term": True,
                                                            "contact": "length"}})
    if "deflection_rls" not in fitted:
        raise DataError(f"the size prior gives no load model for {d.text}: "
                        f"{skipped.get('deflection_rls', 'not fitted')}")
    held = prior.held_out
    err_mean = float(held.get("load_error_mean", math.nan))
    err_p95 = float(held.get("load_error_p95", math.nan))
    bias = float(held.get("load_bias", 0.0))
    mean_load = float(np.mean(GRID_LOADS))
    # one revolution's measurement is no better than the rig's; the prior's
    # error is a bias (the tracker's load_bias), not revolution noise
    for name, est in fitted.items():
        est.residual_std_ = float(held.get(f"residual_std_{name}", est.residual_std_))
    r = float(held.get("residual_std_deflection_rls", 0.02 * mean_load))
    tracking = TrackingSettings(
        load=TrackerSettings(
            process_noise=(0.02 * mean_load) ** 2,
            process_noises=tuple((b * mean_load) ** 2 for b in LOAD_BANDWIDTHS),
            noise_weight=LOAD_NOISE_WEIGHT, measurement_noise=r**2,
        ),
        tread_depth=TrackerSettings(process_noise=TREAD_WALK**2, lower=0.0,
                                    upper=max(GRID_TREADS)),
        initial_tread_depth=float(np.mean(GRID_TREADS)),
        load_bias=min(max(bias, 0.0), 1.0),
    )
    chosen = {"load": "deflection_rls"}
    for output, name in (("load_contact_length", "contact_length_rls"),
                         ("tread_depth", "contact_length_tread"), ("slip_angle", "lateral_mlr")):
        if name in fitted:
            chosen[output] = name
    n_worlds = int(held.get("n_worlds", 0))
    selection = {"deflection_rls": {
        "quantity": "load", "output": "load",
        "cv_error_mean": err_mean if math.isfinite(err_mean) else None,
        "cv_error_p95": err_p95 if math.isfinite(err_p95) else None,
        "n_held_out": n_worlds, "n_folds": 0, "unit": "%", "chosen": True}}
    campaign: dict[str, Any] = {
        "n_recordings": 0, "n_revolutions": 0, "n_clean_revolutions": 0,
        "range": {"load": [min(GRID_LOADS), max(GRID_LOADS)],
                  "pressure": [float(grid["pressure"].min()), float(grid["pressure"].max())],
                  "tread_depth": [min(GRID_TREADS), max(GRID_TREADS)],
                  "slip_angle": [min(GRID_SLIPS), max(GRID_SLIPS)],
                  "speed": [min(GRID_SPEEDS) / 3.6, max(GRID_SPEEDS) / 3.6]},
        "files": [],
        "tire": {"size": d.size},
        "prior": {"designation": d.text, "size": d.size, "pressure": float(pressure),
                  "load_index": d.load_index, "outer_radius": d.outer_radius,
                  "n_fit_worlds": len(prior.fit_seeds), "n_held_out_worlds": n_worlds,
                  "load_error_mean": selection["deflection_rls"]["cv_error_mean"],
                  "load_error_p95": selection["deflection_rls"]["cv_error_p95"],
                  "load_bias": tracking.load_bias,
                  **{k: float(held[k]) for k in PRIOR_SPREADS if k in held}},
    }
    return CalibratedModel(methods=fitted, chosen=chosen, tracking=tracking,
                           campaign=campaign, selection=selection, skipped=dict(skipped))


def unit_spreads(prior: SizePrior | None = None) -> dict[str, float] | None:
    """The shipped prior's within-world spreads (:data:`UNIT_SPREADS`), measured by
    ``benchmarks/fit_size_prior.py`` on fitted worlds' four wheel units; None
    for a prior that has not measured them."""
    held = (prior or load_prior()).held_out
    if not all(k in held for k in UNIT_SPREADS):
        return None
    return {k: float(held[k]) for k in UNIT_SPREADS}


def prior_summary(model: CalibratedModel) -> list[str]:
    """What ``calibrate --prior`` prints: the tyre, the methods, the expected error."""
    info = model.campaign.get("prior", {})
    lines = [f"size prior for {info.get('designation')} at {info.get('pressure'):g} kPa "
             f"(outer radius {1e3 * float(info.get('outer_radius', 0.0)):.1f} mm; fitted on "
             f"{info.get('n_fit_worlds')} worlds' rig campaigns, no campaign of this tyre)"]
    for output, name in model.chosen.items():
        lines.append(f"  {output}: {name}")
    mean, p95 = info.get("load_error_mean"), info.get("load_error_p95")
    if mean is not None and p95 is not None:
        lines.append(f"expected load error {mean:.1f} % mean, {p95:.1f} % at the 95th "
                     f"percentile (measured on {info.get('n_held_out_worlds')} held-out "
                     f"worlds); relative bias σ {100 * float(info.get('load_bias', 0)):.1f} % "
                     "is in load_std")
    return lines


def coefficient_vector(model: CalibratedModel, method: str = "deflection_rls",
                       terms: Sequence[str] = ("p00", "p10", "p01", "p11", "p02", "pv2"),
                       ) -> dict[str, float]:
    """A fitted polynomial method's coefficients of equation (1), by term."""
    coef = model.methods[method].model_.coef_  # type: ignore[attr-defined]
    return {t: float(coef.get(t, 0.0)) for t in terms}
