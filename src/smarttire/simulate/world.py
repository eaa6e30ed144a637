"""Randomized worlds: a tyre, a sensor part, a road, a vehicle and a rig, drawn from a seed.

Every accuracy figure measured on one simulated tyre, one sensor part and one
road says little about the next tyre. A *world* is one draw of everything a
real installation can differ in; :func:`draw_world` makes it from a seed, and
:func:`write_world` writes its rig campaign and its drives, so that a model
can be calibrated on the campaign and judged on the drives of the same world.

What varies (:class:`WorldRanges` holds the distributions; uniform unless
said otherwise):

- **tyre**: the size, one of :data:`SIZES` (common passenger sizes from
  185/65R15 to 275/40R20), sets the outer radius, liner radius and width
  (:func:`tire_for_size`) and what the stiffnesses scale with; around that,
  the vertical stiffness, its pressure dependence, the cornering stiffness,
  the relaxation length and the tread compliance each spread ±15 %; the
  carcass damping follows a rolling resistance coefficient of 0.006–0.015;
  camber −2…+1°, felt by the centreline through ``camber_slip`` 0.02–0.06.
- **sensor part**: white noise 0.05–1 g rms (log-uniform), 1/f noise, static
  offset, offset random walk and temperature coefficient; misalignment up to
  2° about each axis; gain error ±3 % per axis; cross-axis coupling up to
  2 %; range 200–2000 g (log-uniform), 12–16 bits; sample rate 5–20 kHz
  (log-uniform); the glued patch's mounting resonance 2–6 kHz, Q 5–20.
- **road and vehicle**: dynamic load 1–4 % rms band-passed over 1–2 to
  10–15 Hz; the hub's vertical vibration and the road texture on the lateral
  axis (0.05–0.5 g rms each, log-uniform); the wheel-speed channel's error
  ±1 %; the load transfer coefficients ±30 % around the scenarios'; the
  drives' base load, pressure, tread depth and temperature.
- **rig**: the campaign's seed (its speeds) and room temperature.

The effects behind these are documented where they live
(:mod:`~smarttire.simulate.tire`, :mod:`~smarttire.simulate.sensor`,
:mod:`~smarttire.simulate.road`, :class:`~smarttire.simulate.scenarios.VehicleParameters`);
all are off in the defaults, so :func:`default_world` is the simulator's
default world, bit for bit.

A draw that is unphysical (:func:`world_problems`: a contact patch longer
than a quarter of the circumference, a tyre deflected past 40 % of its
section height, a sensor range under :data:`RANGE_MARGIN` times the
centripetal acceleration at the top speed, too few samples over the shortest
contact patch) is redrawn from the sub-seed ``[seed, attempt]``; the world
keeps the reasons (:attr:`World.redraws`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from smarttire.constants import KMH, G
from smarttire.recording import Recording
from smarttire.simulate.campaign import FORMATS, SPEEDS, write_campaign
from smarttire.simulate.road import RoadParameters
from smarttire.simulate.scenarios import (
    DEFAULT_DURATIONS,
    QUICK_DURATIONS,
    SCENARIOS,
    TOP_SPEED,
    VehicleParameters,
    simulate_drive,
)
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.tire import TireModel, TireParameters

__all__ = [
    "SIZES",
    "DriveConditions",
    "RigParameters",
    "World",
    "WorldRanges",
    "default_world",
    "draw_world",
    "load_world",
    "parse_size",
    "simulate_world_drive",
    "table3_sensitivities",
    "tire_for_size",
    "world_problems",
    "write_world",
]

#: Common passenger-car tyre sizes, 185/65R15 to 275/40R20.
SIZES: tuple[str, ...] = (
    "185/65R15", "195/65R15", "205/55R16", "205/60R16", "215/55R17", "215/60R16",
    "225/45R17", "225/50R17", "225/55R17", "225/60R16", "235/45R18", "235/55R18",
    "245/40R19", "245/45R18", "255/40R19", "255/45R19", "265/40R20", "275/40R20",
)
#: Rubber and plies between the liner and the bottom of the undertread [m]
#: (the default 225/60R16: outer 338.2 mm, liner 316.2 mm, 8 + 2 mm of tread).
CARCASS_THICKNESS = 0.012
#: A part's range must hold this many times the free-rolling centripetal
#: acceleration at the top speed [-]. The radial axis reads about the
#: centripetal level over most of the turn; the patch-edge peaks (up to about
#: 3.6 times it) may clip at the highest speeds, as on a real part chosen so.
RANGE_MARGIN = 2.0
#: A tyre deflected more than this share of its section height is near its rim [-].
MAX_DEFLECTION_FRACTION = 0.4
#: Fewest samples over the shortest contact patch at the top speed [-].
MIN_CONTACT_SAMPLES = 8
#: Highest speed of a campaign or a drive [m/s].
WORLD_TOP_SPEED = max(float(SPEEDS.max()) * KMH, TOP_SPEED)
#: The paper's campaign grid ends (Singh & Taheri, section 3): load [N], pressure [kPa].
CAMPAIGN_LOADS = (3600.0, 6700.0)
CAMPAIGN_PRESSURES = (200.0, 241.0)

_SIZE = re.compile(r"^\s*(\d{3})\s*/\s*(\d{2})\s*Z?R\s*(\d{2})\s*$", re.IGNORECASE)
_REFERENCE = TireParameters()


def parse_size(size: str) -> tuple[float, float, float]:
    """Section width [mm], aspect ratio [%] and rim diameter [in] of a size designation.

    Examples
    --------
    >>> parse_size("225/60R16")
    (225.0, 60.0, 16.0)
    """
    m = _SIZE.match(size)
    if m is None:
        raise ValueError(f"not a tyre size designation like 225/60R16: {size!r}")
    return float(m.group(1)), float(m.group(2)), float(m.group(3))


def _rhyne(width_mm: float, rim_in: float, pressure: float) -> float:
    """Rhyne's (2005) vertical stiffness of a radial tyre [kgf/mm], used only as a ratio.

    ``K = 0.00028·p·√(S_N·D_R) + 3.45`` with ``p`` [kPa], section width ``S_N``
    and rim diameter ``D_R`` [mm] (T. B. Rhyne, "Development of a vertical
    stiffness relationship for belted radial tires", Tire Science and
    Technology 33 (2005) 136–155).
    """
    return 0.00028 * pressure * math.sqrt(width_mm * rim_in * 25.4) + 3.45


def tire_for_size(
    size: str,
    *,
    stiffness: float = 1.0,
    pressure_dependence: float = 1.0,
    cornering: float = 1.0,
    relaxation: float = 1.0,
    tread_compliance: float = 1.0,
    carcass_damping: float = 0.0,
    camber_slip: float = 0.0,
) -> TireParameters:
    """Tyre parameters for a size designation, scaled from the default 225/60R16.

    Outer radius ``D/2 + W·AR`` from the designation, liner radius
    :data:`CARCASS_THICKNESS` and the new tread and undertread inside it,
    section width ``W`` and the contact width in the default's proportion.
    What the size implies: the translation and flattening stiffnesses scale
    with Rhyne's vertical stiffness relation between the two sizes
    (:func:`_rhyne` at the reference pressure), the tread's brush stiffness
    per unit length with the contact width (cornering stiffness per unit
    width), the lateral relaxation length with the outer radius. The keyword
    factors multiply those (1: what the size implies); ``tread_compliance``
    divides the tread's compression modulus, ``pressure_dependence`` multiplies
    both stiffnesses' pressure exponents.

    Examples
    --------
    >>> t = tire_for_size("225/60R16")
    >>> round(t.outer_radius, 4), round(t.liner_radius, 4), t.width
    (0.3382, 0.3162, 0.225)
    >>> t.sidewall_stiffness == TireParameters().sidewall_stiffness
    True
    """
    w, aspect, rim = parse_size(size)
    ref = _REFERENCE
    w0, _, rim0 = parse_size(ref.size)
    outer = rim * 0.0254 / 2.0 + w * aspect / 100.0 * 1e-3
    liner = outer - CARCASS_THICKNESS - (ref.new_tread_depth + ref.undertread) * 1e-3
    k_ratio = _rhyne(w, rim, ref.nominal_pressure) / _rhyne(w0, rim0, ref.nominal_pressure)
    return dataclasses.replace(
        ref,
        size=size,
        outer_radius=outer,
        liner_radius=liner,
        width=w * 1e-3,
        contact_width=ref.contact_width * w / w0,
        sidewall_stiffness=ref.sidewall_stiffness * k_ratio * stiffness,
        flattening_stiffness=ref.flattening_stiffness * k_ratio * stiffness,
        sidewall_pressure_exponent=ref.sidewall_pressure_exponent * pressure_dependence,
        flattening_pressure_exponent=ref.flattening_pressure_exponent * pressure_dependence,
        tread_stiffness=ref.tread_stiffness * w / w0 * cornering,
        lateral_relaxation_length=(ref.lateral_relaxation_length * outer / ref.outer_radius
                                   * relaxation),
        tread_modulus=ref.tread_modulus / tread_compliance,
        carcass_damping=carcass_damping,
        camber_slip=camber_slip,
    )


@dataclass(frozen=True)
class DriveConditions:
    """Base values of a world's drives (the ``simulate_drive`` overrides).

    Attributes
    ----------
    load : float
        Static wheel load [N].
    pressure : float
        Inflation pressure [kPa].
    tread_depth : float
        Remaining tread depth [mm].
    temperature : float
        Ambient (sensor) temperature [°C].
    """

    load: float = 5000.0
    pressure: float = 220.0
    tread_depth: float = 8.0
    temperature: float = 25.0

    def to_dict(self) -> dict[str, float]:
        """As the overrides of :func:`~smarttire.simulate.scenarios.simulate_drive`."""
        return {k: float(v) for k, v in dataclasses.asdict(self).items()}


@dataclass(frozen=True)
class RigParameters:
    """The rig a world's campaign is run on.

    Attributes
    ----------
    temperature : float
        Room (sensor) temperature on the rig [°C].
    """

    temperature: float = 25.0

    def to_dict(self) -> dict[str, float]:
        """JSON-ready dict."""
        return {"temperature": float(self.temperature)}


@dataclass(frozen=True)
class WorldRanges:
    """The distributions a world is drawn from: ``(low, high)`` of a uniform draw,
    log-uniform where the docstring of :mod:`smarttire.simulate.world` says so.

    Attributes
    ----------
    sizes : tuple of str
        Tyre sizes, drawn with equal chances.
    spread : float
        Relative spread (±) of vertical stiffness, its pressure dependence,
        cornering stiffness, relaxation length and tread compliance [-].
    rolling_resistance : tuple
        Rolling resistance coefficient; carcass damping ``λ = f_r·R`` [-].
    camber, camber_slip : tuple
        [deg], [deg/deg].
    white_noise, pink_noise, offset : tuple
        [g] (noises log-uniform).
    offset_random_walk, offset_temperature : tuple
        [g/√s], [g/°C] (log-uniform).
    misalignment, gain_error : float
        Largest misalignment about each axis [deg], largest gain error [-].
    cross_axis : tuple
        Standard deviation of the cross-axis coupling [-].
    range_g : tuple
        Full scale [g] (log-uniform).
    resolution_bits : tuple of int
        Word length, inclusive.
    sample_rate : tuple
        [Hz] (log-uniform, rounded to 100 Hz).
    resonance_frequency, resonance_q : tuple
        [Hz], [-].
    roughness, roughness_low, roughness_high : tuple
        Dynamic load rms [-] and its band's edges [Hz].
    hub_vibration, texture : tuple
        [g] (log-uniform).
    transfer_spread : float
        Relative spread (±) of the load transfer coefficients [-].
    speed_error : float
        Largest wheel-speed channel error [-].
    drive_load, drive_pressure, drive_tread, drive_temperature : tuple
        [N], [kPa], [mm], [°C].
    rig_temperature : tuple
        [°C].
    max_attempts : int
        Draws before giving up.
    """

    sizes: tuple[str, ...] = SIZES
    spread: float = 0.15
    rolling_resistance: tuple[float, float] = (0.006, 0.015)
    camber: tuple[float, float] = (-2.0, 1.0)
    camber_slip: tuple[float, float] = (0.02, 0.06)
    white_noise: tuple[float, float] = (0.05, 1.0)
    pink_noise: tuple[float, float] = (0.02, 0.3)
    offset: tuple[float, float] = (0.2, 2.0)
    offset_random_walk: tuple[float, float] = (0.005, 0.05)
    offset_temperature: tuple[float, float] = (0.005, 0.05)
    misalignment: float = 2.0
    gain_error: float = 0.03
    cross_axis: tuple[float, float] = (0.0, 0.02)
    range_g: tuple[float, float] = (200.0, 2000.0)
    resolution_bits: tuple[int, int] = (12, 16)
    sample_rate: tuple[float, float] = (5000.0, 20000.0)
    resonance_frequency: tuple[float, float] = (2000.0, 6000.0)
    resonance_q: tuple[float, float] = (5.0, 20.0)
    roughness: tuple[float, float] = (0.01, 0.04)
    roughness_low: tuple[float, float] = (1.0, 2.0)
    roughness_high: tuple[float, float] = (10.0, 15.0)
    hub_vibration: tuple[float, float] = (0.05, 0.5)
    texture: tuple[float, float] = (0.05, 0.5)
    transfer_spread: float = 0.3
    speed_error: float = 0.01
    drive_load: tuple[float, float] = (4500.0, 5500.0)
    drive_pressure: tuple[float, float] = (205.0, 235.0)
    drive_tread: tuple[float, float] = (3.0, 8.0)
    drive_temperature: tuple[float, float] = (5.0, 35.0)
    rig_temperature: tuple[float, float] = (18.0, 30.0)
    max_attempts: int = 50


@dataclass(frozen=True)
class World:
    """One world: everything a campaign and its drives are simulated with.

    Attributes
    ----------
    seed : int
        The seed it was drawn from.
    tire : TireParameters
    sensor : SensorParameters
        One part (``unit_seed`` fixed): the campaign and the drives share it.
    road : RoadParameters
    vehicle : VehicleParameters
    drive : DriveConditions
        Base load, pressure, tread depth and temperature of the drives.
    rig : RigParameters
    sample_rate : float
        [Hz], of the campaign and the drives.
    camber : float
        The vehicle's static camber in the drives [deg]; the rig runs at 0.
    factors : dict
        The tyre's drawn spread factors (``stiffness``, ``pressure_dependence``,
        ``cornering``, ``relaxation``, ``tread_compliance``) and the
        ``rolling_resistance`` coefficient behind ``carcass_damping``.
    seeds : dict
        Seeds of the campaign (``"campaign"``) and of each scenario's drive.
    attempt : int
        Which draw this is (0: the first was physical).
    redraws : tuple of str
        Why each earlier draw was rejected.
    """

    seed: int
    tire: TireParameters
    sensor: SensorParameters
    road: RoadParameters
    vehicle: VehicleParameters
    drive: DriveConditions
    rig: RigParameters
    sample_rate: float
    camber: float
    factors: dict[str, float] = field(default_factory=dict)
    seeds: dict[str, int] = field(default_factory=dict)
    attempt: int = 0
    redraws: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every parameter (and a ``summary`` of derived numbers)."""
        return {
            "seed": int(self.seed),
            "attempt": int(self.attempt),
            "redraws": list(self.redraws),
            "sample_rate": float(self.sample_rate),
            "camber": float(self.camber),
            "tire": self.tire.to_dict(),
            "sensor": self.sensor.to_dict(),
            "road": self.road.to_dict(),
            "vehicle": self.vehicle.to_dict(),
            "drive": self.drive.to_dict(),
            "rig": self.rig.to_dict(),
            "factors": {k: float(v) for k, v in self.factors.items()},
            "seeds": {k: int(v) for k, v in self.seeds.items()},
            "summary": self.parameters(),
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> World:
        """Build from :meth:`to_dict`'s output (``summary`` and ``written`` are ignored)."""
        return cls(
            seed=int(values["seed"]),
            tire=TireParameters.from_dict(values["tire"]),
            sensor=SensorParameters.from_dict(values["sensor"]),
            road=RoadParameters.from_dict(values["road"]),
            vehicle=VehicleParameters.from_dict(values["vehicle"]),
            drive=DriveConditions(**values["drive"]),
            rig=RigParameters(**values["rig"]),
            sample_rate=float(values["sample_rate"]),
            camber=float(values["camber"]),
            factors={k: float(v) for k, v in values.get("factors", {}).items()},
            seeds={k: int(v) for k, v in values.get("seeds", {}).items()},
            attempt=int(values.get("attempt", 0)),
            redraws=tuple(values.get("redraws", ())),
        )

    def parameters(self) -> dict[str, float | str]:
        """Flat dict of the drawn parameters and a few derived numbers (for tables).

        Derived at 5000 N, 220 kPa, 8 mm, 60 km/h: ``vertical_stiffness``
        [N/m], ``cornering_stiffness`` [N/rad], ``contact_length`` [m]. A
        range, resolution or resonance the part does not have is 0.
        """
        t, s, r, v, d = self.tire, self.sensor, self.road, self.vehicle, self.drive
        w, aspect, rim = parse_size(t.size)
        st = TireModel(t).state(5000.0, 220.0, 8.0, 60.0 * KMH)
        band = r.roughness_band or (0.0, 3.0)
        out: dict[str, float | str] = {
            "size": t.size, "width_mm": w, "aspect": aspect, "rim_in": rim,
            "outer_radius": t.outer_radius,
            "vertical_stiffness": float(st.vertical_stiffness),
            "cornering_stiffness": float(st.cornering_stiffness),
            "contact_length": float(st.contact_length),
            **{f"tire_{k}": float(x) for k, x in self.factors.items()},
            "relaxation_length": t.lateral_relaxation_length,
            "carcass_damping": t.carcass_damping, "camber": self.camber,
            "camber_slip": t.camber_slip,
            "white_noise": s.white_noise, "pink_noise": s.pink_noise, "offset": s.offset,
            "offset_random_walk": s.offset_random_walk,
            "offset_temperature": s.offset_temperature,
            **{f"misalignment_{a}": float(x) for a, x in zip("rtl", s.misalignment, strict=True)},
            "misalignment_max": float(np.max(np.abs(s.misalignment))),
            **{f"gain_error_{a}": float(x) for a, x in zip("rtl", s.gain_error, strict=True)},
            "cross_axis": s.cross_axis,
            "range_g": float(s.range) if s.range is not None else 0.0,
            "resolution_bits": float(s.resolution_bits or 0),
            "sample_rate": self.sample_rate,
            "resonance_frequency": float(s.resonance_frequency or 0.0),
            "resonance_q": s.resonance_q if s.resonance_frequency else 0.0,
            "roughness": r.roughness, "roughness_low": float(band[0]),
            "roughness_high": float(band[1]),
            "hub_vibration": r.hub_vibration, "texture": r.texture,
            "longitudinal_transfer": v.longitudinal_transfer,
            "lateral_transfer": v.lateral_transfer, "speed_error": v.speed_error,
            "drive_load": d.load, "drive_pressure": d.pressure,
            "drive_tread_depth": d.tread_depth, "drive_temperature": d.temperature,
            "rig_temperature": self.rig.temperature, "attempt": float(self.attempt),
        }
        return out


def _derived_seeds(seed: int) -> dict[str, int]:
    """Seeds of the sensor part, the campaign and each scenario's drive, from ``seed``."""
    names = ("sensor", "campaign", *SCENARIOS)
    state = np.random.SeedSequence([int(seed), 0x5EED]).generate_state(len(names))
    return {name: int(x) & 0x7FFFFFFF for name, x in zip(names, state, strict=True)}


def default_world(seed: int = 0) -> World:
    """The simulator's defaults as a world: every effect of the worlds off.

    Its campaign and drives are those of ``write_campaign`` and
    ``simulate_drive`` with their default parameters, bit for bit (given the
    same seeds and sample rate).
    """
    return World(
        seed=int(seed), tire=TireParameters(), sensor=SensorParameters(),
        road=RoadParameters(), vehicle=VehicleParameters(), drive=DriveConditions(),
        rig=RigParameters(), sample_rate=10000.0, camber=0.0,
        seeds=_derived_seeds(seed),
    )


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _draw(rng: np.random.Generator, seed: int, ranges: WorldRanges) -> World:
    """One draw of every parameter, in a fixed order (tyre, sensor, road, vehicle, rig)."""
    q = ranges
    u = lambda lohi: float(rng.uniform(*lohi))  # noqa: E731
    spread = lambda: float(rng.uniform(1.0 - q.spread, 1.0 + q.spread))  # noqa: E731
    seeds = _derived_seeds(seed)

    size = str(q.sizes[int(rng.integers(len(q.sizes)))])
    factors = {
        "stiffness": spread(), "pressure_dependence": spread(), "cornering": spread(),
        "relaxation": spread(), "tread_compliance": spread(),
        "rolling_resistance": u(q.rolling_resistance),
    }
    camber = u(q.camber)
    camber_slip = u(q.camber_slip)
    outer = tire_for_size(size).outer_radius
    tire = tire_for_size(
        size, stiffness=factors["stiffness"],
        pressure_dependence=factors["pressure_dependence"], cornering=factors["cornering"],
        relaxation=factors["relaxation"], tread_compliance=factors["tread_compliance"],
        carcass_damping=factors["rolling_resistance"] * outer,
        camber_slip=camber_slip,
    )

    sample_rate = round(_log_uniform(rng, *q.sample_rate) / 100.0) * 100.0

    def three(limit: float) -> tuple[float, float, float]:
        x = rng.uniform(-limit, limit, 3)
        return float(x[0]), float(x[1]), float(x[2])

    sensor = SensorParameters(
        name="world sensor part",
        range=_log_uniform(rng, *q.range_g),
        resolution_bits=int(rng.integers(q.resolution_bits[0], q.resolution_bits[1] + 1)),
        white_noise=_log_uniform(rng, *q.white_noise),
        pink_noise=_log_uniform(rng, *q.pink_noise),
        offset=u(q.offset),
        offset_random_walk=_log_uniform(rng, *q.offset_random_walk),
        offset_temperature=_log_uniform(rng, *q.offset_temperature),
        sensitivity_error=0.0,
        cross_axis=u(q.cross_axis),
        unit_seed=seeds["sensor"],
        misalignment=three(q.misalignment),
        gain_error=three(q.gain_error),
        resonance_frequency=u(q.resonance_frequency),
        resonance_q=u(q.resonance_q),
    )

    road = RoadParameters(
        roughness=u(q.roughness),
        roughness_band=(u(q.roughness_low), u(q.roughness_high)),
        hub_vibration=_log_uniform(rng, *q.hub_vibration) * G,
        texture=_log_uniform(rng, *q.texture) * G,
    )
    t = VehicleParameters()
    vehicle = VehicleParameters(
        longitudinal_transfer=t.longitudinal_transfer * u((1 - q.transfer_spread,
                                                           1 + q.transfer_spread)),
        lateral_transfer=t.lateral_transfer * u((1 - q.transfer_spread, 1 + q.transfer_spread)),
        speed_error=u((-q.speed_error, q.speed_error)),
    )
    drive = DriveConditions(load=u(q.drive_load), pressure=u(q.drive_pressure),
                            tread_depth=u(q.drive_tread), temperature=u(q.drive_temperature))
    rig = RigParameters(temperature=u(q.rig_temperature))
    return World(seed=int(seed), tire=tire, sensor=sensor, road=road, vehicle=vehicle,
                 drive=drive, rig=rig, sample_rate=float(sample_rate), camber=camber,
                 factors=factors, seeds=seeds)


def world_problems(world: World) -> list[str]:
    """Why a world is unphysical (empty: it is not).

    Checked at the ends of the campaign's grid (:data:`CAMPAIGN_LOADS`,
    :data:`CAMPAIGN_PRESSURES`) and at :data:`WORLD_TOP_SPEED`:

    - the contact patch at the highest load and lowest pressure, new tread,
      must be shorter than a quarter of the circumference;
    - the deflection there must stay under :data:`MAX_DEFLECTION_FRACTION`
      of the section height;
    - the sensor's range must hold :data:`RANGE_MARGIN` times the
      free-rolling centripetal acceleration ``Ω²·R_liner`` at the top speed;
    - the shortest patch (lowest load, highest pressure, worn tread) must
      span :data:`MIN_CONTACT_SAMPLES` samples at the top speed.
    """
    t = world.tire
    model = TireModel(t)
    problems = []
    w, aspect, _ = parse_size(t.size)
    section = w * aspect / 100.0 * 1e-3
    big = model.state(CAMPAIGN_LOADS[1], CAMPAIGN_PRESSURES[0], t.new_tread_depth,
                      float(SPEEDS.min()) * KMH, lateral=False)
    quarter = 0.5 * math.pi * t.outer_radius
    if float(big.contact_length) > quarter:
        problems.append(f"contact patch {float(big.contact_length):.3f} m longer than a "
                        f"quarter of the circumference ({quarter:.3f} m)")
    if float(big.deflection) > MAX_DEFLECTION_FRACTION * section:
        problems.append(f"deflection {1e3 * float(big.deflection):.1f} mm over "
                        f"{100 * MAX_DEFLECTION_FRACTION:.0f} % of the section height "
                        f"({1e3 * section:.0f} mm)")
    v = WORLD_TOP_SPEED
    r_e = float(model.rolling_radius(CAMPAIGN_LOADS[0], CAMPAIGN_PRESSURES[1], 2.0, v))
    centripetal = (v / r_e) ** 2 * t.liner_radius / G
    s = world.sensor
    if s.range is not None and s.range < RANGE_MARGIN * centripetal:
        problems.append(f"sensor range {s.range:.0f} g under {RANGE_MARGIN:g} × the "
                        f"centripetal {centripetal:.0f} g at {v / KMH:.0f} km/h")
    small = model.state(CAMPAIGN_LOADS[0], CAMPAIGN_PRESSURES[1], 2.0, v, lateral=False)
    samples = float(small.contact_length) / v * world.sample_rate
    if samples < MIN_CONTACT_SAMPLES:
        problems.append(f"{samples:.1f} samples over the shortest contact patch at "
                        f"{v / KMH:.0f} km/h (fewer than {MIN_CONTACT_SAMPLES})")
    return problems


def draw_world(seed: int, ranges: WorldRanges | None = None) -> World:
    """Draw a world from ``seed``; unphysical draws are redrawn.

    Draw ``k`` comes from ``numpy.random.default_rng([seed, k])``; the first
    for which :func:`world_problems` finds nothing is returned, with the
    reasons for the earlier ones in :attr:`World.redraws`.

    Parameters
    ----------
    seed : int
        Non-negative.
    ranges : WorldRanges, optional
        The distributions (default: :class:`WorldRanges()`).

    Raises
    ------
    ValueError
        For a negative seed, or when no draw in ``ranges.max_attempts`` is physical.

    Examples
    --------
    >>> w = draw_world(3)
    >>> w == draw_world(3) and w.sensor.unit_seed == draw_world(3).sensor.unit_seed
    True
    >>> 5000.0 <= w.sample_rate <= 20000.0
    True
    """
    if int(seed) < 0:
        raise ValueError(f"the seed must be non-negative, not {seed}")
    ranges = ranges or WorldRanges()
    redraws: list[str] = []
    for attempt in range(ranges.max_attempts):
        world = _draw(np.random.default_rng([int(seed), attempt]), int(seed), ranges)
        problems = world_problems(world)
        if not problems:
            return dataclasses.replace(world, attempt=attempt, redraws=tuple(redraws))
        redraws.append(f"draw {attempt}: " + "; ".join(problems))
    raise ValueError(f"no physical world in {ranges.max_attempts} draws from seed {seed}; "
                     f"the last: {redraws[-1]}")


def table3_sensitivities(tire: TireParameters) -> dict[str, float]:
    """The paper's Table 3 sensitivities of the liner's peak radial deflection [%].

    From the tyre model (no signal): the liner's deflection is the ring
    translation plus the local flattening (what the double-integrated
    radial acceleration measures; the tread's compression is outside the
    liner). ``load``: its change from 3600 to 6700 N at 220 kPa; ``pressure``:
    from 241 to 200 kPa at 5150 N; both at 5 mm and 60 km/h, relative to the
    smaller value. The paper (Singh & Taheri, Table 3) gives 80–90 % and
    10–15 %.

    Examples
    --------
    >>> s = table3_sensitivities(TireParameters())
    >>> 80 < s["load"] < 90 and 10 < s["pressure"] < 15
    True
    """
    model = TireModel(tire)

    def liner(load: float, pressure: float) -> float:
        st = model.state(load, pressure, 5.0, 60.0 * KMH, lateral=False)
        return float(st.ring_translation + st.local_deflection)

    def pct(a: float, b: float) -> float:
        return abs(b - a) / min(abs(a), abs(b)) * 100.0

    return {"load": pct(liner(3600.0, 220.0), liner(6700.0, 220.0)),
            "pressure": pct(liner(5150.0, 241.0), liner(5150.0, 200.0))}


def simulate_world_drive(
    world: World, scenario: str, *, seed: int | None = None, duration: float | None = None
) -> Recording:
    """One drive of ``world``: its tyre, sensor part, road, vehicle, camber and base
    conditions, at its sample rate, with its seed for ``scenario`` unless ``seed``."""
    return simulate_drive(
        scenario, seed=world.seeds[scenario] if seed is None else int(seed),
        duration=duration, sample_rate=world.sample_rate, tire=world.tire,
        sensor=world.sensor, camber=world.camber, road=world.road, vehicle=world.vehicle,
        load=world.drive.load, pressure=world.drive.pressure,
        tread_depth=world.drive.tread_depth, temperature=world.drive.temperature,
    )


def write_world(
    outdir: str | os.PathLike[str],
    seed: int,
    quick: bool = False,
    fmt: str = "parquet",
    *,
    echo: Callable[[str], None] | None = None,
    world: World | None = None,
    rig_cambers: Sequence[float] = (),
) -> dict[str, Path]:
    """Draw the world of ``seed`` and write it: ``world.json``, ``campaign/``, ``drives/``.

    Parameters
    ----------
    outdir : path
        Folder to write (created if needed).
    seed : int
        The world's seed (:func:`draw_world`).
    quick : bool
        The ``quick`` campaign design and :data:`~smarttire.simulate.scenarios.QUICK_DURATIONS`
        instead of the ``default`` design and the scenarios' own durations.
    fmt : str
        File format of the recordings (one of ``campaign.FORMATS``).
    echo : callable, optional
        Called with one line per thing written.
    world : World, optional
        Write this world instead of drawing it from ``seed``.
    rig_cambers : sequence of float
        Cambers [deg] of conditions added to the rig campaign
        (:func:`~smarttire.simulate.campaign.campaign_design`); none by default,
        as a rig that does not tilt the wheel. The drives do not change.

    Returns
    -------
    dict of str to pathlib.Path
        ``world`` (world.json), ``campaign`` (the folder, with its
        ``campaign.csv``) and one entry per scenario (its drive).

    Notes
    -----
    The same seed writes the same parquet and csv files byte for byte. An
    ``mf4`` file's header carries the time it was written (the MDF start
    time stamps), so its bytes differ from run to run while the recordings
    read back from it are equal.
    """
    if fmt not in FORMATS:
        raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
    from smarttire import __version__, io
    from smarttire.simulate.engine import SIMULATOR_VERSION

    say = echo or (lambda line: None)
    world = world or draw_world(seed)
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    design = "quick" if quick else "default"
    durations = QUICK_DURATIONS if quick else DEFAULT_DURATIONS
    paths: dict[str, Path] = {}

    record = world.to_dict()
    record["written"] = {"quick": bool(quick), "format": fmt, "design": design,
                         **({"rig_cambers": [float(c) for c in rig_cambers]}
                            if len(rig_cambers) else {}),
                         "durations": {k: float(durations[k]) for k in SCENARIOS},
                         "simulator_version": SIMULATOR_VERSION,
                         "smarttire_version": __version__}
    path = out / "world.json"
    from smarttire.io._files import write_json

    write_json(path, record)
    paths["world"] = path
    note = f", redrawn {world.attempt}×" if world.attempt else ""
    say(f"wrote {path} (seed {world.seed}: {world.tire.size}, "
        f"{world.sample_rate / 1000:g} kHz, ±{world.sensor.range:.0f} g{note})")

    campaign_dir = out / "campaign"
    files = write_campaign(
        campaign_dir, seed=world.seeds["campaign"], fmt=fmt, design=design,
        sample_rate=world.sample_rate, tire=world.tire, sensor=world.sensor,
        progress=False, temperature=world.rig.temperature, cambers=rig_cambers,
    )
    paths["campaign"] = campaign_dir
    say(f"wrote {campaign_dir} ({len(files)} recordings of the {design} design "
        f"and campaign.csv)")

    drives = out / "drives"
    drives.mkdir(exist_ok=True)
    for scenario in SCENARIOS:
        rec = simulate_world_drive(world, scenario, duration=durations[scenario])
        rec.metadata["world"] = {"seed": world.seed, "attempt": world.attempt}
        path = io.write(rec, drives / f"{scenario}.{fmt}")
        paths[scenario] = Path(path)
        say(f"wrote {path} ({scenario}, {rec.duration:.1f} s, seed {world.seeds[scenario]})")
    return paths


def load_world(path: str | os.PathLike[str]) -> World:
    """The world of a ``world.json`` written by :func:`write_world`."""
    return World.from_dict(json.loads(Path(path).read_text()))

