"""Named drives: :func:`simulate_drive` and :data:`SCENARIOS`.

Each scenario is a set of input profiles — speed, load, slip angle,
pressure, tread depth and sensor temperature over time — fed to the same
tyre, kinematics and sensor models as a steady condition. Load varies with
road roughness (:func:`~smarttire.simulate.road.roughness`), with
longitudinal load transfer under acceleration and braking (a front wheel:
``ΔF/F = -k_x·a_x/g``), and with lateral load transfer in corners (``ΔF/F =
k_y·α``); the hub's lateral acceleration follows the lateral force.

=============  ===========================================================
scenario       what happens (defaults; ``duration`` stretches it)
=============  ===========================================================
straight       constant 60 km/h, steady load with road roughness (20 s)
load-steps     load steps of ±20–30 % (passengers, cargo), 60 km/h (30 s)
speed-ramp     30 → 100 km/h, braking to 40 km/h, with load transfer (30 s)
slip-sweep     slow triangle sweep of the slip angle over ±6° (30 s)
cornering      slip steps to ±3°, then sinusoidal steering (30 s)
mixed          all of the above at once, with the sensor warming up (60 s)
=============  ===========================================================
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from smarttire.recording import Recording
from smarttire.simulate.engine import simulate_inputs
from smarttire.simulate.road import ramp, roughness, smooth_steps
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.shoulders import ShoulderSensors
from smarttire.simulate.tire import G, TireParameters

__all__ = ["DEFAULT_DURATIONS", "SCENARIOS", "simulate_drive"]

KMH = 1.0 / 3.6
#: Longitudinal load transfer of a front wheel per g of acceleration [-].
LONGITUDINAL_TRANSFER = 0.15
#: Lateral load transfer per degree of slip angle [1/deg].
LATERAL_TRANSFER = 0.03

Profiles = dict[str, Any]
Base = dict[str, float]
_Builder = Callable[[np.ndarray, float, np.random.Generator, Base], Profiles]


def _base_profiles(t: np.ndarray, rng: np.random.Generator, base: Base) -> Profiles:
    return {
        "load": base["load"] * (1.0 + roughness(t, base["roughness"], rng)),
        "pressure": np.full(t.size, base["pressure"]),
        "tread_depth": np.full(t.size, base["tread_depth"]),
        "speed": np.full(t.size, base["speed"]),
        "slip_angle": np.zeros(t.size),
        "temperature": np.full(t.size, base["temperature"]),
    }


def _straight(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    out["speed"] = base["speed"] * (1.0 + 0.02 * np.sin(2 * np.pi * t / max(T, 1.0)))
    out["slip_angle"] = 0.2 * roughness(t, 1.0, rng, cutoff=0.5)
    return out


def _load_steps(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    factors = np.array([1.0, 1.2, 0.8, 1.3, 0.9])
    times = T * np.arange(factors.size) / factors.size
    out["load"] = out["load"] * smooth_steps(t, times, factors, rise=0.5)
    return out


def _speed_ramp(t: np.ndarray, T: float, rng: np.random.Generator, base: Base) -> Profiles:
    out = _base_profiles(t, rng, base)
    knots_t = T * np.array([0.0, 0.1, 0.6, 0.75, 0.85, 1.0])
    knots_v = np.array([30.0, 30.0, 100.0, 100.0, 40.0, 40.0]) * KMH
    speed = ramp(t, knots_t, knots_v)
    out["speed"] = speed
    acc = np.gradient(speed, t) if t.size > 1 else np.zeros_like(t)
    out["load"] = out["load"] * (1.0 - LONGITUDINAL_TRANSFER * acc / G)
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
    out["load"] = out["load"] * (1.0 + LATERAL_TRANSFER * alpha)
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
    out["load"] = out["load"] * load_f * (1.0 - LONGITUDINAL_TRANSFER * acc / G) * (
        1.0 + LATERAL_TRANSFER * alpha)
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
        Constant camber [deg] (positive: top of the wheel toward +y); only the
        shoulder sensors feel it.
    **overrides : float
        Base values: ``load`` [N] (5000), ``pressure`` [kPa] (220),
        ``tread_depth`` [mm] (8), ``speed`` [m/s] (16.7; scenarios with a speed
        profile ignore it), ``roughness`` (0.03, relative rms load variation),
        ``temperature`` [°C] (25).

    Returns
    -------
    Recording
        With the truth per sample and ``scenario``, ``seed``, ``tire``,
        ``sensor`` in the metadata.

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
    base = {**_OVERRIDES, **{k: float(v) for k, v in overrides.items()}}
    rng = np.random.default_rng(seed)
    road_rng, sensor_rng, phase_rng = rng.spawn(3)
    t = np.arange(round(T * sample_rate)) / sample_rate
    inputs = _BUILDERS[scenario](t, T, road_rng, base)
    inputs["load"] = np.maximum(inputs["load"], 0.1 * base["load"])
    if shoulders is not None:
        inputs["camber"] = np.full(t.size, float(camber))
    meta = {"scenario": scenario, "seed": int(seed), "duration": T,
            "base": base}
    return simulate_inputs(
        t, inputs, sample_rate=sample_rate, tire=tire, sensor=sensor, rng=sensor_rng,
        theta0=float(phase_rng.uniform(0.0, 2.0 * np.pi)), hub_lateral=True, metadata=meta,
        shoulders=shoulders,
        history=f"simulate_drive({scenario!r}, seed={seed}, duration={T:g})",
    )
