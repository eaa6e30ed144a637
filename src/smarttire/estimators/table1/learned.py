"""A learned baseline: ridge regression on the angle-resampled revolution.

Not in the paper's Table 1: a modern reference, to show where a learned model
stands against the physics-based ones on the same data. scikit-learn's
:class:`~sklearn.linear_model.RidgeCV` (after
:class:`~sklearn.preprocessing.StandardScaler`) picks the penalty by
leave-one-out cross-validation on the campaign; the fitted scaler and
coefficients are stored as plain numbers, so prediction and the JSON round
trip need no pickle.

- ``ridge_load``: the radial and tangential acceleration around the patch
  (scaled as in :class:`~smarttire.estimators.table1.load_methods.EKFShapeLoad`),
  those times the pressure, the pressure, its square and speed²;
- ``ridge_load_tangential``: the tangential acceleration around the patch
  alone, over ω², with the same pressure and speed terms: a load that needs
  no radial axis, for revolutions whose radial axis clipped or dropped out;
- ``ridge_slip_angle``: the lateral acceleration around the patch, less its
  out-of-contact level, over ω²;
- ``fused_load`` and ``fused_slip_angle``: the fused candidates, a ridge
  regression on the union of every method's per-revolution features (below).

Every one is a candidate of the calibration's cross-validation like any other
method, so it is chosen only where it wins on conditions it was not fitted on.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from smarttire.errors import DataError
from smarttire.estimators.base import ContactOption, Estimator, RevolutionData, register
from smarttire.estimators.table1._windows import outside_level, region
from smarttire.estimators.table1.load_methods import P_REF, P_SCALE, _shape_rows

__all__ = ["FusedLoad", "FusedSlip", "RidgeLoad", "RidgeLoadTangential", "RidgeSlip"]

SOURCE = "baseline: scikit-learn RidgeCV (Pedregosa et al. 2011, JMLR 12:2825)"


def _rows_over_omega2(data: RevolutionData, fraction: float, stride: int,
                      channel: str = "acc_lateral") -> np.ndarray:
    """``channel``'s acceleration around the patch, less its out-of-contact level,
    over ω² [m], every ``stride``-th point within ``fraction`` of a revolution."""
    w = data.windows[channel]
    w = (w - outside_level(w, data.settings)[:, None]) / data.column("omega")[:, None] ** 2
    return np.asarray(w[:, region(data.settings, fraction)][:, ::stride])


class _Ridge:
    """Mixin: RidgeCV on a design matrix, kept as numbers."""

    alphas: tuple[float, ...]
    name: ClassVar[str]

    def _fit_ridge(self, x: np.ndarray, y: np.ndarray) -> None:
        from sklearn.linear_model import RidgeCV
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        ok = np.isfinite(x).all(axis=1) & np.isfinite(y)
        if ok.sum() < 20:
            raise DataError(f"method {self.name!r}: needs 20 clean revolutions")
        pipe = make_pipeline(StandardScaler(), RidgeCV(alphas=np.asarray(self.alphas)))
        pipe.fit(x[ok], y[ok])
        scaler, ridge = pipe[0], pipe[1]
        scale = np.where(scaler.scale_ > 0, scaler.scale_, 1.0)
        self.mean_ = np.asarray(scaler.mean_, dtype=np.float64)
        self.coef_ = np.asarray(ridge.coef_, dtype=np.float64) / scale
        self.intercept_ = float(ridge.intercept_ - self.mean_ @ self.coef_)
        self.alpha_ = float(ridge.alpha_)

    def _apply(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.intercept_ + x @ self.coef_, dtype=np.float64)

    def _fitted_state(self) -> dict[str, Any]:
        return {"coef": self.coef_, "intercept": self.intercept_, "alpha": self.alpha_,
                "mean": self.mean_}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.coef_ = np.asarray(state["coef"], dtype=np.float64)
        self.intercept_ = float(state["intercept"])
        self.alpha_ = float(state["alpha"])
        self.mean_ = np.asarray(state["mean"], dtype=np.float64)


@register
class RidgeLoad(_Ridge, Estimator):
    """Ridge regression of the load on the resampled revolution.

    Parameters
    ----------
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    alphas : tuple of float
        Penalties RidgeCV chooses from (on standardised regressors).
    """

    name = "ridge_load"
    quantity = "load"
    summary = "RidgeCV on the resampled radial + tangential revolution"
    source = SOURCE
    inputs: ClassVar[tuple[str, ...]] = ("acc_radial", "acc_tangential", "pressure", "speed")

    def __init__(
        self,
        *,
        region: float = 0.06,
        stride: int = 2,
        alphas: tuple[float, ...] = (1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0),
    ) -> None:
        self.region = region
        self.stride = stride
        self.alphas = alphas

    def _window(self, data: RevolutionData) -> np.ndarray:
        return _shape_rows(data, self.region, self.stride, tangential=True)

    def _design(self, data: RevolutionData) -> np.ndarray:
        w = self._window(data)
        p = ((data.column("pressure") - P_REF) / P_SCALE)[:, None]
        v2 = (data.column("speed")[:, None] / 10.0) ** 2
        return np.concatenate([w, w * p, p, p * p, v2], axis=1)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))


@register
class RidgeLoadTangential(RidgeLoad):
    """Ridge regression of the load on the tangential acceleration around the patch.

    The tangential window less its out-of-contact level, over ω² [m], times
    the pressure too, with the pressure, its square and speed²: the patch's
    entry and exit as the tangential axis sees them. It reads no radial
    signal, so it still measures where the radial axis is saturated or lost
    (the runner's fallback, :class:`~smarttire.estimators.runner.ModelRunner`).

    Parameters
    ----------
    region, stride, alphas
        As :class:`RidgeLoad`.
    """

    name = "ridge_load_tangential"
    summary = "RidgeCV on the resampled tangential acceleration alone (no radial axis)"
    inputs = ("acc_tangential", "pressure", "speed")

    def _window(self, data: RevolutionData) -> np.ndarray:
        return _rows_over_omega2(data, self.region, self.stride, "acc_tangential")


@register
class RidgeSlip(_Ridge, Estimator):
    """Ridge regression of the slip angle on the resampled lateral acceleration.

    Parameters
    ----------
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    alphas : tuple of float
        Penalties RidgeCV chooses from.
    """

    name = "ridge_slip_angle"
    quantity = "slip_angle"
    summary = "RidgeCV on the resampled lateral revolution / ω²"
    source = SOURCE
    inputs = ("acc_lateral", "period")

    def __init__(
        self,
        *,
        region: float = 0.06,
        stride: int = 2,
        alphas: tuple[float, ...] = (1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0),
    ) -> None:
        self.region = region
        self.stride = stride
        self.alphas = alphas

    def _design(self, data: RevolutionData) -> np.ndarray:
        return _rows_over_omega2(data, self.region, self.stride)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))


#: Default penalties of the ridge regressions (on standardised regressors).
ALPHAS = (1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0)


@register
class FusedLoad(_Ridge, ContactOption):
    """Ridge regression of the load on the union of every method's features.

    The regressors: the peak radial deflection (equation (1)'s feature, also
    times the pressure), the contact patch as a fraction of the revolution
    (also times the pressure), the principal shape of the radial and tangential
    acceleration around the patch (scaled as in
    :class:`~smarttire.estimators.table1.load_methods.EKFShapeLoad`, every
    ``stride``-th point, which spans what the PCA scores span), the radial
    amplitude, the pressure, its square and speed². scikit-learn's
    :class:`~sklearn.linear_model.RidgeCV` picks the penalty by leave-one-out
    on the campaign; the calibration's grouped cross-validation then decides
    whether it beats the single-feature methods on held-out conditions.

    The patch enters as its fraction of the revolution, which the wheel's own
    timing gives, not as its length in metres (duration × the speed channel).
    On a rig the speed is the drum's, exact, and the length over the fraction
    is the rolling circumference, which shrinks with the load: a ridge fitted
    on both learns the load from the rolling radius. A vehicle's wheel-speed
    channel is off by a scale of its own (the nominal circumference it
    assumes: 1–3 % is common), and such a ridge then reads that scale as
    load, about one for one (0.9 % on a world whose channel reads 0.9 % low).
    ``contact="length"`` is the former design (the length and the length
    times the pressure, beside the duration and the fraction), kept so that
    model files written with it predict as they did.

    Parameters
    ----------
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point of the window.
    alphas : tuple of float
        Penalties RidgeCV chooses from.
    contact : {"fraction", "length"}
        How the contact patch enters (above).
    """

    name = "fused_load"
    quantity = "load"
    summary = "RidgeCV on the union of the features (deflection, contact, shape, pressure)"
    source = SOURCE
    inputs = ("radial_deflection", "contact_length", "acc_radial", "acc_tangential",
              "pressure", "speed")

    def __init__(self, *, region: float = 0.06, stride: int = 4,
                 alphas: tuple[float, ...] = ALPHAS, contact: str = "fraction") -> None:
        self.region = region
        self.stride = stride
        self.alphas = alphas
        self.contact = self._checked_contact(contact)

    def required_inputs(self) -> tuple[str, ...]:
        """The contact length only with ``contact="length"``: the fraction needs no
        speed channel."""
        if self.contact == "length":
            return self.inputs
        return tuple("contact_fraction" if n == "contact_length" else n for n in self.inputs)

    def _design(self, data: RevolutionData) -> np.ndarray:
        w = _shape_rows(data, self.region, self.stride, tangential=True)
        p = ((data.column("pressure") - P_REF) / P_SCALE)[:, None]
        v2 = (data.column("speed")[:, None] / 10.0) ** 2
        defl = data.column("radial_deflection")[:, None] * 1e3  # mm
        dur = data.column("contact_fraction")[:, None]
        if self.contact == "fraction":
            return np.concatenate([defl, defl * p, dur, dur * p, w, p, p * p, v2], axis=1)
        cl = data.column("contact_length")[:, None] * 1e3  # mm
        return np.concatenate([defl, defl * p, cl, cl * p, dur, w, p, p * p, v2], axis=1)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))


@register
class FusedSlip(_Ridge, Estimator):
    """Ridge regression of the slip angle on the union of the lateral features.

    The paper's two (peak lateral deflection, initial slope) and the lateral
    acceleration around the patch over ω² (as :class:`RidgeSlip`).

    Parameters
    ----------
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    alphas : tuple of float
        Penalties RidgeCV chooses from.
    """

    name = "fused_slip_angle"
    quantity = "slip_angle"
    summary = "RidgeCV on lateral deflection, slope and the lateral window / ω²"
    source = SOURCE
    inputs = ("lateral_deflection", "lateral_slope", "acc_lateral", "period")

    def __init__(self, *, region: float = 0.06, stride: int = 4,
                 alphas: tuple[float, ...] = ALPHAS) -> None:
        self.region = region
        self.stride = stride
        self.alphas = alphas

    def _design(self, data: RevolutionData) -> np.ndarray:
        w = _rows_over_omega2(data, self.region, self.stride)
        lat = data.column("lateral_deflection")[:, None] * 1e3
        slope = data.column("lateral_slope")[:, None]
        return np.concatenate([lat, slope, w], axis=1)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))
