"""What the report calls each estimate, and the unit of each number it shows.

The legends come from the model that ran, never from a fixed text: each
estimate column is named by the method that filled it (the model's choice, or
the override the runner was given, ``estimate --method``), that method's
source (:attr:`smarttire.estimators.base.Estimator.source`, shortened), and
the tracker the runner put it through (:class:`~smarttire.estimators.runner.
ModelRunner`: the multiple-model Kalman filter when the model's load settings
list ``process_noises``, else the single adaptive Kalman filter; the tread
depth always the single one; the slip angle is not tracked).

:func:`error_unit` gives the unit of each metric of an evaluation's summary,
:data:`COEFFICIENT_UNITS` those of equation (1)'s coefficients.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

__all__ = [
    "COEFFICIENT_UNITS",
    "PLAIN_LEGENDS",
    "error_unit",
    "estimate_legends",
    "estimate_methods",
    "method_source",
    "short_source",
    "tracker_name",
]

#: The unit of each coefficient of equation (1) on the peak radial deflection
#: [m]: load in N, pressure in kPa, speed in m/s, tread depth in mm.
COEFFICIENT_UNITS = {
    "p00": "m",
    "p10": "m/N",
    "p01": "m/kPa",
    "p11": "m/(N·kPa)",
    "p02": "m/kPa²",
    "pv2": "m/(m/s)²",
    "pt": "m/mm",
}

#: Units of the metrics that have one whatever the quantity: counts of
#: revolutions, and shares (fractions, no unit).
_METRIC_UNITS = {"convergence": "rev", "recovery": "rev", "n": "rev",
                 "coverage_1sigma": "–", "coverage_2sigma": "–"}
#: Units of a quantity's errors.
_QUANTITY_UNITS = {"slip_angle": "deg", "tread_depth": "mm", "speed_from_period": "m/s"}


def error_unit(quantity: str, metric: str) -> str:
    """The unit of ``metric`` of ``quantity`` in :attr:`smarttire.pipeline.
    Evaluation.summary`: ``rev`` for revolution counts, ``–`` for a share (the
    coverages), ``%`` for a load error (of the true load), else the quantity's
    own unit (deg, mm, m/s)."""
    if metric in _METRIC_UNITS:
        return _METRIC_UNITS[metric]
    if quantity.startswith("load"):
        return "%"
    return _QUANTITY_UNITS.get(quantity, "m/s")


def short_source(source: str) -> str:
    """A method's source for a legend: its first reference, without the
    details (DOI, section, parenthetical notes): ``Singh & Taheri 2019``."""
    first = source.split(";")[0]
    first = re.sub(r"\s*\([^)]*\)", "", first)
    return first.split(",")[0].strip()


def tracker_name(model: Any, quantity: str = "load") -> str:
    """The tracker the runner puts ``quantity`` through under ``model``."""
    if quantity == "slip_angle":
        return "per revolution"
    if quantity == "load":
        noises = getattr(model.tracking.load, "process_noises", ()) or ()
        if len(noises) >= 2:
            return f"multiple-model Kalman filter ({len(noises)} bandwidths)"
    return "adaptive Kalman filter"


def _method_text(model: Any, name: str) -> str:
    method = model.methods.get(name)
    source = short_source(getattr(method, "source", "") or "") if method is not None else ""
    return f"{name} ({source})" if source else name


#: The legends of a table drawn without its model: what each column is, naming no method.
PLAIN_LEGENDS = {
    "load": "load, tracked",
    "load_std": "load ± 2σ",
    "load_revolution": "load, each revolution's own",
    "load_contact_length": "load from the contact length, tracked",
    "slip_angle": "slip angle, per revolution",
    "tread_depth": "tread depth, tracked",
}


def estimate_methods(model: Any, chosen: Mapping[str, str] | None = None) -> dict[str, str]:
    """Output → the method that filled it under ``model`` (its choice, with
    ``chosen`` overriding it, as the runner takes them); outputs without a
    fitted method are left out."""
    if model is None:
        return {}
    names = {**model.chosen, **(chosen or {})}
    return {output: name for output, name in names.items() if name in model.methods}


def method_source(model: Any, name: str) -> str:
    """``name (short source)`` of a fitted method of ``model``."""
    return _method_text(model, name)


def estimate_legends(model: Any, chosen: Mapping[str, str] | None = None) -> dict[str, str]:
    """The legend of each estimate column of a per-revolution table under ``model``.

    Parameters
    ----------
    model : CalibratedModel
    chosen : mapping, optional
        Output → method that overrode the model's choice when the table was made
        (as :class:`~smarttire.estimators.runner.ModelRunner` takes it).

    Returns
    -------
    dict
        Column → legend (:data:`PLAIN_LEGENDS` with ``model`` None), for the
        columns the model fills: ``load`` (the
        chosen load method, its source and its tracker), ``load_revolution``
        (that method per revolution), ``load_std`` (its band),
        ``load_contact_length``, ``slip_angle``, ``tread_depth``; a column
        whose output has no method is left out.

    Examples
    --------
    >>> from smarttire import sample_data
    >>> model = sample_data.model()
    >>> estimate_legends(model)["load"].startswith(model.chosen["load"])
    True
    """
    if model is None:
        return dict(PLAIN_LEGENDS)
    names = estimate_methods(model, chosen)
    out: dict[str, str] = {}
    load = names.get("load")
    if load is not None:
        out["load"] = f"{_method_text(model, load)}, {tracker_name(model, 'load')}"
        out["load_std"] = f"{load} ± 2σ"
        out["load_revolution"] = f"{load}, each revolution's own"
    contact = names.get("load_contact_length")
    if contact is not None:
        out["load_contact_length"] = (f"{_method_text(model, contact)}, "
                                      f"{tracker_name(model, 'load')}")
    slip = names.get("slip_angle")
    if slip is not None:
        out["slip_angle"] = f"{_method_text(model, slip)}, {tracker_name(model, 'slip_angle')}"
    tread = names.get("tread_depth")
    if tread is not None:
        out["tread_depth"] = (f"{_method_text(model, tread)}, "
                              f"{tracker_name(model, 'tread_depth')}")
    return out
