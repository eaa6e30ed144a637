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

    def process(self, features: pd.DataFrame, has_lateral: bool = True) -> pd.DataFrame:
        """Estimates for the revolutions in ``features`` (in order), trackers updated.

        Returns the contract's columns then :data:`EXTRA_COLUMNS`; a column the
        model or the data cannot give is NaN.
        """
        model = self.model
        settings = model.estimator
        n = len(features)
        pressure = features["pressure"].to_numpy(dtype=np.float64)
        speed = features["speed"].to_numpy(dtype=np.float64)
        contact_length = features["contact_length"].to_numpy(dtype=np.float64)
        tracked = self.load_tracker.run(
            features["radial_deflection"].to_numpy(dtype=np.float64),
            contact_length,
            pressure,
            speed,
        )
        pseudo = tracked["load_revolution"]
        out = features.copy()
        out["load_revolution"] = pseudo
        out["load"] = tracked["load"]
        out["load_std"] = tracked["load_std"]
        out["speed_from_period"] = (
            model.rolling_circumference / features["period"].to_numpy(dtype=np.float64)
            if model.rolling_circumference
            else np.full(n, np.nan)
        )
        if model.contact_length is not None:
            cl_pseudo = model.contact_length.invert(contact_length, pressure, speed)
            out["load_contact_length"] = self.contact_tracker.track(cl_pseudo)[0]
        else:
            out["load_contact_length"] = np.nan
        if has_lateral and model.slip_angle is not None and n:
            out["slip_angle"] = model.slip_angle.predict(features)
        else:
            out["slip_angle"] = np.nan
        out["tread_depth"] = tracked["tread_depth"] if model.tread_depth is not None else np.nan
        # Flags: inputs or estimates outside what the campaign saw.
        rng = model.campaign.get("range", {})
        margin = settings.range_margin
        outside = _out_of_range(pressure, rng.get("pressure"), margin)
        outside |= _out_of_range(pseudo, rng.get("load"), margin)
        if has_lateral and model.slip_angle is not None:
            slip = out["slip_angle"].to_numpy(dtype=np.float64)
            outside |= _out_of_range(slip, rng.get("slip_angle"), margin)
        flags = out["flags"].to_numpy(dtype=object)
        for k in np.flatnonzero(outside):
            flags[k] = "out_of_range" if not flags[k] else f"{flags[k]},out_of_range"
        out["flags"] = flags
        columns = [*ESTIMATE_COLUMNS, *EXTRA_COLUMNS]
        for name in columns:
            if name not in out:
                out[name] = np.nan
        return out[columns].reset_index(drop=True)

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
