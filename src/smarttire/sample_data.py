"""Small built-in data sets for examples, doctests and a first look.

No public in-tyre data set exists, so the examples of this documentation run on
the simulator: a small rig campaign, the model calibrated on it, and a short
drive. Each is made on first use and kept for the rest of the process (the
simulator is seeded, so they are the same every time), so a script or a
doctest session pays for it once.

These are deliberately small (the ``small`` campaign design, 8 revolutions a
condition, 5 kHz) so that they take seconds. They show how the functions are
called, not how well they do: the accuracy figures come from randomized
worlds and full campaigns (``benchmarks/worlds.py``).

>>> from smarttire import sample_data
>>> len(sample_data.campaign())
15
>>> round(sample_data.drive().duration, 2)
6.0
"""

from __future__ import annotations

import functools

from smarttire.estimators.model import CalibratedModel
from smarttire.pipeline import calibrate
from smarttire.recording import Recording
from smarttire.simulate import campaign_design, simulate_condition, simulate_drive

__all__ = ["SAMPLE_RATE", "campaign", "drive", "model"]

SAMPLE_RATE = 5000.0
"""Sample rate of the sample data [Hz]."""

_CONDITION_INPUTS = ("load", "pressure", "tread_depth", "slip_angle", "speed", "n_revolutions")


@functools.cache
def _campaign() -> tuple[Recording, ...]:
    design = campaign_design("small", seed=0)
    return tuple(
        simulate_condition(**{k: row[k] for k in _CONDITION_INPUTS},
                           sample_rate=SAMPLE_RATE, seed=int(row["seed"]))
        for row in design.to_dict("records")
    )


def campaign() -> list[Recording]:
    """A small simulated rig campaign: 15 steady conditions.

    Three loads (3.6–6.7 kN) × two pressures (200, 241 kPa) × two tread depths
    (2, 8 mm) at zero slip, and slip angles −4, 0, +4° at the middle load
    and 220 kPa; 8 revolutions each at 5 kHz, speeds drawn between 40 and 100 km/h.

    Returns
    -------
    list of Recording
        A new list each call; the recordings are shared (do not modify them).

    Examples
    --------
    >>> recs = campaign()
    >>> sorted({float(r.metadata["pressure"]) for r in recs})
    [200.0, 220.0, 241.0]
    """
    return list(_campaign())


@functools.cache
def model() -> CalibratedModel:
    """The model calibrated on :func:`campaign` by :func:`smarttire.pipeline.calibrate`.

    Returns
    -------
    CalibratedModel
        Shared: save a copy rather than modify it.

    Examples
    --------
    >>> sorted(model().chosen)
    ['load', 'load_contact_length', 'slip_angle', 'tread_depth']
    """
    return calibrate(_campaign())


@functools.cache
def drive(scenario: str = "straight", duration: float = 6.0) -> Recording:
    """A short simulated drive (:func:`smarttire.simulate.simulate_drive`, seed 1).

    Parameters
    ----------
    scenario : str
        One of :data:`smarttire.simulate.SCENARIOS`.
    duration : float
        [s].

    Returns
    -------
    Recording
        Shared between calls with the same arguments: do not modify it.

    Examples
    --------
    >>> rec = drive("load-steps", duration=4.0)
    >>> rec.sample_rate, round(rec.duration, 2)
    (5000.0, 4.0)
    """
    return simulate_drive(scenario, seed=1, duration=duration, sample_rate=SAMPLE_RATE)
