"""Per-revolution estimation under a calibrated model, with explicit state.

:class:`RevolutionEstimator` turns rows of per-revolution features into rows
of the per-revolution table (DESIGN.md section 5): load by RLS from the
deflection (Singh & Taheri, equations 1–2), corrected by the tread depth the
contact length gives; the contact-length load for comparison; the slip angle
regression (section 4.2); the out-of-range flags. Its trackers are its state,
so the batch pipeline (all revolutions at once) and the streaming estimator
(a few at a time, across blocks) run this same code and get the same numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from smarttire.estimators.rls import LoadTracker, TreadAwareLoadEstimator
from smarttire.models.calibrated import CalibratedModel

__all__ = ["ESTIMATE_COLUMNS", "EXTRA_COLUMNS", "RevolutionEstimator"]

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
EXTRA_COLUMNS = ("contact_duration", "pressure", "load_revolution", "speed_from_period")


def _out_of_range(values: np.ndarray, rng: list[float] | None, margin: float) -> np.ndarray:
    if not rng:
        return np.zeros(values.size, dtype=bool)
    lo, hi = rng
    span = max(hi - lo, abs(hi) * 1e-3)
    with np.errstate(invalid="ignore"):
        return (values < lo - margin * span) | (values > hi + margin * span)


class RevolutionEstimator:
    """Features → estimates, revolution by revolution, under one model.

    Parameters
    ----------
    model : CalibratedModel

    Examples
    --------
    The batch pipeline is ``RevolutionEstimator(model).process(features)``
    over all revolutions; a stream calls :meth:`process` on each new batch of
    revolutions with the same object.
    """

    def __init__(self, model: CalibratedModel) -> None:
        self.model = model
        settings = model.estimator
        tread_range = model.campaign.get("range", {}).get("tread_depth")
        self.load_tracker = TreadAwareLoadEstimator(
            model.deflection,
            model.tread_depth,
            forgetting=settings.forgetting,
            tread_forgetting=settings.tread_forgetting,
            initial_tread=float(np.mean(tread_range)) if tread_range else None,
        )
        self.contact_tracker = LoadTracker(settings.forgetting)

    def reset(self) -> RevolutionEstimator:
        """Forget the trackers' history."""
        self.load_tracker.reset()
        self.contact_tracker.reset()
        return self

    def warnings(self, has_lateral: bool) -> list[str]:
        """What this model cannot give for data with or without a lateral channel."""
        model = self.model
        out = []
        if model.contact_length is None:
            out.append("the model has no contact length load model")
        if not has_lateral:
            out.append("no acc_lateral channel: slip_angle is not computed")
        elif model.slip_angle is None:
            out.append("the model has no slip angle model (campaign without slip angles)")
        if model.tread_depth is None:
            out.append("the model has no tread depth model (campaign at one tread depth)")
        return out

    def process(self, features: Any, has_lateral: bool = True) -> pd.DataFrame:
        """Estimates for the revolutions in ``features`` (in order), trackers updated.

        Returns the contract's columns then :data:`EXTRA_COLUMNS`; a column the
        model or the data cannot give is NaN.
        """
        return pd.DataFrame(self.process_columns(features, has_lateral))

    def process_columns(self, features: Any, has_lateral: bool = True) -> dict[str, Any]:
        """:meth:`process` on and to plain columns (a mapping of name to array).

        The streaming path uses this: a few revolutions at a time, where a
        DataFrame's overhead would cost more than the arithmetic.
        """
        model = self.model
        settings = model.estimator

        def column(name: str) -> np.ndarray:
            return np.asarray(features[name], dtype=np.float64)

        pressure = column("pressure")
        speed = column("speed")
        contact_length = column("contact_length")
        n = pressure.size
        tracked = self.load_tracker.run(column("radial_deflection"), contact_length,
                                        pressure, speed)
        pseudo = tracked["load_revolution"]
        nan = np.full(n, np.nan)
        # The features pass through; the estimates start as NaN (the feature
        # table also holds the labels' means under the estimates' names: they
        # must never leak into the estimates).
        passed = {"time", "period", "speed", "contact_length", "radial_deflection",
                  "lateral_deflection", "lateral_slope", "contact_duration", "pressure"}
        out: dict[str, Any] = {
            name: column(name) if name in passed and name in features else nan
            for name in (*ESTIMATE_COLUMNS, *EXTRA_COLUMNS)
            if name != "flags"
        }
        out["revolution"] = np.asarray(features["revolution"], dtype=np.int64)
        out["load_revolution"] = pseudo
        out["load"] = tracked["load"]
        out["load_std"] = tracked["load_std"]
        if model.rolling_circumference:
            out["speed_from_period"] = model.rolling_circumference / column("period")
        if model.contact_length is not None:
            cl_pseudo = model.contact_length.invert(contact_length, pressure, speed)
            out["load_contact_length"] = self.contact_tracker.track(cl_pseudo)[0]
        if has_lateral and model.slip_angle is not None and n:
            out["slip_angle"] = model.slip_angle.predict(features)
        out["tread_depth"] = tracked["tread_depth"] if model.tread_depth is not None else nan
        # Flags: inputs or estimates outside what the campaign saw.
        rng = model.campaign.get("range", {})
        margin = settings.range_margin
        outside = _out_of_range(pressure, rng.get("pressure"), margin)
        outside |= _out_of_range(pseudo, rng.get("load"), margin)
        if has_lateral and model.slip_angle is not None:
            outside |= _out_of_range(out["slip_angle"], rng.get("slip_angle"), margin)
        flags = [str(f) for f in features["flags"]]
        for k in np.flatnonzero(outside):
            flags[k] = "out_of_range" if not flags[k] else f"{flags[k]},out_of_range"
        out["flags"] = flags
        return {name: out[name] for name in (*ESTIMATE_COLUMNS, *EXTRA_COLUMNS)}

    def get_state(self) -> dict[str, Any]:
        """JSON-ready state of the trackers."""
        return {
            "load": self.load_tracker.get_state(),
            "contact_length": self.contact_tracker.get_state(),
        }

    def set_state(self, state: dict[str, Any]) -> RevolutionEstimator:
        """Restore :meth:`get_state`."""
        self.load_tracker.set_state(state["load"])
        self.contact_tracker.set_state(state["contact_length"])
        return self
