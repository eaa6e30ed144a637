"""Sensors off the centreline: radial accelerometers on the two shoulders.

US 7552628 (Table 1 of Singh & Taheri) estimates the slip angle from the
footprint length at the centreline and at the shoulders, which needs sensors
across the tread width. This module describes where they sit and how the load
moves across the width; :func:`smarttire.simulate.engine.simulate_inputs`
uses it when asked for shoulder sensors.

The model, a simplification stated as such:

- the belt ring is rigid across its width, so each shoulder sensor sees the
  same ring translation and passes the patch at the same time as the
  centreline sensor (same azimuth, ``offset`` to each side);
- the local flattening under a shoulder is that of the centreline ring under
  an *equivalent load* ``F·c·(1 ± κ)``: ``c`` (``crown_factor`` < 1) because the
  tread's crown is rounded and the shoulders carry less than the centre, and
  ``κ`` the lateral load shift;
- ``κ = slip_transfer·α + camber_transfer·γ`` moves load to the right shoulder
  (ISO 8855 −y side) for a positive slip angle α [deg] (which gives a lateral
  force toward +y: the carcass rolls under toward the outside of the turn) and
  for a positive camber γ [deg] (the top of the wheel leaning toward +y, so the
  −y side of the tread presses harder). The left shoulder gets ``1 - κ``, the
  right one ``1 + κ``. A camber therefore looks like a slip angle to a method
  that sees only the shoulders: that is the method's confound, and the reason
  the simulator models camber at all.

The sizes (``slip_transfer`` 0.04 per degree, ``camber_transfer`` 0.10 per
degree) are representative, not measured: a 1° camber over a 165 mm wide
patch tilts the tread by 2.9 mm against about 10 mm of local flattening.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["SHOULDER_CHANNELS", "ShoulderSensors"]

#: Channels a recording with shoulder sensors holds (radial axis only) [m/s²].
SHOULDER_CHANNELS = ("acc_radial_shoulder_left", "acc_radial_shoulder_right")


@dataclass(frozen=True)
class ShoulderSensors:
    """Two radial accelerometers on the shoulders, symmetric about the centreline.

    Attributes
    ----------
    offset : float
        Axial distance of each sensor from the centreline [m].
    crown_factor : float
        Share of the centreline's local load that a shoulder carries when the
        load is evenly spread [-].
    slip_transfer : float
        Lateral load shift κ per degree of slip angle [1/deg].
    camber_transfer : float
        Lateral load shift κ per degree of camber [1/deg].
    """

    offset: float = 0.06
    crown_factor: float = 0.85
    slip_transfer: float = 0.04
    camber_transfer: float = 0.10

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (for the recording's metadata)."""
        return dataclasses.asdict(self)

    def load_factors(self, slip_angle: Any, camber: Any) -> tuple[np.ndarray, np.ndarray]:
        """Equivalent load of the left and right shoulder over the tyre load [-].

        Parameters
        ----------
        slip_angle : array_like
            [deg].
        camber : array_like
            [deg], positive with the top of the wheel toward +y.

        Returns
        -------
        tuple of ndarray
            ``(left, right)``, each ``crown_factor·(1 ∓ κ)``, kept above 0.05.
        """
        kappa = self.slip_transfer * np.asarray(slip_angle, dtype=np.float64)
        kappa = kappa + self.camber_transfer * np.asarray(camber, dtype=np.float64)
        left = np.maximum(self.crown_factor * (1.0 - kappa), 0.05)
        right = np.maximum(self.crown_factor * (1.0 + kappa), 0.05)
        return left, right
