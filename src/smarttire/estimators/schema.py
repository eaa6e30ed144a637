# mypy: disable-error-code="valid-type"
# (the constrained types are made by functions, integer(lo, hi), which pydantic reads)
"""The model file's schema: one place that says what a valid model file holds.

A model file may come from anywhere, so it is validated as untrusted input
before any of it is used (pydantic v2, strict: ``"512"`` is not a number and
``"false"`` is not a boolean). Every key is known (an unknown one is an
error), every number is finite and inside a stated range, and each
registered method's ``params`` and ``fitted`` state have their own shape
(:data:`FITTED`, :data:`PARAMS`). The file's size and nesting are checked
before it is parsed (:data:`MAX_BYTES`, :data:`MAX_DEPTH`, in
:func:`smarttire.io._files.read_json`).

Any violation is one line naming the key path and what is allowed::

    >>> from smarttire.errors import ModelFileError
    >>> try:
    ...     validate({"format": "smarttire-model", "version": 2,
    ...               "settings": {"features": {"n_drop": 99}}})
    ... except ModelFileError as exc:
    ...     print(exc)
    settings.features.n_drop must be an integer from 0 to 8, not 99 (and 3 more problems)

Ranges
------
The feature, window and tracker settings' ranges are :mod:`smarttire.ranges`',
which the settings classes check with too (one table, one message; a file's
numbers are at most :data:`BOUND` besides):

- ``settings.features``: ``n_points`` 64–65536, ``n_drop`` 0–8, ``slope_fraction``
  and ``period_tolerance`` in (0, 1];
- ``settings.window``: ``n_points`` 64–65536, ``half_width`` in (0, 0.5];
- ``settings.tracking``: each tracker's noises ≥ 0 and at most :data:`BOUND`,
  ``noise_forgetting`` in (0, 1], ``gate`` and ``step_threshold`` > 0 (null:
  none), ``lower`` ≤ ``upper``; ``range_margin`` in [0, 10], ``load_bias`` in [0, 1];
- every fitted coefficient, mean, scale and range: a finite number of
  magnitude at most :data:`BOUND` (10¹²), a million times the largest scale a
  quantity has in the file's SI units (a load of order 10⁶ N, a feature scale
  of order 10⁵); a coefficient of 10³⁰⁸, which turns every load into NaN, is
  refused.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    TypeAdapter,
    ValidationError,
    WrapValidator,
    model_validator,
)
from pydantic_core import PydanticCustomError

from smarttire.errors import ModelFileError
from smarttire.estimators import base
from smarttire.features import FeatureSettings, WindowSettings
from smarttire.ranges import FEATURE_LIMITS, TRACKER_LIMITS, WINDOW_LIMITS, Limits, shown

__all__ = ["BOUND", "FITTED", "MAX_BYTES", "MAX_DEPTH", "PARAMS", "validate"]

#: Largest magnitude of any number in a model file.
BOUND = 1e12
#: Largest model file read [bytes].
MAX_BYTES = 10 * 1024 * 1024
#: Deepest nesting of objects and arrays in a model file.
MAX_DEPTH = 32
#: Longest text value, and most items in one array.
MAX_TEXT = 10_000
MAX_ITEMS = 1_000_000


#: A value as a message shows it (the settings classes' messages show it so too).
_short = shown


def _allowed(text: str) -> WrapValidator:
    """Replace pydantic's message by one naming the allowed values."""

    def wrap(value: Any, handler: Callable[[Any], Any]) -> Any:
        try:
            return handler(value)
        except ValidationError:
            raise PydanticCustomError(
                "allowed", "must be {allowed}, not {value}",
                {"allowed": text, "value": _short(value)},
            ) from None

    return WrapValidator(wrap)


def limited(limits: Limits) -> Any:
    """The field of a value within ``limits`` (:mod:`smarttire.ranges`), whose
    message says what :attr:`Limits.text <smarttire.ranges.Limits.text>` says."""
    lo, hi = limits.lo, limits.hi
    if limits.integer:
        return Annotated[int, Field(strict=True, ge=int(lo), le=int(hi)), _allowed(limits.text)]
    field = (Field(strict=True, allow_inf_nan=False, gt=lo, le=hi) if limits.open_lo
             else Field(strict=True, allow_inf_nan=False, ge=lo, le=hi))
    return Annotated[float, field, _allowed(limits.text)]


def integer(lo: int, hi: int) -> Any:
    """An integer (not a boolean, not text) from ``lo`` to ``hi``."""
    return limited(Limits(lo, hi, integer=True))


