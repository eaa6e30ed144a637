"""The paper's own estimators behind the :class:`~smarttire.estimators.base.Estimator` interface.

Each gives one revolution's measurement; the runner tracks it with the one
tracker (:mod:`smarttire.estimators.tracking`), as every other method.

- ``deflection_rls``: equation (1) on the peak radial deflection, solved for
  load (Singh & Taheri, section 4.1, equations 1–2), with the speed² term
  where the campaign spans speeds. The paper tracks it with RLS; here the
  tracking is the shared Kalman tracker, so that methods differ by their
  feature only (the name stays, it is the contract's);
- ``deflection_tread``: the same with a tread depth term, the tread depth
  fed back from the tracked tread depth;
- ``contact_length_rls``: the same form on the contact patch length, the
  comparison the paper makes in section 4.1 (5.3 % against 2.6 %);
- ``contact_length_tread``: the tread depth [mm] that explains the contact
  length at the tracked load (Table 3: the contact length moves 15–20 % over
  the tread range, the deflection negligibly, so the two separate);
- ``lateral_mlr``: slip angle by multiple linear regression on the peak
  lateral deflection and the initial slope of the lateral profile (section
  4.2, ±0.2°).

References
----------
K. B. Singh and S. Taheri, "Accelerometer Based Method for Tire Load and Slip
Angle Estimation", Vibration 2 (2019) 174–186, doi:10.3390/vibration2020011.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from smarttire.errors import DataError, MissingInputError
from smarttire.estimators.base import ContactOption, Estimator, RevolutionData, register
from smarttire.models.linear import LinearModel
from smarttire.models.load import (
    ContactLengthLoadModel,
    DeflectionLoadModel,
    PolynomialLoadModel,
    TreadDepthModel,
)

__all__ = ["ContactLengthRLS", "ContactLengthTread", "DeflectionRLS", "DeflectionTread",
           "LateralMLR", "require_tread_span"]

PAPER = "Singh & Taheri 2019, doi:10.3390/vibration2020011"
#: A campaign whose speeds span more than this [m/s] gets the speed term.
SPEED_TERM_SPAN = 5.0
#: A campaign whose tread depths span more than this [mm] supports the tread terms.
TREAD_TERM_SPAN = 1.0


def _speed_spans(speed: np.ndarray) -> bool:
    finite = speed[np.isfinite(speed)]
    return bool(finite.size and np.ptp(finite) > SPEED_TERM_SPAN)


def require_tread_span(name: str, tread: np.ndarray) -> None:
    """Refuse to fit method ``name`` on tread depth labels [mm] that are not all
    finite or span no more than :data:`TREAD_TERM_SPAN` (one tread depth)."""
    finite = tread[np.isfinite(tread)]
    if finite.size < tread.size or not finite.size or np.ptp(finite) <= TREAD_TERM_SPAN:
        raise MissingInputError(
            f"method {name!r} needs 'tread_depth' labels over more than "
            f"{TREAD_TERM_SPAN:g} mm to fit (a campaign over tread depths)"
        )


class _Polynomial(Estimator):
    """Equation (1) on one feature, inverted per revolution."""

    quantity = "load"
    packet = True
    model_class: ClassVar[type[PolynomialLoadModel]]
    feature: ClassVar[str]
    tread: ClassVar[bool] = False

    def __init__(self, *, speed_term: bool | None = None) -> None:
        self.speed_term = speed_term

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        speed = data.column("speed")
        use_speed = _speed_spans(speed) if self.speed_term is None else bool(self.speed_term)
        tread = data.column("tread_depth") if self.tread else None
        if tread is not None:
            require_tread_span(self.name, tread)
        self.model_ = self.model_class(speed_term=use_speed, tread_term=self.tread).fit(
            y, data.column("pressure"), data.column(self.feature), speed, tread
        )

    def _predict(self, data: RevolutionData) -> np.ndarray:
        tread = data.column("tread_depth") if self.tread else None
        return np.asarray(
            self.model_.invert(data.column(self.feature), data.column("pressure"),
                               data.column("speed"), tread),
            dtype=np.float64,
        )

    def _fitted_state(self) -> dict[str, Any]:
        return {"model": self.model_.to_dict()}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.model_ = self.model_class.from_dict(state["model"])


@register
class DeflectionRLS(_Polynomial):
    """Load from the peak radial deflection, equation (1) solved for load (eq. 2).

    Parameters
    ----------
    speed_term : bool or None
        Add the speed² term of :class:`~smarttire.models.load.DeflectionLoadModel`;
        None: when the campaign's speeds span more than 5 m/s.
    """

    name = "deflection_rls"
    summary = "peak radial deflection, equation (1) (the paper)"
    source = f"{PAPER}, section 4.1, eq. 1-2"
    inputs = ("radial_deflection", "pressure", "speed")
    model_class = DeflectionLoadModel
    feature = "radial_deflection"


@register
class DeflectionTread(_Polynomial):
    """:class:`DeflectionRLS` with a tread depth term, fed the tracked tread depth.

    Table 3 calls the deflection's sensitivity to tread depth negligible; it is
    small (about 2 % over 2–8 mm) but not zero. Needs a campaign over tread
    depths.

    Parameters
    ----------
    speed_term : bool or None
        As :class:`DeflectionRLS`.
    """

    name = "deflection_tread"
    summary = "peak radial deflection, equation (1) + tread depth term"
    source = f"{PAPER}, section 4.1, eq. 1-2; tread term: smarttire"
    inputs = ("radial_deflection", "pressure", "speed", "tread_depth")
    depends_on = "tread_depth"
    model_class = DeflectionLoadModel
    feature = "radial_deflection"
    tread = True


@register
class ContactLengthRLS(_Polynomial):
    """Load from the contact patch length in equation (1)'s form.

    The paper's comparison model (section 4.1; it fills ``load_contact_length``).

    Parameters
    ----------
    speed_term : bool or None
        Add the speed² term; None: when the campaign's speeds span more than 5 m/s.
    """

    name = "contact_length_rls"
    summary = "contact length in equation (1)'s form (the paper's comparison)"
    source = f"{PAPER}, section 4.1"
    inputs = ("contact_length", "pressure", "speed")
    model_class = ContactLengthLoadModel
    feature = "contact_length"


@register
class ContactLengthTread(ContactOption):
    """Tread depth from the contact length at the tracked load.

    Equation (1)'s form on the contact length with a tread depth term
    (:class:`~smarttire.models.load.TreadDepthModel`), solved for the tread
    depth given the load, pressure and speed. The measurement is affine in
    the load, which the runner gives from the load tracker.

    The contact length is the patch's fraction of the revolution times the
    campaign's distance rolled per revolution (the median of speed × period
    on the rig, whose drum speed is exact), not the patch's duration times
    the speed channel: a vehicle's wheel-speed channel assumes a nominal
    circumference of its own and reads a few per cent off, and at some 3 % of
    contact length per millimetre of tread, 1 % of speed scale was 0.3 mm of
    tread depth. ``contact="length"`` is the former (duration × speed), which
    a model file from before the option keeps.

    Parameters
    ----------
    speed_term : bool or None
        Add the speed² term; None: when the campaign's speeds span more than 5 m/s.
    contact : {"fraction", "length"}
        How the contact length is made (above).
    """

    name = "contact_length_tread"
    quantity = "tread_depth"
    summary = "contact length, equation (1) form + tread term, solved for tread depth"
    source = f"{PAPER}, Table 3 (the features' different tread sensitivities); smarttire"
    inputs = ("contact_length", "pressure", "speed", "load")
    depends_on = "load"
    packet = True
    min_revolutions = 10

    def __init__(self, *, speed_term: bool | None = None, contact: str = "fraction") -> None:
        self.speed_term = speed_term
        self.contact = self._checked_contact(contact)
        self.circumference_: float | None = None

    def required_inputs(self) -> tuple[str, ...]:
        """The contact length only with ``contact="length"``; the fraction's
        design reads the period as well (on the rig, for the distance rolled)."""
        if self.contact == "length":
            return self.inputs
        return ("contact_fraction", "period", "pressure", "speed", "load")

    def _length(self, data: RevolutionData) -> np.ndarray:
        if self.contact == "length":
            return np.asarray(data.column("contact_length"), dtype=np.float64)
        assert self.circumference_ is not None
        return np.asarray(data.column("contact_fraction"), dtype=np.float64) * self.circumference_

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        require_tread_span(self.name, y)
        speed = data.column("speed")
        if self.contact == "fraction":
            rolled = speed * data.column("period")
            rolled = rolled[np.isfinite(rolled) & (rolled > 0)]
            if rolled.size == 0:
                raise DataError(f"method {self.name!r}: no revolution with a speed and a "
                                "period to tell the distance rolled")
            self.circumference_ = float(np.median(rolled))
        use_speed = _speed_spans(speed) if self.speed_term is None else bool(self.speed_term)
        self.model_ = TreadDepthModel(speed_term=use_speed).fit(
            data.column("load"), data.column("pressure"), self._length(data), speed, y,
        )
        self.range_ = [float(np.min(y)), float(np.max(y))]

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return np.asarray(self.model_.invert_tread(
            self._length(data), data.column("load"), data.column("pressure"),
            data.column("speed"),
        ), dtype=np.float64)

    def _fitted_state(self) -> dict[str, Any]:
        state: dict[str, Any] = {"model": self.model_.to_dict(), "range": self.range_}
        if self.contact == "fraction":
            state["circumference"] = self.circumference_
        return state

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.model_ = TreadDepthModel.from_dict(state["model"])
        lo, hi = (float(v) for v in state["range"])
        self.range_ = [lo, hi]
        if self.contact == "fraction":
            self.circumference_ = float(state["circumference"])


@register
class LateralMLR(Estimator):
    """Slip angle from the peak lateral deflection and the initial lateral slope.

    Multiple linear regression on both features (section 4.2, Figures 12–13),
    by :class:`~smarttire.models.linear.LinearModel`. No options.
    """

    name = "lateral_mlr"
    quantity = "slip_angle"
    summary = "peak lateral deflection + initial slope, MLR (the paper)"
    source = f"{PAPER}, section 4.2"
    inputs = ("lateral_deflection", "lateral_slope")
    packet = True
    min_revolutions = 10

    def __init__(self) -> None:
        pass

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        table = {name: data.column(name) for name in self.inputs}
        table["slip_angle"] = y
        self.model_ = LinearModel("slip_angle", self.inputs).fit(table)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        table = {name: data.column(name) for name in self.inputs}
        return np.asarray(self.model_.predict(table), dtype=np.float64)

    def _fitted_state(self) -> dict[str, Any]:
        return {"model": self.model_.to_dict()}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.model_ = LinearModel.from_dict(state["model"])
