"""The calibrated model and its file: the fitted methods, and which one fills each quantity.

Model file (JSON, ``"format": "smarttire-model"``, ``"version": 2``):

- ``settings``: the front end's ``features`` and ``window`` settings, and the
  ``tracking`` settings (one tracker per tracked quantity,
  :class:`~smarttire.estimators.tracking.TrackerSettings`);
- ``methods``: every fitted method by name (:meth:`Estimator.to_dict`:
  options, fitted coefficients, residual, ``n``);
- ``chosen``: the method that fills each output quantity (``load``,
  ``slip_angle``, ``tread_depth``, and ``load_contact_length``, the paper's
  contact-length comparison);
- ``selection``: each method's grouped cross-validated error on the
  campaign (mean and 95th percentile over held-out conditions) and whether
  it was chosen;
- ``skipped``: methods the campaign could not support, and why;
- ``campaign``: what the model saw (recordings, revolutions, ranges, tyre,
  sensor, sample rate); ``rolling_circumference`` [m];
- ``camber`` (optional): per slip angle method, camber's share of its
  reading, from a campaign with camber conditions.

Loading validates it against one schema (:mod:`smarttire.estimators.schema`:
types, finite numbers in stated ranges, no unknown key, each method's fitted
state, size and nesting) and says in one line which key is wrong and what is
allowed. No pickle: a model file may come from anywhere.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from smarttire.errors import ModelFileError
from smarttire.estimators import base, schema
from smarttire.estimators.base import Estimator
from smarttire.estimators.tracking import TrackerSettings
from smarttire.features import FeatureSettings, WindowSettings

__all__ = ["MODEL_FORMAT", "MODEL_VERSION", "OUTPUTS", "CalibratedModel", "TrackingSettings"]

MODEL_FORMAT = "smarttire-model"
MODEL_VERSION = 2
#: Output quantities a method fills, and the quantity of the method.
OUTPUTS = {
    "load": "load",
    "slip_angle": "slip_angle",
    "tread_depth": "tread_depth",
    "load_contact_length": "load",
}
#: The command that rebuilds a model file.
REBUILD = "smarttire calibrate CAMPAIGN -o MODEL.json"


@dataclass(frozen=True)
class TrackingSettings:
    """How each quantity is tracked over revolutions (stored in the model file).

    Attributes
    ----------
    load : TrackerSettings
        The quasi-static load's tracker [N]; ``load_contact_length`` uses the
        same settings.
    tread_depth : TrackerSettings
        The tread depth's tracker [mm], bounded to [0, new depth].
    initial_tread_depth : float or None
        Tread depth [mm] assumed before the first estimate (the middle of the
        campaign's range).
    load_bias : float
        Relative systematic error of the load method on held-out campaign
        conditions (cross-validated); added to the tracker's σ in quadrature,
        since a tracker cannot know its model's bias.
    tread_bias : float
        The same for the tread depth method [mm], absolute: the RMS over
        held-out recordings of the tracked tread depth's mean error; added
        to ``tread_depth_std`` in quadrature (0 in model files from before).
    range_margin : float
        Fraction by which an input or estimate may leave the campaign's range
        before the revolution is flagged ``out_of_range``.
    pressure_std : float
        Relative σ of the pressure channel the load is read with [-] (a
        TPMS's accuracy, say 0.04; 0, the default: taken as exact, as a rig's
        gauge is). A pressure read high is a stiffer tyre, and the load method
        reads the load high by its sensitivity to the pressure (about 0.8 of
        the pressure's error); that share, ``|∂ln F/∂ln p|·pressure_std``, is
        added to ``load_std`` in quadrature. Set at estimate time
        (``--pressure-accuracy``, :meth:`CalibratedModel.with_pressure_accuracy`).
    """

    load: TrackerSettings = field(default_factory=lambda: TrackerSettings(process_noise=1e4))
    tread_depth: TrackerSettings = field(
        default_factory=lambda: TrackerSettings(process_noise=1e-4, lower=0.0)
    )
    initial_tread_depth: float | None = None
    load_bias: float = 0.0
    range_margin: float = 0.05
    tread_bias: float = 0.0
    pressure_std: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "load": self.load.to_dict(),
            "tread_depth": self.tread_depth.to_dict(),
            "initial_tread_depth": self.initial_tread_depth,
            "load_bias": self.load_bias,
            "range_margin": self.range_margin,
            "tread_bias": self.tread_bias,
            "pressure_std": self.pressure_std,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrackingSettings:
        """From :meth:`to_dict`; unknown keys or bad values raise ``ValueError``."""
        if not isinstance(data, Mapping):
            raise ValueError("must be an object")
        unknown = set(data) - {"load", "tread_depth", "initial_tread_depth", "load_bias",
                               "range_margin", "tread_bias", "pressure_std"}
        if unknown:
            raise ValueError(f"unknown tracking settings: {', '.join(sorted(unknown))}")
        init = data.get("initial_tread_depth")
        return cls(
            load=TrackerSettings.from_dict(dict(data["load"])),
            tread_depth=TrackerSettings.from_dict(dict(data["tread_depth"])),
            initial_tread_depth=None if init is None else float(init),
            load_bias=float(data.get("load_bias", 0.0)),
            range_margin=float(data.get("range_margin", 0.05)),
            tread_bias=float(data.get("tread_bias", 0.0)),
            pressure_std=float(data.get("pressure_std", 0.0)),
        )


@dataclass
class CalibratedModel:
    """Everything ``estimate`` needs, fitted on a campaign by ``calibrate``.

    Attributes
    ----------
    methods : dict of str to Estimator
        Every fitted method, by name.
    chosen : dict of str to str
        Output quantity (:data:`OUTPUTS`) → the method that fills it.
    features : FeatureSettings
    window : WindowSettings
    tracking : TrackingSettings
    rolling_circumference : float or None
        Distance rolled per revolution [m], for speed from the period.
    campaign : dict
        What the model saw: recordings, revolutions, ranges, tyre, sensor.
    selection : dict
        Per method: ``quantity``, ``cv_error_mean``, ``cv_error_p95`` (load
        [%], slip angle [deg], tread depth [mm]), ``n_folds``, ``chosen``.
    skipped : dict of str to str
        Methods not fitted, and why.
    camber : dict of str to dict
        Per slip angle method, camber's share of its reading, measured on a
        campaign with camber conditions (:mod:`smarttire.estimators.camber`):
        ``per_degree`` [deg/deg], ``std``, ``range`` [deg], ``n``. Empty when
        the campaign did not vary camber.
    """

    methods: dict[str, Estimator] = field(default_factory=dict)
    chosen: dict[str, str] = field(default_factory=dict)
    features: FeatureSettings = field(default_factory=FeatureSettings)
    window: WindowSettings = field(default_factory=WindowSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    rolling_circumference: float | None = None
    campaign: dict[str, Any] = field(default_factory=dict)
    selection: dict[str, dict[str, Any]] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    camber: dict[str, dict[str, Any]] = field(default_factory=dict)

    # -- the chosen methods ------------------------------------------------------------
    def method(self, output: str) -> Estimator | None:
        """The method that fills ``output`` (None when the model has none)."""
        name = self.chosen.get(output)
        return self.methods.get(name) if name else None

    def _sub_model(self, name: str) -> Any:
        est = self.methods.get(name)
        return getattr(est, "model_", None) if est is not None else None

    @property
    def deflection(self) -> Any:
        """The paper's equation (1) on the deflection (``deflection_rls``), or None."""
        return self._sub_model("deflection_rls")

    @property
    def contact_length(self) -> Any:
        """Equation (1)'s form on the contact length (``contact_length_rls``), or None."""
        return self._sub_model("contact_length_rls")

    @property
    def slip_angle(self) -> Any:
        """The paper's slip angle regression (``lateral_mlr``), or None."""
        return self._sub_model("lateral_mlr")

    @property
    def tread_depth(self) -> Any:
        """The contact length's tread depth model (``contact_length_tread``), or None."""
        return self._sub_model("contact_length_tread")

    def expected_error(self, output: str) -> dict[str, Any] | None:
        """Cross-validated error of the method that fills ``output``, or None."""
        name = self.chosen.get(output)
        return self.selection.get(name) if name else None

    def with_pressure_accuracy(self, pressure_std: float) -> CalibratedModel:
        """This model (the same methods, not copied) with the pressure channel's
        relative σ set (:attr:`TrackingSettings.pressure_std`)."""
        if not (math.isfinite(pressure_std) and 0.0 <= pressure_std < 1.0):
            raise ValueError(f"pressure_std {pressure_std!r}: a relative σ in [0, 1)")
        return replace(self, tracking=replace(self.tracking, pressure_std=float(pressure_std)))

    # -- the file ----------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The model file's JSON object."""
        from smarttire import __version__

        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "smarttire_version": __version__,
            "settings": {
                "features": self.features.to_dict(),
                "window": self.window.to_dict(),
                "tracking": self.tracking.to_dict(),
            },
            "rolling_circumference": self.rolling_circumference,
            "chosen": dict(self.chosen),
            "methods": {n: e.to_dict() for n, e in self.methods.items()},
            "selection": base._json_ready(self.selection),
            "skipped": dict(self.skipped),
            "campaign": base._json_ready(self.campaign),
            "camber": base._json_ready(self.camber),
        }

    @classmethod
    def from_dict(cls, data: Any) -> CalibratedModel:
        """Validate and rebuild a model from its JSON object."""
        if not isinstance(data, dict):
            raise ModelFileError("a model file must hold a JSON object")
        if data.get("format") != MODEL_FORMAT:
            raise ModelFileError(
                f"'format' is {data.get('format')!r}, expected {MODEL_FORMAT!r} "
                "(is this a smarttire model file?)"
            )
        version = data.get("version")
        if version != MODEL_VERSION:
            raise ModelFileError(
                f"model file version {version!r}; this smarttire reads version "
                f"{MODEL_VERSION} (rebuild it: {REBUILD})"
            )
        schema.validate(data)  # the whole file, before any of it is used
        settings = data["settings"]
        try:
            features = FeatureSettings.from_dict(dict(settings.get("features", {})))
            window = WindowSettings.from_dict(dict(settings.get("window", {})))
            tracking = TrackingSettings.from_dict(settings.get("tracking", {}))
        except (TypeError, ValueError, KeyError) as exc:
            raise ModelFileError(f"invalid 'settings': {exc}") from None
        circ = data.get("rolling_circumference")
        if circ is not None and (isinstance(circ, bool) or not isinstance(circ, int | float)
                                 or not circ > 0 or circ == float("inf")):
            raise ModelFileError("'rolling_circumference' must be a positive number or null")
        methods_data = data.get("methods")
        if not isinstance(methods_data, dict) or not methods_data:
            raise ModelFileError("'methods' must be an object naming at least one method")
        methods = {str(n): base.from_dict(m) for n, m in methods_data.items()}
        chosen = data.get("chosen")
        if not isinstance(chosen, dict):
            raise ModelFileError("'chosen' must be an object")
        for output, name in chosen.items():
            if output not in OUTPUTS:
                raise ModelFileError(f"'chosen' names an unknown output {output!r}")
            if name not in methods:
                raise ModelFileError(f"'chosen.{output}' is {name!r}, which is not fitted")
            if methods[name].quantity != OUTPUTS[output]:
                raise ModelFileError(
                    f"'chosen.{output}' is {name!r}, a {methods[name].quantity} method"
                )
        for key in ("selection", "skipped", "campaign", "camber"):
            if not isinstance(data.get(key, {}), dict):
                raise ModelFileError(f"'{key}' must be an object")
        for name in data.get("camber", {}):
            if name not in methods or methods[name].quantity != "slip_angle":
                raise ModelFileError(f"'camber.{name}': not a fitted slip angle method")
        return cls(
            methods=methods,
            chosen={str(k): str(v) for k, v in chosen.items()},
            features=features,
            window=window,
            tracking=tracking,
            rolling_circumference=None if circ is None else float(circ),
            campaign=dict(data.get("campaign", {})),
            selection=dict(data.get("selection", {})),
            skipped={str(k): str(v) for k, v in dict(data.get("skipped", {})).items()},
            camber={str(k): dict(v) for k, v in dict(data.get("camber", {})).items()},
        )

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the model file (to a temporary name, then renamed)."""
        from smarttire.io._files import write_json

        return write_json(Path(path), self.to_dict())

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> CalibratedModel:
        """Read and validate a model file; errors name the file and the reason."""
        from smarttire.io._files import read_json

        path = Path(path)
        data = read_json(path, "model file")
        try:
            return cls.from_dict(data)
        except ModelFileError as exc:
            raise exc.with_source(str(path)) from None
