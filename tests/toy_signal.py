"""A small closed-form stand-in for an in-tyre signal, for unit tests of the
segmentation and features that must not depend on the simulator.

The radial reading is v²/R outside the patch and falls smoothly to 0 inside it
(a raised-cosine dip of the patch's length, with a peak before and after);
the tangential reading has a Gaussian peak at the leading edge and an opposite
one at the trailing edge. Speed may vary: the wheel angle is the integral of
v/R, so revolutions get shorter as the speed grows.
"""

from __future__ import annotations

import numpy as np

from smarttire.recording import Recording

RADIUS = 0.31
PATCH = 0.12  # m


def toy_recording(
    duration: float = 2.0,
    sample_rate: float = 10_000.0,
    speed: float | tuple[float, float] = 16.0,
    noise: float = 0.0,
    offset: float = 0.0,
    seed: int = 0,
    lateral_gain: float = 0.0,
) -> tuple[Recording, np.ndarray]:
    """A toy recording and the true patch centre times [s].

    ``speed`` is constant or a (start, end) linear ramp [m/s].
    """
    rng = np.random.default_rng(seed)
    t = np.arange(int(duration * sample_rate)) / sample_rate
    v0, v1 = (speed, speed) if np.isscalar(speed) else speed  # type: ignore[misc]
    v = v0 + (v1 - v0) * t / duration
    # Wheel angle from the speed; it starts at π, half a turn before a patch.
    angle = np.cumsum(v / RADIUS) / sample_rate + np.pi
    half = PATCH / 2 / RADIUS  # half patch in radians
    phase = np.mod(angle, 2 * np.pi) - np.pi  # in [-π, π), 0 at the patch centre
    level = v**2 / RADIUS
    dip = np.where(np.abs(phase) < 1.5 * half, 0.5 * (1 + np.cos(np.pi * phase / (1.5 * half))),
                   0.0)
    bumps = 0.6 * (np.exp(-(((np.abs(phase) - 1.6 * half) / (0.25 * half)) ** 2)))
    radial = level * (1 - dip + bumps) + 9.81 * np.cos(angle)
    tangential = level * 0.8 * (
        np.exp(-(((phase + half) / (0.2 * half)) ** 2))
        - np.exp(-(((phase - half) / (0.2 * half)) ** 2))
    ) + 9.81 * np.sin(angle)
    lateral = lateral_gain * level * np.where(np.abs(phase) < half, phase / half, 0.0)
    channels = {
        "time": t,
        "acc_radial": radial + offset + noise * rng.standard_normal(t.size),
        "acc_tangential": tangential + noise * rng.standard_normal(t.size),
        "acc_lateral": lateral + noise * rng.standard_normal(t.size),
    }
    # Patch centres where the phase is 0: angle = π + 2πk.
    k = np.arange(np.ceil((angle[0] - np.pi) / (2 * np.pi)),
                  np.floor((angle[-1] - np.pi) / (2 * np.pi)) + 1)
    centres = np.interp(np.pi + 2 * np.pi * k, angle, t)
    # Only patches that lie wholly inside the recording.
    margin = PATCH / np.interp(centres, t, v)
    centres = centres[(centres - margin > t[0]) & (centres + margin < t[-1])]
    rec = Recording(channels, sample_rate, {"pressure": 220.0,
                                            "tire": {"outer_radius": RADIUS}})
    return rec, centres
