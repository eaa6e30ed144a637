"""The runner: the model's chosen methods on the front end's revolutions, tracked.

:class:`ModelRunner` is the one estimation path. For each block of
revolutions (a whole recording, or the few a stream has just completed) from
:func:`smarttire.features.front_end` it

1. asks each quantity's chosen method (the model file's ``chosen``) for this
   revolution's own measurement (:meth:`~smarttire.estimators.base.Estimator.measure`);
2. tracks the load with the multiple-model tracker, whose bandwidth the
   data choose (:class:`~smarttire.estimators.multiple_model.MultipleModelTracker`,
   when the model's load settings list ``process_noises``, as ``calibrate``
   writes them), and the tread depth with the Kalman tracker
   (:class:`~smarttire.estimators.tracking.KalmanTracker`), revolution by
   revolution: an unsound or spiked revolution never updates a tracker, a
   NaN or saturated axis withholds the measurements read from it (the load
   then comes from the best fallback method on the other axes, flagged
   ``fallback_load``), an innovation outside the χ² gate is refused and
   flagged ``outlier_load``, a revolution with an absurd input or
   measurement (infinite, or beyond :data:`ABSURD_FACTOR` times the
   campaign's range or :data:`ABSURD_MAGNITUDE`) is predicted over, flagged
   ``out_of_range`` and gives NaN estimates,
   and the tread depth is bounded to [0, new depth]. Where a method's
   measurement depends on another tracked quantity (the tread depth on the
   load, a wear-corrected load on the tread depth), the tracked value is fed
   to it revolution by revolution, except where the two read the same feature
   (a wear-corrected contact-length load and the contact-length tread depth:
   one feature, two unknowns), where the tread depth is fed the load of a
   method on another feature (:meth:`ModelRunner.tread_feeder`);
3. gives the per-revolution table's columns: ``load`` is the tracked
   quasi-static load and ``load_std`` its posterior σ (with the method's
   cross-validated bias), ``load_revolution`` the revolution's own
   measurement, dynamic load from the road included, with
   ``load_revolution_std``; ``slip_angle`` is per revolution (a slip angle
   moves as fast as the driver steers), with ``slip_angle_std``, less
   camber's share where the campaign measured it and the drive gives its
   camber (:mod:`smarttire.estimators.camber`).

Its state is the trackers', JSON-ready, so a batch (all revolutions at once)
and a stream (a few at a time) run this same code and give the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import replace
from itertools import chain
from typing import Any

import numpy as np

from smarttire.errors import MissingInputError
from smarttire.estimators.base import Estimator, Measurement
from smarttire.estimators.camber import correction as camber_correction
from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.multiple_model import MultipleModelTracker, make_tracker
from smarttire.estimators.tracking import KalmanTracker
from smarttire.features import (
    WINDOW_CHANNELS,
    RevolutionData,
    has_flag,
    sound_revolutions,
)

# The runner's flags live in smarttire.flags with the front end's.
from smarttire.flags import FLAG_FALLBACK as FLAG_FALLBACK
from smarttire.flags import FLAG_NO_PRESSURE as FLAG_NO_PRESSURE
from smarttire.flags import FLAG_OUT_OF_RANGE as FLAG_OUT_OF_RANGE
from smarttire.flags import FLAG_OUTLIER as FLAG_OUTLIER
from smarttire.flags import FLAG_SPIKE

__all__ = ["ESTIMATE_COLUMNS", "EXTRA_COLUMNS", "ModelRunner"]

#: The per-revolution table of the contract, in order.
ESTIMATE_COLUMNS = (
    "revolution",
    "time",
    "period",
    "speed",
    "contact_length",
    "radial_deflection",
    "lateral_deflection",
    "lateral_slope",
    "load",
    "load_std",
    "load_contact_length",
    "slip_angle",
    "tread_depth",
    "flags",
)
#: Columns added after the contract's (add, don't change).
EXTRA_COLUMNS = (
    "contact_duration",
    "pressure",
    "load_revolution",
    "speed_from_period",
    "load_revolution_std",
    "slip_angle_std",
    "tread_depth_std",
)
#: Feature columns that pass through to the table.
_PASSED = ("time", "period", "speed", "contact_length", "radial_deflection",
           "lateral_deflection", "lateral_slope", "contact_duration", "pressure")
_COLUMNS = (*ESTIMATE_COLUMNS, *EXTRA_COLUMNS)
#: Forgetting of the innovations' lag-1 correlation (memory about 50 revolutions).
CORRELATION_FORGETTING = 0.98
#: Largest correlation used (the inflation of load_std is at most 39-fold in variance).
MAX_CORRELATION = 0.95
#: The sensor axis each method input comes from. The contact edges, hence the
#: contact duration and length, are found on the tangential axis.
INPUT_AXES = {
    "acc_radial": "radial", "radial_deflection": "radial",
    "acc_tangential": "tangential", "contact_length": "tangential",
    "contact_duration": "tangential", "contact_fraction": "tangential",
    "acc_lateral": "lateral", "lateral_deflection": "lateral", "lateral_slope": "lateral",
    "acc_radial_shoulder_left": "radial_shoulder_left",
    "acc_radial_shoulder_right": "radial_shoulder_right",
}
#: Forgetting of a fallback's learned offset from the chosen method (memory
#: about 20 revolutions where both measured): its bias on the road depends on
#: speed and load, so the latest revolutions before the chosen one's axis is
#: lost say most about the ones after.
OFFSET_FORGETTING = 0.95
#: Revolutions (weight) before the learned spread replaces the CV-based noise.
OFFSET_MIN_WEIGHT = 5.0
#: Relative step of the pressure by which the load method's sensitivity to it
#: is read (``tracking.pressure_std``): small against a TPMS's few percent, the
#: methods being smooth in the pressure, and large against rounding.
PRESSURE_STEP = 0.01
#: A method's mean absolute error [%] to its σ (Gaussian errors: √(π/2)).
_MEAN_ABS_TO_STD = math.sqrt(math.pi / 2.0)
#: An input or measurement whose magnitude is over this many times the
#: largest magnitude of the campaign's range of its quantity (speed,
#: pressure, camber, load, slip angle, tread depth) is absurd: no sensor or
#: method reads it from a tyre (:meth:`ModelRunner.process`).
ABSURD_FACTOR = 1000.0
#: Any input or measurement whose magnitude is over this (in its SI or model
#: unit: m/s, kPa, N, m, degrees, mm), or that is infinite, is absurd: far
#: beyond every tyre, and far inside what the trackers' arithmetic takes.
ABSURD_MAGNITUDE = 1e12
#: The estimates an absurd revolution gives as NaN.
_ESTIMATES = ("load", "load_std", "load_revolution", "load_revolution_std",
              "load_contact_length", "slip_angle", "slip_angle_std", "tread_depth",
              "tread_depth_std")
#: The quantity of the campaign's range that bounds each checked input.
_INPUT_QUANTITY = {"speed": "speed", "pressure": "pressure", "camber": "camber"}


def method_axes(method: Estimator) -> set[str]:
    """The sensor axes ``method`` reads (:data:`INPUT_AXES`)."""
    return {INPUT_AXES[name] for name in method.required_inputs() if name in INPUT_AXES}


#: Inputs that are operating conditions or tracked quantities, not a feature
#: of the signal.
_CONDITIONS = frozenset({"speed", "pressure", "period", "camber", "load", "tread_depth"})
#: Inputs that are one feature under two names (the contact patch as its
#: length and as its fraction of the revolution).
_FEATURE_OF = {"contact_fraction": "contact_length"}


def _features(method: Estimator) -> set[str]:
    """The features of the signal ``method`` reads (its inputs, conditions aside)."""
    names = set(method.inputs) | set(method.required_inputs())
    return {_FEATURE_OF.get(n, n) for n in names - _CONDITIONS}


def _same_feature(a: Estimator, b: Estimator) -> bool:
    """Whether methods ``a`` and ``b`` read a feature of the signal in common."""
    return bool(_features(a) & _features(b))


def _range_limits(rng: Any, margin: float) -> tuple[float, float] | None:
    """The bounds outside which :func:`_outside` flags a value (None: no range)."""
    if not rng:
        return None
    lo, hi = float(rng[0]), float(rng[1])
    span = max(hi - lo, abs(hi) * 1e-3)
    return lo - margin * span, hi + margin * span


def _absurd_limit(rng: Any) -> float:
    """The magnitude over which a value of a quantity with the campaign's
    range ``rng`` is absurd (:data:`ABSURD_FACTOR`, :data:`ABSURD_MAGNITUDE`)."""
    if rng:
        scale = max(abs(float(rng[0])), abs(float(rng[1])))
        if 0.0 < scale < math.inf:
            return min(ABSURD_FACTOR * scale, ABSURD_MAGNITUDE)
    return ABSURD_MAGNITUDE


def _beyond(values: np.ndarray, limit: float) -> np.ndarray:
    """Where ``|values| > limit``, infinities included (NaN: not)."""
    if values.size == 1:  # a stream's revolution: compared as a float
        v = float(values[0])
        return np.array([v > limit or v < -limit])
    return np.abs(values) > limit


def _without(m: Measurement, absurd: np.ndarray) -> Measurement:
    """``m`` with no measurement (NaN value and σ, slope 0) where ``absurd``."""
    return Measurement(np.where(absurd, np.nan, m.value), np.where(absurd, 0.0, m.slope),
                       np.where(absurd, np.nan, m.std))


def _outside(values: np.ndarray, limits: tuple[float, float] | None) -> np.ndarray:
    if limits is None:
        return np.zeros(values.size, dtype=bool)
    if values.size == 1:  # a stream's revolution: compared as a float (NaN: inside)
        v = float(values[0])
        return np.array([v < limits[0] or v > limits[1]])
    with np.errstate(invalid="ignore"):
        return (values < limits[0]) | (values > limits[1])



def _tracked_values(tracker: Any, z: np.ndarray, dt: np.ndarray,
                    valid: np.ndarray) -> np.ndarray:
    """``tracker.run(z, dt, None, valid).value``, without the run's other columns."""
    dts = dt.tolist()
    if not all(0.0 < d < math.inf for d in dts):
        return np.asarray(tracker.run(z, dt, None, valid).value)  # raises, as run does
    step = tracker._update
    return np.array([step(zi, di, None, vi)[0]
                     for zi, di, vi in zip(z.tolist(), dts, valid.tolist(), strict=True)],
                    dtype=np.float64)


