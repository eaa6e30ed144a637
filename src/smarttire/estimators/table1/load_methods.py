"""Load methods of Singh & Taheri's Table 1.

Each is calibrated on a campaign's revolutions and gives one revolution's
load measurement [N]; the runner tracks every method's measurement with the
same tracker (:mod:`smarttire.estimators.tracking`), so that the comparison is
between features, not filters.

=================================  ==========================================
name                               method
=================================  ==========================================
``contact_length_us7404317``       stored function of the contact length,
                                   with pressure and speed corrections
``contact_length_wear_us7404317``  the same with a wear (tread depth) term
``radial_amplitude_us8874386``     radial acceleration amplitude in the patch
                                   against characteristic curves over speed
``ekf_shape_teerhuis2015``         EKF on an empirical radial shape model
``pca_krier2014``                  principal components of the revolution
=================================  ==========================================

Sources were read as abstracts, claims and bibliographic pages; what had to be
inferred is said in each class's Notes.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from smarttire.errors import DataError
from smarttire.estimators.base import ContactOption, Estimator, RevolutionData, register
from smarttire.estimators.paper import require_tread_span
from smarttire.estimators.table1._linear import LinearFit
from smarttire.estimators.table1._windows import (
    outside_level,
    radial_shape,
    region,
    region_points,
)

__all__ = [
    "ContactLengthLoad",
    "ContactLengthWearLoad",
    "EKFShapeLoad",
    "PCALoad",
    "RadialAmplitudeLoad",
]

#: The half-widths of the contact region (fractions of the revolution) among
#: which :class:`RadialAmplitudeLoad` chooses by cross-validation: from inside
#: a short patch's edges to past the default window's ends (±0.1: a region
#: wider than the window is the whole window). Ties go to the narrowest.
AMPLITUDE_REGIONS = (0.03, 0.045, 0.06, 0.075, 0.09, 0.12)
#: Folds of that cross-validation (fewer with fewer conditions).
AMPLITUDE_FOLDS = 5

#: Reference pressure and scales of the shape model's regressors.
P_REF = 220.0  # kPa
P_SCALE = 10.0  # kPa
LOAD_SCALE = 1000.0  # N
SPEED_SCALE = 10.0  # m/s


# -- 1. contact patch length (US 7404317 family) ------------------------------------


def rolled_distance(name: str, data: RevolutionData) -> float:
    """The campaign's distance rolled per revolution [m]: the median of speed ×
    period (a rig's drum speed is exact)."""
    if not data.has("speed"):
        raise DataError(f"method {name!r}: the campaign has no speed to tell the "
                        "distance rolled per revolution")
    rolled = data.column("speed") * data.column("period")
    rolled = rolled[np.isfinite(rolled) & (rolled > 0)]
    if rolled.size == 0:
        raise DataError(f"method {name!r}: no revolution with a speed and a period to "
                        "tell the distance rolled")
    return float(np.median(rolled))


@register
class ContactLengthLoad(ContactOption):
    """Load as a stored function of the contact patch length.

    ``Fz = a0(P) + a1(P)·CPL + a2(P)·CPL²`` with each coefficient linear in
    pressure, plus ``b·speed²`` (the rolling speed correction) and, in
    :class:`ContactLengthWearLoad`, ``c0·t + c1·t·CPL`` in the tread depth
    ``t`` [mm]. Least squares on the campaign.

    The contact length is the patch's fraction of the revolution times the
    campaign's distance rolled per revolution (the median of speed × period on
    the rig, whose drum speed is exact), and the rolling speed that distance
    over the period: the wheel's own timing, not a vehicle's wheel-speed
    channel, which assumes a nominal circumference of its own and reads a few
    per cent off (3 % of speed scale moved this load 4-5 %).
    ``contact="length"`` is the patch's duration × the speed channel, and the
    speed channel, which a model file from before the option keeps.

    Parameters
    ----------
    speed_correction : bool
        Include the speed² term.
    contact : {"fraction", "length"}
        How the contact length and the speed are made (above).

    Notes
    -----
    Found: load is a stored function of the centreline contact length,
    concave upward (US 7404317); pressure coefficients stored as functions of
    pressure (WO 2023/028404); speed and wear corrections (Goodyear, US
    2023/0060281). Inferred: the polynomial form and its least-squares fit.
    No accuracy is published.
    """

    name = "contact_length_us7404317"
    quantity = "load"
    summary = "contact length, quadratic, pressure + speed terms"
    source = "US 7404317 (Pirelli); WO 2023/028404; US 2023/0060281"
    inputs: ClassVar[tuple[str, ...]] = ("contact_length", "pressure", "speed")
    packet = True
    #: Whether the tread depth terms are in the model.
    wear: ClassVar[bool] = False

    def __init__(self, *, speed_correction: bool = True, contact: str = "fraction") -> None:
        self.speed_correction = speed_correction
        self.contact = self._checked_contact(contact)
        self.circumference_: float | None = None

    def required_inputs(self) -> tuple[str, ...]:
        """The contact length and speed only with ``contact="length"``; the
        fraction's design reads the period (and, on the rig, the speed for
        the distance rolled)."""
        if self.contact == "length":
            return self.inputs
        return ("contact_fraction", "period", "pressure") + (
            ("tread_depth",) if self.wear else ())

    def _length_speed(self, data: RevolutionData) -> tuple[np.ndarray, np.ndarray | None]:
        """The contact length [m] and the rolling speed [m/s] (None without the
        speed term)."""
        if self.contact == "length":
            speed = data.column("speed") if self.speed_correction else None
            return np.asarray(data.column("contact_length"), dtype=np.float64), speed
        assert self.circumference_ is not None
        length = np.asarray(data.column("contact_fraction"), dtype=np.float64) * \
            self.circumference_
        speed = self.circumference_ / data.column("period") if self.speed_correction else None
        return length, speed

    def _design(self, data: RevolutionData) -> np.ndarray:
        length, speed = self._length_speed(data)
        cl = length * 1e3  # mm: conditioning
        p = data.column("pressure") - P_REF
        cols = [cl, cl**2, p, p * cl, p * cl**2]
        if speed is not None:
            cols.append(speed**2)
        if self.wear:
            t = data.column("tread_depth")
            cols += [t, t * cl]
        return np.column_stack(cols)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        if self.wear:
            require_tread_span(self.name, data.column("tread_depth"))
        if self.contact == "fraction":
            self.circumference_ = rolled_distance(self.name, data)
        self.fit_ = LinearFit().fit(self._design(data), y, self.name)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self.fit_.predict(self._design(data))

    def _fitted_state(self) -> dict[str, Any]:
        state: dict[str, Any] = {"fit": self.fit_.to_dict()}
        if self.contact == "fraction":
            state["circumference"] = self.circumference_
        return state

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.fit_ = LinearFit.from_dict(state["fit"])
        if self.contact == "fraction":
            self.circumference_ = float(state["circumference"])


@register
class ContactLengthWearLoad(ContactLengthLoad):
    """:class:`ContactLengthLoad` with the wear correction (tread depth input).

    The tread depth is the runner's tracked tread depth (a campaign over
    tread depths gives the tread method that tracks it). That method reads the
    contact patch too, so the runner feeds it the load of a method on another
    feature (:meth:`~smarttire.estimators.runner.ModelRunner.tread_feeder`,
    the deflection's), not this method's: one patch length cannot tell load
    and tread depth apart, and the two fed each other's tracked value drift
    together to the tread depth's bound.

    Parameters
    ----------
    speed_correction : bool
        Include the speed² term.
    contact : {"fraction", "length"}
        As :class:`ContactLengthLoad`.
    """

    name = "contact_length_wear_us7404317"
    summary = "contact length, quadratic, pressure + speed + wear terms"
    inputs = ("contact_length", "pressure", "speed", "tread_depth")
    depends_on = "tread_depth"
    wear = True


# -- 2. radial acceleration amplitude (US 8874386) ------------------------------------


def _amplitude(data: RevolutionData, fraction: float) -> np.ndarray:
    """Max − min of the radial acceleration within ``fraction`` of a revolution
    of the patch centre [m/s²]."""
    w = data.windows["acc_radial"]
    mask = region(data.settings, fraction)
    if w.shape[0] == 0:
        return np.zeros(0)
    return np.asarray(w[:, mask].max(axis=1) - w[:, mask].min(axis=1))


def _n_speeds(omega: np.ndarray, resolution: float) -> int:
    """Number of distinct speeds among ``omega`` [rad/s]: clusters more than
    ``resolution`` apart (a steady condition's ω scatters a little)."""
    if omega.size == 0:
        return 0
    return int(np.sum(np.diff(np.sort(omega)) > resolution)) + 1


def _basis(omega: np.ndarray) -> np.ndarray:
    """``[ω², ω, 1]`` per revolution (ω in rad/s)."""
    return np.column_stack([omega**2, omega, np.ones_like(omega)])


def _inverse_interp(value: np.ndarray, ref: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """Per row, the load at which the piecewise-linear curve ``ref`` (row, over
    ``loads``) reaches ``value``; linear extrapolation beyond the ends."""
    n, k = ref.shape
    # np.minimum(np.maximum(...)) is np.clip on integers, at less call overhead.
    j = np.minimum(np.maximum((ref < value[:, None]).sum(axis=1), 1), k - 1)
    rows = np.arange(n)
    a0, a1 = ref[rows, j - 1], ref[rows, j]
    l0, l1 = loads[j - 1], loads[j]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray(l0 + (value - a0) * (l1 - l0) / (a1 - a0))


@register
class RadialAmplitudeLoad(Estimator):
    """Load from the radial acceleration amplitude in the contact region.

    Per revolution, the amplitude ``A`` (max − min) of the radial acceleration
    within ``region`` of a revolution of the patch centre (the patch and its
    edge peaks). Calibration stores, for each reference pressure and each
    reference load of the campaign, a characteristic curve ``A(ω)`` over the
    rotation speed ω = 2π/period. Estimation evaluates the curves at the
    measured ω, interpolates the load linearly between the two reference loads
    whose amplitudes bracket the measured one, and then linearly between the
    two reference pressures that bracket the measured pressure.

    The amplitude holds the load only while the region holds the patch and its
    edge peaks: a region inside a long patch sees the flat middle, whose
    amplitude falls as the load grows, and the curves then cross. With
    ``region=None`` (the default) the half-width is chosen among
    :data:`AMPLITUDE_REGIONS` by grouped cross-validation on the campaign
    (whole conditions held out, :func:`~smarttire.estimators.selection.condition_groups`):
    the one whose held-out loads are closest to the labels.

    Parameters
    ----------
    region : float or None
        Half-width of the contact region, as a fraction of the revolution;
        None: chosen by cross-validation (above).
    load_resolution : float
        Labels within this [N] are one reference load.
    pressure_resolution : float
        Pressures within this [kPa] are one reference pressure.
    speed_resolution : float
        Rotation speeds within this [rad/s] are one speed of a reference
        condition (when counting how many speeds its curve was seen at).

    Notes
    -----
    Found (US 8874386, Pirelli): the amplitude of the radial acceleration in
    the in-contact portion; stored curves of amplitude against rotation speed
    per reference load and pressure; the pressure set chosen by the measured
    pressure, the load by comparing amplitudes. Inferred: linear interpolation
    between loads and pressures, the curve ``A(ω) = c2·ω² + c1·ω + c0``,
    reduced to ``c2·ω² + c0`` when a reference condition was seen at two or
    three speeds and to ``c2·ω²`` at one (a steady-state shape scales with ω²),
    and the region's half-width chosen by cross-validation.
    """

    name = "radial_amplitude_us8874386"
    quantity = "load"
    summary = "radial acceleration amplitude vs characteristic curves A(ω)"
    source = "US 8874386 (Pirelli)"
    inputs = ("acc_radial", "pressure", "period")

    def __init__(
        self,
        *,
        region: float | None = None,
        load_resolution: float = 50.0,
        pressure_resolution: float = 2.0,
        speed_resolution: float = 2.0,
    ) -> None:
        self.region = region
        self.load_resolution = load_resolution
        self.pressure_resolution = pressure_resolution
        self.speed_resolution = speed_resolution

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        omega, pressure = data.column("omega"), data.column("pressure")
        if self.region is None:
            self.region_, self.region_errors_ = self._choose_region(data, y, omega, pressure)
        else:
            self.region_, self.region_errors_ = float(self.region), {}
        self.curves_ = self._curves(_amplitude(data, self.region_), omega, pressure, y)

    def _choose_region(self, data: RevolutionData, y: np.ndarray, omega: np.ndarray,
                       pressure: np.ndarray) -> tuple[float, dict[float, float]]:
        """The half-width of :data:`AMPLITUDE_REGIONS` whose loads, on conditions
        held out of the fit, are closest to the labels, and each one's error
        (the mean of ``min(|F̂/F − 1|, 1)`` over the held-out revolutions; a
        revolution with no estimate counts 1); ties go to the narrowest. With
        one condition, nothing to hold out: the narrowest that fits."""
        from smarttire.estimators.selection import condition_groups

        groups = condition_groups(data)
        unique = np.unique(groups)
        k = min(AMPLITUDE_FOLDS, unique.size)
        fold_of = {g: i % k for i, g in enumerate(unique)} if k >= 2 else {}
        fold = np.array([fold_of.get(g, 0) for g in groups.tolist()], dtype=np.int64)
        if k < 2:
            for half in AMPLITUDE_REGIONS:
                try:
                    self._curves(_amplitude(data, half), omega, pressure, y)
                except DataError:
                    continue
                return half, {}
            return AMPLITUDE_REGIONS[0], {}  # the fit says why none does
        errors: dict[float, float] = {}
        for half in AMPLITUDE_REGIONS:
            amp = _amplitude(data, half)
            parts = []
            for i in range(k):
                held = fold == i
                trial = RadialAmplitudeLoad(
                    region=half, load_resolution=self.load_resolution,
                    pressure_resolution=self.pressure_resolution,
                    speed_resolution=self.speed_resolution)
                try:
                    trial.curves_ = trial._curves(amp[~held], omega[~held], pressure[~held],
                                                  y[~held])
                except DataError:  # no curves without this fold: no estimate in it
                    parts.append(np.ones(int(held.sum())))
                    continue
                estimate = trial._loads(amp[held], omega[held], pressure[held])
                with np.errstate(invalid="ignore", divide="ignore"):
                    e = np.abs(estimate / y[held] - 1.0)
                parts.append(np.where(np.isfinite(e), np.minimum(e, 1.0), 1.0))
            errors[half] = float(np.concatenate(parts).mean())
        return min(errors, key=lambda r: (errors[r], r)), errors

    def _curves(self, amp: np.ndarray, omega: np.ndarray, pressure: np.ndarray,
                y: np.ndarray) -> list[dict[str, Any]]:
        """The characteristic curves of every reference pressure with two or more
        reference loads."""
        ok = np.isfinite(amp) & np.isfinite(omega) & np.isfinite(pressure)
        p_level = np.round(pressure / self.pressure_resolution) * self.pressure_resolution
        l_level = np.round(y / self.load_resolution) * self.load_resolution
        curves: list[dict[str, Any]] = []
        for p in np.unique(p_level[ok]):
            at_p = ok & (p_level == p)
            loads, coefs = [], []
            for load in np.unique(l_level[at_p]):
                sel = at_p & (l_level == load)
                om = omega[sel]
                n_speeds = _n_speeds(om, self.speed_resolution)
                keep = [0, 1, 2] if n_speeds >= 4 else ([0, 2] if n_speeds >= 2 else [0])
                c = np.zeros(3)
                c[keep] = np.linalg.lstsq(_basis(om)[:, keep], amp[sel], rcond=None)[0]
                loads.append(float(np.mean(y[sel])))
                coefs.append(c.tolist())
            if len(loads) >= 2:
                curves.append({"pressure": float(np.mean(pressure[at_p])),
                               "loads": loads, "coefficients": coefs})
        if not curves:
            raise DataError(
                f"method {self.name!r}: the campaign has no pressure with two or more loads"
            )
        return curves

    def _curve_arrays(self) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray,
                                     np.ndarray]:
        """Per pressure set its coefficients (transposed) and loads, the sets'
        pressures and the order that sorts them: arrays made once per fitted
        state, not per call."""
        cached = getattr(self, "_arrays", None)
        if cached is None or cached[0] is not self.curves_:
            sets = np.array([c["pressure"] for c in self.curves_])
            cached = (self.curves_,
                      [(np.asarray(c["coefficients"]).T, np.asarray(c["loads"]))
                       for c in self.curves_],
                      sets, np.argsort(sets))
            self._arrays = cached
        return cached[1], cached[2], cached[3]

    def _set_loads(self, amp: np.ndarray, omega: np.ndarray) -> list[np.ndarray]:
        """Load per revolution from each pressure set's curves [N]."""
        basis = _basis(omega)
        out = []
        for coefficients, loads in self._curve_arrays()[0]:
            ref = basis @ coefficients  # (n, k) amplitudes
            out.append(_inverse_interp(amp, ref, loads))
        return out

    def _predict(self, data: RevolutionData) -> np.ndarray:
        amp = _amplitude(data, self.region_)
        if amp.size == 0:
            return np.zeros(0)
        return self._loads(amp, data.column("omega"), data.column("pressure"))

    def _loads(self, amp: np.ndarray, omega: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        """Load per revolution from the amplitude, ω and pressure [N]."""
        per_set = np.column_stack(self._set_loads(amp, omega))
        _, sets, order = self._curve_arrays()
        if sets.size == 1:
            return np.asarray(per_set[:, 0])
        sets, per_set = sets[order], per_set[:, order]
        j = np.minimum(np.maximum(np.searchsorted(sets, pressure), 1), sets.size - 1)
        rows = np.arange(amp.size)
        w = (pressure - sets[j - 1]) / (sets[j] - sets[j - 1])
        return np.asarray(per_set[rows, j - 1] + w * (per_set[rows, j] - per_set[rows, j - 1]))

    def _fitted_state(self) -> dict[str, Any]:
        return {"curves": self.curves_, "region": self.region_}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        curves = list(state["curves"])
        for c in curves:
            if len(c["loads"]) != len(c["coefficients"]):
                raise ValueError("curves: loads and coefficients differ in length")
            float(c["pressure"])
        # A model file from before the choice has the region of its params.
        region = state.get("region", self.region)
        if region is None:
            raise ValueError("no region: neither the fitted state nor the params give one")
        self.curves_ = curves
        self.region_ = float(region)
        self.region_errors_ = {}


# -- windows shared by the shape-based methods -------------------------------------------


def _shape_rows(
    data: RevolutionData, fraction: float, stride: int, tangential: bool = False
) -> np.ndarray:
    """Normalised radial window (and tangential, on the same scale) in the
    contact region, every ``stride``-th point; one row per revolution."""
    shape, scale = radial_shape(data.windows["acc_radial"], data.settings)
    points = region_points(data.settings, fraction, stride)
    parts = [shape[:, points]]
    if tangential:
        tan = data.windows["acc_tangential"]
        level = outside_level(tan, data.settings)
        # Element by element: the points kept, then scaled, are the points scaled, then kept.
        parts.append((tan[:, points] - level[:, None]) / scale[:, None])
    return np.concatenate(parts, axis=1)


# -- 3. EKF on a radial shape model (Teerhuis et al. 2015) --------------------------------


def _shape_basis(load: Any, pressure: Any, speed: Any) -> tuple[np.ndarray, np.ndarray]:
    """Regressors of the shape model and their derivative in load [1/N].

    ``[1, f, f², p, f·p, p², w]`` with ``f = (F - 5000)/1000``, ``p = (P - 220)/10``,
    ``w = (v/10)²``.
    """
    f = (np.asarray(load, dtype=np.float64) - 5000.0) / LOAD_SCALE
    p = (np.asarray(pressure, dtype=np.float64) - P_REF) / P_SCALE
    w = (np.asarray(speed, dtype=np.float64) / SPEED_SCALE) ** 2
    one = np.ones_like(f)
    zero = np.zeros_like(f)
    phi = np.stack(np.broadcast_arrays(one, f, f * f, p, f * p, p * p, w), axis=-1)
    dphi = np.stack(np.broadcast_arrays(zero, one, 2 * f, zero, p, zero, zero), axis=-1)
    return phi, dphi / LOAD_SCALE


@register
class EKFShapeLoad(Estimator):
    """Load as the unknown of an empirical radial-acceleration shape model.

    The measurement is the radial acceleration in the contact region, scaled
    to 0 inside the patch and 1 outside it (so sensor offset, gain and the ω²
    of speed drop out), every ``stride``-th point of the angle grid. The
    empirical shape model gives each point as a quadratic in load and
    pressure with a speed² term, fitted by least squares on the campaign:
    ``h_j(F, P, v) = Σ_b C_jb·φ_b(F, P, v)``. Each revolution's load is the
    weighted least-squares solution of ``z = h(F)`` by ``n_iter``
    Gauss–Newton steps from the campaign's mean load, with its variance from
    the model's Jacobian. The noise per point is the campaign's residual
    variance, scaled so that a campaign revolution's load has the variance it
    shows against the labels (neighbouring points' residuals are correlated;
    treated as independent, they would make the estimate overconfident).

    Teerhuis et al. track the load as the state of an extended Kalman filter
    with this measurement. A random-walk state observed through ``h`` is,
    up to the linearisation, the same as this per-revolution solution fed to
    a linear Kalman filter: the runner's tracker, shared by every method
    (:mod:`smarttire.estimators.tracking`), which also adapts the noise,
    gates outliers and follows steps.

    Parameters
    ----------
    region : float
        Half-width of the measurement window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    n_iter : int
        Gauss–Newton steps per revolution.

    Notes
    -----
    Full text of Teerhuis et al. (2015) not found. Inferred from the paper's
    one-line description: the empirical shape model (here a per-point
    polynomial rather than fitted edge-peak heights and widths; the contact
    angle is implicit in the shape), the random-walk state, one update per
    revolution. The Jacobian is the model's analytic derivative rather than
    finite differences. Phase and gain are not states: the segmentation
    centres each window on the patch, and the normalisation removes the gain.
    """

    name = "ekf_shape_teerhuis2015"
    quantity = "load"
    summary = "load as the unknown of an empirical radial shape model (EKF measurement)"
    source = "Teerhuis et al. 2015 (Table 1 ref. 27)"
    inputs = ("acc_radial", "pressure", "speed")

    def __init__(self, *, region: float = 0.06, stride: int = 2, n_iter: int = 4) -> None:
        self.region = region
        self.stride = stride
        self.n_iter = n_iter

    def _model(self, load: Any, pressure: Any, speed: Any) -> tuple[np.ndarray, np.ndarray]:
        phi, dphi = _shape_basis(load, pressure, speed)
        return phi @ self.coef_, dphi @ self.coef_

    def _solve(self, z: np.ndarray, pressure: np.ndarray,
               speed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gauss–Newton load per row of ``z`` and the information ``Σ h'²/r``."""
        load = np.full(z.shape[0], self.load_mean_)
        info = np.ones(z.shape[0])
        for _ in range(max(1, int(self.n_iter))):
            h, dh = self._model(load[:, None] if load.ndim == 1 else load, pressure[:, None],
                                speed[:, None])
            h, dh = h.reshape(z.shape), dh.reshape(z.shape)
            info = (dh * dh / self.noise_).sum(axis=1)
            with np.errstate(invalid="ignore", divide="ignore"):
                load = load + (dh * (z - h) / self.noise_).sum(axis=1) / info
        return load, info

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        z = _shape_rows(data, self.region, self.stride)
        pressure, speed = data.column("pressure"), data.column("speed")
        ok = np.isfinite(z).all(axis=1) & np.isfinite(pressure) & np.isfinite(speed)
        if ok.sum() < 20 or np.ptp(y[ok]) <= 0:
            raise DataError(f"method {self.name!r}: needs 20 clean revolutions at two loads")
        z, y, pressure, speed = z[ok], y[ok], pressure[ok], speed[ok]
        phi, _ = _shape_basis(y, pressure, speed)
        self.coef_ = np.linalg.lstsq(phi, z, rcond=None)[0]
        resid = z - phi @ self.coef_
        self.noise_ = np.maximum(resid.var(axis=0), 1e-12)
        self.load_mean_ = float(y.mean())
        load, info = self._solve(z, pressure, speed)
        self.noise_scale_ = float(np.mean((load - y) ** 2) * np.mean(info))

    def _predict(self, data: RevolutionData) -> np.ndarray:
        return self._predict_with_std(data)[0]

    def _predict_std(self, data: RevolutionData) -> np.ndarray | None:
        return self._predict_with_std(data)[1]

    def _predict_with_std(self, data: RevolutionData) -> tuple[np.ndarray, np.ndarray]:
        """The load and its σ from one Gauss–Newton solve per revolution."""
        z = _shape_rows(data, self.region, self.stride)
        if z.shape[0] == 0:
            return np.zeros(0), np.zeros(0)
        load, info = self._solve(z, data.column("pressure"), data.column("speed"))
        with np.errstate(invalid="ignore", divide="ignore"):
            return load, np.asarray(np.sqrt(self.noise_scale_ / info))

    def _fitted_state(self) -> dict[str, Any]:
        return {"coef": self.coef_, "noise": self.noise_, "noise_scale": self.noise_scale_,
                "load_mean": self.load_mean_}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.coef_ = np.asarray(state["coef"], dtype=np.float64)
        self.noise_ = np.asarray(state["noise"], dtype=np.float64)
        if self.coef_.ndim != 2 or self.coef_.shape[1] != self.noise_.size:
            raise ValueError("coef and noise do not match")
        self.noise_scale_ = float(state["noise_scale"])
        self.load_mean_ = float(state["load_mean"])


# -- 4. principal components (Krier et al. 2014) --------------------------------------------


@register
class PCALoad(Estimator):
    """Load regressed on the principal components of the revolution's signal.

    Each revolution's radial and tangential acceleration in the contact
    region, on the angle grid and scaled as in :class:`EKFShapeLoad`, is one
    vector; the campaign's mean is subtracted, an SVD gives the components,
    the first ``k`` explaining ``variance`` of it (at most
    ``max_components``) are kept, and the load is regressed on their scores
    by least squares (with the pressure and score × pressure terms when
    ``pressure_terms``).

    Parameters
    ----------
    variance : float
        Fraction of the variance the kept components explain.
    max_components : int
    region : float
        Half-width of the window, as a fraction of the revolution.
    stride : int
        Use every ``stride``-th grid point.
    pressure_terms : bool
        Add pressure and score × pressure to the regression (the campaign
        varies pressure; without them, pressure is confounded with load).

    Notes
    -----
    Full text of Krier et al. (2014) not found. Inferred: resampling to a
    fixed angle grid, normalisation (here by the out-of-patch level instead
    of ω²R, which also removes the sensor offset), the channels stacked, the
    variance threshold, and linear least squares on the scores.
    """

    name = "pca_krier2014"
    quantity = "load"
    summary = "PCA of the revolution, load regressed on the scores"
    source = "Krier et al. 2014 (Table 1 ref. 28)"
    inputs = ("acc_radial", "acc_tangential", "pressure")

    def __init__(
        self,
        *,
        variance: float = 0.99,
        max_components: int = 10,
        region: float = 0.06,
        stride: int = 2,
        pressure_terms: bool = True,
    ) -> None:
        self.variance = variance
        self.max_components = max_components
        self.region = region
        self.stride = stride
        self.pressure_terms = pressure_terms

    def _design(self, scores: np.ndarray, pressure: np.ndarray) -> np.ndarray:
        if not self.pressure_terms:
            return scores
        p = (pressure - P_REF)[:, None]
        return np.concatenate([scores, p, scores * p], axis=1)

    def _fit(self, data: RevolutionData, y: np.ndarray) -> None:
        x = _shape_rows(data, self.region, self.stride, tangential=True)
        pressure = data.column("pressure")
        ok = np.isfinite(x).all(axis=1) & np.isfinite(pressure)
        if ok.sum() < 20:
            raise DataError(f"method {self.name!r}: needs 20 clean revolutions")
        x, y, pressure = x[ok], y[ok], pressure[ok]
        self.mean_ = x.mean(axis=0)
        _, s, vt = np.linalg.svd(x - self.mean_, full_matrices=False)
        explained = np.cumsum(s**2) / np.sum(s**2)
        k = int(np.searchsorted(explained, self.variance) + 1)
        k = max(1, min(k, self.max_components, vt.shape[0]))
        self.components_ = vt[:k]
        self.explained_variance_ = float(explained[k - 1])
        scores = (x - self.mean_) @ self.components_.T
        self.fit_ = LinearFit().fit(self._design(scores, pressure), y, self.name)

    def _predict(self, data: RevolutionData) -> np.ndarray:
        x = _shape_rows(data, self.region, self.stride, tangential=True)
        scores = (x - self.mean_) @ self.components_.T
        return self.fit_.predict(self._design(scores, data.column("pressure")))

    def _fitted_state(self) -> dict[str, Any]:
        return {"mean": self.mean_, "components": self.components_,
                "explained_variance": self.explained_variance_, "fit": self.fit_.to_dict()}

    def _set_fitted_state(self, state: dict[str, Any]) -> None:
        self.mean_ = np.asarray(state["mean"], dtype=np.float64)
        self.components_ = np.atleast_2d(np.asarray(state["components"], dtype=np.float64))
        if self.components_.shape[1] != self.mean_.size:
            raise ValueError("components and mean do not match")
        self.explained_variance_ = float(state["explained_variance"])
        self.fit_ = LinearFit.from_dict(state["fit"])
