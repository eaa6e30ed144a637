"""Every flag a revolution can carry, in one place: its name, what it means,
and which flags make a revolution unusable.

A revolution's ``flags`` is comma-separated text, empty when it is clean. The
front end (:func:`smarttire.features.compute_flags`) writes the sensor faults,
the runner (:class:`smarttire.estimators.runner.ModelRunner`) the rest. An
axis flag carries the axis it was raised on (``nan_radial``), an estimate
flag the quantity (``outlier_load``). :data:`FLAGS` lists them, the front
end's first, each with its meaning; the documentation's flag table
(``docs/reference/flags.rst``) is checked against it at build time.

This module imports nothing from the package: every room may use it.

>>> [flag.written for flag in FLAGS][:4]
['gap', 'period', 'no_edges', 'nan_<axis>']
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "AXES",
    "FAULT_FLAGS",
    "FLAGS",
    "FLAG_FALLBACK",
    "FLAG_GAP",
    "FLAG_NAN",
    "FLAG_NO_EDGES",
    "FLAG_NO_PRESSURE",
    "FLAG_OUTLIER",
    "FLAG_OUT_OF_RANGE",
    "FLAG_PERIOD",
    "FLAG_SATURATION",
    "FLAG_SPIKE",
    "UNSOUND_FLAGS",
    "Flag",
]

# -- the front end's (sensor faults) --------------------------------------------------

#: The revolution spans a gap in ``time`` (dropped frames).
FLAG_GAP = "gap"
#: An axis has NaN samples in the revolution (``nan_<axis>``).
FLAG_NAN = "nan"
#: An axis is at the sensor's range, or flat at its extreme (``saturation_<axis>``).
FLAG_SATURATION = "saturation"
#: Single-sample spikes on an axis were repaired (``spike_<axis>``).
FLAG_SPIKE = "spike"
#: No contact edges on the tangential axis.
FLAG_NO_EDGES = "no_edges"
#: The period is far from its neighbours': a patch missed or invented.
FLAG_PERIOD = "period"

# -- the runner's -----------------------------------------------------------------------

#: An input or estimate is outside the campaign's range, or absurd (its
#: estimates are then NaN).
FLAG_OUT_OF_RANGE = "out_of_range"
#: The tracker refused the measurement (``outlier_load``).
FLAG_OUTLIER = "outlier"
#: A fallback method measured the quantity (``fallback_load``): the chosen
#: method's axis was lost (NaN or saturated).
FLAG_FALLBACK = "fallback"
#: No finite pressure, and a chosen method needs it.
FLAG_NO_PRESSURE = "no_pressure"

#: The sensor axes an axis flag names.
AXES = ("radial", "tangential", "lateral")

# -- the sets of flags that make a revolution bad ---------------------------------------

#: Flags that make a whole revolution unusable: its window of signal is wrong
#: (a gap, a missed or invented patch, no contact edges).
UNSOUND_FLAGS = (FLAG_GAP, FLAG_PERIOD, FLAG_NO_EDGES)
#: Flags of a sensor fault: a revolution that carries one never updates a
#: tracker (its features may be usable for a fit, where they are finite).
FAULT_FLAGS = (*UNSOUND_FLAGS, FLAG_NAN, FLAG_SATURATION, FLAG_SPIKE)


@dataclass(frozen=True)
class Flag:
    """One flag: its name, how it is written, who writes it, and what it means.

    Attributes
    ----------
    name : str
        The name (``"nan"``); :func:`smarttire.features.has_flag` matches a
        written flag by it.
    written : str
        As it appears in ``flags``, an axis or quantity in angle brackets
        (``"nan_<axis>"``).
    by : str
        ``"front end"`` or ``"runner"``.
    meaning : str
        When the flag is raised.
    """

    name: str
    written: str
    by: str
    meaning: str


#: Every flag, the front end's first (the documentation's flag table lists these).
FLAGS: tuple[Flag, ...] = (
    Flag(FLAG_GAP, FLAG_GAP, "front end",
         "the revolution spans a gap in time (a step longer than 1.5 sample periods)"),
    Flag(FLAG_PERIOD, FLAG_PERIOD, "front end",
         "the period is more than period_tolerance away from the one the previous eight "
         "predict (their median, moved along their trend, so hard braking is not a fault): "
         "a contact patch was missed or invented"),
    Flag(FLAG_NO_EDGES, FLAG_NO_EDGES, "front end",
         "no contact edges on the tangential axis"),
    Flag(FLAG_NAN, f"{FLAG_NAN}_<axis>", "front end",
         "the axis has NaN samples in the revolution"),
    Flag(FLAG_SATURATION, f"{FLAG_SATURATION}_<axis>", "front end",
         "samples at the sensor's range, or flat runs at the revolution's own extreme"),
    Flag(FLAG_SPIKE, f"{FLAG_SPIKE}_<axis>", "front end",
         "single-sample spikes on the axis were repaired before segmentation"),
    Flag(FLAG_OUT_OF_RANGE, FLAG_OUT_OF_RANGE, "runner",
         "the pressure, the revolution's load measurement or the slip angle lies outside "
         "the campaign's range by more than range_margin of it; or an input or measurement "
         "is absurd (infinite, or a channel's mean beyond any tyre's, or over "
         "ABSURD_FACTOR times the campaign's range): then its estimates are NaN and no "
         "tracker takes it"),
    Flag(FLAG_OUTLIER, f"{FLAG_OUTLIER}_load", "runner",
         "the load tracker's gate refused the revolution's measurement"),
    Flag(FLAG_FALLBACK, f"{FLAG_FALLBACK}_load", "runner",
         "the chosen load method's axis was lost, and a fallback method measured the load"),
    Flag(FLAG_NO_PRESSURE, FLAG_NO_PRESSURE, "runner",
         "a chosen method needs the pressure, and the revolution has none that is finite"),
)
