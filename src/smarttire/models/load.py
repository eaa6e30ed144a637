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

Beyond the paper, two optional terms, each fitted only where the campaign
spans the variable and each measured to help (``benchmarks/accuracy.py``):

- ``speed_term``: ``+ pv2·speed²``. A tyre stiffens with speed (the belt's
  centrifugal tension), so at one load the deflection falls by a few per cent
  from 40 to 100 km/h. The speed is known on the vehicle, from the period.
- ``tread_term``: ``+ pt·tread_depth``. Table 3 calls the deflection's
  sensitivity to tread depth negligible, and it is small (about 2 % over
  2–8 mm) but not zero; the contact length's is large (15–20 %). The same
  polynomial with a tread term, fitted on the contact length, is the tread
  depth model: given the load (from the deflection), it inverts for the tread
  depth, which in turn corrects the deflection (:class:`TreadDepthModel`; the
  methods ``contact_length_tread`` and ``deflection_tread`` of
  :mod:`smarttire.estimators.paper`).

Units: load [N], pressure [kPa], the feature in its own SI unit [m].
"""

from __future__ import annotations

from typing import Any, ClassVar, Self

import numpy as np

from smarttire.errors import ModelFileError

__all__ = [
    "ContactLengthLoadModel",
    "DeflectionLoadModel",
    "PolynomialLoadModel",
    "TreadDepthModel",
    "fit_stats",
    "n_levels",
    "unidentified_terms",
]

TERMS = ("p00", "p10", "p01", "p11", "p02")
#: Optional terms (speed², tread depth), zero when absent from a model file.
OPTIONAL_TERMS = ("pv2", "pt")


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


#: Values closer than this count as one level when a campaign's levels are counted
#: (pressure [kPa], speed [m/s], tread depth [mm], load [N]).
LEVEL_TOLERANCE = {"pressure": 0.5, "speed": 0.05, "tread_depth": 0.05, "load": 1.0}


def n_levels(values: np.ndarray, tolerance: float) -> int:
    """How many distinct levels ``values`` hold, those within ``tolerance`` as one."""
    finite = np.sort(np.asarray(values, dtype=np.float64)[np.isfinite(values)])
    if finite.size == 0:
        return 0
    return int(1 + np.count_nonzero(np.diff(finite) > tolerance))


def unidentified_terms(load: np.ndarray, pressure: np.ndarray, speed: np.ndarray | None = None,
                       tread_depth: np.ndarray | None = None) -> dict[str, str]:
    """The terms of equation (1) a campaign cannot identify, and why.

    Parameters
    ----------
    load : array
        Campaign load [N].
    pressure : array
        Campaign pressure [kPa].
    speed : array, optional
        Speed [m/s], when the model has the speed² term.
    tread_depth : array, optional
        Tread depth [mm], when the model has the tread term.

    Returns
    -------
    dict of str to str
        ``p01``, ``p11``, ``p02`` at one pressure (the pressure terms);
        ``p02`` at two pressures (a square through two points is any
        square); ``p10`` (and ``p11``) at one load; ``pv2`` at one speed;
        ``pt`` at one tread depth.

    Examples
    --------
    >>> import numpy as np
    >>> L = np.array([4000.0, 5000.0, 6000.0])
    >>> sorted(unidentified_terms(L, np.full(3, 220.0)))
    ['p01', 'p02', 'p11']
    >>> unidentified_terms(L, np.array([200.0, 220.0, 240.0]))
    {}
    """
    out: dict[str, str] = {}
    n_p = n_levels(pressure, LEVEL_TOLERANCE["pressure"])
    if n_p <= 1:
        level = float(np.nanmean(pressure)) if np.isfinite(pressure).any() else float("nan")
        why = f"one pressure in the campaign ({level:.4g} kPa)"
        out.update({"p01": why, "p11": why, "p02": why})
    elif n_p == 2:
        out["p02"] = "two pressures in the campaign: the pressure² term needs three"
    if n_levels(load, LEVEL_TOLERANCE["load"]) <= 1:
        why = "one load in the campaign"
        out.update({"p10": why, "p11": out.get("p11", why)})
    if speed is not None and n_levels(speed, LEVEL_TOLERANCE["speed"]) <= 1:
        out["pv2"] = "one speed in the campaign"
    if tread_depth is not None and n_levels(tread_depth, LEVEL_TOLERANCE["tread_depth"]) <= 1:
        out["pt"] = "one tread depth in the campaign"
    return out


class PolynomialLoadModel:
    """Feature = p00 + p10·L + p01·P + p11·L·P + p02·P², fitted by least squares.

    Parameters
    ----------
    center_pressure : float
        Pressure subtracted before fitting [kPa], for conditioning only; the
        stored coefficients are those of equation (1) in the raw pressure.
    speed_term : bool
        Add ``pv2·speed²`` [feature unit per (m/s)²] to equation (1).

    Attributes
    ----------
    coef_ : dict of str to float
        ``p00 … p02`` of equation (1).
    stats_ : dict
        ``r2``, ``rmse`` [feature unit], ``n``.
    range_ : dict
        Campaign range seen: ``load`` and ``pressure`` [min, max].
    unidentified_ : dict of str to str
        The terms the campaign cannot identify (:func:`unidentified_terms`),
        left out of the fit (coefficient 0), and why; :meth:`notes` says so.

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

    def __init__(
        self, center_pressure: float = 220.0, speed_term: bool = False, tread_term: bool = False
    ) -> None:
        self.center_pressure = center_pressure
        self.speed_term = speed_term
        self.tread_term = tread_term

    def fit(
        self,
        load: Any,
        pressure: Any,
        feature: Any,
        speed: Any = None,
        tread_depth: Any = None,
    ) -> Self:
        """Least-squares fit on campaign revolutions (NaN rows are dropped).

        ``speed`` [m/s] and ``tread_depth`` [mm] are needed when the model has
        those terms.
        """
        load, pressure, feature = (
            np.asarray(a, dtype=np.float64) for a in (load, pressure, feature)
        )
        v = self._optional(self.speed_term, speed, "speed", load)
        t = self._optional(self.tread_term, tread_depth, "tread depth", load)
        ok = np.isfinite(load) & np.isfinite(pressure) & np.isfinite(feature)
        ok &= np.isfinite(v) & np.isfinite(t)
        if ok.sum() < 7:
            raise ValueError(
                f"{self.name}: need at least 7 finite revolutions to fit, got {int(ok.sum())}"
            )
        L, P, y, V, T = load[ok], pressure[ok], feature[ok], v[ok], t[ok]
        self.unidentified_ = unidentified_terms(L, P, V if self.speed_term else None,
                                                T if self.tread_term else None)
        if "p10" in self.unidentified_:
            raise ValueError(f"{self.name}: {self.unidentified_['p10']}: the load term "
                             "cannot be fitted")
        # Fit in scaled variables (kN, centred kPa, (10 m/s)², mm) for
        # conditioning, then map the coefficients back to raw units. A term
        # the campaign cannot identify (one pressure: p01, p11, p02) is left
        # out of the fit, its coefficient 0, and named in ``unidentified_``.
        c = self.center_pressure
        lk, pc = L / 1000.0, P - c
        names = ["p00", "p10", "p01", "p11", "p02"]
        columns = [np.ones_like(lk), lk, pc, lk * pc, pc**2]
        if self.speed_term:
            names.append("pv2")
            columns.append((V / 10.0) ** 2)
        if self.tread_term:
            names.append("pt")
            columns.append(T)
        keep = [i for i, n in enumerate(names) if n not in self.unidentified_]
        solved = np.linalg.lstsq(np.column_stack([columns[i] for i in keep]), y, rcond=None)[0]
        a = np.zeros(len(names))
        a[keep] = solved
        a00, a10, a01, a11, a02 = a[:5]
        extra = list(a[5:])
        # y = a00 + a10 L/1000 + a01 (P-c) + a11 (L/1000)(P-c) + a02 (P-c)^2 + ...
        self.coef_ = {
            "p00": float(a00 - a01 * c + a02 * c * c),
            "p10": float(a10 / 1000.0 - a11 * c / 1000.0),
            "p01": float(a01 - 2.0 * a02 * c),
            "p11": float(a11 / 1000.0),
            "p02": float(a02),
            "pv2": float(extra.pop(0) / 100.0) if self.speed_term else 0.0,
            "pt": float(extra.pop(0)) if self.tread_term else 0.0,
        }
        self.stats_ = fit_stats(y, self.predict(L, P, V, T))
        self.range_ = {
            "load": [float(L.min()), float(L.max())],
            "pressure": [float(P.min()), float(P.max())],
        }
        if self.speed_term:
            self.range_["speed"] = [float(V.min()), float(V.max())]
        if self.tread_term:
            self.range_["tread_depth"] = [float(T.min()), float(T.max())]
        return self

    def notes(self) -> list[str]:
        """One line per term the campaign could not identify (empty when all were)."""
        by_reason: dict[str, list[str]] = {}
        for term, why in getattr(self, "unidentified_", {}).items():
            by_reason.setdefault(why, []).append(term)
        return [f"{self.name}: {', '.join(terms)} not fitted ({why}; set to 0: the fit "
                "holds at the campaign's value only)" for why, terms in by_reason.items()]

    def _optional(self, used: bool, values: Any, what: str, like: np.ndarray) -> np.ndarray:
        if not used:
            return np.zeros_like(like)
        if values is None:
            raise ValueError(f"{self.name}: the {what} term needs the {what}")
        return np.asarray(values, dtype=np.float64)

    def _extra_part(self, speed: Any, tread_depth: Any) -> Any:
        """The optional terms' contribution: pv2·speed² + pt·tread_depth."""
        out: Any = 0.0
        for name, value, power, what in (
            ("pv2", speed, 2, "speed"),
            ("pt", tread_depth, 1, "tread depth"),
        ):
            coef = self.coef_.get(name, 0.0)
            if coef == 0.0:
                continue
            if value is None:
                raise ValueError(f"{self.name}: the model has a {what} term; give the {what}")
            out = out + coef * np.asarray(value, dtype=np.float64) ** power
        return out

    def _base(self, pressure: np.ndarray) -> np.ndarray:
        c = self.coef_
        return c["p00"] + c["p01"] * pressure + c["p02"] * pressure**2

    def predict(
        self, load: Any, pressure: Any, speed: Any = None, tread_depth: Any = None
    ) -> np.ndarray:
        """The feature at ``load`` [N] and ``pressure`` [kPa] (and ``speed``
        [m/s] and ``tread_depth`` [mm] where the model has those terms)."""
        L, P = np.asarray(load, dtype=np.float64), np.asarray(pressure, dtype=np.float64)
        return (
            self._base(P) + self.sensitivity(P) * L + self._extra_part(speed, tread_depth)
        )

    def invert(
        self, feature: Any, pressure: Any, speed: Any = None, tread_depth: Any = None
    ) -> np.ndarray:
        """Load [N] that gives ``feature`` at ``pressure`` [kPa] (equation 2's y)."""
        y, P = np.asarray(feature, dtype=np.float64), np.asarray(pressure, dtype=np.float64)
        y = y - self._extra_part(speed, tread_depth)
        return (y - self._base(P)) / self.sensitivity(P)

    def sensitivity(self, pressure: Any) -> np.ndarray:
        """d feature / d load at ``pressure`` [feature unit per N]."""
        return self.coef_["p10"] + self.coef_["p11"] * np.asarray(pressure, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of the fitted model."""
        return {
            "name": self.name,
            "feature": self.feature,
            "center_pressure": self.center_pressure,
            "speed_term": self.speed_term,
            "tread_term": self.tread_term,
            "coefficients": dict(self.coef_),
            "stats": dict(self.stats_),
            "range": dict(self.range_),
            "unidentified": dict(getattr(self, "unidentified_", {})),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Rebuild from :meth:`to_dict`; a missing or non-numeric field raises."""
        coef = _require(data, "coefficients", dict, cls.name)
        model = cls(
            center_pressure=float(data.get("center_pressure", 220.0)),
            speed_term=bool(data.get("speed_term", False)),
            tread_term=bool(data.get("tread_term", False)),
        )
        missing = [t for t in TERMS if t not in coef]
        if missing:
            raise ModelFileError(f"{cls.name}: missing coefficient(s) {', '.join(missing)}")
        model.coef_ = {t: _number(coef[t], f"{cls.name}.{t}") for t in TERMS}
        for t in OPTIONAL_TERMS:
            model.coef_[t] = _number(coef.get(t, 0.0), f"{cls.name}.{t}")
        model.stats_ = dict(data.get("stats", {}))
        model.range_ = dict(data.get("range", {}))
        unidentified = data.get("unidentified", {})
        if not isinstance(unidentified, dict):
            raise ModelFileError(f"{cls.name}: 'unidentified' is not an object")
        model.unidentified_ = {str(k): str(v) for k, v in unidentified.items()}
        return model


class DeflectionLoadModel(PolynomialLoadModel):
    """Equation (1) on the peak radial deflection [m]: the paper's load model."""

    feature = "radial_deflection"
    name = "deflection"


class ContactLengthLoadModel(PolynomialLoadModel):
    """Equation (1)'s form on the contact patch length [m] (US 7404317 family)."""

    feature = "contact_length"
    name = "contact_length"


class TreadDepthModel(PolynomialLoadModel):
    """The contact length [m] with a tread depth term, inverted for tread depth.

    Fitted like the others (with ``tread_term=True``); :meth:`invert_tread`
    gives the tread depth [mm] that explains a contact length at a known load,
    pressure and speed: what the contact length says that the deflection does
    not (Table 3: the two features depend on tread depth very differently).
    """

    feature = "contact_length"
    name = "tread_depth"

    def __init__(
        self, center_pressure: float = 220.0, speed_term: bool = False, tread_term: bool = True
    ) -> None:
        super().__init__(center_pressure, speed_term, tread_term)

    def invert_tread(
        self, feature: Any, load: Any, pressure: Any, speed: Any = None
    ) -> np.ndarray:
        """Tread depth [mm] giving ``feature`` at ``load`` [N], ``pressure`` [kPa]."""
        pt = self.coef_.get("pt", 0.0)
        if pt == 0.0:
            raise ValueError("tread_depth: the model has no tread depth term to invert")
        rest = self.predict(load, pressure, speed, tread_depth=0.0)
        return (np.asarray(feature, dtype=np.float64) - rest) / pt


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
