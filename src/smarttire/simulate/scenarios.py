"""Named drives: :func:`simulate_drive` and :data:`SCENARIOS`.

Each scenario is a set of input profiles — speed, load, slip angle,
pressure, tread depth and sensor temperature over time — fed to the same
tyre, kinematics and sensor models as a steady condition. Load varies with
road roughness (:func:`~smarttire.simulate.road.roughness`), with
longitudinal load transfer under acceleration and braking (a front wheel:
``ΔF/F = -k_x·a_x/g``), and with lateral load transfer in corners (``ΔF/F =
k_y·α``); the hub's lateral acceleration follows the lateral force.

Two load channels are written:

- ``load`` [N], the label: the **quasi-static** load, as commanded — base
  load, load steps, longitudinal and lateral load transfer — without the
  road's dynamic load. It is what a load estimate that averages over a few
  revolutions can be asked for.
- ``load_dynamic`` [N]: the instantaneous load the tyre feels, the
  quasi-static load times ``1 + r(t)`` with ``r`` the road's relative dynamic
  load. The signal is made from it.

A :class:`~smarttire.simulate.road.RoadParameters` sets the road (roughness
band, the hub's vertical vibration, road texture on the lateral axis) and a
:class:`VehicleParameters` the vehicle (load transfer coefficients, the
wheel-speed channel's error); their defaults are the drives as they were
before those existed, bit for bit.

=============  ===========================================================
scenario       what happens (defaults; ``duration`` stretches it)
=============  ===========================================================
straight       60 km/h ±2 % (one slow sine), steady load, road roughness (20 s)
load-steps     load steps of ±20–30 % (passengers, cargo), 60 km/h (30 s)
speed-ramp     30 → 100 km/h, braking to 40 km/h, with load transfer (30 s)
slip-sweep     slow triangle sweep of the slip angle over ±6° (30 s)
cornering      slip steps to ±3°, then sinusoidal steering (30 s)
mixed          all of the above at once, with the sensor warming up (60 s)
=============  ===========================================================
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from smarttire.constants import KMH, G
from smarttire.recording import Recording
from smarttire.simulate.engine import simulate_inputs
from smarttire.simulate.road import (
    TEXTURE_REFERENCE_SPEED,
    RoadParameters,
    band_noise,
    ramp,
    roughness,
    smooth_steps,
)
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.shoulders import ShoulderSensors
from smarttire.simulate.tire import TireParameters

__all__ = [
    "DEFAULT_DURATIONS",
    "QUICK_DURATIONS",
    "SCENARIOS",
    "TOP_SPEED",
    "VehicleParameters",
    "simulate_drive",
]

#: Longitudinal load transfer of a front wheel per g of acceleration [-].
LONGITUDINAL_TRANSFER = 0.15
#: Lateral load transfer per degree of slip angle [1/deg].
LATERAL_TRANSFER = 0.03
#: The highest speed a scenario reaches (speed-ramp) [m/s].
TOP_SPEED = 100.0 * KMH


@dataclass(frozen=True)
class VehicleParameters:
    """The vehicle a drive's wheel is on.

    Attributes
    ----------
    longitudinal_transfer : float
        Load transfer of the wheel per g of forward acceleration, ``ΔF/F =
        -k_x·a_x/g`` [-]. For a front wheel ``k_x = h/b`` (centre of gravity
        height over its distance to the rear axle; rigid-body pitch balance),
        which differs from car to car with the height and the wheelbase.
    lateral_transfer : float
        Load transfer per degree of slip angle, ``ΔF/F = k_y·α`` [1/deg] (the
        roll moment of the lateral force over the track width, per degree of
        the slip angle that makes it).
    speed_error : float
        Relative error of the wheel-speed channel [-]: the ``speed`` channel
        reads ``(1 + e)`` times the true speed (kept in ``speed_true``). An
        ABS wheel-speed sensor measures the wheel's angular speed; the vehicle
        turns it into road speed with a nominal rolling radius, which is off
        by about ±1 % with the tyre's size tolerance, wear and pressure.
    """

    longitudinal_transfer: float = LONGITUDINAL_TRANSFER
    lateral_transfer: float = LATERAL_TRANSFER
    speed_error: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> VehicleParameters:
        """Build from :meth:`to_dict`'s output."""
        return cls(**values)

