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
  those times the pressure, the pressure, its square and speed², tracked by
  the same RLS as the other load methods;
- ``ridge_slip_angle``: the lateral acceleration around the patch, less its
  out-of-contact level, over ω².
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from smarttire.errors import DataError
from smarttire.estimators.base import Estimator, RevolutionData, TrackedLoadEstimator, register
from smarttire.estimators.rls import DEFAULT_FORGETTING
from smarttire.estimators.table1._windows import outside_level, region
from smarttire.estimators.table1.load_methods import P_REF, P_SCALE, _shape_rows

__all__ = ["RidgeLoad", "RidgeSlip"]

SOURCE = "baseline: scikit-learn RidgeCV (Pedregosa et al. 2011, JMLR 12:2825)"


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
class RidgeLoad(_Ridge, TrackedLoadEstimator):
    """Ridge regression of the load on the resampled revolution.

    Parameters
    ----------
    forgetting : float
        λ of the RLS that smooths the per-revolution load.
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    alphas : tuple of float
        Penalties RidgeCV chooses from (on standardised regressors).
    """

    name = "ridge_load"
    summary = "RidgeCV on the resampled radial + tangential revolution"
    source = SOURCE
    inputs = ("acc_radial", "acc_tangential", "pressure", "speed")

    def __init__(
        self,
        *,
        forgetting: float = DEFAULT_FORGETTING,
        region: float = 0.06,
        stride: int = 2,
        alphas: tuple[float, ...] = (1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0, 1000.0),
    ) -> None:
        self.forgetting = forgetting
        self.region = region
        self.stride = stride
        self.alphas = alphas

    def _design(self, data: RevolutionData) -> np.ndarray:
        w = _shape_rows(data, self.region, self.stride, tangential=True)
        p = ((data.column("pressure") - P_REF) / P_SCALE)[:, None]
        v2 = (data.column("speed")[:, None] / 10.0) ** 2
        return np.concatenate([w, w * p, p, p * p, v2], axis=1)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict_revolution(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))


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
        w = data.windows["acc_lateral"]
        w = (w - outside_level(w, data.settings)[:, None]) / data.column("omega")[:, None] ** 2
        return np.asarray(w[:, region(data.settings, self.region)][:, :: self.stride])

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        self._fit_ridge(self._design(data), y)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._apply(self._design(data))
