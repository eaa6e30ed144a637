"""One interface for every estimator, and a registry by name.

Singh & Taheri's Table 1 lists how others estimate load and slip angle from a
tyre accelerometer; smarttire implements each of them (:mod:`.table1`), puts
the paper's own estimators beside them (:mod:`.paper`), a learned baseline
and a fused regression (:mod:`.table1.learned`), all behind
:class:`Estimator`. The model file names which method fills each output
quantity; :mod:`smarttire.estimators.runner` runs them on the one front end
(:func:`smarttire.features.front_end`) and tracks what they measure with the
one tracker (:mod:`smarttire.estimators.tracking`).

The contract is scikit-learn's:

- ``__init__`` stores keyword arguments and nothing else; an unknown keyword
  is a ``TypeError``;
- ``fit(X, y) -> self`` on a campaign's revolutions; what is learned ends in
  an underscore;
- ``predict(X)`` gives this revolution's own measurement of the quantity,
  one value per revolution of ``X``, with no memory of other revolutions
  (tracking over revolutions is the runner's, the same for every method);
  ``predict_std(X)`` its standard deviation per revolution;
- a method whose measurement needs another tracked quantity (the tread depth
  for a wear-corrected load, the load for the tread depth) names it in
  :attr:`~Estimator.depends_on`; its measurement is affine in that quantity
  and :meth:`~Estimator.measure` gives the offset and slope, so the runner
  can feed it the tracked value revolution by revolution;
- ``to_dict()`` / :func:`from_dict` round-trip through JSON (no pickle);
- class attributes ``name``, ``quantity`` (a key of :data:`QUANTITIES`),
  ``inputs`` (the columns and windows it needs), ``source`` (paper, patent
  number, DOI), ``packet`` (True when its inputs are all in the sensor's
  32-byte packet, :mod:`smarttire.packet`).

``X`` is a :class:`~smarttire.features.RevolutionData`: the per-revolution
features plus each acceleration channel resampled on a fixed grid of angle
around the contact patch centre. A plain DataFrame is accepted where only
table columns are needed.

Registry::

    >>> from smarttire.estimators import base
    >>> "deflection_rls" in base.names("load")
    True
    >>> base.create("lateral_slope_erdogan2009").quantity
    'slip_angle'
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from smarttire.errors import DataError, MissingInputError, ModelFileError
from smarttire.features import RevolutionData, WindowSettings, is_dataframe

__all__ = [
    "CONTACT_DESIGNS",
    "QUANTITIES",
    "ContactOption",
    "Estimator",
    "Measurement",
    "NotFittedError",
    "RevolutionData",
    "WindowSettings",
    "as_data",
    "create",
    "from_dict",
    "get",
    "names",
    "parse_methods",
    "register",
]

#: What an estimator can estimate, with the unit of its output.
QUANTITIES = {"load": "N", "slip_angle": "deg", "tread_depth": "mm"}

#: How a method that reads the contact patch may take it (its option
#: ``contact``): as its fraction of the revolution, which the wheel's own timing
#: gives, or as its length, duration × the speed channel, which carries the
#: channel's scale error (the design of model files from before the option).
CONTACT_DESIGNS = ("fraction", "length")

#: Modules whose import registers the built-in estimators.
_BUILTIN_MODULES = (
    "smarttire.estimators.paper",
    "smarttire.estimators.table1.load_methods",
    "smarttire.estimators.table1.slip_methods",
    "smarttire.estimators.table1.learned",
)


class NotFittedError(DataError):
    """An estimator was asked to predict (or saved) before it was fitted."""


@dataclass(frozen=True)
class Measurement:
    """One method's measurement of each revolution.

    Attributes
    ----------
    value : ndarray
        Per revolution [unit of the quantity]; for a method with
        ``depends_on``, the value when that quantity is 0.
    slope : ndarray
        d value / d dependency per revolution (zeros without ``depends_on``):
        the measurement is ``value + slope · dependency``.
    std : ndarray
        Standard deviation of one revolution's measurement [unit] (the
        method's own, or its calibration residual; NaN when unknown).
    """

    value: np.ndarray
    slope: np.ndarray
    std: np.ndarray

    def at(self, dependency: Any) -> np.ndarray:
        """The measurement given the dependency's value(s)."""
        return np.asarray(self.value + self.slope * dependency, dtype=np.float64)


def as_data(X: Any) -> RevolutionData:
    """``X`` as :class:`RevolutionData` (a DataFrame becomes its columns)."""
    if isinstance(X, RevolutionData):
        return X
    if is_dataframe(X):
        return RevolutionData(X)
    raise TypeError(
        f"expected RevolutionData or a pandas DataFrame of revolutions, not {type(X).__name__}"
    )