def number(lo: float, hi: float, *, open_lo: bool = False) -> Any:
    """A finite number in [lo, hi] (or (lo, hi] with ``open_lo``)."""
    return limited(Limits(lo, hi, open_lo=open_lo))


Coefficient = number(-BOUND, BOUND)
Positive = number(0.0, BOUND, open_lo=True)
NonNegative = number(0.0, BOUND)
Text = Annotated[str, Field(max_length=MAX_TEXT)]
Vector = Annotated[list[Coefficient], Field(max_length=MAX_ITEMS)]
Matrix = Annotated[list[Vector], Field(max_length=MAX_ITEMS)]
Count = integer(0, 10**12)
Scalar = Coefficient | bool | Text | None


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


def _ordered(lo_hi: list[float]) -> list[float]:
    if lo_hi[0] > lo_hi[1]:
        raise PydanticCustomError("allowed", "must be [low, high] with low <= high")
    return lo_hi


Range = Annotated[list[Coefficient], Field(min_length=2, max_length=2),
                  _allowed("[low, high], two finite numbers"), AfterValidator(_ordered)]
Ranges = dict[Text, Range]


# -- settings --------------------------------------------------------------------------


# The ranges are smarttire.ranges', which the settings classes check with too; the
# defaults are the settings classes' own.


class FeaturesSchema(_Strict):
    n_points: limited(FEATURE_LIMITS["n_points"]) = FeatureSettings.n_points
    n_drop: limited(FEATURE_LIMITS["n_drop"]) = FeatureSettings.n_drop
    slope_fraction: limited(FEATURE_LIMITS["slope_fraction"]) = FeatureSettings.slope_fraction
    period_tolerance: limited(FEATURE_LIMITS["period_tolerance"]) = (
        FeatureSettings.period_tolerance)
    anti_alias: limited(FEATURE_LIMITS["anti_alias"]) = 0  # files from before: interpolated


class WindowSchema(_Strict):
    n_points: limited(WINDOW_LIMITS["n_points"]) = WindowSettings.n_points
    half_width: limited(WINDOW_LIMITS["half_width"]) = WindowSettings.half_width


def _tracker(name: str) -> Any:
    """The field of a tracker setting: its range (:data:`smarttire.ranges.TRACKER_LIMITS`),
    at most :data:`BOUND`, as every number in the file (null stands for inf)."""
    return limited(TRACKER_LIMITS[name].bounded(BOUND))


class TrackerSchema(_Strict):
    process_noise: _tracker("process_noise")
    rate: bool = False
    measurement_noise: _tracker("measurement_noise") | None = None
    noise_weight: _tracker("noise_weight") = 20.0
    noise_forgetting: _tracker("noise_forgetting") = 0.99
    gate: _tracker("gate") | None = 4.0
    step_threshold: _tracker("step_threshold") | None = 5.0
    step_drift: _tracker("step_drift") = 0.5
    lower: Coefficient | None = None
    upper: Coefficient | None = None
    initial_std: _tracker("initial_std") | None = None
    # The multiple-model tracker's random walks [unit²/s]: none, or 2 to 16.
    process_noises: Annotated[list[Positive], Field(max_length=16),
                              _allowed("a list of 0 or 2 to 16 numbers > 0")] = []
    switch_rate: _tracker("switch_rate") = 0.2

    @model_validator(mode="after")
    def _bounds(self) -> TrackerSchema:
        if len(self.process_noises) == 1:
            raise ValueError("process_noises must hold 0 or 2 to 16 numbers, not 1")
        if self.lower is not None and self.upper is not None and self.lower > self.upper:
            raise ValueError(f"lower ({self.lower:g}) must not exceed upper ({self.upper:g})")
        return self


class TrackingSchema(_Strict):
    load: TrackerSchema
    tread_depth: TrackerSchema
    initial_tread_depth: number(0.0, 1000.0) | None = None
    load_bias: number(0.0, 1.0) = 0.0
    range_margin: number(0.0, 10.0) = 0.05
    tread_bias: number(0.0, 1000.0) = 0.0
    pressure_std: number(0.0, 1.0) = 0.0

    @model_validator(mode="after")
    def _no_initial_std(self) -> TrackingSchema:
        # A σ about an initial value: the runner's trackers have none (they
        # start from their first measurements), so the file cannot mean it.
        for name in ("load", "tread_depth"):
            if getattr(self, name).initial_std is not None:
                raise ValueError(f"{name}.initial_std must be null: the trackers start "
                                 "from their first measurements, with no initial value")
        return self


