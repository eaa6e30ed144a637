"""One interface for every load and slip angle estimator, and a registry by name.

Singh & Taheri's Table 1 lists how others estimate load and slip angle from a
tyre accelerometer; smarttire implements each of them (:mod:`.table1`), puts
the paper's own estimators beside them (:mod:`.paper`) and a learned baseline,
all behind :class:`Estimator`, so that :mod:`smarttire.compare` can calibrate
them on one campaign and run them on the same drives.

The contract is scikit-learn's (STYLE.md):

- ``__init__`` stores keyword arguments and nothing else; an unknown keyword
  is a ``TypeError``;
- ``fit(X, y) -> self`` on a campaign's revolutions; what is learned ends in
  an underscore;
- ``predict(X)`` gives one value per revolution of ``X``;
- recursive methods (``recursive = True``) track the quantity from revolution
  to revolution: ``predict(X)`` runs a fresh tracker over ``X`` (per recording
  when ``X`` holds several), ``partial_fit(X)`` advances the estimator's own
  tracker by the revolutions of ``X`` and leaves the latest value in
  ``current_``; feeding a drive in pieces gives what ``predict`` gives on the
  whole;
- ``to_dict()`` / :func:`from_dict` round-trip through JSON (no pickle);
- class attributes ``name``, ``quantity`` (``"load"`` [N] or ``"slip_angle"``
  [deg]), ``inputs`` (the columns and channels it needs), ``source`` (paper,
  patent number, DOI).

``X`` is a :class:`RevolutionData`: the per-revolution feature table of
:func:`smarttire.features.compute_features` plus, for the methods that read
the signal itself, each acceleration channel resampled on a fixed grid of
angle around the contact patch centre (:func:`revolution_data`). A plain
DataFrame is accepted where only table columns are needed.

Registry::

    >>> from smarttire.estimators import base
    >>> "deflection_rls" in base.names("load")
    True
    >>> base.create("lateral_slope_erdogan2009").quantity
    'slip_angle'
"""

from __future__ import annotations

import copy
import importlib
import inspect
import os
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np
import pandas as pd

from smarttire.errors import DataError, MissingInputError, ModelFileError
from smarttire.features import FeatureSettings, compute_features
from smarttire.recording import Recording
from smarttire.revolutions import segment_revolutions

__all__ = [
    "METHODS_FORMAT",
    "METHODS_VERSION",
    "QUANTITIES",
    "Estimator",
    "MethodSet",
    "NotFittedError",
    "RevolutionData",
    "TrackedLoadEstimator",
    "WindowSettings",
    "as_data",
    "create",
    "from_dict",
    "get",
    "names",
    "parse_methods",
    "register",
    "revolution_data",
]

#: What an estimator can estimate, with the unit of its output.
QUANTITIES = {"load": "N", "slip_angle": "deg"}
#: Acceleration channels that are resampled around the patch when present.
WINDOW_CHANNELS = (
    "acc_radial",
    "acc_tangential",
    "acc_lateral",
    "acc_radial_shoulder_left",
    "acc_radial_shoulder_right",
)
#: Flags that make a whole revolution unusable (its window is wrong).
_BAD_REVOLUTION = r"\b(?:gap|period|no_edges)\b"

METHODS_FORMAT = "smarttire-methods"
METHODS_VERSION = 1

#: Modules whose import registers the built-in estimators.
_BUILTIN_MODULES = (
    "smarttire.estimators.paper",
    "smarttire.estimators.table1.load_methods",
    "smarttire.estimators.table1.slip_methods",
    "smarttire.estimators.table1.learned",
)


class NotFittedError(DataError):
    """An estimator was asked to predict (or saved) before it was fitted."""


# -- the data ------------------------------------------------------------------


