"""Multiple linear regression on named per-revolution features.

The slip angle model of Singh & Taheri, section 4.2: "a multiple linear
regression model was trained using both these signal features" — the peak
lateral deflection and the slope of the initial linear part of the lateral
profile. The same class serves the tread depth model (what the contact length
says that the deflection-based load does not).

A term is a column name of the per-revolution table or a product of names
joined by ``*`` (``"load*pressure"``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from smarttire.errors import MissingInputError, ModelFileError
from smarttire.models.load import fit_stats

__all__ = ["LinearModel"]


def _term_values(table: Any, term: str) -> np.ndarray:
    value: np.ndarray | None = None
    for name in term.split("*"):
        if name not in table:
            raise MissingInputError(f"the model needs {name!r}, which the data lacks")
        col = np.asarray(table[name], dtype=np.float64)
        value = col if value is None else value * col
    assert value is not None
    return value


class LinearModel:
    """``target = b0 + Σ bᵢ·termᵢ``, fitted by least squares.

    Parameters
    ----------
    target : str
        Name of the quantity estimated (e.g. ``"slip_angle"`` [deg]).
    terms : sequence of str
        Regressors: column names or products ``"a*b"``.

    Attributes
    ----------
    intercept_ : float
    coef_ : dict of str to float
        One coefficient per term, in the target's unit per term unit.
    stats_ : dict
        ``r2``, ``rmse``, ``n`` on the fitting data.
    range_ : dict
        [min, max] of the target in the fitting data.

    Examples
    --------
    >>> import numpy as np
    >>> t = {"a": np.arange(10.0), "b": np.arange(10.0) ** 2}
    >>> t["y"] = 1.0 + 2.0 * t["a"] - 0.5 * t["b"]
    >>> m = LinearModel("y", ["a", "b"]).fit(t)
    >>> round(m.coef_["a"], 9), round(m.coef_["b"], 9), round(m.intercept_, 9)
    (2.0, -0.5, 1.0)
    """

    def __init__(self, target: str, terms: Sequence[str]) -> None:
        self.target = target
        self.terms = list(terms)

    def design(self, table: Any) -> np.ndarray:
        """The regressor matrix (without the intercept column)."""
        return np.column_stack([_term_values(table, t) for t in self.terms])

    def fit(self, table: Any) -> LinearModel:
        """Fit on a table holding the terms and the target; NaN rows are dropped."""
        x = self.design(table)
        y = np.asarray(table[self.target], dtype=np.float64)
        ok = np.all(np.isfinite(x), axis=1) & np.isfinite(y)
        if ok.sum() < len(self.terms) + 2:
            raise ValueError(
                f"model of {self.target}: need at least {len(self.terms) + 2} finite "
                f"revolutions, got {int(ok.sum())}"
            )
        x, y = x[ok], y[ok]
        mean, scale = x.mean(axis=0), x.std(axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        z = (x - mean) / scale
        beta = np.linalg.lstsq(np.column_stack([np.ones(len(y)), z]), y, rcond=None)[0]
        coef = beta[1:] / scale
        self.coef_ = {t: float(c) for t, c in zip(self.terms, coef, strict=True)}
        self.intercept_ = float(beta[0] - np.dot(coef, mean))
        self.stats_ = fit_stats(y, self._predict_x(x))
        self.range_ = {self.target: [float(y.min()), float(y.max())]}
        return self

    def _predict_x(self, x: np.ndarray) -> np.ndarray:
        return self.intercept_ + x @ np.array([self.coef_[t] for t in self.terms])

    def predict(self, table: Any) -> np.ndarray:
        """The target for each row of ``table``."""
        return self._predict_x(self.design(table))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "target": self.target,
            "terms": list(self.terms),
            "intercept": self.intercept_,
            "coefficients": dict(self.coef_),
            "stats": dict(self.stats_),
            "range": dict(self.range_),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LinearModel:
        """Rebuild from :meth:`to_dict`, checking every field."""
        where = f"model of {data.get('target', '?')}" if isinstance(data, dict) else "model"
        try:
            model = cls(str(data["target"]), [str(t) for t in data["terms"]])
            coef = data["coefficients"]
            model.coef_ = {t: float(coef[t]) for t in model.terms}
            model.intercept_ = float(data["intercept"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"{where}: missing or invalid field {exc}") from None
        if not all(np.isfinite([model.intercept_, *model.coef_.values()])):
            raise ModelFileError(f"{where}: coefficients must be finite")
        model.stats_ = dict(data.get("stats", {}))
        model.range_ = dict(data.get("range", {}))
        return model
