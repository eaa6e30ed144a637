"""Least squares on standardised regressors, with a JSON round trip."""

from __future__ import annotations

from typing import Any

import numpy as np

from smarttire.errors import DataError


class LinearFit:
    """``y = b0 + x·b``, fitted on standardised columns (optionally ridge).

    Attributes (after :meth:`fit`): ``mean``, ``scale``, ``coef`` (per raw
    column), ``intercept``, ``rmse`` (on the fitting data).
    """

    def __init__(self, ridge: float = 0.0) -> None:
        self.ridge = ridge

    def fit(self, x: np.ndarray, y: np.ndarray, where: str = "fit") -> LinearFit:
        """Fit on rows where ``x`` and ``y`` are finite."""
        x = np.atleast_2d(np.asarray(x, dtype=np.float64))
        y = np.asarray(y, dtype=np.float64)
        ok = np.isfinite(x).all(axis=1) & np.isfinite(y)
        if ok.sum() < x.shape[1] + 2:
            raise DataError(
                f"{where}: {int(ok.sum())} usable revolutions for {x.shape[1]} regressors"
            )
        x, y = x[ok], y[ok]
        self.mean = x.mean(axis=0)
        scale = x.std(axis=0)
        self.scale = np.where(scale > 0, scale, 1.0)
        z = (x - self.mean) / self.scale
        y0 = y.mean()
        if self.ridge > 0:
            a = z.T @ z + self.ridge * len(y) * np.eye(z.shape[1])
            beta = np.linalg.solve(a, z.T @ (y - y0))
        else:
            beta = np.linalg.lstsq(z, y - y0, rcond=None)[0]
        self.coef = beta / self.scale
        self.intercept = float(y0 - self.mean @ self.coef)
        self.rmse = float(np.sqrt(np.mean((self.predict(x) - y) ** 2)))
        return self

    def predict(self, x: np.ndarray) -> np.ndarray:
        """``b0 + x·b`` per row (NaN where a regressor is)."""
        return np.asarray(self.intercept + np.atleast_2d(x) @ self.coef, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {"ridge": self.ridge, "coef": self.coef.tolist(), "intercept": self.intercept,
                "mean": self.mean.tolist(), "scale": self.scale.tolist(), "rmse": self.rmse}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LinearFit:
        """From :meth:`to_dict` (missing keys raise ``KeyError``)."""
        fit = cls(float(data["ridge"]))
        fit.coef = np.asarray(data["coef"], dtype=np.float64)
        fit.intercept = float(data["intercept"])
        fit.mean = np.asarray(data["mean"], dtype=np.float64)
        fit.scale = np.asarray(data["scale"], dtype=np.float64)
        fit.rmse = float(data.get("rmse", np.nan))
        return fit
