from __future__ import annotations

import numpy as np

from smarttire.signal import double_integrate_periodic, resample_uniform
from smarttire.simulate import SensorParameters, TireModel, simulate_condition


def revolution(load: float, pressure: float, tread: float, slip: float = 0.0,
               speed: float = 16.7, channel: str = "acc_radial", n_points: int = 1024,
               k: int = 2, sample_rate: float = 10000.0) -> tuple[np.ndarray, float]:
    """Noise-free revolution ``k`` (patch centre to patch centre) of ``channel``,
    resampled to ``n_points``, and its period [s]."""
    rec = simulate_condition(load, pressure, tread, slip, speed, 4,
                             sensor=SensorParameters.ideal(), sample_rate=sample_rate)
    st = TireModel().state(load, pressure, tread, speed)
    omega = speed / float(st.rolling_radius)
    # the sensor starts at θ = π; patch centres at θ = 2πk
    t0 = (2 * np.pi * k - np.pi) / omega
    period = 2 * np.pi / omega
    return resample_uniform(rec.time, rec[channel], t0, t0 + period, n_points), period


def radial_feature(load: float, pressure: float, tread: float) -> float:
    acc, period = revolution(load, pressure, tread)
    return float(double_integrate_periodic(acc, period).max())


def sensitivity(lo: float, hi: float) -> float:
    """(value at one end - value at the other) / smaller value [%]."""
    return abs(hi - lo) / min(abs(lo), abs(hi)) * 100.0