Profiles = dict[str, Any]
Base = dict[str, float]
_Builder = Callable[[np.ndarray, float, np.random.Generator, Base], Profiles]


def _base_profiles(t: np.ndarray, rng: np.random.Generator, base: Base) -> Profiles:
    # "load" is the dynamic load (with the road's), "load_static" the
    # quasi-static label; builders scale both by the same factors (_scale).
    low = base["roughness_low"]
    road = (roughness(t, base["roughness"], rng) if low <= 0.0 else
            roughness(t, base["roughness"], rng, cutoff=base["roughness_high"], low=low))
    return {
        "load": base["load"] * (1.0 + road),
        "load_static": np.full(t.size, base["load"]),
        "pressure": np.full(t.size, base["pressure"]),
        "tread_depth": np.full(t.size, base["tread_depth"]),
        "speed": np.full(t.size, base["speed"]),
        "slip_angle": np.zeros(t.size),
        "temperature": np.full(t.size, base["temperature"]),
    }


def _scale(out: Profiles, *factors: Any) -> None:
    """Multiply the dynamic and the quasi-static load by ``factors``, in order
    (the dynamic load's product is then the same, bit for bit, as before)."""
    for name in ("load", "load_static"):
        value = out[name]
        for factor in factors:
            value = value * factor
        out[name] = value


