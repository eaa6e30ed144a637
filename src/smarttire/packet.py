"""The sensor-side split: features in the tyre, estimates in the vehicle.

Singh & Taheri's conclusion names the obstacle to a real smart tyre: the sensor
cannot afford heavy processing or radio traffic. So the work splits:

- in the tyre, :class:`SensorNode` cuts the stream into revolutions (the same
  segmentation as everywhere, :class:`smarttire.streaming.RevolutionStream`)
  and computes each revolution's features in float32 with a fixed cost
  (:func:`sensor_features`), then sends one :data:`PACKET_SIZE`-byte packet;
- in the vehicle, :class:`VehicleEstimator` turns packets into load, slip
  angle and tread depth with the calibrated model
  (:class:`smarttire.estimators.runner.ModelRunner`), with the model's
  methods whose inputs the packet carries (``Estimator.packet``).

Packet layout (little-endian, 32 bytes, ``struct`` format :data:`PACKET_STRUCT`):

=======  =======  ==========================================  ==============
offset   type     field                                       unit
=======  =======  ==========================================  ==============
0        uint16   revolution counter (wraps at 65536)         –
2        uint16   flags (bits: :data:`FLAG_BITS`)             –
4        uint32   sample counter at the patch centre          samples
8        float32  period                                      s
12       float32  contact duration (edge peak to edge peak)   s
16       float32  radial deflection                           m
20       float32  lateral deflection                          m
24       float32  lateral slope (against time)                m/s
28       uint16   pressure (0xFFFF: none)                     0.1 kPa
30       int16    temperature (-32768: none)                  0.01 °C
=======  =======  ==========================================  ==============

Operations per revolution of :func:`sensor_features` with ``n`` angle points
and ``m`` samples in the revolution (float32; a multiply-add counts 2):
the angle grid's times and its scale (ω̄/ω)² 10n (a square root, two
divisions and a few multiply-adds a point); resampling 3 axes 3·4n; the scale
applied on 2 axes 2·(n + 2·w); drift 2 axes 2·(2·w + 3n) with w the drift
window's samples; two real FFTs and inverse FFTs of n points about 2·2·(2.5·n·log₂n);
the double-integration gain 2·6·(n/2); peak and parabolic refinement 2·(n +
10); the lateral slope about 8·n·0.05 — about 66 000 for n = 512 and m = 1245
(60 km/h at 10 kHz), independent of the block size and constant per
revolution. :func:`operation_count` computes it. The segmentation costs about
8 operations per sample (smoothing, threshold, crossing).

The radio payload saved: one packet a revolution against the raw frames
(three 16-bit axes a sample): 1245 frames × 6 bytes = 7470 bytes against 32,
a ratio of 233 at 60 km/h and 10 kHz; :func:`payload_ratio` computes it.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from smarttire.estimators.model import CalibratedModel
from smarttire.estimators.runner import ModelRunner
from smarttire.features import DRIFT_WINDOW, FeatureSettings, compute_flags
from smarttire.flags import (
    FLAG_GAP,
    FLAG_NAN,
    FLAG_NO_EDGES,
    FLAG_PERIOD,
    FLAG_SATURATION,
    FLAG_SPIKE,
)
from smarttire.recording import Recording
from smarttire.revolutions import Revolutions
from smarttire.streaming import RevolutionStream

__all__ = [
    "FLAG_BITS",
    "PACKET_SIZE",
    "PACKET_STRUCT",
    "FeaturePacket",
    "SensorNode",
    "VehicleEstimator",
    "operation_count",
    "packet_methods",
    "payload_ratio",
    "sensor_features",
]

PACKET_STRUCT = struct.Struct("<HHIfffffHh")
PACKET_SIZE = PACKET_STRUCT.size
#: Flag names and their bits in the packet's flags field.
FLAG_BITS: dict[str, int] = {
    FLAG_GAP: 1 << 0,
    FLAG_PERIOD: 1 << 1,
    FLAG_NO_EDGES: 1 << 2,
    f"{FLAG_NAN}_radial": 1 << 3,
    f"{FLAG_NAN}_tangential": 1 << 4,
    f"{FLAG_NAN}_lateral": 1 << 5,
    f"{FLAG_SATURATION}_radial": 1 << 6,
    f"{FLAG_SATURATION}_tangential": 1 << 7,
    f"{FLAG_SATURATION}_lateral": 1 << 8,
    f"{FLAG_SPIKE}_radial": 1 << 9,
    f"{FLAG_SPIKE}_tangential": 1 << 10,
    f"{FLAG_SPIKE}_lateral": 1 << 11,
}
_NO_PRESSURE = 0xFFFF
_NO_TEMPERATURE = -32768


@dataclass(frozen=True)
class FeaturePacket:
    """One revolution's features, as sent by the sensor.

    Attributes mirror the packet fields (module docstring); ``flags`` is the
    comma-separated text of the per-revolution table.
    """

    revolution: int
    flags: str
    centre_sample: int
    period: float
    contact_duration: float
    radial_deflection: float
    lateral_deflection: float
    lateral_slope: float
    pressure: float
    temperature: float

    def to_bytes(self) -> bytes:
        """The 32-byte packet."""
        bits = 0
        for name in filter(None, self.flags.split(",")):
            bits |= FLAG_BITS.get(name, 0)
        pressure = (
            _NO_PRESSURE
            if not math.isfinite(self.pressure)
            else min(max(round(self.pressure * 10), 0), _NO_PRESSURE - 1)
        )
        temperature = (
            _NO_TEMPERATURE
            if not math.isfinite(self.temperature)
            else min(max(round(self.temperature * 100), -32767), 32767)
        )
        return PACKET_STRUCT.pack(
            self.revolution % 65536, bits, self.centre_sample % (1 << 32),
            self.period, self.contact_duration, self.radial_deflection,
            self.lateral_deflection, self.lateral_slope, pressure, temperature,
        )

    @classmethod
    def from_bytes(cls, data: bytes) -> FeaturePacket:
        """Decode a packet (raises ``ValueError`` when it is not 32 bytes)."""
        if len(data) != PACKET_SIZE:
            raise ValueError(f"a packet is {PACKET_SIZE} bytes, not {len(data)}")
        rev, bits, centre, period, dur, rad, lat, slope, p, temp = PACKET_STRUCT.unpack(data)
        flags = ",".join(name for name, bit in FLAG_BITS.items() if bits & bit)
        return cls(
            revolution=rev, flags=flags, centre_sample=centre, period=period,
            contact_duration=dur, radial_deflection=rad, lateral_deflection=lat,
            lateral_slope=slope,
            pressure=math.nan if p == _NO_PRESSURE else p / 10.0,
            temperature=math.nan if temp == _NO_TEMPERATURE else temp / 100.0,
        )


def _f32(x: Any) -> np.ndarray:
    return np.asarray(x, dtype=np.float32)


def sensor_features(
    time: np.ndarray,
    acc_radial: np.ndarray,
    acc_lateral: np.ndarray | None,
    revs: Revolutions,
    n_points: int = 512,
    n_drop: int = 1,
    slope_fraction: float = 0.4,
    anti_alias: bool = False,
) -> dict[str, np.ndarray]:
    """The radial and lateral features of each revolution, in float32.

    The same algorithm as :mod:`smarttire.features` (angle grid, drift
    removal, frequency-domain double integration, peak, initial slope), with
    every array operation in single precision, as a sensor's DSP would run
    it. Times are taken relative to each revolution's start, so float32 keeps
    sub-microsecond resolution however long the stream has run. With
    ``anti_alias`` each grid point is the mean of the signal over its cell
    (:class:`smarttire.features._CellMeans`: the sums of a few sample
    intervals each, which float32 keeps to its precision), else its value.

    Returns
    -------
    dict
        ``radial_deflection`` [m], ``lateral_deflection`` [m] and
        ``lateral_slope`` [m/s]: against time, the vehicle divides by the speed
        (float32 arrays, NaN without lateral data).
    """
    n_rev = revs.n_revolutions
    out = {name: np.full(n_rev, np.nan, dtype=np.float32)
           for name in ("radial_deflection", "lateral_deflection", "lateral_slope")}
    if n_rev == 0:
        return out
    frac = _f32(np.arange(n_points) / n_points)
    theta = _f32(2 * np.pi * np.arange(n_points) / n_points - np.pi)
    k = np.arange(n_points // 2 + 1, dtype=np.float32)
    for r in range(n_rev):
        start, period = float(revs.start[r]), float(revs.period[r])
        w = DRIFT_WINDOW * period
        rot = _Rotation32(float(revs.centre[r]) - start, float(revs.stop[r]) - start)
        # The grid's ends: the wheel half a turn before and after the patch.
        first, last = rot.when(np.float32(-np.pi)), rot.when(np.float32(np.pi))
        lo = int(np.searchsorted(time, start + min(0.0, float(first)) - w, side="left"))
        hi = int(np.searchsorted(time, start + max(period, float(last)) + w, side="left"))
        t_rel = _f32(time[lo:hi] - start)  # relative time: float32 is fine
        steady = frac * np.float32(period)  # the steady grid: rolled distance
        grid = rot.when(theta)  # when the wheel is at each angle
        # Onto the grid, by hand, in float32: the cells' means, or the points
        # linearly interpolated.
        sample = (_cells32(t_rel, grid) if anti_alias and n_points > 1
                  else _points32(t_rel, grid))
        omega = np.float32(2 * np.pi) * k / np.float32(period)
        with np.errstate(divide="ignore"):
            gain = np.where(k > n_drop, np.float32(-1) / (omega * omega), np.float32(0))
        scale = rot.scale(theta)
        # the drift windows' samples, and the scale there (only there: the
        # drift is measured on them alone)
        near_start = np.abs(t_rel - first) <= np.float32(w)
        near_stop = np.abs(t_rel - last) <= np.float32(w)
        scale_start = rot.scale(rot.angle(t_rel[near_start]))
        scale_stop = rot.scale(rot.angle(t_rel[near_stop]))

        def profile(x: np.ndarray) -> np.ndarray:
            return _profile32(_f32(x), sample, scale, near_start, scale_start,  # noqa: B023
                              near_stop, scale_stop, steady, gain, period)  # noqa: B023

        centre_col = round(float(rot.column(np.float32(float(revs.centre[r]) - start))) *
                           n_points)
        dur = float(revs.trailing[r] - revs.leading[r])
        half = ((dur if math.isfinite(dur) and dur > 0 else 0.1 * period) / period * n_points
                * float(rot.speed_ratio))
        c0 = int(np.clip(centre_col - half, 1, n_points - 2))
        c1 = int(np.clip(centre_col + half, 1, n_points - 2))
        radial = profile(acc_radial[lo:hi])
        out["radial_deflection"][r] = _peak32(radial, c0, c1, signed=False)
        if acc_lateral is not None:
            lat = profile(acc_lateral[lo:hi])
            out["lateral_deflection"][r] = _peak32(lat, c0, c1, signed=True)
            if math.isfinite(dur) and dur > 0:
                t0 = np.float32(float(revs.leading[r]) - start)
                sel = (grid >= t0) & (grid <= t0 + np.float32(slope_fraction * dur))
                if sel.sum() >= 3:
                    # Against time: the slope per second of travel (of the
                    # steady grid's, which is the angle's). The vehicle, which
                    # knows the speed, makes it per metre rolled.
                    x = steady[sel]
                    y = lat[sel]
                    dx = x - x.mean()
                    out["lateral_slope"][r] = (dx * (y - y.mean())).sum() / (dx * dx).sum()
    return out


class _Rotation32:
    """:class:`smarttire.features._Rotation` of one revolution in float32,
    times relative to its start: θ(τ) quadratic through the three patches."""

    def __init__(self, centre: float, stop: float) -> None:
        a, b = np.float32(centre), np.float32(stop) - np.float32(centre)
        self.centre = np.float32(centre)
        self.d = a - b
        self.s = a + b
        prod = a * b
        self.kappa = self.d * self.d / (np.float32(2) * prod)
        self.lam = self.d * self.s / (np.float32(2 * np.pi) * prod)
        self.speed_ratio = np.float32(1) + self.kappa

    def when(self, theta: Any) -> Any:
        """Time at angle θ, relative to the revolution's start [s]."""
        one = self.speed_ratio
        r = np.sqrt(one * one + self.lam * theta)
        return self.centre + np.float32(2) * theta * self.s / (
            np.float32(2 * np.pi) * (one + r))

    def angle(self, t: Any) -> Any:
        """θ at time ``t`` relative to the start [rad]."""
        x = (t - self.centre) / self.s
        return np.float32(2 * np.pi) * x * (self.speed_ratio + np.float32(0.5 * np.pi) * self.lam
                                            * x)

    def scale(self, theta: Any) -> Any:
        """(ω̄/ω)² at angle θ."""
        one = self.speed_ratio
        return np.float32(1) / (one * one + self.lam * theta)

    def column(self, t: Any) -> Any:
        """The share of a turn from the grid's start at ``t`` (relative)."""
        return np.float32(0.5) + self.angle(t) / np.float32(2 * np.pi)