def _json_ready(value: Any) -> Any:
    """Numpy arrays and scalars as lists and floats, recursively."""
    if isinstance(value, np.ndarray):
        return _json_ready(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Mapping):
        return {str(k): _json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_ready(v) for v in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


_HINTS = {
    "pressure": "a 'pressure' column or metadata constant [kPa]",
    "acc_lateral": "the lateral acceleration channel",
    "acc_radial_shoulder_left": "a radial sensor on the left shoulder; see "
    "smarttire.simulate.ShoulderSensors",
    "acc_radial_shoulder_right": "a radial sensor on the right shoulder; see "
    "smarttire.simulate.ShoulderSensors",
    "tread_depth": "a tread depth [mm] per revolution: labels over more than one depth "
    "to fit; on a drive, the tracked tread depth",
    "load": "load labels [N] to fit; on a drive, the tracked load",
    "speed": "a wheel speed channel, or the tyre's outer radius in the metadata",
    "contact_length": "the contact length, which needs the speed",
}


class Estimator:
    """Base of every estimator (see the module docstring for the contract).

    Subclasses set the class attributes, take their options as keyword-only
    arguments of ``__init__`` (stored under the same names), and implement
    :meth:`_fit`, :meth:`_predict`, :meth:`_fitted_state` and
    :meth:`_set_fitted_state`; :meth:`_predict_std` where the method has a
    per-revolution σ of its own.
    """

    #: Registry name.
    name: ClassVar[str] = ""
    #: A key of :data:`QUANTITIES`.
    quantity: ClassVar[str] = ""
    #: Columns of the table and windows of signal it needs.
    inputs: ClassVar[tuple[str, ...]] = ()
    #: A tracked quantity its measurement is affine in (None: none).
    depends_on: ClassVar[str | None] = None
    #: Where the method comes from: paper and section, patent number, DOI.
    source: ClassVar[str] = ""
    #: One line on what it does.
    summary: ClassVar[str] = ""
    #: True when every input is in the sensor's 32-byte packet.
    packet: ClassVar[bool] = False
    #: Fewest clean labelled revolutions it can be fitted on.
    min_revolutions: ClassVar[int] = 5

    # -- parameters (scikit-learn's get_params / set_params) --------------------
    @classmethod
    def _param_names(cls) -> list[str]:
        sig = inspect.signature(cls.__init__)
        return [p.name for p in sig.parameters.values()
                if p.name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD]

    def get_params(self) -> dict[str, Any]:
        """The constructor's keyword arguments, as given."""
        return {k: getattr(self, k) for k in self._param_names()}

    def set_params(self, **params: Any) -> Self:
        """Change constructor arguments; an unknown name raises ``TypeError``."""
        known = set(self._param_names())
        unknown = set(params) - known
        if unknown:
            raise TypeError(f"{self.name}: unknown option(s) {', '.join(sorted(unknown))}")
        for k, v in params.items():
            setattr(self, k, v)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    # -- inputs ------------------------------------------------------------------
    def required_inputs(self) -> tuple[str, ...]:
        """The inputs it needs with its current options (default: :attr:`inputs`)."""
        return self.inputs

    def check_inputs(self, data: RevolutionData, *, labels: bool = False) -> None:
        """Raise :class:`MissingInputError` naming every input ``data`` lacks.

        The dependency (:attr:`depends_on`) is checked only with ``labels``:
        on a drive the runner gives it.
        """
        needed = [n for n in self.required_inputs() if n != self.depends_on]
        if labels:
            needed.append(self.quantity)
            if self.depends_on:
                needed.append(self.depends_on)
        self._raise_missing([n for n in needed if not data.has(n)])

    def _raise_missing(self, missing: list[str]) -> None:
        if missing:
            what = ", ".join(repr(n) for n in missing)
            raise MissingInputError(
                f"method {self.name!r} needs {what}, which the data lacks"
                + (f" ({_HINTS[missing[0]]})" if missing[0] in _HINTS else "")
            )

    # -- fitting and predicting ---------------------------------------------------
    def fit(self, X: Any, y: Any = None) -> Self:
        """Calibrate on a campaign's revolutions.

        Parameters
        ----------
        X : RevolutionData or DataFrame
            The campaign (:func:`smarttire.features.front_end` per recording,
            joined).
        y : array_like, optional
            Truth per revolution [unit of the quantity]; default: the column
            named by :attr:`quantity`.

        Returns
        -------
        self

        Raises
        ------
        MissingInputError
            If ``X`` lacks an input (or the labels).
        DataError
            If too few clean revolutions remain, or the campaign does not
            span what the method needs (two loads, say).
        """
        data = as_data(X)
        self.check_inputs(data, labels=y is None)
        labels = data.column(self.quantity) if y is None else np.asarray(y, dtype=np.float64)
        if labels.shape != (len(data),):
            raise ValueError(f"{self.name}: y has shape {labels.shape}, X has {len(data)} rows")
        usable = data.clean() & np.isfinite(labels)
        if usable.sum() < self.min_revolutions:
            raise DataError(
                f"method {self.name!r}: {int(usable.sum())} clean labelled revolutions, "
                f"at least {self.min_revolutions} needed"
            )
        train = data.take(usable)
        self._fit(train, labels[usable])
        self.n_fit_ = int(usable.sum())
        resid = np.asarray(self._predict(train), dtype=np.float64) - labels[usable]
        resid = resid[np.isfinite(resid)]
        self.residual_std_ = float(np.sqrt(np.mean(resid**2))) if resid.size else float("nan")
        return self

    def predict(self, X: Any) -> np.ndarray:
        """This revolution's own measurement, per revolution of ``X`` [unit]
        (NaN where it cannot). A method with :attr:`depends_on` reads the
        dependency from the column of that name."""
        self._check_fitted()
        data = as_data(X)
        self.check_inputs(data)
        if self.depends_on is not None and not data.has(self.depends_on):
            raise MissingInputError(
                f"method {self.name!r} needs {self.depends_on!r} "
                f"({_HINTS.get(self.depends_on, 'a column')})"
            )
        return np.asarray(self._predict(data), dtype=np.float64)

    def predict_std(self, X: Any) -> np.ndarray:
        """Standard deviation of each revolution's measurement [unit]: the
        method's own where it has one, else its calibration residual."""
        self._check_fitted()
        data = as_data(X)
        return self._std_or_residual(self._predict_std(data), len(data))

    def _std_or_residual(self, own: np.ndarray | None, n: int) -> np.ndarray:
        if own is not None:
            return np.asarray(own, dtype=np.float64)
        return np.full(n, getattr(self, "residual_std_", np.nan))

    def measure(self, X: Any) -> Measurement:
        """The measurement as ``value + slope · dependency`` (see :class:`Measurement`).

        Exact for a measurement affine in the dependency: evaluated at the
        dependency 0 and 1.
        """
        self._check_fitted()
        data = as_data(X)
        self.check_inputs(data)
        return self._measure_checked(data)

    def _measure_given(self, data: RevolutionData, present: dict[str, bool]) -> Measurement:
        """:meth:`measure` of ``data`` where ``present`` holds ``data.has(name)``
        for the names asked so far, and takes those it asks (several methods
        measuring the same block check each input once)."""
        cls = type(self)
        if cls.measure is not Estimator.measure or cls.check_inputs is not Estimator.check_inputs:
            return self.measure(data)  # a subclass's own: as it says
        self._check_fitted()
        missing = []
        for name in self.required_inputs():
            if name != self.depends_on:
                known = present.get(name)
                if known is None:
                    known = present[name] = data.has(name)
                if not known:
                    missing.append(name)
        self._raise_missing(missing)
        return self._measure_checked(data)

    def _measure_checked(self, data: RevolutionData) -> Measurement:
        n = len(data)
        if self.depends_on is None:
            value, own = self._predict_with_std(data)
            value = np.asarray(value, dtype=np.float64)
            return Measurement(value, np.zeros_like(value), self._std_or_residual(own, n))
        std = self.predict_std(data)
        at0 = np.asarray(self._predict(data.with_columns(**{self.depends_on: np.zeros(n)})),
                         dtype=np.float64)
        at1 = np.asarray(self._predict(data.with_columns(**{self.depends_on: np.ones(n)})),
                         dtype=np.float64)
        return Measurement(at0, at1 - at0, std)

    def _check_fitted(self) -> None:
        if not hasattr(self, "n_fit_"):
            raise NotFittedError(f"method {self.name!r} is not fitted; call fit first")

    # -- to implement -------------------------------------------------------------
    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        raise NotImplementedError

    def _predict(self, data: RevolutionData) -> np.ndarray:
        raise NotImplementedError

    def _predict_std(self, data: RevolutionData) -> np.ndarray | None:
        return None

    def _predict_with_std(self, data: RevolutionData) -> tuple[np.ndarray, np.ndarray | None]:
        """:meth:`_predict` and :meth:`_predict_std` together (a method whose σ
        comes out of the same computation overrides it to do that once)."""
        return self._predict(data), self._predict_std(data)

    def _fitted_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        raise NotImplementedError

    # -- JSON ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: name, options, what was fitted."""
        self._check_fitted()
        return {
            "name": self.name,
            "quantity": self.quantity,
            "source": self.source,
            "params": _json_ready(self.get_params()),
            "fitted": _json_ready({**self._fitted_state(), "n_fit": self.n_fit_,
                                   "residual_std": getattr(self, "residual_std_", None)}),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Rebuild from :meth:`to_dict`; what is wrong raises :class:`ModelFileError`."""
        where = f"method {data.get('name', '?')!r}" if isinstance(data, Mapping) else "method"
        if not isinstance(data, Mapping) or not isinstance(data.get("fitted"), Mapping):
            raise ModelFileError(f"{where}: missing 'fitted'")
        if data.get("name") != cls.name:
            raise ModelFileError(f"{where}: is not a {cls.name!r} method")
        params = data.get("params", {})
        if not isinstance(params, Mapping):
            raise ModelFileError(f"{where}: 'params' must be an object")
        try:
            est = cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in params.items()})
        except TypeError as exc:
            raise ModelFileError(f"{where}: invalid 'params' ({exc})") from None
        fitted = dict(data["fitted"])
        try:
            est._set_fitted_state(fitted)
            est.n_fit_ = int(fitted["n_fit"])
            rs = fitted.get("residual_std")
            est.residual_std_ = float("nan") if rs is None else float(rs)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise ModelFileError(f"{where}: missing or invalid fitted field {exc}") from None
        return est


# -- registry --------------------------------------------------------------------

_REGISTRY: dict[str, type[Estimator]] = {}
_loaded = False


class ContactOption(Estimator):
    """An estimator with the option ``contact`` (:data:`CONTACT_DESIGNS`): how it
    takes the contact patch. A model file from before the option has the
    ``"length"`` design, which it keeps."""

    contact: str

    @staticmethod
    def _checked_contact(contact: str) -> str:
        if contact not in CONTACT_DESIGNS:
            raise ValueError(f"contact must be one of {', '.join(CONTACT_DESIGNS)}, "
                             f"not {contact!r}")
        return contact

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """As :meth:`Estimator.from_dict`; ``params`` without ``contact`` (a model
        file from before the option) have the length design."""
        params = data.get("params") if isinstance(data, Mapping) else None
        if isinstance(params, Mapping) and "contact" not in params:
            data = {**data, "params": {**params, "contact": "length"}}
        return super().from_dict(data)


def register(cls: type[Estimator]) -> type[Estimator]:
    """Class decorator: make ``cls`` available by its :attr:`~Estimator.name`."""
    if not cls.name or cls.quantity not in QUANTITIES:
        raise TypeError(f"{cls.__name__}: set 'name' and a 'quantity' of {list(QUANTITIES)}")
    if cls.name in _REGISTRY and _REGISTRY[cls.name] is not cls:
        raise ValueError(f"an estimator named {cls.name!r} is registered already")
    _REGISTRY[cls.name] = cls
    return cls


def _load_builtin() -> None:
    global _loaded
    if not _loaded:
        for module in _BUILTIN_MODULES:
            importlib.import_module(module)
        _loaded = True


def names(quantity: str | None = None) -> list[str]:
    """Registered estimator names (of one ``quantity``, if given), in order."""
    _load_builtin()
    return [n for n, c in _REGISTRY.items() if quantity is None or c.quantity == quantity]


def get(name: str) -> type[Estimator]:
    """The estimator class registered as ``name``.

    Raises
    ------
    KeyError
        For an unknown name; the message lists the known ones.
    """
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown method {name!r}; known: {', '.join(_REGISTRY)}") from None


def create(name: str, **params: Any) -> Estimator:
    """A new, unfitted estimator ``name`` with options ``params``."""
    return get(name)(**params)


def parse_methods(spec: str | Iterable[str], quantity: str | None = None) -> list[str]:
    """Method names from ``"a,b,c"`` or ``"all"`` (what ``--methods`` takes).

    Raises ``KeyError`` for an unknown name.
    """
    items = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    items = [s for s in items if s]
    if items == ["all"]:
        return names(quantity)
    for item in items:
        get(item)
    return items


def from_dict(data: Mapping[str, Any]) -> Estimator:
    """Any registered estimator from its :meth:`Estimator.to_dict`."""
    if not isinstance(data, Mapping) or not isinstance(data.get("name"), str):
        raise ModelFileError("a method must be a JSON object with a 'name'")
    try:
        cls = get(data["name"])
    except KeyError as exc:
        raise ModelFileError(str(exc.args[0])) from None
    return cls.from_dict(data)