class SettingsSchema(_Strict):
    features: FeaturesSchema = FeaturesSchema()
    window: WindowSchema = WindowSchema()
    tracking: TrackingSchema


# -- what the campaign was, and how each method scored ----------------------------------


class PriorInfoSchema(_Strict):
    """``campaign.prior``: a model from the size prior (:mod:`smarttire.prior`)."""

    designation: Text
    size: Text
    pressure: number(1.0, 1e4)
    load_index: integer(0, 300) | None = None
    outer_radius: number(0.0, 10.0, open_lo=True)
    n_fit_worlds: Count = 0
    n_held_out_worlds: Count = 0
    load_error_mean: NonNegative | None = None
    load_error_p95: NonNegative | None = None
    load_bias: number(0.0, 1.0) = 0.0
    gain_std: NonNegative | None = None
    offset_std: NonNegative | None = None
    gain_offset_correlation: number(-1.0, 1.0) | None = None


class InServiceInfoSchema(_Strict):
    """``campaign.in_service``: a model refined in service (:mod:`smarttire.in_service`)."""

    wheel: Text
    start: Text = ""
    gain: number(0.01, 100.0)
    gain_std: NonNegative
    offset: Coefficient
    offset_std: NonNegative
    moved: NonNegative
    load_error_before: NonNegative | None = None
    load_error_after: NonNegative | None = None
    load_bias_before: number(0.0, 1.0) = 0.0
    load_bias_after: number(0.0, 1.0) = 0.0
    mass: Positive | None = None
    mass_std: NonNegative | None = None
    mass_given: bool = False
    duration: NonNegative = 0.0
    files: Annotated[list[Text], Field(max_length=MAX_ITEMS)] = []


class CampaignSchema(_Strict):
    n_recordings: Count = 0
    n_revolutions: Count = 0
    n_clean_revolutions: Count = 0
    range: Ranges = {}
    files: Annotated[list[Text], Field(max_length=MAX_ITEMS)] = []
    tire: dict[Text, Scalar | Vector] | None = None
    sensor: dict[Text, Scalar | Vector] | None = None
    sample_rate: number(1.0, 1e8) | None = None
    prior: PriorInfoSchema | None = None
    in_service: InServiceInfoSchema | None = None


class ScoreSchema(_Strict):
    quantity: Literal["load", "slip_angle", "tread_depth"]
    output: Text | None = None
    cv_error_mean: NonNegative | None = None
    cv_error_p95: NonNegative | None = None
    n_held_out: Count = 0
    n_folds: Count = 0
    unit: Text = ""
    chosen: bool = False


# -- each method's options and fitted state ---------------------------------------------

Alphas = Annotated[list[Positive], Field(min_length=1, max_length=1000)]

#: Every option any registered method takes, with what it may be.
PARAMS: dict[str, Any] = {
    "speed_term": bool | None,
    "speed_correction": bool,
    "region": number(0.0, 0.5, open_lo=True),
    "load_resolution": Positive,
    "pressure_resolution": Positive,
    "speed_resolution": Positive,
    "stride": integer(1, 1024),
    "n_iter": integer(1, 100),
    "variance": number(0.0, 1.0, open_lo=True),
    "max_components": integer(1, 1000),
    "pressure_terms": bool,
    "degree": integer(1, 10),
    "calibrated": bool,
    "alphas": Alphas,
    "contact": Literal["fraction", "length"],
}

Stats = dict[Text, Coefficient | None]


class _Fitted(_Strict):
    n_fit: integer(1, 10**12)
    residual_std: NonNegative | None = None


Term = Literal["p00", "p10", "p01", "p11", "p02", "pv2", "pt"]


class PolynomialSchema(_Strict):
    name: Text
    feature: Text
    center_pressure: number(1.0, 1e5) = 220.0
    speed_term: bool = False
    tread_term: bool = False
    coefficients: dict[Term, Coefficient]
    stats: Stats = {}
    range: Ranges = {}
    #: Terms the campaign could not identify, left out of the fit, and why.
    unidentified: Annotated[dict[Term, Text], Field(max_length=16)] = {}


class LinearModelSchema(_Strict):
    target: Text
    terms: Annotated[list[Text], Field(max_length=1000)]
    intercept: Coefficient
    coefficients: dict[Text, Coefficient]
    stats: Stats = {}
    range: Ranges = {}