def _points32(t_rel: np.ndarray, grid: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """A signal linearly interpolated at the grid's times (float32)."""
    j = np.clip(np.searchsorted(t_rel, grid, side="right") - 1, 0, max(t_rel.size - 2, 0))
    step = t_rel[j + 1] - t_rel[j]
    wgt = np.clip((grid - t_rel[j]) / np.where(step > 0, step, np.float32(1)), 0, 1)

    def sample(x: np.ndarray) -> np.ndarray:
        return x[j] + wgt * (x[j + 1] - x[j])

    return sample


def _cells32(t_rel: np.ndarray, grid: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """A signal's mean over each grid cell (float32), as
    :class:`smarttire.features._CellMeans` takes it: the whole sample
    intervals inside a cell summed (a few terms), the partial ones at its
    ends added."""
    edges = np.empty(grid.size + 1, dtype=np.float32)
    edges[1:-1] = np.float32(0.5) * (grid[1:] + grid[:-1])
    edges[0] = np.float32(1.5) * grid[0] - np.float32(0.5) * grid[1]
    edges[-1] = np.float32(1.5) * grid[-1] - np.float32(0.5) * grid[-2]
    last = max(t_rel.size - 2, 0)
    i = np.clip(np.searchsorted(t_rel, edges, side="right") - 1, 0, last)
    dt = t_rel[1:] - t_rel[:-1]
    w = np.clip((edges - t_rel[i]) / np.where(dt[i] > 0, dt[i], np.float32(1)), 0, 1)
    length = edges[1:] - edges[:-1]
    inner = i[1:] > i[:-1]

    def sample(x: np.ndarray) -> np.ndarray:
        area = np.float32(0.5) * (x[:-1] + x[1:]) * dt
        whole = np.where(inner, np.add.reduceat(area, i)[:-1], np.float32(0))
        part = dt[i] * w * (x[i] + np.float32(0.5) * w * (x[i + 1] - x[i]))
        return (whole - part[:-1] + part[1:]) / length

    return sample


def _profile32(
    x: np.ndarray,
    sample: Callable[[np.ndarray], np.ndarray],
    scale: np.ndarray,
    near_start: np.ndarray,
    scale_start: np.ndarray,
    near_stop: np.ndarray,
    scale_stop: np.ndarray,
    steady: np.ndarray,
    gain: np.ndarray,
    period: float,
) -> np.ndarray:
    """One axis of one revolution: resample, scale by (ω̄/ω)², remove the
    drift (measured on the drift windows' samples, scaled), integrate twice
    (float32)."""
    on_grid = sample(x) * scale
    drift = ((x[near_stop] * scale_stop).mean()
             - (x[near_start] * scale_start).mean()) / np.float32(period)
    on_grid = on_grid - drift * steady
    spectrum = np.fft.rfft(on_grid)
    return np.fft.irfft(spectrum * gain, n=steady.size).astype(np.float32)


def _peak32(profile: np.ndarray, lo: int, hi: int, signed: bool) -> np.float32:
    seg = profile[lo : hi + 1]
    i = int(np.argmax(np.abs(seg) if signed else seg)) + lo
    i = min(max(i, 1), profile.size - 2)
    ym, y0, yp = profile[i - 1], profile[i], profile[i + 1]
    denom = ym - np.float32(2) * y0 + yp
    off = np.float32(0.5) * (ym - yp) / denom if denom != 0 else np.float32(0)
    off = np.clip(off, np.float32(-0.5), np.float32(0.5))
    return np.float32(y0 + np.float32(0.25) * (yp - ym) * off)


def operation_count(n_points: int, samples_per_revolution: int) -> int:
    """Arithmetic operations per revolution of :func:`sensor_features` (see module)."""
    n, m = n_points, samples_per_revolution
    w = int(2 * DRIFT_WINDOW * m)
    angle_grid = 10 * n
    resample = 3 * 4 * n
    scale = 2 * (n + 2 * w)
    drift = 2 * (2 * w + 3 * n)
    ffts = 2 * 2 * int(2.5 * n * math.log2(n))
    gain = 2 * 6 * (n // 2)
    peak = 2 * (n + 10)
    slope = int(8 * n * 0.05)
    return angle_grid + resample + scale + drift + ffts + gain + peak + slope


def payload_ratio(samples_per_revolution: int, axes: int = 3, bytes_per_value: int = 2) -> float:
    """Raw bytes per revolution over one packet's :data:`PACKET_SIZE`."""
    return samples_per_revolution * axes * bytes_per_value / PACKET_SIZE


class SensorNode(RevolutionStream):
    """The tyre side: samples in, one 32-byte feature packet per revolution out.

    Parameters
    ----------
    sample_rate : float
        [Hz].
    settings : FeatureSettings, optional
        Angle grid, harmonics dropped, slope fraction (the model's, so both
        sides agree).
    metadata : mapping, optional
        ``sensor`` (its ``range`` [g]) and constants (``pressure`` [kPa]).
    lateral : bool
        Whether the frames carry ``acc_lateral``.
    """

    def __init__(
        self,
        sample_rate: float,
        settings: FeatureSettings | None = None,
        metadata: Mapping[str, Any] | None = None,
        lateral: bool = True,
    ) -> None:
        self.settings = settings or FeatureSettings()
        super().__init__(sample_rate, metadata, lateral)

    def _emit(
        self,
        recording: Recording,
        revs: Revolutions,
        period_history: np.ndarray,
        spikes: Mapping[str, np.ndarray],
    ) -> list[bytes]:
        s = self.settings
        feats = sensor_features(
            recording.time, recording.acc_radial, recording.acc_lateral, revs,
            s.n_points, s.n_drop, s.slope_fraction, bool(s.anti_alias),
        )
        found = compute_flags(recording, revs, s, period_history, spikes)
        flags, bad = found.flags, found.bad
        # The slope per metre rolled needs the speed along the road: the
        # vehicle knows it (circumference / period), so the sensor sends the
        # slope per second and the vehicle divides (see VehicleEstimator).
        pressure = _window_value(recording, "pressure", revs)
        temperature = _window_value(recording, "temperature", revs)
        packets = []
        for r in range(revs.n_revolutions):
            period = float(revs.period[r]) if not revs.spans_gap[r] else math.nan
            dur = float(revs.trailing[r] - revs.leading[r])
            if not (math.isfinite(dur) and 0 < dur <= 0.5 * float(revs.period[r])):
                dur = math.nan
            if bad["acc_tangential"][r]:
                dur = math.nan
            radial = math.nan if bad["acc_radial"][r] else float(feats["radial_deflection"][r])
            lat_bad = bad.get("acc_lateral", np.ones(revs.n_revolutions, bool))[r]
            lateral = math.nan if lat_bad else float(feats["lateral_deflection"][r])
            slope = math.nan if lat_bad else float(feats["lateral_slope"][r])
            packet = FeaturePacket(
                revolution=self.n_revolutions + r,
                flags=flags[r],
                centre_sample=round(float(revs.centre[r]) * self.sample_rate),
                period=period,
                contact_duration=dur,
                radial_deflection=radial,
                lateral_deflection=lateral,
                lateral_slope=slope,
                pressure=float(pressure[r]),
                temperature=float(temperature[r]),
            )
            packets.append(packet.to_bytes())
        return packets


def _window_value(recording: Recording, name: str, revs: Revolutions) -> np.ndarray:
    """Mean of a channel (or its constant) over each revolution; NaN when absent."""
    from smarttire.features import _window_means

    if name in recording:
        return _window_means(recording.time, recording[name], revs.start, revs.stop)
    constant = recording.constant(name)
    return np.full(revs.n_revolutions, math.nan if constant is None else constant)


def packet_methods(model: CalibratedModel) -> tuple[dict[str, str], list[str]]:
    """Per output, the method the vehicle side runs on packets, and notes.

    The model's choice where its inputs are all in the packet
    (``Estimator.packet``); else the packet-capable method with the lowest
    cross-validated error, and a note naming what the chosen one needs.
    """
    from smarttire.estimators.model import OUTPUTS

    chosen: dict[str, str] = {}
    notes: list[str] = []
    for output, quantity in OUTPUTS.items():
        name = model.chosen.get(output)
        if name is None:
            continue
        if model.methods[name].packet:
            chosen[output] = name
            continue
        options = [(model.selection.get(n, {}).get("cv_error_mean", float("inf")), n)
                   for n, e in model.methods.items()
                   if e.quantity == quantity and e.packet]
        options = [(v if v == v else float("inf"), n) for v, n in options]
        if options:
            chosen[output] = min(options)[1]
            notes.append(
                f"{output}: {name} needs {', '.join(model.methods[name].inputs)}, more than a "
                f"{PACKET_SIZE}-byte packet carries; the vehicle side runs {chosen[output]}"
            )
        else:
            notes.append(f"{output}: no method of the model runs on packets")
    return chosen, notes


class VehicleEstimator:
    """The vehicle side: packets in, the per-revolution table's rows out.

    Parameters
    ----------
    model : CalibratedModel
        The model calibrated with the same feature settings as the sensor's.
    sample_rate : float
        The sensor's sample rate [Hz] (to date the revolutions).
    lateral : bool
        Whether the sensor sends lateral features.

    Attributes
    ----------
    notes : list of str
        Where a chosen method's inputs do not fit the packet and another
        method runs instead (:func:`packet_methods`).
    """

    def __init__(self, model: CalibratedModel, sample_rate: float, lateral: bool = True) -> None:
        if model.rolling_circumference is None:
            raise ValueError("the model has no rolling circumference: speed cannot be had")
        self.model = model
        self.sample_rate = sample_rate
        self.lateral = lateral
        chosen, self.notes = packet_methods(model)
        self._estimator = ModelRunner(model, chosen)

    def receive(self, packets: Sequence[bytes]) -> list[dict[str, Any]]:
        """Estimates for the packets, in order (trackers carried across calls)."""
        from smarttire.features import RevolutionData, sound_revolutions

        decoded = [FeaturePacket.from_bytes(p) for p in packets]
        if not decoded:
            return []
        circ = float(self.model.rolling_circumference or math.nan)
        period = np.array([p.period for p in decoded], dtype=np.float64)
        speed = circ / period
        duration = np.array([p.contact_duration for p in decoded], dtype=np.float64)
        flags = [p.flags for p in decoded]
        columns = {
            "revolution": np.array([p.revolution for p in decoded]),
            "time": np.array([p.centre_sample / self.sample_rate for p in decoded]),
            "period": period,
            "speed": speed,
            "contact_duration": duration,
            "contact_fraction": duration / period,
            "contact_length": duration * speed,
            "radial_deflection": np.array([p.radial_deflection for p in decoded]),
            "lateral_deflection": np.array([p.lateral_deflection for p in decoded]),
            # The sensor sends the slope per second of travel; per metre rolled:
            "lateral_slope": np.array([p.lateral_slope for p in decoded]) / speed,
            "pressure": np.array([p.pressure for p in decoded], dtype=np.float64),
            "temperature": np.array([p.temperature for p in decoded], dtype=np.float64),
            "flags": flags,
            "sound": sound_revolutions(flags),
        }
        data = RevolutionData(columns, settings=self.model.window)
        from smarttire.streaming import _rows

        return _rows(self._estimator.process(data, self.lateral))
