"""Load models: a feature as a polynomial in load and pressure, and its inversion.

Singh & Taheri, section 4.1, equation (1):

    feature = p00 + p10·load + p01·pressure + p11·load·pressure + p02·pressure²

"second-order in pressure and first-order in load". With the peak radial
deflection as the feature this is the paper's load model; with the contact
patch length it is the model of the US 7404317 family that the paper compares
against (5.3 % against 2.6 %). Being linear in load, it inverts in closed form:

    load = (feature − p00 − p01·pressure − p02·pressure²) / (p10 + p11·pressure)

(the paper's equation (2) prints the numerator's pressure terms with other
indices; this is the inversion of its equation (1)).

Units: load [N], pressure [kPa], the feature in its own SI unit [m].
"""

from __future__ import annotations

from typing import Any, ClassVar, Self

import numpy as np

from smarttire.errors import ModelFileError

__all__ = ["ContactLengthLoadModel", "DeflectionLoadModel", "PolynomialLoadModel", "fit_stats"]

TERMS = ("p00", "p10", "p01", "p11", "p02")


def fit_stats(y: np.ndarray, y_fit: np.ndarray) -> dict[str, float]:
    """R², RMSE and n of a fit."""
    resid = y - y_fit
    ss_res = float(np.sum(resid**2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return {
        "r2": 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan"),
        "rmse": float(np.sqrt(np.mean(resid**2))),
        "n": int(y.size),
    }


class PolynomialLoadModel:
    """Feature = p00 + p10·L + p01·P + p11·L·P + p02·P², fitted by least squares.

    Parameters
    ----------
    center_pressure : float
        Pressure subtracted before fitting [kPa], for conditioning only; the
        stored coefficients are those of equation (1) in the raw pressure.

    Attributes
    ----------
    coef_ : dict of str to float
        ``p00 … p02`` of equation (1).
    stats_ : dict
        ``r2``, ``rmse`` [feature unit], ``n``.
    range_ : dict
        Campaign range seen: ``load`` and ``pressure`` [min, max].

    Examples
    --------
    >>> import numpy as np
    >>> L = np.array([3600.0, 5000.0, 6700.0] * 3)
    >>> P = np.repeat([200.0, 220.0, 240.0], 3)
    >>> true = dict(p00=1e-3, p10=4e-6, p01=-2e-5, p11=-4e-9, p02=3e-8)
    >>> y = true["p00"] + true["p10"]*L + true["p01"]*P + true["p11"]*L*P + true["p02"]*P**2
    >>> m = DeflectionLoadModel().fit(L, P, y)
    >>> bool(np.allclose(m.invert(y, P), L))
    True
    """

    feature: ClassVar[str] = "feature"
    name: ClassVar[str] = "polynomial"

    def __init__(self, center_pressure: float = 220.0) -> None:
        self.center_pressure = center_pressure

    @staticmethod
    def _design(load: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        return np.column_stack(
            [np.ones_like(load), load, pressure, load * pressure, pressure**2]
        )

    def fit(self, load: Any, pressure: Any, feature: Any) -> Self:
        """Least-squares fit on campaign revolutions (NaN rows are dropped)."""
        load, pressure, feature = (
            np.asarray(a, dtype=np.float64) for a in (load, pressure, feature)
        )
        ok = np.isfinite(load) & np.isfinite(pressure) & np.isfinite(feature)
        if ok.sum() < 5:
            raise ValueError(
                f"{self.name}: need at least 5 finite revolutions to fit, got {int(ok.sum())}"
            )
        L, P, y = load[ok], pressure[ok], feature[ok]
        # Fit in scaled variables (kN, centred kPa) for conditioning, then map
        # the coefficients back to equation (1) in raw units.
        c = self.center_pressure
        lk, pc = L / 1000.0, P - c
        a = np.linalg.lstsq(self._design(lk, pc), y, rcond=None)[0]
        a00, a10, a01, a11, a02 = a
        # y = a00 + a10 L/1000 + a01 (P-c) + a11 (L/1000)(P-c) + a02 (P-c)^2
        self.coef_ = {
            "p00": float(a00 - a01 * c + a02 * c * c),
            "p10": float(a10 / 1000.0 - a11 * c / 1000.0),
            "p01": float(a01 - 2.0 * a02 * c),
            "p11": float(a11 / 1000.0),
            "p02": float(a02),
        }
        self.stats_ = fit_stats(y, self.predict(L, P))
        self.range_ = {
            "load": [float(L.min()), float(L.max())],
            "pressure": [float(P.min()), float(P.max())],
        }
        return self

    def predict(self, load: Any, pressure: Any) -> np.ndarray:
        """The feature at ``load`` [N] and ``pressure`` [kPa]."""
        c = self.coef_
        L, P = np.asarray(load, dtype=np.float64), np.asarray(pressure, dtype=np.float64)
        return c["p00"] + c["p10"] * L + c["p01"] * P + c["p11"] * L * P + c["p02"] * P**2

    def invert(self, feature: Any, pressure: Any) -> np.ndarray:
        """Load [N] that gives ``feature`` at ``pressure`` [kPa] (equation 2's y)."""
        c = self.coef_
        y, P = np.asarray(feature, dtype=np.float64), np.asarray(pressure, dtype=np.float64)
        return (y - c["p00"] - c["p01"] * P - c["p02"] * P**2) / (c["p10"] + c["p11"] * P)

    def sensitivity(self, pressure: Any) -> np.ndarray:
        """d feature / d load at ``pressure`` [feature unit per N]."""
        return self.coef_["p10"] + self.coef_["p11"] * np.asarray(pressure, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fitted model."""
        return {
            "name": self.name,
            "feature": self.feature,
            "center_pressure": self.center_pressure,
            "coefficients": dict(self.coef_),
            "stats": dict(self.stats_),
            "range": dict(self.range_),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Rebuild from :meth:`to_dict`; a missing or non-numeric field raises."""
        coef = _require(data, "coefficients", dict, cls.name)
        model = cls(center_pressure=float(data.get("center_pressure", 220.0)))
        missing = [t for t in TERMS if t not in coef]
        if missing:
            raise ModelFileError(f"{cls.name}: missing coefficient(s) {', '.join(missing)}")
        model.coef_ = {t: _number(coef[t], f"{cls.name}.{t}") for t in TERMS}
        model.stats_ = dict(data.get("stats", {}))
        model.range_ = dict(data.get("range", {}))
        return model


class DeflectionLoadModel(PolynomialLoadModel):
    """Equation (1) on the peak radial deflection [m]: the paper's load model."""

    feature = "radial_deflection"
    name = "deflection"


class ContactLengthLoadModel(PolynomialLoadModel):
    """Equation (1)'s form on the contact patch length [m] (US 7404317 family)."""

    feature = "contact_length"
    name = "contact_length"


def _require(data: dict[str, Any], key: str, kind: type, where: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise ModelFileError(f"{where}: missing {key!r}")
    if not isinstance(data[key], kind):
        raise ModelFileError(f"{where}: {key!r} must be a {kind.__name__}")
    return data[key]


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ModelFileError(f"{where} must be a finite number, not {value!r}")
    return float(value)
