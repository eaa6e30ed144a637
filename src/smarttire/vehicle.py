"""Vehicle mass and centre of gravity from the four wheels' loads.

Singh & Taheri (section 3) name it as the first use of tyre loads: "the vehicle
inertial parameters, namely, vehicle mass, yaw moment of inertia and axle
distances from the vehicle center of gravity, can be precisely estimated".
With the per-revolution load of each wheel (``smarttire estimate`` on each
wheel's recording), rigid-body statics give:

- mass: ``m = ΣF / g`` (vertical equilibrium, on level road);
- longitudinal position of the centre of gravity behind the front axle: the
  rear axle's share of the load, ``x = L · F_rear / ΣF`` at zero acceleration;
- lateral position (positive to the left, ISO 8855): ``y = t · (F_left −
  F_right) / (2 ΣF)`` (one track width ``t`` for both axles here);
- height: the longitudinal load transfer. Accelerating at ``a_x`` moves
  ``m·a_x·h / L`` from the front axle to the rear, so the rear share is
  ``x/L + (h/L)·(a_x/g)``: a straight line in ``a_x/g`` whose intercept gives
  ``x`` and whose slope gives ``h``. ``a_x`` comes from the derivative of the
  wheels' speed.

The four tables are put on one time grid (the revolutions of the wheels do not
line up) by linear interpolation, and the line is fitted by least squares,
which also gives the standard errors. Pitch and suspension kinematics (which
move the centre of gravity a little under acceleration), aerodynamic lift and
road grade are neglected: a level, calm test drive is assumed, and said in
the result.

Units: loads [N], lengths [m], accelerations [m/s²], mass [kg].
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from smarttire.constants import G
from smarttire.errors import DataError

__all__ = ["WHEELS", "VehicleEstimate", "VehicleGeometry", "estimate_vehicle"]

#: Wheel positions: front left, front right, rear left, rear right.
WHEELS = ("FL", "FR", "RL", "RR")


@dataclass(frozen=True)
class VehicleGeometry:
    """Wheelbase and track width [m]."""

    wheelbase: float
    track: float

    def __post_init__(self) -> None:
        if not (self.wheelbase > 0 and self.track > 0):
            raise ValueError("wheelbase and track must be positive")


@dataclass(frozen=True)
class VehicleEstimate:
    """Mass and centre of gravity, with one standard error each.

    Attributes
    ----------
    mass, mass_std : float
        [kg].
    x_cg, x_cg_std : float
        Centre of gravity behind the front axle [m].
    y_cg, y_cg_std : float
        Centre of gravity left of the centreline [m].
    h_cg, h_cg_std : float
        Height of the centre of gravity [m] (NaN when the drive has too
        little longitudinal acceleration to tell: less than 0.05 g of spread).
    n_samples : int
        Points of the common time grid used.
    notes : tuple of str
        Why a value is NaN or not physical (a CG height that cannot be
        identified, or that comes out negative).

    The standard errors are statistical only (the scatter of the loads about
    the rigid-body model); a bias of the load estimates themselves (a
    fraction of a per cent, see ``benchmarks/accuracy.py``) is not in them and
    usually dominates.
    """

    mass: float
    mass_std: float
    x_cg: float
    x_cg_std: float
    y_cg: float
    y_cg_std: float
    h_cg: float
    h_cg_std: float
    n_samples: int
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        """The estimate as a plain dict (numbers as floats, ``notes`` as a list)."""
        out: dict[str, Any] = {k: float(v) for k, v in self.__dict__.items() if k != "notes"}
        out["notes"] = list(self.notes)
        return out


def _common_grid(tables: Mapping[str, pd.DataFrame], column: str, step: float) -> tuple[
    np.ndarray, dict[str, np.ndarray]
]:
    starts, stops = [], []
    for wheel in WHEELS:
        t = tables[wheel]["time"].to_numpy(dtype=np.float64)
        y = tables[wheel][column].to_numpy(dtype=np.float64)
        if t.size < 2:
            raise DataError(f"wheel {wheel}: fewer than two revolutions")
        ok = np.isfinite(t) & np.isfinite(y)
        if np.count_nonzero(ok) < 2:
            raise DataError(f"wheel {wheel}: no finite {column} (fewer than two revolutions "
                            f"with a finite time and {column})")
        starts.append(t[ok][0])
        stops.append(t[ok][-1])
    lo, hi = max(starts), min(stops)
    if hi - lo < 10 * step:
        raise DataError("the four wheels' tables barely overlap in time")
    grid = np.arange(lo, hi, step)
    values = {}
    for wheel in WHEELS:
        table = tables[wheel]
        t = table["time"].to_numpy(dtype=np.float64)
        y = table[column].to_numpy(dtype=np.float64)
        ok = np.isfinite(t) & np.isfinite(y)
        values[wheel] = np.interp(grid, t[ok], y[ok])
    return grid, values


def estimate_vehicle(
    tables: Mapping[str, pd.DataFrame],
    geometry: VehicleGeometry,
    step: float = 0.05,
    smoothing: float = 0.5,
) -> VehicleEstimate:
    """Mass and centre of gravity from four per-revolution tables.

    Parameters
    ----------
    tables : mapping
        ``{"FL": table, "FR": …, "RL": …, "RR": …}``: per-revolution tables
        with ``time`` [s], ``load`` [N] and ``speed`` [m/s] columns (what
        ``smarttire estimate`` writes), on one clock.
    geometry : VehicleGeometry
    step : float
        Common time grid [s].
    smoothing : float
        Length of the moving average applied to the speed before it is
        differentiated, and to the loads alike [s].

    Returns
    -------
    VehicleEstimate

    Raises
    ------
    DataError
        If a wheel is missing, lacks a column or a finite load or speed, or
        the tables do not overlap.

    Examples
    --------
    Four wheels of a 1600 kg car (CG 1.2 m behind the front axle, 0.55 m
    high) braking at 4 m/s² and accelerating at 2 m/s², as tables:

    >>> import pandas as pd
    >>> t = np.arange(0.0, 30.0, 0.1)
    >>> ax = np.where((t > 10) & (t < 14), -4.0, 0.0) + np.where((t > 18) & (t < 22), 2.0, 0.0)
    >>> m, L, a, h = 1600.0, 2.7, 1.2, 0.55
    >>> front = m * 9.81 * (L - a) / L / 2 - m * ax * h / L / 2
    >>> rear = m * 9.81 * a / L / 2 + m * ax * h / L / 2
    >>> speed = 25.0 + np.cumsum(ax) * 0.1
    >>> tables = {w: pd.DataFrame({"time": t, "load": f, "speed": speed})
    ...           for w, f in (("FL", front), ("FR", front), ("RL", rear), ("RR", rear))}
    >>> est = estimate_vehicle(tables, VehicleGeometry(wheelbase=L, track=1.6))
    >>> round(est.mass), round(est.x_cg, 2), round(est.h_cg, 2)
    (1601, 1.2, 0.55)
    """
    missing = [w for w in WHEELS if w not in tables]
    if missing:
        raise DataError(f"no table for wheel(s) {', '.join(missing)}; need {', '.join(WHEELS)}")
    for wheel in WHEELS:
        for column in ("time", "load", "speed"):
            if column not in tables[wheel]:
                raise DataError(f"wheel {wheel}: no {column!r} column")
    _, load = _common_grid(tables, "load", step)
    _, speed = _common_grid(tables, "speed", step)
    width = max(1, round(smoothing / step))
    kernel = np.full(width, 1.0 / width)

    def smooth(x: np.ndarray) -> np.ndarray:
        return np.convolve(x, kernel, mode="valid")

    total = smooth(load["FL"] + load["FR"] + load["RL"] + load["RR"])
    rear = smooth(load["RL"] + load["RR"])
    left = smooth(load["FL"] + load["RL"])
    right = smooth(load["FR"] + load["RR"])
    v = smooth(np.mean([speed[w] for w in WHEELS], axis=0))
    a_x = np.gradient(v, step)
    n = total.size
    if n < 10:
        raise DataError("too short a drive for the vehicle estimate")
    mass_samples = total / G
    mass = float(np.mean(mass_samples))
    # Neighbouring grid points are not independent (the smoothing): count
    # one independent sample per smoothing window for the standard errors.
    n_eff = max(2.0, n / width)
    mass_std = float(np.std(mass_samples, ddof=1) / np.sqrt(n_eff))
    share = rear / total
    L, t = geometry.wheelbase, geometry.track
    y_samples = t * (left - right) / (2.0 * total)
    y_cg = float(np.mean(y_samples))
    y_std = float(np.std(y_samples, ddof=1) / np.sqrt(n_eff))
    ax_g = a_x / G
    notes: list[str] = []
    if np.ptp(ax_g) >= 0.05:
        design = np.column_stack([np.ones(n), ax_g])
        coef, *_ = np.linalg.lstsq(design, share, rcond=None)
        resid = share - design @ coef
        sigma2 = float(resid @ resid) / max(n - 2, 1)
        cov = sigma2 * np.linalg.inv(design.T @ design) * (n / n_eff)
        x_cg, h_cg = float(coef[0] * L), float(coef[1] * L)
        x_std, h_std = (float(np.sqrt(cov[i, i]) * L) for i in (0, 1))
        if h_cg <= 0.0:
            notes.append(
                f"cg height {h_cg:.3f} m is not physical: the rear wheels' share of the load "
                "should grow under braking and fall under acceleration; check the wheel "
                "assignment (FL, FR, RL, RR) and the wheelbase"
            )
    else:
        x_samples = L * share
        x_cg = float(np.mean(x_samples))
        x_std = float(np.std(x_samples, ddof=1) / np.sqrt(n_eff))
        h_cg = h_std = float("nan")
        notes.append(
            f"cg height not identifiable: the drive's longitudinal acceleration spans "
            f"{np.ptp(ax_g):.3f} g, less than 0.05 g (it needs braking or acceleration)"
        )
    return VehicleEstimate(mass, mass_std, x_cg, x_std, y_cg, y_std, h_cg, h_std, n,
                           tuple(notes))
