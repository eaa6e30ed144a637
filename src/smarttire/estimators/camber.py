"""Camber's share of a slip angle, learned from a rig campaign that tilts the wheel.

A cambered wheel pushes its contact patch sideways (camber thrust), and the
liner feels that much as it feels a slip angle: a method that reads the
lateral deflection sees a slip angle ``α + k·γ`` for a camber ``γ`` [deg].
A rig campaign at zero camber cannot tell ``k``; a vehicle drives with a
static camber of a degree or two, so the slip angle carries a bias of
``k·γ`` (for car tyres ``k`` is a few hundredths of a degree of slip per
degree of camber).

Flat-track rigs set camber as readily as load. When a campaign holds
conditions at more than one camber (the ``camber`` channel or metadata
constant of its recordings, spanning at least :data:`MIN_SPAN`):

1. the slip angle methods are fitted and cross-validated on the revolutions
   at zero camber only (:func:`hide_cambered_slip`), so camber does not
   masquerade as slip in their fit;
2. for each fitted slip angle method, ``k`` is the least-squares slope,
   through the origin, of its error on the cambered revolutions against
   their camber, with its standard error (:func:`fit_camber_terms`);
3. ``estimate`` subtracts ``k·γ`` where the recording gives its camber (a
   ``camber`` column, or a constant in the metadata: the alignment sheet's
   static camber), and widens ``slip_angle_std`` by ``σ_k·|γ|``
   (:func:`correction`).

Nothing here is a constant of a tyre: ``k`` is measured on the campaign, or
there is no correction (and ``estimate`` says so when a drive declares a
camber the model cannot correct).

>>> import numpy as np
>>> camber = np.array([0.0, 0.0, -2.0, 2.0, 2.0])
>>> slip = np.array([1.0, 0.0, -0.1, 0.1, np.nan])
>>> cambered_rows(camber).tolist()
[False, False, True, True, True]
>>> shift, var = correction({"per_degree": 0.05, "std": 0.01}, camber)
>>> np.round(shift, 3).tolist(), np.round(np.sqrt(var), 3).tolist()
([0.0, 0.0, -0.1, 0.1, 0.1], [0.0, 0.0, 0.02, 0.02, 0.02])
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from smarttire.errors import MissingInputError
from smarttire.estimators import base
from smarttire.features import RevolutionData

__all__ = ["MIN_SPAN", "TOLERANCE", "cambered_rows", "correction", "fit_camber_terms",
           "hide_cambered_slip", "varies"]

#: Camber span [deg] a campaign needs before a camber term is fitted.
MIN_SPAN = 0.5
#: |camber| [deg] up to which a revolution counts as at zero camber.
TOLERANCE = 0.05
#: Fewest cambered clean revolutions a term is fitted from.
MIN_REVOLUTIONS = 10


def cambered_rows(camber: np.ndarray) -> np.ndarray:
    """Revolutions whose camber is known and not zero (beyond :data:`TOLERANCE`)."""
    c = np.asarray(camber, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.isfinite(c) & (np.abs(c) > TOLERANCE)


def varies(data: RevolutionData) -> bool:
    """Whether ``data`` holds revolutions at cambers spanning :data:`MIN_SPAN` or more,
    zero included (the slip angle methods need revolutions at zero camber to fit)."""
    if not data.has("camber") or not data.has("slip_angle"):
        return False
    camber = data.column("camber")
    labelled = np.isfinite(camber) & np.isfinite(data.column("slip_angle"))
    tilted = cambered_rows(camber) & labelled
    return bool((labelled & ~tilted).any() and tilted.any()
                and np.ptp(camber[labelled]) >= MIN_SPAN)


def hide_cambered_slip(data: RevolutionData) -> RevolutionData:
    """``data`` with the slip angle label removed (NaN) on cambered revolutions.

    The slip angle methods fit and are scored on labelled revolutions only, so
    this keeps camber out of their fit; every other quantity keeps those
    revolutions. Returns ``data`` itself when the campaign does not vary camber.
    """
    if not varies(data):
        return data
    slip = data.column("slip_angle").copy()
    slip[cambered_rows(data.column("camber"))] = np.nan
    return data.with_columns(slip_angle=slip)


def fit_camber_terms(fitted: Mapping[str, base.Estimator],
                     data: RevolutionData) -> dict[str, dict[str, Any]]:
    """Camber's share of each fitted slip angle method's reading, from ``data``.

    Parameters
    ----------
    fitted : mapping of str to Estimator
        Fitted methods (those of other quantities are passed over).
    data : RevolutionData
        The whole campaign, cambered revolutions and their slip angle labels
        included.

    Returns
    -------
    dict
        Per slip angle method: ``per_degree`` (``k`` [deg of slip per deg of
        camber]), ``std`` (its standard error), ``range`` (the cambers seen
        [deg]) and ``n`` (revolutions). Empty when the campaign does not vary
        camber.
    """
    if not varies(data):
        return {}
    camber = data.column("camber")
    truth = data.column("slip_angle")
    rows = cambered_rows(camber) & data.clean() & np.isfinite(truth)
    if rows.sum() < MIN_REVOLUTIONS:
        return {}
    sub = data.take(rows)
    g, y = camber[rows], truth[rows]
    out: dict[str, dict[str, Any]] = {}
    for name, est in fitted.items():
        if est.quantity != "slip_angle":
            continue
        try:
            err = est.predict(sub) - y
        except (ValueError, MissingInputError):
            continue
        ok = np.isfinite(err)
        if ok.sum() < MIN_REVOLUTIONS:
            continue
        gg, ee = g[ok], err[ok]
        k = float(np.sum(gg * ee) / np.sum(gg * gg))
        resid = ee - k * gg
        dof = max(int(ok.sum()) - 1, 1)
        # Revolutions of one condition share their error: the standard error
        # counts conditions, not revolutions (a condition is one camber here).
        n_conditions = max(len(np.unique(np.round(gg, 2))), 1)
        std = float(np.sqrt(np.sum(resid**2) / dof / np.sum(gg * gg) * ok.sum()
                            / n_conditions))
        out[name] = {"per_degree": k, "std": std,
                     "range": [float(gg.min()), float(gg.max())], "n": int(ok.sum())}
    return out


def correction(term: Mapping[str, Any], camber: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camber's share ``k·γ`` of each revolution's slip angle reading [deg], and its
    variance ``(σ_k·γ)²`` [deg²]; zero where the camber is not known."""
    c = np.asarray(camber, dtype=np.float64)
    c = np.where(np.isfinite(c), c, 0.0)
    k, s = float(term["per_degree"]), float(term["std"])
    return k * c, (s * c) ** 2