class LinearFitSchema(_Strict):
    ridge: NonNegative
    coef: Vector
    intercept: Coefficient
    mean: Vector
    scale: Vector
    rmse: NonNegative | None = None

    @model_validator(mode="after")
    def _lengths(self) -> LinearFitSchema:
        if not len(self.coef) == len(self.mean) == len(self.scale):
            raise ValueError("coef, mean and scale must have the same length")
        return self


class PolynomialFitted(_Fitted):
    model: PolynomialSchema


class TreadFitted(_Fitted):
    model: PolynomialSchema
    range: Range
    circumference: Positive | None = None


class LinearModelFitted(_Fitted):
    model: LinearModelSchema


class LinearFitFitted(_Fitted):
    fit: LinearFitSchema


class ContactFitFitted(LinearFitFitted):
    circumference: Positive | None = None


class OptionalFitFitted(_Fitted):
    fit: LinearFitSchema | None = None


class CurveSchema(_Strict):
    pressure: Coefficient
    loads: Vector
    coefficients: Matrix

    @model_validator(mode="after")
    def _lengths(self) -> CurveSchema:
        if len(self.loads) != len(self.coefficients):
            raise ValueError("loads and coefficients must have the same length")
        return self


#: A half-width of a contact region, as a fraction of the revolution.
Region = number(0.0, 0.5, open_lo=True)
#: Options that one method takes otherwise than :data:`PARAMS` says.
METHOD_PARAMS: dict[str, dict[str, Any]] = {
    # None: the region chosen by cross-validation
    "radial_amplitude_us8874386": {"region": Region | None},
}


class CurvesFitted(_Fitted):
    curves: Annotated[list[CurveSchema], Field(min_length=1, max_length=10_000)]
    region: Region | None = None


class ShapeFitted(_Fitted):
    coef: Matrix
    noise: Vector
    noise_scale: NonNegative
    load_mean: Coefficient

    @model_validator(mode="after")
    def _lengths(self) -> ShapeFitted:
        if any(len(row) != len(self.noise) for row in self.coef):
            raise ValueError("each row of coef must have as many values as noise")
        return self


class PCAFitted(_Fitted):
    mean: Vector
    components: Matrix
    explained_variance: number(0.0, 1.0)
    fit: LinearFitSchema

    @model_validator(mode="after")
    def _lengths(self) -> PCAFitted:
        if any(len(row) != len(self.mean) for row in self.components):
            raise ValueError("each row of components must have as many values as mean")
        return self


class RidgeFitted(_Fitted):
    coef: Vector
    intercept: Coefficient
    alpha: NonNegative
    mean: Vector

    @model_validator(mode="after")
    def _lengths(self) -> RidgeFitted:
        if len(self.coef) != len(self.mean):
            raise ValueError("coef and mean must have the same length")
        return self


#: The fitted state of each registered method.
FITTED: dict[str, type[_Fitted]] = {
    "deflection_rls": PolynomialFitted,
    "deflection_tread": PolynomialFitted,
    "contact_length_rls": PolynomialFitted,
    "contact_length_tread": TreadFitted,
    "lateral_mlr": LinearModelFitted,
    "contact_length_us7404317": ContactFitFitted,
    "contact_length_wear_us7404317": ContactFitFitted,
    "radial_amplitude_us8874386": CurvesFitted,
    "ekf_shape_teerhuis2015": ShapeFitted,
    "pca_krier2014": PCAFitted,
    "shoulder_contact_us7552628": LinearFitFitted,
    "lateral_acceleration_us8024087": LinearFitFitted,
    "lateral_slope_erdogan2009": OptionalFitFitted,
    "ridge_load": RidgeFitted,
    "ridge_load_tangential": RidgeFitted,
    "ridge_slip_angle": RidgeFitted,
    "fused_load": RidgeFitted,
    "fused_slip_angle": RidgeFitted,
}


class MethodSchema(_Strict):
    name: Text
    quantity: Literal["load", "slip_angle", "tread_depth"]
    source: Text = ""
    params: dict[Text, Any] = {}
    fitted: dict[Text, Any]


class CamberTermSchema(_Strict):
    per_degree: number(-10.0, 10.0)
    std: number(0.0, 10.0)
    range: Range
    n: Count = 0


# -- the file -------------------------------------------------------------------------

Output = Literal["load", "slip_angle", "tread_depth", "load_contact_length"]