def _add_flag(flags: list[str], mask: np.ndarray, name: str) -> None:
    if mask.size == 1:  # one revolution: no index array to make
        if mask[0]:
            flags[0] = name if not flags[0] else f"{flags[0]},{name}"
        return
    for k in np.flatnonzero(mask):
        flags[k] = name if not flags[k] else f"{flags[k]},{name}"


class ModelRunner:
    """Revolutions → the per-revolution table, under one model.

    Parameters
    ----------
    model : CalibratedModel
    chosen : mapping, optional
        Output → method name, overriding the model's choice (``compare`` runs
        every method this way; ``estimate --method``).

    Examples
    --------
    The batch pipeline is ``ModelRunner(model).process(front_end(recording, ...))``;
    a stream calls :meth:`process` on each new block of revolutions with the
    same object.
    """

    def __init__(self, model: CalibratedModel, chosen: dict[str, str] | None = None) -> None:
        self.model = model
        self.chosen = {**model.chosen, **(chosen or {})}
        for name in self.chosen.values():
            if name not in model.methods:
                raise KeyError(
                    f"method {name!r} is not in the model (fitted: "
                    f"{', '.join(model.methods) or 'none'})"
                )
        tracking = model.tracking
        tread_method = self._method("tread_depth")
        upper = tracking.tread_depth.upper
        if tread_method is not None and hasattr(tread_method, "range_"):
            # the method's deepest tread, unless the file puts it below the
            # tracker's own lower bound (no tread depth would be left)
            deepest = float(tread_method.range_[1])
            if deepest >= tracking.tread_depth.lower:
                upper = min(upper, deepest)
        self._tread_settings = replace(tracking.tread_depth, upper=upper)
        needed = {i for name in set(self.chosen.values())
                  for i in model.methods[name].required_inputs()}
        #: Load methods that take over, in this order, on a revolution where the
        #: chosen one's axis was lost (:meth:`load_fallbacks`).
        self.fallbacks = self.load_fallbacks()
        #: The load method that feeds the tread depth method instead of the
        #: tracked load, where the two would close an unobservable loop
        #: (:meth:`tread_feeder`).
        self.feeder = self.tread_feeder()
        helpers = self.fallbacks + ((self.feeder,) if self.feeder else ())
        needed |= {i for name in helpers for i in model.methods[name].required_inputs()}
        #: The windows of signal the chosen methods read (for the front end).
        self.window_channels = tuple(c for c in WINDOW_CHANNELS if c in needed)
        #: The outputs whose chosen method needs the pressure.
        self.pressure_outputs = tuple(o for o, name in self.chosen.items()
                                      if "pressure" in model.methods[name].required_inputs())
        #: The pressure channel's relative σ, where the chosen load method reads it.
        self._pressure_std = (tracking.pressure_std if "load" in self.pressure_outputs
                              else 0.0)
        # What depends only on the model, once: a stream calls process() on
        # every revolution.
        rng = model.campaign.get("range", {})
        margin = tracking.range_margin
        self._limits = {q: _range_limits(rng.get(q), margin)
                        for q in ("pressure", "load", "slip_angle")}
        #: The magnitude over which a value is absurd, per quantity.
        self._absurd = {q: _absurd_limit(rng.get(q))
                        for q in ("speed", "pressure", "camber", "load", "slip_angle",
                                  "tread_depth")}
        #: The per-revolution columns checked for absurd values, and their limits:
        #: the speed, pressure and camber, and every other column a method reads.
        inputs = {"speed", "pressure", "camber"} | {
            i for name in self.chosen.values() for i in model.methods[name].required_inputs()
        } | {i for name in helpers for i in model.methods[name].required_inputs()}
        self._checked = tuple(
            (name, self._absurd[_INPUT_QUANTITY[name]] if name in _INPUT_QUANTITY
             else ABSURD_MAGNITUDE)
            for name in sorted(inputs - set(WINDOW_CHANNELS)))
        self._fallback_extra = self._fallback_extras()
        #: Each fallback's bias σ while its offset is not learned: its
        #: cross-validated error as a σ [relative] (made once, as the extras).
        self._fallback_own = {name: _MEAN_ABS_TO_STD * self._cv_error(name) / 100.0
                              for name in self.fallbacks}
        self.reset()


    def _method(self, output: str) -> Any:
        name = self.chosen.get(output)
        return self.model.methods.get(name) if name else None

    def _cv_error(self, name: str) -> float:
        score = self.model.selection.get(name, {}) if isinstance(self.model.selection,
                                                                 dict) else {}
        value = score.get("cv_error_mean") if isinstance(score, dict) else None
        return float(value) if isinstance(value, (int, float)) and value == value else math.inf

    def load_fallbacks(self) -> tuple[str, ...]:
        """For each sensor axis the chosen load method reads, the fitted load
        method with the smallest cross-validated error that does not read it.

        A sensor whose radial axis clips at speed (its range below the
        patch-edge peaks) loses every radial feature on those revolutions; a
        method on the tangential axis still measures there, and the tracker
        takes its measurement with the larger noise its cross-validation
        showed, rather than holding the load for as long as the clipping lasts.
        """
        chosen = self._method("load")
        if chosen is None:
            return ()
        name = self.chosen["load"]
        tread = "tread_depth" in self.chosen
        candidates = sorted(
            (n for n, m in self.model.methods.items()
             if n != name and m.quantity == "load"
             and (m.depends_on is None or (m.depends_on == "tread_depth" and tread))
             and math.isfinite(self._cv_error(n))),
            key=self._cv_error)
        out: list[str] = []
        for axis in sorted(method_axes(chosen)):
            for n in candidates:
                if axis not in method_axes(self.model.methods[n]):
                    if n not in out:
                        out.append(n)
                    break
        return tuple(out)

    def tread_feeder(self) -> str | None:
        """The load method that feeds the tread depth method in place of the
        tracked load (None: the tracked load feeds it).

        A load method that depends on the tread depth (a wear correction) and
        a tread depth method that depends on the load, both reading the same
        feature of the signal (the contact patch), close a loop that the one
        feature cannot: the patch's length is one number for two unknowns.
        Fed each other's tracked value, the two drift together along the loads
        and tread depths that give the same patch, as far as the tread depth's
        bound where the two fits differ by a little. There the tread depth
        method is fed, as the calibration scored it, by a load method that
        depends on no tracked quantity and reads another feature: the paper's
        (``deflection_rls``), else the one with the smallest cross-validated
        error. With none, the tread depth is not measured
        (:attr:`tread_unobservable`) and the load takes the initial tread depth.
        """
        self.tread_unobservable = False
        load, tread = self._method("load"), self._method("tread_depth")
        if load is None or tread is None or load.depends_on != "tread_depth" \
                or tread.depends_on != "load" or not _same_feature(load, tread):
            return None
        candidates = sorted(
            (n for n, m in self.model.methods.items()
             if m.quantity == "load" and m.depends_on is None
             and not _same_feature(m, tread)),
            key=lambda n: (n != "deflection_rls", self._cv_error(n), n))
        if not candidates:
            self.tread_unobservable = True
            return None
        return candidates[0]

    def _fed_tread(self, tread_m: Measurement, data: RevolutionData,
                   present: dict[str, bool] | None) -> Measurement | None:
        """``tread_m`` at the load :attr:`feeder` measures on each revolution,
        depending on no tracked quantity (NaN where the feeder has no
        measurement); None where the loop has no feeder."""
        if self.feeder is None:
            return None
        try:
            fed = self.model.methods[self.feeder]._measure_given(
                data, {} if present is None else present)
        except MissingInputError:
            nan = np.full(len(data), np.nan)
            return Measurement(nan, np.zeros(len(data)), nan)
        return Measurement(tread_m.at(fed.value), np.zeros(len(data)), tread_m.std)

    def _fallback_extras(self) -> dict[str, float]:
        """Each fallback's extra variance over the chosen method's from their CV
        errors [relative²]."""
        if not self.fallbacks or self._method("load") is None:
            return {}
        base = self._cv_error(self.chosen["load"])
        base = base if math.isfinite(base) else 0.0
        return {name: max((_MEAN_ABS_TO_STD * self._cv_error(name) / 100.0) ** 2
                          - (_MEAN_ABS_TO_STD * base / 100.0) ** 2, 0.0)
                for name in self.fallbacks}

    def _fallback_measurements(self, data: RevolutionData,
                               present: dict[str, bool] | None = None,
                               ) -> list[tuple[str, Any, float]]:
        """Each fallback's measurement of every revolution of ``data``, with its
        extra variance over the chosen method's from their CV errors [relative²].
        ``present``: ``data.has`` per input, as far as known (filled in)."""
        if not self.fallbacks or self._method("load") is None:
            return []
        out = []
        present = {} if present is None else present
        for name, cv_extra in self._fallback_extra.items():
            try:
                m = self.model.methods[name]._measure_given(data, present)
            except MissingInputError:
                continue
            out.append((name, m, cv_extra))
        return out

    def reset(self) -> ModelRunner:
        """Forget the trackers' history."""
        tracking = self.model.tracking
        self.load_tracker = make_tracker(tracking.load)
        # The load's noise prior is the chosen method's; the contact length's
        # load is far noisier, so its tracker learns its own.
        self.contact_tracker = make_tracker(replace(tracking.load, measurement_noise=None))
        self.tread_tracker = KalmanTracker(self._tread_settings)
        self._last_time = math.nan
        self.n_outliers = 0
        self.n_processed = 0
        self.n_no_pressure = 0
        # Lag-1 correlation of the load innovations: sums of e(k-1)² and e(k)e(k-1).
        self._corr = [0.0, 0.0, math.nan]
        #: The share of the load estimate that came from a fallback measured
        #: with no learned offset (as the filter's gain weighs it in), and that
        #: fallback's bias σ [relative].
        self._fallback_bias = [0.0, 0.0]
        #: Per fallback: exponentially weighted count, sum and sum of squares of
        #: chosen / fallback - 1 where both measured.
        self._offsets: dict[str, list[float]] = {}
        #: The chosen load method's latest relative sensitivity to the
        #: pressure, ∂ln F/∂ln p (NaN before one; ``tracking.pressure_std``).
        self._pressure_sensitivity = math.nan
        return self

    def warnings(self, has_lateral: bool) -> list[str]:
        """What this model cannot give for data with or without a lateral channel."""
        out = []
        if self._method("load") is None:
            out.append("the model has no load method")
        if self._method("load_contact_length") is None:
            out.append("the model has no contact length load model")
        if not has_lateral:
            out.append("no acc_lateral channel: slip_angle is not computed")
        elif self._method("slip_angle") is None:
            out.append("the model has no slip angle model (campaign without slip angles)")
        if self._method("tread_depth") is None:
            out.append("the model has no tread depth model (campaign at one tread depth)")
        return out

    def input_warnings(self) -> list[str]:
        """One line per input that was missing where a chosen method needs it
        (so far: the pressure, flag ``no_pressure``)."""
        if not self.n_no_pressure:
            return []
        return [f"{self.n_no_pressure} of {self.n_processed} revolutions have no finite "
                f"pressure (flag {FLAG_NO_PRESSURE}): {', '.join(self.pressure_outputs)} "
                "need a 'pressure' column or metadata constant [kPa], and are NaN there"]

    # -- measuring -----------------------------------------------------------------------
    def _measure(self, output: str, data: RevolutionData,
                 present: dict[str, bool] | None = None) -> Any:
        """The measurement of ``output``'s method (None without one).
        ``present``: ``data.has`` per input, as far as known (filled in)."""
        method = self._method(output)
        if method is None or len(data) == 0:
            return None
        try:
            return method._measure_given(data, {} if present is None else present)
        except MissingInputError:
            # Nothing to measure in this block (every revolution flagged, or a
            # channel absent): the trackers still run, predicting only.
            nan = np.full(len(data), np.nan)
            return Measurement(nan, np.zeros(len(data)), nan)

    def _own_std(self, output: str) -> bool:
        """Whether the method of ``output`` has a per-revolution σ of its own."""
        method = self._method(output)
        return method is not None and type(method)._predict_std is not Estimator._predict_std

    def _dt(self, time: np.ndarray, period: np.ndarray) -> np.ndarray:
        """Time since the previous revolution [s] (the period for the first)."""
        if time.size == 1:  # a stream's revolution: in floats, the same numbers
            d, p = float(time[0]) - self._last_time, float(period[0])
            if not 0.0 < d < math.inf:
                d = p if -math.inf < p < math.inf else 0.1
            return np.array([d])
        prev = np.empty(time.size)
        prev[0] = self._last_time
        prev[1:] = time[:-1]
        dt = time - prev
        fallback = np.where(np.isfinite(period), period, 0.1)
        return np.where(np.isfinite(dt) & (dt > 0), dt, fallback)

    def process(self, data: RevolutionData, has_lateral: bool = True) -> dict[str, Any]:
        """Estimates for the revolutions of ``data`` (in order), trackers updated.

        Returns the contract's columns then :data:`EXTRA_COLUMNS`, as plain
        arrays (``flags`` a list of str); a column the model or the data
        cannot give is NaN.
        """
        model = self.model
        n = len(data)
        # The columns this block gives; the others are NaN (made at the end).
        out: dict[str, Any] = {name: data.column(name) for name in _PASSED}
        revolution = data.columns.get("revolution")
        out["revolution"] = np.asarray(np.arange(n) if revolution is None else revolution,
                                       dtype=np.int64)
        flags = data.flags()
        if n == 0:
            out["flags"] = flags
            return self._table(out, n)
        time, period = out["time"], out["period"]
        dt = self._dt(time, period)
        # A revolution whose window is wrong, or whose signal was repaired,
        # updates no tracker. A NaN or saturated axis withholds only the
        # measurements that read it (their features are NaN): the others stand.
        sound = sound_revolutions(flags)
        valid = sound & ~has_flag(flags, (FLAG_SPIKE,))
        if model.rolling_circumference:
            out["speed_from_period"] = model.rolling_circumference / period
        # Absurd inputs (a logger's 1e100, an infinity) never reach a method:
        # they are NaN there and in the table, and their revolution is flagged.
        # The front end has made a channel's absurd mean NaN already, and its
        # revolution unsound in the ``sound`` column, though not in the flags.
        absurd = self._absurd_inputs(data, sound)
        if absurd is None:
            absurd = np.zeros(n, dtype=bool)
        else:
            for name, limit in self._checked:
                if name in data.columns:
                    clean = np.where(_beyond(data.column(name), limit), np.nan,
                                     data.column(name))
                    data = data.with_columns(**{name: clean})
                    if name in out:
                        out[name] = clean
            # the contact length is duration × speed
            out["contact_length"] = np.where(absurd, np.nan, out["contact_length"])

        # Which inputs the block has, asked once for the methods that share them.
        present: dict[str, bool] = {}
        load_m = self._measure("load", data, present)
        tread_m = self._measure("tread_depth", data, present)  # affine in the load, given below
        if (self.feeder is not None or self.tread_unobservable) and tread_m is not None:
            tread_m = self._fed_tread(tread_m, data, present)
        fallbacks = self._fallback_measurements(data, present) if load_m is not None else []
        cl_m = self._measure("load_contact_length", data, present)
        slip_m = self._measure("slip_angle", data, present) if has_lateral else None
        # An absurd measurement (from inputs that each looked possible) is no
        # measurement either: the trackers only predict over its revolution.
        limit = self._absurd["load"]
        checks = [(load_m, limit), (tread_m, self._absurd["tread_depth"]), (cl_m, limit),
                  (slip_m, self._absurd["slip_angle"])] + [(m, limit) for _, m, _ in fallbacks]
        if n == 1:  # a stream's revolution: compared as floats
            if not absurd[0]:
                for m, lim in checks:
                    if m is not None:
                        v, b = float(m.value[0]), float(m.slope[0])
                        if v > lim or v < -lim or b > lim or b < -lim:
                            absurd = np.array([True])
                            break
        else:
            for m, lim in checks:
                if m is not None:
                    absurd |= _beyond(m.value, lim) | _beyond(m.slope, lim)
        if absurd.any():
            valid = valid & ~absurd
            load_m, tread_m, cl_m, slip_m = (None if m is None else _without(m, absurd)
                                             for m in (load_m, tread_m, cl_m, slip_m))
            fallbacks = [(name, _without(m, absurd), extra) for name, m, extra in fallbacks]
        pressure_step = (self._pressure_step(data, load_m, present)
                         if load_m is not None and self._pressure_std > 0.0 else None)
        tracked = self._track_load_tread(load_m, tread_m, dt, valid, fallbacks, pressure_step)
        out.update(tracked["columns"])
        _add_flag(flags, tracked["fallback"], f"{FLAG_FALLBACK}_load")
        _add_flag(flags, tracked["gated"], f"{FLAG_OUTLIER}_load")

        if cl_m is not None:
            value = cl_m.value
            out["load_contact_length"] = _tracked_values(self.contact_tracker, value, dt,
                                                         valid & np.isfinite(value))

        if has_lateral:
            if slip_m is not None:
                out["slip_angle"] = slip_m.value
                out["slip_angle_std"] = slip_m.std
                term = self.model.camber.get(self.chosen.get("slip_angle", ""))
                if term is not None and data.has("camber"):
                    # The campaign measured camber's share of this method's reading.
                    shift, var = camber_correction(term, data.column("camber"))
                    out["slip_angle"] = slip_m.value - shift
                    out["slip_angle_std"] = np.sqrt(slip_m.std**2 + var)

        # Flags: inputs or estimates outside what the campaign saw.
        limits = self._limits
        outside = _outside(out["pressure"], limits["pressure"])
        if "load_revolution" in out:
            outside |= _outside(out["load_revolution"], limits["load"])
        if has_lateral and "slip_angle" in out:
            outside |= _outside(out["slip_angle"], limits["slip_angle"])
        if absurd.any():
            outside |= absurd
            for name in _ESTIMATES:
                if name in out:
                    out[name] = np.where(absurd, np.nan, out[name])
        _add_flag(flags, outside, FLAG_OUT_OF_RANGE)
        if self.pressure_outputs:
            no_pressure = ~np.isfinite(out["pressure"]) & ~absurd
            _add_flag(flags, no_pressure, FLAG_NO_PRESSURE)
            self.n_no_pressure += int(no_pressure.sum())
        out["flags"] = flags
        self._last_time = float(time[-1]) if np.isfinite(time[-1]) else self._last_time
        self.n_processed += n
        return self._table(out, n)

    def _absurd_inputs(self, data: RevolutionData, sound: np.ndarray) -> np.ndarray | None:
        """Where a revolution has an absurd input (None: nowhere): one of
        :attr:`_checked` over its limit or infinite, or a channel the front end
        found absurd (unsound in the ``sound`` column, sound in the flags)."""
        columns = data.columns
        given = columns.get("sound")
        if len(data) == 1:  # a stream's revolution: compared as floats
            hit = given is not None and bool(sound[0]) and not bool(given[0])
            for name, limit in self._checked:
                if hit:
                    break
                col = columns.get(name)
                if col is not None:
                    try:
                        v = float(col[0])
                    except (TypeError, ValueError):
                        continue
                    hit = v > limit or v < -limit
            return np.array([True]) if hit else None
        absurd = (np.zeros(len(data), dtype=bool) if given is None
                  else sound & ~np.asarray(given, dtype=bool))
        for name, limit in self._checked:
            if name in columns:
                absurd |= _beyond(data.column(name), limit)
        return absurd if absurd.any() else None

    def _pressure_step(self, data: RevolutionData, load_m: Measurement,
                       present: dict[str, bool]) -> tuple[list[float], list[float]] | None:
        """What a relative change of the pressure does to the chosen load
        method's measurement, per unit of it: the value's and the tread
        slope's derivatives [N], from a step of :data:`PRESSURE_STEP` (None
        without a pressure column)."""
        pressure = data.columns.get("pressure")
        if pressure is None:
            return None
        h = PRESSURE_STEP
        shifted = data.with_columns(pressure=np.asarray(pressure, dtype=np.float64) * (1.0 + h))
        up = self._measure("load", shifted, dict(present))
        return (((up.value - load_m.value) / h).tolist(),
                ((up.slope - load_m.slope) / h).tolist())

    @staticmethod
    def _table(out: dict[str, Any], n: int) -> dict[str, Any]:
        """``out``'s columns in the table's order, NaN for those it lacks."""
        return {name: out[name] if name in out else np.full(n, np.nan) for name in _COLUMNS}

    def _track_load_tread(self, load_m: Any, tread_m: Any, dt: np.ndarray,
                          valid: np.ndarray,
                          fallbacks: list[tuple[str, Any, float]] | None = None,
                          pressure_step: tuple[list[float], list[float]] | None = None,
                          ) -> dict[str, Any]:
        """The load and tread depth trackers, revolution by revolution, coupled
        where a measurement depends on the other's tracked value.

        Where the chosen load method has no measurement on a valid revolution
        (its sensor axis lost), the first fallback that has one stands in. On
        every revolution where both measure, the runner learns the fallback's
        offset from the chosen method and the spread of their ratio
        (:data:`OFFSET_FORGETTING`): on the road a method's bias is not its
        bias on the rig, and the latest revolutions before the axis was lost
        say most about the ones after. The offset corrects the fallback, and
        the spread, once learned, is its extra noise (before, the difference
        of the two methods' CV errors). The tread depth, a slow state, learns
        only from clean revolutions: not from one whose load came from a
        fallback.

        ``pressure_step`` (:meth:`_pressure_step`), with ``tracking.pressure_std``:
        the pressure channel's share of the load's σ, the method's relative
        sensitivity to the pressure (the latest measured one where it does not
        measure: the tyre's stiffness does not change with the sensor's axis)
        times that σ, in quadrature with the rest."""
        n = dt.size
        if load_m is None:
            cols = {name: np.full(n, np.nan) for name in
                    ("load", "load_std", "load_revolution", "load_revolution_std",
                     "tread_depth", "tread_depth_std")}
            return {"columns": cols, "gated": np.zeros(n, dtype=bool),
                    "fallback": np.zeros(n, dtype=bool)}
        bias = self.model.tracking.load_bias
        # the tread depth method's bias σ [mm], which its tracker cannot see either
        t_bias = self.model.tracking.tread_bias
        la, lb = load_m.value.tolist(), load_m.slope.tolist()
        # A method's own per-revolution σ tells the tracker which revolutions
        # are better; a constant calibration residual would not, and on the
        # road it is too small (the rig has no road): the tracker learns R.
        lr = (load_m.std**2).tolist() if self._own_std("load") else [math.nan] * n
        # The fallbacks: values, slopes, CV-based extra variance, learned state,
        # and the bias σ a fallback brings while its offset is not learned: its
        # cross-validated error as a σ (on the rig it is mostly bias, which
        # the filter's averaging does not take away).
        fbs = [(name, m.value.tolist(), m.slope.tolist(), cv_extra,
                self._offsets.setdefault(name, [0.0, 0.0, 0.0]),
                self._fallback_own[name])
               for name, m, cv_extra in (fallbacks or [])]
        # Their larger noise is given to the multiple-model tracker (R = λ + r).
        additive = isinstance(self.load_tracker, MultipleModelTracker)
        rho_off = OFFSET_FORGETTING
        use_tread = tread_m is not None
        ta = tread_m.value.tolist() if use_tread else []
        tb = tread_m.slope.tolist() if use_tread else []
        tr = (tread_m.std**2).tolist() if use_tread and self._own_std("tread_depth") \
            else [math.nan] * n
        tread_init = self.model.tracking.initial_tread_depth
        tread_method = self._method("tread_depth")
        if tread_init is None and hasattr(tread_method, "range_"):
            tread_init = 0.5 * (tread_method.range_[0] + tread_method.range_[1])
        if tread_init is None:
            tread_init = math.nan
        tread_tracker = self.tread_tracker
        # The trackers' step itself, which gives the tuple TrackerStep is made
        # of (update() would only wrap it: the arguments are floats already).
        load_update, tread_update = self.load_tracker._update, tread_tracker._update
        dts, ok = dt.tolist(), valid.tolist()
        # Each revolution's numbers, as columns once the loop is done.
        rows: list[tuple[float, ...]] = []
        add = rows.append
        sxx, sxy, e_prev = self._corr
        fb_share, fb_bias = self._fallback_bias
        p_std, p_sens = self._pressure_std, self._pressure_sensitivity
        if pressure_step is not None:
            p_value, p_slope = pressure_step
        rho = CORRELATION_FORGETTING
        nan, inf, sqrt = math.nan, math.inf, math.sqrt
        # Without tread depth measurements the tracker never moves: its value is fixed.
        t_fixed = tread_tracker.value
        if t_fixed != t_fixed:
            t_fixed = tread_init
        for k in range(n):
            if use_tread:
                t_now = tread_tracker.value
                if t_now != t_now:
                    t_now = tread_init
            else:
                t_now = t_fixed
            b = lb[k]
            z = la[k] + b * t_now if b != 0.0 else la[k]
            if pressure_step is not None and z == z and z != 0.0:
                d = p_value[k] + p_slope[k] * t_now
                if d == d:
                    p_sens = d / z
            lr_k = lr[k]
            r = lr_k if lr_k == lr_k and lr_k > 0 else None
            ok_k = ok[k]
            used = unlearned = False
            if fbs and ok_k:
                z_chosen = z
                for _, fa, fslope, cv_extra, st, own_bias in fbs:
                    zf = fa[k] + fslope[k] * t_now if fslope[k] != 0.0 else fa[k]
                    if not (zf == zf and zf != 0.0 and -inf < zf < inf):
                        continue
                    if z_chosen == z_chosen:
                        x = z_chosen / zf - 1.0
                        st[0], st[1], st[2] = (rho_off * st[0] + 1.0, rho_off * st[1] + x,
                                               rho_off * st[2] + x * x)
                    elif not used:
                        w = st[0]
                        mean = st[1] / w if w > 0.0 else 0.0
                        var = (max(st[2] / w - mean * mean, 0.0) if w >= OFFSET_MIN_WEIGHT
                               else cv_extra)
                        z = zf * (1.0 + mean)
                        used = True
                        if w < OFFSET_MIN_WEIGHT:
                            unlearned, fb_bias = True, own_bias
                        if additive:
                            r = (r or 0.0) + var * z * z
            value, std, m_std, e, gated, _ = load_update(z, dts[k], r, ok_k)
            # The filter takes the measurement noise as white; a road's dynamic
            # load is correlated from one revolution to the next (1-15 Hz against
            # 8-14 revolutions a second), and then the mean of n revolutions is
            # worth fewer. With lag-1 correlation φ of the innovations and gain K,
            # the variance of the smoothed value grows by (1 + a)/(1 - a), a =
            # φ(1 - K) (an exponential smoother of AR(1) noise).
            if ok_k and not gated and e == e:
                if e_prev == e_prev:
                    sxx = rho * sxx + e_prev * e_prev
                    sxy = rho * sxy + e * e_prev
                e_prev = e
            elif not ok_k:
                e_prev = nan
            if sxx > 0.0:  # min(max(sxy / sxx, 0.0), MAX_CORRELATION), written out
                phi = sxy / sxx
                phi = 0.0 if 0.0 > phi else phi
                phi = MAX_CORRELATION if MAX_CORRELATION < phi else phi
            else:
                phi = 0.0
            r_now = m_std**2
            var = std**2
            if r_now > 0.0:
                gain = var / r_now
                gain = 1.0 if 1.0 < gain else gain
            else:
                gain = 1.0
            a = phi * (1.0 - gain)
            inflate = (1.0 + a) / (1.0 - a)
            if ok_k and not gated and z == z:
                # what the filter took in from an unlearned fallback, and kept
                fb_share = (1.0 - gain) * fb_share + (gain if unlearned else 0.0)
            b = (1.0 - fb_share) * bias + fb_share * fb_bias if fb_share > 0.0 else bias
            if p_std > 0.0 and p_sens == p_sens:
                bp = p_sens * p_std
                v_std = sqrt(var * inflate + (b * value) ** 2 + (bp * value) ** 2)
            else:
                v_std = sqrt(var * inflate + (b * value) ** 2)
            if use_tread:
                known = value == value
                zt = ta[k] + tb[k] * value if known else nan
                tr_k = tr[k]
                rt = tr_k if tr_k == tr_k and tr_k > 0 else None
                # Nothing before the first measurement: a start value is not an estimate.
                t_value, t_std, _, _, _, _ = tread_update(
                    zt, dts[k], rt, ok_k and known and not gated and not used)
                if t_bias > 0.0:
                    t_std = sqrt(t_std * t_std + t_bias * t_bias)
                add((value, v_std, z, m_std, t_value, t_std, gated, used))
            else:
                add((value, v_std, z, m_std, nan, nan, gated, used))
        self._corr = [sxx, sxy, e_prev]
        self._fallback_bias = [fb_share, fb_bias]
        self._pressure_sensitivity = p_sens
        table = np.fromiter(chain.from_iterable(rows), dtype=np.float64,
                            count=8 * n).reshape(n, 8)
        cols = {name: table[:, j].copy() for j, name in enumerate(
            ("load", "load_std", "load_revolution", "load_revolution_std", "tread_depth",
             "tread_depth_std"))}
        refused = table[:, 6] != 0.0
        self.n_outliers += int(refused.sum())
        return {"columns": cols, "gated": refused, "fallback": table[:, 7] != 0.0}

    # -- state ---------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """JSON-ready state of the trackers."""
        return {
            "load": self.load_tracker.get_state(),
            "contact_length": self.contact_tracker.get_state(),
            "tread_depth": self.tread_tracker.get_state(),
            "last_time": None if math.isnan(self._last_time) else self._last_time,
            "n_outliers": self.n_outliers,
            "n_processed": self.n_processed,
            "n_no_pressure": self.n_no_pressure,
            "correlation": [None if x != x else x for x in self._corr],
            "fallback_offsets": {k: list(v) for k, v in self._offsets.items()},
            "fallback_bias": list(self._fallback_bias),
            "pressure_sensitivity": (None if math.isnan(self._pressure_sensitivity)
                                     else self._pressure_sensitivity),
        }

    def set_state(self, state: dict[str, Any]) -> ModelRunner:
        """Restore :meth:`get_state`."""
        self.load_tracker.set_state(state["load"])
        self.contact_tracker.set_state(state["contact_length"])
        self.tread_tracker.set_state(state["tread_depth"])
        last = state.get("last_time")
        self._last_time = math.nan if last is None else float(last)
        self.n_outliers = int(state.get("n_outliers", 0))
        self.n_processed = int(state.get("n_processed", 0))
        self.n_no_pressure = int(state.get("n_no_pressure", 0))
        corr = state.get("correlation") or [0.0, 0.0, None]
        self._corr = [math.nan if x is None else float(x) for x in corr]
        offsets = state.get("fallback_offsets") or {}
        self._offsets = {str(k): [float(x) for x in v] for k, v in offsets.items()}
        share, fb_bias = state.get("fallback_bias") or [0.0, 0.0]
        self._fallback_bias = [float(share), float(fb_bias)]
        sens = state.get("pressure_sensitivity")
        self._pressure_sensitivity = math.nan if sens is None else float(sens)
        return self
