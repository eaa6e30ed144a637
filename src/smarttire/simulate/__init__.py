"""Simulator: physically based in-tyre accelerometer signals with known truth.

Layers, as elsewhere in smarttire: the tyre model (:mod:`.tire`), the
kinematics of a sensor on the liner (:mod:`.kinematics`), the sensor model
(:mod:`.sensor`), road and driver profiles (:mod:`.road`), and on top of them
steady conditions (:func:`simulate_condition`), named drives
(:func:`simulate_drive`, :data:`SCENARIOS`) and campaigns
(:func:`campaign_design`, :func:`write_campaign`).
"""

from __future__ import annotations

from smarttire.simulate.campaign import campaign_design, write_campaign
from smarttire.simulate.conditions import simulate_condition
from smarttire.simulate.scenarios import SCENARIOS, simulate_drive
from smarttire.simulate.sensor import SensorParameters
from smarttire.simulate.shoulders import SHOULDER_CHANNELS, ShoulderSensors
from smarttire.simulate.tire import RevolutionProfile, TireModel, TireParameters, TireState

__all__ = [
    "SCENARIOS",
    "SHOULDER_CHANNELS",
    "RevolutionProfile",
    "SensorParameters",
    "ShoulderSensors",
    "TireModel",
    "TireParameters",
    "TireState",
    "campaign_design",
    "simulate_condition",
    "simulate_drive",
    "write_campaign",
]
