"""The calibrated model: every fitted sub-model, its settings, and its JSON file.

Model file contract (DESIGN.md section 5): JSON with the format name and
version, every fitted coefficient, the processing settings it was fitted with,
fit statistics (R², RMSE, n), and the range of the campaign it saw. Loading
validates it and says what is wrong. No pickle: a model file may come from
anywhere.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from smarttire import __version__
from smarttire.errors import ModelFileError
from smarttire.estimators.rls import DEFAULT_FORGETTING
from smarttire.features import FeatureSettings
from smarttire.models.linear import LinearModel
from smarttire.models.load import ContactLengthLoadModel, DeflectionLoadModel, TreadDepthModel

__all__ = ["MODEL_FORMAT", "MODEL_VERSION", "CalibratedModel", "EstimatorSettings"]

MODEL_FORMAT = "smarttire-model"
MODEL_VERSION = 1


@dataclass(frozen=True)
class EstimatorSettings:
    """Settings of the per-revolution trackers (stored in the model file).

    Attributes
    ----------
    forgetting : float
        RLS forgetting factor λ of the load trackers (both load models). The
        default, 0.2 (:data:`smarttire.estimators.rls.DEFAULT_FORGETTING`),
        comes from ``benchmarks/accuracy.py``: on the simulator each
        revolution's pseudo-measurement is within about 1 % of that
        revolution's load, while road roughness moves the load itself by about
        3 % from one revolution to the next, so heavy smoothing (λ → 1) lags
        the truth. Over three seeds the steady error is 0.55 % at λ = 0.2,
        0.69 % at 0.3 and 1.6 % at 0.8, and the longest recovery after a load
        step 0, 12 and 21 revolutions; with a sensor five or ten times noisier
        (1–2 g rms) 0.2 is still the best of 0.2–0.7. A noisier road or a
        sensor with more texture noise than the simulator's calls for a
        larger λ.
    tread_forgetting : float
        RLS forgetting factor of the tread depth tracker (wear is slow).
    range_margin : float
        Fraction by which an input or estimate may leave the campaign's range
        before the revolution is flagged ``out_of_range``.
    """

    forgetting: float = DEFAULT_FORGETTING
    tread_forgetting: float = 0.98
    range_margin: float = 0.05

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict."""
        return {
            "forgetting": self.forgetting,
            "tread_forgetting": self.tread_forgetting,
            "range_margin": self.range_margin,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EstimatorSettings:
        """From a dict; unknown keys raise ``ValueError``."""
        unknown = set(data) - {"forgetting", "tread_forgetting", "range_margin"}
        if unknown:
            raise ValueError(f"unknown estimator settings: {', '.join(sorted(unknown))}")
        return cls(**{k: float(v) for k, v in data.items()})


@dataclass
class CalibratedModel:
    """Everything ``estimate`` needs, fitted on a campaign by ``calibrate``.

    Attributes
    ----------
    deflection : DeflectionLoadModel
        Equation (1) on the peak radial deflection.
    contact_length : ContactLengthLoadModel or None
        Equation (1)'s form on the contact length (for comparison).
    slip_angle : LinearModel or None
        Slip angle [deg] from the lateral features (None without lateral data).
    tread_depth : TreadDepthModel or None
        The contact length with a tread depth term, inverted for tread depth
        [mm] given the load (None for a campaign at one tread depth).
    rolling_circumference : float or None
        Distance rolled per revolution [m], for speed from the period.
    features : FeatureSettings
    estimator : EstimatorSettings
    campaign : dict
        What the model saw: number of recordings and revolutions, ranges.
    methods : dict or None
        The Table 1 methods fitted on the same campaign
        (:meth:`smarttire.estimators.base.MethodSet.to_dict`), kept as they
        are under the file's ``methods`` key; None when none were asked for.
    """

    deflection: DeflectionLoadModel
    contact_length: ContactLengthLoadModel | None = None
    slip_angle: LinearModel | None = None
    tread_depth: TreadDepthModel | None = None
    rolling_circumference: float | None = None
    features: FeatureSettings = field(default_factory=FeatureSettings)
    estimator: EstimatorSettings = field(default_factory=EstimatorSettings)
    campaign: dict[str, Any] = field(default_factory=dict)
    methods: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The model file's JSON object."""
        return {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "smarttire_version": __version__,
            "settings": {
                "features": self.features.to_dict(),
                "estimator": self.estimator.to_dict(),
            },
            "rolling_circumference": self.rolling_circumference,
            "models": {
                "deflection": self.deflection.to_dict(),
                "contact_length": self.contact_length.to_dict() if self.contact_length else None,
                "slip_angle": self.slip_angle.to_dict() if self.slip_angle else None,
                "tread_depth": self.tread_depth.to_dict() if self.tread_depth else None,
            },
            "campaign": self.campaign,
            **({"methods": self.methods} if self.methods is not None else {}),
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
        if data.get("version") != MODEL_VERSION:
            raise ModelFileError(
                f"'version' is {data.get('version')!r}; this smarttire reads version "
                f"{MODEL_VERSION}"
            )
        models = data.get("models")
        if not isinstance(models, dict) or not isinstance(models.get("deflection"), dict):
            raise ModelFileError("missing 'models.deflection'")
        settings = data.get("settings", {})
        try:
            features = FeatureSettings.from_dict(dict(settings.get("features", {})))
            estimator = EstimatorSettings.from_dict(dict(settings.get("estimator", {})))
        except (TypeError, ValueError) as exc:
            raise ModelFileError(f"invalid 'settings': {exc}") from None
        circ = data.get("rolling_circumference")
        if circ is not None and (not isinstance(circ, int | float) or circ <= 0):
            raise ModelFileError("'rolling_circumference' must be a positive number or null")

        def optional(key: str, loader: Any) -> Any:
            value = models.get(key)
            if value is None:
                return None
            if not isinstance(value, dict):
                raise ModelFileError(f"'models.{key}' must be an object or null")
            return loader(value)

        return cls(
            deflection=DeflectionLoadModel.from_dict(models["deflection"]),
            contact_length=optional("contact_length", ContactLengthLoadModel.from_dict),
            slip_angle=optional("slip_angle", LinearModel.from_dict),
            tread_depth=optional("tread_depth", TreadDepthModel.from_dict),
            rolling_circumference=None if circ is None else float(circ),
            features=features,
            estimator=estimator,
            campaign=dict(data.get("campaign", {})),
            methods=data.get("methods") if isinstance(data.get("methods"), dict) else None,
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
