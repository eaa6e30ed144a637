"""A four-wheel vehicle: one drive, four tyres, the load transfer between them.

Every method of smarttire is calibrated on a rig campaign per tyre. A vehicle
gives what a rig cannot: four tyres that carry one weight between them, and
the accelerations that move it from wheel to wheel. This module simulates that:
a :class:`Vehicle` (mass, centre of gravity, wheelbase, track, roll stiffness
split) on four tyres of one world (:func:`~smarttire.simulate.world.draw_world`:
one tyre type, one road, one sensor part type), each tyre with its own sensor
unit, driven through a random :func:`drive_profile` of cruising, accelerating,
braking and cornering.

Loads (quasi-static, rigid body on a level road; Gillespie, *Fundamentals of
Vehicle Dynamics*, 1992, chapters 2 and 8):

- static: the front axle carries ``m·g·b/L`` (``b`` the CG's distance to the
  rear axle), the rear ``m·g·a/L``; each axle's load splits left/right by the
  CG's lateral offset ``y``: left share ``1/2 + y/t``;
- longitudinal transfer: ``ΔF_z = m·a_x·h/L`` from the front axle to the rear
  (half per wheel);
- lateral transfer: ``ΔF_z = m·a_y·h/t`` from the left wheels to the right
  for ``a_y > 0`` (a left turn, ISO 8855), the front axle taking the share
  ``roll_split_front`` of it (its share of the roll stiffness), the rear the rest.

Each wheel's slip angle is the one whose lateral force carries the wheel's
share of ``m·a_y`` (``F_y = F_z·a_y/g``, linear in the tyre's cornering
stiffness); the wheels' speeds differ by the yaw rate over the track.

Labels, as every drive: ``load`` is the quasi-static load above, and
``load_dynamic`` that times ``1 + r(t)`` with ``r`` the road's relative
dynamic load, independent per wheel.

The vehicle's CAN channels are written **into each wheel's recording**, on its
time base: ``vehicle_acc_longitudinal`` and ``vehicle_acc_lateral`` [m/s²] (the ESC's inertial
sensor, with noise, held at the bus's 100 Hz) and ``steering_angle`` [deg]
(road-wheel angle, kinematic), beside each wheel's own ``speed`` (its ABS
channel, with the wheel-speed error). Why there and not in a separate file:
the four recordings are then each complete on one clock (a logger that
stamps the tyre sensor and the bus together), so a command given four
recordings can check that they overlap in time and agree in speed from the
recordings alone, and every reader and channel map applies unchanged; the
price is three channels stored four times.

Units: SI, loads [N], angles [deg], pressure [kPa].
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.constants import G
from smarttire.recording import Recording
from smarttire.simulate.road import band_noise, roughness
from smarttire.simulate.scenarios import TOP_SPEED
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.tire import TireModel
from smarttire.simulate.world import World, draw_world

__all__ = [
    "CAN_CHANNELS",
    "CAN_RATE",
    "WHEELS",
    "DriveProfile",
    "Vehicle",
    "draw_vehicle",
    "drive_profile",
    "simulate_vehicle",
    "total_load",
    "wheel_loads",
    "wheel_sensor",
    "write_vehicle",
]

#: Wheel positions: front left, front right, rear left, rear right.
WHEELS = ("FL", "FR", "RL", "RR")
#: The vehicle's bus channels in each recording, and their units.
CAN_CHANNELS = {"vehicle_acc_longitudinal": "m/s^2", "vehicle_acc_lateral": "m/s^2",
                "steering_angle": "deg"}
#: Rate at which the bus channels are refreshed (held between) [Hz].
CAN_RATE = 100.0
#: Noise of the bus's acceleration channels, rms [m/s²].
CAN_ACC_NOISE = 0.05
#: Slowest and fastest speed of a drive [m/s] (about 30 and 110 km/h).
MIN_SPEED, MAX_SPEED = 8.0, max(TOP_SPEED, 30.0)
#: Largest slip angle a drive asks of a tyre [deg].
MAX_SLIP = 6.0
#: Default and ``--quick`` drive durations [s].
DEFAULT_DURATION, QUICK_DURATION = 60.0, 20.0


@dataclass(frozen=True)
class Vehicle:
    """A passenger car as far as its wheel loads go.

    Attributes
    ----------
    mass : float
        [kg], with driver and load.
    cg_to_front : float
        Distance of the centre of gravity behind the front axle, ``a`` [m].
    cg_height : float
        ``h`` [m].
    cg_lateral : float
        Left of the centreline, ``y`` [m].
    wheelbase : float
        ``L`` [m].
    track : float
        ``t`` [m], both axles.
    roll_split_front : float
        The front axle's share of the lateral load transfer [-] (its share of
        the roll stiffness; 0.5–0.65 for most cars, more for a front-heavy one).
    """

    mass: float = 1600.0
    cg_to_front: float = 1.2
    cg_height: float = 0.55
    cg_lateral: float = 0.0
    wheelbase: float = 2.7
    track: float = 1.55
    roll_split_front: float = 0.55

    def __post_init__(self) -> None:
        if not (self.mass > 0 and self.wheelbase > 0 and self.track > 0 and self.cg_height > 0):
            raise ValueError("mass, wheelbase, track and cg_height must be positive")
        if not 0.0 < self.cg_to_front < self.wheelbase:
            raise ValueError("the centre of gravity must lie between the axles")
        if not 0.0 <= self.roll_split_front <= 1.0:
            raise ValueError("roll_split_front must lie in [0, 1]")

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {k: float(v) for k, v in dataclasses.asdict(self).items()}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> Vehicle:
        """From :meth:`to_dict`."""
        return cls(**{k: float(v) for k, v in values.items()})


def wheel_loads(vehicle: Vehicle, ax: Any, ay: Any) -> dict[str, np.ndarray]:
    """Quasi-static load of each wheel [N] at accelerations ``ax``, ``ay`` [m/s²].

    Examples
    --------
    >>> v = Vehicle()
    >>> loads = wheel_loads(v, 0.0, 0.0)
    >>> round(float(sum(loads.values())) / G, 6)
    1600.0
    >>> braking = wheel_loads(v, -5.0, 0.0)
    >>> bool(braking["FL"] > loads["FL"] and braking["RL"] < loads["RL"])
    True
    """
    m, L, t, h = vehicle.mass, vehicle.wheelbase, vehicle.track, vehicle.cg_height
    ax = np.asarray(ax, dtype=np.float64)
    ay = np.asarray(ay, dtype=np.float64)
    a = vehicle.cg_to_front
    front = m * G * (L - a) / L - m * ax * h / L
    rear = m * G * a / L + m * ax * h / L
    left = 0.5 + vehicle.cg_lateral / t
    lateral = m * ay * h / t
    rho = vehicle.roll_split_front
    return {
        "FL": front * left - rho * lateral,
        "FR": front * (1.0 - left) + rho * lateral,
        "RL": rear * left - (1.0 - rho) * lateral,
        "RR": rear * (1.0 - left) + (1.0 - rho) * lateral,
    }


@dataclass(frozen=True)
class DriveProfile:
    """A drive's vehicle motion on a uniform time grid.

    Attributes
    ----------
    time : ndarray
        [s], from 0.
    speed : ndarray
        Speed of the vehicle's centre [m/s].
    ax, ay : ndarray
        Longitudinal and lateral acceleration [m/s²] (``ax`` the derivative of
        ``speed``).
    """

    time: np.ndarray
    speed: np.ndarray
    ax: np.ndarray
    ay: np.ndarray


def _smooth(x: np.ndarray, width: int) -> np.ndarray:
    """Moving average of ``width`` samples, edges held (limits the jerk)."""
    if width <= 1:
        return x
    padded = np.concatenate([np.full(width, x[0]), x, np.full(width, x[-1])])
    kernel = np.full(width, 1.0 / width)
    return np.convolve(padded, kernel, mode="same")[width:-width]


def drive_profile(duration: float, rng: np.random.Generator, rate: float = CAN_RATE
                  ) -> DriveProfile:
    """A random drive: cruising, accelerating, braking and corners, one after another.

    Events are drawn until ``duration`` is filled: cruise 2–6 s; accelerate
    at 0.8–2.5 m/s² for 2–5 s; brake at 1.5–4.5 m/s² for 1.5–4 s; a corner
    with a half-sine lateral acceleration of ±1.5–5 m/s² over 3–8 s (a third
    of them while braking or accelerating gently). The speed stays within
    :data:`MIN_SPEED`–:data:`MAX_SPEED` (an acceleration that would leave it
    becomes a cruise). The accelerations are smoothed over 0.3 s (no step
    jerk).
    """
    if not duration > 0:
        raise ValueError("duration must be positive")
    n = max(2, round(duration * rate))
    t = np.arange(n) / rate
    ax = np.zeros(n)
    ay = np.zeros(n)
    k = 0
    v = float(rng.uniform(12.0, 25.0))
    while k < n:
        kind = rng.choice(["cruise", "accelerate", "brake", "corner"], p=[0.25, 0.25, 0.2, 0.3])
        if kind == "cruise":
            m, a_x = int(rng.uniform(2.0, 6.0) * rate), 0.0
        elif kind == "accelerate":
            m, a_x = int(rng.uniform(2.0, 5.0) * rate), float(rng.uniform(0.8, 2.5))
        elif kind == "brake":
            m, a_x = int(rng.uniform(1.5, 4.0) * rate), -float(rng.uniform(1.5, 4.5))
        else:
            m = int(rng.uniform(3.0, 8.0) * rate)
            a_x = float(rng.uniform(-1.0, 0.8)) if rng.uniform() < 1 / 3 else 0.0
            peak = float(rng.uniform(1.5, 5.0)) * (1.0 if rng.uniform() < 0.5 else -1.0)
            m = min(m, n - k)
            ay[k:k + m] = peak * np.sin(np.pi * np.arange(m) / max(m, 1))
        m = max(1, min(m, n - k))
        if not MIN_SPEED <= v + a_x * m / rate <= MAX_SPEED:
            a_x = 0.0
        ax[k:k + m] = a_x
        v += a_x * m / rate
        k += m
    width = max(1, round(0.3 * rate))
    ax = _smooth(ax, width)
    ay = _smooth(ay, width)
    v0 = float(np.clip(v - np.sum(ax) / rate, MIN_SPEED, MAX_SPEED))
    speed = v0 + np.concatenate([[0.0], np.cumsum(0.5 * (ax[1:] + ax[:-1]) / rate)])
    speed = np.clip(speed, 0.8 * MIN_SPEED, 1.05 * MAX_SPEED)
    ax = np.gradient(speed, t)
    return DriveProfile(t, speed, ax, ay)


def draw_vehicle(rng: np.random.Generator) -> Vehicle:
    """A passenger car: 1500–2300 kg, 50–58 % on the front axle, CG 0.45–0.65 m
    high and up to 2 cm off the centreline, wheelbase 2.5–3.0 m, track
    1.50–1.65 m, the front axle taking 50–65 % of the lateral transfer."""
    wheelbase = float(rng.uniform(2.5, 3.0))
    front_share = float(rng.uniform(0.50, 0.58))
    return Vehicle(
        mass=float(rng.uniform(1500.0, 2300.0)),
        cg_to_front=wheelbase * (1.0 - front_share),
        cg_height=float(rng.uniform(0.45, 0.65)),
        cg_lateral=float(rng.uniform(-0.02, 0.02)),
        wheelbase=wheelbase,
        track=float(rng.uniform(1.50, 1.65)),
        roll_split_front=float(rng.uniform(0.50, 0.65)),
    )


def wheel_sensor(world: World, wheel: str) -> SensorParameters:
    """The sensor unit of ``wheel``: the world's part type (noise, range,
    resolution, resonance), its own unit (static errors from its own seed,
    misalignment and gain errors drawn again within the part's spread)."""
    k = WHEELS.index(wheel)
    base = world.sensor
    seed = np.random.SeedSequence([int(world.seed), 0xCA7, k]).generate_state(1)[0]
    rng = np.random.default_rng(int(seed))
    mis = max((abs(float(x)) for x in base.misalignment), default=0.0)
    gain = max((abs(float(x)) for x in base.gain_error), default=0.0)
    limit_mis = max(mis, 0.5)
    limit_gain = max(gain, 0.005)

    def three(limit: float) -> tuple[float, float, float]:
        x = rng.uniform(-limit, limit, 3)
        return float(x[0]), float(x[1]), float(x[2])

    return dataclasses.replace(
        base, name=f"{base.name} ({wheel})", unit_seed=int(seed) & 0x7FFFFFFF,
        misalignment=three(limit_mis), gain_error=three(limit_gain),
    )


def _can(x: np.ndarray, time: np.ndarray, profile_time: np.ndarray) -> np.ndarray:
    """A bus channel at sample times: the value of the last bus frame (held)."""
    idx = np.clip(np.searchsorted(profile_time, time, side="right") - 1, 0, x.size - 1)
    return x[idx]


def simulate_vehicle(
    world: World,
    vehicle: Vehicle,
    duration: float,
    *,
    seed: int = 0,
    profile: DriveProfile | None = None,
    start: float = 0.0,
    pressure: float | None = None,
    tread_depth: float | None = None,
) -> dict[str, Recording]:
    """The four wheels' recordings of one drive.

    Parameters
    ----------
    world : World
        The tyre, road, sensor part type, sample rate and drive conditions
        (pressure, tread depth, temperature) of all four wheels.
    vehicle : Vehicle
    duration : float
        [s].
    seed : int
        Seeds the drive profile (unless ``profile``), each wheel's road and
        sensor noise.
    profile : DriveProfile, optional
        The vehicle's motion (default: :func:`drive_profile` from ``seed``).
    start : float
        Clock time of the first sample [s] (the recordings' ``time`` starts
        there; a longer drive is simulated in pieces with it).
    pressure, tread_depth : float, optional
        Override the world's drive pressure [kPa] and tread depth [mm].

    Returns
    -------
    dict of str to Recording
        By wheel (:data:`WHEELS`): the wheel's channels, its ``load`` and
        ``load_dynamic`` labels, and the bus channels (:data:`CAN_CHANNELS`);
        ``wheel``, ``vehicle`` (the truth) and ``world`` in the metadata.
    """
    from smarttire.simulate.engine import simulate_inputs

    rng = np.random.default_rng([int(seed), 0x7EC])
    profile_rng, can_rng, *wheel_rngs = rng.spawn(2 + len(WHEELS))
    if profile is None:
        profile = drive_profile(duration, profile_rng)
    rate = world.sample_rate
    t = np.arange(round(duration * rate)) / rate
    if t.size < 2:
        raise ValueError("the drive is shorter than two samples")
    pt = profile.time
    speed = np.interp(t, pt, profile.speed)
    ax = np.interp(t, pt, profile.ax)
    ay = np.interp(t, pt, profile.ay)
    loads = wheel_loads(vehicle, ax, ay)
    model = TireModel(world.tire)
    p = float(world.drive.pressure if pressure is None else pressure)
    tread = float(world.drive.tread_depth if tread_depth is None else tread_depth)
    road = world.road
    band = road.roughness_band
    speed_error = float(world.vehicle.speed_error)
    yaw = ay / np.maximum(speed, 1.0)
    noise_x, noise_y = (CAN_ACC_NOISE * can_rng.standard_normal(pt.size) for _ in range(2))
    can = {
        "vehicle_acc_longitudinal": _can(profile.ax + noise_x, t, pt),
        "vehicle_acc_lateral": _can(profile.ay + noise_y, t, pt),
        "steering_angle": _can(np.degrees(vehicle.wheelbase * profile.ay
                                          / np.maximum(profile.speed, 1.0) ** 2), t, pt),
    }
    out: dict[str, Recording] = {}
    for k, wheel in enumerate(WHEELS):
        road_rng, sensor_rng, phase_rng, hub_rng, tol_rng = wheel_rngs[k].spawn(5)
        static = np.maximum(loads[wheel], 0.05 * vehicle.mass * G / 4.0)
        if band is None:
            r = roughness(t, road.roughness, road_rng)
        else:
            r = roughness(t, road.roughness, road_rng, cutoff=band[1], low=band[0])
        dynamic = static * (1.0 + r)
        side = 1.0 if wheel.endswith("L") else -1.0
        v_wheel = speed - side * yaw * vehicle.track / 2.0
        c_alpha = model.state(static, p, tread, v_wheel, lateral=False).cornering_stiffness
        slip = np.degrees(static * ay / G / np.maximum(c_alpha, 1.0))
        slip = np.clip(slip, -MAX_SLIP, MAX_SLIP)
        inputs = {"load": dynamic, "pressure": p, "tread_depth": tread, "speed": v_wheel,
                  "slip_angle": slip, "temperature": world.drive.temperature}
        if world.camber != 0.0:
            inputs["camber"] = np.full(t.size, float(world.camber))
        hub_acc_z = None
        if road.hub_vibration > 0.0:
            hub_acc_z = band_noise(t.size, rate, road.hub_vibration_band, road.hub_vibration,
                                   hub_rng)
        # each wheel's ABS channel: the vehicle's conversion error and the
        # tyre's own size tolerance (±0.2 %)
        tolerance = float(tol_rng.uniform(-0.002, 0.002))
        meta = {"scenario": "vehicle", "seed": int(seed), "wheel": wheel, "duration": duration,
                "vehicle": vehicle.to_dict(), "start": float(start),
                "world": {"seed": world.seed, "attempt": world.attempt},
                "road": road.to_dict()}
        rec = simulate_inputs(
            t, inputs, sample_rate=rate, tire=world.tire, sensor=wheel_sensor(world, wheel),
            rng=sensor_rng, theta0=float(phase_rng.uniform(0.0, 2.0 * np.pi)),
            hub_lateral=True, metadata=meta, labels={"load": static},
            speed_error=(1.0 + speed_error) * (1.0 + tolerance) - 1.0, hub_acc_z=hub_acc_z,
            history=f"simulate_vehicle({wheel}, seed={seed}, duration={duration:g})",
        )
        channels = {name: np.asarray(rec[name]) for name in rec.channels}
        keep = np.clip(np.searchsorted(t, channels["time"]), 0, t.size - 1)  # dropouts
        channels["time"] = channels["time"] + float(start)
        for name, values in can.items():
            channels[name] = values[keep]
        units = dict(rec.metadata.get("units", {}))
        units.update(CAN_CHANNELS)
        metadata = {**rec.metadata, "units": units}
        out[wheel] = Recording(channels, rate, metadata, list(rec.history))
    return out


def write_vehicle(
    outdir: str | os.PathLike[str],
    seed: int = 0,
    quick: bool = False,
    fmt: str = "parquet",
    *,
    campaigns: bool = False,
    echo: Callable[[str], None] | None = None,
    duration: float | None = None,
) -> dict[str, Path]:
    """Draw a world and a vehicle from ``seed`` and write one drive's four recordings.

    Writes ``OUTDIR/FL.<fmt>`` … ``RR.<fmt>`` and ``OUTDIR/vehicle.json``
    (the vehicle, the world's seed, the files: the truth, for evaluation);
    with ``campaigns`` also each tyre's rig campaign with its own sensor unit
    in ``OUTDIR/campaign_FL/`` … (the ``quick`` design when ``quick``).
    """
    from smarttire import io
    from smarttire.simulate.campaign import FORMATS, write_campaign

    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    say = echo or (lambda line: None)
    world = draw_world(seed)
    vehicle = draw_vehicle(np.random.default_rng([int(seed), 0xCA2]))
    T = float(duration if duration is not None else (QUICK_DURATION if quick
                                                     else DEFAULT_DURATION))
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    recs = simulate_vehicle(world, vehicle, T, seed=seed)
    paths: dict[str, Path] = {}
    for wheel, rec in recs.items():
        paths[wheel] = Path(io.write(rec, out / f"{wheel}.{fmt}"))
        say(f"wrote {paths[wheel]} ({wheel}, {rec.duration:.1f} s, mean load "
            f"{float(np.mean(rec['load'])):.0f} N)")
    if campaigns:
        design = "quick" if quick else "default"
        for k, wheel in enumerate(WHEELS):
            folder = out / f"campaign_{wheel}"
            write_campaign(folder, seed=world.seeds["campaign"] + k, fmt=fmt, design=design,
                           sample_rate=world.sample_rate, tire=world.tire,
                           sensor=wheel_sensor(world, wheel), progress=False,
                           temperature=world.rig.temperature)
            paths[f"campaign_{wheel}"] = folder
            say(f"wrote {folder} (the {design} rig campaign of {wheel}'s tyre and sensor)")
    truth = {"vehicle": vehicle.to_dict(), "world_seed": int(seed), "tire_size": world.tire.size,
             "pressure": float(world.drive.pressure), "duration": T,
             "files": {w: p.name for w, p in paths.items()}}
    path = out / "vehicle.json"
    from smarttire.io._files import write_json

    write_json(path, truth)
    paths["vehicle"] = path
    say(f"wrote {path} (mass {vehicle.mass:.0f} kg, CG {vehicle.cg_height:.2f} m high, "
        f"{vehicle.cg_to_front:.2f} m behind the front axle; {world.tire.size} at "
        f"{world.drive.pressure:.0f} kPa)")
    return paths


def total_load(recordings: dict[str, Recording], name: str = "load") -> np.ndarray:
    """Sum of the four wheels' ``name`` channel, sample by sample [N]."""
    n = min(recordings[w].n_samples for w in WHEELS)
    return np.sum([np.asarray(recordings[w][name])[:n] for w in WHEELS], axis=0)

