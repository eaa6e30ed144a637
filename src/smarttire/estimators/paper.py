"""The paper's own estimators behind the :class:`~smarttire.estimators.base.Estimator` interface.

Adapters only: each calls the models that :func:`smarttire.pipeline.calibrate`
fits (:mod:`smarttire.models`) and the paper's RLS
(:class:`~smarttire.estimators.rls.LoadTracker`).

- ``deflection_rls``: equation (1) on the peak radial deflection, solved for
  load and tracked by RLS (Singh & Taheri, section 4.1, equations 1–2), as
  published (with the speed term where the campaign spans speeds);
- ``deflection_tread_rls``: what ``smarttire estimate`` runs: the same, with
  a tread depth term in equation (1) and the tread depth inverted from the
  contact length and tracked
  (:class:`~smarttire.estimators.rls.TreadAwareLoadEstimator`);
- ``contact_length_rls``: the same form on the contact patch length, the
  comparison the paper makes in section 4.1 (5.3 % against 2.6 %);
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

from smarttire.estimators.base import (
    Estimator,
    RevolutionData,
    TrackedLoadEstimator,
    register,
)
from smarttire.estimators.rls import DEFAULT_FORGETTING
from smarttire.models.linear import LinearModel
from smarttire.models.load import ContactLengthLoadModel, DeflectionLoadModel, PolynomialLoadModel

__all__ = ["ContactLengthRLS", "DeflectionRLS", "DeflectionTreadRLS", "LateralMLR"]

PAPER = "Singh & Taheri 2019, doi:10.3390/vibration2020011"
#: A campaign whose speeds span more than this [m/s] gets the speed term
#: (the rule of :func:`smarttire.pipeline.calibrate`).
SPEED_TERM_SPAN = 5.0


class _PolynomialRLS(TrackedLoadEstimator):
    """Equation (1) on one feature, inverted per revolution, tracked by RLS."""

    model_class: ClassVar[type[PolynomialLoadModel]]
    feature: ClassVar[str]

    def __init__(
        self, *, forgetting: float = DEFAULT_FORGETTING, speed_term: bool | None = None
    ) -> None:
        self.forgetting = forgetting
        self.speed_term = speed_term

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        speed = data.column("speed")
        use_speed = self.speed_term
        if use_speed is None:
            finite = speed[np.isfinite(speed)]
            use_speed = bool(finite.size and np.ptp(finite) > SPEED_TERM_SPAN)
        self.model_ = self.model_class(speed_term=use_speed).fit(
            y, data.column("pressure"), data.column(self.feature), speed
        )

    def _predict_revolution(self, data: RevolutionData) -> np.ndarray:
        return np.asarray(
            self.model_.invert(
                data.column(self.feature), data.column("pressure"), data.column("speed")
            ),
            dtype=np.float64,
        )

    def _fitted_state(self) -> dict[str, Any]:
        return {"model": self.model_.to_dict()}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.model_ = self.model_class.from_dict(state["model"])


@register
class DeflectionRLS(_PolynomialRLS):
    """Load from the peak radial deflection, equation (1), tracked by RLS.

    Parameters
    ----------
    forgetting : float
        RLS forgetting factor λ (the pipeline's default, DEFAULT_FORGETTING).
    speed_term : bool or None
        Add the speed² term of :class:`~smarttire.models.load.DeflectionLoadModel`;
        None: when the campaign's speeds span more than 5 m/s.
    """

    name = "deflection_rls"
    summary = "peak radial deflection, equation (1), RLS"
    source = f"{PAPER}, section 4.1, eq. 1-2"
    inputs = ("radial_deflection", "pressure", "speed")
    model_class = DeflectionLoadModel
    feature = "radial_deflection"


@register
class ContactLengthRLS(_PolynomialRLS):
    """Load from the contact patch length in equation (1)'s form, tracked by RLS.

    The paper's comparison model (section 4.1).

    Parameters
    ----------
    forgetting : float
        RLS forgetting factor λ.
    speed_term : bool or None
        Add the speed² term of
        :class:`~smarttire.models.load.ContactLengthLoadModel`; None: when the
        campaign's speeds span more than 5 m/s.
    """

    name = "contact_length_rls"
    summary = "contact length in equation (1)'s form, RLS"
    source = f"{PAPER}, section 4.1"
    inputs = ("contact_length", "pressure", "speed")
    model_class = ContactLengthLoadModel
    feature = "contact_length"


@register
class DeflectionTreadRLS(TrackedLoadEstimator):
    """Load from the deflection, corrected by the tread depth the contact length gives.

    The default estimator of ``smarttire estimate``: equation (1) with speed²
    and tread depth terms on the peak radial deflection, the contact length's
    tread depth model, and :class:`~smarttire.estimators.rls.TreadAwareLoadEstimator`
    to run them revolution by revolution. Needs ``tread_depth`` labels to fit
    (a campaign over tread depths).

    Parameters
    ----------
    forgetting : float
        RLS forgetting factor λ of the load.
    tread_forgetting : float
        λ of the tread depth tracker (wear is slow).
    """

    name = "deflection_tread_rls"
    summary = "deflection, eq. (1) + tread term, tread depth from contact length, RLS"
    source = f"{PAPER}, section 4.1, eq. 1-2; tread correction: smarttire"
    inputs = ("radial_deflection", "contact_length", "pressure", "speed")

    def __init__(
        self, *, forgetting: float = DEFAULT_FORGETTING, tread_forgetting: float = 0.98
    ) -> None:
        self.forgetting = forgetting
        self.tread_forgetting = tread_forgetting

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        from smarttire.errors import MissingInputError
        from smarttire.models.load import TreadDepthModel

        tread = data.column("tread_depth")
        if not np.isfinite(tread).all() or np.ptp(tread) <= 1.0:
            raise MissingInputError(
                f"method {self.name!r} needs 'tread_depth' labels over more than 1 mm "
                "to fit (a campaign over tread depths)"
            )
        speed = data.column("speed")
        p = data.column("pressure")
        self.model_ = DeflectionLoadModel(speed_term=True, tread_term=True).fit(
            y, p, data.column("radial_deflection"), speed, tread
        )
        self.tread_ = TreadDepthModel(speed_term=True).fit(
            y, p, data.column("contact_length"), speed, tread
        )
        self.initial_tread_ = float(np.mean([tread.min(), tread.max()]))

    def _estimator(self) -> Any:
        from smarttire.estimators.rls import TreadAwareLoadEstimator

        return TreadAwareLoadEstimator(self.model_, self.tread_, self.forgetting,
                                       self.tread_forgetting, self.initial_tread_)

    def _predict_revolution(self, data: RevolutionData) -> np.ndarray:
        tread = np.full(len(data), self.initial_tread_)
        return np.asarray(self.model_.invert(data.column("radial_deflection"),
                                             data.column("pressure"), data.column("speed"),
                                             tread), dtype=np.float64)

    def _initial_state(self, data: RevolutionData) -> dict[str, Any]:
        return dict(self._estimator().get_state())

    def _track(
        self, data: RevolutionData, state: dict[str, Any]
    ) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
        est = self._estimator().set_state(state)
        out = est.run(data.column("radial_deflection"), data.column("contact_length"),
                      data.column("pressure"), data.column("speed"))
        return out["load"], out["load_std"], est.get_state()

    def _fitted_state(self) -> dict[str, Any]:
        return {"model": self.model_.to_dict(), "tread": self.tread_.to_dict(),
                "initial_tread": self.initial_tread_}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        from smarttire.models.load import TreadDepthModel

        self.model_ = DeflectionLoadModel.from_dict(state["model"])
        self.tread_ = TreadDepthModel.from_dict(state["tread"])
        self.initial_tread_ = float(state["initial_tread"])


@register
class LateralMLR(Estimator):
    """Slip angle from the peak lateral deflection and the initial lateral slope.

    Multiple linear regression on both features (section 4.2, Figures 12–13),
    by :class:`~smarttire.models.linear.LinearModel`. No options.
    """

    name = "lateral_mlr"
    quantity = "slip_angle"
    summary = "peak lateral deflection + initial slope, MLR"
    source = f"{PAPER}, section 4.2"
    inputs = ("lateral_deflection", "lateral_slope")

    def __init__(self) -> None:
        pass

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        table = data.table.assign(slip_angle=y)
        self.model_ = LinearModel("slip_angle", self.inputs).fit(table)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return np.asarray(self.model_.predict(data.table), dtype=np.float64)

    def _fitted_state(self) -> dict[str, Any]:
        return {"model": self.model_.to_dict()}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.model_ = LinearModel.from_dict(state["model"])