def _straight(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    out["speed"] = base["speed"] * (1.0 + 0.02 * np.sin(2 * np.pi * t / max(T, 1.0)))
    out["slip_angle"] = 0.2 * roughness(t, 1.0, rng, cutoff=0.5)
    return out


def _load_steps(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    factors = np.array([1.0, 1.2, 0.8, 1.3, 0.9])
    times = T * np.arange(factors.size) / factors.size
    _scale(out, smooth_steps(t, times, factors, rise=0.5))
    return out


def _speed_ramp(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    knots_t = T * np.array([0.0, 0.1, 0.6, 0.75, 0.85, 1.0])
    knots_v = np.array([30.0, 30.0, 100.0, 100.0, 40.0, 40.0]) * KMH
    speed = ramp(t, knots_t, knots_v)
    out["speed"] = speed
    acc = np.gradient(speed, t) if t.size > 1 else np.zeros_like(t)
    _scale(out, 1.0 - base["longitudinal_transfer"] * acc / G)
    return out


def _slip_sweep(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    phase = t / T
    out["slip_angle"] = 6.0 * np.interp(phase, [0, 0.25, 0.75, 1.0], [0.0, 1.0, -1.0, 0.0])
    return out


def _cornering(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    times = T * np.array([0.0, 0.1, 0.25, 0.35, 0.5])
    steps = smooth_steps(t, times, np.array([0.0, 3.0, 0.0, -3.0, 0.0]), rise=0.3)
    sine = np.where(t >= 0.6 * T, 3.0 * np.sin(2 * np.pi * 0.5 * (t - 0.6 * T)), 0.0)
    alpha = steps + sine
    out["slip_angle"] = alpha
    _scale(out, 1.0 + base["lateral_transfer"] * alpha)
    return out


def _mixed(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    knots_t = T * np.array([0.0, 0.1, 0.3, 0.45, 0.55, 0.7, 0.85, 1.0])
    knots_v = np.array([40.0, 40.0, 90.0, 90.0, 50.0, 70.0, 70.0, 45.0]) * KMH
    speed = ramp(t, knots_t, knots_v)
    acc = np.gradient(speed, t) if t.size > 1 else np.zeros_like(t)
    times = T * np.array([0.0, 0.2, 0.5, 0.8])
    load_f = smooth_steps(t, times, np.array([1.0, 1.15, 0.9, 1.25]), rise=0.5)
    alpha = 2.5 * np.sin(2 * np.pi * 0.3 * t) * smooth_steps(
        t, T * np.array([0.0, 0.15, 0.9]), np.array([0.0, 1.0, 0.0]), rise=1.0)
    out["speed"] = speed
    out["slip_angle"] = alpha
    _scale(out, load_f, 1.0 - base["longitudinal_transfer"] * acc / G,
           1.0 + base["lateral_transfer"] * alpha)
    out["temperature"] = base["temperature"] + 15.0 * (1.0 - np.exp(-t / 40.0))
    return out


_BUILDERS: dict[str, _Builder] = {
    "straight": _straight,
    "load-steps": _load_steps,
    "speed-ramp": _speed_ramp,
    "slip-sweep": _slip_sweep,
    "cornering": _cornering,
    "mixed": _mixed,
}

#: Names of the scenarios.
SCENARIOS: tuple[str, ...] = tuple(_BUILDERS)
#: Default duration of each scenario [s].
DEFAULT_DURATIONS: dict[str, float] = {
    "straight": 20.0, "load-steps": 30.0, "speed-ramp": 30.0, "slip-sweep": 30.0,
    "cornering": 30.0, "mixed": 60.0,
}
#: Shorter durations, for quick worlds and smoke tests [s].
QUICK_DURATIONS: dict[str, float] = {
    "straight": 6.0, "load-steps": 10.0, "speed-ramp": 10.0, "slip-sweep": 10.0,
    "cornering": 10.0, "mixed": 15.0,
}
_OVERRIDES = {
    "load": 5000.0, "pressure": 220.0, "tread_depth": 8.0, "speed": 60.0 * KMH,
    "roughness": 0.03, "temperature": 25.0,
}


def simulate_drive(
    scenario: str,
    *,
    seed: int = 0,
    duration: float | None = None,
    sample_rate: float = 10000.0,
    tire: TireParameters | None = None,
    sensor: SensorParameters | None = None,
    shoulders: ShoulderSensors | None = None,
    camber: float = 0.0,
    road: RoadParameters | None = None,
    vehicle: VehicleParameters | None = None,
    **overrides: float,
) -> Recording:
    """Simulate a named drive.

    Parameters
    ----------
    scenario : str
        One of :data:`SCENARIOS`.
    seed : int
        Seed of every random draw (road, sensor); same seed, same data.
    duration : float, optional
        [s]; default :data:`DEFAULT_DURATIONS`.
    sample_rate : float
        [Hz].
    tire, sensor : optional
        Tyre and sensor parameters.
    shoulders : ShoulderSensors, optional
        Add radial sensors on both shoulders (see
        :mod:`smarttire.simulate.shoulders`); the other channels do not change.
    camber : float
        Constant camber [deg] (positive: top of the wheel toward +y). The
        shoulder sensors feel it, and the centreline through the tyre's
        ``camber_slip`` (0 by default: not at all).
    road : RoadParameters, optional
        The road: roughness (its rms when there is no ``roughness`` override,
        and its band), the hub's vertical vibration, road texture on the
        lateral axis. Default: :class:`RoadParameters()`.
    vehicle : VehicleParameters, optional
        Load transfer coefficients and the wheel-speed channel's error.
        Default: :class:`VehicleParameters()`.
    **overrides : float
        Base values: ``load`` [N] (5000), ``pressure`` [kPa] (220),
        ``tread_depth`` [mm] (8), ``speed`` [m/s] (16.7; scenarios with a speed
        profile ignore it), ``roughness`` (the road's, 0.03 by default:
        relative rms of the dynamic load, in ``load_dynamic`` only),
        ``temperature`` [°C] (25).

    Returns
    -------
    Recording
        With the truth per sample — ``load`` the quasi-static load,
        ``load_dynamic`` the load with the road's dynamic part (see the module
        docstring) — and ``scenario``, ``seed``, ``tire``, ``sensor``,
        ``road``, ``vehicle`` in the metadata.

    Examples
    --------
    >>> rec = simulate_drive("straight", duration=1.0, sample_rate=2000.0)
    >>> bool(np.all(rec["load"] == 5000.0)), bool(np.std(rec["load_dynamic"]) > 50.0)
    (True, True)

    Raises
    ------
    ValueError
        For an unknown scenario or a non-positive duration or sample rate.
    TypeError
        For an unknown override.
    """
    if scenario not in _BUILDERS:
        raise ValueError(f"unknown scenario {scenario!r}; choose one of {', '.join(SCENARIOS)}")
    unknown = set(overrides) - set(_OVERRIDES)
    if unknown:
        raise TypeError(f"unknown override(s) {', '.join(sorted(unknown))}; "
                        f"allowed: {', '.join(_OVERRIDES)}")
    T = DEFAULT_DURATIONS[scenario] if duration is None else float(duration)
    if not T > 0 or not sample_rate > 0:
        raise ValueError("duration and sample_rate must be positive")
    road = road or RoadParameters()
    vehicle = vehicle or VehicleParameters()
    base = {**_OVERRIDES, "roughness": float(road.roughness),
            **{k: float(v) for k, v in overrides.items()}}
    band = road.roughness_band
    context = {
        **base,
        "roughness_low": 0.0 if band is None else float(band[0]),
        "roughness_high": 0.0 if band is None else float(band[1]),
        "longitudinal_transfer": float(vehicle.longitudinal_transfer),
        "lateral_transfer": float(vehicle.lateral_transfer),
    }
    rng = np.random.default_rng(seed)
    # the fourth stream (road vibrations) is spawned after the first three,
    # which are therefore the same as before it existed
    road_rng, sensor_rng, phase_rng, vibration_rng = rng.spawn(4)
    t = np.arange(round(T * sample_rate)) / sample_rate
    inputs = _BUILDERS[scenario](t, T, road_rng, context)
    floor = 0.1 * base["load"]
    inputs["load"] = np.maximum(inputs["load"], floor)
    static = np.maximum(inputs.pop("load_static"), floor)
    if shoulders is not None or camber != 0.0:
        inputs["camber"] = np.full(t.size, float(camber))
    hub_rng, texture_rng = vibration_rng.spawn(2)
    hub_acc_z = None
    if road.hub_vibration > 0.0:
        hub_acc_z = band_noise(t.size, sample_rate, road.hub_vibration_band,
                               road.hub_vibration, hub_rng)
    vibration = None
    if road.texture > 0.0:
        vibration = np.zeros((t.size, 3))
        vibration[:, 2] = band_noise(t.size, sample_rate, road.texture_band, road.texture,
                                     texture_rng) * (inputs["speed"] / TEXTURE_REFERENCE_SPEED)
    meta: dict[str, Any] = {"scenario": scenario, "seed": int(seed), "duration": T,
                            "base": base, "road": road.to_dict(), "vehicle": vehicle.to_dict()}
    if camber != 0.0:
        meta["camber"] = float(camber)
    return simulate_inputs(
        t, inputs, sample_rate=sample_rate, tire=tire, sensor=sensor, rng=sensor_rng,
        theta0=float(phase_rng.uniform(0.0, 2.0 * np.pi)), hub_lateral=True, metadata=meta,
        shoulders=shoulders, labels={"load": static}, speed_error=vehicle.speed_error,
        hub_acc_z=hub_acc_z, vibration=vibration,
        history=f"simulate_drive({scenario!r}, seed={seed}, duration={T:g})",
    )