@dataclass(frozen=True)
class WindowSettings:
    """Where the signal is resampled around each contact patch.

    Attributes
    ----------
    n_points : int
        Points per revolution of the angle grid (the window's spacing is one
        revolution over ``n_points``).
    half_width : float
        Half-width of the window around the patch centre, as a fraction of
        the revolution (0.1: ±36°, about three patch lengths each side).
    """

    n_points: int = 1024
    half_width: float = 0.1

    @property
    def n_window(self) -> int:
        """Points in the window (the centre is point ``n_window // 2``)."""
        return 2 * round(self.half_width * self.n_points)

    def angle(self) -> np.ndarray:
        """Angle of each window point from the patch centre [rad]."""
        m = self.n_window
        return 2.0 * np.pi * (np.arange(m) - m // 2) / self.n_points

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> WindowSettings:
        """From :meth:`to_dict`; unknown keys raise ``ValueError``."""
        unknown = set(data) - {f.name for f in fields(cls)}
        if unknown:
            raise ValueError(f"unknown window settings: {', '.join(sorted(unknown))}")
        return cls(int(data.get("n_points", 1024)), float(data.get("half_width", 0.1)))


@dataclass
class RevolutionData:
    """Revolutions as the estimators see them: features and windows of signal.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per revolution: the columns of
        :func:`smarttire.features.compute_features` (``period`` [s], ``speed``
        [m/s], ``contact_length`` [m], ``radial_deflection`` [m], ``pressure``
        [kPa], the label means, ``flags``, ...), ``omega`` (2π/period
        [rad/s]) and, for a campaign, ``recording``.
    windows : dict of str to ndarray
        Per acceleration channel present (:data:`WINDOW_CHANNELS`), shape
        ``(n_revolutions, settings.n_window)``: the channel [m/s²] linearly
        interpolated on the angle grid centred on the patch centre. Rows of
        revolutions that are flagged (gap, period, no edges, or NaN or
        saturation on that axis) are NaN.
    settings : WindowSettings
    """

    table: pd.DataFrame
    windows: dict[str, np.ndarray] = field(default_factory=dict)
    settings: WindowSettings = field(default_factory=WindowSettings)

    def __len__(self) -> int:
        return len(self.table)

    @property
    def n_revolutions(self) -> int:
        """Number of revolutions."""
        return len(self.table)

    def has(self, name: str) -> bool:
        """True when ``name`` is a window, or a table column with a finite value
        (with no revolutions: when the window or column exists)."""
        if len(self.table) == 0:
            return name in self.windows or name in self.table
        if name in self.windows:
            return bool(np.isfinite(self.windows[name]).any())
        if name in self.table:
            try:
                values = self.table[name].to_numpy(dtype=np.float64)
            except (TypeError, ValueError):
                return True
            return bool(np.isfinite(values).any())
        return False

    def column(self, name: str) -> np.ndarray:
        """Table column ``name`` as floats (NaN where it is absent)."""
        if name not in self.table:
            return np.full(len(self.table), np.nan)
        return self.table[name].to_numpy(dtype=np.float64)

    def clean(self) -> np.ndarray:
        """True for revolutions without a gap, period or edge flag."""
        if "flags" not in self.table:
            return np.ones(len(self.table), dtype=bool)
        flags = self.table["flags"].astype(str)
        return ~flags.str.contains(_BAD_REVOLUTION, regex=True).to_numpy()

    def take(self, index: Any) -> RevolutionData:
        """The revolutions at ``index`` (a boolean mask or integer positions)."""
        idx = np.arange(len(self.table))[np.asarray(index)]
        return RevolutionData(
            self.table.iloc[idx].reset_index(drop=True),
            {k: v[idx] for k, v in self.windows.items()},
            self.settings,
        )

    def without(self, name: str) -> RevolutionData:
        """The same data with window or column ``name`` removed (for tests)."""
        return RevolutionData(
            self.table.drop(columns=[name], errors="ignore"),
            {k: v for k, v in self.windows.items() if k != name},
            self.settings,
        )

    def groups(self) -> Iterator[np.ndarray]:
        """Positions of each recording's revolutions, in order (one group
        when there is no ``recording`` column)."""
        if "recording" not in self.table or len(self.table) == 0:
            yield np.arange(len(self.table))
            return
        rec = self.table["recording"].to_numpy()
        starts = np.flatnonzero(np.r_[True, rec[1:] != rec[:-1]])
        stops = np.r_[starts[1:], rec.size]
        for lo, hi in zip(starts, stops, strict=True):
            yield np.arange(lo, hi)

    @classmethod
    def concat(cls, parts: Sequence[RevolutionData]) -> RevolutionData:
        """Join several recordings' data; ``recording`` numbers them from 0."""
        if not parts:
            return cls(pd.DataFrame())
        settings = parts[0].settings
        tables = []
        for i, part in enumerate(parts):
            if part.settings != settings:
                raise ValueError("RevolutionData of different window settings cannot be joined")
            tables.append(part.table.drop(columns=["recording"], errors="ignore")
                          .assign(recording=i))
        common = set.intersection(*(set(p.windows) for p in parts))
        windows = {k: np.concatenate([p.windows[k] for p in parts]) for k in sorted(common)}
        return cls(pd.concat(tables, ignore_index=True), windows, settings)


def revolution_data(
    recording: Recording,
    features: FeatureSettings | None = None,
    window: WindowSettings | None = None,
    rolling_circumference: float | None = None,
) -> RevolutionData:
    """Segment ``recording`` and give its features and signal windows.

    Parameters
    ----------
    recording : Recording
    features : FeatureSettings, optional
        Feature extraction settings (those of the model file, say).
    window : WindowSettings, optional
        The angle grid of the windows.
    rolling_circumference : float, optional
        Distance rolled per revolution [m], for speed from the period when the
        recording has no ``speed`` channel.

    Returns
    -------
    RevolutionData
    """
    from smarttire.features import AngleGrid

    features = features or FeatureSettings()
    window = window or WindowSettings()
    revs = segment_revolutions(
        recording.time, recording.acc_radial, recording.acc_tangential, recording.sample_rate
    )
    table = compute_features(recording, revs, features, rolling_circumference)
    with np.errstate(divide="ignore", invalid="ignore"):
        table["omega"] = 2.0 * np.pi / table["period"].to_numpy(dtype=np.float64)
    windows: dict[str, np.ndarray] = {}
    m = window.n_window
    if revs.n_revolutions:
        hw = m / (2.0 * window.n_points)
        # A grid of m points from centre - hw·T to centre + hw·T: AngleGrid on
        # revolutions whose start/stop are the window's ends.
        span = replace(
            revs, start=revs.centre - hw * revs.period, stop=revs.centre + hw * revs.period
        )
        grid = AngleGrid(recording.time, span, m)
        flags = table["flags"].astype(str)
        bad_rev = flags.str.contains(_BAD_REVOLUTION, regex=True).to_numpy()
        for name in WINDOW_CHANNELS:
            if name not in recording:
                continue
            values = grid.resample(recording[name])
            axis = name.removeprefix("acc_")
            bad = bad_rev | flags.str.contains(
                rf"\b(?:nan|saturation)_{axis}\b", regex=True
            ).to_numpy()
            bad |= ~np.isfinite(values).all(axis=1)
            values[bad] = np.nan
            windows[name] = values
    else:
        for name in WINDOW_CHANNELS:
            if name in recording:
                windows[name] = np.zeros((0, m))
    return RevolutionData(table, windows, window)


def as_data(X: Any) -> RevolutionData:
    """``X`` as :class:`RevolutionData` (a DataFrame becomes its table)."""
    if isinstance(X, RevolutionData):
        return X
    if isinstance(X, pd.DataFrame):
        return RevolutionData(X)
    raise TypeError(
        f"expected RevolutionData or a pandas DataFrame of revolutions, not {type(X).__name__}"
    )


# -- the interface ---------------------------------------------------------------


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


class Estimator:
    """Base of every estimator (see the module docstring for the contract).

    Subclasses set the class attributes, take their options as keyword-only
    arguments of ``__init__`` (stored under the same names), and implement
    :meth:`_fit`, :meth:`_predict`, :meth:`_fitted_state` and
    :meth:`_set_fitted_state`.
    """

    #: Registry name.
    name: ClassVar[str] = ""
    #: ``"load"`` [N] or ``"slip_angle"`` [deg].
    quantity: ClassVar[str] = ""
    #: Columns of the table and windows of signal it needs.
    inputs: ClassVar[tuple[str, ...]] = ()
    #: Where the method comes from: paper and section, patent number, DOI.
    source: ClassVar[str] = ""
    #: One line on what it does.
    summary: ClassVar[str] = ""
    #: True when it tracks its quantity over revolutions (``partial_fit``).
    recursive: ClassVar[bool] = False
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
        """Raise :class:`MissingInputError` naming every input ``data`` lacks."""
        needed = list(self.required_inputs())
        if labels:
            needed.append(self.quantity)
        missing = [n for n in needed if not data.has(n)]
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
            The campaign (:func:`revolution_data` per recording, joined).
        y : array_like, optional
            Truth per revolution [N or deg]; default: the table's column named
            by :attr:`quantity`.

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
        self._fit(data.take(usable), labels[usable])
        self.n_fit_ = int(usable.sum())
        return self

    def predict(self, X: Any, return_std: bool = False) -> Any:
        """Estimate per revolution of ``X`` [N or deg] (NaN where it cannot).

        With ``return_std`` (methods that give one), also the standard
        deviation per revolution (NaN where it has none).
        """
        self._check_fitted()
        data = as_data(X)
        self.check_inputs(data)
        if self.recursive:
            est = np.full(len(data), np.nan)
            std = np.full(len(data), np.nan)
            for idx in data.groups():
                part = data.take(idx)
                est[idx], std[idx], _ = self._track(part, self._initial_state(part))
        else:
            est = np.asarray(self._predict(data), dtype=np.float64)
            std = np.full(len(data), np.nan)
        return (est, std) if return_std else est

    def partial_fit(self, X: Any, y: Any = None) -> Self:
        """Advance the tracker by the revolutions of ``X`` (recursive methods).

        ``y`` is ignored: the tracked quantity is the unknown. The latest
        estimate is in ``current_`` (and ``current_std_``); :meth:`reset`
        starts over. A calibrated but unfitted-state estimator starts from
        :meth:`_initial_state`.
        """
        if not self.recursive:
            raise TypeError(f"method {self.name!r} is not recursive: use fit and predict")
        self._check_fitted()
        data = as_data(X)
        self.check_inputs(data)
        state = getattr(self, "state_", None)
        if state is None:
            state = self._initial_state(data)
        est, std, self.state_ = self._track(data, state)
        if len(est):
            self.current_ = float(est[-1])
            self.current_std_ = float(std[-1])
        return self

    def reset(self) -> Self:
        """Forget the tracker's state (recursive methods); the calibration stays."""
        for attr in ("state_", "current_", "current_std_"):
            if hasattr(self, attr):
                delattr(self, attr)
        return self

    def _check_fitted(self) -> None:
        if not hasattr(self, "n_fit_"):
            raise NotFittedError(f"method {self.name!r} is not fitted; call fit first")

    # -- to implement -------------------------------------------------------------
    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        raise NotImplementedError

    def _predict(self, data: RevolutionData) -> np.ndarray:
        raise NotImplementedError

    def _initial_state(self, data: RevolutionData) -> dict[str, Any]:
        raise NotImplementedError

    def _track(
        self, data: RevolutionData, state: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        raise NotImplementedError

    def _fitted_state(self) -> dict[str, Any]:
        raise NotImplementedError

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        raise NotImplementedError

    # -- JSON ------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: name, options, what was fitted, tracker state if any."""
        self._check_fitted()
        out: dict[str, Any] = {
            "name": self.name,
            "quantity": self.quantity,
            "source": self.source,
            "params": _json_ready(self.get_params()),
            "fitted": _json_ready({**self._fitted_state(), "n_fit": self.n_fit_}),
        }
        if getattr(self, "state_", None) is not None:
            out["state"] = _json_ready(self.state_)
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        """Rebuild from :meth:`to_dict`; what is wrong raises :class:`ModelFileError`."""
        where = f"method {data.get('name', '?')!r}" if isinstance(data, Mapping) else "method"
        if not isinstance(data, Mapping) or not isinstance(data.get("fitted"), Mapping):
            raise ModelFileError(f"{where}: missing 'fitted'")
        if data.get("name") != cls.name:
            raise ModelFileError(f"{where}: is not a {cls.name!r} method")
        try:
            est = cls(**dict(data.get("params", {})))
        except TypeError as exc:
            raise ModelFileError(f"{where}: invalid 'params' ({exc})") from None
        fitted = dict(data["fitted"])
        try:
            est._set_fitted_state(fitted)
            est.n_fit_ = int(fitted["n_fit"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(f"{where}: missing or invalid fitted field {exc}") from None
        if data.get("state") is not None:
            est.state_ = copy.deepcopy(dict(data["state"]))
        return est


_HINTS = {
    "pressure": "a 'pressure' column or metadata constant [kPa]",
    "acc_lateral": "the lateral acceleration channel",
    "acc_radial_shoulder_left": "a radial sensor on the left shoulder; see "
    "smarttire.simulate.ShoulderSensors",
    "acc_radial_shoulder_right": "a radial sensor on the right shoulder; see "
    "smarttire.simulate.ShoulderSensors",
    "tread_depth": "a tread depth [mm] per revolution: a column, a metadata constant, "
    "or another estimator's output",
    "speed": "a wheel speed channel, or the tyre's outer radius in the metadata",
    "contact_length": "the contact length, which needs the speed",
}


class TrackedLoadEstimator(Estimator):
    """A per-revolution load estimate smoothed by the paper's RLS (equation 2).

    Subclasses give the per-revolution ("pseudo") load by
    :meth:`_predict_revolution`; :class:`~smarttire.estimators.rls.LoadTracker`
    with forgetting factor ``forgetting`` tracks it, as the paper tracks its
    deflection-based load. Every load method of the comparison is smoothed by
    the same filter, so differences come from the feature, not the filter.
    """

    quantity = "load"
    recursive = True
    forgetting: float

    def _predict(self, data: RevolutionData) -> np.ndarray:
        raise NotImplementedError  # recursive: predict() uses _track

    def _predict_revolution(self, data: RevolutionData) -> np.ndarray:
        raise NotImplementedError

    def predict_revolution(self, X: Any) -> np.ndarray:
        """The per-revolution load before tracking [N] (NaN where it cannot)."""
        self._check_fitted()
        data = as_data(X)
        self.check_inputs(data)
        return self._predict_revolution(data)

    def _initial_state(self, data: RevolutionData) -> dict[str, Any]:
        from smarttire.estimators.rls import LoadTracker

        return LoadTracker(forgetting=self.forgetting).get_state()

    def _track(
        self, data: RevolutionData, state: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        from smarttire.estimators.rls import LoadTracker

        tracker = LoadTracker(forgetting=self.forgetting).set_state(state)
        est, std = tracker.track(self._predict_revolution(data))
        return est, std, tracker.get_state()


# -- registry --------------------------------------------------------------------

_REGISTRY: dict[str, type[Estimator]] = {}
_loaded = False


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


# -- a set of fitted methods and its file ---------------------------------------------


@dataclass
class MethodSet:
    """Fitted methods with the settings their data must be made with.

    Saved as its own JSON file (``format: smarttire-methods``) or, by
    :meth:`to_dict`, as the value of a ``"methods"`` key inside a model file.

    Attributes
    ----------
    estimators : dict of str to Estimator
        By name.
    features : FeatureSettings
    window : WindowSettings
    rolling_circumference : float or None
        [m], for speed from the period when a recording has no speed channel.
    skipped : dict of str to str
        Methods asked for that the campaign could not support, and why.
    """

    estimators: dict[str, Estimator] = field(default_factory=dict)
    features: FeatureSettings = field(default_factory=FeatureSettings)
    window: WindowSettings = field(default_factory=WindowSettings)
    rolling_circumference: float | None = None
    skipped: dict[str, str] = field(default_factory=dict)

    def data(self, recording: Recording) -> RevolutionData:
        """:func:`revolution_data` of ``recording`` with this set's settings."""
        return revolution_data(recording, self.features, self.window, self.rolling_circumference)

    def estimate(
        self, recording: Recording | RevolutionData, methods: Sequence[str] | None = None
    ) -> pd.DataFrame:
        """Per-revolution estimates of ``methods`` (default: all).

        Returns a table with ``revolution``, ``time`` [s], and per method a
        column named after it [N or deg] (plus ``NAME_std`` for methods that
        give a standard deviation). A method whose inputs the recording lacks
        raises :class:`MissingInputError`.
        """
        data = recording if isinstance(recording, RevolutionData) else self.data(recording)
        out = pd.DataFrame({"revolution": data.column("revolution"),
                            "time": data.column("time")})
        for name in methods or list(self.estimators):
            if name not in self.estimators:
                raise MissingInputError(
                    f"method {name!r} is not in the fitted set "
                    f"({', '.join(self.estimators) or 'none'})"
                    + (f": {self.skipped[name]}" if name in self.skipped else "")
                )
            est, std = self.estimators[name].predict(data, return_std=True)
            out[name] = est
            if np.isfinite(std).any():
                out[f"{name}_std"] = std
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "format": METHODS_FORMAT,
            "version": METHODS_VERSION,
            "settings": {"features": self.features.to_dict(), "window": self.window.to_dict()},
            "rolling_circumference": self.rolling_circumference,
            "methods": {n: e.to_dict() for n, e in self.estimators.items()},
            "skipped": dict(self.skipped),
        }

    @classmethod
    def from_dict(cls, data: Any) -> MethodSet:
        """Validate and rebuild from :meth:`to_dict`."""
        if not isinstance(data, Mapping) or data.get("format") != METHODS_FORMAT:
            raise ModelFileError(f"not a {METHODS_FORMAT!r} object")
        if data.get("version") != METHODS_VERSION:
            raise ModelFileError(
                f"'version' is {data.get('version')!r}; this smarttire reads {METHODS_VERSION}"
            )
        settings = data.get("settings", {}) or {}
        try:
            features = FeatureSettings.from_dict(dict(settings.get("features", {})))
            window = WindowSettings.from_dict(dict(settings.get("window", {})))
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"invalid 'settings': {exc}") from None
        methods = data.get("methods", {})
        if not isinstance(methods, Mapping):
            raise ModelFileError("'methods' must be an object")
        circ = data.get("rolling_circumference")
        return cls(
            {str(n): from_dict(m) for n, m in methods.items()},
            features,
            window,
            None if circ is None else float(circ),
            dict(data.get("skipped", {}) or {}),
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the set as JSON (to a temporary name, then renamed)."""
        from smarttire.io._files import write_json

        return write_json(Path(path), self.to_dict(), indent=1)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> MethodSet:
        """Read a file of :meth:`save`, or a model file holding a ``"methods"`` set."""
        from smarttire.io._files import read_json

        path = Path(path)
        data = read_json(path, "methods file")
        if isinstance(data, Mapping) and data.get("format") != METHODS_FORMAT:
            data = data.get("methods")
            if data is None:
                raise ModelFileError("the file holds no fitted methods", str(path))
        try:
            return cls.from_dict(data)
        except ModelFileError as exc:
            raise exc.with_source(str(path)) from None
