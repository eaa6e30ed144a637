"""Steady conditions, as on a rig: :func:`simulate_condition`."""

from __future__ import annotations

import numpy as np

from smarttire.recording import Recording
from smarttire.simulate.engine import simulate_inputs
from smarttire.simulate.road import roughness
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.shoulders import ShoulderSensors
from smarttire.simulate.tire import TireModel, TireParameters

__all__ = ["simulate_condition"]


def simulate_condition(
    load: float,
    pressure: float,
    tread_depth: float = 8.0,
    slip_angle: float = 0.0,
    speed: float = 16.7,
    n_revolutions: int = 20,
    *,
    sample_rate: float = 10000.0,
    tire: TireParameters | None = None,
    sensor: SensorParameters | None = None,
    seed: int = 0,
    roughness_rms: float = 0.0,
    temperature: float = 25.0,
    shoulders: ShoulderSensors | None = None,
    camber: float = 0.0,
) -> Recording:
    """One steady condition: constant load, pressure, tread, slip angle and speed.

    The recording starts with the sensor at the top of the wheel and holds
    ``n_revolutions + 1`` patch passages, so ``n_revolutions`` whole
    revolutions from one patch centre to the next.

    Parameters
    ----------
    load : float
        Vertical load [N].
    pressure : float
        Inflation pressure [kPa].
    tread_depth : float
        Remaining tread depth [mm].
    slip_angle : float
        [deg].
    speed : float
        Wheel centre speed [m/s].
    n_revolutions : int
        Whole revolutions to record.
    sample_rate : float
        [Hz].
    tire, sensor : optional
        Tyre and sensor parameters.
    seed : int
        Seed of all random draws.
    roughness_rms : float
        Relative rms load variation from the road (0: a smooth rig drum) [-];
        it is in ``load_dynamic``, not in the ``load`` label (the commanded load).
    temperature : float
        Sensor temperature [°C].
    shoulders : ShoulderSensors, optional
        Add radial sensors on both shoulders (see
        :mod:`smarttire.simulate.shoulders`); the other channels do not change.
    camber : float
        Camber [deg] (positive: top of the wheel toward +y), also written as
        the metadata constant ``camber`` when not 0. The shoulder sensors feel
        it, and the centreline through the tyre's ``camber_slip`` (0 for the
        default tyre).

    Returns
    -------
    Recording
        Truth in the ``load``, ``slip_angle``, ``tread_depth``, ``pressure`` and
        ``speed`` columns, and ``load_dynamic`` (the same as ``load`` on a
        smooth rig); ``tire``, ``sensor``, ``scenario`` ("condition") and
        ``seed`` in the metadata.

    Examples
    --------
    Ten revolutions at 5 kN, 220 kPa and 60 km/h, 2° of slip:

    >>> rec = simulate_condition(5000.0, 220.0, slip_angle=2.0, speed=60 / 3.6,
    ...                          n_revolutions=10, sample_rate=5000.0)
    >>> float(rec["load"][0]), float(rec["slip_angle"][0])
    (5000.0, 2.0)
    >>> peak_g = float(rec["acc_radial"].max()) / 9.81   # the patch edges' radial peaks
    >>> bool(peak_g > 100.0)
    True
    """
    if load <= 0 or pressure <= 0 or speed <= 0 or n_revolutions < 1 or sample_rate <= 0:
        raise ValueError("load, pressure, speed, n_revolutions and sample_rate must be positive")
    tire = tire or TireParameters()
    rng = np.random.default_rng(seed)
    road_rng, sensor_rng = rng.spawn(2)
    r_e = float(TireModel(tire).rolling_radius(load, pressure, tread_depth, speed))
    duration = (n_revolutions + 1) * 2.0 * np.pi * r_e / speed
    n = int(np.ceil(duration * sample_rate))
    t = np.arange(n) / sample_rate
    load_t = load * (1.0 + roughness(t, roughness_rms, road_rng)) if roughness_rms else load
    inputs = {
        "load": load_t, "pressure": pressure, "tread_depth": tread_depth, "speed": speed,
        "slip_angle": slip_angle, "temperature": temperature,
    }
    if shoulders is not None or camber != 0.0:
        inputs["camber"] = camber
    meta = {"scenario": "condition", "seed": int(seed), "pressure": float(pressure),
            "tread_depth": float(tread_depth)}
    if camber != 0.0:
        meta["camber"] = float(camber)
    return simulate_inputs(
        t, inputs, sample_rate=sample_rate, tire=tire, sensor=sensor, rng=sensor_rng,
        hub_lateral=False, metadata=meta, shoulders=shoulders,
        labels={"load": load} if roughness_rms else None,
        history=(f"simulate_condition(load={load:g}, pressure={pressure:g}, "
                 f"tread_depth={tread_depth:g}, slip_angle={slip_angle:g}, speed={speed:g}, "
                 f"n_revolutions={n_revolutions}, seed={seed})"),
    )
