"""Calibration models: fit, predict, invert, to and from JSON."""

from smarttire.models.calibrated import CalibratedModel, EstimatorSettings
from smarttire.models.linear import LinearModel
from smarttire.models.load import (
    ContactLengthLoadModel,
    DeflectionLoadModel,
    PolynomialLoadModel,
    TreadDepthModel,
)

__all__ = [
    "CalibratedModel",
    "ContactLengthLoadModel",
    "DeflectionLoadModel",
    "EstimatorSettings",
    "LinearModel",
    "PolynomialLoadModel",
    "TreadDepthModel",
]