class ModelFileSchema(_Strict):
    format: Literal["smarttire-model"]
    version: Literal[2]
    smarttire_version: Text | None = None
    settings: SettingsSchema
    rolling_circumference: number(0.0, 100.0, open_lo=True) | None = None
    chosen: dict[Output, Text]
    methods: Annotated[dict[Text, MethodSchema], Field(min_length=1, max_length=1000)]
    selection: dict[Text, ScoreSchema] = {}
    skipped: dict[Text, Text] = {}
    campaign: CampaignSchema = CampaignSchema()
    camber: dict[Text, CamberTermSchema] = {}


def _path(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(the file)"


_PLAIN = (
    ("Input should be", "must be"),
    ("a valid dictionary", "an object"),
    ("a valid list", "an array"),
    ("a valid boolean", "true or false"),
    ("a valid string", "text"),
    ("a valid integer", "an integer"),
)


def _line(err: Mapping[str, Any], prefix: tuple[int | str, ...] = ()) -> str:
    loc = tuple(prefix) + tuple(err["loc"])
    # pydantic names the branch of a union it tried (``float``, ``none``); not a key
    loc = tuple(p for p in loc if not (isinstance(p, str) and (
        p in {"float", "none", "bool", "str", "int", "list", "dict"}
        or p.startswith(("constrained-", "function-", "list[", "dict[", "union["))
        or "[" in p)))
    path = _path(loc)
    kind = err["type"]
    if kind == "allowed":
        return f"{path} {err['msg']}"
    if kind == "missing":
        return f"{path} is missing"
    if kind == "extra_forbidden":
        return f"{path} is not a known key"
    msg = re.sub(r"a valid dictionary or instance of \w+", "an object",
                 str(err["msg"]).removeprefix("Value error, "))
    for pydantic_says, we_say in _PLAIN:
        msg = msg.replace(pydantic_says, we_say)
    return f"{path}: {msg}" if not msg.startswith("must") else f"{path} {msg}"


def _first(exc: ValidationError, prefix: tuple[int | str, ...] = ()) -> tuple[str, int]:
    errors = exc.errors(include_url=False, include_input=False)
    # an error about a key present beats "is missing" elsewhere; the first otherwise
    errors.sort(key=lambda e: e["type"] == "missing")
    return _line(errors[0], prefix), len(errors)


def _raise(line: str, n: int) -> None:
    more = f" (and {n - 1} more problem{'s' if n > 2 else ''})" if n > 1 else ""
    raise ModelFileError(line + more)


def _check(schema: Any, value: Any, prefix: tuple[int | str, ...]) -> None:
    try:
        (schema if isinstance(schema, TypeAdapter) else TypeAdapter(schema)).validate_python(
            value)
    except ValidationError as exc:
        _raise(*_first(exc, prefix))


def _check_method(key: str, method: MethodSchema) -> None:
    where: tuple[int | str, ...] = ("methods", key)
    if method.name != key:
        raise ModelFileError(f"methods.{key}.name is {_short(method.name)}, expected {key!r}")
    try:
        cls = base.get(key)
    except KeyError:
        raise ModelFileError(
            f"methods.{key} is not a known method (known: {', '.join(base.names())})"
        ) from None
    if method.quantity != cls.quantity:
        raise ModelFileError(f"methods.{key}.quantity must be {cls.quantity!r}, "
                             f"not {_short(method.quantity)}")
    options = cls._param_names()
    for name, value in method.params.items():
        if name not in options or name not in PARAMS:
            known = ", ".join(options) or "none"
            raise ModelFileError(f"methods.{key}.params.{name} is not an option of {key} "
                                 f"(options: {known})")
        _check(METHOD_PARAMS.get(key, {}).get(name, PARAMS[name]), value,
               (*where, "params", name))
    fitted = FITTED.get(key)
    if fitted is None:  # a method registered without a schema: its own from_dict checks
        return
    _check(fitted, method.fitted, (*where, "fitted"))


def validate(data: Any) -> None:
    """Check a model file's JSON object against the schema.

    Raises
    ------
    ModelFileError
        On the first violation: one line naming the key path and what is
        allowed (and how many more problems there are).
    """
    try:
        model = ModelFileSchema.model_validate(data)
    except ValidationError as exc:
        _raise(*_first(exc))
    for key, method in model.methods.items():
        _check_method(key, method)
    for output, name in model.chosen.items():
        if name not in model.methods:
            raise ModelFileError(f"chosen.{output} is {_short(name)}, which is not fitted")
